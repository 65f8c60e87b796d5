//! The MAVLink side of one simulated vehicle, sans-IO: datagrams in, encoded frames out, driven
//! by sim time. It owns the protocol state machines (params, mission transfer, streams) and the
//! autopilot, and works on the [`SimVehicle`] it is handed each tick.

use mavlink::MavHeader;
use mavlink::dialects::common::*;

use super::battery::Battery;
use super::battery_failsafe::{self, BatteryFailsafe};
use super::codec::{self, Inbound, RawCommand};
use super::commands::{self, CommandContext, Injection, Request};
use super::convert::GeoFrame;
use super::identity::{self, RequestedMode};
use super::mission_items::{self, ItemContext};
use super::mission_proto::{MissionOut, MissionProto, Peer};
use super::offboard;
use super::params::{self, ParamReply, Params};
use super::signing::{self, Signing};
use super::streams::{Stream, StreamTable};
use super::telemetry::{self, MissionView, View};
use crate::autopilot::{Autopilot, Event, FlightMode, MissionState, Refusal};
use crate::config::link::BatteryConfig;
use crate::config::{Config, ControllerConfig};
use crate::control::Pose;
use crate::sim::fault::{Fault, ScheduledFault};
use crate::sim::{Phase, SimVehicle};
use crate::time::SimTime;

/// One frame to send on one link.
#[derive(Clone, Debug, PartialEq)]
pub struct Outgoing {
    pub link: usize,
    pub bytes: Vec<u8>,
}

/// Input that was dropped or refused, reported in a STATUSTEXT and the log.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BadInput {
    /// Datagrams with bytes that were not a valid frame (noise, CRC, truncation, unknown ids).
    pub malformed: u32,
    /// CRC-valid frames the dialect could not decode.
    pub undecodable: u32,
    /// Messages and commands addressed to another system.
    pub other_system: u32,
    /// Offboard setpoints refused (NaN, frame, range).
    pub bad_setpoints: u32,
    /// Commands with invalid parameters.
    pub bad_commands: u32,
    /// Mission uploads refused or timed out.
    pub bad_missions: u32,
    /// Unsigned frames refused while signing is on (not on the allow-unsigned list).
    pub unsigned: u32,
    /// Frames with a wrong signature, or a replayed or too old timestamp.
    pub bad_signature: u32,
}

/// Enter/leave hysteresis of the proximity STATUSTEXT, on lambda_max.
const PROXIMITY_ENTER: f64 = 1.02;
const PROXIMITY_LEAVE: f64 = 1.01;
/// Bad-input reports at most this often, s of sim time.
const BAD_INPUT_REPORT_S: f64 = 2.0;
/// PARAM_VALUEs of a list transfer sent per tick: at 1 kHz the whole list takes ~0.1 s.
const PARAM_LIST_PER_TICK: usize = 1;

pub struct MavVehicle {
    system_id: u8,
    geo: GeoFrame,
    params: Params,
    base_controller: ControllerConfig,
    autopilot: Autopilot,
    mission: MissionProto,
    streams: Vec<StreamTable>,
    seq: Vec<u8>,
    battery: Battery,
    battery_config: BatteryConfig,
    out: Vec<Outgoing>,
    bad: BadInput,
    bad_reported: BadInput,
    bad_reported_at: SimTime,
    in_proximity: Option<String>,
    unix_epoch_at_start_us: u64,
    rotor_speed_max_rad_s: f64,
    last_energy_t: SimTime,
    signing: Signing,
    /// Faults still to strike, latest first.
    faults: Vec<ScheduledFault>,
    fault_phase_reported: bool,
    battery_failsafe: BatteryFailsafe,
    /// Sim time of the last GCS HEARTBEAT (None: none yet), and whether its loss was acted on.
    gcs_heartbeat_at: Option<SimTime>,
    gcs_loss_handled: bool,
    /// Whether "Cannot hover" went out (faults only accumulate, so once is enough).
    hover_loss_reported: bool,
    /// Per link: the next PARAM_VALUE index of a list transfer in progress.
    param_list: Vec<Option<usize>>,
}

fn mav_result(r: &Result<(), Refusal>) -> MavResult {
    match r {
        Ok(()) => MavResult::MAV_RESULT_ACCEPTED,
        Err(Refusal::Denied(_)) => MavResult::MAV_RESULT_DENIED,
        Err(Refusal::NotNow(_)) => MavResult::MAV_RESULT_TEMPORARILY_REJECTED,
    }
}

impl MavVehicle {
    /// The message ids [`MavVehicle::receive`] acts on (besides replies it ignores): with
    /// [`codec::frame_addressed_to`], what property tests and the fuzz target feed it.
    pub const HANDLED_MESSAGE_IDS: [u32; 23] = [
        0, 4, 11, 20, 21, 23, 39, 40, 41, 43, 44, 45, 47, 51, 73, 75, 76, 82, 84, 86, 110, 111, 256,
    ];

    /// `links` = number of UDP links (stream tables), from `config.link.endpoints`.
    pub fn new(config: &Config, vehicle: &SimVehicle, unix_epoch_at_start_us: u64) -> MavVehicle {
        let lc = &config.link;
        let mut params = Params::new(&config.controller, lc.system_id);
        for (name, v) in [
            ("BAT1_N_CELLS", lc.battery.cells as f64),
            ("BAT1_CAPACITY", lc.battery.capacity_mah),
            ("BAT1_V_CHARGED", lc.battery.cell_v_charged),
            ("BAT1_V_EMPTY", lc.battery.cell_v_empty),
            ("BAT1_R_INTERNAL", lc.battery.internal_resistance_ohm),
        ] {
            if let Some(i) = params::index_of(name)
                && params.set(i, v).is_err()
            {
                tracing::warn!(
                    name,
                    v,
                    "battery config outside the param range; param default kept"
                );
            }
        }
        let autopilot = Autopilot::new(config, params.autopilot(), vehicle.pose());
        MavVehicle {
            system_id: lc.system_id,
            geo: GeoFrame {
                lat_deg: lc.home_lat_deg,
                lon_deg: lc.home_lon_deg,
                alt_amsl_m: lc.home_alt_amsl_m,
            },
            base_controller: config.controller.clone(),
            autopilot,
            mission: MissionProto::new(),
            streams: lc
                .endpoints
                .iter()
                .map(|e| StreamTable::new(&e.rates_hz))
                .collect(),
            seq: vec![0; lc.endpoints.len()],
            battery: Battery::new(&lc.battery),
            battery_config: lc.battery.clone(),
            out: Vec::new(),
            bad: BadInput::default(),
            bad_reported: BadInput::default(),
            bad_reported_at: SimTime::ZERO,
            in_proximity: None,
            unix_epoch_at_start_us,
            rotor_speed_max_rad_s: config.vehicle.limits.rotor_speed_max_rad_s,
            last_energy_t: SimTime::ZERO,
            signing: Signing::disabled(lc.endpoints.len()),
            faults: Vec::new(),
            fault_phase_reported: false,
            battery_failsafe: BatteryFailsafe::default(),
            gcs_heartbeat_at: None,
            gcs_loss_handled: false,
            param_list: vec![None; lc.endpoints.len()],
            hover_loss_reported: false,
            params,
        }
    }

