//! PX4 ULog input: the two real flights of tests/data/ulog/ (see its README) read into
//! FlightLogs, checked by physical facts, and `tiltsim identify` on them end to end; files that
//! are not a ULog or are cut short give clear errors.

use std::path::{Path, PathBuf};
use std::process::Command;

use tiltsim::config;
use tiltsim::log::{UlogError, read_ulog};

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/ulog")
        .join(name)
}

fn vehicle(name: &str) -> config::VehicleConfig {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("config")
        .join(name);
    config::load(&[p.as_path()]).unwrap().vehicle
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tiltsim-ulog-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

#[test]
fn esc_status_flight_reads_with_rotor_speeds_and_a_descent() {
    let (log, info) = read_ulog(
        &data("esc_status_log.ulg"),
        &vehicle("px4-quad-esc-status.toml"),
    )
    .unwrap();
    assert_eq!(info.source_format, "PX4 ULog");
    for t in [
        "vehicle_attitude",
        "vehicle_local_position",
        "esc_status",
        "sensor_combined",
    ] {
        assert!(
            info.topics_used.contains_key(t),
            "{t}: {:?}",
            info.topics_used
        );
    }
    // the old log has no vehicle_angular_velocity: the rates come from vehicle_attitude
    assert!(!info.topics_used.contains_key("vehicle_angular_velocity"));
    assert_eq!(log.len(), 1081);
    assert_eq!(info.rows, 1081);
    assert!(
        info.resampling
            .contains("vehicle_attitude samples (27.8 Hz)"),
        "{}",
        info.resampling
    );
    assert!(info.actuators.contains("esc_rpm"));
    assert!(info.geometry.contains("no CA_ROTOR*"));
    let w = log.column("omega_1").unwrap();
    let w_ok: Vec<f64> = w.iter().copied().filter(|x| x.is_finite()).collect();
    // 1330..2980 rpm in the log
    assert!(
        w_ok.iter().all(|&x| (130.0..320.0).contains(&x)),
        "omega range"
    );
    // excluded rows carry reasons; the landing at the end is one
    assert!(!log.excluded.is_empty());
    assert!(
        log.excluded
            .iter()
            .any(|(_, r)| r.starts_with("on the ground"))
    );
    assert_eq!(
        log.excluded.len(),
        info.excluded_by_reason.values().sum::<usize>()
    );
    // physics in W/B: the accelerometer reads about +g along body z up in flight...
    let az: Vec<f64> = log
        .column("az")
        .unwrap()
        .iter()
        .copied()
        .filter(|x| x.is_finite())
        .collect();
    assert!(az.len() > 900);
    assert!((mean(&az) - 9.81).abs() < 1.5, "mean az {}", mean(&az));
    // ...and the vehicle descends (auto mission, descent, landing): z in W (up) falls, vz < 0
    let z = log.required("z");
    let zs: Vec<f64> = z.iter().copied().filter(|x| x.is_finite()).collect();
    assert!(
        zs[0] > zs[zs.len() - 1] + 3.0,
        "z {} -> {}",
        zs[0],
        zs[zs.len() - 1]
    );
    let vz: Vec<f64> = log
        .required("vz")
        .iter()
        .copied()
        .filter(|x| x.is_finite())
        .collect();
    assert!(mean(&vz) < 0.0);
}

#[test]
fn quadrotor_without_gps_reads_with_its_horizontal_state_marked_unknown() {
    let (log, info) = read_ulog(
        &data("quadrotor_local.ulg"),
        &vehicle("px4-quad-local.toml"),
    )
    .unwrap();
    assert_eq!(log.len(), 1848);
    assert!(
        info.resampling
            .contains("vehicle_attitude samples (20.0 Hz)"),
        "{}",
        info.resampling
    );
    assert!(info.topics_used.contains_key("vehicle_angular_velocity"));
    assert!(info.actuators.contains("actuator_motors"));
    // geometry from CA_ROTOR*: PX4 quad X in B, CCW rotors (KM > 0) are -1 here
    let deg: Vec<f64> = info
        .vehicle
        .arm_angles_rad
        .iter()
        .map(|a| a.to_degrees().round())
        .collect();
    assert_eq!(deg, vec![315.0, 135.0, 45.0, 225.0]);
    assert_eq!(info.vehicle.spin_directions, vec![-1.0, -1.0, 1.0, 1.0]);
    assert!(info.geometry.contains("placeholders"));
    // the vehicle file has no thrust map: one is derived from the hover throttle
    let map = info.vehicle.thrust_map.unwrap();
    assert!(
        info.thrust_map
            .as_deref()
            .unwrap()
            .contains("hover_thrust_estimate")
    );
    let u_h = 0.657;
    assert!((4.0 * map.thrust_n(u_h) - info.vehicle.mass_kg * 9.81).abs() < 0.5);
    // no GPS fix, but an accelerometer: the rows are kept, the horizontal state is set to 0 and
    // the log says it is unknown (identify then leaves out every velocity-dependent term)
    let note = log
        .metadata
        .iter()
        .find(|(k, _)| k == tiltsim::log::HORIZONTAL_MOTION_KEY)
        .map(|(_, v)| v.clone())
        .unwrap_or_default();
    assert!(note.contains("1848 of 1848 rows"), "{note}");
    assert!(log.excluded.iter().all(|(_, r)| !r.contains("xy_valid")));
    assert!(log.required("x").iter().all(|x| *x == 0.0));
    assert!(
        log.required("z").iter().all(|x| x.is_finite()),
        "vertical state is valid"
    );
    // at rest before takeoff: specific force +g along body z up, level
    let (ax, az) = (log.column("ax").unwrap(), log.column("az").unwrap());
    let rest = 0..20;
    assert!(
        (mean(&az[rest.clone()]) - 9.81).abs() < 0.3,
        "az at rest {}",
        mean(&az[rest.clone()])
    );
    assert!(mean(&ax[rest]).abs() < 0.3);
    // it climbs to about 2 m: z in W (up) increases
    let z = log.required("z");
    let top = z.iter().copied().fold(f64::MIN, f64::max);
    assert!(top > z[0] + 1.0, "z {} -> max {top}", z[0]);
    // heading: the NED yaw at the start is 0.40 rad (vehicle_local_position.heading); in W it
    // is the opposite turn
    let q = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
        log.required("qw")[0],
        log.required("qx")[0],
        log.required("qy")[0],
        log.required("qz")[0],
    ));
    assert!(
        (q.euler_angles().2 + 0.404).abs() < 0.05,
        "yaw_w {}",
        q.euler_angles().2
    );
}

