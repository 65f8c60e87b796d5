//! Plain data passed between the stages of one simulation tick (plant -> estimate -> controller
//! -> actuator command -> plant). All quantities in the thesis frames: W (x North, y West, z Up)
//! and B (x Forward, y Left, z Up); SI units.

use crate::model::{Mat3, Rotors, Vec3};

/// What the controller knows about the vehicle: a (v1: perfect) state estimate plus the measured
/// actuator state (rotor speeds from the ESCs, tilts from the servo encoders).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StateEstimate {
    /// Position of the CoM in W, m.
    pub p_w: Vec3,
    /// Velocity in W, m/s.
    pub v_w: Vec3,
    /// Acceleration in W, m/s^2 (from the accelerometer: R f_b - g e3).
    pub a_w: Vec3,
    /// R_B^W, body to world.
    pub r_wb: Mat3,
    /// Angular velocity of B in B, rad/s.
    pub omega_b: Vec3,
    /// Angular acceleration of B in B, rad/s^2.
    pub omega_dot_b: Vec3,
    /// Squared rotor speeds Omega_i, (rad/s)^2.
    pub omega_sq: Rotors,
    /// Tilt angles alpha_i, rad.
    pub alpha: Rotors,
    /// True when the feet rest on a surface.
    pub landed: bool,
}

/// Which actuators are known to be broken (from ESC and servo telemetry). The controller
/// allocates around them.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ActuatorHealth {
    /// The motor of rotor i has stopped.
    pub rotor_failed: [bool; crate::model::N],
    /// The tilt servo of rotor i no longer moves.
    pub tilt_stuck: [bool; crate::model::N],
}

impl ActuatorHealth {
    pub fn all_ok(&self) -> bool {
        !self.rotor_failed.iter().chain(&self.tilt_stuck).any(|x| *x)
    }
}

/// The controller's output (eq. 4.9): rates of the squared rotor speeds and of the tilts.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ActuatorCommand {
    /// dOmega_i/dt, (rad/s)^2/s.
    pub omega_sq_rate: Rotors,
    /// omega_alpha_i = dalpha_i/dt, rad/s.
    pub tilt_rate: Rotors,
}

/// A sample of the desired trajectory, C^3 in position and attitude.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reference {
    /// p_d and its first three derivatives in W.
    pub p: Vec3,
    pub v: Vec3,
    pub a: Vec3,
    pub j: Vec3,
    /// R_d, desired body to world.
    pub r: Mat3,
    /// omega_d = [R_d^T R_d_dot]_vee and its first two derivatives, in the desired frame.
    pub omega: Vec3,
    pub omega_dot: Vec3,
    pub omega_ddot: Vec3,
}

impl Reference {
    /// Hold position `p` with attitude `r`.
    pub fn hold(p: Vec3, r: Mat3) -> Reference {
        Reference {
            p,
            v: Vec3::zeros(),
            a: Vec3::zeros(),
            j: Vec3::zeros(),
            r,
            omega: Vec3::zeros(),
            omega_dot: Vec3::zeros(),
            omega_ddot: Vec3::zeros(),
        }
    }
}
