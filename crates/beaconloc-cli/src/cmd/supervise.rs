//! `beaconloc supervise`: runs the AMCL supervisor
//! ([`beaconloc::amcl::supervisor`]) offline over a laser localizer's poses and the
//! BLE particle filter's fixes, and writes the re-initializations it would
//! have published on `/initialpose`.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::Args;

use beaconloc::amcl::supervisor::{HeadingSource, Reinit, Supervisor, SupervisorConfig};
use beaconloc::PoseEstimate;
use beaconloc_io::format_f64;

use super::common::{self, usage};

/// `beaconloc supervise`.
#[derive(Debug, Args)]
pub struct SuperviseArgs {
    /// The laser localizer's poses (poses.csv format: t,x,y,theta,method,var_x,var_y,cov_xy), e.g. amcl_pose.
    #[arg(long, value_name = "POSES.csv")]
    pub amcl: PathBuf,
    /// The BLE fixes (poses.csv with covariance, as `beaconloc locate --method pf` writes).
    #[arg(long, value_name = "POSES.csv")]
    pub ble: PathBuf,
    /// Use only the rows of this method label in --amcl (needed when it holds several).
    #[arg(long)]
    pub amcl_method: Option<String>,
    /// Use only the rows of this method label in --ble, e.g. pf_ab (needed when it holds several).
    #[arg(long)]
    pub ble_method: Option<String>,
    /// Write the re-initializations here (t,x,y,theta,var_x,var_y,cov_xy,var_theta,distance,disagreed_s,...).
    #[arg(long, value_name = "initialpose.csv")]
    pub out: Option<PathBuf>,
    #[command(flatten)]
    pub force: crate::cmd::common::ForceArg,
    /// Mahalanobis gate over (x, y), with both covariances summed (3: chi-square 2 dof, 98.9 %).
    #[arg(long, default_value_t = 3.0)]
    pub gate: f64,
    /// Seconds of continuous disagreement before a re-initialization.
    #[arg(long, default_value_t = 3.0)]
    pub hold: f64,
    /// Seconds after a re-initialization during which no other is made.
    #[arg(long, default_value_t = 10.0)]
    pub cooldown: f64,
    /// BLE fixes whose largest position std exceeds this are ignored, m.
    #[arg(long, default_value_t = 2.0)]
    pub max_ble_sigma: f64,
    /// A BLE fix and the last laser pose further apart in time are not compared, s (inf: never stale).
    #[arg(long, default_value_t = 1.0)]
    pub max_age: f64,
    /// Added in quadrature to the BLE fix's position std, m (a particle cloud is tighter than its error).
    #[arg(long, default_value_t = 1.0)]
    pub ble_sigma_floor: f64,
    /// Yaw variance of /initialpose (AMCL's heading kept), rad^2 [default: pi^2/3, a uniform heading].
    #[arg(long)]
    pub yaw_variance: Option<f64>,
    /// Scenario folder whose truth.csv scores each re-initialization (error of the BLE fix and of the replaced laser pose).
    #[arg(long, value_name = "SCENARIO")]
    pub truth: Option<PathBuf>,
}

/// The rows of one method: `wanted`, or the only one in the file.
fn one_method(path: &Path, rows: Vec<PoseEstimate>, wanted: Option<&str>, flag: &str) -> Result<(String, Vec<PoseEstimate>)> {
    let mut labels: Vec<&str> = Vec::new();
    for r in &rows {
        if !labels.contains(&r.method.as_str()) {
            labels.push(&r.method);
        }
    }
    let label = match (wanted, labels.as_slice()) {
        (Some(w), _) if labels.contains(&w) => w.to_string(),
        (Some(w), _) => return Err(usage(format!("{flag} {w}: {} has no such method (it has: {})", path.display(), labels.join(", ")))),
        (None, [one]) => one.to_string(),
        (None, []) => return Err(usage(format!("{}: no poses", path.display()))),
        (None, _) => return Err(usage(format!("{} holds several methods ({}): choose one with {flag}", path.display(), labels.join(", ")))),
    };
    let rows: Vec<PoseEstimate> = rows.into_iter().filter(|r| r.method == label).collect();
    if rows.iter().all(|r| r.covariance.is_none()) {
        return Err(usage(format!("{}: method {label} has no covariance (var_x, var_y, cov_xy), which the gate needs", path.display())));
    }
    Ok((label, rows))
}

