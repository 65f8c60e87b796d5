//! Closed-loop flights of thesis section 5.2 in the three setups of chapter 5, and the claims
//! docs/thesis-reproduction.md makes about them.
//!
//! Where a truth can be derived by hand it is, from the Table 5.1 parameters typed below (not
//! read from the code under test). The runs are deterministic, so where no hand value exists a
//! bound sits tightly around the measured value; each such bound is labelled a regression value
//! and names the claim of docs/thesis-reproduction.md it protects, so that the page and the code
//! cannot drift apart silently.

mod common;

use std::sync::OnceLock;

use common::thesis_config;
use tiltsim::config::Setup;
use tiltsim::model::N;
use tiltsim::sim::scenario::{Mission, RunResult, fill_energy_ratios, fly};

// Table 5.1
const MASS_KG: f64 = 2.0;
const GRAVITY: f64 = 9.81;
const C_F: f64 = 1e-3;
const RADIUS_M: f64 = 0.1524;
const K1: f64 = 10.0;
const K_P1: f64 = 10.0;
const K_P3: f64 = 100.0;

/// (4.18) Omega_rest = m g / (n c_f) = 3270 (rad/s)^2.
fn omega_rest() -> f64 {
    MASS_KG * GRAVITY / (N as f64 * C_F)
}

/// (3.4) lambda of an untilted rotor at hub height h over a surface covering a fraction mu of
/// its disk (h below 5 r, where the law is unchanged).
fn lambda_level(h: f64, mu: f64) -> f64 {
    1.0 + mu * RADIUS_M / (K1 * h)
}

/// (5.10) lambda_max at h = r over a full surface: d lambda / d phi = 0 gives
/// (N-1) r s^2 - N h s + r = 0 with N = 2 K1 - 1 = 19, s = sin(phi); at h = r, s = 1/18.
fn lambda_max_at_r() -> f64 {
    let s: f64 = 1.0 / 18.0;
    let c = (1.0 - s * s).sqrt();
    1.0 + RADIUS_M / (K1 * (RADIUS_M - RADIUS_M * s)) * c.powi(19)
}

/// Fraction of a disk of radius r whose centre lies `inside` (negative: outside) of a straight
/// edge: the circular segment r^2 acos(e/r) - e sqrt(r^2 - e^2) over pi r^2, e = -inside.
fn disk_coverage(inside_m: f64) -> f64 {
    let e = -inside_m;
    let r = RADIUS_M;
    (r * r * (e / r).acos() - e * (r * r - e * e).sqrt()) / (std::f64::consts::PI * r * r)
}

/// The nine flights (3 flights x 3 setups), flown once per test binary.
fn runs() -> &'static [RunResult] {
    static RUNS: OnceLock<Vec<RunResult>> = OnceLock::new();
    RUNS.get_or_init(|| {
        let config = thesis_config();
        let mut runs = Vec::new();
        for mission in Mission::builtin().unwrap() {
            for setup in Setup::ALL {
                runs.push(fly(&config, &mission, setup, None).unwrap());
            }
        }
        let mut summaries: Vec<_> = runs.iter().map(|r| r.summary.clone()).collect();
        fill_energy_ratios(&mut summaries);
        for (r, s) in runs.iter_mut().zip(summaries) {
            r.summary = s;
        }
        runs
    })
}

fn run(flight: &str, setup: Setup) -> &'static RunResult {
    runs()
        .iter()
        .find(|r| r.summary.flight == flight && r.summary.setup == setup)
        .unwrap_or_else(|| panic!("no run {flight} {setup}"))
}

/// Omega_i at the end of the run (the last log sample is taken at the end time).
fn final_omega(r: &RunResult) -> [f64; N] {
    r.samples.last().expect("samples").omega_sq
}

/// Largest |alpha_i| and mean Omega over the samples where a rotor is over the surface.
fn over_surface(r: &RunResult) -> (f64, f64) {
    let over: Vec<_> = r.samples.iter().filter(|s| s.over_surface).collect();
    assert!(
        !over.is_empty(),
        "{}: never over the surface",
        r.summary.flight
    );
    let max_alpha = over
        .iter()
        .flat_map(|s| s.alpha.iter().map(|a| a.abs()))
        .fold(0.0, f64::max);
    let mean_omega = over
        .iter()
        .map(|s| s.omega_sq.iter().sum::<f64>())
        .sum::<f64>()
        / (over.len() * N) as f64;
    (max_alpha, mean_omega)
}

