//! The crate's error type: every variant names the file, and the line and
//! column where there is one, the way a text editor shows them (the header
//! is line 1).

use std::path::PathBuf;

/// Everything that can go wrong reading or writing a scenario folder.
///
/// Line numbers are 1-based and count the header as line 1, so they are the
/// numbers a text editor shows. Paths are the paths the caller gave, joined
/// with the file name (`dir/rssi.csv`).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum IoError {
    /// A file needed for something was not found.
    #[error("{}: file not found (needed for {needed_for})", path.display())]
    MissingFile {
        /// The file looked for.
        path: PathBuf,
        /// What it is needed for, e.g. "beacon ids and positions".
        needed_for: String,
    },
    /// The operating system refused to open, read, write or rename a file.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or folder concerned.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The file has no header row at all (zero bytes, or only blank lines),
    /// or `beacons.csv` has a header but no beacon row.
    #[error("{}: empty file (a header row is required, and for beacons.csv at least one beacon)", path.display())]
    Empty {
        /// The file.
        path: PathBuf,
    },
    /// A required column is not in the header row.
    #[error("{} line 1 (header), column `{column}`: required column is missing (header has: {found})", path.display())]
    MissingColumn {
        /// The file.
        path: PathBuf,
        /// The missing column's name.
        column: String,
        /// The header's columns, comma separated, to spot a typo.
        found: String,
    },
    /// A column name appears twice in the header, so which one to read is
    /// ambiguous.
    #[error("{} line 1 (header), column `{column}`: appears more than once", path.display())]
    DuplicateColumn {
        /// The file.
        path: PathBuf,
        /// The repeated column's name.
        column: String,
    },
    /// A row has a different number of fields than the header.
    #[error("{} line {line}: {found} fields, but the header has {expected}", path.display())]
    FieldCount {
        /// The file.
        path: PathBuf,
        /// The row's line.
        line: u64,
        /// Number of fields in the header.
        expected: usize,
        /// Number of fields in the row.
        found: usize,
    },
    /// A field could not be read: not a number, out of range, empty where a
    /// value is needed, not UTF-8, or inconsistent with another field.
    #[error("{}", parse_message(path, *line, column.as_deref(), *field_index, value, why))]
    Parse {
        /// The file.
        path: PathBuf,
        /// The row's line.
        line: u64,
        /// The column's name, when known.
        column: Option<String>,
        /// The field's 0-based position in the row, when the column name is
        /// not known (for example a field that is not valid UTF-8).
        field_index: Option<usize>,
        /// The offending text (empty when the field was empty).
        value: String,
        /// What is wrong, phrased to follow the value: "is not a number".
        why: String,
    },
    /// A number is NaN or infinite (`nan`, `inf`, `-inf`, `1e999`...).
    #[error("{} line {line}, column `{column}`: `{value}` is not a finite number", path.display())]
    NonFinite {
        /// The file.
        path: PathBuf,
        /// The row's line.
        line: u64,
        /// The column's name.
        column: String,
        /// The offending text.
        value: String,
    },
    /// Two rows of `beacons.csv` have the same id.
    #[error("{} line {line}, column `id`: beacon `{id}` already defined on line {first_line}", path.display())]
    DuplicateBeacon {
        /// The file.
        path: PathBuf,
        /// The line of the second definition.
        line: u64,
        /// The repeated id.
        id: String,
        /// The line of the first definition.
        first_line: u64,
    },
    /// `scenario.yaml` is not valid YAML, or a field beaconloc reads has
    /// the wrong type or value.
    #[error("{}{}: {why}", path.display(), line.map(|l| format!(" line {l}")).unwrap_or_default())]
    Yaml {
        /// The file.
        path: PathBuf,
        /// The line, when the parser knows it.
        line: Option<u64>,
        /// What is wrong.
        why: String,
    },
    /// Files of one scenario that disagree with each other (times on
    /// different clocks...).
    #[error("{}: {why}", path.display())]
    Inconsistent {
        /// The scenario folder.
        path: PathBuf,
        /// What disagrees.
        why: String,
    },
    /// A file whose contents would take more memory than the machine has
    /// available (see [`crate::memory`]).
    #[error("{}: reading {what} from it needs about {} of memory; {} is available", path.display(), crate::memory::gb(*need_bytes), crate::memory::gb(*available_bytes))]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// What it holds.
        what: String,
        /// Memory reading it would take, bytes.
        need_bytes: u64,
        /// Memory available, bytes.
        available_bytes: u64,
    },
    /// Data given to a writer that the readers would reject or could not
    /// give back unchanged (a NaN, an empty or duplicate beacon id, a beacon
    /// index out of range...). Nothing is written to `path` in that case.
    #[error("{} line {line}, column `{column}`: cannot write {why}", path.display())]
    Unwritable {
        /// The file that would have been written.
        path: PathBuf,
        /// The line the row would have had.
        line: u64,
        /// The column concerned.
        column: String,
        /// What is wrong with the value.
        why: String,
    },
}

fn parse_message(
    path: &std::path::Path,
    line: u64,
    column: Option<&str>,
    field_index: Option<usize>,
    value: &str,
    why: &str,
) -> String {
    let place = match (column, field_index) {
        (Some(c), _) => format!(", column `{c}`"),
        (None, Some(i)) => format!(", field {}", i + 1),
        (None, None) => String::new(),
    };
    if value.is_empty() {
        format!("{} line {line}{place}: {why}", path.display())
    } else {
        format!("{} line {line}{place}: `{value}` {why}", path.display())
    }
}

impl IoError {
    /// The line the error is on, when it has one (1-based, header = 1).
    pub fn line(&self) -> Option<u64> {
        match self {
            IoError::MissingColumn { .. } | IoError::DuplicateColumn { .. } => Some(1),
            IoError::FieldCount { line, .. }
            | IoError::Parse { line, .. }
            | IoError::NonFinite { line, .. }
            | IoError::DuplicateBeacon { line, .. }
            | IoError::Unwritable { line, .. } => Some(*line),
            IoError::Yaml { line, .. } => *line,
            IoError::MissingFile { .. } | IoError::Io { .. } | IoError::Empty { .. } | IoError::Inconsistent { .. } | IoError::TooLarge { .. } => None,
        }
    }

    /// The file the error is about.
    pub fn path(&self) -> &std::path::Path {
        match self {
            IoError::MissingFile { path, .. }
            | IoError::Io { path, .. }
            | IoError::Empty { path, .. }
            | IoError::MissingColumn { path, .. }
            | IoError::DuplicateColumn { path, .. }
            | IoError::FieldCount { path, .. }
            | IoError::Parse { path, .. }
            | IoError::NonFinite { path, .. }
            | IoError::DuplicateBeacon { path, .. }
            | IoError::Unwritable { path, .. }
            | IoError::Inconsistent { path, .. }
            | IoError::TooLarge { path, .. }
            | IoError::Yaml { path, .. } => path,
        }
    }
}
