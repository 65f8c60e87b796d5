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

/// Signals that generic terms and the "unexplained" report use.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Signal {
    VelocityBodyX,
    VelocityBodyY,
    VelocityBodyZ,
    Speed,
    VelocityBodyXSquared,
    VelocityBodyYSquared,
    VelocityBodyZSquared,
    HorizontalSpeedSquared,
    RateX,
    RateY,
    RateZ,
    MeanSquaredRotorSpeed,
    MeanTilt,
    MeanTiltRate,
    HeightAboveSurface,
    Altitude,
    Time,
    Roll,
    Pitch,
    SinYaw,
    CosYaw,
    Energy,
}

impl Signal {
    pub const ALL: [Signal; 22] = [
        Signal::VelocityBodyX,
        Signal::VelocityBodyY,
        Signal::VelocityBodyZ,
        Signal::Speed,
        Signal::VelocityBodyXSquared,
        Signal::VelocityBodyYSquared,
        Signal::VelocityBodyZSquared,
        Signal::HorizontalSpeedSquared,
        Signal::RateX,
        Signal::RateY,
        Signal::RateZ,
        Signal::MeanSquaredRotorSpeed,
        Signal::MeanTilt,
        Signal::MeanTiltRate,
        Signal::HeightAboveSurface,
        Signal::Altitude,
        Signal::Time,
        Signal::Roll,
        Signal::Pitch,
        Signal::SinYaw,
        Signal::CosYaw,
        Signal::Energy,
    ];

    /// Whether the signal needs the velocity (all of it: a body component mixes the horizontal
    /// ones in).
    pub fn uses_velocity(self) -> bool {
        matches!(
            self,
            Signal::VelocityBodyX
                | Signal::VelocityBodyY
                | Signal::VelocityBodyZ
                | Signal::Speed
                | Signal::VelocityBodyXSquared
                | Signal::VelocityBodyYSquared
                | Signal::VelocityBodyZSquared
                | Signal::HorizontalSpeedSquared
        )
    }

    pub fn name(self) -> &'static str {
        match self {
            Signal::VelocityBodyX => "v_x (body)",
            Signal::VelocityBodyY => "v_y (body)",
            Signal::VelocityBodyZ => "v_z (body)",
            Signal::Speed => "speed |v|",
            Signal::VelocityBodyXSquared => "v_x^2 (body)",
            Signal::VelocityBodyYSquared => "v_y^2 (body)",
            Signal::VelocityBodyZSquared => "v_z^2 (body)",
            Signal::HorizontalSpeedSquared => "v_x^2 + v_y^2 (body)",
            Signal::RateX => "omega_x",
            Signal::RateY => "omega_y",
            Signal::RateZ => "omega_z",
            Signal::MeanSquaredRotorSpeed => "mean rotor Omega",
            Signal::MeanTilt => "mean tilt alpha",
            Signal::MeanTiltRate => "mean |d alpha / dt|",
            Signal::HeightAboveSurface => "mean rotor height above surface",
            Signal::Altitude => "z",
            Signal::Time => "time",
            Signal::Roll => "roll",
            Signal::Pitch => "pitch",
            Signal::SinYaw => "sin(yaw)",
            Signal::CosYaw => "cos(yaw)",
            Signal::Energy => "energy used",
        }
    }

    /// Value at sample k of `s`.
    fn value(self, s: &Signals, k: usize) -> f64 {
        let r = &s.r_wb[k];
        let v_b = r.transpose() * s.v_w[k];
        let rot = nalgebra::Rotation3::from_matrix_unchecked(*r);
        let (roll, pitch, yaw) = rot.euler_angles();
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
        match self {
            Signal::VelocityBodyX => v_b.x,
            Signal::VelocityBodyY => v_b.y,
            Signal::VelocityBodyZ => v_b.z,
            Signal::Speed => v_b.norm(),
            Signal::VelocityBodyXSquared => v_b.x * v_b.x,
            Signal::VelocityBodyYSquared => v_b.y * v_b.y,
            Signal::VelocityBodyZSquared => v_b.z * v_b.z,
            Signal::HorizontalSpeedSquared => v_b.x * v_b.x + v_b.y * v_b.y,
            Signal::RateX => s.omega_b[k].x,
            Signal::RateY => s.omega_b[k].y,
            Signal::RateZ => s.omega_b[k].z,
            Signal::MeanSquaredRotorSpeed => mean(s.rotors(&s.omega_sq, k)),
            Signal::MeanTilt => mean(s.rotors(&s.alpha, k)),
            Signal::MeanTiltRate => {
                let (a, b) = (k.saturating_sub(1), (k + 1).min(s.len() - 1));
                let dt = (s.t[b] - s.t[a]).max(1e-9);
                let (ra, rb) = (s.rotors(&s.alpha, a), s.rotors(&s.alpha, b));
                ra.iter()
                    .zip(rb)
                    .map(|(x, y)| (y - x).abs() / dt)
                    .sum::<f64>()
                    / s.n as f64
            }
            Signal::HeightAboveSurface => mean(s.rotors(&s.height, k)).min(10.0),
            Signal::Altitude => s.p_w[k].z,
            Signal::Time => s.t[k],
            Signal::Roll => roll,
            Signal::Pitch => pitch,
            Signal::SinYaw => yaw.sin(),
            Signal::CosYaw => yaw.cos(),
            Signal::Energy => s.energy_j[k],
        }
    }
}