/// Runs `beaconloc supervise`.
pub fn run(a: SuperviseArgs) -> Result<()> {
    let config = SupervisorConfig {
        gate: a.gate,
        hold_s: a.hold,
        cooldown_s: a.cooldown,
        max_ble_sigma_m: a.max_ble_sigma,
        max_age_s: a.max_age,
        ble_sigma_floor_m: a.ble_sigma_floor,
        yaw_variance_rad2: a.yaw_variance.unwrap_or(SupervisorConfig::default().yaw_variance_rad2),
        ..SupervisorConfig::default()
    };
    let mut sup = Supervisor::new(config).map_err(|e| usage(e.to_string()))?;
    if let Some(out) = &a.out {
        let inputs: Vec<&std::path::Path> = [Some(a.amcl.as_path()), Some(a.ble.as_path()), a.truth.as_deref()].into_iter().flatten().collect();
        crate::cmd::common::check_out_file(out, &inputs, a.force.force)?;
    }
    let truth = match &a.truth {
        Some(dir) => {
            let s = common::load(dir)?;
            if s.truth.is_empty() {
                return Err(usage(format!("--truth {}: truth.csv is missing or empty", dir.display())));
            }
            Some(s.truth)
        }
        None => None,
    };
    let amcl = beaconloc_io::read_poses(&a.amcl).with_context(|| format!("reading --amcl {}", a.amcl.display()))?;
    let ble = beaconloc_io::read_poses(&a.ble).with_context(|| format!("reading --ble {}", a.ble.display()))?;
    let (amcl_label, amcl) = one_method(&a.amcl, amcl, a.amcl_method.as_deref(), "--amcl-method")?;
    let (ble_label, ble) = one_method(&a.ble, ble, a.ble_method.as_deref(), "--ble-method")?;

    // Merged by time, each file's own order kept (so a row earlier than its
    // predecessor reaches the supervisor and is counted, not hidden by a
    // sort); at equal times the laser pose first, as it would be stored
    // before the fix that is compared with it.
    let mut reinits: Vec<Reinit> = Vec::new();
    let (mut i, mut j) = (0, 0);
    while i < amcl.len() || j < ble.len() {
        if j >= ble.len() || (i < amcl.len() && amcl[i].t_s <= ble[j].t_s) {
            sup.push_amcl_estimate(&amcl[i]);
            i += 1;
        } else {
            reinits.extend(sup.push_ble_estimate(&ble[j]));
            j += 1;
        }
    }

    if let Some(out) = &a.out {
        write_reinits(out, &reinits).with_context(|| format!("writing {}", out.display()))?;
    }
    let st = sup.stats();
    let sk = &st.skipped;
    println!(
        "supervisor: gate {} (Mahalanobis, x-y), hold {} s, cooldown {} s; {} {amcl_label} poses from {}, {} {ble_label} fixes from {}",
        a.gate,
        a.hold,
        a.cooldown,
        st.amcl_poses,
        a.amcl.display(),
        st.ble_fixes,
        a.ble.display()
    );
    println!(
        "{} comparisons, {} above the gate, {} disagreement episodes, {} re-initializations",
        st.comparisons, st.disagreeing, st.episodes, st.reinits
    );
    println!(
        "skipped: {} non-finite, {} time backwards, {} singular covariance, {} stale, {} BLE too uncertain, {} without covariance, {} before the first laser pose",
        sk.non_finite, sk.time_backwards, sk.singular_covariance, sk.stale, sk.ble_too_uncertain, sk.no_covariance, sk.no_amcl_yet
    );
    let mut correct = 0;
    for r in &reinits {
        let mut line = format!(
            "re-init at t = {:.3} s: ({:.3}, {:.3}) theta {:.3} ({}), sigma {:.3} m, distance {:.2}, disagreed {:.2} s, replaced laser pose ({:.3}, {:.3})",
            r.t_s,
            r.pose.x,
            r.pose.y,
            r.pose.theta,
            heading_label(r.heading_source),
            r.cov.eigenvalues().0.sqrt(),
            r.distance,
            r.disagreed_s,
            r.amcl_position.x,
            r.amcl_position.y
        );
        if let Some(truth) = &truth {
            match (beaconloc::pipeline::metrics::truth_at(truth, r.t_s), beaconloc::pipeline::metrics::truth_at(truth, r.amcl_t_s)) {
                (Some(tb), Some(ta)) => {
                    let (eb, ea) = (tb.distance(&r.pose.position()), ta.distance(&r.amcl_position));
                    // Correct: the re-initialization moves the belief closer to the truth.
                    let ok = eb < ea;
                    correct += usize::from(ok);
                    line += &format!("; truth: BLE fix error {eb:.3} m, laser pose error {ea:.3} m: {}", if ok { "correct" } else { "WRONG" });
                }
                _ => line += "; truth: none at this time",
            }
        }
        println!("{line}");
    }
    if truth.is_some() {
        println!("{correct} of {} re-initializations correct (BLE fix closer to the truth than the laser pose it replaced)", reinits.len());
    }
    if let Some(out) = &a.out {
        println!("wrote {}: {} rows", out.display(), reinits.len());
    }
    Ok(())
}

fn heading_label(h: HeadingSource) -> &'static str {
    match h {
        HeadingSource::Amcl => "amcl",
        HeadingSource::Ble => "ble",
        HeadingSource::Unknown => "unknown",
    }
}

/// initialpose.csv: one row per re-initialization (numbers only and a
/// fixed label, so nothing needs CSV quoting).
fn write_reinits(path: &Path, reinits: &[Reinit]) -> Result<()> {
    use std::io::Write as _;
    let mut w = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(w, "t,x,y,theta,var_x,var_y,cov_xy,var_theta,distance,disagreed_s,heading_from")?;
    for r in reinits {
        let nums = [r.t_s, r.pose.x, r.pose.y, r.pose.theta, r.cov.xx, r.cov.yy, r.cov.xy, r.var_theta_rad2, r.distance, r.disagreed_s];
        let row: Vec<String> = nums.iter().map(|v| format_f64(*v)).collect();
        writeln!(w, "{},{}", row.join(","), heading_label(r.heading_source))?;
    }
    w.flush()?;
    Ok(())
}
