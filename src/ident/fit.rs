//! Weighted least squares on the residual with contiguous-block cross-validation and
//! delete-one-block jackknife standard errors.
//!
//! Columns and the residual are stored already divided by the noise scale of each axis, so the
//! fit minimises the sum over points and axes of (residual / noise)^2. A column either spans all
//! six axes or only one (generic signals), which keeps a large library cheap.

use std::ops::Range;

use nalgebra::{DMatrix, DVector};

/// One regressor: a 6-axis wrench per point, or a scalar on one axis.
#[derive(Clone, Debug, PartialEq)]
pub enum Col {
    Full(Vec<[f64; 6]>),
    Axis(usize, Vec<f64>),
}

impl Col {
    /// The column with each axis multiplied by `w`.
    pub fn weighted(self, w: &[f64; 6]) -> Col {
        match self {
            Col::Full(mut v) => {
                for p in &mut v {
                    for a in 0..6 {
                        p[a] *= w[a];
                    }
                }
                Col::Full(v)
            }
            Col::Axis(a, mut v) => {
                for x in &mut v {
                    *x *= w[a];
                }
                Col::Axis(a, v)
            }
        }
    }

    /// Value on axis `a` at point `p`.
    pub fn at(&self, p: usize, a: usize) -> f64 {
        match self {
            Col::Full(v) => v[p][a],
            Col::Axis(b, v) => {
                if *b == a {
                    v[p]
                } else {
                    0.0
                }
            }
        }
    }

    /// Sum over points in `r` and axes of self * other.
    pub fn dot(&self, other: &Col, r: Range<usize>) -> f64 {
        match (self, other) {
            (Col::Full(a), Col::Full(b)) => a[r.clone()]
                .iter()
                .zip(&b[r])
                .map(|(x, y)| (0..6).map(|k| x[k] * y[k]).sum::<f64>())
                .sum(),
            (Col::Full(a), Col::Axis(k, b)) | (Col::Axis(k, b), Col::Full(a)) => {
                a[r.clone()].iter().zip(&b[r]).map(|(x, y)| x[*k] * y).sum()
            }
            (Col::Axis(i, a), Col::Axis(j, b)) => {
                if i == j {
                    a[r.clone()].iter().zip(&b[r]).map(|(x, y)| x * y).sum()
                } else {
                    0.0
                }
            }
        }
    }

    /// Sum over points in `r` and axes of self * y.
    pub fn dot_y(&self, y: &[[f64; 6]], r: Range<usize>) -> f64 {
        match self {
            Col::Full(a) => a[r.clone()]
                .iter()
                .zip(&y[r])
                .map(|(x, y)| (0..6).map(|k| x[k] * y[k]).sum::<f64>())
                .sum(),
            Col::Axis(k, a) => a[r.clone()].iter().zip(&y[r]).map(|(x, y)| x * y[*k]).sum(),
        }
    }

    /// y[p] -= k * self[p] for all points.
    pub fn subtract_from(&self, y: &mut [[f64; 6]], k: f64) {
        match self {
            Col::Full(a) => {
                for (yp, xp) in y.iter_mut().zip(a) {
                    for j in 0..6 {
                        yp[j] -= k * xp[j];
                    }
                }
            }
            Col::Axis(j, a) => {
                for (yp, x) in y.iter_mut().zip(a) {
                    yp[*j] -= k * x;
                }
            }
        }
    }

    /// self - other, point by point (both over the same points).
    pub fn minus(&self, other: &Col) -> Col {
        let n = match self {
            Col::Full(v) => v.len(),
            Col::Axis(_, v) => v.len(),
        };
        Col::Full(
            (0..n)
                .map(|p| std::array::from_fn(|a| self.at(p, a) - other.at(p, a)))
                .collect(),
        )
    }

    /// Per-axis sums over points in `r` of self * other.
    pub fn dot_axes(&self, other: &Col, r: Range<usize>) -> [f64; 6] {
        let mut out = [0.0; 6];
        match (self, other) {
            (Col::Full(a), Col::Full(b)) => {
                for (x, y) in a[r.clone()].iter().zip(&b[r]) {
                    for k in 0..6 {
                        out[k] += x[k] * y[k];
                    }
                }
            }
            (Col::Full(a), Col::Axis(k, b)) | (Col::Axis(k, b), Col::Full(a)) => {
                out[*k] = a[r.clone()].iter().zip(&b[r]).map(|(x, y)| x[*k] * y).sum();
            }
            (Col::Axis(i, a), Col::Axis(j, b)) => {
                if i == j {
                    out[*i] = a[r.clone()].iter().zip(&b[r]).map(|(x, y)| x * y).sum();
                }
            }
        }
        out
    }