/// A candidate term.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Term {
    /// Constant specific-force error in B (accelerometer bias), three coefficients.
    AccelBias,
    /// All rotors' c_f off by a factor.
    ThrustCoefficient,
    /// Mass off by a factor.
    Mass,
    /// One rotor's c_f off by a factor (damaged propeller).
    RotorThrustLoss(usize),
    /// CoM offset in B, three coefficients.
    ComOffset,
    RotorDrag,
    BodyDrag,
    Inflow,
    /// Cheeseman-Bennett ground law with strength k (nonlinear).
    GroundCheesemanBennett,
    /// Sanchez-Cuevas multirotor ground law with body lift K_b (nonlinear).
    GroundSanchezCuevas,
    /// Ceiling at an unknown height (nonlinear) with a fitted strength.
    Ceiling,
    /// First-order lag of all rotor speeds (nonlinear time constant).
    MotorLag,
    /// First-order lag of one tilt servo.
    TiltLag(usize),
    /// Rate limit of one tilt servo.
    TiltRateLimit(usize),
    /// Backlash of one tilt servo.
    TiltBacklash(usize),
    /// Constant tilt error of one arm.
    TiltBias(usize),
    /// Thrust falling with the energy drawn (battery sag under command-driven thrust).
    VoltageSag,
    /// The thrust line leaning against the body z axis (a bent motor mount or frame, or the
    /// pose's body frame set off the thrust axis): a body force along x and y proportional to
    /// the total thrust, two coefficients (the lean toward +x and +y, rad).
    ThrustAxisTilt,
    /// A thrust curve T = c_f w_h^2 (w / w_h)^p that is not quadratic (p != 2), anchored at the
    /// nominal hover speed w_h; linear in p - 2: T ~ c_f w^2 (1 + (p - 2) ln(w / w_h)).
    ThrustCurve,
    /// Generic: constant torque on one body axis.
    TorqueBias(usize),
    /// Generic: constant force on one body axis (what a velocity-only log shows of a constant
    /// external force; with an accelerometer, `AccelBias` is the named alternative).
    ForceBias(usize),
    /// Generic: a signal (centred) on one residual axis.
    Generic(Signal, usize),
    /// The same signal with its mean kept (used to test whether a named offset-like effect is
    /// only the mean of a generic one).
    GenericWithMean(Signal, usize),
    /// Generic: every rotor's thrust wrench times a signal (centred; with its mean kept when the
    /// flag is set): a thrust ratio that varies with the signal (e.g. with airspeed), which no
    /// constant thrust-scale error explains.
    ThrustWith(Signal, bool),
    /// Generic: a force along body axis x or y proportional to the total thrust (a thrust line
    /// tilted against the body axes); the alternative a wind must beat.
    ThrustTilt(usize),
    /// Generic: every rotor's thrust wrench times its own relative speed deviation
    /// (w_i - w_mean) / w_mean (with the flag, from the nominal hover speed instead of the
    /// mean): a thrust that does not grow as w_i^2.
    ThrustWithRotorSpeed(bool),
}

