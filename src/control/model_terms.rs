//! The terms of `[model]` (e.g. written by `tiltsim identify`) as the controller uses them: extra
//! thrust ratios scale lambda in the allocation (eq. 5.1) and the resting speed (eq. 5.7); the
//! drag and inflow wrench joins the model acceleration of eq. 4.3 and the drift b of eq. 4.8; a
//! tilt bias corrects the measured tilt; an accelerometer bias corrects measured acceleration.
//! Actuator lags, backlash and battery sag are recorded in `[model]` but not used: the thesis
//! allocation has no actuator dynamics.

use crate::config::EffectsConfig;
use crate::model::proximity::ProximityLaw;
use crate::model::terms::{AeroTerms, TermContext, Wrench};
use crate::model::{Geometry, N, Rotors, Vec3};
use crate::msg::StateEstimate;
use crate::world::World;

/// What the controller's model adds to the thesis model.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelTerms {
    aero: AeroTerms,
    wind_w: Vec3,
    /// (arm, true minus measured tilt in rad).
    tilt_bias: Option<(usize, f64)>,
    accel_bias_b: Vec3,
}

impl ModelTerms {
    /// The usable terms of `effects`, or `None` when they change nothing.
    pub fn from_effects(effects: &EffectsConfig, geom: &Geometry) -> Option<ModelTerms> {
        let aero = AeroTerms::new(&effects.aero, geom);
        let s = &effects.tilt_servo;
        let tilt_bias = s
            .rotor
            .filter(|_| s.bias_rad != 0.0)
            .map(|k| (k, s.bias_rad));
        let accel_bias_b = Vec3::from(effects.imu.accel_bias_m_s2);
        if aero.is_none() && tilt_bias.is_none() && accel_bias_b == Vec3::zeros() {
            return None;
        }
        Some(ModelTerms {
            wind_w: Vec3::from(effects.aero.wind_w_m_s),
            aero,
            tilt_bias,
            accel_bias_b,
        })
    }

    /// The tilts the model assumes: the measured ones with the known servo bias.
    pub fn model_tilts(&self, measured: &Rotors) -> Rotors {
        let mut alpha = *measured;
        if let Some((k, b)) = self.tilt_bias {
            alpha[k] += b;
        }
        alpha
    }

    /// Measured acceleration in W with the known accelerometer bias removed.
    pub fn corrected_acceleration(&self, est: &StateEstimate) -> Vec3 {
        est.a_w - est.r_wb * self.accel_bias_b
    }

    /// Extra thrust ratio of every rotor and the additive wrench, for the estimate, the model
    /// tilts `alpha`, the squared speeds and the thesis lambda of the controller's model. Hub
    /// heights come from the controller's own map.
    pub fn evaluate(
        &self,
        geom: &Geometry,
        map: &World,
        law: &ProximityLaw,
        est: &StateEstimate,
        alpha: &Rotors,
        omega_sq: &Rotors,
        lambda: &Rotors,
    ) -> (Rotors, Wrench) {
        let mut height = [f64::INFINITY; N];
        let mut hub_z = [0.0; N];
        for i in 0..N {
            let hub = est.p_w + est.r_wb * geom.rotor_pos_b[i];
            hub_z[i] = hub.z;
            height[i] = hub.z - map.surface_below(&hub, geom.radius_m, law).top_z;
        }
        let axes: [Vec3; N] = std::array::from_fn(|i| geom.rotor_axis_b(i, alpha[i]));
        let ctx = TermContext {
            geom,
            r_wb: &est.r_wb,
            v_air_b: est.r_wb.transpose() * (est.v_w - self.wind_w),
            omega_b: est.omega_b,
            omega_sq,
            axes_b: &axes,
            lambda,
            height_below_m: &height,
            hub_z_w: &hub_z,
        };
        let ratios = std::array::from_fn(|i| self.aero.thrust_ratio(i, &ctx));
        (ratios, self.aero.extra_wrench(&ctx))
    }
}
