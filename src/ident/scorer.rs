//! Scoring of candidate models: their columns assembled from the library, the normal
//! equations per cross-validation block, and the searches of nonlinear parameters (grid, golden
//! section, Nelder-Mead for the wind) on the fit to all data.

use std::collections::HashMap;

use nalgebra::DVector;

use super::candidates::{Generic, Library, Term, TermColumns};
use super::fit::{
    BlockStats, Col, CrossValidation, block_stats, cross_validate, golden_section, nelder_mead,
    pooled, solve,
};
use super::residual::FitData;
use crate::model::Vec3;

/// Golden-section steps after the grid of a nonlinear search (centre-only columns), and then
/// with smoothed columns in a narrower bracket.
const GOLDEN_STEPS: usize = 8;
const REFINE_STEPS: usize = 7;
/// Columns of drag terms kept per wind visited (a wind search visits many).
const WIND_COLUMNS_KEPT: usize = 6;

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
    pub fn wind(&self) -> Vec3 {
        self.wind_w.unwrap_or_else(Vec3::zeros)
    }

    pub fn has(&self, t: &Term) -> bool {
        self.terms
            .iter()
            .any(|s| s.term == *t || s.term.excludes(t))
    }

    pub fn without(&self, t: &Term) -> Model {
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

    pub fn with(&self, s: Selected) -> Model {
        let mut m = self.clone();
        m.terms.push(s);
        m
    }

    pub fn uses_wind(&self) -> bool {
        self.terms.iter().any(|s| s.term.uses_wind())
    }
}

/// Scores models on one data set.
pub struct Scorer<'a> {
    pub lib: &'a Library<'a>,
    pub data: &'a FitData<'a>,
    /// The residual, weighted.
    pub y: Vec<[f64; 6]>,
    cache: HashMap<(Term, Vec<u64>), TermColumns>,
    /// Cache keys of wind-dependent columns, oldest first.
    wind_keys: Vec<(Term, Vec<u64>)>,
}

/// Columns and fixed offset of a model, ready for the normal equations.
pub struct Assembled {
    pub cols: Vec<Col>,
    /// (term index in the model, number of free columns)
    pub spans: Vec<(usize, usize)>,
    /// The weighted residual minus the fixed contributions.
    pub y: Vec<[f64; 6]>,
}

fn key(theta: &[f64], wind: &Vec3, uses_wind: bool) -> Vec<u64> {
    let mut k: Vec<u64> = theta.iter().map(|x| x.to_bits()).collect();
    if uses_wind {
        k.extend(wind.iter().map(|x| x.to_bits()));
    }
    k
}