/// A nonlinear parameter: name, unit and search range.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hyper {
    pub name: &'static str,
    pub unit: &'static str,
    pub lo: f64,
    pub hi: f64,
    /// Search in log space (positive parameters spanning decades).
    pub log: bool,
    /// Grid points before the golden-section refinement (more for sharply peaked laws).
    pub grid: usize,
}

/// A physical parameter of a fitted term.
#[derive(Clone, Debug, PartialEq)]
pub struct Param {
    pub name: String,
    pub value: f64,
    pub unit: &'static str,
}

fn param(name: &str, value: f64, unit: &'static str) -> Param {
    Param {
        name: name.to_string(),
        value,
        unit,
    }
}

const AXIS_LETTER: [&str; 3] = ["x", "y", "z"];

impl Term {
    /// The effect name reported (from the set), or "generic".
    pub fn effect(&self) -> &'static str {
        match self {
            Term::AccelBias => "accel_bias",
            Term::ThrustCoefficient => "thrust_coefficient",
            Term::Mass => "mass",
            Term::RotorThrustLoss(_) => "rotor_thrust_loss",
            Term::ComOffset => "com_offset",
            Term::RotorDrag => "rotor_drag",
            Term::BodyDrag => "body_drag",
            Term::Inflow => "inflow",
            Term::GroundCheesemanBennett | Term::GroundSanchezCuevas => "ground_effect_law",
            Term::Ceiling => "ceiling_effect",
            Term::MotorLag => "motor_lag",
            Term::TiltLag(_) | Term::TiltRateLimit(_) => "tilt_lag",
            Term::TiltBacklash(_) => "tilt_backlash",
            Term::TiltBias(_) => "tilt_bias",
            Term::VoltageSag => "voltage_sag",
            Term::ThrustAxisTilt => "thrust_axis_tilt",
            Term::ThrustCurve => "thrust_curve",
            Term::TorqueBias(_)
            | Term::ForceBias(_)
            | Term::Generic(..)
            | Term::GenericWithMean(..)
            | Term::ThrustWith(..)
            | Term::ThrustTilt(_)
            | Term::ThrustWithRotorSpeed(_) => "generic",
        }
    }

    pub fn is_generic(&self) -> bool {
        matches!(
            self,
            Term::TorqueBias(_)
                | Term::ForceBias(_)
                | Term::Generic(..)
                | Term::GenericWithMean(..)
                | Term::ThrustWith(..)
                | Term::ThrustTilt(_)
                | Term::ThrustWithRotorSpeed(_)
        )
    }

    /// The rotor (0-based) the term is about, if any.
    pub fn rotor(&self) -> Option<usize> {
        match self {
            Term::RotorThrustLoss(i)
            | Term::TiltLag(i)
            | Term::TiltRateLimit(i)
            | Term::TiltBacklash(i)
            | Term::TiltBias(i) => Some(*i),
            _ => None,
        }
    }

    /// Which form of the effect (for effects with several).
    pub fn form(&self) -> Option<&'static str> {
        match self {
            Term::GroundCheesemanBennett => Some("cheeseman-bennett"),
            Term::GroundSanchezCuevas => Some("sanchez-cuevas"),
            Term::TiltLag(_) => Some("first-order"),
            Term::TiltRateLimit(_) => Some("rate-limit"),
            _ => None,
        }
    }

    /// A unique label.
    pub fn label(&self) -> String {
        match self {
            Term::TorqueBias(a) => format!("constant torque t{}", AXIS_LETTER[*a]),
            Term::ForceBias(a) => format!("constant force f{}", AXIS_LETTER[*a]),
            Term::ThrustWith(sig, _) => format!("rotor thrust ~ {}", sig.name()),
            Term::ThrustTilt(a) => {
                format!("f{} ~ total thrust (thrust line tilted)", AXIS_LETTER[*a])
            }
            Term::ThrustWithRotorSpeed(_) => "rotor thrust ~ its own speed w_i (not w_i^2)".into(),
            Term::Generic(s, a) | Term::GenericWithMean(s, a) => {
                format!("{} ~ {}", super::residual::AXES[*a], s.name())
            }
            t => match (t.rotor(), t.form()) {
                (Some(i), Some(f)) => format!("{}[rotor {}] ({f})", t.effect(), i + 1),
                (Some(i), None) => format!("{}[rotor {}]", t.effect(), i + 1),
                (None, Some(f)) => format!("{} ({f})", t.effect()),
                (None, None) => t.effect().to_string(),
            },
        }
    }

    /// Terms that cannot be in a model together with this one: alternative forms of one effect,
    /// and the two readings of one thrust-scale error (the force the rotors give per unit of
    /// weight), which only the thrust moments can tell apart: one name, the other ambiguous.
    pub fn excludes(&self, other: &Term) -> bool {
        use Term::*;
        matches!(
            (self, other),
            (GroundCheesemanBennett, GroundSanchezCuevas)
                | (GroundSanchezCuevas, GroundCheesemanBennett)
                | (Mass, ThrustCoefficient)
                | (ThrustCoefficient, Mass)
        ) || matches!((self, other), (TiltLag(a), TiltRateLimit(b)) | (TiltRateLimit(a), TiltLag(b)) if a == b)
    }

    /// The same generic term with its signal's mean kept (itself for every other term).
    pub fn with_mean(&self) -> Term {
        match *self {
            Term::Generic(sig, a) => Term::GenericWithMean(sig, a),
            Term::ThrustWith(sig, _) => Term::ThrustWith(sig, true),
            Term::ThrustWithRotorSpeed(_) => Term::ThrustWithRotorSpeed(true),
            t => t,
        }
    }

    /// Whether the term's columns depend on the wind estimate (air-relative velocity).
    pub fn uses_wind(&self) -> bool {
        matches!(self, Term::RotorDrag | Term::BodyDrag | Term::Inflow)
    }

    /// Nonlinear parameters searched for this term.
    pub fn hyper(&self, data: &FitData) -> Vec<Hyper> {
        let h = |name, unit, lo, hi, log| Hyper {
            name,
            unit,
            lo,
            hi,
            log,
            grid: 9,
        };
        match self {
            Term::GroundCheesemanBennett => vec![h("strength", "1", 0.1, 4.0, true)],
            Term::GroundSanchezCuevas => vec![h("body_lift", "1", 0.0, 8.0, false)],
            Term::Ceiling => {
                let top = data
                    .signals
                    .iter()
                    .flat_map(|s| s.hub_z.iter().copied())
                    .fold(f64::NEG_INFINITY, f64::max);
                let r = data.geom.radius_m;
                vec![h("height_m", "m", top + 0.5 * r, top + 20.0 * r, true)]
            }
            Term::MotorLag | Term::TiltLag(_) => {
                vec![h("time_constant_s", "s", 0.003, 0.5, true)]
            }
            // the fit is sharply peaked at the true limit (a lower limit accumulates deficits)
            Term::TiltRateLimit(_) => vec![Hyper {
                grid: 21,
                ..h("rate_limit_rad_s", "rad/s", 0.2, 10.0, true)
            }],
            Term::TiltBacklash(_) => vec![h("width_rad", "rad", 0.002, 0.25, true)],
            Term::TiltBias(_) => vec![Hyper {
                grid: 15,
                ..h("bias_rad", "rad", -0.35, 0.35, false)
            }],
            Term::VoltageSag => {
                let e_max = data
                    .signals
                    .iter()
                    .flat_map(|s| s.energy_j.iter().copied())
                    .fold(1e-9, f64::max);
                // relative voltage drop per joule, up to 60 % at the end of the log
                vec![h(
                    "relative_sag_per_j",
                    "1/J",
                    1e-4 / e_max,
                    0.6 / e_max,
                    true,
                )]
            }
            _ => Vec::new(),
        }
    }
}

