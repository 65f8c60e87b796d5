//! The residual body wrench between the measurements and the nominal model, per axis, at the
//! fit points (every few samples, where a full smoothing window fits in a run of usable rows):
//!
//!   r_f = R_c^T ( m D[v_w] + m g e3 - S[R f_model] )      (velocity differentiated), or
//!   r_f = R_c^T S[ R (m a_meas - f_model) ]                (accelerometer),
//!   r_tau = J D[omega_b] + S[omega x J omega - tau_model],
//!
//! with (f_model, tau_model) of eq. 2.6-2.7 with lambda (5.1) from the logged rotor speeds,
//! tilts and lambda, and D, S the smoother of [`super::smoother`]. Eq. 2.3 says r = 0 when the
//! model is right. Units: N and N m, body frame B.

use std::ops::Range;

use super::signals::{AccelerationSource, Signals};
use super::smoother::{consistent_smoothing_weights, derivative_weights, segments};
use crate::model::{Geometry, Vec3};

/// Axis names of the residual, in order.
pub const AXES: [&str; 6] = ["fx", "fy", "fz", "tx", "ty", "tz"];

/// (log, first time, last time) of a cross-validation block.
pub type BlockSpan = (usize, f64, f64);

/// A fit point: sample `k` of log `log`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FitPoint {
    pub log: usize,
    pub k: usize,
}

/// Sensor noise estimated from the raw signals (third differences, median absolute deviation).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct NoiseEstimate {
    /// Accelerometer white noise per axis, m/s^2 (None without accelerometer columns).
    pub accel_m_s2: Option<[f64; 3]>,
    /// Gyro white noise per axis, rad/s.
    pub gyro_rad_s: [f64; 3],
    /// Velocity white noise per axis, m/s.
    pub velocity_m_s: [f64; 3],
    /// Noise of the smoothed residual per axis (N, N m): the scale of each axis in the fit.
    pub residual: [f64; 6],
}

/// The data the fit works on.
#[derive(Clone, Debug)]
pub struct FitData<'a> {
    pub signals: &'a [Signals],
    pub geom: &'a Geometry,
    pub points: Vec<FitPoint>,
    /// Contiguous blocks of point indices (cross-validation folds).
    pub blocks: Vec<Range<usize>>,
    /// (log, first time, last time) of each block.
    pub block_spans: Vec<BlockSpan>,
    /// Residual wrench at each point, physical units.
    pub y: Vec<[f64; 6]>,
    /// Fit weight per axis: 1 / the noise scale (the fit works in units of noise, the efficient
    /// weighting once the model is right), 0 on axes the log cannot inform (see
    /// [`AxisInformation`]). Selection decisions compare each axis by its relative gain, so a
    /// loud axis does not drown the others.
    pub weights: [f64; 6],
    /// Noise scale of each axis (N, N m): the residual's noise, floored.
    pub noise_scale: [f64; 6],
    /// Whether each axis can be informed by this log, and why not.
    pub axes: [AxisInformation; 6],
    pub noise: NoiseEstimate,
    /// Half width of the smoothing window, samples, and the spacing of fit points.
    pub half_window: usize,
    pub stride: usize,
    /// Smoothing weights S of each point's window (2 half_window + 1 per point, flat), for
    /// columns that must be smoothed like the residual (bursty actuator terms).
    pub smoothing: Vec<f64>,
}

/// Whether the log can inform one residual axis.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct AxisInformation {
    pub informed: bool,
    /// Why not, when it cannot.
    pub reason: Option<String>,
}

/// A torque axis is not informed when the nominal model's torque on it varies by less than
/// this fraction of the measured torque...
const UNINFORMED_MODEL_SHARE: f64 = 0.05;
/// ...while the measured torque varies by more than this many noise levels: the vehicle is
/// clearly steered about the axis by torques the logged actuators do not carry (e.g. only the
/// collective thrust, split evenly).
const UNINFORMED_MEASURED_NOISE: f64 = 5.0;

