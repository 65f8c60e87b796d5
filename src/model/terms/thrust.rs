//! Two departures of the rotor thrust from the thesis' T_i = c_f lambda_i Omega_i along a_i
//! (eq. 2.6): a thrust curve that is not quadratic in the rotor speed, and a thrust line that
//! leans against the body z axis.

use crate::model::Vec3;

/// ln(w / w_h): the thrust curve's regressor. T = c_f w_h^2 (w / w_h)^p is c_f w^2 times
/// exp((p - 2) ln(w / w_h)), so to first order in p - 2 the change is (p - 2) ln(w / w_h) T.
pub fn thrust_curve_log_ratio(rotor_speed_rad_s: f64, hover_speed_rad_s: f64) -> f64 {
    (rotor_speed_rad_s.max(1e-9) / hover_speed_rad_s.max(1e-9)).ln()
}

/// Thrust of the curve T = c_f w_h^2 (w / w_h)^p over the quadratic c_f w^2: (w / w_h)^(p - 2).
/// Equal to 1 at the hover speed w_h (where a quadratic fit of the curve is anchored).
pub fn thrust_curve_ratio(rotor_speed_rad_s: f64, hover_speed_rad_s: f64, exponent: f64) -> f64 {
    ((exponent - 2.0) * thrust_curve_log_ratio(rotor_speed_rad_s, hover_speed_rad_s)).exp()
}

/// Body force of a thrust line leaning by `lean_rad` = [toward +x, toward +y] against body z,
/// for a total thrust T: the horizontal part T (sin l_x, sin l_y, 0) (the z part changes only
/// to second order and is left to the thrust map).
pub fn thrust_axis_lean_force(total_thrust_n: f64, lean_rad: &[f64; 2]) -> Vec3 {
    Vec3::new(lean_rad[0].sin(), lean_rad[1].sin(), 0.0) * total_thrust_n
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quadratic_curve_changes_nothing_and_every_curve_passes_through_hover() {
        assert_eq!(thrust_curve_ratio(600.0, 495.0, 2.0), 1.0);
        assert!((thrust_curve_ratio(495.0, 495.0, 2.3) - 1.0).abs() < 1e-15);
    }

    #[test]
    fn curve_of_exponent_3_is_linear_in_the_speed_ratio() {
        // (w / w_h)^(3 - 2) = 1.2 at w = 1.2 w_h; exponent 1: 1 / 1.2
        assert!((thrust_curve_ratio(1.2 * 500.0, 500.0, 3.0) - 1.2).abs() < 1e-12);
        assert!((thrust_curve_ratio(1.2 * 500.0, 500.0, 1.0) - 1.0 / 1.2).abs() < 1e-12);
        assert!((thrust_curve_log_ratio(500.0 * std::f64::consts::E, 500.0) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn lean_of_30_degrees_toward_x_gives_half_the_thrust_along_x() {
        let f = thrust_axis_lean_force(20.0, &[std::f64::consts::FRAC_PI_6, 0.0]);
        assert!((f - Vec3::new(10.0, 0.0, 0.0)).norm() < 1e-12);
        let g = thrust_axis_lean_force(20.0, &[0.0, -std::f64::consts::FRAC_PI_6]);
        assert!((g - Vec3::new(0.0, -10.0, 0.0)).norm() < 1e-12);
    }
}