/// Columns of a term at the fit points (weighted, like the residual).
#[derive(Clone, Debug, PartialEq)]
pub struct TermColumns {
    /// One column per linear coefficient.
    pub free: Vec<Col>,
    /// The contribution with unit gain, if the term's size is set by its nonlinear parameters.
    pub fixed: Option<Col>,
}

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
            t.push(Term::ForceBias(a));
            t.push(Term::TorqueBias(a));
        }
        // thrust ratios that vary with a signal (energy and time are the named voltage sag's,
        // heights the named ground laws')
        t.push(Term::ThrustWithRotorSpeed(false));
        for sig in [
            Signal::HorizontalSpeedSquared,
            Signal::Speed,
            Signal::VelocityBodyZ,
        ] {
            if horizontal {
                t.push(Term::ThrustWith(sig, false));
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
                t.push(Term::Generic(*sig, a));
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
            Term::TorqueBias(a) => free(Col::Axis(3 + a, vec![1.0; len])),
            Term::ForceBias(a) => free(Col::Axis(a, vec![1.0; len])),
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
            Term::ThrustTilt(a) => free(self.per_point(wind_w, |_, _, ctx| {
                let mut e = Vec3::zeros();
                e[a] = Self::thrust_force(ctx).norm();
                Wrench {
                    force_b: e,
                    torque_b: Vec3::zeros(),
                }
            })),
            Term::ThrustWith(sig, mean_kept) => {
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
            Term::ThrustWithRotorSpeed(anchored) => {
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
            Term::Generic(sig, a) => free(Col::Axis(a, self.signal(sig).to_vec())),
            Term::GenericWithMean(sig, a) => {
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
            Term::TorqueBias(a) => vec![param(
                &format!("torque_{}_n_m", AXIS_LETTER[a]),
                c(0),
                "N m",
            )],
            Term::ForceBias(a) => vec![param(&format!("force_{}_n", AXIS_LETTER[a]), c(0), "N")],
            Term::Generic(..)
            | Term::GenericWithMean(..)
            | Term::ThrustWith(..)
            | Term::ThrustTilt(_)
            | Term::ThrustWithRotorSpeed(_) => {
                vec![param("coefficient", c(0), "N or N m per signal unit")]
            }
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
            Term::AccelBias
            | Term::ThrustAxisTilt
            | Term::TorqueBias(_)
            | Term::ForceBias(_)
            | Term::Generic(..)
            | Term::GenericWithMean(..)
            | Term::ThrustWith(..)
            | Term::ThrustTilt(_)
            | Term::ThrustWithRotorSpeed(_) => Ok(()),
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
            Term::GroundCheesemanBennett => within(v(0), 0.1, 4.0, "strength"),
            Term::GroundSanchezCuevas => within(v(0), 0.0, 8.0, "body lift K_b"),
            Term::Ceiling => within(v(1), 0.05, 4.0, "strength"),
            Term::MotorLag | Term::TiltLag(_) => within(v(0), 0.003, 0.5, "time constant (s)"),
            Term::TiltRateLimit(_) => within(v(0), 0.1, 10.0, "rate limit (rad/s)"),
            Term::TiltBacklash(_) => within(v(0), 0.002, 0.25, "width (rad)"),
            Term::TiltBias(_) => within(v(0).abs(), 0.0, 0.35, "|bias| (rad)"),
            Term::VoltageSag => {
                let e_max = self
                    .data
                    .signals
                    .iter()
                    .flat_map(|s| s.energy_j.iter().copied())
                    .fold(0.0, f64::max);
                within(
                    v(0) * e_max,
                    0.0,
                    0.6,
                    "relative voltage drop at the end of the log",
                )
            }
        }
    }
}
