//! Reference generation for the thesis controller, which needs C^3 references (p_dddot_d and
//! omega_ddot_d continuous).
//!
//! Two sources:
//! * **Plans**: rest-to-rest 7th-order segments ([`Trajectory::through`]) for takeoff, waypoints,
//!   landing, RTL and reposition. A segment's duration comes from the distance and the speed,
//!   climb/descent, acceleration and yaw-rate limits.
//! * **Smoothing**: a critically damped 4th-order linear prefilter per axis,
//!   x'''' = w^4 (r - x) + 4 w^3 (v_r - x') + 6 w^2 (a_r - x'') - 4 w x''',
//!   for offboard setpoints and for braking. Its state is (x, x', x'', x'''), so it starts from any
//!   reference without a jump, and its output is C^3 whatever the setpoints do. The position error
//!   fed in is clipped to D = 4 v_max / w, so that the speed stays near the limit (with the error
//!   held at D the chain settles at v = w D / 4). Attitude is filtered as a rotation vector phi about a base attitude
//!   (R_d = R_base exp(phi)), with omega_d ~ phi' (exact while the rotation axis is fixed, second
//!   order in |phi| otherwise; the controller's attitude feedback absorbs the rest). The base is
//!   moved to the current attitude whenever the filter is at rest.
//!
//! A new plan never starts from a moving reference: the smoother first brakes to rest, then the
//! plan starts from where it stopped.

use nalgebra::{Rotation3, UnitQuaternion, Vector3};

use crate::control::{Pose, Trajectory};
use crate::model::{Mat3, Vec3};
use crate::msg::Reference;

/// Peak of ds/dtau of the 7th-order blend (at tau = 1/2).
const BLEND_PEAK_SPEED: f64 = 2.1875;
/// Peak of |d2s/dtau2| of the 7th-order blend.
const BLEND_PEAK_ACCEL: f64 = 7.513;
/// Speed of the filter per unit of w and clipped error: with the error held at D the chain
/// settles where x'''' = 0, i.e. v = w D / 4 (a free step of size D peaks lower, at 0.224 w D).
const FILTER_PEAK_SPEED: f64 = 0.25;
/// Shortest move, s.
const MIN_MOVE_S: f64 = 1.0;

/// Speed and acceleration limits of planned moves.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MoveLimits {
    /// Horizontal speed, m/s (MPC_XY_CRUISE or DO_CHANGE_SPEED).
    pub speed_xy: f64,
    /// Climb speed, m/s (MPC_Z_VEL_MAX_UP).
    pub speed_up: f64,
    /// Descent speed, m/s (MPC_Z_VEL_MAX_DN or MPC_LAND_SPEED).
    pub speed_down: f64,
    /// Acceleration, m/s^2 (MPC_ACC_HOR).
    pub accel: f64,
    /// Rotation rate, rad/s (MPC_YAWRAUTO_MAX).
    pub turn_rate: f64,
}

/// Duration of a rest-to-rest move that respects `lim`.
pub fn move_duration(from: &Pose, to: &Pose, lim: &MoveLimits) -> f64 {
    let d = to.p - from.p;
    let horizontal = (d.x * d.x + d.y * d.y).sqrt();
    let vertical_speed = if d.z > 0.0 {
        lim.speed_up
    } else {
        lim.speed_down
    };
    let angle = Rotation3::from_matrix_unchecked(from.r.transpose() * to.r).angle();
    let by_speed = [
        horizontal / lim.speed_xy.max(0.05),
        d.z.abs() / vertical_speed.max(0.05),
        angle / lim.turn_rate.max(0.05),
    ]
    .into_iter()
    .fold(0.0, f64::max)
        * BLEND_PEAK_SPEED;
    let by_accel = (BLEND_PEAK_ACCEL * d.norm() / lim.accel.max(0.1)).sqrt();
    by_speed.max(by_accel).max(MIN_MOVE_S)
}

/// Whether a reference is at rest (all derivatives negligible).
pub fn at_rest(r: &Reference) -> bool {
    r.v.norm() < 1e-3
        && r.a.norm() < 1e-2
        && r.j.norm() < 1e-1
        && r.omega.norm() < 1e-3
        && r.omega_dot.norm() < 1e-2
        && r.omega_ddot.norm() < 1e-1
}

/// The pose of a reference.
pub fn pose_of(r: &Reference) -> Pose {
    Pose { p: r.p, r: r.r }
}

/// x and its first three derivatives, per axis.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Chain {
    x: Vec3,
    v: Vec3,
    a: Vec3,
    j: Vec3,
}

