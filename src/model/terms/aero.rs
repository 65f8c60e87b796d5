//! The aerodynamic terms of an [`AeroTermsConfig`] for one vehicle: per-rotor thrust ratios
//! (multiplying c_f lambda_i, eq. 5.1) and the additive body wrench of drag and inflow.

use super::drag::{body_drag_force, inflow_thrust_change, rotor_drag_force};
use super::ground::{image_ratio, sanchez_cuevas_ratio};
use super::thrust::{thrust_axis_lean_force, thrust_curve_ratio};
use super::{TermContext, Wrench};
use crate::config::{AeroTermsConfig, GroundEffectLaw};
use crate::model::{Geometry, Vec3};

/// Aerodynamic terms with what they need of the geometry computed once.
#[derive(Clone, Debug, PartialEq)]
pub struct AeroTerms {
    pub config: AeroTermsConfig,
    radius_m: f64,
    /// Distances from each rotor to every other rotor, m (Sanchez-Cuevas neighbour images).
    neighbour_distances_m: Vec<Vec<f64>>,
    /// Twice each rotor's distance to the centre, m (Sanchez-Cuevas b).
    diagonal_m: Vec<f64>,
    /// Nominal level-hover rotor speed sqrt(m g / (n c_f)), rad/s (eq. 4.18): the thrust
    /// curve's anchor.
    hover_speed_rad_s: f64,
}

impl AeroTerms {
    pub fn new(config: &AeroTermsConfig, geom: &Geometry) -> AeroTerms {
        let pos = &geom.rotor_pos_b;
        let neighbour_distances_m = (0..pos.len())
            .map(|i| {
                (0..pos.len())
                    .filter(|j| *j != i)
                    .map(|j| (pos[i] - pos[j]).norm())
                    .collect()
            })
            .collect();
        AeroTerms {
            config: config.clone(),
            radius_m: geom.radius_m,
            neighbour_distances_m,
            diagonal_m: pos.iter().map(|p| 2.0 * p.xy().norm()).collect(),
            hover_speed_rad_s: geom.omega_rest().sqrt(),
        }
    }

    /// True when the terms change nothing.
    pub fn is_none(&self) -> bool {
        let c = &self.config;
        c.rotor_thrust_factors.iter().all(|k| *k == 1.0)
            && c.rotor_drag_coefficient == 0.0
            && c.body_drag_coefficient == 0.0
            && c.inflow_coefficient == 0.0
            && c.ground_effect == GroundEffectLaw::None
            && c.ceiling.is_none()
            && c.thrust_curve_exponent == 2.0
            && c.thrust_axis_lean_rad == [0.0; 2]
    }

    /// The ground-effect law's ratio for rotor i at hub height h above the surface below.
    pub fn ground_ratio(&self, i: usize, h: f64) -> f64 {
        match self.config.ground_effect {
            GroundEffectLaw::None => 1.0,
            GroundEffectLaw::CheesemanBennett { strength } => {
                image_ratio(h, self.radius_m, strength)
            }
            GroundEffectLaw::SanchezCuevas { body_lift } => sanchez_cuevas_ratio(
                h,
                self.radius_m,
                &self.neighbour_distances_m[i],
                self.diagonal_m[i],
                body_lift,
            ),
        }
    }

    /// The ceiling's ratio for a hub at height z in W.
    pub fn ceiling_ratio(&self, hub_z_w: f64) -> f64 {
        self.config.ceiling.map_or(1.0, |c| {
            image_ratio(c.height_m - hub_z_w, self.radius_m, c.strength)
        })
    }

    /// Product of the thrust ratios of rotor i: rotor factor, thrust curve, ground-effect law
    /// and ceiling. It multiplies c_f lambda_i (eq. 5.1) in the thrust, not the drag torque.
    pub fn thrust_ratio(&self, i: usize, ctx: &TermContext) -> f64 {
        let curve = match self.config.thrust_curve_exponent {
            2.0 => 1.0,
            p => thrust_curve_ratio(ctx.omega_sq[i].max(0.0).sqrt(), self.hover_speed_rad_s, p),
        };
        self.config.thrust_factor(i)
            * curve
            * self.ground_ratio(i, ctx.height_below_m[i])
            * self.ceiling_ratio(ctx.hub_z_w[i])
    }

