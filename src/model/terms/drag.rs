//! Velocity-dependent aerodynamic forces: rotor drag (blade flapping / induced drag, linear in
//! the in-plane air speed and the rotor speed), parasitic body drag (quadratic), and the thrust
//! loss of a rotor climbing into its own inflow.

use crate::model::Vec3;

/// Rotor drag of one rotor, N, in B: f = -k w (I - a a^T) v, with w the rotor speed (rad/s), a
/// the unit rotor axis and v the air velocity at the hub (m/s), both in B (Faessler et al. 2018,
/// Kai et al. 2017: linear in the velocity perpendicular to the axis).
pub fn rotor_drag_force(k: f64, omega: f64, axis_b: &Vec3, v_air_hub_b: &Vec3) -> Vec3 {
    let in_plane = v_air_hub_b - axis_b * axis_b.dot(v_air_hub_b);
    in_plane * (-k * omega)
}

/// Parasitic body drag, N, in B: f = -c |v| v for the air velocity v of the CoM (m/s).
pub fn body_drag_force(c: f64, v_air_b: &Vec3) -> Vec3 {
    v_air_b * (-c * v_air_b.norm())
}

/// Change of the thrust of one rotor from axial inflow, N (along its axis):
/// dT = -k w (a . v) (momentum / blade-element theory linearised about hover: climbing into the
/// rotor's inflow, a . v > 0, lowers the blade angle of attack and the thrust).
pub fn inflow_thrust_change(k: f64, omega: f64, axis_b: &Vec3, v_air_hub_b: &Vec3) -> f64 {
    -k * omega * axis_b.dot(v_air_hub_b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotor_drag_opposes_the_in_plane_velocity_only() {
        // Upright rotor, w = 50 rad/s, k = 0.002, v = (3, 0, 2): in-plane (3, 0, 0) -> (-0.3, 0, 0)
        let f = rotor_drag_force(0.002, 50.0, &Vec3::z(), &Vec3::new(3.0, 0.0, 2.0));
        assert!((f - Vec3::new(-0.3, 0.0, 0.0)).norm() < 1e-15);
        // a rotor tilted 90 deg about x (axis -y) sees (3, 0, 2) wholly in plane
        let f = rotor_drag_force(0.002, 50.0, &-Vec3::y(), &Vec3::new(3.0, 0.0, 2.0));
        assert!((f - Vec3::new(-0.3, 0.0, -0.2)).norm() < 1e-15);
    }

    #[test]
    fn body_drag_is_quadratic_and_opposes_the_velocity() {
        // |v| = 5 for (3, 4, 0): f = -0.1 * 5 * (3, 4, 0) = (-1.5, -2, 0)
        let f = body_drag_force(0.1, &Vec3::new(3.0, 4.0, 0.0));
        assert!((f - Vec3::new(-1.5, -2.0, 0.0)).norm() < 1e-15);
        assert_eq!(body_drag_force(0.1, &Vec3::zeros()), Vec3::zeros());
    }

    #[test]
    fn climbing_loses_thrust_descending_gains_it() {
        // k = 0.001, w = 60, climbing 2 m/s along the axis: dT = -0.12 N
        assert!(
            (inflow_thrust_change(0.001, 60.0, &Vec3::z(), &Vec3::new(0.0, 0.0, 2.0)) + 0.12).abs()
                < 1e-15
        );
        assert!(inflow_thrust_change(0.001, 60.0, &Vec3::z(), &Vec3::new(5.0, 0.0, -1.0)) > 0.0);
    }
}