fn tiltsim(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_tiltsim"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn identify_runs_end_to_end_on_the_esc_status_flight() {
    let out = scratch("esc");
    let (ok, _, err) = tiltsim(&[
        "identify",
        "--log",
        "tests/data/ulog/esc_status_log.ulg",
        "--vehicle",
        "config/px4-quad-esc-status.toml",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let l = &report["logs"][0];
    assert_eq!(l["source_format"], "PX4 ULog");
    assert!(l["resampling"].as_str().unwrap().contains("time base"));
    assert_eq!(l["actuators"], "rotor_speed");
    assert!(l["excluded_rows"]["count"].as_u64().unwrap() > 0);
    assert!(out.join("esc_status_log.ulog.json").exists());
    assert!(
        std::fs::read_to_string(out.join("report.md"))
            .unwrap()
            .contains("PX4 ULog")
    );
}

#[test]
fn identify_on_the_flight_without_gps_reports_without_velocity_terms() {
    let out = scratch("local");
    let (ok, _, err) = tiltsim(&[
        "identify",
        "--log",
        "tests/data/ulog/quadrotor_local.ulg",
        "--vehicle",
        "config/px4-quad-local.toml",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    assert!(!err.contains("panicked"), "{err}");
    let text = std::fs::read_to_string(out.join("report.json")).unwrap();
    let r: serde_json::Value = serde_json::from_str(&text).unwrap();
    // without horizontal motion no drag, inflow or wind can be named
    for e in r["effects"].as_array().unwrap() {
        let name = e["name"].as_str().unwrap();
        assert!(
            !["rotor_drag", "body_drag", "inflow", "wind"].contains(&name),
            "{name}"
        );
    }
    assert!(r["fit_points"].as_u64().unwrap() > 100, "{text}");
}

#[test]
fn a_file_that_is_not_a_ulog_and_a_truncated_ulog_give_clear_errors() {
    let dir = scratch("bad");
    let not_ulog = dir.join("notes.ulg");
    std::fs::write(&not_ulog, "t,x,y,z\n0,0,0,0\n").unwrap();
    let cut = dir.join("cut.ulg");
    let bytes = std::fs::read(data("esc_status_log.ulg")).unwrap();
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let header_only = dir.join("header.ulg");
    std::fs::write(&header_only, &bytes[..10]).unwrap();
    let v = vehicle("px4-quad-esc-status.toml");
    assert!(matches!(
        read_ulog(&not_ulog, &v),
        Err(UlogError::NotUlog { .. })
    ));
    assert!(matches!(
        read_ulog(&cut, &v),
        Err(UlogError::Truncated { .. })
    ));
    assert!(matches!(
        read_ulog(&header_only, &v),
        Err(UlogError::Truncated { .. })
    ));
    for (file, what) in [
        (&not_ulog, "not a PX4 ULog file"),
        (&cut, "truncated ULog"),
        (&header_only, "truncated ULog"),
    ] {
        let (ok, _, err) = tiltsim(&[
            "identify",
            "--log",
            file.to_str().unwrap(),
            "--vehicle",
            "config/px4-quad-esc-status.toml",
            "--out",
            dir.join("out").to_str().unwrap(),
        ]);
        assert!(!ok);
        assert!(
            err.contains(&file.display().to_string()) && err.contains(what),
            "{err}"
        );
        assert!(!err.contains("panicked"), "{err}");
    }
}
