//! Model selection that cannot cheat: forward selection scored by contiguous-block
//! cross-validation (each block predicted by a fit that never saw it), with
//!
//! * a gain threshold, relative and in units of the noise, so that nothing is added that does not
//!   beat the noise on held-out data;
//! * a jackknife t-test on linear coefficients and a sign / magnitude plausibility check;
//! * generic terms (a constant torque, every generic signal on every axis) competing with the
//!   named effects, so that a residual no named effect explains is not forced into one (a named
//!   effect is preferred only when it explains at least [`NAMED_PREFERENCE`] of what the best
//!   generic term explains);
//! * after the selection, every named term is swapped for every alternative: one that explains
//!   as much (within [`AMBIGUITY`]) is reported as indistinguishable on this data.
//!
//! Nonlinear parameters (a law's strength, a time constant, a ceiling height, the wind) are found
//! by grid and golden-section (or Nelder-Mead) search on the fit to all data; their linear
//! coefficients are then cross-validated with the nonlinear parameters held.

use std::collections::HashMap;

use nalgebra::DVector;

use super::candidates::{Library, Param, Term, TermColumns};
use super::fit::{
    BlockStats, Col, CrossValidation, block_stats, cross_validate, golden_section, jackknife,
    nelder_mead, solve,
};
use super::residual::FitData;
use crate::model::Vec3;

/// Least relative reduction of the held-out sum of squares for a term to be added.
pub const MIN_RELATIVE_GAIN: f64 = 0.02;
/// Least reduction per point and axis, in units of the noise variance.
pub const MIN_GAIN_PER_AXIS_POINT: f64 = 0.005;
/// Least |coefficient| / jackknife standard error.
pub const MIN_T: f64 = 3.0;
/// A named effect wins over a better generic term when it explains at least this fraction.
pub const NAMED_PREFERENCE: f64 = 0.95;
/// Two terms are indistinguishable when one explains at least this fraction of the other.
pub const AMBIGUITY: f64 = 0.9;
/// Most terms in a model.
pub const MAX_TERMS: usize = 8;
/// Golden-section steps after the grid of a nonlinear search (centre-only columns), and then
/// with smoothed columns in a narrower bracket.
const GOLDEN_STEPS: usize = 14;
const REFINE_STEPS: usize = 7;
/// A nonlinear parameter this close to its search limit (fraction of the range, in the search
/// coordinate) is not trusted: the optimum may lie outside.
const EDGE: f64 = 0.01;

/// A term in a model with its nonlinear parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct Selected {
    pub term: Term,
    pub theta: Vec<f64>,
}

/// A candidate model: terms and the wind estimate (used by the drag terms).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Model {
    pub terms: Vec<Selected>,
    pub wind_w: Option<Vec3>,
}

impl Model {
    fn wind(&self) -> Vec3 {
        self.wind_w.unwrap_or_else(Vec3::zeros)
    }

    fn has(&self, t: &Term) -> bool {
        self.terms
            .iter()
            .any(|s| s.term == *t || s.term.excludes(t))
    }

    fn without(&self, t: &Term) -> Model {
        Model {
            terms: self
                .terms
                .iter()
                .filter(|s| s.term != *t)
                .cloned()
                .collect(),
            wind_w: self.wind_w,
        }
    }

    fn with(&self, s: Selected) -> Model {
        let mut m = self.clone();
        m.terms.push(s);
        m
    }

    fn uses_wind(&self) -> bool {
        self.terms.iter().any(|s| s.term.uses_wind())
    }
}

/// A term of the final model with its fit.
#[derive(Clone, Debug, PartialEq)]
pub struct FittedTerm {
    pub term: Term,
    pub theta: Vec<f64>,
    /// Linear coefficients (fit to all data) and their jackknife standard errors.
    pub coef: Vec<f64>,
    pub coef_se: Vec<f64>,
    pub params: Vec<Param>,
    pub param_se: Vec<f64>,
    /// Increase of the held-out sum of squares (weighted) when the term is left out.
    pub heldout_gain: f64,
    /// Alternatives that explain the data as well (labels).
    pub ambiguous_with: Vec<String>,
}

/// One step of the forward selection, for the report.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Step {
    pub added: String,
    /// Held-out sum of squares (noise units) before and after.
    pub heldout_sse_before: f64,
    pub heldout_sse_after: f64,
}

