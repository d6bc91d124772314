//! Experiment 5.5, localization in the lab: the robot parked for 20 s at
//! each of 11 points; trilateration (Gauss-Newton) with the models fitted
//! from the calibration survey and with the thesis's hand-tuned a = 50,
//! b = 50 for every beacon, and the particle filter, all through the
//! offline pipeline [`beaconloc::pipeline`] (what `beaconloc locate` runs)
//! with the alpha-beta filter, scored by [`beaconloc::pipeline::metrics`].
//!
//! Per point: the estimates made while parked there (a scatter like the
//! thesis's figures 5.16-5.38) and their error statistics; over all
//! points: error CDFs; and a map of the true and estimated tracks.
//!
//! Reference: thesis section 5.5 (fitted models scattered far outside the
//! map; the hand-tuned model gave a tighter scatter; the particle filter
//! published only after motion).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use beaconloc::pipeline::{self, resolve_models, Calibrate, Method, ModelSource};
use beaconloc::pipeline::metrics::{self, ErrorStats};
use beaconloc::sim::{self, SimConfig};
use beaconloc::fix::trilat::Solver;
use beaconloc::{FilterSpec, PathLossModel, Point2, PoseEstimate};

use crate::plot::{self, colors, Chart, Figure, Legend, Series, Style};
use crate::report::{self, fixed, md_table, num, Csv};
use crate::stats::ecdf;
use crate::{setup, Error, Experiment, Outcome, Result};

/// One localization method's run.
#[derive(Debug, Clone, PartialEq)]
pub struct MethodRun {
    /// Short name for files, e.g. `trilat-fitted`.
    pub key: &'static str,
    /// Name for the report.
    pub name: &'static str,
    /// Every estimate of the run.
    pub poses: Vec<PoseEstimate>,
    /// Error of each estimate against the interpolated truth, with its time.
    pub errors: Vec<(f64, f64)>,
    /// Statistics over the whole run (driving included).
    pub stats_all: Option<ErrorStats>,
    /// Errors of the estimates made while parked at a point.
    pub parked_errors: Vec<f64>,
    /// Statistics of `parked_errors`.
    pub stats_parked: Option<ErrorStats>,
    /// Statistics per point (`None`: no estimate there).
    pub per_point: Vec<Option<ErrorStats>>,
    /// Fixes the pipeline flagged as far outside the beacons' area.
    pub outside_area: usize,
    /// Fix attempts that gave no fix.
    pub no_fix: usize,
}

/// The experiment's result.
#[derive(Debug, Clone, PartialEq)]
pub struct Localization {
    /// Seed of the simulation and the particle filter.
    pub seed: u64,
    /// Beacon names and positions.
    pub beacons: Vec<(String, Point2)>,
    /// Each beacon's true model, the model fitted from calibration, and where the latter came from.
    pub models: Vec<(PathLossModel, PathLossModel, ModelSource)>,
    /// Walls (or the area's outline) for the map.
    pub walls: Vec<(Point2, Point2)>,
    /// The area.
    pub area: (Point2, Point2),
    /// The parked intervals `(t_start, t_end, point)`.
    pub points: Vec<(f64, f64, Point2)>,
    /// The ground-truth track `(t, x, y)`.
    pub truth: Vec<(f64, f64, f64)>,
    /// The methods, in report order.
    pub methods: Vec<MethodRun>,
}

