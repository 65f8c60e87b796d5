//! The candidate library: terms that could explain the residual, each tagged with the effect it
//! stands for, plus generic terms (a torque bias, and every generic signal on every axis) that
//! let the selection explain a residual without naming a physical effect.
//!
//! A term gives *free* columns (linear coefficients, fitted) and/or a *fixed* column (its
//! contribution with unit gain, for laws whose size is set by a nonlinear parameter found by
//! search). Every physical column is computed by the same pure functions as the plant and the
//! controller (`model::terms`), with unit or trial parameters.

use super::fit::Col;
use std::cell::Cell;

use super::residual::FitData;
use super::signals::Signals;
use super::smoother::segments;
use crate::config::{AeroTermsConfig, CeilingConfig, EffectsConfig, GroundEffectLaw};
use crate::model::Vec3;
use crate::model::terms::actuator::{backlash, first_order_lag_linear, rate_limited};
use crate::model::terms::thrust::{thrust_axis_lean_force, thrust_curve_log_ratio};
use crate::model::terms::{AeroTerms, TermContext, Wrench};

/// Columns of a term at the fit points (weighted, like the residual).
#[derive(Clone, Debug, PartialEq)]
pub struct TermColumns {
    /// One column per linear coefficient.
    pub free: Vec<Col>,
    /// The contribution with unit gain, if the term's size is set by its nonlinear parameters.
    pub fixed: Option<Col>,
}

use super::term::{AXIS_LETTER, param};
pub use super::term::{Generic, Hyper, Param, Signal, Term};

/// The library over one data set, with per-point quantities computed once.
pub struct Library<'a> {
    pub data: &'a FitData<'a>,
    /// Rotor axes in B per log, sample and rotor (flat like the signals).
    axes: Vec<Vec<Vec3>>,
    /// Centred generic signals per point, and their means.
    generic: Vec<(Signal, Vec<f64>)>,
    generic_mean: Vec<f64>,
    n: usize,
    all_tilt: bool,
    all_accelerometer: bool,
    any_surface: bool,
    /// The largest total rotor thrust at any fit point, N (at least the weight).
    thrust_capacity_n: f64,
    /// Mean rotor speed over the fit points and rotors, rad/s.
    mean_rotor_speed: f64,
    /// Every log knows its horizontal motion (else velocity-dependent terms are left out).
    horizontal_motion_known: bool,
    /// Whether columns are smoothed over the window like the residual (the default), or only
    /// evaluated at the window centre (a cheap approximation for searching nonlinear
    /// parameters; the selected value is then refined and scored with smoothed columns).
    smoothed: Cell<bool>,
    /// Per log, the samples that some fit point's window uses.
    in_window: Vec<Vec<bool>>,
}

/// The sample at fit point p.
fn sample<'b>(data: &'b FitData<'b>, p: usize) -> (&'b Signals, usize) {
    let fp = data.points[p];
    (&data.signals[fp.log], fp.k)
}

/// Runs a one-channel filter over a log, restarting at every gap or unusable row: `out[k] =
/// step(out[k-1], in[k-1], in[k], dt)`.
fn filter_channel(
    s: &Signals,
    input: &[f64],
    mut step: impl FnMut(f64, f64, f64, f64) -> f64,
) -> Vec<f64> {
    let mut out = input.to_vec();
    for seg in segments(&s.t, &s.usable, 2.5 * s.median_dt()) {
        for k in seg.start + 1..seg.end {
            out[k] = step(out[k - 1], input[k - 1], input[k], s.t[k] - s.t[k - 1]);
        }
    }
    out
}

