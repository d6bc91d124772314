//! # beaconloc-io: scenario folders
//!
//! Reads and writes the scenario folder format version 1
//! (`dataset-format.md`, shared with the project) into and from [`beaconloc::Scenario`].
//!
//! - `beacons.csv` is required; every other file is optional and an absent
//!   one gives an empty series.
//! - Columns may come in any order; unknown columns are ignored (and listed
//!   in the [`LoadReport`]). Fields are trimmed; an empty optional field is
//!   `None`. A UTF-8 byte order mark at the start is accepted.
//! - Numbers must be finite: `nan`, `inf`, `1e999` are refused with
//!   [`IoError::NonFinite`]. Every error names the file, the line (1-based,
//!   the header is line 1, as a text editor shows it) and the column.
//! - Rows for beacons that are not in `beacons.csv` (in `rssi.csv`,
//!   `calibration.csv`, `fingerprints.csv`) are skipped and counted per file
//!   and per id in [`LoadReport::unknown_beacon_rows`].
//! - Laser sweeps (`scans.csv`, an addition to the format): one row per
//!   sweep, the ranges space-separated in one field; see [`read_scans`].
//! - Time order: in `rssi.csv`, `odom.csv`, `truth.csv` and `scans.csv`, out-of-order
//!   rows are accepted, sorted stably by time, and counted (a row is out of
//!   order when its `t` is earlier than that of some row above it) in
//!   [`LoadReport::out_of_order_rows`]. Negative times are fine.
//! - Writers print each number as the shortest text that parses back to the
//!   same `f64` ([`format_f64`]), so write-then-read gives back the same
//!   scenario, and write each file to `NAME.tmp` before renaming it over
//!   `NAME`, so a crash never leaves a half-written file.
//!
//! ```no_run
//! use std::path::Path;
//! let (scenario, report) = beaconloc_io::read_scenario(Path::new("scenarios/s1"))?;
//! eprintln!("{report}");
//! beaconloc_io::write_scenario(Path::new("/tmp/copy"), &scenario)?;
//! # Ok::<(), beaconloc_io::IoError>(())
//! ```
#![deny(missing_docs)]

mod error;
pub mod import;
mod map;
mod meta;
mod radiomap;
mod read;
mod report;
mod scans;
mod simconfig;
mod simmeta;
pub mod memory;
pub mod safe;
pub mod time;
mod write;

pub use error::IoError;
pub use map::{read_danis_occ, read_map, read_map_bytes, read_scenario_map, write_map, MAP_FILE, MAX_MAP_CELLS};
pub use radiomap::{read_radiomap, read_scenario_radiomap, write_radiomap, RADIOMAP_FILE};
pub use meta::{read_meta, write_meta, ScenarioMeta, META_FILE};
pub use read::{
    read_beacons, read_calibration, read_fingerprints, read_odom, read_poses, read_rssi, read_scenario, read_scenario_bytes, read_truth,
    MAX_PATH_LOSS_EXPONENT,
};
pub use report::LoadReport;
pub use scans::{read_scans, read_scenario_amcl_poses, write_scans, AMCL_POSES_FILE, SCANS_FILE};
pub use simconfig::{parse_sim_config, read_sim_config, SimFile};
pub use simmeta::{read_sim_meta, write_sim_meta, BeaconTruthMeta, KidnapMeta, RoomMeta, SimMeta};
pub use write::{format_f64, write_beacons, write_fingerprints, write_poses, write_scenario};
