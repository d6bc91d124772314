//! Experiment 5.4, RSSI filters on a step: the receiver 40 s at 1 m, 20 s
//! at 2 m, 40 s at 1 m from the beacon, one sample per second, through no
//! filter (raw), moving averages of 5 and 10, the alpha-beta filter with
//! the thesis's settings 1 (0.35 / 0.02) and 2 (0.15 / 0.005), and the 1-D
//! Kalman filter, all from [`beaconloc::rssi::filter`].
//!
//! Settling time is measured on the response averaged over many seeds
//! (so noise does not decide it): the number of samples after the step
//! until the averaged output enters, and stays in until the next step, the
//! band of 10 % of the step around the new level (it has covered 90 % of
//! the step). Ripple is measured per seed in the settled windows (the last
//! 20, 10 and 20 s of the three segments): the standard deviation of the
//! output there, pooled over windows and seeds, and the mean peak-to-peak.
//!
//! Reference: thesis section 5.4 (moving average about 10 s to settle;
//! settings 1 reacts in about 4 s with about 3 dBm ripple; settings 2
//! smoother but very sluggish), eq. 4.1-4.5.

use std::fmt::Write as _;
use std::path::Path;

use rand::Rng;

use beaconloc::rssi::filter::Kalman1D;
use beaconloc::sim::{RadioConfig, SimConfig};
use beaconloc::{FilterSpec, PathLossModel};

use crate::plot::{self, colors, Chart, Figure, Legend, Series, Style};
use crate::report::{self, fixed, md_table, num, Csv};
use crate::{setup, Error, Experiment, Outcome, Result};

/// Distance from the beacon at each second of the thesis's recording, m:
/// 40 s at 1 m, 20 s at 2 m, 40 s at 1 m.
pub fn step_profile() -> Vec<f64> {
    let mut v = vec![1.0; 40];
    v.extend([2.0; 20]);
    v.extend([1.0; 40]);
    v
}

/// One sample per second at the distances of `profile`, drawn from the
/// radio model (`None` where a draw falls below the sensitivity floor).
pub fn draw_series<R: Rng + ?Sized>(radio: &RadioConfig, model: &PathLossModel, profile: &[f64], rng: &mut R) -> Vec<Option<f64>> {
    profile.iter().map(|&d| radio.draw_rssi(model, d, rng)).collect()
}

/// The filter's output at every sample of `series` (sample `k` at `k`
/// seconds); a missing sample repeats the current value (`None` before the
/// first sample).
pub fn apply(spec: FilterSpec, series: &[Option<f64>]) -> Result<Vec<Option<f64>>> {
    let mut f = spec.build()?;
    Ok(series
        .iter()
        .enumerate()
        .map(|(k, s)| match s {
            Some(v) => Some(f.update(k as f64, *v)),
            None => f.value(),
        })
        .collect())
}

/// Indices where the level changes: each starts a new segment.
pub fn steps(levels: &[f64]) -> Vec<usize> {
    (1..levels.len()).filter(|&k| levels[k] != levels[k - 1]).collect()
}

/// Samples after the step at `k0` until `y` enters and stays in (until
/// `end`, exclusive) the band of `band_frac` of the step around the new
/// level: 1 means the first sample after the step is already inside.
/// `None` if it never settles before `end`.
pub fn settling_samples(y: &[Option<f64>], levels: &[f64], k0: usize, end: usize, band_frac: f64) -> Option<usize> {
    if k0 == 0 || end > y.len() || k0 >= end {
        return None;
    }
    let (from, to) = (levels[k0 - 1], levels[k0]);
    // A hair of slack so that exactly 90 % (a moving average's 9th of 10
    // samples) counts as inside despite rounding.
    let band = band_frac * (to - from).abs() * (1.0 + 1e-9);
    let inside = |k: usize| y[k].is_some_and(|v| (v - to).abs() <= band);
    // The last sample outside the band decides.
    match (k0..end).rev().find(|&k| !inside(k)) {
        None => Some(1),
        Some(k) if k + 1 < end => Some(k + 1 - k0 + 1),
        Some(_) => None,
    }
}

/// The settled windows: the last `len` samples of every segment, where
/// `len` is half the segment (the last 20, 10 and 20 s of the thesis's profile).
pub fn settled_windows(levels: &[f64]) -> Vec<(usize, usize)> {
    let mut bounds = vec![0];
    bounds.extend(steps(levels));
    bounds.push(levels.len());
    bounds.windows(2).map(|w| (w[0] + (w[1] - w[0]) / 2, w[1])).collect()
}