    pub fn autopilot(&self) -> &Autopilot {
        &self.autopilot
    }
    pub fn bad_input(&self) -> BadInput {
        self.bad
    }
    pub fn geo(&self) -> GeoFrame {
        self.geo
    }
    pub fn params(&self) -> &Params {
        &self.params
    }
    pub fn system_id(&self) -> u8 {
        self.system_id
    }

    /// Replaces the signing state (key and policy, see [`signing`]).
    pub fn set_signing(&mut self, s: Signing) {
        self.signing = s;
    }
    pub fn signing_enabled(&self) -> bool {
        self.signing.is_enabled()
    }

    fn push(&mut self, link: usize, bytes: Vec<u8>) {
        let bytes = self.signing.sign(link, bytes);
        self.out.push(Outgoing { link, bytes });
    }

    /// Actuator faults to inject at their sim times (`tiltsim run --fault rotor3@t=20s`).
    pub fn schedule_faults(&mut self, faults: &[ScheduledFault]) {
        self.faults.extend_from_slice(faults);
        self.faults.sort_by_key(|f| std::cmp::Reverse(f.at));
    }

    /// An actuator fault, now (`--fault` at its time, MAV_CMD_INJECT_FAILURE), announced to all.
    /// If the rotors left cannot hover ([`SimVehicle::hover_margin`] < 1), that is said once and
    /// a flying vehicle is put into LAND: it comes down either way, LAND says so to the GCS and
    /// disarms on touchdown.
    fn strike(&mut self, fault: Fault, vehicle: &mut SimVehicle) {
        vehicle.inject_fault(fault);
        self.critical_all(&format!("Fault: {fault}"));
        let margin = vehicle.hover_margin();
        if margin >= 1.0 || self.hover_loss_reported {
            return;
        }
        self.hover_loss_reported = true;
        let flying = vehicle.is_armed() && !vehicle.telemetry().landed;
        // STATUSTEXT holds 50 characters.
        self.critical_all(&format!(
            "Cannot hover (thrust {:.0}% of weight){}",
            margin * 100.0,
            if flying { ": landing" } else { "" }
        ));
        if flying && let Err(e) = self.autopilot.land(None, None, vehicle) {
            tracing::warn!(reason = e.reason(), "LAND after losing hover refused");
        }
    }

    /// Frames produced since the last call.
    pub fn take_outgoing(&mut self) -> Vec<Outgoing> {
        std::mem::take(&mut self.out)
    }

    fn next_header(&mut self, link: usize) -> MavHeader {
        let seq = self.seq.get(link).copied().unwrap_or(0);
        if let Some(s) = self.seq.get_mut(link) {
            *s = s.wrapping_add(1);
        }
        identity::header(self.system_id, seq)
    }

    fn send(&mut self, link: usize, msg: &MavMessage) {
        let h = self.next_header(link);
        self.push(link, codec::encode(&h, msg));
    }

    fn send_all(&mut self, msg: &MavMessage) {
        for link in 0..self.seq.len() {
            self.send(link, msg);
        }
    }

    fn text_all(&mut self, warning: bool, text: &str) {
        self.send_all(&telemetry::statustext(warning, text));
    }

    fn critical_all(&mut self, text: &str) {
        tracing::error!(text, "STATUSTEXT critical");
        self.send_all(&telemetry::statustext_with(
            MavSeverity::MAV_SEVERITY_CRITICAL,
            text,
        ));
    }

    fn item_context(&self) -> ItemContext {
        ItemContext {
            geo: self.geo,
            home_z: self.autopilot.home().p.z,
            default_acceptance_m: self.autopilot.params().acceptance_radius_m,
        }
    }

    /// Installs a mission (e.g. from `--mission FILE`); every item is checked.
    pub fn load_mission(
        &mut self,
        items: Vec<MISSION_ITEM_INT_DATA>,
        vehicle: &mut SimVehicle,
    ) -> Result<(), String> {
        let ctx = self.item_context();
        let mut actions = Vec::with_capacity(items.len());
        for (i, item) in items.iter().enumerate() {
            let a = mission_items::to_action(item, &ctx)
                .map_err(|e| format!("mission item {i} ({:?}): {e:?}", item.command))?;
            actions.push((i as u16, a));
        }
        let items = items
            .into_iter()
            .enumerate()
            .map(|(i, it)| MISSION_ITEM_INT_DATA {
                seq: i as u16,
                ..it
            })
            .collect();
        self.mission.load(items);
        self.autopilot.set_mission(actions, vehicle);
        Ok(())
    }

    // ---- input -----------------------------------------------------------------------------

    /// Handles one datagram that arrived on `link`.
    pub fn receive(&mut self, link: usize, bytes: &[u8], vehicle: &mut SimVehicle) {
        let (signing, bad) = (&self.signing, &mut self.bad);
        let d = codec::decode_datagram_checked(bytes, |raw| match signing.check(raw) {
            Ok(()) => true,
            Err(why) => {
                tracing::debug!(
                    link,
                    msgid = raw.message_id(),
                    ?why,
                    "frame refused (signing)"
                );
                match why {
                    signing::Refused::Unsigned => bad.unsigned += 1,
                    signing::Refused::BadSignature => bad.bad_signature += 1,
                }
                false
            }
        });
        if d.garbage_bytes > 0 {
            self.bad.malformed += 1;
            tracing::debug!(link, bytes = d.garbage_bytes, "malformed bytes dropped");
        }
        self.bad.undecodable += d.undecodable as u32;
        for frame in d.frames {
            match frame {
                Inbound::Command(h, c) => self.on_command(link, &h, &c, vehicle),
                Inbound::Message(h, m) => self.on_message(link, &h, &m, vehicle),
            }
        }
    }

