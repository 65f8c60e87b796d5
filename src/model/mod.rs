//! The nominal vehicle model: geometry, the wrench and jerk-level allocation matrices, the
//! proximity law, the energy cost and power. Everything here is pure: no state, no I/O.
//! Both the plant (`physics`) and the controller (`control`) build on it, so the geometry and the
//! allocation have one source of truth.

pub mod allocation;
pub mod cost;
pub mod energy;
pub mod failure;
pub mod geometry;
pub mod proximity;
pub mod terms;

pub use geometry::Geometry;

/// Number of rotors of the simulated vehicle (the thesis hexarotor). The model functions take
/// slices and work for any n (the identification tool uses them on quadrotors too); the plant
/// and the controller use fixed-size matrices for speed.
pub const N: usize = 6;

/// Per-rotor values of the simulated vehicle.
pub type Rotors = [f64; N];

pub type Vec3 = nalgebra::Vector3<f64>;
pub type Mat3 = nalgebra::Matrix3<f64>;
