//! Messages other than commands: params, mission transfer, modes, offboard setpoints, time
//! sync, ping, FTP, the GCS heartbeat and signing setup.

use std::io::Write;

use mavlink::MavHeader;
use mavlink::dialects::common::*;

use super::{MavVehicle, Piloted, mission_view};
use crate::autopilot::{Refusal, VehicleCommand};
use crate::link::ftp;
use crate::link::identity::{self, RequestedMode};
use crate::link::mission_items;
use crate::link::mission_proto::{MissionOut, Peer};
use crate::link::offboard;
use crate::link::params::{self, ParamReply};
use crate::link::telemetry;

impl MavVehicle {
    pub(super) fn on_message<W: Write>(
        &mut self,
        link: usize,
        h: &MavHeader,
        msg: &MavMessage,
        runner: &mut Piloted<W>,
    ) {
        use mavlink::Message;
        // PING requests are broadcast (target 0); replies to others are not ours either.
        if !self.for_us(msg.target_system_id()) {
            return;
        }
        let peer = Peer {
            link,
            system_id: h.system_id as u8,
            component_id: h.component_id,
        };
        let now = runner.time();
        let setpoint = match msg {
            MavMessage::PARAM_REQUEST_LIST(_)
            | MavMessage::PARAM_REQUEST_READ(_)
            | MavMessage::PARAM_SET(_) => return self.on_param(link, msg, runner),
            MavMessage::MISSION_COUNT(_)
            | MavMessage::MISSION_ITEM_INT(_)
            | MavMessage::MISSION_ITEM(_)
            | MavMessage::MISSION_REQUEST_LIST(_)
            | MavMessage::MISSION_REQUEST_INT(_)
            | MavMessage::MISSION_REQUEST(_)
            | MavMessage::MISSION_CLEAR_ALL(_)
            | MavMessage::MISSION_ACK(_)
            | MavMessage::MISSION_SET_CURRENT(_) => {
                let ctx = self.item_context(runner);
                let validate =
                    |item: &MISSION_ITEM_INT_DATA| mission_items::to_action(item, &ctx).map(|_| ());
                let current = runner.autopilot().current_item() as u16;
                let out = self.mission.handle(peer, msg, now, current, &validate);
                return self.apply_mission_out(out, runner);
            }
            MavMessage::SET_MODE(m) => {
                let r = match identity::mode_from_custom(m.custom_mode) {
                    RequestedMode::Mode(mode) => {
                        self.command(VehicleCommand::SetMode(mode), runner)
                    }
                    _ => Err(Refusal::Denied("Mode not supported by this vehicle")),
                };
                if let Err(e) = r {
                    self.text_all(true, e.reason());
                }
                return;
            }
            MavMessage::SET_POSITION_TARGET_LOCAL_NED(m) => {
                let r = runner.vehicle().pose().r;
                let yaw = nalgebra::Rotation3::from_matrix_unchecked(r)
                    .euler_angles()
                    .2;
                offboard::local_ned(m, yaw).map(VehicleCommand::OffboardPosition)
            }
            MavMessage::SET_POSITION_TARGET_GLOBAL_INT(m) => {
                let home_z = runner.autopilot().home().p.z;
                offboard::global_int(m, &self.geo, home_z).map(VehicleCommand::OffboardPosition)
            }
            MavMessage::SET_ATTITUDE_TARGET(m) => {
                offboard::attitude(m).map(VehicleCommand::OffboardAttitude)
            }
            MavMessage::TIMESYNC(t) if t.tc1 == 0 => {
                let reply = MavMessage::TIMESYNC(TIMESYNC_DATA {
                    tc1: now.0.min(i64::MAX as u64) as i64,
                    ts1: t.ts1,
                    target_system: peer.system_id,
                    target_component: peer.component_id,
                });
                return self.send(link, &reply);
            }
            MavMessage::PING(p) if p.target_system == 0 => {
                let reply = MavMessage::PING(PING_DATA {
                    time_usec: p.time_usec,
                    seq: p.seq,
                    target_system: peer.system_id,
                    target_component: peer.component_id,
                });
                return self.send(link, &reply);
            }
            MavMessage::FILE_TRANSFER_PROTOCOL(f) => {
                let reply = ftp::file_not_found(f, peer.system_id, peer.component_id);
                return self.send(link, &MavMessage::FILE_TRANSFER_PROTOCOL(reply));
            }
            MavMessage::HEARTBEAT(hb) if hb.mavtype == MavType::MAV_TYPE_GCS => {
                let _ = self.command(VehicleCommand::GcsHeartbeat, runner);
                return;
            }
            MavMessage::SETUP_SIGNING(d) => return self.setup_signing(d),
            _ => return tracing::trace!(id = msg.message_id(), "message ignored"),
        };
        match setpoint {
            Ok(c) => {
                let _ = self.command(c, runner);
            }
            Err(e) => {
                self.reports.bad.bad_setpoints += 1;
                tracing::debug!(?e, "offboard setpoint refused");
            }
        }
    }

