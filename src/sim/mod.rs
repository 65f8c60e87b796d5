//! Composition: [`Runner`] steps a [`SimVehicle`] (plant + controller at integer-nanosecond
//! ticks) with its pilot, fault schedule, battery and log, in one place for every command of
//! the binary; [`scenario`] flies the thesis flights and measures them.

pub mod fault;
pub mod report;
pub mod runner;
pub mod scenario;
pub mod sweep;
pub use crate::msg::{Phase, Telemetry};
pub use crate::vehicle::{SimError, SimVehicle};
pub use runner::{Pilot, Runner, Scripted};
