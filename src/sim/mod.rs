//! Composition and time: the only place that owns both the plant and the controller.
//! [`SimVehicle`] steps them in a fixed order at integer-nanosecond ticks, with no I/O;
//! [`scenario`] flies the thesis flights and measures them.

pub mod fault;
pub mod report;
pub mod scenario;
pub mod sweep;
pub use crate::msg::{Phase, Telemetry};
pub use crate::vehicle::{SimError, SimVehicle};
