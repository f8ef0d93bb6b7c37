//! Learned parameter estimates on disk, so a later run starts where this one ended
//! (`--save-estimates` / `--load-estimates`).
//!
//! The file is JSON: `{"format": "arcgen-estimates", "robot": NAME, "dof": N, "params": [10·N
//! numbers]}`. It is written atomically (a temporary file in the same folder, flushed to disk,
//! then renamed over the target), so a crash or a full disk never leaves a half-written file;
//! and it is validated on load (format, robot name, joint count, length, finite numbers).
//! Numbers are written in shortest round-trip form; serde_json reads them back to within one
//! unit in the last place.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::atomic_file::write_atomically;
use crate::inertia::PARAMS_PER_LINK;
use crate::model::Robot;

/// The `format` tag of an estimates file.
pub const FORMAT: &str = "arcgen-estimates";

/// The contents of an estimates file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EstimatesFile {
    /// Always [`FORMAT`].
    pub format: String,
    /// Name of the robot the estimates are for.
    pub robot: String,
    /// Its joints.
    pub dof: usize,
    /// The estimates, ten per link in [`crate::inertia::PARAM_NAMES`] order.
    pub params: Vec<f64>,
}

/// Why estimates could not be saved or loaded. Every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum EstimatesError {
    /// Reading, writing or renaming failed.
    #[error("{file}: {action}: {source}")]
    Io {
        /// The file.
        file: String,
        /// What was being done.
        action: &'static str,
        /// The OS error.
        source: std::io::Error,
    },
    /// The file is not valid estimates JSON.
    #[error("{file}: not an estimates file: {reason}")]
    Parse {
        /// The file.
        file: String,
        /// The JSON error.
        reason: String,
    },
    /// The file is well-formed but does not fit this robot.
    #[error("{file}: {reason}")]
    Invalid {
        /// The file.
        file: String,
        /// What does not fit.
        reason: String,
    },
}

/// Writes `params` (for `robot`) to `path` atomically.
pub fn save(path: &Path, robot: &Robot, params: &[f64]) -> Result<(), EstimatesError> {
    let file = path.display().to_string();
    let invalid = |reason: String| EstimatesError::Invalid { file: file.clone(), reason };
    check(robot, params).map_err(invalid)?;
    let contents =
        EstimatesFile { format: FORMAT.into(), robot: robot.name.clone(), dof: robot.dof(), params: params.to_vec() };
    let mut text = serde_json::to_string_pretty(&contents).map_err(|e| invalid(e.to_string()))?;
    text.push('\n');
    write_atomically(path, text).map_err(|source| EstimatesError::Io { file, action: "cannot write estimates", source })
}

/// Largest estimates file read (1 MiB: ten numbers per link).
pub const MAX_ESTIMATES_BYTES: u64 = 1 << 20;

/// Reads and validates estimates for `robot` from `path` (at most [`MAX_ESTIMATES_BYTES`]).
pub fn load(path: &Path, robot: &Robot) -> Result<Vec<f64>, EstimatesError> {
    let file = path.display().to_string();
    let text = crate::input_file::read_capped(path, MAX_ESTIMATES_BYTES).map_err(|source| EstimatesError::Io {
        file: file.clone(),
        action: "cannot read estimates",
        source,
    })?;
    parse(&text, robot, &file)
}

/// Parses and validates the text of an estimates file for `robot`; `file` names it in errors.
///
/// # Errors
/// [`EstimatesError::Parse`] if the text is not one JSON object with the four fields (serde
/// alone would also take an array of the four values in order, which the format is not),
/// [`EstimatesError::Invalid`] if it does not fit the robot.
pub fn parse(text: &str, robot: &Robot, file: &str) -> Result<Vec<f64>, EstimatesError> {
    let file = file.to_string();
    let parse_error = |reason: String| EstimatesError::Parse { file: file.clone(), reason };
    let found = match text.trim_start().as_bytes().first() {
        Some(b'{') => None,
        Some(b'[') => Some("an array"),
        None => Some("nothing"),
        Some(_) => Some("something else"),
    };
    if let Some(found) = found {
        return Err(parse_error(format!(
            "expected a JSON object {{\"format\": \"{FORMAT}\", \"robot\", \"dof\", \"params\"}}, found {found}"
        )));
    }
    let contents: EstimatesFile = serde_json::from_str(text).map_err(|e| parse_error(e.to_string()))?;
    let invalid = |reason: String| EstimatesError::Invalid { file: file.clone(), reason };
    if contents.format != FORMAT {
        return Err(invalid(format!("format is `{}`, expected `{FORMAT}`", contents.format)));
    }
    if contents.robot != robot.name {
        return Err(invalid(format!("estimates are for robot `{}`, not `{}`", contents.robot, robot.name)));
    }
    if contents.dof != robot.dof() {
        return Err(invalid(format!(
            "estimates are for {} joints, robot `{}` has {}",
            contents.dof,
            robot.name,
            robot.dof()
        )));
    }
    check(robot, &contents.params).map_err(invalid)?;
    Ok(contents.params)
}

/// Checks length and finiteness of estimates for `robot`.
fn check(robot: &Robot, params: &[f64]) -> Result<(), String> {
    let expected = PARAMS_PER_LINK * robot.dof();
    if params.len() != expected {
        return Err(format!(
            "`params` has {} numbers, robot `{}` needs {expected} ({PARAMS_PER_LINK} per link)",
            params.len(),
            robot.name
        ));
    }
    match params.iter().position(|x| !x.is_finite()) {
        Some(i) => Err(format!("`params[{i}]` is {}, not a finite number", params[i])),
        None => Ok(()),
    }
}
