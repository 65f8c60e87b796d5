//! The flight controller of the truth flights: PID on position, PID on SO(3) attitude; the
//! hexarotor's desired 6-D wrench is allocated by least squares of the 6 x n thrust map at the
//! commanded tilts (eq. 2.9), the quadrotor's collective thrust and torques by the 4 x 4 mixer.
//! It uses the true state (the effects are what it does not know).

use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, Vector3};

use super::trajectory::{Reference, rotation_zyx};
use super::vehicle::Vehicle;

/// Gains and state of the controller.
pub struct Controller {
    pub kp: f64,
    pub kd: f64,
    pub ki: f64,
    pub kr: f64,
    pub kw: f64,
    /// Share of the commanded horizontal acceleration taken by tilting the body (hexarotor).
    pub attitude_share: f64,
    /// Integral gain on the attitude error (rejects a constant torque, e.g. a CoM offset).
    pub kir: f64,
    pub integral: Vector3<f64>,
    pub attitude_integral: Vector3<f64>,
    pub omega_max_rad_s: f64,
}

/// What the controller commands: rotor speeds, tilts, and the collective thrust setpoint.
pub struct Command {
    pub rotor_speed_rad_s: Vec<f64>,
    pub alpha_rad: Vec<f64>,
    pub collective_thrust_n: f64,
}

/// The state the controller sees (the true state): p, v in W, R = R_B^W, w in B.
pub struct Sensed {
    pub p: Vector3<f64>,
    pub v: Vector3<f64>,
    pub rot: Rotation3<f64>,
    pub w: Vector3<f64>,
}

/// vee(S) of a skew-symmetric matrix.
fn vee(m: &Matrix3<f64>) -> Vector3<f64> {
    Vector3::new(m[(2, 1)], m[(0, 2)], m[(1, 0)])
}

/// Lee et al. 2010 attitude error e_R = vee(R_d^T R - R^T R_d) / 2.
pub fn attitude_error(r: &Rotation3<f64>, r_d: &Rotation3<f64>) -> Vector3<f64> {
    let m = r_d.matrix().transpose() * r.matrix() - r.matrix().transpose() * r_d.matrix();
    vee(&m) * 0.5
}

/// Eq. 2.9: the 6 x n map from Omega to the body wrench at tilts alpha.
pub fn wrench_map(v: &Vehicle, alpha_rad: &[f64]) -> DMatrix<f64> {
    let n = v.rotor_count();
    let mut a = DMatrix::zeros(6, n);
    for i in 0..n {
        let axis = v.rotor_axis_b(i, alpha_rad[i]);
        let f = axis * v.thrust_coefficient;
        let t = v.rotor_pos_b(i).cross(&f) + axis * (v.spin[i] * v.torque_coefficient);
        for k in 0..3 {
            a[(k, i)] = f[k];
            a[(k + 3, i)] = t[k];
        }
    }
    a
}

impl Controller {
    pub fn new(ki: f64, attitude_share: f64, omega_max_rad_s: f64) -> Controller {
        Controller {
            kp: 4.0,
            kd: 4.0,
            ki,
            kr: 100.0,
            kw: 20.0,
            attitude_share,
            kir: 200.0,
            integral: Vector3::zeros(),
            attitude_integral: Vector3::zeros(),
            omega_max_rad_s,
        }
    }

    fn accel_ref(
        &mut self,
        r: &Reference,
        p: &Vector3<f64>,
        v: &Vector3<f64>,
        dt_s: f64,
    ) -> Vector3<f64> {
        let e = r.p - p;
        self.integral += e * dt_s;
        r.a + e * self.kp + (r.v - v) * self.kd + self.integral * self.ki
    }

