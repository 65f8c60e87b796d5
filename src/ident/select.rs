//! Model selection that cannot cheat: forward selection scored by contiguous-block
//! cross-validation (each block predicted by a fit that never saw it), with
//!
//! * a score per residual axis, compared by its relative improvement (the Gaussian
//!   log-likelihood with an unknown variance per axis), so that one axis far above its noise
//!   does not make every other axis irrelevant; and a gain in units of the noise, so that
//!   nothing is added that does not beat the noise on held-out data;
//! * a jackknife t-test on linear coefficients, sign checks, and a physical bound: no effect
//!   may need a force larger than the vehicle's thrust could hold;
//! * generic terms (a constant force or torque, every generic signal on every axis) competing
//!   with the named effects on equal terms: a name must explain more on held-out data than the
//!   best generic term, at every step and once more at the end;
//! * wind as its own step: a steady wind acting through the drag laws (a constant force plus a
//!   velocity-dependent one), never an accelerometer bias;
//! * afterwards every named term is swapped for every alternative ([`super::finish`]): one that
//!   explains as much (within [`AMBIGUITY`]) is reported as indistinguishable on this data.
//!
//! Nonlinear parameters (a law's strength, a time constant, a ceiling height, the wind) are found
//! by grid and golden-section (or Nelder-Mead) search on the fit to all data; their linear
//! coefficients are then cross-validated with the nonlinear parameters held.

use std::collections::HashMap;

use super::candidates::{Generic, Library, Param, Term};
use super::fit::{CrossValidation, jackknife};
use super::residual::FitData;
use super::scorer::{Model, Scorer, Selected};
use crate::model::Vec3;

/// Least relative reduction of the held-out sum of squares of the axis that gains most, for a
/// term to be added.
pub const MIN_RELATIVE_GAIN: f64 = 0.02;
/// Least reduction per point and informed axis, in units of the noise variance.
pub const MIN_GAIN_PER_AXIS_POINT: f64 = 0.005;
/// Generic terms are many (every signal on every axis): the best of them must beat the noise
/// by this factor more before the residual is said to follow it.
pub const GENERIC_NOISE_FACTOR: f64 = 2.0;
/// Least |coefficient| / jackknife standard error.
pub const MIN_T: f64 = 3.0;
/// Two terms are indistinguishable when one explains at least this fraction of the other.
pub const AMBIGUITY: f64 = 0.9;
/// Most terms in a model.
pub const MAX_TERMS: usize = 8;
/// Nonlinear laws refined with smoothed columns per selection step (the best screened ones).
const REFINED_PER_STEP: usize = 4;
/// Candidates checked per step, best first, before the selection stops.
const CHECKED_PER_STEP: usize = 6;
/// A generic column this parallel to a named term's is the named law seen through one signal.
const SAME_DIRECTION: f64 = 0.95;
/// A named effect may not make any informed axis's held-out sum of squares worse by more than
/// this fraction: a physical effect that is really there improves, or leaves alone, every axis
/// it acts on.
const MAX_AXIS_LOSS: f64 = 0.2;
/// A nonlinear parameter this close to its search limit (fraction of the range, in the search
/// coordinate) is not trusted: the optimum may lie outside.
const EDGE: f64 = 0.01;

/// Held-out weighted sum of squares of a model, per residual axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Score(pub [f64; 6]);

impl Score {
    pub fn of(cv: &CrossValidation) -> Score {
        Score(cv.sse_axes)
    }

    pub fn total(&self) -> f64 {
        self.0.iter().sum()
    }
}

/// ln(SSE_before / SSE_after) of every informed axis.
fn axis_gains<'d>(
    data: &'d FitData,
    before: &'d Score,
    after: &'d Score,
) -> impl Iterator<Item = f64> + 'd {
    data.informed().map(|a| {
        let floor = 1e-12 * before.0[a].max(1e-300);
        (before.0[a].max(floor) / after.0[a].max(floor)).ln()
    })
}

/// The gain from `before` to `after`: the sum over informed axes of ln(SSE_before / SSE_after),
/// i.e. twice the Gaussian log-likelihood gain per point with an unknown variance per axis.
/// Each axis counts by its relative improvement, whatever its scale.
pub fn log_gain(data: &FitData, before: &Score, after: &Score) -> f64 {
    axis_gains(data, before, after).sum()
}