    fn for_us(&mut self, target_system: Option<u8>) -> bool {
        match target_system {
            Some(t) if t != 0 && t != self.system_id => {
                self.bad.other_system += 1;
                false
            }
            _ => true,
        }
    }

    fn on_message(
        &mut self,
        link: usize,
        h: &MavHeader,
        msg: &MavMessage,
        vehicle: &mut SimVehicle,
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
        let now = vehicle.time();
        match msg {
            MavMessage::PARAM_REQUEST_LIST(_)
            | MavMessage::PARAM_REQUEST_READ(_)
            | MavMessage::PARAM_SET(_) => {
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
                    self.apply_params(vehicle);
                }
            }
            MavMessage::MISSION_COUNT(_)
            | MavMessage::MISSION_ITEM_INT(_)
            | MavMessage::MISSION_ITEM(_)
            | MavMessage::MISSION_REQUEST_LIST(_)
            | MavMessage::MISSION_REQUEST_INT(_)
            | MavMessage::MISSION_REQUEST(_)
            | MavMessage::MISSION_CLEAR_ALL(_)
            | MavMessage::MISSION_ACK(_)
            | MavMessage::MISSION_SET_CURRENT(_) => {
                let ctx = self.item_context();
                let validate =
                    |item: &MISSION_ITEM_INT_DATA| mission_items::to_action(item, &ctx).map(|_| ());
                let current = self.autopilot.current_item() as u16;
                let out = self.mission.handle(peer, msg, now, current, &validate);
                self.apply_mission_out(out, vehicle);
            }
            MavMessage::SET_MODE(m) => {
                let r = self.set_mode(identity::mode_from_custom(m.custom_mode), vehicle);
                if let Err(e) = r {
                    self.text_all(true, e.reason());
                }
            }
            MavMessage::SET_POSITION_TARGET_LOCAL_NED(m) => {
                let yaw = nalgebra::Rotation3::from_matrix_unchecked(vehicle.pose().r)
                    .euler_angles()
                    .2;
                match offboard::local_ned(m, yaw) {
                    Ok(sp) => self.autopilot.offboard_position(sp, now),
                    Err(e) => self.refuse_setpoint(e),
                }
            }
            MavMessage::SET_POSITION_TARGET_GLOBAL_INT(m) => {
                match offboard::global_int(m, &self.geo, self.autopilot.home().p.z) {
                    Ok(sp) => self.autopilot.offboard_position(sp, now),
                    Err(e) => self.refuse_setpoint(e),
                }
            }
            MavMessage::SET_ATTITUDE_TARGET(m) => match offboard::attitude(m) {
                Ok(r) => self.autopilot.offboard_attitude(r, now),
                Err(e) => self.refuse_setpoint(e),
            },
            MavMessage::TIMESYNC(t) if t.tc1 == 0 => {
                let reply = MavMessage::TIMESYNC(TIMESYNC_DATA {
                    tc1: now.0.min(i64::MAX as u64) as i64,
                    ts1: t.ts1,
                    target_system: peer.system_id,
                    target_component: peer.component_id,
                });
                self.send(link, &reply);
            }
            MavMessage::PING(p) if p.target_system == 0 => {
                let reply = MavMessage::PING(PING_DATA {
                    time_usec: p.time_usec,
                    seq: p.seq,
                    target_system: peer.system_id,
                    target_component: peer.component_id,
                });
                self.send(link, &reply);
            }
            MavMessage::FILE_TRANSFER_PROTOCOL(f) => {
                // No MAVFTP: a NAK (FileNotFound) makes MAVProxy fall back to PARAM_REQUEST_LIST.
                let seq = u16::from_le_bytes([f.payload[0], f.payload[1]]).wrapping_add(1);
                let mut payload = [0u8; 251];
                payload[..2].copy_from_slice(&seq.to_le_bytes());
                payload[2] = f.payload[2];
                payload[3] = 129; // NAK
                payload[4] = 1;
                payload[5] = f.payload[3];
                payload[12] = 10; // FileNotFound
                let reply = MavMessage::FILE_TRANSFER_PROTOCOL(FILE_TRANSFER_PROTOCOL_DATA {
                    target_network: 0,
                    target_system: peer.system_id,
                    target_component: peer.component_id,
                    payload,
                });
                self.send(link, &reply);
            }
            MavMessage::HEARTBEAT(hb) if hb.mavtype == MavType::MAV_TYPE_GCS => {
                self.gcs_heartbeat_at = Some(now);
                self.gcs_loss_handled = false;
            }
            MavMessage::SETUP_SIGNING(d) => {
                if !self.signing.allows_setup() {
                    tracing::warn!(
                        "SETUP_SIGNING refused (link.signing.allow_setup_signing = false)"
                    );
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
            _ => tracing::trace!(id = msg.message_id(), "message ignored"),
        }
    }

    fn refuse_setpoint(&mut self, e: offboard::Refused) {
        self.bad.bad_setpoints += 1;
        tracing::debug!(?e, "offboard setpoint refused");
    }

    fn apply_params(&mut self, vehicle: &mut SimVehicle) {
        self.autopilot.set_params(self.params.autopilot());
        vehicle
            .controller_mut()
            .set_gains(&self.params.controller(&self.base_controller));
        self.battery_config = BatteryConfig {
            cells: self.params.get("BAT1_N_CELLS").max(1.0) as u64,
            capacity_mah: self.params.get("BAT1_CAPACITY"),
            cell_v_charged: self.params.get("BAT1_V_CHARGED"),
            cell_v_empty: self
                .params
                .get("BAT1_V_EMPTY")
                .min(self.params.get("BAT1_V_CHARGED") - 0.01),
            internal_resistance_ohm: self.params.get("BAT1_R_INTERNAL"),
            efficiency: self.battery_config.efficiency,
        };
        self.battery.reconfigure(&self.battery_config);
    }

    fn apply_mission_out(&mut self, out: Vec<MissionOut>, vehicle: &mut SimVehicle) {
        for o in out {
            match o {
                MissionOut::Send(link, m) => {
                    if let MavMessage::MISSION_ACK(a) = &m
                        && a.mavtype != MavMissionResult::MAV_MISSION_ACCEPTED
                        && a.mission_type == MavMissionType::MAV_MISSION_TYPE_MISSION
                    {
                        self.bad.bad_missions = self.mission.failed_uploads;
                    }
                    self.send(link, &m);
                }
                MissionOut::Replace(items) => {
                    let ctx = self.item_context();
                    let actions = items
                        .iter()
                        .enumerate()
                        .filter_map(|(i, it)| {
                            mission_items::to_action(it, &ctx)
                                .ok()
                                .map(|a| (i as u16, a))
                        })
                        .collect();
                    self.autopilot.set_mission(actions, vehicle);
                    tracing::info!(items = items.len(), "mission replaced");
                }
                MissionOut::SetCurrent(seq) => {
                    if let Err(e) = self.autopilot.set_current_item(seq as usize) {
                        self.text_all(true, e.reason());
                    }
                    self.send_all(&telemetry::mission_current(&self.mission_view()));
                }
            }
        }
    }

    fn set_mode(&mut self, mode: RequestedMode, vehicle: &mut SimVehicle) -> Result<(), Refusal> {
        let RequestedMode::Mode(mode) = mode else {
            return Err(Refusal::Denied("Mode not supported by this vehicle"));
        };
        // Repeated requests (MAVSDK retries with confirmation > 0) change nothing.
        if mode == self.autopilot.mode() {
            return Ok(());
        }
        match mode {
            FlightMode::Hold | FlightMode::Posctl | FlightMode::Altctl => {
                self.autopilot.hold(mode, vehicle)
            }
            FlightMode::Takeoff => self.autopilot.takeoff(None, vehicle),
            FlightMode::Mission => self.autopilot.start_mission(None, vehicle),
            FlightMode::ReturnToLaunch => self.autopilot.return_to_launch(vehicle),
            FlightMode::Land => self.autopilot.land(None, None, vehicle),
            FlightMode::Offboard => self.autopilot.start_offboard(vehicle),
        }
    }

    fn on_command(&mut self, link: usize, h: &MavHeader, c: &RawCommand, vehicle: &mut SimVehicle) {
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
            home_z: self.autopilot.home().p.z,
        };
        let request = commands::decode(c, &ctx);
        let mut followups: Vec<MavMessage> = Vec::new();
        let result = self.execute(request, link, vehicle, &mut followups);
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
    }