    /// tau = J (-K_R e_R - K_w w - K_iR int e_R) + w x J w (s^3 + 20 s^2 + 100 s + 200: Hurwitz).
    fn torque(
        &mut self,
        veh: &Vehicle,
        rot: &Rotation3<f64>,
        r_d: &Rotation3<f64>,
        w: &Vector3<f64>,
        dt_s: f64,
    ) -> Vector3<f64> {
        let j = veh.inertia();
        let e = attitude_error(rot, r_d);
        self.attitude_integral += e * dt_s;
        j * (-e * self.kr - w * self.kw - self.attitude_integral * self.kir) + w.cross(&(j * w))
    }

    /// Fully actuated hexarotor: f_d = R^T m (a_ref + g e3), tau_d = J(-K_R e_R - K_w w) + w x J w,
    /// Omega = A(alpha)^+ [f_d; tau_d].
    pub fn hexarotor(&mut self, veh: &Vehicle, r: &Reference, x: &Sensed, dt_s: f64) -> Command {
        let (p, v, rot, w) = (&x.p, &x.v, &x.rot, &x.w);
        let g = veh.gravity_m_s2;
        let a_ref = self.accel_ref(r, p, v, dt_s);
        // Take part of the planned horizontal acceleration by tilting, in the yaw frame.
        let (s, c) = r.yaw_rad.sin_cos();
        let a_fwd = c * a_ref.x + s * a_ref.y;
        let a_left = -s * a_ref.x + c * a_ref.y;
        let pitch = (self.attitude_share * a_fwd / g).atan() + r.swing_rad.1;
        let roll = -(self.attitude_share * a_left / g).atan() + r.swing_rad.0;
        let r_d = rotation_zyx(r.yaw_rad, pitch, roll);
        let f_b = rot.transpose() * ((a_ref + Vector3::z() * g) * veh.mass_kg);
        let tau = self.torque(veh, rot, &r_d, w, dt_s);
        let a = wrench_map(veh, &r.alpha_rad);
        let wrench = DVector::from_vec(vec![f_b.x, f_b.y, f_b.z, tau.x, tau.y, tau.z]);
        let omega_sq = a.svd(true, true).solve(&wrench, 1e-12).expect("svd");
        Command {
            rotor_speed_rad_s: omega_sq
                .iter()
                .map(|o| o.max(4.0).sqrt().min(self.omega_max_rad_s))
                .collect(),
            alpha_rad: r.alpha_rad.clone(),
            collective_thrust_n: f_b.z,
        }
    }

    /// Quadrotor X (Lee et al. 2010): F = m (a_ref + g e3), b3_d = F / |F|, T = F . R e3.
    pub fn quadrotor(&mut self, veh: &Vehicle, r: &Reference, x: &Sensed, dt_s: f64) -> Command {
        let (p, v, rot, w) = (&x.p, &x.v, &x.rot, &x.w);
        let g = veh.gravity_m_s2;
        let f_w = (self.accel_ref(r, p, v, dt_s) + Vector3::z() * g) * veh.mass_kg;
        let b3 = f_w.normalize();
        let xc = Vector3::new(r.yaw_rad.cos(), r.yaw_rad.sin(), 0.0);
        let b2 = b3.cross(&xc).normalize();
        let b1 = b2.cross(&b3);
        let r_d = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[b1, b2, b3]));
        let thrust = f_w.dot(&(rot * Vector3::z()));
        let tau = self.torque(veh, rot, &r_d, w, dt_s);
        let zeros = vec![0.0; veh.rotor_count()];
        let a = wrench_map(veh, &zeros);
        let rows = [2usize, 3, 4, 5];
        let m = DMatrix::from_fn(4, veh.rotor_count(), |k, i| a[(rows[k], i)]);
        let rhs = DVector::from_vec(vec![thrust, tau.x, tau.y, tau.z]);
        let omega_sq = m.lu().solve(&rhs).expect("mixer");
        Command {
            rotor_speed_rad_s: omega_sq
                .iter()
                .map(|o| o.max(100.0).sqrt().min(self.omega_max_rad_s))
                .collect(),
            alpha_rad: zeros,
            collective_thrust_n: thrust,
        }
    }
}