/// The largest ln(SSE_before / SSE_after) of one informed axis.
pub fn best_axis_gain(data: &FitData, before: &Score, after: &Score) -> f64 {
    axis_gains(data, before, after).fold(f64::NEG_INFINITY, f64::max)
}

/// The same gain in noise variances.
pub fn noise_gain(data: &FitData, before: &Score, after: &Score) -> f64 {
    data.informed()
        .map(|a| (before.0[a] - after.0[a]) * data.noise_units(a))
        .sum()
}

/// The thresholds a step must pass.
#[derive(Clone, Copy, Debug)]
struct Thresholds {
    log_gain: f64,
    noise_gain: f64,
}

impl Thresholds {
    fn new(data: &FitData) -> Thresholds {
        let informed = data.informed().count() as f64;
        Thresholds {
            log_gain: -(1.0 - MIN_RELATIVE_GAIN).ln(),
            noise_gain: MIN_GAIN_PER_AXIS_POINT * data.len() as f64 * informed,
        }
    }

    /// At least [`MIN_RELATIVE_GAIN`] on the axis that gains most, and the noise threshold
    /// over all axes.
    fn passed_by(&self, data: &FitData, before: &Score, after: &Score) -> bool {
        best_axis_gain(data, before, after) >= self.log_gain
            && noise_gain(data, before, after) >= self.noise_gain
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
    /// The same as a [`log_gain`].
    pub log_gain: f64,
    /// Alternatives that explain the data as well (labels).
    pub ambiguous_with: Vec<String>,
}

/// One step of the forward selection, for the report.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Step {
    pub added: String,
    /// Held-out sum of squares (weighted) before and after.
    pub heldout_sse_before: f64,
    pub heldout_sse_after: f64,
    /// Sum over informed axes of ln(SSE before / SSE after).
    pub log_gain: f64,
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

/// What a candidate step would give.
pub(super) struct Trial {
    pub model: Model,
    pub label: String,
    /// The term it adds (None when only the wind estimate changes).
    pub term: Option<Term>,
    /// Whether this step estimated the wind.
    pub wind: bool,
    pub score: Score,
    pub cv: CrossValidation,
    pub spans: Vec<(usize, usize)>,
}

/// The state of the forward selection.
struct Search<'s, 'a> {
    scorer: &'s mut Scorer<'a>,
    model: Model,
    current: Score,
    thresholds: Thresholds,
    steps: Vec<Step>,
    rejected: Vec<(String, String)>,
    /// Gain of each term alone on the nominal model (for the ambiguity check).
    solo_gain: HashMap<Term, f64>,
    /// Gain of each nonlinear law at its last search (laws that never helped are not searched
    /// again after the second step).
    last_gain: HashMap<Term, f64>,
}

/// Runs the selection on the library's data.
pub fn select(lib: &Library) -> Selection {
    let mut scorer = Scorer::new(lib);
    let nominal = Score::of(&scorer.cv(&Model::default()).0);
    let mut search = Search {
        thresholds: Thresholds::new(lib.data),
        scorer: &mut scorer,
        model: Model::default(),
        current: nominal,
        steps: Vec::new(),
        rejected: Vec::new(),
        solo_gain: HashMap::new(),
        last_gain: HashMap::new(),
    };
    for step in 0..MAX_TERMS {
        let trials = search.trials(step);
        let Some(trial) = search.first_acceptable(trials) else {
            break;
        };
        search.accept(trial);
    }
    tracing::debug!("forward selection done");
    search.drop_offsets_of_generic_terms();
    search.prune();
    search.challenge_names_with_generic_terms();
    let Search {
        model,
        steps,
        rejected,
        solo_gain,
        ..
    } = search;
    super::finish::finish(
        lib,
        &mut scorer,
        model,
        steps,
        rejected,
        &solo_gain,
        nominal.total(),
    )
}

impl Search<'_, '_> {
    fn data(&self) -> &FitData<'_> {
        self.scorer.data
    }

    fn gain(&self, score: &Score) -> f64 {
        log_gain(self.scorer.data, &self.current, score)
    }

    fn trial(&mut self, model: Model, term: Option<Term>, label: String, wind: bool) -> Trial {
        let (cv, a) = self.scorer.cv(&model);
        Trial {
            score: Score::of(&cv),
            model,
            label,
            term,
            wind,
            cv,
            spans: a.spans,
        }
    }

