//! `tiltsim bench --swarm N,...`: is a swarm of N vehicles real time with full telemetry?
//!
//! Starts [`Sitl::start_swarm`] in this process with every stream at its configured rate and a
//! listener in the place of the ground stations: one socket for every GCS link (QGC on 14550
//! sees all vehicles on one port) and one per vehicle for the API links (one MAVSDK each, PX4's
//! 14540 + i). The listener counts frames per vehicle, link and message id in a window that
//! leaves out the start, and compares them with rate x window x frames per period.

use std::collections::HashMap;
use std::net::{SocketAddr, UdpSocket as StdUdpSocket};
use std::time::{Duration, Instant};

use serde::Serialize;

use crate::config::Config;
use crate::link::streams::Stream;
use crate::link::telemetry::frames_per_period;
use crate::link::{Sitl, SitlOptions, SwarmStats};

/// The counting window starts this long after the swarm and ends this long before its end, s.
const WINDOW_MARGIN_S: f64 = 1.5;
/// Streams expected to deliver fewer frames than this in the window are not compared (one
/// frame more or less would already be 10 %).
const MIN_EXPECTED_FRAMES: f64 = 20.0;
/// Real time: every vehicle reaches at least this speed and never lags more than
/// [`MAX_LAG_S`] behind the wall clock; full telemetry: every stream within this ratio.
pub const MIN_SPEED: f64 = 0.99;
pub const MAX_LAG_S: f64 = 0.1;
pub const RATE_TOLERANCE: f64 = 0.1;

#[derive(Clone, Debug, Serialize)]
pub struct SwarmBench {
    pub vehicles: usize,
    pub seconds: f64,
    /// Speed of the slowest vehicle (sim time / wall time).
    pub slowest_speed: f64,
    /// Largest lag behind the wall clock over all sim threads, ms.
    pub max_lag_ms: f64,
    /// Mean busy fraction of the sim threads.
    pub sim_busy_fraction: f64,
    /// CPU time of this whole process (sim, transport and listener threads) per wall second,
    /// in cores; `None` where /proc/self/stat is missing.
    pub process_cpu_cores: Option<f64>,
    /// Frames per second the listener received, all vehicles.
    pub frames_per_s_received: f64,
    /// Frames dropped between the threads (queues full), all vehicles.
    pub frames_dropped: u64,
    /// Smallest and largest received / expected over every vehicle, link and stream.
    pub min_rate_ratio: f64,
    pub max_rate_ratio: f64,
    /// Where the smallest ratio was: "vehicle 3 api attitude".
    pub worst_stream: String,
    pub real_time: bool,
    pub full_telemetry: bool,
}

/// Frame counts per (system id, message id) of one listener socket.
type Counts = HashMap<(u8, u32), u64>;

/// User + system CPU seconds of this process so far (Linux: /proc/self/stat, USER_HZ = 100).
fn process_cpu_s() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the ")" that closes the command name; utime and stime are fields 14 and 15.
    let rest = stat.rsplit_once(')')?.1;
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

/// A listener socket on 127.0.0.1:`port` with a 4 MiB receive buffer: the vehicles of a swarm
/// step in lockstep, so their frames arrive in bursts that the default buffer (208 KiB) drops.
fn bind_listener(port: u16) -> std::io::Result<StdUdpSocket> {
    use socket2::{Domain, Protocol, Socket, Type};
    let s = Socket::new(Domain::IPV4, Type::DGRAM, Some(Protocol::UDP))?;
    s.set_recv_buffer_size(4 << 20)?;
    s.bind(&SocketAddr::from(([127, 0, 0, 1], port)).into())?;
    Ok(s.into())
}

/// `count` consecutive free UDP ports (the API links send to base + i).
fn bind_consecutive(count: usize) -> std::io::Result<(u16, Vec<StdUdpSocket>)> {
    for base in (40_000u16..60_000).step_by(499) {
        let socks: Result<Vec<_>, _> = (0..count as u16).map(|i| bind_listener(base + i)).collect();
        if let Ok(s) = socks {
            return Ok((base, s));
        }
    }
    Err(std::io::Error::new(
        std::io::ErrorKind::AddrInUse,
        format!("no {count} consecutive free UDP ports in 40000..60000"),
    ))
}

/// Counts MAVLink 2 frames (one per datagram, as the vehicle sends them) arriving in
/// `[from, to)` on every socket; returns the counts per socket.
fn listen(socks: Vec<StdUdpSocket>, from: Instant, to: Instant) -> std::io::Result<Vec<Counts>> {
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()?;
    rt.block_on(async move {
        let mut tasks = Vec::new();
        for s in socks {
            s.set_nonblocking(true)?;
            let s = tokio::net::UdpSocket::from_std(s)?;
            tasks.push(tokio::spawn(async move {
                let mut counts = Counts::new();
                let mut buf = [0u8; 512];
                let end = tokio::time::Instant::from_std(to);
                while let Ok(r) = tokio::time::timeout_at(end, s.recv(&mut buf)).await {
                    let Ok(n) = r else { continue };
                    if n >= 10 && buf[0] == 0xFD && Instant::now() >= from {
                        let id = u32::from_le_bytes([buf[7], buf[8], buf[9], 0]);
                        *counts.entry((buf[5], id)).or_default() += 1;
                    }
                }
                counts
            }));
        }
        let mut all = Vec::new();
        for t in tasks {
            all.push(t.await.unwrap_or_default());
        }
        Ok(all)
    })
}

