//! The thesis flights (section 5.2): mission files, a headless run, and its measurements.

use std::io::Write;
use std::path::Path;

use serde::Serialize;
use toml::Table;

use super::fault::ScheduledFault;
use super::{Phase, Runner, SimVehicle, Telemetry};
use crate::config::reader::{Origins, Section};
use crate::config::{Config, ConfigError, Setup, WorldConfig, read_world};
use crate::control::Pose;
use crate::log::FlightLogWriter;
use crate::model::{N, Vec3};
use crate::time::SimTime;

/// The three thesis flights, embedded so that `tiltsim scenario all` needs no files.
pub const BUILTIN_MISSIONS: [(&str, &str); 3] = [
    (
        "mission/flight1.toml",
        include_str!("../../mission/flight1.toml"),
    ),
    (
        "mission/flight2.toml",
        include_str!("../../mission/flight2.toml"),
    ),
    (
        "mission/flight3.toml",
        include_str!("../../mission/flight3.toml"),
    ),
];

/// Goal tolerance for `reached_goal`: position (m) and speed (m/s) at the end of the run.
pub const GOAL_TOLERANCE_M: f64 = 0.05;
pub const GOAL_SPEED_TOLERANCE_M_S: f64 = 0.05;

/// A run whose vehicle strays this far from its reference has diverged, and the runner stops it
/// there rather than fly a wreck to the end (turned over, or a metre off a path it tracks to mm).
pub const DIVERGED_POSITION_ERROR_M: f64 = 1.0;
pub const DIVERGED_ATTITUDE_ERROR_RAD: f64 = std::f64::consts::FRAC_PI_2;

/// A scripted flight: hover at the start, rest-to-rest moves through the waypoints, hold.
#[derive(Clone, Debug, PartialEq)]
pub struct Mission {
    pub name: String,
    pub description: String,
    pub start: Pose,
    pub hover_before_s: f64,
    pub hold_after_s: f64,
    /// (pose, duration of the move to it in s)
    pub waypoints: Vec<(Pose, f64)>,
    /// The world this flight happens in; `None` keeps the configured world.
    pub world: Option<WorldConfig>,
}

impl Mission {
    pub fn duration_s(&self) -> f64 {
        self.hover_before_s + self.waypoints.iter().map(|w| w.1).sum::<f64>() + self.hold_after_s
    }

    pub fn goal(&self) -> Pose {
        self.waypoints.last().map_or(self.start, |w| w.0)
    }

    /// Parses a mission file; all problems are reported at once, naming `file`.
    pub fn parse(file: &str, text: &str) -> Result<Mission, ConfigError> {
        let doc: Table = crate::config::parse_toml(file, text)?;
        let origins = Origins::new(file);
        let mut issues = Vec::new();
        let world = doc
            .contains_key("world")
            .then(|| read_world(&doc, &origins, &mut issues));
        let mut s = Section::root(&doc, "mission", &origins, &mut issues);
        let name = s.string("name");
        let description = s.string("description");
        let start_m = s.vec3("start_m");
        let start_yaw = s.f64("start_yaw_deg").to_radians();
        let hover_before_s = s.non_negative("hover_before_s");
        let hold_after_s = s.non_negative("hold_after_s");
        let mut waypoints = Vec::new();
        for (path, table) in s.table_array("waypoint") {
            let mut e = s.element(path, table);
            let p = e.vec3("position_m");
            let yaw = e.f64("yaw_deg").to_radians();
            let duration = e.positive("duration_s");
            e.finish();
            waypoints.push((Pose::level(Vec3::from(p), yaw), duration));
        }
        if waypoints.is_empty() {
            s.problem(
                "waypoint",
                "a mission needs at least one [[mission.waypoint]]",
            );
        }
        s.finish();
        for key in doc.keys() {
            if key != "mission" && key != "world" {
                issues.push(crate::config::ConfigIssue {
                    file: file.to_string(),
                    key: key.clone(),
                    reason: "unknown section (expected [mission] and optionally [world])".into(),
                });
            }
        }
        if !issues.is_empty() {
            return Err(ConfigError::Invalid(issues));
        }
        Ok(Mission {
            name,
            description,
            start: Pose::level(Vec3::from(start_m), start_yaw),
            hover_before_s,
            hold_after_s,
            waypoints,
            world,
        })
    }