    fn remember(&mut self, step: usize, term: Term, score: &Score) {
        let g = self.gain(score);
        if step == 0 {
            self.solo_gain.insert(term, g);
        }
        self.last_gain.insert(term, g);
    }

    /// Every candidate step from the current model, best first.
    fn trials(&mut self, step: usize) -> Vec<Trial> {
        let mut trials = Vec::new();
        let mut screened: Vec<(f64, Model)> = Vec::new();
        let terms = self.scorer.lib.terms();
        for t in &terms {
            if self.model.has(t) {
                continue;
            }
            let searched = !t.hyper(self.data()).is_empty();
            if !searched {
                let trial = self.trial(
                    self.model.with(Selected {
                        term: *t,
                        theta: Vec::new(),
                    }),
                    Some(*t),
                    t.label(),
                    false,
                );
                tracing::debug!(step, term = %t.label(), gain = self.gain(&trial.score), "candidate");
                self.remember(step, *t, &trial.score);
                trials.push(trial);
                continue;
            }
            // nonlinear laws are searched at the first two steps (an effect masked by another
            // shows once that one is in), later only if they helped at their last search
            if step > 1
                && self.last_gain.get(t).copied().unwrap_or(0.0) < 0.25 * self.thresholds.log_gain
            {
                continue;
            }
            // screen with centre-only columns; the best few are refined below
            let theta = self.scorer.search(&self.model, *t);
            let screened_model = self.model.with(Selected { term: *t, theta });
            self.scorer.lib.set_smoothed(false);
            let score = Score::of(&self.scorer.cv(&screened_model).0);
            self.scorer.lib.set_smoothed(true);
            self.remember(step, *t, &score);
            screened.push((self.gain(&score), screened_model));
        }
        screened.sort_by(|a, b| b.0.total_cmp(&a.0));
        for (_, screened_model) in screened.into_iter().take(REFINED_PER_STEP) {
            let Some(last) = screened_model.terms.last().cloned() else {
                continue;
            };
            let theta = self
                .scorer
                .refine_theta(&self.model, last.term, None, &last.theta, false);
            let trial = self.trial(
                self.model.with(Selected {
                    term: last.term,
                    theta,
                }),
                Some(last.term),
                last.term.label(),
                false,
            );
            tracing::debug!(step, term = %last.term.label(), gain = self.gain(&trial.score), "candidate");
            self.remember(step, last.term, &trial.score);
            trials.push(trial);
        }
        trials.extend(self.wind_trials());
        trials.sort_by(|a, b| self.gain(&b.score).total_cmp(&self.gain(&a.score)));
        trials
    }

    /// A steady wind acting through a drag law: for rotor drag (linear in the air velocity) the
    /// wind enters linearly, k col(v - w) = k col(v) - (k w) . d col / d v, and is estimated with
    /// its held-out score in one least-squares fit; for body drag it is searched from that
    /// estimate. A model that already holds a drag law without wind gets the wind alone.
    fn wind_trials(&mut self) -> Vec<Trial> {
        if self.model.wind_w.is_some() || !self.scorer.lib.horizontal_motion_known() {
            return Vec::new();
        }
        let mut out = Vec::new();
        if self.model.uses_wind() {
            // searched with centre-only columns (cheap), scored with smoothed ones
            let mut m = self.model.clone();
            self.scorer.lib.set_smoothed(false);
            m.wind_w = Some(self.scorer.profile_wind(&self.model, None, 60, None));
            self.scorer.lib.set_smoothed(true);
            out.push(self.trial(m, None, "wind".into(), true));
        }
        let mut linear_wind = None;
        if !self.model.has(&Term::RotorDrag) {
            let base = self.model.with(Selected {
                term: Term::RotorDrag,
                theta: Vec::new(),
            });
            let (cv, spans) = self.scorer.cv_with_wind_columns(&base, Term::RotorDrag);
            let p = cv.theta.len();
            if p < 3 {
                return out; // no rotor-drag column (cannot happen with a drag law in the library)
            }
            let se = cv.std_errors();
            let k = cv.theta[p - 3];
            let wind = Vec3::new(cv.theta[p - 2] / k, cv.theta[p - 1] / k, 0.0);
            // a wind the linear fit cannot see (|t| < 2 on both components) is not searched
            // further through body drag
            let seen = (p - 2..p).any(|j| (cv.theta[j] / se[j].max(1e-300)).abs() >= 2.0);
            if wind.iter().all(|x| x.is_finite()) && seen {
                linear_wind = Some(wind);
                let mut m = base;
                m.wind_w = Some(wind);
                out.push(Trial {
                    score: Score::of(&cv),
                    model: m,
                    label: "wind + rotor_drag".into(),
                    term: Some(Term::RotorDrag),
                    wind: true,
                    cv,
                    spans,
                });
            }
        }
        if let Some(start) = linear_wind
            && !self.model.has(&Term::BodyDrag)
        {
            let base = self.model.with(Selected {
                term: Term::BodyDrag,
                theta: Vec::new(),
            });
            // searched with centre-only columns (cheap), scored with smoothed ones
            self.scorer.lib.set_smoothed(false);
            let wind = self.scorer.profile_wind(&base, None, 40, Some(start));
            self.scorer.lib.set_smoothed(true);
            let mut m = base;
            m.wind_w = Some(wind);
            out.push(self.trial(m, Some(Term::BodyDrag), "wind + body_drag".into(), true));
        }
        out
    }

