//! The `tiltsim` binary on tiny inputs: errors a person can act on, and the files it promises.

use std::path::PathBuf;
use std::process::Command;

fn tiltsim() -> Command {
    Command::new(env!("CARGO_BIN_EXE_tiltsim"))
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tiltsim-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn a_bad_config_file_names_file_key_and_reason_for_every_problem() {
    let dir = temp_dir("badcfg");
    let file = dir.join("bad.toml");
    std::fs::write(
        &file,
        "[vehicle]\nmass_kg = 0\narm_lenght_m = 0.4\n[sim]\nlog_rate_hz = 7\n",
    )
    .unwrap();
    let out = tiltsim()
        .args([
            "--config",
            file.to_str().unwrap(),
            "bench",
            "--seconds",
            "0.01",
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    let f = file.display().to_string();
    assert!(
        err.contains(&format!("{f}: vehicle.mass_kg: must be > 0")),
        "{err}"
    );
    assert!(
        err.contains(&format!("{f}: vehicle.arm_lenght_m: unknown key")),
        "{err}"
    );
    assert!(
        err.contains(&format!(
            "{f}: sim.log_rate_hz: must be > 0 and divide physics_rate_hz"
        )),
        "{err}"
    );
    assert!(err.contains("3 problem(s)"), "{err}");
}

#[test]
fn a_missing_config_file_is_a_clear_error() {
    let out = tiltsim()
        .args(["--config", "/nonexistent/x.toml", "bench"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot read /nonexistent/x.toml"));
}

#[test]
fn bench_json_has_the_promised_keys() {
    let out = tiltsim()
        .args(["bench", "--json", "--seconds", "0.2", "--fleet", "3"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in ["ns_per_step", "realtime_factor_1", "realtime_factor_100"] {
        assert!(v[key].as_f64().is_some_and(|x| x > 0.0), "{key} in {v}");
    }
}

#[test]
fn scenario_writes_logs_figures_and_summaries() {
    let dir = temp_dir("scenario");
    let out = tiltsim()
        .args([
            "scenario",
            "flight3",
            "--setup",
            "reference",
            "--setup",
            "extended-control",
            "--out",
            dir.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains("[1/2] flight3/reference") && err.contains("[2/2] flight3/extended-control"),
        "progress lines: {err}"
    );
    for f in [
        "flight3/reference/flight.csv",
        "flight3/reference/flight.png",
        "flight3/extended-control/flight.png",
        "flight3/energy.png",
        "summary.md",
        "summary.json",
    ] {
        let p = dir.join(f);
        assert!(
            p.metadata().is_ok_and(|m| m.len() > 200),
            "{} missing or empty",
            p.display()
        );
    }
    let png = std::fs::read(dir.join("flight3/energy.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    let runs = summary["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 2);
    assert_eq!(runs[1]["flight"], "flight3");
    assert_eq!(runs[1]["setup"], "extended-control");
    assert_eq!(runs[1]["final_alpha_rad"].as_array().unwrap().len(), 6);
    assert!(runs[1]["energy_ratio_to_reference"].as_f64().unwrap() < 1.0);
    assert_eq!(runs[1]["reached_goal"], true);
}

#[test]
fn an_unknown_flight_or_setup_is_refused() {
    let out = tiltsim().args(["scenario", "flight9"]).output().unwrap();
    assert!(!out.status.success());
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("unknown flight \"flight9\""),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = tiltsim()
        .args(["scenario", "flight1", "--setup", "fast"])
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&out.stderr).contains("unknown setup \"fast\""));
}

#[test]
fn scenario_with_a_rotor_failure_still_reaches_the_goal_and_a_bad_fault_is_refused() {
    let dir = temp_dir("fault");
    let out = tiltsim()
        .args([
            "scenario",
            "flight1",
            "--setup",
            "extended-control",
            "--fault",
            "rotor3@t=12s",
            "--out",
            dir.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    let run = &summary["runs"][0];
    assert_eq!(run["reached_goal"], true, "{run}");
    assert_eq!(
        run["min_omega_sq"].as_f64(),
        Some(0.0),
        "rotor 3 stopped: {run}"
    );
    let out = tiltsim()
        .args(["scenario", "flight1", "--fault", "rotor9@t=1s"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("rotor 9 does not exist"));
}

#[test]
fn a_sweep_split_in_shards_merges_back_to_every_job() {
    let dir = temp_dir("sweep");
    let sweep = dir.join("s.toml");
    std::fs::write(
        &sweep,
        "[sweep]\nname = \"s\"\nflights = [\"flight3\"]\nsetups = [\"reference\"]\nseeds = [1, 2]\n\
         [[sweep.parameter]]\nkey = \"vehicle.mass_kg\"\nvalues = [2.0, -1.0]\n",
    )
    .unwrap();
    let out_dir = dir.join("out");
    for shard in ["0/3", "1/3", "2/3"] {
        let out = tiltsim()
            .args([
                "scenario",
                "--sweep",
                sweep.to_str().unwrap(),
                "--shard",
                shard,
                "--out",
                out_dir.to_str().unwrap(),
            ])
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let out = tiltsim()
        .args(["merge", out_dir.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let merged: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("summary.json")).unwrap())
            .unwrap();
    let results = merged["results"].as_array().unwrap();
    assert_eq!(results.len(), 4);
    assert_eq!(merged["missing"].as_array().unwrap().len(), 0);
    // the negative mass is refused by the configuration, naming the sweep file, and only those jobs fail
    let failed: Vec<&serde_json::Value> =
        results.iter().filter(|r| !r["error"].is_null()).collect();
    assert_eq!(failed.len(), 2);
    assert!(
        failed[0]["error"]
            .as_str()
            .unwrap()
            .contains("vehicle.mass_kg: must be > 0"),
        "{}",
        failed[0]
    );
    assert!(
        results
            .iter()
            .filter(|r| r["error"].is_null())
            .all(|r| r["summary"]["reached_goal"] == true)
    );
    // a lost shard is detected
    std::fs::remove_file(out_dir.join("shard-1-of-3.json")).unwrap();
    let out = tiltsim()
        .args(["merge", out_dir.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("jobs missing from the shards: [1]"));
}
