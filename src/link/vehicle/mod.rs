//! The MAVLink side of one simulated vehicle, sans-IO: datagrams in, encoded frames out, driven
//! by sim time. It holds protocol only (dispatch, missions, params, streams, signing, FTP): frames
//! become [`VehicleCommand`]s for the [`Runner`]'s autopilot, which makes every flight decision;
//! its [`Event`]s and the telemetry become frames again.

mod command;
mod messages;
mod reports;
#[cfg(test)]
mod tests;

use std::io::Write;

use mavlink::MavHeader;
use mavlink::dialects::common::*;

use super::codec::{self, Inbound};
use super::convert::GeoFrame;
use super::identity;
use super::mission_items::{self, ItemContext};
use super::mission_proto::{MissionOut, MissionProto};
use super::params::{ParamId, Params};
use super::signing::{self, Signing};
use super::streams::{Stream, StreamTable};
use super::telemetry::{self, MissionView, View};
use crate::autopilot::{Autopilot, Event, FlightMode, Refusal, VehicleCommand};
use crate::config::link::BatteryConfig;
use crate::config::{Config, ControllerConfig};
use crate::msg::{Phase, Telemetry};
use crate::physics::battery::Battery;
use crate::sim::Runner;
use crate::vehicle::SimVehicle;
pub use reports::BadInput;

/// The runner a MAVLink vehicle talks to: a vehicle flown by the autopilot.
pub type Piloted<W> = Runner<Autopilot, W>;

/// One frame to send on one link.
#[derive(Clone, Debug, PartialEq)]
pub struct Outgoing {
    pub link: usize,
    pub bytes: Vec<u8>,
}

/// PARAM_VALUEs of a list transfer sent per tick: at 1 kHz the whole list takes ~0.1 s.
const PARAM_LIST_PER_TICK: usize = 1;

pub struct MavVehicle {
    system_id: u8,
    geo: GeoFrame,
    params: Params,
    /// What the parameter table does not set: the controller's setup, the battery's efficiency.
    base_controller: ControllerConfig,
    base_battery: BatteryConfig,
    mission: MissionProto,
    streams: Vec<StreamTable>,
    seq: Vec<u8>,
    out: Vec<Outgoing>,
    reports: reports::Reports,
    unix_epoch_at_start_us: u64,
    rotor_speed_max_rad_s: f64,
    signing: Signing,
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

    /// One stream table per UDP link of `config.link.endpoints`.
    pub fn new(config: &Config, unix_epoch_at_start_us: u64) -> MavVehicle {
        let lc = &config.link;
        let mut params = Params::new(&config.controller, lc.system_id);
        for (id, v) in [
            (ParamId::BAT1_N_CELLS, lc.battery.cells as f64),
            (ParamId::BAT1_CAPACITY, lc.battery.capacity_mah),
            (ParamId::BAT1_V_CHARGED, lc.battery.cell_v_charged),
            (ParamId::BAT1_V_EMPTY, lc.battery.cell_v_empty),
            (ParamId::BAT1_R_INTERNAL, lc.battery.internal_resistance_ohm),
        ] {
            if params.set(id.index(), v).is_err() {
                tracing::warn!(
                    name = id.name(),
                    v,
                    "battery config outside the param range; param default kept"
                );
            }
        }
        MavVehicle {
            system_id: lc.system_id,
            geo: GeoFrame {
                lat_deg: lc.home_lat_deg,
                lon_deg: lc.home_lon_deg,
                alt_amsl_m: lc.home_alt_amsl_m,
            },
            base_controller: config.controller.clone(),
            base_battery: lc.battery.clone(),
            mission: MissionProto::new(),
            streams: lc
                .endpoints
                .iter()
                .map(|e| StreamTable::new(&e.rates_hz))
                .collect(),
            seq: vec![0; lc.endpoints.len()],
            out: Vec::new(),
            reports: reports::Reports::default(),
            unix_epoch_at_start_us,
            rotor_speed_max_rad_s: config.vehicle.limits.rotor_speed_max_rad_s,
            signing: Signing::disabled(lc.endpoints.len()),
            param_list: vec![None; lc.endpoints.len()],
            params,
        }
    }

    /// The runner this link talks to: `vehicle` flown by an autopilot tuned by the parameter
    /// table, drawing on the configured battery.
    pub fn runner(&self, config: &Config, vehicle: SimVehicle) -> Piloted<std::io::Sink> {
        let autopilot = Autopilot::new(config, self.params.autopilot(), vehicle.pose());
        Runner::new(vehicle)
            .with_pilot(autopilot)
            .with_battery(&config.link.battery)
    }