/// The outcome of the selection.
#[derive(Clone, Debug, PartialEq)]
pub struct Selection {
    /// Named effects of the final model (what `identified.toml` gets).
    pub named: Vec<FittedTerm>,
    /// Generic terms that the selection kept: the residual follows them, no named effect does.
    pub generic: Vec<FittedTerm>,
    /// Wind estimate in W and its standard error, m/s, when selected.
    pub wind: Option<(Vec3, Vec3)>,
    pub steps: Vec<Step>,
    /// Candidates that would have improved the fit but failed a check: (label, reason).
    pub rejected: Vec<(String, String)>,
    /// Selected terms whose columns are nearly parallel: (label, label, |cosine|).
    pub collinear: Vec<(String, String, f64)>,
    /// Held-out prediction of the named-effects model at every point, physical units.
    pub heldout_prediction: Vec<[f64; 6]>,
    /// The same, fitted to all data (for plots).
    pub fitted_prediction: Vec<[f64; 6]>,
    /// Per named term, its own fitted contribution at every point (for plots), physical units.
    pub contributions: Vec<Vec<[f64; 6]>>,
    /// Held-out weighted sum of squares of the nominal model and of the named model.
    pub heldout_sse_nominal: f64,
    pub heldout_sse_named: f64,
}

/// Scores models on one data set.
struct Scorer<'a> {
    lib: &'a Library<'a>,
    data: &'a FitData<'a>,
    y: Vec<[f64; 6]>,
    cache: HashMap<(Term, Vec<u64>), TermColumns>,
}

/// Columns and fixed offset of a model, ready for the normal equations.
struct Assembled {
    cols: Vec<Col>,
    /// (term index in the model, number of free columns)
    spans: Vec<(usize, usize)>,
    y: Vec<[f64; 6]>,
}

fn key(theta: &[f64], wind: &Vec3, uses_wind: bool) -> Vec<u64> {
    let mut k: Vec<u64> = theta.iter().map(|x| x.to_bits()).collect();
    if uses_wind {
        k.extend(wind.iter().map(|x| x.to_bits()));
    }
    k
}

