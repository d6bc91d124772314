//! `beaconloc convert` (bags to scenario folders and back) and the hook
//! that lets `beaconloc locate` read a bag directly.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use clap::Args;

use beaconloc::{PoseEstimate, Scenario};
use beaconloc_bag::convert::{amcl_poses_from_bag, scenario_from_bag, write_scenario_mcap_with, Topics};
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
}

impl BagArgs {
    fn topics(&self) -> Topics {
        Topics {
            rssi: self.rssi_topic.clone(),
            odom: self.odom_topic.clone(),
            truth: self.truth_topic.clone(),
            beacons: self.beacons_topic.clone(),
            ..Topics::default()
        }
    }
}

/// `beaconloc convert SRC DST`.
#[derive(Debug, Args)]
pub struct ConvertArgs {
    /// A bag (MCAP file, rosbag2 folder, ROS 1 .bag) or a scenario folder.
    pub src: PathBuf,
    /// A scenario folder (from a bag) or an .mcap file (from a scenario folder).
    pub dst: PathBuf,
    #[command(flatten)]
    pub bag: BagArgs,
    /// Topic of the sensor_msgs/LaserScan sweeps: bag to scans.csv (the
    /// laser's mount from /tf_static), scans.csv to bag.
    #[arg(long, default_value = "/scan")]
    pub scan_topic: String,
    /// Topic of a laser localizer's geometry_msgs/PoseWithCovarianceStamped
    /// (nav2 AMCL's amcl_pose): bag to amcl_poses.csv (poses.csv columns,
    /// method `amcl`), amcl_poses.csv to bag.
    #[arg(long, default_value = "/amcl_pose")]
    pub amcl_topic: String,
}

impl ConvertArgs {
    fn topics(&self) -> Topics {
        Topics { scan: self.scan_topic.clone(), amcl: self.amcl_topic.clone(), ..self.bag.topics() }
    }
}

/// The scenario in a bag, with what was skipped printed to stderr.
pub fn read_bag(path: &Path, a: &BagArgs) -> Result<(Scenario, Option<Vec<u8>>)> {
    read_bag_with(path, a, &a.topics(), None).map(|(s, meta, _)| (s, meta))
}

/// [`read_bag`] with these topics, and the AMCL poses on `amcl_topic` when given.
fn read_bag_with(
    path: &Path,
    a: &BagArgs,
    topics: &Topics,
    amcl_topic: Option<&str>,
) -> Result<(Scenario, Option<Vec<u8>>, Vec<PoseEstimate>)> {
    let beacons = match &a.beacons {
        Some(p) => Some(beaconloc_io::read_beacons(p).with_context(|| format!("reading beacons {}", p.display()))?),
        None => None,
    };
    let bag = Bag::open(path).with_context(|| format!("reading bag {}", path.display()))?;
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

pub fn run(a: ConvertArgs) -> Result<()> {
    if is_bag(&a.src) {
        if a.dst.join("beacons.csv").exists() {
            bail!("{} already holds a scenario (beacons.csv); choose an empty folder", a.dst.display());
        }
        let (s, meta, amcl) = read_bag_with(&a.src, &a.bag, &a.topics(), Some(&a.amcl_topic))?;
        beaconloc_io::write_scenario(&a.dst, &s).with_context(|| format!("writing scenario {}", a.dst.display()))?;
        if !amcl.is_empty() {
            let p = a.dst.join(beaconloc_io::AMCL_POSES_FILE);
            beaconloc_io::write_poses(&p, &amcl).with_context(|| format!("writing {}", p.display()))?;
        }
        if let Some(meta) = meta {
            let p = a.dst.join(beaconloc_io::META_FILE);
            std::fs::write(&p, meta).with_context(|| format!("writing {}", p.display()))?;
        }
        eprintln!(
            "wrote {}: {} beacons, {} RSSI, {} odometry, {} truth rows, {} laser sweeps, {} AMCL poses",
            a.dst.display(),
            s.beacons.len(),
            s.rssi.len(),
            s.odom.len(),
            s.truth.len(),
            s.scans.len(),
            amcl.len()
        );
        return Ok(());
    }
    if !a.src.join("beacons.csv").exists() {
        bail!("{} is neither a bag nor a scenario folder (no beacons.csv)", a.src.display());
    }
    if a.dst.extension().is_none_or(|e| e != "mcap") {
        return Err(anyhow::Error::new(crate::config::UsageError(format!(
            "{}: a scenario converts to an MCAP bag; name the output *.mcap",
            a.dst.display()
        ))));
    }
    let (s, report) = beaconloc_io::read_scenario(&a.src).with_context(|| format!("reading scenario {}", a.src.display()))?;
    let text = report.to_string();
    if !text.trim().is_empty() {
        eprintln!("{}", text.trim_end());
    }
    // Files without a ROS message travel as attachments, verbatim.
    let mut extra = Vec::new();
    for name in ["calibration.csv", "fingerprints.csv", beaconloc_io::META_FILE] {
        let p = a.src.join(name);
        if p.exists() {
            extra.push((name.to_string(), std::fs::read(&p).with_context(|| format!("reading {}", p.display()))?));
        }
    }
    let amcl = beaconloc_io::read_scenario_amcl_poses(&a.src)
        .with_context(|| format!("reading {}", a.src.join(beaconloc_io::AMCL_POSES_FILE).display()))?
        .unwrap_or_default();
    write_scenario_mcap_with(&a.dst, &s, &a.topics(), &extra, &amcl).with_context(|| format!("writing {}", a.dst.display()))?;
    eprintln!(
        "wrote {}: {} advertisements, {} odometry, {} truth, {} laser sweeps, {} AMCL pose messages, attachments: {}",
        a.dst.display(),
        s.rssi.len(),
        s.odom.len(),
        s.truth.len(),
        s.scans.len(),
        amcl.len(),
        extra.iter().map(|(n, _)| n.as_str()).collect::<Vec<_>>().join(", ")
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    /// clap's own consistency checks (duplicate flags among flattened
    /// groups, e.g. `--beacons` in `ros` and in the bag flags, would fail).
    #[test]
    fn command_line_definition_is_consistent() {
        use clap::CommandFactory;
        crate::config::Cli::command().debug_assert();
    }
}
