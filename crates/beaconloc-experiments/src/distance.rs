//! Experiment 5.3, RSSI against distance: mean and spread at each surveyed
//! distance, the log-distance model fitted by least squares and by the
//! thesis's two-point interpolation, polynomials of order 2 and 3, and how
//! flat the curve is beyond 2 m.
//!
//! "Flat" is measured two ways: the slope of the mean RSSI in dB per metre
//! below and beyond 2 m (a straight-line fit to the means), and the range
//! sensitivity of the fitted model, `d ln 10 / (10 n)` metres per dB, which
//! times the spread at that distance is the one-sigma range error.
//!
//! Reference: thesis section 5.3 (curve_fit and interpolation after
//! removing outliers; nearly flat, within 10 dBm, above about 2 m), eq.
//! 2.3-2.12.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use beaconloc::rssi::calibration::{fit_least_squares, fit_polynomial, fit_polynomial_in, fit_two_point, PathLossFit, PolyVariable, PolynomialFit};
use beaconloc::sim::{self, SimConfig};
use beaconloc::PathLossModel;

use crate::plot::{self, colors, Chart, Figure, Legend, Series, Style};
use crate::report::{self, fixed, md_table, num, Csv};
use crate::stats::{line_fit, Summary};
use crate::{setup, Error, Experiment, Outcome, Result};

/// Statistics at one surveyed distance.
#[derive(Debug, Clone, PartialEq)]
pub struct AtDistance {
    /// Distance, m.
    pub distance_m: f64,
    /// The samples' statistics, dBm.
    pub summary: Summary,
    /// Range sensitivity of the least-squares model here, m per dB.
    pub sensitivity_m_per_db: f64,
    /// One-sigma range error: sensitivity times the spread here, m.
    pub range_sigma_m: f64,
}

/// The experiment's result.
#[derive(Debug, Clone, PartialEq)]
pub struct RssiDistance {
    /// Seed of the simulation.
    pub seed: u64,
    /// The beacon's true model (the simulator's).
    pub true_model: PathLossModel,
    /// Every sample, `(distance_m, rssi_dbm)`.
    pub samples: Vec<(f64, f64)>,
    /// Per distance, ascending.
    pub at: Vec<AtDistance>,
    /// Least squares with outlier rejection (k = 3).
    pub least_squares: PathLossFit,
    /// Two-point interpolation between the nearest and farthest distance (thesis eq. 2.8).
    pub two_point: PathLossFit,
    /// Polynomials: order 2 and 3 in d, order 3 in log10 d.
    pub polynomials: Vec<(String, PolynomialFit)>,
    /// Slope of the mean RSSI up to 2 m, dB/m.
    pub slope_near_db_per_m: f64,
    /// Slope of the mean RSSI from 2 m on, dB/m.
    pub slope_far_db_per_m: f64,
    /// Change of the mean RSSI from 2 m to the farthest distance, dB.
    pub drop_beyond_2m_db: f64,
    /// Change of the mean RSSI from the nearest distance to 2 m, dB.
    pub drop_below_2m_db: f64,
}

/// The distance at which "near" ends and the flat region begins, m (thesis 5.3).
pub const FLAT_FROM_M: f64 = 2.0;

