//! `[plant.unmodelled]`: truth-only effects of the simulated plant (config/plant.toml). Only
//! `physics` and `sim` read this; the controller never does.

use toml::Table;

use super::effects::{EffectsConfig, read_effects};
use super::reader::{Origins, Section};
use super::{ConfigIssue, VehicleConfig};

/// Dryden turbulence on top of the mean wind.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GustConfig {
    /// sigma, m/s per axis (0 = none).
    pub sigma_m_s: f64,
    /// Scale length L, m.
    pub length_m: f64,
}

/// What the true plant does beyond the vehicle file.
#[derive(Clone, Debug, PartialEq)]
pub struct UnmodelledConfig {
    /// True mass / vehicle.mass_kg.
    pub mass_factor: f64,
    /// True c_f / vehicle.thrust_coefficient (all rotors).
    pub thrust_coefficient_factor: f64,
    /// True CoM minus the geometric centre, in B, m.
    pub com_offset_m: [f64; 3],
    pub gusts: GustConfig,
    /// Aero terms, actuator dynamics, battery and IMU (the schema shared with `[model]`).
    pub effects: EffectsConfig,
}

impl UnmodelledConfig {
    /// The rigid-body and rotor parameters of the true plant: the vehicle file with the mass, c_f
    /// and CoM errors applied.
    pub fn true_vehicle(&self, nominal: &VehicleConfig) -> VehicleConfig {
        let mut v = nominal.clone();
        v.mass_kg *= self.mass_factor;
        v.thrust_coefficient *= self.thrust_coefficient_factor;
        for k in 0..3 {
            v.com_offset_m[k] += self.com_offset_m[k];
        }
        v
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct PlantConfig {
    pub unmodelled: UnmodelledConfig,
}

pub(crate) fn read_plant(
    doc: &Table,
    origins: &Origins,
    issues: &mut Vec<ConfigIssue>,
    rotor_count: usize,
) -> PlantConfig {
    let mut root = Section::root(doc, "plant", origins, issues);
    let unmodelled = {
        let mut s = root.section("unmodelled");
        let mass_factor = s.positive("mass_factor");
        let thrust_coefficient_factor = s.positive("thrust_coefficient_factor");
        let com_offset_m = s.vec3("com_offset_m");
        let gusts = {
            let mut g = s.section("gusts");
            let c = GustConfig {
                sigma_m_s: g.non_negative("sigma_m_s"),
                length_m: g.positive("length_m"),
            };
            g.finish();
            c
        };
        let effects = read_effects(&mut s, rotor_count);
        s.finish();
        UnmodelledConfig {
            mass_factor,
            thrust_coefficient_factor,
            com_offset_m,
            gusts,
            effects,
        }
    };
    root.finish();
    PlantConfig { unmodelled }
}
