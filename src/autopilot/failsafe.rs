//! Every failsafe of the vehicle (PX4-like), decided here and nowhere else:
//! * battery: at BAT_LOW_THR of charge left, return to launch; at BAT_CRIT_THR, land where it
//!   is (COM_LOW_BAT_ACT = 3; 0 = warnings only). Levels only escalate, each is acted on once.
//! * GCS data link: after COM_DL_LOSS_T without a GCS HEARTBEAT (once one was seen), in MISSION
//!   or HOLD and flying, NAV_DLL_ACT holds, returns or lands; once per loss.
//! * hover: when the rotors left by a fault cannot carry the weight
//!   ([`SimVehicle::hover_margin`] < 1), say so once and land a flying vehicle.
//!
//! The decisions are pure (state + sim time in, an action out); [`Autopilot`] carries them out.

use super::{Autopilot, Event, FlightMode, Refusal};
use crate::config::params::ParamId::*;
use crate::config::params::ParamValues;
use crate::msg::Fault;
use crate::time::SimTime;
use crate::vehicle::SimVehicle;

/// The battery level, worst first reached.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Level {
    Ok,
    Low,
    Critical,
}

/// What the battery failsafe asks for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BatteryAction {
    Warn(Level),
    ReturnToLaunch,
    Land,
}

/// NAV_DLL_ACT: what to do when the GCS data link is lost.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DataLinkAction {
    /// 0: nothing.
    Off,
    /// 1: HOLD.
    Hold,
    /// 2: RTL.
    ReturnToLaunch,
    /// 3: LAND.
    Land,
}

impl DataLinkAction {
    /// From the NAV_DLL_ACT value (0..=3; anything above 3 lands, as PX4's last option).
    pub fn from_param(value: f64) -> DataLinkAction {
        match value as i64 {
            i64::MIN..=0 => DataLinkAction::Off,
            1 => DataLinkAction::Hold,
            2 => DataLinkAction::ReturnToLaunch,
            _ => DataLinkAction::Land,
        }
    }

    /// The NAV_DLL_ACT value, as the STATUSTEXT names it.
    pub fn param_value(self) -> u8 {
        match self {
            DataLinkAction::Off => 0,
            DataLinkAction::Hold => 1,
            DataLinkAction::ReturnToLaunch => 2,
            DataLinkAction::Land => 3,
        }
    }
}

/// Failsafe tunables (PX4 names in brackets).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FailsafeParams {
    /// Low battery threshold, fraction of the charge [BAT_LOW_THR].
    pub battery_low: f64,
    /// Critical battery threshold, fraction of the charge [BAT_CRIT_THR].
    pub battery_critical: f64,
    /// Act on the battery levels (RTL, then LAND), not only warn [COM_LOW_BAT_ACT != 0].
    pub battery_act: bool,
    /// GCS data link loss timeout, s [COM_DL_LOSS_T].
    pub data_link_loss_s: f64,
    /// [NAV_DLL_ACT]
    pub data_link_action: DataLinkAction,
}

impl Default for FailsafeParams {
    /// The defaults of the parameter table.
    fn default() -> Self {
        FailsafeParams::from_params(&ParamValues::default())
    }
}

impl FailsafeParams {
    /// The failsafes' part of a parameter table.
    pub fn from_params(p: &ParamValues) -> FailsafeParams {
        FailsafeParams {
            battery_low: p.get(BAT_LOW_THR),
            battery_critical: p.get(BAT_CRIT_THR),
            battery_act: p.get(COM_LOW_BAT_ACT) != 0.0,
            data_link_loss_s: p.get(COM_DL_LOSS_T),
            data_link_action: DataLinkAction::from_param(p.get(NAV_DLL_ACT)),
        }
    }
}

/// The memory of the failsafes: what was seen and what was already acted on.
#[derive(Clone, Debug, PartialEq)]
pub struct Failsafe {
    battery: Level,
    /// Sim time of the last GCS HEARTBEAT (None: none yet), and whether its loss was acted on.
    gcs_heartbeat_at: Option<SimTime>,
    gcs_loss_handled: bool,
    /// Whether "Cannot hover" went out (faults only accumulate, so once is enough).
    hover_loss_reported: bool,
}

