//! Speed of `tiltsim identify` on one hour of 100 Hz log (ignored by default: it writes a
//! ~400 MB log). Run with
//!
//!   cargo test --release --test ident_speed -- --ignored --nocapture
//!
//! It flies one hour of the excitation flights with rotor drag and sensor noise, writes the log,
//! and times the `identify` binary on it (reading, fit, report, figures).

mod common;

use std::time::Instant;

use common::ident::{everything, temp_dir, truth};
use tiltsim::config::Setup;
use tiltsim::sim::scenario::fly;

#[test]
#[ignore]
fn identify_one_hour_of_100_hz_log_in_under_a_minute() {
    let config = truth("[plant.unmodelled]\nrotor_drag_coefficient = 0.0015\n");
    let base = everything();
    let mut mission = base.clone();
    mission.waypoints.clear();
    while mission.duration_s() < 3600.0 {
        mission.waypoints.push((base.start, 2.0));
        mission.waypoints.extend(base.waypoints.iter().copied());
    }
    let dir = temp_dir("speed");
    let log = dir.join("hour.csv");
    let file = std::fs::File::create(&log).unwrap();
    let mut w = std::io::BufWriter::new(file);
    let flight = Instant::now();
    let r = fly(&config, &mission, Setup::Reference, Some(&mut w)).unwrap();
    drop(w);
    let size = std::fs::metadata(&log).unwrap().len();
    eprintln!(
        "flew {:.0} s in {:.1} s; log {:.0} MB",
        r.summary.duration_s,
        flight.elapsed().as_secs_f64(),
        size as f64 / 1e6
    );
    let vehicle = format!("{}/config/vehicle.toml", env!("CARGO_MANIFEST_DIR"));
    let start = Instant::now();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_tiltsim"))
        .args([
            "identify",
            "--log",
            log.to_str().unwrap(),
            "--vehicle",
            &vehicle,
            "--out",
            dir.join("out").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let seconds = start.elapsed().as_secs_f64();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    eprintln!(
        "identify on {:.0} s of 100 Hz log: {seconds:.1} s wall clock\n{}",
        r.summary.duration_s,
        String::from_utf8_lossy(&out.stdout)
    );
    if std::env::var("TILTSIM_KEEP_LOG").is_err() {
        let _ = std::fs::remove_file(&log);
    }
    assert!(seconds < 60.0, "identify took {seconds:.1} s");
}
