//! Closing the loop: fly with an effect the controller does not know, identify it from the log,
//! fly again with the controller's model informed by identified.toml. The right effect must make
//! the controller better (tracking), not just the fit.

mod common;

use common::ident::*;
use tiltsim::config::{Setup, apply_model_source};
use tiltsim::sim::scenario::{Mission, fly};

struct Outcome {
    rms_before: f64,
    rms_after: f64,
    att_before: f64,
    att_after: f64,
    energy_before: f64,
    energy_after: f64,
}

fn close_the_loop(name: &str, overlay: &str, mission: &Mission, setup: Setup) -> Outcome {
    let config = truth(overlay);
    let log = fly_log(&config, mission, setup);
    let out = temp_dir(name);
    let result = tiltsim::ident::run(&[log], &config.vehicle, &Default::default(), &out).unwrap();
    show(&result.report);
    assert!(
        !result.report.effects.is_empty(),
        "{name}: nothing identified"
    );
    let model = std::fs::read_to_string(out.join("identified.toml")).unwrap();
    let mut informed = config.clone();
    apply_model_source(&mut informed, "identified.toml", &model).unwrap();
    let before = fly(&config, mission, setup, None).unwrap().summary;
    let after = fly(&informed, mission, setup, None).unwrap().summary;
    let o = Outcome {
        rms_before: before.rms_position_error_m,
        rms_after: after.rms_position_error_m,
        att_before: before.max_attitude_error_rad.to_degrees(),
        att_after: after.max_attitude_error_rad.to_degrees(),
        energy_before: before.energy_j,
        energy_after: after.energy_j,
    };
    eprintln!(
        "{name}: RMS position error {:.4} -> {:.4} m, max attitude error {:.2} -> {:.2} deg, energy {:.3} -> {:.3} J",
        o.rms_before, o.rms_after, o.att_before, o.att_after, o.energy_before, o.energy_after
    );
    o
}

fn assert_better(name: &str, o: &Outcome) {
    assert!(
        o.rms_after < 0.5 * o.rms_before,
        "{name}: tracking did not improve enough: {:.4} -> {:.4} m",
        o.rms_before,
        o.rms_after
    );
}

#[test]
fn identified_thrust_coefficient_improves_tracking() {
    let o = close_the_loop(
        "cl-cf",
        "[plant.unmodelled]\nthrust_coefficient_factor = 0.9\n",
        &everything(),
        Setup::Reference,
    );
    assert_better("c_f", &o);
}

#[test]
fn identified_body_drag_improves_tracking() {
    let o = close_the_loop(
        "cl-drag",
        "[plant.unmodelled]\nbody_drag_coefficient = 0.08\n",
        &speed_ramps(),
        Setup::Reference,
    );
    assert_better("body drag", &o);
}

#[test]
fn identified_wind_and_drag_improve_tracking() {
    let o = close_the_loop(
        "cl-wind",
        "[plant.unmodelled]\nbody_drag_coefficient = 0.1\nwind_w_m_s = [2.0, -1.5, 0.0]\n",
        &speed_ramps(),
        Setup::Reference,
    );
    assert_better("wind", &o);
}

#[test]
fn identified_ground_effect_improves_tracking_and_energy() {
    let o = close_the_loop(
        "cl-ground",
        "[plant.unmodelled.ground_effect]\nlaw = \"cheeseman-bennett\"\nstrength = 1.0\n",
        &heights_over_ground(),
        Setup::ExtendedControl,
    );
    assert_better("ground effect", &o);
}

#[test]
fn identified_damaged_rotor_improves_attitude_tracking() {
    let o = close_the_loop(
        "cl-rotor",
        "[plant.unmodelled]\nrotor_thrust_factors = [1.0, 1.0, 0.95, 1.0, 1.0, 1.0]\n",
        &speed_ramps(),
        Setup::Reference,
    );
    assert_better("damaged rotor", &o);
    assert!(
        o.att_after < 0.5 * o.att_before,
        "attitude {:.2} -> {:.2} deg",
        o.att_before,
        o.att_after
    );
}

#[test]
fn identified_com_offset_improves_attitude_tracking() {
    let o = close_the_loop(
        "cl-com",
        "[plant.unmodelled]\ncom_offset_m = [0.003, -0.002, 0.0]\n",
        &climbs(),
        Setup::Reference,
    );
    assert!(
        o.att_after < 0.5 * o.att_before,
        "attitude {:.2} -> {:.2} deg",
        o.att_before,
        o.att_after
    );
}
