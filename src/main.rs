//! `tiltsim`: the simulator's command line. Thin: parses arguments and calls the library.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use tiltsim::config::{self, Config, Setup};
use tiltsim::sim::fault::ScheduledFault;
use tiltsim::sim::report::run_and_write;
use tiltsim::sim::scenario::Mission;
use tiltsim::sim::sweep::{Shard, Sweep, merge, run_shard};

#[derive(Parser)]
#[command(
    name = "tiltsim",
    version,
    about = "Variable-tilt hexarotor SITL with the proximity-aware thesis controller"
)]
struct Cli {
    /// Configuration files overlaid on the embedded defaults, in order (any of the sections
    /// [vehicle], [controller], [world], [sim]).
    #[arg(long = "config", global = true)]
    config: Vec<PathBuf>,
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(clap::Args, Default)]
struct RunArgs {
    /// Vehicle instance i: local ports + i, API remote port 14540 + i, system id 1 + i (PX4 multi-vehicle SITL).
    #[arg(long, default_value_t = 0)]
    instance: u16,
    /// Times real time; messages are stamped from sim time.
    #[arg(long, default_value_t = 1.0)]
    speed: f64,
    /// Mission to load at start: QGC .plan (JSON) or QGC WPL 110 text (e.g. mission/flight1.plan).
    #[arg(long)]
    mission: Option<PathBuf>,
    /// Stop after this many simulated seconds (default: run until Ctrl-C).
    #[arg(long)]
    duration: Option<f64>,
    /// Do not write the flight log and the tlog.
    #[arg(long)]
    no_log: bool,
    /// Directory for this run's flight.csv and traffic.tlog (default: <link.out_dir>/<timestamp>-<instance>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// MAVLink 2 signing key: 32 raw bytes, or a passphrase hashed with SHA-256 (overrides
    /// link.signing.key_file). Frames out are signed; unsigned commands are refused.
    #[arg(long)]
    signing_key: Option<PathBuf>,
    /// Inject an actuator fault at a sim time: rotor3@t=20s, tilt2@t=5s (stuck where it is) or
    /// tilt2=10deg@t=5s; a CRITICAL STATUSTEXT announces it. Repeatable.
    #[arg(long = "fault")]
    faults: Vec<ScheduledFault>,
    /// Serve a live view over the Foxglove WebSocket protocol on HOST:PORT (default
    /// 127.0.0.1:8765; vehicle i of a swarm on PORT + i). Open it in Foxglove or Lichtblick
    /// with "Open connection" > Foxglove WebSocket.
    #[arg(long, num_args = 0..=1, default_missing_value = "127.0.0.1:8765", value_name = "HOST:PORT")]
    foxglove: Option<String>,
}

