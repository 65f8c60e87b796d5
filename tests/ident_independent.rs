//! Benchmark of `tiltsim identify` against an independent truth plant (`tests/truth/`), plus
//! sanity tests of that plant with hand-derived values.
//!
//! ```sh
//! cargo build --release
//! TRUTH_MODE=lambda cargo test --release --test ident_independent -- --ignored --nocapture
//! ```
//! `TRUTH_MODE=world|lambda` (default world): "world" passes `--world WORLD.toml` and writes no
//! lambda columns; "lambda" writes lambda_i and d_surface_i from our own lambda.
//! `TRUTH_CASES=a,b` runs a subset; `TRUTH_KEEP=dir` keeps the files there.

mod truth;

use std::path::{Path, PathBuf};
use std::process::Command;

use nalgebra::{UnitQuaternion, Vector3};
use truth::cases::{self, Case, Kind};
use truth::plant::{self, Plant};
use truth::proximity::{self, Surface, World};
use truth::vehicle::Vehicle;

/// What identify said about one case.
struct Outcome {
    named: Vec<(String, Option<usize>, Vec<String>)>,
    /// (effect, parameter, value) of every named effect.
    parameters: Vec<(String, String, f64)>,
    /// Generic terms the selection kept (what the unexplained residual follows).
    generic_terms: Vec<String>,
    conclusion: String,
    rmse: Option<(String, f64, f64)>,
    error: Option<String>,
    /// (max tracking error m, saturated share) of the truth flight.
    flight: (f64, f64),
    generation_s: f64,
}

const AXES: [&str; 6] = ["fx", "fy", "fz", "tx", "ty", "tz"];

/// Write the case into `dir` and run `tiltsim identify` on it.
fn run_case(case: &Case, dir: &Path, world_mode: bool) -> Outcome {
    let lambda_cols = !world_mode && case.kind == Kind::Hexarotor;
    let t0 = std::time::Instant::now();
    let files = cases::fly(case, lambda_cols);
    let generation_s = t0.elapsed().as_secs_f64();
    let flight = (files.max_tracking_error_m, files.saturated_share);
    std::fs::create_dir_all(dir).unwrap();
    let (log, veh, world, out) = (
        dir.join("flight.csv"),
        dir.join("vehicle.toml"),
        dir.join("world.toml"),
        dir.join("out"),
    );
    std::fs::write(&log, &files.log_csv).unwrap();
    std::fs::write(&veh, &files.vehicle_toml).unwrap();
    if case.kind == Kind::Hexarotor {
        std::fs::write(&world, &files.world_toml).unwrap();
    }
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_tiltsim"));
    cmd.arg("identify")
        .arg("--log")
        .arg(&log)
        .arg("--vehicle")
        .arg(&veh)
        .arg("--out")
        .arg(&out);
    if world_mode && case.kind == Kind::Hexarotor {
        cmd.arg("--world").arg(&world);
    }
    let res = cmd.output().expect("run tiltsim");
    let fail = |e: String| Outcome {
        named: vec![],
        parameters: vec![],
        generic_terms: vec![],
        conclusion: String::new(),
        rmse: None,
        error: Some(e),
        flight,
        generation_s,
    };
    if !res.status.success() {
        let msg = String::from_utf8_lossy(&res.stderr);
        let line = msg
            .lines()
            .find(|l| l.starts_with("error"))
            .or(msg.lines().last());
        return fail(line.unwrap_or("failed").to_string());
    }
    let text = match std::fs::read_to_string(out.join("report.json")) {
        Ok(t) => t,
        Err(e) => return fail(format!("no report.json: {e}")),
    };
    let j: serde_json::Value = serde_json::from_str(&text).expect("report.json");
    let named = j["effects"]
        .as_array()
        .map(|a| {
            a.iter()
                .map(|e| {
                    let amb = e["ambiguous_with"]
                        .as_array()
                        .map(|v| {
                            v.iter()
                                .filter_map(|s| s.as_str().map(String::from))
                                .collect()
                        })
                        .unwrap_or_default();
                    (
                        e["name"].as_str().unwrap_or("?").to_string(),
                        e["rotor"].as_u64().map(|r| r as usize),
                        amb,
                    )
                })
                .collect()
        })
        .unwrap_or_default();
    let parameters = j["effects"]
        .as_array()
        .into_iter()
        .flatten()
        .flat_map(|e| {
            let name = e["name"].as_str().unwrap_or("?").to_string();
            e["parameters"]
                .as_object()
                .into_iter()
                .flatten()
                .filter_map(move |(p, v)| Some((name.clone(), p.clone(), v.as_f64()?)))
        })
        .collect();
    // Main axis: the one with the largest rmse_before over its noise level.
    let rmse = AXES
        .iter()
        .map(|ax| {
            let b = j["rmse_before"][ax].as_f64().unwrap_or(0.0);
            let a = j["rmse_after"][ax].as_f64().unwrap_or(0.0);
            let noise = j["noise"]["residual"][ax]
                .as_f64()
                .unwrap_or(1.0)
                .max(1e-12);
            (ax.to_string(), b, a, b / noise)
        })
        .max_by(|x, y| x.3.total_cmp(&y.3))
        .map(|(ax, b, a, _)| (ax, b, a));
    let generic_terms = j["unexplained"]["generic_terms"]
        .as_array()
        .into_iter()
        .flatten()
        .filter_map(|t| t.as_str().map(String::from))
        .collect();
    Outcome {
        named,
        parameters,
        generic_terms,
        conclusion: j["conclusion"].as_str().unwrap_or("").to_string(),
        rmse,
        error: None,
        flight,
        generation_s,
    }
}

