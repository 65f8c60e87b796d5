//! Jerk-level dynamic output linearisation (eq. 4.8-4.13) with the null-space gradient descent on
//! the energy cost (eq. 4.14-4.19) and, in the `extended-control` setup, the proximity effect in
//! the allocation (eq. 5.1-5.2) and the distance-dependent resting speed (eq. 5.7-5.10).

use crate::config::{AccelerationFeedback, ControllerConfig, EffectsConfig, VehicleConfig};
use crate::model::allocation::{
    JerkMatrix, RotorInputs, Vec6, Vec12, jerk_drift, jerk_model_with_axes, solve_allocation,
};
use crate::model::cost::{CostParams, total_cost};
use crate::model::proximity::{ProximityLaw, omega_rest_near_surface};
use crate::model::{Geometry, Mat3, N, Rotors, Vec3};
use crate::msg::{
    ActuatorCommand, ActuatorHealth, ControllerDiagnostics, Reference, StateEstimate,
};
use crate::world::World;

use super::feedback::{
    ErrorGains, angular_jerk_reference, null_space_gradient, position_jerk_reference,
};
use super::model_terms::ModelTerms;

/// The thesis controller with its own copy of the nominal model and of the world map.
#[derive(Clone, Debug)]
pub struct Controller {
    geom: Geometry,
    law: ProximityLaw,
    map: World,
    gains: ControllerConfig,
    /// K_p1..K_p3 and K_w1..K_w3 of eq. 4.11 and 4.13.
    position_gains: ErrorGains,
    attitude_gains: ErrorGains,
    aware: bool,
    inertia_inv: Mat3,
    omega_min_sq: f64,
    /// Unit of Omega_dot in the allocation, (rad/s)^2 (see [`solve_allocation`]).
    omega_scale: f64,
    health: ActuatorHealth,
    /// Terms of `[model]` beyond the thesis model (none by default).
    model_terms: Option<ModelTerms>,
    pub last: ControllerDiagnostics,
}

/// (4.12) e_R = 1/2 [R^T R_d - R_d^T R]_vee.
pub fn attitude_error(r: &Mat3, r_d: &Mat3) -> Vec3 {
    let m = (r.transpose() * r_d - r_d.transpose() * r) * 0.5;
    Vec3::new(m[(2, 1)], m[(0, 2)], m[(1, 0)])
}

impl Controller {
    pub fn new(vehicle: &VehicleConfig, gains: &ControllerConfig, map: World) -> Controller {
        let geom = Geometry::from_config(vehicle);
        let law = ProximityLaw::new(&vehicle.proximity, geom.radius_m);
        let inertia_inv = geom.inertia.try_inverse().unwrap_or_else(Mat3::zeros);
        let omega_rest = geom.omega_rest();
        Controller {
            law,
            map,
            aware: gains.setup.controller_has_proximity(),
            gains: gains.clone(),
            position_gains: ErrorGains::position(gains),
            attitude_gains: ErrorGains::attitude(gains),
            inertia_inv,
            omega_min_sq: gains.omega_min_rad_s.powi(2),
            omega_scale: gains.allocation.omega_scale(omega_rest),
            health: ActuatorHealth::default(),
            model_terms: None,
            last: ControllerDiagnostics {
                omega_rest: [omega_rest; N],
                lambda_model: [1.0; N],
                cost: 0.0,
                position_error: Vec3::zeros(),
                attitude_error: Vec3::zeros(),
                allocation_ok: true,
                jerk_reference: Vec6::zeros(),
            },
            geom,
        }
    }

    /// Adds the terms of `[model]` to the controller's model (see [`ModelTerms`]).
    pub fn with_model_effects(mut self, effects: &EffectsConfig) -> Controller {
        self.model_terms = ModelTerms::from_effects(effects, &self.geom);
        self
    }

    /// Tells the controller which actuators are broken; it allocates with the others.
    pub fn set_actuator_health(&mut self, health: ActuatorHealth) {
        self.health = health;
    }

