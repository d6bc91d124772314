//! The radio-map experiment: the particle filter on a radio map learned
//! from the survey, beside the same filter on path loss and k-NN on the
//! same survey, on every simulator preset that has a survey, several
//! seeds; then the survey spacing swept on one building.
//!
//! Everything runs with `beaconloc locate`'s defaults: the "default" row is
//! what `locate --method pf` picks by itself ([`choose_model`]), the
//! "radio map" row forces the map, "path loss" forces path loss.
//!
//! Reference: Ferris, Haehnel and Fox, RSS 2006; thesis section 3.1
//! (fingerprinting) and 3.3 (the particle filter).

use std::fmt::Write as _;
use std::path::Path;
use std::sync::Arc;

use beaconloc::pipeline::metrics;
use beaconloc::pipeline::{self, choose_model, resolve_models, Calibrate, LocateConfig, Method};
use beaconloc::radiomap::{survey, MapConfig, RssiMap};
use beaconloc::sim::{self, SimConfig};
use beaconloc::{FilterSpec, PathLossModel, Scenario};

use crate::plot::{self, colors, Chart, Figure, Legend, Series, Style};
use crate::report::{self, md_table, num, Csv};
use crate::random_walk::{WalkSizes, SPEEDS, WALKS};
use crate::{setup, Experiment, Outcome, Result, Scale};

/// The methods compared, in report order.
pub const METHODS: [&str; 5] = ["knn3", "wknn3", "pf path loss", "pf radio map", "pf default"];

/// The presets with a survey, in report order.
pub const PRESETS: [&str; 4] = ["thesis-lab", "office", "warehouse", "twin-rooms"];

/// One run: a preset, a seed, and each method's mean error.
#[derive(Debug, Clone, PartialEq)]
pub struct RunResult {
    /// The preset.
    pub preset: String,
    /// Survey spacing, m.
    pub spacing_m: f64,
    /// The simulation's and filter's seed.
    pub seed: u64,
    /// Mean error per method of [`METHODS`] (`None`: no estimate scored).
    pub mean_m: Vec<Option<f64>>,
    /// What the default picked.
    pub default_choice: String,
}

/// The experiment's numbers.
#[derive(Debug, Clone, PartialEq)]
pub struct RadioMapResults {
    /// Every preset at its own spacing, each seed.
    pub presets: Vec<RunResult>,
    /// The spacing sweep on [`SWEEP_PRESET`].
    pub sweep: Vec<RunResult>,
    /// The odometry section ([`crate::odometry`]).
    pub odometry: Vec<crate::odometry::OdoRow>,
    /// The odometry-error sweep ([`crate::odometry::sweep`]).
    pub odometry_sweep: Vec<crate::odometry::SweepRow>,
    /// Drives per level of the sweep.
    pub odometry_sweep_drives: u64,
    /// Self- vs manual survey ([`crate::surveys`]).
    pub surveys: Option<crate::surveys::SurveyComparison>,
    /// The random-walk sweep and its sigmas ([`crate::random_walk`]).
    pub random_walk: (Vec<crate::random_walk::WalkRun>, Vec<f64>),
}

/// The building the spacing sweep runs on.
pub const SWEEP_PRESET: &str = "office";
/// Survey spacings of the sweep, m.
pub const SPACINGS_M: [f64; 4] = [0.5, 1.0, 2.0, 4.0];

/// The scenario's per-beacon path-loss models as `locate` resolves them.
pub(crate) fn models_of(s: &Scenario) -> Vec<PathLossModel> {
    resolve_models(s, PathLossModel::DEFAULT, Calibrate::PerBeacon).into_iter().map(|(m, _)| m).collect()
}

/// Mean error of `method` with `cfg` on `s`.
fn mean_error(s: &Scenario, method: Method, models: &[PathLossModel], cfg: &LocateConfig) -> Result<Option<f64>> {
    let (poses, _) = pipeline::locate(s, method, models, cfg, &mut ())?;
    let eval = metrics::evaluate(&s.truth, &poses);
    Ok(eval.values().next().and_then(|e| e.stats).map(|st| st.mean_m))
}

