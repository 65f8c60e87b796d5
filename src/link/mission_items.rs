//! MISSION_ITEM_INT -> autopilot [`Action`] (thesis frames, SI), with the checks that decide the
//! MAV_MISSION_RESULT of a bad item. The stored MAVLink items are kept as uploaded, so a download
//! returns exactly what was sent (same frame, as MAVSDK requires).

use mavlink::dialects::common::{MISSION_ITEM_INT_DATA, MavCmd, MavFrame, MavMissionResult};

use super::convert::GeoFrame;
use crate::autopilot::Action;
use crate::model::Vec3;

/// What the conversion needs to know about the vehicle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ItemContext {
    pub geo: GeoFrame,
    /// Height of home in W, m (relative altitudes are above it).
    pub home_z: f64,
    /// NAV_ACC_RAD, m, for waypoints with acceptance radius 0.
    pub default_acceptance_m: f64,
}

/// Payload commands that are accepted and skipped (camera, gimbal, ...).
const SKIPPED: [MavCmd; 8] = [
    MavCmd::MAV_CMD_IMAGE_START_CAPTURE,
    MavCmd::MAV_CMD_IMAGE_STOP_CAPTURE,
    MavCmd::MAV_CMD_VIDEO_START_CAPTURE,
    MavCmd::MAV_CMD_VIDEO_STOP_CAPTURE,
    MavCmd::MAV_CMD_DO_SET_CAM_TRIGG_DIST,
    MavCmd::MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW,
    MavCmd::MAV_CMD_DO_GIMBAL_MANAGER_CONFIGURE,
    MavCmd::MAV_CMD_DO_DIGICAM_CONTROL,
];

enum Height {
    AboveHome,
    Amsl,
}

fn height_kind(frame: MavFrame) -> Option<Height> {
    match frame {
        MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT | MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT => {
            Some(Height::AboveHome)
        }
        MavFrame::MAV_FRAME_GLOBAL_INT | MavFrame::MAV_FRAME_GLOBAL => Some(Height::Amsl),
        _ => None,
    }
}

/// The item's position in W, or `None` for lat = lon = 0 ("here").
fn position(
    item: &MISSION_ITEM_INT_DATA,
    ctx: &ItemContext,
) -> Result<Option<Vec3>, MavMissionResult> {
    let kind = height_kind(item.frame).ok_or(MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME)?;
    if !item.z.is_finite() {
        return Err(MavMissionResult::MAV_MISSION_INVALID_PARAM7);
    }
    if item.x == 0 && item.y == 0 {
        return Ok(None);
    }
    let lat = GeoFrame::deg_from_e7(item.x);
    let lon = GeoFrame::deg_from_e7(item.y);
    if !(-90.0..=90.0).contains(&lat) {
        return Err(MavMissionResult::MAV_MISSION_INVALID_PARAM5_X);
    }
    if !(-180.0..=180.0).contains(&lon) {
        return Err(MavMissionResult::MAV_MISSION_INVALID_PARAM6_Y);
    }
    let height = match kind {
        Height::AboveHome => ctx.home_z + item.z as f64,
        Height::Amsl => item.z as f64 - ctx.geo.alt_amsl_m,
    };
    let p = ctx
        .geo
        .to_world(lat, lon, height)
        .ok_or(MavMissionResult::MAV_MISSION_ERROR)?;
    // Missions of this SITL stay within a few km of home (flat-earth tangent plane).
    if p.xy().norm() > 20_000.0 || p.z < -100.0 || p.z > 1_000.0 {
        return Err(MavMissionResult::MAV_MISSION_INVALID_PARAM5_X);
    }
    Ok(Some(p))
}

fn height_only(item: &MISSION_ITEM_INT_DATA, ctx: &ItemContext) -> Result<f64, MavMissionResult> {
    let kind = height_kind(item.frame).ok_or(MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME)?;
    if !item.z.is_finite() {
        return Err(MavMissionResult::MAV_MISSION_INVALID_PARAM7);
    }
    Ok(match kind {
        Height::AboveHome => ctx.home_z + item.z as f64,
        Height::Amsl => item.z as f64 - ctx.geo.alt_amsl_m,
    })
}

fn seconds(x: f32, bad: MavMissionResult) -> Result<f64, MavMissionResult> {
    if x.is_finite() && (0.0..=3600.0).contains(&x) {
        Ok(x as f64)
    } else {
        Err(bad)
    }
}

fn yaw(deg: f32) -> Option<f64> {
    super::convert::yaw_world_from_ned_deg(deg)
}