    /// Per-axis sums over points in `r` of self * y.
    pub fn dot_y_axes(&self, y: &[[f64; 6]], r: Range<usize>) -> [f64; 6] {
        let mut out = [0.0; 6];
        match self {
            Col::Full(a) => {
                for (x, y) in a[r.clone()].iter().zip(&y[r]) {
                    for k in 0..6 {
                        out[k] += x[k] * y[k];
                    }
                }
            }
            Col::Axis(k, a) => {
                out[*k] = a[r.clone()].iter().zip(&y[r]).map(|(x, y)| x * y[*k]).sum();
            }
        }
        out
    }
}

/// X^T X, X^T y and y^T y of one block and one residual axis.
#[derive(Clone, Debug, PartialEq)]
pub struct NormalEquations {
    pub xtx: DMatrix<f64>,
    pub xty: DVector<f64>,
    pub yty: f64,
}

impl NormalEquations {
    fn zeros(p: usize) -> NormalEquations {
        NormalEquations {
            xtx: DMatrix::zeros(p, p),
            xty: DVector::zeros(p),
            yty: 0.0,
        }
    }

    fn add(&mut self, other: &NormalEquations) {
        self.xtx += &other.xtx;
        self.xty += &other.xty;
        self.yty += other.yty;
    }

    /// Sum of squared residuals for coefficients `theta`.
    pub fn sse(&self, theta: &DVector<f64>) -> f64 {
        if theta.is_empty() {
            return self.yty;
        }
        (self.yty - 2.0 * theta.dot(&self.xty) + theta.dot(&(&self.xtx * theta))).max(0.0)
    }
}

/// The normal equations of one block: per residual axis (for per-axis held-out scores) and
/// summed over the axes (for the fit).
#[derive(Clone, Debug, PartialEq)]
pub struct BlockStats {
    pub axes: [NormalEquations; 6],
    pub total: NormalEquations,
}

impl BlockStats {
    /// Per-axis sums of squared residuals of this block for coefficients `theta`.
    pub fn sse_axes(&self, theta: &DVector<f64>) -> [f64; 6] {
        std::array::from_fn(|a| self.axes[a].sse(theta))
    }
}

/// Per-block statistics of columns `cols` against `y` (both weighted).
pub fn block_stats(cols: &[&Col], y: &[[f64; 6]], blocks: &[Range<usize>]) -> Vec<BlockStats> {
    let p = cols.len();
    blocks
        .iter()
        .map(|r| {
            let mut axes: [NormalEquations; 6] = std::array::from_fn(|_| NormalEquations::zeros(p));
            for v in &y[r.clone()] {
                for (a, e) in axes.iter_mut().enumerate() {
                    e.yty += v[a] * v[a];
                }
            }
            for i in 0..p {
                let xy = cols[i].dot_y_axes(y, r.clone());
                for a in 0..6 {
                    axes[a].xty[i] = xy[a];
                }
                for j in 0..=i {
                    let d = cols[i].dot_axes(cols[j], r.clone());
                    for a in 0..6 {
                        axes[a].xtx[(i, j)] = d[a];
                        axes[a].xtx[(j, i)] = d[a];
                    }
                }
            }
            let mut total = NormalEquations::zeros(p);
            for e in &axes {
                total.add(e);
            }
            BlockStats { axes, total }
        })
        .collect()
}

/// Least squares from normal equations, with columns scaled to unit norm and a tiny ridge so
/// that collinear or empty columns give finite (if meaningless) coefficients.
pub fn solve(xtx: &DMatrix<f64>, xty: &DVector<f64>) -> DVector<f64> {
    let p = xty.len();
    if p == 0 {
        return DVector::zeros(0);
    }
    let scale: Vec<f64> = (0..p)
        .map(|i| {
            let d = xtx[(i, i)];
            if d > 0.0 { 1.0 / d.sqrt() } else { 0.0 }
        })
        .collect();
    let mut a = DMatrix::zeros(p, p);
    let mut b = DVector::zeros(p);
    for i in 0..p {
        b[i] = xty[i] * scale[i];
        for j in 0..p {
            a[(i, j)] = xtx[(i, j)] * scale[i] * scale[j];
        }
        a[(i, i)] += 1e-10;
    }
    let z = match nalgebra::Cholesky::new(a.clone()) {
        Some(c) => c.solve(&b),
        None => a
            .svd(true, true)
            .solve(&b, 1e-12)
            .unwrap_or_else(|_| DVector::zeros(p)),
    };
    DVector::from_iterator(p, (0..p).map(|i| z[i] * scale[i]))
}

