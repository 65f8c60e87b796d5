//! The one boundary between the thesis frames and MAVLink's.
//!
//! Inside the crate: World W = x North, y West, z Up; Body B = x Forward, y Left, z Up; SI units.
//! MAVLink: local NED, body FRD, scaled integers (degE7, mm, cm/s, cdeg, hJ, cA, mV).
//! Both NED and FRD are reached by the same fixed half turn M = diag(1, -1, -1):
//! p_ned = M p_w, v_frd = M v_b, R_ned_frd = M R_wb M, yaw_ned = -yaw_w.
//! The sign flips themselves live in [`crate::frames`] (shared with the ULog reader); this
//! module adds MAVLink's f32 and scaled integers. Everything MAVLink-facing calls these.

use nalgebra::{Quaternion, UnitQuaternion, Vector3};

use crate::frames;
use crate::model::Vec3;

/// Mean Earth radius for the local tangent plane around home, m.
const EARTH_RADIUS_M: f64 = 6_371_000.0;

fn f32x3(v: &Vec3) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
}

/// Position or velocity in W -> NED, as MAVLink's f32 triple.
pub fn ned_from_world(v_w: &Vec3) -> [f32; 3] {
    f32x3(&frames::ned_from_world(v_w))
}

/// Position or velocity in NED -> W.
pub fn world_from_ned(n: [f32; 3]) -> Vec3 {
    frames::world_from_ned(&vec_from_f32(n))
}

/// Angular velocity (or any vector) in B -> FRD.
pub fn frd_from_body(v_b: &Vec3) -> [f32; 3] {
    f32x3(&frames::frd_from_body(v_b))
}

/// Angular velocity in FRD -> B.
pub fn body_from_frd(v: [f32; 3]) -> Vec3 {
    frames::body_from_frd(&vec_from_f32(v))
}

/// R_wb -> R_ned_frd = M R_wb M as a MAVLink quaternion [w, x, y, z].
pub fn quat_ned_frd(q_wb: &UnitQuaternion<f64>) -> [f32; 4] {
    let q = frames::q_ned_frd_from_q_wb(q_wb.quaternion());
    [q.w as f32, q.i as f32, q.j as f32, q.k as f32]
}

/// A rotation matrix as a unit quaternion, in closed form (nalgebra's `from_matrix` iterates
/// and never ends on a matrix with NaN in it).
pub fn unit_quaternion(r: &crate::model::Mat3) -> UnitQuaternion<f64> {
    UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(*r))
}

/// MAVLink [w, x, y, z] (NED <- FRD) -> R_wb. `None` when not finite or of zero norm.
pub fn q_wb_from_ned_frd(q: [f32; 4]) -> Option<UnitQuaternion<f64>> {
    let raw = frames::q_wb_from_q_ned_frd(&Quaternion::new(
        q[0] as f64,
        q[1] as f64,
        q[2] as f64,
        q[3] as f64,
    ));
    let norm = raw.norm();
    (norm.is_finite() && norm > 1e-6).then(|| UnitQuaternion::from_quaternion(raw))
}

/// ZYX Euler angles (roll, pitch, yaw) of R_ned_frd, rad, as ATTITUDE reports them.
pub fn euler_ned(q_wb: &UnitQuaternion<f64>) -> (f32, f32, f32) {
    let q = quat_ned_frd(q_wb);
    let (r, p, y) = UnitQuaternion::from_quaternion(Quaternion::new(
        q[0] as f64,
        q[1] as f64,
        q[2] as f64,
        q[3] as f64,
    ))
    .euler_angles();
    (r as f32, p as f32, y as f32)
}

/// NED roll/pitch/yaw (rad) -> R_wb.
pub fn q_wb_from_euler_ned(roll: f64, pitch: f64, yaw: f64) -> UnitQuaternion<f64> {
    frames::unit_q_wb_from_ned_frd(&UnitQuaternion::from_euler_angles(roll, pitch, yaw))
}

/// Wraps an angle to (-pi, pi].
pub fn wrap_pi(a: f64) -> f64 {
    let w = a.rem_euclid(std::f64::consts::TAU);
    if w > std::f64::consts::PI {
        w - std::f64::consts::TAU
    } else {
        w
    }
}

