//! The tiltsim flight log (CSV, version 1; `../shared/flight-log.md`): one row per sample,
//! W/B frames and SI units.

mod writer;

pub use writer::FlightLogWriter;