/// Simulates `cfg` with `seed` and analyses its first beacon's calibration survey.
pub fn compute(cfg: &SimConfig, seed: u64) -> Result<RssiDistance> {
    let sb = cfg.beacons.first().ok_or_else(|| Error::NotEnoughData("the configuration has no beacon".into()))?;
    let (scenario, _) = sim::simulate(cfg, &setup::odometry_noise()?, &mut beaconloc::seeded_rng(seed))?;
    let samples: Vec<(f64, f64)> =
        scenario.calibration.iter().filter(|c| c.beacon == 0).map(|c| (c.distance_m, c.rssi_dbm)).collect();
    let mut distances: Vec<f64> = samples.iter().map(|s| s.0).collect();
    distances.sort_by(f64::total_cmp);
    distances.dedup();
    if distances.len() < 4 {
        return Err(Error::NotEnoughData(format!("calibration at {} distances; need at least 4", distances.len())));
    }
    let least_squares = fit_least_squares(&samples, 3.0)?;
    let two_point = fit_two_point(&samples)?;
    let polynomials = vec![
        ("polynomial order 2 in d".to_string(), fit_polynomial(&samples, 2)?),
        ("polynomial order 3 in d".to_string(), fit_polynomial(&samples, 3)?),
        ("polynomial order 3 in log10 d".to_string(), fit_polynomial_in(&samples, 3, PolyVariable::Log10Distance)?),
    ];
    let mut at = Vec::new();
    for &d in &distances {
        let v: Vec<f64> = samples.iter().filter(|s| s.0 == d).map(|s| s.1).collect();
        let summary = Summary::of(&v).ok_or_else(|| Error::NotEnoughData(format!("no finite samples at {d} m")))?;
        let sensitivity_m_per_db = least_squares.model.range_sensitivity_m_per_db(d);
        at.push(AtDistance { distance_m: d, summary, sensitivity_m_per_db, range_sigma_m: sensitivity_m_per_db * summary.std });
    }
    let means = |keep: &dyn Fn(f64) -> bool| -> Vec<(f64, f64)> {
        at.iter().filter(|a| keep(a.distance_m)).map(|a| (a.distance_m, a.summary.mean)).collect()
    };
    let near = means(&|d| d <= FLAT_FROM_M);
    let far = means(&|d| d >= FLAT_FROM_M);
    let slope = |pts: &[(f64, f64)], what: &str| {
        line_fit(pts).map(|l| l.1).ok_or_else(|| Error::NotEnoughData(format!("fewer than two distances {what} {FLAT_FROM_M} m")))
    };
    let mean_at = |pts: &[(f64, f64)], first: bool| if first { pts[0].1 } else { pts[pts.len() - 1].1 };
    Ok(RssiDistance {
        seed,
        true_model: sb.true_model,
        slope_near_db_per_m: slope(&near, "up to")?,
        slope_far_db_per_m: slope(&far, "from")?,
        drop_below_2m_db: mean_at(&near, true) - mean_at(&near, false),
        drop_beyond_2m_db: mean_at(&far, true) - mean_at(&far, false),
        samples,
        at,
        least_squares,
        two_point,
        polynomials,
    })
}

fn curve(f: impl Fn(f64) -> f64, d0: f64, d1: f64) -> Vec<(f64, f64)> {
    let n = 400;
    (0..=n).map(|i| d0 + (d1 - d0) * i as f64 / n as f64).map(|d| (d, f(d))).collect()
}

/// Writes the report folder: `samples.csv`, `per_distance.csv`,
/// `curves.csv`, the plots and `report.md`.
pub fn write(r: &RssiDistance, dir: &Path) -> Result<Outcome> {
    let (Some(first), Some(last)) = (r.at.first(), r.at.last()) else {
        return Err(Error::NotEnoughData("no surveyed distance to report".into()));
    };
    let span = (first.distance_m, last.distance_m);
    report::create_dir(dir)?;
    let mut files = write_csvs(r, span, dir)?;
    files.extend(plot::save(&Figure::single(rssi_chart(r, span), 1100, 700), dir, "rssi_vs_distance")?);
    files.extend(plot::save(&spread_figure(r), dir, "spread_and_sensitivity")?);
    let p = dir.join("report.md");
    report::write_file(&p, report_md(r, span).as_bytes())?;
    files.push(p);
    Ok(Outcome { name: RssiVsDistance.name(), title: RssiVsDistance.title(), headline: headline(r, span), files })
}

/// `samples.csv`, `per_distance.csv` and `curves.csv` (the models sampled
/// over the surveyed span `(d0, d1)`), in that order.
fn write_csvs(r: &RssiDistance, (d0, d1): (f64, f64), dir: &Path) -> Result<Vec<PathBuf>> {
    let mut s = Csv::new(&["distance_m", "rssi_dbm"]);
    for &(d, v) in &r.samples {
        s.row(vec![num(d), num(v)]);
    }
    let mut p = Csv::new(&["distance_m", "n", "mean_dbm", "std_db", "min_dbm", "max_dbm", "ls_fit_dbm", "sensitivity_m_per_db", "range_sigma_m"]);
    for a in &r.at {
        let m = &a.summary;
        p.row(vec![
            num(a.distance_m),
            m.n.to_string(),
            num(m.mean),
            num(m.std),
            num(m.min),
            num(m.max),
            num(r.least_squares.model.rssi_at(a.distance_m)),
            num(a.sensitivity_m_per_db),
            num(a.range_sigma_m),
        ]);
    }
    let mut names = vec!["distance_m", "true_dbm", "least_squares_dbm", "two_point_dbm"];
    let poly_cols = ["poly2_d_dbm", "poly3_d_dbm", "poly3_log_dbm"];
    names.extend(poly_cols.iter().take(r.polynomials.len()));
    let mut c = Csv::new(&names);
    for (d, _) in curve(|d| d, d0, d1) {
        let mut row = vec![num(d), num(r.true_model.rssi_at(d)), num(r.least_squares.model.rssi_at(d)), num(r.two_point.model.rssi_at(d))];
        row.extend(r.polynomials.iter().map(|(_, f)| num(f.rssi_at(d))));
        c.row(row);
    }
    Ok(vec![s.write(&dir.join("samples.csv"))?, p.write(&dir.join("per_distance.csv"))?, c.write(&dir.join("curves.csv"))?])
}