#[derive(Subcommand)]
enum Command {
    /// Run the MAVLink SITL vehicle in real time (default): QGroundControl/MAVProxy on UDP 14550,
    /// MAVSDK on UDP 14540 (see docs/mavlink.md).
    Run(RunArgs),
    /// Run COUNT vehicles as PX4 multi-vehicle SITL instances 0..COUNT-1 in one process: system
    /// id 1+i, GCS port 18570+i -> 14550, API port 14580+i -> 14540+i, standing 2 m apart.
    /// Every option of `run` applies to each vehicle.
    Swarm {
        /// Number of vehicles (1..=254; with the default ports at most 40, see docs/mavlink.md).
        #[arg(long)]
        count: usize,
        #[command(flatten)]
        run: RunArgs,
    },
    /// Fly the thesis flights of section 5.2 in the three control setups of chapter 5.
    Scenario {
        /// flight1, flight2, flight3, all, or a path to a mission file.
        #[arg(default_value = "all")]
        name: String,
        /// Output directory.
        #[arg(long, default_value = "out/scenario")]
        out: PathBuf,
        /// Only these setups (reference, extended-model, extended-control); default all three.
        #[arg(long = "setup")]
        setups: Vec<String>,
        /// Inject an actuator fault: rotor3@t=20s, tilt2@t=5s (stuck where it is) or
        /// tilt2=10deg@t=5s. Repeatable.
        #[arg(long = "fault")]
        faults: Vec<ScheduledFault>,
        /// Run a sweep file (parameters x flights x setups x seeds) instead of NAME.
        #[arg(long, conflicts_with_all = ["setups", "faults"])]
        sweep: Option<PathBuf>,
        /// With --sweep: run only jobs i, i+N, i+2N, ... (e.g. $SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT).
        #[arg(long, default_value = "0/1", requires = "sweep")]
        shard: Shard,
        /// A model file for the controller (e.g. identified.toml from `identify`): its [vehicle]
        /// and [model] replace what the controller believes; the plant keeps --config.
        #[arg(long, conflicts_with = "sweep")]
        model: Option<PathBuf>,
    },
    /// Find what the nominal model misses in flight logs, name the effect, fit it, and write
    /// report.json, report.md, figures and identified.toml (see docs/identify.md).
    Identify {
        /// A flight log (format ../shared/flight-log.md) or a PX4 ULog (.ulg, told by its magic
        /// bytes; see docs/identify.md "PX4 ULog"); repeat for several.
        #[arg(long = "log", required = true)]
        logs: Vec<PathBuf>,
        /// The vehicle file ([vehicle] section, overlaid on the embedded thesis hexarotor).
        #[arg(long)]
        vehicle: PathBuf,
        /// The world the logs were flown in (the simulator's [world] schema). The declared
        /// model's proximity effect (lambda_i, eq. 5.1-5.10) is computed over it for logs without
        /// lambda_i columns. Without it, a --config file with a [world] section gives the world;
        /// with neither, lambda = 1.
        #[arg(long)]
        world: Option<PathBuf>,
        /// Output directory.
        #[arg(long, default_value = "out/identify")]
        out: PathBuf,
        /// Also re-fly this mission (flight1..3 or a mission file) with the plant of --config,
        /// once with the nominal controller model and once with identified.toml, and add the
        /// tracking error and energy of both to the report.
        #[arg(long)]
        refly: Option<String>,
        /// Control setup of the re-flight.
        #[arg(long, default_value = "extended-control")]
        setup: String,
    },
    /// Merge the shard files of a sweep (every DIR/shard-*.json) into DIR/summary.json and .md.
    Merge {
        /// The directory the shards wrote to.
        dir: PathBuf,
    },
    /// Measure the cost of a physics + control step and real-time factors.
    Bench {
        /// Print one JSON object instead of text.
        #[arg(long)]
        json: bool,
        /// Simulated seconds for the single-vehicle run.
        #[arg(long, default_value_t = 20.0)]
        seconds: f64,
        /// Number of vehicles in the fleet run.
        #[arg(long, default_value_t = 100)]
        fleet: usize,
        /// Skip counting instructions per step (two short runs under valgrind's callgrind,
        /// a few seconds; skipped with a note when valgrind is not installed).
        #[arg(long)]
        no_instructions: bool,
        /// Instead: run MAVLink swarms of these sizes (e.g. 25,50,100) in real time for
        /// --seconds each, with every telemetry stream received by a listener, and report
        /// whether each stays real time with full telemetry.
        #[arg(long, value_delimiter = ',')]
        swarm: Vec<usize>,
    },
}

fn main() -> ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info")),
        )
        .with_writer(std::io::stderr)
        .init();
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn load_config(files: &[PathBuf]) -> Result<Config, config::ConfigError> {
    let refs: Vec<&std::path::Path> = files.iter().map(|p| p.as_path()).collect();
    config::load(&refs)
}

fn parse_setups(names: &[String]) -> Result<Vec<Setup>, String> {
    if names.is_empty() {
        return Ok(Setup::ALL.to_vec());
    }
    names
        .iter()
        .map(|n| {
            Setup::parse(n).ok_or_else(|| {
                format!(
                    "unknown setup \"{n}\": expected reference, extended-model or extended-control"
                )
            })
        })
        .collect()
}