    pub fn bad_input(&self) -> BadInput {
        self.reports.bad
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

    fn item_context<W: Write>(&self, runner: &Piloted<W>) -> ItemContext {
        ItemContext {
            geo: self.geo,
            home_z: runner.autopilot().home().p.z,
            default_acceptance_m: runner.autopilot().params().acceptance_radius_m,
        }
    }

    /// Installs a mission (e.g. from `--mission FILE`); every item is checked.
    pub fn load_mission<W: Write>(
        &mut self,
        items: Vec<MISSION_ITEM_INT_DATA>,
        runner: &mut Piloted<W>,
    ) -> Result<(), String> {
        let ctx = self.item_context(runner);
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
        let _ = self.command(VehicleCommand::SetMission(actions), runner);
        Ok(())
    }

    /// Hands `command` to the runner and sends what it reported.
    fn command<W: Write>(
        &mut self,
        command: VehicleCommand,
        runner: &mut Piloted<W>,
    ) -> Result<(), Refusal> {
        let r = runner.handle(command);
        self.send_events(runner);
        r
    }

    // ---- input -----------------------------------------------------------------------------

    /// Handles one datagram that arrived on `link`.
    pub fn receive<W: Write>(&mut self, link: usize, bytes: &[u8], runner: &mut Piloted<W>) {
        let (signing, bad) = (&self.signing, &mut self.reports.bad);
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
            self.reports.bad.malformed += 1;
            tracing::debug!(link, bytes = d.garbage_bytes, "malformed bytes dropped");
        }
        self.reports.bad.undecodable += d.undecodable as u32;
        for frame in d.frames {
            match frame {
                Inbound::Command(h, c) => self.on_command(link, &h, &c, runner),
                Inbound::Message(h, m) => self.on_message(link, &h, &m, runner),
            }
        }
    }

    fn for_us(&mut self, target_system: Option<u8>) -> bool {
        match target_system {
            Some(t) if t != 0 && t != self.system_id => {
                self.reports.bad.other_system += 1;
                false
            }
            _ => true,
        }
    }

    // ---- the tick ----------------------------------------------------------------------------

    /// After `runner.step()`: events, protocol timeouts, reports and the streams due.
    pub fn after_step<W: Write>(&mut self, runner: &Piloted<W>, events: Vec<Event>) {
        let now = runner.time();
        let tel = runner.vehicle().telemetry();
        for e in events {
            self.on_event(e, runner);
        }
        let out = self.mission.tick(now);
        if !out.is_empty() {
            for o in out {
                if let MissionOut::Send(link, m) = o {
                    self.send(link, &m);
                }
            }
            self.reports.bad.bad_missions = self.mission.failed_uploads;
        }
        self.send_param_lists();
        self.report(&tel, runner);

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
        let msgs: Vec<(usize, MavMessage)> = self.with_view(&tel, runner, |view| {
            let mut msgs = Vec::new();
            for (link, streams) in due {
                for s in streams {
                    for m in telemetry::messages(s, view) {
                        msgs.push((link, m));
                    }
                }
            }
            msgs
        });
        for (link, m) in msgs {
            self.send(link, &m);
        }
    }

    /// One tick of `runner` with this link: datagrams were already handed to
    /// [`MavVehicle::receive`]; steps the runner and queues the frames due.
    pub fn tick<W: Write>(&mut self, runner: &mut Piloted<W>) -> std::io::Result<()> {
        let stepped = runner.step();
        let events = runner.take_events();
        self.after_step(runner, events);
        stepped
    }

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

    fn send_events<W: Write>(&mut self, runner: &mut Piloted<W>) {
        for e in runner.take_events() {
            self.on_event(e, runner);
        }
    }

    fn on_event<W: Write>(&mut self, e: Event, runner: &Piloted<W>) {
        match e {
            Event::ModeChanged(_) | Event::Armed | Event::Disarmed { .. } => {
                let armed = runner.vehicle().is_armed();
                let hb = identity::heartbeat(runner.autopilot().mode(), armed);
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
                self.send_all(&telemetry::mission_current(&mission_view(runner)));
            }
            Event::CurrentItem(_) | Event::MissionComplete => {
                self.send_all(&telemetry::mission_current(&mission_view(runner)))
            }
            Event::Text { warning, text } => self.text_all(warning, &text),
            Event::Critical(text) => self.critical_all(&text),
        }
    }

    /// `f` of what the telemetry streams show. A runner without a battery model shows a full
    /// pack of the configured battery.
    fn with_view<W: Write, R>(
        &self,
        tel: &Telemetry,
        runner: &Piloted<W>,
        f: impl FnOnce(&View) -> R,
    ) -> R {
        let full;
        let battery = match runner.battery() {
            Some(b) => b,
            None => {
                full = Battery::new(&self.base_battery);
                &full
            }
        };
        let vehicle = runner.vehicle();
        f(&View {
            tel,
            mode: runner.autopilot().mode(),
            armed: vehicle.is_armed(),
            landed_state: landed_state(runner),
            home: runner.autopilot().home(),
            geo: self.geo,
            battery,
            prearm_ok: runner.prearm_failure().is_none() || vehicle.is_armed(),
            mission: mission_view(runner),
            unix_epoch_at_start_us: self.unix_epoch_at_start_us,
            rotor_speed_max_rad_s: self.rotor_speed_max_rad_s,
        })
    }
}

fn mission_view<W: Write>(runner: &Piloted<W>) -> MissionView {
    let ap = runner.autopilot();
    MissionView {
        seq: ap.current_item() as u16,
        total: ap.mission_len() as u16,
        state: ap.mission_state(),
        in_mission_mode: ap.mode() == FlightMode::Mission,
    }
}

fn landed_state<W: Write>(runner: &Piloted<W>) -> MavLandedState {
    let ap = runner.autopilot();
    match runner.vehicle().phase() {
        Phase::Disarmed | Phase::Idle | Phase::Fault => MavLandedState::MAV_LANDED_STATE_ON_GROUND,
        Phase::SpoolUp | Phase::Flying => {
            if ap.is_taking_off() {
                MavLandedState::MAV_LANDED_STATE_TAKEOFF
            } else if ap.is_landing() {
                MavLandedState::MAV_LANDED_STATE_LANDING
            } else {
                MavLandedState::MAV_LANDED_STATE_IN_AIR
            }
        }
    }
}
