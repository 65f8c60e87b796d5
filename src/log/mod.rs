//! The tiltsim flight log (CSV, version 1; `../shared/flight-log.md`): one row per sample,
//! W/B frames and SI units.

pub mod reader;
mod writer;

pub use reader::{FlightLog, LogError};
pub use writer::FlightLogWriter;
