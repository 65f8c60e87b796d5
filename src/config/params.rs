//! The parameter table of the vehicle: every tunable a ground station can read and set, with its
//! type, default, range and meaning (PX4 names where the clients use them, `TS_*` for the
//! thesis controller), named by a [`ParamId`], so that a typo does not compile. The one source of
//! the defaults: the autopilot's, the failsafes' and the PARAM protocol's all come from here.
//! Dense and constant: the same count and indices for the whole run (QGC needs that).

/// How a parameter travels (PX4: INT32 bytewise in the float field, REAL32 as it is).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Float,
    Int,
}

/// One parameter: name (<= 16 chars), type, default, range and meaning with unit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParamSpec {
    pub id: ParamId,
    pub name: &'static str,
    pub kind: Kind,
    pub default: f64,
    pub min: f64,
    pub max: f64,
    pub doc: &'static str,
}

const GAIN_DOC: &str = "thesis controller gain (eq. 4.11/4.13), 1/s^k";

/// The table and its ids from one list, in the same order: `ParamId::X as usize` is the index.
macro_rules! table {
    ($($id:ident: $kind:ident, $default:expr, $min:expr, $max:expr, $doc:expr;)*) => {
        /// A parameter of [`TABLE`]; its PX4 name is its own.
        #[allow(non_camel_case_types)]
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
        pub enum ParamId {
            $($id),*
        }

        pub const TABLE: &[ParamSpec] = &[
            $(ParamSpec {
                id: ParamId::$id,
                name: stringify!($id),
                kind: Kind::$kind,
                default: $default,
                min: $min,
                max: $max,
                doc: $doc,
            }),*
        ];
    };
}