/// Largest |pitch| while x lies in [lo, hi).
fn max_pitch_deg(r: &RunResult, lo: f64, hi: f64) -> f64 {
    r.samples
        .iter()
        .filter(|s| s.p.x >= lo && s.p.x < hi)
        .map(|s| s.euler.y.abs().to_degrees())
        .fold(0.0, f64::max)
}

fn deg(a: &[f64; N]) -> [f64; N] {
    a.map(f64::to_degrees)
}

#[test]
fn the_configuration_is_table_5_1() {
    // The hand values below are derived from these; the embedded defaults must be them.
    let v = thesis_config().vehicle;
    assert_eq!(
        (
            v.rotor_count,
            v.mass_kg,
            v.gravity_m_s2,
            v.thrust_coefficient,
            v.proximity.k1
        ),
        (N, MASS_KG, GRAVITY, C_F, K1)
    );
    assert_eq!((v.arm_length_m, v.propeller_diameter_in), (0.5, 12.0));
    assert!((12.0 * 0.0254 / 2.0 - RADIUS_M).abs() < 1e-12);
    let c = thesis_config().controller;
    assert_eq!((c.k_p1[2], c.k_p3[2]), (K_P1, K_P3));
}

/// RMS and max position error in m, as in the summary table of docs/thesis-reproduction.md
/// (which shows them rounded to 0.1 mm). Regression values: a change of more than 5 % (or
/// 0.05 mm) either way fails, so the table must be re-measured with it.
const TRACKING: [(&str, Setup, f64, f64); 9] = [
    ("flight1", Setup::Reference, 0.000_404, 0.001_095),
    ("flight1", Setup::ExtendedModel, 0.052_534, 0.064_757),
    ("flight1", Setup::ExtendedControl, 0.001_550, 0.007_514),
    ("flight2", Setup::Reference, 0.000_660, 0.001_459),
    ("flight2", Setup::ExtendedModel, 0.022_083, 0.064_365),
    ("flight2", Setup::ExtendedControl, 0.002_251, 0.008_078),
    ("flight3", Setup::Reference, 0.000_198, 0.000_619),
    ("flight3", Setup::ExtendedModel, 0.008_405, 0.010_635),
    ("flight3", Setup::ExtendedControl, 0.000_409, 0.001_444),
];

fn close(value: f64, expected: f64, rel: f64, abs: f64) -> bool {
    (value - expected).abs() <= rel * expected.abs() + abs
}

#[test]
fn every_thesis_flight_tracks_as_the_summary_table_reports() {
    assert_eq!(runs().len(), 9);
    for (flight, setup, rms, max) in TRACKING {
        let r = &run(flight, setup).summary;
        assert!(r.completed, "{flight} {setup}: {:?}", r.stopped);
        // Only the unaware controller of flight 1 misses B (it hovers 6.5 cm above, claim 2).
        let misses = flight == "flight1" && setup == Setup::ExtendedModel;
        assert_eq!(
            r.reached_goal, !misses,
            "{flight} {setup}: ends at {:?}",
            r.final_position_m
        );
        assert!(
            close(r.rms_position_error_m, rms, 0.05, 5e-5),
            "{flight} {setup}: RMS error {} m, the table says {rms}",
            r.rms_position_error_m
        );
        assert!(
            close(r.max_position_error_m, max, 0.05, 5e-5),
            "{flight} {setup}: max error {} m, the table says {max}",
            r.max_position_error_m
        );
    }
}

