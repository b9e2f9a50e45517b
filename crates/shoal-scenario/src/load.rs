//! Loading a scenario file: TOML parse (schema errors carry line, column and field), then the
//! semantic checks of [`crate::validate`] (errors carry the field path, resolved to its line).

use std::path::{Path, PathBuf};

use shoal_dynamics::VehicleParams;

use crate::error::ScenarioError;
use crate::spec::{Controller, ScenarioSpec};
use crate::validate;

/// A validated scenario, with its vehicle models loaded.
#[derive(Debug, Clone)]
pub struct Scenario {
    pub spec: ScenarioSpec,
    /// The file it came from (as given), for messages.
    pub file: PathBuf,
    /// Vehicle parameters, in the order of `spec.vehicles`.
    pub models: Vec<VehicleParams>,
}

/// A validation failure before it is placed in a file: the field path and what is wrong.
#[derive(Debug, Clone, PartialEq)]
pub struct Problem {
    pub field: String,
    pub message: String,
}

impl Problem {
    pub fn new(field: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            field: field.into(),
            message: message.into(),
        }
    }
}

impl Scenario {
    /// Reads, parses and validates a scenario file. Model files are resolved relative to it.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, ScenarioError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Io {
            file: path.to_path_buf(),
            source,
        })?;
        Self::parse(&text, path)
    }

    /// Parses and validates `text` as if read from `file`.
    pub fn parse(text: &str, file: &Path) -> Result<Self, ScenarioError> {
        let (spec, fields) =
            shoal_toml::from_str::<ScenarioSpec>(text).map_err(|f| ScenarioError::Parse {
                file: file.to_path_buf(),
                line: f.line,
                column: f.column,
                field: f.field,
                message: f.message,
            })?;
        let invalid = |p: Problem| ScenarioError::Invalid {
            file: file.to_path_buf(),
            line: shoal_toml::line_of(&fields, text, &p.field),
            field: p.field,
            message: p.message,
        };
        validate::scenario(&spec).map_err(invalid)?;
        let base = file.parent().unwrap_or(Path::new("."));
        let mut models = Vec::with_capacity(spec.vehicles.len());
        for (i, v) in spec.vehicles.iter().enumerate() {
            let field = format!("vehicles[{i}].model");
            let params = VehicleParams::by_name_or_file(&v.model, base).map_err(|message| {
                invalid(Problem {
                    field: field.clone(),
                    message,
                })
            })?;
            validate::vehicle_against_model(i, v, &params, &spec).map_err(invalid)?;
            models.push(params);
        }
        Ok(Self {
            spec,
            file: file.to_path_buf(),
            models,
        })
    }

    /// The vehicle ids of one controller's world: `<id>-<controller>` when the scenario compares
    /// several controllers, `<id>` otherwise.
    pub fn vehicle_id(&self, vehicle: usize, controller: Controller) -> String {
        let id = &self.spec.vehicles[vehicle].id;
        if self.spec.controllers.len() > 1 {
            format!("{id}-{controller}")
        } else {
            id.clone()
        }
    }
}
