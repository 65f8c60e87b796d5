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
    let table: Table = text
        .parse()
        .map_err(|e: toml::de::Error| ConfigError::Syntax {
            file: file.to_string(),
            message: e.to_string(),
        })?;
    let mut doc = Table::new();
    let mut origins = Origins::new("config (embedded defaults)");
    doc.insert(
        "vehicle".into(),
        toml::Value::Table(super::vehicle_to_toml(&config.vehicle)),
    );
    let defaults: Table = super::MODEL_DEFAULTS
        .parse()
        .map_err(|e: toml::de::Error| ConfigError::Syntax {
            file: "config/model.toml".into(),
            message: e.to_string(),
        })?;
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
