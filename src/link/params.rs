//! The parameter table and the PARAM_* protocol (spec sec. 8), sans-IO.
//!
//! Dense and constant: the same count and indices for the whole run (QGC needs that). PX4 names
//! where the clients use them, `TS_*` for the thesis controller. Integers travel bytewise (their
//! bits in the float field), as PX4 does. Out-of-range values are refused: the reply carries the
//! unchanged value, so a client sees its set did not take.

use mavlink::dialects::common::*;

use crate::autopilot::{AutopilotParams, DataLinkAction, FailsafeParams, Settings};
use crate::config::ControllerConfig;
use crate::config::link::BatteryConfig;

pub use super::param_table::{GAIN_NAMES, Kind, ParamSpec, TABLE};

/// The live values of [`TABLE`].
#[derive(Clone, Debug, PartialEq)]
pub struct Params {
    values: Vec<f64>,
}

/// Why a PARAM_SET was refused.
#[derive(Clone, Debug, PartialEq)]
pub enum SetError {
    Unknown,
    OutOfRange { min: f64, max: f64 },
    NotFinite,
    Unstable(String),
}

pub fn index_of(name: &str) -> Option<usize> {
    TABLE.iter().position(|p| p.name == name)
}

impl Params {
    /// Defaults, with the controller gains and sysid taken from the running configuration.
    pub fn new(gains: &ControllerConfig, system_id: u8) -> Params {
        let mut p = Params {
            values: TABLE.iter().map(|s| s.default).collect(),
        };
        let sets = [
            gains.k_p1, gains.k_p2, gains.k_p3, gains.k_w1, gains.k_w2, gains.k_w3,
        ];
        for (names, values) in GAIN_NAMES.iter().zip(sets) {
            for (name, v) in names.iter().zip(values) {
                p.put(name, v);
            }
        }
        p.put("TS_KH1", gains.k_h1);
        p.put("TS_KH2", gains.k_h2);
        p.put("TS_OMEGA_MIN", gains.omega_min_rad_s);
        p.put("TS_KH_STEP", gains.k_h_step);
        p.put("MAV_SYS_ID", system_id as f64);
        p
    }

    fn put(&mut self, name: &str, v: f64) {
        if let Some(i) = index_of(name) {
            self.values[i] = v;
        }
    }

    /// The value of a parameter of the table (0 for a name that is not in it).
    pub fn get(&self, name: &str) -> f64 {
        index_of(name).map_or(0.0, |i| self.values[i])
    }

    pub fn count(&self) -> usize {
        self.values.len()
    }