/// Standard deviation of a series.
fn std_dev(x: impl Iterator<Item = f64> + Clone) -> f64 {
    let n = x.clone().count().max(1) as f64;
    let mean = x.clone().sum::<f64>() / n;
    (x.map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt()
}

/// Which axes the log informs: torque axes whose measured torque (J omega_dot + omega x J omega)
/// the modelled actuators cannot have produced carry no information about the model.
fn axis_information(
    model_tau: &[Vec3],
    measured_tau: &[Vec3],
    noise: &[f64; 6],
) -> [AxisInformation; 6] {
    std::array::from_fn(|a| {
        if a < 3 {
            return AxisInformation {
                informed: true,
                reason: None,
            };
        }
        let k = a - 3;
        let model = std_dev(model_tau.iter().map(|t| t[k]));
        let measured = std_dev(measured_tau.iter().map(|t| t[k]));
        if model < UNINFORMED_MODEL_SHARE * measured
            && measured > UNINFORMED_MEASURED_NOISE * noise[a]
        {
            AxisInformation {
                informed: false,
                reason: Some(format!(
                    "the logged actuators give the model almost no torque about {} (std {model:.2e} N m) while the measured torque varies by {measured:.2e} N m: the log does not carry the per-rotor thrusts (e.g. only the collective thrust, split evenly)",
                    ["x", "y", "z"][k]
                )),
            }
        } else {
            AxisInformation {
                informed: true,
                reason: None,
            }
        }
    })
}

/// How the fit points are laid out.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Layout {
    /// Half width of the smoothing window, s.
    pub half_window_s: f64,
    /// Number of cross-validation blocks over all logs.
    pub blocks: usize,
}

/// Robust standard deviation of white noise from third differences: var(x_{k+2} - 3 x_{k+1} +
/// 3 x_k - x_{k-1}) = 20 sigma^2, and sigma = MAD / 0.6745 for a normal law.
pub fn white_noise_sigma(x: &[f64]) -> f64 {
    if x.len() < 5 {
        return 0.0;
    }
    let mut d: Vec<f64> = x
        .windows(4)
        .map(|w| (w[3] - 3.0 * w[2] + 3.0 * w[1] - w[0]).abs())
        .collect();
    let mid = d.len() / 2;
    let median = *d.select_nth_unstable_by(mid, f64::total_cmp).1;
    median / 0.6745 / 20f64.sqrt()
}

/// Per-axis noise of a vector series within the given segments.
fn vector_noise(x: &[Vec3], segs: &[Range<usize>]) -> [f64; 3] {
    let mut out = [0.0; 3];
    for (a, o) in out.iter_mut().enumerate() {
        let mut all = Vec::new();
        for s in segs {
            let v: Vec<f64> = x[s.clone()].iter().map(|p| p[a]).collect();
            if v.len() >= 5 {
                all.push((white_noise_sigma(&v), v.len()));
            }
        }
        let total: usize = all.iter().map(|p| p.1).sum();
        *o = all
            .iter()
            .map(|(s, n)| s * s * *n as f64)
            .sum::<f64>()
            .max(0.0)
            .sqrt()
            / (total.max(1) as f64).sqrt();
    }
    out
}

/// Lowest noise scale used per axis, as a fraction of m g (force) and m g L (torque), so that a
/// noise-free log does not give infinite weights.
const NOISE_FLOOR: f64 = 2e-5;

