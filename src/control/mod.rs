//! The research controller of chapter 4: jerk-level dynamic output linearisation with the
//! allocation A(alpha, Omega), the null-space energy optimiser, and C^3 trajectories.
//! It sees a [`crate::msg::StateEstimate`] and the nominal model, never the plant.

mod controller;
pub mod feedback;
pub mod model_terms;
pub mod trajectory;

pub use crate::msg::ControllerDiagnostics;
pub use controller::{Controller, attitude_error};
pub use trajectory::{Pose, Segment, Trajectory};
