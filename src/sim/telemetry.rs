//! A snapshot of everything a ground station, a log or a test may want to read after a tick.

use crate::control::ControllerDiagnostics;
use crate::model::{Rotors, Vec3};
use crate::msg::Reference;
use crate::time::SimTime;

use super::Phase;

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
    pub rotor_surface: [Option<usize>; crate::model::N],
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