/// The samples, their mean and spread per distance, and every fitted model.
fn rssi_chart(r: &RssiDistance, (d0, d1): (f64, f64)) -> Chart {
    let poly_colors = [colors::PURPLE, colors::BROWN, colors::RED];
    let mut series = vec![
        Series::new("samples", colors::GREY, Style::Dots(2, 0.12), r.samples.clone()),
        Series::new(
            "mean +- std",
            colors::BLACK,
            Style::ErrorBars(r.at.iter().map(|a| a.summary.std).collect()),
            r.at.iter().map(|a| (a.distance_m, a.summary.mean)).collect(),
        ),
        Series::unlabelled(colors::BLACK, Style::Dots(4, 1.0), r.at.iter().map(|a| (a.distance_m, a.summary.mean)).collect()),
        Series::new("true model", colors::GREY, Style::Dashed(2), curve(|d| r.true_model.rssi_at(d), d0, d1)),
        Series::new(
            format!("least squares: A = {:.1} dBm, n = {:.2}", r.least_squares.model.rssi_at_1m_dbm, r.least_squares.model.path_loss_exponent),
            colors::BLUE,
            Style::Line(3),
            curve(|d| r.least_squares.model.rssi_at(d), d0, d1),
        ),
        Series::new(
            format!("two-point: A = {:.1} dBm, n = {:.2}", r.two_point.model.rssi_at_1m_dbm, r.two_point.model.path_loss_exponent),
            colors::ORANGE,
            Style::Dashed(3),
            curve(|d| r.two_point.model.rssi_at(d), d0, d1),
        ),
    ];
    for (i, (name, f)) in r.polynomials.iter().enumerate() {
        series.push(Series::new(name.clone(), poly_colors[i % 3], Style::Line(2), curve(|d| f.rssi_at(d), d0, d1)));
    }
    let chart = Chart::fitted("RSSI against distance (thesis 5.3)", "distance [m]", "RSSI [dBm]", series, 0.04)
        .with_legend(Legend::UpperRight);
    Chart { x_range: (0.0, d1 * 1.02), ..chart }
}

/// Two panels: the spread per distance, and the range error it causes.
fn spread_figure(r: &RssiDistance) -> Figure {
    let spread = Chart::fitted(
        "Spread of RSSI per distance",
        "distance [m]",
        "std of RSSI [dB]",
        vec![Series::new("std", colors::BLUE, Style::Line(2), r.at.iter().map(|a| (a.distance_m, a.summary.std)).collect()),
             Series::unlabelled(colors::BLUE, Style::Dots(4, 1.0), r.at.iter().map(|a| (a.distance_m, a.summary.std)).collect())],
        0.1,
    )
    .with_legend(Legend::LowerRight);
    let spread = Chart { y_range: (0.0, spread.y_range.1), ..spread };
    let sens = Chart::fitted(
        "Range error from one std (least-squares model)",
        "distance [m]",
        "range error [m], sensitivity [m/dB]",
        vec![
            Series::new("std x sensitivity", colors::RED, Style::Line(2), r.at.iter().map(|a| (a.distance_m, a.range_sigma_m)).collect()),
            Series::unlabelled(colors::RED, Style::Dots(4, 1.0), r.at.iter().map(|a| (a.distance_m, a.range_sigma_m)).collect()),
            Series::new("sensitivity [m/dB]", colors::GREEN, Style::Dashed(2), r.at.iter().map(|a| (a.distance_m, a.sensitivity_m_per_db)).collect()),
        ],
        0.1,
    )
    .with_legend(Legend::UpperLeft);
    let sens = Chart { y_range: (0.0, sens.y_range.1), ..sens };
    Figure { width: 1400, height: 560, cols: 2, panels: vec![spread, sens] }
}