    /// The best trial that passes the thresholds and the checks, recording why others failed.
    fn first_acceptable(&mut self, trials: Vec<Trial>) -> Option<Trial> {
        for trial in trials.into_iter().take(CHECKED_PER_STEP) {
            let data = self.scorer.data;
            if !self.thresholds.passed_by(data, &self.current, &trial.score) {
                return None;
            }
            // a generic term that explains most but not clearly enough stops the selection: a
            // name below it would be a name for less than an unnamed signal explains
            if trial.term.is_some_and(|t| t.is_generic())
                && noise_gain(data, &self.current, &trial.score)
                    < GENERIC_NOISE_FACTOR * self.thresholds.noise_gain
            {
                return None;
            }
            let verdict = check(self.scorer, &self.current, &trial)
                .and_then(|()| nonlinear_significance(self.scorer, &self.model, &trial));
            match verdict {
                Ok(()) => return Some(trial),
                Err(why) => {
                    if !self.rejected.iter().any(|(l, _)| *l == trial.label) {
                        self.rejected.push((trial.label.clone(), why));
                    }
                }
            }
        }
        None
    }

    fn accept(&mut self, trial: Trial) {
        let score = trial.score;
        self.steps.push(Step {
            added: trial.label.clone(),
            heldout_sse_before: self.current.total(),
            heldout_sse_after: score.total(),
            log_gain: self.gain(&score),
        });
        tracing::info!(step = self.steps.len(), added = %trial.label, gain = self.gain(&score), "selection step");
        self.model = refine(self.scorer, trial.model);
        self.current = Score::of(&self.scorer.cv(&self.model).0);
    }

    /// A named term that is needed only for the mean of generic terms (e.g. a constant force
    /// that is the mean of a force growing with speed squared) is dropped: with the generic terms
    /// keeping their means the model explains as much without it.
    fn drop_offsets_of_generic_terms(&mut self) {
        if !self
            .model
            .terms
            .iter()
            .any(|s| s.term.with_mean() != s.term)
        {
            return;
        }
        let with_means = |m: &Model| Model {
            terms: m
                .terms
                .iter()
                .map(|s| Selected {
                    term: s.term.with_mean(),
                    theta: s.theta.clone(),
                })
                .collect(),
            wind_w: m.wind_w,
        };
        for t in self.named_terms() {
            let without = with_means(&self.model.without(&t));
            let without = Score::of(&self.scorer.cv(&without).0);
            let full = Score::of(&self.scorer.cv(&self.model).0);
            if log_gain(self.scorer.data, &without, &full) < self.thresholds.log_gain {
                self.reject(
                    t,
                    "explained as well by the means of the generic terms (no named effect needed)",
                );
            }
        }
    }

    /// Backward elimination: a term whose removal no longer costs what a step must gain (a
    /// generic term made redundant by a later named effect, say) is dropped.
    fn prune(&mut self) {
        let mut changed = true;
        while changed {
            changed = false;
            let full = Score::of(&self.scorer.cv(&self.model).0);
            let mut order: Vec<Term> = self.model.terms.iter().map(|s| s.term).collect();
            order.sort_by_key(|t| !t.is_generic()); // generic terms first
            for t in order {
                let without = Score::of(&self.scorer.cv(&self.model.without(&t)).0);
                if !self.thresholds.passed_by(self.scorer.data, &without, &full) {
                    self.reject(t, "redundant once the other terms are in");
                    changed = true;
                    break;
                }
            }
        }
        self.current = Score::of(&self.scorer.cv(&self.model).0);
    }

