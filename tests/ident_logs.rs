//! Malformed logs give clear errors naming file, line and column; rows that cannot be used are
//! listed in the report, never dropped silently; and the `identify` binary works end to end.

mod common;

use std::process::Command;

use common::ident::{fly_log, speed_ramps, temp_dir, truth};
use tiltsim::config::Setup;

fn tiltsim() -> Command {
    Command::new(env!("CARGO_BIN_EXE_tiltsim"))
}

fn vehicle() -> String {
    format!("{}/config/vehicle.toml", env!("CARGO_MANIFEST_DIR"))
}

/// A short real flight log as CSV text (2 s of hover and a 1 m move).
fn short_log_text() -> String {
    let config = truth("");
    let mut m = speed_ramps();
    m.waypoints = vec![(
        tiltsim::control::Pose::level(tiltsim::model::Vec3::new(1.0, 0.0, 1.5), 0.0),
        2.0,
    )];
    let mut csv = Vec::new();
    tiltsim::sim::scenario::fly(&config, &m, Setup::Reference, Some(&mut csv)).unwrap();
    String::from_utf8(csv).unwrap()
}

/// Runs `identify` on `text` written to a file; returns (success, stderr, out dir).
fn identify_text(name: &str, text: &str) -> (bool, String, std::path::PathBuf) {
    let dir = temp_dir(name);
    let log = dir.join("flight.csv");
    std::fs::write(&log, text).unwrap();
    let out = dir.join("out");
    let o = tiltsim()
        .args([
            "identify",
            "--log",
            log.to_str().unwrap(),
            "--vehicle",
            &vehicle(),
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    (
        o.status.success(),
        String::from_utf8_lossy(&o.stderr).to_string(),
        out,
    )
}

/// Line number (1-based) of the n-th data row and its fields.
fn data_line(text: &str, n: usize) -> (usize, Vec<String>) {
    let mut seen = 0;
    let mut header = false;
    for (i, l) in text.lines().enumerate() {
        if l.starts_with('#') {
            continue;
        }
        if !header {
            header = true;
            continue;
        }
        seen += 1;
        if seen == n {
            return (i + 1, l.split(',').map(str::to_string).collect());
        }
    }
    panic!("no data row {n}")
}

fn replace_line(text: &str, line: usize, new: &str) -> String {
    text.lines()
        .enumerate()
        .map(|(i, l)| {
            if i + 1 == line {
                new.to_string()
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
        + "\n"
}

#[test]
fn the_binary_identifies_a_tiny_log_and_writes_every_file() {
    let (ok, err, out) = identify_text("cli-ok", &short_log_text());
    assert!(ok, "{err}");
    for f in [
        "report.json",
        "report.md",
        "identified.toml",
        "residual_time.png",
    ] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    for key in [
        "effects",
        "rmse_before",
        "rmse_after",
        "heldout",
        "unexplained",
    ] {
        assert!(json.get(key).is_some(), "report.json lacks {key}");
    }
    for axis in ["fx", "fy", "fz", "tx", "ty", "tz"] {
        assert!(json["rmse_before"][axis].is_number(), "{axis}");
        assert!(json["rmse_after"][axis].is_number(), "{axis}");
    }
    assert!(json["unexplained"]["correlates_with"].is_array());
    // the model file loads back for a re-flight
    let mission = out.join("m.toml");
    std::fs::write(
        &mission,
        "[mission]\nname = \"m\"\ndescription = \"d\"\nstart_m = [0, 0, 1]\nstart_yaw_deg = 0\nhover_before_s = 0.2\nhold_after_s = 0.2\n\
         [[mission.waypoint]]\nposition_m = [0.2, 0, 1]\nyaw_deg = 0\nduration_s = 0.5\n",
    )
    .unwrap();
    let o = tiltsim()
        .args([
            "scenario",
            mission.to_str().unwrap(),
            "--setup",
            "reference",
            "--model",
            out.join("identified.toml").to_str().unwrap(),
            "--out",
            out.join("refly").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn a_truncated_row_names_its_line() {
    let text = short_log_text();
    let (line, fields) = data_line(&text, 50);
    let bad = replace_line(&text, line, &fields[..20].join(","));
    let (ok, err, _) = identify_text("truncated", &bad);
    assert!(!ok);
    assert!(err.contains(&format!("flight.csv:{line}:")), "{err}");
    assert!(err.contains("fields but the header has"), "{err}");
}

#[test]
fn time_going_backwards_names_line_and_column() {
    let text = short_log_text();
    let (line, mut fields) = data_line(&text, 80);
    fields[0] = "0.05".into();
    let bad = replace_line(&text, line, &fields.join(","));
    let (ok, err, _) = identify_text("backwards", &bad);
    assert!(!ok);
    assert!(
        err.contains(&format!("flight.csv:{line}: column 1 \"t\"")),
        "{err}"
    );
    assert!(err.contains("does not increase"), "{err}");
}

#[test]
fn a_missing_column_is_named() {
    let text = short_log_text();
    let header_line = text.lines().position(|l| !l.starts_with('#')).unwrap();
    let cols: Vec<&str> = text.lines().nth(header_line).unwrap().split(',').collect();
    let drop = cols.iter().position(|c| *c == "vy").unwrap();
    let bad: String = text
        .lines()
        .enumerate()
        .map(|(i, l)| {
            if i < header_line {
                l.to_string()
            } else {
                let mut f: Vec<&str> = l.split(',').collect();
                f.remove(drop);
                f.join(",")
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    let (ok, err, _) = identify_text("missing", &bad);
    assert!(!ok);
    assert!(
        err.contains(&format!(
            "flight.csv:{}: missing required column \"vy\"",
            header_line + 1
        )),
        "{err}"
    );
}

#[test]
fn nan_in_a_required_column_names_line_and_column() {
    let text = short_log_text();
    let (line, mut fields) = data_line(&text, 33);
    fields[12] = "NaN".into(); // wy
    let bad = replace_line(&text, line, &fields.join(","));
    let (ok, err, _) = identify_text("nan", &bad);
    assert!(!ok);
    assert!(
        err.contains(&format!(
            "flight.csv:{line}: column 13 \"wy\": not measured"
        )),
        "{err}"
    );
}

#[test]
fn garbage_in_a_known_column_names_line_and_column() {
    let text = short_log_text();
    let (line, mut fields) = data_line(&text, 40);
    fields[15] = "1.2.3".into(); // ay
    let bad = replace_line(&text, line, &fields.join(","));
    let (ok, err, _) = identify_text("garbage", &bad);
    assert!(!ok);
    assert!(
        err.contains(&format!(
            "flight.csv:{line}: column 16 \"ay\": \"1.2.3\" is not a number"
        )),
        "{err}"
    );
}

#[test]
fn an_unmeasured_rotor_speed_excludes_its_row_and_the_report_lists_it() {
    let text = short_log_text();
    let (line, mut fields) = data_line(&text, 120);
    let header: Vec<String> = text
        .lines()
        .find(|l| !l.starts_with('#'))
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect();
    let col = header.iter().position(|c| c == "omega_2").unwrap();
    fields[col] = "nan".into();
    let bad = replace_line(&text, line, &fields.join(","));
    let (ok, err, out) = identify_text("excluded", &bad);
    assert!(ok, "{err}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let excluded = &json["logs"][0]["excluded_rows"];
    assert_eq!(excluded["count"], 1, "{excluded}");
    assert_eq!(excluded["first"][0][0], line as u64, "{excluded}");
    assert!(
        excluded["first"][0][1]
            .as_str()
            .unwrap()
            .contains("omega_2"),
        "{excluded}"
    );
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(
        md.contains(&format!("line {line}: omega_2 not measured")),
        "{md}"
    );
}

#[test]
fn a_log_with_more_rotors_than_the_vehicle_is_refused() {
    let config = truth("");
    let log = fly_log(&config, &speed_ramps(), Setup::Reference);
    let quad = format!("{}/config/quad-x.toml", env!("CARGO_MANIFEST_DIR"));
    let v = tiltsim::config::load(&[std::path::Path::new(&quad)])
        .unwrap()
        .vehicle;
    let err = tiltsim::ident::read_signals(&[log], &v, None)
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default();
    assert!(err.contains("omega_5") && err.contains("4 rotors"), "{err}");
}