table! {
    MIS_TAKEOFF_ALT: Float, 2.5, 0.3, 100.0, "takeoff height above home, m";
    RTL_RETURN_ALT: Float, 5.0, 0.0, 150.0, "RTL return height above home, m";
    MPC_XY_CRUISE: Float, 2.0, 0.1, 10.0, "horizontal cruise speed of missions and RTL, m/s";
    MPC_XY_VEL_MAX: Float, 5.0, 0.1, 20.0, "largest horizontal speed, m/s (offboard smoothing limit)";
    MPC_Z_VEL_MAX_UP: Float, 1.0, 0.1, 5.0, "climb speed, m/s";
    MPC_Z_VEL_MAX_DN: Float, 0.7, 0.1, 5.0, "descent speed, m/s";
    MPC_LAND_SPEED: Float, 0.5, 0.1, 2.0, "landing descent speed, m/s";
    MPC_ACC_HOR: Float, 2.0, 0.5, 10.0, "acceleration limit of planned moves, m/s^2";
    MPC_YAWRAUTO_MAX: Float, 45.0, 5.0, 360.0, "yaw rate in auto modes, deg/s";
    NAV_ACC_RAD: Float, 0.5, 0.05, 200.0, "default waypoint acceptance radius, m";
    COM_DISARM_LAND: Float, 2.0, -1.0, 20.0, "auto-disarm after landing, s (<= 0: off)";
    COM_DISARM_PRFLT: Float, 10.0, -1.0, 30.0, "auto-disarm without takeoff, s (<= 0: off)";
    COM_OF_LOSS_T: Float, 1.0, 0.0, 60.0, "offboard loss timeout before HOLD, s";
    COM_DL_LOSS_T: Float, 10.0, 5.0, 300.0, "GCS data link loss timeout (no GCS HEARTBEAT), s";
    NAV_DLL_ACT: Int, 0.0, 0.0, 3.0, "GCS link loss action in MISSION/HOLD: 0 off, 1 HOLD, 2 RTL, 3 LAND";
    BAT1_CAPACITY: Float, 5000.0, 0.001, 100_000.0, "battery capacity, mAh (tiny values drain in seconds, for failsafe tests)";
    BAT1_V_CHARGED: Float, 4.2, 3.0, 5.0, "cell voltage when full, V";
    BAT1_V_EMPTY: Float, 3.5, 2.5, 4.0, "cell voltage when empty, V";
    BAT1_R_INTERNAL: Float, 0.005, 0.0, 0.2, "internal resistance, Ohm";
    BAT_LOW_THR: Float, 0.15, 0.12, 0.5, "low battery threshold (RTL with COM_LOW_BAT_ACT = 3), fraction";
    BAT_CRIT_THR: Float, 0.07, 0.05, 0.5, "critical battery threshold (LAND with COM_LOW_BAT_ACT = 3), fraction";
    COM_LOW_BAT_ACT: Int, 3.0, 0.0, 3.0, "low battery action: 0 warn only, 3 RTL at BAT_LOW_THR then LAND at BAT_CRIT_THR";
    BAT1_N_CELLS: Int, 4.0, 1.0, 16.0, "cells in series";
    MAV_SYS_ID: Int, 1.0, 1.0, 250.0, "MAVLink system id; read only (link.system_id, --instance)";
    MAV_TYPE: Int, 13.0, 13.0, 13.0, "MAV_TYPE_HEXAROTOR (read only)";
    SYS_AUTOSTART: Int, 6001.0, 6001.0, 6001.0, "airframe: generic hexarotor x (read only)";
    SYS_HITL: Int, 0.0, 0.0, 0.0, "hardware in the loop: off (read only)";
    SYS_FAILURE_EN: Int, 0.0, 0.0, 1.0, "failure injection (MAV_CMD_INJECT_FAILURE): 0 refused, 1 allowed";
    TS_OFF_W: Float, 3.0, 0.5, 10.0, "offboard setpoint smoothing bandwidth, rad/s";
    TS_KP1_X: Float, 1.0, 0.01, 10_000.0, GAIN_DOC;
    TS_KP1_Y: Float, 1.0, 0.01, 10_000.0, GAIN_DOC;
    TS_KP1_Z: Float, 1.0, 0.01, 10_000.0, GAIN_DOC;
    TS_KP2_X: Float, 1.0, 0.01, 10_000.0, GAIN_DOC;
    TS_KP2_Y: Float, 1.0, 0.01, 10_000.0, GAIN_DOC;
    TS_KP2_Z: Float, 1.0, 0.01, 10_000.0, GAIN_DOC;
    TS_KP3_X: Float, 1.0, 0.01, 10_000.0, GAIN_DOC;
    TS_KP3_Y: Float, 1.0, 0.01, 10_000.0, GAIN_DOC;
    TS_KP3_Z: Float, 1.0, 0.01, 10_000.0, GAIN_DOC;
    TS_KW1_X: Float, 1.0, 0.01, 10_000.0, GAIN_DOC;
    TS_KW1_Y: Float, 1.0, 0.01, 10_000.0, GAIN_DOC;
    TS_KW1_Z: Float, 1.0, 0.01, 10_000.0, GAIN_DOC;
    TS_KW2_X: Float, 1.0, 0.01, 10_000.0, GAIN_DOC;
    TS_KW2_Y: Float, 1.0, 0.01, 10_000.0, GAIN_DOC;
    TS_KW2_Z: Float, 1.0, 0.01, 10_000.0, GAIN_DOC;
    TS_KW3_X: Float, 1.0, 0.01, 10_000.0, GAIN_DOC;
    TS_KW3_Y: Float, 1.0, 0.01, 10_000.0, GAIN_DOC;
    TS_KW3_Z: Float, 1.0, 0.01, 10_000.0, GAIN_DOC;
    TS_KH1: Float, 1.0, 1e-6, 1e6, "cost weight below Omega_rest (eq. 4.15)";
    TS_KH2: Float, 1.0, 1e-6, 1e6, "cost weight above Omega_rest (eq. 4.15)";
    TS_OMEGA_MIN: Float, 3.0, 0.0, 80.0, "w_min, rad/s (Omega_min = w_min^2)";
    TS_KH_STEP: Float, 3.0, 0.0, 1e3, "k_H, null-space gradient step (eq. 4.19)";
}

use ParamId::*;

/// Thesis gains: K_p1..K_p3, K_w1..K_w3 per axis (eq. 4.11, 4.13). Their defaults are overwritten
/// from the controller config at start.
pub const GAINS: [[ParamId; 3]; 6] = [
    [TS_KP1_X, TS_KP1_Y, TS_KP1_Z],
    [TS_KP2_X, TS_KP2_Y, TS_KP2_Z],
    [TS_KP3_X, TS_KP3_Y, TS_KP3_Z],
    [TS_KW1_X, TS_KW1_Y, TS_KW1_Z],
    [TS_KW2_X, TS_KW2_Y, TS_KW2_Z],
    [TS_KW3_X, TS_KW3_Y, TS_KW3_Z],
];

impl ParamId {
    pub fn spec(self) -> &'static ParamSpec {
        &TABLE[self as usize]
    }
    pub fn name(self) -> &'static str {
        self.spec().name
    }
    pub fn index(self) -> usize {
        self as usize
    }
    pub fn from_index(index: usize) -> Option<ParamId> {
        TABLE.get(index).map(|s| s.id)
    }
    /// The parameter called `name` (what a PARAM_SET names), if there is one.
    pub fn from_name(name: &str) -> Option<ParamId> {
        TABLE.iter().find(|s| s.name == name).map(|s| s.id)
    }
}

