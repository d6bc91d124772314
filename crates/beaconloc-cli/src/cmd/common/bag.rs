//! The flags that say where a bag's data is, and reading a bag as a
//! scenario (for `locate`, `convert` and `ros`).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::Args;

use beaconloc::{PoseEstimate, Scenario};
use beaconloc_bag::convert::{amcl_poses_from_bag, scenario_from_bag, Topics};
use beaconloc_bag::read::{is_bag, Bag};

/// Where a bag's data is: topics and the beacon map.
#[derive(Debug, Args, Clone)]
pub struct BagArgs {
    /// With a bag: topic of the beaconloc_msgs/LocationTag advertisements.
    #[arg(long, default_value = "/beacon_localization/location_tag")]
    pub rssi_topic: String,
    /// With a bag: topic of the nav_msgs/Odometry.
    #[arg(long, default_value = "/odom")]
    pub odom_topic: String,
    /// With a bag: topic of the ground truth (geometry_msgs/PoseStamped,
    /// PoseWithCovarianceStamped or nav_msgs/Odometry), when recorded.
    #[arg(long, default_value = "/ground_truth")]
    pub truth_topic: String,
    /// With a bag: topic of the beaconloc_msgs/BeaconMap, used when --beacons is not given.
    #[arg(long, default_value = "/beacon_localization/beacons")]
    pub beacons_topic: String,
    /// The beacons (a beacons.csv, or a scenario folder holding one); with a
    /// bag, instead of the bag's beacon map.
    #[arg(long)]
    pub beacons: Option<PathBuf>,
    /// With an MCAP bag: do not check its CRCs (to salvage a bag known to
    /// be damaged; lengths are still bounded).
    #[arg(long)]
    pub no_crc: bool,
}

impl BagArgs {
    /// The topics these flags name (the others at their defaults).
    pub fn topics(&self) -> Topics {
        Topics {
            rssi: self.rssi_topic.clone(),
            odom: self.odom_topic.clone(),
            truth: self.truth_topic.clone(),
            beacons: self.beacons_topic.clone(),
            ..Topics::default()
        }
    }
}

/// The scenario in a bag, with what was skipped printed to stderr.
pub fn read_bag(path: &Path, a: &BagArgs) -> Result<(Scenario, Option<Vec<u8>>)> {
    read_bag_with(path, a, &a.topics(), None).map(|(s, meta, _)| (s, meta))
}

/// [`read_bag`] with these topics, and the AMCL poses on `amcl_topic` when given.
pub fn read_bag_with(
    path: &Path,
    a: &BagArgs,
    topics: &Topics,
    amcl_topic: Option<&str>,
) -> Result<(Scenario, Option<Vec<u8>>, Vec<PoseEstimate>)> {
    let beacons = match &a.beacons {
        Some(p) => Some(beaconloc_io::read_beacons(p).with_context(|| format!("reading beacons {}", p.display()))?),
        None => None,
    };
    let opts = beaconloc_bag::read::ReadOptions { check_crc: !a.no_crc };
    let bag = Bag::open_with(path, opts).with_context(|| format!("reading bag {}", path.display()))?;
    eprintln!("{}: {} ({} messages)", path.display(), bag.format, bag.messages.len());
    let (s, mut report, meta) =
        scenario_from_bag(&bag, topics, beacons).with_context(|| format!("reading bag {}", path.display()))?;
    let amcl = match amcl_topic {
        Some(t) => amcl_poses_from_bag(&bag, t, &mut report).with_context(|| format!("reading bag {}", path.display()))?,
        None => Vec::new(),
    };
    eprint!("{report}");
    Ok((s, meta, amcl))
}

/// For `locate`: the scenario in `path` when it is a bag, `None` for a scenario folder.
pub fn load_if_bag(path: &Path, a: &BagArgs) -> Result<Option<Scenario>> {
    if !is_bag(path) {
        return Ok(None);
    }
    read_bag(path, a).map(|(s, _)| Some(s))
}

/// For `locate`: the default poses.csv, inside a scenario folder, beside a bag.
pub fn default_poses_path(input: &Path) -> PathBuf {
    if is_bag(input) {
        let stem = input.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "bag".into());
        input.with_file_name(format!("{stem}.poses.csv"))
    } else {
        input.join("poses.csv")
    }
}
