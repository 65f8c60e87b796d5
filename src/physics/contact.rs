//! Ground contact: the feet rest on the ground or on a surface top and never pass through it.
//!
//! A projection after each step rather than a stiff spring: when the feet reach the support and
//! the net vertical force pushes down, the vehicle sits still, level, with its yaw kept.

use nalgebra::UnitQuaternion;

use super::PlantState;
use crate::world::World;

/// Distance within which the feet count as touching, m.
const TOUCH_M: f64 = 1e-4;

/// Applies contact to `s` after an integration step. `lift_accel_z` is the vertical acceleration
/// the rotors and gravity would give without contact, m/s^2. Returns true when in contact.
pub fn resolve(s: &mut PlantState, world: &World, gear_height: f64, lift_accel_z: f64) -> bool {
    let feet_z = s.p_w.z - gear_height;
    let support = world.support_height(s.p_w.x, s.p_w.y, feet_z);
    if feet_z > support + TOUCH_M {
        s.landed = false;
        return false;
    }
    s.p_w.z = support + gear_height;
    if s.v_w.z < 0.0 {
        s.v_w.z = 0.0;
    }
    if lift_accel_z <= 0.0 {
        s.v_w = nalgebra::Vector3::zeros();
        s.omega_b = nalgebra::Vector3::zeros();
        let (_, _, yaw) = s.q_wb.euler_angles();
        s.q_wb = UnitQuaternion::from_euler_angles(0.0, 0.0, yaw);
        s.landed = true;
    } else {
        s.landed = false;
    }
    true
}