    pub fn load(path: &Path) -> Result<Mission, ConfigError> {
        let (file, text) = crate::config::read_source(path)?;
        Mission::parse(&file, &text)
    }

    /// A builtin flight by name (`flight1`..`flight3`), `all` of them, or a mission file path.
    pub fn select(name: &str) -> Result<Vec<Mission>, ConfigError> {
        let builtin = Mission::builtin()?;
        if name == "all" {
            return Ok(builtin);
        }
        if let Some(m) = builtin.iter().find(|m| m.name == name) {
            return Ok(vec![m.clone()]);
        }
        let path = Path::new(name);
        if path.exists() {
            return Ok(vec![Mission::load(path)?]);
        }
        Err(ConfigError::Invalid(vec![crate::config::ConfigIssue {
            file: name.to_string(),
            key: "flight".into(),
            reason: format!(
                "unknown flight \"{name}\": expected flight1, flight2, flight3, all or a mission file"
            ),
        }]))
    }

    /// The embedded thesis flights.
    pub fn builtin() -> Result<Vec<Mission>, ConfigError> {
        BUILTIN_MISSIONS
            .iter()
            .map(|(f, t)| Mission::parse(f, t))
            .collect()
    }
}

pub use crate::msg::Sample;

/// The measurements of one run (one row of `summary.json`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RunSummary {
    pub flight: String,
    pub setup: Setup,
    pub duration_s: f64,
    pub energy_j: f64,
    /// E / E_reference of the same flight; filled in when the reference run is known.
    pub energy_ratio_to_reference: Option<f64>,
    pub rms_position_error_m: f64,
    pub max_position_error_m: f64,
    pub max_attitude_error_rad: f64,
    pub final_alpha_rad: [f64; N],
    pub final_alpha_deg: [f64; N],
    /// Mean Omega_i over the rotors at the end of the run, (rad/s)^2.
    pub final_mean_omega_sq: f64,
    /// The smallest Omega_i seen, (rad/s)^2.
    pub min_omega_sq: f64,
    pub max_abs_alpha_rad: f64,
    /// Time during which at least one rotor is within a surface's influence, s.
    pub time_over_surface_s: f64,
    pub final_position_m: [f64; 3],
    pub reached_goal: bool,
    /// False when the run stopped early (see `stopped`).
    pub completed: bool,
    /// Why and when the run stopped before its end: diverged, or a numerical fault.
    pub stopped: Option<String>,
}

/// A finished run: its summary and its samples.
pub struct RunResult {
    pub summary: RunSummary,
    pub samples: Vec<Sample>,
}

/// Angle of the rotation between `r` and `r_d`, rad.
pub fn rotation_angle(r: &crate::model::Mat3, r_d: &crate::model::Mat3) -> f64 {
    (((r_d.transpose() * r).trace() - 1.0) / 2.0)
        .clamp(-1.0, 1.0)
        .acos()
}

/// Flies `mission` with `config` in `setup` as fast as possible. Writes a flight log to `log`
/// when given. Deterministic: the same inputs give the same bytes.
pub fn fly(
    config: &Config,
    mission: &Mission,
    setup: Setup,
    log: Option<&mut dyn Write>,
) -> Result<RunResult, Box<dyn std::error::Error + Send + Sync>> {
    fly_with_faults(config, mission, setup, &[], log)
}

/// What a run measures at the log rate, for its [`RunSummary`].
#[derive(Clone, Debug, PartialEq)]
struct Metrics {
    /// Sum of the squared position errors, m^2, over `samples` samples.
    sum_sq_position_error: f64,
    samples: usize,
    max_position_error_m: f64,
    max_attitude_error_rad: f64,
    min_omega_sq: f64,
    max_abs_alpha_rad: f64,
    time_over_surface_s: f64,
}