/// One filter's results.
#[derive(Debug, Clone, PartialEq)]
pub struct FilterResult {
    /// Name for the report.
    pub name: String,
    /// The filter.
    pub spec: FilterSpec,
    /// Output on the first seed's series.
    pub example: Vec<Option<f64>>,
    /// Output averaged over every seed (samples where every seed has a value).
    pub mean_response: Vec<Option<f64>>,
    /// Settling time of the averaged output after each step, s (1 sample per s).
    pub settling_s: Vec<Option<f64>>,
    /// Standard deviation of the output in the settled windows, pooled, dB.
    pub ripple_std_db: f64,
    /// Mean peak-to-peak of the output in the settled windows, dB.
    pub ripple_pp_db: f64,
}

/// The experiment's result.
#[derive(Debug, Clone, PartialEq)]
pub struct FilterComparison {
    /// First seed.
    pub seed: u64,
    /// Seeds averaged.
    pub n_seeds: usize,
    /// Distance at each sample, m.
    pub profile: Vec<f64>,
    /// Configured mean RSSI at each sample, dBm.
    pub levels: Vec<f64>,
    /// The first seed's raw series.
    pub example_raw: Vec<Option<f64>>,
    /// One entry per filter.
    pub filters: Vec<FilterResult>,
}

/// The filters compared, with report names.
pub fn filter_set() -> Vec<(String, FilterSpec)> {
    vec![
        ("raw".into(), FilterSpec::Recent),
        ("moving average N = 5".into(), FilterSpec::MovingAverage { n: 5 }),
        ("moving average N = 10".into(), FilterSpec::MovingAverage { n: 10 }),
        ("alpha-beta settings 1 (0.35 / 0.02)".into(), FilterSpec::AlphaBeta { a: 0.35, b: 0.02 }),
        ("alpha-beta settings 2 (0.15 / 0.005)".into(), FilterSpec::AlphaBeta { a: 0.15, b: 0.005 }),
        (
            format!("Kalman (q = {} dB²/s, r = {} dB²)", Kalman1D::DEFAULT_Q, Kalman1D::DEFAULT_R),
            FilterSpec::Kalman { q: Kalman1D::DEFAULT_Q, r: Kalman1D::DEFAULT_R },
        ),
    ]
}

/// Runs every filter of [`filter_set`] on the given series (one per seed,
/// all of the length of `levels`).
pub fn compare(series: &[Vec<Option<f64>>], levels: &[f64], seed: u64, profile: Vec<f64>) -> Result<FilterComparison> {
    if series.is_empty() || series.iter().any(|s| s.len() != levels.len()) {
        return Err(Error::NotEnoughData("one series per seed, each as long as the profile".into()));
    }
    let windows = settled_windows(levels);
    let mut bounds = steps(levels);
    bounds.push(levels.len());
    let mut filters = Vec::new();
    for (name, spec) in filter_set() {
        let outs: Vec<Vec<Option<f64>>> = series.iter().map(|s| apply(spec, s)).collect::<Result<_>>()?;
        let mean_response: Vec<Option<f64>> = (0..levels.len())
            .map(|k| {
                let v: Option<Vec<f64>> = outs.iter().map(|o| o[k]).collect();
                v.map(|v| v.iter().sum::<f64>() / v.len() as f64)
            })
            .collect();
        let settling_s = bounds
            .windows(2)
            .map(|w| settling_samples(&mean_response, levels, w[0], w[1], 0.1).map(|n| n as f64))
            .collect();
        let (mut ss, mut n, mut pp, mut n_pp) = (0.0, 0usize, 0.0, 0usize);
        for o in &outs {
            for &(a, b) in &windows {
                let v: Vec<f64> = o[a..b].iter().flatten().copied().collect();
                if v.len() < 2 {
                    continue;
                }
                let m = v.iter().sum::<f64>() / v.len() as f64;
                ss += v.iter().map(|x| (x - m).powi(2)).sum::<f64>();
                n += v.len() - 1;
                let (lo, hi) = v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &x| (l.min(x), h.max(x)));
                pp += hi - lo;
                n_pp += 1;
            }
        }
        if n == 0 {
            return Err(Error::NotEnoughData("no samples in the settled windows".into()));
        }
        filters.push(FilterResult {
            name,
            spec,
            example: outs[0].clone(),
            mean_response,
            settling_s,
            ripple_std_db: (ss / n as f64).sqrt(),
            ripple_pp_db: pp / n_pp as f64,
        });
    }
    Ok(FilterComparison { seed, n_seeds: series.len(), profile, levels: levels.to_vec(), example_raw: series[0].clone(), filters })
}

