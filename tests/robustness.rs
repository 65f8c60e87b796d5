//! Off-nominal starts: rank loss of the allocation and non-finite input never give NaN or a panic.

mod common;

use common::thesis_config;
use nalgebra::UnitQuaternion;
use tiltsim::control::{Pose, Trajectory};
use tiltsim::model::Vec3;
use tiltsim::physics::PlantState;
use tiltsim::sim::{Phase, SimVehicle};
use tiltsim::time::SimTime;

fn state(omega_sq: [f64; 6]) -> PlantState {
    PlantState {
        p_w: Vec3::new(0.0, 0.0, 10.0),
        v_w: Vec3::zeros(),
        q_wb: UnitQuaternion::identity(),
        omega_b: Vec3::zeros(),
        omega_sq,
        alpha: [0.0; 6],
        landed: false,
    }
}

#[test]
fn a_rotor_near_standstill_is_spun_back_up_and_the_vehicle_recovers() {
    // Rotor 1 at Omega = 4 < Omega_min = 9: its tilt column of A vanishes (rank loss). The
    // barrier of eq. 4.15 drives it back up; the vehicle must recover without NaN.
    let config = thesis_config();
    let mut v = SimVehicle::flying_from(
        &config,
        state([4.0, 3270.0, 3270.0, 3270.0, 3270.0, 3270.0]),
    )
    .unwrap();
    let hold = Pose::level(Vec3::new(0.0, 0.0, 10.0), 0.0);
    v.set_trajectory(Trajectory::hold(hold)).unwrap();
    v.run_until(SimTime::from_secs_f64(15.0));
    let t = v.telemetry();
    assert_eq!(v.phase(), Phase::Flying);
    assert!(
        t.rotor_speed_rad_s
            .iter()
            .all(|w| w.is_finite() && w * w > 9.0),
        "{:?}",
        t.rotor_speed_rad_s
    );
    assert!((t.p_w - hold.p).norm() < 0.05, "recovered to {:?}", t.p_w);
}

#[test]
fn a_non_finite_trajectory_is_refused_and_the_vehicle_keeps_holding() {
    let config = thesis_config();
    let start = Pose::level(Vec3::new(0.0, 0.0, 5.0), 0.0);
    let mut v = SimVehicle::hovering(&config, start).unwrap();
    let bad = Pose::level(Vec3::new(f64::NAN, 0.0, 5.0), 0.0);
    let err = v
        .set_trajectory(Trajectory::through(0.0, start, &[(bad, 1.0)]))
        .unwrap_err();
    assert!(err.to_string().contains("not finite"), "{err}");
    let err = v
        .set_trajectory(Trajectory::through(0.0, start, &[(start, -1.0)]))
        .unwrap_err();
    assert!(err.to_string().contains("negative"), "{err}");
    v.run_until(SimTime::from_secs_f64(1.0));
    assert_eq!(v.phase(), Phase::Flying);
    assert!((v.telemetry().p_w - start.p).norm() < 1e-9);
}

fn hover_with_fault(fault: tiltsim::sim::fault::Fault) -> (SimVehicle, f64) {
    let config = thesis_config();
    let hold = Pose::level(Vec3::new(0.0, 0.0, 10.0), 0.0);
    let mut v = SimVehicle::hovering(&config, hold).unwrap();
    v.run_until(SimTime::from_secs_f64(1.0));
    v.inject_fault(fault);
    let mut max_err: f64 = 0.0;
    for k in 1..=150 {
        v.run_until(SimTime::from_secs_f64(1.0 + 0.1 * k as f64));
        max_err = max_err.max((v.telemetry().p_w - hold.p).norm());
    }
    (v, max_err)
}

#[test]
fn the_vehicle_keeps_flying_on_five_rotors() {
    use tiltsim::sim::fault::Fault;
    let (v, max_err) = hover_with_fault(Fault::RotorFailure { rotor: 2 });
    let t = v.telemetry();
    eprintln!(
        "rotor failure: max error {max_err:.3} m, final {:?}, alpha {:?}",
        t.p_w, t.alpha
    );
    assert_eq!(v.phase(), Phase::Flying);
    assert!(t.rotor_speed_rad_s[2] == 0.0, "the failed rotor is stopped");
    assert!(max_err < 0.1, "max error {max_err} m");
    assert!(
        (t.p_w - Vec3::new(0.0, 0.0, 10.0)).norm() < 0.02,
        "settles back at {:?}",
        t.p_w
    );
}

#[test]
fn the_vehicle_keeps_flying_with_a_tilt_servo_stuck_at_ten_degrees() {
    use tiltsim::sim::fault::Fault;
    let (v, max_err) = hover_with_fault(Fault::TiltStuck {
        rotor: 0,
        angle_rad: Some(10f64.to_radians()),
    });
    let t = v.telemetry();
    eprintln!(
        "stuck tilt: max error {max_err:.3} m, final {:?}, alpha {:?}",
        t.p_w, t.alpha
    );
    assert!(
        (t.alpha[0] - 10f64.to_radians()).abs() < 1e-12,
        "the servo stays stuck"
    );
    assert!(max_err < 0.1, "max error {max_err} m");
    assert!(
        (t.p_w - Vec3::new(0.0, 0.0, 10.0)).norm() < 0.02,
        "settles back at {:?}",
        t.p_w
    );
}

#[test]
fn a_state_that_overflows_stops_the_vehicle_and_telemetry_stays_finite() {
    // An absurd spin rate overflows the gyroscopic term within one step.
    let config = thesis_config();
    let mut s = state([3270.0; 6]);
    s.omega_b = Vec3::new(1e200, -1e200, 1e200);
    let mut v = SimVehicle::flying_from(&config, s).unwrap();
    v.step();
    assert_eq!(v.phase(), Phase::Fault);
    let t = v.telemetry();
    let numbers = t
        .p_w
        .iter()
        .chain(t.v_w.iter())
        .chain(t.a_w.iter())
        .chain(t.rotor_speed_rad_s.iter())
        .chain(t.alpha.iter());
    assert!(numbers.copied().all(f64::is_finite), "{t:?}");
    assert!(t.energy_j.is_finite() && t.power_w.is_finite());
    for _ in 0..100 {
        v.step(); // stays stopped, no panic
    }
    assert_eq!(v.phase(), Phase::Fault);
}
