//! C^3 rest-to-rest trajectories: 7th-order polynomial blends in position and along a fixed
//! rotation axis in attitude, so that p_dddot_d and omega_ddot_d exist and are continuous.

use nalgebra::{Rotation3, Unit};

use crate::model::{Mat3, Vec3};
use crate::msg::Reference;

/// Position and attitude.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// Position in W, m.
    pub p: Vec3,
    /// R_B^W.
    pub r: Mat3,
}

impl Pose {
    /// A level pose with heading `yaw` (rad, about W z, counter-clockwise seen from above).
    pub fn level(p: Vec3, yaw: f64) -> Pose {
        Pose {
            p,
            r: *Rotation3::from_euler_angles(0.0, 0.0, yaw).matrix(),
        }
    }

    /// A pose with ZYX Euler angles roll, pitch, yaw (rad).
    pub fn euler(p: Vec3, roll: f64, pitch: f64, yaw: f64) -> Pose {
        Pose {
            p,
            r: *Rotation3::from_euler_angles(roll, pitch, yaw).matrix(),
        }
    }
}

/// s(tau) = 35 tau^4 - 84 tau^5 + 70 tau^6 - 20 tau^7 and its derivatives in tau: the
/// 7th-order blend from 0 to 1 with zero velocity, acceleration and jerk at both ends.
pub fn blend7(tau: f64) -> [f64; 4] {
    let t = tau.clamp(0.0, 1.0);
    let (t2, t3) = (t * t, t * t * t);
    let t4 = t2 * t2;
    [
        t4 * (35.0 - 84.0 * t + 70.0 * t2 - 20.0 * t3),
        t3 * (140.0 - 420.0 * t + 420.0 * t2 - 140.0 * t3),
        t2 * (420.0 - 1680.0 * t + 2100.0 * t2 - 840.0 * t3),
        t * (840.0 - 5040.0 * t + 8400.0 * t2 - 4200.0 * t3),
    ]
}

/// One rest-to-rest motion from `from` to `to`, starting at `t0` s and lasting `duration` s.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segment {
    pub t0: f64,
    pub duration: f64,
    pub from: Pose,
    pub to: Pose,
}

impl Segment {
    pub fn end_time(&self) -> f64 {
        self.t0 + self.duration
    }

    /// Reference at time t (s); holds `from` before and `to` after the segment.
    pub fn sample(&self, t: f64) -> Reference {
        let tau = if self.duration > 0.0 {
            (t - self.t0) / self.duration
        } else {
            1.0
        };
        let [s, ds, dds, ddds] = blend7(tau);
        let inside = (0.0..1.0).contains(&tau) && self.duration > 0.0;
        let (k1, k2, k3) = if inside {
            let d = self.duration;
            (ds / d, dds / (d * d), ddds / (d * d * d))
        } else {
            (0.0, 0.0, 0.0)
        };
        let dp = self.to.p - self.from.p;
        // R_d = R_0 exp(s theta k): omega_d = s_dot theta k in the desired frame.
        let rel = Rotation3::from_matrix_unchecked(self.from.r.transpose() * self.to.r);
        let (axis, angle) = rel
            .axis_angle()
            .map(|(a, th)| (a.into_inner(), th))
            .unwrap_or((Vec3::z(), 0.0));
        let r = self.from.r
            * Rotation3::from_axis_angle(&Unit::new_unchecked(axis), s * angle).matrix();
        Reference {
            p: self.from.p + dp * s,
            v: dp * k1,
            a: dp * k2,
            j: dp * k3,
            r,
            omega: axis * (angle * k1),
            omega_dot: axis * (angle * k2),
            omega_ddot: axis * (angle * k3),
        }
    }
}

/// A sequence of segments; before the first it holds the first pose, after the last the last.
#[derive(Clone, Debug, PartialEq)]
pub struct Trajectory {
    segments: Vec<Segment>,
    hold: Pose,
}

impl Trajectory {
    /// Hold one pose forever.
    pub fn hold(pose: Pose) -> Trajectory {
        Trajectory {
            segments: Vec::new(),
            hold: pose,
        }
    }

