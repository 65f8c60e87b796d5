//! Truth-only effects, each one small formula: what the flight controller and the log do not
//! know. Rotor numbers are 0-based here (rotor 3 of the documents is index 2).

use nalgebra::{Matrix3, Vector3};

/// The set of effects active in one flight. `Default` is "none".
#[derive(Clone, Debug, Default)]
pub struct Effects {
    /// True mass / declared mass.
    pub mass_factor: Option<f64>,
    /// True c_f / declared c_f.
    pub thrust_coefficient_factor: Option<f64>,
    /// (rotor index, thrust factor) of a damaged rotor.
    pub rotor_thrust_factor: Option<(usize, f64)>,
    /// True CoM in the declared body frame, m.
    pub com_offset_m: Option<Vector3<f64>>,
    /// k of the rotor drag -k w_i (I - a a^T) v_air,i, N/(rad/s m/s).
    pub rotor_drag: Option<f64>,
    /// c of the body drag -c |v_air| v_air, N s^2/m^2.
    pub body_drag: Option<f64>,
    /// Mean wind in W, m/s.
    pub wind_w_m_s: Option<Vector3<f64>>,
    /// Cheeseman-Bennett ground law on top of lambda.
    pub cheeseman_bennett: bool,
    /// Ceiling height in W (method of images), m.
    pub ceiling_z_m: Option<f64>,
    /// First-order lag of the rotor speed, s.
    pub motor_lag_s: Option<f64>,
    /// (rotor, time constant s) of a lagging tilt servo.
    pub tilt_lag: Option<(usize, f64)>,
    /// (rotor, bias rad) of a tilt servo.
    pub tilt_bias: Option<(usize, f64)>,
    /// (rotor, rate limit rad/s) of a slow tilt servo.
    pub tilt_rate_limit: Option<(usize, f64)>,
    /// k of the axial-inflow thrust change dT_i = -k w_i (a_i . v_air,i), N/(rad/s m/s).
    pub inflow: Option<f64>,
    /// (rotor, total play width rad) of a tilt servo.
    pub tilt_backlash: Option<(usize, f64)>,
    /// Accelerometer bias in B, m/s^2.
    pub accel_bias_m_s2: Option<Vector3<f64>>,
    /// Translational lift: thrust ratio 1 + k v_inplane^2, k in s^2/m^2.
    pub translational_lift: Option<f64>,
    /// Non-quadratic thrust curve exponent: T = c_f w_h^2 (w / w_h)^p.
    pub thrust_exponent: Option<f64>,
    /// Quadratic per-rotor drag -c |v_i| v_i at each hub, N s^2/m^2.
    pub hub_quadratic_drag: Option<f64>,
    /// Blade flapping moment -k w_i (a_i x v_air,i) at each rotor, N m/(rad/s m/s).
    pub blade_flapping: Option<f64>,
    /// Rotational air damping -K w_B of the whole airframe, N m s/rad.
    pub rate_damping: Option<f64>,
    /// Every thrust line turned by (toward +x, toward +y) rad against the body axes (a frame
    /// bent, or the pose's body frame set off the thrust axis).
    pub thrust_line_lean_rad: Option<(f64, f64)>,
}

/// Cheeseman and Bennett (1955): T_IGE / T_OGE = 1 / (1 - (r / 4h)^2); h clamped at r / 2
/// (ratio 4/3) to stay away from the pole at h = r / 4.
pub fn cheeseman_bennett(r_m: f64, h_m: f64) -> f64 {
    let h = h_m.max(r_m / 2.0);
    let q = r_m / (4.0 * h);
    1.0 / (1.0 - q * q)
}

/// Rotor drag (Kai et al. 2017, Faessler et al. 2018): F = -k w (I - a a^T) v_air at the hub.
pub fn rotor_drag_force(
    k: f64,
    rotor_speed_rad_s: f64,
    axis: &Vector3<f64>,
    v_air: &Vector3<f64>,
) -> Vector3<f64> {
    let p = Matrix3::identity() - axis * axis.transpose();
    -k * rotor_speed_rad_s * (p * v_air)
}

/// Quadratic drag F = -c |v| v.
pub fn quadratic_drag(c: f64, v_air: &Vector3<f64>) -> Vector3<f64> {
    -c * v_air.norm() * v_air
}

/// Blade flapping (Mahony, Kumar and Corke 2012): air moving across a disk tilts it back,
/// away from the air velocity, so a moment -k w (a x v_air) pitches the vehicle against it.
pub fn blade_flapping_moment(
    k: f64,
    rotor_speed_rad_s: f64,
    axis: &Vector3<f64>,
    v_air: &Vector3<f64>,
) -> Vector3<f64> {
    -k * rotor_speed_rad_s * axis.cross(v_air)
}

/// The rotation that leans body z by `toward_x` toward +x, then by `toward_y` toward +y.
pub fn lean_rotation(toward_x_rad: f64, toward_y_rad: f64) -> nalgebra::Rotation3<f64> {
    // about +y, z turns toward +x; about -x, z turns toward +y
    nalgebra::Rotation3::from_axis_angle(&Vector3::x_axis(), -toward_y_rad)
        * nalgebra::Rotation3::from_axis_angle(&Vector3::y_axis(), toward_x_rad)
}

/// Translational lift ratio 1 + k |v_inplane|^2 (v_inplane: air velocity in the disk plane).
pub fn translational_lift_ratio(k: f64, axis: &Vector3<f64>, v_air: &Vector3<f64>) -> f64 {
    let inplane = v_air - axis * axis.dot(v_air);
    1.0 + k * inplane.norm_squared()
}

/// Thrust of a non-quadratic curve, equal to c_f w^2 at the hover speed w_h:
/// T = c_f w_h^2 (w / w_h)^p.
pub fn thrust_power_law(c_f: f64, rotor_speed_rad_s: f64, hover_speed_rad_s: f64, p: f64) -> f64 {
    c_f * hover_speed_rad_s * hover_speed_rad_s * (rotor_speed_rad_s / hover_speed_rad_s).powf(p)
}

/// First-order lag x' = (u - x) / tau, one exact step of a held input over dt.
pub fn first_order_step(x: f64, u: f64, tau_s: f64, dt_s: f64) -> f64 {
    u + (x - u) * (-dt_s / tau_s).exp()
}

/// A servo that moves toward its command at no more than `rate` (rad/s).
pub fn rate_limited_step(y: f64, u: f64, rate_rad_s: f64, dt_s: f64) -> f64 {
    let step = rate_rad_s * dt_s;
    y + (u - y).clamp(-step, step)
}

/// Momentum theory for a rotor moving along its axis at v_a: the inflow grows, the thrust
/// falls, to first order dT = -k w v_a (and rises when the air comes up through the disk).
pub fn inflow_thrust_change(
    k: f64,
    rotor_speed_rad_s: f64,
    axis: &Vector3<f64>,
    v_air: &Vector3<f64>,
) -> f64 {
    -k * rotor_speed_rad_s * axis.dot(v_air)
}

/// Backlash (play) of total width w: the output moves only when the input pushes it,
/// y = clamp(y, u - w/2, u + w/2).
pub fn backlash_step(y: f64, u: f64, width_rad: f64) -> f64 {
    y.clamp(u - width_rad / 2.0, u + width_rad / 2.0)
}