impl<'a> FitData<'a> {
    /// Builds the residual at the fit points of every log.
    pub fn build(signals: &'a [Signals], geom: &'a Geometry, layout: Layout) -> FitData<'a> {
        let m = geom.mass_kg;
        let g = geom.gravity;
        let inertia = geom.inertia;
        let mut points = Vec::new();
        let mut y = Vec::new();
        let mut norms = (Vec::new(), Vec::new());
        let mut smoothing = Vec::new();
        let mut noise_segments = Vec::new();
        let mut model_tau = Vec::new();
        let mut measured_taus = Vec::new();
        let dt = signals
            .iter()
            .map(|s| s.median_dt())
            .filter(|d| d.is_finite())
            .fold(f64::INFINITY, f64::min);
        let half_window = ((layout.half_window_s / dt).round() as usize).clamp(2, 200);
        let stride = (half_window / 2).max(1);
        for (li, s) in signals.iter().enumerate() {
            let segs = segments(&s.t, &s.usable, 2.5 * s.median_dt());
            // nominal wrench per sample: world-frame force, body torque plus gyroscopic term
            let mut f_model_w = Vec::with_capacity(s.len());
            let mut tau_rhs = Vec::with_capacity(s.len());
            let mut tau_gyro = Vec::with_capacity(s.len());
            let mut meas_w = Vec::with_capacity(s.len());
            for k in 0..s.len() {
                let (f, tau) = geom.body_wrench(
                    s.rotors(&s.omega_sq, k),
                    s.rotors(&s.alpha, k),
                    s.rotors(&s.lambda, k),
                );
                let w = s.omega_b[k];
                f_model_w.push(s.r_wb[k] * f);
                tau_gyro.push(w.cross(&(inertia * w)));
                tau_rhs.push(tau);
                if let Some(a) = &s.specific_force_b {
                    meas_w.push(s.r_wb[k] * a[k] * m);
                }
            }
            for seg in &segs {
                if seg.len() < 2 * half_window + 1 {
                    continue;
                }
                noise_segments.push((li, seg.clone()));
                let mut c = seg.start + half_window;
                while c + half_window < seg.end {
                    let win = c - half_window..c + half_window + 1;
                    let times = &s.t[win.clone()];
                    let Some(d) = derivative_weights(times, half_window) else {
                        c += stride;
                        continue;
                    };
                    let sw = consistent_smoothing_weights(times, half_window, &d);
                    let mut dv = Vec3::zeros();
                    let mut dw = Vec3::zeros();
                    let mut sf = Vec3::zeros();
                    let mut sm = Vec3::zeros();
                    let mut st = Vec3::zeros();
                    let mut sg = Vec3::zeros();
                    for (j, k) in win.clone().enumerate() {
                        dv += s.v_w[k] * d[j];
                        dw += s.omega_b[k] * d[j];
                        sf += f_model_w[k] * sw[j];
                        st += tau_rhs[k] * sw[j];
                        sg += tau_gyro[k] * sw[j];
                        if !meas_w.is_empty() {
                            sm += meas_w[k] * sw[j];
                        }
                    }
                    let measured_w = match s.acceleration {
                        AccelerationSource::Accelerometer => sm,
                        AccelerationSource::DifferentiatedVelocity => {
                            (dv + Vec3::new(0.0, 0.0, g)) * m
                        }
                    };
                    let r_f = s.r_wb[c].transpose() * (measured_w - sf);
                    let measured_tau = inertia * dw + sg;
                    let r_t = measured_tau - st;
                    model_tau.push(st);
                    measured_taus.push(measured_tau);
                    y.push([r_f.x, r_f.y, r_f.z, r_t.x, r_t.y, r_t.z]);
                    points.push(FitPoint { log: li, k: c });
                    norms.0.push(sw.iter().map(|x| x * x).sum::<f64>().sqrt());
                    smoothing.extend_from_slice(&sw);
                    norms.1.push(d.iter().map(|x| x * x).sum::<f64>().sqrt());
                    c += stride;
                }
            }
        }
        let noise = estimate_noise(signals, &noise_segments, geom, &norms);
        let floor_f = NOISE_FLOOR * m * g;
        let arm = geom
            .rotor_pos_b
            .iter()
            .map(|p| p.norm())
            .fold(0.0, f64::max)
            .max(0.1);
        let noise_scale: [f64; 6] = std::array::from_fn(|a| {
            let floor = if a < 3 { floor_f } else { floor_f * arm };
            noise.residual[a].max(floor)
        });
        let axes = axis_information(&model_tau, &measured_taus, &noise_scale);
        let weights = std::array::from_fn(|a| {
            if axes[a].informed {
                1.0 / noise_scale[a]
            } else {
                0.0
            }
        });
        let (blocks, block_spans) = make_blocks(signals, &points, layout.blocks);
        FitData {
            signals,
            geom,
            points,
            blocks,
            block_spans,
            y,
            weights,
            noise_scale,
            axes,
            noise,
            half_window,
            stride,
            smoothing,
        }
    }

    pub fn len(&self) -> usize {
        self.points.len()
    }

    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Signals of the log of point p.
    pub fn log_of(&self, p: usize) -> &Signals {
        &self.signals[self.points[p].log]
    }

    /// The window of point p: (sample indices, smoothing weights).
    pub fn window(&self, p: usize) -> (std::ops::Range<usize>, &[f64]) {
        let w = 2 * self.half_window + 1;
        let c = self.points[p].k;
        (
            c - self.half_window..c + self.half_window + 1,
            &self.smoothing[p * w..(p + 1) * w],
        )
    }

    /// S applied to a body wrench given per sample of point p's window, consistently with the
    /// residual: forces rotated to W, smoothed and rotated back by R_c^T; torques smoothed in B.
    pub fn smooth_wrench(&self, p: usize, mut at: impl FnMut(usize) -> [f64; 6]) -> [f64; 6] {
        let s = self.log_of(p);
        let (win, weights) = self.window(p);
        let mut f_w = Vec3::zeros();
        let mut t_b = Vec3::zeros();
        for (k, wk) in win.zip(weights) {
            let x = at(k);
            f_w += s.r_wb[k] * Vec3::new(x[0], x[1], x[2]) * *wk;
            t_b += Vec3::new(x[3], x[4], x[5]) * *wk;
        }
        let f_b = s.r_wb[self.points[p].k].transpose() * f_w;
        [f_b.x, f_b.y, f_b.z, t_b.x, t_b.y, t_b.z]
    }

    /// Factor from a weighted sum of squares on axis `a` to units of the noise variance (0 on
    /// axes that are not informed).
    pub fn noise_units(&self, a: usize) -> f64 {
        let w = self.weights[a] * self.noise_scale[a];
        if w > 0.0 { 1.0 / (w * w) } else { 0.0 }
    }

    /// The informed axes.
    pub fn informed(&self) -> impl Iterator<Item = usize> + '_ {
        (0..6).filter(|a| self.axes[*a].informed)
    }

    /// Total duration covered by the fit points, s.
    pub fn duration_s(&self) -> f64 {
        self.block_spans
            .iter()
            .fold(0.0, |acc, (_, a, b)| acc + (b - a))
    }
}

