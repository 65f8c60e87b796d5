//! The selected model's final fit: coefficients and physical parameters with jackknife standard
//! errors, each named term's contribution, the ambiguities (alternatives that explain as much
//! in its place), collinear columns, and the held-out prediction for the report.

use std::collections::HashMap;

use super::candidates::{Library, Term};
use super::fit::{CrossValidation, jackknife};
use super::scorer::{Assembled, Model, Scorer, Selected};
use super::select::{AMBIGUITY, FittedTerm, Score, Selection, Step, log_gain, unweighted};
use crate::model::Vec3;

/// Columns whose |cosine| exceeds this are reported as collinear.
const COLLINEAR_COSINE: f64 = 0.95;

/// Fits the final model, splits named and generic terms, checks ambiguity and collinearity.
pub(super) fn finish(
    lib: &Library,
    scorer: &mut Scorer,
    model: Model,
    steps: Vec<Step>,
    rejected: Vec<(String, String)>,
    solo_gain: &HashMap<Term, f64>,
    heldout_sse_nominal: f64,
) -> Selection {
    let named_model = Model {
        terms: model
            .terms
            .iter()
            .filter(|s| !s.term.is_generic())
            .cloned()
            .collect(),
        wind_w: model.wind_w,
    };
    let (cv, assembled) = scorer.cv(&named_model);
    let (mut named, contributions) = fit_named_terms(lib, scorer, &named_model, &cv, &assembled);
    tracing::debug!("final fit and jackknife done");
    for f in named.iter_mut() {
        f.ambiguous_with = ambiguities(lib, scorer, &model, f, solo_gain);
    }
    tracing::debug!("ambiguity checks done");
    let collinear = collinear_columns(scorer, &named_model, &assembled);
    let (heldout_prediction, fitted_prediction) = predictions(scorer, &cv, &assembled);
    let generic = generic_terms(scorer, &model);
    let wind = named_model.wind_w.map(|w| {
        let folds: Vec<Vec<f64>> = (0..scorer.data.blocks.len())
            .map(|b| {
                let v = scorer.profile_wind(&named_model, Some(b), 25, None);
                vec![v.x, v.y]
            })
            .collect();
        let se = jackknife(&folds);
        (w, Vec3::new(se[0], se[1], 0.0))
    });
    Selection {
        named,
        generic,
        wind,
        steps,
        rejected,
        collinear,
        heldout_prediction,
        fitted_prediction,
        contributions,
        heldout_sse_nominal,
        heldout_sse_named: cv.sse(),
    }
}

/// Coefficients, physical parameters (jackknife: fold coefficients, nonlinear parameters
/// re-found without each block), held-out gains and the fitted contribution of every named term.
fn fit_named_terms(
    lib: &Library,
    scorer: &mut Scorer,
    named_model: &Model,
    cv: &CrossValidation,
    assembled: &Assembled,
) -> (Vec<FittedTerm>, Vec<Vec<[f64; 6]>>) {
    let data = lib.data;
    let se = cv.std_errors();
    let full = Score::of(cv);
    let mut fitted = Vec::new();
    let mut contributions = Vec::new();
    let mut offset = 0;
    for (i, s) in named_model.terms.iter().enumerate() {
        let count = assembled.spans[i].1;
        let span = offset..offset + count;
        let coef: Vec<f64> = span.clone().map(|j| cv.theta[j]).collect();
        let coef_se: Vec<f64> = span.clone().map(|j| se[j]).collect();
        let mut fold_params = Vec::new();
        for (b, fold) in cv.fold_theta.iter().enumerate() {
            let c: Vec<f64> = span.clone().map(|j| fold[j]).collect();
            let theta = if s.theta.is_empty() {
                Vec::new()
            } else {
                scorer.profile(
                    &named_model.without(&s.term),
                    s.term,
                    Some(b),
                    Some(&s.theta),
                )
            };
            fold_params.push(
                lib.parameters(&s.term, &c, &theta)
                    .iter()
                    .map(|p| p.value)
                    .collect(),
            );
        }
        let without = Score::of(&scorer.cv(&named_model.without(&s.term)).0);
        contributions.push(contribution(scorer, named_model, s, &coef));
        fitted.push(FittedTerm {
            term: s.term,
            theta: s.theta.clone(),
            params: lib.parameters(&s.term, &coef, &s.theta),
            param_se: jackknife(&fold_params),
            coef,
            coef_se,
            heldout_gain: without.total() - full.total(),
            log_gain: log_gain(data, &without, &full),
            ambiguous_with: Vec::new(),
        });
        offset += count;
    }
    (fitted, contributions)
}

