//! The parameter table and the PARAM_* protocol (spec sec. 8), sans-IO.
//!
//! Dense and constant: the same count and indices for the whole run (QGC needs that). PX4 names
//! where the clients use them, `TS_*` for the thesis controller. Integers travel bytewise (their
//! bits in the float field), as PX4 does. Out-of-range values are refused: the reply carries the
//! unchanged value, so a client sees its set did not take.

use mavlink::dialects::common::*;

use crate::autopilot::{AutopilotParams, Settings};
use crate::config::ControllerConfig;
use crate::config::link::BatteryConfig;

use crate::config::params::{GAINS, ParamValues};
pub use crate::config::params::{Kind, ParamId, ParamSpec, SetError, TABLE};

/// The live values of [`TABLE`], as the PARAM protocol sees them (by index).
#[derive(Clone, Debug, PartialEq)]
pub struct Params {
    values: ParamValues,
}

/// The index of the parameter called `name` (a PARAM_SET or PARAM_REQUEST_READ by name).
pub fn index_of(name: &str) -> Option<usize> {
    ParamId::from_name(name).map(ParamId::index)
}

impl Params {
    /// Defaults, with the controller gains and sysid taken from the running configuration.
    pub fn new(gains: &ControllerConfig, system_id: u8) -> Params {
        let mut values = ParamValues::default();
        let sets = [
            gains.k_p1, gains.k_p2, gains.k_p3, gains.k_w1, gains.k_w2, gains.k_w3,
        ];
        for (ids, row) in GAINS.iter().zip(sets) {
            for (id, v) in ids.iter().zip(row) {
                values.put(*id, v);
            }
        }
        values.put(ParamId::TS_KH1, gains.k_h1);
        values.put(ParamId::TS_KH2, gains.k_h2);
        values.put(ParamId::TS_OMEGA_MIN, gains.omega_min_rad_s);
        values.put(ParamId::TS_KH_STEP, gains.k_h_step);
        values.put(ParamId::MAV_SYS_ID, system_id as f64);
        Params { values }
    }

    pub fn get(&self, id: ParamId) -> f64 {
        self.values.get(id)
    }

    pub fn count(&self) -> usize {
        self.values.count()
    }

    /// Sets the value of index `index` after the checks of [`ParamValues::set`].
    pub fn set(&mut self, index: usize, value: f64) -> Result<(), SetError> {
        let id = ParamId::from_index(index).ok_or(SetError::Unknown)?;
        self.values.set(id, value)
    }

    /// The controller gains of this table over `base` (setup and feedback stay).
    pub fn controller(&self, base: &ControllerConfig) -> ControllerConfig {
        ControllerConfig {
            k_p1: self.values.vec3(&GAINS[0]),
            k_p2: self.values.vec3(&GAINS[1]),
            k_p3: self.values.vec3(&GAINS[2]),
            k_w1: self.values.vec3(&GAINS[3]),
            k_w2: self.values.vec3(&GAINS[4]),
            k_w3: self.values.vec3(&GAINS[5]),
            k_h1: self.get(ParamId::TS_KH1),
            k_h2: self.get(ParamId::TS_KH2),
            omega_min_rad_s: self.get(ParamId::TS_OMEGA_MIN),
            k_h_step: self.get(ParamId::TS_KH_STEP),
            ..base.clone()
        }
    }

    pub fn autopilot(&self) -> AutopilotParams {
        AutopilotParams::from_params(&self.values)
    }

    /// The battery pack of BAT1_* over `base` (its efficiency stays); the empty voltage is kept
    /// below the charged one.
    pub fn battery(&self, base: &BatteryConfig) -> BatteryConfig {
        BatteryConfig {
            cells: self.get(ParamId::BAT1_N_CELLS).max(1.0) as u64,
            capacity_mah: self.get(ParamId::BAT1_CAPACITY),
            cell_v_charged: self.get(ParamId::BAT1_V_CHARGED),
            cell_v_empty: self
                .get(ParamId::BAT1_V_EMPTY)
                .min(self.get(ParamId::BAT1_V_CHARGED) - 0.01),
            internal_resistance_ohm: self.get(ParamId::BAT1_R_INTERNAL),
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
        let v = self.values.get(spec.id);
        let (param_value, param_type) = match spec.kind {
            Kind::Float => (v as f32, MavParamType::MAV_PARAM_TYPE_REAL32),
            Kind::Int => (
                f32::from_bits(v as i32 as u32),
                MavParamType::MAV_PARAM_TYPE_INT32,
            ),
        };
        Some(MavMessage::PARAM_VALUE(PARAM_VALUE_DATA {
            param_value,
            param_count: self.values.count() as u16,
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
    fn gains_come_from_the_controller_config() {
        let p = params();
        assert_eq!(p.get(ParamId::TS_KP3_Z), 100.0);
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
        assert_eq!(p.get(ParamId::BAT1_N_CELLS), 6.0);
        assert_eq!(
            handle(
                &mut p,
                &set_msg("NO_SUCH", 1.0, MavParamType::MAV_PARAM_TYPE_REAL32),
                &mut changed
            ),
            ParamReply::None
        );
    }
}