/// Heading about W z (counter-clockwise, rad) -> NED yaw (clockwise from North, rad, (-pi, pi]).
pub fn yaw_ned_from_world(yaw_w: f64) -> f64 {
    wrap_pi(frames::yaw_ned_from_world(yaw_w))
}

/// NED yaw (rad) -> heading about W z (rad).
pub fn yaw_world_from_ned(yaw_ned: f64) -> f64 {
    wrap_pi(frames::yaw_world_from_ned(yaw_ned))
}

/// NED yaw rate (clockwise, rad/s) -> rate about W z (rad/s).
pub fn yaw_rate_world_from_ned(rate_ned: f64) -> f64 {
    frames::yaw_world_from_ned(rate_ned)
}

/// Heading of the body x axis, as GLOBAL_POSITION_INT.hdg: cdeg in 0..36000.
pub fn heading_cdeg(q_wb: &UnitQuaternion<f64>) -> u16 {
    let yaw_w = q_wb.euler_angles().2;
    let deg = yaw_ned_from_world(yaw_w).to_degrees().rem_euclid(360.0);
    ((deg * 100.0).round() as u32 % 36000) as u16
}

/// Heading in whole degrees 0..360 (VFR_HUD).
pub fn heading_deg(q_wb: &UnitQuaternion<f64>) -> i16 {
    (heading_cdeg(q_wb) / 100) as i16
}

/// Yaw about W z (rad) from a MAVLink NED yaw in degrees (mission items); NaN -> None.
pub fn yaw_world_from_ned_deg(yaw_deg: f32) -> Option<f64> {
    yaw_deg
        .is_finite()
        .then(|| yaw_world_from_ned((yaw_deg as f64).to_radians()))
}

/// NED yaw in degrees from a W heading (for mission download).
pub fn ned_deg_from_yaw_world(yaw_w: f64) -> f32 {
    yaw_ned_from_world(yaw_w).to_degrees() as f32
}

/// m -> mm, saturating.
pub fn mm(x_m: f64) -> i32 {
    sat_i32(x_m * 1000.0)
}

/// m/s -> cm/s, saturating.
pub fn cm_s(v: f64) -> i16 {
    (v * 100.0).round().clamp(i16::MIN as f64, i16::MAX as f64) as i16
}

/// m -> cm for DISTANCE_SENSOR (u16, saturating at 0 and u16::MAX - 1).
pub fn cm_u16(x_m: f64) -> u16 {
    (x_m * 100.0).round().clamp(0.0, (u16::MAX - 1) as f64) as u16
}

/// J -> hJ (BATTERY_STATUS.energy_consumed), saturating.
pub fn hj(energy_j: f64) -> i32 {
    sat_i32(energy_j / 100.0)
}

/// A -> cA (BATTERY_STATUS.current_battery, SYS_STATUS.current_battery).
pub fn ca(current_a: f64) -> i16 {
    (current_a * 100.0).round().clamp(0.0, i16::MAX as f64) as i16
}

/// V -> mV for one cell entry (0xFFFF means "no cell").
pub fn mv(voltage_v: f64) -> u16 {
    (voltage_v * 1000.0)
        .round()
        .clamp(0.0, (u16::MAX - 1) as f64) as u16
}

/// Coulombs consumed (A s) -> mAh.
pub fn mah(charge_as: f64) -> i32 {
    sat_i32(charge_as / 3.6)
}

/// rad/s -> revolutions per minute.
pub fn rpm(omega_rad_s: f64) -> i32 {
    sat_i32(omega_rad_s * 60.0 / std::f64::consts::TAU)
}

/// s -> µs for MAVLink intervals (SET_MESSAGE_INTERVAL).
pub fn interval_us(period_s: f64) -> i32 {
    sat_i32(period_s * 1e6)
}

fn sat_i32(x: f64) -> i32 {
    if x.is_nan() {
        0
    } else {
        x.round().clamp(i32::MIN as f64, i32::MAX as f64) as i32
    }
}

