//! The smoother: a derivative D and a smoothing kernel S over a window of samples, built so that
//! differentiating a measured signal and smoothing a modelled derivative agree.
//!
//! * D is the slope at the window centre of the least-squares quadratic through the samples
//!   (Savitzky-Golay with the log's real time stamps, so uneven rates are fine). It is exact for
//!   quadratics; for smooth signals its error is O(w^2 x''') over a window of half width w.
//! * S follows from D by the trapezoidal rule: D[x] = sum_j d_j (x_j - x_c) and each increment
//!   x_{m+1} - x_m = h_m (x'_m + x'_{m+1}) / 2, so D[x] = S[x'] with
//!   s_i = (W_{i-1} h_{i-1} + W_i h_i) / 2, W_m the partial sums of d. S sums to 1, reproduces
//!   straight lines exactly and agrees with D up to the trapezoid error O(h^2 x''') per sample
//!   interval h.
//!
//! Identification compares J D[omega] with S[tau_model] and m D[v] with S[R f_model]
//! (or S[R m a_meas] when there is an accelerometer): the same filter on both sides, so a model
//! that is right leaves no residual from the smoothing itself.

use std::ops::Range;

/// Derivative weights d_j at sample `center` of `times` (least-squares quadratic, real time
/// stamps). `None` when the window is degenerate (fewer than 4 distinct times).
pub fn derivative_weights(times: &[f64], center: usize) -> Option<Vec<f64>> {
    if times.len() < 4 {
        return None;
    }
    let tc = times[center];
    // normal equations of x ~ a + b tau + c tau^2 in a time scale of the window
    let scale = (times[times.len() - 1] - times[0]).max(1e-12);
    let mut m = nalgebra::Matrix3::<f64>::zeros();
    for t in times {
        let tau = (t - tc) / scale;
        let v = nalgebra::Vector3::new(1.0, tau, tau * tau);
        m += v * v.transpose();
    }
    let inv = m.try_inverse()?;
    let row = inv.row(1);
    Some(
        times
            .iter()
            .map(|t| {
                let tau = (t - tc) / scale;
                (row[0] + row[1] * tau + row[2] * tau * tau) / scale
            })
            .collect(),
    )
}

/// The smoothing weights s_i with D[x] = S[x'] (trapezoid), for derivative weights `d` at
/// sample `center` of `times`.
pub fn consistent_smoothing_weights(times: &[f64], center: usize, d: &[f64]) -> Vec<f64> {
    let n = times.len();
    // W_m for the interval m -> m+1 (m = 0..n-1): sum of d beyond the interval on the centre's
    // far side, signed so that D[x] = sum_m W_m (x_{m+1} - x_m).
    let w: Vec<f64> = (0..n - 1)
        .map(|m| {
            if m >= center {
                d[m + 1..].iter().sum()
            } else {
                -d[..=m].iter().sum::<f64>()
            }
        })
        .collect();
    (0..n)
        .map(|i| {
            let left = if i > 0 {
                w[i - 1] * (times[i] - times[i - 1])
            } else {
                0.0
            };
            let right = if i + 1 < n {
                w[i] * (times[i + 1] - times[i])
            } else {
                0.0
            };
            0.5 * (left + right)
        })
        .collect()
}

/// Runs of usable samples without a gap longer than `max_gap` seconds.
pub fn segments(t: &[f64], usable: &[bool], max_gap: f64) -> Vec<Range<usize>> {
    let mut out = Vec::new();
    let mut start: Option<usize> = None;
    for k in 0..t.len() {
        let continues = start.is_some() && usable[k] && t[k] - t[k - 1] <= max_gap;
        match (start, usable[k], continues) {
            (Some(_), _, true) => {}
            (Some(s), _, false) => {
                out.push(s..k);
                start = usable[k].then_some(k);
            }
            (None, true, _) => start = Some(k),
            (None, false, _) => {}
        }
    }
    if let Some(s) = start {
        out.push(s..t.len());
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn uniform(n: usize, dt: f64) -> Vec<f64> {
        (0..n).map(|k| k as f64 * dt).collect()
    }

    #[test]
    fn derivative_is_exact_for_quadratics_on_a_symmetric_window() {
        let t = uniform(21, 0.01);
        let d = derivative_weights(&t, 10).unwrap();
        let f = |x: f64| 2.0 - 3.0 * x + 4.0 * x * x;
        let df = |x: f64| -3.0 + 8.0 * x;
        let got: f64 = d.iter().zip(&t).map(|(w, x)| w * f(*x)).sum();
        assert!((got - df(0.1)).abs() < 1e-9, "{got} vs {}", df(0.1));
        // the uniform-window weights are the textbook Savitzky-Golay ones: j / (dt sum j^2)
        let sum_j2: f64 = (-10..=10).map(|j| (j * j) as f64).sum();
        assert!((d[15] - 5.0 / (0.01 * sum_j2)).abs() < 1e-9);
    }

    #[test]
    fn derivative_of_a_quadratic_is_exact_on_uneven_stamps() {
        let t = [0.0, 0.011, 0.019, 0.032, 0.04, 0.05, 0.063, 0.07];
        let d = derivative_weights(&t, 3).unwrap();
        let got: f64 = d
            .iter()
            .zip(&t)
            .map(|(w, x)| w * (1.0 + 2.0 * x - 7.0 * x * x))
            .sum();
        assert!((got - (2.0 - 14.0 * 0.032)).abs() < 1e-9);
    }

    #[test]
    fn smoothing_is_consistent_with_the_derivative_and_sums_to_one() {
        let t = [0.0, 0.011, 0.019, 0.032, 0.04, 0.05, 0.063, 0.07, 0.081];
        let d = derivative_weights(&t, 4).unwrap();
        let s = consistent_smoothing_weights(&t, 4, &d);
        assert!((s.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        // x = sin(3t): D[x] and S[x'] agree to the trapezoid error, ~ h^2 |x'''| / 12 ~ 3e-4
        let dx: f64 = d.iter().zip(&t).map(|(w, x)| w * (3.0 * x).sin()).sum();
        let sx: f64 = s
            .iter()
            .zip(&t)
            .map(|(w, x)| w * 3.0 * (3.0 * x).cos())
            .sum();
        assert!((dx - sx).abs() < 1e-3, "{dx} vs {sx}");
        // a linear x' is reproduced exactly (trapezoid is exact for it)
        let lin: f64 = s.iter().zip(&t).map(|(w, x)| w * (2.0 + 5.0 * x)).sum();
        let dlin: f64 = d
            .iter()
            .zip(&t)
            .map(|(w, x)| w * (2.0 * x + 2.5 * x * x))
            .sum();
        assert!((lin - dlin).abs() < 1e-12);
    }

    #[test]
    fn segments_split_at_gaps_and_unusable_rows() {
        let t = [0.0, 0.01, 0.02, 0.03, 0.1, 0.11, 0.12, 0.13];
        let ok = [true, true, false, true, true, true, true, true];
        assert_eq!(segments(&t, &ok, 0.025), vec![0..2, 3..4, 4..8]);
    }
}
