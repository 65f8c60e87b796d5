//! Mission items as the autopilot executes them: thesis frames and SI units only (the link
//! converts MAVLink items into these).

use crate::model::Vec3;

/// What one mission item asks for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Action {
    /// Fly to `p` (W, m), stop, hold `hold_s`, accept within `acceptance_m`; `yaw` about W z (rad)
    /// or keep the current heading.
    Waypoint {
        p: Vec3,
        hold_s: f64,
        acceptance_m: f64,
        yaw: Option<f64>,
    },
    /// Climb vertically to height `z` (W, m).
    Takeoff { z: f64, yaw: Option<f64> },
    /// Land at (x, y) (W, m), or where the vehicle is.
    Land {
        xy: Option<(f64, f64)>,
        yaw: Option<f64>,
    },
    /// Return to launch: climb, fly home, land.
    ReturnToLaunch,
    /// Fly to `p` (or stay) and loiter `seconds`.
    LoiterTime { p: Option<Vec3>, seconds: f64 },
    /// Wait `seconds` where the vehicle is.
    Delay { seconds: f64 },
    /// Horizontal speed for the following legs, m/s.
    ChangeSpeed { speed: f64 },
    /// Accepted and skipped (camera, gimbal and similar payload items).
    Skip,
}

impl Action {
    /// True for items that move the vehicle (MAVLink NAV_* commands).
    pub fn is_nav(&self) -> bool {
        matches!(
            self,
            Action::Waypoint { .. }
                | Action::Takeoff { .. }
                | Action::Land { .. }
                | Action::ReturnToLaunch
                | Action::LoiterTime { .. }
                | Action::Delay { .. }
        )
    }
}

/// Where a mission stands (MISSION_CURRENT.mission_state).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MissionState {
    NoMission,
    NotStarted,
    Active,
    Paused,
    Complete,
}

/// Progress within the current item.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ItemPhase {
    /// Not started yet.
    Pending,
    /// Moving (plan running) or waiting for touchdown.
    Moving,
    /// Holding until this sim time (s).
    Holding { until: f64 },
}
