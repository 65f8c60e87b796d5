//! The typed boundary between a ground-station link and the autopilot: the link turns frames into
//! [`VehicleCommand`]s (thesis frame W, SI units), the autopilot carries them out and answers
//! `Ok` or a [`Refusal`]; what happens later comes back as [`super::Event`]s.

use super::{Action, Autopilot, AutopilotParams, FlightMode, PositionSetpoint, Refusal};
use crate::config::ControllerConfig;
use crate::config::link::BatteryConfig;
use crate::model::{Mat3, Vec3};
use crate::msg::Fault;
use crate::vehicle::SimVehicle;

/// A request to the vehicle, in W.
#[derive(Clone, Debug, PartialEq)]
pub enum VehicleCommand {
    Arm {
        force: bool,
    },
    /// `force` disarms in the air too.
    Disarm {
        force: bool,
    },
    /// Height above home, m; `None` = MIS_TAKEOFF_ALT. Nothing new while taking off.
    Takeoff {
        height: Option<f64>,
    },
    /// Lands at (x, y) in W, or where the vehicle is. Nothing new while landing.
    Land {
        xy: Option<(f64, f64)>,
        yaw: Option<f64>,
    },
    /// A flight mode; the one already flown changes nothing (clients repeat requests).
    SetMode(FlightMode),
    /// MISSION from `first` (None: the current item); the mission already flown from that item
    /// changes nothing.
    StartMission {
        first: Option<usize>,
    },
    /// Fly to a point in W and hold; missing coordinates keep the current reference's.
    Reposition {
        xy: Option<(f64, f64)>,
        z: Option<f64>,
        yaw: Option<f64>,
        speed: Option<f64>,
    },
    /// Horizontal speed for the next legs, m/s.
    ChangeSpeed(f64),
    SetCurrentItem(usize),
    /// `None` = the current position.
    SetHome(Option<Vec3>),
    /// Motors off now, wherever the vehicle is.
    Terminate,
    /// Replaces the mission (items with their MAVLink seq).
    SetMission(Vec<(u16, Action)>),
    OffboardPosition(PositionSetpoint),
    /// Attitude setpoint R_B^W.
    OffboardAttitude(Mat3),
    /// The ground station is alive (its HEARTBEAT), for the data-link failsafe.
    GcsHeartbeat,
    /// Actuator faults, now (announced, and a lost hover lands).
    InjectFaults(Vec<Fault>),
    /// New tunables (a parameter was set).
    Configure(Box<Settings>),
}

/// Everything a parameter table sets, typed.
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    pub autopilot: AutopilotParams,
    /// The controller gains (setup and feedback as configured).
    pub gains: ControllerConfig,
    /// The battery pack (the sim runner's battery model; the autopilot ignores it).
    pub battery: BatteryConfig,
}

impl Autopilot {
    /// Carries out `command` on `vehicle`.
    pub fn handle(
        &mut self,
        command: VehicleCommand,
        vehicle: &mut SimVehicle,
    ) -> Result<(), Refusal> {
        match command {
            VehicleCommand::Arm { force } => self.arm(force, vehicle),
            VehicleCommand::Disarm { force } => self.disarm(force, vehicle),
            VehicleCommand::Takeoff { .. } if self.mode == FlightMode::Takeoff => Ok(()),
            VehicleCommand::Takeoff { height } => self.takeoff(height, vehicle),
            VehicleCommand::Land { .. } if self.mode == FlightMode::Land => Ok(()),
            VehicleCommand::Land { xy, yaw } => self.land(xy, yaw, vehicle),
            VehicleCommand::SetMode(mode) => self.set_mode(mode, vehicle),
            VehicleCommand::StartMission { first }
                if self.mode == FlightMode::Mission
                    && first.is_none_or(|f| f == self.current_item()) =>
            {
                Ok(())
            }
            VehicleCommand::StartMission { first } => self.start_mission(first, vehicle),
            VehicleCommand::Reposition { xy, z, yaw, speed } => {
                let here = self.reference().p;
                let (x, y) = xy.unwrap_or((here.x, here.y));
                let p = Vec3::new(x, y, z.unwrap_or(here.z));
                self.reposition(p, yaw, speed, vehicle)
            }
            VehicleCommand::ChangeSpeed(speed) => self.change_speed(speed),
            VehicleCommand::SetCurrentItem(index) => self.set_current_item(index),
            VehicleCommand::SetHome(p) => {
                self.set_home(p, vehicle);
                Ok(())
            }
            VehicleCommand::Terminate => {
                self.text(true, "Flight termination: motors off");
                self.disarm(true, vehicle)
            }
            VehicleCommand::SetMission(items) => {
                self.set_mission(items, vehicle);
                Ok(())
            }
            VehicleCommand::OffboardPosition(sp) => {
                self.offboard_position(sp, vehicle.time());
                Ok(())
            }
            VehicleCommand::OffboardAttitude(r) => {
                self.offboard_attitude(r, vehicle.time());
                Ok(())
            }
            VehicleCommand::GcsHeartbeat => {
                self.failsafe.gcs_heartbeat(vehicle.time());
                Ok(())
            }
            VehicleCommand::InjectFaults(faults) => {
                for f in faults {
                    vehicle.inject_fault(f);
                    self.on_fault(f, vehicle);
                }
                Ok(())
            }
            VehicleCommand::Configure(settings) => {
                self.set_params(settings.autopilot);
                vehicle.controller_mut().set_gains(&settings.gains);
                Ok(())
            }
        }
    }

    /// Enters `mode` the way that mode is entered from outside; the mode already flown changes
    /// nothing (MAVSDK retries with confirmation > 0).
    pub fn set_mode(&mut self, mode: FlightMode, vehicle: &mut SimVehicle) -> Result<(), Refusal> {
        if mode == self.mode {
            return Ok(());
        }
        match mode {
            FlightMode::Hold | FlightMode::Posctl | FlightMode::Altctl => self.hold(mode, vehicle),
            FlightMode::Takeoff => self.takeoff(None, vehicle),
            FlightMode::Mission => self.start_mission(None, vehicle),
            FlightMode::ReturnToLaunch => self.return_to_launch(vehicle),
            FlightMode::Land => self.land(None, None, vehicle),
            FlightMode::Offboard => self.start_offboard(vehicle),
        }
    }
}