fn estimate_noise(
    signals: &[Signals],
    segs: &[(usize, Range<usize>)],
    geom: &Geometry,
    norms: &(Vec<f64>, Vec<f64>),
) -> NoiseEstimate {
    let per_log = |f: &dyn Fn(&Signals) -> Option<&[Vec3]>| -> Option<[f64; 3]> {
        let mut acc = [0.0; 3];
        let mut count = 0usize;
        for (li, s) in signals.iter().enumerate() {
            let mine: Vec<Range<usize>> = segs
                .iter()
                .filter(|(l, _)| *l == li)
                .map(|(_, r)| r.clone())
                .collect();
            let x = f(s)?;
            let n: usize = mine.iter().map(|r| r.len()).sum();
            let sd = vector_noise(x, &mine);
            for a in 0..3 {
                acc[a] += sd[a] * sd[a] * n as f64;
            }
            count += n;
        }
        Some(acc.map(|v| (v / count.max(1) as f64).sqrt()))
    };
    let accel = if signals.iter().all(|s| s.specific_force_b.is_some()) {
        per_log(&|s| s.specific_force_b.as_deref())
    } else {
        None
    };
    let gyro = per_log(&|s| Some(&s.omega_b)).unwrap_or([0.0; 3]);
    let velocity = per_log(&|s| Some(&s.v_w)).unwrap_or([0.0; 3]);
    let median = |v: &[f64]| {
        let mut v = v.to_vec();
        if v.is_empty() {
            return 0.0;
        }
        let mid = v.len() / 2;
        *v.select_nth_unstable_by(mid, f64::total_cmp).1
    };
    let (s_norm, d_norm) = (median(&norms.0), median(&norms.1));
    let m = geom.mass_kg;
    let j = geom.inertia;
    let force = |a: usize| match accel {
        Some(acc) => m * acc[a] * s_norm,
        None => m * velocity[a] * d_norm,
    };
    NoiseEstimate {
        accel_m_s2: accel,
        gyro_rad_s: gyro,
        velocity_m_s: velocity,
        residual: [
            force(0),
            force(1),
            force(2),
            j[(0, 0)] * gyro[0] * d_norm,
            j[(1, 1)] * gyro[1] * d_norm,
            j[(2, 2)] * gyro[2] * d_norm,
        ],
    }
}

/// Splits the points of each log into contiguous blocks, about `total` over all logs in
/// proportion to their durations, at least one per log. Returns the point ranges and
/// (log, first time, last time) of each block.
fn make_blocks(
    signals: &[Signals],
    points: &[FitPoint],
    total: usize,
) -> (Vec<Range<usize>>, Vec<BlockSpan>) {
    let mut per_log: Vec<Range<usize>> = Vec::new();
    let mut start = 0;
    for p in 1..=points.len() {
        if p == points.len() || points[p].log != points[start].log {
            per_log.push(start..p);
            start = p;
        }
    }
    let time = |p: usize| signals[points[p].log].t[points[p].k];
    let durations: Vec<f64> = per_log
        .iter()
        .map(|r| time(r.end - 1) - time(r.start))
        .collect();
    let all: f64 = durations.iter().sum::<f64>().max(1e-9);
    let mut blocks = Vec::new();
    let mut spans = Vec::new();
    for (r, d) in per_log.iter().zip(&durations) {
        let b = ((total as f64 * d / all).round() as usize).clamp(1, r.len().max(1));
        let (t0, t1) = (time(r.start), time(r.end - 1));
        let mut first = r.start;
        for k in 1..=b {
            let edge = t0 + (t1 - t0) * k as f64 / b as f64;
            let mut last = first;
            while last < r.end && (time(last) < edge || k == b) {
                last += 1;
            }
            if last > first {
                blocks.push(first..last);
                spans.push((points[first].log, time(first), time(last - 1)));
            }
            first = last;
        }
    }
    (blocks, spans)
}