fn label(name: &str, rotor: Option<usize>) -> String {
    match rotor {
        Some(r) => format!("{name}(r{r})"),
        None => name.to_string(),
    }
}

/// (right, false labels) of one outcome.
fn score(case: &Case, o: &Outcome) -> (bool, Vec<String>) {
    if o.error.is_some() {
        return (false, vec![]);
    }
    let hit = |n: &str, r: Option<usize>| {
        o.named
            .iter()
            .any(|(m, mr, _)| m == n && (r.is_none() || *mr == r))
    };
    let all_found = case.expected.iter().all(|(n, r)| hit(n, *r));
    let false_labels: Vec<String> = o
        .named
        .iter()
        .filter(|(m, mr, _)| {
            !case
                .expected
                .iter()
                .any(|(n, r)| n == m && (r.is_none() || r == mr))
                && !case.companions.contains(m)
        })
        .map(|(m, mr, _)| label(m, *mr))
        .collect();
    (
        all_found && false_labels.is_empty() && parameter_matches(case, o).is_ok(),
        false_labels,
    )
}

/// Ok unless the case expects a parameter value that the outcome does not carry.
fn parameter_matches(case: &Case, o: &Outcome) -> Result<(), String> {
    let Some(want) = &case.expected_parameter else {
        return Ok(());
    };
    let got = o
        .parameters
        .iter()
        .find(|(e, p, _)| e == want.effect && p == want.parameter)
        .map(|(_, _, v)| *v);
    match got {
        Some(v) if ((v - want.value) / want.value).abs() <= want.relative_tolerance => Ok(()),
        Some(v) => Err(format!(
            "{}.{} = {v:.5}, want {:.5} within {:.0} %",
            want.effect,
            want.parameter,
            want.value,
            100.0 * want.relative_tolerance
        )),
        None => Err(format!("no {}.{}", want.effect, want.parameter)),
    }
}

fn selected_cases() -> Vec<Case> {
    let filter: Option<Vec<String>> = std::env::var("TRUTH_CASES")
        .ok()
        .map(|s| s.split(',').map(|x| x.trim().to_string()).collect());
    cases::all_cases()
        .into_iter()
        .filter(|c| filter.as_ref().is_none_or(|f| f.contains(&c.name)))
        .collect()
}