    /// Rotor drag, body drag, axial inflow and a leaning thrust line as one wrench about the
    /// CoM, in B.
    pub fn extra_wrench(&self, ctx: &TermContext) -> Wrench {
        let c = &self.config;
        let mut w = Wrench {
            force_b: body_drag_force(c.body_drag_coefficient, &ctx.v_air_b),
            torque_b: Vec3::zeros(),
        };
        if c.thrust_axis_lean_rad != [0.0; 2] {
            let thrust: Vec3 = (0..ctx.omega_sq.len())
                .map(|i| ctx.unit_thrust_wrench(i).force_b * self.thrust_ratio(i, ctx))
                .sum();
            w.force_b += thrust_axis_lean_force(thrust.norm(), &c.thrust_axis_lean_rad);
        }
        if c.rotor_drag_coefficient == 0.0 && c.inflow_coefficient == 0.0 {
            return w;
        }
        for i in 0..ctx.omega_sq.len() {
            let omega = ctx.omega_sq[i].max(0.0).sqrt();
            let v = ctx.hub_air_velocity_b(i);
            let a = &ctx.axes_b[i];
            let f = rotor_drag_force(c.rotor_drag_coefficient, omega, a, &v)
                + a * inflow_thrust_change(c.inflow_coefficient, omega, a, &v);
            w += ctx.at_hub(i, f);
        }
        w
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{CeilingConfig, EffectsConfig, default_config};
    use crate::model::Mat3;

    #[test]
    fn ratios_multiply_and_drag_adds_for_the_thesis_hexarotor() {
        let v = default_config().unwrap().vehicle;
        let geom = Geometry::from_config(&v);
        let mut c = EffectsConfig::none().aero;
        c.rotor_thrust_factors = vec![1.0, 0.8, 1.0, 1.0, 1.0, 1.0];
        c.ground_effect = GroundEffectLaw::CheesemanBennett { strength: 1.0 };
        c.ceiling = Some(CeilingConfig {
            height_m: 2.0 + 0.1524,
            strength: 1.0,
        });
        c.body_drag_coefficient = 0.1;
        c.rotor_drag_coefficient = 0.002;
        let terms = AeroTerms::new(&c, &geom);
        let r = Mat3::identity();
        let omega_sq = [2500.0; 6];
        let axes = [Vec3::z(); 6];
        let ones = [1.0; 6];
        let heights = [0.1524; 6];
        let hub_z = [2.0; 6];
        let ctx = TermContext {
            geom: &geom,
            r_wb: &r,
            v_air_b: Vec3::new(2.0, 0.0, 0.0),
            omega_b: Vec3::zeros(),
            omega_sq: &omega_sq,
            axes_b: &axes,
            lambda: &ones,
            height_below_m: &heights,
            hub_z_w: &hub_z,
        };
        // rotor 2: 0.8 * 16/15 (ground at h = r) * 16/15 (ceiling at r)
        let want = 0.8 * (16.0f64 / 15.0).powi(2);
        assert!((terms.thrust_ratio(1, &ctx) - want).abs() < 1e-14);
        // drag: body -0.1 * 2 * (2,0,0) = -0.4; rotors 6 * -0.002 * 50 * 2 = -1.2 in x
        let w = terms.extra_wrench(&ctx);
        assert!((w.force_b - Vec3::new(-1.6, 0.0, 0.0)).norm() < 1e-12);
        // equal in-plane forces at symmetric hubs: no net torque about z or x; the rotor drag
        // acts in the rotor plane (z = 0), so no pitch moment either
        assert!(w.torque_b.norm() < 1e-12);
        assert!(!terms.is_none());
        assert!(AeroTerms::new(&EffectsConfig::none().aero, &geom).is_none());
    }

    #[test]
    fn thrust_curve_and_leaning_thrust_line_for_the_thesis_hexarotor() {
        let v = default_config().unwrap().vehicle;
        let geom = Geometry::from_config(&v);
        let mut c = EffectsConfig::none().aero;
        c.thrust_curve_exponent = 3.0;
        c.thrust_axis_lean_rad = [std::f64::consts::FRAC_PI_6, 0.0];
        let terms = AeroTerms::new(&c, &geom);
        // Table 5.1: Omega_rest = m g / (n c_f) = 3270 (rad/s)^2; rotors at 1.1 times that speed
        let w = 1.1 * 3270f64.sqrt();
        let omega_sq = [w * w; 6];
        let (axes, ones, far, hub_z, r) = (
            [Vec3::z(); 6],
            [1.0; 6],
            [f64::INFINITY; 6],
            [5.0; 6],
            Mat3::identity(),
        );
        let ctx = TermContext {
            geom: &geom,
            r_wb: &r,
            v_air_b: Vec3::zeros(),
            omega_b: Vec3::zeros(),
            omega_sq: &omega_sq,
            axes_b: &axes,
            lambda: &ones,
            height_below_m: &far,
            hub_z_w: &hub_z,
        };
        // exponent 3: (w / w_h)^(3 - 2) = 1.1
        assert!((terms.thrust_ratio(0, &ctx) - 1.1).abs() < 1e-12);
        // total thrust 6 c_f w^2 * 1.1 = 6 * 1e-3 * 1.21 * 3270 * 1.1; a 30 degree lean puts half
        // of it along +x
        let thrust = 6.0 * 1e-3 * 1.21 * 3270.0 * 1.1;
        let f = terms.extra_wrench(&ctx).force_b;
        assert!(
            (f - Vec3::new(0.5 * thrust, 0.0, 0.0)).norm() < 1e-9,
            "{f:?}"
        );
        assert!(!terms.is_none());
    }
}