/// Why a value was refused.
#[derive(Clone, Debug, PartialEq)]
pub enum SetError {
    /// No parameter has that index.
    Unknown,
    OutOfRange {
        min: f64,
        max: f64,
    },
    NotFinite,
    Unstable(String),
}

/// The live values of [`TABLE`].
#[derive(Clone, Debug, PartialEq)]
pub struct ParamValues {
    values: Vec<f64>,
}

impl Default for ParamValues {
    /// Every parameter at its default.
    fn default() -> Self {
        ParamValues {
            values: TABLE.iter().map(|s| s.default).collect(),
        }
    }
}

impl ParamValues {
    pub fn get(&self, id: ParamId) -> f64 {
        self.values[id.index()]
    }

    /// Sets a value as it is (a start value from the configuration).
    pub fn put(&mut self, id: ParamId, v: f64) {
        self.values[id.index()] = v;
    }

    pub fn count(&self) -> usize {
        self.values.len()
    }

    /// Sets a value after checking range and, for gains, that the error dynamics stay Hurwitz.
    pub fn set(&mut self, id: ParamId, value: f64) -> Result<(), SetError> {
        let spec = id.spec();
        if !value.is_finite() {
            return Err(SetError::NotFinite);
        }
        // The system id comes from the configuration and is never persisted: refuse changes.
        if id == MAV_SYS_ID && value != self.get(id) {
            let v = self.get(id);
            return Err(SetError::OutOfRange { min: v, max: v });
        }
        let value = if spec.kind == Kind::Int {
            value.round()
        } else {
            value
        };
        if value < spec.min || value > spec.max {
            return Err(SetError::OutOfRange {
                min: spec.min,
                max: spec.max,
            });
        }
        let old = self.get(id);
        self.put(id, value);
        if let Some(problem) = self.unstable_gains() {
            self.put(id, old);
            return Err(SetError::Unstable(problem));
        }
        Ok(())
    }

    /// The three values of one gain row of [`GAINS`].
    pub fn vec3(&self, ids: &[ParamId; 3]) -> [f64; 3] {
        ids.map(|id| self.get(id))
    }

    fn unstable_gains(&self) -> Option<String> {
        for (group, k) in [("TS_KP", 0), ("TS_KW", 3)] {
            let (k1, k2, k3) = (
                self.vec3(&GAINS[k]),
                self.vec3(&GAINS[k + 1]),
                self.vec3(&GAINS[k + 2]),
            );
            if let Some(axis) = super::unstable_axes(k1, k2, k3).next() {
                return Some(format!(
                    "{group}1*{group}2 must exceed {group}3 on axis {axis}"
                ));
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_is_dense_unique_and_fits_param_ids() {
        for (i, a) in TABLE.iter().enumerate() {
            assert!(a.name.len() <= 16, "{}", a.name);
            assert!(a.min <= a.default && a.default <= a.max, "{}", a.name);
            assert_eq!(a.id.index(), i, "{}", a.name);
            assert_eq!(
                ParamId::from_name(a.name),
                Some(a.id),
                "duplicate {}",
                a.name
            );
        }
        assert_eq!(ParamId::from_name("NO_SUCH"), None);
        assert_eq!(ParamId::from_index(TABLE.len()), None);
    }

    #[test]
    fn sets_are_checked_for_range_integers_and_stable_gains() {
        let mut p = ParamValues::default();
        // all gains 1: k1 k2 = 1 is not > k3 = 1 (the defaults are overwritten at start)
        assert!(matches!(p.set(TS_KP1_X, 1.0), Err(SetError::Unstable(_))));
        for row in GAINS {
            for id in row {
                p.put(id, 2.0);
            }
        }
        assert_eq!(
            p.set(MIS_TAKEOFF_ALT, 1000.0),
            Err(SetError::OutOfRange {
                min: 0.3,
                max: 100.0
            })
        );
        assert_eq!(p.set(MIS_TAKEOFF_ALT, f64::NAN), Err(SetError::NotFinite));
        assert_eq!(p.set(BAT1_N_CELLS, 5.6), Ok(()));
        assert_eq!(p.get(BAT1_N_CELLS), 6.0);
        assert_eq!(
            p.set(MAV_SYS_ID, 2.0),
            Err(SetError::OutOfRange { min: 1.0, max: 1.0 })
        );
        assert_eq!(p.set(TS_KP3_Y, 3.9), Ok(()));
        assert!(matches!(p.set(TS_KP3_Y, 4.0), Err(SetError::Unstable(w)) if w.contains("axis 1")));
        assert_eq!(p.get(TS_KP3_Y), 3.9, "a refused set keeps the old value");
    }
}
