//! The flight logic between a ground station and [`SimVehicle`]: PX4-like modes, arming,
//! takeoff, landing, RTL, missions and offboard setpoints.
//!
//! Sans-IO and driven by sim time: requests come in as [`VehicleCommand`]s (thesis frames, SI
//! units), [`Autopilot::check_failsafes`] and [`Autopilot::update`] run once per physics tick
//! before [`SimVehicle::step`] and hand the vehicle its C^3 reference, and what happened comes
//! out as [`Event`]s. Every flight decision is made here ([`failsafe`] holds the failsafes); it
//! knows nothing about MAVLink.
#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used))]

pub mod command;
pub mod failsafe;
pub mod guidance;
pub mod mission;

use nalgebra::Rotation3;

use crate::config::Config;
use crate::config::params::ParamId::*;
use crate::config::params::ParamValues;
use crate::control::Pose;
use crate::model::{Mat3, Vec3};
use crate::msg::{Phase, Telemetry};
use crate::time::SimTime;
use crate::vehicle::SimVehicle;
use crate::world::World;
pub use command::{Settings, VehicleCommand};
pub use failsafe::{DataLinkAction, Failsafe, FailsafeParams};
use guidance::{Guidance, Leg, MoveLimits, SmoothLimits, SmoothTarget};
pub use mission::{Action, ItemPhase, MissionState};

/// Flight modes (PX4 names).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FlightMode {
    /// Hold position (PX4 AUTO.LOITER).
    Hold,
    Takeoff,
    Mission,
    ReturnToLaunch,
    Land,
    Offboard,
    /// Position control without sticks: holds position like HOLD.
    Posctl,
    /// Altitude control without sticks: holds position like HOLD.
    Altctl,
}

impl FlightMode {
    pub fn name(self) -> &'static str {
        match self {
            FlightMode::Hold => "HOLD",
            FlightMode::Takeoff => "TAKEOFF",
            FlightMode::Mission => "MISSION",
            FlightMode::ReturnToLaunch => "RTL",
            FlightMode::Land => "LAND",
            FlightMode::Offboard => "OFFBOARD",
            FlightMode::Posctl => "POSCTL",
            FlightMode::Altctl => "ALTCTL",
        }
    }
}

/// Why a request was refused; the link maps it to a MAV_RESULT.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Refusal {
    /// Not possible in this state (MAV_RESULT_DENIED).
    Denied(&'static str),
    /// Try again later, e.g. offboard without a setpoint (MAV_RESULT_TEMPORARILY_REJECTED).
    NotNow(&'static str),
}

impl Refusal {
    pub fn reason(self) -> &'static str {
        match self {
            Refusal::Denied(r) | Refusal::NotNow(r) => r,
        }
    }
}

/// Something the ground stations should hear about.
#[derive(Clone, Debug, PartialEq)]
pub enum Event {
    ModeChanged(FlightMode),
    Armed,
    Disarmed {
        reason: &'static str,
    },
    /// A mission item was reached (MAVLink seq = index).
    ItemReached(u16),
    /// The current mission item changed.
    CurrentItem(u16),
    MissionComplete,
    /// Text for STATUSTEXT; `warning` selects the severity.
    Text {
        warning: bool,
        text: String,
    },
    /// A fault or failsafe the pilot must hear about at once (STATUSTEXT CRITICAL).
    Critical(String),
}

/// Tunables, set from the parameter table (PX4 names in brackets).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AutopilotParams {
    /// Takeoff height above home, m [MIS_TAKEOFF_ALT].
    pub takeoff_alt_m: f64,
    /// RTL return height above home, m [RTL_RETURN_ALT].
    pub rtl_return_alt_m: f64,
    /// Horizontal cruise speed, m/s [MPC_XY_CRUISE].
    pub cruise_speed_m_s: f64,
    /// Speed limit of offboard setpoint smoothing, m/s [MPC_XY_VEL_MAX].
    pub max_speed_m_s: f64,
    /// Climb speed, m/s [MPC_Z_VEL_MAX_UP].
    pub climb_speed_m_s: f64,
    /// Descent speed, m/s [MPC_Z_VEL_MAX_DN].
    pub descent_speed_m_s: f64,
    /// Landing descent speed, m/s [MPC_LAND_SPEED].
    pub land_speed_m_s: f64,
    /// Horizontal acceleration, m/s^2 [MPC_ACC_HOR].
    pub accel_m_s2: f64,
    /// Yaw rate in auto modes, rad/s [MPC_YAWRAUTO_MAX, in deg/s there].
    pub yaw_rate_rad_s: f64,
    /// Default acceptance radius, m [NAV_ACC_RAD].
    pub acceptance_radius_m: f64,
    /// Disarm this long after landing, s; <= 0 never [COM_DISARM_LAND].
    pub disarm_land_s: f64,
    /// Disarm this long after arming without takeoff, s; <= 0 never [COM_DISARM_PRFLT].
    pub disarm_preflight_s: f64,
    /// Offboard falls back to HOLD after this long without setpoints, s [COM_OF_LOSS_T].
    pub offboard_loss_s: f64,
    /// Offboard smoothing bandwidth, rad/s [TS_OFF_W].
    pub offboard_bandwidth_rad_s: f64,
    /// Battery and data-link failsafes.
    pub failsafe: FailsafeParams,
}

