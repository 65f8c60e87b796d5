//! The effects that the independent truth (`tests/truth/`, `tests/ident_independent.rs`) does
//! not fly yet, on this simulator's own plant: a wind through body drag on the thesis vehicle,
//! the Sanchez-Cuevas ground law and battery sag. `identify` is not told what is there and must
//! name the effect, recover its parameter within 20 % and cut the held-out RMSE by half.
//!
//! These flights share formulas with the candidate columns (`src/model/terms`,
//! `src/physics/unmodelled`), so they cannot catch a wrong formula: they check that a
//! `[plant.unmodelled]` parameter and identify's estimate are the same number in the same
//! units. Every other effect is tested against the independent truth only.

mod common;

use common::ident::*;
use tiltsim::config::Setup;

const TOL: f64 = 0.2;

fn run_case(
    name: &str,
    overlay: &str,
    mission: &tiltsim::sim::scenario::Mission,
) -> tiltsim::ident::report::Report {
    let config = truth(overlay);
    let log = fly_log(&config, mission, Setup::Reference);
    let r = identify(name, &[log], &config);
    show(&r);
    r
}

#[test]
fn wind_through_body_drag() {
    let r = run_case(
        "wind",
        "[plant.unmodelled]\nbody_drag_coefficient = 0.1\nwind_w_m_s = [2.0, -1.5, 0.0]\n",
        &speed_ramps(),
    );
    let e = effect(&r, "wind", None);
    assert_close("wind north", e.parameters["north_m_s"], 2.0, TOL);
    assert_close("wind west", e.parameters["west_m_s"], -1.5, TOL);
    assert_close(
        "body drag",
        effect(&r, "body_drag", None).parameters["coefficient"],
        0.1,
        TOL,
    );
    assert_reduces(&r, 50.0);
}

#[test]
fn sanchez_cuevas_ground_effect() {
    let r = run_case(
        "ground_sc",
        "[plant.unmodelled.ground_effect]\nlaw = \"sanchez-cuevas\"\nbody_lift = 2.0\n",
        &heights_over_ground(),
    );
    let e = effect(&r, "ground_effect_law", None);
    assert_eq!(e.form.as_deref(), Some("sanchez-cuevas"));
    assert_close("body lift", e.parameters["body_lift"], 2.0, TOL);
    assert_reduces(&r, 50.0);
}

#[test]
fn voltage_sag() {
    // 0.01 V/J at 14.8 V: thrust falls as (1 - 0.01 E / 14.8)^2 with E the energy drawn
    let r = run_case(
        "sag",
        "[plant.unmodelled.battery]\nsag_v_per_j = 0.01\nnominal_voltage_v = 14.8\n",
        &everything(),
    );
    let e = effect(&r, "voltage_sag", None);
    assert_close(
        "relative sag per joule",
        e.parameters["relative_sag_per_j"],
        0.01 / 14.8,
        TOL,
    );
    assert_reduces(&r, 50.0);
}
