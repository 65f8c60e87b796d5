//! The plant: state, actuator limits, proximity per rotor, RK4 step and contact.

use super::contact;
use super::dynamics::{
    Derivative, PlantState, RigidBody, advance, rigid_body_derivative, rk4_combine,
};
use super::sensors::{Imu, ImuSample};
use super::unmodelled::{Unmodelled, derive_seed, seed_source};
use crate::config::{LimitsConfig, UnmodelledConfig, VehicleConfig};
use crate::model::proximity::ProximityLaw;
use crate::model::terms::TermContext;
use crate::model::{Geometry, Mat3, N, Rotors, Vec3};
use crate::msg::{ActuatorCommand, StateEstimate};
use crate::world::{SurfaceBelow, World};

/// Actuator limits in the units of the plant state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantLimits {
    /// Maximum Omega = w_max^2, (rad/s)^2.
    pub omega_sq_max: f64,
    /// Maximum |dOmega/dt|, (rad/s)^2/s.
    pub omega_sq_rate_max: f64,
    pub tilt_min: f64,
    pub tilt_max: f64,
    pub tilt_rate_max: f64,
}

impl PlantLimits {
    pub fn from_config(l: &LimitsConfig) -> PlantLimits {
        PlantLimits {
            omega_sq_max: l.rotor_speed_max_rad_s.powi(2),
            omega_sq_rate_max: l.rotor_accel_max_rad2_s3,
            tilt_min: l.tilt_min_rad,
            tilt_max: l.tilt_max_rad,
            tilt_rate_max: l.tilt_rate_max_rad_s,
        }
    }

    /// Limits a commanded rate so that it respects the rate bound and does not push a state
    /// that already sits at a bound further out.
    fn limit_rate(rate: f64, max_rate: f64, value: f64, lo: f64, hi: f64) -> f64 {
        let r = if rate.is_finite() {
            rate.clamp(-max_rate, max_rate)
        } else {
            0.0
        };
        if (value <= lo && r < 0.0) || (value >= hi && r > 0.0) {
            0.0
        } else {
            r
        }
    }
}

/// A derivative with the per-rotor quantities computed on the way.
struct Evaluation {
    d: Derivative,
    lambda: Rotors,
    height: Rotors,
}

/// sin and cos of (alpha + delta) from those of alpha. delta is one step of tilt (< 0.01 rad at
/// the default limits), where the Taylor series to delta^5 is exact in double precision.
fn shifted_sin_cos((s, c): (f64, f64), delta: f64) -> (f64, f64) {
    let (sd, cd) = if delta.abs() < 0.01 {
        let d2 = delta * delta;
        (
            delta * (1.0 - d2 / 6.0 * (1.0 - d2 / 20.0)),
            1.0 - d2 / 2.0 * (1.0 - d2 / 12.0 * (1.0 - d2 / 30.0)),
        )
    } else {
        delta.sin_cos()
    };
    (s * cd + c * sd, c * cd - s * sd)
}

/// What each rotor sees of the environment in the current step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RotorEnvironment {
    /// The surface below each rotor (top height and coverage).
    pub below: [SurfaceBelow; N],
    /// Proximity ratio lambda_i at the end of the last step (1 when the effect is off).
    pub lambda: Rotors,
    /// Hub height above that surface, m.
    pub height: Rotors,
}

/// The simulated vehicle's physics.
#[derive(Clone, Debug)]
pub struct Plant {
    pub geom: Geometry,
    pub law: ProximityLaw,
    pub world: World,
    pub limits: PlantLimits,
    /// Whether the proximity effect acts (off in the `reference` setup).
    pub proximity: bool,
    pub gear_height: f64,
    body: RigidBody,
    pub state: PlantState,
    /// Derivative at the end of the last step (accelerometer, angular acceleration).
    pub last_derivative: Derivative,
    pub env: RotorEnvironment,
    /// Broken actuators: a failed motor spins down and stays stopped, a stuck servo holds.
    pub health: crate::msg::ActuatorHealth,
    /// The state, surfaces and derivative at the end of the last step (first-same-as-last).
    fsal: Option<(PlantState, [SurfaceBelow; N], Derivative)>,
    /// Truth-only effects (`[plant.unmodelled]`); none unless [`Plant::with_unmodelled`].
    pub unmodelled: Unmodelled,
    imu: Imu,
    /// The IMU reading at the end of the last step (equal to the truth with an ideal IMU).
    pub last_imu: ImuSample,
}