/// The result of contiguous-block cross-validation.
#[derive(Clone, Debug, PartialEq)]
pub struct CrossValidation {
    /// Held-out sum of squares over all blocks (weighted), per residual axis.
    pub sse_axes: [f64; 6],
    /// Coefficients fitted on all blocks.
    pub theta: DVector<f64>,
    /// Coefficients fitted without block k, for each k.
    pub fold_theta: Vec<DVector<f64>>,
}

impl CrossValidation {
    /// Held-out sum of squares over all axes (weighted).
    pub fn sse(&self) -> f64 {
        self.sse_axes.iter().sum()
    }

    /// Delete-one-block jackknife standard error of each coefficient.
    pub fn std_errors(&self) -> Vec<f64> {
        jackknife(
            &self
                .fold_theta
                .iter()
                .map(|t| t.as_slice().to_vec())
                .collect::<Vec<_>>(),
        )
    }
}

/// Jackknife standard errors of quantities computed once per deleted block.
pub fn jackknife(folds: &[Vec<f64>]) -> Vec<f64> {
    let k = folds.len();
    if k < 2 {
        return folds
            .first()
            .map_or(Vec::new(), |f| vec![f64::NAN; f.len()]);
    }
    let p = folds[0].len();
    (0..p)
        .map(|j| {
            let mean = folds.iter().map(|f| f[j]).sum::<f64>() / k as f64;
            let ss: f64 = folds.iter().map(|f| (f[j] - mean).powi(2)).sum();
            ((k - 1) as f64 / k as f64 * ss).sqrt()
        })
        .collect()
}

/// The normal equations summed over all blocks but `skip`.
pub fn pooled(stats: &[BlockStats], skip: Option<usize>) -> NormalEquations {
    let p = stats.first().map_or(0, |s| s.total.xty.len());
    let mut total = NormalEquations::zeros(p);
    for (b, s) in stats.iter().enumerate() {
        if Some(b) != skip {
            total.add(&s.total);
        }
    }
    total
}

/// Fits on all blocks but one, predicts that one, for every block.
pub fn cross_validate(stats: &[BlockStats]) -> CrossValidation {
    let total = pooled(stats, None);
    let theta = solve(&total.xtx, &total.xty);
    let mut sse_axes = [0.0; 6];
    let mut fold_theta = Vec::with_capacity(stats.len());
    for s in stats {
        let t = solve(&(&total.xtx - &s.total.xtx), &(&total.xty - &s.total.xty));
        for (acc, v) in sse_axes.iter_mut().zip(s.sse_axes(&t)) {
            *acc += v;
        }
        fold_theta.push(t);
    }
    CrossValidation {
        sse_axes,
        theta,
        fold_theta,
    }
}

