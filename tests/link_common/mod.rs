//! A ground station for the loopback tests: a std UDP socket on a free port and the `mavlink`
//! crate's codec, talking to an in-process SITL whose GCS link sends to it.
#![allow(dead_code, deprecated)]

use std::net::{SocketAddr, UdpSocket};
use std::time::{Duration, Instant};

use mavlink::dialects::common::*;
use mavlink::{MavHeader, MavlinkVersion};
use tiltsim::config::{Config, default_config};
use tiltsim::link::{Sitl, SitlOptions};

pub const GCS_SYSID: u8 = 255;
pub const GCS_COMPID: u8 = 190;

pub struct Gcs {
    pub sock: UdpSocket,
    /// Keeps the API link's remote port taken, so its datagrams go nowhere harmful.
    _api_sink: UdpSocket,
    pub vehicle: SocketAddr,
    seq: u8,
    pub sitl: Option<Sitl>,
    /// Every message received so far, with the wall time.
    pub log: Vec<(Instant, MavMessage)>,
}

pub fn config_for(gcs: SocketAddr, api: SocketAddr) -> Config {
    let mut c = default_config().expect("defaults load");
    c.link.endpoints[0].local_port = 0;
    c.link.endpoints[0].remote = gcs;
    c.link.endpoints[1].local_port = 0;
    c.link.endpoints[1].remote = api;
    c
}

impl Gcs {
    /// Starts a SITL at `speed` x real time and a client for its GCS link.
    pub fn start(speed: f64, mission: Option<std::path::PathBuf>) -> Gcs {
        Self::start_with(speed, mission, |_| {})
    }

    pub fn start_with(
        speed: f64,
        mission: Option<std::path::PathBuf>,
        edit: impl FnOnce(&mut Config),
    ) -> Gcs {
        let sock = UdpSocket::bind("127.0.0.1:0").expect("bind client");
        let api_sink = UdpSocket::bind("127.0.0.1:0").expect("bind sink");
        let mut config = config_for(sock.local_addr().unwrap(), api_sink.local_addr().unwrap());
        edit(&mut config);
        let sitl = Sitl::start(SitlOptions {
            config,
            speed,
            mission,
            out_dir: None,
            duration_s: None,
            faults: Vec::new(),
            foxglove: None,
        })
        .expect("SITL starts");
        let vehicle = sitl.local_addrs[0][0];
        sock.set_read_timeout(Some(Duration::from_millis(50)))
            .unwrap();
        Gcs {
            sock,
            _api_sink: api_sink,
            vehicle,
            seq: 0,
            sitl: Some(sitl),
            log: Vec::new(),
        }
    }

    pub fn send(&mut self, msg: &MavMessage) {
        let header = MavHeader {
            system_id: GCS_SYSID as u32,
            component_id: GCS_COMPID,
            sequence: self.seq,
        };
        self.seq = self.seq.wrapping_add(1);
        let mut buf = Vec::new();
        mavlink::write_versioned_msg(&mut buf, MavlinkVersion::V2, header, msg).expect("encode");
        self.sock.send_to(&buf, self.vehicle).expect("send");
    }

    pub fn send_raw(&mut self, bytes: &[u8]) {
        self.sock.send_to(bytes, self.vehicle).expect("send");
    }

    /// Receives the next messages of one datagram (or none within 50 ms).
    fn recv_datagram(&mut self) -> Vec<MavMessage> {
        let mut buf = [0u8; 2048];
        let Ok((n, _)) = self.sock.recv_from(&mut buf) else {
            return Vec::new();
        };
        let mut reader = mavlink::MavlinkReader::new(&buf[..n]);
        let mut out = Vec::new();
        while let Ok((h, m)) = reader.read_any_message::<MavMessage>() {
            assert_eq!(
                (h.system_id, h.component_id),
                (1, 1),
                "every frame comes from sysid 1 / compid 1"
            );
            out.push(m);
        }
        out
    }

    /// Waits up to `timeout_s` wall seconds for a message for which `f` returns Some.
    pub fn wait<T>(
        &mut self,
        timeout_s: f64,
        mut f: impl FnMut(&MavMessage) -> Option<T>,
    ) -> Option<T> {
        let end = Instant::now() + Duration::from_secs_f64(timeout_s);
        while Instant::now() < end {
            for m in self.recv_datagram() {
                let r = f(&m);
                self.log.push((Instant::now(), m));
                if r.is_some() {
                    return r;
                }
            }
        }
        None
    }