impl Chain {
    /// One Euler step of the prefilter towards (r, v_r, a_r) with bandwidth w.
    fn step(&mut self, r: &Vec3, v_r: &Vec3, a_r: &Vec3, w: f64, dt: f64) {
        let snap = (r - self.x) * w.powi(4)
            + (v_r - self.v) * (4.0 * w.powi(3))
            + (a_r - self.a) * (6.0 * w * w)
            - self.j * (4.0 * w);
        self.j += snap * dt;
        self.a += self.j * dt;
        self.v += self.a * dt;
        self.x += self.v * dt;
    }

    fn at_rest(&self) -> bool {
        self.v.norm() < 1e-3 && self.a.norm() < 1e-2 && self.j.norm() < 1e-1
    }
}

/// What the smoother is asked to follow: position (and optional feed-forward velocity and
/// acceleration) in W, and an attitude.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SmoothTarget {
    pub p: Vec3,
    pub v: Vec3,
    pub a: Vec3,
    pub r: Mat3,
}

impl SmoothTarget {
    pub fn hold(pose: &Pose) -> SmoothTarget {
        SmoothTarget {
            p: pose.p,
            v: Vec3::zeros(),
            a: Vec3::zeros(),
            r: pose.r,
        }
    }
}

/// Bandwidths and limits of the smoother.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SmoothLimits {
    /// Position bandwidth w, rad/s.
    pub w_position: f64,
    /// Attitude bandwidth, rad/s.
    pub w_attitude: f64,
    /// Peak speed, m/s.
    pub speed: f64,
    /// Largest attitude step fed in at once, rad.
    pub max_attitude_step: f64,
}

/// The 4th-order prefilter for position and attitude.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Smoother {
    pos: Chain,
    phi: Chain,
    /// Kept as a unit quaternion so that re-basing never drifts from a rotation.
    base: UnitQuaternion<f64>,
}

fn quat(r: &Mat3) -> UnitQuaternion<f64> {
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*r))
}

#[cfg(test)]
fn log_so3(r: &Mat3) -> Vec3 {
    quat(r).scaled_axis()
}

impl Smoother {
    /// Starts from a reference, continuing its derivatives.
    pub fn from_reference(r: &Reference) -> Smoother {
        Smoother {
            pos: Chain {
                x: r.p,
                v: r.v,
                a: r.a,
                j: r.j,
            },
            phi: Chain {
                x: Vec3::zeros(),
                v: r.omega,
                a: r.omega_dot,
                j: r.omega_ddot,
            },
            base: quat(&r.r),
        }
    }

    pub fn step(&mut self, target: &SmoothTarget, lim: &SmoothLimits, dt: f64) {
        let w = lim.w_position;
        let mut err = target.p - self.pos.x;
        let max_err = lim.speed / (FILTER_PEAK_SPEED * w);
        if err.norm() > max_err {
            err *= max_err / err.norm();
        }
        let mut v_r = target.v;
        if v_r.norm() > lim.speed {
            v_r *= lim.speed / v_r.norm();
        }
        let goal = self.pos.x + err;
        self.pos.step(&goal, &v_r, &target.a, w, dt);

        if self.phi.at_rest() && self.phi.x.norm() > 1e-9 {
            self.base = UnitQuaternion::new_normalize(
                *(self.base * UnitQuaternion::from_scaled_axis(self.phi.x)).quaternion(),
            );
            self.phi.x = Vec3::zeros();
        }
        let mut phi_t = (self.base.inverse() * quat(&target.r)).scaled_axis();
        if phi_t.norm() > lim.max_attitude_step {
            phi_t *= lim.max_attitude_step / phi_t.norm();
        }
        let zero = Vector3::zeros();
        self.phi.step(&phi_t, &zero, &zero, lim.w_attitude, dt);
    }

    pub fn reference(&self) -> Reference {
        Reference {
            p: self.pos.x,
            v: self.pos.v,
            a: self.pos.a,
            j: self.pos.j,
            r: *(self.base * UnitQuaternion::from_scaled_axis(self.phi.x))
                .to_rotation_matrix()
                .matrix(),
            omega: self.phi.v,
            omega_dot: self.phi.a,
            omega_ddot: self.phi.j,
        }
    }

    pub fn at_rest(&self) -> bool {
        self.pos.at_rest() && self.phi.at_rest()
    }
}

/// A planned move still to start: go to `pose` with the limits in force when it starts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Leg {
    pub pose: Pose,
    pub limits: MoveLimits,
}

