//! `beaconloc radiomap`: learn a radio map (`build`) from a survey or from
//! a recording with poses, and draw it (`plot`).

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use clap::{Args, Subcommand};

use beaconloc::pipeline::radio::describe;
use beaconloc::radiomap::survey::{self, SurveyPoint, TrustedPose};
use beaconloc::radiomap::{MapConfig, RssiMap};
use beaconloc::{PoseEstimate, Scenario};
use beaconloc_experiments::heatmap::{write_heatmaps, Overlay};

use super::common::{self, usage, Tuning};

#[derive(Debug, Args)]
pub struct RadioMapArgs {
    #[command(subcommand)]
    pub command: RadioMapCommand,
}

#[derive(Debug, Subcommand)]
pub enum RadioMapCommand {
    /// Learn a radio map (expected RSSI, spread and P(heard) per beacon on a
    /// grid) from the scenario's survey, its truth, or a localizer's
    /// confident poses, and write it as radiomap.csv.
    Build(Box<BuildArgs>),
    /// Draw a radio map as one PNG per beacon (expected RSSI, spread,
    /// P(heard)).
    Plot(PlotArgs),
}

#[derive(Debug, Args)]
pub struct BuildArgs {
    /// Scenario folder.
    pub scenario: PathBuf,
    /// What to learn from: `survey` (fingerprints.csv), `truth` (rssi.csv
    /// at the truth.csv poses), `amcl` (rssi.csv at the amcl_poses.csv
    /// poses whose position std is at most --max-std), a poses CSV
    /// (`t,x,y,theta,method[,var_x,var_y,cov_xy]`, e.g. from `mcl --ble`,
    /// gated the same way), or `auto`: the survey if there is one, else
    /// amcl_poses.csv.
    #[arg(long, value_name = "auto|survey|truth|amcl|POSES.csv", default_value = "auto")]
    pub from: String,
    /// With a poses file of several methods: the one to learn from.
    #[arg(long, value_name = "LABEL")]
    pub method: Option<String>,
    /// Largest position standard deviation of a pose to learn from, m (the
    /// larger axis of its covariance).
    #[arg(long, default_value_t = 0.15)]
    pub max_std: f64,
    /// The radio map to write [default: SCENARIO/radiomap.csv].
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// Also write the learned survey points as fingerprints rows
    /// (`x,y,beacon,rssi`), e.g. to inspect a self-survey.
    #[arg(long, value_name = "FILE")]
    pub survey_out: Option<PathBuf>,
    #[command(flatten)]
    pub force: common::ForceArg,
    #[command(flatten)]
    pub tuning: Tuning,
}

#[derive(Debug, Args)]
pub struct PlotArgs {
    /// Scenario folder (its beacons, walls and survey are drawn).
    pub scenario: PathBuf,
    /// The radio map [default: SCENARIO/radiomap.csv].
    #[arg(long, value_name = "FILE")]
    pub map: Option<PathBuf>,
    /// Folder for the PNGs [default: SCENARIO/radiomap-plots].
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    #[command(flatten)]
    pub force: common::ForceArg,
}

/// Runs `beaconloc radiomap`.
pub fn run(a: RadioMapArgs) -> Result<()> {
    match a.command {
        RadioMapCommand::Build(b) => build(*b),
        RadioMapCommand::Plot(p) => plot(p),
    }
}

/// Positions from `poses` whose position std is at most `max_std`.
fn gated(poses: &[PoseEstimate], max_std: f64, what: &str) -> Result<(Vec<TrustedPose>, usize)> {
    let mut out = Vec::new();
    let mut without = 0;
    for p in poses {
        let Some(c) = p.covariance else {
            without += 1;
            continue;
        };
        // Larger eigenvalue of the 2 x 2 covariance.
        let (a, b, h) = (c.xx, c.yy, c.xy);
        let big = 0.5 * (a + b) + (0.25 * (a - b) * (a - b) + h * h).sqrt();
        if big.is_finite() && big.max(0.0).sqrt() <= max_std {
            out.push(TrustedPose { t_s: p.t_s, at: beaconloc::Point2::new(p.x_m, p.y_m) });
        }
    }
    if without == poses.len() && !poses.is_empty() {
        bail!("{what}: no pose has a covariance (var_x, var_y) to gate on; use --from truth, or poses with a covariance");
    }
    Ok((out, poses.len()))
}