#[test]
fn the_reference_opens_its_tilts_to_move_and_returns_to_omega_rest_and_zero_tilt_at_b() {
    // Claim 1. The flight starts at rest; the move itself must excite the tilts and Omega (so
    // that the return is a result, not the starting state), and at B, at rest and level, with no
    // surface in reach, the cost's unique minimum is Omega_i = Omega_rest with alpha_i = 0.
    let rest = omega_rest();
    assert!((rest - 3270.0).abs() < 1e-9);
    for flight in ["flight1", "flight2", "flight3"] {
        let r = run(flight, Setup::Reference);
        let moved_tilt = r
            .samples
            .iter()
            .flat_map(|s| s.alpha.iter().map(|a| a.abs().to_degrees()))
            .fold(0.0, f64::max);
        let moved_omega = r
            .samples
            .iter()
            .flat_map(|s| s.omega_sq.iter().map(|w| (w - rest).abs()))
            .fold(0.0, f64::max);
        assert!(
            moved_tilt > 3.0,
            "{flight}: tilts opened only {moved_tilt} deg"
        );
        assert!(
            moved_omega > 1.0,
            "{flight}: Omega moved only {moved_omega}"
        );
        // "Omega rises by at most 0.24 % (3277.7)" during the move
        assert!(moved_omega < 0.0024 * rest, "{flight}: {moved_omega}");
        for (i, w) in final_omega(r).iter().enumerate() {
            assert!(
                (w - rest).abs() < 1e-6,
                "{flight} rotor {}: Omega {w}",
                i + 1
            );
        }
        for (i, a) in r.summary.final_alpha_rad.iter().enumerate() {
            assert!(a.abs() < 1e-9, "{flight} rotor {}: alpha {a} rad", i + 1);
        }
        let goal = Mission::builtin().unwrap()[["flight1", "flight2", "flight3"]
            .iter()
            .position(|f| *f == flight)
            .unwrap()]
        .goal()
        .p;
        let p = r.summary.final_position_m;
        let miss =
            ((p[0] - goal.x).powi(2) + (p[1] - goal.y).powi(2) + (p[2] - goal.z).powi(2)).sqrt();
        assert!(miss < 1e-6, "{flight}: ends {miss} m from B");
        // no surface in the plant: nothing tilts the body
        assert!(r.summary.max_attitude_error_rad < 1e-9, "{flight}");
    }
}

#[test]
fn the_unaware_controller_holds_its_tilts_open_at_b() {
    // Claim 2: (0, -1.2, +1.2, 0, -1.2, +1.2) deg at B of flight 1, (0, +24, +18, 0, -18, -24)
    // deg at B of flight 3 (regression values, +-0.1 deg and +-0.5 deg; rotors 1 and 4 lie on
    // the body x axis, along the flight, and tilting them only pushes sideways: ~0).
    let checks: [(&str, [f64; N], f64); 2] = [
        ("flight1", [0.0, -1.2, 1.2, 0.0, -1.2, 1.2], 0.1),
        ("flight3", [0.0, 24.3, 18.2, 0.0, -18.2, -24.3], 0.5),
    ];
    for (flight, want, tol) in checks {
        let got = deg(&run(flight, Setup::ExtendedModel).summary.final_alpha_rad);
        for i in 0..N {
            assert!(
                (got[i] - want[i]).abs() < tol,
                "{flight} rotor {}: alpha {got:?} deg, the page says {want:?}",
                i + 1
            );
        }
        // the aware controller does not: its tilts stay within 0.7 deg at B
        let aware = deg(&run(flight, Setup::ExtendedControl).summary.final_alpha_rad);
        assert!(
            aware.iter().all(|a| a.abs() < 0.7),
            "{flight} aware {aware:?}"
        );
    }
}

#[test]
fn the_aware_controllers_pitch_excursion_is_a_third_of_the_unaware_ones() {
    // Claims 2 and 3: entering the surface the unaware controller pitches 15.6 / 14.9 / 12.4 deg,
    // the aware one 4.5 / 5.0 / 1.9 deg: "three times smaller, not twice larger". Regression
    // values of the summary table, +-0.05 deg; the ratio must stay above 2.9 in every flight.
    let table = [
        ("flight1", 15.587, 4.526),
        ("flight2", 14.906, 5.011),
        ("flight3", 12.410, 1.887),
    ];
    for (flight, unaware_deg, aware_deg) in table {
        let unaware = run(flight, Setup::ExtendedModel)
            .summary
            .max_attitude_error_rad
            .to_degrees();
        let aware = run(flight, Setup::ExtendedControl)
            .summary
            .max_attitude_error_rad
            .to_degrees();
        assert!(
            (unaware - unaware_deg).abs() < 0.05,
            "{flight}: unaware {unaware} deg"
        );
        assert!(
            (aware - aware_deg).abs() < 0.05,
            "{flight}: aware {aware} deg"
        );
        assert!(unaware > 2.9 * aware, "{flight}: {unaware} vs {aware} deg");
    }
}

