//! Identification on a second vehicle: a plain quadrotor X (config/quad-x.toml, fixed rotors, no
//! tilt columns), from synthetic logs with rotor speeds or normalised commands.

mod common;

use common::ident::{assert_close, assert_reduces, effect, show, temp_dir};
use common::quad::{Actuators, QuadTruth, quad_log};
use tiltsim::config::{VehicleConfig, load};
use tiltsim::ident::{IdentifyOptions, run};

fn quad() -> VehicleConfig {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("config/quad-x.toml");
    load(&[&path]).expect("quad-x.toml is valid").vehicle
}

fn noisy(seed: u64) -> QuadTruth {
    QuadTruth {
        accel_noise: 0.05,
        gyro_noise: 0.005,
        seed,
        ..QuadTruth::default()
    }
}

#[test]
fn quadrotor_rotor_drag_from_motor_commands() {
    let v = quad();
    let truth = QuadTruth {
        rotor_drag: 4e-4,
        ..noisy(3)
    };
    let log = quad_log(&v, &truth, 60.0, 100.0, Actuators::Command);
    let r = run(
        &[log],
        &v,
        &IdentifyOptions::default(),
        &temp_dir("quad-drag"),
    )
    .unwrap()
    .report;
    show(&r);
    assert_eq!(r.vehicle_rotors, 4);
    let e = effect(&r, "rotor_drag", None);
    assert_close("rotor drag", e.parameters["coefficient"], 4e-4, 0.2);
    assert_eq!(r.effects.len(), 1, "{:?}", r.effects);
    assert_reduces(&r, 50.0);
}

#[test]
fn quadrotor_accelerometer_bias_from_rotor_speeds() {
    let v = quad();
    let truth = QuadTruth {
        accel_bias: [0.1, -0.2, 0.15],
        ..noisy(4)
    };
    let log = quad_log(&v, &truth, 60.0, 100.0, Actuators::RotorSpeed);
    let r = run(
        &[log],
        &v,
        &IdentifyOptions::default(),
        &temp_dir("quad-bias"),
    )
    .unwrap()
    .report;
    show(&r);
    let e = effect(&r, "accel_bias", None);
    assert_close("bias x", e.parameters["bias_x_m_s2"], 0.1, 0.2);
    assert_close("bias y", e.parameters["bias_y_m_s2"], -0.2, 0.2);
    assert_close("bias z", e.parameters["bias_z_m_s2"], 0.15, 0.2);
    assert_reduces(&r, 50.0);
}

#[test]
fn quadrotor_without_extra_effect_reports_none() {
    let v = quad();
    let log = quad_log(&v, &noisy(5), 60.0, 100.0, Actuators::RotorSpeed);
    let r = run(
        &[log],
        &v,
        &IdentifyOptions::default(),
        &temp_dir("quad-none"),
    )
    .unwrap()
    .report;
    show(&r);
    assert!(r.effects.is_empty(), "{:?}", r.effects);
    assert_eq!(r.conclusion, "no unmodelled effect found");
}

#[test]
fn an_effect_outside_the_library_is_not_given_a_wrong_name() {
    // translational lift (body-z force growing with horizontal speed squared) is in no list
    let v = quad();
    let truth = QuadTruth {
        translational_lift: 0.06,
        ..noisy(6)
    };
    let log = quad_log(&v, &truth, 60.0, 100.0, Actuators::RotorSpeed);
    let r = run(
        &[log],
        &v,
        &IdentifyOptions::default(),
        &temp_dir("quad-lift"),
    )
    .unwrap()
    .report;
    show(&r);
    assert!(r.effects.is_empty(), "forced a label: {:?}", r.effects);
    let follows: Vec<&String> = r
        .unexplained
        .correlates_with
        .iter()
        .chain(&r.unexplained.generic_terms)
        .collect();
    assert!(
        follows.iter().any(|s| s.starts_with("fz ~ speed")),
        "the residual follows the speed on fz, the report says {follows:?}"
    );
}

#[test]
fn quadrotor_rotor_drag_from_thrust_columns_and_differentiated_velocity() {
    // no accelerometer: the specific force comes from d/dt of the logged velocity
    let v = quad();
    let truth = QuadTruth {
        rotor_drag: 4e-4,
        no_accelerometer: true,
        ..noisy(7)
    };
    let log = quad_log(&v, &truth, 60.0, 100.0, Actuators::Thrust);
    let r = run(
        &[log],
        &v,
        &IdentifyOptions::default(),
        &temp_dir("quad-vel"),
    )
    .unwrap()
    .report;
    show(&r);
    assert_eq!(
        r.logs[0].acceleration,
        tiltsim::ident::signals::AccelerationSource::DifferentiatedVelocity
    );
    assert_eq!(
        r.logs[0].actuators,
        tiltsim::ident::signals::ActuatorSource::Thrust
    );
    let e = effect(&r, "rotor_drag", None);
    assert_close("rotor drag", e.parameters["coefficient"], 4e-4, 0.2);
    assert_reduces(&r, 50.0);
}