/// The world of `identify`: `--world FILE`, else the world of the `--config` files that have a
/// `[world]` section, else none.
fn declared_world(
    world: Option<&std::path::Path>,
    config_files: &[PathBuf],
) -> Result<Option<tiltsim::ident::DeclaredWorld>, config::ConfigError> {
    use tiltsim::ident::DeclaredWorld;
    if let Some(path) = world {
        let w = config::read_world_file(path)?;
        return Ok(Some(DeclaredWorld::new(&w, path.display().to_string())));
    }
    let files: Vec<&std::path::Path> = config_files.iter().map(|p| p.as_path()).collect();
    Ok(config::world_of_files(&files)?.map(|(w, names)| DeclaredWorld::new(&w, names)))
}

/// `tiltsim identify`: the library does the work; this reads the inputs and, with --refly,
/// flies the mission twice for the closed-loop comparison.
fn identify(
    config: &Config,
    logs: &[PathBuf],
    vehicle: &std::path::Path,
    world: Option<tiltsim::ident::DeclaredWorld>,
    out: &std::path::Path,
    refly: Option<&str>,
    setup: &str,
) -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
    let vehicle = config::load(&[vehicle])?.vehicle;
    let (logs, ulog_info, vehicle) = read_logs(logs, vehicle, out)?;
    let opts = tiltsim::ident::IdentifyOptions {
        world,
        ..Default::default()
    };
    let mut result = tiltsim::ident::run(&logs, &vehicle, &opts, out)?;
    if ulog_info.iter().any(Option::is_some) {
        for (entry, info) in result.report.logs.iter_mut().zip(&ulog_info) {
            if let Some(i) = info {
                let mut notes = vec![
                    format!("rotors: {}", i.actuators),
                    format!("acceleration: {}", i.acceleration),
                    format!("geometry: {}", i.geometry),
                ];
                notes.extend(i.thrust_map.iter().map(|m| format!("thrust map: {m}")));
                entry.set_source(&i.source_format, &i.resampling, notes);
            }
        }
        tiltsim::ident::report::write_report(&result.report, out)?;
    }
    if let Some(name) = refly {
        let setup = parse_setups(&[setup.to_string()])?[0];
        for mission in Mission::select(name)? {
            let before = tiltsim::sim::scenario::fly(config, &mission, setup, None)?.summary;
            let mut informed = config.clone();
            config::apply_model_file(&mut informed, &out.join("identified.toml"))?;
            let after = tiltsim::sim::scenario::fly(&informed, &mission, setup, None)?.summary;
            result.report.closed_loop = Some(tiltsim::ident::report::ClosedLoop {
                mission: mission.name.clone(),
                setup: setup.name().to_string(),
                rms_position_error_m_before: before.rms_position_error_m,
                rms_position_error_m_after: after.rms_position_error_m,
                max_attitude_error_deg_before: before.max_attitude_error_rad.to_degrees(),
                max_attitude_error_deg_after: after.max_attitude_error_rad.to_degrees(),
                energy_j_before: before.energy_j,
                energy_j_after: after.energy_j,
            });
        }
        tiltsim::ident::report::write_report(&result.report, out)?;
    }
    println!("{}", result.report.conclusion);
    for e in &result.report.effects {
        let params: Vec<String> = e
            .parameters
            .iter()
            .map(|(k, v)| format!("{k} = {v:.5}"))
            .collect();
        println!(
            "  {}{}: {}",
            e.name,
            e.rotor.map_or(String::new(), |r| format!(" (rotor {r})")),
            params.join(", ")
        );
    }
    eprintln!(
        "report.json, report.md, figures and identified.toml in {}",
        out.display()
    );
    Ok(())
}

/// The logs of `identify`: PX4 ULog files (told by their magic bytes or `.ulg`) are converted
/// with `log::read_ulog`, whose vehicle (geometry from the log's CA_ROTOR* parameters) then
/// replaces `vehicle`; what each conversion did goes to `out/<file stem>.ulog.json` before the fit.
#[allow(clippy::type_complexity)]
fn read_logs(
    paths: &[PathBuf],
    mut vehicle: config::VehicleConfig,
    out: &std::path::Path,
) -> Result<
    (
        Vec<tiltsim::log::FlightLog>,
        Vec<Option<tiltsim::log::UlogInfo>>,
        config::VehicleConfig,
    ),
    Box<dyn std::error::Error + Send + Sync>,
