//! x_dot = f(x, u): Newton-Euler rigid body (eq. 2.3) plus first-order actuator states.

use nalgebra::{Quaternion, UnitQuaternion};

use crate::model::{Mat3, N, Rotors, Vec3};

/// The full plant state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantState {
    /// Position of the CoM in W, m.
    pub p_w: Vec3,
    /// Velocity in W, m/s.
    pub v_w: Vec3,
    /// Attitude R_B^W as a unit quaternion.
    pub q_wb: UnitQuaternion<f64>,
    /// Angular velocity of B in B, rad/s.
    pub omega_b: Vec3,
    /// Squared rotor speeds Omega_i = w_i^2, (rad/s)^2.
    pub omega_sq: Rotors,
    /// Tilt angles alpha_i about the arm axes, rad.
    pub alpha: Rotors,
    /// Feet resting on a surface.
    pub landed: bool,
}

impl PlantState {
    /// Every component finite. Folded without short-circuit so that the check, made after
    /// every step, compiles to straight-line code instead of 26 data-dependent branches.
    pub fn is_finite(&self) -> bool {
        fn all(xs: &[f64]) -> bool {
            xs.iter().fold(true, |ok, x| ok & x.is_finite())
        }
        all(self.p_w.as_slice())
            & all(self.v_w.as_slice())
            & all(self.q_wb.coords.as_slice())
            & all(self.omega_b.as_slice())
            & all(&self.omega_sq)
            & all(&self.alpha)
    }
}

/// Time derivative of [`PlantState`] (the flags excluded).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Derivative {
    pub p_dot: Vec3,
    pub v_dot: Vec3,
    pub q_dot: Quaternion<f64>,
    pub omega_dot: Vec3,
    pub omega_sq_dot: Rotors,
    pub alpha_dot: Rotors,
}

/// Mass properties of the rigid body.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RigidBody {
    /// m, kg.
    pub mass: f64,
    /// g, m/s^2.
    pub gravity: f64,
    /// J in B, kg m^2, and its inverse.
    pub inertia: Mat3,
    pub inertia_inv: Mat3,
}

/// (2.3) m p_ddot = -m g e3 + R f_b; J omega_dot = -omega x J omega + tau_b; q_dot = q (0, omega)/2.
/// Returns (v_dot, q_dot, omega_dot) for the body wrench (f_b, tau_b).
pub fn rigid_body_derivative(
    s: &PlantState,
    r_wb: &Mat3,
    force_b: &Vec3,
    torque_b: &Vec3,
    body: &RigidBody,
) -> (Vec3, Quaternion<f64>, Vec3) {
    let v_dot = r_wb * force_b / body.mass - Vec3::new(0.0, 0.0, body.gravity);
    let w = s.omega_b;
    let q_dot = s.q_wb.quaternion() * Quaternion::new(0.0, w.x, w.y, w.z) * 0.5;
    let omega_dot = body.inertia_inv * (torque_b - w.cross(&(body.inertia * w)));
    (v_dot, q_dot, omega_dot)
}

/// s + k * d (one RK4 stage), without renormalising the quaternion.
// Inlined, like rk4_combine: the 200-byte state went through memcpy on every RK4 stage.
#[inline(always)]
pub fn advance(s: &PlantState, d: &Derivative, k: f64) -> PlantState {
    let q = s.q_wb.quaternion() + d.q_dot * k;
    let mut out = *s;
    out.p_w += d.p_dot * k;
    out.v_w += d.v_dot * k;
    out.q_wb = UnitQuaternion::new_unchecked(q);
    out.omega_b += d.omega_dot * k;
    for i in 0..N {
        out.omega_sq[i] += d.omega_sq_dot[i] * k;
        out.alpha[i] += d.alpha_dot[i] * k;
    }
    out
}

/// The RK4 combination (k1 + 2 k2 + 2 k3 + k4) / 6.
#[inline(always)]
pub fn rk4_combine(k: [&Derivative; 4]) -> Derivative {
    let c =
        |f: &dyn Fn(&Derivative) -> Vec3| (f(k[0]) + f(k[1]) * 2.0 + f(k[2]) * 2.0 + f(k[3])) / 6.0;
    let q_dot = (k[0].q_dot + k[1].q_dot * 2.0 + k[2].q_dot * 2.0 + k[3].q_dot) / 6.0;
    let mut omega_sq_dot = [0.0; N];
    let mut alpha_dot = [0.0; N];
    for i in 0..N {
        omega_sq_dot[i] = (k[0].omega_sq_dot[i]
            + 2.0 * k[1].omega_sq_dot[i]
            + 2.0 * k[2].omega_sq_dot[i]
            + k[3].omega_sq_dot[i])
            / 6.0;
        alpha_dot[i] = (k[0].alpha_dot[i]
            + 2.0 * k[1].alpha_dot[i]
            + 2.0 * k[2].alpha_dot[i]
            + k[3].alpha_dot[i])
            / 6.0;
    }
    Derivative {
        p_dot: c(&|d| d.p_dot),
        v_dot: c(&|d| d.v_dot),
        q_dot,
        omega_dot: c(&|d| d.omega_dot),
        omega_sq_dot,
        alpha_dot,
    }
}
