//! Mission and sweep files on arbitrary bytes: an error or a value, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let _ = tiltsim::sim::scenario::Mission::parse("fuzz.toml", &text);
    let _ = tiltsim::sim::sweep::Sweep::parse("fuzz.toml", &text);
});