#[test]
fn flight2_pitches_at_both_edges_and_the_aware_controller_tilts_less_at_lower_omega() {
    // Claim 4. The surface spans x = 2..6 m: the pitch transients sit at its two edges (a rotor
    // reaches 0.65 m = L + r ahead of the centre), not over its middle.
    for setup in [Setup::ExtendedModel, Setup::ExtendedControl] {
        let r = run("flight2", setup);
        let (enter, middle, leave) = (
            max_pitch_deg(r, 1.0, 3.0),
            max_pitch_deg(r, 3.5, 4.5),
            max_pitch_deg(r, 5.0, 7.0),
        );
        assert!(
            enter > 4.0 && leave > 4.0 && enter > 3.0 * middle && leave > 3.0 * middle,
            "{setup}: |pitch| entering {enter}, middle {middle}, leaving {leave} deg"
        );
    }
    // Over the surface: tilts up to 28.0 deg (unaware) vs 12.1 deg (aware), 3.9 deg for the
    // move alone (reference); mean Omega 3145 vs 3066 (regression values, +-0.2 deg and +-3).
    let (ref_alpha, ref_omega) = over_surface(run("flight2", Setup::Reference));
    let (unaware_alpha, unaware_omega) = over_surface(run("flight2", Setup::ExtendedModel));
    let (aware_alpha, aware_omega) = over_surface(run("flight2", Setup::ExtendedControl));
    let d = f64::to_degrees;
    assert!((d(ref_alpha) - 3.91).abs() < 0.2, "{}", d(ref_alpha));
    assert!(
        (d(unaware_alpha) - 28.04).abs() < 0.2,
        "{}",
        d(unaware_alpha)
    );
    assert!((d(aware_alpha) - 12.07).abs() < 0.2, "{}", d(aware_alpha));
    assert!((unaware_omega - 3144.8).abs() < 3.0, "{unaware_omega}");
    assert!((aware_omega - 3066.3).abs() < 3.0, "{aware_omega}");
    assert!(aware_alpha < unaware_alpha && aware_omega < unaware_omega);
    assert!(
        (ref_omega - omega_rest()).abs() < 0.001 * omega_rest(),
        "{ref_omega}"
    );
}

#[test]
fn in_flight3_the_aware_controller_slows_exactly_the_covered_rotors() {
    // Claim 5. At B (x = 2 - D) the rotor plane is at h = r above the surface. Rotor 1 (arm on
    // body x, 0.5 m ahead) is fully over it; rotors 2 and 6 (+-60 deg) sit 2 - (x_B + L/2) =
    // 0.0548 m before the edge, covered by the circular segment beyond it; 3, 4, 5 see nothing.
    // Each rotor carrying its share m g / n gives lambda_i Omega_i = Omega_rest.
    let rest = omega_rest();
    let x_b = 2.0 - 2.0 * RADIUS_M;
    let mu_side = disk_coverage(x_b + 0.25 - 2.0);
    assert!((mu_side - 0.276).abs() < 0.001, "{mu_side}");
    let lambda = [
        lambda_level(RADIUS_M, 1.0),
        lambda_level(RADIUS_M, mu_side),
        1.0,
        1.0,
        1.0,
        lambda_level(RADIUS_M, mu_side),
    ];
    let r = run("flight3", Setup::ExtendedControl);
    let omega = final_omega(r);
    for i in 0..N {
        let hand = rest / lambda[i];
        // 0.3 %: the shares differ slightly because the drag torques, unscaled by lambda, must
        // still cancel (measured within 0.1 %)
        assert!(
            (omega[i] - hand).abs() < 0.003 * hand,
            "rotor {}: Omega {} vs m g / (n c_f lambda) = {hand}",
            i + 1,
            omega[i]
        );
    }
    // "every tilt stays within 0.22 deg at B" (regression value: 0.224 deg measured)
    let alpha = deg(&r.summary.final_alpha_rad);
    assert!(alpha.iter().all(|a| a.abs() < 0.23), "{alpha:?}");
    // The unaware controller: one rotor drops to 3118 < Omega_rest on the approach, but at B all
    // six spin above Omega_rest, because its wide tilts cost vertical thrust.
    let unaware = run("flight3", Setup::ExtendedModel);
    assert!(
        (unaware.summary.min_omega_sq - 3118.4).abs() < 1.0,
        "{}",
        unaware.summary.min_omega_sq
    );
    let at_b = final_omega(unaware);
    assert!(
        at_b.iter().all(|w| *w > rest && *w < 1.02 * rest),
        "{at_b:?}"
    );
}

