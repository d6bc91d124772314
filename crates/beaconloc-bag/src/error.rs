//! The crate's error type.

use std::path::PathBuf;

/// Everything that can go wrong reading or writing messages and bags.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BagError {
    /// A file could not be opened, read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// A message could not be decoded.
    #[error("{type_name}: bad {encoding} data: {reason}")]
    Decode {
        /// The message type.
        type_name: String,
        /// `cdr` or `ros1`.
        encoding: &'static str,
        /// What was wrong.
        reason: String,
    },
    /// A message could not be encoded.
    #[error("{type_name}: cannot encode: {reason}")]
    Encode {
        /// The message type.
        type_name: String,
        /// What was wrong.
        reason: String,
    },
    /// A time that a ROS `builtin_interfaces/Time` cannot hold.
    #[error("time {0} s is not finite or outside the int32 seconds range")]
    TimeOutOfRange(f64),
    /// A message type this crate has no definition for.
    #[error("unknown message type `{0}`")]
    UnknownType(String),
    /// The file is not a bag this crate reads.
    #[error("{path}: {reason}")]
    Format {
        /// The file or folder.
        path: PathBuf,
        /// What was wrong.
        reason: String,
    },
    /// An MCAP file could not be read or written.
    #[error("{path}: MCAP: {source}")]
    Mcap {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: mcap::McapError,
    },
    /// An MCAP file is corrupt (a CRC mismatch, a length beyond the file
    /// or the record limit...), found by the reader at `offset`.
    #[error("{path}: MCAP, at or before byte {offset}: {source} (a corrupt bag; a CRC error can be overridden with --no-crc)")]
    McapAt {
        /// The file.
        path: PathBuf,
        /// How far the reader had read, bytes.
        offset: usize,
        /// The cause.
        #[source]
        source: mcap::McapError,
    },
    /// A rosbag2 sqlite3 database could not be read.
    #[error("{path}: sqlite3: {source}")]
    Sqlite {
        /// The database file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: rusqlite::Error,
    },
    /// A ROS 1 bag could not be read.
    #[error("{path}: ROS 1 bag: {reason}")]
    Ros1Bag {
        /// The file.
        path: PathBuf,
        /// The cause.
        reason: String,
    },
    /// A message on a topic does not fit the scenario (wrong type, bad value).
    #[error("{topic} message {index} (t = {t_s} s): {reason}")]
    Message {
        /// The topic.
        topic: String,
        /// 0-based index of the message on its topic.
        index: usize,
        /// Its time, s.
        t_s: f64,
        /// What was wrong.
        reason: String,
    },
    /// A scenario file (from an attachment or the folder) was invalid.
    #[error(transparent)]
    Scenario(#[from] beaconloc_io::IoError),
    /// A requested topic is not in the bag.
    #[error("{path}: no topic `{topic}` (topics: {available})")]
    MissingTopic {
        /// The bag.
        path: PathBuf,
        /// The topic asked for.
        topic: String,
        /// The topics the bag has.
        available: String,
    },
}

/// The crate's result type.
pub type Result<T, E = BagError> = std::result::Result<T, E>;
