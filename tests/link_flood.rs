//! Flood: four clients send valid and garbage MAVLink to both links as fast as loopback allows
//! while a ground station (GCS link) and an offboard API client (API link) watch a hovering
//! vehicle. The physics stays real time, every telemetry stream stays within 10 % of its rate,
//! commands are answered, and memory stays bounded. Run with `--nocapture` to see the rates.
#![allow(deprecated)]

use std::collections::HashMap;
use std::net::{SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use mavlink::dialects::common::*;
use mavlink::{MavHeader, MavlinkVersion};
use tiltsim::config::default_config;
use tiltsim::link::streams::Stream;
use tiltsim::link::telemetry::frames_per_period;
use tiltsim::link::{Sitl, SitlOptions};

const FLOODERS_PER_LINK: usize = 2;
const FLOOD_S: f64 = 8.0;
/// Telemetry is counted from this long after the flood starts until this long before it ends.
const MARGIN_S: f64 = 1.0;

fn frame(sysid: u8, msg: &MavMessage) -> Vec<u8> {
    let header = MavHeader {
        system_id: sysid.into(),
        component_id: 190,
        sequence: 0,
    };
    let mut buf = Vec::new();
    mavlink::write_versioned_msg(&mut buf, MavlinkVersion::V2, header, msg).expect("encode");
    buf
}

fn command(cmd: MavCmd, target: u8, p1: f32) -> MavMessage {
    MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        param1: p1,
        command: cmd,
        target_system: target,
        target_component: 1,
        ..Default::default()
    })
}

/// What a flooder sends, in turn: valid requests with replies, commands for another vehicle
/// (a DISARM among them, which must not act), truncated frames and random bytes.
fn flood_payloads() -> Vec<Vec<u8>> {
    let valid = [
        MavMessage::HEARTBEAT(HEARTBEAT_DATA::default()),
        MavMessage::PARAM_REQUEST_LIST(PARAM_REQUEST_LIST_DATA {
            target_system: 1,
            target_component: 1,
        }),
        MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
            param_index: 3,
            target_system: 1,
            target_component: 1,
            ..Default::default()
        }),
        MavMessage::MISSION_REQUEST_LIST(MISSION_REQUEST_LIST_DATA {
            target_system: 1,
            target_component: 1,
            ..Default::default()
        }),
        MavMessage::PING(PING_DATA::default()),
        command(MavCmd::MAV_CMD_REQUEST_MESSAGE, 1, 148.0),
        command(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, 7, 0.0),
    ];
    let mut out: Vec<Vec<u8>> = valid.iter().map(|m| frame(200, m)).collect();
    let mut rng = 0x2545_f491_4f6c_dd1du64;
    for k in 0..32 {
        if k % 2 == 0 {
            let f = &out[k % valid.len()];
            out.push(f[..f.len() / 2].to_vec());
        }
        let len = 1 + (k * 37) % 300;
        out.push(
            (0..len)
                .map(|_| {
                    rng ^= rng << 13;
                    rng ^= rng >> 7;
                    rng ^= rng << 17;
                    rng as u8
                })
                .collect(),
        );
    }
    out
}

/// Sends `payloads` in turn to `to` until `stop`; returns datagrams sent.
fn flood(to: SocketAddr, payloads: Vec<Vec<u8>>, stop: Arc<AtomicBool>) -> u64 {
    let sock = UdpSocket::bind("127.0.0.1:0").expect("bind flooder");
    let mut sent = 0u64;
    while !stop.load(Ordering::Relaxed) {
        for p in &payloads {
            if sock.send_to(p, to).is_ok() {
                sent += 1;
            }
        }
    }
    sent
}

/// Every frame from system 1 that a watcher's socket received, with its arrival time.
type Heard = Arc<Mutex<Vec<(Instant, MavMessage)>>>;