> {
    let file_vehicle = vehicle.clone();
    let (mut logs, mut infos, mut from_log) = (Vec::new(), Vec::new(), None);
    for p in paths {
        if !tiltsim::log::ulog::looks_like_ulog(p) {
            logs.push(tiltsim::log::FlightLog::read(p)?);
            infos.push(None);
            continue;
        }
        let (log, info) = tiltsim::log::read_ulog(p, &file_vehicle)?;
        match &from_log {
            Some(v) if *v != info.vehicle => {
                return Err(format!("{}: its parameters describe another vehicle (rotor geometry or thrust map) than the ULog before it; identify such logs separately", p.display()).into());
            }
            _ => from_log = Some(info.vehicle.clone()),
        }
        std::fs::create_dir_all(out)
            .map_err(|e| format!("cannot create {}: {e}", out.display()))?;
        let stem = p.file_stem().map_or("log".into(), |s| s.to_string_lossy());
        let path = out.join(format!("{stem}.ulog.json"));
        std::fs::write(&path, serde_json::to_string_pretty(&info)?)
            .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
        eprintln!(
            "{}: PX4 ULog, {} rows, {} excluded; {}",
            p.display(),
            info.rows,
            info.excluded_by_reason.values().sum::<usize>(),
            path.display()
        );
        logs.push(log);
        infos.push(Some(info));
    }
    if let Some(v) = from_log {
        vehicle = v;
    }
    Ok((logs, infos, vehicle))
}

/// "HOST:PORT" of `--foxglove`, with a clear error.
fn parse_host_port(s: &str) -> Result<(String, u16), String> {
    let (host, port) = s
        .rsplit_once(':')
        .ok_or_else(|| format!("--foxglove {s}: expected HOST:PORT, e.g. 127.0.0.1:8765"))?;
    let port = port
        .parse::<u16>()
        .map_err(|_| format!("--foxglove {s}: {port} is not a port number (0-65535)"))?;
    Ok((host.to_string(), port))
}

/// `run` (count = 1) and `swarm`: starts the vehicles, waits for Ctrl-C, SIGTERM or the
/// duration, and prints what the run measured.
fn run_sitl(
    mut config: Config,
    args: RunArgs,
    count: usize,
) -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
    config.link = config.link.for_instance(args.instance);
    if let Some(key) = &args.signing_key {
        config.link.signing.key_file = key.display().to_string();
    }
    let out_dir = (!args.no_log).then(|| {
        args.out.clone().unwrap_or_else(|| {
            let stamp = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_secs());
            let run = if count > 1 { "swarm" } else { "" };
            PathBuf::from(&config.link.out_dir).join(format!("{stamp}-{run}{}", args.instance))
        })
    });
    let sitl = tiltsim::link::Sitl::start_swarm(
        tiltsim::link::SitlOptions {
            config,
            speed: args.speed,
            mission: args.mission,
            out_dir: out_dir.clone(),
            duration_s: args.duration,
            faults: args.faults,
            foxglove: match &args.foxglove {
                Some(a) => Some(parse_host_port(a)?),
                None => None,
            },
        },
        count,
    )?;
    let addrs = |v: &[std::net::SocketAddr]| {
        v.iter()
            .map(|a| a.to_string())
            .collect::<Vec<_>>()
            .join(", ")
    };
    if let [only] = sitl.local_addrs.as_slice() {
        eprintln!(
            "tiltsim SITL running at {}x real time; links bound on {}; Ctrl-C to stop",
            args.speed,
            addrs(only)
        );
    } else if let (Some(first), Some(last)) = (sitl.local_addrs.first(), sitl.local_addrs.last()) {
        eprintln!(
            "tiltsim swarm of {count} vehicles at {}x real time; vehicle 0 on {} ... vehicle {} on {}; Ctrl-C to stop",
            args.speed,
            addrs(first),
            count - 1,
            addrs(last)
        );
    }
    wait_for_stop(&sitl)?;
    let stats = sitl.stop();
    if let [s] = stats.as_slice() {
        eprintln!(
            "sim {:.1} s in {:.1} s wall: {:.2}x real time, headroom {:.0}x; {} datagrams in, {} out; bad input {:?}",
            s.sim_time_s,
            s.wall_time_s,
            s.speed(),
            s.headroom(),
            s.datagrams_in,
            s.datagrams_out,
            s.bad_input
        );
    } else if !stats.is_empty() {
        let sw = tiltsim::link::SwarmStats::of(&stats);
        eprintln!(
            "{} vehicles, {:.1} s wall: slowest {:.3}x real time, max lag {:.1} ms; {:.0} frames/s out per vehicle; {} datagrams dropped",
            sw.vehicles,
            stats[0].wall_time_s,
            sw.slowest_speed,
            sw.max_lag_s * 1e3,
            sw.frames_out_per_s,
            sw.dropped
        );
    }
    if let Some(dir) = out_dir {
        let what = if count > 1 {
            "flight logs and tlogs (vehicle-i/)"
        } else {
            "flight log and tlog"
        };
        eprintln!("{what} in {}", dir.display());
    }
    Ok(())
}