impl Plant {
    pub fn new(v: &VehicleConfig, world: World, proximity: bool, initial: PlantState) -> Plant {
        let geom = Geometry::from_config(v);
        let inertia_inv = geom.inertia.try_inverse().unwrap_or_else(Mat3::zeros);
        let law = ProximityLaw::new(&v.proximity, geom.radius_m);
        let zero = Derivative {
            p_dot: Vec3::zeros(),
            v_dot: Vec3::zeros(),
            q_dot: nalgebra::Quaternion::new(0.0, 0.0, 0.0, 0.0),
            omega_dot: Vec3::zeros(),
            omega_sq_dot: [0.0; N],
            alpha_dot: [0.0; N],
        };
        let body = RigidBody {
            mass: geom.mass_kg,
            gravity: geom.gravity,
            inertia: geom.inertia,
            inertia_inv,
        };
        let unmodelled = Unmodelled::none(&geom, &initial.omega_sq, &initial.alpha);
        let imu = Imu::new(crate::config::EffectsConfig::none().imu, 0, 0);
        let mut plant = Plant {
            unmodelled,
            imu,
            last_imu: ImuSample {
                specific_force_b: Vec3::zeros(),
                omega_b: initial.omega_b,
            },
            geom,
            law,
            world,
            limits: PlantLimits::from_config(&v.limits),
            proximity,
            gear_height: v.landing_gear_height_m,
            body,
            state: initial,
            last_derivative: zero,
            health: crate::msg::ActuatorHealth::default(),
            fsal: None,
            env: RotorEnvironment {
                below: [SurfaceBelow {
                    top_z: 0.0,
                    coverage: 0.0,
                    surface: None,
                }; N],
                lambda: [1.0; N],
                height: [f64::INFINITY; N],
            },
        };
        plant.settle();
        plant
    }

    /// Replaces the state (e.g. to restore the last finite one after a numerical fault).
    pub fn reset_state(&mut self, state: PlantState) {
        self.state = state;
        self.settle();
    }

    /// Recomputes everything derived from the state: surfaces below, lambda, the derivative.
    fn settle(&mut self) {
        self.fsal = None;
        self.refresh_environment();
        let r_wb = *self.state.q_wb.to_rotation_matrix().matrix();
        let axes = self.axes_b(&self.state);
        (self.env.lambda, self.env.height) = self.lambdas(&self.state, &r_wb, &axes);
        let axes = self.acting_axes_b(&axes);
        self.last_derivative = self.evaluate(&self.state, &axes, &[0.0; N], &[0.0; N]).d;
        self.last_imu = ImuSample {
            specific_force_b: self.specific_force_b(),
            omega_b: self.state.omega_b,
        };
    }

    /// Adds the truth-only effects of `u`; `seed` (the simulation seed) seeds every noise source.
    /// The plant's mass, c_f and CoM errors are not applied here: build the plant from
    /// [`UnmodelledConfig::true_vehicle`] for those.
    pub fn with_unmodelled(mut self, u: &UnmodelledConfig, seed: u64) -> Plant {
        let s = &self.state;
        self.unmodelled = Unmodelled::from_config(u, &self.geom, &s.omega_sq, &s.alpha, seed);
        self.imu = Imu::new(
            u.effects.imu,
            derive_seed(seed, seed_source::ACCELEROMETER),
            derive_seed(seed, seed_source::GYRO),
        );
        self.settle();
        if !self.imu.is_ideal() {
            self.last_imu = self.imu.sample(self.specific_force_b(), self.state.omega_b);
        }
        self
    }

    /// The rotor axes that act: the commanded ones, except a faulty tilt servo's true tilt.
    fn acting_axes_b(&self, commanded: &[Vec3; N]) -> [Vec3; N] {
        let mut axes = *commanded;
        if let Some(k) = self.unmodelled.actuators.faulty_arm() {
            axes[k] = self
                .geom
                .rotor_axis_b(k, self.unmodelled.actuators.servo_tilt());
        }
        axes
    }