impl Default for AutopilotParams {
    /// The defaults of the parameter table.
    fn default() -> Self {
        AutopilotParams::from_params(&ParamValues::default())
    }
}

impl AutopilotParams {
    /// The autopilot's part of a parameter table.
    pub fn from_params(p: &ParamValues) -> AutopilotParams {
        AutopilotParams {
            takeoff_alt_m: p.get(MIS_TAKEOFF_ALT),
            rtl_return_alt_m: p.get(RTL_RETURN_ALT),
            cruise_speed_m_s: p.get(MPC_XY_CRUISE),
            max_speed_m_s: p.get(MPC_XY_VEL_MAX),
            climb_speed_m_s: p.get(MPC_Z_VEL_MAX_UP),
            descent_speed_m_s: p.get(MPC_Z_VEL_MAX_DN),
            land_speed_m_s: p.get(MPC_LAND_SPEED),
            accel_m_s2: p.get(MPC_ACC_HOR),
            // deg/s in the table
            yaw_rate_rad_s: p.get(MPC_YAWRAUTO_MAX).to_radians(),
            acceptance_radius_m: p.get(NAV_ACC_RAD),
            disarm_land_s: p.get(COM_DISARM_LAND),
            disarm_preflight_s: p.get(COM_DISARM_PRFLT),
            offboard_loss_s: p.get(COM_OF_LOSS_T),
            offboard_bandwidth_rad_s: p.get(TS_OFF_W),
            failsafe: FailsafeParams::from_params(p),
        }
    }
}

/// An offboard position/velocity/acceleration setpoint in W; `None` = ignored by type_mask.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PositionSetpoint {
    pub p: Option<Vec3>,
    pub v: Option<Vec3>,
    pub a: Option<Vec3>,
    /// Heading about W z, rad.
    pub yaw: Option<f64>,
    /// Heading rate about W z, rad/s.
    pub yaw_rate: Option<f64>,
}

/// A setpoint must be younger than this for OFFBOARD to be accepted, s (PX4 needs > 2 Hz).
const OFFBOARD_FRESH_S: f64 = 0.5;
/// How far below the contact height a landing aims, m, so that touchdown happens while moving.
const LAND_OVERSHOOT_M: f64 = 0.05;

#[derive(Clone, Copy, Debug, PartialEq)]
struct Offboard {
    position: Option<(f64, PositionSetpoint)>,
    attitude: Option<(f64, Mat3)>,
    /// Integrated target for velocity-only and yaw-rate setpoints.
    target_p: Vec3,
    target_yaw: f64,
}

/// What the current non-mission task is waiting for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Task {
    /// Holding, or following offboard setpoints.
    None,
    /// A takeoff, reposition or climb plan; HOLD when it ends.
    PlanThenHold,
    /// Descending until touchdown.
    Landing,
}

/// The autopilot of one vehicle.
#[derive(Clone, Debug)]
pub struct Autopilot {
    params: AutopilotParams,
    mode: FlightMode,
    task: Task,
    guidance: Guidance,
    world: World,
    gear_height_m: f64,
    home: Pose,
    mission: Vec<(u16, Action)>,
    current: usize,
    mission_state: MissionState,
    item_phase: ItemPhase,
    offboard: Offboard,
    /// Sim time of arming, and whether the vehicle has left the ground since.
    armed_at: Option<f64>,
    flown_since_arming: bool,
    landed_since: Option<f64>,
    failsafe: Failsafe,
    events: Vec<Event>,
    last_t: f64,
}

fn yaw_of(r: &Mat3) -> f64 {
    Rotation3::from_matrix_unchecked(*r).euler_angles().2
}

fn level(r: &Mat3, yaw: Option<f64>) -> Mat3 {
    *Rotation3::from_euler_angles(0.0, 0.0, yaw.unwrap_or_else(|| yaw_of(r))).matrix()
}

/// The offboard smoother's limits: bandwidth TS_OFF_W (attitude 1.5x faster), speed MPC_XY_VEL_MAX.
fn smooth_limits(p: &AutopilotParams) -> SmoothLimits {
    SmoothLimits {
        w_position: p.offboard_bandwidth_rad_s,
        w_attitude: p.offboard_bandwidth_rad_s * 1.5,
        speed: p.max_speed_m_s,
        max_attitude_step: 1.0,
    }
}

