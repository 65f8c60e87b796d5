//! Low battery failsafe (PX4-like): at BAT_LOW_THR of charge left the vehicle returns to launch,
//! at BAT_CRIT_THR it lands where it is (COM_LOW_BAT_ACT = 3; 0 = warnings only). Levels only
//! escalate, each is acted on once.

/// The battery level, worst first reached.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Level {
    Ok,
    Low,
    Critical,
}

/// What the vehicle should do now.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Action {
    Warn(Level),
    ReturnToLaunch,
    Land,
}

#[derive(Clone, Debug)]
pub struct BatteryFailsafe {
    level: Level,
}

impl Default for BatteryFailsafe {
    fn default() -> Self {
        BatteryFailsafe { level: Level::Ok }
    }
}

impl BatteryFailsafe {
    pub fn level(&self) -> Level {
        self.level
    }

    /// `remaining` in [0, 1]; `act` = COM_LOW_BAT_ACT != 0; `flying` = armed and in the air.
    pub fn update(
        &mut self,
        remaining: f64,
        low_thr: f64,
        crit_thr: f64,
        act: bool,
        flying: bool,
    ) -> Option<Action> {
        let now = if remaining <= crit_thr {
            Level::Critical
        } else if remaining <= low_thr {
            Level::Low
        } else {
            Level::Ok
        };
        if now <= self.level {
            return None;
        }
        self.level = now;
        Some(match now {
            _ if !act || !flying => Action::Warn(now),
            Level::Critical => Action::Land,
            _ => Action::ReturnToLaunch,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn levels_escalate_once_and_only_act_in_flight() {
        let mut f = BatteryFailsafe::default();
        assert_eq!(f.update(0.5, 0.15, 0.07, true, true), None);
        assert_eq!(
            f.update(0.15, 0.15, 0.07, true, true),
            Some(Action::ReturnToLaunch)
        );
        assert_eq!(f.update(0.10, 0.15, 0.07, true, true), None);
        assert_eq!(
            f.update(0.5, 0.15, 0.07, true, true),
            None,
            "no way back up"
        );
        assert_eq!(f.update(0.07, 0.15, 0.07, true, true), Some(Action::Land));
        assert_eq!(f.update(0.0, 0.15, 0.07, true, true), None);
        assert_eq!(f.level(), Level::Critical);

        let mut g = BatteryFailsafe::default();
        assert_eq!(
            g.update(0.01, 0.15, 0.07, true, false),
            Some(Action::Warn(Level::Critical))
        );
        let mut h = BatteryFailsafe::default();
        assert_eq!(
            h.update(0.1, 0.15, 0.07, false, true),
            Some(Action::Warn(Level::Low))
        );
    }
}
