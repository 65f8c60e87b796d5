//! The plant, or "truth": the rigid body of eq. 2.3 driven by rotors whose speeds and tilts are
//! states, with the proximity effect computed per rotor from its own surface, tilt and coverage.
//! The controller never sees this module's state, only a [`crate::msg::StateEstimate`].

pub mod battery;
mod contact;
mod dynamics;
mod plant;
pub mod sensors;
pub mod unmodelled;

pub use dynamics::{Derivative, PlantState};
pub use plant::{Plant, PlantLimits, RotorEnvironment};
