//! The SITL run: one vehicle or a swarm, each with its own MAVLink links, real-time pacing
//! (`speed` x real time; the sim is the time master), flight log and tlog.
//!
//! Sim threads (one per core at most) each own some vehicles (a [`crate::sim::Runner`] +
//! [`MavVehicle`]); each physics tick a vehicle drains the datagrams that arrived for it (they
//! become commands for the autopilot), steps the runner and queues the frames due. One transport thread ([`super::transport`])
//! moves the bytes of every link. No thread waits for another.

use std::fs::File;
use std::io::BufWriter;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, sync_channel};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use tokio::sync::mpsc;

use super::mission_file;
use super::run_stats::RunStats;
use super::signing::{self, Signing};
use super::swarm::{check_ports, swarm_member};
use super::tlog::{TlogWriter, unix_now_us};
use super::transport::{self, Datagram, LinkIo, TransportStats};
use super::vehicle::{MavVehicle, Piloted};
use crate::config::Config;
use crate::log::FlightLogWriter;
use crate::sim::SimVehicle;
use crate::time::SimTime;

/// Queue lengths between the threads; beyond them data is dropped, never waited for. With
/// [`transport::MAX_DATAGRAM_BYTES`] the inbound queue holds at most 16 MiB.
const INBOUND_QUEUE: usize = 1024;
/// Datagrams a vehicle handles per physics tick (64 000/s at 1 kHz); the rest wait, so a flood
/// cannot stall the physics.
const DATAGRAMS_PER_TICK: usize = 64;
const OUTBOUND_QUEUE: usize = 8192;
/// The sim catches up at most this much sim time between two looks at the clock.
const MAX_BATCH_NS: u64 = 20_000_000;

/// At most this many vehicles in one run: system ids 1..=254 (255 is the GCS's).
pub const MAX_VEHICLES: usize = 254;
/// Swarm vehicles stand this far apart on a grid, m.
pub const SWARM_SPACING_M: f64 = 2.0;
/// Lag is not measured in the first wall seconds (threads and sockets starting).
const LAG_WARMUP_S: f64 = 0.5;

#[derive(Debug, thiserror::Error)]
pub enum SitlError {
    #[error("cannot bind UDP port {port} for link {link}: {source}")]
    Bind {
        link: String,
        port: u16,
        source: std::io::Error,
    },
    #[error("cannot create {path}: {source}")]
    Output {
        path: String,
        source: std::io::Error,
    },
    #[error("{0}")]
    Vehicle(#[from] crate::sim::SimError),
    #[error("mission: {0}")]
    Mission(String),
    #[error("cannot start a thread: {0}")]
    Thread(std::io::Error),
    #[error("signing: {0}")]
    Signing(String),
    #[error("--speed must be > 0, got {0}")]
    Speed(f64),
    #[error("--count must be 1..={MAX_VEHICLES}, got {0}")]
    Count(usize),
    #[error("swarm: {0}")]
    Swarm(String),
    #[error("live view on {host}:{port}: {reason}")]
    LiveView {
        host: String,
        port: u16,
        reason: String,
    },
}

/// How to run.
#[derive(Clone, Debug)]
pub struct SitlOptions {
    /// Configuration, with `link` already adjusted for the instance (a swarm adds vehicle i's
    /// instance offset on top, see [`Sitl::start_swarm`]).
    pub config: Config,
    /// Times real time (1 = real time).
    pub speed: f64,
    /// A mission file (.plan or QGC WPL 110) to load at start.
    pub mission: Option<PathBuf>,
    /// Where this run writes flight.csv and traffic.tlog (`None`: no logs); a swarm writes
    /// vehicle-<i>/ below it.
    pub out_dir: Option<PathBuf>,
    /// Stop after this much sim time, s.
    pub duration_s: Option<f64>,
    /// Actuator faults to inject (`--fault rotor3@t=20s`).
    pub faults: Vec<crate::sim::fault::ScheduledFault>,
    /// Live view (host, port) over the Foxglove WebSocket protocol; vehicle i on port + i.
    pub foxglove: Option<(String, u16)>,
}

/// A running SITL: one vehicle ([`Sitl::start`]) or several ([`Sitl::start_swarm`]).
pub struct Sitl {
    /// Per vehicle, the local address of each link (the ports a client sends to), in config order.
    pub local_addrs: Vec<Vec<SocketAddr>>,
    stop: Arc<AtomicBool>,
    sims: Vec<JoinHandle<Vec<(usize, RunStats)>>>,
    io: Option<JoinHandle<()>>,
}

impl Sitl {
    /// One vehicle: binds its links and starts a sim thread and the transport thread.
    pub fn start(opts: SitlOptions) -> Result<Sitl, SitlError> {
        Self::start_swarm(opts, 1)
    }

