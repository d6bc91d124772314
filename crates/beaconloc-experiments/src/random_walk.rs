//! The random walk without odometry, swept: how the particle filter's
//! default [`beaconloc::pipeline::RANDOM_WALK_SIGMA_M`] was chosen. The
//! presets with a survey, their odometry removed (as a receiver carried by
//! a person, or a robot without wheel encoders), driven at robot to
//! walking speeds; `locate`'s default filter with `auto`'s model, one
//! random-walk sigma at a time.

use beaconloc::pipeline::{self, choose_model, metrics, Method};
use beaconloc::sim;
use beaconloc::FilterSpec;

use crate::{setup, Result};

/// Random-walk sigmas swept, m per sqrt(s).
pub const WALKS: [f64; 7] = [0.3, 0.5, 0.7, 0.8, 1.0, 1.2, 1.5];
/// Speeds driven, m/s.
pub const SPEEDS: [f64; 4] = [0.3, 0.6, 1.0, 1.4];

/// One simulated run scored at every sigma.
#[derive(Debug, Clone, PartialEq)]
pub struct WalkRun {
    /// The preset.
    pub preset: String,
    /// The route's speed, m/s.
    pub speed_mps: f64,
    /// The simulation's and filter's seed.
    pub seed: u64,
    /// Mean error per sigma of the sweep, m.
    pub mean_m: Vec<f64>,
}

/// The sweep's size.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WalkSizes<'a> {
    /// The presets.
    pub presets: &'a [&'a str],
    /// The speeds.
    pub speeds: &'a [f64],
    /// The sigmas.
    pub walks: &'a [f64],
    /// Seeds `seed..seed + n_seeds`.
    pub n_seeds: u64,
}

/// Runs the sweep from `seed`.
pub fn compute(seed: u64, z: WalkSizes) -> Result<Vec<WalkRun>> {
    let mut jobs = Vec::new();
    for &p in z.presets {
        for &v in z.speeds {
            for k in 0..z.n_seeds {
                jobs.push((p, v, seed + k));
            }
        }
    }
    crate::par_map(&jobs, |&(p, v, s)| {
        let mut cfg = sim::preset(p)?;
        cfg.route.speed_mps = v;
        let (mut scenario, _) = sim::simulate(&cfg, &setup::odometry_noise()?, &mut beaconloc::seeded_rng(s))?;
        scenario.odom.clear();
        let models = crate::radiomap::models_of(&scenario);
        let mut lc = setup::locate_config(FilterSpec::default(), s)?;
        lc.pf.radio_map = choose_model(&scenario, &models, &lc)?.map;
        let mut mean_m = Vec::with_capacity(z.walks.len());
        for &w in z.walks {
            let mut c = lc.clone();
            c.pf.random_walk_sigma_m = w;
            let (poses, _) = pipeline::locate(&scenario, Method::ParticleFilter, &models, &c, &mut ())?;
            let eval = metrics::evaluate(&scenario.truth, &poses);
            mean_m.push(eval.values().next().and_then(|e| e.stats).map_or(f64::NAN, |st| st.mean_m));
        }
        Ok(WalkRun { preset: p.to_string(), speed_mps: v, seed: s, mean_m })
    })
}

/// The section of report.md (`walks` are the sigmas of `runs`), and its
/// CSV `random_walk.csv` in `dir`.
pub fn write(runs: &[WalkRun], walks: &[f64], md: &mut String, dir: &std::path::Path) -> Result<std::path::PathBuf> {
    use crate::report::{md_table, num, Csv};
    use std::fmt::Write as _;
    let mut speeds: Vec<f64> = runs.iter().map(|r| r.speed_mps).collect();
    speeds.sort_by(f64::total_cmp);
    speeds.dedup();
    let _ = writeln!(
        md,
        "\n## The random walk without odometry\n\nThe presets' drives with their odometry removed, at {} m/s, {} run(s) in all; `locate`'s default filter and `auto`'s model, with each random-walk sigma (m per sqrt(s)). Mean error in m per speed, then over all runs, then the mean over runs of each sigma's error divided by that run's best. The default is {} m per sqrt(s).\n",
        speeds.iter().map(|v| v.to_string()).collect::<Vec<_>>().join(", "),
        runs.len(),
        beaconloc::pipeline::RANDOM_WALK_SIGMA_M
    );
    let n = walks.len();
    let mean_over = |sel: &[&WalkRun], k: usize| sel.iter().map(|r| r.mean_m[k]).sum::<f64>() / sel.len().max(1) as f64;
    let mut rows = Vec::new();
    for &v in &speeds {
        let sel: Vec<&WalkRun> = runs.iter().filter(|r| r.speed_mps == v).collect();
        let mut row = vec![format!("{v} m/s")];
        row.extend((0..n).map(|k| format!("{:.3}", mean_over(&sel, k))));
        rows.push(row);
    }
    let all: Vec<&WalkRun> = runs.iter().collect();
    let mut row = vec!["all".to_string()];
    row.extend((0..n).map(|k| format!("{:.3}", mean_over(&all, k))));
    rows.push(row);
    let mut ratio = vec!["ratio to best".to_string()];
    ratio.extend((0..n).map(|k| {
        let r = runs.iter().map(|r| r.mean_m[k] / r.mean_m.iter().copied().fold(f64::INFINITY, f64::min)).sum::<f64>() / runs.len().max(1) as f64;
        format!("{r:.3}")
    }));
    rows.push(ratio);
    let head: Vec<String> = std::iter::once("speed".to_string()).chain(walks.iter().map(|w| format!("walk {w}"))).collect();
    let head: Vec<&str> = head.iter().map(String::as_str).collect();
    md.push_str(&md_table(&head, &rows));
    let mut csv_head = vec!["preset".to_string(), "speed_mps".into(), "seed".into()];
    csv_head.extend(walks.iter().map(|w| format!("walk_{w}_m")));
    let csv_head: Vec<&str> = csv_head.iter().map(String::as_str).collect();
    let mut csv = Csv::new(&csv_head);
    for r in runs {
        let mut row = vec![r.preset.clone(), num(r.speed_mps), r.seed.to_string()];
        row.extend(r.mean_m.iter().map(|x| num(*x)));
        csv.row(row);
    }
    csv.write(&dir.join("random_walk.csv"))
}