#[test]
fn the_aware_controller_lowers_omega_over_the_surface_between_its_two_targets() {
    // Claim 3, flight 1 at B (rotor plane at h = r over the middle of the surface): the cost
    // pulls every rotor towards Omega_rest / lambda_max = 2965.1 (eq. 5.7), while at zero tilt
    // the weight needs Omega_rest / lambda(0) = 2972.7; the tilts, still opening slowly, sit in
    // between, so the mean Omega must too.
    let low = omega_rest() / lambda_max_at_r();
    let high = omega_rest() / lambda_level(RADIUS_M, 1.0);
    assert!((low - 2965.1).abs() < 0.1 && (high - 2972.7).abs() < 0.1);
    let w = run("flight1", Setup::ExtendedControl)
        .summary
        .final_mean_omega_sq;
    assert!(
        w > low && w < high,
        "mean Omega {w}, expected in {low}..{high}"
    );
}

#[test]
fn the_unaware_controller_hovers_above_b_by_the_offset_its_model_predicts() {
    // docs/model.md item 11: with model acceleration feedback (eq. 4.11) the unaware controller
    // believes p_ddot = g (1/lambda - 1) at rest, so it settles where
    // K_p3 e = K_p1 g (1 - 1/lambda(r + e)); solved here by fixed-point iteration at zero tilt.
    let mut e = 0.0;
    for _ in 0..100 {
        e = K_P1 / K_P3 * GRAVITY * (1.0 - 1.0 / lambda_level(RADIUS_M + e, 1.0));
    }
    assert!((e - 0.0643).abs() < 0.0002, "{e}");
    let r = run("flight1", Setup::ExtendedModel).summary.clone();
    let above = r.final_position_m[2] - RADIUS_M;
    // 1 mm: its tilts (+-1.2 deg) bring the disks' lowest points 3 mm nearer (measured 0.45 mm more)
    assert!((above - e).abs() < 0.001, "{above} m above B, hand {e} m");
    assert!(r.final_position_m[0] - 4.0 < 1e-4 && r.final_position_m[1].abs() < 1e-4);
}

#[test]
fn the_aware_controller_uses_less_energy_than_the_reference_in_every_flight() {
    // Claim 6: E / E_ref of the energy table (regression values, +-0.0005).
    let ratios = [
        ("flight1", 0.9331, 0.9068),
        ("flight2", 0.9894, 0.9812),
        ("flight3", 1.0120, 0.9762),
    ];
    for (flight, unaware_ratio, aware_ratio) in ratios {
        let reference = &run(flight, Setup::Reference).summary;
        let unaware = &run(flight, Setup::ExtendedModel).summary;
        let aware = &run(flight, Setup::ExtendedControl).summary;
        assert!(aware.energy_j < reference.energy_j, "{flight}");
        assert!(aware.energy_j < unaware.energy_j, "{flight}");
        let u = unaware.energy_ratio_to_reference.unwrap();
        let a = aware.energy_ratio_to_reference.unwrap();
        assert!((u - unaware_ratio).abs() < 5e-4, "{flight} unaware {u}");
        assert!((a - aware_ratio).abs() < 5e-4, "{flight} aware {a}");
    }
    // Flight 1 hovers over the surface at z = r for 14.6 s of 20. There Omega can drop at most to
    // Omega_rest / lambda_max, so the rotor power (P ~ Omega^1.5, eq. 5.12) by at most
    // 1 - lambda_max^-1.5 = 13.7 % of that time's share; at least half of it must show.
    let f1 = &run("flight1", Setup::ExtendedControl).summary;
    let over = f1.time_over_surface_s / f1.duration_s;
    let bound = 1.0 - (1.0 - lambda_max_at_r().powf(-1.5)) * over;
    let ratio = f1.energy_ratio_to_reference.unwrap();
    assert!(
        ratio > bound,
        "flight1 ratio {ratio} below the bound {bound}"
    );
    assert!(ratio < 1.0 - 0.5 * (1.0 - bound), "flight1 ratio {ratio}");
}

#[test]
fn two_runs_give_byte_identical_logs() {
    let config = thesis_config();
    let m = &Mission::builtin().unwrap()[1];
    let mut a = Vec::new();
    let mut b = Vec::new();
    fly(&config, m, Setup::ExtendedControl, Some(&mut a)).unwrap();
    fly(&config, m, Setup::ExtendedControl, Some(&mut b)).unwrap();
    assert!(a.len() > 100_000, "the log has content ({} bytes)", a.len());
    assert!(a == b, "logs differ");
}