    /// A name must win on held-out data against the best generic term: each named term is
    /// swapped for every generic term (signals centred, and with their mean kept, since a named
    /// effect also explains a mean), and one that explains nearly as much (the [`AMBIGUITY`]
    /// fraction: the two cannot be told apart) replaces it.
    fn challenge_names_with_generic_terms(&mut self) {
        let generic: Vec<Term> = self
            .scorer
            .lib
            .terms()
            .into_iter()
            .filter(Term::is_generic)
            .flat_map(|t| [t, t.with_mean()])
            .collect();
        for t in self.named_terms() {
            let reduced = self.model.without(&t);
            let base = Score::of(&self.scorer.cv(&reduced).0);
            let named = log_gain(self.scorer.data, &base, &self.current);
            let mut best: Option<(f64, Term)> = None;
            for g in &generic {
                if reduced.has(g) {
                    continue;
                }
                let m = reduced.with(Selected {
                    term: *g,
                    theta: Vec::new(),
                });
                let gain = log_gain(self.scorer.data, &base, &Score::of(&self.scorer.cv(&m).0));
                if best.is_none_or(|(b, _)| gain > b) {
                    best = Some((gain, *g));
                }
            }
            // a generic column parallel to the named law's is that law seen through one signal
            // (a linear drag along the only axis flown, say): the name stands
            if let Some((gain, g)) = best
                && gain >= AMBIGUITY * named
                && self.largest_cosine(t, g) < SAME_DIRECTION
            {
                self.rejected.push((
                    t.label(),
                    format!(
                        "a generic term explains as much on held-out data ({}): no name is supported",
                        g.label()
                    ),
                ));
                self.model = reduced.with(Selected {
                    term: g,
                    theta: Vec::new(),
                });
                if !self.model.uses_wind() {
                    self.model.wind_w = None;
                }
                self.current = Score::of(&self.scorer.cv(&self.model).0);
            }
        }
    }

    /// The largest |cosine| between a column of named term `t` (at the model's parameters) and
    /// the column of generic term `g`, over all points and axes (weighted).
    fn largest_cosine(&mut self, t: Term, g: Term) -> f64 {
        let wind = self.model.wind();
        let Some(selected) = self.model.terms.iter().find(|s| s.term == t).cloned() else {
            return 0.0;
        };
        let named = self.scorer.columns(&selected, &wind);
        let generic = self.scorer.columns(
            &Selected {
                term: g,
                theta: Vec::new(),
            },
            &wind,
        );
        let all = 0..self.scorer.data.len();
        let mut largest: f64 = 0.0;
        for a in named.free.iter().chain(named.fixed.iter()) {
            for b in &generic.free {
                let cos = a.dot(b, all.clone())
                    / (a.dot(a, all.clone()) * b.dot(b, all.clone()))
                        .sqrt()
                        .max(1e-300);
                largest = largest.max(cos.abs());
            }
        }
        largest
    }

    fn named_terms(&self) -> Vec<Term> {
        self.model
            .terms
            .iter()
            .filter(|s| !s.term.is_generic())
            .map(|s| s.term)
            .collect()
    }

    fn reject(&mut self, t: Term, why: &str) {
        tracing::debug!(term = %t.label(), why, "dropped");
        self.rejected.push((t.label(), why.into()));
        self.model = self.model.without(&t);
        if !self.model.uses_wind() {
            self.model.wind_w = None;
        }
    }
}

/// The added term's coefficients in a trial (its span is the last).
fn added_coefficients(trial: &Trial) -> (usize, Vec<f64>) {
    let count = trial.spans.last().map_or(0, |s| s.1);
    let offset: usize = trial.spans[..trial.spans.len().saturating_sub(1)]
        .iter()
        .map(|s| s.1)
        .sum();
    (
        offset,
        (offset..offset + count)
            .map(|i| trial.cv.theta[i])
            .collect(),
    )
}