/// `tiltsim bench --swarm`: one line per swarm size, then the largest that passed.
fn swarm_bench(
    config: &Config,
    sizes: &[usize],
    seconds: f64,
    json: bool,
) -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
    use tiltsim::bench::swarm::{MAX_LAG_S, MIN_SPEED, RATE_TOLERANCE, run_swarm_bench};
    let mut results = Vec::new();
    for &n in sizes {
        eprintln!("swarm of {n}: {seconds} s in real time ...");
        let r = run_swarm_bench(config, n, seconds)?;
        if !json {
            println!(
                "{:>4} vehicles: slowest {:.3}x real time, max lag {:>5.1} ms, sim threads busy {:>4.1} %, process CPU {} cores, \
                 {:>6.0} frames/s received, rates {:.3}..{:.3} of configured (worst: {}), {} dropped -> {}",
                r.vehicles,
                r.slowest_speed,
                r.max_lag_ms,
                r.sim_busy_fraction * 100.0,
                r.process_cpu_cores
                    .map_or("?".to_string(), |c| format!("{c:.2}")),
                r.frames_per_s_received,
                r.min_rate_ratio,
                r.max_rate_ratio,
                r.worst_stream,
                r.frames_dropped,
                if r.real_time && r.full_telemetry {
                    "real time, full telemetry"
                } else {
                    "NOT real time with full telemetry"
                }
            );
        }
        results.push(r);
    }
    if json {
        println!("{}", serde_json::to_string(&results)?);
    } else {
        let best = results
            .iter()
            .filter(|r| r.real_time && r.full_telemetry)
            .map(|r| r.vehicles)
            .max();
        println!(
            "largest swarm real time (speed >= {MIN_SPEED}, lag <= {} ms) with every stream within {:.0} %: {}",
            MAX_LAG_S * 1e3,
            RATE_TOLERANCE * 100.0,
            best.map_or("none of the sizes tried".to_string(), |n| n.to_string())
        );
    }
    Ok(())
}

/// Returns on Ctrl-C, SIGTERM or when the run reached its duration.
fn wait_for_stop(sitl: &tiltsim::link::Sitl) -> std::io::Result<()> {
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()?;
    rt.block_on(async {
        let mut term = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate())?;
        let mut tick = tokio::time::interval(std::time::Duration::from_millis(100));
        loop {
            tokio::select! {
                _ = tokio::signal::ctrl_c() => break,
                _ = term.recv() => break,
                _ = tick.tick() => if sitl.is_finished() { break },
            }
        }
        Ok(())
    })
}