/// Converts and checks one item.
pub fn to_action(
    item: &MISSION_ITEM_INT_DATA,
    ctx: &ItemContext,
) -> Result<Action, MavMissionResult> {
    use MavMissionResult as R;
    match item.command {
        MavCmd::MAV_CMD_NAV_WAYPOINT => {
            let p = position(item, ctx)?.ok_or(R::MAV_MISSION_INVALID_PARAM5_X)?;
            let hold_s = seconds(item.param1, R::MAV_MISSION_INVALID_PARAM1)?;
            let acceptance_m = if item.param2.is_finite() && item.param2 > 0.0 {
                item.param2 as f64
            } else {
                ctx.default_acceptance_m
            };
            Ok(Action::Waypoint {
                p,
                hold_s,
                acceptance_m,
                yaw: yaw(item.param4),
            })
        }
        MavCmd::MAV_CMD_NAV_TAKEOFF => Ok(Action::Takeoff {
            z: height_only(item, ctx)?,
            yaw: yaw(item.param4),
        }),
        MavCmd::MAV_CMD_NAV_LAND => {
            let p = if height_kind(item.frame).is_some() {
                position(item, ctx)?
            } else {
                None
            };
            Ok(Action::Land {
                xy: p.map(|p| (p.x, p.y)),
                yaw: yaw(item.param4),
            })
        }
        MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH => Ok(Action::ReturnToLaunch),
        MavCmd::MAV_CMD_NAV_LOITER_TIME => {
            let s = seconds(item.param1, R::MAV_MISSION_INVALID_PARAM1)?;
            let p = if height_kind(item.frame).is_some() {
                position(item, ctx)?
            } else {
                None
            };
            Ok(Action::LoiterTime { p, seconds: s })
        }
        MavCmd::MAV_CMD_NAV_DELAY => Ok(Action::Delay {
            seconds: seconds(item.param1, R::MAV_MISSION_INVALID_PARAM1)?,
        }),
        MavCmd::MAV_CMD_DO_CHANGE_SPEED => {
            if !item.param2.is_finite() {
                return Err(R::MAV_MISSION_INVALID_PARAM2);
            }
            if item.param2 < 0.0 {
                return Ok(Action::Skip);
            }
            if item.param2 == 0.0 || item.param2 > 20.0 {
                return Err(R::MAV_MISSION_INVALID_PARAM2);
            }
            Ok(Action::ChangeSpeed {
                speed: item.param2 as f64,
            })
        }
        c if SKIPPED.contains(&c) => Ok(Action::Skip),
        _ => Err(R::MAV_MISSION_UNSUPPORTED),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ctx() -> ItemContext {
        ItemContext {
            geo: GeoFrame {
                lat_deg: 47.0,
                lon_deg: 8.0,
                alt_amsl_m: 500.0,
            },
            home_z: 0.1,
            default_acceptance_m: 0.5,
        }
    }

    fn wp(lat: f64, lon: f64, z: f32, frame: MavFrame) -> MISSION_ITEM_INT_DATA {
        MISSION_ITEM_INT_DATA {
            command: MavCmd::MAV_CMD_NAV_WAYPOINT,
            frame,
            x: GeoFrame::e7_from_deg(lat),
            y: GeoFrame::e7_from_deg(lon),
            z,
            param4: f32::NAN,
            ..Default::default()
        }
    }

    #[test]
    fn relative_and_amsl_heights_and_north_east() {
        let a = to_action(
            &wp(
                47.0 + (10.0f64 / 6_371_000.0).to_degrees(),
                8.0,
                2.0,
                MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
            ),
            &ctx(),
        )
        .unwrap();
        let Action::Waypoint {
            p,
            acceptance_m,
            yaw,
            ..
        } = a
        else {
            panic!()
        };
        assert!((p - Vec3::new(10.0, 0.0, 2.1)).norm() < 0.02, "{p:?}");
        assert_eq!((acceptance_m, yaw), (0.5, None));
        let Action::Waypoint { p, .. } = to_action(
            &wp(47.0, 8.001, 510.0, MavFrame::MAV_FRAME_GLOBAL_INT),
            &ctx(),
        )
        .unwrap() else {
            panic!()
        };
        assert!(
            p.y < -70.0 && (p.z - 10.0).abs() < 1e-4,
            "east is -y: {p:?}"
        );
    }

    #[test]
    fn bad_items_get_their_result_codes() {
        use MavMissionResult as R;
        let mut bad_z = wp(
            47.0,
            8.0,
            f32::NAN,
            MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        );
        assert_eq!(
            to_action(&bad_z, &ctx()),
            Err(R::MAV_MISSION_INVALID_PARAM7)
        );
        bad_z.z = 1.0;
        bad_z.frame = MavFrame::MAV_FRAME_LOCAL_NED;
        assert_eq!(
            to_action(&bad_z, &ctx()),
            Err(R::MAV_MISSION_UNSUPPORTED_FRAME)
        );
        let far = wp(91.0, 8.0, 1.0, MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT);
        assert_eq!(
            to_action(&far, &ctx()),
            Err(R::MAV_MISSION_INVALID_PARAM5_X)
        );
        let mut hold = wp(47.0, 8.0, 1.0, MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT);
        hold.param1 = -3.0;
        assert_eq!(to_action(&hold, &ctx()), Err(R::MAV_MISSION_INVALID_PARAM1));
        let orbit = MISSION_ITEM_INT_DATA {
            command: MavCmd::MAV_CMD_DO_ORBIT,
            ..Default::default()
        };
        assert_eq!(to_action(&orbit, &ctx()), Err(R::MAV_MISSION_UNSUPPORTED));
        let cam = MISSION_ITEM_INT_DATA {
            command: MavCmd::MAV_CMD_IMAGE_START_CAPTURE,
            ..Default::default()
        };
        assert_eq!(to_action(&cam, &ctx()), Ok(Action::Skip));
    }
}
