//! The crate's error type.

use std::path::PathBuf;

/// Everything that can stop the node.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum NodeError {
    /// A parameter with a bad value.
    #[error("parameter `{name}` = `{value}`: {why}")]
    Param {
        /// The parameter.
        name: &'static str,
        /// Its value.
        value: String,
        /// What is wrong.
        why: String,
    },
    /// The parameter file could not be parsed.
    #[error("parameter file {path}: {reason}")]
    ParamFile {
        /// The file.
        path: String,
        /// What is wrong (serde names the field, line and column).
        reason: String,
    },
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// A bag or message error.
    #[error(transparent)]
    Bag(#[from] beaconloc_bag::BagError),
    /// A scenario folder or beacons file error.
    #[error(transparent)]
    Scenario(#[from] beaconloc_io::IoError),
    /// The localizer refused its configuration or data.
    #[error("localizer: {0}")]
    Core(#[from] beaconloc::Error),
    /// DDS (RustDDS / ros2-client) failed.
    #[error("DDS: {0}")]
    Dds(String),
    /// The Foxglove server failed.
    #[error("Foxglove: {0}")]
    Foxglove(String),
    /// The node has no beacons to work with.
    #[error("no beacons: set the `beacons_file` parameter, pass --beacons, or replay a scenario or bag that has them")]
    NoBeacons,
}

#[cfg(feature = "foxglove")]
impl From<beaconloc_foxglove::Error> for NodeError {
    fn from(e: beaconloc_foxglove::Error) -> Self {
        NodeError::Foxglove(e.to_string())
    }
}

/// The crate's result type.
pub type Result<T, E = NodeError> = std::result::Result<T, E>;
