//! Reference trajectories: sums of sines (analytic position, velocity and acceleration), an
//! attitude reference (yaw turns and roll/pitch swings) and a tilt schedule.

use nalgebra::{Rotation3, Vector3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A * sin(w t + phase).
#[derive(Clone, Copy, Debug)]
pub struct Sine {
    pub amplitude: f64,
    pub rad_s: f64,
    pub phase_rad: f64,
}

impl Sine {
    pub fn new(amplitude: f64, rad_s: f64, phase_rad: f64) -> Sine {
        Sine {
            amplitude,
            rad_s,
            phase_rad,
        }
    }
    /// (value, first derivative, second derivative) at t.
    pub fn eval(&self, t_s: f64) -> (f64, f64, f64) {
        let a = self.rad_s * t_s + self.phase_rad;
        let (s, c) = a.sin_cos();
        let w = self.rad_s;
        (
            self.amplitude * s,
            self.amplitude * w * c,
            -self.amplitude * w * w * s,
        )
    }
}

/// An offset plus sines.
#[derive(Clone, Debug, Default)]
pub struct MultiSine {
    pub offset: f64,
    pub terms: Vec<Sine>,
}

impl MultiSine {
    pub fn eval(&self, t_s: f64) -> (f64, f64, f64) {
        self.terms.iter().fold((self.offset, 0.0, 0.0), |acc, s| {
            let (a, b, c) = s.eval(t_s);
            (acc.0 + a, acc.1 + b, acc.2 + c)
        })
    }
}

/// The reference at one instant.
pub struct Reference {
    pub p: Vector3<f64>,
    pub v: Vector3<f64>,
    pub a: Vector3<f64>,
    pub yaw_rad: f64,
    /// Extra roll and pitch swings on top of what the controller chooses, rad.
    pub swing_rad: (f64, f64),
    /// Tilts of the rotors (empty for fixed rotors).
    pub alpha_rad: Vec<f64>,
}

/// A full trajectory.
#[derive(Clone, Debug, Default)]
pub struct Trajectory {
    pub axes: [MultiSine; 3],
    pub yaw: MultiSine,
    pub roll: MultiSine,
    pub pitch: MultiSine,
    /// Per rotor tilt schedule.
    pub tilts: Vec<MultiSine>,
}

impl Trajectory {
    pub fn at(&self, t_s: f64) -> Reference {
        let e: Vec<(f64, f64, f64)> = self.axes.iter().map(|m| m.eval(t_s)).collect();
        Reference {
            p: Vector3::new(e[0].0, e[1].0, e[2].0),
            v: Vector3::new(e[0].1, e[1].1, e[2].1),
            a: Vector3::new(e[0].2, e[1].2, e[2].2),
            yaw_rad: self.yaw.eval(t_s).0,
            swing_rad: (self.roll.eval(t_s).0, self.pitch.eval(t_s).0),
            alpha_rad: self.tilts.iter().map(|m| m.eval(t_s).0).collect(),
        }
    }

    /// Hexarotor flight over the box (top at z = 0, |x|, |y| < 4 m): horizontal speeds up to
    /// about 3 m/s, x crossing the box edge at +-4 m, CoM height 0.35-1.75 m, yaw turns of
    /// +-1.6 rad, roll/pitch swings of 0.04 rad, alternating tilts +-0.3 rad with slow and fast
    /// variations of up to 0.16 rad (so the tilt servos reverse; |alpha| >= 0.14 keeps the
    /// 6 x 6 thrust map well conditioned). The seed changes phases and frequencies.
    pub fn hexarotor(seed: u64) -> Trajectory {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut ph = || rng.random_range(0.0..std::f64::consts::TAU);
        let k = 1.0 + 0.05 * ((seed % 5) as f64 - 2.0);
        let x = MultiSine {
            offset: 0.0,
            terms: vec![
                Sine::new(3.4, 0.45 * k, ph()),
                Sine::new(1.0, 0.9 * k, ph()),
            ],
        };
        let y = MultiSine {
            offset: 0.0,
            terms: vec![Sine::new(2.4, 0.31 * k, ph()), Sine::new(0.8, 0.77, ph())],
        };
        let z = MultiSine {
            offset: 1.05,
            terms: vec![Sine::new(0.5, 0.23 * k, ph()), Sine::new(0.2, 0.61, ph())],
        };
        let yaw = MultiSine {
            offset: 0.0,
            terms: vec![Sine::new(1.2, 0.13 * k, ph()), Sine::new(0.4, 0.5, ph())],
        };
        let roll = MultiSine {
            offset: 0.0,
            terms: vec![Sine::new(0.04, 0.7 * k, ph())],
        };
        let pitch = MultiSine {
            offset: 0.0,
            terms: vec![Sine::new(0.04, 0.53 * k, ph())],
        };
        // Common-mode part times the alternating sign (its yaw torques cancel), plus a small
        // independent part per rotor so that each servo's own signature is excited.
        let common = [
            Sine::new(0.06, 0.4, ph()),
            Sine::new(0.05, 1.3 * k, ph()),
            Sine::new(0.03, 2.9, ph()),
        ];
        let tilts = (0..6)
            .map(|i| {
                let sign = if i % 2 == 0 { 1.0 } else { -1.0 };
                let mut terms: Vec<Sine> = common
                    .iter()
                    .map(|c| Sine::new(c.amplitude * sign, c.rad_s, c.phase_rad))
                    .collect();
                terms.push(Sine::new(0.02, 1.7 + 0.13 * i as f64, ph()));
                MultiSine {
                    offset: 0.3 * sign,
                    terms,
                }
            })
            .collect();
        Trajectory {
            axes: [x, y, z],
            yaw,
            roll,
            pitch,
            tilts,
        }
    }

    /// Fan-wind quadrotor figure eight: x = 1.25 sin t, z = 1.5 + 0.75 sin 2t, y = 0, yaw 0.
    pub fn figure_eight() -> Trajectory {
        Trajectory {
            axes: [
                MultiSine {
                    offset: 0.0,
                    terms: vec![Sine::new(1.25, 1.0, 0.0)],
                },
                MultiSine::default(),
                MultiSine {
                    offset: 1.5,
                    terms: vec![Sine::new(0.75, 2.0, 0.0)],
                },
            ],
            ..Trajectory::default()
        }
    }
}

/// R_d = R_Z(yaw) R_Y(pitch) R_X(roll) (ZYX Euler).
pub fn rotation_zyx(yaw_rad: f64, pitch_rad: f64, roll_rad: f64) -> Rotation3<f64> {
    Rotation3::from_euler_angles(roll_rad, pitch_rad, yaw_rad)
}