/// The step through `cfg`'s first beacon's true model and radio, seeds
/// `seed .. seed + n_seeds`.
pub fn compute(cfg: &SimConfig, seed: u64, n_seeds: usize) -> Result<FilterComparison> {
    let sb = cfg.beacons.first().ok_or_else(|| Error::NotEnoughData("the configuration has no beacon".into()))?;
    cfg.radio.validate()?;
    let profile = step_profile();
    let levels: Vec<f64> = profile.iter().map(|&d| sb.true_model.rssi_at(d) + cfg.radio.rx_offset_db).collect();
    let series: Vec<Vec<Option<f64>>> = (0..n_seeds as u64)
        .map(|i| draw_series(&cfg.radio, &sb.true_model, &profile, &mut beaconloc::seeded_rng(seed.wrapping_add(i))))
        .collect();
    compare(&series, &levels, seed, profile)
}

const PALETTE: [plotters::style::RGBColor; 6] = [colors::GREY, colors::BLUE, colors::PURPLE, colors::ORANGE, colors::GREEN, colors::RED];

fn pts(v: &[Option<f64>]) -> Vec<(f64, f64)> {
    v.iter().enumerate().filter_map(|(k, y)| y.map(|y| (k as f64, y))).collect()
}

fn opt(v: Option<f64>) -> String {
    v.map(num).unwrap_or_default()
}