impl<'a> Library<'a> {
    pub fn new(data: &'a FitData<'a>) -> Library<'a> {
        let geom = data.geom;
        let n = geom.rotor_count();
        let axes = data
            .signals
            .iter()
            .map(|s| {
                (0..s.len() * n)
                    .map(|j| geom.rotor_axis_b(j % n, s.alpha[j]))
                    .collect()
            })
            .collect();
        let mut generic_mean = Vec::new();
        let generic = Signal::ALL
            .iter()
            .map(|sig| {
                let mut v: Vec<f64> = (0..data.len())
                    .map(|p| {
                        let (s, k) = sample(data, p);
                        sig.value(s, k)
                    })
                    .collect();
                let mean = v.iter().sum::<f64>() / v.len().max(1) as f64;
                v.iter_mut().for_each(|x| *x -= mean);
                generic_mean.push(mean);
                (*sig, v)
            })
            .collect();
        Library {
            data,
            axes,
            generic,
            generic_mean,
            n,
            smoothed: Cell::new(true),
            in_window: {
                let mut m: Vec<Vec<bool>> =
                    data.signals.iter().map(|s| vec![false; s.len()]).collect();
                for p in 0..data.len() {
                    let (win, _) = data.window(p);
                    m[data.points[p].log][win].fill(true);
                }
                m
            },
            all_tilt: data.signals.iter().all(|s| s.has_tilt),
            all_accelerometer: data.signals.iter().all(|s| s.specific_force_b.is_some()),
            horizontal_motion_known: data.signals.iter().all(|s| s.horizontal_motion_known),
            mean_rotor_speed: {
                let speeds: Vec<f64> = data
                    .points
                    .iter()
                    .flat_map(|fp| {
                        let s = &data.signals[fp.log];
                        s.rotors(&s.omega_sq, fp.k)
                            .iter()
                            .map(|w| w.max(0.0).sqrt())
                    })
                    .collect();
                speeds.iter().sum::<f64>() / speeds.len().max(1) as f64
            },
            thrust_capacity_n: data
                .points
                .iter()
                .map(|fp| {
                    let s = &data.signals[fp.log];
                    let (k, geom) = (fp.k, data.geom);
                    geom.body_wrench(
                        s.rotors(&s.omega_sq, k),
                        s.rotors(&s.alpha, k),
                        s.rotors(&s.lambda, k),
                    )
                    .0
                    .norm()
                })
                .fold(data.geom.mass_kg * data.geom.gravity, f64::max),
            any_surface: data.signals.iter().any(|s| s.has_surface_distance),
        }
    }

    /// Every term this data can speak about.
    pub fn terms(&self) -> Vec<Term> {
        let mut t = Vec::new();
        let horizontal = self.horizontal_motion_known;
        // a constant body-frame force is an accelerometer bias when there is an accelerometer;
        // without one, what it can be is a thrust line leaning against the body axes
        if self.all_accelerometer {
            t.push(Term::AccelBias);
        } else {
            t.push(Term::ThrustAxisTilt);
        }
        t.extend([
            Term::ThrustCoefficient,
            Term::Mass,
            Term::ComOffset,
            Term::GroundCheesemanBennett,
            Term::GroundSanchezCuevas,
            Term::Ceiling,
            Term::MotorLag,
            Term::VoltageSag,
            Term::ThrustCurve,
        ]);
        // drag and inflow need the air velocity: all three components
        if horizontal {
            t.extend([Term::RotorDrag, Term::BodyDrag, Term::Inflow]);
        }
        for i in 0..self.n {
            t.push(Term::RotorThrustLoss(i));
            if self.all_tilt {
                t.extend([
                    Term::TiltBias(i),
                    Term::TiltLag(i),
                    Term::TiltRateLimit(i),
                    Term::TiltBacklash(i),
                ]);
            }
        }
        for a in 0..3 {
            t.push(Term::Generic(Generic::ForceBias(a)));
            t.push(Term::Generic(Generic::TorqueBias(a)));
        }
        // thrust ratios that vary with a signal (energy and time are the named voltage sag's,
        // heights the named ground laws')
        t.push(Term::Generic(Generic::ThrustWithRotorSpeed(false)));
        for sig in [
            Signal::HorizontalSpeedSquared,
            Signal::Speed,
            Signal::VelocityBodyZ,
        ] {
            if horizontal {
                t.push(Term::Generic(Generic::ThrustWith(sig, false)));
            }
        }
        for (sig, _) in &self.generic {
            if (*sig == Signal::MeanTilt || *sig == Signal::MeanTiltRate) && !self.all_tilt {
                continue;
            }
            if !horizontal && sig.uses_velocity() {
                continue;
            }
            for a in 0..6 {
                t.push(Term::Generic(Generic::Signal(*sig, a)));
            }
        }
        t
    }

    /// The largest total rotor thrust at any fit point, N (at least the weight): no effect can
    /// have needed more force than the rotors gave.
    pub fn thrust_capacity_n(&self) -> f64 {
        self.thrust_capacity_n
    }

    /// Whether every log knows its horizontal motion (drag and wind need it).
    pub fn horizontal_motion_known(&self) -> bool {
        self.horizontal_motion_known
    }

    pub fn is_smoothed(&self) -> bool {
        self.smoothed.get()
    }

    /// Switches between smoothed columns (true, the default) and centre-only columns (false).
    pub fn set_smoothed(&self, smoothed: bool) {
        self.smoothed.set(smoothed);
    }

    /// Whether the logs give heights above a surface (else heights are z above z = 0).
    pub fn has_surface_distance(&self) -> bool {
        self.any_surface
    }

    /// The mean of a generic signal over the fit points.
    pub fn signal_mean(&self, sig: Signal) -> f64 {
        Signal::ALL
            .iter()
            .position(|s| *s == sig)
            .map_or(0.0, |i| self.generic_mean[i])
    }

    /// The centred values of a generic signal at the fit points.
    pub fn signal(&self, sig: Signal) -> &[f64] {
        self.generic
            .iter()
            .find(|(s, _)| *s == sig)
            .map_or(&[], |(_, v)| v.as_slice())
    }

    /// A column from a body wrench `f(signals, sample, context)` per sample, smoothed over each
    /// point's window exactly like the residual (so that the model compares like with like).
    fn per_point(&self, wind_w: &Vec3, f: impl Fn(&Signals, usize, &TermContext) -> Wrench) -> Col {
        let geom = self.data.geom;
        let n = self.n;
        self.column_from_samples(|log, k| {
            let s = &self.data.signals[log];
            let r = &s.r_wb[k];
            let ctx = TermContext {
                geom,
                r_wb: r,
                v_air_b: r.transpose() * (s.v_w[k] - wind_w),
                omega_b: s.omega_b[k],
                omega_sq: s.rotors(&s.omega_sq, k),
                axes_b: &self.axes[log][k * n..(k + 1) * n],
                lambda: s.rotors(&s.lambda, k),
                height_below_m: s.rotors(&s.height, k),
                hub_z_w: s.rotors(&s.hub_z, k),
            };
            let w = f(s, k, &ctx);
            [
                w.force_b.x,
                w.force_b.y,
                w.force_b.z,
                w.torque_b.x,
                w.torque_b.y,
                w.torque_b.z,
            ]
        })
    }

    /// A column from a body wrench given per sample (`at(log, k)`): smoothed over every point's
    /// window like the residual (each sample computed once), or at the window centres only.
    fn column_from_samples(&self, at: impl Fn(usize, usize) -> [f64; 6]) -> Col {
        let points = &self.data.points;
        if !self.smoothed.get() {
            return Col::Full(points.iter().map(|fp| at(fp.log, fp.k)).collect());
        }
        let values: Vec<Vec<[f64; 6]>> = self
            .in_window
            .iter()
            .enumerate()
            .map(|(log, used)| {
                used.iter()
                    .enumerate()
                    .map(|(k, u)| if *u { at(log, k) } else { [0.0; 6] })
                    .collect()
            })
            .collect();
        Col::Full(
            (0..points.len())
                .map(|p| {
                    let v = &values[points[p].log];
                    self.data.smooth_wrench(p, |k| v[k])
                })
                .collect(),
        )
    }

    /// Nominal thrust force of all rotors in B (eq. 2.6 with lambda).
    fn thrust_force(ctx: &TermContext) -> Vec3 {
        (0..ctx.omega_sq.len())
            .map(|i| ctx.unit_thrust_wrench(i).force_b)
            .sum()
    }

    /// Wrench of rotor i with squared speed `omega_sq` and tilt `alpha` at point context `ctx`
    /// (thrust with lambda, thrust moment and drag torque; eq. 2.6-2.7).
    fn rotor_wrench(&self, ctx: &TermContext, i: usize, omega_sq: f64, alpha: f64) -> Wrench {
        let (f, t) = self.data.geom.wrench_column(i, alpha, ctx.lambda[i]);
        Wrench {
            force_b: f * omega_sq,
            torque_b: t * omega_sq,
        }
    }

    /// Column of an aerodynamic term with unit coefficient (`set` fills the config).
    fn aero_column(&self, wind_w: &Vec3, set: impl Fn(&mut AeroTermsConfig)) -> Col {
        let mut c = EffectsConfig::none().aero;
        set(&mut c);
        let terms = AeroTerms::new(&c, self.data.geom);
        let extra = c.rotor_drag_coefficient != 0.0
            || c.body_drag_coefficient != 0.0
            || c.inflow_coefficient != 0.0;
        self.per_point(wind_w, |_, _, ctx| {
            if extra {
                return terms.extra_wrench(ctx);
            }
            let mut w = Wrench::default();
            for i in 0..ctx.omega_sq.len() {
                w += ctx.unit_thrust_wrench(i) * (terms.thrust_ratio(i, ctx) - 1.0);
            }
            w
        })
    }

    /// A term's true-minus-logged actuator wrench for a per-log filter of the logged series
    /// (squared speeds, or tilts when `tilt`), smoothed over each point's window like the
    /// residual: actuator deficits come in bursts as short as the window.
    fn actuator_column(
        &self,
        rotor: Option<usize>,
        filter: impl Fn(&Signals, &[f64]) -> Vec<f64>,
        tilt: bool,
    ) -> Col {
        let n = self.n;
        let geom = self.data.geom;
        let rotors: Vec<usize> = (0..n).filter(|i| rotor.is_none_or(|r| r == *i)).collect();
        // filtered channels per log: [log][rotor index in `rotors`][sample]
        let filtered: Vec<Vec<Vec<f64>>> = self
            .data
            .signals
            .iter()
            .map(|s| {
                let source = if tilt { &s.alpha } else { &s.omega_sq };
                rotors
                    .iter()
                    .map(|i| {
                        let channel: Vec<f64> = (0..s.len()).map(|k| source[k * n + i]).collect();
                        filter(s, &channel)
                    })
                    .collect()
            })
            .collect();
        let rotor_wrench = |i: usize, omega_sq: f64, alpha: f64, lambda: f64| {
            let (f, t) = geom.wrench_column(i, alpha, lambda);
            [f.x, f.y, f.z, t.x, t.y, t.z].map(|x| x * omega_sq.max(0.0))
        };
        self.column_from_samples(|log, k| {
            let s = &self.data.signals[log];
            let mut w = [0.0; 6];
            for (ri, &i) in rotors.iter().enumerate() {
                let (w0, a0, l) = (
                    s.omega_sq[k * n + i],
                    s.alpha[k * n + i],
                    s.lambda[k * n + i],
                );
                let x = filtered[log][ri][k];
                let (w1, a1) = if tilt { (w0, x) } else { (x, a0) };
                let l1 = if tilt { s.lambda_at(geom, k, i, a1) } else { l };
                let new = rotor_wrench(i, w1, a1, l1);
                let old = rotor_wrench(i, w0, a0, l);
                for a in 0..6 {
                    w[a] += new[a] - old[a];
                }
            }
            w
        })
    }

    /// The columns of `term` for nonlinear parameters `theta` and wind `wind_w` (weighted).
    pub fn columns(&self, term: &Term, theta: &[f64], wind_w: &Vec3) -> TermColumns {
        let w = &self.data.weights;
        let len = self.data.len();
        let m = self.data.geom.mass_kg;
        let free = |c: Col| TermColumns {
            free: vec![c.weighted(w)],
            fixed: None,
        };
        let fixed = |c: Col| TermColumns {
            free: Vec::new(),
            fixed: Some(c.weighted(w)),
        };
        let th = |k: usize| theta.get(k).copied().unwrap_or(f64::NAN);
        match *term {
            Term::AccelBias => TermColumns {
                // a constant specific force in B, m b (smoothed like the residual)
                free: (0..3)
                    .map(|a| {
                        let mut e = Vec3::zeros();
                        e[a] = m;
                        self.per_point(wind_w, |_, _, _| Wrench {
                            force_b: e,
                            torque_b: Vec3::zeros(),
                        })
                        .weighted(w)
                    })
                    .collect(),
                fixed: None,
            },
            Term::Generic(Generic::TorqueBias(a)) => free(Col::Axis(3 + a, vec![1.0; len])),
            Term::Generic(Generic::ForceBias(a)) => free(Col::Axis(a, vec![1.0; len])),
            // force = T sin(lean) per axis: the column is T along the axis
            Term::ThrustAxisTilt => TermColumns {
                free: (0..2)
                    .map(|a| {
                        let mut unit = [0.0; 2];
                        unit[a] = std::f64::consts::FRAC_PI_2;
                        self.per_point(wind_w, |_, _, ctx| Wrench {
                            force_b: thrust_axis_lean_force(Self::thrust_force(ctx).norm(), &unit),
                            torque_b: Vec3::zeros(),
                        })
                        .weighted(w)
                    })
                    .collect(),
                fixed: None,
            },
            Term::Generic(Generic::ThrustTilt(a)) => free(self.per_point(wind_w, |_, _, ctx| {
                let mut e = Vec3::zeros();
                e[a] = Self::thrust_force(ctx).norm();
                Wrench {
                    force_b: e,
                    torque_b: Vec3::zeros(),
                }
            })),
            Term::Generic(Generic::ThrustWith(sig, mean_kept)) => {
                let mean = if mean_kept {
                    0.0
                } else {
                    self.signal_mean(sig)
                };
                free(self.per_point(wind_w, |s, k, ctx| {
                    let x = sig.value(s, k) - mean;
                    let mut w = Wrench::default();
                    for i in 0..ctx.omega_sq.len() {
                        w += ctx.unit_thrust_wrench(i) * x;
                    }
                    w
                }))
            }
            Term::ThrustCurve => {
                // anchored at the nominal hover speed, where c_f was meant to hold
                let w_hover = self.data.geom.omega_rest().sqrt();
                free(self.per_point(wind_w, |_, _, ctx| {
                    let mut w = Wrench::default();
                    for i in 0..ctx.omega_sq.len() {
                        let x = thrust_curve_log_ratio(ctx.omega_sq[i].max(0.0).sqrt(), w_hover);
                        w += ctx.unit_thrust_wrench(i) * x;
                    }
                    w
                }))
            }
            Term::Generic(Generic::ThrustWithRotorSpeed(anchored)) => {
                // centred on the mean speed, or anchored at the nominal level-hover speed (where
                // the nominal thrust map was fitted): a thrust curve, not a scale error, is zero
                // there
                let w_mean = self.mean_rotor_speed;
                let centre = if anchored {
                    self.data.geom.omega_rest().sqrt()
                } else {
                    w_mean
                };
                free(self.per_point(wind_w, |_, _, ctx| {
                    let mut w = Wrench::default();
                    for i in 0..ctx.omega_sq.len() {
                        let x = (ctx.omega_sq[i].max(0.0).sqrt() - centre) / w_mean.max(1e-9);
                        w += ctx.unit_thrust_wrench(i) * x;
                    }
                    w
                }))
            }
            Term::Generic(Generic::Signal(sig, a)) => free(Col::Axis(a, self.signal(sig).to_vec())),
            Term::Generic(Generic::SignalWithMean(sig, a)) => {
                let (mean, v) = (self.signal_mean(sig), self.signal(sig));
                free(Col::Axis(a, v.iter().map(|x| x + mean).collect()))
            }
            Term::ThrustCoefficient => free(self.per_point(wind_w, |_, _, ctx| {
                let mut w = Wrench::default();
                for i in 0..ctx.omega_sq.len() {
                    w += ctx.unit_thrust_wrench(i);
                }
                w
            })),
            Term::Mass => free(self.per_point(wind_w, |_, _, ctx| Wrench {
                force_b: Self::thrust_force(ctx),
                torque_b: Vec3::zeros(),
            })),
            Term::RotorThrustLoss(i) => {
                free(self.per_point(wind_w, |_, _, ctx| ctx.unit_thrust_wrench(i)))
            }
            Term::ComOffset => TermColumns {
                // r_tau = -delta x F = F x delta (rotor positions relative to the CoM move by -delta)
                free: (0..3)
                    .map(|a| {
                        let mut e = Vec3::zeros();
                        e[a] = 1.0;
                        self.per_point(wind_w, |_, _, ctx| Wrench {
                            force_b: Vec3::zeros(),
                            torque_b: Self::thrust_force(ctx).cross(&e),
                        })
                        .weighted(w)
                    })
                    .collect(),
                fixed: None,
            },
            Term::RotorDrag => free(self.aero_column(wind_w, |c| c.rotor_drag_coefficient = 1.0)),
            Term::BodyDrag => free(self.aero_column(wind_w, |c| c.body_drag_coefficient = 1.0)),
            Term::Inflow => free(self.aero_column(wind_w, |c| c.inflow_coefficient = 1.0)),
            Term::GroundCheesemanBennett => fixed(self.aero_column(wind_w, |c| {
                c.ground_effect = GroundEffectLaw::CheesemanBennett { strength: th(0) }
            })),
            Term::GroundSanchezCuevas => fixed(self.aero_column(wind_w, |c| {
                c.ground_effect = GroundEffectLaw::SanchezCuevas { body_lift: th(0) }
            })),
            Term::Ceiling => free(self.aero_column(wind_w, |c| {
                c.ceiling = Some(CeilingConfig {
                    height_m: th(0),
                    strength: 1.0,
                })
            })),
            Term::MotorLag | Term::TiltLag(_) => {
                let tau = th(0);
                let tilt = matches!(term, Term::TiltLag(_));
                fixed(self.actuator_column(
                    term.rotor(),
                    |s, x| {
                        filter_channel(s, x, |y, u0, u1, dt| {
                            first_order_lag_linear(y, u0, u1, tau, dt)
                        })
                    },
                    tilt,
                ))
            }
            Term::TiltRateLimit(i) => {
                let rate = th(0);
                fixed(self.actuator_column(
                    Some(i),
                    |s, x| filter_channel(s, x, |y, _, u1, dt| rate_limited(y, u1, rate, dt)),
                    true,
                ))
            }
            Term::TiltBacklash(i) => {
                let width = th(0);
                fixed(self.actuator_column(
                    Some(i),
                    |s, x| filter_channel(s, x, |y, _, u1, _| backlash(y, u1, width)),
                    true,
                ))
            }
            Term::TiltBias(i) => {
                // exact: rotor i's wrench (eq. 2.6-2.7) at alpha + b minus at alpha
                let b = th(0);
                let geom = self.data.geom;
                fixed(self.per_point(wind_w, |s, k, ctx| {
                    let alpha = s.rotors(&s.alpha, k)[i];
                    let omega_sq = ctx.omega_sq[i].max(0.0);
                    let biased = s.lambda_at(geom, k, i, alpha + b);
                    let (f, t) = geom.wrench_column(i, alpha + b, biased);
                    Wrench {
                        force_b: f * omega_sq,
                        torque_b: t * omega_sq,
                    } + self.rotor_wrench(ctx, i, omega_sq, alpha) * -1.0
                }))
            }
            Term::VoltageSag => {
                // exact: Omega_true = Omega (1 - sigma E)^2 with sigma = sag / V_nom, i.e. the full
                // rotor wrench times ((1 - sigma E)^2 - 1)
                let sigma = th(0);
                fixed(self.per_point(wind_w, |s, k, ctx| {
                    let alpha = s.rotors(&s.alpha, k);
                    let factor = (1.0 - sigma * s.energy_j[k]).max(0.0).powi(2) - 1.0;
                    let mut w = Wrench::default();
                    for (i, (omega_sq, a)) in ctx.omega_sq.iter().zip(alpha).enumerate() {
                        w += self.rotor_wrench(ctx, i, omega_sq.max(0.0), *a);
                    }
                    w * factor
                }))
            }
        }
    }

    /// Physical parameters of `term` from its linear coefficients `coef` and nonlinear `theta`.
    pub fn parameters(&self, term: &Term, coef: &[f64], theta: &[f64]) -> Vec<Param> {
        let g = self.data.geom;
        let c = |k: usize| coef.get(k).copied().unwrap_or(f64::NAN);
        let t = |k: usize| theta.get(k).copied().unwrap_or(f64::NAN);
        match *term {
            Term::AccelBias => (0..3)
                .map(|a| param(&format!("bias_{}_m_s2", AXIS_LETTER[a]), c(a), "m/s^2"))
                .collect(),
            Term::ThrustAxisTilt => (0..2)
                .map(|a| {
                    let lean = c(a).clamp(-1.0, 1.0).asin();
                    param(&format!("lean_toward_{}_rad", AXIS_LETTER[a]), lean, "rad")
                })
                .collect(),
            Term::ThrustCurve => vec![param("rotor_speed_exponent", 2.0 + c(0), "1")],
            Term::Generic(Generic::TorqueBias(a)) => vec![param(
                &format!("torque_{}_n_m", AXIS_LETTER[a]),
                c(0),
                "N m",
            )],
            Term::Generic(Generic::ForceBias(a)) => {
                vec![param(&format!("force_{}_n", AXIS_LETTER[a]), c(0), "N")]
            }
            Term::Generic(
                Generic::Signal(..)
                | Generic::SignalWithMean(..)
                | Generic::ThrustWith(..)
                | Generic::ThrustTilt(_)
                | Generic::ThrustWithRotorSpeed(_),
            ) => vec![param("coefficient", c(0), "N or N m per signal unit")],
            Term::ThrustCoefficient => vec![
                param("thrust_coefficient", g.c_f * (1.0 + c(0)), "N/(rad/s)^2"),
                param("factor", 1.0 + c(0), "1"),
            ],
            // r_f = f (m / m_true - 1)
            Term::Mass => vec![param("mass_kg", g.mass_kg / (1.0 + c(0)), "kg")],
            Term::RotorThrustLoss(_) => vec![
                param("thrust_factor", 1.0 + c(0), "1"),
                param("thrust_coefficient", g.c_f * (1.0 + c(0)), "N/(rad/s)^2"),
            ],
            Term::ComOffset => (0..3)
                .map(|a| param(&format!("{}_m", AXIS_LETTER[a]), c(a), "m"))
                .collect(),
            Term::RotorDrag => vec![param("coefficient", c(0), "N/(rad/s m/s)")],
            Term::BodyDrag => vec![param("coefficient", c(0), "N s^2/m^2")],
            Term::Inflow => vec![param("coefficient", c(0), "N/(rad/s m/s)")],
            Term::GroundCheesemanBennett => vec![param("strength", t(0), "1")],
            Term::GroundSanchezCuevas => vec![param("body_lift", t(0), "1")],
            Term::Ceiling => vec![param("height_m", t(0), "m"), param("strength", c(0), "1")],
            Term::MotorLag | Term::TiltLag(_) => vec![param("time_constant_s", t(0), "s")],
            Term::TiltRateLimit(_) => vec![param("rate_limit_rad_s", t(0), "rad/s")],
            Term::TiltBacklash(_) => vec![param("width_rad", t(0), "rad")],
            Term::TiltBias(_) => vec![param("bias_rad", t(0), "rad")],
            Term::VoltageSag => vec![
                param("relative_sag_per_j", t(0), "1/J"),
                param("thrust_loss_per_j", 2.0 * t(0), "1/J"),
            ],
        }
    }

    /// Sign and magnitude plausibility of a fitted term; `Err` says why not.
    pub fn plausible(&self, term: &Term, params: &[Param]) -> Result<(), String> {
        let g = self.data.geom;
        let v = |k: usize| params.get(k).map_or(f64::NAN, |p| p.value);
        let within = |x: f64, lo: f64, hi: f64, what: &str| {
            if x.is_finite() && x >= lo && x <= hi {
                Ok(())
            } else {
                Err(format!(
                    "{what} = {x:.4} is outside the plausible range [{lo}, {hi}]"
                ))
            }
        };
        let arm = g.rotor_pos_b.iter().map(|p| p.norm()).fold(0.0, f64::max);
        // magnitudes are bounded by the thrust the rotors gave (checked by the selection for
        // every term); here only what the physics of each law demands
        match term {
            // a nonlinear parameter's plausible range is its search range (`Term::hyper`): the
            // selection rejects a value at either edge of it
            Term::GroundCheesemanBennett
            | Term::GroundSanchezCuevas
            | Term::MotorLag
            | Term::TiltLag(_)
            | Term::TiltRateLimit(_)
            | Term::TiltBacklash(_)
            | Term::TiltBias(_)
            | Term::VoltageSag => Ok(()),
            Term::AccelBias | Term::ThrustAxisTilt | Term::Generic(_) => Ok(()),
            Term::ThrustCoefficient => within(v(1), 0.5, 1.5, "thrust factor"),
            // momentum theory gives 2; measured propellers lie within a few tenths of it
            Term::ThrustCurve => within(v(0), 1.0, 3.0, "rotor-speed exponent"),
            Term::Mass => within(v(0) / g.mass_kg, 0.5, 2.0, "mass / nominal"),
            // a damaged rotor loses thrust: a factor above 1 is not this effect
            Term::RotorThrustLoss(_) => within(v(0), 0.2, 1.005, "rotor thrust factor"),
            Term::ComOffset => {
                let norm = (v(0).powi(2) + v(1).powi(2) + v(2).powi(2)).sqrt();
                within(norm, 0.0, 0.5 * arm, "|CoM offset| (m)")
            }
            // drag opposes the air's motion relative to the vehicle
            Term::RotorDrag | Term::Inflow | Term::BodyDrag => {
                within(v(0), 0.0, f64::INFINITY, "drag coefficient")
            }
            Term::Ceiling => within(v(1), 0.05, 4.0, "strength"),
        }
    }
}
