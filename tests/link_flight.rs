//! Whole flights over loopback UDP: mission upload -> fly -> reached -> land -> disarm, the
//! download round trip, RTL, and offboard position plus a held 10 degree roll.
#![allow(deprecated)]

mod link_common;

use link_common::*;
use mavlink::dialects::common::*;

const HOME_LAT: f64 = 47.397742;
const HOME_LON: f64 = 8.545594;
const M_PER_DEG: f64 = 6_371_000.0 * std::f64::consts::PI / 180.0;

/// A waypoint `north` m / `east` m from home at `alt` m above home.
fn waypoint(seq: u16, north: f64, east: f64, alt: f32) -> MISSION_ITEM_INT_DATA {
    let lat = HOME_LAT + north / M_PER_DEG;
    let lon = HOME_LON + east / (M_PER_DEG * HOME_LAT.to_radians().cos());
    MISSION_ITEM_INT_DATA {
        param1: 0.5,
        param2: 0.3,
        param3: 0.0,
        param4: f32::NAN,
        x: (lat * 1e7).round() as i32,
        y: (lon * 1e7).round() as i32,
        z: alt,
        seq,
        command: MavCmd::MAV_CMD_NAV_WAYPOINT,
        target_system: 1,
        target_component: 1,
        frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        current: u8::from(seq == 0),
        autocontinue: 1,
        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
    }
}

fn upload(g: &mut Gcs, items: &[MISSION_ITEM_INT_DATA]) -> MavMissionResult {
    g.send(&MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
        count: items.len() as u16,
        target_system: 1,
        target_component: 1,
        ..Default::default()
    }));
    loop {
        let next = g
            .wait(5.0, |m| match m {
                MavMessage::MISSION_REQUEST_INT(r) => Some(Ok(r.seq)),
                MavMessage::MISSION_ACK(a) => Some(Err(a.mavtype)),
                _ => None,
            })
            .expect("the vehicle drives the upload");
        match next {
            Ok(seq) => g.send(&MavMessage::MISSION_ITEM_INT(items[seq as usize].clone())),
            Err(result) => return result,
        }
    }
}

fn download(g: &mut Gcs) -> Vec<MISSION_ITEM_INT_DATA> {
    g.send(&MavMessage::MISSION_REQUEST_LIST(
        MISSION_REQUEST_LIST_DATA {
            target_system: 1,
            target_component: 1,
            ..Default::default()
        },
    ));
    let n = g
        .wait(5.0, |m| match m {
            MavMessage::MISSION_COUNT(c) => Some(c.count),
            _ => None,
        })
        .expect("count");
    let mut items = Vec::new();
    for seq in 0..n {
        g.send(&MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
            seq,
            target_system: 1,
            target_component: 1,
            ..Default::default()
        }));
        items.push(
            g.wait(5.0, |m| match m {
                MavMessage::MISSION_ITEM_INT(i) if i.seq == seq => Some(i.clone()),
                _ => None,
            })
            .expect("item"),
        );
    }
    g.send(&MavMessage::MISSION_ACK(MISSION_ACK_DATA {
        target_system: 1,
        target_component: 1,
        ..Default::default()
    }));
    items
}

fn north_east_m(p: &GLOBAL_POSITION_INT_DATA) -> (f64, f64) {
    let n = (p.lat as f64 * 1e-7 - HOME_LAT) * M_PER_DEG;
    let e = (p.lon as f64 * 1e-7 - HOME_LON) * M_PER_DEG * HOME_LAT.to_radians().cos();
    (n, e)
}