/// Runs every method on preset `cfg` (named `preset`) with `seed`.
pub fn run_one(preset: &str, cfg: &SimConfig, seed: u64) -> Result<RunResult> {
    let noise = setup::odometry_noise()?;
    let (s, _) = sim::simulate(cfg, &noise, &mut beaconloc::seeded_rng(seed))?;
    let models = models_of(&s);
    let lc = setup::locate_config(FilterSpec::default(), seed)?;
    let mut mean_m = Vec::new();
    for k in ["knn3", "wknn3"] {
        mean_m.push(mean_error(&s, k.parse()?, &models, &lc)?);
    }
    mean_m.push(mean_error(&s, Method::ParticleFilter, &models, &lc)?);
    let (points, _) = survey::from_fingerprints(&s.fingerprints, s.beacons.len());
    let map = Arc::new(RssiMap::fit(&s.beacons, &models, &points, &MapConfig::default())?);
    let mut forced = lc.clone();
    forced.pf.radio_map = Some(map);
    mean_m.push(mean_error(&s, Method::ParticleFilter, &models, &forced)?);
    let choice = choose_model(&s, &models, &lc)?;
    let mut dflt = lc.clone();
    dflt.pf.radio_map = choice.map.clone();
    mean_m.push(mean_error(&s, Method::ParticleFilter, &models, &dflt)?);
    Ok(RunResult {
        preset: preset.into(),
        spacing_m: cfg.fingerprint_spacing_m.unwrap_or(f64::NAN),
        seed,
        mean_m,
        default_choice: if choice.map.is_some() { "radio map".into() } else { "path loss".into() },
    })
}

/// How much of the experiment to run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sizes<'a> {
    /// Seeds per preset.
    pub n_seeds: u64,
    /// The presets.
    pub presets: &'a [&'a str],
    /// Run the spacing sweep.
    pub spacing_sweep: bool,
    /// Drives of the odometry section (0: none).
    pub odometry_drives: u64,
    /// Drives per level of the odometry-error sweep (0: none).
    pub odometry_sweep_drives: u64,
    /// The sweep's levels: (wheel radius error, track error).
    pub odometry_sweep_levels: &'a [(f64, f64)],
    /// Drives of the self- vs manual-survey section (0: none).
    pub survey_drives: u64,
    /// The random-walk sweep ([`crate::random_walk`]; `None`: none).
    pub random_walk: Option<crate::random_walk::WalkSizes<'a>>,
}

/// Runs the experiment: seeds `seed..seed + n_seeds` on the presets, and
/// the sweeps and kidnap-twins sections with the first seed.
pub fn compute(seed: u64, z: Sizes) -> Result<RadioMapResults> {
    let mut jobs = Vec::new();
    for &p in z.presets {
        for k in 0..z.n_seeds {
            jobs.push((p.to_string(), sim::preset(p)?, seed + k));
        }
    }
    let presets = crate::par_map(&jobs, |(p, c, s)| run_one(p, c, *s))?;
    let mut sweep_jobs = Vec::new();
    if z.spacing_sweep {
        for h in SPACINGS_M {
            let mut c = sim::preset(SWEEP_PRESET)?;
            c.fingerprint_spacing_m = Some(h);
            sweep_jobs.push((SWEEP_PRESET.to_string(), c, seed));
        }
    }
    let sweep = crate::par_map(&sweep_jobs, |(p, c, s)| run_one(p, c, *s))?;
    let mut r = RadioMapResults { presets, sweep, odometry: Vec::new(), odometry_sweep: Vec::new(), odometry_sweep_drives: z.odometry_sweep_drives, surveys: None, random_walk: (Vec::new(), Vec::new()) };
    if let Some(w) = z.random_walk {
        r.random_walk = (crate::random_walk::compute(seed, w)?, w.walks.to_vec());
    }
    if z.odometry_drives + z.odometry_sweep_drives + z.survey_drives == 0 {
        return Ok(r);
    }
    // kidnap-twins' self-surveyed map, as the kidnapped experiment learns it.
    let (twins, n_points) = crate::kidnapped::learn_map(&crate::kidnap_trials::normal_drive(crate::kidnapped::SURVEY_SEED, 360.0)?)?;
    if z.odometry_drives > 0 {
        r.odometry = crate::odometry::compute(seed, z.odometry_drives, &twins)?;
    }
    if z.odometry_sweep_drives > 0 {
        r.odometry_sweep = crate::odometry::sweep(seed, z.odometry_sweep_drives, &twins, z.odometry_sweep_levels)?;
    }
    if z.survey_drives > 0 {
        r.surveys = Some(crate::surveys::compute(seed, z.survey_drives, (&twins, n_points))?);
    }
    Ok(r)
}