/// A wind must earn its place: the same model in calm air must explain clearly less.
fn wind_needed(scorer: &mut Scorer, trial: &Trial) -> Result<(), String> {
    if !trial.wind {
        return Ok(());
    }
    let mut calm = trial.model.clone();
    calm.wind_w = None;
    let calm_score = Score::of(&scorer.cv(&calm).0);
    let t = Thresholds::new(scorer.data);
    let wind = trial.model.wind();
    if !t.passed_by(scorer.data, &calm_score, &trial.score) {
        return Err(format!(
            "the wind ({:.2} m/s) explains no more than the same drag in calm air",
            wind.norm()
        ));
    }
    // a wind is fixed in W and acts through the drag law; a horizontal force fixed in B,
    // constant or proportional to the thrust (a thrust line tilted against the IMU), is not a
    // wind: the wind must explain clearly more than the calm drag with those forces
    let mut body_force = calm;
    for term in [
        Term::Generic(Generic::ForceBias(0)),
        Term::Generic(Generic::ForceBias(1)),
        Term::Generic(Generic::ThrustTilt(0)),
        Term::Generic(Generic::ThrustTilt(1)),
    ] {
        body_force = body_force.with(Selected {
            term,
            theta: Vec::new(),
        });
    }
    let body_score = Score::of(&scorer.cv(&body_force).0);
    if !t.passed_by(scorer.data, &body_score, &trial.score) {
        return Err(format!(
            "the wind ({:.2} m/s) explains no more than the same drag in calm air plus a horizontal body-frame force (constant, and proportional to the thrust)",
            wind.norm()
        ));
    }
    // its size against its jackknife standard error (the wind re-fitted without each block)
    let along = wind / wind.norm().max(1e-12);
    let folds: Vec<Vec<f64>> = (0..scorer.data.blocks.len())
        .map(|b| {
            vec![
                scorer
                    .profile_wind(&trial.model, Some(b), 25, Some(wind))
                    .dot(&along),
            ]
        })
        .collect();
    let t_wind = wind.norm() / jackknife(&folds)[0].max(1e-300);
    if t_wind < MIN_T {
        return Err(format!(
            "the wind ({:.2} m/s) is not significant: |t| = {t_wind:.1} < {MIN_T}",
            wind.norm()
        ));
    }
    Ok(())
}

/// No informed axis may get clearly worse on held-out data when a named effect is added.
fn no_axis_worse(data: &FitData, before: &Score, trial: &Trial) -> Result<(), String> {
    let noise_floor = Thresholds::new(data).noise_gain / data.informed().count().max(1) as f64;
    for a in data.informed() {
        let loss = (trial.score.0[a] / before.0[a].max(1e-300)).ln();
        let loss_noise = (trial.score.0[a] - before.0[a]) * data.noise_units(a);
        if loss > MAX_AXIS_LOSS && loss_noise > noise_floor {
            return Err(format!(
                "makes {} worse on held-out data ({:+.0} %): the effect does not fit that axis",
                super::residual::AXES[a],
                100.0 * (loss.exp() - 1.0)
            ));
        }
    }
    Ok(())
}

/// Significance and plausibility of the term a trial adds.
fn check(scorer: &mut Scorer, before: &Score, trial: &Trial) -> Result<(), String> {
    if trial.term.is_none_or(|t| !t.is_generic()) {
        no_axis_worse(scorer.data, before, trial)?;
    }
    wind_needed(scorer, trial)?;
    let lib = scorer.lib;
    let Some(term) = trial.term else {
        return within_thrust(scorer, trial);
    };
    if term.is_generic() {
        return Ok(());
    }
    let (offset, coef) = added_coefficients(trial);
    if !coef.is_empty() {
        let se = trial.cv.std_errors();
        let t = coef
            .iter()
            .enumerate()
            .map(|(k, c)| (c / se[offset + k].max(1e-300)).abs())
            .fold(0.0, f64::max);
        if t < MIN_T {
            return Err(format!("not significant: |t| = {t:.1} < {MIN_T}"));
        }
    }
    let theta = trial
        .model
        .terms
        .last()
        .map_or(Vec::new(), |s| s.theta.clone());
    for (h, x) in term.hyper(lib.data).iter().zip(&theta) {
        let to = |v: f64| if h.log { v.ln() } else { v };
        let at = (to(*x) - to(h.lo)) / (to(h.hi) - to(h.lo));
        if !(EDGE..=1.0 - EDGE).contains(&at) {
            return Err(format!(
                "{} = {x:.4} {} sits at the edge of its search range [{}, {}]",
                h.name, h.unit, h.lo, h.hi
            ));
        }
    }
    let params = lib.parameters(&term, &coef, &theta);
    lib.plausible(&term, &params)?;
    within_thrust(scorer, trial)
}