/// Writes the report folder: `series.csv` (first seed), `mean_response.csv`,
/// the plots and `report.md`.
pub fn write(r: &FilterComparison, dir: &Path) -> Result<Outcome> {
    report::create_dir(dir)?;
    let mut files = Vec::new();
    let labels: Vec<String> = r.filters.iter().map(|f| f.spec.label()).collect();
    let mut head = vec!["t_s".to_string(), "distance_m".into(), "configured_dbm".into()];
    head.extend(labels.iter().cloned());
    let head_ref: Vec<&str> = head.iter().map(|s| s.as_str()).collect();
    let mut ex = Csv::new(&head_ref);
    let mut mean = Csv::new(&head_ref);
    for k in 0..r.levels.len() {
        let base = vec![k.to_string(), num(r.profile[k]), num(r.levels[k])];
        let mut a = base.clone();
        a.extend(r.filters.iter().map(|f| opt(f.example[k])));
        ex.row(a);
        let mut b = base;
        b.extend(r.filters.iter().map(|f| opt(f.mean_response[k])));
        mean.row(b);
    }
    files.push(ex.write(&dir.join("series.csv"))?);
    files.push(mean.write(&dir.join("mean_response.csv"))?);

    let level_pts: Vec<(f64, f64)> = r.levels.iter().enumerate().map(|(k, &l)| (k as f64, l)).collect();
    let panel = |title: &str, which: &[usize], use_mean: bool| {
        let mut s = vec![Series::new("configured mean", colors::BLACK, Style::Dashed(2), level_pts.clone())];
        for &i in which {
            let f = &r.filters[i];
            let data = if use_mean { &f.mean_response } else { &f.example };
            let style = if i == 0 { Style::Dots(3, 0.8) } else { Style::Line(3) };
            s.push(Series::new(f.name.clone(), PALETTE[i % PALETTE.len()], style, pts(data)));
        }
        Chart::fitted(title, "time [s]", "RSSI [dBm]", s, 0.05).with_legend(Legend::LowerLeft)
    };
    let (ma, ab): (Vec<usize>, Vec<usize>) = (vec![0, 1, 2], vec![0, 3, 4, 5]);
    let mut top = panel("Moving averages on the 1 m -> 2 m -> 1 m step (one seed)", &ma, false);
    let mut bottom = panel("Alpha-beta and Kalman on the same samples", &ab, false);
    let y = (top.y_range.0.min(bottom.y_range.0) - 3.0, top.y_range.1.max(bottom.y_range.1));
    top.y_range = y;
    bottom.y_range = y;
    files.extend(plot::save(&Figure { width: 1100, height: 1100, cols: 1, panels: vec![top, bottom] }, dir, "filters")?);
    let all: Vec<usize> = (0..r.filters.len()).collect();
    let avg = panel(&format!("Response averaged over {} seeds", r.n_seeds), &all, true);
    let avg = Chart { y_range: (avg.y_range.0 - 2.0, avg.y_range.1), ..avg };
    files.extend(plot::save(&Figure::single(avg, 1100, 650), dir, "mean_response")?);

    let mut md = String::new();
    let _ = writeln!(md, "# RSSI filters on a step (thesis 5.4), simulated\n");
    let _ = writeln!(
        md,
        "The receiver 40 s at 1 m, 20 s at 2 m and 40 s at 1 m from the corridor's beacon (the thesis's beacon A fit, A = -50.167 dBm, n = 2.848, with 1.5 dB independent noise per packet), one sample per second; {} seeds from {}. Settling: samples (= seconds) after a step until the seed-averaged output is within 10 % of the step of the new level and stays there. Ripple: the output's standard deviation and peak-to-peak within the last half of each segment, per seed.\n",
        r.n_seeds, r.seed
    );
    let step_dirs: Vec<String> = steps(&r.levels)
        .iter()
        .map(|&k| format!("settling after t = {k} s ({} -> {} m) [s]", r.profile[k - 1], r.profile[k]))
        .collect();
    let mut head = vec!["filter".to_string()];
    head.extend(step_dirs.iter().cloned());
    head.extend(["ripple std [dB]".to_string(), "ripple peak-to-peak [dB]".into()]);
    let head_ref: Vec<&str> = head.iter().map(|s| s.as_str()).collect();
    let rows: Vec<Vec<String>> = r
        .filters
        .iter()
        .map(|f| {
            let mut row = vec![f.name.clone()];
            row.extend(f.settling_s.iter().map(|s| s.map(|v| fixed(v, 0)).unwrap_or_else(|| "not settled".into())));
            row.extend([fixed(f.ripple_std_db, 2), fixed(f.ripple_pp_db, 2)]);
            row
        })
        .collect();
    md.push_str(&md_table(&head_ref, &rows));
    let _ = writeln!(md, "\nThe thesis: the moving average took about 10 s to settle; alpha-beta settings 1 reacted in about 4 s with about 3 dBm of ripple and was chosen; settings 2 was smoother but very sluggish.\n");
    md.push_str(&report::md_figure("filters", "Every filter on one seed's samples"));
    md.push('\n');
    md.push_str(&report::md_figure("mean_response", "Responses averaged over the seeds"));
    md.push_str("\nData: `series.csv` (first seed), `mean_response.csv`.\n");
    let p = dir.join("report.md");
    report::write_file(&p, md.as_bytes())?;
    files.push(p);
    let headline = r
        .filters
        .iter()
        .map(|f| {
            let settle: Vec<String> = f.settling_s.iter().map(|s| s.map(|v| format!("{v:.0} s")).unwrap_or_else(|| "not settled".into())).collect();
            (f.name.clone(), format!("settling {}, ripple std {:.2} dB", settle.join(" / "), f.ripple_std_db))
        })
        .collect();
    Ok(Outcome { name: Filters.name(), title: Filters.title(), headline, files })
}

/// Experiment 5.4 on [`setup::gaussian_corridor`] (the thesis's beacon A
/// fit with independent per-packet noise), 50 seeds: at two fixed points the
/// preset's correlated shadowing is a constant offset per point and its
/// fading biases the dB mean, so the step's target levels would be the
/// model's only on average over fields; the filters' dynamics are what 5.4
/// measures.
#[derive(Debug, Clone, Copy, Default)]
pub struct Filters;

/// Seeds averaged by [`Filters`].
pub const N_SEEDS: usize = 50;