    /// Body wrench with the truth-only terms: acting rotor speeds and tilts, the extra thrust
    /// ratios on top of lambda, and the additive drag and inflow wrench (air-relative velocity).
    fn unmodelled_wrench(
        &self,
        s: &PlantState,
        r_wb: &Mat3,
        axes: &[Vec3; N],
        lambda: &Rotors,
        height: &Rotors,
    ) -> (Vec3, Vec3) {
        let u = &self.unmodelled;
        let omega_sq = u.acting_omega_sq(&s.omega_sq);
        let up = r_wb.row(2).transpose();
        let hub_z: Rotors = std::array::from_fn(|i| s.p_w.z + up.dot(&self.geom.rotor_pos_b[i]));
        let ctx = TermContext {
            geom: &self.geom,
            r_wb,
            v_air_b: r_wb.transpose() * (s.v_w - u.wind.wind_w()),
            omega_b: s.omega_b,
            omega_sq: &omega_sq,
            axes_b: axes,
            lambda,
            height_below_m: height,
            hub_z_w: &hub_z,
        };
        let lambda_eff: Rotors = std::array::from_fn(|i| lambda[i] * u.aero.thrust_ratio(i, &ctx));
        let (f_b, tau_b) = self
            .geom
            .body_wrench_from_axes(&omega_sq, |i| axes[i], &lambda_eff);
        let extra = u.aero.extra_wrench(&ctx);
        (f_b + extra.force_b, tau_b + extra.torque_b)
    }

    /// Centre of rotor i in W, m.
    pub fn rotor_hub_w(&self, s: &PlantState, r_wb: &Mat3, i: usize) -> Vec3 {
        s.p_w + r_wb * self.geom.rotor_pos_b[i]
    }

    /// Finds the surface below each rotor. Coverage changes slowly (mm per step), so it is
    /// evaluated once per step; heights and tilts are re-evaluated in every RK4 stage.
    fn refresh_environment(&mut self) {
        let r_wb = *self.state.q_wb.to_rotation_matrix().matrix();
        for i in 0..N {
            let hub = self.rotor_hub_w(&self.state, &r_wb, i);
            self.env.below[i] = self
                .world
                .surface_below(&hub, self.geom.radius_m, &self.law);
        }
    }

    /// Per-rotor lambda_i and hub heights for state `s`, given the rotor axes in B.
    /// Only the vertical row of R_B^W matters: hub height and cos(phi) = (R a_b)_z, and
    /// sin(phi) = sqrt(1 - cos^2(phi)) since the axis is a unit vector.
    fn lambdas(&self, s: &PlantState, r_wb: &Mat3, axes_b: &[Vec3; N]) -> (Rotors, Rotors) {
        let mut lambda = [1.0; N];
        let mut height = [f64::INFINITY; N];
        let up = r_wb.row(2).transpose();
        for i in 0..N {
            let hub_z = s.p_w.z + up.dot(&self.geom.rotor_pos_b[i]);
            if self.proximity {
                let p = self.env.below[i].proximity(&self.law, hub_z, up.dot(&axes_b[i]));
                height[i] = p.height_m;
                lambda[i] = p.lambda;
            } else {
                height[i] = self.env.below[i].height(hub_z);
            }
        }
        (lambda, height)
    }

    fn axes_b(&self, s: &PlantState) -> [Vec3; N] {
        std::array::from_fn(|i| self.geom.rotor_axis_b(i, s.alpha[i]))
    }

    /// x_dot = f(x, u) with the rotor axes in B given (they depend only on alpha).
    // Inlined into its five call sites: returned by value, the 300-byte evaluation went
    // through memcpy each time.
    #[inline(always)]
    fn evaluate(
        &self,
        s: &PlantState,
        axes: &[Vec3; N],
        omega_sq_rate: &Rotors,
        tilt_rate: &Rotors,
    ) -> Evaluation {
        let r_wb = *s.q_wb.to_rotation_matrix().matrix();
        let (lambda, height) = self.lambdas(s, &r_wb, axes);
        let (f_b, tau_b) = if self.unmodelled.is_active() {
            self.unmodelled_wrench(s, &r_wb, axes, &lambda, &height)
        } else {
            let omega_sq = s.omega_sq.map(|w| w.max(0.0));
            self.geom
                .body_wrench_from_axes(&omega_sq, |i| axes[i], &lambda)
        };
        let (v_dot, q_dot, omega_dot) = rigid_body_derivative(s, &r_wb, &f_b, &tau_b, &self.body);
        let d = Derivative {
            p_dot: s.v_w,
            v_dot,
            q_dot,
            omega_dot,
            omega_sq_dot: *omega_sq_rate,
            alpha_dot: *tilt_rate,
        };
        Evaluation { d, lambda, height }
    }