/// The physical bound of every effect: the force it adds at any fit point must be one the
/// vehicle's rotors could have held (no more than the largest total thrust in the logs).
fn within_thrust(scorer: &mut Scorer, trial: &Trial) -> Result<(), String> {
    let Some(last) = trial.model.terms.last() else {
        return Ok(());
    };
    let wind = trial.model.wind();
    let cols = scorer.columns(last, &wind);
    let (_, coef) = added_coefficients(trial);
    let data = scorer.data;
    let w = data.weights;
    let mut largest: f64 = 0.0;
    for p in 0..data.len() {
        let mut f = Vec3::zeros();
        for a in 0..3 {
            if w[a] == 0.0 {
                continue;
            }
            let mut v = cols.fixed.as_ref().map_or(0.0, |c| c.at(p, a));
            for (c, k) in cols.free.iter().zip(&coef) {
                v += c.at(p, a) * k;
            }
            f[a] = v / w[a];
        }
        largest = largest.max(f.norm());
    }
    let capacity = scorer.lib.thrust_capacity_n();
    if largest > capacity {
        let what = if trial.wind {
            format!(" (wind {:.1} m/s)", wind.norm())
        } else {
            String::new()
        };
        return Err(format!(
            "needs a force of {largest:.1} N{what}, more than the rotors ever gave in these logs ({capacity:.1} N)"
        ));
    }
    Ok(())
}

/// The size of a law set by its nonlinear parameter, zero when the effect vanishes (for the
/// significance test), or `None` when no parameter value means "no effect".
fn effect_size(term: &Term, theta: &[f64]) -> Option<f64> {
    let x = *theta.first()?;
    match term {
        Term::MotorLag
        | Term::TiltLag(_)
        | Term::TiltBacklash(_)
        | Term::TiltBias(_)
        | Term::VoltageSag
        | Term::GroundCheesemanBennett => Some(x),
        // no limit is an infinite rate
        Term::TiltRateLimit(_) => Some(1.0 / x),
        // laws whose every parameter value is an effect of some size
        Term::GroundSanchezCuevas | Term::Ceiling => None,
        // linear terms have no nonlinear parameter
        Term::AccelBias
        | Term::ThrustCoefficient
        | Term::Mass
        | Term::RotorThrustLoss(_)
        | Term::ComOffset
        | Term::RotorDrag
        | Term::BodyDrag
        | Term::Inflow
        | Term::ThrustAxisTilt
        | Term::ThrustCurve
        | Term::Generic(_) => None,
    }
}

/// Jackknife t-test of a fixed-gain law's size: its nonlinear parameter re-fitted without each
/// block in turn.
fn nonlinear_significance(scorer: &mut Scorer, base: &Model, trial: &Trial) -> Result<(), String> {
    let Some(last) = trial.model.terms.last() else {
        return Ok(());
    };
    let Some(size) = effect_size(&last.term, &last.theta) else {
        return Ok(());
    };
    if trial.spans.last().is_some_and(|s| s.1 > 0) {
        return Ok(()); // its linear coefficient was tested already
    }
    let folds: Vec<Vec<f64>> = (0..scorer.data.blocks.len())
        .map(|b| {
            let theta = scorer.refine_theta(base, last.term, Some(b), &last.theta, true);
            vec![effect_size(&last.term, &theta).unwrap_or(f64::NAN)]
        })
        .collect();
    let se = jackknife(&folds)[0];
    let t = size.abs() / se.max(1e-300);
    if t < MIN_T {
        return Err(format!("not significant: |t| = {t:.1} < {MIN_T}"));
    }
    Ok(())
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
        model.wind_w = Some(scorer.profile_wind(&model, None, 30, None));
    }
    model
}

/// A weighted value back in physical units (0 on axes that are not fitted).
pub(super) fn unweighted(p: &[f64; 6], w: &[f64; 6]) -> [f64; 6] {
    std::array::from_fn(|a| if w[a] > 0.0 { p[a] / w[a] } else { 0.0 })
}
