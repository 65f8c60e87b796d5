//! MAVLink 2 signing over real loopback UDP: with a key the SITL signs what it sends, handles
//! correctly signed commands, and refuses (and counts) unsigned, wrongly signed and replayed ones.
#![allow(deprecated)]

mod link_common;

use link_common::*;
use mavlink::dialects::common::*;
use mavlink::{MavHeader, SigningConfig, SigningData};
use tiltsim::link::signing::key_from_passphrase;

const PASSPHRASE: &str = "tiltsim-loopback";

fn key_file() -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("tiltsim-link-signing-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("key.txt");
    std::fs::write(&f, format!("{PASSPHRASE}\n")).unwrap();
    f
}

fn arm_long(command: MavCmd, p1: f32) -> MavMessage {
    MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        param1: p1,
        command,
        target_system: 1,
        target_component: 1,
        ..Default::default()
    })
}

fn frame(msg: &MavMessage, seq: u8, signing: Option<&SigningData>) -> Vec<u8> {
    let h = MavHeader {
        system_id: GCS_SYSID as u32,
        component_id: GCS_COMPID,
        sequence: seq,
    };
    let mut buf = Vec::new();
    mavlink::write_v2_msg_signed(&mut buf, h, msg, signing).unwrap();
    buf
}

fn ack_within(g: &mut Gcs, s: f64, command: MavCmd) -> Option<MavResult> {
    g.wait(s, |m| match m {
        MavMessage::COMMAND_ACK(a) if a.command == command => Some(a.result),
        _ => None,
    })
}

#[test]
fn with_a_key_only_signed_fresh_commands_act() {
    let key = key_from_passphrase(PASSPHRASE);
    let path = key_file();
    let mut g = Gcs::start_with(5.0, None, |c| {
        c.link.signing.key_file = path.display().to_string();
    });
    let ours = SigningData::from_config(SigningConfig::new(key, 0, true, false));
    let wrong = SigningData::from_config(SigningConfig::new([3; 32], 0, true, false));
    let check = SigningData::from_config(SigningConfig::new(key, 0, false, false));

    // what the vehicle sends is signed with the key
    let mut buf = [0u8; 2048];
    let (n, _) = g.sock.recv_from(&mut buf).expect("telemetry");
    let raw = mavlink::MavlinkReader::new(&buf[..n])
        .read_any_raw_message::<MavMessage>()
        .unwrap();
    let mavlink::MAVLinkMessageRaw::V2(raw) = raw else {
        panic!("MAVLink 1 frame")
    };
    assert_eq!(raw.incompatibility_flags() & 1, 1, "signed flag");
    assert!(
        check.verify_signature(&raw),
        "signature verifies with the key"
    );

    let arm = arm_long(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, 1.0);
    // unsigned arm: no answer, not armed
    g.send_raw(&frame(&arm, 1, None));
    assert_eq!(
        ack_within(&mut g, 1.5, MavCmd::MAV_CMD_COMPONENT_ARM_DISARM),
        None
    );
    // wrong key: no answer
    g.send_raw(&frame(&arm, 2, Some(&wrong)));
    assert_eq!(
        ack_within(&mut g, 1.5, MavCmd::MAV_CMD_COMPONENT_ARM_DISARM),
        None
    );
    assert!(
        !g.heartbeat()
            .base_mode
            .contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED)
    );

    // signed arm acts
    g.send_raw(&frame(&arm, 3, Some(&ours)));
    assert_eq!(
        ack_within(&mut g, 5.0, MavCmd::MAV_CMD_COMPONENT_ARM_DISARM),
        Some(MavResult::MAV_RESULT_ACCEPTED)
    );
    // signed disarm acts; replaying that same frame later is refused
    let disarm = frame(
        &arm_long(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, 0.0),
        4,
        Some(&ours),
    );
    g.send_raw(&disarm);
    assert_eq!(
        ack_within(&mut g, 5.0, MavCmd::MAV_CMD_COMPONENT_ARM_DISARM),
        Some(MavResult::MAV_RESULT_ACCEPTED)
    );
    g.send_raw(&frame(&arm, 5, Some(&ours)));
    assert_eq!(
        ack_within(&mut g, 5.0, MavCmd::MAV_CMD_COMPONENT_ARM_DISARM),
        Some(MavResult::MAV_RESULT_ACCEPTED)
    );
    g.send_raw(&disarm);
    assert_eq!(
        ack_within(&mut g, 1.5, MavCmd::MAV_CMD_COMPONENT_ARM_DISARM),
        None
    );
    assert!(
        g.heartbeat()
            .base_mode
            .contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED),
        "the replayed disarm did not act"
    );

    // an unsigned HEARTBEAT is allowed (default policy) and not counted
    g.send_raw(&frame(
        &MavMessage::HEARTBEAT(HEARTBEAT_DATA::default()),
        6,
        None,
    ));
    std::thread::sleep(std::time::Duration::from_millis(300));
    let b = g.stop().expect("stats").bad_input;
    assert_eq!((b.unsigned, b.bad_signature), (1, 2), "{b:?}");
}

#[test]
fn without_a_key_unsigned_commands_work_and_setup_signing_is_refused_by_default() {
    let mut g = Gcs::start(5.0, None);
    g.send(&MavMessage::SETUP_SIGNING(SETUP_SIGNING_DATA {
        initial_timestamp: 0,
        target_system: 1,
        target_component: 1,
        secret_key: [5; 32],
    }));
    assert_eq!(
        g.command(
            MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
            [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        ),
        MavResult::MAV_RESULT_ACCEPTED
    );
}

#[test]
fn setup_signing_sets_the_key_when_allowed() {
    let mut g = Gcs::start_with(5.0, None, |c| c.link.signing.allow_setup_signing = true);
    let key = [5u8; 32];
    g.send(&MavMessage::SETUP_SIGNING(SETUP_SIGNING_DATA {
        initial_timestamp: 0,
        target_system: 1,
        target_component: 1,
        secret_key: key,
    }));
    assert!(
        g.wait(5.0, |m| matches!(m, MavMessage::STATUSTEXT(t) if t.text.to_str().is_ok_and(|s| s.contains("Signing enabled"))).then_some(()))
            .is_some()
    );
    let arm = arm_long(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, 1.0);
    g.send_raw(&frame(&arm, 1, None));
    assert_eq!(
        ack_within(&mut g, 1.5, MavCmd::MAV_CMD_COMPONENT_ARM_DISARM),
        None
    );
    let ours = SigningData::from_config(SigningConfig::new(key, 0, true, false));
    g.send_raw(&frame(&arm, 2, Some(&ours)));
    assert_eq!(
        ack_within(&mut g, 5.0, MavCmd::MAV_CMD_COMPONENT_ARM_DISARM),
        Some(MavResult::MAV_RESULT_ACCEPTED)
    );
}
