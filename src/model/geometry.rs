//! Vehicle geometry (eq. 2.1-2.2) and the per-rotor wrench (eq. 2.4-2.7).

use super::{Mat3, Vec3};
use crate::config::VehicleConfig;

/// Geometry and rotor coefficients of an n-rotor vehicle with rotors tiltable about their arms.
#[derive(Clone, Debug, PartialEq)]
pub struct Geometry {
    /// Arm angle of rotor i about body z, rad: (i-1) 2 pi / n (eq. 2.1) unless the vehicle file
    /// gives `arm_angles_deg`.
    pub arm_angle_rad: Vec<f64>,
    /// (sin, cos) of each arm angle, computed once.
    arm_sin_cos: Vec<(f64, f64)>,
    /// Rotor centre O_Pi in the body frame B relative to the CoM, m (eq. 2.2, shifted by the
    /// vehicle's `com_offset_m`).
    pub rotor_pos_b: Vec<Vec3>,
    /// k_Pi, +1 or -1 (eq. 2.5).
    pub spin: Vec<f64>,
    /// c_f, N/(rad/s)^2.
    pub c_f: f64,
    /// c_tau, N m/(rad/s)^2.
    pub c_tau: f64,
    /// Rotor radius r, m.
    pub radius_m: f64,
    /// m, kg.
    pub mass_kg: f64,
    /// Body inertia J (diagonal), kg m^2.
    pub inertia: Mat3,
    pub gravity: f64,
}

impl Geometry {
    pub fn from_config(v: &VehicleConfig) -> Geometry {
        let arm_angle_rad = v.arm_angles_rad.clone();
        let com = Vec3::from(v.com_offset_m);
        let rotor_pos_b = arm_angle_rad
            .iter()
            .map(|b| Vec3::new(v.arm_length_m * b.cos(), v.arm_length_m * b.sin(), 0.0) - com)
            .collect();
        Geometry {
            arm_sin_cos: arm_angle_rad.iter().map(|b| b.sin_cos()).collect(),
            arm_angle_rad,
            rotor_pos_b,
            spin: v.spin_directions.clone(),
            c_f: v.thrust_coefficient,
            c_tau: v.torque_coefficient,
            radius_m: v.rotor_radius_m(),
            mass_kg: v.mass_kg,
            inertia: Mat3::from_diagonal(&Vec3::from(v.inertia_kg_m2)),
            gravity: v.gravity_m_s2,
        }
    }

    pub fn rotor_count(&self) -> usize {
        self.rotor_pos_b.len()
    }

    /// Thrust axis Z_Pi in B: (2.1) R_Pi^B e3 = R_Z(beta_i) R_X(alpha_i) e3.
    pub fn rotor_axis_b(&self, i: usize, alpha: f64) -> Vec3 {
        let (sb, cb) = self.arm_sin_cos[i];
        let (sa, ca) = alpha.sin_cos();
        Vec3::new(sb * sa, -cb * sa, ca)
    }

    /// [`Geometry::rotor_axis_b`] from sin(alpha), cos(alpha).
    pub fn rotor_axis_from_sin_cos(&self, i: usize, sin_alpha: f64, cos_alpha: f64) -> Vec3 {
        let (sb, cb) = self.arm_sin_cos[i];
        Vec3::new(sb * sin_alpha, -cb * sin_alpha, cos_alpha)
    }

    /// The axis and its derivative with one sin/cos evaluation.
    pub fn rotor_axis_and_dalpha_b(&self, i: usize, alpha: f64) -> (Vec3, Vec3) {
        let (sb, cb) = self.arm_sin_cos[i];
        let (sa, ca) = alpha.sin_cos();
        (
            Vec3::new(sb * sa, -cb * sa, ca),
            Vec3::new(sb * ca, -cb * ca, -sa),
        )
    }

    /// d/d alpha_i of [`Geometry::rotor_axis_b`].
    pub fn rotor_axis_b_dalpha(&self, i: usize, alpha: f64) -> Vec3 {
        let (sb, cb) = self.arm_sin_cos[i];
        let (sa, ca) = alpha.sin_cos();
        Vec3::new(sb * ca, -cb * ca, -sa)
    }

    /// Resting (hover) squared speed (4.18): Omega_rest = m g / (n c_f), (rad/s)^2.
    /// The thesis writes c_t; it is the thrust coefficient c_f of eq. 2.4.
    pub fn omega_rest(&self) -> f64 {
        self.mass_kg * self.gravity / (self.rotor_count() as f64 * self.c_f)
    }

