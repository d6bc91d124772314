//! Self-survey against manual survey: the kidnap-twins building's radio map
//! learned from one laser-localized drive (no truth, no one walking a grid:
//! [`crate::kidnapped::learn_map`]) beside the map fitted on the preset's
//! manual survey (a 0.5 m grid, ten advertisements per beacon and point,
//! `fingerprints.csv`), both run by the same BLE particle filter (the
//! kidnapped experiment's `ble-pf-radiomap`) on drives neither was learned
//! from, with path loss through the walls and k-NN on the manual survey as
//! references.
//!
//! Two numbers per map: the tracking error from a known start, and the
//! time to localize from nothing (uniform over free space), the part the
//! kidnapped robot needs.

use std::sync::Arc;

use beaconloc::pipeline::{self, Method};
use beaconloc::radiomap::{survey, MapConfig, RssiMap};

use crate::kidnap_trials::normal_drive;
use crate::kidnapped::{run_method, MethodKey, Prepared, Start, MIN_HOLD_S, RECOVERED_M};
use crate::recovery::errors_against;
use crate::Result;

/// Drive seeds are `seed + SEED_OFFSET + k` (never a survey's or a trial's).
pub const SEED_OFFSET: u64 = 700;
/// Seconds each drive lasts at least.
pub const DRIVE_S: f64 = 300.0;

/// One drive scored on both maps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurveyRow {
    /// The drive's simulation seed.
    pub seed: u64,
    /// Mean tracking error from the known start, m: BLE PF on path loss
    /// through the walls, on the manual-survey map, on the self-surveyed
    /// map; kNN3 on the manual survey.
    pub tracking_m: [f64; 4],
    /// Seconds to localize from nothing (the first time the error stays
    /// below [`RECOVERED_M`] for [`MIN_HOLD_S`], [`first_hold`]): manual
    /// map, self-surveyed map (`None`: never).
    pub global_s: [Option<f64>; 2],
}

/// What the section found.
#[derive(Debug, Clone, PartialEq)]
pub struct SurveyComparison {
    /// Survey points behind each map: manual, self.
    pub points: [usize; 2],
    /// One row per drive.
    pub rows: Vec<SurveyRow>,
}

/// The time of the first estimate from which the error stays below
/// `threshold_m` for at least `hold_s` (`None`: never). Unlike
/// [`crate::recovery::recovery`] it asks when the filter first found the
/// robot, not when it last lost it: a BLE filter alone strays above 0.5 m
/// now and then all drive long.
pub fn first_hold(errors: &[(f64, f64)], threshold_m: f64, hold_s: f64) -> Option<f64> {
    let mut start: Option<f64> = None;
    for &(t, e) in errors {
        if e < threshold_m {
            let t0 = *start.get_or_insert(t);
            if t - t0 >= hold_s {
                return Some(t0);
            }
        } else {
            start = None;
        }
    }
    None
}

fn mean(errors: &[(f64, f64)]) -> f64 {
    errors.iter().map(|e| e.1).sum::<f64>() / errors.len().max(1) as f64
}

/// The section's numbers: `n` drives from `seed`; `learned` is the
/// self-surveyed map and how many survey points it came from.
pub fn compute(seed: u64, n: u64, learned: (&Arc<RssiMap>, usize)) -> Result<SurveyComparison> {
    let seeds: Vec<u64> = (0..n).map(|k| seed + SEED_OFFSET + k).collect();
    let trials = crate::par_map(&seeds, |&s| normal_drive(s, DRIVE_S))?;
    let first = trials.first().ok_or_else(|| crate::Error::NotEnoughData("no drive for the survey comparison".into()))?;
    // The manual survey is the same in every drive of the building (one
    // shadowing field, the preset's grid); fit it once, on the first.
    let s0 = &first.scenario;
    let (points, _) = survey::from_fingerprints(&s0.fingerprints, s0.beacons.len());
    let manual = Arc::new(RssiMap::fit(&s0.beacons, Prepared::new(first, None)?.models(), &points, &MapConfig::default())?);
    let n_manual = points.len();
    let rows = crate::par_map(&trials, |trial| {
        let s = trial.seed;
        let walls = Prepared::new(trial, None)?;
        let by_manual = walls.with_radio_map(Some(manual.clone()));
        let by_self = walls.with_radio_map(Some(learned.0.clone()));
        let track = |p: &Prepared, m: MethodKey| -> Result<f64> { Ok(mean(&run_method(p, m, Start::Known, s, None)?.errors)) };
        let global = |p: &Prepared| -> Result<Option<f64>> {
            let run = run_method(p, MethodKey::BlePfMap, Start::Unknown, s, None)?;
            Ok(first_hold(&run.errors, RECOVERED_M, MIN_HOLD_S))
        };
        let lc = crate::setup::locate_config(beaconloc::FilterSpec::default(), s)?;
        let (knn, _) = pipeline::locate(&trial.scenario, "knn3".parse::<Method>()?, walls.models(), &lc, &mut ())?;
        Ok(SurveyRow {
            seed: s,
            tracking_m: [track(&walls, MethodKey::BlePf)?, track(&by_manual, MethodKey::BlePfMap)?, track(&by_self, MethodKey::BlePfMap)?, mean(&errors_against(&trial.route, &knn))],
            global_s: [global(&by_manual)?, global(&by_self)?],
        })
    })?;
    Ok(SurveyComparison { points: [n_manual, learned.1], rows })
}