    /// Sets a value after checking range and, for gains, that the error dynamics stay Hurwitz.
    pub fn set(&mut self, index: usize, value: f64) -> Result<(), SetError> {
        let spec = TABLE.get(index).ok_or(SetError::Unknown)?;
        if !value.is_finite() {
            return Err(SetError::NotFinite);
        }
        // The system id comes from the configuration and is never persisted: refuse changes.
        if spec.name == "MAV_SYS_ID" && value != self.values[index] {
            let v = self.values[index];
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
        let old = self.values[index];
        self.values[index] = value;
        if let Some(problem) = self.unstable_gains() {
            self.values[index] = old;
            return Err(SetError::Unstable(problem));
        }
        Ok(())
    }

    fn vec3(&self, names: &[&str; 3]) -> [f64; 3] {
        [self.get(names[0]), self.get(names[1]), self.get(names[2])]
    }

    /// s^3 + k1 s^2 + k2 s + k3 is Hurwitz iff k1 k2 > k3 (all positive, checked by range).
    fn unstable_gains(&self) -> Option<String> {
        for (group, k) in [("TS_KP", 0), ("TS_KW", 3)] {
            let (k1, k2, k3) = (
                self.vec3(&GAIN_NAMES[k]),
                self.vec3(&GAIN_NAMES[k + 1]),
                self.vec3(&GAIN_NAMES[k + 2]),
            );
            for axis in 0..3 {
                if k1[axis] * k2[axis] <= k3[axis] {
                    return Some(format!(
                        "{group}1*{group}2 must exceed {group}3 on axis {axis}"
                    ));
                }
            }
        }
        None
    }

    /// The controller gains of this table over `base` (setup and feedback stay).
    pub fn controller(&self, base: &ControllerConfig) -> ControllerConfig {
        ControllerConfig {
            k_p1: self.vec3(&GAIN_NAMES[0]),
            k_p2: self.vec3(&GAIN_NAMES[1]),
            k_p3: self.vec3(&GAIN_NAMES[2]),
            k_w1: self.vec3(&GAIN_NAMES[3]),
            k_w2: self.vec3(&GAIN_NAMES[4]),
            k_w3: self.vec3(&GAIN_NAMES[5]),
            k_h1: self.get("TS_KH1"),
            k_h2: self.get("TS_KH2"),
            omega_min_rad_s: self.get("TS_OMEGA_MIN"),
            k_h_step: self.get("TS_KH_STEP"),
            ..base.clone()
        }
    }

    pub fn autopilot(&self) -> AutopilotParams {
        AutopilotParams {
            takeoff_alt_m: self.get("MIS_TAKEOFF_ALT"),
            rtl_return_alt_m: self.get("RTL_RETURN_ALT"),
            cruise_speed_m_s: self.get("MPC_XY_CRUISE"),
            max_speed_m_s: self.get("MPC_XY_VEL_MAX"),
            climb_speed_m_s: self.get("MPC_Z_VEL_MAX_UP"),
            descent_speed_m_s: self.get("MPC_Z_VEL_MAX_DN"),
            land_speed_m_s: self.get("MPC_LAND_SPEED"),
            accel_m_s2: self.get("MPC_ACC_HOR"),
            yaw_rate_rad_s: self.get("MPC_YAWRAUTO_MAX").to_radians(),
            acceptance_radius_m: self.get("NAV_ACC_RAD"),
            disarm_land_s: self.get("COM_DISARM_LAND"),
            disarm_preflight_s: self.get("COM_DISARM_PRFLT"),
            offboard_loss_s: self.get("COM_OF_LOSS_T"),
            offboard_bandwidth_rad_s: self.get("TS_OFF_W"),
            failsafe: FailsafeParams {
                battery_low: self.get("BAT_LOW_THR"),
                battery_critical: self.get("BAT_CRIT_THR"),
                battery_act: self.get("COM_LOW_BAT_ACT") != 0.0,
                data_link_loss_s: self.get("COM_DL_LOSS_T"),
                data_link_action: DataLinkAction::from_param(self.get("NAV_DLL_ACT")),
            },
        }
    }

    /// The battery pack of BAT1_* over `base` (its efficiency stays); the empty voltage is kept
    /// below the charged one.
    pub fn battery(&self, base: &BatteryConfig) -> BatteryConfig {
        BatteryConfig {
            cells: self.get("BAT1_N_CELLS").max(1.0) as u64,
            capacity_mah: self.get("BAT1_CAPACITY"),
            cell_v_charged: self.get("BAT1_V_CHARGED"),
            cell_v_empty: self
                .get("BAT1_V_EMPTY")
                .min(self.get("BAT1_V_CHARGED") - 0.01),
            internal_resistance_ohm: self.get("BAT1_R_INTERNAL"),
            efficiency: base.efficiency,
        }
    }

    /// Everything the table sets, typed, over the configuration it does not cover.
    pub fn settings(&self, controller: &ControllerConfig, battery: &BatteryConfig) -> Settings {
        Settings {
            autopilot: self.autopilot(),
            gains: self.controller(controller),
            battery: self.battery(battery),
        }
    }

    /// PARAM_VALUE for index `i` (bytewise for integers).
    pub fn value_message(&self, i: usize) -> Option<MavMessage> {
        let spec = TABLE.get(i)?;
        let v = self.values[i];
        let (param_value, param_type) = match spec.kind {
            Kind::Float => (v as f32, MavParamType::MAV_PARAM_TYPE_REAL32),
            Kind::Int => (
                f32::from_bits(v as i32 as u32),
                MavParamType::MAV_PARAM_TYPE_INT32,
            ),
        };
        Some(MavMessage::PARAM_VALUE(PARAM_VALUE_DATA {
            param_value,
            param_count: self.values.len() as u16,
            param_index: i as u16,
            param_id: spec.name.into(),
            param_type,
        }))
    }
}

/// The number a PARAM_SET carries: integer types bytewise, floats as they are.
pub fn decode_set_value(value: f32, param_type: MavParamType) -> f64 {
    match param_type {
        MavParamType::MAV_PARAM_TYPE_REAL32 | MavParamType::MAV_PARAM_TYPE_REAL64 => value as f64,
        MavParamType::MAV_PARAM_TYPE_UINT8 => (value.to_bits() & 0xFF) as f64,
        MavParamType::MAV_PARAM_TYPE_INT8 => (value.to_bits() as u8 as i8) as f64,
        MavParamType::MAV_PARAM_TYPE_UINT16 => (value.to_bits() & 0xFFFF) as f64,
        MavParamType::MAV_PARAM_TYPE_INT16 => (value.to_bits() as u16 as i16) as f64,
        MavParamType::MAV_PARAM_TYPE_UINT32 => value.to_bits() as f64,
        _ => value.to_bits() as i32 as f64,
    }
}

/// A param id as text (16 chars, NUL-padded, not always NUL-terminated).
pub fn id_str(id: &mavlink::types::CharArray<16>) -> String {
    let bytes: &[u8] = &id[..];
    let end = bytes.iter().position(|b| *b == 0).unwrap_or(bytes.len());
    String::from_utf8_lossy(&bytes[..end]).into_owned()
}

/// Replies of the PARAM protocol. Short-lived, so the large variant is not boxed.
#[derive(Debug, PartialEq)]
#[allow(clippy::large_enum_variant)]
pub enum ParamReply {
    /// To the asking link.
    ToSender(MavMessage),
    /// The whole list to the asking link, paced by the vehicle (a flood of requests must not
    /// turn into a flood of PARAM_VALUE).
    List,
    /// To every link (the echo of a set), plus an optional warning text.
    ToAll(MavMessage, Option<String>),
    None,
}

/// Handles PARAM_REQUEST_LIST / _READ / PARAM_SET. `changed` is set when a value changed.
pub fn handle(params: &mut Params, msg: &MavMessage, changed: &mut bool) -> ParamReply {
    match msg {
        MavMessage::PARAM_REQUEST_LIST(_) => ParamReply::List,
        MavMessage::PARAM_REQUEST_READ(r) => {
            let index = if r.param_index >= 0 {
                Some(r.param_index as usize)
            } else {
                index_of(&id_str(&r.param_id))
            };
            match index.and_then(|i| params.value_message(i)) {
                Some(m) => ParamReply::ToSender(m),
                None => {
                    tracing::debug!(
                        name = id_str(&r.param_id),
                        index = r.param_index,
                        "PARAM_REQUEST_READ for an unknown param"
                    );
                    ParamReply::None
                }
            }
        }
        MavMessage::PARAM_SET(s) => {
            let name = id_str(&s.param_id);
            let Some(index) = index_of(&name) else {
                tracing::debug!(name, "PARAM_SET for an unknown param");
                return ParamReply::None;
            };
            let value = decode_set_value(s.param_value, s.param_type);
            let warning = match params.set(index, value) {
                Ok(()) => {
                    *changed = true;
                    None
                }
                Err(e) => Some(format!("Param {name} = {value} refused: {e:?}")),
            };
            match params.value_message(index) {
                Some(m) => ParamReply::ToAll(m, warning),
                None => ParamReply::None,
            }
        }
        _ => ParamReply::None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::default_config;

    fn params() -> Params {
        Params::new(&default_config().unwrap().controller, 1)
    }

    fn set_msg(name: &str, value: f32, t: MavParamType) -> MavMessage {
        MavMessage::PARAM_SET(PARAM_SET_DATA {
            param_value: value,
            target_system: 1,
            target_component: 1,
            param_id: name.into(),
            param_type: t,
        })
    }

    #[test]
    fn table_is_dense_unique_and_fits_param_ids() {
        for (i, a) in TABLE.iter().enumerate() {
            assert!(a.name.len() <= 16, "{}", a.name);
            assert!(a.min <= a.default && a.default <= a.max, "{}", a.name);
            assert_eq!(index_of(a.name), Some(i), "duplicate {}", a.name);
        }
        let p = params();
        assert_eq!(p.get("TS_KP3_Z"), 100.0);
    }

    #[test]
    fn list_sends_every_index_with_a_constant_count() {
        let mut p = params();
        let list = MavMessage::PARAM_REQUEST_LIST(Default::default());
        assert_eq!(handle(&mut p, &list, &mut false), ParamReply::List);
        let all: Vec<MavMessage> = (0..p.count() + 1)
            .filter_map(|i| p.value_message(i))
            .collect();
        assert_eq!(all.len(), TABLE.len());
        for (i, m) in all.iter().enumerate() {
            let MavMessage::PARAM_VALUE(v) = m else {
                panic!()
            };
            assert_eq!(
                (v.param_index as usize, v.param_count as usize),
                (i, TABLE.len())
            );
        }
    }

    #[test]
    fn ints_are_bytewise_and_sets_echo_or_refuse() {
        let mut p = params();
        let read = MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
            param_index: -1,
            param_id: "MAV_TYPE".into(),
            ..Default::default()
        });
        let ParamReply::ToSender(v) = handle(&mut p, &read, &mut false) else {
            panic!()
        };
        let MavMessage::PARAM_VALUE(v) = &v else {
            panic!()
        };
        assert_eq!(v.param_value.to_bits(), 13);
        assert_eq!(v.param_type, MavParamType::MAV_PARAM_TYPE_INT32);

        let mut changed = false;
        let r = handle(
            &mut p,
            &set_msg("MIS_TAKEOFF_ALT", 4.0, MavParamType::MAV_PARAM_TYPE_REAL32),
            &mut changed,
        );
        assert!(
            changed
                && matches!(r, ParamReply::ToAll(MavMessage::PARAM_VALUE(ref v), None) if v.param_value == 4.0)
        );
        assert_eq!(p.autopilot().takeoff_alt_m, 4.0);

        let mut changed = false;
        let r = handle(
            &mut p,
            &set_msg(
                "MIS_TAKEOFF_ALT",
                1000.0,
                MavParamType::MAV_PARAM_TYPE_REAL32,
            ),
            &mut changed,
        );
        assert!(
            !changed
                && matches!(r, ParamReply::ToAll(MavMessage::PARAM_VALUE(ref v), Some(_)) if v.param_value == 4.0)
        );
        let r = handle(
            &mut p,
            &set_msg("TS_KP3_X", 5000.0, MavParamType::MAV_PARAM_TYPE_REAL32),
            &mut changed,
        );
        assert!(
            matches!(r, ParamReply::ToAll(_, Some(ref w)) if w.contains("Unstable")),
            "{r:?}"
        );
        let r = handle(
            &mut p,
            &set_msg(
                "BAT1_N_CELLS",
                f32::from_bits(6),
                MavParamType::MAV_PARAM_TYPE_INT32,
            ),
            &mut changed,
        );
        assert!(matches!(r, ParamReply::ToAll(_, None)));
        assert_eq!(p.get("BAT1_N_CELLS"), 6.0);
        assert_eq!(
            handle(
                &mut p,
                &set_msg("NO_SUCH", 1.0, MavParamType::MAV_PARAM_TYPE_REAL32),
                &mut changed
            ),
            ParamReply::None
        );
    }

    /// The autopilot's own defaults are the table's (until the table is the one source).
    #[test]
    fn the_table_defaults_are_the_autopilot_defaults() {
        let c = crate::config::default_config().unwrap();
        assert_eq!(
            Params::new(&c.controller, 1).autopilot(),
            AutopilotParams::default()
        );
    }
}