impl Autopilot {
    /// An autopilot for a vehicle standing at `start` (its pose becomes home).
    pub fn new(config: &Config, params: AutopilotParams, start: Pose) -> Autopilot {
        let smooth = smooth_limits(&params);
        Autopilot {
            params,
            mode: FlightMode::Hold,
            task: Task::None,
            guidance: Guidance::new(start, smooth),
            world: World::from_config(&config.world),
            gear_height_m: config.vehicle.landing_gear_height_m,
            home: Pose {
                p: start.p,
                r: level(&start.r, None),
            },
            mission: Vec::new(),
            current: 0,
            mission_state: MissionState::NoMission,
            item_phase: ItemPhase::Pending,
            offboard: Offboard {
                position: None,
                attitude: None,
                target_p: start.p,
                target_yaw: yaw_of(&start.r),
            },
            armed_at: None,
            flown_since_arming: false,
            landed_since: None,
            failsafe: Failsafe::default(),
            events: Vec::new(),
            last_t: 0.0,
        }
    }

    pub fn params(&self) -> &AutopilotParams {
        &self.params
    }
    pub fn set_params(&mut self, p: AutopilotParams) {
        self.params = p;
        self.guidance.set_smooth_limits(smooth_limits(&p));
    }
    pub fn mode(&self) -> FlightMode {
        self.mode
    }
    /// Home in W (the CoM position standing at home, heading).
    pub fn home(&self) -> Pose {
        self.home
    }
    pub fn mission_len(&self) -> usize {
        self.mission.len()
    }
    pub fn current_item(&self) -> usize {
        self.current
    }
    pub fn mission_state(&self) -> MissionState {
        self.mission_state
    }
    /// The reference handed to the vehicle at the last update.
    pub fn reference(&self) -> &crate::msg::Reference {
        self.guidance.reference()
    }
    pub fn is_landing(&self) -> bool {
        self.task == Task::Landing || matches!(self.current_action(), Some(Action::Land { .. }))
    }
    pub fn is_taking_off(&self) -> bool {
        self.mode == FlightMode::Takeoff
            || (self.mode == FlightMode::Mission
                && matches!(self.current_action(), Some(Action::Takeoff { .. })))
    }
    /// Drains what happened since the last call.
    pub fn take_events(&mut self) -> Vec<Event> {
        std::mem::take(&mut self.events)
    }

    fn current_action(&self) -> Option<Action> {
        (self.mode == FlightMode::Mission && self.mission_state == MissionState::Active)
            .then(|| self.mission.get(self.current).map(|x| x.1))
            .flatten()
    }

    fn text(&mut self, warning: bool, text: impl Into<String>) {
        self.events.push(Event::Text {
            warning,
            text: text.into(),
        });
    }

    fn enter(&mut self, mode: FlightMode) {
        if self.mode != mode {
            tracing::info!(from = self.mode.name(), to = mode.name(), "mode change");
            self.mode = mode;
            self.events.push(Event::ModeChanged(mode));
        }
        if mode != FlightMode::Mission && self.mission_state == MissionState::Active {
            self.mission_state = MissionState::Paused;
        }
    }

    fn limits(&self) -> MoveLimits {
        MoveLimits {
            speed_xy: self.params.cruise_speed_m_s,
            speed_up: self.params.climb_speed_m_s,
            speed_down: self.params.descent_speed_m_s,
            accel: self.params.accel_m_s2,
            turn_rate: self.params.yaw_rate_rad_s,
        }
    }

    fn land_limits(&self) -> MoveLimits {
        MoveLimits {
            speed_down: self.params.land_speed_m_s,
            ..self.limits()
        }
    }

    fn in_air(vehicle: &SimVehicle) -> bool {
        matches!(vehicle.phase(), Phase::SpoolUp | Phase::Flying)
    }