impl Metrics {
    fn new() -> Metrics {
        Metrics {
            sum_sq_position_error: 0.0,
            samples: 0,
            max_position_error_m: 0.0,
            max_attitude_error_rad: 0.0,
            min_omega_sq: f64::INFINITY,
            max_abs_alpha_rad: 0.0,
            time_over_surface_s: 0.0,
        }
    }

    /// Adds one log-rate sample (`dt_log` s apart) and returns it for the plots.
    fn add(&mut self, tel: &Telemetry, dt_log: f64) -> Sample {
        let e = (tel.reference.p - tel.p_w).norm();
        let r = *tel.q_wb.to_rotation_matrix().matrix();
        self.sum_sq_position_error += e * e;
        self.max_position_error_m = self.max_position_error_m.max(e);
        self.max_attitude_error_rad = self
            .max_attitude_error_rad
            .max(rotation_angle(&r, &tel.reference.r));
        self.samples += 1;
        let omega_sq = tel.rotor_speed_rad_s.map(|w| w * w);
        self.min_omega_sq = omega_sq.iter().copied().fold(self.min_omega_sq, f64::min);
        self.max_abs_alpha_rad = tel
            .alpha
            .iter()
            .map(|a| a.abs())
            .fold(self.max_abs_alpha_rad, f64::max);
        let over_surface = tel.rotor_surface.iter().any(Option::is_some);
        if over_surface {
            self.time_over_surface_s += dt_log;
        }
        let (roll, pitch, yaw) = tel.q_wb.euler_angles();
        Sample {
            t: tel.time.as_secs_f64(),
            p: tel.p_w,
            euler: Vec3::new(roll, pitch, yaw),
            omega_sq,
            alpha: tel.alpha,
            energy_j: tel.energy_j,
            over_surface,
        }
    }

    fn rms_position_error_m(&self) -> f64 {
        (self.sum_sq_position_error / self.samples.max(1) as f64).sqrt()
    }
}

/// The configuration of `mission` flown in `setup`: its world replaces the configured one.
fn mission_config(config: &Config, mission: &Mission, setup: Setup) -> Config {
    let mut config = config.clone();
    config.controller.setup = setup;
    if let Some(w) = &mission.world {
        config.world = w.clone();
    }
    config
}

fn flight_log<'a>(
    out: &'a mut dyn Write,
    config: &Config,
    mission: &Mission,
    setup: Setup,
) -> std::io::Result<FlightLogWriter<&'a mut dyn Write>> {
    FlightLogWriter::new(
        out,
        &[
            (
                "source",
                format!(
                    "tiltsim {} scenario {}/{}",
                    env!("CARGO_PKG_VERSION"),
                    mission.name,
                    setup
                ),
            ),
            (
                "vehicle",
                "config/vehicle.toml (embedded defaults unless overridden)".to_string(),
            ),
            ("seed", config.sim.seed.to_string()),
        ],
    )
}