/// Where the reference comes from right now.
#[derive(Clone, Debug, PartialEq)]
enum Source {
    Plan(Trajectory),
    /// Braking to rest, then the legs start.
    Brake {
        smoother: Smoother,
        target: SmoothTarget,
        then: Vec<Leg>,
    },
    /// Following offboard setpoints.
    Follow {
        smoother: Smoother,
        target: SmoothTarget,
    },
}

/// The reference generator of the autopilot.
#[derive(Clone, Debug, PartialEq)]
pub struct Guidance {
    source: Source,
    last: Reference,
    /// The last finite pose, held if a reference ever turns non-finite.
    fallback: Pose,
    smooth: SmoothLimits,
}

fn reference_is_finite(r: &Reference) -> bool {
    [r.p, r.v, r.a, r.j, r.omega, r.omega_dot, r.omega_ddot]
        .iter()
        .all(|v| v.iter().all(|x| x.is_finite()))
        && r.r.iter().all(|x| x.is_finite())
}

impl Guidance {
    /// Holds `pose`.
    pub fn new(pose: Pose, smooth: SmoothLimits) -> Guidance {
        Guidance {
            source: Source::Plan(Trajectory::hold(pose)),
            last: Reference::hold(pose.p, pose.r),
            fallback: pose,
            smooth,
        }
    }

    /// New smoothing limits (a PARAM_SET); a running smoother continues with them.
    pub fn set_smooth_limits(&mut self, smooth: SmoothLimits) {
        self.smooth = smooth;
    }

    /// The last reference produced.
    pub fn reference(&self) -> &Reference {
        &self.last
    }

    /// Jumps to holding `pose` (only on the ground, where the controller is not engaged).
    pub fn reset(&mut self, pose: Pose) {
        self.source = Source::Plan(Trajectory::hold(pose));
        self.last = Reference::hold(pose.p, pose.r);
        self.fallback = pose;
    }

    fn start_plan(&mut self, t: f64, legs: &[Leg]) {
        let mut from = pose_of(&self.last);
        let mut waypoints = Vec::with_capacity(legs.len());
        for leg in legs {
            waypoints.push((leg.pose, move_duration(&from, &leg.pose, &leg.limits)));
            from = leg.pose;
        }
        self.source = Source::Plan(Trajectory::through(t, pose_of(&self.last), &waypoints));
    }

    /// Flies through `legs`, braking first if the reference is moving.
    pub fn go(&mut self, t: f64, legs: Vec<Leg>) {
        if at_rest(&self.last) {
            self.start_plan(t, &legs);
        } else {
            let smoother = Smoother::from_reference(&self.last);
            let stop = self.last.p + self.last.v * (4.0 / self.smooth.w_position);
            let target = SmoothTarget {
                p: stop,
                v: Vec3::zeros(),
                a: Vec3::zeros(),
                r: self.last.r,
            };
            self.source = Source::Brake {
                smoother,
                target,
                then: legs,
            };
        }
    }

    /// Stops where the reference is heading and holds there.
    pub fn hold(&mut self, t: f64) {
        self.go(t, Vec::new());
    }

    /// Follows `target` through the smoother (offboard). Continuous from any current reference.
    pub fn follow(&mut self, target: SmoothTarget) {
        match &mut self.source {
            Source::Follow { target: t, .. } => *t = target,
            _ => {
                self.source = Source::Follow {
                    smoother: Smoother::from_reference(&self.last),
                    target,
                }
            }
        }
    }

    pub fn is_following(&self) -> bool {
        matches!(self.source, Source::Follow { .. })
    }

    /// True when the current plan has ended (the reference rests at its final pose).
    pub fn plan_done(&self, t: f64) -> bool {
        match &self.source {
            Source::Plan(traj) => t >= traj.end_time(),
            Source::Brake { .. } | Source::Follow { .. } => false,
        }
    }

    /// The final pose of the current plan (or the braking target).
    pub fn goal(&self) -> Pose {
        match &self.source {
            Source::Plan(traj) => traj.final_pose(),
            Source::Brake { then, target, .. } => then.last().map_or(
                Pose {
                    p: target.p,
                    r: target.r,
                },
                |l| l.pose,
            ),
            Source::Follow { target, .. } => Pose {
                p: target.p,
                r: target.r,
            },
        }
    }

