//! Truth-only effects of the plant (`[plant.unmodelled]`): extra aerodynamic terms, wind,
//! actuator dynamics and battery sag. The plant applies them; nothing here is visible to the
//! controller or written to the log (the log records the commanded actuator states and the
//! IMU readings, as a flight controller would).

mod actuators;
mod wind;

pub use actuators::ActuatorTruth;
pub use wind::{WindField, gauss_markov_step};

use crate::config::{EffectsConfig, GustConfig, UnmodelledConfig, VoltageSagConfig};
use crate::model::energy::total_power;
use crate::model::terms::AeroTerms;
use crate::model::{Geometry, N, Rotors};

/// A seed for noise source `source` derived from the simulation seed (one RNG per source).
pub fn derive_seed(seed: u64, source: u64) -> u64 {
    seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ source.wrapping_mul(0xD1B5_4A32_D192_ED03)
}

/// Which noise source a seed belongs to.
pub mod seed_source {
    pub const GUSTS: u64 = 1;
    pub const ACCELEROMETER: u64 = 2;
    pub const GYRO: u64 = 3;
}

/// (V / V_nom)^2 with V = V_nom - sag E: the factor on the squared speed an open-loop ESC reaches
/// after the battery has delivered E joules. Never below 0.
pub fn voltage_sag_ratio(sag_v_per_j: f64, nominal_voltage_v: f64, energy_j: f64) -> f64 {
    let v = (nominal_voltage_v - sag_v_per_j * energy_j).max(0.0);
    (v / nominal_voltage_v).powi(2)
}

/// The truth-only state and terms of one plant.
#[derive(Clone, Debug)]
pub struct Unmodelled {
    pub aero: AeroTerms,
    pub wind: WindField,
    pub actuators: ActuatorTruth,
    battery: VoltageSagConfig,
    /// Energy the rotors have drawn (eq. 5.13 with the true speeds), J.
    pub energy_j: f64,
    active: bool,
}

impl Unmodelled {
    /// The effects of `effects` and `gusts` for a plant starting at `omega_sq`, `alpha`.
    pub fn new(
        effects: &EffectsConfig,
        gusts: GustConfig,
        geom: &Geometry,
        omega_sq: &Rotors,
        alpha: &Rotors,
        seed: u64,
    ) -> Unmodelled {
        let aero = AeroTerms::new(&effects.aero, geom);
        let wind = WindField::new(
            effects.aero.wind_w_m_s,
            gusts,
            derive_seed(seed, seed_source::GUSTS),
        );
        let actuators = ActuatorTruth::new(
            effects.motor_time_constant_s,
            effects.tilt_servo,
            omega_sq,
            alpha,
        );
        let active = !aero.is_none()
            || actuators.motors_lag()
            || actuators.faulty_arm().is_some()
            || effects.battery.sag_v_per_j > 0.0;
        Unmodelled {
            aero,
            wind,
            actuators,
            battery: effects.battery,
            energy_j: 0.0,
            active,
        }
    }

    /// No effects at all.
    pub fn none(geom: &Geometry, omega_sq: &Rotors, alpha: &Rotors) -> Unmodelled {
        let gusts = GustConfig {
            sigma_m_s: 0.0,
            length_m: 1.0,
        };
        Self::new(&EffectsConfig::none(), gusts, geom, omega_sq, alpha, 0)
    }

    /// The effects of a `[plant.unmodelled]` section.
    pub fn from_config(
        u: &UnmodelledConfig,
        geom: &Geometry,
        omega_sq: &Rotors,
        alpha: &Rotors,
        seed: u64,
    ) -> Unmodelled {
        Self::new(&u.effects, u.gusts, geom, omega_sq, alpha, seed)
    }

    /// False when the plant is exactly the thesis model (wind alone changes nothing without drag).
    pub fn is_active(&self) -> bool {
        self.active
    }

    /// Factor of battery sag on the squared rotor speeds now.
    pub fn sag_ratio(&self) -> f64 {
        if self.battery.sag_v_per_j == 0.0 {
            return 1.0;
        }
        voltage_sag_ratio(
            self.battery.sag_v_per_j,
            self.battery.nominal_voltage_v,
            self.energy_j,
        )
    }

    /// The squared speeds that act, given the commanded ones of the current RK4 stage: the lagged
    /// true speeds when the motors lag (held over the step), times the battery sag.
    pub fn acting_omega_sq(&self, commanded: &Rotors) -> Rotors {
        let base = if self.actuators.motors_lag() {
            self.actuators.omega_sq
        } else {
            *commanded
        };
        let sag = self.sag_ratio();
        std::array::from_fn(|i| base[i].max(0.0) * sag)
    }

    /// Advances wind and actuators over the coming step from the commanded state at its start.
    /// (The commanded squared speeds and tilts move linearly from `start` to `end` in the step.)
    pub fn step_before(
        &mut self,
        start: (&Rotors, &Rotors),
        end: (&Rotors, &Rotors),
        airspeed: f64,
        dt: f64,
    ) {
        self.wind.step(dt, airspeed);
        self.actuators.step(start, end, dt);
    }

    /// Books the energy of the step that ended with commanded speeds `commanded` (c_tau w^3).
    pub fn step_after(&mut self, c_tau: f64, commanded: &Rotors, dt: f64) {
        if self.battery.sag_v_per_j > 0.0 {
            self.energy_j += total_power(c_tau, &self.acting_omega_sq(commanded)) * dt;
        }
    }
}

/// Sanity: the number of rotors the plant simulates.
const _: () = assert!(N == 6);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sag_by_hand() {
        // 14.8 V nominal, 0.01 V/J after 74 J: V = 14.06, ratio = 0.95^2 = 0.9025
        assert!((voltage_sag_ratio(0.01, 14.8, 74.0) - 0.9025).abs() < 1e-12);
        assert_eq!(voltage_sag_ratio(1.0, 10.0, 100.0), 0.0);
        assert_eq!(voltage_sag_ratio(0.0, 10.0, 100.0), 1.0);
    }

    #[test]
    fn seeds_differ_per_source_and_repeat_per_seed() {
        assert_ne!(derive_seed(1, 1), derive_seed(1, 2));
        assert_ne!(derive_seed(1, 1), derive_seed(2, 1));
        assert_eq!(derive_seed(5, 3), derive_seed(5, 3));
    }
}
