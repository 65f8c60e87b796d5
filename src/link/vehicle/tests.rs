//! The link on its own, sans-IO: frames in, frames out, against a runner with the autopilot.

use mavlink::MavHeader;
use mavlink::dialects::common::*;

use super::*;
use crate::autopilot::FlightMode;
use crate::config::default_config;
use crate::control::Pose;
use crate::link::codec;
use crate::link::params::ParamId;
use crate::link::telemetry;
use crate::msg::{Fault, Phase};
use crate::vehicle::SimVehicle;
use mavlink::Message;
use proptest::prelude::*;

type Runner = Piloted<std::io::Sink>;

/// Steps sim and link until `until_s`; returns the CRITICAL STATUSTEXTs with their times.
fn run_collecting_critical(r: &mut Runner, m: &mut MavVehicle, until_s: f64) -> Vec<(f64, String)> {
    let mut texts = Vec::new();
    while r.time().as_secs_f64() < until_s {
        m.tick(r).unwrap();
        for o in m.take_outgoing().into_iter().filter(|o| o.link == 0) {
            if let Ok((_, MavMessage::STATUSTEXT(t))) =
                mavlink::MavlinkReader::new(&o.bytes[..]).read_any_message::<MavMessage>()
                && t.severity == MavSeverity::MAV_SEVERITY_CRITICAL
            {
                let text = t.text.to_str().unwrap_or("").to_string();
                texts.push((r.time().as_secs_f64(), text));
            }
        }
    }
    texts
}

#[test]
fn a_scheduled_rotor_fault_strikes_on_time_with_a_critical_statustext() {
    let (mut v, mut m) = vehicle();
    v.schedule_faults(&["rotor3@t=0.2s".parse().unwrap()]);
    let before = run_collecting_critical(&mut v, &mut m, 0.19);
    assert!(before.is_empty(), "{before:?}");
    assert!(!v.vehicle().plant().health.rotor_failed[2]);
    let after = run_collecting_critical(&mut v, &mut m, 0.5);
    assert_eq!(after.len(), 1, "{after:?}");
    assert_eq!(after[0].1, "Fault: rotor 3 failed");
    assert!((after[0].0 - 0.2).abs() < 0.01, "{after:?}");
    assert!(v.vehicle().plant().health.rotor_failed[2]);
    assert!(!v.vehicle().plant().health.rotor_failed[1]);
}

#[test]
fn losing_hover_to_a_second_rotor_is_announced_once_and_lands() {
    let c = default_config().unwrap();
    let hold = Pose::level(crate::model::Vec3::new(0.0, 0.0, 5.0), 0.0);
    let mut m = MavVehicle::new(&c, 0);
    let mut v = m.runner(&c, SimVehicle::hovering(&c, hold).unwrap());
    assert!(v.vehicle().is_armed());
    // Rotor 3 alone: 4 of 6 full thrusts balanced = 165 % of the weight, flies on.
    v.schedule_faults(&["rotor3@t=0.1s".parse().unwrap()]);
    let texts = run_collecting_critical(&mut v, &mut m, 0.5);
    assert_eq!(texts.len(), 1, "{texts:?}");
    // Rotor 4 next to it: only rotors 2 and 5 balance, 2 x 8.1 N = 83 % of 19.62 N.
    v.schedule_faults(&[
        "rotor4@t=0.6s".parse().unwrap(),
        "tilt1@t=0.7s".parse().unwrap(),
    ]);
    let texts: Vec<String> = run_collecting_critical(&mut v, &mut m, 1.0)
        .into_iter()
        .map(|t| t.1)
        .collect();
    assert_eq!(
        texts,
        vec![
            "Fault: rotor 4 failed".to_string(),
            "Cannot hover (thrust 83% of weight): landing".to_string(),
            "Fault: tilt 1 stuck".to_string(),
        ]
    );
    assert_eq!(v.autopilot().mode(), FlightMode::Land);

    // On the ground, the same vehicle cannot be armed.
    let (mut v, mut m) = vehicle();
    for rotor in [2, 3] {
        v.strike(Fault::RotorFailure { rotor });
    }
    let _ = m.take_outgoing();
    assert_eq!(
        v.handle(VehicleCommand::Arm { force: false }),
        Err(Refusal::Denied(
            "Arming denied: the rotors left cannot hover"
        ))
    );
}

