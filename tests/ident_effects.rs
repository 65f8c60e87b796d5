//! Identification on flights with undeclared effects: for each truth-only effect, a seeded flight
//! with sensor noise and a trajectory that excites it; `identify` is not told what is there and
//! must name the effect, recover its parameter within 20 % and cut the held-out RMSE by half.

mod common;

use common::ident::*;
use tiltsim::config::Setup;

const TOL: f64 = 0.2;

fn run_case(
    name: &str,
    overlay: &str,
    mission: &tiltsim::sim::scenario::Mission,
) -> tiltsim::ident::report::Report {
    let config = truth(overlay);
    let log = fly_log(&config, mission, Setup::Reference);
    let r = identify(name, &[log], &config);
    show(&r);
    r
}

#[test]
fn body_drag() {
    let r = run_case(
        "body_drag",
        "[plant.unmodelled]\nbody_drag_coefficient = 0.08\n",
        &speed_ramps(),
    );
    let e = effect(&r, "body_drag", None);
    assert_close(
        "body drag coefficient",
        e.parameters["coefficient"],
        0.08,
        TOL,
    );
    assert_eq!(r.effects.len(), 1, "{:?}", r.effects);
    assert_reduces(&r, 50.0);
}

#[test]
fn rotor_drag() {
    let r = run_case(
        "rotor_drag",
        "[plant.unmodelled]\nrotor_drag_coefficient = 0.0015\n",
        &speed_ramps(),
    );
    let e = effect(&r, "rotor_drag", None);
    assert_close(
        "rotor drag coefficient",
        e.parameters["coefficient"],
        0.0015,
        TOL,
    );
    assert_reduces(&r, 50.0);
}

#[test]
fn wind_through_body_drag() {
    let r = run_case(
        "wind",
        "[plant.unmodelled]\nbody_drag_coefficient = 0.1\nwind_w_m_s = [2.0, -1.5, 0.0]\n",
        &speed_ramps(),
    );
    let e = effect(&r, "wind", None);
    assert_close("wind north", e.parameters["north_m_s"], 2.0, TOL);
    assert_close("wind west", e.parameters["west_m_s"], -1.5, TOL);
    assert_close(
        "body drag",
        effect(&r, "body_drag", None).parameters["coefficient"],
        0.1,
        TOL,
    );
    assert_reduces(&r, 50.0);
}

#[test]
fn inflow_in_climb_and_descent() {
    let r = run_case(
        "inflow",
        "[plant.unmodelled]\ninflow_coefficient = 0.003\n",
        &climbs(),
    );
    let e = effect(&r, "inflow", None);
    assert_close(
        "inflow coefficient",
        e.parameters["coefficient"],
        0.003,
        TOL,
    );
    assert_reduces(&r, 50.0);
}

#[test]
fn cheeseman_bennett_ground_effect() {
    let r = run_case(
        "ground_cb",
        "[plant.unmodelled.ground_effect]\nlaw = \"cheeseman-bennett\"\nstrength = 1.0\n",
        &heights_over_ground(),
    );
    let e = effect(&r, "ground_effect_law", None);
    assert_close("strength", e.parameters["strength"], 1.0, TOL);
    assert_reduces(&r, 50.0);
}

#[test]
fn sanchez_cuevas_ground_effect() {
    let r = run_case(
        "ground_sc",
        "[plant.unmodelled.ground_effect]\nlaw = \"sanchez-cuevas\"\nbody_lift = 2.0\n",
        &heights_over_ground(),
    );
    let e = effect(&r, "ground_effect_law", None);
    assert_eq!(e.form.as_deref(), Some("sanchez-cuevas"));
    assert_close("body lift", e.parameters["body_lift"], 2.0, TOL);
    assert_reduces(&r, 50.0);
}

#[test]
fn ceiling_effect() {
    let r = run_case(
        "ceiling",
        "[plant.unmodelled.ceiling]\nheight_m = 3.0\nstrength = 1.0\n",
        &heights_under(3.0),
    );
    let e = effect(&r, "ceiling_effect", None);
    assert_close("ceiling height", e.parameters["height_m"], 3.0, TOL);
    assert_close("strength", e.parameters["strength"], 1.0, TOL);
    assert_reduces(&r, 50.0);
}

#[test]
fn thrust_coefficient_error() {
    let r = run_case(
        "cf",
        "[plant.unmodelled]\nthrust_coefficient_factor = 0.9\n",
        &everything(),
    );
    let e = effect(&r, "thrust_coefficient", None);
    assert_close("c_f error", e.parameters["factor"] - 1.0, -0.1, TOL);
    assert_reduces(&r, 50.0);
}

#[test]
fn mass_error() {
    let r = run_case(
        "mass",
        "[plant.unmodelled]\nmass_factor = 1.1\n",
        &everything(),
    );
    let e = effect(&r, "mass", None);
    assert_close("mass error", e.parameters["mass_kg"] - 2.0, 0.2, TOL);
    assert_reduces(&r, 50.0);
}

