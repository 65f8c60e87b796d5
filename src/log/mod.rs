//! The tiltsim flight log (CSV, version 1; `../shared/flight-log.md`): one row per sample,
//! W/B frames and SI units. PX4 ULog files are read into the same [`FlightLog`] by [`ulog`].

pub mod reader;
pub mod ulog;
mod ulog_rows;
mod ulog_series;
mod ulog_vehicle;
mod writer;

pub use reader::{FlightLog, LogError};
pub use ulog::{UlogError, UlogInfo, read_ulog};
pub use writer::FlightLogWriter;