#[test]
fn a_numerical_fault_is_announced_once() {
    let c = default_config().unwrap();
    let mut s = SimVehicle::on_ground(&c, 0.0, 0.0, 0.0)
        .unwrap()
        .plant()
        .state;
    s.p_w.z = 10.0;
    s.landed = false;
    s.omega_sq = [3270.0; 6];
    s.omega_b = nalgebra::Vector3::new(1e200, -1e200, 1e200);
    let mut m = MavVehicle::new(&c, 0);
    let mut v = m.runner(&c, SimVehicle::flying_from(&c, s).unwrap());
    let texts = run_collecting_critical(&mut v, &mut m, 0.5);
    assert_eq!(v.vehicle().phase(), Phase::Fault);
    assert_eq!(texts.len(), 1, "{texts:?}");
    assert_eq!(texts[0].1, "Numerical fault: rotors stopped");
}

fn vehicle() -> (Runner, MavVehicle) {
    let c = default_config().unwrap();
    let m = MavVehicle::new(&c, 0);
    let v = m.runner(&c, SimVehicle::on_ground(&c, 0.0, 0.0, 0.0).unwrap());
    (v, m)
}

/// A flood of PARAM_REQUEST_LIST gives one paced list per link, not one list per request.
#[test]
fn repeated_list_requests_join_the_transfer_in_progress() {
    let (mut v, mut m) = vehicle();
    let header = MavHeader {
        system_id: 255,
        component_id: 190,
        sequence: 0,
    };
    let list = codec::encode(
        &header,
        &MavMessage::PARAM_REQUEST_LIST(PARAM_REQUEST_LIST_DATA {
            target_system: 1,
            target_component: 1,
        }),
    );
    let mut indices = Vec::new();
    let mut most_per_tick = 0;
    for tick in 0..500 {
        if tick < 50 {
            m.receive(0, &list, &mut v);
        }
        m.tick(&mut v).unwrap();
        let mut this_tick = 0;
        for o in m.take_outgoing() {
            if let Ok((_, MavMessage::PARAM_VALUE(p))) =
                mavlink::MavlinkReader::new(&o.bytes[..]).read_any_message::<MavMessage>()
            {
                assert_eq!(o.link, 0, "the list goes to the asking link");
                indices.push(p.param_index as usize);
                this_tick += 1;
            }
        }
        most_per_tick = most_per_tick.max(this_tick);
    }
    let count = m.params().count();
    assert_eq!(
        indices,
        (0..count).collect::<Vec<_>>(),
        "each index once, in order"
    );
    assert_eq!(most_per_tick, PARAM_LIST_PER_TICK);
    // Once done, a new request starts a new transfer.
    m.receive(0, &list, &mut v);
    m.after_step(&v, Vec::new());
    assert_eq!(m.take_outgoing().len(), 1);
}