    /// Column i of the wrench map (eq. 2.9), for squared speed Omega_i = 1:
    /// force s_i a_i and torque s_i O_i x a_i + k_i c_tau a_i, where s_i = c_f lambda_i is the
    /// thrust per unit Omega (eq. 5.1) and the drag torque is not scaled by lambda (see docs).
    pub fn wrench_column(&self, i: usize, alpha: f64, lambda: f64) -> (Vec3, Vec3) {
        let a = self.rotor_axis_b(i, alpha);
        let s = self.c_f * lambda;
        (
            a * s,
            self.rotor_pos_b[i].cross(&a) * s + a * (self.spin[i] * self.c_tau),
        )
    }

    /// Body wrench of all rotors (eq. 2.6, 2.7 with 5.1): returns (f_b, tau_b).
    /// `omega_sq[i]` is Omega_i = w_i^2, `lambda[i]` the proximity thrust ratio.
    pub fn body_wrench(&self, omega_sq: &[f64], alpha: &[f64], lambda: &[f64]) -> (Vec3, Vec3) {
        self.body_wrench_from_axes(omega_sq, |i| self.rotor_axis_b(i, alpha[i]), lambda)
    }

    /// [`Geometry::body_wrench`] with the rotor axes in B already known.
    pub fn body_wrench_from_axes(
        &self,
        omega_sq: &[f64],
        axis_b: impl Fn(usize) -> Vec3,
        lambda: &[f64],
    ) -> (Vec3, Vec3) {
        let mut f = Vec3::zeros();
        let mut tau = Vec3::zeros();
        // zipped slices: no bounds checks in the plant's innermost loop
        let n = self.rotor_count();
        assert!(
            omega_sq.len() >= n && lambda.len() >= n,
            "one value per rotor"
        );
        let per_rotor = self
            .rotor_pos_b
            .iter()
            .zip(&self.spin)
            .zip(lambda.iter().zip(omega_sq));
        for (i, ((pos, spin), (lambda, w))) in per_rotor.enumerate() {
            let a = axis_b(i);
            let thrust = a * (self.c_f * lambda * w);
            f += thrust;
            tau += pos.cross(&thrust) + a * (spin * self.c_tau * w);
        }
        (f, tau)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::default_config;

    fn thesis() -> Geometry {
        Geometry::from_config(&default_config().unwrap().vehicle)
    }

    #[test]
    fn omega_rest_is_3270_for_table_5_1() {
        // m g / (n c_f) = 2 * 9.81 / (6 * 1e-3) = 3270 (rad/s)^2
        assert!((thesis().omega_rest() - 3270.0).abs() < 1e-9);
    }

    #[test]
    fn rotor_positions_follow_eq_2_2() {
        let g = thesis();
        let p2 = g.rotor_pos_b[1]; // 60 degrees
        assert!((p2 - Vec3::new(0.25, 0.5 * 3f64.sqrt() / 2.0, 0.0)).norm() < 1e-12);
        let p4 = g.rotor_pos_b[3]; // 180 degrees
        assert!((p4 - Vec3::new(-0.5, 0.0, 0.0)).norm() < 1e-12);
    }

    #[test]
    fn tilting_rotor_1_about_body_x_turns_its_thrust_toward_minus_y() {
        // Rotor 1 sits on +x; R_X(alpha) e3 = (0, -sin a, cos a).
        let g = thesis();
        let a = g.rotor_axis_b(0, 0.3);
        assert!((a - Vec3::new(0.0, -(0.3f64).sin(), (0.3f64).cos())).norm() < 1e-12);
    }

    #[test]
    fn axis_derivative_matches_finite_difference() {
        let g = thesis();
        for i in 0..6 {
            let h = 1e-6;
            let fd = (g.rotor_axis_b(i, 0.2 + h) - g.rotor_axis_b(i, 0.2 - h)) / (2.0 * h);
            assert!((fd - g.rotor_axis_b_dalpha(i, 0.2)).norm() < 1e-8);
        }
    }

    #[test]
    fn hover_wrench_balances_weight_with_no_torque() {
        let g = thesis();
        let w = [g.omega_rest(); 6];
        let (f, tau) = g.body_wrench(&w, &[0.0; 6], &[1.0; 6]);
        assert!((f - Vec3::new(0.0, 0.0, 2.0 * 9.81)).norm() < 1e-9);
        assert!(tau.norm() < 1e-12);
    }
}
