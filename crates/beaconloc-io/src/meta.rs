//! `scenario.yaml`: the scenario's free-form metadata (dataset-format.md).
//!
//! beaconloc reads the keys it knows and ignores every other one, so files
//! written by other tools (the peers' generator writes `room`, `radio`,
//! `odometry`...) load unchanged.

use std::fs;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::IoError;

/// The file name inside a scenario folder.
pub const META_FILE: &str = "scenario.yaml";

/// The keys of `scenario.yaml` that beaconloc reads and writes.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ScenarioMeta {
    /// A short name.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// What the scenario is and how it was made.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
    /// The generator's seed, for simulated scenarios.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// Intervals in which the robot was parked: rows `[t_start, t_end, ...]`
    /// in seconds (extra numbers, such as the parked position, are kept but
    /// not used). `beaconloc evaluate --static-only` scores only these.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub static_intervals: Vec<Vec<f64>>,
}

impl ScenarioMeta {
    /// The parked intervals as `(t_start, t_end)`, validated: each row needs
    /// at least two finite numbers with `t_start <= t_end`.
    pub fn parked_intervals(&self, path: &Path) -> Result<Vec<(f64, f64)>, IoError> {
        self.static_intervals
            .iter()
            .enumerate()
            .map(|(i, row)| match row.as_slice() {
                [a, b, ..] if a.is_finite() && b.is_finite() && a <= b => Ok((*a, *b)),
                _ => Err(IoError::Yaml {
                    path: path.to_path_buf(),
                    line: None,
                    why: format!("static_intervals[{i}] = {row:?}: expected [t_start, t_end, ...] with finite t_start <= t_end"),
                }),
            })
            .collect()
    }
}

/// Reads `dir/scenario.yaml`; `Ok(None)` when the file does not exist.
pub fn read_meta(dir: &Path) -> Result<Option<ScenarioMeta>, IoError> {
    let Some((meta, path)) = read_meta_as::<ScenarioMeta>(dir)? else { return Ok(None) };
    meta.parked_intervals(&path)?;
    Ok(Some(meta))
}

/// Reads `dir/scenario.yaml` as `T` (an empty file is `T::default()`), with
/// the file's path for the caller's own checks; `Ok(None)` when the file
/// does not exist. The keys `T` does not know are ignored.
pub(crate) fn read_meta_as<T: serde::de::DeserializeOwned + Default>(dir: &Path) -> Result<Option<(T, PathBuf)>, IoError> {
    let path = dir.join(META_FILE);
    let text = match fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(IoError::Io { path, source: e }),
    };
    if text.trim().is_empty() {
        return Ok(Some((T::default(), path)));
    }
    let value: T = serde_yaml_ng::from_str(&text).map_err(|e| IoError::Yaml {
        path: path.clone(),
        line: e.location().map(|l| l.line() as u64),
        why: e.to_string(),
    })?;
    Ok(Some((value, path)))
}

/// Writes `value` as `dir/scenario.yaml` (to a temporary file beside it, then
/// renamed, so a crash never leaves half a file).
pub(crate) fn write_meta_as<T: Serialize>(dir: &Path, value: &T) -> Result<(), IoError> {
    let path = dir.join(META_FILE);
    let text = serde_yaml_ng::to_string(value).map_err(|e| IoError::Yaml { path: path.clone(), line: None, why: e.to_string() })?;
    fs::create_dir_all(dir).map_err(|e| IoError::Io { path: dir.to_path_buf(), source: e })?;
    crate::safe::write_bytes_atomic(&path, text.as_bytes())
}

/// Writes `dir/scenario.yaml` (to a temporary file beside it, then renamed).
pub fn write_meta(dir: &Path, meta: &ScenarioMeta) -> Result<(), IoError> {
    meta.parked_intervals(&dir.join(META_FILE))?;
    write_meta_as(dir, meta)
}