    /// Advances the plant by `dt` seconds with the actuator rates held constant (zero-order
    /// hold), by classic RK4, then enforces the actuator ranges and ground contact.
    pub fn step(&mut self, cmd: &ActuatorCommand, dt: f64) {
        let s0 = self.state;
        let l = self.limits;
        let mut w_rate = [0.0; N];
        let mut a_rate = [0.0; N];
        for i in 0..N {
            w_rate[i] = PlantLimits::limit_rate(
                cmd.omega_sq_rate[i],
                l.omega_sq_rate_max,
                s0.omega_sq[i],
                0.0,
                l.omega_sq_max,
            );
            a_rate[i] = PlantLimits::limit_rate(
                cmd.tilt_rate[i],
                l.tilt_rate_max,
                s0.alpha[i],
                l.tilt_min,
                l.tilt_max,
            );
            if self.health.rotor_failed[i] {
                w_rate[i] = if s0.omega_sq[i] > 0.0 {
                    -l.omega_sq_rate_max
                } else {
                    0.0
                };
            }
            if self.health.tilt_stuck[i] {
                a_rate[i] = 0.0;
            }
        }
        self.refresh_environment();
        let truth_only = self.unmodelled.is_active();
        if truth_only {
            let airspeed = (s0.v_w - self.unmodelled.wind.wind_w()).norm();
            let w_end: Rotors = std::array::from_fn(|i| s0.omega_sq[i] + w_rate[i] * dt);
            let a_end: Rotors = std::array::from_fn(|i| s0.alpha[i] + a_rate[i] * dt);
            self.unmodelled
                .step_before((&s0.omega_sq, &s0.alpha), (&w_end, &a_end), airspeed, dt);
        }
        // alpha moves linearly within the step, so the stage axes follow from one sin/cos per rotor.
        let sc0: [(f64, f64); N] = std::array::from_fn(|i| s0.alpha[i].sin_cos());
        // At the start of the step delta = 0: sin(delta) = delta (keeps the sign of a zero
        // rate), cos(delta) = 1, the same bits the series gives.
        let axes_start: [Vec3; N] = std::array::from_fn(|i| {
            let ((s, c), delta) = (sc0[i], a_rate[i] * dt * 0.0);
            self.geom
                .rotor_axis_from_sin_cos(i, s + c * delta, c - s * delta)
        });
        let axes_at = |fraction: f64| -> [Vec3; N] {
            std::array::from_fn(|i| {
                let (sa, ca) = shifted_sin_cos(sc0[i], a_rate[i] * dt * fraction);
                self.geom.rotor_axis_from_sin_cos(i, sa, ca)
            })
        };
        let (axes_0, axes_half, axes_1) = (
            self.acting_axes_b(&axes_start),
            self.acting_axes_b(&axes_at(0.5)),
            self.acting_axes_b(&axes_at(1.0)),
        );
        // First same as last: the end derivative of the previous step is k1 of this one when the
        // state and the surfaces below are unchanged (the rates enter only Omega_dot, alpha_dot).
        // Truth-only actuator and wind states move between steps, so they always re-evaluate.
        let k1 = match &self.fsal {
            Some((state, below, d)) if !truth_only && *state == s0 && *below == self.env.below => {
                Derivative {
                    omega_sq_dot: w_rate,
                    alpha_dot: a_rate,
                    ..*d
                }
            }
            _ => self.evaluate(&s0, &axes_0, &w_rate, &a_rate).d,
        };
        let k2 = self
            .evaluate(&advance(&s0, &k1, dt / 2.0), &axes_half, &w_rate, &a_rate)
            .d;
        let k3 = self
            .evaluate(&advance(&s0, &k2, dt / 2.0), &axes_half, &w_rate, &a_rate)
            .d;
        let k4 = self
            .evaluate(&advance(&s0, &k3, dt), &axes_1, &w_rate, &a_rate)
            .d;
        let mut s = advance(&s0, &rk4_combine([&k1, &k2, &k3, &k4]), dt);
        s.q_wb = nalgebra::UnitQuaternion::new_normalize(*s.q_wb.quaternion());
        let mut clamped = false;
        for i in 0..N {
            s.omega_sq[i] = s.omega_sq[i].clamp(0.0, l.omega_sq_max);
            let a = s.alpha[i].clamp(l.tilt_min, l.tilt_max);
            clamped |= a != s.alpha[i];
            s.alpha[i] = a;
        }
        let axes_end = if clamped {
            self.acting_axes_b(&self.axes_b(&s))
        } else {
            axes_1
        };
        let free = self.evaluate(&s, &axes_end, &w_rate, &a_rate);
        let contact = contact::resolve(&mut s, &self.world, self.gear_height, free.d.v_dot.z);
        self.fsal = (!contact).then_some((s, self.env.below, free.d));
        self.state = s;
        let mut end = if contact {
            self.evaluate(&s, &axes_end, &w_rate, &a_rate)
        } else {
            free
        };
        if s.landed {
            end.d.v_dot = Vec3::zeros();
            end.d.omega_dot = Vec3::zeros();
        } else if contact && end.d.v_dot.z < 0.0 {
            end.d.v_dot.z = 0.0;
        }
        self.env.lambda = end.lambda;
        self.env.height = end.height;
        self.last_derivative = end.d;
        if truth_only {
            self.unmodelled
                .step_after(self.geom.c_tau, &self.state.omega_sq, dt);
        }
        let truth = ImuSample {
            specific_force_b: self.specific_force_b(),
            omega_b: self.state.omega_b,
        };
        self.last_imu = if self.imu.is_ideal() {
            truth
        } else {
            self.imu.sample(truth.specific_force_b, truth.omega_b)
        };
    }

