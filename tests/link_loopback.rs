//! The SITL over real loopback UDP with the `mavlink` crate as the ground station: identity,
//! parameters, message intervals, the NED boundary and bad input.
#![allow(deprecated)]

mod link_common;

use link_common::*;
use mavlink::dialects::common::*;

#[test]
fn connects_as_a_px4_hexarotor_and_reports_capabilities() {
    let mut g = Gcs::start(5.0, None);
    let hb = g.heartbeat();
    assert_eq!(hb.mavtype, MavType::MAV_TYPE_HEXAROTOR);
    assert_eq!(hb.autopilot, MavAutopilot::MAV_AUTOPILOT_PX4);
    assert!(
        hb.base_mode
            .contains(MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED)
    );
    assert_eq!(hb.custom_mode, HOLD);
    assert_eq!(
        g.command(
            MavCmd::MAV_CMD_REQUEST_MESSAGE,
            [148.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        ),
        MavResult::MAV_RESULT_ACCEPTED
    );
    let caps = g
        .wait(5.0, |m| match m {
            MavMessage::AUTOPILOT_VERSION(v) => Some(v.capabilities),
            _ => None,
        })
        .expect("AUTOPILOT_VERSION");
    assert!(caps.contains(MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MISSION_INT));
    // SYS_STATUS: GPS present and healthy, pre-arm checks pass (MAVSDK's is_armable)
    let health = g
        .wait(5.0, |m| match m {
            MavMessage::SYS_STATUS(s) => Some(s.onboard_control_sensors_health.bits()),
            _ => None,
        })
        .unwrap();
    assert_eq!(health & 0x1000_0020, 0x1000_0020);
    // home arrives on request
    assert_eq!(
        g.command(
            MavCmd::MAV_CMD_REQUEST_MESSAGE,
            [242.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        ),
        MavResult::MAV_RESULT_ACCEPTED
    );
    assert!(
        g.wait(5.0, |m| matches!(m, MavMessage::HOME_POSITION(_))
            .then_some(()))
            .is_some()
    );
    // unknown commands and unknown request ids are answered, not ignored
    assert_eq!(
        g.command(MavCmd::MAV_CMD_DO_ORBIT, [0.0; 7]),
        MavResult::MAV_RESULT_UNSUPPORTED
    );
    assert_eq!(
        g.command(
            MavCmd::MAV_CMD_REQUEST_MESSAGE,
            [435.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        ),
        MavResult::MAV_RESULT_UNSUPPORTED
    );
    // PING and TIMESYNC are answered
    g.send(&MavMessage::TIMESYNC(TIMESYNC_DATA {
        tc1: 0,
        ts1: 1234,
        target_system: 0,
        target_component: 0,
    }));
    assert!(
        g.wait(5.0, |m| {
            matches!(m, MavMessage::TIMESYNC(t) if t.ts1 == 1234 && t.tc1 > 0).then_some(())
        })
        .is_some()
    );
}

#[test]
fn param_list_is_dense_and_set_echoes_or_refuses() {
    let mut g = Gcs::start(5.0, None);
    g.heartbeat();
    g.send(&MavMessage::PARAM_REQUEST_LIST(PARAM_REQUEST_LIST_DATA {
        target_system: 1,
        target_component: 1,
    }));
    let mut seen = std::collections::BTreeMap::new();
    let mut count = 0;
    g.wait(10.0, |m| {
        if let MavMessage::PARAM_VALUE(v) = m {
            count = v.param_count;
            seen.insert(
                v.param_index,
                (
                    v.param_id.to_str().unwrap_or("").to_string(),
                    v.param_value,
                    v.param_type,
                ),
            );
        }
        (count > 0 && seen.len() == count as usize).then_some(())
    })
    .expect("all params");
    assert!(count >= 40);
    assert_eq!(
        seen.keys().copied().collect::<Vec<_>>(),
        (0..count).collect::<Vec<_>>()
    );
    let by_name = |n: &str| seen.values().find(|v| v.0 == n).cloned().unwrap();
    assert_eq!(by_name("MAV_TYPE").1.to_bits(), 13, "ints travel bytewise");
    assert_eq!(
        by_name("MIS_TAKEOFF_ALT").2,
        MavParamType::MAV_PARAM_TYPE_REAL32
    );

    let set = |value: f32| {
        MavMessage::PARAM_SET(PARAM_SET_DATA {
            param_value: value,
            target_system: 1,
            target_component: 1,
            param_id: param_id("MIS_TAKEOFF_ALT"),
            param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
        })
    };
    g.send(&set(4.0));
    let echo = g.wait(5.0, |m| match m {
        MavMessage::PARAM_VALUE(v) if v.param_id.to_str().ok() == Some("MIS_TAKEOFF_ALT") => {
            Some(v.param_value)
        }
        _ => None,
    });
    assert_eq!(echo, Some(4.0));
    g.send(&set(5000.0));
    let echo = g.wait(5.0, |m| match m {
        MavMessage::PARAM_VALUE(v) if v.param_id.to_str().ok() == Some("MIS_TAKEOFF_ALT") => {
            Some(v.param_value)
        }
        _ => None,
    });
    assert_eq!(
        echo,
        Some(4.0),
        "an out-of-range set is refused and the old value echoed"
    );
    // the new takeoff altitude is used by a takeoff without altitude (MAVSDK's way)
    g.command(
        MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
        [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    );
    assert_eq!(
        g.command(MavCmd::MAV_CMD_NAV_TAKEOFF, [f32::NAN; 7]),
        MavResult::MAV_RESULT_ACCEPTED
    );
    assert!(
        g.wait_position(30.0, |p| (p.relative_alt - 4000).abs() < 60)
            .is_some()
    );
}

/// Counts a message id in sim time (time_boot_ms) over the next ~3 s of sim.
fn rate_hz(g: &mut Gcs, id: u32) -> f64 {
    let mut stamps = Vec::new();
    let mut start = None;
    g.wait(20.0, |m| {
        if let MavMessage::ATTITUDE(a) = m {
            let s = *start.get_or_insert(a.time_boot_ms);
            if a.time_boot_ms > s + 3000 {
                return Some(());
            }
        }
        if id == 33
            && let MavMessage::GLOBAL_POSITION_INT(p) = m
        {
            stamps.push(p.time_boot_ms);
        }
        None
    });
    if stamps.len() < 2 {
        return 0.0;
    }
    (stamps.len() - 1) as f64 / ((stamps[stamps.len() - 1] - stamps[0]) as f64 / 1000.0)
}

#[test]
fn set_message_interval_changes_the_rate_on_this_link() {
    let mut g = Gcs::start(5.0, None);
    g.heartbeat();
    let before = rate_hz(&mut g, 33);
    assert!((before - 5.0).abs() < 1.0, "GCS default 5 Hz, got {before}");
    assert_eq!(
        g.command(
            MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
            [33.0, 40_000.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        ),
        MavResult::MAV_RESULT_ACCEPTED
    );
    let after = rate_hz(&mut g, 33);
    assert!((after - 25.0).abs() < 3.0, "25 Hz requested, got {after}");
    assert_eq!(
        g.command(
            MavCmd::MAV_CMD_GET_MESSAGE_INTERVAL,
            [33.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        ),
        MavResult::MAV_RESULT_ACCEPTED
    );
    let iv = g.wait(5.0, |m| match m {
        MavMessage::MESSAGE_INTERVAL(i) if i.message_id == 33 => Some(i.interval_us),
        _ => None,
    });
    assert_eq!(iv, Some(40_000));
    assert_eq!(
        g.command(
            MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
            [33.0, -1.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        ),
        MavResult::MAV_RESULT_ACCEPTED
    );
    assert_eq!(rate_hz(&mut g, 33), 0.0, "-1 stops the stream");
    // not a stream of this vehicle
    assert_eq!(
        g.command(
            MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
            [264.0, 1e6, 0.0, 0.0, 0.0, 0.0, 0.0]
        ),
        MavResult::MAV_RESULT_UNSUPPORTED
    );
}

#[test]
fn ned_at_the_boundary_north_west_up_and_heading() {
    let mut g = Gcs::start(4.0, None);
    g.arm_and_take_off(2.0);
    let local = g.wait(5.0, |m| match m {
        MavMessage::LOCAL_POSITION_NED(l) => Some(l.clone()),
        _ => None,
    });
    let l = local.unwrap();
    assert!(
        (l.z + 2.1).abs() < 0.06,
        "2 m above home (CoM 0.1 m above the ground) is z_ned = -2.1: {}",
        l.z
    );
    let home = g.wait_position(5.0, |_| true).unwrap();
    // fly 3 m north and 2 m west, facing West (yaw_ned = -90 deg = heading 270)
    let north_west =
        MavMessage::SET_POSITION_TARGET_LOCAL_NED(SET_POSITION_TARGET_LOCAL_NED_DATA {
            x: 3.0,
            y: -2.0,
            z: -2.1,
            yaw: -std::f32::consts::FRAC_PI_2,
            type_mask: PositionTargetTypemask::from_bits_retain(0x09F8),
            coordinate_frame: MavFrame::MAV_FRAME_LOCAL_NED,
            target_system: 1,
            target_component: 1,
            ..Default::default()
        });
    // At 4x a test thread starved for COM_OF_LOSS_T (1 s of sim time) would lose the stream:
    // raise it to 5 s and judge on the vehicle's clock.
    g.set_param("COM_OF_LOSS_T", 5.0);
    for _ in 0..5 {
        g.send(&north_west);
        g.wait(0.02, |_| None::<()>);
    }
    assert_eq!(g.set_mode(6, 0), MavResult::MAV_RESULT_ACCEPTED);
    let t0 = g.sync_sim_ms();
    let to = g.stream_until_sim_ms(&[&north_west], t0 + 30_000, 120.0);
    for (w, m) in g.on_sim_clock(|m| matches!(m, MavMessage::HEARTBEAT(_))) {
        if w.after_ms.is_some_and(|t| t >= t0) && w.before_ms.is_some_and(|t| t <= to) {
            assert!(
                matches!(&m, MavMessage::HEARTBEAT(h) if h.custom_mode == OFFBOARD),
                "OFFBOARD while the setpoints kept coming: {m:?}"
            );
        }
    }
    let last = g.log.iter().rev().find_map(|(_, m)| match m {
        MavMessage::GLOBAL_POSITION_INT(p) => Some(p.clone()),
        _ => None,
    });
    let p = last.unwrap();
    assert!(p.lat > home.lat, "north raises latitude");
    assert!(p.lon < home.lon, "west lowers longitude");
    assert!(
        (p.hdg as i32 - 27000).abs() < 200,
        "facing West is heading 270 deg: {}",
        p.hdg
    );
    let l = g
        .wait(5.0, |m| match m {
            MavMessage::LOCAL_POSITION_NED(l) => Some(l.clone()),
            _ => None,
        })
        .unwrap();
    assert!((l.x - 3.0).abs() < 0.1 && (l.y + 2.0).abs() < 0.1, "{l:?}");
}

#[test]
fn bad_input_is_dropped_or_refused_and_the_vehicle_keeps_flying() {
    let mut g = Gcs::start(10.0, None);
    g.arm_and_take_off(2.0);
    // noise, a truncated frame, a frame with a broken CRC and an unknown message id
    let mut good = Vec::new();
    let header = mavlink::MavHeader {
        system_id: 255,
        component_id: 190,
        sequence: 0,
    };
    mavlink::write_versioned_msg(
        &mut good,
        mavlink::MavlinkVersion::V2,
        header,
        &MavMessage::HEARTBEAT(HEARTBEAT_DATA::default()),
    )
    .unwrap();
    let mut bad_crc = good.clone();
    let n = bad_crc.len();
    bad_crc[n - 1] ^= 0x55;
    let unknown_id = [
        0xFD, 2, 0, 0, 0, 255, 190, 0x39, 0x30, 0x00, 1, 2, 0x12, 0x34,
    ];
    for bytes in [
        vec![0u8; 64],
        good[..good.len() / 2].to_vec(),
        bad_crc,
        unknown_id.to_vec(),
        vec![0xFD; 280],
    ] {
        g.send_raw(&bytes);
    }
    // NaN offboard setpoint, an attitude far beyond the tilt range
    g.send(&MavMessage::SET_POSITION_TARGET_LOCAL_NED(
        SET_POSITION_TARGET_LOCAL_NED_DATA {
            x: f32::NAN,
            type_mask: PositionTargetTypemask::from_bits_retain(0x09F8),
            coordinate_frame: MavFrame::MAV_FRAME_LOCAL_NED,
            target_system: 1,
            target_component: 1,
            ..Default::default()
        },
    ));
    // offboard without a valid setpoint is refused
    assert_eq!(g.set_mode(6, 0), MavResult::MAV_RESULT_TEMPORARILY_REJECTED);
    // a command to another system gets no ACK; bad params are DENIED
    g.send(&MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        command: MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
        target_system: 7,
        target_component: 1,
        ..Default::default()
    }));
    assert!(
        g.wait(1.0, |m| matches!(m, MavMessage::COMMAND_ACK(_))
            .then_some(()))
            .is_none()
    );
    assert_eq!(
        g.command(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, [f32::NAN; 7]),
        MavResult::MAV_RESULT_DENIED
    );
    assert_eq!(
        g.command(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, [0.0; 7]),
        MavResult::MAV_RESULT_DENIED,
        "no disarm in the air"
    );
    // a mission with a bad item is refused with its code
    g.send(&MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
        count: 1,
        target_system: 1,
        target_component: 1,
        ..Default::default()
    }));
    g.wait(5.0, |m| {
        matches!(m, MavMessage::MISSION_REQUEST_INT(_)).then_some(())
    })
    .expect("request");
    g.send(&MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
        command: MavCmd::MAV_CMD_NAV_WAYPOINT,
        frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        x: 473977420,
        y: 85455940,
        z: f32::NAN,
        target_system: 1,
        target_component: 1,
        ..Default::default()
    }));
    let r = g.wait(5.0, |m| match m {
        MavMessage::MISSION_ACK(a) => Some(a.mavtype),
        _ => None,
    });
    assert_eq!(r, Some(MavMissionResult::MAV_MISSION_INVALID_PARAM7));
    // all of it is counted in a STATUSTEXT, and the vehicle still holds its altitude
    let text = g
        .wait(10.0, |m| match m {
            MavMessage::STATUSTEXT(t) if t.text.to_str().unwrap_or("").starts_with("Dropped") => {
                Some(t.text.to_str().unwrap_or("").to_string())
            }
            _ => None,
        })
        .expect("bad input reported");
    assert!(
        text.contains("bad frames") && !text.contains(" 0 bad frames"),
        "{text}"
    );
    assert!(
        g.wait_position(5.0, |p| (p.relative_alt - 2000).abs() < 50)
            .is_some(),
        "still holding"
    );
    let stats = g.stop().unwrap();
    let b = stats.bad_input;
    assert!(
        b.malformed >= 4
            && b.other_system >= 1
            && b.bad_setpoints >= 1
            && b.bad_commands >= 1
            && b.bad_missions >= 1,
        "{b:?}"
    );
}