    /// Rest-to-rest moves through `waypoints` (pose, duration s), starting at `start` at time t0.
    pub fn through(t0: f64, start: Pose, waypoints: &[(Pose, f64)]) -> Trajectory {
        let mut segments = Vec::new();
        let (mut t, mut from) = (t0, start);
        for (to, duration) in waypoints {
            segments.push(Segment {
                t0: t,
                duration: *duration,
                from,
                to: *to,
            });
            t += duration;
            from = *to;
        }
        Trajectory {
            segments,
            hold: from,
        }
    }

    /// Checks that every time and pose is finite and every duration non-negative.
    pub fn validate(&self) -> Result<(), &'static str> {
        let pose_ok = |p: &Pose| p.p.iter().chain(p.r.iter()).all(|x| x.is_finite());
        if !pose_ok(&self.hold) {
            return Err("a pose is not finite");
        }
        for s in &self.segments {
            if !(s.t0.is_finite() && s.duration.is_finite()) {
                return Err("a time is not finite");
            }
            if s.duration < 0.0 {
                return Err("a duration is negative");
            }
            if !pose_ok(&s.from) || !pose_ok(&s.to) {
                return Err("a pose is not finite");
            }
        }
        Ok(())
    }

    pub fn segments(&self) -> &[Segment] {
        &self.segments
    }

    /// Time at which the last segment ends, s.
    pub fn end_time(&self) -> f64 {
        self.segments.last().map_or(0.0, |s| s.end_time())
    }

    /// The final pose.
    pub fn final_pose(&self) -> Pose {
        self.hold
    }

    pub fn sample(&self, t: f64) -> Reference {
        for seg in &self.segments {
            if t < seg.end_time() {
                return seg.sample(t);
            }
        }
        Reference::hold(self.hold.p, self.hold.r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blend_has_rest_boundaries_and_its_derivatives_are_consistent() {
        assert_eq!(blend7(0.0), [0.0; 4]);
        let end = blend7(1.0);
        assert!(
            (end[0] - 1.0).abs() < 1e-12
                && end[1].abs() < 1e-9
                && end[2].abs() < 1e-9
                && end[3].abs() < 1e-9
        );
        let h = 1e-6;
        for tau in [0.1, 0.37, 0.5, 0.9] {
            let (a, b) = (blend7(tau - h), blend7(tau + h));
            let c = blend7(tau);
            for k in 0..3 {
                assert!(((b[k] - a[k]) / (2.0 * h) - c[k + 1]).abs() < 1e-5);
            }
        }
        // symmetric: halfway at tau = 1/2
        assert!((blend7(0.5)[0] - 0.5).abs() < 1e-12);
    }

    #[test]
    fn segment_position_derivatives_are_consistent_and_attitude_rotates_about_one_axis() {
        let from = Pose::level(Vec3::new(0.0, 0.0, 1.0), 0.0);
        let to = Pose::euler(Vec3::new(4.0, 0.0, 1.0), 0.0, 0.0, 1.0);
        let seg = Segment {
            t0: 1.0,
            duration: 8.0,
            from,
            to,
        };
        let h = 1e-5;
        for t in [1.5, 3.0, 5.0, 8.5] {
            let (a, b, c) = (seg.sample(t - h), seg.sample(t + h), seg.sample(t));
            assert!(((b.p - a.p) / (2.0 * h) - c.v).norm() < 1e-6);
            assert!(((b.v - a.v) / (2.0 * h) - c.a).norm() < 1e-6);
            assert!(((b.a - a.a) / (2.0 * h) - c.j).norm() < 1e-5);
            // R_d^T R_d_dot = [omega_d]x
            let rdot = (b.r - a.r) / (2.0 * h);
            let w = c.r.transpose() * rdot;
            assert!((Vec3::new(w[(2, 1)], w[(0, 2)], w[(1, 0)]) - c.omega).norm() < 1e-6);
        }
        assert!((seg.sample(9.0).p - to.p).norm() < 1e-12);
        assert!((seg.sample(9.0).r - to.r).norm() < 1e-12);
        assert_eq!(seg.sample(0.0).p, from.p);
    }
}