    /// Pre-arm checks; `None` when the vehicle may arm.
    pub fn prearm_failure(&self, vehicle: &SimVehicle) -> Option<&'static str> {
        match vehicle.phase() {
            Phase::Fault => Some("Arming denied: simulation fault"),
            _ if vehicle.hover_margin() < 1.0 => {
                Some("Arming denied: the rotors left cannot hover")
            }
            _ if !vehicle.telemetry().landed => Some("Arming denied: not on the ground"),
            _ if matches!(self.mode, FlightMode::Land | FlightMode::ReturnToLaunch) => {
                Some("Arming denied: switch to HOLD first")
            }
            _ => None,
        }
    }

    fn hold_here(&mut self, t: f64) {
        self.task = Task::None;
        self.guidance.hold(t);
    }

    // ---- requests -----------------------------------------------------------------------

    pub fn arm(&mut self, force: bool, vehicle: &mut SimVehicle) -> Result<(), Refusal> {
        if vehicle.is_armed() {
            return Ok(());
        }
        if !force && let Some(reason) = self.prearm_failure(vehicle) {
            self.text(true, reason);
            return Err(Refusal::Denied(reason));
        }
        let t = vehicle.time().as_secs_f64();
        // PX4 sets home where the vehicle arms.
        self.home = Pose {
            p: vehicle.pose().p,
            r: level(&vehicle.pose().r, None),
        };
        self.guidance.reset(Pose {
            p: vehicle.pose().p,
            r: level(&vehicle.pose().r, None),
        });
        vehicle.arm();
        self.armed_at = Some(t);
        self.flown_since_arming = false;
        self.landed_since = None;
        self.events.push(Event::Armed);
        tracing::info!(force, "armed");
        if self.mode == FlightMode::Mission {
            self.start_mission_from(self.current, vehicle)?;
        }
        Ok(())
    }

    pub fn disarm(&mut self, force: bool, vehicle: &mut SimVehicle) -> Result<(), Refusal> {
        if !vehicle.is_armed() {
            return Ok(());
        }
        if Self::in_air(vehicle) && !force {
            return Err(Refusal::Denied("Disarming denied: not landed"));
        }
        self.do_disarm(vehicle, if force { "forced" } else { "by command" });
        Ok(())
    }

    fn do_disarm(&mut self, vehicle: &mut SimVehicle, reason: &'static str) {
        vehicle.disarm();
        self.armed_at = None;
        self.task = Task::None;
        self.events.push(Event::Disarmed { reason });
        tracing::info!(reason, "disarmed");
        if matches!(
            self.mode,
            FlightMode::Land
                | FlightMode::ReturnToLaunch
                | FlightMode::Takeoff
                | FlightMode::Offboard
        ) {
            self.enter(FlightMode::Hold);
        }
    }

    /// Takes off to `height` m above home (None: MIS_TAKEOFF_ALT), then HOLD.
    pub fn takeoff(
        &mut self,
        height: Option<f64>,
        vehicle: &mut SimVehicle,
    ) -> Result<(), Refusal> {
        if !vehicle.is_armed() {
            return Err(Refusal::Denied("Takeoff denied: disarmed"));
        }
        let h = height.unwrap_or(self.params.takeoff_alt_m);
        if !h.is_finite() || h <= 0.0 {
            return Err(Refusal::Denied("Takeoff denied: bad altitude"));
        }
        let t = vehicle.time().as_secs_f64();
        let r = *self.guidance.reference();
        let z = (self.home.p.z + h).max(r.p.z);
        let goal = Pose {
            p: Vec3::new(r.p.x, r.p.y, z),
            r: level(&r.r, None),
        };
        self.enter(FlightMode::Takeoff);
        self.task = Task::PlanThenHold;
        self.guidance.go(
            t,
            vec![Leg {
                pose: goal,
                limits: self.limits(),
            }],
        );
        Ok(())
    }

    /// Lands at (x, y) in W, or where the vehicle is.
    pub fn land(
        &mut self,
        xy: Option<(f64, f64)>,
        yaw: Option<f64>,
        vehicle: &mut SimVehicle,
    ) -> Result<(), Refusal> {
        self.enter(FlightMode::Land);
        if !Self::in_air(vehicle) {
            self.task = Task::None;
            return Ok(());
        }
        let legs = self.landing_legs(xy, yaw);
        self.task = Task::Landing;
        self.guidance.go(vehicle.time().as_secs_f64(), legs);
        Ok(())
    }

    fn landing_legs(&self, xy: Option<(f64, f64)>, yaw: Option<f64>) -> Vec<Leg> {
        let here = self.guidance.goal();
        let (x, y) = xy.unwrap_or((here.p.x, here.p.y));
        let r = level(&here.r, yaw);
        let ground = self
            .world
            .support_height(x, y, here.p.z - self.gear_height_m)
            + self.gear_height_m;
        let mut legs = Vec::new();
        if (x - here.p.x).hypot(y - here.p.y) > 0.05 {
            legs.push(Leg {
                pose: Pose {
                    p: Vec3::new(x, y, here.p.z),
                    r,
                },
                limits: self.limits(),
            });
        }
        legs.push(Leg {
            pose: Pose {
                p: Vec3::new(x, y, ground - LAND_OVERSHOOT_M),
                r,
            },
            limits: self.land_limits(),
        });
        legs
    }

    /// Return to launch: climb to RTL_RETURN_ALT (if lower), fly home, land.
    pub fn return_to_launch(&mut self, vehicle: &mut SimVehicle) -> Result<(), Refusal> {
        self.enter(FlightMode::ReturnToLaunch);
        if !Self::in_air(vehicle) {
            self.task = Task::None;
            return Ok(());
        }
        let legs = self.rtl_legs();
        self.task = Task::Landing;
        self.guidance.go(vehicle.time().as_secs_f64(), legs);
        Ok(())
    }

    fn rtl_legs(&self) -> Vec<Leg> {
        let here = self.guidance.goal();
        let z = here.p.z.max(self.home.p.z + self.params.rtl_return_alt_m);
        let r = level(&here.r, None);
        let mut legs = vec![
            Leg {
                pose: Pose {
                    p: Vec3::new(here.p.x, here.p.y, z),
                    r,
                },
                limits: self.limits(),
            },
            Leg {
                pose: Pose {
                    p: Vec3::new(self.home.p.x, self.home.p.y, z),
                    r,
                },
                limits: self.limits(),
            },
        ];
        let ground = self.home.p.z;
        legs.push(Leg {
            pose: Pose {
                p: Vec3::new(self.home.p.x, self.home.p.y, ground - LAND_OVERSHOOT_M),
                r,
            },
            limits: self.land_limits(),
        });
        legs
    }

    /// HOLD (and POSCTL/ALTCTL, which hold too without sticks).
    pub fn hold(&mut self, mode: FlightMode, vehicle: &mut SimVehicle) -> Result<(), Refusal> {
        self.enter(mode);
        self.hold_here(vehicle.time().as_secs_f64());
        Ok(())
    }

    /// Flies to `p` (W) and holds there (DO_REPOSITION), optionally with a new speed and heading.
    pub fn reposition(
        &mut self,
        p: Vec3,
        yaw: Option<f64>,
        speed: Option<f64>,
        vehicle: &mut SimVehicle,
    ) -> Result<(), Refusal> {
        if !Self::in_air(vehicle) {
            return Err(Refusal::Denied("Reposition denied: not flying"));
        }
        if let Some(s) = speed.filter(|s| s.is_finite() && *s > 0.0) {
            self.params.cruise_speed_m_s = s;
        }
        self.enter(FlightMode::Hold);
        let r = level(&self.guidance.goal().r, yaw);
        self.task = Task::PlanThenHold;
        self.guidance.go(
            vehicle.time().as_secs_f64(),
            vec![Leg {
                pose: Pose { p, r },
                limits: self.limits(),
            }],
        );
        Ok(())
    }

    /// DO_CHANGE_SPEED: horizontal speed for the next legs, m/s.
    pub fn change_speed(&mut self, speed: f64) -> Result<(), Refusal> {
        if !(speed.is_finite() && speed > 0.0 && speed <= 20.0) {
            return Err(Refusal::Denied("Speed out of range"));
        }
        self.params.cruise_speed_m_s = speed;
        Ok(())
    }

    /// DO_SET_HOME: `None` = the current position.
    pub fn set_home(&mut self, p: Option<Vec3>, vehicle: &SimVehicle) {
        self.home = Pose {
            p: p.unwrap_or(vehicle.pose().p),
            r: self.home.r,
        };
    }

    /// Replaces the mission (items with their MAVLink seq). A running mission stops: HOLD.
    pub fn set_mission(&mut self, items: Vec<(u16, Action)>, vehicle: &mut SimVehicle) {
        if self.mode == FlightMode::Mission {
            self.enter(FlightMode::Hold);
            self.hold_here(vehicle.time().as_secs_f64());
        }
        self.mission_state = if items.is_empty() {
            MissionState::NoMission
        } else {
            MissionState::NotStarted
        };
        self.mission = items;
        self.current = 0;
        self.item_phase = ItemPhase::Pending;
        self.events.push(Event::CurrentItem(0));
    }

    /// MISSION_SET_CURRENT / DO_SET_MISSION_CURRENT.
    pub fn set_current_item(&mut self, index: usize) -> Result<(), Refusal> {
        if index >= self.mission.len() {
            return Err(Refusal::Denied("No such mission item"));
        }
        self.current = index;
        self.item_phase = ItemPhase::Pending;
        if self.mission_state == MissionState::Complete {
            self.mission_state = MissionState::Paused;
        }
        self.events.push(Event::CurrentItem(index as u16));
        Ok(())
    }

    /// MISSION mode: resumes at the current item; on the ground and armed, takes off first.
    pub fn start_mission(
        &mut self,
        first: Option<usize>,
        vehicle: &mut SimVehicle,
    ) -> Result<(), Refusal> {
        if self.mission.is_empty() {
            return Err(Refusal::Denied("Mission denied: no mission"));
        }
        let first = first.unwrap_or(if self.mission_state == MissionState::Complete {
            0
        } else {
            self.current
        });
        if first >= self.mission.len() {
            return Err(Refusal::Denied("Mission denied: no such item"));
        }
        self.enter(FlightMode::Mission);
        if self.current != first {
            self.events.push(Event::CurrentItem(first as u16));
        }
        self.current = first;
        if vehicle.is_armed() {
            self.start_mission_from(first, vehicle)
        } else {
            // Selected while disarmed: PX4 starts it on arming.
            self.mission_state = MissionState::NotStarted;
            Ok(())
        }
    }

    fn start_mission_from(
        &mut self,
        first: usize,
        vehicle: &mut SimVehicle,
    ) -> Result<(), Refusal> {
        self.current = first;
        self.mission_state = MissionState::Active;
        self.item_phase = ItemPhase::Pending;
        self.task = Task::None;
        let t = vehicle.time().as_secs_f64();
        let on_ground = !Self::in_air(vehicle);
        let first_is_takeoff = matches!(self.mission.get(first), Some((_, Action::Takeoff { .. })));
        if on_ground && !first_is_takeoff {
            // PX4 inserts a takeoff when a mission starts on the ground.
            self.automatic_takeoff(t);
            self.task = Task::PlanThenHold;
        }
        Ok(())
    }

    /// Climbs vertically to MIS_TAKEOFF_ALT before the current mission item; the item starts
    /// when the climb ends (`Holding { until: inf }` marks this climb).
    fn automatic_takeoff(&mut self, t: f64) {
        let r = *self.guidance.reference();
        let z = self.home.p.z + self.params.takeoff_alt_m;
        let pose = Pose {
            p: Vec3::new(r.p.x, r.p.y, z),
            r: level(&r.r, None),
        };
        self.guidance.go(
            t,
            vec![Leg {
                pose,
                limits: self.limits(),
            }],
        );
        self.item_phase = ItemPhase::Holding {
            until: f64::INFINITY,
        };
    }

    /// OFFBOARD: needs a setpoint younger than 0.5 s.
    pub fn start_offboard(&mut self, vehicle: &mut SimVehicle) -> Result<(), Refusal> {
        let t = vehicle.time().as_secs_f64();
        let fresh = |at: Option<f64>| at.is_some_and(|a| t - a <= OFFBOARD_FRESH_S);
        if !fresh(self.offboard.position.map(|x| x.0))
            && !fresh(self.offboard.attitude.map(|x| x.0))
        {
            return Err(Refusal::NotNow("Offboard denied: no recent setpoint"));
        }
        let r = *self.guidance.reference();
        self.offboard.target_p = r.p;
        self.offboard.target_yaw = yaw_of(&r.r);
        self.enter(FlightMode::Offboard);
        self.task = Task::None;
        Ok(())
    }

    pub fn offboard_position(&mut self, sp: PositionSetpoint, now: SimTime) {
        self.offboard.position = Some((now.as_secs_f64(), sp));
    }

    /// Attitude setpoint R_B^W. This vehicle is fully actuated: the attitude is flown while the
    /// position setpoint keeps being held.
    pub fn offboard_attitude(&mut self, r_wb: Mat3, now: SimTime) {
        self.offboard.attitude = Some((now.as_secs_f64(), r_wb));
    }

    // ---- the tick -------------------------------------------------------------------------

    /// Runs once per physics tick before `vehicle.step()`: advances the mode logic and hands
    /// the vehicle its reference.
    pub fn update(&mut self, vehicle: &mut SimVehicle) {
        let t = vehicle.time().as_secs_f64();
        let dt = (t - self.last_t).clamp(0.0, 0.1);
        self.last_t = t;
        let tel = vehicle.telemetry();
        if vehicle.is_armed() {
            self.watch_ground(t, vehicle);
        }
        match self.mode {
            FlightMode::Offboard => self.update_offboard(t, dt, vehicle),
            FlightMode::Mission => self.update_mission(t, &tel, vehicle),
            _ => self.update_task(t, vehicle),
        }
        if !Self::in_air(vehicle) && !vehicle.is_armed() {
            // Disarmed on the ground: the reference sits where the vehicle is.
            self.guidance.reset(Pose {
                p: tel.p_w,
                r: level(&vehicle.pose().r, None),
            });
        }
        let reference = self.guidance.sample(t, dt);
        vehicle.set_reference(reference);
    }

    /// Auto-disarm after landing and after arming without takeoff.
    fn watch_ground(&mut self, t: f64, vehicle: &mut SimVehicle) {
        if Self::in_air(vehicle) {
            self.flown_since_arming = true;
            self.landed_since = None;
            return;
        }
        if vehicle.phase() != Phase::Idle {
            return;
        }
        let since = *self.landed_since.get_or_insert(t);
        if self.flown_since_arming {
            if self.params.disarm_land_s > 0.0 && t - since >= self.params.disarm_land_s {
                self.text(false, "Landed: auto-disarm");
                self.do_disarm(vehicle, "auto-disarm after landing");
            }
        } else if let Some(armed_at) = self.armed_at
            && self.params.disarm_preflight_s > 0.0
            && t - armed_at >= self.params.disarm_preflight_s
            && self.task == Task::None
            && !(self.mode == FlightMode::Mission && self.mission_state == MissionState::Active)
        {
            self.text(false, "Disarmed: no takeoff after arming");
            self.do_disarm(vehicle, "auto-disarm before takeoff");
        }
    }

    fn update_task(&mut self, t: f64, vehicle: &mut SimVehicle) {
        match self.task {
            Task::None => {}
            Task::PlanThenHold => {
                if self.guidance.plan_done(t) {
                    self.task = Task::None;
                    if self.mode == FlightMode::Takeoff {
                        self.enter(FlightMode::Hold);
                    }
                }
            }
            Task::Landing => {
                if self.guidance.plan_done(t) && vehicle.phase() == Phase::Idle {
                    self.task = Task::None;
                    self.text(false, "Landing complete");
                    self.enter(FlightMode::Hold);
                }
            }
        }
    }

    fn update_offboard(&mut self, t: f64, dt: f64, vehicle: &mut SimVehicle) {
        let age = |at: Option<f64>| at.map_or(f64::INFINITY, |a| t - a);
        let pos_age = age(self.offboard.position.map(|x| x.0));
        let att_age = age(self.offboard.attitude.map(|x| x.0));
        let loss = self.params.offboard_loss_s.max(0.05);
        if pos_age > loss && att_age > loss {
            self.text(true, "Offboard setpoints lost: HOLD");
            self.enter(FlightMode::Hold);
            self.hold_here(t);
            return;
        }
        let mut v_ff = Vec3::zeros();
        let mut a_ff = Vec3::zeros();
        if let Some((_, sp)) = self.offboard.position.filter(|_| pos_age <= loss) {
            match (sp.p, sp.v) {
                (Some(p), _) => self.offboard.target_p = p,
                (None, Some(v)) => self.offboard.target_p += v * dt,
                (None, None) => {}
            }
            v_ff = sp.v.unwrap_or_default();
            a_ff = sp.a.unwrap_or_default();
            if let Some(yaw) = sp.yaw {
                self.offboard.target_yaw = yaw;
            } else if let Some(rate) = sp.yaw_rate {
                self.offboard.target_yaw += rate * dt;
            }
        }
        let r = match self.offboard.attitude.filter(|_| att_age <= loss) {
            Some((_, r)) => r,
            None => level(&Mat3::identity(), Some(self.offboard.target_yaw)),
        };
        if !vehicle.is_armed() {
            return;
        }
        self.guidance.follow(SmoothTarget {
            p: self.offboard.target_p,
            v: v_ff,
            a: a_ff,
            r,
        });
    }

    fn finish_item(&mut self, t: f64, vehicle: &mut SimVehicle) {
        if let Some((seq, _)) = self.mission.get(self.current) {
            self.events.push(Event::ItemReached(*seq));
        }
        self.current += 1;
        self.item_phase = ItemPhase::Pending;
        if self.current >= self.mission.len() {
            self.current = self.mission.len().saturating_sub(1);
            self.mission_state = MissionState::Complete;
            self.events.push(Event::MissionComplete);
            self.text(false, "Mission finished");
            if Self::in_air(vehicle) {
                self.enter(FlightMode::Hold);
                self.hold_here(t);
            } else {
                self.enter(FlightMode::Hold);
            }
        } else {
            self.events.push(Event::CurrentItem(self.current as u16));
        }
    }

    fn update_mission(&mut self, t: f64, tel: &Telemetry, vehicle: &mut SimVehicle) {
        if self.mission_state != MissionState::Active {
            return;
        }
        let Some(&(_, action)) = self.mission.get(self.current) else {
            self.mission_state = MissionState::Complete;
            return;
        };
        match self.item_phase {
            ItemPhase::Pending => self.start_item(t, action, vehicle),
            ItemPhase::Moving => {
                if !self.guidance.plan_done(t) {
                    return;
                }
                match action {
                    Action::Waypoint {
                        p,
                        hold_s,
                        acceptance_m,
                        ..
                    } => {
                        if (tel.p_w - p).norm() <= acceptance_m.max(0.05) {
                            self.item_phase = ItemPhase::Holding { until: t + hold_s };
                        }
                    }
                    Action::LoiterTime { seconds, .. } => {
                        self.item_phase = ItemPhase::Holding { until: t + seconds }
                    }
                    Action::Land { .. } | Action::ReturnToLaunch => {
                        if vehicle.phase() == Phase::Idle || !vehicle.is_armed() {
                            self.finish_item(t, vehicle);
                        }
                    }
                    _ => self.finish_item(t, vehicle),
                }
            }
            ItemPhase::Holding { until } => {
                if until.is_infinite() {
                    // The automatic takeoff before the first item.
                    if self.guidance.plan_done(t) {
                        self.task = Task::None;
                        self.item_phase = ItemPhase::Pending;
                    }
                } else if t >= until {
                    self.finish_item(t, vehicle);
                }
            }
        }
    }

    fn start_item(&mut self, t: f64, action: Action, vehicle: &mut SimVehicle) {
        let goal = self.guidance.goal();
        let legs = match action {
            Action::Waypoint { p, yaw, .. } => vec![Leg {
                pose: Pose {
                    p,
                    r: level(&goal.r, yaw),
                },
                limits: self.limits(),
            }],
            Action::Takeoff { z, yaw } => {
                let z = z.max(goal.p.z);
                vec![Leg {
                    pose: Pose {
                        p: Vec3::new(goal.p.x, goal.p.y, z),
                        r: level(&goal.r, yaw),
                    },
                    limits: self.limits(),
                }]
            }
            Action::Land { xy, yaw } => self.landing_legs(xy, yaw),
            Action::ReturnToLaunch => self.rtl_legs(),
            Action::LoiterTime { p, .. } => {
                vec![Leg {
                    pose: Pose {
                        p: p.unwrap_or(goal.p),
                        r: level(&goal.r, None),
                    },
                    limits: self.limits(),
                }]
            }
            Action::Delay { seconds } => {
                self.item_phase = ItemPhase::Holding { until: t + seconds };
                return;
            }
            Action::ChangeSpeed { speed } => {
                if self.change_speed(speed).is_err() {
                    self.text(true, format!("Mission: speed {speed} m/s ignored"));
                }
                self.finish_item(t, vehicle);
                return;
            }
            Action::Skip => {
                self.finish_item(t, vehicle);
                return;
            }
        };
        if !Self::in_air(vehicle) && !matches!(action, Action::Takeoff { .. }) {
            if matches!(action, Action::Land { .. } | Action::ReturnToLaunch) {
                self.finish_item(t, vehicle);
                return;
            }
            // Landed in the middle of a mission (e.g. after a land item): take off again.
            self.automatic_takeoff(t);
            return;
        }
        self.guidance.go(t, legs);
        self.item_phase = ItemPhase::Moving;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::default_config;

    fn setup() -> (SimVehicle, Autopilot) {
        let c = default_config().unwrap();
        let v = SimVehicle::on_ground(&c, 0.0, 0.0, 0.0).unwrap();
        let ap = Autopilot::new(&c, AutopilotParams::default(), v.pose());
        (v, ap)
    }

    fn fly(v: &mut SimVehicle, ap: &mut Autopilot, seconds: f64) {
        let end = v.time().as_secs_f64() + seconds;
        while v.time().as_secs_f64() < end {
            ap.update(v);
            v.step();
        }
    }

    #[test]
    fn offboard_holds_position_and_a_10_degree_roll() {
        let (mut v, mut ap) = setup();
        ap.arm(false, &mut v).unwrap();
        ap.takeoff(Some(2.0), &mut v).unwrap();
        fly(&mut v, &mut ap, 8.0);
        assert_eq!(ap.mode(), FlightMode::Hold);
        assert!((v.pose().p.z - 2.1).abs() < 0.02, "{:?}", v.pose().p);
        let sp = PositionSetpoint {
            p: Some(Vec3::new(1.0, -1.0, 2.1)),
            yaw: Some(-1.0),
            ..Default::default()
        };
        ap.offboard_position(sp, v.time());
        ap.start_offboard(&mut v).unwrap();
        for _ in 0..100 {
            ap.offboard_position(sp, v.time());
            fly(&mut v, &mut ap, 0.1);
        }
        assert!(
            (v.pose().p - Vec3::new(1.0, -1.0, 2.1)).norm() < 0.02,
            "{:?}",
            v.pose().p
        );
        let roll = *Rotation3::from_euler_angles(10f64.to_radians(), 0.0, -1.0).matrix();
        for _ in 0..100 {
            ap.offboard_position(sp, v.time());
            ap.offboard_attitude(roll, v.time());
            fly(&mut v, &mut ap, 0.1);
        }
        let (r, _, y) = Rotation3::from_matrix_unchecked(v.pose().r).euler_angles();
        assert!(
            (r.to_degrees() - 10.0).abs() < 0.5 && (y + 1.0).abs() < 0.01,
            "roll {} yaw {y}",
            r.to_degrees()
        );
        assert!(
            (v.pose().p - Vec3::new(1.0, -1.0, 2.1)).norm() < 0.02,
            "position held while rolled: {:?}",
            v.pose().p
        );
        // setpoints stop: HOLD after COM_OF_LOSS_T
        fly(&mut v, &mut ap, 1.5);
        assert_eq!(ap.mode(), FlightMode::Hold);
    }
}
