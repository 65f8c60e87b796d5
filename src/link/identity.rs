//! Who the vehicle says it is: the one place that builds our MavHeader, HEARTBEAT and
//! AUTOPILOT_VERSION, and the PX4 custom-mode encoding (spec sec. 1, 2.3, 4).

use mavlink::MavHeader;
use mavlink::dialects::common::*;

use crate::autopilot::FlightMode;

/// MAV_COMP_ID_AUTOPILOT1: MAVSDK only counts compid 1 as an autopilot.
pub const AUTOPILOT_COMPID: u8 = 1;

/// PX4 main modes and AUTO sub modes (`px4_custom_mode.h`).
const MAIN_ALTCTL: u8 = 2;
const MAIN_POSCTL: u8 = 3;
const MAIN_AUTO: u8 = 4;
const MAIN_OFFBOARD: u8 = 6;
const SUB_TAKEOFF: u8 = 2;
const SUB_LOITER: u8 = 3;
const SUB_MISSION: u8 = 4;
const SUB_RTL: u8 = 5;
const SUB_LAND: u8 = 6;

/// FIRMWARE_VERSION_TYPE_OFFICIAL in the low byte; QGC compares against PX4 releases.
pub const FLIGHT_SW_VERSION: u32 = 0x010F_00FF;

/// Our header for sequence number `seq`. Never `MavHeader::default()`: sysid 255 is a GCS.
pub fn header(system_id: u8, sequence: u8) -> MavHeader {
    MavHeader {
        system_id: system_id as u32,
        component_id: AUTOPILOT_COMPID,
        sequence,
    }
}

/// custom_mode = main << 16 | sub << 24.
pub fn custom_mode(mode: FlightMode) -> u32 {
    let (main, sub) = match mode {
        FlightMode::Hold => (MAIN_AUTO, SUB_LOITER),
        FlightMode::Takeoff => (MAIN_AUTO, SUB_TAKEOFF),
        FlightMode::Mission => (MAIN_AUTO, SUB_MISSION),
        FlightMode::ReturnToLaunch => (MAIN_AUTO, SUB_RTL),
        FlightMode::Land => (MAIN_AUTO, SUB_LAND),
        FlightMode::Offboard => (MAIN_OFFBOARD, 0),
        FlightMode::Posctl => (MAIN_POSCTL, 0),
        FlightMode::Altctl => (MAIN_ALTCTL, 0),
    };
    ((main as u32) << 16) | ((sub as u32) << 24)
}

/// What a requested PX4 (main, sub) mode means here.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RequestedMode {
    Mode(FlightMode),
    /// A PX4 mode this vehicle does not fly (MANUAL, ACRO, FOLLOW_ME, ...): DENIED.
    Unsupported,
}

pub fn mode_from_px4(main: u8, sub: u8) -> RequestedMode {
    match (main, sub) {
        (MAIN_AUTO, SUB_LOITER) => RequestedMode::Mode(FlightMode::Hold),
        (MAIN_AUTO, SUB_TAKEOFF) => RequestedMode::Mode(FlightMode::Takeoff),
        (MAIN_AUTO, SUB_MISSION) => RequestedMode::Mode(FlightMode::Mission),
        (MAIN_AUTO, SUB_RTL) => RequestedMode::Mode(FlightMode::ReturnToLaunch),
        (MAIN_AUTO, SUB_LAND) => RequestedMode::Mode(FlightMode::Land),
        (MAIN_OFFBOARD, _) => RequestedMode::Mode(FlightMode::Offboard),
        (MAIN_POSCTL, _) => RequestedMode::Mode(FlightMode::Posctl),
        (MAIN_ALTCTL, _) => RequestedMode::Mode(FlightMode::Altctl),
        _ => RequestedMode::Unsupported,
    }
}

/// Decodes the uint32 custom_mode of SET_MODE.
pub fn mode_from_custom(custom_mode: u32) -> RequestedMode {
    mode_from_px4(
        ((custom_mode >> 16) & 0xFF) as u8,
        ((custom_mode >> 24) & 0xFF) as u8,
    )
}

/// HEARTBEAT; system_status is ACTIVE while armed, as PX4 reports it.
pub fn heartbeat(mode: FlightMode, armed: bool) -> MavMessage {
    let mut base = MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        | MavModeFlag::MAV_MODE_FLAG_STABILIZE_ENABLED
        | MavModeFlag::MAV_MODE_FLAG_GUIDED_ENABLED;
    if armed {
        base |= MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED;
    }
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: custom_mode(mode),
        mavtype: MavType::MAV_TYPE_HEXAROTOR,
        autopilot: MavAutopilot::MAV_AUTOPILOT_PX4,
        base_mode: base,
        system_status: if armed {
            MavState::MAV_STATE_ACTIVE
        } else {
            MavState::MAV_STATE_STANDBY
        },
        mavlink_version: 3,
    })
}

/// Capabilities: MISSION_INT (MAVSDK refuses missions without it), COMMAND_INT, bytewise
/// params, attitude and position targets, MAVLink 2. No fence or rally (0x21DC).
pub fn capabilities() -> MavProtocolCapability {
    MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MISSION_INT
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_COMMAND_INT
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MAVLINK2
}

pub fn autopilot_version(system_id: u8) -> MavMessage {
    MavMessage::AUTOPILOT_VERSION(AUTOPILOT_VERSION_DATA {
        capabilities: capabilities(),
        uid: 0x7469_6c74_0000_0000 | system_id as u64,
        flight_sw_version: FLIGHT_SW_VERSION,
        middleware_sw_version: FLIGHT_SW_VERSION,
        os_sw_version: 0,
        board_version: 0,
        vendor_id: 0,
        product_id: 0,
        flight_custom_version: *b"tiltsim\0",
        ..Default::default()
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::dialects::common::MavProtocolCapability as C;

    #[test]
    fn px4_mode_numbers_match_the_spec_table() {
        assert_eq!(custom_mode(FlightMode::Hold), 50_593_792);
        assert_eq!(custom_mode(FlightMode::Mission), 67_371_008);
        assert_eq!(custom_mode(FlightMode::ReturnToLaunch), 84_148_224);
        assert_eq!(custom_mode(FlightMode::Land), 100_925_440);
        assert_eq!(custom_mode(FlightMode::Takeoff), 33_816_576);
        assert_eq!(custom_mode(FlightMode::Offboard), 393_216);
        assert_eq!(custom_mode(FlightMode::Posctl), 196_608);
        for m in [
            FlightMode::Hold,
            FlightMode::Mission,
            FlightMode::Offboard,
            FlightMode::Land,
        ] {
            assert_eq!(mode_from_custom(custom_mode(m)), RequestedMode::Mode(m));
        }
        assert_eq!(mode_from_px4(1, 0), RequestedMode::Unsupported);
    }

    #[test]
    fn capabilities_have_mission_int_and_no_fence() {
        let c = capabilities();
        assert!(c.contains(C::MAV_PROTOCOL_CAPABILITY_MISSION_INT));
        assert!(!c.contains(C::MAV_PROTOCOL_CAPABILITY_MISSION_FENCE));
        assert_eq!(c.bits(), 0x21DC);
    }
}
