//! Hostile input to every file parser: random bytes and random-but-plausible TOML give an error
//! or a value, never a panic.

use proptest::prelude::*;
use tiltsim::config::from_sources;
use tiltsim::sim::scenario::Mission;
use tiltsim::sim::sweep::Sweep;

/// Lines that look like the real files, with random keys, values and sections.
fn tomlish() -> impl Strategy<Value = String> {
    let key = prop::sample::select(vec![
        "mass_kg",
        "rotor_count",
        "spin_directions",
        "k_p1",
        "setup",
        "physics_rate_hz",
        "center_m",
        "size_m",
        "name",
        "flights",
        "seeds",
        "values",
        "key",
        "start_m",
        "duration_s",
        "tilt_min_rad",
        "k1",
        "bogus",
    ]);
    let value = prop::sample::select(vec![
        "0",
        "-1",
        "1e308",
        "-1e308",
        "nan",
        "inf",
        "6",
        "2.0",
        "\"x\"",
        "[1, 2]",
        "[]",
        "[1, -1, 1, -1, 1, -1]",
        "true",
        "{ a = 1 }",
        "[[1]]",
        "\"extended-control\"",
        "1000",
        "7",
        "[0.0, 0.0]",
        "[1e300, 1e300, 1e300]",
    ]);
    let section = prop::sample::select(vec![
        "[vehicle]",
        "[vehicle.limits]",
        "[vehicle.proximity]",
        "[controller]",
        "[world]",
        "[[world.surface]]",
        "[sim]",
        "[mission]",
        "[[mission.waypoint]]",
        "[sweep]",
        "[[sweep.parameter]]",
        "[x]",
    ]);
    prop::collection::vec(
        prop_oneof![
            section.prop_map(|s| s.to_string()),
            (key, value).prop_map(|(k, v)| format!("{k} = {v}"))
        ],
        0..30,
    )
    .prop_map(|lines| lines.join("\n"))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(500))]

    #[test]
    fn config_parser_never_panics(text in tomlish(), bytes in prop::collection::vec(any::<u8>(), 0..200)) {
        let _ = from_sources(&[("fuzz.toml", text.as_str())]);
        let _ = from_sources(&[("fuzz.toml", String::from_utf8_lossy(&bytes).as_ref())]);
    }

    #[test]
    fn mission_and_sweep_parsers_never_panic(text in tomlish()) {
        let _ = Mission::parse("fuzz.toml", &text);
        let _ = Sweep::parse("fuzz.toml", &text);
    }

    /// Whatever the configuration parser accepts is usable: a vehicle builds and steps finitely
    /// or is refused with an error.
    #[test]
    fn accepted_configs_build_a_vehicle(text in tomlish()) {
        if let Ok(c) = from_sources(&[("fuzz.toml", text.as_str())]) {
            let pose = tiltsim::control::Pose::level(tiltsim::model::Vec3::new(0.0, 0.0, 5.0), 0.0);
            if let Ok(mut v) = tiltsim::sim::SimVehicle::hovering(&c, pose) {
                for _ in 0..20 {
                    v.step();
                }
                prop_assert!(v.telemetry().p_w.iter().all(|x| x.is_finite()));
            }
        }
    }
}
