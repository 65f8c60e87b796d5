//! The thesis flights (section 5.2): mission files, a headless run, and its measurements.

use std::io::Write;
use std::path::Path;

use serde::Serialize;
use toml::Table;

use super::SimVehicle;
use super::fault::ScheduledFault;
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
    /// False when the run stopped on a numerical fault.
    pub completed: bool,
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

/// [`fly`] with actuator faults injected at their times.
pub fn fly_with_faults(
    config: &Config,
    mission: &Mission,
    setup: Setup,
    faults: &[ScheduledFault],
    log: Option<&mut dyn Write>,
) -> Result<RunResult, Box<dyn std::error::Error + Send + Sync>> {
    let mut pending: Vec<ScheduledFault> = faults.to_vec();
    pending.sort_by_key(|f| std::cmp::Reverse(f.at));
    let mut config = config.clone();
    config.controller.setup = setup;
    if let Some(w) = &mission.world {
        config.world = w.clone();
    }
    let mut vehicle = SimVehicle::hovering(&config, mission.start)?;
    let t0 = mission.hover_before_s;
    vehicle.set_trajectory(crate::control::Trajectory::through(
        t0,
        mission.start,
        &mission.waypoints,
    ))?;
    let log_every = config.sim.physics_rate_hz / config.sim.log_rate_hz;
    let dt_log = 1.0 / config.sim.log_rate_hz as f64;
    let mut writer = match log {
        Some(out) => Some(FlightLogWriter::new(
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
        )?),
        None => None,
    };
    let end = SimTime::from_secs_f64(mission.duration_s());
    let mut samples = Vec::new();
    let (mut sum_sq, mut max_e, mut max_att, mut n, mut min_w, mut max_alpha, mut over) =
        (0.0, 0.0f64, 0.0f64, 0usize, f64::INFINITY, 0.0f64, 0.0);
    let mut tick: u64 = 0;
    loop {
        if tick.is_multiple_of(log_every) {
            let tel = vehicle.telemetry();
            let e = (tel.reference.p - tel.p_w).norm();
            let r = *tel.q_wb.to_rotation_matrix().matrix();
            sum_sq += e * e;
            max_e = max_e.max(e);
            max_att = max_att.max(rotation_angle(&r, &tel.reference.r));
            n += 1;
            let omega_sq = tel.rotor_speed_rad_s.map(|w| w * w);
            min_w = omega_sq.iter().copied().fold(min_w, f64::min);
            max_alpha = tel.alpha.iter().map(|a| a.abs()).fold(max_alpha, f64::max);
            let over_surface = tel.rotor_surface.iter().any(Option::is_some);
            if over_surface {
                over += dt_log;
            }
            let (roll, pitch, yaw) = tel.q_wb.euler_angles();
            samples.push(Sample {
                t: tel.time.as_secs_f64(),
                p: tel.p_w,
                euler: Vec3::new(roll, pitch, yaw),
                omega_sq,
                alpha: tel.alpha,
                energy_j: tel.energy_j,
                over_surface,
            });
            if let Some(w) = writer.as_mut() {
                let (omega_cmd, alpha_cmd) = vehicle.commanded_actuators();
                w.write_row(&tel, &omega_cmd, &alpha_cmd)?;
            }
        }
        if vehicle.time() >= end || vehicle.phase() == super::Phase::Fault {
            break;
        }
        while pending.last().is_some_and(|f| f.at <= vehicle.time()) {
            if let Some(f) = pending.pop() {
                vehicle.inject_fault(f.fault);
            }
        }
        vehicle.step();
        tick += 1;
    }
    if let Some(w) = writer.as_mut() {
        w.flush()?;
    }
    let tel = vehicle.telemetry();
    let goal = mission.goal();
    let completed = vehicle.phase() != super::Phase::Fault;
    let summary = RunSummary {
        flight: mission.name.clone(),
        setup,
        duration_s: tel.time.as_secs_f64(),
        energy_j: tel.energy_j,
        energy_ratio_to_reference: None,
        rms_position_error_m: (sum_sq / n.max(1) as f64).sqrt(),
        max_position_error_m: max_e,
        max_attitude_error_rad: max_att,
        final_alpha_rad: tel.alpha,
        final_alpha_deg: tel.alpha.map(f64::to_degrees),
        final_mean_omega_sq: tel.rotor_speed_rad_s.iter().map(|w| w * w).sum::<f64>() / N as f64,
        min_omega_sq: min_w,
        max_abs_alpha_rad: max_alpha,
        time_over_surface_s: over,
        final_position_m: [tel.p_w.x, tel.p_w.y, tel.p_w.z],
        reached_goal: completed
            && (tel.p_w - goal.p).norm() < GOAL_TOLERANCE_M
            && tel.v_w.norm() < GOAL_SPEED_TOLERANCE_M_S,
        completed,
    };
    Ok(RunResult { summary, samples })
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