    /// `count` vehicles. Vehicle i is PX4 SITL instance i on top of `opts.config`
    /// ([`crate::config::link::LinkConfig::for_instance`]: i is added to the system id, the
    /// local ports and the API port), standing on a grid [`SWARM_SPACING_M`] apart from
    /// `link.start_xy_m`. They share one transport thread and at most one sim thread per core.
    pub fn start_swarm(opts: SitlOptions, count: usize) -> Result<Sitl, SitlError> {
        if !(opts.speed.is_finite() && opts.speed > 0.0) {
            return Err(SitlError::Speed(opts.speed));
        }
        if !(1..=MAX_VEHICLES).contains(&count) {
            return Err(SitlError::Count(count));
        }
        let configs: Vec<Config> = (0..count)
            .map(|i| swarm_member(&opts.config, i, count))
            .collect();
        check_ports(&configs)?;
        let stats: Vec<Arc<TransportStats>> = (0..count).map(|_| Arc::default()).collect();
        let mut links = Vec::new();
        let mut local_addrs = Vec::new();
        let mut loops = Vec::new();
        for (i, config) in configs.iter().enumerate() {
            let out_dir = match &opts.out_dir {
                Some(d) if count > 1 => Some(d.join(format!("vehicle-{i}"))),
                d => d.clone(),
            };
            let (mut lp, io, addrs) = start_vehicle(&opts, config, out_dir.as_deref(), &stats[i])?;
            if let Some((host, base)) = &opts.foxglove {
                let port = base.checked_add(i as u16).ok_or(SitlError::LiveView {
                    host: host.clone(),
                    port: *base,
                    reason: format!("port {base} + vehicle {i} is past 65535"),
                })?;
                let geom = crate::model::Geometry::from_config(&config.vehicle);
                let live = crate::log::live::LiveView::start(host, port, &geom).map_err(|e| {
                    SitlError::LiveView {
                        host: host.clone(),
                        port,
                        reason: e.to_string(),
                    }
                })?;
                tracing::info!(vehicle = i, "live view on ws://{host}:{}", live.port());
                lp.live = Some(live);
            }
            loops.push((i, lp));
            links.extend(io);
            local_addrs.push(addrs);
        }

        let io = std::thread::Builder::new()
            .name("tiltsim-link".into())
            .spawn(move || {
                if let Err(e) = transport::run(links) {
                    tracing::error!(error = %e, "transport stopped");
                }
            })
            .map_err(SitlError::Thread)?;

        let stop = Arc::new(AtomicBool::new(false));
        let threads = std::thread::available_parallelism()
            .map_or(1, |n| n.get())
            .min(count);
        let mut groups: Vec<Vec<(usize, VehicleLoop)>> = (0..threads).map(|_| Vec::new()).collect();
        for (k, l) in loops.into_iter().enumerate() {
            groups[k % threads].push(l);
        }
        let end = opts.duration_s.map(SimTime::from_secs_f64);
        let mut sims = Vec::new();
        for (k, group) in groups.into_iter().enumerate() {
            let (thread_stop, stats, speed) = (stop.clone(), stats.clone(), opts.speed);
            let spawned = std::thread::Builder::new()
                .name(format!("tiltsim-sim-{k}"))
                .spawn(move || {
                    let mut out = run_sim_thread(group, speed, end, &thread_stop);
                    for (i, run) in &mut out {
                        let s = &stats[*i];
                        run.datagrams_in = s.datagrams_in.load(Ordering::Relaxed);
                        run.datagrams_out = s.datagrams_out.load(Ordering::Relaxed);
                        run.dropped_in = s.dropped_in.load(Ordering::Relaxed);
                        run.rate_limited = s.rate_limited.load(Ordering::Relaxed);
                    }
                    out
                });
            match spawned {
                Ok(h) => sims.push(h),
                Err(e) => {
                    // The threads already started must not run on without an owner.
                    stop.store(true, Ordering::Relaxed);
                    return Err(SitlError::Thread(e));
                }
            }
        }
        Ok(Sitl {
            local_addrs,
            stop,
            sims,
            io: Some(io),
        })
    }