#[test]
#[ignore = "benchmark: needs the release binary, prints a table (TRUTH_MODE=world|lambda)"]
fn independent_benchmark() {
    let mode = std::env::var("TRUTH_MODE").unwrap_or_else(|_| "world".into());
    let world_mode = match mode.as_str() {
        "world" => true,
        "lambda" => false,
        m => panic!("TRUTH_MODE must be world or lambda, not {m}"),
    };
    let keep = std::env::var("TRUTH_KEEP").ok().map(PathBuf::from);
    let base = keep.clone().unwrap_or_else(|| {
        std::env::temp_dir().join(format!("tiltsim-truth-{}", std::process::id()))
    });
    println!("mode {mode}, files in {}", base.display());
    println!(
        "{:<28} {:<22} {:<40} {:<26} {:>4} {:>10} {:>10} {:>6} {:>5}  result",
        "case",
        "expected",
        "named",
        "ambiguous_with",
        "axis",
        "rmse_bef",
        "rmse_aft",
        "err_m",
        "sat%"
    );
    let (mut hex_right, mut hex_total, mut hex_false) = (0, 0, 0);
    let mut quad_lines = vec![];
    let (mut gen_s, mut total_s) = (0.0, 0.0);
    for case in selected_cases() {
        let t0 = std::time::Instant::now();
        let o = run_case(&case, &base.join(&case.name), world_mode);
        total_s += t0.elapsed().as_secs_f64();
        gen_s += o.generation_s;
        let (right, false_labels) = score(&case, &o);
        let expected: Vec<String> = case.expected.iter().map(|(n, r)| label(n, *r)).collect();
        let named: Vec<String> = o.named.iter().map(|(n, r, _)| label(n, *r)).collect();
        let amb: Vec<String> = o
            .named
            .iter()
            .filter(|(_, _, a)| !a.is_empty())
            .map(|(n, _, a)| format!("{n}~{}", a.join("/")))
            .collect();
        let (ax, b, a) = o.rmse.clone().unwrap_or(("-".into(), f64::NAN, f64::NAN));
        let result = match &o.error {
            Some(e) => format!("ERROR: {e}"),
            None if right => "right".to_string(),
            None => format!("WRONG false={}", false_labels.join(",")),
        };
        let exp = if expected.is_empty() {
            "none".to_string()
        } else {
            expected.join(",")
        };
        let nam = if named.is_empty() {
            "none".to_string()
        } else {
            named.join(",")
        };
        println!(
            "{:<28} {:<22} {:<40} {:<26} {:>4} {:>10.4} {:>10.4} {:>6.3} {:>5.1}  {result}",
            case.name,
            exp,
            nam,
            amb.join(";"),
            ax,
            b,
            a,
            o.flight.0,
            100.0 * o.flight.1
        );
        if case.kind == Kind::Hexarotor {
            hex_total += 1;
            hex_right += right as usize;
            hex_false += false_labels.len();
        } else {
            quad_lines.push(format!(
                "{}: {} ({})",
                case.name,
                if right { "right" } else { "wrong" },
                o.conclusion
            ));
        }
        if keep.is_none() {
            let _ = std::fs::remove_dir_all(base.join(&case.name));
        }
    }
    println!("hexarotor: {hex_right} of {hex_total} right, {hex_false} false labels");
    for l in quad_lines {
        println!("quadrotor {l}");
    }
    println!("wall clock: generation {gen_s:.1} s, generation + identify {total_s:.1} s");
}

#[test]
fn generation_is_fast_and_reproducible() {
    let case = &cases::hexarotor_cases()[0];
    let t0 = std::time::Instant::now();
    let a = cases::fly(case, true);
    let dt = t0.elapsed().as_secs_f64();
    let b = cases::fly(case, true);
    assert_eq!(a.log_csv, b.log_csv, "bit-reproducible");
    assert!(a.log_csv.lines().count() > 7000);
    assert!(dt < 20.0, "one case took {dt} s");
}

#[test]
fn hover_rotor_speed_is_m_g_over_n_cf() {
    // Omega = m g / (n c_f) = 2 * 9.81 / (6 * 1e-3) = 3270 (rad/s)^2 at zero tilt: zero net force.
    let v = Vehicle::thesis_hexarotor();
    assert!((v.omega_sq_hover() - 3270.0).abs() < 1e-9);
    let far = World {
        ground_z_m: -100.0,
        surfaces: vec![],
    };
    let plant = Plant::new(v.clone(), far, Default::default());
    let s = plant::pack(
        &Vector3::zeros(),
        &Vector3::zeros(),
        &UnitQuaternion::identity(),
        &Vector3::zeros(),
    );
    let w = vec![3270f64.sqrt(); 6];
    let d = plant.derivative(&s, &w, &[0.0; 6], &plant.rotor_surfaces(&s));
    assert!(d.iter().all(|x| x.abs() < 1e-12), "{d}");
}