impl Default for Failsafe {
    fn default() -> Self {
        Failsafe {
            battery: Level::Ok,
            gcs_heartbeat_at: None,
            gcs_loss_handled: false,
            hover_loss_reported: false,
        }
    }
}

impl Failsafe {
    pub fn battery_level(&self) -> Level {
        self.battery
    }

    /// `remaining` in [0, 1]; `flying` = armed and in the air. `Some` once per new level.
    pub fn battery(
        &mut self,
        remaining: f64,
        p: &FailsafeParams,
        flying: bool,
    ) -> Option<BatteryAction> {
        let now = if remaining <= p.battery_critical {
            Level::Critical
        } else if remaining <= p.battery_low {
            Level::Low
        } else {
            Level::Ok
        };
        if now <= self.battery {
            return None;
        }
        self.battery = now;
        Some(match now {
            _ if !p.battery_act || !flying => BatteryAction::Warn(now),
            Level::Critical => BatteryAction::Land,
            _ => BatteryAction::ReturnToLaunch,
        })
    }

    /// A GCS HEARTBEAT arrived at `now`.
    pub fn gcs_heartbeat(&mut self, now: SimTime) {
        self.gcs_heartbeat_at = Some(now);
        self.gcs_loss_handled = false;
    }

    /// The data-link-loss action due at `now` (once per loss), if any.
    pub fn data_link(
        &mut self,
        now: SimTime,
        p: &FailsafeParams,
        flying: bool,
        mode: FlightMode,
    ) -> Option<DataLinkAction> {
        let at = self.gcs_heartbeat_at?;
        let lost = now.saturating_sub(at).as_secs_f64() > p.data_link_loss_s;
        let in_scope = matches!(mode, FlightMode::Mission | FlightMode::Hold);
        if p.data_link_action == DataLinkAction::Off
            || !lost
            || self.gcs_loss_handled
            || !flying
            || !in_scope
        {
            return None;
        }
        self.gcs_loss_handled = true;
        Some(p.data_link_action)
    }

    /// True the first time the hover margin falls below 1.
    pub fn hover_lost(&mut self, hover_margin: f64) -> bool {
        if hover_margin >= 1.0 || self.hover_loss_reported {
            return false;
        }
        self.hover_loss_reported = true;
        true
    }
}

impl Autopilot {
    fn critical(&mut self, text: String) {
        self.events.push(Event::Critical(text));
    }

    fn flying(vehicle: &SimVehicle) -> bool {
        vehicle.is_armed() && Self::in_air(vehicle)
    }

    /// Before the tick's mode logic: the battery (`battery_remaining` in [0, 1], `None` when
    /// the run has no battery) and the GCS data link.
    pub fn check_failsafes(&mut self, vehicle: &mut SimVehicle, battery_remaining: Option<f64>) {
        if let Some(remaining) = battery_remaining {
            self.check_battery(vehicle, remaining);
        }
        self.check_data_link(vehicle);
    }

    fn check_battery(&mut self, vehicle: &mut SimVehicle, remaining: f64) {
        let params = self.params.failsafe;
        let Some(action) = self
            .failsafe
            .battery(remaining, &params, Self::flying(vehicle))
        else {
            return;
        };
        let pct = remaining * 100.0;
        // The text goes out before the mode change it causes.
        self.critical(match action {
            BatteryAction::Warn(Level::Critical) => format!("Critical battery {pct:.0}%"),
            BatteryAction::Warn(_) => format!("Low battery {pct:.0}%"),
            BatteryAction::ReturnToLaunch => format!("Low battery {pct:.0}%: returning to launch"),
            BatteryAction::Land => format!("Critical battery {pct:.0}%: landing"),
        });
        let r = match action {
            BatteryAction::Warn(_) => Ok(()),
            BatteryAction::ReturnToLaunch => self.return_to_launch(vehicle),
            BatteryAction::Land => self.land(None, None, vehicle),
        };
        if let Err(e) = r {
            tracing::warn!(?e, ?action, "battery failsafe action refused");
        }
    }