    fn refusal_text(&mut self, r: &Result<(), Refusal>) {
        if let Err(e) = r {
            self.text_all(true, e.reason());
        }
    }

    fn execute(
        &mut self,
        request: Request,
        link: usize,
        vehicle: &mut SimVehicle,
        followups: &mut Vec<MavMessage>,
    ) -> MavResult {
        let ap_mode = self.autopilot.mode();
        let r = match request {
            Request::Arm { force } => self.autopilot.arm(force, vehicle),
            Request::Disarm { force } => self.autopilot.disarm(force, vehicle),
            Request::Takeoff { height } => {
                if ap_mode == FlightMode::Takeoff {
                    Ok(())
                } else {
                    self.autopilot.takeoff(height, vehicle)
                }
            }
            Request::Land { xy, yaw } => {
                if ap_mode == FlightMode::Land {
                    Ok(())
                } else {
                    self.autopilot.land(xy, yaw, vehicle)
                }
            }
            Request::ReturnToLaunch => {
                self.set_mode(RequestedMode::Mode(FlightMode::ReturnToLaunch), vehicle)
            }
            Request::SetMode(m) => self.set_mode(m, vehicle),
            Request::MissionStart { first } => {
                if ap_mode == FlightMode::Mission
                    && first.is_none_or(|f| f == self.autopilot.current_item())
                {
                    Ok(())
                } else {
                    self.autopilot.start_mission(first, vehicle)
                }
            }
            Request::Hold => self.set_mode(RequestedMode::Mode(FlightMode::Hold), vehicle),
            Request::Reposition {
                lat_lon,
                height,
                yaw,
                speed,
            } => {
                let here = self.autopilot.reference().p;
                let xy = lat_lon
                    .and_then(|(lat, lon)| self.geo.to_world(lat, lon, 0.0))
                    .map_or((here.x, here.y), |p| (p.x, p.y));
                let z = height.unwrap_or(here.z);
                self.autopilot.reposition(
                    crate::model::Vec3::new(xy.0, xy.1, z),
                    yaw,
                    speed,
                    vehicle,
                )
            }
            Request::ChangeSpeed(s) => {
                if s.is_nan() {
                    Ok(())
                } else {
                    self.autopilot.change_speed(s)
                }
            }
            Request::SetMissionCurrent(seq) => {
                let r = self.autopilot.set_current_item(seq as usize);
                followups.push(telemetry::mission_current(&self.mission_view()));
                r
            }
            Request::SetHome(p) => {
                self.autopilot.set_home(p, vehicle);
                let tel = vehicle.telemetry();
                followups.push(telemetry::home_position(&self.view(&tel, vehicle)));
                Ok(())
            }
            Request::RequestMessage(id) => {
                return self.request_message(id, vehicle, followups);
            }
            Request::SetMessageInterval {
                message_id,
                interval_us,
            } => {
                return match self
                    .streams
                    .get_mut(link)
                    .map(|s| s.set_interval_us(message_id, interval_us, vehicle.time()))
                {
                    Some(Ok(())) => MavResult::MAV_RESULT_ACCEPTED,
                    Some(Err(super::streams::IntervalError::BadInterval)) => {
                        MavResult::MAV_RESULT_DENIED
                    }
                    _ => MavResult::MAV_RESULT_UNSUPPORTED,
                };
            }
            Request::GetMessageInterval(id) => {
                let interval_us = self.streams.get(link).map_or(0, |s| s.interval_us(id));
                followups.push(MavMessage::MESSAGE_INTERVAL(MESSAGE_INTERVAL_DATA {
                    interval_us,
                    message_id: id.min(u16::MAX as u32) as u16,
                }));
                Ok(())
            }
            Request::Terminate => {
                self.text_all(true, "Flight termination: motors off");
                self.autopilot.disarm(true, vehicle)
            }
            // PX4 order: disabled refuses everything, then the simulator's support is checked.
            Request::InjectFailure(_) if self.params.get("SYS_FAILURE_EN") != 1.0 => Err(
                Refusal::Denied("Failure injection disabled (SYS_FAILURE_EN = 0)"),
            ),
            Request::InjectFailure(Injection::Unsupported) => {
                return MavResult::MAV_RESULT_UNSUPPORTED;
            }
            Request::InjectFailure(Injection::NoSuchInstance) => {
                self.bad.bad_commands += 1;
                Err(Refusal::Denied("Failure injection: no such instance"))
            }
            Request::InjectFailure(i) => {
                for f in i.faults() {
                    self.strike(f, vehicle);
                }
                Ok(())
            }
            Request::Reboot | Request::Unsupported => return MavResult::MAV_RESULT_UNSUPPORTED,
            Request::Invalid(reason) => {
                self.bad.bad_commands += 1;
                Err(Refusal::Denied(reason))
            }
        };
        self.refusal_text(&r);
        mav_result(&r)
    }

