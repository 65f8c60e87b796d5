//! Flood: four clients send valid and garbage MAVLink to both links as fast as loopback allows
//! while a ground station (GCS link) and an offboard API client (API link) watch a hovering
//! vehicle.
//!
//! The test judges on the vehicle's clock and by message order only (four flooder threads share
//! the machine's cores, so wall-clock rates say more about the machine than about the vehicle):
//! the vehicle keeps hovering, keeps streaming, answers every command, ignores the DISARM meant
//! for another system, and its sim thread does not panic. The load figures (datagram rates,
//! sim/wall speed, lag, stream rates, command latency) are a benchmark:
//! `tools/bench-link-flood.sh` runs the ignored `flood_benchmark` and prints them.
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
/// The benchmark floods this many wall seconds.
const FLOOD_S: f64 = 8.0;
/// The test floods until the vehicle's clock has advanced this far, ms.
const FLOOD_SIM_MS: u32 = 6000;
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
    /// Sends a command and waits for its ACK, `try_s` wall seconds per try, 3 tries (MAVSDK: 0.5
    /// s). Returns the latency from the first try and the tries used.
    fn command(&self, cmd: MavCmd, p1: f32, p7: f32, try_s: f64) -> Option<(Duration, u32)> {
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
            while sent.elapsed() < Duration::from_secs_f64(try_s) {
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
    /// The latest sim time stamp received, ms.
    fn sim_ms(&self) -> Option<u32> {
        let v = self.heard.lock().unwrap();
        v.iter().rev().find_map(|(_, m)| stamp_ms(m))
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

fn stamp_ms(m: &MavMessage) -> Option<u32> {
    match m {
        MavMessage::SYSTEM_TIME(d) => Some(d.time_boot_ms),
        MavMessage::ATTITUDE(d) => Some(d.time_boot_ms),
        MavMessage::GLOBAL_POSITION_INT(d) => Some(d.time_boot_ms),
        _ => None,
    }
}

fn rss_kib() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmRSS:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// When the flood stops.
#[derive(Clone, Copy)]
enum Until {
    WallSeconds(f64),
    /// The vehicle's clock advanced this far (ms), or the wall timeout (s) ran out.
    SimMs(u32, f64),
}

/// What a flooded hover left behind.
struct Flooded {
    gcs: Client,
    api: Client,
    rates: Vec<(String, Vec<f64>)>,
    stats: Option<tiltsim::link::RunStats>,
    sent: u64,
    /// (wall start, wall end) and (sim start, sim end, ms) of the flood.
    wall: (Instant, Instant),
    sim_ms: (u32, u32),
    answered: Vec<Option<(Duration, u32)>>,
    rss_before: Option<u64>,
    rss_peak: Option<u64>,
}

/// Hovers at 2 m, floods both links, and keeps asking both for a message meanwhile.
fn hover_through_a_flood(until: Until, command_try_s: f64) -> Flooded {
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
        foxglove: None,
    })
    .expect("SITL starts");
    let stop = Arc::new(AtomicBool::new(false));
    let addrs = sitl.local_addrs[0].clone();
    let gcs = Client::new(gcs_sock, addrs[0], &stop);
    let api = Client::new(api_sock, addrs[1], &stop);

    // Hover at 2 m before the flood: judged on the vehicle's clock, 2 s after reaching it.
    gcs.heartbeat();
    api.heartbeat();
    gcs.command(
        MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
        1.0,
        0.0,
        command_try_s,
    )
    .expect("arm ACK");
    gcs.command(MavCmd::MAV_CMD_NAV_TAKEOFF, 0.0, 2.0, command_try_s)
        .expect("takeoff ACK");
    let up = Instant::now() + Duration::from_secs(60);
    let at_height = |c: &Client| {
        let v = c.heard.lock().unwrap();
        v.iter().rev().find_map(|(_, m)| match m {
            MavMessage::GLOBAL_POSITION_INT(p) => Some(
                ((p.relative_alt as f64 / 1000.0 - 2.0).abs() < 0.02).then_some(p.time_boot_ms),
            ),
            _ => None,
        })
    };
    let reached = loop {
        if let Some(Some(t)) = at_height(&gcs) {
            break t;
        }
        assert!(Instant::now() < up, "reaches 2 m");
        std::thread::sleep(Duration::from_millis(20));
    };
    while api.sim_ms().is_none_or(|t| t < reached + 2000) {
        assert!(Instant::now() < up, "the clock runs after takeoff");
        std::thread::sleep(Duration::from_millis(20));
    }

    let rss_before = rss_kib();
    let flood_stop = Arc::new(AtomicBool::new(false));
    let t0 = Instant::now();
    let sim0 = api.sim_ms().expect("stamped telemetry");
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
    let done = |api: &Client| match until {
        Until::WallSeconds(s) => t0.elapsed().as_secs_f64() >= s,
        Until::SimMs(ms, wall_s) => {
            assert!(
                t0.elapsed().as_secs_f64() < wall_s,
                "the vehicle's clock advanced {ms} ms within {wall_s} s of wall time"
            );
            api.sim_ms().is_some_and(|t| t >= sim0 + ms)
        }
    };
    while !done(&api) {
        gcs.heartbeat();
        api.heartbeat();
        answered.push(gcs.command(MavCmd::MAV_CMD_REQUEST_MESSAGE, 148.0, 0.0, command_try_s));
        answered.push(api.command(MavCmd::MAV_CMD_REQUEST_MESSAGE, 148.0, 0.0, command_try_s));
        rss_peak = rss_peak.max(rss_kib());
        std::thread::sleep(Duration::from_millis(400));
    }
    flood_stop.store(true, Ordering::Relaxed);
    let t1 = Instant::now();
    let sim1 = api.sim_ms().expect("stamped telemetry");
    let sent: u64 = flooders.into_iter().map(|h| h.join().unwrap()).sum();
    // a heartbeat after the flood, then stop
    let after = Instant::now();
    while gcs
        .find(after, |m| {
            matches!(m, MavMessage::HEARTBEAT(_)).then_some(())
        })
        .is_none()
    {
        assert!(
            after.elapsed() < Duration::from_secs(30),
            "a heartbeat after the flood"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    stop.store(true, Ordering::Relaxed);
    let stats = sitl.stop().into_iter().next();
    Flooded {
        gcs,
        api,
        rates,
        stats,
        sent,
        wall: (t0, t1),
        sim_ms: (sim0, sim1),
        answered,
        rss_before,
        rss_peak,
    }
}

impl Flooded {
    /// (sim stamp, height) of the GCS link's GLOBAL_POSITION_INT during the flood.
    fn heights(&self) -> Vec<(u32, f64)> {
        let (s0, s1) = self.sim_ms;
        self.gcs
            .heard
            .lock()
            .unwrap()
            .iter()
            .filter_map(|(_, m)| match m {
                MavMessage::GLOBAL_POSITION_INT(p)
                    if p.time_boot_ms >= s0 && p.time_boot_ms <= s1 =>
                {
                    Some((p.time_boot_ms, p.relative_alt as f64 / 1000.0))
                }
                _ => None,
            })
            .collect()
    }

    /// ATTITUDE stamps of one client, in the order received.
    fn attitude_stamps(c: &Client) -> Vec<u32> {
        c.heard
            .lock()
            .unwrap()
            .iter()
            .filter_map(|(_, m)| match m {
                MavMessage::ATTITUDE(a) => Some(a.time_boot_ms),
                _ => None,
            })
            .collect()
    }

    fn growth_mib(&self) -> f64 {
        self.rss_peak
            .zip(self.rss_before)
            .map_or(f64::NAN, |(p, b)| (p as f64 - b as f64) / 1024.0)
    }
}

#[test]
fn a_flood_of_valid_and_garbage_traffic_leaves_the_vehicle_hovering_streaming_and_answering() {
    // Commands get 5 s of wall time per try: the test asks whether they are answered, not how fast.
    let f = hover_through_a_flood(Until::SimMs(FLOOD_SIM_MS, 180.0), 5.0);
    let stats = f
        .stats
        .as_ref()
        .expect("the sim thread ended without a panic");
    assert!(
        f.sent > 10_000,
        "the flood is a flood: {} datagrams",
        f.sent
    );
    assert!(stats.bad_input.malformed > 100, "{:?}", stats.bad_input);
    assert!(stats.bad_input.other_system > 10, "{:?}", stats.bad_input);
    // the hover held over the whole flood (5 Hz on the GCS link: >= 20 positions in 6 s)
    let heights = f.heights();
    assert!(
        heights.len() >= 20 && heights.iter().all(|(_, h)| (h - 2.0).abs() < 0.05),
        "hover held: {heights:?}"
    );
    // streams kept coming, in order: ATTITUDE stamps rise, with no gap of 1 s (15 Hz on the
    // GCS link, 100 Hz on the API link)
    for (name, c) in [("gcs", &f.gcs), ("api", &f.api)] {
        let stamps = Flooded::attitude_stamps(c);
        let during: Vec<u32> = stamps
            .iter()
            .copied()
            .filter(|t| *t >= f.sim_ms.0 && *t <= f.sim_ms.1)
            .collect();
        assert!(
            during.len() > 20,
            "{name}: {} ATTITUDE during the flood",
            during.len()
        );
        for w in stamps.windows(2) {
            assert!(w[1] > w[0], "{name}: ATTITUDE stamps out of order: {w:?}");
        }
        let gap = during.windows(2).map(|w| w[1] - w[0]).max().unwrap_or(0);
        assert!(
            gap < 1000,
            "{name}: ATTITUDE gap of {gap} ms during the flood"
        );
    }
    // the DISARM for system 7 did not act: armed in the first heartbeat after the flood
    let still_armed = f
        .gcs
        .find(f.wall.1, |m| match m {
            MavMessage::HEARTBEAT(h) => Some(
                h.base_mode
                    .contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED),
            ),
            _ => None,
        })
        .expect("a heartbeat after the flood");
    assert!(still_armed, "the DISARM for system 7 did not act");
    let ok = f.answered.iter().filter(|a| a.is_some()).count();
    assert!(f.answered.len() >= 2, "commands were sent during the flood");
    assert_eq!(ok, f.answered.len(), "every command answered");
    assert!(
        f.growth_mib() < 64.0,
        "memory bounded: +{} MiB",
        f.growth_mib()
    );
}

/// The load figures: run by `tools/bench-link-flood.sh` (`--ignored --nocapture`). Prints, asserts
/// nothing about rates: they depend on the machine and on what else runs on it.
#[test]
#[ignore = "benchmark: wall-clock rates under load; run tools/bench-link-flood.sh"]
fn flood_benchmark() {
    // MAVSDK's retry timing: 0.5 s, 3 tries
    let f = hover_through_a_flood(Until::WallSeconds(FLOOD_S), 0.5);
    let (t0, _) = f.wall;
    let flood_s = (f.wall.1 - f.wall.0).as_secs_f64();
    let (from, to) = (
        t0 + Duration::from_secs_f64(MARGIN_S),
        t0 + Duration::from_secs_f64(FLOOD_S - MARGIN_S),
    );
    let window = (to - from).as_secs_f64();
    let mut report = Vec::new();
    let mut worst: (f64, String) = (f64::INFINITY, String::new());
    let mut best: f64 = 0.0;
    for ((name, r), client) in f.rates.iter().zip([&f.gcs, &f.api]) {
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
    let sim_speed = (f.sim_ms.1 - f.sim_ms.0) as f64 / 1e3 / flood_s;
    let heights = f.heights();
    let ok = f.answered.iter().filter(|a| a.is_some()).count();
    let worst_latency = f.answered.iter().flatten().map(|a| a.0).max();
    let retried = f.answered.iter().flatten().filter(|a| a.1 > 1).count();
    let Some(stats) = f.stats.as_ref() else {
        panic!("the sim thread panicked");
    };
    println!(
        "flood: {} clients sent {:.0} datagrams/s for {flood_s:.1} s; the vehicle took in {:.0}/s, \
         refused {:.0}/s over their sender's budget, dropped {} for a full queue",
        2 * FLOODERS_PER_LINK,
        f.sent as f64 / flood_s,
        stats.datagrams_in as f64 / flood_s,
        stats.rate_limited as f64 / flood_s,
        stats.dropped_in
    );
    println!(
        "physics: sim/wall during the flood {sim_speed:.4}, whole run {:.4}, max lag {:.1} ms; \
         height {:.3}..{:.3} m (hold at 2 m)",
        stats.speed(),
        stats.max_lag_s * 1e3,
        heights.iter().map(|h| h.1).fold(f64::INFINITY, f64::min),
        heights
            .iter()
            .map(|h| h.1)
            .fold(f64::NEG_INFINITY, f64::max)
    );
    println!(
        "telemetry (wall-clock rates): every stream {:.3}..{best:.3} of its rate (worst {}); {}",
        worst.0,
        worst.1,
        report.join(", ")
    );
    println!(
        "commands: {ok} of {} answered, {retried} needed a retry, slowest {:?}; RSS {:?} -> peak {:?} KiB (+{:.1} MiB); bad input {:?}",
        f.answered.len(),
        worst_latency,
        f.rss_before,
        f.rss_peak,
        f.growth_mib(),
        stats.bad_input
    );
}