    /// Accelerometer reading: specific force R^T (p_ddot + g e3) in B, m/s^2.
    pub fn specific_force_b(&self) -> Vec3 {
        let r_wb = self.state.q_wb.to_rotation_matrix();
        r_wb.inverse() * (self.last_derivative.v_dot + Vec3::new(0.0, 0.0, self.geom.gravity))
    }

    /// The state estimate: the truth for position, velocity and attitude (v1: a perfect
    /// estimator), the IMU for acceleration (R f_meas - g e3) and rate, and the commanded
    /// actuator states. With an ideal IMU this is the truth.
    pub fn estimate(&self) -> StateEstimate {
        let s = &self.state;
        let r_wb = *s.q_wb.to_rotation_matrix().matrix();
        let (a_w, omega_b) = if self.imu.is_ideal() {
            (self.last_derivative.v_dot, s.omega_b)
        } else {
            (
                r_wb * self.last_imu.specific_force_b - Vec3::new(0.0, 0.0, self.geom.gravity),
                self.last_imu.omega_b,
            )
        };
        StateEstimate {
            p_w: s.p_w,
            v_w: s.v_w,
            a_w,
            r_wb,
            omega_b,
            omega_dot_b: self.last_derivative.omega_dot,
            omega_sq: s.omega_sq,
            alpha: s.alpha,
            landed: s.landed,
        }
    }