/// The thesis' literal reading of eq. 4.9 (`allocation = "plain"`) with control and physics at
/// `rate_hz` (docs/thesis-reproduction.md, "The plain Moore-Penrose reading").
fn plain_config(rate_hz: u64) -> tiltsim::config::Config {
    let mut c = thesis_config();
    c.controller.allocation = tiltsim::config::Allocation::Plain;
    c.sim.physics_rate_hz = rate_hz;
    c.sim.control_rate_hz = rate_hz;
    c
}

fn fly_plain(rate_hz: u64, flight: usize, setup: Setup) -> RunResult {
    let mission = &Mission::builtin().unwrap()[flight - 1];
    fly(&plain_config(rate_hz), mission, setup, None).unwrap()
}

#[test]
fn the_plain_reading_diverges_at_1_khz_and_the_runner_stops_it_saying_when() {
    // Regression value of the plain table: the reference of flight 1 at a 1 ms step is stopped
    // at t = 8.78 s (the move runs 2..10 s), 1 m behind its reference.
    let r = fly_plain(1000, 1, Setup::Reference);
    let why = r.summary.stopped.clone().expect("stopped");
    assert!(!r.summary.completed && !r.summary.reached_goal);
    assert!(why.starts_with("diverged at t = 8.78 s"), "{why}");
    assert!(
        (r.summary.duration_s - 8.78).abs() < 0.01,
        "{}",
        r.summary.duration_s
    );
    assert!(
        r.samples
            .iter()
            .all(|s| s.p.iter().chain(&s.omega_sq).all(|x| x.is_finite()))
    );
}

#[test]
fn the_plain_reading_at_50_khz_returns_to_omega_rest() {
    // A plain run that completes returns to the cost's minimum: the reference of flight 3 at a
    // 20 us step ends at Omega_i = Omega_rest (hand value, as in claim 1) and alpha_i ~ 0 at B.
    let r = fly_plain(50_000, 3, Setup::Reference);
    assert!(
        r.summary.completed && r.summary.reached_goal,
        "{:?}",
        r.summary.stopped
    );
    for w in final_omega(&r) {
        assert!((w - omega_rest()).abs() < 1e-4, "Omega {w}");
    }
    // The tilts end within 4e-5 rad of 0 (measured), in the alternating pattern of the null space
    // that makes no net wrench and that the cost (on Omega only, eq. 4.19) does not act on.
    let alpha = r.summary.final_alpha_rad;
    assert!(alpha.iter().all(|a| a.abs() < 1e-4), "{alpha:?}");
    // The unaware controller of flight 1 completes too, and holds B the way the thesis describes:
    // Omega stays at Omega_rest (within 0.2 %; measured 3267.5) and the tilts stay open
    // (|alpha_i| 16-17 deg at B: regression values), where the normalised reading lowers Omega
    // to 3055 and holds +-1.2 deg (claim 2).
    let u = fly_plain(50_000, 1, Setup::ExtendedModel);
    assert!(
        u.summary.completed && u.summary.reached_goal,
        "{:?}",
        u.summary.stopped
    );
    let mean = u.summary.final_mean_omega_sq;
    assert!(
        (mean - omega_rest()).abs() < 0.002 * omega_rest(),
        "mean Omega {mean}"
    );
    let alpha = deg(&u.summary.final_alpha_rad);
    assert!(
        alpha.iter().all(|a| a.abs() > 15.0 && a.abs() < 18.0),
        "{alpha:?}"
    );
}

#[test]
fn the_plain_reading_breaks_on_the_sampling_at_1_khz_and_on_the_servo_limit_at_20_us() {
    // The diagnosis of the plain table: at 1 ms lifting the 6 rad/s tilt-rate limit makes the
    // reference of flight 1 diverge sooner (5.14 s instead of 8.78 s), so the sampling breaks it;
    // at 20 us it diverges with the limit (7.39 s) and completes at rest in B without it.
    let lifted = |rate_hz: u64| {
        let mut c = plain_config(rate_hz);
        c.vehicle.limits.tilt_rate_max_rad_s = 1000.0;
        fly(&c, &Mission::builtin().unwrap()[0], Setup::Reference, None).unwrap()
    };
    let sampled = lifted(1000).summary;
    assert!(
        !sampled.completed && (sampled.duration_s - 5.14).abs() < 0.01,
        "{sampled:?}"
    );
    let limited = fly_plain(50_000, 1, Setup::Reference).summary;
    assert!(
        !limited.completed && (limited.duration_s - 7.39).abs() < 0.01,
        "{limited:?}"
    );
    let free = lifted(50_000).summary;
    assert!(free.completed && free.reached_goal, "{:?}", free.stopped);
}