    /// Advances to time `t` (one tick of `dt` s after the previous call) and returns the reference.
    pub fn sample(&mut self, t: f64, dt: f64) -> Reference {
        let lim = self.smooth;
        let mut start: Option<Vec<Leg>> = None;
        self.last = match &mut self.source {
            Source::Plan(traj) => traj.sample(t),
            Source::Follow { smoother, target } => {
                smoother.step(target, &lim, dt);
                smoother.reference()
            }
            Source::Brake {
                smoother,
                target,
                then,
            } => {
                smoother.step(target, &lim, dt);
                if smoother.at_rest() {
                    start = Some(std::mem::take(then));
                }
                smoother.reference()
            }
        };
        if !reference_is_finite(&self.last) {
            // Never hand the controller a NaN: hold the last finite pose instead.
            tracing::warn!("non-finite reference replaced by a hold");
            self.last = Reference::hold(self.fallback.p, self.fallback.r);
            self.source = Source::Plan(Trajectory::hold(self.fallback));
            return self.last;
        }
        self.fallback = pose_of(&self.last);
        if let Some(legs) = start {
            // Snap the tiny leftover derivatives to zero: the plan starts from rest.
            self.last = Reference::hold(self.last.p, self.last.r);
            self.start_plan(t, &legs);
        }
        self.last
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits() -> MoveLimits {
        MoveLimits {
            speed_xy: 2.0,
            speed_up: 1.0,
            speed_down: 0.5,
            accel: 2.0,
            turn_rate: 1.0,
        }
    }
    fn smooth() -> SmoothLimits {
        SmoothLimits {
            w_position: 3.0,
            w_attitude: 4.0,
            speed: 2.0,
            max_attitude_step: 1.0,
        }
    }

    #[test]
    fn planned_moves_respect_the_speed_limit() {
        let from = Pose::level(Vec3::zeros(), 0.0);
        let to = Pose::level(Vec3::new(20.0, 0.0, 0.0), 0.0);
        let d = move_duration(&from, &to, &limits());
        let traj = Trajectory::through(0.0, from, &[(to, d)]);
        let peak = (0..1000)
            .map(|i| traj.sample(d * i as f64 / 1000.0).v.norm())
            .fold(0.0, f64::max);
        assert!(peak <= 2.0 + 1e-6 && peak > 1.9, "peak {peak}");
        // climbing 1 m at 1 m/s takes 2.19 s; descending at 0.5 m/s twice as long
        let up = move_duration(
            &from,
            &Pose::level(Vec3::new(0.0, 0.0, 4.0), 0.0),
            &limits(),
        );
        let down = move_duration(
            &Pose::level(Vec3::new(0.0, 0.0, 4.0), 0.0),
            &from,
            &limits(),
        );
        assert!((down / up - 2.0).abs() < 1e-9);
    }

    #[test]
    fn interrupting_a_plan_brakes_continuously_then_plans_from_rest() {
        let mut g = Guidance::new(Pose::level(Vec3::zeros(), 0.0), smooth());
        g.go(
            0.0,
            vec![Leg {
                pose: Pose::level(Vec3::new(10.0, 0.0, 0.0), 0.0),
                limits: limits(),
            }],
        );
        let dt = 0.001;
        let mut prev = g.sample(0.0, dt);
        let mut t = 0.0;
        for k in 1..20_000 {
            t = k as f64 * dt;
            if k == 3000 {
                g.go(
                    t,
                    vec![Leg {
                        pose: Pose::level(Vec3::new(0.0, 5.0, 1.0), 0.0),
                        limits: limits(),
                    }],
                );
            }
            let r = g.sample(t, dt);
            // no jumps in position, velocity or acceleration, bounded jerk changes
            assert!(
                (r.p - prev.p).norm() < 0.01
                    && (r.v - prev.v).norm() < 0.02
                    && (r.a - prev.a).norm() < 0.1,
                "k {k}"
            );
            prev = r;
        }
        assert!(g.plan_done(t));
        assert!((prev.p - Vec3::new(0.0, 5.0, 1.0)).norm() < 1e-9);
    }

    #[test]
    fn smoother_reaches_position_and_attitude_setpoints_within_the_speed_limit() {
        let mut s = Smoother::from_reference(&Reference::hold(Vec3::zeros(), Mat3::identity()));
        let target = SmoothTarget {
            p: Vec3::new(5.0, 0.0, 1.0),
            v: Vec3::zeros(),
            a: Vec3::zeros(),
            r: *Rotation3::from_euler_angles(0.17, 0.0, 0.5).matrix(),
        };
        let mut peak: f64 = 0.0;
        for _ in 0..15_000 {
            s.step(&target, &smooth(), 0.001);
            peak = peak.max(s.reference().v.norm());
        }
        let r = s.reference();
        assert!((r.p - target.p).norm() < 1e-3, "{:?}", r.p);
        assert!(log_so3(&(r.r.transpose() * target.r)).norm() < 1e-3);
        assert!(peak < 2.1, "within 5% of the limit: peak {peak}");
    }
}