    fn request_message(
        &mut self,
        id: u32,
        vehicle: &SimVehicle,
        followups: &mut Vec<MavMessage>,
    ) -> MavResult {
        let tel = vehicle.telemetry();
        let view = self.view(&tel, vehicle);
        match id {
            148 => followups.push(identity::autopilot_version(self.system_id)),
            49 => followups.push(telemetry::gps_global_origin(&view)),
            _ => match Stream::from_message_id(id) {
                Some(s) => followups.extend(telemetry::messages(s, &view)),
                None => return MavResult::MAV_RESULT_UNSUPPORTED,
            },
        }
        MavResult::MAV_RESULT_ACCEPTED
    }

    // ---- the tick ----------------------------------------------------------------------------

    /// Before `vehicle.step()`: the autopilot sets the reference.
    pub fn before_step(&mut self, vehicle: &mut SimVehicle) {
        while let Some(f) = self.faults.pop_if(|f| f.at <= vehicle.time()) {
            self.strike(f.fault, vehicle);
        }
        self.check_battery(vehicle);
        self.check_gcs_link(vehicle);
        self.autopilot.update(vehicle);
    }

    /// NAV_DLL_ACT: after COM_DL_LOSS_T without a GCS HEARTBEAT (once one was seen), in MISSION
    /// or HOLD and flying, hold / return / land; once per loss.
    fn check_gcs_link(&mut self, vehicle: &mut SimVehicle) {
        let act = self.params.get("NAV_DLL_ACT") as i64;
        let Some(at) = self.gcs_heartbeat_at else {
            return;
        };
        let lost =
            vehicle.time().saturating_sub(at).as_secs_f64() > self.params.get("COM_DL_LOSS_T");
        let flying = vehicle.is_armed()
            && !matches!(
                self.landed_state(vehicle),
                MavLandedState::MAV_LANDED_STATE_ON_GROUND
            );
        let in_scope = matches!(
            self.autopilot.mode(),
            FlightMode::Mission | FlightMode::Hold
        );
        if act == 0 || !lost || self.gcs_loss_handled || !flying || !in_scope {
            return;
        }
        self.gcs_loss_handled = true;
        let r = match act {
            1 => self.set_mode(RequestedMode::Mode(FlightMode::Hold), vehicle),
            2 => self.autopilot.return_to_launch(vehicle),
            _ => self.autopilot.land(None, None, vehicle),
        };
        self.critical_all(&format!("GCS link lost: NAV_DLL_ACT {act}"));
        if let Err(e) = r {
            tracing::warn!(?e, "data link loss action refused");
        }
    }

    fn check_battery(&mut self, vehicle: &mut SimVehicle) {
        use battery_failsafe::{Action, Level};
        let flying = vehicle.is_armed()
            && !matches!(
                self.landed_state(vehicle),
                MavLandedState::MAV_LANDED_STATE_ON_GROUND
            );
        let Some(action) = self.battery_failsafe.update(
            self.battery.remaining(),
            self.params.get("BAT_LOW_THR"),
            self.params.get("BAT_CRIT_THR"),
            self.params.get("COM_LOW_BAT_ACT") != 0.0,
            flying,
        ) else {
            return;
        };
        let pct = self.battery.remaining() * 100.0;
        let (text, r) = match action {
            Action::Warn(Level::Critical) => (format!("Critical battery {pct:.0}%"), Ok(())),
            Action::Warn(_) => (format!("Low battery {pct:.0}%"), Ok(())),
            Action::ReturnToLaunch => (
                format!("Low battery {pct:.0}%: returning to launch"),
                self.autopilot.return_to_launch(vehicle),
            ),
            Action::Land => (
                format!("Critical battery {pct:.0}%: landing"),
                self.autopilot.land(None, None, vehicle),
            ),
        };
        self.critical_all(&text);
        if let Err(e) = r {
            tracing::warn!(?e, ?action, "battery failsafe action refused");
        }
    }

    /// After `vehicle.step()`: battery, events, streams and protocol timeouts.
    /// The next PARAM_VALUEs of every list transfer in progress.
    fn send_param_lists(&mut self) {
        for link in 0..self.param_list.len() {
            for _ in 0..PARAM_LIST_PER_TICK {
                let Some(i) = self.param_list[link] else {
                    break;
                };
                let next = self.params.value_message(i);
                self.param_list[link] = next.as_ref().map(|_| i + 1);
                match next {
                    Some(m) => self.send(link, &m),
                    None => break,
                }
            }
        }
    }

    pub fn after_step(&mut self, vehicle: &SimVehicle) {
        let now = vehicle.time();
        let tel = vehicle.telemetry();
        let dt = now.saturating_sub(self.last_energy_t).as_secs_f64();
        self.last_energy_t = now;
        self.battery.update(tel.energy_j, tel.power_w, dt);

        for e in self.autopilot.take_events() {
            self.on_event(e, vehicle);
        }
        let out = self.mission.tick(now);
        if !out.is_empty() {
            for o in out {
                if let MissionOut::Send(link, m) = o {
                    self.send(link, &m);
                }
            }
            self.bad.bad_missions = self.mission.failed_uploads;
        }
        self.send_param_lists();
        self.watch_proximity(&tel, vehicle);
        self.report_bad_input(now);
        if vehicle.phase() == Phase::Fault && !self.fault_phase_reported {
            self.fault_phase_reported = true;
            self.critical_all("Numerical fault: rotors stopped");
        }

        let due: Vec<(usize, Vec<Stream>)> = self
            .streams
            .iter_mut()
            .map(|s| s.due(now))
            .enumerate()
            .filter(|(_, d)| !d.is_empty())
            .collect();
        if due.is_empty() {
            return;
        }
        let view = self.view(&tel, vehicle);
        let mut msgs = Vec::new();
        for (link, streams) in due {
            for s in streams {
                for m in telemetry::messages(s, &view) {
                    msgs.push((link, m));
                }
            }
        }
        for (link, m) in msgs {
            self.send(link, &m);
        }
    }

