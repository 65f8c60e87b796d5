//! Offboard setpoint messages -> autopilot setpoints in W (spec sec. 7). Anything non-finite, in
//! an unsupported frame or beyond the limits is refused (and counted by the caller).

use mavlink::dialects::common::*;

use super::convert::{
    GeoFrame, q_wb_from_ned_frd, world_from_ned, yaw_rate_world_from_ned, yaw_world_from_ned,
};
use crate::autopilot::PositionSetpoint;
use crate::model::{Mat3, Vec3};

/// Largest roll/pitch an attitude setpoint may ask for, rad (the rotors tilt at most 60 deg).
pub const MAX_TILT_RAD: f64 = std::f64::consts::FRAC_PI_4;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Refused {
    NotFinite,
    Frame,
    OutOfRange,
    /// Body-rate-only attitude setpoints (the controller tracks attitudes).
    RatesOnly,
}

fn ignored(mask: PositionTargetTypemask, bits: PositionTargetTypemask) -> bool {
    mask.intersects(bits)
}

fn triple(v: [f32; 3]) -> Result<Vec3, Refused> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(world_from_ned(v))
    } else {
        Err(Refused::NotFinite)
    }
}

/// Which groups the type mask uses; a group is used only if none of its axes is ignored.
fn groups(mask: PositionTargetTypemask) -> (bool, bool, bool, bool, bool) {
    use PositionTargetTypemask as M;
    let pos = !ignored(
        mask,
        M::POSITION_TARGET_TYPEMASK_X_IGNORE
            | M::POSITION_TARGET_TYPEMASK_Y_IGNORE
            | M::POSITION_TARGET_TYPEMASK_Z_IGNORE,
    );
    let vel = !ignored(
        mask,
        M::POSITION_TARGET_TYPEMASK_VX_IGNORE
            | M::POSITION_TARGET_TYPEMASK_VY_IGNORE
            | M::POSITION_TARGET_TYPEMASK_VZ_IGNORE,
    );
    let acc = !ignored(
        mask,
        M::POSITION_TARGET_TYPEMASK_AX_IGNORE
            | M::POSITION_TARGET_TYPEMASK_AY_IGNORE
            | M::POSITION_TARGET_TYPEMASK_AZ_IGNORE,
    ) && !mask.contains(M::POSITION_TARGET_TYPEMASK_FORCE_SET);
    let yaw = !mask.contains(M::POSITION_TARGET_TYPEMASK_YAW_IGNORE);
    let yaw_rate = !mask.contains(M::POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE);
    (pos, vel, acc, yaw, yaw_rate)
}

fn finish(
    p: Option<Vec3>,
    v: Option<Vec3>,
    a: Option<Vec3>,
    yaw: Option<f32>,
    yaw_rate: Option<f32>,
) -> Result<PositionSetpoint, Refused> {
    if let Some(p) = p
        && (p.xy().norm() > 20_000.0 || p.z.abs() > 1_000.0)
    {
        return Err(Refused::OutOfRange);
    }
    if v.is_some_and(|v| v.norm() > 50.0) || a.is_some_and(|a| a.norm() > 50.0) {
        return Err(Refused::OutOfRange);
    }
    let finite = |x: Option<f32>| match x {
        Some(x) if x.is_finite() => Ok(Some(x as f64)),
        Some(_) => Err(Refused::NotFinite),
        None => Ok(None),
    };
    Ok(PositionSetpoint {
        p,
        v,
        a,
        yaw: finite(yaw)?.map(yaw_world_from_ned),
        yaw_rate: finite(yaw_rate)?.map(yaw_rate_world_from_ned),
    })
}

/// SET_POSITION_TARGET_LOCAL_NED. `yaw_w` is the current heading (for body-frame velocities).
pub fn local_ned(
    m: &SET_POSITION_TARGET_LOCAL_NED_DATA,
    yaw_w: f64,
) -> Result<PositionSetpoint, Refused> {
    let (pos, vel, acc, yaw, yaw_rate) = groups(m.type_mask);
    let body = match m.coordinate_frame {
        MavFrame::MAV_FRAME_LOCAL_NED => false,
        MavFrame::MAV_FRAME_BODY_NED | MavFrame::MAV_FRAME_BODY_FRD => true,
        _ => return Err(Refused::Frame),
    };
    let rotate = |v: Vec3| {
        if body {
            nalgebra::Rotation3::from_euler_angles(0.0, 0.0, yaw_w) * v
        } else {
            v
        }
    };
    let p = if pos && !body {
        Some(triple([m.x, m.y, m.z])?)
    } else {
        None
    };
    let v = if vel {
        Some(rotate(triple([m.vx, m.vy, m.vz])?))
    } else {
        None
    };
    let a = if acc {
        Some(rotate(triple([m.afx, m.afy, m.afz])?))
    } else {
        None
    };
    finish(
        p,
        v,
        a,
        yaw.then_some(m.yaw),
        yaw_rate.then_some(m.yaw_rate),
    )
}

