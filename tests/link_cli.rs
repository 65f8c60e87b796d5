//! `tiltsim run` as a process: starts the SITL, sends heartbeats, stops at --duration.

use std::net::UdpSocket;
use std::time::Duration;

/// A fresh temp dir with a config that binds free local ports and sends to `gcs` and `api`.
fn ports_config(name: &str, gcs: &str, api: &str) -> (std::path::PathBuf, std::path::PathBuf) {
    let dir = std::env::temp_dir().join(format!("tiltsim-cli-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cfg = dir.join("ports.toml");
    std::fs::write(
        &cfg,
        format!("[link.gcs]\nlocal_port = 0\nremote = \"{gcs}\"\n[link.api]\nlocal_port = 0\nremote = \"{api}\"\n"),
    )
    .unwrap();
    (dir, cfg)
}

#[test]
fn tiltsim_run_starts_the_sitl_and_stops_at_the_duration() {
    let gcs = UdpSocket::bind("127.0.0.1:0").unwrap();
    let api = UdpSocket::bind("127.0.0.1:0").unwrap();
    let (dir, cfg) = ports_config(
        "run",
        &gcs.local_addr().unwrap().to_string(),
        &api.local_addr().unwrap().to_string(),
    );
    let child = std::process::Command::new(env!("CARGO_BIN_EXE_tiltsim"))
        .args([
            "--config",
            cfg.to_str().unwrap(),
            "run",
            "--speed",
            "10",
            "--duration",
            "3",
            "--instance",
            "2",
        ])
        .arg("--out")
        .arg(dir.join("run"))
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    gcs.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    let mut buf = [0u8; 512];
    let (n, _) = gcs.recv_from(&mut buf).expect("a frame from the SITL");
    let mut reader = mavlink::MavlinkReader::new(&buf[..n]);
    let (header, _) = reader
        .read_any_message::<mavlink::dialects::common::MavMessage>()
        .expect("valid MAVLink");
    assert_eq!(header.system_id, 3, "--instance 2 is system id 3");
    let out = child.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("sim 3.0 s in"),
        "the run reports its sim time: {stderr}"
    );
    assert!(dir.join("run/flight.csv").exists() && dir.join("run/traffic.tlog").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn tiltsim_run_injects_a_fault_and_announces_it_on_the_link() {
    let gcs = UdpSocket::bind("127.0.0.1:0").unwrap();
    let api = UdpSocket::bind("127.0.0.1:0").unwrap();
    let (dir, cfg) = ports_config(
        "fault",
        &gcs.local_addr().unwrap().to_string(),
        &api.local_addr().unwrap().to_string(),
    );
    let bin = env!("CARGO_BIN_EXE_tiltsim");
    let bad = std::process::Command::new(bin)
        .args(["--config", cfg.to_str().unwrap(), "run", "--no-log"])
        .args(["--fault", "rotor9@t=1s", "--duration", "1"])
        .output()
        .unwrap();
    assert!(!bad.status.success(), "rotor 9 does not exist");
    let child = std::process::Command::new(bin)
        .args(["--config", cfg.to_str().unwrap(), "run", "--no-log"])
        .args([
            "--speed",
            "10",
            "--duration",
            "2",
            "--fault",
            "rotor3@t=0.5s",
        ])
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    gcs.set_read_timeout(Some(Duration::from_secs(1))).unwrap();
    let end = std::time::Instant::now() + Duration::from_secs(5);
    let mut seen = None;
    let mut buf = [0u8; 2048];
    while seen.is_none() && std::time::Instant::now() < end {
        let Ok((n, _)) = gcs.recv_from(&mut buf) else {
            continue;
        };
        let mut reader = mavlink::MavlinkReader::new(&buf[..n]);
        while let Ok((_, m)) = reader.read_any_message::<mavlink::dialects::common::MavMessage>() {
            if let mavlink::dialects::common::MavMessage::STATUSTEXT(t) = m {
                let text = t.text.to_str().unwrap_or("").to_string();
                if text.starts_with("Fault") {
                    seen = Some((t.severity, text));
                }
            }
        }
    }
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success());
    assert_eq!(
        seen,
        Some((
            mavlink::dialects::common::MavSeverity::MAV_SEVERITY_CRITICAL,
            "Fault: rotor 3 failed".to_string()
        ))
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn sigterm_leaves_a_complete_flight_log_and_tlog() {
    let (dir, cfg) = ports_config("term", "127.0.0.1:9", "127.0.0.1:9");
    let run = dir.join("run");
    let child = std::process::Command::new(env!("CARGO_BIN_EXE_tiltsim"))
        .args(["--config", cfg.to_str().unwrap(), "run", "--speed", "20"])
        .arg("--out")
        .arg(&run)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    let kill = std::process::Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let out = child.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let csv = std::fs::read(run.join("flight.csv")).unwrap();
    assert_eq!(csv.last(), Some(&b'\n'), "the last row is complete");
    let log =
        tiltsim::log::FlightLog::read(&run.join("flight.csv")).expect("the reader accepts it");
    // 1.5 s wall at 20x is about 30 s of sim at 100 Hz
    assert!(log.len() > 1000, "{} rows", log.len());
    let tlog = std::fs::read(run.join("traffic.tlog")).unwrap();
    assert!(tlog.len() > 1000, "tlog has {} bytes", tlog.len());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn sigkill_leaves_a_flight_log_the_reader_accepts_up_to_the_last_whole_row() {
    let (dir, cfg) = ports_config("kill", "127.0.0.1:9", "127.0.0.1:9");
    let run = dir.join("run");
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_tiltsim"))
        .args(["--config", cfg.to_str().unwrap(), "run", "--speed", "20"])
        .arg("--out")
        .arg(&run)
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(1000));
    child.kill().unwrap(); // SIGKILL
    let _ = child.wait();
    let path = run.join("flight.csv");
    let log = tiltsim::log::FlightLog::read(&path).expect("the reader accepts a killed run's log");
    assert!(log.len() > 100, "{} rows", log.len());
    // and a log cut mid-row (as SIGKILL can leave it) loses only that row
    let text = std::fs::read(&path).unwrap();
    let end = text.len() - 1;
    let cut_at = (text[..end].iter().rposition(|&b| b == b'\n').unwrap() + 5).min(end);
    let cut = dir.join("cut.csv");
    std::fs::write(&cut, &text[..cut_at]).unwrap();
    let partial = tiltsim::log::FlightLog::read(&cut).expect("partial last row dropped");
    let whole_rows = if text.last() == Some(&b'\n') {
        log.len() - 1
    } else {
        log.len()
    };
    assert_eq!(partial.len(), whole_rows);
    let _ = std::fs::remove_dir_all(&dir);
}