    pub fn geometry(&self) -> &Geometry {
        &self.geom
    }

    /// Changes the gains live (e.g. from a MAVLink PARAM_SET); the setup stays.
    pub fn set_gains(&mut self, gains: &ControllerConfig) {
        let setup = self.gains.setup;
        self.gains = gains.clone();
        self.gains.setup = setup;
        self.position_gains = ErrorGains::position(gains);
        self.attitude_gains = ErrorGains::attitude(gains);
        self.omega_min_sq = gains.omega_min_rad_s.powi(2);
    }

    /// lambda_i, d lambda_i / d alpha_i and Omega_rest,i from the controller's model, given the
    /// rotor axes and their tilt derivatives in B.
    fn rotor_model(
        &self,
        est: &StateEstimate,
        axes_b: &[(Vec3, Vec3); N],
    ) -> (Rotors, Rotors, Rotors) {
        let free = self.geom.omega_rest();
        let (mut lambda, mut dlambda, mut rest) = ([1.0; N], [0.0; N], [free; N]);
        if !self.aware {
            return (lambda, dlambda, rest);
        }
        for i in 0..N {
            let hub = est.p_w + est.r_wb * self.geom.rotor_pos_b[i];
            let below = self.map.surface_below(&hub, self.geom.radius_m, &self.law);
            let h = hub.z - below.top_z;
            if h >= self.law.cutoff_height_m {
                continue; // out of reach: lambda = 1, free resting speed
            }
            let (axis_b, daxis_b) = axes_b[i];
            let (axis, daxis) = (est.r_wb * axis_b, est.r_wb * daxis_b);
            (lambda[i], dlambda[i]) =
                self.law
                    .lambda_with_derivative(&axis, &daxis, h, below.coverage);
            // (5.7) Omega_rest(d) = m g / (n c_f lambda_max(d))
            rest[i] = omega_rest_near_surface(free, self.law.lambda_max(h, below.coverage));
        }
        (lambda, dlambda, rest)
    }