impl<'a> Scorer<'a> {
    fn new(lib: &'a Library<'a>) -> Scorer<'a> {
        let data = lib.data;
        let y = data
            .y
            .iter()
            .map(|v| std::array::from_fn(|a| v[a] * data.weights[a]))
            .collect();
        Scorer {
            lib,
            data,
            y,
            cache: HashMap::new(),
        }
    }

    /// Columns of a term, cached for linear terms (their columns never change).
    fn columns(&mut self, s: &Selected, wind: &Vec3) -> TermColumns {
        let uses = s.term.uses_wind();
        if !s.theta.is_empty() {
            return self.lib.columns(&s.term, &s.theta, wind);
        }
        let k = (s.term, key(&s.theta, wind, uses));
        if !self.lib.is_smoothed() {
            return self.lib.columns(&s.term, &s.theta, wind);
        }
        if let Some(c) = self.cache.get(&k) {
            return c.clone();
        }
        let c = self.lib.columns(&s.term, &s.theta, wind);
        if !s.term.is_generic() && self.lib.is_smoothed() {
            self.cache.insert(k, c.clone());
        }
        c
    }

    fn assemble(&mut self, m: &Model) -> Assembled {
        let wind = m.wind();
        let mut cols = Vec::new();
        let mut spans = Vec::new();
        let mut y = self.y.clone();
        for (i, s) in m.terms.iter().enumerate() {
            let c = self.columns(s, &wind);
            if let Some(f) = &c.fixed {
                f.subtract_from(&mut y, 1.0);
            }
            spans.push((i, c.free.len()));
            cols.extend(c.free);
        }
        Assembled { cols, spans, y }
    }

    fn stats(&self, a: &Assembled) -> Vec<BlockStats> {
        let refs: Vec<&Col> = a.cols.iter().collect();
        block_stats(&refs, &a.y, &self.data.blocks)
    }

    fn cv(&mut self, m: &Model) -> (CrossValidation, Assembled) {
        let a = self.assemble(m);
        (cross_validate(&self.stats(&a)), a)
    }

    /// Fitted (not held-out) sum of squares of `m` over the blocks not in `skip`.
    fn fitted(&mut self, m: &Model, skip: Option<usize>) -> f64 {
        let a = self.assemble(m);
        let stats = self.stats(&a);
        let p = a.cols.len();
        let mut xtx = nalgebra::DMatrix::zeros(p, p);
        let mut xty = DVector::zeros(p);
        let mut yty = 0.0;
        for (b, s) in stats.iter().enumerate() {
            if Some(b) == skip {
                continue;
            }
            xtx += &s.xtx;
            xty += &s.xty;
            yty += s.yty;
        }
        let theta = solve(&xtx, &xty);
        (yty - 2.0 * theta.dot(&xty) + theta.dot(&(&xtx * &theta))).max(0.0)
    }

    /// Best nonlinear parameters of `term` added to `base` (grid, then golden section), fitted
    /// on all blocks but `skip`. `around` narrows the search to a bracket about a known value.
    fn profile(
        &mut self,
        base: &Model,
        term: Term,
        skip: Option<usize>,
        around: Option<&[f64]>,
    ) -> Vec<f64> {
        let hyper = term.hyper(self.data);
        let Some(h) = hyper.first().copied() else {
            return Vec::new();
        };
        let (to, from): (fn(f64) -> f64, fn(f64) -> f64) = if h.log {
            (f64::ln, f64::exp)
        } else {
            (|x| x, |x| x)
        };
        let (mut lo, mut hi) = (to(h.lo), to(h.hi));
        let objective = |x: f64, me: &mut Scorer| {
            me.fitted(
                &base.with(Selected {
                    term,
                    theta: vec![from(x)],
                }),
                skip,
            )
        };
        let grid_n = h.grid.max(3);
        let span = (hi - lo) / (grid_n - 1) as f64;
        let (range_lo, range_hi) = (lo, hi);
        let x = if let Some(c) = around.and_then(|a| a.first()) {
            to(*c)
        } else {
            // search with centre-only columns (cheap), then refine below with smoothed ones
            self.lib.set_smoothed(false);
            let grid: Vec<f64> = (0..grid_n).map(|k| lo + span * k as f64).collect();
            let values: Vec<f64> = grid.iter().map(|x| objective(*x, self)).collect();
            let best = (0..grid_n)
                .min_by(|a, b| values[*a].total_cmp(&values[*b]))
                .unwrap_or(0);
            lo = grid[best.saturating_sub(1)];
            hi = grid[(best + 1).min(grid_n - 1)];
            let (x, _) = golden_section(&mut |x| objective(x, self), lo, hi, GOLDEN_STEPS);
            self.lib.set_smoothed(true);
            x
        };
        let half = if around.is_some() { span } else { 0.25 * span };
        let (lo, hi) = ((x - half).max(range_lo), (x + half).min(range_hi));
        let (x, _) = golden_section(&mut |x| objective(x, self), lo, hi, REFINE_STEPS);
        vec![from(x)]
    }

    /// Best wind (north, west) for the drag terms of `m`, fitted on all blocks but `skip`.
    fn profile_wind(&mut self, m: &Model, skip: Option<usize>, iterations: usize) -> Vec3 {
        let start = m.wind();
        let (best, _) = nelder_mead(
            &mut |w| {
                let mut trial = m.clone();
                trial.wind_w = Some(Vec3::new(w[0], w[1], 0.0));
                self.fitted(&trial, skip)
            },
            &[start.x, start.y],
            if m.wind_w.is_some() { 0.1 } else { 2.0 },
            iterations,
        );
        Vec3::new(best[0], best[1], 0.0)
    }
}

/// What a candidate step would give.
struct Trial {
    model: Model,
    label: String,
    term: Option<Term>,
    sse: f64,
    cv: CrossValidation,
    assembled_spans: Vec<(usize, usize)>,
}

