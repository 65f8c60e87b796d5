//! GCS data link loss (NAV_DLL_ACT, off by default): after COM_DL_LOSS_T without a GCS
//! HEARTBEAT a vehicle holding in the air returns to launch; with the default it keeps holding.
//!
//! Judged on the vehicle's clock, not the wall clock: the silence begins between the last stamp
//! received before the final GCS heartbeat was sent and the first stamp after the vehicle had
//! handled it (`Gcs::sync_sim_ms`); each heartbeat's send time is bracketed by the stamped
//! messages around it in the stream.
#![allow(deprecated)]

mod link_common;

use link_common::*;
use mavlink::dialects::common::*;

const LOSS_T_S: f32 = 5.0;
const LOSS_T_MS: u32 = 5000;

fn gcs_heartbeat(g: &mut Gcs) {
    g.send(&MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        mavtype: MavType::MAV_TYPE_GCS,
        autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
        ..Default::default()
    }));
}

/// Takes off, sends a last GCS heartbeat and goes silent. Returns the vehicle and the sim-time
/// window (ms) in which that heartbeat was handled: the silence starts inside it.
fn fly_then_go_silent(action: f32) -> (Gcs, u32, u32) {
    let mut g = Gcs::start(10.0, None);
    if action != 0.0 {
        g.set_param("NAV_DLL_ACT", action);
    }
    // The takeoff lasts longer than COM_DL_LOSS_T of sim time: keep a long timeout until the
    // vehicle holds, or the loss fires on reaching HOLD, before the last heartbeat arrives.
    g.set_param("COM_DL_LOSS_T", 60.0);
    gcs_heartbeat(&mut g);
    g.arm_and_take_off(3.0);
    g.drain();
    let silence_from = g
        .last_sim_ms()
        .expect("stamped telemetry before the silence");
    gcs_heartbeat(&mut g);
    g.set_param("COM_DL_LOSS_T", LOSS_T_S);
    let silence_by = g.sync_sim_ms();
    assert!(silence_by >= silence_from, "{silence_by} < {silence_from}");
    (g, silence_from, silence_by)
}

fn is_mode(m: &MavMessage, mode: u32) -> bool {
    matches!(m, MavMessage::HEARTBEAT(h) if h.custom_mode == mode)
}

fn is_link_lost_text(m: &MavMessage) -> bool {
    matches!(m, MavMessage::STATUSTEXT(t)
        if t.severity == MavSeverity::MAV_SEVERITY_CRITICAL
            && t.text.to_str().is_ok_and(|s| s.starts_with("GCS link lost")))
}

#[test]
fn with_nav_dll_act_2_a_silent_gcs_makes_the_vehicle_return() {
    let (mut g, silence_from, silence_by) = fly_then_go_silent(2.0);
    // Heartbeats go out at 1 Hz: the first RTL one follows the switch within 1 s of sim time.
    let deadline = silence_by + LOSS_T_MS + 1500;
    assert!(
        g.wait_sim_ms(deadline, 60.0).is_some(),
        "the vehicle's clock reaches {deadline} ms"
    );
    let rtl = g.on_sim_clock(|m| is_mode(m, RTL));
    let (first, _) = rtl.first().expect("an RTL heartbeat after the silence");
    // Not early: sent at or after the loss timeout ran out (its upper bound is past it) ...
    let sent_by = first.before_ms.expect("stamped after");
    assert!(
        sent_by > silence_from + LOSS_T_MS,
        "RTL sent by {sent_by} ms, silence from {silence_from} ms"
    );
    // ... and not late.
    let sent_after = first.after_ms.expect("stamped before");
    assert!(
        sent_after < silence_by + LOSS_T_MS + 1500,
        "RTL sent after {sent_after} ms, silence by {silence_by} ms"
    );
    // every heartbeat the vehicle sent in the first 5 s of silence still said HOLD
    for (w, m) in g.on_sim_clock(|m| matches!(m, MavMessage::HEARTBEAT(_))) {
        if w.after_ms.is_some_and(|t| t >= silence_by)
            && w.before_ms.is_some_and(|t| t < silence_from + LOSS_T_MS)
        {
            assert!(is_mode(&m, HOLD), "before the timeout: {m:?}");
        }
    }
    let lost = g.on_sim_clock(is_link_lost_text);
    let (w, _) = lost.first().expect("STATUSTEXT GCS link lost");
    assert!(
        w.before_ms.is_none_or(|t| t > silence_from + LOSS_T_MS),
        "{w:?}"
    );
}

#[test]
fn by_default_a_silent_gcs_changes_nothing() {
    let (mut g, _, silence_by) = fly_then_go_silent(0.0);
    // Judge heartbeats sent at least 2 s of sim time after the timeout would have run out.
    let judged_from = silence_by + LOSS_T_MS + 2000;
    assert!(
        g.wait_sim_ms(judged_from + 3000, 60.0).is_some(),
        "the vehicle's clock reaches {} ms",
        judged_from + 3000
    );
    let late: Vec<MavMessage> = g
        .on_sim_clock(|m| matches!(m, MavMessage::HEARTBEAT(_)))
        .into_iter()
        .filter(|(w, _)| w.after_ms.is_some_and(|t| t >= judged_from))
        .map(|(_, m)| m)
        .collect();
    assert!(
        late.len() >= 2,
        "heartbeats after {judged_from} ms: {}",
        late.len()
    );
    for m in &late {
        let MavMessage::HEARTBEAT(h) = m else {
            unreachable!()
        };
        assert_eq!(h.custom_mode, HOLD, "still HOLD: {h:?}");
        assert!(
            h.base_mode
                .contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED),
            "still armed"
        );
    }
    assert!(
        g.on_sim_clock(|m| is_mode(m, RTL) || is_mode(m, LAND))
            .is_empty()
    );
    assert!(g.on_sim_clock(is_link_lost_text).is_empty());
}