    /// One control step: the actuator rates of eq. 4.9 for the estimate and the reference.
    pub fn step(&mut self, est: &StateEstimate, reference: &Reference) -> ActuatorCommand {
        let alpha = self
            .model_terms
            .as_ref()
            .map_or(est.alpha, |m| m.model_tilts(&est.alpha));
        let axes: [(Vec3, Vec3); N] =
            std::array::from_fn(|i| self.geom.rotor_axis_and_dalpha_b(i, alpha[i]));
        let (lambda, dlambda, mut omega_rest) = self.rotor_model(est, &axes);
        let omega_sq = est.omega_sq.map(|w| w.max(0.0));
        // (4.8) A(alpha, Omega), with the body wrench of the same columns
        let mut rotors = RotorInputs {
            alpha,
            omega_sq,
            lambda,
            dlambda_dalpha: dlambda,
        };
        let mut extra = crate::model::terms::Wrench::default();
        if let Some(m) = &self.model_terms {
            // [model] terms: extra thrust ratios on lambda (eq. 5.1) and the resting speed (5.7),
            // drag and inflow as an additive wrench.
            let (ratios, wrench) = m.evaluate(&self.geom, &self.map, &self.law, est, &rotors);
            for i in 0..N {
                rotors.lambda[i] *= ratios[i];
                rotors.dlambda_dalpha[i] *= ratios[i];
                omega_rest[i] /= ratios[i];
            }
            extra = wrench;
        }
        let (a, f_rotors, tau_rotors) =
            jerk_model_with_axes(&self.geom, &est.r_wb, &self.inertia_inv, &rotors, &axes);
        // the [model] wrench joins the rotors' (4.3) and the drift b of (4.8)
        let (f_b, tau_b) = (f_rotors + extra.force_b, tau_rotors + extra.torque_b);
        let b = jerk_drift(&self.geom, &est.r_wb, &est.omega_b, &f_b);
        let (acc_w, omega_dot_b) = match self.gains.acceleration_feedback {
            // (4.3) the simplified model: p_ddot = -g e3 + R F(alpha) Omega / m, omega_dot = J^-1 tau
            AccelerationFeedback::Model => (
                est.r_wb * f_b / self.geom.mass_kg - Vec3::new(0.0, 0.0, self.geom.gravity),
                self.inertia_inv * tau_b,
            ),
            AccelerationFeedback::Measured => (
                self.model_terms
                    .as_ref()
                    .map_or(est.a_w, |m| m.corrected_acceleration(est)),
                est.omega_dot_b,
            ),
        };
        let g = &self.gains;
        let jerk_lin =
            position_jerk_reference(reference, &est.p_w, &est.v_w, &acc_w, &self.position_gains);
        let jerk_ang = angular_jerk_reference(
            reference,
            &est.r_wb,
            &est.omega_b,
            &omega_dot_b,
            &self.attitude_gains,
        );
        let v = Vec6::new(
            jerk_lin.x, jerk_lin.y, jerk_lin.z, jerk_ang.x, jerk_ang.y, jerk_ang.z,
        );

        // (4.14)-(4.19) z = -k_H [grad H; 0]
        let costs: [CostParams; N] = std::array::from_fn(|i| CostParams {
            k_h1: g.k_h1,
            k_h2: g.k_h2,
            omega_min: self.omega_min_sq,
            omega_rest: omega_rest[i],
        });
        let mut z = null_space_gradient(&costs, &omega_sq, g.k_h_step);
        let mut a = a;
        remove_broken_actuators(&mut a, &mut z, &self.health);

        // (4.9) [Omega_dot; omega_alpha] = A^+ (v - b) + (I - A^+ A) z, in normalised actuator
        // units, or in raw ones (omega_scale = 1) with `allocation = "plain"`
        let (u, ok) = match solve_allocation(&a, &(v - b), &z, self.omega_scale, g.damping) {
            Ok(u) => (u, true),
            // Rank lost even with damping: only the cost acts, which drives Omega away from 0.
            Err(_) => (z, false),
        };

        self.last = ControllerDiagnostics {
            omega_rest,
            lambda_model: rotors.lambda,
            cost: total_cost(&costs, &omega_sq),
            position_error: reference.p - est.p_w,
            attitude_error: attitude_error(&est.r_wb, &reference.r),
            allocation_ok: ok,
            jerk_reference: v,
        };
        let mut cmd = ActuatorCommand::default();
        for i in 0..N {
            cmd.omega_sq_rate[i] = u[i];
            cmd.tilt_rate[i] = u[N + i];
        }
        cmd
    }
}

/// Zeroes the columns of A (and the entries of z) that a broken actuator cannot act on: a failed
/// rotor loses both its speed and its tilt column, a stuck servo its tilt column. The minimum-norm
/// solution then gives those actuators exactly zero.
fn remove_broken_actuators(a: &mut JerkMatrix, z: &mut Vec12, health: &ActuatorHealth) {
    for i in 0..N {
        if health.rotor_failed[i] {
            a.column_mut(i).fill(0.0);
            z[i] = 0.0;
        }
        if health.rotor_failed[i] || health.tilt_stuck[i] {
            a.column_mut(N + i).fill(0.0);
            z[N + i] = 0.0;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn attitude_error_points_from_actual_to_desired() {
        // Desired rolled +0.1 rad about x relative to identity: e_R ~ (+0.1, 0, 0).
        let r = Mat3::identity();
        let r_d = *nalgebra::Rotation3::from_euler_angles(0.1, 0.0, 0.0).matrix();
        let e = attitude_error(&r, &r_d);
        assert!((e.x - 0.1f64.sin()).abs() < 1e-12 && e.y.abs() < 1e-12 && e.z.abs() < 1e-12);
    }
}