/// Runs the selection on the library's data.
pub fn select(lib: &Library) -> Selection {
    let data = lib.data;
    let mut scorer = Scorer::new(lib);
    let points_axes = (data.len() * 6) as f64;
    let mut model = Model::default();
    let (nominal_cv, _) = scorer.cv(&model);
    let heldout_sse_nominal = nominal_cv.sse;
    let mut current = nominal_cv.sse;
    let mut steps = Vec::new();
    let mut rejected: Vec<(String, String)> = Vec::new();
    let mut solo_gain: HashMap<Term, f64> = HashMap::new();
    let terms = lib.terms();
    let first_threshold = (MIN_RELATIVE_GAIN * current).max(MIN_GAIN_PER_AXIS_POINT * points_axes);
    for step in 0..MAX_TERMS {
        let mut trials: Vec<Trial> = Vec::new();
        for t in &terms {
            if model.has(t) {
                continue;
            }
            // nonlinear laws that explained nothing alone are not searched again
            let searched = !t.hyper(data).is_empty();
            if step > 0
                && searched
                && solo_gain.get(t).copied().unwrap_or(0.0) < 0.25 * first_threshold
            {
                continue;
            }
            let theta = scorer.profile(&model, *t, None, None);
            let trial_model = model.with(Selected { term: *t, theta });
            let (cv, a) = scorer.cv(&trial_model);
            tracing::debug!(step, term = %t.label(), heldout_sse = cv.sse, "candidate");
            if step == 0 {
                solo_gain.insert(*t, current - cv.sse);
            }
            trials.push(Trial {
                label: t.label(),
                term: Some(*t),
                sse: cv.sse,
                cv,
                assembled_spans: a.spans,
                model: trial_model,
            });
        }
        if model.uses_wind() && model.wind_w.is_none() {
            let mut trial_model = model.clone();
            trial_model.wind_w = Some(scorer.profile_wind(&model, None, 60));
            let (cv, a) = scorer.cv(&trial_model);
            trials.push(Trial {
                label: "wind".into(),
                term: None,
                sse: cv.sse,
                cv,
                assembled_spans: a.spans,
                model: trial_model,
            });
        }
        trials.sort_by(|a, b| a.sse.total_cmp(&b.sse));
        let threshold = (MIN_RELATIVE_GAIN * current).max(MIN_GAIN_PER_AXIS_POINT * points_axes);
        // prefer a named effect that explains nearly as much as a better generic term
        if let Some(best) = trials.first()
            && best.term.is_some_and(|t| t.is_generic())
        {
            let best_gain = current - best.sse;
            if let Some(pos) = trials.iter().position(|t| {
                !t.term.is_some_and(|x| x.is_generic())
                    && current - t.sse >= NAMED_PREFERENCE * best_gain
            }) {
                let named = trials.remove(pos);
                trials.insert(0, named);
            }
        }
        let mut accepted = None;
        for trial in trials.into_iter().take(6) {
            let gain = current - trial.sse;
            if gain < threshold {
                break;
            }
            match check(lib, &trial) {
                Ok(()) => {
                    accepted = Some(trial);
                    break;
                }
                Err(why) => {
                    if !rejected.iter().any(|(l, _)| *l == trial.label) {
                        rejected.push((trial.label.clone(), why));
                    }
                }
            }
        }
        let Some(trial) = accepted else { break };
        steps.push(Step {
            added: trial.label.clone(),
            heldout_sse_before: current,
            heldout_sse_after: trial.sse,
        });
        tracing::info!(step = step + 1, added = %trial.label, heldout_sse = trial.sse, "selection step");
        model = refine(&mut scorer, trial.model);
        current = scorer.cv(&model).0.sse;
    }
    let model = drop_offsets_of_generic_terms(&mut scorer, model, &mut rejected);
    finish(
        lib,
        &mut scorer,
        model,
        steps,
        rejected,
        &solo_gain,
        heldout_sse_nominal,
    )
}

/// A named term that is needed only for the mean of generic terms (e.g. a constant force that
/// is the mean of a force growing with speed squared) is dropped: with the generic terms keeping
/// their means the model explains as much without it.
fn drop_offsets_of_generic_terms(
    scorer: &mut Scorer,
    mut model: Model,
    rejected: &mut Vec<(String, String)>,
) -> Model {
    if !model
        .terms
        .iter()
        .any(|s| matches!(s.term, Term::Generic(..)))
    {
        return model;
    }
    let with_means = |m: &Model| Model {
        terms: m
            .terms
            .iter()
            .map(|s| match s.term {
                Term::Generic(sig, a) => Selected {
                    term: Term::GenericWithMean(sig, a),
                    theta: Vec::new(),
                },
                _ => s.clone(),
            })
            .collect(),
        wind_w: m.wind_w,
    };
    let named: Vec<Term> = model
        .terms
        .iter()
        .filter(|s| !s.term.is_generic())
        .map(|s| s.term)
        .collect();
    for t in named {
        let full = scorer.cv(&model).0.sse;
        let without = scorer.cv(&with_means(&model.without(&t))).0.sse;
        tracing::debug!(term = %t.label(), full, without, "offset check");
        if without <= full * (1.0 + MIN_RELATIVE_GAIN) {
            rejected.push((
                t.label(),
                "explained as well by the means of the generic terms (no named effect needed)"
                    .into(),
            ));
            model = model.without(&t);
        }
    }
    model
}