    /// Wrench (f_b, tau_b) the rotors produce in the current state.
    pub fn rotor_wrench_b(&self) -> (Vec3, Vec3) {
        self.geom
            .body_wrench(&self.state.omega_sq, &self.state.alpha, &self.env.lambda)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::default_config;
    use nalgebra::UnitQuaternion;

    fn hover_state(z: f64, omega_sq: f64) -> PlantState {
        PlantState {
            p_w: Vec3::new(0.0, 0.0, z),
            v_w: Vec3::zeros(),
            q_wb: UnitQuaternion::identity(),
            omega_b: Vec3::zeros(),
            omega_sq: [omega_sq; N],
            alpha: [0.0; N],
            landed: false,
        }
    }

    #[test]
    fn hover_at_omega_rest_with_zero_tilt_is_an_equilibrium() {
        let c = default_config().unwrap();
        let w = World::from_config(&c.world);
        let mut p = Plant::new(&c.vehicle, w, false, hover_state(5.0, 3270.0));
        for _ in 0..2000 {
            p.step(&ActuatorCommand::default(), 1e-3);
        }
        assert!(
            (p.state.p_w - Vec3::new(0.0, 0.0, 5.0)).norm() < 1e-9,
            "{:?}",
            p.state.p_w
        );
        assert!(p.state.omega_b.norm() < 1e-12);
    }

    #[test]
    fn free_fall_follows_g_and_stops_on_the_ground() {
        let c = default_config().unwrap();
        let w = World::from_config(&c.world);
        let mut p = Plant::new(&c.vehicle, w, false, hover_state(5.0, 0.0));
        for _ in 0..500 {
            p.step(&ActuatorCommand::default(), 1e-3);
        }
        // z = 5 - g t^2 / 2 at t = 0.5 s (RK4 is exact for constant acceleration)
        assert!((p.state.p_w.z - (5.0 - 0.5 * 9.81 * 0.25)).abs() < 1e-9);
        for _ in 0..2000 {
            p.step(&ActuatorCommand::default(), 1e-3);
        }
        assert!(p.state.landed);
        assert!((p.state.p_w.z - c.vehicle.landing_gear_height_m).abs() < 1e-12);
    }

    #[test]
    fn ground_effect_gives_ten_percent_more_thrust_at_one_radius() {
        // Rotor plane at h = r over the ground, level: lambda = 1.1 on every rotor.
        let c = default_config().unwrap();
        let mut wc = c.world.clone();
        wc.surfaces.clear();
        let r = c.vehicle.rotor_radius_m();
        let p = Plant::new(
            &c.vehicle,
            World::from_config(&wc),
            true,
            hover_state(r, 3270.0),
        );
        for l in p.env.lambda {
            assert!((l - 1.1).abs() < 1e-12);
        }
        let (f, _) = p.rotor_wrench_b();
        assert!((f.z - 1.1 * 2.0 * 9.81).abs() < 1e-9);
    }

    #[test]
    fn a_truth_only_ground_law_adds_thrust_but_the_logged_lambda_stays_the_thesis_one() {
        // Cheeseman-Bennett at h = r: 16/15 on top of the thesis lambda = 1.1
        let c = crate::config::from_sources(&[(
            "t.toml",
            "[plant.unmodelled.ground_effect]\nlaw = \"cheeseman-bennett\"\n",
        )])
        .unwrap();
        let mut wc = c.world.clone();
        wc.surfaces.clear();
        let r = c.vehicle.rotor_radius_m();
        let p = Plant::new(
            &c.vehicle,
            World::from_config(&wc),
            true,
            hover_state(r, 3270.0),
        )
        .with_unmodelled(&c.plant.unmodelled, 1);
        for l in p.env.lambda {
            assert!((l - 1.1).abs() < 1e-12);
        }
        // m a_z = T - m g with T = 1.1 * 16/15 * m g
        let want = (1.1 * 16.0 / 15.0 - 1.0) * 9.81;
        assert!(
            (p.last_derivative.v_dot.z - want).abs() < 1e-9,
            "{}",
            p.last_derivative.v_dot.z
        );
    }

    #[test]
    fn the_imu_reads_bias_and_the_estimate_uses_it() {
        let c = crate::config::from_sources(&[(
            "t.toml",
            "[plant.unmodelled.imu]\naccel_bias_m_s2 = [0.0, 0.0, 0.5]\n",
        )])
        .unwrap();
        let w = World::from_config(&c.world);
        let mut p = Plant::new(&c.vehicle, w, false, hover_state(5.0, 3270.0))
            .with_unmodelled(&c.plant.unmodelled, 1);
        p.step(&ActuatorCommand::default(), 1e-3);
        assert!((p.last_imu.specific_force_b.z - (9.81 + 0.5)).abs() < 1e-9);
        assert!((p.estimate().a_w.z - 0.5).abs() < 1e-9);
        assert!(p.state.v_w.norm() < 1e-12, "the truth does not move");
    }

    #[test]
    fn shifted_sin_cos_matches_the_library_to_the_last_bits() {
        for (a, d) in [(0.3, 0.006), (-1.0, -0.004), (0.0, 0.0099), (1.0, 0.05)] {
            let (s, c) = shifted_sin_cos(f64::sin_cos(a), d);
            assert!((s - (a + d).sin()).abs() < 4e-16 && (c - (a + d).cos()).abs() < 4e-16);
        }
    }

    #[test]
    fn rates_and_ranges_are_limited() {
        let c = default_config().unwrap();
        let w = World::from_config(&c.world);
        let mut p = Plant::new(&c.vehicle, w, false, hover_state(5.0, 3270.0));
        let cmd = ActuatorCommand {
            omega_sq_rate: [1e9; N],
            tilt_rate: [100.0; N],
        };
        p.step(&cmd, 1e-3);
        assert!((p.state.omega_sq[0] - (3270.0 + 60000.0 * 1e-3)).abs() < 1e-9);
        assert!((p.state.alpha[0] - 6.0e-3).abs() < 1e-12);
        for _ in 0..1000 {
            p.step(&cmd, 1e-3);
        }
        assert_eq!(p.state.alpha[0], c.vehicle.limits.tilt_max_rad);
        assert_eq!(p.state.omega_sq[0], 8100.0);
    }
}