/// Mean over runs of method `m` (runs without a value left out).
fn mean_of(runs: &[&RunResult], m: usize) -> Option<f64> {
    let v: Vec<f64> = runs.iter().filter_map(|r| r.mean_m[m]).collect();
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

/// Writes `report.md` and the CSVs.
pub fn write(r: &RadioMapResults, dir: &Path, seed: u64, n_seeds: u64) -> Result<Outcome> {
    report::create_dir(dir)?;
    let mut files = Vec::new();
    let mut header = vec!["preset", "spacing_m", "seed"];
    header.extend(METHODS);
    header.push("default_choice");
    let mut csv = Csv::new(&header);
    for run in r.presets.iter().chain(&r.sweep) {
        let mut row = vec![run.preset.clone(), num(run.spacing_m), run.seed.to_string()];
        row.extend(run.mean_m.iter().map(|v| v.map_or(String::new(), num)));
        row.push(run.default_choice.clone());
        csv.row(row);
    }
    files.push(csv.write(&dir.join("runs.csv"))?);
    let mut md = String::new();
    let _ = writeln!(md, "# The particle filter on a learned radio map\n");
    let _ = writeln!(md, "Made by `beaconloc experiment radiomap --seed {seed}`: {n_seeds} seeds ({seed}..{}) per preset, `locate`'s defaults, no walls given to any method. Mean error in m over each run; the ratio is PF (default) over kNN3 on the same survey.\n", seed + n_seeds - 1);
    let mut rows = Vec::new();
    let mut headline = Vec::new();
    for p in PRESETS.into_iter().filter(|p| r.presets.iter().any(|x| x.preset == *p)) {
        let runs: Vec<&RunResult> = r.presets.iter().filter(|x| x.preset == p).collect();
        let means: Vec<Option<f64>> = (0..METHODS.len()).map(|m| mean_of(&runs, m)).collect();
        let ratio = match (means[4], means[0]) {
            (Some(a), Some(b)) if b > 0.0 => Some(a / b),
            _ => None,
        };
        let picked = runs.iter().filter(|x| x.default_choice == "radio map").count();
        let mut row = vec![p.to_string()];
        row.extend(means.iter().map(|v| v.map_or("-".into(), |x| format!("{x:.3}"))));
        row.push(ratio.map_or("-".into(), |x| format!("{x:.2}")));
        row.push(format!("{picked}/{}", runs.len()));
        rows.push(row);
        if let Some(x) = ratio {
            headline.push((format!("{p}: PF (default) / kNN3"), format!("{x:.2}")));
        }
    }
    let mut head: Vec<&str> = vec!["preset"];
    head.extend(METHODS);
    head.extend(["PF default / kNN3", "map chosen"]);
    md.push_str(&md_table(&head, &rows));
    if !r.sweep.is_empty() {
        let _ = writeln!(md, "\n## Survey spacing ({SWEEP_PRESET}, seed {seed})\n");
        let rows: Vec<Vec<String>> = r
            .sweep
            .iter()
            .map(|run| {
                let mut row = vec![format!("{} m", run.spacing_m)];
                row.extend(run.mean_m.iter().map(|v| v.map_or("-".into(), |x| format!("{x:.3}"))));
                row.push(run.default_choice.clone());
                row
            })
            .collect();
        let mut head: Vec<&str> = vec!["spacing"];
        head.extend(METHODS);
        head.push("default chose");
        md.push_str(&md_table(&head, &rows));
    }
    md_odometry(&mut md, &r.odometry, &mut headline);
    if !r.odometry.is_empty() {
        let mut c = Csv::new(&["seed", "driven_m", "fused_perfect_m", "fused_biased_m", "fused_calibrated_m", "ble_perfect_m", "ble_biased_m", "wheel_radius_error", "track_error", "truth_fed_wheel_radius_error", "truth_fed_track_error"]);
        for o in &r.odometry {
            let g = |f: fn(&beaconloc::pf::OdometryGains) -> f64| o.gains.as_ref().map_or(String::new(), |g| num(f(g)));
            let mut row = vec![o.seed.to_string(), num(o.driven_m)];
            row.extend(o.fused_m.iter().chain(&o.ble_m).map(|v| num(*v)));
            row.push(g(|g| g.wheel_radius_error()));
            row.push(g(|g| g.track_error()));
            row.push(num(o.truth_fed.wheel_radius_error()));
            row.push(num(o.truth_fed.track_error()));
            c.row(row);
        }
        files.push(c.write(&dir.join("odometry.csv"))?);
    }
    if !r.odometry_sweep.is_empty() {
        let n = r.odometry_sweep_drives;
        files.push(crate::odometry::write_sweep(&r.odometry_sweep, n, seed, &mut md, dir)?);
    }
    if let Some(c) = &r.surveys {
        files.push(crate::surveys::write(c, &mut md, &mut headline, dir)?);
    }
    if !r.random_walk.0.is_empty() {
        files.push(crate::random_walk::write(&r.random_walk.0, &r.random_walk.1, &mut md, dir)?);
    }
    files.extend(plot_errors(r, dir)?);
    let _ = writeln!(md, "\n![mean error per preset and method](errors.png)");
    let path = dir.join("report.md");
    report::write_file(&path, md.as_bytes())?;
    files.push(path);
    Ok(Outcome { name: "radiomap", title: "PF on a learned radio map vs path loss vs kNN (beyond the thesis)", headline, files })
}

/// The odometry section of report.md.
fn md_odometry(md: &mut String, rows: &[crate::odometry::OdoRow], headline: &mut Vec<(String, String)>) {
    use crate::odometry::{READ_AFTER_M, TRACK_ERROR, WHEEL_RADIUS_ERROR};
    if rows.is_empty() {
        return;
    }
    let _ = writeln!(
        md,
        "\n## Odometry that calibrates itself\n\nkidnap-twins drives of about {READ_AFTER_M} m (seeds {}..{}), the self-surveyed radio map, the known start; the odometry's wheel radius assumed {:.0} % and its track {:.0} % too large (plus the thesis's random odometry noise). Mean error in m; the scales are the calibrating fused filter's after {READ_AFTER_M} m, as errors of the radius and track.\n",
        rows[0].seed,
        rows[rows.len() - 1].seed,
        100.0 * WHEEL_RADIUS_ERROR,
        100.0 * TRACK_ERROR
    );
    let f = |v: f64| format!("{v:.3}");
    let pct = |v: Option<f64>| v.map_or("-".into(), |x| format!("{:+.1} %", 100.0 * x));
    let mut table: Vec<Vec<String>> = rows
        .iter()
        .map(|o| {
            vec![
                o.seed.to_string(),
                format!("{:.0}", o.driven_m),
                f(o.fused_m[0]),
                f(o.fused_m[1]),
                f(o.fused_m[2]),
                f(o.ble_m[0]),
                f(o.ble_m[1]),
                pct(o.gains.map(|g| g.wheel_radius_error())),
                pct(o.gains.map(|g| g.track_error())),
                pct(Some(o.truth_fed.wheel_radius_error())),
                pct(Some(o.truth_fed.track_error())),
            ]
        })
        .collect();
    let n = rows.len() as f64;
    let mean = |k: fn(&crate::odometry::OdoRow) -> f64| rows.iter().map(k).sum::<f64>() / n;
    let (fp, fb, fc) = (mean(|o| o.fused_m[0]), mean(|o| o.fused_m[1]), mean(|o| o.fused_m[2]));
    let (bp, bb) = (mean(|o| o.ble_m[0]), mean(|o| o.ble_m[1]));
    let er: Vec<f64> = rows.iter().filter_map(|o| o.gains.map(|g| (g.wheel_radius_error() - WHEEL_RADIUS_ERROR).abs())).collect();
    let et: Vec<f64> = rows.iter().filter_map(|o| o.gains.map(|g| (g.track_error() - TRACK_ERROR).abs())).collect();
    let within = |v: &[f64], tol: f64| v.iter().filter(|&&x| x <= tol).count();
    let tr: Vec<f64> = rows.iter().map(|o| (o.truth_fed.wheel_radius_error() - WHEEL_RADIUS_ERROR).abs()).collect();
    let tt: Vec<f64> = rows.iter().map(|o| (o.truth_fed.track_error() - TRACK_ERROR).abs()).collect();
    table.push(vec!["mean".into(), format!("{:.0}", mean(|o| o.driven_m)), f(fp), f(fb), f(fc), f(bp), f(bb), "".into(), "".into(), "".into(), "".into()]);
    md.push_str(&md_table(
        &["seed", "driven [m]", "fused, perfect odometry", "fused, biased", "fused, biased, calibrating", "BLE PF, perfect", "BLE PF, biased", "radius error found", "track error found", "radius, fed the truth", "track, fed the truth"],
        &table,
    ));
    let _ = writeln!(
        md,
        "\nBiased over perfect odometry: fused {:.2} (calibrating: {:.2}), BLE PF {:.2}. Scales after {READ_AFTER_M} m: radius within 1 % of the truth in {} of {}, track within 3 % in {} of {} (mean absolute error {:.1} % and {:.1} %).",
        fb / fp,
        fc / fp,
        bb / bp,
        within(&er, 0.01),
        er.len(),
        within(&et, 0.03),
        et.len(),
        100.0 * er.iter().sum::<f64>() / er.len().max(1) as f64,
        100.0 * et.iter().sum::<f64>() / et.len().max(1) as f64,
    );
    let _ = writeln!(
        md,
        "\nThe same calibrator fed the true poses (the last two columns: what the random odometry noise alone leaves, see `odometry::truth_fed_gains`): radius within 1 % in {} of {}, track within 3 % in {} of {} (mean absolute error {:.1} % and {:.1} %).",
        within(&tr, 0.01),
        tr.len(),
        within(&tt, 0.03),
        tt.len(),
        100.0 * tr.iter().sum::<f64>() / tr.len().max(1) as f64,
        100.0 * tt.iter().sum::<f64>() / tt.len().max(1) as f64,
    );
    headline.push(("fused error, biased odometry calibrating / perfect".into(), format!("{:.2}", fc / fp)));
    headline.push(("BLE PF error, biased / perfect odometry".into(), format!("{:.2}", bb / bp)));
}

/// `errors.png` / `.svg`: each method's mean error (over seeds) per preset,
/// presets along x in report order.
fn plot_errors(r: &RadioMapResults, dir: &Path) -> Result<Vec<std::path::PathBuf>> {
    let presets: Vec<&str> = PRESETS.into_iter().filter(|p| r.presets.iter().any(|x| x.preset == *p)).collect();
    let palette = [colors::GREY, colors::BROWN, colors::ORANGE, colors::BLUE, colors::GREEN];
    let series: Vec<Series> = METHODS
        .iter()
        .enumerate()
        .map(|(m, name)| {
            let pts = presets
                .iter()
                .enumerate()
                .filter_map(|(i, p)| mean_of(&r.presets.iter().filter(|x| x.preset == *p).collect::<Vec<_>>(), m).map(|v| (i as f64 + 0.12 * m as f64 - 0.24, v)))
                .collect();
            Series::new(*name, palette[m], Style::Bars(0.1), pts)
        })
        .collect();
    let title = format!("Mean error per preset ({}), no walls given", presets.join(", "));
    let chart = Chart::fitted(title, "preset (report order)", "mean error, m", series, 0.05).with_legend(Legend::UpperLeft);
    plot::save(&Figure::single(chart, 1000, 560), dir, "errors")
}

/// `beaconloc experiment radiomap`.
pub struct RadioMapExperiment;

impl Experiment for RadioMapExperiment {
    fn name(&self) -> &'static str {
        "radiomap"
    }
    fn title(&self) -> &'static str {
        "PF on a learned radio map vs path loss vs kNN (beyond the thesis)"
    }
    fn run(&self, seed: u64, out_dir: &Path) -> Result<Outcome> {
        self.run_scaled(seed, out_dir, Scale::Full)
    }
    fn run_scaled(&self, seed: u64, out_dir: &Path, scale: Scale) -> Result<Outcome> {
        // Quick: one seed of the two small buildings, no spacing sweep, one
        // drive of each kidnap-twins section, one level of the odometry sweep.
        let z = match scale {
            Scale::Full => Sizes {
                n_seeds: 5,
                presets: &PRESETS,
                spacing_sweep: true,
                odometry_drives: 10,
                odometry_sweep_drives: 3,
                odometry_sweep_levels: &crate::odometry::SWEEP_LEVELS,
                survey_drives: 5,
                random_walk: Some(WalkSizes { presets: &PRESETS, speeds: &SPEEDS, walks: &WALKS, n_seeds: 3 }),
            },
            Scale::Quick => Sizes {
                n_seeds: 1,
                presets: &["thesis-lab", "twin-rooms"],
                spacing_sweep: false,
                odometry_drives: 1,
                odometry_sweep_drives: 1,
                odometry_sweep_levels: &crate::odometry::QUICK_SWEEP_LEVELS,
                survey_drives: 1,
                random_walk: Some(WalkSizes { presets: &["thesis-lab"], speeds: &[1.0], walks: &[0.3, 1.0], n_seeds: 1 }),
            },
        };
        let r = compute(seed, z)?;
        write(&r, out_dir, seed, z.n_seeds)
    }
}
