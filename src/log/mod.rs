//! The tiltsim flight log (CSV, version 1; `../shared/flight-log.md`): one row per sample,
//! W/B frames and SI units. PX4 ULog files are read into the same [`FlightLog`] by [`ulog`].

pub mod live;
pub mod mcap;
pub mod reader;
pub mod ulog;
mod ulog_rows;
mod ulog_series;
mod ulog_vehicle;
mod writer;

pub use reader::{FlightLog, LogError};

/// Metadata key of a log whose horizontal position and velocity are not known in some rows
/// (set to 0 there): a data-quality note, not an effect. Identification then leaves out every
/// candidate that needs the horizontal motion.
pub const HORIZONTAL_MOTION_KEY: &str = "horizontal_motion";
pub use ulog::{UlogError, UlogInfo, read_ulog};
pub use writer::FlightLogWriter;
