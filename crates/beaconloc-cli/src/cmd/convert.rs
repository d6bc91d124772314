//! `beaconloc convert`: bags to scenario folders and back.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use clap::Args;

use beaconloc_bag::convert::{write_scenario_mcap_with, Topics};
use beaconloc_bag::read::is_bag;

use super::common::{read_bag_with, usage, BagArgs};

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
    #[command(flatten)]
    pub force: crate::cmd::common::ForceArg,
}

impl ConvertArgs {
    fn topics(&self) -> Topics {
        Topics { scan: self.scan_topic.clone(), amcl: self.amcl_topic.clone(), ..self.bag.topics() }
    }
}

/// Runs `beaconloc convert`.
pub fn run(a: ConvertArgs) -> Result<()> {
    if is_bag(&a.src) {
        crate::cmd::common::check_out_dir(&a.dst, &[&a.src], a.force.force)?;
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
        return Err(usage(format!("{}: a scenario converts to an MCAP bag; name the output *.mcap", a.dst.display())));
    }
    crate::cmd::common::check_out_file(&a.dst, &[&a.src], a.force.force)?;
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
