//! The one error type of this crate's boundary.

use std::path::PathBuf;

/// Why a scenario could not be loaded or run. Every variant names the file; parse and
/// validation errors also name the line and the field path (`vehicles[2].gains.gsta.z.k1`).
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    #[error("{file}: cannot read: {source}")]
    Io {
        file: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The TOML is malformed or does not fit the schema (unknown key, wrong type, missing key).
    #[error("{}:{line}:{column}: {}{message}", file.display(), field_prefix(field))]
    Parse {
        file: PathBuf,
        line: usize,
        column: usize,
        field: Option<String>,
        message: String,
    },
    /// The TOML fits the schema but a value is not acceptable.
    #[error("{}{}: {field}: {message}", file.display(), line_suffix(*line))]
    Invalid {
        file: PathBuf,
        line: Option<usize>,
        field: String,
        message: String,
    },
    /// A vehicle model could not be loaded.
    #[error("{}: {field}: {message}", file.display())]
    Model {
        file: PathBuf,
        field: String,
        message: String,
    },
    /// Writing an output file failed.
    #[error("{}: cannot write: {message}", file.display())]
    Output { file: PathBuf, message: String },
    /// The simulation could not go on (a non-finite state, a gimbal lock).
    #[error("{scenario}: at t = {t_s:.3} s: {message}")]
    Run {
        scenario: String,
        t_s: f64,
        message: String,
    },
}

fn field_prefix(field: &Option<String>) -> String {
    match field {
        Some(f) if !f.is_empty() => format!("{f}: "),
        _ => String::new(),
    }
}

fn line_suffix(line: Option<usize>) -> String {
    match line {
        Some(l) => format!(":{l}"),
        None => String::new(),
    }
}
