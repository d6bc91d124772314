//! Scenario folders (../shared/dataset-format.md): read and write.
#![deny(missing_docs)]
