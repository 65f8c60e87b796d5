//! Generic terms, which name no effect, and the signals they and the report's "unexplained"
//! section use: what lets the selection explain a residual without naming a physical cause,
//! and what a name must beat.

use super::signals::Signals;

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
    pub(super) fn value(self, s: &Signals, k: usize) -> f64 {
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

/// A generic term: a residual that follows a signal, a constant, or a thrust ratio, with no
/// physical effect named.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Generic {
    /// Constant torque on one body axis.
    TorqueBias(usize),
    /// Constant force on one body axis (what a velocity-only log shows of a constant
    /// external force; with an accelerometer, `AccelBias` is the named alternative).
    ForceBias(usize),
    /// A signal (centred) on one residual axis.
    Signal(Signal, usize),
    /// The same signal with its mean kept (used to test whether a named offset-like effect is
    /// only the mean of a generic one).
    SignalWithMean(Signal, usize),
    /// Every rotor's thrust wrench times a signal (centred; with its mean kept when the
    /// flag is set): a thrust ratio that varies with the signal (e.g. with airspeed), which no
    /// constant thrust-scale error explains.
    ThrustWith(Signal, bool),
    /// A force along body axis x or y proportional to the total thrust (a thrust line
    /// tilted against the body axes); the alternative a wind must beat.
    ThrustTilt(usize),
    /// Every rotor's thrust wrench times its own relative speed deviation
    /// (w_i - w_mean) / w_mean (with the flag, from the nominal hover speed instead of the
    /// mean): a thrust that does not grow as w_i^2.
    ThrustWithRotorSpeed(bool),
}
