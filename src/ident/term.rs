//! The candidate terms: each named effect (with its rotor and form), the generic terms, their
//! nonlinear search ranges and their physical parameters.

pub use super::generic::{Generic, Signal};
use super::residual::FitData;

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
    /// A term that names no effect.
    Generic(Generic),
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

pub(super) fn param(name: &str, value: f64, unit: &'static str) -> Param {
    Param {
        name: name.to_string(),
        value,
        unit,
    }
}

pub(super) const AXIS_LETTER: [&str; 3] = ["x", "y", "z"];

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
            Term::Generic(_) => "generic",
        }
    }

    pub fn is_generic(&self) -> bool {
        matches!(self, Term::Generic(_))
    }

    /// The rotor (0-based) the term is about, if any.
    pub fn rotor(&self) -> Option<usize> {
        match self {
            Term::RotorThrustLoss(i)
            | Term::TiltLag(i)
            | Term::TiltRateLimit(i)
            | Term::TiltBacklash(i)
            | Term::TiltBias(i) => Some(*i),
            Term::AccelBias
            | Term::ThrustCoefficient
            | Term::Mass
            | Term::ComOffset
            | Term::RotorDrag
            | Term::BodyDrag
            | Term::Inflow
            | Term::GroundCheesemanBennett
            | Term::GroundSanchezCuevas
            | Term::Ceiling
            | Term::MotorLag
            | Term::VoltageSag
            | Term::ThrustAxisTilt
            | Term::ThrustCurve
            | Term::Generic(_) => None,
        }
    }

    /// Which form of the effect (for effects with several).
    pub fn form(&self) -> Option<&'static str> {
        match self {
            Term::GroundCheesemanBennett => Some("cheeseman-bennett"),
            Term::GroundSanchezCuevas => Some("sanchez-cuevas"),
            Term::TiltLag(_) => Some("first-order"),
            Term::TiltRateLimit(_) => Some("rate-limit"),
            Term::AccelBias
            | Term::ThrustCoefficient
            | Term::Mass
            | Term::RotorThrustLoss(_)
            | Term::ComOffset
            | Term::RotorDrag
            | Term::BodyDrag
            | Term::Inflow
            | Term::Ceiling
            | Term::MotorLag
            | Term::TiltBacklash(_)
            | Term::TiltBias(_)
            | Term::VoltageSag
            | Term::ThrustAxisTilt
            | Term::ThrustCurve
            | Term::Generic(_) => None,
        }
    }

    /// A unique label.
    pub fn label(&self) -> String {
        match self {
            Term::Generic(Generic::TorqueBias(a)) => {
                format!("constant torque t{}", AXIS_LETTER[*a])
            }
            Term::Generic(Generic::ForceBias(a)) => format!("constant force f{}", AXIS_LETTER[*a]),
            Term::Generic(Generic::ThrustWith(sig, _)) => format!("rotor thrust ~ {}", sig.name()),
            Term::Generic(Generic::ThrustTilt(a)) => {
                format!("f{} ~ total thrust (thrust line tilted)", AXIS_LETTER[*a])
            }
            Term::Generic(Generic::ThrustWithRotorSpeed(_)) => {
                "rotor thrust ~ its own speed w_i (not w_i^2)".into()
            }
            Term::Generic(Generic::Signal(s, a)) | Term::Generic(Generic::SignalWithMean(s, a)) => {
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
            Term::Generic(Generic::Signal(sig, a)) => {
                Term::Generic(Generic::SignalWithMean(sig, a))
            }
            Term::Generic(Generic::ThrustWith(sig, _)) => {
                Term::Generic(Generic::ThrustWith(sig, true))
            }
            Term::Generic(Generic::ThrustWithRotorSpeed(_)) => {
                Term::Generic(Generic::ThrustWithRotorSpeed(true))
            }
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
                ..h("rate_limit_rad_s", "rad/s", 0.05, 10.0, true)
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
            // linear terms: their coefficients are fitted, nothing is searched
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
            | Term::Generic(_) => Vec::new(),
        }
    }
}