/// `report.md`: the survey, the fits, the flat region, the per-distance
/// table and the figures.
fn report_md(r: &RssiDistance, (d0, d1): (f64, f64)) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "# RSSI against distance (thesis 5.3), simulated\n");
    let _ = writeln!(
        md,
        "The simulated corridor's calibration survey (seed {}): {} samples at {} distances from {} to {} m. The beacon's true model is A = {} dBm, n = {} (the preset's beacon; the survey adds its shadowing, fading and channel offsets).\n",
        r.seed,
        r.samples.len(),
        r.at.len(),
        d0,
        d1,
        r.true_model.rssi_at_1m_dbm,
        r.true_model.path_loss_exponent
    );
    md_fits(&mut md, r);
    md_flat_region(&mut md, r, (d0, d1));
    md_per_distance(&mut md, r);
    md.push('\n');
    md.push_str(&report::md_figure("rssi_vs_distance", "RSSI against distance with the fitted models"));
    md.push('\n');
    md.push_str(&report::md_figure("spread_and_sensitivity", "Spread of RSSI and the range error it causes"));
    md.push_str("\nData: `samples.csv`, `per_distance.csv`, `curves.csv`.\n");
    md
}

/// The fitted log-distance models and the polynomials.
fn md_fits(md: &mut String, r: &RssiDistance) {
    let _ = writeln!(md, "## Fitted models\n");
    let mut rows = Vec::new();
    for (name, f) in [("least squares (outliers > 3 robust sigma rejected)", &r.least_squares), ("two-point interpolation (eq. 2.8)", &r.two_point)] {
        rows.push(vec![
            name.to_string(),
            fixed(f.model.rssi_at_1m_dbm, 3),
            fixed(f.model.path_loss_exponent, 4),
            fixed(-f.model.rssi_at_1m_dbm, 3),
            fixed(10.0 * f.model.path_loss_exponent, 3),
            fixed(f.residual_sigma_db, 3),
            format!("{} / {}", f.n_used, f.n_rejected),
            if f.conditioning.ok { "ok".to_string() } else { f.conditioning.reasons.join("; ") },
        ]);
    }
    md.push_str(&md_table(&["fit", "A = rssi at 1 m [dBm]", "n", "thesis a", "thesis b", "residual std [dB]", "used / rejected", "conditioning"], &rows));
    let _ = writeln!(md);
    let rows: Vec<Vec<String>> = r
        .polynomials
        .iter()
        .map(|(name, f)| {
            vec![
                name.clone(),
                f.coeffs.iter().map(|c| format!("{c:.4}")).collect::<Vec<_>>().join(", "),
                fixed(f.rms_residual_db, 3),
                if f.is_monotone() { "yes".into() } else { "no".into() },
            ]
        })
        .collect();
    md.push_str(&md_table(&["polynomial", "coefficients a0, a1, ...", "rms residual [dB]", "monotone over the survey (invertible)"], &rows));
}

/// Slopes, drops and range sensitivity below and beyond [`FLAT_FROM_M`].
fn md_flat_region(md: &mut String, r: &RssiDistance, (d0, d1): (f64, f64)) {
    let _ = writeln!(md, "\n## The flat region beyond {FLAT_FROM_M} m\n");
    let _ = writeln!(
        md,
        "- slope of the mean RSSI up to {FLAT_FROM_M} m: {:.2} dB/m; from {FLAT_FROM_M} m on: {:.2} dB/m",
        r.slope_near_db_per_m, r.slope_far_db_per_m
    );
    let _ = writeln!(
        md,
        "- the mean falls {:.1} dB over the {} m from {} to {FLAT_FROM_M} m, and {:.1} dB over the {} m from {FLAT_FROM_M} to {} m",
        r.drop_below_2m_db,
        FLAT_FROM_M - d0,
        d0,
        r.drop_beyond_2m_db,
        d1 - FLAT_FROM_M,
        d1
    );
    let _ = writeln!(md, "- range sensitivity of the least-squares model: {}\n", r.at.iter().filter(|a| [1.0, 2.0, 5.0, 10.0, 20.0].contains(&a.distance_m)).map(|a| format!("{:.2} m/dB at {} m", a.sensitivity_m_per_db, a.distance_m)).collect::<Vec<_>>().join(", "));
    let _ = writeln!(
        md,
        "The thesis found the curve nearly flat (within 10 dBm) above about 2 m, so ranging there is poor. The simulated beacon follows its log-distance model exactly, which falls 10 n = {:.1} dB per decade of distance, so it is flat only per metre, not in total: the thesis's real corridor was flatter beyond 2 m than its own fitted model (the same n) says.\n",
        10.0 * r.true_model.path_loss_exponent
    );
}

