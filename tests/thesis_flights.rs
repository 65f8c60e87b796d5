//! Closed-loop flights of thesis section 5.2 in the three setups of chapter 5.

mod common;

use common::thesis_config;
use tiltsim::config::Setup;
use tiltsim::control::Pose;
use tiltsim::model::Vec3;
use tiltsim::sim::SimVehicle;
use tiltsim::sim::scenario::{Mission, RunSummary, fly};
use tiltsim::time::SimTime;

/// Stated tracking bounds for the thesis flights: the largest position error stays below 10 cm
/// in every setup; the RMS error below 1 cm for the reference and the aware controller, and below
/// 6 cm for the unaware one, which carries a steady offset of about 5 cm over the surface because
/// its model lacks the extra thrust (see docs/thesis-reproduction.md).
const MAX_BOUND_M: f64 = 0.10;

fn rms_bound_m(setup: Setup) -> f64 {
    match setup {
        Setup::Reference | Setup::ExtendedControl => 0.01,
        Setup::ExtendedModel => 0.06,
    }
}

fn run_all() -> Vec<RunSummary> {
    let config = thesis_config();
    let mut runs = Vec::new();
    for mission in Mission::builtin().unwrap() {
        for setup in Setup::ALL {
            runs.push(fly(&config, &mission, setup, None).unwrap().summary);
        }
    }
    tiltsim::sim::scenario::fill_energy_ratios(&mut runs);
    runs
}

#[test]
fn every_thesis_flight_reaches_its_end_point_within_the_tracking_bound() {
    let runs = run_all();
    assert_eq!(runs.len(), 9);
    for r in &runs {
        assert!(r.completed, "{} {}: numerical fault", r.flight, r.setup);
        // the aware controller and the reference must hold B within 5 cm and at rest
        if r.setup != Setup::ExtendedModel {
            assert!(
                r.reached_goal,
                "{} {} did not reach B: ends at {:?}",
                r.flight, r.setup, r.final_position_m
            );
        }
        assert!(
            r.rms_position_error_m < rms_bound_m(r.setup),
            "{} {}: RMS error {} m",
            r.flight,
            r.setup,
            r.rms_position_error_m
        );
        assert!(
            r.max_position_error_m < MAX_BOUND_M,
            "{} {}: max error {} m",
            r.flight,
            r.setup,
            r.max_position_error_m
        );
    }
}

#[test]
fn the_aware_controller_uses_less_energy_than_the_reference_in_every_flight() {
    let runs = run_all();
    for flight in ["flight1", "flight2", "flight3"] {
        let get = |s: Setup| {
            runs.iter()
                .find(|r| r.flight == flight && r.setup == s)
                .unwrap()
        };
        let (reference, aware) = (get(Setup::Reference), get(Setup::ExtendedControl));
        assert!(
            aware.energy_j < reference.energy_j,
            "{flight}: {} J vs reference {} J",
            aware.energy_j,
            reference.energy_j
        );
        // and it does not waste the extra thrust the way the unaware controller can
        assert!(
            aware.energy_j <= get(Setup::ExtendedModel).energy_j * 1.001,
            "{flight}"
        );
    }
    // Flight 1 hovers over the surface at z = r for 14 s of 20: lambda = 1.1 there, so the rotor
    // power can drop by up to 1 - 1.1^-1.5 = 13 %; at least half of that must show.
    let f1 = runs
        .iter()
        .find(|r| r.flight == "flight1" && r.setup == Setup::ExtendedControl)
        .unwrap();
    let ratio = f1.energy_ratio_to_reference.unwrap();
    assert!(
        ratio < 1.0 - 0.5 * (1.0 - 1.1f64.powf(-1.5)) * 14.0 / 20.0,
        "flight1 ratio {ratio}"
    );
}

#[test]
fn the_reference_hovers_at_omega_rest_with_zero_tilt() {
    // Hover far from any surface: Omega stays at m g / (n c_f) = 3270 and alpha at 0.
    let config = thesis_config();
    let mut v = SimVehicle::hovering(&config, Pose::level(Vec3::new(0.0, 0.0, 10.0), 0.3)).unwrap();
    v.run_until(SimTime::from_secs_f64(5.0));
    let t = v.telemetry();
    for w in t.rotor_speed_rad_s {
        assert!((w * w - 3270.0).abs() < 1e-6, "Omega = {}", w * w);
    }
    for a in t.alpha {
        assert!(a.abs() < 1e-9, "alpha = {a}");
    }
    assert!((t.p_w - Vec3::new(0.0, 0.0, 10.0)).norm() < 1e-9);
}

#[test]
fn the_aware_controller_lowers_omega_over_the_surface() {
    // At B of flight 1 the rotors hover at z = r: the aware controller must settle near
    // Omega_rest / lambda(0) = 3270 / 1.1 = 2973, clearly below the free resting speed.
    let config = thesis_config();
    let m = &Mission::builtin().unwrap()[0];
    let r = fly(&config, m, Setup::ExtendedControl, None)
        .unwrap()
        .summary;
    assert!(
        (r.final_mean_omega_sq - 3270.0 / 1.1).abs() < 15.0,
        "mean Omega {}",
        r.final_mean_omega_sq
    );
}

#[test]
fn two_runs_give_byte_identical_logs() {
    let config = thesis_config();
    let m = &Mission::builtin().unwrap()[1];
    let mut a = Vec::new();
    let mut b = Vec::new();
    fly(&config, m, Setup::ExtendedControl, Some(&mut a)).unwrap();
    fly(&config, m, Setup::ExtendedControl, Some(&mut b)).unwrap();
    assert!(a.len() > 100_000, "the log has content ({} bytes)", a.len());
    assert!(a == b, "logs differ");
}
