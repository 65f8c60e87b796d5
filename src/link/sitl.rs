//! The SITL run: one vehicle, its MAVLink links, real-time pacing (`speed` x real time; the sim
//! is the time master), flight log and tlog.
//!
//! Two threads. The sim thread owns [`SimVehicle`] and [`MavVehicle`]; each physics tick it drains
//! the datagrams that arrived, runs the autopilot, steps the physics and queues the frames due.
//! The transport thread ([`super::transport`]) moves bytes. Neither waits for the other.

use std::fs::File;
use std::io::BufWriter;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, sync_channel};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use tokio::sync::mpsc;

use super::mission_file;
use super::signing::{self, Signing};
use super::tlog::{TlogWriter, unix_now_us};
use super::transport::{self, Datagram, TransportStats};
use super::vehicle::{BadInput, MavVehicle};
use crate::config::Config;
use crate::log::FlightLogWriter;
use crate::sim::SimVehicle;
use crate::time::SimTime;

/// Queue lengths between the threads; beyond them data is dropped, never waited for.
const INBOUND_QUEUE: usize = 4096;
const OUTBOUND_QUEUE: usize = 8192;
/// The sim catches up at most this much sim time between two looks at the clock.
const MAX_BATCH_NS: u64 = 20_000_000;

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
}

/// How to run.
#[derive(Clone, Debug)]
pub struct SitlOptions {
    /// Configuration, with `link` already adjusted for the instance.
    pub config: Config,
    /// Times real time (1 = real time).
    pub speed: f64,
    /// A mission file (.plan or QGC WPL 110) to load at start.
    pub mission: Option<PathBuf>,
    /// Where this run writes flight.csv and traffic.tlog (`None`: no logs).
    pub out_dir: Option<PathBuf>,
    /// Stop after this much sim time, s.
    pub duration_s: Option<f64>,
    /// Actuator faults to inject (`--fault rotor3@t=20s`).
    pub faults: Vec<crate::sim::fault::ScheduledFault>,
}

/// What a finished run measured.
#[derive(Clone, Debug, PartialEq)]
pub struct RunStats {
    pub sim_time_s: f64,
    pub wall_time_s: f64,
    /// Fraction of wall time the sim thread spent computing (the rest it slept for pacing).
    pub busy_fraction: f64,
    pub bad_input: BadInput,
    pub datagrams_in: u64,
    pub datagrams_out: u64,
    pub dropped_in: u64,
    pub dropped_out: u64,
}

impl RunStats {
    /// Achieved speed (sim time / wall time).
    pub fn speed(&self) -> f64 {
        self.sim_time_s / self.wall_time_s.max(1e-9)
    }
    /// How much faster than needed the sim could run: speed / busy fraction.
    pub fn headroom(&self) -> f64 {
        self.speed() / self.busy_fraction.max(1e-9)
    }
}

/// A running SITL.
pub struct Sitl {
    /// The local address of each link (the ports a client sends to), in config order.
    pub local_addrs: Vec<SocketAddr>,
    stop: Arc<AtomicBool>,
    sim: Option<JoinHandle<RunStats>>,
    io: Option<JoinHandle<()>>,
}

impl Sitl {
    /// Binds the links and starts both threads.
    pub fn start(opts: SitlOptions) -> Result<Sitl, SitlError> {
        if !(opts.speed.is_finite() && opts.speed > 0.0) {
            return Err(SitlError::Speed(opts.speed));
        }
        let lc = &opts.config.link;
        let key = match lc.signing.key_file.as_str() {
            "" => None,
            f => Some(signing::key_from_file(Path::new(f)).map_err(SitlError::Signing)?),
        };
        let signing =
            Signing::new(&lc.signing, key, lc.endpoints.len()).map_err(SitlError::Signing)?;
        let mut links = Vec::new();
        let mut local_addrs = Vec::new();
        for e in &lc.endpoints {
            let b = transport::bind(e.local_port, e.remote).map_err(|source| SitlError::Bind {
                link: e.name.clone(),
                port: e.local_port,
                source,
            })?;
            let addr = b.socket.local_addr().map_err(|source| SitlError::Bind {
                link: e.name.clone(),
                port: e.local_port,
                source,
            })?;
            tracing::info!(link = e.name, local = %addr, remote = %e.remote, "MAVLink link up");
            local_addrs.push(addr);
            links.push(b);
        }
        let (flight_log, tlog) = open_logs(&opts)?;

        let (x, y) = (lc.start_xy_m[0], lc.start_xy_m[1]);
        let mut vehicle = SimVehicle::on_ground(&opts.config, x, y, lc.start_yaw_deg.to_radians())?;
        let epoch = unix_now_us();
        let mut mav = MavVehicle::new(&opts.config, &vehicle, epoch);
        if signing.is_enabled() {
            tracing::info!(
                "MAVLink 2 signing on: unsigned frames refused except {:?}",
                lc.signing.allow_unsigned
            );
        }
        mav.set_signing(signing);
        mav.schedule_faults(&opts.faults);
        if let Some(path) = &opts.mission {
            let items = mission_file::load(path).map_err(SitlError::Mission)?;
            let n = items.len();
            mav.load_mission(items, &mut vehicle)
                .map_err(|e| SitlError::Mission(format!("{}: {e}", path.display())))?;
            tracing::info!(items = n, file = %path.display(), "mission loaded");
        }

        let (to_sim, inbound) = sync_channel::<Datagram>(INBOUND_QUEUE);
        let (senders, receivers): (Vec<_>, Vec<_>) = (0..links.len())
            .map(|_| mpsc::channel::<Vec<u8>>(OUTBOUND_QUEUE))
            .unzip();
        let stats = Arc::new(TransportStats::default());
        let io_stats = stats.clone();
        let io = std::thread::Builder::new()
            .name("tiltsim-link".into())
            .spawn(move || {
                if let Err(e) = transport::run(links, to_sim, receivers, tlog, io_stats) {
                    tracing::error!(error = %e, "transport stopped");
                }
            })
            .map_err(SitlError::Thread)?;

        let stop = Arc::new(AtomicBool::new(false));
        let sim_stop = stop.clone();
        let sim = std::thread::Builder::new()
            .name("tiltsim-sim".into())
            .spawn(move || {
                let mut loop_ = SimLoop {
                    vehicle,
                    mav,
                    inbound,
                    senders,
                    flight_log,
                    dropped_out: 0,
                    log_every: 0,
                };
                let mut run = loop_.run(opts.speed, opts.duration_s, &sim_stop);
                run.datagrams_in = stats.datagrams_in.load(Ordering::Relaxed);
                run.datagrams_out = stats.datagrams_out.load(Ordering::Relaxed);
                run.dropped_in = stats.dropped_in.load(Ordering::Relaxed);
                run
            })
            .map_err(SitlError::Thread)?;
        Ok(Sitl {
            local_addrs,
            stop,
            sim: Some(sim),
            io: Some(io),
        })
    }

