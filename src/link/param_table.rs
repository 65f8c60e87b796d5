//! The parameter table: every parameter the vehicle has, with type, default, range and meaning
//! (PX4 names where the clients use them, `TS_*` for the thesis controller). Dense and
//! constant: the same count and indices for the whole run (QGC needs that).

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Float,
    Int,
}

/// One parameter: name (<= 16 chars), type, default, range and meaning with unit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParamSpec {
    pub name: &'static str,
    pub kind: Kind,
    pub default: f64,
    pub min: f64,
    pub max: f64,
    pub doc: &'static str,
}

const fn f(name: &'static str, default: f64, min: f64, max: f64, doc: &'static str) -> ParamSpec {
    ParamSpec {
        name,
        kind: Kind::Float,
        default,
        min,
        max,
        doc,
    }
}
const fn i(name: &'static str, default: f64, min: f64, max: f64, doc: &'static str) -> ParamSpec {
    ParamSpec {
        name,
        kind: Kind::Int,
        default,
        min,
        max,
        doc,
    }
}

/// Thesis gains: K_p1..K_p3, K_w1..K_w3 per axis (eq. 4.11, 4.13). Defaults are overwritten from
/// the controller config at start.
pub const GAIN_NAMES: [[&str; 3]; 6] = [
    ["TS_KP1_X", "TS_KP1_Y", "TS_KP1_Z"],
    ["TS_KP2_X", "TS_KP2_Y", "TS_KP2_Z"],
    ["TS_KP3_X", "TS_KP3_Y", "TS_KP3_Z"],
    ["TS_KW1_X", "TS_KW1_Y", "TS_KW1_Z"],
    ["TS_KW2_X", "TS_KW2_Y", "TS_KW2_Z"],
    ["TS_KW3_X", "TS_KW3_Y", "TS_KW3_Z"],
];

const fn gain(name: &'static str) -> ParamSpec {
    f(
        name,
        1.0,
        0.01,
        10_000.0,
        "thesis controller gain (eq. 4.11/4.13), 1/s^k",
    )
}

