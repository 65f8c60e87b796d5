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
    hover_with_faults(&[fault])
}

/// Hovers at 10 m, injects `faults` at t = 1 s, holds for 15 s; returns the vehicle and the
/// largest distance from the hover point.
fn hover_with_faults(faults: &[tiltsim::sim::fault::Fault]) -> (SimVehicle, f64) {
    let config = thesis_config();
    let hold = Pose::level(Vec3::new(0.0, 0.0, 10.0), 0.0);
    let mut v = SimVehicle::hovering(&config, hold).unwrap();
    v.run_until(SimTime::from_secs_f64(1.0));
    for f in faults {
        v.inject_fault(*f);
    }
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

/// Beyond one rotor, physics decides. Roll and pitch balance only through the vertical thrust
/// of the rotors left (tilting moves thrust sideways, which makes yaw). Failed 1 and 4
/// (opposite): the four others share m g at Omega = m g / (4 c_f) = 4905, w = 70.036 rad/s; their
/// drag torques cancel (spins -1, +1, +1, -1). Failed 1, 3 and 5: rotors 2, 4, 6 (all spin -1)
/// carry m g / 3 each and tilt so that L c_f Omega sin(alpha) = c_tau Omega cancels their drag:
/// sin(alpha) = c_tau / (L c_f) = 0.002, Omega = m g / (3 c_f cos(alpha)), w = 80.8703 rad/s.
/// Failed 3 and 4 (adjacent): only the pair at 60 and 240 deg can balance, and two rotors give at
/// most 2 c_f w_max^2 = 16.2 N < m g = 19.62 N, so no controller can hold it: it comes down.
#[test]
fn more_rotor_failures_fly_exactly_where_the_physics_allows() {
    use tiltsim::sim::fault::Fault;
    let failed = |rotors: &[usize]| {
        let faults: Vec<Fault> = rotors
            .iter()
            .map(|&rotor| Fault::RotorFailure { rotor })
            .collect();
        hover_with_faults(&faults)
    };
    let (m, g, c_f, c_tau, l): (f64, f64, f64, f64, f64) = (2.0, 9.81, 1e-3, 1e-6, 0.5);

    let margin = |rotors: &[usize]| {
        let mut v = SimVehicle::hovering(&thesis_config(), Pose::level(Vec3::z(), 0.0)).unwrap();
        for &rotor in rotors {
            v.inject_fault(Fault::RotorFailure { rotor });
        }
        v.hover_margin()
    };
    // Balanced thrust over weight, v_max = c_f w_max^2 = 8.1 N, m g = 19.62 N.
    let v_max = c_f * 90.0f64.powi(2);
    for (rotors, hand) in [
        (&[][..], 6.0 * v_max),
        (&[2][..], 4.0 * v_max),
        (&[0, 3][..], 4.0 * v_max),
        (&[0, 2, 4][..], 3.0 * v_max),
        (&[2, 3][..], 2.0 * v_max),
    ] {
        let got = margin(rotors);
        assert!((got - hand / (m * g)).abs() < 1e-9, "{rotors:?}: {got}");
    }

    let (v, max_err) = failed(&[0, 3]);
    let w = v.telemetry().rotor_speed_rad_s;
    let hand = (m * g / (4.0 * c_f)).sqrt();
    assert!(max_err < 0.1, "opposite pair: max error {max_err} m");
    for i in [1, 2, 4, 5] {
        assert!((w[i] - hand).abs() < 1e-3, "rotor {i}: {} vs {hand}", w[i]);
    }

    let (v, max_err) = failed(&[0, 2, 4]);
    let t = v.telemetry();
    let sin_a = c_tau / (l * c_f);
    let hand = (m * g / (3.0 * c_f * (1.0 - sin_a * sin_a).sqrt())).sqrt();
    assert!(max_err < 0.1, "alternate three: max error {max_err} m");
    for i in [1, 3, 5] {
        assert!(
            (t.rotor_speed_rad_s[i] - hand).abs() < 1e-3,
            "rotor {i}: {} vs {hand}",
            t.rotor_speed_rad_s[i]
        );
        assert!(
            (t.alpha[i].sin().abs() - sin_a).abs() < 1e-4,
            "tilt {}",
            t.alpha[i]
        );
    }

    let (v, _) = failed(&[2, 3]);
    assert!(2.0 * c_f * 90.0f64.powi(2) < m * g);
    assert!(
        v.telemetry().p_w.z < 1.0,
        "adjacent pair cannot hover: {:?}",
        v.telemetry().p_w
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
