//! The configuration loader on arbitrary bytes: an error or a valid config, never a panic; a
//! valid config must build a vehicle that steps without panicking.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    if let Ok(c) = tiltsim::config::from_sources(&[("fuzz.toml", text.as_ref())]) {
        let pose = tiltsim::control::Pose::level(tiltsim::model::Vec3::new(0.0, 0.0, 5.0), 0.0);
        if let Ok(mut v) = tiltsim::sim::SimVehicle::hovering(&c, pose) {
            for _ in 0..10 {
                v.step();
            }
        }
    }
});