/// The table. Order = index; never changes at run time.
pub const TABLE: &[ParamSpec] = &[
    f(
        "MIS_TAKEOFF_ALT",
        2.5,
        0.3,
        100.0,
        "takeoff height above home, m",
    ),
    f(
        "RTL_RETURN_ALT",
        5.0,
        0.0,
        150.0,
        "RTL return height above home, m",
    ),
    f(
        "MPC_XY_CRUISE",
        2.0,
        0.1,
        10.0,
        "horizontal cruise speed of missions and RTL, m/s",
    ),
    f(
        "MPC_XY_VEL_MAX",
        5.0,
        0.1,
        20.0,
        "largest horizontal speed, m/s (offboard smoothing limit)",
    ),
    f("MPC_Z_VEL_MAX_UP", 1.0, 0.1, 5.0, "climb speed, m/s"),
    f("MPC_Z_VEL_MAX_DN", 0.7, 0.1, 5.0, "descent speed, m/s"),
    f(
        "MPC_LAND_SPEED",
        0.5,
        0.1,
        2.0,
        "landing descent speed, m/s",
    ),
    f(
        "MPC_ACC_HOR",
        2.0,
        0.5,
        10.0,
        "acceleration limit of planned moves, m/s^2",
    ),
    f(
        "MPC_YAWRAUTO_MAX",
        45.0,
        5.0,
        360.0,
        "yaw rate in auto modes, deg/s",
    ),
    f(
        "NAV_ACC_RAD",
        0.5,
        0.05,
        200.0,
        "default waypoint acceptance radius, m",
    ),
    f(
        "COM_DISARM_LAND",
        2.0,
        -1.0,
        20.0,
        "auto-disarm after landing, s (<= 0: off)",
    ),
    f(
        "COM_DISARM_PRFLT",
        10.0,
        -1.0,
        30.0,
        "auto-disarm without takeoff, s (<= 0: off)",
    ),
    f(
        "COM_OF_LOSS_T",
        1.0,
        0.0,
        60.0,
        "offboard loss timeout before HOLD, s",
    ),
    f(
        "COM_DL_LOSS_T",
        10.0,
        5.0,
        300.0,
        "GCS data link loss timeout (no GCS HEARTBEAT), s",
    ),
    i(
        "NAV_DLL_ACT",
        0.0,
        0.0,
        3.0,
        "GCS link loss action in MISSION/HOLD: 0 off, 1 HOLD, 2 RTL, 3 LAND",
    ),
    f(
        "BAT1_CAPACITY",
        5000.0,
        0.001,
        100_000.0,
        "battery capacity, mAh (tiny values drain in seconds, for failsafe tests)",
    ),
    f("BAT1_V_CHARGED", 4.2, 3.0, 5.0, "cell voltage when full, V"),
    f("BAT1_V_EMPTY", 3.5, 2.5, 4.0, "cell voltage when empty, V"),
    f(
        "BAT1_R_INTERNAL",
        0.005,
        0.0,
        0.2,
        "internal resistance, Ohm",
    ),
    f(
        "BAT_LOW_THR",
        0.15,
        0.12,
        0.5,
        "low battery threshold (RTL with COM_LOW_BAT_ACT = 3), fraction",
    ),
    f(
        "BAT_CRIT_THR",
        0.07,
        0.05,
        0.5,
        "critical battery threshold (LAND with COM_LOW_BAT_ACT = 3), fraction",
    ),
    i(
        "COM_LOW_BAT_ACT",
        3.0,
        0.0,
        3.0,
        "low battery action: 0 warn only, 3 RTL at BAT_LOW_THR then LAND at BAT_CRIT_THR",
    ),
    i("BAT1_N_CELLS", 4.0, 1.0, 16.0, "cells in series"),
    i(
        "MAV_SYS_ID",
        1.0,
        1.0,
        250.0,
        "MAVLink system id; read only (link.system_id, --instance)",
    ),
    i(
        "MAV_TYPE",
        13.0,
        13.0,
        13.0,
        "MAV_TYPE_HEXAROTOR (read only)",
    ),
    i(
        "SYS_AUTOSTART",
        6001.0,
        6001.0,
        6001.0,
        "airframe: generic hexarotor x (read only)",
    ),
    i(
        "SYS_HITL",
        0.0,
        0.0,
        0.0,
        "hardware in the loop: off (read only)",
    ),
    i(
        "SYS_FAILURE_EN",
        0.0,
        0.0,
        1.0,
        "failure injection (MAV_CMD_INJECT_FAILURE): 0 refused, 1 allowed",
    ),
    f(
        "TS_OFF_W",
        3.0,
        0.5,
        10.0,
        "offboard setpoint smoothing bandwidth, rad/s",
    ),
    gain("TS_KP1_X"),
    gain("TS_KP1_Y"),
    gain("TS_KP1_Z"),
    gain("TS_KP2_X"),
    gain("TS_KP2_Y"),
    gain("TS_KP2_Z"),
    gain("TS_KP3_X"),
    gain("TS_KP3_Y"),
    gain("TS_KP3_Z"),
    gain("TS_KW1_X"),
    gain("TS_KW1_Y"),
    gain("TS_KW1_Z"),
    gain("TS_KW2_X"),
    gain("TS_KW2_Y"),
    gain("TS_KW2_Z"),
    gain("TS_KW3_X"),
    gain("TS_KW3_Y"),
    gain("TS_KW3_Z"),
    f(
        "TS_KH1",
        1.0,
        1e-6,
        1e6,
        "cost weight below Omega_rest (eq. 4.15)",
    ),
    f(
        "TS_KH2",
        1.0,
        1e-6,
        1e6,
        "cost weight above Omega_rest (eq. 4.15)",
    ),
    f(
        "TS_OMEGA_MIN",
        3.0,
        0.0,
        80.0,
        "w_min, rad/s (Omega_min = w_min^2)",
    ),
    f(
        "TS_KH_STEP",
        3.0,
        0.0,
        1e3,
        "k_H, null-space gradient step (eq. 4.19)",
    ),
];