    fn on_event(&mut self, e: Event, vehicle: &SimVehicle) {
        match e {
            Event::ModeChanged(_) | Event::Armed | Event::Disarmed { .. } => {
                let hb = identity::heartbeat(self.autopilot.mode(), vehicle.is_armed());
                self.send_all(&hb);
                match e {
                    Event::Armed => self.text_all(false, "Armed"),
                    Event::Disarmed { reason } => {
                        self.text_all(false, &format!("Disarmed ({reason})"))
                    }
                    _ => {}
                }
            }
            Event::ItemReached(seq) => {
                self.send_all(&MavMessage::MISSION_ITEM_REACHED(
                    MISSION_ITEM_REACHED_DATA { seq },
                ));
                self.send_all(&telemetry::mission_current(&self.mission_view()));
            }
            Event::CurrentItem(_) | Event::MissionComplete => {
                self.send_all(&telemetry::mission_current(&self.mission_view()))
            }
            Event::Text { warning, text } => self.text_all(warning, &text),
        }
    }

    /// STATUSTEXT when the vehicle enters or leaves a surface's influence (lambda_max with
    /// hysteresis; the surface named is the one under the rotors, or the ground).
    fn watch_proximity(&mut self, tel: &crate::sim::Telemetry, vehicle: &SimVehicle) {
        let lambda_max = tel.lambda.iter().copied().fold(1.0, f64::max);
        let threshold = if self.in_proximity.is_some() {
            PROXIMITY_LEAVE
        } else {
            PROXIMITY_ENTER
        };
        let now = (lambda_max > threshold && !tel.landed).then(|| {
            match tel.rotor_surface.iter().flatten().next() {
                Some(i) => vehicle
                    .world()
                    .surfaces
                    .get(*i)
                    .map_or("a surface".to_string(), |s| s.name.clone()),
                None => "the ground".to_string(),
            }
        });
        if now == self.in_proximity {
            return;
        }
        if let Some(old) = self.in_proximity.take() {
            self.text_all(false, &format!("Proximity: leaving {old}"));
        }
        if let Some(name) = &now {
            self.text_all(
                false,
                &format!("Proximity: entering {name} (lambda {lambda_max:.3})"),
            );
        }
        self.in_proximity = now;
    }

    fn report_bad_input(&mut self, now: SimTime) {
        if self.bad == self.bad_reported
            || now.saturating_sub(self.bad_reported_at).as_secs_f64() < BAD_INPUT_REPORT_S
        {
            return;
        }
        let b = self.bad;
        tracing::warn!(?b, "bad input dropped or refused");
        let text = format!(
            "Dropped: {} bad frames, {} unsigned, {} other sys, {} setp, {} cmd, {} mis",
            b.malformed + b.undecodable,
            b.unsigned + b.bad_signature,
            b.other_system,
            b.bad_setpoints,
            b.bad_commands,
            b.bad_missions
        );
        self.text_all(true, &text);
        self.bad_reported = b;
        self.bad_reported_at = now;
    }

    fn mission_view(&self) -> MissionView {
        let ap = &self.autopilot;
        MissionView {
            seq: ap.current_item() as u16,
            total: ap.mission_len() as u16,
            state: ap.mission_state(),
            in_mission_mode: ap.mode() == FlightMode::Mission,
        }
    }

    fn landed_state(&self, vehicle: &SimVehicle) -> MavLandedState {
        match vehicle.phase() {
            Phase::Disarmed | Phase::Idle | Phase::Fault => {
                MavLandedState::MAV_LANDED_STATE_ON_GROUND
            }
            Phase::SpoolUp | Phase::Flying => {
                if self.autopilot.is_taking_off() {
                    MavLandedState::MAV_LANDED_STATE_TAKEOFF
                } else if self.autopilot.is_landing() {
                    MavLandedState::MAV_LANDED_STATE_LANDING
                } else {
                    MavLandedState::MAV_LANDED_STATE_IN_AIR
                }
            }
        }
    }

    fn view<'a>(&'a self, tel: &'a crate::sim::Telemetry, vehicle: &SimVehicle) -> View<'a> {
        View {
            tel,
            mode: self.autopilot.mode(),
            armed: vehicle.is_armed(),
            landed_state: self.landed_state(vehicle),
            home: self.autopilot.home(),
            geo: self.geo,
            battery: &self.battery,
            prearm_ok: self.autopilot.prearm_failure(vehicle).is_none() || vehicle.is_armed(),
            mission: self.mission_view(),
            unix_epoch_at_start_us: self.unix_epoch_at_start_us,
            rotor_speed_max_rad_s: self.rotor_speed_max_rad_s,
        }
    }

    /// Home as a pose in W (for tests and logs).
    pub fn home(&self) -> Pose {
        self.autopilot.home()
    }

