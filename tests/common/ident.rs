//! Flights with undeclared effects for the identification tests: exciting trajectories, seeded
//! sensor noise, logs written and read back through the flight-log format.

use std::path::PathBuf;

use tiltsim::config::{Config, Setup, WorldConfig, from_sources};
use tiltsim::control::Pose;
use tiltsim::ident::report::{EffectEntry, Report};
use tiltsim::ident::{IdentifyOptions, run};
use tiltsim::log::FlightLog;
use tiltsim::model::Vec3;
use tiltsim::sim::scenario::{Mission, fly};

/// Seeded IMU noise of every test flight (a good MEMS IMU at 1 kHz).
pub const NOISE: &str =
    "[plant.unmodelled.imu]\naccel_noise_m_s2 = 0.05\ngyro_noise_rad_s = 0.005\n";

/// A flat world: ground at z = 0, nothing else.
pub fn open_field() -> WorldConfig {
    WorldConfig {
        ground_z_m: 0.0,
        surfaces: Vec::new(),
    }
}

fn mission(name: &str, start: Pose, waypoints: Vec<(Pose, f64)>) -> Mission {
    Mission {
        name: name.into(),
        description: name.into(),
        start,
        hover_before_s: 1.0,
        hold_after_s: 1.0,
        waypoints,
        world: Some(open_field()),
    }
}

fn level(x: f64, y: f64, z: f64, yaw_deg: f64) -> Pose {
    Pose::level(Vec3::new(x, y, z), yaw_deg.to_radians())
}

/// Speed ramps along x and y up to ~3 m/s, climbs and descents, full yaw turns, at 1-2.5 m.
pub fn speed_ramps() -> Mission {
    let start = level(0.0, 0.0, 1.5, 0.0);
    let w = vec![
        (level(6.0, 0.0, 1.5, 0.0), 4.0),
        (level(6.0, 5.0, 2.5, 90.0), 4.0),
        (level(0.0, 5.0, 1.0, 180.0), 4.0),
        (level(0.0, 0.0, 2.0, 270.0), 4.0),
        (level(4.0, -4.0, 1.2, 360.0), 4.0),
        (level(-3.0, -1.0, 2.4, 450.0), 4.0),
        (level(0.0, 0.0, 1.5, 540.0), 4.0),
        (level(5.0, 2.0, 1.5, 450.0), 3.5),
        (level(0.0, 0.0, 1.5, 360.0), 3.5),
    ];
    mission("speed-ramps", start, w)
}

/// Climbs and descents of 1.5 m in 1.5 s (|v_z| up to ~2 m/s) with small lateral moves.
pub fn climbs() -> Mission {
    let start = level(0.0, 0.0, 1.0, 0.0);
    let mut w = Vec::new();
    for k in 0..6 {
        let up = if k % 2 == 0 { 2.8 } else { 1.0 };
        w.push((level(0.3 * k as f64, 0.0, up, 20.0 * k as f64), 1.4));
    }
    w.push((level(0.0, 0.0, 1.0, 0.0), 2.0));
    mission("climbs", start, w)
}

/// Hovers at several heights over the ground (hub heights ~0.15 to 1.5 m) with moves between.
pub fn heights_over_ground() -> Mission {
    let start = level(0.0, 0.0, 1.5, 0.0);
    let mut w = Vec::new();
    for (k, z) in [0.16, 0.25, 0.4, 0.6, 0.9, 1.5, 0.2, 0.32, 0.5, 1.1]
        .iter()
        .enumerate()
    {
        w.push((level(0.4 * (k % 3) as f64, 0.0, *z, 0.0), 1.5));
        w.push((level(0.4 * (k % 3) as f64, 0.0, *z, 0.0), 1.5));
    }
    mission("heights", start, w)
}

/// Hovers at several heights below z = 3 (hubs 0.1 to 1.5 m under it).
pub fn heights_under(ceiling_z: f64) -> Mission {
    let start = level(0.0, 0.0, ceiling_z - 1.5, 0.0);
    let mut w = Vec::new();
    // closer than ~0.25 m the suction of the ceiling outgrows the controller's stiffness
    for (k, d) in [0.25, 0.3, 0.4, 0.55, 0.9, 1.5, 0.27, 0.35, 0.48, 1.1]
        .iter()
        .enumerate()
    {
        w.push((level(0.4 * (k % 3) as f64, 0.0, ceiling_z - d, 0.0), 1.5));
        w.push((level(0.4 * (k % 3) as f64, 0.0, ceiling_z - d, 0.0), 1.5));
    }
    mission("heights-under-ceiling", start, w)
}

/// Fast lateral moves at constant attitude and height (the rotors tilt hard and fast), with
/// roll and pitch holds and yaw turns.
pub fn tilt_changes() -> Mission {
    let start = level(0.0, 0.0, 1.5, 0.0);
    let mut w = Vec::new();
    let moves = [
        (1.0, 0.0),
        (-1.0, 0.0),
        (0.0, 1.0),
        (0.0, -1.0),
        (0.8, 0.8),
        (-0.8, -0.8),
        (0.8, -0.8),
        (-0.8, 0.8),
    ];
    for (k, (x, y)) in moves.iter().enumerate() {
        let yaw = 20.0 * (k / 2) as f64;
        w.push((level(0.6 * x, 0.6 * y, 1.5, yaw), 1.2));
        w.push((level(0.0, 0.0, 1.5, yaw), 1.2));
    }
    for (r, p) in [(0.15, 0.0), (0.0, 0.15), (-0.15, 0.0), (0.0, -0.15)] {
        w.push((Pose::euler(Vec3::new(0.0, 0.0, 1.5), r, p, 1.2), 1.2));
        w.push((level(0.0, 0.0, 1.5, 1.2f64.to_degrees()), 1.2));
    }
    mission("tilt-changes", start, w)
}