/// The parked mean error of every method over several seeds, to show how
/// much one run's table depends on its seed.
#[derive(Debug, Clone, PartialEq)]
pub struct SeedSpread {
    /// The seeds.
    pub seeds: Vec<u64>,
    /// Per method: its name and the mean parked error at each seed, m.
    pub means: Vec<(&'static str, Vec<f64>)>,
}

/// Runs [`compute`] at each of `seeds` and collects the parked mean errors.
pub fn seed_spread(cfg: &SimConfig, seeds: &[u64]) -> Result<SeedSpread> {
    let mut means: Vec<(&'static str, Vec<f64>)> = Vec::new();
    for &seed in seeds {
        let r = compute(cfg, seed)?;
        for m in &r.methods {
            let v = m.stats_parked.map(|s| s.mean_m).unwrap_or(f64::NAN);
            match means.iter_mut().find(|e| e.0 == m.name) {
                Some(e) => e.1.push(v),
                None => means.push((m.name, vec![v])),
            }
        }
    }
    Ok(SeedSpread { seeds: seeds.to_vec(), means })
}

/// The thesis's hand-tuned model for every beacon: a = 50, b = 50.
pub fn hand_tuned() -> Result<PathLossModel> {
    Ok(PathLossModel::from_thesis_ab(50.0, 50.0)?)
}

/// Simulates `cfg` with `seed` and runs the three methods on it.
pub fn compute(cfg: &SimConfig, seed: u64) -> Result<Localization> {
    let (s, truth) = sim::simulate(cfg, &setup::odometry_noise()?, &mut beaconloc::seeded_rng(seed))?;
    let lcfg = setup::locate_config(FilterSpec::default(), seed)?;
    let default = PathLossModel::DEFAULT;
    let resolved = resolve_models(&s, default, Calibrate::PerBeacon);
    let fitted: Vec<PathLossModel> = resolved.iter().map(|r| r.0).collect();
    let hand = vec![hand_tuned()?; s.beacons.len()];
    let gn = Method::Trilateration(Solver::GaussNewton);
    let runs: [(&'static str, &'static str, Method, &[PathLossModel]); 4] = [
        ("trilat-fitted", "trilateration, fitted models", gn, &fitted),
        ("trilat-hand-tuned", "trilateration, hand-tuned a = 50, b = 50", gn, &hand),
        ("pf-fitted", "particle filter, fitted models", Method::ParticleFilter, &fitted),
        ("pf-hand-tuned", "particle filter, hand-tuned a = 50, b = 50", Method::ParticleFilter, &hand),
    ];
    let mut methods = Vec::new();
    for (key, name, method, models) in runs {
        let (mut poses, stats) = pipeline::locate(&s, method, models, &lcfg, &mut ())?;
        for p in &mut poses {
            p.method = key.to_string();
        }
        let eval = metrics::evaluate(&s.truth, &poses).remove(key);
        let errors = eval.as_ref().map(|e| e.errors.clone()).unwrap_or_default();
        let in_point = |t: f64, k: usize| t >= truth.parked[k].0 && t <= truth.parked[k].1;
        let per_point_errors: Vec<Vec<f64>> =
            (0..truth.parked.len()).map(|k| errors.iter().filter(|e| in_point(e.0, k)).map(|e| e.1).collect()).collect();
        let parked_errors: Vec<f64> = per_point_errors.iter().flatten().copied().collect();
        methods.push(MethodRun {
            key,
            name,
            stats_all: eval.and_then(|e| e.stats),
            stats_parked: ErrorStats::from_errors(&parked_errors),
            per_point: per_point_errors.iter().map(|v| ErrorStats::from_errors(v)).collect(),
            parked_errors,
            errors,
            poses,
            outside_area: stats.outside_area,
            no_fix: stats.no_fix.iter().map(|n| n.1).sum(),
        });
    }
    if methods.iter().any(|m| m.parked_errors.is_empty()) {
        return Err(Error::NotEnoughData("a method made no estimate while parked".into()));
    }
    Ok(Localization {
        seed,
        beacons: s.beacons.iter().map(|b| (b.id.to_string(), b.position)).collect(),
        models: cfg.beacons.iter().zip(&resolved).map(|(b, r)| (b.true_model, r.0, r.1)).collect(),
        walls: setup::map_walls(cfg),
        area: cfg.area,
        points: truth.parked.clone(),
        truth: s.truth.iter().map(|t| (t.t_s, t.x_m, t.y_m)).collect(),
        methods,
    })
}

const METHOD_COLORS: [plotters::style::RGBColor; 4] = [colors::ORANGE, colors::BLUE, colors::GREEN, colors::PURPLE];

fn base_series(r: &Localization) -> Vec<Series> {
    let walls: Vec<(f64, f64)> = r.walls.iter().flat_map(|(a, b)| [(a.x, a.y), (b.x, b.y)]).collect();
    let beacons: Vec<(f64, f64)> = r.beacons.iter().map(|b| (b.1.x, b.1.y)).collect();
    let names: Vec<String> = r.beacons.iter().map(|b| format!("  {}", b.0)).collect();
    vec![
        Series::new("walls / area", colors::BLACK, Style::Segments(3), walls),
        Series::new("beacons", colors::RED, Style::Triangles(10), beacons.clone()),
        Series::unlabelled(colors::RED, Style::Text(names, 18), beacons),
    ]
}

fn view(r: &Localization, margin: f64) -> ((f64, f64), (f64, f64)) {
    let (lo, hi) = r.area;
    ((lo.x - margin, hi.x + margin), (lo.y - margin, hi.y + margin))
}

fn inside(p: (f64, f64), v: ((f64, f64), (f64, f64))) -> bool {
    p.0 >= v.0 .0 && p.0 <= v.0 .1 && p.1 >= v.1 .0 && p.1 <= v.1 .1
}

fn point_chart(r: &Localization, k: usize, v: ((f64, f64), (f64, f64)), title: String) -> Chart {
    let (t0, t1, p) = r.points[k];
    let mut series = base_series(r);
    let mut off = 0usize;
    for (i, m) in r.methods.iter().enumerate() {
        let est: Vec<(f64, f64)> =
            m.poses.iter().filter(|e| e.t_s >= t0 && e.t_s <= t1).map(|e| (e.x_m, e.y_m)).collect();
        off += est.iter().filter(|&&q| !inside(q, v)).count();
        let shown: Vec<(f64, f64)> = est.into_iter().filter(|&q| inside(q, v)).collect();
        series.push(Series::new(m.name, METHOD_COLORS[i % METHOD_COLORS.len()], Style::Dots(4, 0.75), shown));
    }
    series.push(Series::new("true point", colors::BLACK, Style::Crosses(12), vec![(p.x, p.y)]));
    let title = if off > 0 { format!("{title} ({off} off the plot)") } else { title };
    Chart { title, x_label: "x [m]".into(), y_label: "y [m]".into(), x_range: v.0, y_range: v.1, series, legend: Legend::None }
}

/// Writes the report folder: the CSVs, one scatter per point plus a grid of
/// all of them, the error CDFs, the map, and `report.md`.
pub fn write(r: &Localization, spread: Option<&SeedSpread>, dir: &Path) -> Result<Outcome> {
    report::create_dir(dir)?;
    let mut files = write_csvs(r, dir)?;
    files.extend(write_point_plots(r, dir)?);
    files.extend(write_cdf_plot(r, dir)?);
    files.extend(write_map_plot(r, dir)?);
    let p = dir.join("report.md");
    report::write_file(&p, report_md(r, spread)?.as_bytes())?;
    files.push(p);
    Ok(Outcome { name: Localization::NAME, title: Localization::TITLE, headline: headline(r), files })
}

/// `beacons.csv`, `truth.csv`, `estimates.csv`, `per_point.csv` and
/// `error_cdf.csv`, in that order.
fn write_csvs(r: &Localization, dir: &Path) -> Result<Vec<PathBuf>> {
    let mut b = Csv::new(&["id", "x", "y", "true_rssi_at_1m", "true_exponent", "fitted_rssi_at_1m", "fitted_exponent", "fitted_from"]);
    for ((id, p), (t, f, src)) in r.beacons.iter().zip(&r.models) {
        b.row(vec![id.clone(), num(p.x), num(p.y), num(t.rssi_at_1m_dbm), num(t.path_loss_exponent), num(f.rssi_at_1m_dbm), num(f.path_loss_exponent), src.to_string()]);
    }
    let mut tr = Csv::new(&["t", "x", "y"]);
    for &(t, x, y) in &r.truth {
        tr.row(vec![num(t), num(x), num(y)]);
    }
    let mut cdf = Csv::new(&["method", "error_m", "fraction"]);
    for m in &r.methods {
        for (e, f) in ecdf(&m.parked_errors) {
            cdf.row(vec![m.key.to_string(), num(e), num(f)]);
        }
    }
    Ok(vec![
        b.write(&dir.join("beacons.csv"))?,
        tr.write(&dir.join("truth.csv"))?,
        estimates_csv(r).write(&dir.join("estimates.csv"))?,
        per_point_csv(r).write(&dir.join("per_point.csv"))?,
        cdf.write(&dir.join("error_cdf.csv"))?,
    ])
}

/// Every estimate with the point it was made at and its error, if scored.
fn estimates_csv(r: &Localization) -> Csv {
    let point_of = |t: f64| r.points.iter().position(|p| t >= p.0 && t <= p.1);
    let mut est = Csv::new(&["method", "t", "x", "y", "point", "error_m"]);
    for m in &r.methods {
        let mut errs = m.errors.iter().peekable();
        for p in &m.poses {
            // `errors` holds the scored estimates in input order.
            let err = match errs.peek() {
                Some(e) if e.0 == p.t_s => errs.next().map(|e| e.1),
                _ => None,
            };
            est.row(vec![
                m.key.to_string(),
                num(p.t_s),
                num(p.x_m),
                num(p.y_m),
                point_of(p.t_s).map(|k| (k + 1).to_string()).unwrap_or_default(),
                err.map(num).unwrap_or_default(),
            ]);
        }
    }
    est
}

/// Per point and method: the error statistics while parked there.
fn per_point_csv(r: &Localization) -> Csv {
    let mut pp = Csv::new(&["point", "x", "y", "method", "n", "mean_m", "median_m", "p90_m", "max_m"]);
    for (k, (_, _, p)) in r.points.iter().enumerate() {
        for m in &r.methods {
            let s = m.per_point[k];
            pp.row(vec![
                (k + 1).to_string(),
                num(p.x),
                num(p.y),
                m.key.to_string(),
                s.map(|s| s.count).unwrap_or(0).to_string(),
                s.map(|s| num(s.mean_m)).unwrap_or_default(),
                s.map(|s| num(s.median_m)).unwrap_or_default(),
                s.map(|s| num(s.p90_m)).unwrap_or_default(),
                s.map(|s| num(s.max_m)).unwrap_or_default(),
            ]);
        }
    }
    pp
}

/// One scatter per point (`point_NN`), then all of them in `points_grid`.
fn write_point_plots(r: &Localization, dir: &Path) -> Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    let v = view(r, 1.5);
    for k in 0..r.points.len() {
        let p = r.points[k].2;
        let mut c = point_chart(r, k, v, format!("Point {} at ({:.1}, {:.1}) m", k + 1, p.x, p.y));
        c.legend = Legend::UpperRight;
        files.extend(plot::save(&Figure::single(c, 900, 760), dir, &format!("point_{:02}", k + 1))?);
    }
    let mut grid: Vec<Chart> = (0..r.points.len()).map(|k| point_chart(r, k, v, format!("point {}", k + 1))).collect();
    // The last cell of the grid is the legend's home: a chart with the series names only.
    let mut key = point_chart(r, 0, v, "legend".into());
    for s in &mut key.series {
        s.points.retain(|_| false);
    }
    key.title = "key".into();
    key.legend = Legend::UpperLeft;
    grid.push(key);
    files.extend(plot::save(&Figure { width: 1800, height: 2000, cols: 3, panels: grid }, dir, "points_grid")?);
    Ok(files)
}

/// The parked errors' CDF per method, as step curves (`error_cdf`).
fn write_cdf_plot(r: &Localization, dir: &Path) -> Result<Vec<PathBuf>> {
    let mut cdf_series = Vec::new();
    for (i, m) in r.methods.iter().enumerate() {
        // A step curve: each sample raises the fraction where it lies.
        let mut steps = vec![(0.0, 0.0)];
        let mut prev = 0.0;
        for (e, f) in ecdf(&m.parked_errors) {
            steps.push((e, prev));
            steps.push((e, f));
            prev = f;
        }
        cdf_series.push(Series::new(m.name, METHOD_COLORS[i % METHOD_COLORS.len()], Style::Line(3), steps));
    }
    let max_err = r.methods.iter().filter_map(|m| m.stats_parked.map(|s| s.max_m)).fold(0.0, f64::max);
    let cdf_chart = Chart::fitted(
        "Position error CDF, parked at the 11 points",
        "position error [m]",
        "fraction of estimates",
        cdf_series,
        0.0,
    )
    .with_ranges((0.0, (1.03 * max_err).clamp(1.0, 20.0)), (0.0, 1.02))
    .with_legend(Legend::LowerRight);
    plot::save(&Figure::single(cdf_chart, 1000, 650), dir, "error_cdf")
}

/// The true and estimated tracks: trilateration's fixes and the particle
/// filter's tracks side by side (`map`).
fn write_map_plot(r: &Localization, dir: &Path) -> Result<Vec<PathBuf>> {
    // Room above the area for the legend.
    let mv = {
        let v = view(r, 0.8);
        (v.0, (v.1 .0, v.1 .1 + 2.2))
    };
    let map_panel = |title: &str, pf: bool| {
        let mut map = base_series(r);
        map.insert(0, Series::new("true track", colors::BLACK, Style::Dashed(2), r.truth.iter().map(|t| (t.1, t.2)).collect()));
        for (i, m) in r.methods.iter().enumerate() {
            if m.key.starts_with("pf") != pf {
                continue;
            }
            let pts: Vec<(f64, f64)> = m.poses.iter().map(|e| (e.x_m, e.y_m)).filter(|&q| inside(q, mv)).collect();
            let style = if pf { Style::Line(2) } else { Style::Dots(3, 0.5) };
            map.push(Series::new(m.name, METHOD_COLORS[i % METHOD_COLORS.len()], style, pts));
        }
        map.push(Series::new("parked points", colors::BLACK, Style::Crosses(10), r.points.iter().map(|p| (p.2.x, p.2.y)).collect()));
        Chart { title: title.into(), x_label: "x [m]".into(), y_label: "y [m]".into(), x_range: mv.0, y_range: mv.1, series: map, legend: Legend::UpperRight }
    };
    let panels = vec![map_panel("Trilateration fixes (once per second)", false), map_panel("Particle filter tracks", true)];
    plot::save(&Figure { width: 1800, height: 860, cols: 2, panels }, dir, "map")
}

/// `report.md`: the setup, the models, the error tables and the figures.
fn report_md(r: &Localization, spread: Option<&SeedSpread>) -> Result<String> {
    let mut md = String::new();
    let _ = writeln!(md, "# Localization at the 11 points (thesis 5.5), simulated\n");
    // The report text names the pipeline as it did before the re-layout, so
    // that reports stay byte-identical across it (issue 12).
    let _ = writeln!(
        md,
        "The simulated lab (seed {}): beacons {}, the robot parked for 20 s at each of {} points. Pipeline: `beaconloc::locate` with the alpha-beta filter (0.35 / 0.02), Gauss-Newton trilateration once per second, the particle filter with 2000 particles and the RSSI likelihood (the `beaconloc locate` defaults). Errors against the interpolated ground truth (`beaconloc::metrics`).\n",
        r.seed,
        r.beacons.iter().map(|b| b.0.as_str()).collect::<Vec<_>>().join(", "),
        r.points.len()
    );
    md_models(&mut md, r)?;
    md_overall_errors(&mut md, r);
    if let Some(sp) = spread {
        md_seed_spread(&mut md, sp);
    }
    md_per_point(&mut md, r);
    let _ = writeln!(md, "\nThe thesis: with the fitted models trilateration scattered far outside the map; the hand-tuned a = 50, b = 50 gave a tighter scatter; the particle filter published fewer points (only after motion).\n");
    md.push_str(&report::md_figure("points_grid", "Estimates while parked at each point (one panel per point; per-point files point_01 ... point_11)"));
    md.push('\n');
    md.push_str(&report::md_figure("error_cdf", "Error CDFs over the parked estimates"));
    md.push('\n');
    md.push_str(&report::md_figure("map", "True and estimated tracks"));
    md.push_str("\nData: `estimates.csv`, `per_point.csv`, `error_cdf.csv`, `truth.csv`, `beacons.csv`.\n");
    Ok(md)
}

/// The path-loss models section: true, fitted and hand-tuned.
fn md_models(md: &mut String, r: &Localization) -> Result<()> {
    let _ = writeln!(md, "## Path-loss models\n");
    let rows: Vec<Vec<String>> = r
        .beacons
        .iter()
        .zip(&r.models)
        .map(|((id, _), (t, f, src))| {
            vec![id.clone(), format!("{:.2} / {:.3}", t.rssi_at_1m_dbm, t.path_loss_exponent), format!("{:.2} / {:.3}", f.rssi_at_1m_dbm, f.path_loss_exponent), src.to_string()]
        })
        .collect();
    md.push_str(&md_table(&["beacon", "true A [dBm] / n", "fitted A [dBm] / n", "fitted from"], &rows));
    let h = hand_tuned()?;
    let _ = writeln!(md, "\nHand-tuned (a = 50, b = 50): A = {} dBm, n = {} for every beacon.\n", h.rssi_at_1m_dbm, h.path_loss_exponent);
    Ok(())
}

/// The error over all points, one row per method.
fn md_overall_errors(md: &mut String, r: &Localization) {
    let _ = writeln!(md, "## Error over all points, m\n");
    let stat_cells = |s: Option<ErrorStats>| match s {
        Some(s) => vec![s.count.to_string(), fixed(s.mean_m, 3), fixed(s.median_m, 3), fixed(s.p90_m, 3), fixed(s.max_m, 3)],
        None => vec!["0".into(), "-".into(), "-".into(), "-".into(), "-".into()],
    };
    let rows: Vec<Vec<String>> = r
        .methods
        .iter()
        .map(|m| {
            let mut row = vec![m.name.to_string()];
            row.extend(stat_cells(m.stats_parked));
            row.push(m.stats_all.map(|s| fixed(s.mean_m, 3)).unwrap_or_else(|| "-".into()));
            row.push(m.outside_area.to_string());
            row
        })
        .collect();
    md.push_str(&md_table(&["method", "estimates while parked", "mean", "median", "p90", "max", "mean over the whole run", "flagged outside the area"], &rows));
}

/// The mean parked error of each method at the other seeds.
fn md_seed_spread(md: &mut String, sp: &SeedSpread) {
    let _ = writeln!(md, "\nMean parked error at other seeds, m:\n");
    let mut head = vec!["method".to_string()];
    head.extend(sp.seeds.iter().map(|s| format!("seed {s}")));
    let head_ref: Vec<&str> = head.iter().map(|s| s.as_str()).collect();
    let rows: Vec<Vec<String>> = sp
        .means
        .iter()
        .map(|(name, v)| {
            let mut row = vec![name.to_string()];
            row.extend(v.iter().map(|x| fixed(*x, 3)));
            row
        })
        .collect();
    md.push_str(&md_table(&head_ref, &rows));
}

/// The error per point and method, each point linked to its scatter.
fn md_per_point(md: &mut String, r: &Localization) {
    let _ = writeln!(md, "\n## Error per point, m (mean / median / p90)\n");
    let mut head = vec!["point".to_string(), "true (x, y) [m]".into()];
    head.extend(r.methods.iter().map(|m| m.name.to_string()));
    let head_ref: Vec<&str> = head.iter().map(|s| s.as_str()).collect();
    let rows: Vec<Vec<String>> = r
        .points
        .iter()
        .enumerate()
        .map(|(k, (_, _, p))| {
            let mut row = vec![format!("[{}](point_{:02}.png)", k + 1, k + 1), format!("({:.1}, {:.1})", p.x, p.y)];
            row.extend(r.methods.iter().map(|m| match m.per_point[k] {
                Some(s) => format!("{:.2} / {:.2} / {:.2} (n = {})", s.mean_m, s.median_m, s.p90_m, s.count),
                None => "no estimate".into(),
            }));
            row
        })
        .collect();
    md.push_str(&md_table(&head_ref, &rows));
}

/// The summary line per method: its parked error statistics.
fn headline(r: &Localization) -> Vec<(String, String)> {
    r.methods
        .iter()
        .map(|m| {
            let s = m.stats_parked;
            (
                m.name.to_string(),
                s.map(|s| format!("mean {:.3} m, median {:.3} m, p90 {:.3} m over {} parked estimates", s.mean_m, s.median_m, s.p90_m, s.count))
                    .unwrap_or_else(|| "no estimate".into()),
            )
        })
        .collect()
}

impl Localization {
    const NAME: &'static str = "localization";
    const TITLE: &'static str = "Localization at the 11 points: trilateration (fitted, hand-tuned) and the particle filter (thesis 5.5)";
}

/// How many further seeds [`LocalizationExperiment`] runs for its seed-spread table.
pub const SPREAD_SEEDS: u64 = 4;

/// Experiment 5.5 on [`setup::lab_config`], plus the mean errors at the
/// [`SPREAD_SEEDS`] following seeds.
#[derive(Debug, Clone, Copy, Default)]
pub struct LocalizationExperiment;

impl Experiment for LocalizationExperiment {
    fn name(&self) -> &'static str {
        Localization::NAME
    }
    fn title(&self) -> &'static str {
        Localization::TITLE
    }
    fn run(&self, seed: u64, out_dir: &Path) -> Result<Outcome> {
        let cfg = setup::lab_config();
        let others: Vec<u64> = (1..=SPREAD_SEEDS).map(|i| seed.wrapping_add(i)).collect();
        write(&compute(&cfg, seed)?, Some(&seed_spread(&cfg, &others)?), out_dir)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn particle_filter_beats_hand_tuned_trilateration_at_two_seeds() {
        for seed in [1, 2] {
            let r = compute(&setup::lab_config(), seed).unwrap();
            assert_eq!(r.points.len(), 11);
            let mean = |key: &str| r.methods.iter().find(|m| m.key == key).unwrap().stats_parked.unwrap().mean_m;
            // With the fitted models; with the hand-tuned model the particle
            // filter inherits the model's bias and is no better (a finding
            // the report shows, not asserted either way).
            assert!(mean("pf-fitted") < 0.5 * mean("trilat-hand-tuned"), "seed {seed}: pf {} vs hand-tuned trilateration {}", mean("pf-fitted"), mean("trilat-hand-tuned"));
            assert!(mean("pf-fitted") < 0.6, "seed {seed}: pf {}", mean("pf-fitted"));
            for m in &r.methods {
                assert!(m.per_point.iter().all(|s| s.is_some()), "{} has a point without estimates", m.key);
                // Every estimate inside a parked interval is scored against the point.
                let n: usize = m.per_point.iter().map(|s| s.unwrap().count).sum();
                assert_eq!(n, m.parked_errors.len());
            }
        }
    }
}
