//! COMMAND_LONG / COMMAND_INT: the decoded [`Request`] becomes a [`VehicleCommand`] for the
//! autopilot, or is answered here when it is about the protocol (messages, intervals); then
//! the COMMAND_ACK and its follow-ups go back to the sender.

use std::io::Write;

use mavlink::MavHeader;
use mavlink::dialects::common::*;

use super::{MavVehicle, Piloted, mav_result, mission_view};
use crate::autopilot::{FlightMode, Refusal, VehicleCommand};
use crate::link::codec::{self, RawCommand};
use crate::link::commands::{self, CommandContext, Injection, Request};
use crate::link::identity::{self, RequestedMode};
use crate::link::params::ParamId;
use crate::link::streams::{IntervalError, Stream};
use crate::link::telemetry;

/// AUTOPILOT_VERSION and GPS_GLOBAL_ORIGIN message ids (REQUEST_MESSAGE).
const AUTOPILOT_VERSION_ID: u32 = 148;
const GPS_GLOBAL_ORIGIN_ID: u32 = 49;

/// What a request asks of whom.
enum Route {
    /// A flight request for the autopilot; `Some` follow-up is sent after the ACK.
    Vehicle(VehicleCommand, Option<Followup>),
    /// Answered at once (protocol, or refused by decoding).
    Done(MavResult),
    /// Refused with a reason for the STATUSTEXT.
    Refused(Refusal),
}

#[derive(Clone, Copy)]
enum Followup {
    MissionCurrent,
    HomePosition,
}

impl MavVehicle {
    pub(super) fn on_command<W: Write>(
        &mut self,
        link: usize,
        h: &MavHeader,
        c: &RawCommand,
        runner: &mut Piloted<W>,
    ) {
        if !self.for_us(Some(c.target_system)) {
            return;
        }
        if c.target_component != 0 && c.target_component != identity::AUTOPILOT_COMPID {
            tracing::debug!(
                component = c.target_component,
                command = c.command,
                "command for another component ignored"
            );
            return;
        }
        let ctx = CommandContext {
            geo: self.geo,
            home_z: runner.autopilot().home().p.z,
        };
        let request = commands::decode(c, &ctx);
        let mut followups: Vec<MavMessage> = Vec::new();
        let result = self.execute(request, link, runner, &mut followups);
        if result != MavResult::MAV_RESULT_ACCEPTED {
            tracing::info!(
                command = c.command,
                ?request,
                ?result,
                "command not accepted"
            );
        }
        let ack = COMMAND_ACK_DATA {
            command: MavCmd::MAV_CMD_NAV_WAYPOINT,
            result,
            progress: 0,
            result_param2: 0,
            target_system: h.system_id as u8,
            target_component: h.component_id,
        };
        let header = self.next_header(link);
        self.push(link, codec::encode_command_ack(&header, c.command, &ack));
        for m in followups {
            self.send(link, &m);
        }
        self.send_events(runner);
    }