/// A term's own fitted contribution at every point, physical units.
fn contribution(scorer: &mut Scorer, model: &Model, s: &Selected, coef: &[f64]) -> Vec<[f64; 6]> {
    let data = scorer.data;
    let cols = scorer.columns(s, &model.wind());
    let mut c = vec![[0.0; 6]; data.len()];
    for (k, col) in cols.free.iter().enumerate() {
        col.subtract_from(&mut c, -coef[k]);
    }
    if let Some(f) = &cols.fixed {
        f.subtract_from(&mut c, -1.0);
    }
    c.iter().map(|p| unweighted(p, &data.weights)).collect()
}

/// Alternatives that explain (almost) as much as `f` in its place, in the selected model (named
/// and generic terms).
fn ambiguities(
    lib: &Library,
    scorer: &mut Scorer,
    model: &Model,
    f: &FittedTerm,
    solo_gain: &HashMap<Term, f64>,
) -> Vec<String> {
    let reduced = model.without(&f.term);
    let base = Score::of(&scorer.cv(&reduced).0);
    let own_gain = log_gain(lib.data, &base, &Score::of(&scorer.cv(model).0));
    let own = solo_gain.get(&f.term).copied().unwrap_or(own_gain);
    let mut out = Vec::new();
    for d in lib.terms() {
        // other forms of the same effect are not alternatives (the form is reported as fitted)
        let same_effect = d.effect() == f.term.effect() && d.rotor() == f.term.rotor();
        if d == f.term || d.is_generic() || reduced.has(&d) || same_effect {
            continue;
        }
        if solo_gain.get(&d).copied().unwrap_or(0.0) < 0.5 * own {
            continue;
        }
        let theta = scorer.profile(&reduced, d, None, None);
        let swapped = Score::of(&scorer.cv(&reduced.with(Selected { term: d, theta })).0);
        if log_gain(lib.data, &base, &swapped) >= AMBIGUITY * own_gain {
            out.push(d.label());
        }
    }
    out
}

/// Pairs of selected columns that are nearly parallel.
fn collinear_columns(
    scorer: &Scorer,
    named_model: &Model,
    assembled: &Assembled,
) -> Vec<(String, String, f64)> {
    let labels: Vec<String> = named_model
        .terms
        .iter()
        .enumerate()
        .flat_map(|(i, s)| std::iter::repeat_n(s.term.label(), assembled.spans[i].1))
        .collect();
    let all = 0..scorer.data.len();
    let mut out = Vec::new();
    for i in 0..assembled.cols.len() {
        for j in 0..i {
            let (a, b) = (&assembled.cols[i], &assembled.cols[j]);
            let cos = a.dot(b, all.clone())
                / (a.dot(a, all.clone()) * b.dot(b, all.clone()))
                    .sqrt()
                    .max(1e-300);
            if cos.abs() > COLLINEAR_COSINE && labels[i] != labels[j] {
                out.push((labels[i].clone(), labels[j].clone(), cos.abs()));
            }
        }
    }
    out
}

/// Held-out and fitted predictions of the named model at every point, physical units.
fn predictions(
    scorer: &Scorer,
    cv: &CrossValidation,
    assembled: &Assembled,
) -> (Vec<[f64; 6]>, Vec<[f64; 6]>) {
    let data = scorer.data;
    let mut heldout = vec![[0.0; 6]; data.len()];
    let mut fitted = vec![[0.0; 6]; data.len()];
    for (b, r) in data.blocks.iter().enumerate() {
        for p in r.clone() {
            let mut v = [0.0; 6];
            let mut f = [0.0; 6];
            for a in 0..6 {
                // prediction = y (weighted) - (y - fixed - X theta): fixed offsets are in y_eff
                let fixed = scorer.y[p][a] - assembled.y[p][a];
                let (mut x, mut xf) = (fixed, fixed);
                for (k, col) in assembled.cols.iter().enumerate() {
                    x += col.at(p, a) * cv.fold_theta[b][k];
                    xf += col.at(p, a) * cv.theta[k];
                }
                v[a] = x;
                f[a] = xf;
            }
            heldout[p] = unweighted(&v, &data.weights);
            fitted[p] = unweighted(&f, &data.weights);
        }
    }
    (heldout, fitted)
}

/// The generic terms the selection kept, with their held-out gains.
fn generic_terms(scorer: &mut Scorer, model: &Model) -> Vec<FittedTerm> {
    let full = Score::of(&scorer.cv(model).0);
    model
        .terms
        .iter()
        .filter(|s| s.term.is_generic())
        .map(|s| {
            let without = Score::of(&scorer.cv(&model.without(&s.term)).0);
            FittedTerm {
                term: s.term,
                theta: Vec::new(),
                coef: Vec::new(),
                coef_se: Vec::new(),
                params: Vec::new(),
                param_se: Vec::new(),
                heldout_gain: without.total() - full.total(),
                log_gain: log_gain(scorer.data, &without, &full),
                ambiguous_with: Vec::new(),
            }
        })
        .collect()
}
