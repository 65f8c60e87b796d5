//! `[model]`: what the controller's nominal model knows beyond the thesis model, and the model
//! file (`tiltsim scenario --model FILE`) that carries it together with a `[vehicle]` section.

use std::path::Path;

use toml::Table;

use super::effects::{EffectsConfig, read_effects};
use super::reader::{Origins, Section, overlay};
use super::{Config, ConfigError, ConfigIssue, VehicleConfig, read_vehicle};

/// The controller's model.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelConfig {
    /// The vehicle the controller believes in; `None` = the configured `[vehicle]`.
    pub vehicle: Option<VehicleConfig>,
    /// Where the terms come from (free text, e.g. the identify run).
    pub source: String,
    pub effects: EffectsConfig,
}

pub(crate) fn read_model(
    doc: &Table,
    origins: &Origins,
    issues: &mut Vec<ConfigIssue>,
    rotor_count: usize,
) -> ModelConfig {
    let mut s = Section::root(doc, "model", origins, issues);
    let source = s.string("source");
    let effects = read_effects(&mut s, rotor_count);
    s.finish();
    ModelConfig {
        vehicle: None,
        source,
        effects,
    }
}

/// Applies a model file to `config`: its `[vehicle]` (overlaid on the configured vehicle) becomes
/// the controller's vehicle, its `[model]` (overlaid on the embedded defaults) the controller's
/// extra terms. The plant keeps `config.vehicle` and `config.plant`. All problems at once.
pub fn apply_model_file(config: &mut Config, path: &Path) -> Result<(), ConfigError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Io {
        file: file.clone(),
        source,
    })?;
    apply_model_source(config, &file, &text)
}

/// [`apply_model_file`] on text already read.
pub fn apply_model_source(config: &mut Config, file: &str, text: &str) -> Result<(), ConfigError> {
    let table: Table = super::parse_toml(file, text)?;
    let mut doc = Table::new();
    let mut origins = Origins::new("config (embedded defaults)");
    doc.insert(
        "vehicle".into(),
        toml::Value::Table(super::vehicle_to_toml(&config.vehicle)),
    );
    let defaults: Table = super::parse_toml("config/model.toml", super::MODEL_DEFAULTS)?;
    overlay(&mut doc, defaults, "config/model.toml", "", &mut origins);
    let mut issues = Vec::new();
    for key in table.keys() {
        if key != "vehicle" && key != "model" {
            issues.push(ConfigIssue {
                file: file.to_string(),
                key: key.clone(),
                reason: "a model file holds only [vehicle] and [model]".into(),
            });
        }
    }
    overlay(&mut doc, table, file, "", &mut origins);
    let vehicle = read_vehicle(&doc, &origins, &mut issues);
    let mut model = read_model(&doc, &origins, &mut issues, vehicle.rotor_count);
    if vehicle.rotor_count != config.vehicle.rotor_count {
        issues.push(ConfigIssue {
            file: file.to_string(),
            key: "vehicle.rotor_count".into(),
            reason: format!(
                "the model has {} rotors, the simulated vehicle {}",
                vehicle.rotor_count, config.vehicle.rotor_count
            ),
        });
    }
    if !issues.is_empty() {
        return Err(ConfigError::Invalid(issues));
    }
    model.vehicle = Some(vehicle);
    config.model = model;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::effects::effects_to_toml;
    use crate::config::{GroundEffectLaw, default_config, from_sources, vehicle_to_toml};

    #[test]
    fn defaults_have_no_truth_only_effect_and_no_model_terms() {
        let c = default_config().unwrap();
        assert_eq!(c.plant.unmodelled.effects, EffectsConfig::none());
        assert_eq!(c.plant.unmodelled.mass_factor, 1.0);
        assert_eq!(c.model.effects, EffectsConfig::none());
        assert!(c.model.vehicle.is_none());
        assert_eq!(c.controller_vehicle(), &c.vehicle);
    }

    #[test]
    fn plant_overlays_are_read_and_checked_with_file_and_key() {
        let c = from_sources(&[(
            "p.toml",
            "[plant.unmodelled]\nbody_drag_coefficient = 0.1\n[plant.unmodelled.ground_effect]\nlaw = \"sanchez-cuevas\"\n",
        )])
        .unwrap();
        assert_eq!(c.plant.unmodelled.effects.aero.body_drag_coefficient, 0.1);
        assert_eq!(
            c.plant.unmodelled.effects.aero.ground_effect,
            GroundEffectLaw::SanchezCuevas { body_lift: 2.0 }
        );
        let err = from_sources(&[(
            "q.toml",
            "[plant.unmodelled]\nrotor_thrust_factors = [1, 1]\nbody_drag = 1\n[plant.unmodelled.ground_effect]\nlaw = \"magic\"\n",
        )])
        .unwrap_err()
        .to_string();
        assert!(
            err.contains(
                "q.toml: plant.unmodelled.rotor_thrust_factors: needs one factor per rotor"
            ),
            "{err}"
        );
        assert!(
            err.contains("q.toml: plant.unmodelled.body_drag: unknown key"),
            "{err}"
        );
        assert!(
            err.contains("q.toml: plant.unmodelled.ground_effect.law: unknown law \"magic\""),
            "{err}"
        );
    }

    #[test]
    fn vehicle_and_effects_round_trip_through_toml() {
        let mut c = default_config().unwrap();
        c.vehicle.mass_kg = 2.3;
        c.vehicle.com_offset_m = [0.01, -0.02, 0.0];
        let mut e = EffectsConfig::none();
        e.aero.rotor_thrust_factors = vec![1.0, 0.9, 1.0, 1.0, 1.0, 1.0];
        e.aero.ground_effect = GroundEffectLaw::CheesemanBennett { strength: 1.2 };
        e.tilt_servo.rotor = Some(2);
        e.tilt_servo.bias_rad = 0.03;
        let mut doc = toml::Table::new();
        doc.insert(
            "vehicle".into(),
            toml::Value::Table(vehicle_to_toml(&c.vehicle)),
        );
        doc.insert("model".into(), toml::Value::Table(effects_to_toml(&e)));
        let text = toml::to_string(&doc).unwrap();
        let mut target = default_config().unwrap();
        apply_model_source(&mut target, "m.toml", &text).unwrap();
        assert_eq!(target.model.vehicle.as_ref(), Some(&c.vehicle));
        assert_eq!(target.model.effects, e);
        // the plant keeps its own vehicle
        assert_eq!(target.vehicle.mass_kg, 2.0);
    }

    #[test]
    fn a_model_file_with_other_sections_or_another_rotor_count_is_refused() {
        let mut c = default_config().unwrap();
        let err = apply_model_source(&mut c, "m.toml", "[sim]\nseed = 3\n")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("m.toml: sim: a model file holds only [vehicle] and [model]"),
            "{err}"
        );
        let err = apply_model_source(
            &mut c,
            "n.toml",
            "[vehicle]\nrotor_count = 4\nspin_directions = [1, -1, 1, -1]\n",
        )
        .unwrap_err()
        .to_string();
        assert!(
            err.contains("n.toml: vehicle.rotor_count: the model has 4 rotors"),
            "{err}"
        );
    }
}