fn watch(sock: UdpSocket, heard: Heard, stop: Arc<AtomicBool>) {
    sock.set_read_timeout(Some(Duration::from_millis(20)))
        .expect("timeout");
    let mut buf = [0u8; 2048];
    while !stop.load(Ordering::Relaxed) {
        let Ok(n) = sock.recv(&mut buf) else { continue };
        let now = Instant::now();
        let mut r = mavlink::MavlinkReader::new(&buf[..n]);
        while let Ok((h, m)) = r.read_any_message::<MavMessage>() {
            if h.system_id == 1
                && let Ok(mut v) = heard.lock()
            {
                v.push((now, m));
            }
        }
    }
}

/// A client of one link: a socket that sends (commands, its 1 Hz heartbeat) and a thread that
/// records what comes back.
struct Client {
    sock: UdpSocket,
    vehicle: SocketAddr,
    heard: Heard,
}

impl Client {
    fn new(sock: UdpSocket, vehicle: SocketAddr, stop: &Arc<AtomicBool>) -> Client {
        let heard: Heard = Arc::default();
        let (s, h, st) = (sock.try_clone().unwrap(), heard.clone(), stop.clone());
        std::thread::spawn(move || watch(s, h, st));
        Client {
            sock,
            vehicle,
            heard,
        }
    }
    fn send(&self, msg: &MavMessage) {
        self.sock.send_to(&frame(255, msg), self.vehicle).unwrap();
    }
    fn heartbeat(&self) {
        self.send(&MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            mavtype: MavType::MAV_TYPE_GCS,
            autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
            ..Default::default()
        }));
    }
    fn find<T>(&self, after: Instant, f: impl Fn(&MavMessage) -> Option<T>) -> Option<T> {
        let v = self.heard.lock().unwrap();
        v.iter()
            .filter(|(t, _)| *t >= after)
            .find_map(|(_, m)| f(m))
    }
    /// Sends a command and waits for its ACK as MAVSDK does: 0.5 s, 3 tries. Returns the
    /// latency from the first try and the tries used.
    fn command(&self, cmd: MavCmd, p1: f32, p7: f32) -> Option<(Duration, u32)> {
        let start = Instant::now();
        for attempt in 1..=3 {
            let sent = Instant::now();
            self.send(&MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
                param1: p1,
                param7: p7,
                command: cmd,
                target_system: 1,
                target_component: 1,
                confirmation: attempt as u8 - 1,
                ..Default::default()
            }));
            while sent.elapsed() < Duration::from_millis(500) {
                let ack = self.find(sent, |m| match m {
                    MavMessage::COMMAND_ACK(a) if a.command == cmd => Some(a.result),
                    _ => None,
                });
                if let Some(r) = ack {
                    assert_eq!(r, MavResult::MAV_RESULT_ACCEPTED, "{cmd:?}");
                    return Some((start.elapsed(), attempt));
                }
                std::thread::sleep(Duration::from_millis(2));
            }
        }
        None
    }
    /// Frames per message id received in [from, to).
    fn counts(&self, from: Instant, to: Instant) -> HashMap<u32, f64> {
        let mut c = HashMap::new();
        for (t, m) in self.heard.lock().unwrap().iter() {
            if *t >= from && *t < to {
                *c.entry(mavlink::Message::message_id(m)).or_insert(0.0) += 1.0;
            }
        }
        c
    }
}

fn rss_kib() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmRSS:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