/// [`fly`] with actuator faults injected at their times.
pub fn fly_with_faults(
    config: &Config,
    mission: &Mission,
    setup: Setup,
    faults: &[ScheduledFault],
    log: Option<&mut dyn Write>,
) -> Result<RunResult, Box<dyn std::error::Error + Send + Sync>> {
    let config = mission_config(config, mission, setup);
    let mut vehicle = SimVehicle::hovering(&config, mission.start)?;
    vehicle.set_trajectory(crate::control::Trajectory::through(
        mission.hover_before_s,
        mission.start,
        &mission.waypoints,
    ))?;
    let writer = match log {
        Some(out) => Some(flight_log(out, &config, mission, setup)?),
        None => None,
    };
    let mut runner = Runner::new(vehicle).with_log(writer);
    runner.schedule_faults(faults);
    let dt_log = 1.0 / config.sim.log_rate_hz as f64;
    let end = SimTime::from_secs_f64(mission.duration_s());
    let mut metrics = Metrics::new();
    let first = runner.vehicle().telemetry();
    let mut samples = vec![metrics.add(&first, dt_log)];
    let mut stopped = divergence(&first);
    runner.record()?;
    while stopped.is_none() && runner.time() < end {
        runner.step()?;
        if runner.is_log_tick() {
            let tel = runner.vehicle().telemetry();
            samples.push(metrics.add(&tel, dt_log));
            stopped = divergence(&tel);
        }
        if runner.vehicle().phase() == Phase::Fault {
            stopped = Some(format!(
                "numerical fault at t = {:.2} s: controller output or plant state not finite",
                runner.time().as_secs_f64()
            ));
        }
    }
    runner.flush()?;
    let summary = summarize(mission, setup, runner.vehicle(), &metrics, stopped);
    Ok(RunResult { summary, samples })
}

/// Why a run must stop at this sample: the vehicle strayed [`DIVERGED_POSITION_ERROR_M`] or
/// [`DIVERGED_ATTITUDE_ERROR_RAD`] from its reference.
fn divergence(tel: &Telemetry) -> Option<String> {
    let e = (tel.reference.p - tel.p_w).norm();
    let att = rotation_angle(tel.q_wb.to_rotation_matrix().matrix(), &tel.reference.r);
    (e > DIVERGED_POSITION_ERROR_M || att > DIVERGED_ATTITUDE_ERROR_RAD).then(|| {
        format!(
            "diverged at t = {:.2} s: position error {e:.2} m, attitude error {:.0} deg \
             (limits {DIVERGED_POSITION_ERROR_M} m, 90 deg), at ({:.2}, {:.2}, {:.2}) m",
            tel.time.as_secs_f64(),
            att.to_degrees(),
            tel.p_w.x,
            tel.p_w.y,
            tel.p_w.z
        )
    })
}

fn summarize(
    mission: &Mission,
    setup: Setup,
    vehicle: &SimVehicle,
    m: &Metrics,
    stopped: Option<String>,
) -> RunSummary {
    let tel = vehicle.telemetry();
    let goal = mission.goal();
    let completed = stopped.is_none();
    RunSummary {
        flight: mission.name.clone(),
        setup,
        duration_s: tel.time.as_secs_f64(),
        energy_j: tel.energy_j,
        energy_ratio_to_reference: None,
        rms_position_error_m: m.rms_position_error_m(),
        max_position_error_m: m.max_position_error_m,
        max_attitude_error_rad: m.max_attitude_error_rad,
        final_alpha_rad: tel.alpha,
        final_alpha_deg: tel.alpha.map(f64::to_degrees),
        final_mean_omega_sq: tel.rotor_speed_rad_s.iter().map(|w| w * w).sum::<f64>() / N as f64,
        min_omega_sq: m.min_omega_sq,
        max_abs_alpha_rad: m.max_abs_alpha_rad,
        time_over_surface_s: m.time_over_surface_s,
        final_position_m: [tel.p_w.x, tel.p_w.y, tel.p_w.z],
        reached_goal: completed
            && (tel.p_w - goal.p).norm() < GOAL_TOLERANCE_M
            && tel.v_w.norm() < GOAL_SPEED_TOLERANCE_M_S,
        completed,
        stopped,
    }
}

/// Fills `energy_ratio_to_reference` for every run whose flight has a reference run.
pub fn fill_energy_ratios(runs: &mut [RunSummary]) {
    let refs: Vec<(String, f64)> = runs
        .iter()
        .filter(|r| r.setup == Setup::Reference)
        .map(|r| (r.flight.clone(), r.energy_j))
        .collect();
    for r in runs.iter_mut() {
        if let Some((_, e)) = refs.iter().find(|(f, _)| *f == r.flight) {
            r.energy_ratio_to_reference = Some(r.energy_j / e);
        }
    }
}