/// Runs `count` vehicles for `seconds` of real time and measures them.
pub fn run_swarm_bench(
    config: &Config,
    count: usize,
    seconds: f64,
) -> Result<SwarmBench, Box<dyn std::error::Error + Send + Sync>> {
    if seconds < 2.0 * WINDOW_MARGIN_S + 2.0 {
        return Err(format!(
            "--seconds must be at least {} for the swarm bench",
            2.0 * WINDOW_MARGIN_S + 2.0
        )
        .into());
    }
    let gcs = bind_listener(0)?;
    let (api_base, api) = bind_consecutive(count)?;
    let mut c = config.clone();
    let gcs_addr = gcs.local_addr()?;
    for e in &mut c.link.endpoints {
        e.local_port = 0;
        e.remote = match e.name.as_str() {
            // LinkConfig::for_instance adds i to the API remote port.
            "api" => SocketAddr::from(([127, 0, 0, 1], api_base)),
            _ => gcs_addr,
        };
    }
    let links: Vec<(String, Vec<f64>)> = c
        .link
        .endpoints
        .iter()
        .map(|e| (e.name.clone(), e.rates_hz.clone()))
        .collect();
    let first_sysid = c.link.system_id;

    let cpu_start = process_cpu_s();
    let start = Instant::now();
    let from = start + Duration::from_secs_f64(WINDOW_MARGIN_S);
    let to = start + Duration::from_secs_f64(seconds - WINDOW_MARGIN_S);
    let mut socks = vec![gcs];
    socks.extend(api);
    let listener = std::thread::spawn(move || listen(socks, from, to));
    let sitl = Sitl::start_swarm(
        SitlOptions {
            config: c,
            speed: 1.0,
            mission: None,
            out_dir: None,
            duration_s: Some(seconds),
            faults: Vec::new(),
            foxglove: None,
        },
        count,
    )?;
    while !sitl.is_finished() {
        std::thread::sleep(Duration::from_millis(50));
    }
    let stats = sitl.stop();
    let wall = start.elapsed().as_secs_f64();
    let process_cpu_cores = cpu_start
        .zip(process_cpu_s())
        .map(|(a, b)| (b - a) / wall.max(1e-9));
    let counts = listener
        .join()
        .map_err(|_| "the listener thread panicked")??;
    let window = seconds - 2.0 * WINDOW_MARGIN_S;

    // Per vehicle and link: which socket heard it.
    let (gcs_counts, api_counts) = counts.split_first().ok_or("no listener counts")?;
    let mut ratios = Vec::new();
    for v in 0..count {
        let sysid = first_sysid.wrapping_add(v as u8);
        for (name, rates) in &links {
            let heard = if name == "api" {
                api_counts.get(v)
            } else {
                Some(gcs_counts)
            };
            for (k, s) in Stream::ALL.into_iter().enumerate() {
                let expected =
                    rates.get(k).copied().unwrap_or(0.0) * window * frames_per_period(s) as f64;
                if expected < MIN_EXPECTED_FRAMES {
                    continue;
                }
                let got = heard
                    .and_then(|c| c.get(&(sysid, s.message_id())))
                    .copied()
                    .unwrap_or(0);
                ratios.push((
                    got as f64 / expected,
                    format!("vehicle {v} {name} {}", s.key()),
                ));
            }
        }
    }
    let min = ratios
        .iter()
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .cloned()
        .unwrap_or((0.0, String::new()));
    let max_ratio = ratios.iter().map(|r| r.0).fold(0.0, f64::max);
    let received: u64 = counts.iter().flat_map(|c| c.values()).sum();
    let sw = SwarmStats::of(&stats);
    Ok(SwarmBench {
        vehicles: count,
        seconds,
        slowest_speed: sw.slowest_speed,
        max_lag_ms: sw.max_lag_s * 1e3,
        sim_busy_fraction: sw.busy_fraction,
        process_cpu_cores,
        frames_per_s_received: received as f64 / window,
        frames_dropped: sw.dropped,
        min_rate_ratio: min.0,
        max_rate_ratio: max_ratio,
        worst_stream: min.1,
        real_time: sw.vehicles == count
            && sw.slowest_speed >= MIN_SPEED
            && sw.max_lag_s <= MAX_LAG_S,
        full_telemetry: !ratios.is_empty()
            && min.0 >= 1.0 - RATE_TOLERANCE
            && max_ratio <= 1.0 + RATE_TOLERANCE,
    })
}
