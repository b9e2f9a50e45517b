//! Loading a scenario file: TOML parse (schema errors carry line, column and field), then the
//! semantic checks of [`crate::validate`] (errors carry the field path, resolved to its line).

use std::path::{Path, PathBuf};

use shoal_dynamics::VehicleParams;

use crate::error::ScenarioError;
use crate::lmi::LmiGains;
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
    /// Per variant, per vehicle: the gains its `lmi` table designed, and how.
    pub lmi: Vec<Vec<Option<LmiGains>>>,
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
        Self::build(spec, file, |field| {
            shoal_toml::line_of(&fields, text, field)
        })
    }

    /// Validates a spec made in code (a sweep's grid point: `crate::sweep`) as if read from
    /// `file`; errors name the field, without a line.
    pub fn from_spec(spec: ScenarioSpec, file: &Path) -> Result<Self, ScenarioError> {
        Self::build(spec, file, |_| None)
    }

    /// The semantic checks, the vehicle models and the `lmi` designs; `line` places a field.
    fn build(
        spec: ScenarioSpec,
        file: &Path,
        line: impl Fn(&str) -> Option<usize>,
    ) -> Result<Self, ScenarioError> {
        let invalid = |p: Problem| ScenarioError::Invalid {
            file: file.to_path_buf(),
            line: line(&p.field),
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
        let mut lmi = Vec::with_capacity(spec.variants.len());
        for k in 0..spec.variants.len() {
            let per_vehicle = (0..spec.vehicles.len())
                .map(|i| crate::lmi::design(&spec, k, i, &models[i]))
                .collect::<Result<Vec<_>, _>>()
                .map_err(invalid)?;
            lmi.push(per_vehicle);
        }
        Ok(Self {
            spec,
            file: file.to_path_buf(),
            models,
            lmi,
        })
    }

    /// The vehicle ids of one controller's world: `<id>-<controller>` when the scenario compares
    /// several controllers, `<id>` otherwise.
    pub fn vehicle_id(&self, vehicle: usize, controller: Controller) -> String {
        self.lane_name(vehicle, controller, None)
    }

    /// The worlds, in order: each controller (`None`), then each variant (`Some(index)`).
    pub fn worlds(&self) -> Vec<(Controller, Option<usize>)> {
        let plain = self.spec.controllers.iter().map(|&c| (c, None));
        let variants =
            (self.spec.variants.iter().enumerate()).map(|(i, v)| (v.controller, Some(i)));
        plain.chain(variants).collect()
    }

    /// A lane's vehicle id: `<id>-<controller or variant name>` when the scenario has more
    /// than one world, `<id>` otherwise.
    pub fn lane_name(
        &self,
        vehicle: usize,
        controller: Controller,
        variant: Option<usize>,
    ) -> String {
        let id = &self.spec.vehicles[vehicle].id;
        if self.spec.controllers.len() + self.spec.variants.len() > 1 {
            match variant {
                Some(i) => format!("{id}-{}", self.spec.variants[i].name),
                None => format!("{id}-{controller}"),
            }
        } else {
            id.clone()
        }
    }
}

/// Sets `key` (dotted, e.g. `autopilot.discretization`) to the TOML value `value` (e.g.
/// `"explicit-euler"`, quotes included) in every `[[vehicles]]` table of a scenario text, for
/// variants of a file run from the command line (`examples/quick.rs --vehicles KEY=VALUE`).
/// The result is parsed and validated like any file, so a bad key or value is an ordinary error.
pub fn set_in_vehicles(text: &str, key: &str, value: &str) -> Result<String, String> {
    let mut doc = text
        .parse::<toml_edit::DocumentMut>()
        .map_err(|e| format!("not TOML: {e}"))?;
    let value: toml_edit::Value = value
        .parse()
        .map_err(|e| format!("`{value}` is not a TOML value: {e}"))?;
    let path: Vec<&str> = key.split('.').collect();
    if path.iter().any(|p| p.is_empty()) {
        return Err(format!("`{key}` is not a dotted key"));
    }
    let vehicles = doc
        .get_mut("vehicles")
        .and_then(toml_edit::Item::as_array_of_tables_mut)
        .ok_or("the file has no [[vehicles]]")?;
    for t in vehicles.iter_mut() {
        let mut at: &mut dyn toml_edit::TableLike = t;
        for seg in &path[..path.len() - 1] {
            if at.get(seg).is_none() {
                at.insert(seg, toml_edit::Item::Table(toml_edit::Table::new()));
            }
            at = at
                .get_mut(seg)
                .and_then(toml_edit::Item::as_table_like_mut)
                .ok_or_else(|| format!("`{seg}` in `{key}` is not a table"))?;
        }
        at.insert(path[path.len() - 1], toml_edit::Item::Value(value.clone()));
    }
    Ok(doc.to_string())
}
