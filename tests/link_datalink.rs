//! GCS data link loss (NAV_DLL_ACT, off by default): after COM_DL_LOSS_T without a GCS
//! HEARTBEAT a vehicle holding in the air returns to launch; with the default it keeps holding.
#![allow(deprecated)]

mod link_common;

use link_common::*;
use mavlink::dialects::common::*;

fn gcs_heartbeat(g: &mut Gcs) {
    g.send(&MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        mavtype: MavType::MAV_TYPE_GCS,
        autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
        ..Default::default()
    }));
}

fn set_param(g: &mut Gcs, name: &str, v: f32) {
    g.send(&MavMessage::PARAM_SET(PARAM_SET_DATA {
        param_value: v,
        target_system: 1,
        target_component: 1,
        param_id: param_id(name),
        param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
    }));
    assert!(
        g.wait(5.0, |m| {
            matches!(m, MavMessage::PARAM_VALUE(p) if p.param_id.to_str().is_ok_and(|s| s == name))
                .then_some(())
        })
        .is_some()
    );
}

fn fly_then_go_silent(action: f32) -> Gcs {
    let mut g = Gcs::start(10.0, None);
    if action != 0.0 {
        set_param(&mut g, "NAV_DLL_ACT", action);
    }
    set_param(&mut g, "COM_DL_LOSS_T", 5.0);
    gcs_heartbeat(&mut g);
    g.arm_and_take_off(3.0);
    gcs_heartbeat(&mut g);
    g
}

#[test]
fn with_nav_dll_act_2_a_silent_gcs_makes_the_vehicle_return() {
    let mut g = fly_then_go_silent(2.0);
    assert!(g.wait_mode(3.0, RTL), "RTL after COM_DL_LOSS_T of silence");
    assert!(
        g.log
            .iter()
            .any(|(_, m)| matches!(m, MavMessage::STATUSTEXT(t)
        if t.severity == MavSeverity::MAV_SEVERITY_CRITICAL
            && t.text.to_str().is_ok_and(|s| s.starts_with("GCS link lost"))))
    );
}

#[test]
fn by_default_a_silent_gcs_changes_nothing() {
    let mut g = fly_then_go_silent(0.0);
    std::thread::sleep(std::time::Duration::from_millis(1500));
    assert!(
        g.wait_mode(1.0, HOLD),
        "still HOLD after 15 s of sim silence"
    );
    assert!(
        !g.log
            .iter()
            .any(|(_, m)| matches!(m, MavMessage::HEARTBEAT(h) if h.custom_mode == RTL))
    );
}
