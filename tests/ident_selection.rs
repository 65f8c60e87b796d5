//! What the selection must not do: find effects in noise, miss one of two effects, or pretend
//! to tell apart what the data cannot.

mod common;

use common::ident::*;
use tiltsim::config::Setup;

#[test]
fn flights_with_sensor_noise_only_report_no_effect() {
    let config = truth("");
    for (k, m) in [speed_ramps(), heights_over_ground(), tilt_changes()]
        .iter()
        .enumerate()
    {
        let log = fly_log(&config, m, Setup::Reference);
        let r = identify(&format!("none-{k}"), &[log], &config);
        show(&r);
        assert!(r.effects.is_empty(), "{}: {:?}", m.name, r.effects);
        assert_eq!(r.conclusion, "no unmodelled effect found", "{}", m.name);
    }
}

#[test]
fn the_extended_control_setup_with_its_own_lambda_is_not_an_effect() {
    // the thesis proximity effect in plant and controller is the nominal model (lambda logged)
    let config = truth("");
    let log = fly_log(&config, &heights_over_ground(), Setup::ExtendedControl);
    let r = identify("none-lambda", &[log], &config);
    show(&r);
    assert!(r.effects.is_empty(), "{:?}", r.effects);
}

#[test]
fn sensor_noise_levels_are_recovered() {
    let config = truth("");
    let log = fly_log(&config, &speed_ramps(), Setup::Reference);
    let r = identify("noise", &[log], &config);
    let accel = r
        .noise
        .accel_m_s2
        .expect("the log has accelerometer columns");
    for (a, g) in accel.iter().zip(r.noise.gyro_rad_s) {
        assert_close("accelerometer noise", *a, 0.05, 0.2);
        assert_close("gyro noise", g, 0.005, 0.2);
    }
}

#[test]
fn two_effects_at_once_are_both_found() {
    let config = truth(
        "[plant.unmodelled]\nbody_drag_coefficient = 0.06\n\
         [plant.unmodelled.tilt_servo]\nrotor = 3\nbias_rad = 0.04\n",
    );
    let log = fly_log(&config, &speed_ramps(), Setup::Reference);
    let r = identify("two", &[log], &config);
    show(&r);
    assert_close(
        "body drag",
        effect(&r, "body_drag", None).parameters["coefficient"],
        0.06,
        0.2,
    );
    assert_close(
        "tilt bias",
        effect(&r, "tilt_bias", Some(3)).parameters["bias_rad"],
        0.04,
        0.2,
    );
    assert_eq!(r.effects.len(), 2, "{:?}", r.effects);
    assert_reduces(&r, 50.0);
}

#[test]
fn two_effects_in_two_logs_ground_law_and_damaged_rotor() {
    let config = truth(
        "[plant.unmodelled]\nrotor_thrust_factors = [1.0, 1.0, 1.0, 1.0, 0.96, 1.0]\n\
         [plant.unmodelled.ground_effect]\nlaw = \"cheeseman-bennett\"\nstrength = 1.0\n",
    );
    let logs = [
        fly_log(&config, &heights_over_ground(), Setup::Reference),
        fly_log(&config, &speed_ramps(), Setup::Reference),
    ];
    let r = identify("two-logs", &logs, &config);
    show(&r);
    assert_close(
        "strength",
        effect(&r, "ground_effect_law", None).parameters["strength"],
        1.0,
        0.2,
    );
    let loss = 1.0 - effect(&r, "rotor_thrust_loss", Some(5)).parameters["thrust_factor"];
    assert_close("thrust loss", loss, 0.04, 0.2);
    assert_eq!(r.logs.len(), 2);
    assert_reduces(&r, 50.0);
}

#[test]
fn a_thrust_scale_error_in_pure_hover_is_named_once_with_its_alternatives() {
    // pure hover: the thrust moments cancel and the thrust is m g throughout, so a c_f error
    // leaves a constant vertical force, which a mass error or an accelerometer z bias would
    // leave as well: one thrust-scale name, and the report must say what it cannot tell apart
    let config = truth("[plant.unmodelled]\nthrust_coefficient_factor = 0.92\n");
    let hover = {
        let mut m = speed_ramps();
        m.waypoints = vec![(m.start, 20.0)];
        m
    };
    let log = fly_log(&config, &hover, Setup::Reference);
    let r = identify("hover-ambiguity", &[log], &config);
    show(&r);
    assert_eq!(r.effects.len(), 1, "{:?}", r.effects);
    let e = &r.effects[0];
    let other = match e.name.as_str() {
        "mass" => "thrust_coefficient",
        "thrust_coefficient" => "mass",
        name => panic!("a thrust-scale effect, got {name}"),
    };
    for alternative in [other, "accel_bias"] {
        assert!(
            e.ambiguous_with.iter().any(|a| a == alternative),
            "{} must be flagged as indistinguishable from {alternative}: {:?}",
            e.name,
            e.ambiguous_with
        );
    }
    let md = std::fs::read_to_string(temp_dir_report("hover-ambiguity")).unwrap_or_default();
    assert!(md.contains("cannot be told apart"), "{md}");
}

/// report.md of the run named `name` (written by [`identify`]).
fn temp_dir_report(name: &str) -> std::path::PathBuf {
    std::env::temp_dir()
        .join(format!("tiltsim-ident-{}-{name}", std::process::id()))
        .join("report.md")
}

#[test]
fn gusts_are_left_unexplained_rather_than_named() {
    // Dryden turbulence through body drag: the drag and the mean wind are found, the gusts stay
    // in the residual (no named effect for a random process)
    let config = truth(
        "[plant.unmodelled]\nbody_drag_coefficient = 0.1\nwind_w_m_s = [1.5, 0.0, 0.0]\n\
         [plant.unmodelled.gusts]\nsigma_m_s = 0.8\nlength_m = 8.0\n",
    );
    let log = fly_log(&config, &speed_ramps(), Setup::Reference);
    let r = identify("gusts", &[log], &config);
    show(&r);
    let names: Vec<&str> = r.effects.iter().map(|e| e.name.as_str()).collect();
    assert!(names.contains(&"body_drag"), "{names:?}");
    for n in &names {
        assert!(
            ["body_drag", "wind"].contains(n),
            "named {n} for gusts: {names:?}"
        );
    }
    let over = r.unexplained.remaining_over_noise.to_array();
    assert!(
        over[0] > 1.5 || over[1] > 1.5,
        "gusts must remain above the noise: {over:?}"
    );
}
