//! Plain data passed between the stages of one simulation tick (plant -> estimate -> controller
//! -> actuator command -> plant). All quantities in the thesis frames: W (x North, y West, z Up)
//! and B (x Forward, y Left, z Up); SI units. Also the snapshots that leave a tick
//! ([`Telemetry`], [`Sample`]) for the log, the plots and the link: every module above may
//! read them, none below needs to.

use std::fmt;

use crate::model::allocation::Vec6;
use crate::model::{Mat3, N, Rotors, Vec3};
use crate::time::SimTime;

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
    pub rotor_failed: [bool; N],
    /// The tilt servo of rotor i no longer moves.
    pub tilt_stuck: [bool; N],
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

/// What the controller computed in its last step, for logs, telemetry and tests.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControllerDiagnostics {
    /// Omega_rest used by the cost for each rotor, (rad/s)^2.
    pub omega_rest: Rotors,
    /// The controller's own model of lambda_i (1 when it ignores the proximity effect).
    pub lambda_model: Rotors,
    /// H(Omega).
    pub cost: f64,
    /// Position error p_d - p, m.
    pub position_error: Vec3,
    /// Attitude error e_R of eq. 4.12.
    pub attitude_error: Vec3,
    /// False when A lost rank even with damping; the command then only spins the rotors up.
    pub allocation_ok: bool,
    /// The jerk reference [p_dddot_r; omega_ddot_r].
    pub jerk_reference: Vec6,
}

/// What the vehicle is doing with its rotors.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// Rotors stopped or spinning down.
    Disarmed,
    /// Armed on the ground at idle, waiting for a reference that climbs.
    Idle,
    /// Spinning up open-loop towards hover speed before the controller engages.
    SpoolUp,
    /// The thesis controller flies the vehicle.
    Flying,
    /// Stopped because the state became non-finite (a numerical fault).
    Fault,
}

/// One actuator fault. Rotor indices are 0-based here.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Fault {
    /// The motor stops: its speed decays at the motor's limit and stays at zero.
    RotorFailure { rotor: usize },
    /// The tilt servo stops moving, at `angle_rad` or, if `None`, where it is.
    TiltStuck {
        rotor: usize,
        angle_rad: Option<f64>,
    },
}

impl fmt::Display for Fault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Fault::RotorFailure { rotor } => write!(f, "rotor {} failed", rotor + 1),
            Fault::TiltStuck {
                rotor,
                angle_rad: Some(a),
            } => write!(f, "tilt {} stuck at {:.1} deg", rotor + 1, a.to_degrees()),
            Fault::TiltStuck {
                rotor,
                angle_rad: None,
            } => write!(f, "tilt {} stuck", rotor + 1),
        }
    }
}

/// A snapshot of everything a ground station, a log or a test may want to read after a tick.
#[derive(Clone, Debug, PartialEq)]
pub struct Telemetry {
    pub time: SimTime,
    pub phase: Phase,
    /// Position of the CoM in W, m.
    pub p_w: Vec3,
    /// Velocity in W, m/s.
    pub v_w: Vec3,
    /// Acceleration in W, m/s^2.
    pub a_w: Vec3,
    /// Accelerometer reading: specific force in B, m/s^2 (+g on z at rest), with the IMU's bias
    /// and noise when `[plant.unmodelled.imu]` sets them.
    pub specific_force_b: Vec3,
    /// Gyro reading: angular velocity in B, rad/s (the truth plus the IMU's noise).
    pub gyro_b: Vec3,
    /// R_B^W as a unit quaternion.
    pub q_wb: nalgebra::UnitQuaternion<f64>,
    /// Angular velocity in B, rad/s.
    pub omega_b: Vec3,
    /// Rotor speeds w_i, rad/s.
    pub rotor_speed_rad_s: Rotors,
    /// Tilt angles alpha_i, rad.
    pub alpha: Rotors,
    /// Proximity ratio lambda_i acting on each rotor in the plant.
    pub lambda: Rotors,
    /// Height of each rotor centre above the surface below it, m.
    pub rotor_height_m: Rotors,
    /// Index of the surface (not the ground) whose influence each rotor is in: the disk overlaps
    /// it and the rotor is below the cutoff height. Geometric, so the same in every setup.
    pub rotor_surface: [Option<usize>; N],
    /// Vertical distance from the CoM to the surface or ground below, m.
    pub distance_below_m: f64,
    /// Total rotor power (5.12), W.
    pub power_w: f64,
    /// Energy since start (5.13), J, total and per rotor.
    pub energy_j: f64,
    pub energy_per_rotor_j: Rotors,
    /// The reference being tracked.
    pub reference: Reference,
    pub controller: ControllerDiagnostics,
    /// The feet rest on a surface.
    pub landed: bool,
}

/// One log-rate sample kept in memory for plots.
#[derive(Clone, Debug, PartialEq)]
pub struct Sample {
    pub t: f64,
    pub p: Vec3,
    /// ZYX Euler angles (roll, pitch, yaw), rad.
    pub euler: Vec3,
    /// Omega_i = w_i^2, (rad/s)^2 (as in the thesis figures).
    pub omega_sq: [f64; N],
    pub alpha: [f64; N],
    pub energy_j: f64,
    /// At least one rotor is within a surface's influence.
    pub over_surface: bool,
}