    fn setup_signing(&mut self, d: &SETUP_SIGNING_DATA) {
        if !self.signing.allows_setup() {
            tracing::warn!("SETUP_SIGNING refused (link.signing.allow_setup_signing = false)");
            self.text_all(true, "SETUP_SIGNING refused by config");
        } else if d.secret_key.iter().all(|&b| b == 0) {
            self.signing.set_key(None);
            tracing::warn!("signing disabled by SETUP_SIGNING");
            self.text_all(true, "Signing disabled");
        } else {
            self.signing.set_key(Some(d.secret_key));
            tracing::info!("signing key set by SETUP_SIGNING");
            self.text_all(false, "Signing enabled");
        }
    }

    fn on_param<W: Write>(&mut self, link: usize, msg: &MavMessage, runner: &mut Piloted<W>) {
        let mut changed = false;
        match params::handle(&mut self.params, msg, &mut changed) {
            ParamReply::ToSender(m) => self.send(link, &m),
            ParamReply::ToAll(m, warning) => {
                self.send_all(&m);
                if let Some(w) = warning {
                    self.text_all(true, &w);
                }
            }
            ParamReply::List => {
                // A request during a transfer joins it.
                if let Some(l @ None) = self.param_list.get_mut(link) {
                    *l = Some(0);
                }
            }
            ParamReply::None => {}
        }
        if changed {
            let settings = self
                .params
                .settings(&self.base_controller, &self.base_battery);
            let _ = self.command(VehicleCommand::Configure(Box::new(settings)), runner);
        }
    }

    fn apply_mission_out<W: Write>(&mut self, out: Vec<MissionOut>, runner: &mut Piloted<W>) {
        for o in out {
            match o {
                MissionOut::Send(link, m) => {
                    if let MavMessage::MISSION_ACK(a) = &m
                        && a.mavtype != MavMissionResult::MAV_MISSION_ACCEPTED
                        && a.mission_type == MavMissionType::MAV_MISSION_TYPE_MISSION
                    {
                        self.reports.bad.bad_missions = self.mission.failed_uploads;
                    }
                    self.send(link, &m);
                }
                MissionOut::Replace(items) => {
                    let ctx = self.item_context(runner);
                    let actions = items
                        .iter()
                        .enumerate()
                        .filter_map(|(i, it)| {
                            mission_items::to_action(it, &ctx)
                                .ok()
                                .map(|a| (i as u16, a))
                        })
                        .collect();
                    let _ = self.command(VehicleCommand::SetMission(actions), runner);
                    tracing::info!(items = items.len(), "mission replaced");
                }
                MissionOut::SetCurrent(seq) => {
                    let r = self.command(VehicleCommand::SetCurrentItem(seq as usize), runner);
                    if let Err(e) = r {
                        self.text_all(true, e.reason());
                    }
                    self.send_all(&telemetry::mission_current(&mission_view(runner)));
                }
            }
        }
    }
}