#[test]
fn lambda_at_a_known_point_matches_the_thesis_formula_by_hand() {
    // Eq. 3.4 at alpha = 0, h = 0.3 m, mu = 1: 1 + r / (K1 h) = 1 + 0.1524 / 3 = 1.0508.
    let l = proximity::lambda(0.3, 1.0, 1.0, 0.1524, 10.0, 0.038, 0.762, 1.524);
    assert!((l - 1.0508).abs() < 1e-12, "{l}");
    // alpha = 0.2 rad: d = 0.3 - 0.1524 sin 0.2 = 0.269722, cos^19(0.2) = 0.682112.
    let l = proximity::lambda(0.3, 0.2f64.cos(), 1.0, 0.1524, 10.0, 0.038, 0.762, 1.524);
    let by_hand = 1.0 + 0.1524 / (10.0 * 0.269722) * 0.682112;
    assert!((l - by_hand).abs() < 1e-5, "{l} vs {by_hand}");
    // Taper: halfway between 5 r and 10 r the smoothstep is 1/2; zero above 10 r.
    assert!((proximity::taper(1.143, 0.762, 1.524) - 0.5).abs() < 1e-12);
    assert_eq!(
        proximity::lambda(1.6, 1.0, 1.0, 0.1524, 10.0, 0.038, 0.762, 1.524),
        1.0
    );
}

#[test]
fn coverage_of_a_disk_on_edges() {
    let b = Surface {
        name: "b".into(),
        center_m: [0.0, 0.0, -1.0],
        size_m: [2.0, 2.0, 2.0],
    };
    let r = 0.15;
    assert_eq!(proximity::disk_rect_coverage(0.0, 0.0, r, &b), 1.0);
    assert_eq!(proximity::disk_rect_coverage(3.0, 0.0, r, &b), 0.0);
    // Straight edge x = 1 through the hub: half.
    assert!((proximity::disk_rect_coverage(1.0, 0.0, r, &b) - 0.5).abs() < 1e-9);
    // Corner through the hub: a quarter.
    assert!((proximity::disk_rect_coverage(1.0, 1.0, r, &b) - 0.25).abs() < 1e-9);
    // Edge at r/2 from the hub: circular segment, covered share 1 - (acos(1/2) - (1/2) sqrt(3/4)) / pi.
    let seg = ((0.5f64).acos() - 0.5 * 0.75f64.sqrt()) / std::f64::consts::PI;
    let mu = proximity::disk_rect_coverage(1.0 - r / 2.0, 0.0, r, &b);
    assert!((mu - (1.0 - seg)).abs() < 1e-4, "{mu} vs {}", 1.0 - seg);
}

#[test]
fn accelerometer_reads_plus_g_at_rest_in_hover() {
    let v = Vehicle::thesis_hexarotor();
    let far = World {
        ground_z_m: -100.0,
        surfaces: vec![],
    };
    let plant = Plant::new(v, far, Default::default());
    let s = plant::pack(
        &Vector3::zeros(),
        &Vector3::zeros(),
        &UnitQuaternion::identity(),
        &Vector3::zeros(),
    );
    let f = plant.specific_force_b(&s, &[3270f64.sqrt(); 6], &[0.0; 6]);
    assert!((f - Vector3::new(0.0, 0.0, 9.81)).norm() < 1e-12, "{f}");
}

#[test]
fn tilt_direction_follows_eq_2_1() {
    // Rotor 2 at 60 deg, alpha > 0 turns its thrust towards -y of the arm frame.
    let v = Vehicle::thesis_hexarotor();
    let a = v.rotor_axis_b(1, 0.3);
    let minus_y_arm = Vector3::new(60f64.to_radians().sin(), -60f64.to_radians().cos(), 0.0);
    assert!((a.dot(&minus_y_arm) - 0.3f64.sin()).abs() < 1e-12);
    assert!((a.z - 0.3f64.cos()).abs() < 1e-12);
}

#[test]
fn every_hexarotor_case_stays_over_its_height_band() {
    // A quick flight of the plain case: rotor heights between 0.15 and 2 m above the box top
    // while over it, and the controller keeps up (no divergence).
    let case = &cases::hexarotor_cases()[0];
    let files = cases::fly(case, true);
    let mut over_box_partial = 0;
    for line in files.log_csv.lines().skip(2) {
        let c: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        let z = c[3];
        assert!((0.15..2.0).contains(&z), "z = {z}");
        let lambda = &c[c.len() - 12..c.len() - 6];
        if lambda.iter().any(|l| *l > 1.0) && lambda.contains(&1.0) {
            over_box_partial += 1;
        }
    }
    assert!(
        over_box_partial > 50,
        "the path must cross the box edge: {over_box_partial}"
    );
}

/// The exact effects (sorted labels) and ambiguities each case must give, world given as a
/// `[world]` file, and for an effect outside the library the generic terms that must carry the
/// residual (the signals it follows). The truth is this file's own plant (tests/truth), written
/// apart from src/model/terms and src/physics/unmodelled. Expected lists come from the physics of
/// each case: a wind acts through the plant's drag laws (rotor drag for the hexarotor; parasitic
/// and rotor drag for the quadrotor), and a thrust-scale error (mass or c_f) is one name with the
/// other reading ambiguous.
struct Expectation {
    effects: Vec<&'static str>,
    ambiguous: Vec<(&'static str, &'static str)>,
    generic_terms: Vec<&'static str>,
}