impl<'a> Scorer<'a> {
    pub fn new(lib: &'a Library<'a>) -> Scorer<'a> {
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
            wind_keys: Vec::new(),
        }
    }

    /// Columns of a term, cached for linear terms (their columns never change).
    pub fn columns(&mut self, s: &Selected, wind: &Vec3) -> TermColumns {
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
        // single-axis generic columns are cheap to rebuild and many: not kept; a wind search
        // visits many winds: only the latest few of a drag term are kept
        if uses {
            self.wind_keys.push(k.clone());
            if self.wind_keys.len() > WIND_COLUMNS_KEPT {
                let old = self.wind_keys.remove(0);
                self.cache.remove(&old);
            }
        }
        if !matches!(
            s.term,
            Term::Generic(Generic::Signal(..)) | Term::Generic(Generic::SignalWithMean(..))
        ) {
            self.cache.insert(k, c.clone());
        }
        c
    }

    pub fn assemble(&mut self, m: &Model) -> Assembled {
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

    pub fn cv(&mut self, m: &Model) -> (CrossValidation, Assembled) {
        let a = self.assemble(m);
        (cross_validate(&self.stats(&a)), a)
    }

    /// Fitted (not held-out) sum of squares of `m` over the blocks not in `skip`.
    pub fn fitted(&mut self, m: &Model, skip: Option<usize>) -> f64 {
        let a = self.assemble(m);
        let total = pooled(&self.stats(&a), skip);
        total.sse(&solve(&total.xtx, &total.xty))
    }

    /// The base model's assembled columns and normal equations over all data, for searches
    /// that add one term at many trial parameters.
    pub fn base_fit(&mut self, base: &Model) -> BaseFit {
        let a = self.assemble(base);
        let all = 0..self.data.len();
        let p = a.cols.len();
        let mut xtx = nalgebra::DMatrix::zeros(p, p);
        let mut xty = DVector::zeros(p);
        for i in 0..p {
            xty[i] = a.cols[i].dot_y(&a.y, all.clone());
            for j in 0..=i {
                let d = a.cols[i].dot(&a.cols[j], all.clone());
                xtx[(i, j)] = d;
                xtx[(j, i)] = d;
            }
        }
        let yty =
            a.y.iter()
                .map(|v| v.iter().map(|x| x * x).sum::<f64>())
                .sum();
        BaseFit { a, xtx, xty, yty }
    }

    /// Fitted sum of squares of the base plus `term` at `theta`, over all data.
    pub fn fitted_extended(
        &mut self,
        base: &BaseFit,
        term: Term,
        theta: &[f64],
        wind: &Vec3,
    ) -> f64 {
        let c = self.lib.columns(&term, theta, wind);
        let all = 0..self.data.len();
        let (p, q) = (base.a.cols.len(), c.free.len());
        let mut xtx = nalgebra::DMatrix::zeros(p + q, p + q);
        xtx.view_mut((0, 0), (p, p)).copy_from(&base.xtx);
        let mut xty = DVector::zeros(p + q);
        xty.rows_mut(0, p).copy_from(&base.xty);
        let mut yty = base.yty;
        if let Some(o) = &c.fixed {
            // y' = y - o: X^T y' = X^T y - X^T o, y'^T y' = y^T y - 2 y^T o + o^T o
            for i in 0..p {
                xty[i] -= base.a.cols[i].dot(o, all.clone());
            }
            yty += o.dot(o, all.clone()) - 2.0 * o.dot_y(&base.a.y, all.clone());
        }
        for (k, col) in c.free.iter().enumerate() {
            let r = p + k;
            for i in 0..p {
                let d = col.dot(&base.a.cols[i], all.clone());
                xtx[(r, i)] = d;
                xtx[(i, r)] = d;
            }
            for (k2, col2) in c.free.iter().enumerate().take(k + 1) {
                let d = col.dot(col2, all.clone());
                xtx[(r, p + k2)] = d;
                xtx[(p + k2, r)] = d;
            }
            xty[r] = col.dot_y(&base.a.y, all.clone())
                - c.fixed.as_ref().map_or(0.0, |o| col.dot(o, all.clone()));
        }
        let t = solve(&xtx, &xty);
        (yty - 2.0 * t.dot(&xty) + t.dot(&(&xtx * &t))).max(0.0)
    }

    /// Best nonlinear parameters of `term` added to `base` (grid, then golden section), fitted
    /// on all blocks but `skip`. `around` narrows the search to a bracket about a known value.
    pub fn profile(
        &mut self,
        base: &Model,
        term: Term,
        skip: Option<usize>,
        around: Option<&[f64]>,
    ) -> Vec<f64> {
        let theta = match around {
            Some(a) => a.to_vec(),
            None => self.search(base, term),
        };
        self.refine_theta(base, term, skip, &theta, around.is_some())
    }

    /// The search coordinate of a term's first nonlinear parameter.
    pub fn coordinate(&self, term: Term) -> Option<SearchAxis> {
        let h = term.hyper(self.data).first().copied()?;
        let to: fn(f64) -> f64 = if h.log { f64::ln } else { |x| x };
        let from: fn(f64) -> f64 = if h.log { f64::exp } else { |x| x };
        let (lo, hi) = (to(h.lo), to(h.hi));
        Some(SearchAxis {
            to,
            from,
            lo,
            hi,
            span: (hi - lo) / (h.grid.max(3) - 1) as f64,
        })
    }

    /// Grid search of a term's nonlinear parameter on all data with centre-only columns
    /// (cheap), then a few golden-section steps between the grid neighbours;
    /// [`Scorer::refine_theta`] refines the best candidates with smoothed columns.
    pub fn search(&mut self, base: &Model, term: Term) -> Vec<f64> {
        let Some(SearchAxis {
            from, lo, hi, span, ..
        }) = self.coordinate(term)
        else {
            return Vec::new();
        };
        self.lib.set_smoothed(false);
        let fit = self.base_fit(base);
        let wind = base.wind();
        let objective = |x: f64, me: &mut Scorer| me.fitted_extended(&fit, term, &[from(x)], &wind);
        let grid: Vec<f64> = std::iter::successors(Some(lo), |x| Some(x + span))
            .take_while(|x| *x <= hi + 0.5 * span)
            .collect();
        let values: Vec<f64> = grid.iter().map(|x| objective(*x, self)).collect();
        let best = (0..grid.len())
            .min_by(|a, b| values[*a].total_cmp(&values[*b]))
            .unwrap_or(0);
        let (a, b) = (
            grid[best.saturating_sub(1)],
            grid[(best + 1).min(grid.len() - 1)],
        );
        let (x, _) = golden_section(&mut |x| objective(x, self), a, b, GOLDEN_STEPS);
        self.lib.set_smoothed(true);
        vec![from(x)]
    }

    /// Golden-section refinement with smoothed columns in a bracket about `theta` (a quarter of
    /// the grid spacing on each side after a search, a whole spacing when re-fitting), fitted on
    /// all blocks but `skip`.
    pub fn refine_theta(
        &mut self,
        base: &Model,
        term: Term,
        skip: Option<usize>,
        theta: &[f64],
        wide: bool,
    ) -> Vec<f64> {
        let (Some(axis), Some(c)) = (self.coordinate(term), theta.first()) else {
            return theta.to_vec();
        };
        let SearchAxis {
            to,
            from,
            lo,
            hi,
            span,
        } = axis;
        let objective = |x: f64, me: &mut Scorer| {
            me.fitted(
                &base.with(Selected {
                    term,
                    theta: vec![from(x)],
                }),
                skip,
            )
        };
        let half = if wide { span } else { 0.25 * span };
        let x = to(*c);
        let (a, b) = ((x - half).max(lo), (x + half).min(hi));
        let (x, _) = golden_section(&mut |x| objective(x, self), a, b, REFINE_STEPS);
        vec![from(x)]
    }

    /// Best wind (north, west) for the drag terms of `m`, fitted on all blocks but `skip`,
    /// from `start` (else the model's wind, else calm).
    pub fn profile_wind(
        &mut self,
        m: &Model,
        skip: Option<usize>,
        iterations: usize,
        start: Option<Vec3>,
    ) -> Vec3 {
        let from = start.unwrap_or_else(|| m.wind());
        let step = if m.wind_w.is_some() || start.is_some() {
            0.1 * from.norm().max(1.0)
        } else {
            2.0
        };
        let (best, _) = nelder_mead(
            &mut |w| {
                let mut trial = m.clone();
                trial.wind_w = Some(Vec3::new(w[0], w[1], 0.0));
                self.fitted(&trial, skip)
            },
            &[from.x, from.y],
            step,
            iterations,
        );
        Vec3::new(best[0], best[1], 0.0)
    }

    /// Cross-validation of `m` (in calm air) plus the two columns through which a horizontal
    /// wind enters `drag`, a law linear in the air velocity: with v_air = v - w,
    /// col(w) = col(0) + w_x (col(e_x) - col(0)) + w_y (col(e_y) - col(0)), so the fitted
    /// coefficients are (k, k w_x, k w_y), the last three. Returns the spans of `m`.
    pub fn cv_with_wind_columns(
        &mut self,
        m: &Model,
        drag: Term,
    ) -> (CrossValidation, Vec<(usize, usize)>) {
        let mut a = self.assemble(m);
        let calm = self.lib.columns(&drag, &[], &Vec3::zeros());
        for axis in [Vec3::x(), Vec3::y()] {
            let windy = self.lib.columns(&drag, &[], &axis);
            if let (Some(w), Some(c)) = (windy.free.first(), calm.free.first()) {
                a.cols.push(w.minus(c));
            }
        }
        (cross_validate(&self.stats(&a)), a.spans)
    }
}

/// The coordinate a nonlinear parameter is searched in (log or linear), with its range and
/// grid spacing in that coordinate.
pub struct SearchAxis {
    to: fn(f64) -> f64,
    from: fn(f64) -> f64,
    lo: f64,
    hi: f64,
    span: f64,
}

/// A base model's assembled columns and normal equations over all data.
pub struct BaseFit {
    a: Assembled,
    xtx: nalgebra::DMatrix<f64>,
    xty: DVector<f64>,
    yty: f64,
}