#[test]
fn mission_upload_fly_reached_land_disarm_and_download_round_trip() {
    let mut g = Gcs::start(15.0, None);
    g.heartbeat();
    let mut items = vec![
        waypoint(0, 3.0, 0.0, 2.0),
        waypoint(1, 3.0, 3.0, 2.5),
        waypoint(2, 0.0, 3.0, 2.0),
    ];
    items.push(MISSION_ITEM_INT_DATA {
        seq: 3,
        command: MavCmd::MAV_CMD_NAV_LAND,
        frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        param4: f32::NAN,
        target_system: 1,
        target_component: 1,
        ..Default::default()
    });
    assert_eq!(
        upload(&mut g, &items),
        MavMissionResult::MAV_MISSION_ACCEPTED
    );
    let back = download(&mut g);
    assert_eq!(back.len(), items.len());
    for (a, b) in items.iter().zip(&back) {
        assert_eq!(
            (a.seq, a.command, a.frame, a.x, a.y, a.z, a.param1, a.param2),
            (b.seq, b.command, b.frame, b.x, b.y, b.z, b.param1, b.param2)
        );
    }
    assert_eq!(
        g.command(
            MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
            [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        ),
        MavResult::MAV_RESULT_ACCEPTED
    );
    // pymavlink's set_mode_auto(): MISSION_START; the vehicle takes off by itself
    assert_eq!(
        g.command(MavCmd::MAV_CMD_MISSION_START, [0.0; 7]),
        MavResult::MAV_RESULT_ACCEPTED
    );
    assert!(g.wait_mode(5.0, MISSION));
    let mut reached = Vec::new();
    let mut max_energy = 0.0f32;
    let mut positions = Vec::new();
    let complete = g.wait(60.0, |m| {
        match m {
            MavMessage::MISSION_ITEM_REACHED(r) => reached.push(r.seq),
            MavMessage::GLOBAL_POSITION_INT(p) => positions.push(p.clone()),
            MavMessage::NAMED_VALUE_FLOAT(n) if n.name.to_str().ok() == Some("energy_j") => {
                max_energy = max_energy.max(n.value)
            }
            MavMessage::MISSION_CURRENT(c)
                if c.mission_state == MissionState::MISSION_STATE_COMPLETE =>
            {
                return Some(());
            }
            _ => {}
        }
        None
    });
    assert!(complete.is_some(), "mission completes; reached {reached:?}");
    assert_eq!(reached, vec![0, 1, 2, 3]);
    // every waypoint was passed within 0.3 m at its altitude
    for wp in &items[..3] {
        let (n, e) = (
            (wp.x as f64 * 1e-7 - HOME_LAT) * M_PER_DEG,
            (wp.y as f64 * 1e-7 - HOME_LON) * M_PER_DEG * HOME_LAT.to_radians().cos(),
        );
        let best = positions
            .iter()
            .map(|p| {
                let (pn, pe) = north_east_m(p);
                ((pn - n).powi(2)
                    + (pe - e).powi(2)
                    + ((p.relative_alt as f64 / 1000.0) - wp.z as f64).powi(2))
                .sqrt()
            })
            .fold(f64::INFINITY, f64::min);
        assert!(best < 0.3, "waypoint {} missed by {best} m", wp.seq);
    }
    assert!(max_energy > 1.0, "energy grows in flight: {max_energy} J");
    assert!(g.wait_disarmed(30.0), "auto-disarm after the land item");
    let p = g.wait_position(5.0, |_| true).unwrap();
    assert!(
        p.relative_alt.abs() < 60,
        "on the ground: {}",
        p.relative_alt
    );
    let landed = g.wait(5.0, |m| match m {
        MavMessage::EXTENDED_SYS_STATE(s) => Some(s.landed_state),
        _ => None,
    });
    assert_eq!(landed, Some(MavLandedState::MAV_LANDED_STATE_ON_GROUND));
}

#[test]
fn rtl_climbs_returns_lands_and_disarms() {
    let mut g = Gcs::start(15.0, None);
    g.arm_and_take_off(2.0);
    // DO_REPOSITION (MAVSDK goto_location) 4 m north, as COMMAND_INT with AMSL altitude
    g.send(&MavMessage::COMMAND_INT(COMMAND_INT_DATA {
        param1: -1.0,
        param2: 1.0,
        param4: f32::NAN,
        x: ((HOME_LAT + 4.0 / M_PER_DEG) * 1e7) as i32,
        y: (HOME_LON * 1e7) as i32,
        z: 488.1 + 2.0,
        command: MavCmd::MAV_CMD_DO_REPOSITION,
        target_system: 1,
        target_component: 1,
        frame: MavFrame::MAV_FRAME_GLOBAL_INT,
        ..Default::default()
    }));
    let ack = g.wait(5.0, |m| match m {
        MavMessage::COMMAND_ACK(a) if a.command == MavCmd::MAV_CMD_DO_REPOSITION => Some(a.result),
        _ => None,
    });
    assert_eq!(ack, Some(MavResult::MAV_RESULT_ACCEPTED));
    assert!(
        g.wait_position(30.0, |p| (north_east_m(p).0 - 4.0).abs() < 0.05)
            .is_some(),
        "reposition reached"
    );
    assert_eq!(
        g.command(MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH, [0.0; 7]),
        MavResult::MAV_RESULT_ACCEPTED
    );
    assert!(g.wait_mode(5.0, RTL));
    let top = g
        .wait_position(40.0, |p| p.relative_alt > 4_950)
        .expect("climbs to RTL_RETURN_ALT = 5 m");
    assert!(north_east_m(&top).0 > 3.9, "climbs before returning");
    assert!(
        g.wait_position(60.0, |p| north_east_m(p).0.abs() < 0.05
            && p.relative_alt < 100)
            .is_some(),
        "back home on the ground"
    );
    assert!(g.wait_disarmed(30.0));
}

#[test]
fn offboard_holds_position_while_rolled_10_degrees() {
    // Judged on the vehicle's clock: at 4x a test thread starved for COM_OF_LOSS_T of sim time
    // would lose the offboard stream, so the loss timeout is raised to 5 s (1.25 s of wall time).
    let mut g = Gcs::start(4.0, None);
    g.set_param("COM_OF_LOSS_T", OFFBOARD_LOSS_S);
    g.arm_and_take_off(2.0);
    let position = MavMessage::SET_POSITION_TARGET_LOCAL_NED(SET_POSITION_TARGET_LOCAL_NED_DATA {
        x: 1.0,
        y: 1.0,
        z: -2.1,
        yaw: 0.0,
        type_mask: PositionTargetTypemask::from_bits_retain(0x09F8),
        coordinate_frame: MavFrame::MAV_FRAME_LOCAL_NED,
        target_system: 1,
        target_component: 1,
        ..Default::default()
    });
    let h = 10f32.to_radians() / 2.0;
    let roll = MavMessage::SET_ATTITUDE_TARGET(SET_ATTITUDE_TARGET_DATA {
        q: [h.cos(), h.sin(), 0.0, 0.0],
        thrust: 0.5,
        target_system: 1,
        target_component: 1,
        type_mask: AttitudeTargetTypemask::from_bits_retain(0x07),
        ..Default::default()
    });
    assert_eq!(
        g.set_mode(6, 0),
        MavResult::MAV_RESULT_TEMPORARILY_REJECTED,
        "no setpoint yet"
    );
    g.send(&position);
    assert_eq!(g.set_mode(6, 0), MavResult::MAV_RESULT_ACCEPTED);
    let t0 = g.sync_sim_ms();
    // 6 s to the position, 6 s to settle the roll, then measure over 4 s, all of sim time
    g.stream_until_sim_ms(&[&position], t0 + 6000, 60.0);
    let from = g.stream_until_sim_ms(&[&position, &roll], t0 + 12000, 60.0);
    let to = g.stream_until_sim_ms(&[&position, &roll], from + 4000, 60.0);
    let offboard = g.on_sim_clock(|m| matches!(m, MavMessage::HEARTBEAT(_)));
    for (w, m) in &offboard {
        if w.after_ms.is_some_and(|t| t >= t0) && w.before_ms.is_some_and(|t| t <= to) {
            assert!(
                matches!(m, MavMessage::HEARTBEAT(h) if h.custom_mode == OFFBOARD),
                "OFFBOARD while the setpoints kept coming: {m:?} at {w:?}"
            );
        }
    }
    let stamped = |m: &MavMessage| time_boot_ms(m).is_some_and(|t| t >= from && t <= to);
    let att: Vec<f32> = g
        .log
        .iter()
        .filter_map(|(_, m)| match m {
            MavMessage::ATTITUDE(a) if stamped(m) => Some(a.roll),
            _ => None,
        })
        .collect();
    let pos: Vec<(f32, f32, f32)> = g
        .log
        .iter()
        .filter_map(|(_, m)| match m {
            MavMessage::LOCAL_POSITION_NED(l) if stamped(m) => Some((l.x, l.y, l.z)),
            _ => None,
        })
        .collect();
    // 15 Hz ATTITUDE and 1 Hz LOCAL_POSITION_NED over 4 s of sim time
    assert!(
        att.len() > 40 && pos.len() >= 3,
        "{} {}",
        att.len(),
        pos.len()
    );
    for r in &att {
        assert!(
            (r.to_degrees() - 10.0).abs() < 0.5,
            "roll {} deg",
            r.to_degrees()
        );
    }
    for (x, y, z) in &pos {
        assert!(
            (x - 1.0).abs() < 0.03 && (y - 1.0).abs() < 0.03 && (z + 2.1).abs() < 0.03,
            "position held while rolled: {x} {y} {z}"
        );
    }
    // setpoints stop: HOLD after COM_OF_LOSS_T of sim time, neither before nor much after
    g.drain();
    let silent_from = g.last_sim_ms().expect("stamps");
    g.send(&position);
    g.send(&roll);
    let silent_by = g.sync_sim_ms();
    let loss_ms = (OFFBOARD_LOSS_S * 1000.0) as u32;
    g.wait_sim_ms(silent_by + loss_ms + 1500, 30.0)
        .expect("the clock runs on");
    let hold = g.on_sim_clock(|m| matches!(m, MavMessage::HEARTBEAT(h) if h.custom_mode == HOLD));
    let (w, _) = hold
        .iter()
        .find(|(w, _)| w.after_ms.is_some_and(|t| t >= silent_from))
        .expect("falls back to HOLD");
    assert!(
        w.before_ms.is_some_and(|t| t > silent_from + loss_ms)
            && w.after_ms.is_some_and(|t| t < silent_by + loss_ms + 1500),
        "HOLD sent in {w:?}, setpoints stopped in {silent_from}..{silent_by} ms"
    );
}

/// COM_OF_LOSS_T for the offboard tests, s.
const OFFBOARD_LOSS_S: f32 = 5.0;

#[test]
fn mission_file_loaded_at_start_flies_the_thesis_flight_over_the_table() {
    let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("mission/flight1.plan");
    let mut g = Gcs::start(20.0, Some(path));
    g.heartbeat();
    assert_eq!(
        g.command(
            MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
            [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        ),
        MavResult::MAV_RESULT_ACCEPTED
    );
    assert_eq!(g.set_mode(4, 4), MavResult::MAV_RESULT_ACCEPTED);
    let mut entered = None;
    let mut min_lambda_seen = 0.0f32;
    let done = g.wait(80.0, |m| {
        match m {
            MavMessage::STATUSTEXT(t) => {
                let s = t.text.to_str().unwrap_or("").to_string();
                if s.contains("entering table") {
                    entered = Some(s);
                }
            }
            MavMessage::NAMED_VALUE_FLOAT(n) if n.name.to_str().ok() == Some("lambda_max") => {
                min_lambda_seen = min_lambda_seen.max(n.value)
            }
            MavMessage::MISSION_CURRENT(c)
                if c.mission_state == MissionState::MISSION_STATE_COMPLETE =>
            {
                return Some(());
            }
            _ => {}
        }
        None
    });
    assert!(done.is_some(), "flight 1 completes");
    assert!(entered.is_some(), "the table's influence is announced");
    assert!(
        min_lambda_seen > 1.05,
        "rotors at r above the table feel the proximity effect: lambda_max {min_lambda_seen}"
    );
}

#[test]
fn a_run_writes_the_flight_log_and_a_tlog_of_all_traffic() {
    let dir = std::env::temp_dir().join(format!("tiltsim-logs-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let sock = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    let sink = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    let config = config_for(sock.local_addr().unwrap(), sink.local_addr().unwrap());
    let sitl = tiltsim::link::Sitl::start(tiltsim::link::SitlOptions {
        faults: Vec::new(),
        foxglove: None,
        config,
        speed: 20.0,
        mission: None,
        out_dir: Some(dir.clone()),
        duration_s: Some(3.0),
    })
    .unwrap();
    let end = std::time::Instant::now() + std::time::Duration::from_secs(10);
    while !sitl.is_finished() && std::time::Instant::now() < end {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let stats = sitl.stop().into_iter().next().unwrap();
    assert!((stats.sim_time_s - 3.0).abs() < 0.05, "{stats:?}");
    let csv = std::fs::read_to_string(dir.join("flight.csv")).unwrap();
    let header = csv.lines().find(|l| !l.starts_with('#')).unwrap();
    assert!(header.starts_with("t,x,y,z,"), "{header}");
    let rows = csv.lines().filter(|l| !l.starts_with('#')).count() - 1;
    assert!((295..=301).contains(&rows), "100 Hz for 3 s: {rows} rows");
    // tlog: (u64 big-endian µs, frame)*; walk it frame by frame
    let tlog = std::fs::read(dir.join("traffic.tlog")).unwrap();
    let (mut at, mut frames) = (0usize, 0usize);
    while at + 8 + 12 <= tlog.len() {
        assert_eq!(
            tlog[at + 8],
            0xFD,
            "a MAVLink 2 frame follows each timestamp"
        );
        let len = tlog[at + 9] as usize;
        at += 8 + 12 + len;
        frames += 1;
    }
    assert_eq!(at, tlog.len());
    assert!(frames > 100, "{frames} frames");
    let _ = std::fs::remove_dir_all(&dir);
}