/// Home: the origin of W on the Earth. W is a local tangent plane (flat earth) at home,
/// fine for missions of a few km.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GeoFrame {
    pub lat_deg: f64,
    pub lon_deg: f64,
    /// Altitude of W z = 0 above mean sea level, m.
    pub alt_amsl_m: f64,
}

/// A global position as MAVLink sends it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct GlobalInt {
    pub lat_e7: i32,
    pub lon_e7: i32,
    /// Altitude AMSL, mm.
    pub alt_mm: i32,
    /// Altitude above home, mm.
    pub relative_alt_mm: i32,
}

impl GeoFrame {
    /// A point in W -> latitude/longitude degE7 and altitudes in mm.
    pub fn to_global(&self, p_w: &Vec3) -> GlobalInt {
        let (lat, lon) = self.lat_lon_deg(p_w);
        GlobalInt {
            lat_e7: sat_i32(lat * 1e7),
            lon_e7: sat_i32(lon * 1e7),
            alt_mm: mm(self.alt_amsl_m + p_w.z),
            relative_alt_mm: mm(p_w.z),
        }
    }

    /// A point in W -> latitude, longitude in degrees.
    pub fn lat_lon_deg(&self, p_w: &Vec3) -> (f64, f64) {
        let ned = frames::ned_from_world(p_w);
        let (north, east) = (ned.x, ned.y);
        let lat = self.lat_deg + (north / EARTH_RADIUS_M).to_degrees();
        let lon =
            self.lon_deg + (east / (EARTH_RADIUS_M * self.lat_deg.to_radians().cos())).to_degrees();
        (lat, lon)
    }

    /// Latitude/longitude in degrees and a height above home (m) -> a point in W.
    /// `None` for non-finite input.
    pub fn to_world(&self, lat_deg: f64, lon_deg: f64, height_above_home_m: f64) -> Option<Vec3> {
        if !(lat_deg.is_finite() && lon_deg.is_finite() && height_above_home_m.is_finite()) {
            return None;
        }
        let north = (lat_deg - self.lat_deg).to_radians() * EARTH_RADIUS_M;
        let east = (lon_deg - self.lon_deg).to_radians()
            * EARTH_RADIUS_M
            * self.lat_deg.to_radians().cos();
        Some(frames::world_from_ned(&Vec3::new(
            north,
            east,
            -height_above_home_m,
        )))
    }

    /// degE7 integers -> degrees.
    pub fn deg_from_e7(x: i32) -> f64 {
        x as f64 * 1e-7
    }

    /// degrees -> degE7 integers, saturating.
    pub fn e7_from_deg(x: f64) -> i32 {
        sat_i32(x * 1e7)
    }
}

/// Converts a MAVLink float triple to a W vector only when all three are finite.
pub fn finite3(v: [f32; 3]) -> Option<[f32; 3]> {
    v.iter().all(|x| x.is_finite()).then_some(v)
}