    pub fn command(&mut self, command: MavCmd, p: [f32; 7]) -> MavResult {
        self.send(&MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            param1: p[0],
            param2: p[1],
            param3: p[2],
            param4: p[3],
            param5: p[4],
            param6: p[5],
            param7: p[6],
            command,
            target_system: 1,
            target_component: 1,
            confirmation: 0,
        }));
        self.wait(5.0, |m| match m {
            MavMessage::COMMAND_ACK(a) if a.command == command => Some(a.result),
            _ => None,
        })
        .unwrap_or_else(|| panic!("no COMMAND_ACK for {command:?}"))
    }

    pub fn set_mode(&mut self, main: u8, sub: u8) -> MavResult {
        self.command(
            MavCmd::MAV_CMD_DO_SET_MODE,
            [1.0, main as f32, sub as f32, 0.0, 0.0, 0.0, 0.0],
        )
    }

    pub fn heartbeat(&mut self) -> HEARTBEAT_DATA {
        self.wait(5.0, |m| match m {
            MavMessage::HEARTBEAT(h) => Some(h.clone()),
            _ => None,
        })
        .expect("heartbeat")
    }

    /// Waits for a GLOBAL_POSITION_INT matching `f`.
    pub fn wait_position(
        &mut self,
        timeout_s: f64,
        mut f: impl FnMut(&GLOBAL_POSITION_INT_DATA) -> bool,
    ) -> Option<GLOBAL_POSITION_INT_DATA> {
        self.wait(timeout_s, |m| match m {
            MavMessage::GLOBAL_POSITION_INT(p) if f(p) => Some(p.clone()),
            _ => None,
        })
    }

    pub fn wait_disarmed(&mut self, timeout_s: f64) -> bool {
        self.wait(timeout_s, |m| match m {
            MavMessage::HEARTBEAT(h)
                if !h
                    .base_mode
                    .contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED) =>
            {
                Some(())
            }
            _ => None,
        })
        .is_some()
    }

    pub fn wait_mode(&mut self, timeout_s: f64, custom_mode: u32) -> bool {
        self.wait(timeout_s, |m| match m {
            MavMessage::HEARTBEAT(h) if h.custom_mode == custom_mode => Some(()),
            _ => None,
        })
        .is_some()
    }

    pub fn latest_named(&self, name: &str) -> Option<f32> {
        self.log.iter().rev().find_map(|(_, m)| match m {
            MavMessage::NAMED_VALUE_FLOAT(n) if n.name.to_str().ok() == Some(name) => Some(n.value),
            _ => None,
        })
    }

    pub fn arm_and_take_off(&mut self, height_m: f32) {
        assert_eq!(
            self.command(
                MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
                [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
            ),
            MavResult::MAV_RESULT_ACCEPTED
        );
        assert_eq!(
            self.command(
                MavCmd::MAV_CMD_NAV_TAKEOFF,
                [0.0, 0.0, 0.0, f32::NAN, f32::NAN, f32::NAN, height_m]
            ),
            MavResult::MAV_RESULT_ACCEPTED
        );
        let target_mm = (height_m * 1000.0) as i32;
        self.wait_position(30.0, |p| (p.relative_alt - target_mm).abs() < 50)
            .expect("reaches takeoff height");
        assert!(self.wait_mode(10.0, HOLD), "HOLD after takeoff");
    }

    pub fn stop(&mut self) -> Option<tiltsim::link::RunStats> {
        self.sitl.take().and_then(|s| s.stop().into_iter().next())
    }
}

impl Drop for Gcs {
    fn drop(&mut self) {
        self.stop();
    }
}

pub const HOLD: u32 = 0x0304_0000;
pub const MISSION: u32 = 0x0404_0000;
pub const RTL: u32 = 0x0504_0000;
pub const LAND: u32 = 0x0604_0000;
pub const OFFBOARD: u32 = 0x0006_0000;

pub fn param_id(name: &str) -> mavlink::types::CharArray<16> {
    name.into()
}

/// The vehicle's sim time stamp of a message, ms since boot, for the messages that carry one.
pub fn time_boot_ms(m: &MavMessage) -> Option<u32> {
    match m {
        MavMessage::SYSTEM_TIME(d) => Some(d.time_boot_ms),
        MavMessage::ATTITUDE(d) => Some(d.time_boot_ms),
        MavMessage::ATTITUDE_QUATERNION(d) => Some(d.time_boot_ms),
        MavMessage::GLOBAL_POSITION_INT(d) => Some(d.time_boot_ms),
        MavMessage::LOCAL_POSITION_NED(d) => Some(d.time_boot_ms),
        _ => None,
    }
}