#[test]
fn a_flood_of_valid_and_garbage_traffic_leaves_physics_telemetry_and_commands_intact() {
    let gcs_sock = UdpSocket::bind("127.0.0.1:0").unwrap();
    let api_sock = UdpSocket::bind("127.0.0.1:0").unwrap();
    let mut config = default_config().unwrap();
    config.link.endpoints[0].local_port = 0;
    config.link.endpoints[0].remote = gcs_sock.local_addr().unwrap();
    config.link.endpoints[1].local_port = 0;
    config.link.endpoints[1].remote = api_sock.local_addr().unwrap();
    let rates: Vec<(String, Vec<f64>)> = config
        .link
        .endpoints
        .iter()
        .map(|e| (e.name.clone(), e.rates_hz.clone()))
        .collect();
    let sitl = Sitl::start(SitlOptions {
        config,
        speed: 1.0,
        mission: None,
        out_dir: None,
        duration_s: None,
        faults: Vec::new(),
    })
    .expect("SITL starts");
    let stop = Arc::new(AtomicBool::new(false));
    let addrs = sitl.local_addrs[0].clone();
    let gcs = Client::new(gcs_sock, addrs[0], &stop);
    let api = Client::new(api_sock, addrs[1], &stop);

    // Hover at 2 m before the flood.
    gcs.heartbeat();
    api.heartbeat();
    gcs.command(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, 1.0, 0.0)
        .expect("arm ACK");
    gcs.command(MavCmd::MAV_CMD_NAV_TAKEOFF, 0.0, 2.0)
        .expect("takeoff ACK");
    let up = Instant::now() + Duration::from_secs(20);
    let altitude = |c: &Client, after: Instant| {
        let v = c.heard.lock().unwrap();
        v.iter()
            .rev()
            .filter(|(t, _)| *t >= after)
            .find_map(|(_, m)| match m {
                MavMessage::GLOBAL_POSITION_INT(p) => Some(p.relative_alt as f64 / 1000.0),
                _ => None,
            })
    };
    while Instant::now() < up
        && altitude(&gcs, Instant::now() - Duration::from_millis(300))
            .is_none_or(|h| (h - 2.0).abs() > 0.02)
    {
        std::thread::sleep(Duration::from_millis(50));
    }
    std::thread::sleep(Duration::from_secs(2));

    let rss_before = rss_kib();
    let flood_stop = Arc::new(AtomicBool::new(false));
    let t0 = Instant::now();
    let flooders: Vec<_> = addrs
        .iter()
        .flat_map(|a| std::iter::repeat_n(*a, FLOODERS_PER_LINK))
        .map(|to| {
            let s = flood_stop.clone();
            std::thread::spawn(move || flood(to, flood_payloads(), s))
        })
        .collect();
    let mut answered = Vec::new();
    let mut rss_peak = rss_before;
    while t0.elapsed().as_secs_f64() < FLOOD_S {
        gcs.heartbeat();
        api.heartbeat();
        answered.push(gcs.command(MavCmd::MAV_CMD_REQUEST_MESSAGE, 148.0, 0.0));
        answered.push(api.command(MavCmd::MAV_CMD_REQUEST_MESSAGE, 148.0, 0.0));
        rss_peak = rss_peak.max(rss_kib());
        std::thread::sleep(Duration::from_millis(400));
    }
    flood_stop.store(true, Ordering::Relaxed);
    let flood_s = t0.elapsed().as_secs_f64();
    let sent: u64 = flooders.into_iter().map(|h| h.join().unwrap()).sum();
    let (from, to) = (
        t0 + Duration::from_secs_f64(MARGIN_S),
        t0 + Duration::from_secs_f64(FLOOD_S - MARGIN_S),
    );
    let window = (to - from).as_secs_f64();

    // Telemetry: every stream expected >= 20 times in the window, within 10 %.
    let mut report = Vec::new();
    let mut worst: (f64, String) = (f64::INFINITY, String::new());
    let mut best: f64 = 0.0;
    for ((name, r), client) in rates.iter().zip([&gcs, &api]) {
        let counts = client.counts(from, to);
        for (k, s) in Stream::ALL.into_iter().enumerate() {
            let expected = r[k] * window * frames_per_period(s) as f64;
            if expected < 20.0 {
                continue;
            }
            let got = counts.get(&s.message_id()).copied().unwrap_or(0.0);
            let ratio = got / expected;
            if ratio < worst.0 {
                worst = (ratio, format!("{name} {}", s.key()));
            }
            best = best.max(ratio);
            if matches!(s, Stream::Attitude | Stream::GlobalPositionInt) {
                report.push(format!(
                    "{name} {} {:.1} Hz (configured {})",
                    s.key(),
                    got / window / frames_per_period(s) as f64,
                    r[k]
                ));
            }
        }
    }
    // Physics: sim time (SYSTEM_TIME) kept pace with the wall clock, the hover held.
    let boot_ms = |c: &Client, at: Instant| {
        let v = c.heard.lock().unwrap();
        v.iter()
            .filter(|(t, _)| *t >= at)
            .find_map(|(t, m)| match m {
                MavMessage::SYSTEM_TIME(s) => Some((*t, s.time_boot_ms as f64 / 1e3)),
                _ => None,
            })
    };
    let (w0, s0) = boot_ms(&api, from).expect("SYSTEM_TIME");
    let (w1, s1) = boot_ms(&api, to - Duration::from_millis(1500)).expect("SYSTEM_TIME");
    let sim_speed = (s1 - s0) / (w1 - w0).as_secs_f64();
    let heights: Vec<f64> = gcs
        .heard
        .lock()
        .unwrap()
        .iter()
        .filter(|(t, _)| *t >= t0 && *t < to)
        .filter_map(|(_, m)| match m {
            MavMessage::GLOBAL_POSITION_INT(p) => Some(p.relative_alt as f64 / 1000.0),
            _ => None,
        })
        .collect();
    let still_armed = gcs
        .find(to, |m| match m {
            MavMessage::HEARTBEAT(h) => Some(
                h.base_mode
                    .contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED),
            ),
            _ => None,
        })
        .unwrap_or(false);
    stop.store(true, Ordering::Relaxed);
    let stats = sitl.stop().into_iter().next().expect("run stats");
    let ok = answered.iter().filter(|a| a.is_some()).count();
    let worst_latency = answered.iter().flatten().map(|a| a.0).max();
    let retried = answered.iter().flatten().filter(|a| a.1 > 1).count();
    let growth_mib = rss_peak
        .zip(rss_before)
        .map_or(f64::NAN, |(p, b)| (p as f64 - b as f64) / 1024.0);

    println!(
        "flood: {} clients sent {:.0} datagrams/s for {flood_s:.1} s; the vehicle took in {:.0}/s, \
         refused {:.0}/s over their sender's budget, dropped {} for a full queue",
        2 * FLOODERS_PER_LINK,
        sent as f64 / flood_s,
        stats.datagrams_in as f64 / flood_s,
        stats.rate_limited as f64 / flood_s,
        stats.dropped_in
    );
    println!(
        "physics: sim/wall during the flood {sim_speed:.4}, whole run {:.4}, max lag {:.1} ms; \
         height {:.3}..{:.3} m (hold at 2 m)",
        stats.speed(),
        stats.max_lag_s * 1e3,
        heights.iter().copied().fold(f64::INFINITY, f64::min),
        heights.iter().copied().fold(f64::NEG_INFINITY, f64::max)
    );
    println!(
        "telemetry: every stream {:.3}..{best:.3} of its rate (worst {}); {}",
        worst.0,
        worst.1,
        report.join(", ")
    );
    println!(
        "commands: {ok} of {} answered, {retried} needed a retry, slowest {:?}; RSS {:?} -> peak {:?} KiB (+{growth_mib:.1} MiB); bad input {:?}",
        answered.len(),
        worst_latency,
        rss_before,
        rss_peak,
        stats.bad_input
    );

    assert!(sent as f64 / flood_s > 10_000.0, "the flood is a flood");
    assert!(stats.bad_input.malformed > 100, "{:?}", stats.bad_input);
    assert!(stats.bad_input.other_system > 10, "{:?}", stats.bad_input);
    assert!(
        (sim_speed - 1.0).abs() < 0.02,
        "sim time kept pace: {sim_speed}"
    );
    assert!(stats.speed() > 0.99 && stats.max_lag_s < 0.1, "{stats:?}");
    assert!(
        heights.len() > 20 && heights.iter().all(|h| (h - 2.0).abs() < 0.05),
        "hover held: {heights:?}"
    );
    assert!(still_armed, "the DISARM for system 7 did not act");
    assert!(
        worst.0 >= 0.9 && best <= 1.1,
        "telemetry within 10 %: {worst:?}, best {best}"
    );
    assert_eq!(ok, answered.len(), "every command answered");
    assert!(growth_mib < 64.0, "memory bounded: +{growth_mib} MiB");
}