    /// The route of a request; `link` is the link it came on.
    fn route<W: Write>(
        &mut self,
        request: Request,
        link: usize,
        runner: &Piloted<W>,
        followups: &mut Vec<MavMessage>,
    ) -> Route {
        use Route::{Done, Refused, Vehicle};
        let mode = |m| Vehicle(VehicleCommand::SetMode(m), None);
        match request {
            Request::Arm { force } => Vehicle(VehicleCommand::Arm { force }, None),
            Request::Disarm { force } => Vehicle(VehicleCommand::Disarm { force }, None),
            Request::Takeoff { height } => Vehicle(VehicleCommand::Takeoff { height }, None),
            Request::Land { xy, yaw } => Vehicle(VehicleCommand::Land { xy, yaw }, None),
            Request::ReturnToLaunch => mode(FlightMode::ReturnToLaunch),
            Request::Hold => mode(FlightMode::Hold),
            Request::SetMode(RequestedMode::Mode(m)) => mode(m),
            Request::SetMode(_) => Refused(Refusal::Denied("Mode not supported by this vehicle")),
            Request::MissionStart { first } => {
                Vehicle(VehicleCommand::StartMission { first }, None)
            }
            Request::Reposition {
                lat_lon,
                height,
                yaw,
                speed,
            } => {
                let xy = lat_lon
                    .and_then(|(lat, lon)| self.geo.to_world(lat, lon, 0.0))
                    .map(|p| (p.x, p.y));
                let command = VehicleCommand::Reposition {
                    xy,
                    z: height,
                    yaw,
                    speed,
                };
                Vehicle(command, None)
            }
            // NaN: keep the speed (MAVLink's "no change").
            Request::ChangeSpeed(s) if s.is_nan() => Done(MavResult::MAV_RESULT_ACCEPTED),
            Request::ChangeSpeed(s) => Vehicle(VehicleCommand::ChangeSpeed(s), None),
            Request::SetMissionCurrent(seq) => Vehicle(
                VehicleCommand::SetCurrentItem(seq as usize),
                Some(Followup::MissionCurrent),
            ),
            Request::SetHome(p) => {
                Vehicle(VehicleCommand::SetHome(p), Some(Followup::HomePosition))
            }
            Request::RequestMessage(id) => Done(self.request_message(id, runner, followups)),
            Request::SetMessageInterval {
                message_id,
                interval_us,
            } => Done(
                match self
                    .streams
                    .get_mut(link)
                    .map(|s| s.set_interval_us(message_id, interval_us, runner.time()))
                {
                    Some(Ok(())) => MavResult::MAV_RESULT_ACCEPTED,
                    Some(Err(IntervalError::BadInterval)) => MavResult::MAV_RESULT_DENIED,
                    _ => MavResult::MAV_RESULT_UNSUPPORTED,
                },
            ),
            Request::GetMessageInterval(id) => {
                let interval_us = self.streams.get(link).map_or(0, |s| s.interval_us(id));
                followups.push(MavMessage::MESSAGE_INTERVAL(MESSAGE_INTERVAL_DATA {
                    interval_us,
                    message_id: id.min(u16::MAX as u32) as u16,
                }));
                Done(MavResult::MAV_RESULT_ACCEPTED)
            }
            Request::Terminate => Vehicle(VehicleCommand::Terminate, None),
            // PX4 order: disabled refuses everything, then the simulator's support is checked.
            Request::InjectFailure(_) if self.params.get(ParamId::SYS_FAILURE_EN) != 1.0 => {
                Refused(Refusal::Denied(
                    "Failure injection disabled (SYS_FAILURE_EN = 0)",
                ))
            }
            Request::InjectFailure(Injection::Unsupported) => {
                Done(MavResult::MAV_RESULT_UNSUPPORTED)
            }
            Request::InjectFailure(Injection::NoSuchInstance) => {
                self.reports.bad.bad_commands += 1;
                Refused(Refusal::Denied("Failure injection: no such instance"))
            }
            Request::InjectFailure(i) => Vehicle(VehicleCommand::InjectFaults(i.faults()), None),
            Request::Reboot | Request::Unsupported => Done(MavResult::MAV_RESULT_UNSUPPORTED),
            Request::Invalid(reason) => {
                self.reports.bad.bad_commands += 1;
                Refused(Refusal::Denied(reason))
            }
        }
    }

    fn execute<W: Write>(
        &mut self,
        request: Request,
        link: usize,
        runner: &mut Piloted<W>,
        followups: &mut Vec<MavMessage>,
    ) -> MavResult {
        let r = match self.route(request, link, runner, followups) {
            Route::Done(result) => return result,
            Route::Refused(refusal) => Err(refusal),
            Route::Vehicle(command, followup) => {
                let r = runner.handle(command);
                match followup {
                    Some(Followup::MissionCurrent) => {
                        followups.push(telemetry::mission_current(&mission_view(runner)))
                    }
                    Some(Followup::HomePosition) => {
                        let tel = runner.vehicle().telemetry();
                        followups.push(self.with_view(&tel, runner, telemetry::home_position));
                    }
                    None => {}
                }
                r
            }
        };
        if let Err(e) = &r {
            self.text_all(true, e.reason());
        }
        mav_result(&r)
    }

    fn request_message<W: Write>(
        &self,
        id: u32,
        runner: &Piloted<W>,
        followups: &mut Vec<MavMessage>,
    ) -> MavResult {
        let tel = runner.vehicle().telemetry();
        match id {
            AUTOPILOT_VERSION_ID => followups.push(identity::autopilot_version(self.system_id)),
            GPS_GLOBAL_ORIGIN_ID => {
                followups.push(self.with_view(&tel, runner, telemetry::gps_global_origin))
            }
            _ => match Stream::from_message_id(id) {
                Some(s) => {
                    followups.extend(self.with_view(&tel, runner, |v| telemetry::messages(s, v)))
                }
                None => return MavResult::MAV_RESULT_UNSUPPORTED,
            },
        }
        MavResult::MAV_RESULT_ACCEPTED
    }
}