impl Experiment for Filters {
    fn name(&self) -> &'static str {
        "filters"
    }
    fn title(&self) -> &'static str {
        "RSSI filters on the 1 m -> 2 m -> 1 m step (thesis 5.4)"
    }
    fn run(&self, seed: u64, out_dir: &Path) -> Result<Outcome> {
        write(&compute(&setup::gaussian_corridor(), seed, N_SEEDS)?, out_dir)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::prop_oneof;

    fn noise_free() -> FilterComparison {
        let profile = step_profile();
        let levels: Vec<f64> = profile.iter().map(|&d| if d == 1.0 { -50.0 } else { -59.0 }).collect();
        let series = vec![levels.iter().map(|&v| Some(v)).collect::<Vec<_>>()];
        compare(&series, &levels, 0, profile).unwrap()
    }

    fn by_label(r: &FilterComparison, label: &str) -> FilterResult {
        r.filters.iter().find(|f| f.spec.label() == label).unwrap().clone()
    }

    #[test]
    fn moving_averages_settle_in_their_window_on_a_noise_free_step() {
        let r = noise_free();
        // N = 5: after 4 new samples the mean has moved 80 % of the step, after 5 all of it.
        assert_eq!(by_label(&r, "ma5").settling_s, vec![Some(5.0), Some(5.0)]);
        assert_eq!(by_label(&r, "ma10").settling_s, vec![Some(9.0), Some(9.0)]);
        assert_eq!(by_label(&r, "recent").settling_s, vec![Some(1.0), Some(1.0)]);
        // Windowed means are exact once the window holds one level; the
        // alpha-beta and Kalman filters are still decaying towards it.
        for label in ["recent", "ma5", "ma10"] {
            assert!(by_label(&r, label).ripple_std_db < 1e-9, "{label}");
        }
    }

    #[test]
    fn settling_counts_the_last_exit_from_the_band() {
        let levels = [0.0, 0.0, 10.0, 10.0, 10.0, 10.0];
        let y = [Some(0.0), Some(0.0), Some(9.5), Some(8.0), Some(9.2), Some(10.0)];
        // Inside at 2, out at 3, inside from 4 on: 3 samples.
        assert_eq!(settling_samples(&y, &levels, 2, 6, 0.1), Some(3));
        let never = [Some(0.0), Some(0.0), Some(5.0), Some(5.0), Some(5.0), Some(5.0)];
        assert_eq!(settling_samples(&never, &levels, 2, 6, 0.1), None);
        assert_eq!(settled_windows(&[0.0, 0.0, 1.0, 1.0, 1.0, 1.0]), vec![(1, 2), (4, 6)]);
    }

    #[test]
    fn smoother_filters_ripple_less_and_settle_later() {
        let r = compute(&setup::gaussian_corridor(), 1, N_SEEDS).unwrap();
        let raw = by_label(&r, "recent");
        let ab1 = by_label(&r, "ab");
        let ab2 = by_label(&r, "ab0.15-0.005");
        let ma10 = by_label(&r, "ma10");
        let sigma = setup::gaussian_corridor().radio.sigma_db;
        assert!((raw.ripple_std_db - sigma).abs() < 0.15 * sigma, "{}", raw.ripple_std_db);
        assert!(ab2.ripple_std_db < ab1.ripple_std_db && ab1.ripple_std_db < raw.ripple_std_db);
        assert!(ma10.ripple_std_db < raw.ripple_std_db);
        for k in 0..2 {
            let s = |f: &FilterResult| f.settling_s[k].unwrap_or(f64::INFINITY);
            assert!(s(&raw) <= s(&ab1) && s(&ab1) < s(&ab2), "{:?} {:?} {:?}", raw.settling_s, ab1.settling_s, ab2.settling_s);
        }
    }

    proptest::proptest! {
        #[test]
        fn noise_free_moving_average_settles_when_90_percent_of_its_window_is_new(
            n in 1usize..20,
            from in -90.0f64..-40.0,
            step in prop_oneof![-20.0f64..-0.5, 0.5f64..20.0],
        ) {
            let seg = 3 * n;
            let levels: Vec<f64> = (0..3 * seg).map(|k| if (seg..2 * seg).contains(&k) { from + step } else { from }).collect();
            let y = apply(FilterSpec::MovingAverage { n }, &levels.iter().map(|&v| Some(v)).collect::<Vec<_>>()).unwrap();
            // After k new samples the mean has moved k / n of the step.
            let want = (9 * n).div_ceil(10);
            proptest::prop_assert_eq!(settling_samples(&y, &levels, seg, 2 * seg, 0.1), Some(want));
            proptest::prop_assert_eq!(settling_samples(&y, &levels, 2 * seg, 3 * seg, 0.1), Some(want));
        }
    }

    #[test]
    fn same_seed_same_series() {
        let cfg = setup::corridor_config();
        assert_eq!(compute(&cfg, 7, 3).unwrap(), compute(&cfg, 7, 3).unwrap());
    }
}