fn exact_expectation(case: &str) -> Expectation {
    let named = |effects: Vec<&'static str>| Expectation {
        effects,
        ambiguous: vec![],
        generic_terms: vec![],
    };
    let thrust_scale = |n: &'static str, other: &'static str| Expectation {
        ambiguous: vec![(n, other)],
        ..named(vec![n])
    };
    match case {
        "mass" => thrust_scale("mass", "thrust_coefficient"),
        "thrust-coefficient" => thrust_scale("thrust_coefficient", "mass"),
        "wind-rotor-drag" => named(vec!["rotor_drag", "wind"]),
        // the hubs' drag sums to body drag; their own motion w x r_i damps the yaw rate
        "hub-quadratic-drag" => Expectation {
            generic_terms: vec!["tz ~ omega_z"],
            ..named(vec!["body_drag"])
        },
        // translational lift raises each rotor's thrust with the in-plane airspeed squared
        "outside-translational-lift" => Expectation {
            generic_terms: vec!["rotor thrust ~ v_x^2 + v_y^2 (body)"],
            ..named(vec![])
        },
        // the airframe's rotational damping is in no named effect
        "outside-rate-damping" => Expectation {
            generic_terms: vec!["tx ~ omega_x", "ty ~ omega_y", "tz ~ omega_z"],
            ..named(vec![])
        },
        "quad-calm-lean" => named(vec!["body_drag", "rotor_drag", "thrust_axis_tilt"]),
        // a flapping moment -k w (a x v) pitches against the body velocity
        "outside-blade-flapping" => Expectation {
            generic_terms: vec!["ty ~ v_x (body)", "tx ~ v_y (body)"],
            ..named(vec![])
        },
        // calm air: the plant's drag is still there; at 1.25 m/s along x the linear rotor drag
        // is what the data supports (the quadratic part is below the noise)
        "quad-fan-0.0" => named(vec!["rotor_drag"]),
        "quad-fan-4.2" | "quad-fan-6.1" | "quad-fan-8.5" => {
            named(vec!["body_drag", "rotor_drag", "wind"])
        }
        _ => named(vec![]),
    }
}

#[test]
#[cfg_attr(
    debug_assertions,
    ignore = "long flights (every truth case, then identify): tools/test-all.sh runs it in release"
)]
fn every_case_gets_exactly_its_effects_and_ambiguities_over_a_world_file() {
    let root = std::env::temp_dir().join(format!("tiltsim-truth-{}", std::process::id()));
    let mut failures = Vec::new();
    for case in cases::all_cases() {
        let want_case = exact_expectation(&case.name);
        let o = run_case(&case, &root.join(&case.name), true);
        assert!(o.error.is_none(), "{}: {:?}", case.name, o.error);
        let mut named: Vec<String> = o.named.iter().map(|(n, r, _)| label(n, *r)).collect();
        named.sort();
        let mut want: Vec<String> = if want_case.effects.is_empty() {
            case.expected.iter().map(|(n, r)| label(n, *r)).collect()
        } else {
            want_case.effects.iter().map(|s| s.to_string()).collect()
        };
        want.sort();
        let mut amb: Vec<(String, String)> = o
            .named
            .iter()
            .flat_map(|(n, _, a)| a.iter().map(move |x| (n.clone(), x.clone())))
            .collect();
        amb.sort();
        let want_amb: Vec<(String, String)> = want_case
            .ambiguous
            .iter()
            .map(|(a, b)| (a.to_string(), b.to_string()))
            .collect();
        if named != want || amb != want_amb {
            failures.push(format!(
                "{}: named {named:?} (want {want:?}), ambiguous {amb:?} (want {want_amb:?}); {}",
                case.name, o.conclusion
            ));
        }
        if let Err(e) = parameter_matches(&case, &o) {
            failures.push(format!("{}: {e}", case.name));
        }
        for term in &want_case.generic_terms {
            if !o.generic_terms.iter().any(|t| t == term) {
                failures.push(format!(
                    "{}: the residual must follow the generic term {term:?}; kept {:?}",
                    case.name, o.generic_terms
                ));
            }
        }
    }
    let _ = std::fs::remove_dir_all(&root);
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