    /// True once every sim thread ended (duration reached).
    pub fn is_finished(&self) -> bool {
        self.sims.iter().all(|h| h.is_finished())
    }

    /// Stops all threads, flushes the logs and returns what the run measured, per vehicle in
    /// instance order (the vehicles of a sim thread that panicked are missing).
    pub fn stop(mut self) -> Vec<RunStats> {
        self.stop.store(true, Ordering::Relaxed);
        let mut all = Vec::new();
        for h in self.sims.drain(..) {
            match h.join() {
                Ok(v) => all.extend(v),
                Err(_) => tracing::error!("a sim thread panicked"),
            }
        }
        if let Some(io) = self.io.take() {
            let _ = io.join();
        }
        all.sort_by_key(|(i, _)| *i);
        all.into_iter().map(|(_, s)| s).collect()
    }
}

impl Drop for Sitl {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
    }
}

type Wiring = (VehicleLoop, Vec<LinkIo>, Vec<SocketAddr>);

/// Binds one vehicle's links, opens its logs and builds its sim and MAVLink side.
fn start_vehicle(
    opts: &SitlOptions,
    config: &Config,
    out_dir: Option<&Path>,
    stats: &Arc<TransportStats>,
) -> Result<Wiring, SitlError> {
    let lc = &config.link;
    let key = match lc.signing.key_file.as_str() {
        "" => None,
        f => Some(signing::key_from_file(Path::new(f)).map_err(SitlError::Signing)?),
    };
    let signing = Signing::new(&lc.signing, key, lc.endpoints.len()).map_err(SitlError::Signing)?;
    let mut bound = Vec::new();
    let mut local_addrs = Vec::new();
    for e in &lc.endpoints {
        let bind_error = |source| SitlError::Bind {
            link: e.name.clone(),
            port: e.local_port,
            source,
        };
        let b = transport::bind(e.local_port, e.remote).map_err(bind_error)?;
        let addr = b.socket.local_addr().map_err(bind_error)?;
        tracing::debug!(system_id = lc.system_id, link = e.name, local = %addr, remote = %e.remote, "MAVLink link up");
        local_addrs.push(addr);
        bound.push(b);
    }
    let (flight_log, tlog) = open_logs(config, out_dir)?;

    let (x, y) = (lc.start_xy_m[0], lc.start_xy_m[1]);
    let vehicle = SimVehicle::on_ground(config, x, y, lc.start_yaw_deg.to_radians())?;
    let mut mav = MavVehicle::new(config, unix_now_us());
    let mut runner = mav.runner(config, vehicle).with_log(flight_log);
    if signing.is_enabled() {
        tracing::info!(
            "MAVLink 2 signing on: unsigned frames refused except {:?}",
            lc.signing.allow_unsigned
        );
    }
    mav.set_signing(signing);
    runner.schedule_faults(&opts.faults);
    if let Some(path) = &opts.mission {
        let items = mission_file::load(path).map_err(SitlError::Mission)?;
        let n = items.len();
        mav.load_mission(items, &mut runner)
            .map_err(|e| SitlError::Mission(format!("{}: {e}", path.display())))?;
        tracing::info!(items = n, file = %path.display(), "mission loaded");
    }

    let (to_sim, inbound) = sync_channel::<Datagram>(INBOUND_QUEUE);
    let tlog = tlog.map(|t| Arc::new(Mutex::new(t)));
    let mut senders = Vec::new();
    let mut io = Vec::new();
    for (link, b) in bound.into_iter().enumerate() {
        let (tx, rx) = mpsc::channel::<Vec<u8>>(OUTBOUND_QUEUE);
        senders.push(tx);
        io.push(LinkIo {
            bound: b,
            link,
            to_sim: to_sim.clone(),
            from_sim: rx,
            tlog: tlog.clone(),
            stats: stats.clone(),
        });
    }
    // flight.mcap is made from flight.csv when the run ends (so the two agree row for row)
    let recording = out_dir.filter(|_| lc.flight_log).map(|d| {
        (
            d.to_path_buf(),
            crate::model::Geometry::from_config(&config.vehicle),
        )
    });
    let lp = VehicleLoop {
        runner,
        mav,
        inbound,
        senders,
        dropped_out: 0,
        recording,
        live: None,
    };
    Ok((lp, io, local_addrs))
}