    /// True once the sim thread ended (duration reached).
    pub fn is_finished(&self) -> bool {
        self.sim.as_ref().is_none_or(|h| h.is_finished())
    }

    /// Stops both threads, flushes the logs and returns what the run measured.
    pub fn stop(mut self) -> Option<RunStats> {
        self.stop.store(true, Ordering::Relaxed);
        let stats = self.sim.take().and_then(|h| h.join().ok());
        if let Some(io) = self.io.take() {
            let _ = io.join();
        }
        stats
    }
}

impl Drop for Sitl {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
    }
}

type FlightLog = FlightLogWriter<BufWriter<File>>;
type Tlog = TlogWriter<BufWriter<File>>;

fn open_logs(opts: &SitlOptions) -> Result<(Option<FlightLog>, Option<Tlog>), SitlError> {
    let Some(dir) = &opts.out_dir else {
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
    let lc = &opts.config.link;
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
            ("setup", opts.config.controller.setup.to_string()),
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

struct SimLoop {
    vehicle: SimVehicle,
    mav: MavVehicle,
    inbound: Receiver<Datagram>,
    senders: Vec<mpsc::Sender<Vec<u8>>>,
    flight_log: Option<FlightLog>,
    dropped_out: u64,
    log_every: u64,
}

impl SimLoop {
    fn tick(&mut self) {
        while let Ok((link, bytes)) = self.inbound.try_recv() {
            self.mav.receive(link, &bytes, &mut self.vehicle);
        }
        self.mav.before_step(&mut self.vehicle);
        self.vehicle.step();
        self.mav.after_step(&self.vehicle);
        for o in self.mav.take_outgoing() {
            if let Some(tx) = self.senders.get(o.link)
                && tx.try_send(o.bytes).is_err()
            {
                self.dropped_out += 1;
            }
        }
        self.log_row();
    }

    fn log_row(&mut self) {
        let Some(log) = &mut self.flight_log else {
            return;
        };
        let ns = self.vehicle.time().0;
        if self.log_every == 0 || !ns.is_multiple_of(self.log_every) {
            return;
        }
        let (omega_cmd, alpha_cmd) = self.vehicle.commanded_actuators();
        if let Err(e) = log.write_row(&self.vehicle.telemetry(), &omega_cmd, &alpha_cmd) {
            tracing::warn!(error = %e, "flight log write failed; logging stops");
            self.flight_log = None;
        } else if ns.is_multiple_of(1_000_000_000) {
            let _ = log.flush();
        }
    }

    fn run(&mut self, speed: f64, duration_s: Option<f64>, stop: &AtomicBool) -> RunStats {
        let rate = self.vehicle.config().sim.log_rate_hz.max(1);
        self.log_every = 1_000_000_000 / rate;
        let end = duration_s.map(SimTime::from_secs_f64);
        let start = Instant::now();
        let mut busy = Duration::ZERO;
        while !stop.load(Ordering::Relaxed) {
            let work = Instant::now();
            let target = SimTime::from_secs_f64(start.elapsed().as_secs_f64() * speed);
            let batch_end = SimTime(self.vehicle.time().0 + MAX_BATCH_NS);
            while self.vehicle.time() < target.min(batch_end) {
                self.tick();
            }
            busy += work.elapsed();
            if end.is_some_and(|e| self.vehicle.time() >= e) {
                break;
            }
            if self.vehicle.time() >= target {
                std::thread::sleep(Duration::from_micros(500));
            }
        }
        if let Some(log) = &mut self.flight_log {
            let _ = log.flush();
        }
        let wall = start.elapsed().as_secs_f64();
        let stats = RunStats {
            sim_time_s: self.vehicle.time().as_secs_f64(),
            wall_time_s: wall,
            busy_fraction: busy.as_secs_f64() / wall.max(1e-9),
            bad_input: self.mav.bad_input(),
            datagrams_in: 0,
            datagrams_out: 0,
            dropped_in: 0,
            dropped_out: self.dropped_out,
        };
        tracing::info!(
            sim_s = stats.sim_time_s,
            wall_s = stats.wall_time_s,
            speed = stats.speed(),
            headroom = stats.headroom(),
            "sim stopped"
        );
        // Closing the senders ends the transport thread.
        self.senders.clear();
        stats
    }
}