/// The section of report.md, and its CSV `surveys.csv` in `dir`.
pub fn write(c: &SurveyComparison, md: &mut String, headline: &mut Vec<(String, String)>, dir: &std::path::Path) -> Result<std::path::PathBuf> {
    use crate::report::{md_table, num, Csv};
    use std::fmt::Write as _;
    let Some(first) = c.rows.first() else {
        return Err(crate::Error::NotEnoughData("the survey comparison has no drive".into()));
    };
    let last = c.rows[c.rows.len() - 1].seed;
    let _ = writeln!(
        md,
        "\n## Self-survey vs manual survey (kidnap-twins)\n\nThe building's radio map fitted on the manual survey ({} points: a 0.5 m grid, ten advertisements per beacon and point) and learned from one laser-localized drive ({} one-second windows of confident AMCL poses, no truth), each run by the same BLE particle filter on drives {}..{last} that neither was learned from. Tracking: mean error from the known start, m. Global: seconds from a start knowing nothing until the error first stays below {RECOVERED_M} m for {MIN_HOLD_S} s.\n",
        c.points[0], c.points[1], first.seed
    );
    let f = |v: f64| format!("{v:.3}");
    let t = |v: Option<f64>| v.map_or("never".into(), |x| format!("{x:.1}"));
    let mut rows: Vec<Vec<String>> = c
        .rows
        .iter()
        .map(|r| {
            let mut v = vec![r.seed.to_string()];
            v.extend(r.tracking_m.iter().map(|x| f(*x)));
            v.extend(r.global_s.iter().map(|x| t(*x)));
            v
        })
        .collect();
    let k = c.rows.len() as f64;
    let means: Vec<f64> = (0..4).map(|i| c.rows.iter().map(|r| r.tracking_m[i]).sum::<f64>() / k).collect();
    let median_global = |i: usize| {
        let v: Vec<Option<f64>> = c.rows.iter().map(|r| r.global_s[i]).collect();
        crate::recovery::median_with_failures(&v)
    };
    let mut mean_row = vec!["mean (global: median)".to_string()];
    mean_row.extend(means.iter().map(|x| f(*x)));
    mean_row.extend([t(median_global(0)), t(median_global(1))]);
    rows.push(mean_row);
    md.push_str(&md_table(
        &["drive", "BLE PF, path loss through walls", "BLE PF, manual-survey map", "BLE PF, self-surveyed map", "kNN3, manual survey", "global, manual map [s]", "global, self-surveyed map [s]"],
        &rows,
    ));
    let _ = writeln!(md, "\nSelf-surveyed over manual-survey map, tracking error: {:.2}.", means[2] / means[1]);
    headline.push(("kidnap-twins tracking, self-surveyed / manual-survey map".into(), format!("{:.2}", means[2] / means[1])));
    let mut csv = Csv::new(&["seed", "pf_walls_m", "pf_manual_map_m", "pf_self_map_m", "knn3_manual_m", "global_manual_s", "global_self_s"]);
    for r in &c.rows {
        let mut row = vec![r.seed.to_string()];
        row.extend(r.tracking_m.iter().map(|x| num(*x)));
        row.extend(r.global_s.iter().map(|x| x.map_or(String::new(), num)));
        csv.row(row);
    }
    csv.write(&dir.join("surveys.csv"))
}

#[cfg(test)]
mod tests {
    use super::first_hold;

    #[test]
    fn first_hold_is_the_start_of_the_first_long_enough_good_stretch() {
        let e: Vec<(f64, f64)> = [(0.0, 3.0), (1.0, 0.2), (2.0, 0.9), (3.0, 0.3), (8.0, 0.4), (13.0, 0.1), (14.0, 2.0)].to_vec();
        assert_eq!(first_hold(&e, 0.5, 10.0), Some(3.0));
        assert_eq!(first_hold(&e, 0.5, 11.0), None);
        assert_eq!(first_hold(&e, 0.05, 1.0), None);
        assert_eq!(first_hold(&[], 0.5, 1.0), None);
    }
}