/// Every stream of every link arrives at its configured rate, with the frame count per
/// period the swarm bench expects ([`telemetry::frames_per_period`]).
#[test]
fn every_stream_is_sent_at_its_configured_rate() {
    let c = default_config().unwrap();
    let (mut v, mut m) = vehicle();
    let seconds = 4.0;
    let mut counts = std::collections::HashMap::<(usize, u32), f64>::new();
    while v.time().as_secs_f64() < seconds {
        m.tick(&mut v).unwrap();
        for o in m.take_outgoing() {
            let id = u32::from_le_bytes([o.bytes[7], o.bytes[8], o.bytes[9], 0]);
            *counts.entry((o.link, id)).or_default() += 1.0;
        }
    }
    for (link, e) in c.link.endpoints.iter().enumerate() {
        for (k, s) in crate::link::streams::Stream::ALL.into_iter().enumerate() {
            let per_period = telemetry::frames_per_period(s) as f64;
            let expected = e.rates_hz[k] * seconds * per_period;
            let got = counts.get(&(link, s.message_id())).copied().unwrap_or(0.0);
            assert!(
                (got - expected).abs() <= per_period,
                "link {} {}: {got} frames in {seconds} s, expected {expected}",
                e.name,
                s.key()
            );
        }
    }
}

#[test]
fn the_handled_ids_are_dialect_messages() {
    for id in MavVehicle::HANDLED_MESSAGE_IDS {
        assert!(MavMessage::default_message_from_id(id).is_some(), "{id}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    /// CRC-valid frames with arbitrary payloads (NaN, huge values, bad enums) addressed to us,
    /// and raw noise, never panic; the vehicle keeps stepping.
    #[test]
    fn arbitrary_frames_never_panic(frames in prop::collection::vec((0usize..MavVehicle::HANDLED_MESSAGE_IDS.len(), prop::collection::vec(any::<u8>(), 0..60)), 1..20),
                                    noise in prop::collection::vec(any::<u8>(), 0..300)) {
        let (mut v, mut m) = vehicle();
        let header = MavHeader { system_id: 255, component_id: 190, sequence: 0 };
        for (k, payload) in frames {
            let id = MavVehicle::HANDLED_MESSAGE_IDS[k];
            let bytes = codec::frame_addressed_to(&header, id, &payload, 1);
            m.receive(0, &bytes, &mut v);
            m.tick(&mut v).unwrap();
        }
        m.receive(1, &noise, &mut v);
        for _ in 0..50 {
            m.tick(&mut v).unwrap();
        }
        let _ = m.take_outgoing();
    }
}

/// What went out on link 0 (texts and events go to every link).
fn outgoing_messages(m: &mut MavVehicle) -> Vec<MavMessage> {
    m.take_outgoing()
        .iter()
        .filter(|o| o.link == 0)
        .filter_map(|o| {
            mavlink::MavlinkReader::new(&o.bytes[..])
                .read_any_message::<MavMessage>()
                .ok()
                .map(|x| x.1)
        })
        .collect()
}

const GCS: MavHeader = MavHeader {
    system_id: 255,
    component_id: 190,
    sequence: 0,
};

/// Sends MAV_CMD_INJECT_FAILURE, steps once; the ACK result and the CRITICAL texts.
fn inject(
    m: &mut MavVehicle,
    v: &mut Runner,
    unit: f32,
    kind: f32,
    instance: f32,
) -> (MavResult, Vec<String>) {
    let cmd = MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        param1: unit,
        param2: kind,
        param3: instance,
        command: MavCmd::MAV_CMD_INJECT_FAILURE,
        target_system: 1,
        target_component: 1,
        ..Default::default()
    });
    m.receive(0, &codec::encode(&GCS, &cmd), v);
    let out = outgoing_messages(m);
    let result = out.iter().find_map(|x| match x {
        MavMessage::COMMAND_ACK(a) => Some(a.result),
        _ => None,
    });
    let texts = out
        .iter()
        .filter_map(|x| match x {
            MavMessage::STATUSTEXT(t) if t.severity == MavSeverity::MAV_SEVERITY_CRITICAL => {
                Some(t.text.to_str().unwrap_or("").to_string())
            }
            _ => None,
        })
        .collect();
    (result.expect("an ACK"), texts)
}

