//! Low battery failsafe over loopback: a tiny battery (config) makes a hovering vehicle return
//! to launch at BAT_LOW_THR and land at BAT_CRIT_THR, each announced by a CRITICAL STATUSTEXT.
#![allow(deprecated)]

mod link_common;

use link_common::*;
use mavlink::dialects::common::*;

fn critical_texts(g: &Gcs) -> Vec<String> {
    g.log
        .iter()
        .filter_map(|(_, m)| match m {
            MavMessage::STATUSTEXT(t) if t.severity == MavSeverity::MAV_SEVERITY_CRITICAL => {
                Some(t.text.to_str().unwrap_or("").to_string())
            }
            _ => None,
        })
        .collect()
}

#[test]
fn a_draining_battery_returns_then_lands() {
    let mut g = Gcs::start_with(10.0, None, |c| c.link.battery.capacity_mah = 0.02);
    assert_eq!(
        g.command(
            MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
            [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        ),
        MavResult::MAV_RESULT_ACCEPTED
    );
    assert_eq!(
        g.command(
            MavCmd::MAV_CMD_NAV_TAKEOFF,
            [0.0, 0.0, 0.0, f32::NAN, f32::NAN, f32::NAN, 3.0]
        ),
        MavResult::MAV_RESULT_ACCEPTED
    );
    assert!(
        g.wait(60.0, |m| matches!(m, MavMessage::STATUSTEXT(t) if t.text.to_str().is_ok_and(|s| s.starts_with("Critical battery"))).then_some(()))
            .is_some(),
        "{:?}",
        critical_texts(&g)
    );
    assert!(g.wait_mode(5.0, LAND), "LAND on critical battery");
    let rtl_seen = g
        .log
        .iter()
        .any(|(_, m)| matches!(m, MavMessage::HEARTBEAT(h) if h.custom_mode == RTL));
    assert!(rtl_seen, "RTL before LAND");
    assert!(g.wait_disarmed(60.0), "lands and disarms");
    let texts = critical_texts(&g);
    let low = texts
        .iter()
        .position(|t| t.contains("Low battery") && t.contains("returning"));
    let crit = texts
        .iter()
        .position(|t| t.contains("Critical battery") && t.contains("landing"));
    assert!(low.is_some() && crit.is_some() && low < crit, "{texts:?}");
}

#[test]
fn with_com_low_bat_act_0_the_battery_only_warns() {
    let mut g = Gcs::start_with(10.0, None, |c| c.link.battery.capacity_mah = 0.02);
    g.send(&MavMessage::PARAM_SET(PARAM_SET_DATA {
        param_value: 0.0,
        target_system: 1,
        target_component: 1,
        param_id: param_id("COM_LOW_BAT_ACT"),
        param_type: MavParamType::MAV_PARAM_TYPE_INT32,
    }));
    assert!(
        g.wait(5.0, |m| matches!(m, MavMessage::PARAM_VALUE(p) if p.param_id.to_str().is_ok_and(|s| s == "COM_LOW_BAT_ACT")).then_some(()))
            .is_some()
    );
    g.arm_and_take_off(3.0);
    let critical = |g: &Gcs| {
        critical_texts(g)
            .iter()
            .any(|t| t.starts_with("Critical battery"))
    };
    if !critical(&g) {
        g.wait(60.0, |m| matches!(m, MavMessage::STATUSTEXT(t) if t.text.to_str().is_ok_and(|s| s.starts_with("Critical battery"))).then_some(()));
    }
    let texts = critical_texts(&g);
    assert!(critical(&g), "{texts:?}");
    assert!(
        texts.iter().any(|t| t.starts_with("Low battery")),
        "{texts:?}"
    );
    assert!(
        texts
            .iter()
            .all(|t| !t.contains("returning") && !t.contains("landing")),
        "{texts:?}"
    );
    assert!(g.wait_mode(3.0, HOLD), "stays in HOLD");
}