    /// The mission state as MISSION_CURRENT reports it.
    pub fn mission_state(&self) -> MissionState {
        self.autopilot.mission_state()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::default_config;
    use mavlink::Message;
    use proptest::prelude::*;

    /// Steps sim and link until `until_s`; returns the CRITICAL STATUSTEXTs with their times.
    fn run_collecting_critical(
        v: &mut SimVehicle,
        m: &mut MavVehicle,
        until_s: f64,
    ) -> Vec<(f64, String)> {
        let mut texts = Vec::new();
        while v.time().as_secs_f64() < until_s {
            m.before_step(v);
            v.step();
            m.after_step(v);
            for o in m.take_outgoing().into_iter().filter(|o| o.link == 0) {
                if let Ok((_, MavMessage::STATUSTEXT(t))) =
                    mavlink::MavlinkReader::new(&o.bytes[..]).read_any_message::<MavMessage>()
                    && t.severity == MavSeverity::MAV_SEVERITY_CRITICAL
                {
                    let text = t.text.to_str().unwrap_or("").to_string();
                    texts.push((v.time().as_secs_f64(), text));
                }
            }
        }
        texts
    }

    #[test]
    fn a_scheduled_rotor_fault_strikes_on_time_with_a_critical_statustext() {
        let (mut v, mut m) = vehicle();
        m.schedule_faults(&["rotor3@t=0.2s".parse().unwrap()]);
        let before = run_collecting_critical(&mut v, &mut m, 0.19);
        assert!(before.is_empty(), "{before:?}");
        assert!(!v.plant().health.rotor_failed[2]);
        let after = run_collecting_critical(&mut v, &mut m, 0.5);
        assert_eq!(after.len(), 1, "{after:?}");
        assert_eq!(after[0].1, "Fault: rotor 3 failed");
        assert!((after[0].0 - 0.2).abs() < 0.01, "{after:?}");
        assert!(v.plant().health.rotor_failed[2]);
        assert!(!v.plant().health.rotor_failed[1]);
    }

    #[test]
    fn losing_hover_to_a_second_rotor_is_announced_once_and_lands() {
        let c = default_config().unwrap();
        let hold = Pose::level(crate::model::Vec3::new(0.0, 0.0, 5.0), 0.0);
        let mut v = SimVehicle::hovering(&c, hold).unwrap();
        let mut m = MavVehicle::new(&c, &v, 0);
        assert!(v.is_armed());
        // Rotor 3 alone: 4 of 6 full thrusts balanced = 165 % of the weight, flies on.
        m.schedule_faults(&["rotor3@t=0.1s".parse().unwrap()]);
        let texts = run_collecting_critical(&mut v, &mut m, 0.5);
        assert_eq!(texts.len(), 1, "{texts:?}");
        // Rotor 4 next to it: only rotors 2 and 5 balance, 2 x 8.1 N = 83 % of 19.62 N.
        m.schedule_faults(&[
            "rotor4@t=0.6s".parse().unwrap(),
            "tilt1@t=0.7s".parse().unwrap(),
        ]);
        let texts: Vec<String> = run_collecting_critical(&mut v, &mut m, 1.0)
            .into_iter()
            .map(|t| t.1)
            .collect();
        assert_eq!(
            texts,
            vec![
                "Fault: rotor 4 failed".to_string(),
                "Cannot hover (thrust 83% of weight): landing".to_string(),
                "Fault: tilt 1 stuck".to_string(),
            ]
        );
        assert_eq!(m.autopilot().mode(), FlightMode::Land);

        // On the ground, the same vehicle cannot be armed.
        let (mut v, mut m) = vehicle();
        for rotor in [2, 3] {
            v.inject_fault(Fault::RotorFailure { rotor });
        }
        assert_eq!(
            m.autopilot.arm(false, &mut v),
            Err(Refusal::Denied(
                "Arming denied: the rotors left cannot hover"
            ))
        );
    }

    #[test]
    fn a_numerical_fault_is_announced_once() {
        let c = default_config().unwrap();
        let mut s = SimVehicle::on_ground(&c, 0.0, 0.0, 0.0)
            .unwrap()
            .plant()
            .state;
        s.p_w.z = 10.0;
        s.landed = false;
        s.omega_sq = [3270.0; 6];
        s.omega_b = nalgebra::Vector3::new(1e200, -1e200, 1e200);
        let mut v = SimVehicle::flying_from(&c, s).unwrap();
        let mut m = MavVehicle::new(&c, &v, 0);
        let texts = run_collecting_critical(&mut v, &mut m, 0.5);
        assert_eq!(v.phase(), Phase::Fault);
        assert_eq!(texts.len(), 1, "{texts:?}");
        assert_eq!(texts[0].1, "Numerical fault: rotors stopped");
    }

    fn vehicle() -> (SimVehicle, MavVehicle) {
        let c = default_config().unwrap();
        let v = SimVehicle::on_ground(&c, 0.0, 0.0, 0.0).unwrap();
        let m = MavVehicle::new(&c, &v, 0);
        (v, m)
    }

    /// A flood of PARAM_REQUEST_LIST gives one paced list per link, not one list per request.
    #[test]
    fn repeated_list_requests_join_the_transfer_in_progress() {
        let (mut v, mut m) = vehicle();
        let header = MavHeader {
            system_id: 255,
            component_id: 190,
            sequence: 0,
        };
        let list = codec::encode(
            &header,
            &MavMessage::PARAM_REQUEST_LIST(PARAM_REQUEST_LIST_DATA {
                target_system: 1,
                target_component: 1,
            }),
        );
        let mut indices = Vec::new();
        let mut most_per_tick = 0;
        for tick in 0..500 {
            if tick < 50 {
                m.receive(0, &list, &mut v);
            }
            m.before_step(&mut v);
            v.step();
            m.after_step(&v);
            let mut this_tick = 0;
            for o in m.take_outgoing() {
                if let Ok((_, MavMessage::PARAM_VALUE(p))) =
                    mavlink::MavlinkReader::new(&o.bytes[..]).read_any_message::<MavMessage>()
                {
                    assert_eq!(o.link, 0, "the list goes to the asking link");
                    indices.push(p.param_index as usize);
                    this_tick += 1;
                }
            }
            most_per_tick = most_per_tick.max(this_tick);
        }
        let count = m.params().count();
        assert_eq!(
            indices,
            (0..count).collect::<Vec<_>>(),
            "each index once, in order"
        );
        assert_eq!(most_per_tick, PARAM_LIST_PER_TICK);
        // Once done, a new request starts a new transfer.
        m.receive(0, &list, &mut v);
        m.after_step(&v);
        assert_eq!(m.take_outgoing().len(), 1);
    }

    /// Every stream of every link arrives at its configured rate, with the frame count per
    /// period the swarm bench expects ([`telemetry::frames_per_period`]).
    #[test]
    fn every_stream_is_sent_at_its_configured_rate() {
        let c = default_config().unwrap();
        let (mut v, mut m) = vehicle();
        let seconds = 4.0;
        let mut counts = std::collections::HashMap::<(usize, u32), f64>::new();
        while v.time().as_secs_f64() < seconds {
            m.before_step(&mut v);
            v.step();
            m.after_step(&v);
            for o in m.take_outgoing() {
                let id = u32::from_le_bytes([o.bytes[7], o.bytes[8], o.bytes[9], 0]);
                *counts.entry((o.link, id)).or_default() += 1.0;
            }
        }
        for (link, e) in c.link.endpoints.iter().enumerate() {
            for (k, s) in crate::link::streams::Stream::ALL.into_iter().enumerate() {
                let per_period = telemetry::frames_per_period(s) as f64;
                let expected = e.rates_hz[k] * seconds * per_period;
                let got = counts.get(&(link, s.message_id())).copied().unwrap_or(0.0);
                assert!(
                    (got - expected).abs() <= per_period,
                    "link {} {}: {got} frames in {seconds} s, expected {expected}",
                    e.name,
                    s.key()
                );
            }
        }
    }

    #[test]
    fn the_handled_ids_are_dialect_messages() {
        for id in MavVehicle::HANDLED_MESSAGE_IDS {
            assert!(MavMessage::default_message_from_id(id).is_some(), "{id}");
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(300))]

        /// CRC-valid frames with arbitrary payloads (NaN, huge values, bad enums) addressed to us,
        /// and raw noise, never panic; the vehicle keeps stepping.
        #[test]
        fn arbitrary_frames_never_panic(frames in prop::collection::vec((0usize..MavVehicle::HANDLED_MESSAGE_IDS.len(), prop::collection::vec(any::<u8>(), 0..60)), 1..20),
                                        noise in prop::collection::vec(any::<u8>(), 0..300)) {
            let (mut v, mut m) = vehicle();
            let header = MavHeader { system_id: 255, component_id: 190, sequence: 0 };
            for (k, payload) in frames {
                let id = MavVehicle::HANDLED_MESSAGE_IDS[k];
                let bytes = codec::frame_addressed_to(&header, id, &payload, 1);
                m.receive(0, &bytes, &mut v);
                m.before_step(&mut v);
                v.step();
                m.after_step(&v);
            }
            m.receive(1, &noise, &mut v);
            for _ in 0..50 {
                m.before_step(&mut v);
                v.step();
                m.after_step(&v);
            }
            let _ = m.take_outgoing();
        }
    }