fn run(mut cli: Cli) -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
    let config = load_config(&cli.config)?;
    let mut progress = |line: &str| eprintln!("{line}");
    match cli.command.take().unwrap_or(Command::Run(RunArgs {
        speed: 1.0,
        ..Default::default()
    })) {
        Command::Run(args) => run_sitl(config, args, 1)?,
        Command::Swarm { count, run } => run_sitl(config, run, count)?,
        Command::Scenario {
            sweep: Some(sweep),
            shard,
            out,
            ..
        } => {
            let sweep = Sweep::load(&sweep)?;
            let refs: Vec<&std::path::Path> = cli.config.iter().map(|p| p.as_path()).collect();
            let base = config::read_sources(&refs)?;
            let path = run_shard(&base, &sweep, shard, &out, &mut progress)?;
            eprintln!(
                "shard {shard} of sweep \"{}\" written to {}",
                sweep.name,
                path.display()
            );
        }
        Command::Merge { dir } => {
            let m = merge(&dir)?;
            eprintln!(
                "sweep \"{}\": {} of {} jobs merged, {} missing, {} failed; summary in {}",
                m.sweep,
                m.results.len(),
                m.jobs_total,
                m.missing.len(),
                m.failed.len(),
                dir.join("summary.md").display()
            );
            if !m.missing.is_empty() {
                return Err(format!("jobs missing from the shards: {:?}", m.missing).into());
            }
        }
        Command::Scenario {
            name,
            out,
            setups,
            faults,
            sweep: None,
            model,
            ..
        } => {
            let mut config = config;
            if let Some(m) = &model {
                config::apply_model_file(&mut config, m)?;
            }
            let missions = Mission::select(&name)?;
            let setups = parse_setups(&setups)?;
            let runs = run_and_write(&config, &missions, &setups, &faults, &out, &mut progress)?;
            println!("{}", tiltsim::sim::report::summary_markdown(&runs));
            eprintln!(
                "logs, figures, summary.md and summary.json in {}",
                out.display()
            );
        }
        Command::Identify {
            logs,
            vehicle,
            world,
            out,
            refly,
            setup,
        } => {
            let world = declared_world(world.as_deref(), &cli.config)?;
            identify(
                &config,
                &logs,
                &vehicle,
                world,
                &out,
                refly.as_deref(),
                &setup,
            )?
        }
        Command::Bench {
            json,
            seconds,
            swarm,
            ..
        } if !swarm.is_empty() => swarm_bench(&config, &swarm, seconds, json)?,
        Command::Bench {
            json,
            seconds,
            fleet,
            no_instructions,
            ..
        } => {
            let mut r = tiltsim::bench::run_bench(&config, seconds, fleet)?;
            let mut why_no_count = None;
            if !no_instructions {
                use tiltsim::bench::instructions::instructions_per_step;
                match instructions_per_step(&cli.config, config.sim.physics_rate_hz) {
                    Ok(n) => r.instructions_per_step = Some(n),
                    Err(e) => why_no_count = Some(e),
                }
            }
            if json {
                println!("{}", serde_json::to_string(&r)?);
            } else {
                println!(
                    "one physics+control step: {:.0} ns ({} Hz physics, {} Hz control, log at {} Hz)\n\
                     real-time factor, 1 vehicle: {:.0}x\nreal-time factor, {} vehicles: {:.1}x",
                    r.ns_per_step,
                    r.physics_rate_hz,
                    r.control_rate_hz,
                    r.log_rate_hz,
                    r.realtime_factor_1,
                    r.fleet_size,
                    r.realtime_factor_100
                );
                match (r.instructions_per_step, why_no_count) {
                    (Some(n), _) => println!(
                        "instructions per step: {n:.0} (callgrind, steps {}..{} s of 1 vehicle, log included)",
                        tiltsim::bench::instructions::SHORT_S,
                        tiltsim::bench::instructions::LONG_S
                    ),
                    (None, Some(e)) => println!("instructions per step: not counted: {e}"),
                    (None, None) => {}
                }
            }
        }
    }
    Ok(())
}