#[test]
fn inject_failure_needs_sys_failure_en_and_maps_onto_the_sim_faults() {
    use MavResult::*;
    let (mut v, mut m) = vehicle();
    let (motor, servo, off, stuck) = (101.0, 102.0, 1.0, 2.0);
    // GIVEN SYS_FAILURE_EN = 0 (default): refused, nothing breaks.
    assert_eq!(inject(&mut m, &mut v, motor, off, 3.0).0, MAV_RESULT_DENIED);
    assert!(!v.vehicle().plant().health.rotor_failed.iter().any(|&f| f));
    // WHEN it is set to 1 by PARAM_SET (INT32, bytewise as PX4)
    let set = MavMessage::PARAM_SET(PARAM_SET_DATA {
        param_value: f32::from_bits(1),
        target_system: 1,
        target_component: 1,
        param_id: "SYS_FAILURE_EN".into(),
        param_type: MavParamType::MAV_PARAM_TYPE_INT32,
    });
    m.receive(0, &codec::encode(&GCS, &set), &mut v);
    assert_eq!(m.params().get(ParamId::SYS_FAILURE_EN), 1.0);
    // THEN motor 3 OFF stops rotor 3 only, through the --fault path (same STATUSTEXT).
    let (r, texts) = inject(&mut m, &mut v, motor, off, 3.0);
    assert_eq!(
        (r, texts),
        (MAV_RESULT_ACCEPTED, vec!["Fault: rotor 3 failed".into()])
    );
    let failed = v.vehicle().plant().health.rotor_failed;
    assert_eq!(failed, [false, false, true, false, false, false]);
    // servo 2 STUCK freezes tilt 2 where it is
    let (r, texts) = inject(&mut m, &mut v, servo, stuck, 2.0);
    assert_eq!(
        (r, texts),
        (MAV_RESULT_ACCEPTED, vec!["Fault: tilt 2 stuck".into()])
    );
    assert!(v.vehicle().plant().health.tilt_stuck[1] && !v.vehicle().plant().health.tilt_stuck[0]);
    // units and types the sim has no fault for; instances that do not exist
    for (unit, kind) in [
        (motor, stuck),
        (servo, off),
        (motor, 0.0),
        (0.0, off),
        (100.0, off),
    ] {
        assert_eq!(
            inject(&mut m, &mut v, unit, kind, 1.0).0,
            MAV_RESULT_UNSUPPORTED
        );
    }
    let bad_before = m.bad_input().bad_commands;
    for instance in [7.0, -1.0, 2.5, f32::INFINITY] {
        assert_eq!(
            inject(&mut m, &mut v, motor, off, instance).0,
            MAV_RESULT_DENIED
        );
    }
    assert_eq!(m.bad_input().bad_commands, bad_before + 4);
    assert_eq!(v.vehicle().plant().health.rotor_failed, failed);
    // instance 0 = all
    let (r, texts) = inject(&mut m, &mut v, servo, stuck, 0.0);
    assert_eq!((r, texts.len()), (MAV_RESULT_ACCEPTED, 6));
    assert!(v.vehicle().plant().health.tilt_stuck.iter().all(|&s| s));
}

#[test]
fn an_arm_command_is_acked_to_the_sender_and_the_heartbeat_follows() {
    let (mut v, mut m) = vehicle();
    let arm = MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        param1: 1.0,
        command: MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
        target_system: 1,
        target_component: 1,
        ..Default::default()
    });
    m.receive(0, &codec::encode(&GCS, &arm), &mut v);
    m.tick(&mut v).unwrap();
    let out = outgoing_messages(&mut m);
    let ack = out.iter().find_map(|x| match x {
        MavMessage::COMMAND_ACK(a) => Some(a.clone()),
        _ => None,
    });
    let ack = ack.expect("an ACK");
    assert_eq!(
        (ack.result, ack.target_system, ack.target_component),
        (MavResult::MAV_RESULT_ACCEPTED, 255, 190)
    );
    assert!(out.iter().any(|x| matches!(x, MavMessage::HEARTBEAT(h) if h.base_mode.contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED))));
    assert!(v.vehicle().is_armed());
}