type FlightLog = FlightLogWriter<BufWriter<File>>;
type Tlog = TlogWriter<BufWriter<File>>;

fn open_logs(
    config: &Config,
    dir: Option<&Path>,
) -> Result<(Option<FlightLog>, Option<Tlog>), SitlError> {
    let Some(dir) = dir else {
        return Ok((None, None));
    };
    let create = |name: &str| {
        std::fs::create_dir_all(dir)
            .and_then(|_| File::create(dir.join(name)))
            .map(BufWriter::new)
            .map_err(|source| SitlError::Output {
                path: dir.join(name).display().to_string(),
                source,
            })
    };
    let lc = &config.link;
    let flight = if lc.flight_log {
        let meta = [
            (
                "source",
                format!("tiltsim {} run (MAVLink SITL)", env!("CARGO_PKG_VERSION")),
            ),
            (
                "vehicle",
                "config/vehicle.toml (embedded defaults + overlays)".to_string(),
            ),
            ("setup", config.controller.setup.to_string()),
        ];
        let w = create("flight.csv")?;
        Some(
            FlightLogWriter::new(w, &meta).map_err(|source| SitlError::Output {
                path: "flight.csv".into(),
                source,
            })?,
        )
    } else {
        None
    };
    let tlog = if lc.tlog {
        Some(TlogWriter::new(create("traffic.tlog")?))
    } else {
        None
    };
    Ok((flight, tlog))
}

/// One vehicle in a sim thread: its runner (vehicle, autopilot, faults, battery, flight log),
/// its MAVLink side and its queues.
struct VehicleLoop {
    runner: Piloted<BufWriter<File>>,
    mav: MavVehicle,
    inbound: Receiver<Datagram>,
    senders: Vec<mpsc::Sender<Vec<u8>>>,
    dropped_out: u64,
    /// The log directory and the vehicle, for flight.mcap at the end.
    recording: Option<(PathBuf, crate::model::Geometry)>,
    live: Option<crate::log::live::LiveView>,
}

impl VehicleLoop {
    fn tick(&mut self) {
        for _ in 0..DATAGRAMS_PER_TICK {
            let Ok((link, bytes)) = self.inbound.try_recv() else {
                break;
            };
            self.mav.receive(link, &bytes, &mut self.runner);
        }
        if let Err(e) = self.mav.tick(&mut self.runner) {
            tracing::warn!(error = %e, "flight log write failed; logging stops");
        }
        if let Some(live) = &mut self.live
            && live.due(self.runner.time().as_secs_f64())
        {
            live.publish(&self.runner.vehicle().telemetry());
        }
        for o in self.mav.take_outgoing() {
            if let Some(tx) = self.senders.get(o.link)
                && tx.try_send(o.bytes).is_err()
            {
                self.dropped_out += 1;
            }
        }
    }