/// The per-distance table.
fn md_per_distance(md: &mut String, r: &RssiDistance) {
    let _ = writeln!(md, "## Per distance\n");
    let rows: Vec<Vec<String>> = r
        .at
        .iter()
        .map(|a| {
            vec![
                format!("{}", a.distance_m),
                a.summary.n.to_string(),
                fixed(a.summary.mean, 2),
                fixed(a.summary.std, 2),
                fixed(r.least_squares.model.rssi_at(a.distance_m), 2),
                fixed(a.sensitivity_m_per_db, 3),
                fixed(a.range_sigma_m, 2),
            ]
        })
        .collect();
    md.push_str(&md_table(&["distance [m]", "samples", "mean [dBm]", "std [dB]", "least squares [dBm]", "sensitivity [m/dB]", "range error, 1 std [m]"], &rows));
}

/// The summary lines: both fits, the slopes and the drops.
fn headline(r: &RssiDistance, (d0, d1): (f64, f64)) -> Vec<(String, String)> {
    let ls = &r.least_squares.model;
    let tp = &r.two_point.model;
    vec![
        ("least squares".into(), format!("A = {:.2} dBm, n = {:.3} (true {:.2}, {:.3})", ls.rssi_at_1m_dbm, ls.path_loss_exponent, r.true_model.rssi_at_1m_dbm, r.true_model.path_loss_exponent)),
        ("two-point".into(), format!("A = {:.2} dBm, n = {:.3}", tp.rssi_at_1m_dbm, tp.path_loss_exponent)),
        ("slope below / beyond 2 m".into(), format!("{:.2} / {:.2} dB/m", r.slope_near_db_per_m, r.slope_far_db_per_m)),
        ("mean RSSI change".into(), format!("{:.1} dB from {d0} to 2 m, {:.1} dB from 2 to {d1} m", r.drop_below_2m_db, r.drop_beyond_2m_db)),
    ]
}

/// Experiment 5.3 on [`setup::corridor_config`].
#[derive(Debug, Clone, Copy, Default)]
pub struct RssiVsDistance;

impl Experiment for RssiVsDistance {
    fn name(&self) -> &'static str {
        "rssi-vs-distance"
    }
    fn title(&self) -> &'static str {
        "RSSI against distance, fitted models, the flat region (thesis 5.3)"
    }
    fn run(&self, seed: u64, out_dir: &Path) -> Result<Outcome> {
        write(&compute(&setup::corridor_config(), seed)?, out_dir)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fits_recover_the_true_model_and_the_far_region_is_flat() {
        let cfg = setup::gaussian_corridor();
        let r = compute(&cfg, 4).unwrap();
        let t = cfg.beacons[0].true_model;
        assert!((r.least_squares.model.rssi_at_1m_dbm - t.rssi_at_1m_dbm).abs() < 0.3, "{:?}", r.least_squares.model);
        assert!((r.least_squares.model.path_loss_exponent - t.path_loss_exponent).abs() < 0.05, "{:?}", r.least_squares.model);
        // Log-distance: the slope at d is -10 n / (d ln 10); averaged over
        // 2-20 m it is far smaller than over 0.5-2 m.
        assert!(r.slope_near_db_per_m < 3.0 * r.slope_far_db_per_m, "{} vs {}", r.slope_near_db_per_m, r.slope_far_db_per_m);
        assert!(r.slope_far_db_per_m < 0.0);
        // The model's own drop from 2 to 20 m is 10 n dB.
        assert!((r.drop_beyond_2m_db - 10.0 * t.path_loss_exponent).abs() < 1.0, "{}", r.drop_beyond_2m_db);
        // Sensitivity grows linearly with distance.
        let s1 = r.at.iter().find(|a| a.distance_m == 1.0).unwrap().sensitivity_m_per_db;
        let s10 = r.at.iter().find(|a| a.distance_m == 10.0).unwrap().sensitivity_m_per_db;
        assert!((s10 / s1 - 10.0).abs() < 1e-9);
        assert_eq!(r.samples.len(), cfg.calibration_distances_m.len() * cfg.calibration_samples);
        // A cubic in log10 d contains the log-distance model, so its residual
        // is the noise; polynomials in d are nested, and fit log-shaped data worse.
        let rms = |name: &str| r.polynomials.iter().find(|p| p.0 == name).unwrap().1.rms_residual_db;
        let noise = (cfg.radio.sigma_db.powi(2) + 1.0 / 12.0).sqrt();
        assert!(rms("polynomial order 3 in log10 d") < 1.05 * noise, "{}", rms("polynomial order 3 in log10 d"));
        assert!(rms("polynomial order 3 in d") < rms("polynomial order 2 in d"));
        assert!(rms("polynomial order 3 in log10 d") < rms("polynomial order 3 in d"));
    }
}