/// A 3-vector of f64 from MAVLink f32s (no frame change), for body-rate setpoints.
pub fn vec_from_f32(v: [f32; 3]) -> Vector3<f64> {
    Vector3::new(v[0] as f64, v[1] as f64, v[2] as f64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn north_west_up_map_to_ned() {
        assert_eq!(ned_from_world(&Vec3::new(10.0, 0.0, 0.0)), [10.0, 0.0, 0.0]);
        assert_eq!(
            ned_from_world(&Vec3::new(0.0, 10.0, 0.0)),
            [0.0, -10.0, 0.0]
        );
        // a climb is a negative NED vz
        assert_eq!(ned_from_world(&Vec3::new(0.0, 0.0, 2.0))[2], -2.0);
    }

    #[test]
    fn heading_toward_west_is_270_degrees() {
        let q = UnitQuaternion::from_euler_angles(0.0, 0.0, std::f64::consts::FRAC_PI_2);
        assert_eq!(heading_cdeg(&q), 27000);
        let (_, _, yaw) = euler_ned(&q);
        assert!((yaw as f64 + std::f64::consts::FRAC_PI_2).abs() < 1e-6);
        assert_eq!(heading_cdeg(&UnitQuaternion::identity()), 0);
    }

    #[test]
    fn roll_keeps_its_sign_pitch_and_yaw_flip() {
        // M R_x(a) M = R_x(a): a roll about the forward axis keeps its sign (right side down).
        let q = UnitQuaternion::from_euler_angles(10f64.to_radians(), 0.0, 0.0);
        let (roll, pitch, _) = euler_ned(&q);
        assert!(
            (roll as f64 - 10f64.to_radians()).abs() < 1e-6,
            "roll {roll}"
        );
        assert!(pitch.abs() < 1e-6);
        let q = UnitQuaternion::from_euler_angles(0.0, 10f64.to_radians(), 0.0);
        let (_, pitch, _) = euler_ned(&q);
        assert!(
            (pitch as f64 + 10f64.to_radians()).abs() < 1e-6,
            "pitch {pitch}"
        );
    }

    #[test]
    fn scaled_units() {
        assert_eq!(hj(12_345.0), 123);
        assert_eq!(ca(12.345), 1235);
        assert_eq!(mm(1.2345), 1235);
        assert_eq!(cm_s(-0.5), -50);
        assert_eq!(cm_u16(-1.0), 0);
        assert_eq!(mah(3.6), 1);
        assert_eq!(mm(f64::NAN), 0);
    }

    #[test]
    fn home_is_the_origin_and_north_raises_latitude() {
        let g = GeoFrame {
            lat_deg: 47.397742,
            lon_deg: 8.545594,
            alt_amsl_m: 488.0,
        };
        let h = g.to_global(&Vec3::zeros());
        assert_eq!(
            (h.lat_e7, h.lon_e7, h.alt_mm, h.relative_alt_mm),
            (473977420, 85455940, 488000, 0)
        );
        let n = g.to_global(&Vec3::new(100.0, 0.0, 5.0));
        assert!(n.lat_e7 > h.lat_e7 && n.lon_e7 == h.lon_e7 && n.relative_alt_mm == 5000);
        let w = g.to_global(&Vec3::new(0.0, 100.0, 0.0));
        assert!(w.lon_e7 < h.lon_e7, "west lowers longitude");
    }

    proptest! {
        #[test]
        fn vector_round_trip(x in -1e3f64..1e3, y in -1e3f64..1e3, z in -1e3f64..1e3) {
            let v = Vec3::new(x, y, z);
            let back = world_from_ned(ned_from_world(&v));
            prop_assert!((back - v).norm() < 1e-3 * (1.0 + v.norm()));
            let back_b = body_from_frd(frd_from_body(&v));
            prop_assert!((back_b - v).norm() < 1e-3 * (1.0 + v.norm()));
        }

        #[test]
        fn attitude_round_trip(r in -3.1f64..3.1, p in -1.5f64..1.5, y in -3.1f64..3.1) {
            let q = UnitQuaternion::from_euler_angles(r, p, y);
            let back = q_wb_from_ned_frd(quat_ned_frd(&q)).unwrap();
            prop_assert!(back.angle_to(&q) < 1e-5);
            let (rn, pn, yn) = euler_ned(&q);
            let again = q_wb_from_euler_ned(rn as f64, pn as f64, yn as f64);
            prop_assert!(again.angle_to(&q) < 1e-5);
        }

        #[test]
        fn yaw_round_trip(y in -10.0f64..10.0) {
            prop_assert!(wrap_pi(yaw_world_from_ned(yaw_ned_from_world(y)) - y).abs() < 1e-9);
        }

        #[test]
        fn geo_round_trip(x in -5e3f64..5e3, y in -5e3f64..5e3, z in -100f64..1e3) {
            let g = GeoFrame { lat_deg: 47.4, lon_deg: 8.5, alt_amsl_m: 488.0 };
            let (lat, lon) = g.lat_lon_deg(&Vec3::new(x, y, z));
            let back = g.to_world(lat, lon, z).unwrap();
            prop_assert!((back - Vec3::new(x, y, z)).norm() < 1e-6);
        }
    }
}
