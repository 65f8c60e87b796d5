//! The speed benchmark behind `tiltsim bench`: cost of one physics + control step and real-time
//! factors for one and for many vehicles, with a flight log written at 100 Hz to memory; and
//! ([`swarm`]) whether a swarm of SITL vehicles with full telemetry stays real time.

pub mod instructions;
pub mod swarm;

use std::time::Instant;

use serde::Serialize;

use crate::config::Config;
use crate::control::{Pose, Trajectory};
use crate::log::FlightLogWriter;
use crate::model::Vec3;
use crate::sim::{Runner, Scripted, SimVehicle};

#[derive(Clone, Debug, Serialize)]
pub struct BenchReport {
    /// Wall-clock nanoseconds per physics + control step of one vehicle (with logging).
    pub ns_per_step: f64,
    /// Simulated seconds per wall-clock second, one vehicle, physics and control at the
    /// configured rates (default 1 kHz), log at the configured rate (default 100 Hz).
    pub realtime_factor_1: f64,
    /// The same for `fleet_size` vehicles stepped one after another on one core.
    pub realtime_factor_100: f64,
    pub fleet_size: usize,
    pub physics_rate_hz: u64,
    pub control_rate_hz: u64,
    pub log_rate_hz: u64,
    pub simulated_seconds: f64,
    /// Instructions per step counted by callgrind ([`instructions`]); `None` when not asked
    /// for or valgrind is missing.
    pub instructions_per_step: Option<f64>,
}

type BenchRunner = Runner<Scripted, Vec<u8>>;

/// A vehicle flying a 4 m move over the default world's table, so the proximity code is
/// exercised, logging to memory.
fn bench_vehicle(
    config: &Config,
    offset: f64,
) -> Result<BenchRunner, Box<dyn std::error::Error + Send + Sync>> {
    let start = Pose::level(Vec3::new(0.5 + offset * 1e-3, 0.0, 1.0), 0.0);
    let mut v = SimVehicle::hovering(config, start)?;
    let goal = Pose::level(Vec3::new(4.0, 0.0, 0.95), 0.0);
    v.set_trajectory(Trajectory::through(0.5, start, &[(goal, 4.0)]))?;
    let log = FlightLogWriter::new(Vec::with_capacity(1 << 20), &[])?;
    Ok(Runner::new(v).with_log(Some(log)))
}

/// Steps `vehicles` for `seconds` of sim time, logging each at the log rate; returns wall seconds.
fn run(vehicles: &mut [BenchRunner], config: &Config, seconds: f64) -> std::io::Result<f64> {
    let steps = (seconds * config.sim.physics_rate_hz as f64) as u64;
    let start = Instant::now();
    for _ in 0..steps {
        for v in vehicles.iter_mut() {
            v.step()?;
        }
    }
    let wall = start.elapsed().as_secs_f64();
    std::hint::black_box(&vehicles);
    Ok(wall)
}

/// Runs the benchmark: `seconds` of sim time for one vehicle and for `fleet` vehicles.
pub fn run_bench(
    config: &Config,
    seconds: f64,
    fleet: usize,
) -> Result<BenchReport, Box<dyn std::error::Error + Send + Sync>> {
    let mut one = vec![bench_vehicle(config, 0.0)?];
    run(&mut one, config, 0.5)?; // warm-up
    let mut one = vec![bench_vehicle(config, 0.0)?];
    let wall_1 = run(&mut one, config, seconds)?;
    let mut many = (0..fleet)
        .map(|k| bench_vehicle(config, k as f64))
        .collect::<Result<Vec<_>, _>>()?;
    let fleet_seconds = (seconds / 10.0).max(0.5);
    let wall_n = run(&mut many, config, fleet_seconds)?;
    let steps = seconds * config.sim.physics_rate_hz as f64;
    Ok(BenchReport {
        ns_per_step: wall_1 * 1e9 / steps,
        realtime_factor_1: seconds / wall_1,
        realtime_factor_100: fleet_seconds / wall_n,
        fleet_size: fleet,
        physics_rate_hz: config.sim.physics_rate_hz,
        control_rate_hz: config.sim.control_rate_hz,
        log_rate_hz: config.sim.log_rate_hz,
        simulated_seconds: seconds,
        instructions_per_step: None,
    })
}
