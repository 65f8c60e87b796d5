//! The one place where PX4/MAVLink frames meet the thesis frames (f64 core).
//!
//! Inside the crate: World W = x North, y West, z Up; Body B = x Forward, y Left, z Up.
//! PX4 and MAVLink: local NED (x North, y East, z Down) and body FRD (x Forward, y Right,
//! z Down). Both are reached by the same fixed half turn about x, M = diag(1, -1, -1), which is
//! its own inverse:
//!
//! * vectors: v_ned = M v_w, v_frd = M v_b;
//! * rotations: R_ned_frd = M R_wb M; as quaternions q_ned_frd = M q_wb M keeps w and x and
//!   negates y and z (conjugation by the half turn about x);
//! * yaw about the vertical: yaw_ned = -yaw_w (and the same for yaw rates).
//!
//! Every sign flip between the two conventions is written here once: `link::convert` (MAVLink,
//! f32 and scaled integers) and `log::ulog` (PX4 ULog) both call these functions.

use nalgebra::{Quaternion, UnitQuaternion, Vector3};

/// M = diag(1, -1, -1) applied to a vector.
fn half_turn_x(v: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(v.x, -v.y, -v.z)
}

/// A position, velocity or acceleration in NED -> W.
pub fn world_from_ned(v_ned: &Vector3<f64>) -> Vector3<f64> {
    half_turn_x(v_ned)
}

/// A position, velocity or acceleration in W -> NED.
pub fn ned_from_world(v_w: &Vector3<f64>) -> Vector3<f64> {
    half_turn_x(v_w)
}

/// Any body vector (angular velocity, specific force, rotor position) in FRD -> B.
pub fn body_from_frd(v_frd: &Vector3<f64>) -> Vector3<f64> {
    half_turn_x(v_frd)
}

/// Any body vector in B -> FRD.
pub fn frd_from_body(v_b: &Vector3<f64>) -> Vector3<f64> {
    half_turn_x(v_b)
}

/// M q M for a quaternion (w, x, y, z): keeps w and x, negates y and z.
fn conjugate_half_turn_x(q: &Quaternion<f64>) -> Quaternion<f64> {
    Quaternion::new(q.w, q.i, -q.j, -q.k)
}

/// The attitude quaternion of PX4/MAVLink (body FRD to NED, scalar first) -> q_wb (B to W).
/// Not normalised: a raw (interpolated or f32-rounded) quaternion keeps its norm.
pub fn q_wb_from_q_ned_frd(q_ned_frd: &Quaternion<f64>) -> Quaternion<f64> {
    conjugate_half_turn_x(q_ned_frd)
}

/// q_wb (B to W) -> the PX4/MAVLink attitude quaternion (FRD to NED, scalar first).
pub fn q_ned_frd_from_q_wb(q_wb: &Quaternion<f64>) -> Quaternion<f64> {
    conjugate_half_turn_x(q_wb)
}

/// [`q_wb_from_q_ned_frd`] for unit quaternions.
pub fn unit_q_wb_from_ned_frd(q: &UnitQuaternion<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::new_unchecked(q_wb_from_q_ned_frd(q.quaternion()))
}

/// Yaw (or yaw rate) about the NED down axis -> about the W up axis. Not wrapped.
pub fn yaw_world_from_ned(yaw_ned: f64) -> f64 {
    -yaw_ned
}

/// Yaw (or yaw rate) about the W up axis -> about the NED down axis. Not wrapped.
pub fn yaw_ned_from_world(yaw_w: f64) -> f64 {
    -yaw_w
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: &Vector3<f64>, b: &Vector3<f64>) -> bool {
        (a - b).norm() < 1e-12
    }

    #[test]
    fn a_ned_vector_by_hand() {
        // 3 m north, 2 m east, 1 m down = 3 m north, 2 m *not* west (so -2 west), 1 m below.
        let w = world_from_ned(&Vector3::new(3.0, 2.0, 1.0));
        assert!(close(&w, &Vector3::new(3.0, -2.0, -1.0)), "{w}");
        // a climb is a negative NED vz and a positive W vz
        assert_eq!(world_from_ned(&Vector3::new(0.0, 0.0, -1.5)).z, 1.5);
        // gravity-free accelerometer at rest reads -g along FRD z (up is negative down)
        let f_b = body_from_frd(&Vector3::new(0.0, 0.0, -9.81));
        assert!(close(&f_b, &Vector3::new(0.0, 0.0, 9.81)));
        // a rotor front-right in FRD sits front, at negative y (right) in B
        let p = body_from_frd(&Vector3::new(0.1, 0.1, 0.0));
        assert!(close(&p, &Vector3::new(0.1, -0.1, 0.0)));
        // M is its own inverse
        let v = Vector3::new(0.3, -4.0, 7.5);
        assert!(close(&ned_from_world(&world_from_ned(&v)), &v));
        assert!(close(&frd_from_body(&body_from_frd(&v)), &v));
    }

    #[test]
    fn a_ned_quaternion_by_hand() {
        // Heading east in NED: yaw +90 deg about down, q = (cos 45, 0, 0, sin 45).
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let q = q_wb_from_q_ned_frd(&Quaternion::new(h, 0.0, 0.0, h));
        assert_eq!((q.w, q.i, q.j, q.k), (h, 0.0, -0.0, -h));
        let r = UnitQuaternion::from_quaternion(q);
        // body forward points east = -y in W; body left points north = +x in W
        assert!(close(&(r * Vector3::x()), &Vector3::new(0.0, -1.0, 0.0)));
        assert!(close(&(r * Vector3::y()), &Vector3::new(1.0, 0.0, 0.0)));
        assert!(
            (r.euler_angles().2 - yaw_world_from_ned(std::f64::consts::FRAC_PI_2)).abs() < 1e-12
        );
        // a roll of +10 deg (right side down) keeps its sign: R_x commutes with M
        let roll = UnitQuaternion::from_euler_angles(10f64.to_radians(), 0.0, 0.0);
        let back = unit_q_wb_from_ned_frd(&roll);
        assert!((back.euler_angles().0 - 10f64.to_radians()).abs() < 1e-12);
        // consistency with the vector maps: R_wb v_b = M R_ned_frd M v_b
        let q_nf = UnitQuaternion::from_euler_angles(0.2, -0.4, 1.1);
        let q_wb = unit_q_wb_from_ned_frd(&q_nf);
        let v_b = Vector3::new(0.5, -1.0, 2.0);
        let via_ned = world_from_ned(&(q_nf * frd_from_body(&v_b)));
        assert!(close(&(q_wb * v_b), &via_ned));
        let round = q_ned_frd_from_q_wb(&q_wb_from_q_ned_frd(q_nf.quaternion()));
        assert!((round - q_nf.quaternion()).norm() < 1e-15);
    }
}