/// The survey points `--from` asks for, and a description for stderr.
fn survey_points(a: &BuildArgs, s: &Scenario) -> Result<(Vec<SurveyPoint>, String)> {
    let nb = s.beacons.len();
    let recording = |poses: Vec<TrustedPose>| survey::from_recording(&s.rssi, &poses, nb, 1.0, 0.75);
    let from = match a.from.as_str() {
        "auto" if !s.fingerprints.is_empty() => "survey",
        "auto" if a.scenario.join(beaconloc_io::AMCL_POSES_FILE).is_file() => "amcl",
        "auto" => bail!("{}: no fingerprints.csv and no amcl_poses.csv to learn from; use --from truth or a poses file", a.scenario.display()),
        other => other,
    };
    Ok(match from {
        "survey" => {
            if s.fingerprints.is_empty() {
                bail!("{}: fingerprints.csv is missing or empty", a.scenario.display());
            }
            let (pts, skipped) = survey::from_fingerprints(&s.fingerprints, nb);
            let n = pts.len();
            (pts, format!("survey: {n} points from fingerprints.csv{}", if skipped > 0 { format!(" ({skipped} rows skipped)") } else { String::new() }))
        }
        "truth" => {
            if s.truth.is_empty() {
                bail!("{}: truth.csv is missing or empty", a.scenario.display());
            }
            let poses = s.truth.iter().map(|t| TrustedPose { t_s: t.t_s, at: beaconloc::Point2::new(t.x_m, t.y_m) }).collect();
            let pts = recording(poses);
            let n = pts.len();
            (pts, format!("truth.csv: {n} one-second windows"))
        }
        other => {
            let path = if other == "amcl" { a.scenario.join(beaconloc_io::AMCL_POSES_FILE) } else { PathBuf::from(other) };
            let mut poses = beaconloc_io::read_poses(&path).with_context(|| format!("reading {}", path.display()))?;
            let mut labels: Vec<String> = poses.iter().map(|p| p.method.clone()).collect();
            labels.sort();
            labels.dedup();
            match (&a.method, labels.len()) {
                (Some(m), _) if !labels.contains(m) => bail!("--method {m}: not in {} (it has: {})", path.display(), labels.join(", ")),
                (Some(m), _) => poses.retain(|p| &p.method == m),
                (None, n) if n > 1 => return Err(usage(format!("{} holds several methods ({}): choose one with --method", path.display(), labels.join(", ")))),
                _ => {}
            }
            let (trusted, total) = gated(&poses, a.max_std, &path.display().to_string())?;
            let n_trusted = trusted.len();
            let pts = recording(trusted);
            let n = pts.len();
            (pts, format!("{}: {n_trusted} of {total} poses with position std <= {} m, {n} one-second windows", path.display(), a.max_std))
        }
    })
}

fn build(a: BuildArgs) -> Result<()> {
    if !(a.max_std > 0.0 && a.max_std.is_finite()) {
        return Err(usage(format!("--max-std {}: must be a positive number of metres", a.max_std)));
    }
    let s = common::load(&a.scenario)?;
    let out = a.out.clone().unwrap_or_else(|| a.scenario.join(beaconloc_io::RADIOMAP_FILE));
    common::check_out_file(&out, &[&a.scenario], a.force.force)?;
    if let Some(so) = &a.survey_out {
        common::check_out_file(so, &[&a.scenario], a.force.force)?;
    }
    let models = common::models_for(&s, a.tuning.models()?);
    let (points, what) = survey_points(&a, &s)?;
    eprintln!("learning from {what}");
    if points.len() < 2 {
        bail!("only {} surveyed points: a radio map needs more (drive more, or raise --max-std)", points.len());
    }
    let t0 = std::time::Instant::now();
    let map = RssiMap::fit(&s.beacons, &models, &points, &MapConfig::default()).context("fitting the radio map")?;
    eprintln!("fitted {} in {:.1} s: {} x {} cells", describe(&map), t0.elapsed().as_secs_f64(), map.width, map.height);
    for (b, f) in s.beacons.iter().zip(&map.fits) {
        match f.hyper {
            Some(h) => eprintln!(
                "beacon {}: prior {:.1} dBm at 1 m, n = {:.2}; {} points heard it; GP {} length {} m, signal {:.1} dB, noise {:.1} dB",
                b.id, f.prior.rssi_at_1m_dbm, f.prior.path_loss_exponent, f.points_heard, h.kernel.name(), h.length_m, h.signal_db, h.noise_db
            ),
            None => eprintln!("beacon {}: prior only ({} points heard it)", b.id, f.points_heard),
        }
    }
    beaconloc_io::write_radiomap(&out, &map, &s.beacons).with_context(|| format!("writing {}", out.display()))?;
    eprintln!("wrote {}", out.display());
    if let Some(so) = &a.survey_out {
        beaconloc_io::write_fingerprints(so, &s.beacons, &survey::to_fingerprints(&points)).with_context(|| format!("writing {}", so.display()))?;
        eprintln!("wrote {}", so.display());
    }
    Ok(())
}

fn plot(a: PlotArgs) -> Result<()> {
    let s = common::load(&a.scenario)?;
    let path = a.map.clone().unwrap_or_else(|| a.scenario.join(beaconloc_io::RADIOMAP_FILE));
    let (map, _) = beaconloc_io::read_radiomap(&path, &s.beacons).with_context(|| format!("reading {}", path.display()))?;
    let walls: Vec<(beaconloc::Point2, beaconloc::Point2)> = match beaconloc_io::read_sim_meta(&a.scenario)? {
        Some(meta) => meta.walls.iter().map(|w| (beaconloc::Point2::new(w[0], w[1]), beaconloc::Point2::new(w[2], w[3]))).collect(),
        None => Vec::new(),
    };
    let (pts, _) = survey::from_fingerprints(&s.fingerprints, s.beacons.len());
    let survey: Vec<beaconloc::Point2> = pts.iter().map(|p| p.at).collect();
    let dir = a.out.clone().unwrap_or_else(|| a.scenario.join("radiomap-plots"));
    common::check_out_dir(&dir, &[&a.scenario], a.force.force)?;
    let files = write_heatmaps(&map, &Overlay { beacons: &s.beacons, walls: &walls, survey: &survey }, &dir).with_context(|| format!("drawing into {}", dir.display()))?;
    eprintln!("wrote {} heat maps under {}", files.len(), dir.display());
    Ok(())
}