    /// Steps until sim time reaches `until`.
    fn advance(&mut self, until: SimTime) {
        while self.runner.time() < until {
            self.tick();
        }
    }

    /// Flushes the log, closes the links (which ends their transport tasks) and reports.
    fn finish(&mut self, wall_s: f64, busy_fraction: f64, max_lag_s: f64) -> RunStats {
        let _ = self.runner.flush();
        if let Some((dir, geom)) = &self.recording {
            let made = crate::log::reader::FlightLog::read(&dir.join("flight.csv"))
                .map_err(|e| e.to_string())
                .and_then(|log| {
                    crate::log::mcap::write_flight_log(&log, geom, &dir.join("flight.mcap"))
                        .map_err(|e| e.to_string())
                });
            if let Err(e) = made {
                tracing::warn!("no flight.mcap in {}: {e}", dir.display());
            }
        }
        if let Some(live) = self.live.take() {
            live.stop();
        }
        self.senders.clear();
        RunStats {
            sim_time_s: self.runner.time().as_secs_f64(),
            wall_time_s: wall_s,
            busy_fraction,
            max_lag_s,
            bad_input: self.mav.bad_input(),
            datagrams_in: 0,
            datagrams_out: 0,
            dropped_in: 0,
            rate_limited: 0,
            dropped_out: self.dropped_out,
        }
    }
}

/// One sim thread: keeps its vehicles at `speed` x wall time, each at most [`MAX_BATCH_NS`]
/// per pass so that none starves the others, until `stop` or `end`.
fn run_sim_thread(
    mut group: Vec<(usize, VehicleLoop)>,
    speed: f64,
    end: Option<SimTime>,
    stop: &AtomicBool,
) -> Vec<(usize, RunStats)> {
    let start = Instant::now();
    let mut busy = Duration::ZERO;
    let mut max_lag = SimTime::ZERO;
    while !stop.load(Ordering::Relaxed) {
        let work = Instant::now();
        let wall = start.elapsed().as_secs_f64();
        let mut target = SimTime::from_secs_f64(wall * speed);
        if let Some(e) = end {
            target = target.min(e);
        }
        let behind = group
            .iter()
            .map(|(_, l)| l.runner.time())
            .min()
            .unwrap_or(target);
        if wall > LAG_WARMUP_S && target > behind {
            max_lag = max_lag.max(SimTime(target.0 - behind.0));
        }
        for (_, l) in &mut group {
            let batch_end = SimTime(l.runner.time().0 + MAX_BATCH_NS);
            l.advance(target.min(batch_end));
        }
        busy += work.elapsed();
        let behind = group.iter().map(|(_, l)| l.runner.time()).min();
        if end.is_some_and(|e| behind.is_none_or(|b| b >= e)) {
            break;
        }
        if behind.is_none_or(|b| b >= target) {
            std::thread::sleep(Duration::from_micros(500));
        }
    }
    let wall = start.elapsed().as_secs_f64();
    let busy_fraction = busy.as_secs_f64() / wall.max(1e-9);
    let out: Vec<(usize, RunStats)> = group
        .iter_mut()
        .map(|(i, l)| (*i, l.finish(wall, busy_fraction, max_lag.as_secs_f64())))
        .collect();
    if let Some((_, s)) = out.first() {
        tracing::info!(
            vehicles = out.len(),
            sim_s = s.sim_time_s,
            wall_s = s.wall_time_s,
            speed = s.speed(),
            headroom = s.headroom(),
            max_lag_ms = s.max_lag_s * 1e3,
            "sim thread stopped"
        );
    }
    out
}