/// SET_POSITION_TARGET_GLOBAL_INT (frames GLOBAL_INT = AMSL, GLOBAL_RELATIVE_ALT_INT = above home).
pub fn global_int(
    m: &SET_POSITION_TARGET_GLOBAL_INT_DATA,
    geo: &GeoFrame,
    home_z: f64,
) -> Result<PositionSetpoint, Refused> {
    let (pos, vel, acc, yaw, yaw_rate) = groups(m.type_mask);
    let height = |alt: f64| match m.coordinate_frame {
        MavFrame::MAV_FRAME_GLOBAL_INT | MavFrame::MAV_FRAME_GLOBAL => Ok(alt - geo.alt_amsl_m),
        MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT | MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT => {
            Ok(home_z + alt)
        }
        _ => Err(Refused::Frame),
    };
    let h = height(m.alt as f64)?;
    let p = if pos {
        if !m.alt.is_finite() {
            return Err(Refused::NotFinite);
        }
        let lat = GeoFrame::deg_from_e7(m.lat_int);
        let lon = GeoFrame::deg_from_e7(m.lon_int);
        if !(-90.0..=90.0).contains(&lat) || !(-180.0..=180.0).contains(&lon) {
            return Err(Refused::OutOfRange);
        }
        Some(geo.to_world(lat, lon, h).ok_or(Refused::NotFinite)?)
    } else {
        None
    };
    let v = if vel {
        Some(triple([m.vx, m.vy, m.vz])?)
    } else {
        None
    };
    let a = if acc {
        Some(triple([m.afx, m.afy, m.afz])?)
    } else {
        None
    };
    finish(
        p,
        v,
        a,
        yaw.then_some(m.yaw),
        yaw_rate.then_some(m.yaw_rate),
    )
}

/// SET_ATTITUDE_TARGET -> R_B^W. The thrust field is not used: the vehicle is fully actuated and
/// its position loop makes the thrust while the attitude is held.
pub fn attitude(m: &SET_ATTITUDE_TARGET_DATA) -> Result<Mat3, Refused> {
    if m.type_mask
        .contains(AttitudeTargetTypemask::ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE)
    {
        return Err(Refused::RatesOnly);
    }
    let norm = m.q.iter().map(|x| (*x as f64).powi(2)).sum::<f64>().sqrt();
    if !norm.is_finite() {
        return Err(Refused::NotFinite);
    }
    if !(0.9..=1.1).contains(&norm) {
        return Err(Refused::OutOfRange);
    }
    let q = q_wb_from_ned_frd(m.q).ok_or(Refused::NotFinite)?;
    let r = *q.to_rotation_matrix().matrix();
    // Tilt of the body z axis from vertical.
    if r[(2, 2)].clamp(-1.0, 1.0).acos() > MAX_TILT_RAD {
        return Err(Refused::OutOfRange);
    }
    Ok(r)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mavsdk_position_mask_gives_position_and_yaw_in_w() {
        let m = SET_POSITION_TARGET_LOCAL_NED_DATA {
            x: 1.0,
            y: 2.0,
            z: -3.0,
            yaw: std::f32::consts::FRAC_PI_2,
            type_mask: PositionTargetTypemask::from_bits_retain(0x09F8),
            coordinate_frame: MavFrame::MAV_FRAME_LOCAL_NED,
            ..Default::default()
        };
        let sp = local_ned(&m, 0.0).unwrap();
        assert_eq!(sp.p, Some(Vec3::new(1.0, -2.0, 3.0)));
        assert!(sp.v.is_none() && sp.a.is_none() && sp.yaw_rate.is_none());
        assert!(
            (sp.yaw.unwrap() + std::f64::consts::FRAC_PI_2).abs() < 1e-6,
            "east = -90 deg about W z"
        );
    }

    #[test]
    fn global_setpoints_are_above_home_or_amsl() {
        let geo = GeoFrame {
            lat_deg: 47.0,
            lon_deg: 8.0,
            alt_amsl_m: 500.0,
        };
        let north_10m = GeoFrame::e7_from_deg(47.0 + (10.0f64 / 6_371_000.0).to_degrees());
        let mut m = SET_POSITION_TARGET_GLOBAL_INT_DATA {
            lat_int: north_10m,
            lon_int: 80_000_000,
            alt: 3.0,
            type_mask: PositionTargetTypemask::from_bits_retain(0x0DF8),
            coordinate_frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
            ..Default::default()
        };
        let p = global_int(&m, &geo, 0.1).unwrap().p.unwrap();
        assert!((p - Vec3::new(10.0, 0.0, 3.1)).norm() < 0.02, "{p:?}");
        m.coordinate_frame = MavFrame::MAV_FRAME_GLOBAL_INT;
        m.alt = 503.0;
        let sp = global_int(&m, &geo, 0.1).unwrap();
        assert!(
            (sp.p.unwrap().z - 3.0).abs() < 1e-4 && sp.yaw.is_none(),
            "{sp:?}"
        );
    }

    #[test]
    fn nan_and_bad_frames_are_refused() {
        let mut m = SET_POSITION_TARGET_LOCAL_NED_DATA {
            x: f32::NAN,
            type_mask: PositionTargetTypemask::from_bits_retain(0x09F8),
            coordinate_frame: MavFrame::MAV_FRAME_LOCAL_NED,
            ..Default::default()
        };
        assert_eq!(local_ned(&m, 0.0), Err(Refused::NotFinite));
        m.x = 0.0;
        m.coordinate_frame = MavFrame::MAV_FRAME_GLOBAL_TERRAIN_ALT;
        assert_eq!(local_ned(&m, 0.0), Err(Refused::Frame));
        let a = SET_ATTITUDE_TARGET_DATA {
            q: [f32::NAN, 0.0, 0.0, 0.0],
            ..Default::default()
        };
        assert_eq!(attitude(&a), Err(Refused::NotFinite));
        // 80 deg roll is refused, 10 deg kept
        let roll = |deg: f32| {
            let h = deg.to_radians() / 2.0;
            SET_ATTITUDE_TARGET_DATA {
                q: [h.cos(), h.sin(), 0.0, 0.0],
                type_mask: AttitudeTargetTypemask::from_bits_retain(7),
                ..Default::default()
            }
        };
        assert_eq!(attitude(&roll(80.0)), Err(Refused::OutOfRange));
        let r = attitude(&roll(10.0)).unwrap();
        assert!((r[(2, 2)] - 10f64.to_radians().cos()).abs() < 1e-6);
    }
}