/// Significance and plausibility of the term a trial adds.
fn check(lib: &Library, trial: &Trial) -> Result<(), String> {
    let Some(term) = trial.term else {
        let w = trial.model.wind();
        return if w.norm() <= 20.0 {
            Ok(())
        } else {
            Err(format!("wind {:.1} m/s is implausible", w.norm()))
        };
    };
    let (index, count) = *trial.assembled_spans.last().unwrap_or(&(0, 0));
    let _ = index;
    let offset: usize = trial.assembled_spans[..trial.assembled_spans.len().saturating_sub(1)]
        .iter()
        .map(|s| s.1)
        .sum();
    let coef: Vec<f64> = (offset..offset + count)
        .map(|i| trial.cv.theta[i])
        .collect();
    if count > 0 {
        let se = trial.cv.std_errors();
        let t = (0..count)
            .map(|k| (coef[k] / se[offset + k].max(1e-300)).abs())
            .fold(0.0, f64::max);
        if t < MIN_T {
            return Err(format!("not significant: |t| = {t:.1} < {MIN_T}"));
        }
    }
    let theta = &trial
        .model
        .terms
        .last()
        .map_or(Vec::new(), |s| s.theta.clone());
    for (h, x) in term.hyper(lib.data).iter().zip(theta) {
        let to = |v: f64| if h.log { v.ln() } else { v };
        let at = (to(*x) - to(h.lo)) / (to(h.hi) - to(h.lo));
        if !(EDGE..=1.0 - EDGE).contains(&at) {
            return Err(format!(
                "{} = {x:.4} {} sits at the edge of its search range [{}, {}]",
                h.name, h.unit, h.lo, h.hi
            ));
        }
    }
    let params = lib.parameters(&term, &coef, theta);
    lib.plausible(&term, &params)
}

/// Re-optimises the nonlinear parameters of every term and the wind, one at a time.
fn refine(scorer: &mut Scorer, mut model: Model) -> Model {
    for i in 0..model.terms.len() {
        if model.terms[i].theta.is_empty() {
            continue;
        }
        let term = model.terms[i].term;
        let base = model.without(&term);
        let theta = scorer.profile(&base, term, None, Some(&model.terms[i].theta));
        model.terms[i].theta = theta;
    }
    if model.wind_w.is_some() {
        model.wind_w = Some(scorer.profile_wind(&model, None, 30));
    }
    model
}

fn unweighted(p: &[f64; 6], w: &[f64; 6]) -> [f64; 6] {
    std::array::from_fn(|a| p[a] / w[a])
}