    /// What went out on link 0 (texts and events go to every link).
    fn outgoing_messages(m: &mut MavVehicle) -> Vec<MavMessage> {
        m.take_outgoing()
            .iter()
            .filter(|o| o.link == 0)
            .filter_map(|o| {
                mavlink::MavlinkReader::new(&o.bytes[..])
                    .read_any_message::<MavMessage>()
                    .ok()
                    .map(|x| x.1)
            })
            .collect()
    }

    const GCS: MavHeader = MavHeader {
        system_id: 255,
        component_id: 190,
        sequence: 0,
    };

    /// Sends MAV_CMD_INJECT_FAILURE, steps once; the ACK result and the CRITICAL texts.
    fn inject(
        m: &mut MavVehicle,
        v: &mut SimVehicle,
        unit: f32,
        kind: f32,
        instance: f32,
    ) -> (MavResult, Vec<String>) {
        let cmd = MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            param1: unit,
            param2: kind,
            param3: instance,
            command: MavCmd::MAV_CMD_INJECT_FAILURE,
            target_system: 1,
            target_component: 1,
            ..Default::default()
        });
        m.receive(0, &codec::encode(&GCS, &cmd), v);
        let out = outgoing_messages(m);
        let result = out.iter().find_map(|x| match x {
            MavMessage::COMMAND_ACK(a) => Some(a.result),
            _ => None,
        });
        let texts = out
            .iter()
            .filter_map(|x| match x {
                MavMessage::STATUSTEXT(t) if t.severity == MavSeverity::MAV_SEVERITY_CRITICAL => {
                    Some(t.text.to_str().unwrap_or("").to_string())
                }
                _ => None,
            })
            .collect();
        (result.expect("an ACK"), texts)
    }

    #[test]
    fn inject_failure_needs_sys_failure_en_and_maps_onto_the_sim_faults() {
        use MavResult::*;
        let (mut v, mut m) = vehicle();
        let (motor, servo, off, stuck) = (101.0, 102.0, 1.0, 2.0);
        // GIVEN SYS_FAILURE_EN = 0 (default): refused, nothing breaks.
        assert_eq!(inject(&mut m, &mut v, motor, off, 3.0).0, MAV_RESULT_DENIED);
        assert!(!v.plant().health.rotor_failed.iter().any(|&f| f));
        // WHEN it is set to 1 by PARAM_SET (INT32, bytewise as PX4)
        let set = MavMessage::PARAM_SET(PARAM_SET_DATA {
            param_value: f32::from_bits(1),
            target_system: 1,
            target_component: 1,
            param_id: "SYS_FAILURE_EN".into(),
            param_type: MavParamType::MAV_PARAM_TYPE_INT32,
        });
        m.receive(0, &codec::encode(&GCS, &set), &mut v);
        assert_eq!(m.params().get("SYS_FAILURE_EN"), 1.0);
        // THEN motor 3 OFF stops rotor 3 only, through the --fault path (same STATUSTEXT).
        let (r, texts) = inject(&mut m, &mut v, motor, off, 3.0);
        assert_eq!(
            (r, texts),
            (MAV_RESULT_ACCEPTED, vec!["Fault: rotor 3 failed".into()])
        );
        let failed = v.plant().health.rotor_failed;
        assert_eq!(failed, [false, false, true, false, false, false]);
        // servo 2 STUCK freezes tilt 2 where it is
        let (r, texts) = inject(&mut m, &mut v, servo, stuck, 2.0);
        assert_eq!(
            (r, texts),
            (MAV_RESULT_ACCEPTED, vec!["Fault: tilt 2 stuck".into()])
        );
        assert!(v.plant().health.tilt_stuck[1] && !v.plant().health.tilt_stuck[0]);
        // units and types the sim has no fault for; instances that do not exist
        for (unit, kind) in [
            (motor, stuck),
            (servo, off),
            (motor, 0.0),
            (0.0, off),
            (100.0, off),
        ] {
            assert_eq!(
                inject(&mut m, &mut v, unit, kind, 1.0).0,
                MAV_RESULT_UNSUPPORTED
            );
        }
        let bad_before = m.bad_input().bad_commands;
        for instance in [7.0, -1.0, 2.5, f32::INFINITY] {
            assert_eq!(
                inject(&mut m, &mut v, motor, off, instance).0,
                MAV_RESULT_DENIED
            );
        }
        assert_eq!(m.bad_input().bad_commands, bad_before + 4);
        assert_eq!(v.plant().health.rotor_failed, failed);
        // instance 0 = all
        let (r, texts) = inject(&mut m, &mut v, servo, stuck, 0.0);
        assert_eq!((r, texts.len()), (MAV_RESULT_ACCEPTED, 6));
        assert!(v.plant().health.tilt_stuck.iter().all(|&s| s));
    }

    #[test]
    fn an_arm_command_is_acked_to_the_sender_and_the_heartbeat_follows() {
        let (mut v, mut m) = vehicle();
        let arm = MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            param1: 1.0,
            command: MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
            target_system: 1,
            target_component: 1,
            ..Default::default()
        });
        m.receive(0, &codec::encode(&GCS, &arm), &mut v);
        m.before_step(&mut v);
        v.step();
        m.after_step(&v);
        let out = outgoing_messages(&mut m);
        let ack = out.iter().find_map(|x| match x {
            MavMessage::COMMAND_ACK(a) => Some(a.clone()),
            _ => None,
        });
        let ack = ack.expect("an ACK");
        assert_eq!(
            (ack.result, ack.target_system, ack.target_component),
            (MavResult::MAV_RESULT_ACCEPTED, 255, 190)
        );
        assert!(out.iter().any(|x| matches!(x, MavMessage::HEARTBEAT(h) if h.base_mode.contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED))));
        assert!(v.is_armed());
    }
}
