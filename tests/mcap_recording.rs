//! `flight.mcap` beside `flight.csv`: read back with the `mcap` crate (not the writer's), it has
//! the documented channels and schemas, one message per log row (the scene at 20 Hz), and the
//! per-rotor values of the CSV at the same times.

use std::collections::HashMap;
use std::process::Command;

/// Column `name` of a CSV written by `tiltsim scenario` (comment lines start with '#').
fn csv_columns(text: &str) -> HashMap<String, Vec<f64>> {
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let mut cols: HashMap<String, Vec<f64>> =
        header.iter().map(|h| (h.to_string(), vec![])).collect();
    for l in lines {
        for (h, v) in header.iter().zip(l.split(',')) {
            cols.get_mut(*h).unwrap().push(v.parse().unwrap());
        }
    }
    cols
}

#[test]
fn flight_1_recording_has_every_channel_and_the_csv_values() {
    let out = std::env::temp_dir().join(format!("tiltsim-mcap-{}", std::process::id()));
    let status = Command::new(env!("CARGO_BIN_EXE_tiltsim"))
        .args([
            "scenario",
            "flight1",
            "--setup",
            "extended-control",
            "--out",
        ])
        .arg(&out)
        .output()
        .expect("run tiltsim");
    assert!(
        status.status.success(),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );
    let dir = out.join("flight1").join("extended-control");
    let csv = csv_columns(&std::fs::read_to_string(dir.join("flight.csv")).unwrap());
    let bytes = std::fs::read(dir.join("flight.mcap")).unwrap();
    let rows = csv["t"].len();
    let duration_s = csv["t"][rows - 1] - csv["t"][0];

    let mut count: HashMap<String, usize> = HashMap::new();
    let mut schema: HashMap<String, (String, String)> = HashMap::new();
    let mut rotor_rows = 0;
    for m in mcap::MessageStream::new(&bytes).expect("an MCAP file") {
        let m = m.expect("a readable message");
        let topic = m.channel.topic.clone();
        *count.entry(topic.clone()).or_default() += 1;
        let s = m
            .channel
            .schema
            .as_ref()
            .expect("every channel has a schema");
        schema.insert(
            topic.clone(),
            (s.name.clone(), m.channel.message_encoding.clone()),
        );
        if topic == "/rotors" {
            // the row of the CSV at this log time
            let t = m.log_time as f64 * 1e-9;
            let k = csv["t"]
                .iter()
                .position(|x| (x - t).abs() < 1e-6)
                .unwrap_or_else(|| panic!("no CSV row at t = {t}"));
            let j: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
            for i in 0..6 {
                for (key, col) in [
                    ("omega_rad_s", "omega"),
                    ("alpha_rad", "alpha"),
                    ("lambda", "lambda"),
                ] {
                    let got = j[key][i].as_f64().unwrap();
                    let want = csv[&format!("{col}_{}", i + 1)][k];
                    assert!(
                        (got - want).abs() <= 1e-12 * want.abs().max(1.0),
                        "{key}[{i}] at t = {t}: {got} vs {want}"
                    );
                }
                // eq. 2.6: T_i = c_f lambda_i w_i^2, c_f = 1e-3 N/(rad/s)^2 (Table 5.1)
                let w = csv[&format!("omega_{}", i + 1)][k];
                let l = csv[&format!("lambda_{}", i + 1)][k];
                let thrust = j["thrust_n"][i].as_f64().unwrap();
                assert!((thrust - 1e-3 * l * w * w).abs() < 1e-9, "thrust {thrust}");
            }
            rotor_rows += 1;
        }
    }
    let _ = std::fs::remove_dir_all(&out);

    for (topic, name, encoding) in [
        ("/tf", "foxglove.FrameTransforms", "protobuf"),
        ("/scene", "foxglove.SceneUpdate", "protobuf"),
        ("/rotors", "tiltsim.Rotors", "json"),
        ("/vehicle", "tiltsim.Vehicle", "json"),
    ] {
        assert_eq!(
            schema.get(topic),
            Some(&(name.to_string(), encoding.to_string())),
            "{topic}"
        );
    }
    // one message per log row; the scene at 20 Hz over the flight, both ends included
    for topic in ["/tf", "/rotors", "/vehicle"] {
        assert_eq!(count[topic], rows, "{topic}");
    }
    assert_eq!(rotor_rows, rows);
    let scenes = (duration_s * 20.0).floor() as usize + 1;
    assert!(
        count["/scene"].abs_diff(scenes) <= 1,
        "{} scenes for {duration_s} s",
        count["/scene"]
    );
}