/// Roll, pitch and yaw swings of 0.3 rad in 0.8 s at a fixed point (strong angular
/// accelerations: thrust moments that tell a thrust-coefficient error from a mass error).
pub fn attitude_swings() -> Mission {
    let p = Vec3::new(0.0, 0.0, 1.5);
    let start = Pose::level(p, 0.0);
    let mut w = Vec::new();
    for (r, q, y) in [
        (0.3, 0.0, 0.0),
        (-0.3, 0.0, 0.0),
        (0.0, 0.3, 0.0),
        (0.0, -0.3, 0.0),
        (0.2, 0.2, 0.6),
        (-0.2, -0.2, -0.6),
        (0.0, 0.0, 0.0),
    ] {
        w.push((Pose::euler(p, r, q, y), 0.8));
    }
    mission("attitude-swings", start, w)
}

/// All excitations one after the other (a long, rich flight).
pub fn everything() -> Mission {
    let parts = [speed_ramps(), climbs(), tilt_changes(), attitude_swings()];
    let mut w = Vec::new();
    for p in &parts {
        w.push((p.start, 2.0));
        w.extend(p.waypoints.iter().copied());
    }
    mission("everything", speed_ramps().start, w)
}

/// The configuration of the truth: the embedded defaults with `overlay` (TOML) and the noise.
pub fn truth(overlay: &str) -> Config {
    from_sources(&[("noise.toml", NOISE), ("truth.toml", overlay)]).expect("test overlay is valid")
}

/// Flies `mission` with `config` and returns the flight log, read back from its CSV text.
pub fn fly_log(config: &Config, mission: &Mission, setup: Setup) -> FlightLog {
    let mut csv = Vec::new();
    let result = fly(config, mission, setup, Some(&mut csv)).expect("flight runs");
    let m = &result.summary;
    assert!(m.completed, "flight {} did not complete", mission.name);
    eprintln!(
        "flight {}: RMS position error {:.3} m, max attitude error {:.1} deg, min Omega {:.0}, max |alpha| {:.2} rad",
        mission.name,
        m.rms_position_error_m,
        m.max_attitude_error_rad.to_degrees(),
        m.min_omega_sq,
        m.max_abs_alpha_rad
    );
    FlightLog::parse(&format!("{}.csv", mission.name), csv.as_slice()).expect("own log reads")
}

/// A fresh temporary directory.
pub fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tiltsim-ident-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

/// Identifies from `logs` with the thesis vehicle file; writes into a temp dir named `name`.
pub fn identify(name: &str, logs: &[FlightLog], config: &Config) -> Report {
    let out = temp_dir(name);
    run(logs, &config.vehicle, &IdentifyOptions::default(), &out)
        .expect("identify runs")
        .report
}

/// The one effect named `name` (and `rotor`, 1-based), or a failure that prints the report.
pub fn effect<'a>(r: &'a Report, name: &str, rotor: Option<usize>) -> &'a EffectEntry {
    r.effects
        .iter()
        .find(|e| e.name == name && (rotor.is_none() || e.rotor == rotor))
        .unwrap_or_else(|| {
            panic!(
                "effect {name} (rotor {rotor:?}) not found; conclusion: {}; effects: {:#?}; rejected: {:?}; steps: {:?}",
                r.conclusion, r.effects, r.rejected, r.selection_steps
            )
        })
}

/// Asserts |got / want - 1| <= tol, with a readable message.
pub fn assert_close(what: &str, got: f64, want: f64, tol: f64) {
    assert!(
        (got / want - 1.0).abs() <= tol,
        "{what}: identified {got:.6}, truth {want:.6} (off by {:+.1} %, allowed {:.0} %)",
        100.0 * (got / want - 1.0),
        100.0 * tol
    );
}

/// Held-out RMSE reduction on the axis the nominal model misses most (relative to the noise).
pub fn main_axis_reduction(r: &Report) -> (usize, f64) {
    let before = r.rmse_before.to_array();
    let noise = r.noise.residual.to_array();
    let reduction = r.rmse_reduction_pct.to_array();
    let axis = (0..6)
        .max_by(|a, b| (before[*a] / noise[*a]).total_cmp(&(before[*b] / noise[*b])))
        .unwrap_or(0);
    (axis, reduction[axis])
}

/// Asserts the held-out RMSE on the main axis falls by at least `pct` %.
pub fn assert_reduces(r: &Report, pct: f64) {
    let (axis, red) = main_axis_reduction(r);
    assert!(
        red >= pct,
        "held-out RMSE on {} falls by {red:.1} % only (want >= {pct} %): before {:?}, after {:?}",
        ["fx", "fy", "fz", "tx", "ty", "tz"][axis],
        r.rmse_before,
        r.rmse_after
    );
}

/// Prints the essentials of a report (shown with --nocapture).
pub fn show(r: &Report) {
    eprintln!("conclusion: {}", r.conclusion);
    for e in &r.effects {
        eprintln!(
            "  {} rotor {:?} form {:?}: {:?} se {:?} ambiguous {:?}",
            e.name, e.rotor, e.form, e.parameters, e.std_errors, e.ambiguous_with
        );
    }
    eprintln!("  before {:?}\n  after  {:?}", r.rmse_before, r.rmse_after);
    eprintln!("  unexplained {:?}", r.unexplained.correlates_with);
    eprintln!("  rejected {:?}", r.rejected);
}