/// Fits the final model, splits named and generic terms, checks ambiguity and collinearity.
fn finish(
    lib: &Library,
    scorer: &mut Scorer,
    model: Model,
    steps: Vec<Step>,
    rejected: Vec<(String, String)>,
    solo_gain: &HashMap<Term, f64>,
    heldout_sse_nominal: f64,
) -> Selection {
    let data = lib.data;
    let (full_cv, _) = scorer.cv(&model);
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
    let se = cv.std_errors();
    let mut fitted = Vec::new();
    let mut offset = 0;
    let mut contributions = Vec::new();
    for (i, s) in named_model.terms.iter().enumerate() {
        let count = assembled.spans[i].1;
        let coef: Vec<f64> = (offset..offset + count).map(|j| cv.theta[j]).collect();
        let coef_se: Vec<f64> = (offset..offset + count).map(|j| se[j]).collect();
        // jackknife of the physical parameters: fold coefficients, nonlinear parameters re-found
        let mut fold_params = Vec::new();
        for (b, fold) in cv.fold_theta.iter().enumerate() {
            let c: Vec<f64> = (offset..offset + count).map(|j| fold[j]).collect();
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
        let params = lib.parameters(&s.term, &coef, &s.theta);
        let param_se = jackknife(&fold_params);
        let without = scorer.cv(&named_model.without(&s.term)).0.sse;
        let cols = scorer.columns(s, &named_model.wind());
        let mut contribution = vec![[0.0; 6]; data.len()];
        for (k, col) in cols.free.iter().enumerate() {
            col.subtract_from(&mut contribution, -coef[k]);
        }
        if let Some(f) = &cols.fixed {
            f.subtract_from(&mut contribution, -1.0);
        }
        contributions.push(
            contribution
                .iter()
                .map(|p| unweighted(p, &data.weights))
                .collect(),
        );
        fitted.push(FittedTerm {
            term: s.term,
            theta: s.theta.clone(),
            coef,
            coef_se,
            params,
            param_se,
            heldout_gain: without - cv.sse,
            ambiguous_with: Vec::new(),
        });
        offset += count;
    }
    // ambiguity: an alternative that explains (almost) as much in place of the term
    let terms = lib.terms();
    for f in fitted.iter_mut() {
        let reduced = named_model.without(&f.term);
        let base = scorer.cv(&reduced).0.sse;
        let own = solo_gain.get(&f.term).copied().unwrap_or(f.heldout_gain);
        for d in &terms {
            if *d == f.term || reduced.has(d) || d.excludes(&f.term) {
                continue;
            }
            if solo_gain.get(d).copied().unwrap_or(0.0) < 0.5 * own {
                continue;
            }
            let theta = scorer.profile(&reduced, *d, None, None);
            let swapped = scorer.cv(&reduced.with(Selected { term: *d, theta })).0.sse;
            if base - swapped >= AMBIGUITY * f.heldout_gain {
                f.ambiguous_with.push(d.label());
            }
        }
    }
    // collinearity among the selected columns
    let mut collinear = Vec::new();
    let labels: Vec<String> = named_model
        .terms
        .iter()
        .enumerate()
        .flat_map(|(i, s)| std::iter::repeat_n(s.term.label(), assembled.spans[i].1))
        .collect();
    let all = 0..data.len();
    for i in 0..assembled.cols.len() {
        for j in 0..i {
            let (a, b) = (&assembled.cols[i], &assembled.cols[j]);
            let cos = a.dot(b, all.clone())
                / (a.dot(a, all.clone()) * b.dot(b, all.clone()))
                    .sqrt()
                    .max(1e-300);
            if cos.abs() > 0.95 && labels[i] != labels[j] {
                collinear.push((labels[i].clone(), labels[j].clone(), cos.abs()));
            }
        }
    }
    // held-out and fitted predictions of the named model
    let mut heldout = vec![[0.0; 6]; data.len()];
    let mut fitted_prediction = vec![[0.0; 6]; data.len()];
    for (b, r) in data.blocks.iter().enumerate() {
        for p in r.clone() {
            let mut v = [0.0; 6];
            let mut f = [0.0; 6];
            for a in 0..6 {
                // prediction = y (weighted) - (y - fixed - X theta): fixed offsets are in y_eff
                let fixed = scorer.y[p][a] - assembled.y[p][a];
                let mut x = fixed;
                let mut xf = fixed;
                for (k, col) in assembled.cols.iter().enumerate() {
                    x += col.at(p, a) * cv.fold_theta[b][k];
                    xf += col.at(p, a) * cv.theta[k];
                }
                v[a] = x;
                f[a] = xf;
            }
            heldout[p] = unweighted(&v, &data.weights);
            fitted_prediction[p] = unweighted(&f, &data.weights);
        }
    }
    let generic = model
        .terms
        .iter()
        .filter(|s| s.term.is_generic())
        .map(|s| FittedTerm {
            term: s.term,
            theta: Vec::new(),
            coef: Vec::new(),
            coef_se: Vec::new(),
            params: Vec::new(),
            param_se: Vec::new(),
            heldout_gain: scorer.cv(&model.without(&s.term)).0.sse - full_cv.sse,
            ambiguous_with: Vec::new(),
        })
        .collect();
    let wind = named_model.wind_w.map(|w| {
        let folds: Vec<Vec<f64>> = (0..data.blocks.len())
            .map(|b| {
                let v = scorer.profile_wind(&named_model, Some(b), 25);
                vec![v.x, v.y]
            })
            .collect();
        let se = jackknife(&folds);
        (w, Vec3::new(se[0], se[1], 0.0))
    });
    Selection {
        named: fitted,
        generic,
        wind,
        steps,
        rejected,
        collinear,
        heldout_prediction: heldout,
        fitted_prediction,
        contributions,
        heldout_sse_nominal,
        heldout_sse_named: cv.sse,
    }
}