#[test]
fn one_damaged_rotor() {
    let r = run_case(
        "rotor_loss",
        "[plant.unmodelled]\nrotor_thrust_factors = [1.0, 1.0, 0.95, 1.0, 1.0, 1.0]\n",
        &speed_ramps(),
    );
    let e = effect(&r, "rotor_thrust_loss", Some(3));
    assert_close(
        "thrust loss",
        1.0 - e.parameters["thrust_factor"],
        0.05,
        TOL,
    );
    assert_reduces(&r, 50.0);
}

#[test]
fn com_offset() {
    // 3 mm of offset is 0.06 N m at hover: the thesis controller (model-based acceleration
    // feedback, no integrator) then holds ~9 deg of attitude error, more would upset it
    let r = run_case(
        "com",
        "[plant.unmodelled]\ncom_offset_m = [0.003, -0.002, 0.0]\n",
        &climbs(),
    );
    let e = effect(&r, "com_offset", None);
    assert_close("CoM x", e.parameters["x_m"], 0.003, TOL);
    assert_close("CoM y", e.parameters["y_m"], -0.002, TOL);
    assert_reduces(&r, 50.0);
}

#[test]
fn motor_lag() {
    let r = run_case(
        "motor_lag",
        "[plant.unmodelled.motor]\ntime_constant_s = 0.04\n",
        &tilt_changes(),
    );
    let e = effect(&r, "motor_lag", None);
    assert_close(
        "motor time constant",
        e.parameters["time_constant_s"],
        0.04,
        TOL,
    );
    assert_reduces(&r, 50.0);
}

#[test]
fn tilt_servo_lag() {
    let r = run_case(
        "tilt_lag",
        "[plant.unmodelled.tilt_servo]\nrotor = 2\ntime_constant_s = 0.06\n",
        &tilt_changes(),
    );
    let e = effect(&r, "tilt_lag", Some(2));
    assert_close(
        "servo time constant",
        e.parameters["time_constant_s"],
        0.06,
        TOL,
    );
    assert_reduces(&r, 50.0);
}

#[test]
fn tilt_servo_rate_limit() {
    let r = run_case(
        "tilt_rate",
        "[plant.unmodelled.tilt_servo]\nrotor = 5\nrate_limit_rad_s = 3.0\n",
        &tilt_changes(),
    );
    let e = effect(&r, "tilt_lag", Some(5));
    assert_close(
        "servo rate limit",
        e.parameters["rate_limit_rad_s"],
        3.0,
        TOL,
    );
    assert_reduces(&r, 50.0);
}

#[test]
fn tilt_servo_backlash() {
    let r = run_case(
        "tilt_backlash",
        "[plant.unmodelled.tilt_servo]\nrotor = 4\nbacklash_rad = 0.05\n",
        &tilt_changes(),
    );
    let e = effect(&r, "tilt_backlash", Some(4));
    assert_close("backlash width", e.parameters["width_rad"], 0.05, TOL);
    assert_reduces(&r, 50.0);
}

#[test]
fn tilt_servo_bias() {
    let r = run_case(
        "tilt_bias",
        "[plant.unmodelled.tilt_servo]\nrotor = 1\nbias_rad = 0.05\n",
        &speed_ramps(),
    );
    let e = effect(&r, "tilt_bias", Some(1));
    assert_close("tilt bias", e.parameters["bias_rad"], 0.05, TOL);
    assert_reduces(&r, 50.0);
}

#[test]
fn voltage_sag() {
    // 0.01 V/J at 14.8 V: thrust falls as (1 - 0.01 E / 14.8)^2 with E the energy drawn
    let r = run_case(
        "sag",
        "[plant.unmodelled.battery]\nsag_v_per_j = 0.01\nnominal_voltage_v = 14.8\n",
        &everything(),
    );
    let e = effect(&r, "voltage_sag", None);
    assert_close(
        "relative sag per joule",
        e.parameters["relative_sag_per_j"],
        0.01 / 14.8,
        TOL,
    );
    assert_reduces(&r, 50.0);
}

#[test]
fn accelerometer_bias() {
    let r = run_case(
        "accel_bias",
        "[plant.unmodelled.imu]\naccel_bias_m_s2 = [0.15, -0.1, 0.2]\n",
        &speed_ramps(),
    );
    let e = effect(&r, "accel_bias", None);
    assert_close("bias x", e.parameters["bias_x_m_s2"], 0.15, TOL);
    assert_close("bias y", e.parameters["bias_y_m_s2"], -0.1, TOL);
    assert_close("bias z", e.parameters["bias_z_m_s2"], 0.2, TOL);
    assert_reduces(&r, 50.0);
}
