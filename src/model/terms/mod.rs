//! Terms beyond the thesis model of eq. 2.4-2.7 (with lambda of eq. 5.1): extra thrust ratios
//! per rotor (other ground-effect laws, a ceiling, a damaged rotor, battery sag), additive body
//! wrenches (rotor drag, body drag, axial inflow), a thrust curve that is not quadratic, a thrust
//! line leaning against body z, and actuator dynamics. Each is a small pure
//! function with a hand-checked unit test.
//!
//! The same functions serve three users: the plant (truth, `physics`) with the parameters of
//! `[plant.unmodelled]`, the controller's model with those of `[model]`, and `ident`, which
//! evaluates them with unit or trial parameters as regressors.

pub mod actuator;
pub mod aero;
pub mod drag;
pub mod ground;
pub mod thrust;

pub use aero::AeroTerms;

use super::{Geometry, Mat3, Vec3};

/// A body-frame wrench: force f_b (N) and torque tau_b about the CoM (N m), both in B.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Wrench {
    pub force_b: Vec3,
    pub torque_b: Vec3,
}

impl std::ops::Add for Wrench {
    type Output = Wrench;
    fn add(self, o: Wrench) -> Wrench {
        Wrench {
            force_b: self.force_b + o.force_b,
            torque_b: self.torque_b + o.torque_b,
        }
    }
}

impl std::ops::AddAssign for Wrench {
    fn add_assign(&mut self, o: Wrench) {
        self.force_b += o.force_b;
        self.torque_b += o.torque_b;
    }
}

impl std::ops::Mul<f64> for Wrench {
    type Output = Wrench;
    fn mul(self, k: f64) -> Wrench {
        Wrench {
            force_b: self.force_b * k,
            torque_b: self.torque_b * k,
        }
    }
}

/// Everything a term may depend on at one instant, for a vehicle with any number of rotors.
#[derive(Clone, Copy, Debug)]
pub struct TermContext<'a> {
    pub geom: &'a Geometry,
    /// R_B^W.
    pub r_wb: &'a Mat3,
    /// Velocity of the CoM relative to the air, in B, m/s (ground velocity minus wind).
    pub v_air_b: Vec3,
    /// Angular velocity of B, in B, rad/s.
    pub omega_b: Vec3,
    /// Squared rotor speeds Omega_i, (rad/s)^2 (the speeds that act, after actuator dynamics).
    pub omega_sq: &'a [f64],
    /// Rotor axes a_i in B (after actuator dynamics).
    pub axes_b: &'a [Vec3],
    /// The thesis' proximity ratio lambda_i (1 when it is off).
    pub lambda: &'a [f64],
    /// Height of each hub above the surface below it, m (infinite when nothing is below).
    pub height_below_m: &'a [f64],
    /// Height of each hub in W, m (for a ceiling).
    pub hub_z_w: &'a [f64],
}

impl TermContext<'_> {
    /// Air velocity at hub i in B: v_air + omega x O_Pi, m/s.
    pub fn hub_air_velocity_b(&self, i: usize) -> Vec3 {
        self.v_air_b + self.omega_b.cross(&self.geom.rotor_pos_b[i])
    }

    /// The wrench of a force `f_b` acting at hub i.
    pub fn at_hub(&self, i: usize, f_b: Vec3) -> Wrench {
        Wrench {
            force_b: f_b,
            torque_b: self.geom.rotor_pos_b[i].cross(&f_b),
        }
    }

    /// Thrust wrench of rotor i per unit change of its thrust ratio: c_f lambda_i Omega_i along
    /// a_i at hub i (eq. 2.6-2.7; the drag torque c_tau is not scaled, as in eq. 5.1).
    pub fn unit_thrust_wrench(&self, i: usize) -> Wrench {
        let thrust = self.geom.c_f * self.lambda[i] * self.omega_sq[i].max(0.0);
        self.at_hub(i, self.axes_b[i] * thrust)
    }
}