/// Minimises f over [lo, hi] by golden-section search with `iterations` steps, then one
/// parabolic step through the final bracket (so that the result moves continuously with f, as
/// the jackknife needs).
pub fn golden_section(
    f: &mut dyn FnMut(f64) -> f64,
    lo: f64,
    hi: f64,
    iterations: usize,
) -> (f64, f64) {
    let g = (5f64.sqrt() - 1.0) / 2.0;
    let (mut a, mut b) = (lo, hi);
    let mut c = b - g * (b - a);
    let mut d = a + g * (b - a);
    let (mut fc, mut fd) = (f(c), f(d));
    for _ in 0..iterations {
        if fc < fd {
            b = d;
            d = c;
            fd = fc;
            c = b - g * (b - a);
            fc = f(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + g * (b - a);
            fd = f(d);
        }
    }
    let (x, fx) = if fc < fd { (c, fc) } else { (d, fd) };
    let h = 0.5 * (b - a);
    if h <= 0.0 {
        return (x, fx);
    }
    let (xl, xr) = ((x - h).max(lo), (x + h).min(hi));
    let (fl, fr) = (f(xl), f(xr));
    // vertex of the parabola through (xl, fl), (x, fx), (xr, fr)
    let num = (x - xl).powi(2) * (fx - fr) - (x - xr).powi(2) * (fx - fl);
    let den = (x - xl) * (fx - fr) - (x - xr) * (fx - fl);
    if den.abs() > 0.0 {
        let v = (x - 0.5 * num / den).clamp(xl, xr);
        let fv = f(v);
        if fv <= fx {
            return (v, fv);
        }
    }
    (x, fx)
}

/// Nelder-Mead minimisation of f from `start` with initial step `step`.
pub fn nelder_mead(
    f: &mut dyn FnMut(&[f64]) -> f64,
    start: &[f64],
    step: f64,
    iterations: usize,
) -> (Vec<f64>, f64) {
    let n = start.len();
    let mut simplex: Vec<(Vec<f64>, f64)> = (0..=n)
        .map(|i| {
            let mut x = start.to_vec();
            if i > 0 {
                x[i - 1] += step;
            }
            let fx = f(&x);
            (x, fx)
        })
        .collect();
    for _ in 0..iterations {
        simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
        let centroid: Vec<f64> = (0..n)
            .map(|j| simplex[..n].iter().map(|s| s.0[j]).sum::<f64>() / n as f64)
            .collect();
        let worst = simplex[n].clone();
        let along = |t: f64| -> Vec<f64> {
            (0..n)
                .map(|j| centroid[j] + t * (worst.0[j] - centroid[j]))
                .collect()
        };
        let xr = along(-1.0);
        let fr = f(&xr);
        if fr < simplex[0].1 {
            let xe = along(-2.0);
            let fe = f(&xe);
            simplex[n] = if fe < fr { (xe, fe) } else { (xr, fr) };
        } else if fr < simplex[n - 1].1 {
            simplex[n] = (xr, fr);
        } else {
            let xc = along(0.5);
            let fc = f(&xc);
            if fc < worst.1 {
                simplex[n] = (xc, fc);
            } else {
                let best = simplex[0].0.clone();
                for s in simplex.iter_mut().skip(1) {
                    let x: Vec<f64> = (0..n).map(|j| best[j] + 0.5 * (s.0[j] - best[j])).collect();
                    let fx = f(&x);
                    *s = (x, fx);
                }
            }
        }
    }
    simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
    simplex.swap_remove(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_coefficients_and_jackknife_scales_with_noise() {
        // y = 2 x1 - 0.5 x2 on axis fz with x1 on fz and x2 on all axes
        let n = 400;
        let x1: Vec<f64> = (0..n).map(|k| (k as f64 * 0.1).sin()).collect();
        let x2: Vec<[f64; 6]> = (0..n).map(|k| [k as f64 * 0.01; 6]).collect();
        let y: Vec<[f64; 6]> = (0..n)
            .map(|k| {
                let mut v = [0.0; 6];
                for (a, vv) in v.iter_mut().enumerate() {
                    *vv = -0.5 * x2[k][a];
                }
                v[2] += 2.0 * x1[k];
                v
            })
            .collect();
        let c1 = Col::Axis(2, x1);
        let c2 = Col::Full(x2);
        let blocks: Vec<Range<usize>> = (0..10).map(|b| b * 40..(b + 1) * 40).collect();
        let cv = cross_validate(&block_stats(&[&c1, &c2], &y, &blocks));
        assert!((cv.theta[0] - 2.0).abs() < 1e-8 && (cv.theta[1] + 0.5).abs() < 1e-8);
        assert!(cv.sse() < 1e-12);
        assert!(cv.std_errors().iter().all(|s| *s < 1e-6));
    }

    #[test]
    fn jackknife_of_a_mean_is_the_standard_error() {
        // jackknife of the mean of 1..=4 is sd / sqrt(n): sd = sqrt(5/3), n = 4
        let data = [1.0, 2.0, 3.0, 4.0];
        let folds: Vec<Vec<f64>> = (0..4)
            .map(|k| {
                let rest: Vec<f64> = data
                    .iter()
                    .enumerate()
                    .filter(|(i, _)| *i != k)
                    .map(|(_, x)| *x)
                    .collect();
                vec![rest.iter().sum::<f64>() / 3.0]
            })
            .collect();
        let se = jackknife(&folds)[0];
        assert!((se - (5.0f64 / 3.0).sqrt() / 2.0).abs() < 1e-12);
    }

    #[test]
    fn searches_find_minima() {
        let (x, _) = golden_section(&mut |x| (x - 0.3).powi(2), 0.0, 1.0, 40);
        assert!((x - 0.3).abs() < 1e-6);
        let (v, _) = nelder_mead(
            &mut |p| (p[0] - 1.0).powi(2) + 3.0 * (p[1] + 2.0).powi(2),
            &[0.0, 0.0],
            0.5,
            200,
        );
        assert!((v[0] - 1.0).abs() < 1e-4 && (v[1] + 2.0).abs() < 1e-4);
    }
}
