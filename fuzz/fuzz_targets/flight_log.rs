//! The flight-log reader (CSV, /work/shared/flight-log.md) on arbitrary bytes: a log or an
//! error, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = tiltsim::log::FlightLog::parse("fuzz.csv", data);
});