/// Where a message sits on the vehicle's clock, from the order of the stream: it was sent no
/// earlier than the stamp of the last stamped message before it, and no later than the stamp
/// of the first one after it (ms; `None` when there is none on that side).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimWindow {
    pub after_ms: Option<u32>,
    pub before_ms: Option<u32>,
}

impl Gcs {
    pub fn set_param(&mut self, name: &str, v: f32) {
        self.send(&MavMessage::PARAM_SET(PARAM_SET_DATA {
            param_value: v,
            target_system: 1,
            target_component: 1,
            param_id: param_id(name),
            param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
        }));
        assert!(
            self.wait(10.0, |m| {
                matches!(m, MavMessage::PARAM_VALUE(p) if p.param_id.to_str().is_ok_and(|s| s == name))
                    .then_some(())
            })
            .is_some(),
            "PARAM_VALUE echo of {name}"
        );
    }

    /// Reads every datagram already queued on the socket into `log`, without waiting.
    pub fn drain(&mut self) {
        self.sock.set_nonblocking(true).expect("nonblocking");
        loop {
            let mut buf = [0u8; 2048];
            let Ok((n, _)) = self.sock.recv_from(&mut buf) else {
                break;
            };
            let mut reader = mavlink::MavlinkReader::new(&buf[..n]);
            while let Ok((_, m)) = reader.read_any_message::<MavMessage>() {
                self.log.push((Instant::now(), m));
            }
        }
        self.sock.set_nonblocking(false).expect("blocking");
    }

    /// The latest sim time stamp received so far, ms.
    pub fn last_sim_ms(&self) -> Option<u32> {
        self.log.iter().rev().find_map(|(_, m)| time_boot_ms(m))
    }

    /// Waits (up to `wall_timeout_s`) until the vehicle's clock has passed `t_ms`; returns
    /// the stamp that showed it.
    pub fn wait_sim_ms(&mut self, t_ms: u32, wall_timeout_s: f64) -> Option<u32> {
        self.wait(wall_timeout_s, |m| time_boot_ms(m).filter(|t| *t >= t_ms))
    }

    /// An upper bound on the sim time at which the vehicle had handled everything sent so far:
    /// a PARAM_REQUEST_READ is answered after the earlier datagrams, and the first stamp after
    /// its answer was sent later still.
    pub fn sync_sim_ms(&mut self) -> u32 {
        self.send(&MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
            param_index: -1,
            param_id: param_id("COM_DL_LOSS_T"),
            target_system: 1,
            target_component: 1,
        }));
        self.wait(10.0, |m| {
            matches!(m, MavMessage::PARAM_VALUE(_)).then_some(())
        })
        .expect("PARAM_VALUE answers PARAM_REQUEST_READ");
        self.wait(10.0, time_boot_ms).expect("a stamped message")
    }

    /// Every logged message matching `f`, with its place on the vehicle's clock.
    pub fn on_sim_clock(&self, f: impl Fn(&MavMessage) -> bool) -> Vec<(SimWindow, MavMessage)> {
        let stamps: Vec<Option<u32>> = self.log.iter().map(|(_, m)| time_boot_ms(m)).collect();
        let mut out = Vec::new();
        for (i, (_, m)) in self.log.iter().enumerate() {
            if f(m) {
                let after_ms = stamps[..i].iter().rev().find_map(|t| *t);
                let before_ms = stamps[i + 1..].iter().find_map(|t| *t);
                out.push((
                    SimWindow {
                        after_ms,
                        before_ms,
                    },
                    m.clone(),
                ));
            }
        }
        out
    }
}

impl Gcs {
    /// Sends `msgs` every ~20 ms of wall time until the vehicle's clock has passed `t_ms`
    /// (panics after `wall_timeout_s`). Returns the last stamp seen.
    pub fn stream_until_sim_ms(
        &mut self,
        msgs: &[&MavMessage],
        t_ms: u32,
        wall_timeout_s: f64,
    ) -> u32 {
        let end = Instant::now() + Duration::from_secs_f64(wall_timeout_s);
        loop {
            for m in msgs {
                self.send(m);
            }
            self.wait(0.02, |_| None::<()>);
            if let Some(t) = self.last_sim_ms().filter(|t| *t >= t_ms) {
                return t;
            }
            assert!(
                Instant::now() < end,
                "the vehicle's clock reaches {t_ms} ms"
            );
        }
    }
}