    fn check_data_link(&mut self, vehicle: &mut SimVehicle) {
        let params = self.params.failsafe;
        let Some(action) =
            self.failsafe
                .data_link(vehicle.time(), &params, Self::flying(vehicle), self.mode)
        else {
            return;
        };
        self.critical(format!(
            "GCS link lost: NAV_DLL_ACT {}",
            action.param_value()
        ));
        let r: Result<(), Refusal> = match action {
            DataLinkAction::Off => Ok(()),
            DataLinkAction::Hold => self.set_mode(FlightMode::Hold, vehicle),
            DataLinkAction::ReturnToLaunch => self.return_to_launch(vehicle),
            DataLinkAction::Land => self.land(None, None, vehicle),
        };
        if let Err(e) = r {
            tracing::warn!(?e, "data link loss action refused");
        }
    }

    /// An actuator fault has just struck `vehicle`: announce it, and if the rotors left cannot
    /// hover, say so once and put a flying vehicle into LAND (it comes down either way; LAND
    /// says so to the GCS and disarms on touchdown).
    pub fn on_fault(&mut self, fault: Fault, vehicle: &mut SimVehicle) {
        self.critical(format!("Fault: {fault}"));
        let margin = vehicle.hover_margin();
        if !self.failsafe.hover_lost(margin) {
            return;
        }
        let flying = vehicle.is_armed() && !vehicle.plant().state.landed;
        // STATUSTEXT holds 50 characters.
        self.critical(format!(
            "Cannot hover (thrust {:.0}% of weight){}",
            margin * 100.0,
            if flying { ": landing" } else { "" }
        ));
        if flying && let Err(e) = self.land(None, None, vehicle) {
            tracing::warn!(reason = e.reason(), "LAND after losing hover refused");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::autopilot::{AutopilotParams, VehicleCommand};
    use crate::config::default_config;
    use crate::control::Pose;
    use crate::model::Vec3;

    fn params() -> FailsafeParams {
        FailsafeParams::default()
    }

    #[test]
    fn battery_levels_escalate_once_and_only_act_in_flight() {
        let p = params();
        let mut f = Failsafe::default();
        assert_eq!(f.battery(0.5, &p, true), None);
        assert_eq!(
            f.battery(0.15, &p, true),
            Some(BatteryAction::ReturnToLaunch)
        );
        assert_eq!(f.battery(0.10, &p, true), None);
        assert_eq!(f.battery(0.5, &p, true), None, "no way back up");
        assert_eq!(f.battery(0.07, &p, true), Some(BatteryAction::Land));
        assert_eq!(f.battery(0.0, &p, true), None);
        assert_eq!(f.battery_level(), Level::Critical);

        let mut g = Failsafe::default();
        assert_eq!(
            g.battery(0.01, &p, false),
            Some(BatteryAction::Warn(Level::Critical))
        );
        let warn_only = FailsafeParams {
            battery_act: false,
            ..p
        };
        let mut h = Failsafe::default();
        assert_eq!(
            h.battery(0.1, &warn_only, true),
            Some(BatteryAction::Warn(Level::Low))
        );
    }

    #[test]
    fn data_link_loss_acts_once_per_loss_after_the_timeout() {
        let p = FailsafeParams {
            data_link_action: DataLinkAction::ReturnToLaunch,
            ..params()
        };
        let s = SimTime::from_secs_f64;
        let mut f = Failsafe::default();
        // GIVEN no GCS heartbeat ever: nothing to lose.
        assert_eq!(f.data_link(s(100.0), &p, true, FlightMode::Hold), None);
        // WHEN one arrives at 1 s, THEN the loss counts from there, strictly after 10 s.
        f.gcs_heartbeat(s(1.0));
        assert_eq!(f.data_link(s(11.0), &p, true, FlightMode::Hold), None);
        assert_eq!(f.data_link(s(11.5), &p, false, FlightMode::Hold), None);
        assert_eq!(f.data_link(s(11.5), &p, true, FlightMode::Offboard), None);
        assert_eq!(
            f.data_link(s(11.5), &p, true, FlightMode::Mission),
            Some(DataLinkAction::ReturnToLaunch)
        );
        assert_eq!(f.data_link(s(12.0), &p, true, FlightMode::Hold), None);
        // a new heartbeat re-arms it
        f.gcs_heartbeat(s(20.0));
        assert_eq!(
            f.data_link(s(30.1), &p, true, FlightMode::Hold),
            Some(DataLinkAction::ReturnToLaunch)
        );
        let off = params();
        let mut g = Failsafe::default();
        g.gcs_heartbeat(s(0.0));
        assert_eq!(g.data_link(s(60.0), &off, true, FlightMode::Hold), None);
        assert_eq!(DataLinkAction::from_param(3.0), DataLinkAction::Land);
        assert_eq!(DataLinkAction::from_param(1.0).param_value(), 1);
    }

    fn flying_at(z: f64, params: AutopilotParams) -> (SimVehicle, Autopilot) {
        let c = default_config().unwrap();
        let hold = Pose::level(Vec3::new(0.0, 0.0, z), 0.0);
        let v = SimVehicle::hovering(&c, hold).unwrap();
        let ap = Autopilot::new(&c, params, v.pose());
        (v, ap)
    }

    fn criticals(ap: &mut Autopilot) -> Vec<String> {
        ap.take_events()
            .into_iter()
            .filter_map(|e| match e {
                Event::Critical(t) => Some(t),
                _ => None,
            })
            .collect()
    }

    #[test]
    fn a_low_battery_in_flight_returns_then_lands() {
        let (mut v, mut ap) = flying_at(3.0, AutopilotParams::default());
        ap.check_failsafes(&mut v, Some(0.5));
        assert_eq!(criticals(&mut ap), Vec::<String>::new());
        ap.check_failsafes(&mut v, Some(0.149));
        assert_eq!(
            criticals(&mut ap),
            vec!["Low battery 15%: returning to launch".to_string()]
        );
        assert_eq!(ap.mode(), FlightMode::ReturnToLaunch);
        ap.check_failsafes(&mut v, Some(0.06));
        assert_eq!(
            criticals(&mut ap),
            vec!["Critical battery 6%: landing".to_string()]
        );
        assert_eq!(ap.mode(), FlightMode::Land);
        // no battery model: no battery failsafe
        let (mut v, mut ap) = flying_at(3.0, AutopilotParams::default());
        ap.check_failsafes(&mut v, None);
        assert!(criticals(&mut ap).is_empty());
    }

    #[test]
    fn a_lost_gcs_link_switches_hold_to_land_with_nav_dll_act_3() {
        let params = AutopilotParams {
            failsafe: FailsafeParams {
                data_link_action: DataLinkAction::Land,
                ..FailsafeParams::default()
            },
            ..AutopilotParams::default()
        };
        let (mut v, mut ap) = flying_at(3.0, params);
        assert_eq!(ap.handle(VehicleCommand::GcsHeartbeat, &mut v), Ok(()));
        while v.time() < SimTime::from_secs_f64(10.0) {
            ap.check_failsafes(&mut v, None);
            ap.update(&mut v);
            v.step();
        }
        assert_eq!(ap.mode(), FlightMode::Hold, "10 s is not yet a loss");
        assert!(criticals(&mut ap).is_empty());
        while v.time() < SimTime::from_secs_f64(10.01) {
            ap.check_failsafes(&mut v, None);
            ap.update(&mut v);
            v.step();
        }
        assert_eq!(ap.mode(), FlightMode::Land);
        assert_eq!(criticals(&mut ap), vec!["GCS link lost: NAV_DLL_ACT 3"]);
    }

    #[test]
    fn losing_hover_is_announced_once_and_lands_a_flying_vehicle() {
        let (mut v, mut ap) = flying_at(5.0, AutopilotParams::default());
        // Rotor 3 alone: 4 of 6 full thrusts balanced = 165 % of the weight, flies on.
        let rotor3 = Fault::RotorFailure { rotor: 2 };
        v.inject_fault(rotor3);
        ap.on_fault(rotor3, &mut v);
        assert_eq!(criticals(&mut ap), vec!["Fault: rotor 3 failed"]);
        assert_eq!(ap.mode(), FlightMode::Hold);
        // Rotor 4 next to it: only rotors 2 and 5 balance, 2 x 8.1 N = 83 % of 19.62 N.
        for f in [
            Fault::RotorFailure { rotor: 3 },
            Fault::TiltStuck {
                rotor: 0,
                angle_rad: None,
            },
        ] {
            v.inject_fault(f);
            ap.on_fault(f, &mut v);
        }
        assert_eq!(
            criticals(&mut ap),
            vec![
                "Fault: rotor 4 failed",
                "Cannot hover (thrust 83% of weight): landing",
                "Fault: tilt 1 stuck",
            ]
        );
        assert_eq!(ap.mode(), FlightMode::Land);
    }
}
