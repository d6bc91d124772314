//! # beaconloc-experiments: the thesis's chapter-5 experiments, simulated
//!
//! Each experiment is a pure computation on simulated data (the simulator
//! and estimators of [`beaconloc`]) that returns its numbers, plus a writer
//! that turns them into a report folder: a CSV behind every plot, PNG and
//! SVG plots, and a `report.md` with the numbers.
//!
//! | name | thesis | what |
//! |---|---|---|
//! | `rssi-variability` | 5.2 | RSSI time series and histogram at 1 m and 5 m |
//! | `rssi-vs-distance` | 5.3 | mean and spread per distance, fitted models, the flat region |
//! | `filters` | 5.4 | the 1 m -> 2 m -> 1 m step through every RSSI filter |
//! | `localization` | 5.5 | trilateration (fitted and hand-tuned models) and the particle filter at the 11 points |
//! | `kidnapped` | 5.6 | laser AMCL, BLE, laser + BLE fused and an AMCL supervisor after a kidnapping between twin rooms |
//! | `radiomap` | beyond | the particle filter on a radio map learned from the survey vs path loss vs kNN, every preset with a survey |
//!
//! Experiments implement [`Experiment`] and are listed by [`registry`]; a
//! new one is a type with that trait and one line there. The same seed
//! gives byte-identical files.
//!
//! ```no_run
//! let dir = std::path::Path::new("report");
//! let outcomes = beaconloc_experiments::run("all", 1, dir).unwrap();
//! assert_eq!(outcomes.len(), beaconloc_experiments::registry().len());
//! ```
#![deny(missing_docs)]

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

pub mod distance;
pub mod filters;
pub mod heatmap;
pub mod kidnap_trials;
pub mod kidnapped;
pub mod localization;
pub mod odometry;
pub mod plot;
pub mod public_recordings;
pub mod radiomap;
pub mod random_walk;
pub mod recovery;
pub mod report;
pub mod setup;
pub mod stats;
pub mod surveys;
pub mod track;
pub mod variability;

/// Errors of the experiments.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The core library refused a configuration or its data.
    #[error(transparent)]
    Core(#[from] beaconloc::Error),
    /// Reading or writing a file failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// What went wrong.
        source: std::io::Error,
    },
    /// Drawing a plot failed.
    #[error("{}: plotting failed: {message}", path.display())]
    Plot {
        /// The plot's file.
        path: PathBuf,
        /// The backend's message.
        message: String,
    },
    /// The simulation gave too little data for the experiment.
    #[error("not enough data: {0}")]
    NotEnoughData(String),
    /// No experiment has this name.
    #[error("unknown experiment `{given}` (valid: {valid})")]
    UnknownExperiment {
        /// The name asked for.
        given: String,
        /// The valid names, comma separated.
        valid: String,
    },
}

/// The crate's result type.
pub type Result<T> = std::result::Result<T, Error>;

/// Runs `f` on every job on every core;
/// results in job order, so the output does not depend on the thread count.
pub fn par_map<T: Sync, U: Send>(jobs: &[T], f: impl Fn(&T) -> Result<U> + Sync) -> Result<Vec<U>> {
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let next = std::sync::atomic::AtomicUsize::new(0);
    let slots: Vec<std::sync::Mutex<Option<Result<U>>>> = jobs.iter().map(|_| std::sync::Mutex::new(None)).collect();
    std::thread::scope(|sc| {
        for _ in 0..threads.clamp(1, jobs.len().max(1)) {
            sc.spawn(|| loop {
                let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let Some(job) = jobs.get(i) else { break };
                let r = f(job);
                if let Ok(mut slot) = slots[i].lock() {
                    *slot = Some(r);
                }
            });
        }
    });
    slots
        .into_iter()
        .map(|m| match m.into_inner() {
            Ok(Some(r)) => r,
            _ => Err(Error::NotEnoughData("a worker thread stopped without a result".into())),
        })
        .collect()
}


/// What an experiment wrote, for the top-level report.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// The experiment's name.
    pub name: &'static str,
    /// Its title.
    pub title: &'static str,
    /// The numbers worth a line in a summary: (what, value).
    pub headline: Vec<(String, String)>,
    /// Every file written, in the order written.
    pub files: Vec<PathBuf>,
}

/// One experiment: a name for the command line, a title, and a run that
/// writes its report folder.
pub trait Experiment: Sync {
    /// The name on the command line, e.g. `filters`.
    fn name(&self) -> &'static str;
    /// A one-line title with the thesis section.
    fn title(&self) -> &'static str;
    /// Runs with `seed` and writes the report folder `out_dir` (created).
    fn run(&self, seed: u64, out_dir: &Path) -> Result<Outcome>;
    /// [`Experiment::run`] at `scale`: experiments made of many runs do
    /// fewer with [`Scale::Quick`]; the others ignore it.
    fn run_scaled(&self, seed: u64, out_dir: &Path, scale: Scale) -> Result<Outcome> {
        let _ = scale;
        self.run(seed, out_dir)
    }
}

/// How much of an experiment to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scale {
    /// Everything, as the reports in the README were made.
    Full,
    /// A few seeds of the experiments made of many runs: a smoke test of
    /// the whole pipeline in seconds (numbers too noisy to quote).
    Quick,
}

/// Every experiment, in the thesis's order.
pub fn registry() -> Vec<&'static dyn Experiment> {
    vec![
        &variability::RssiVariability,
        &distance::RssiVsDistance,
        &filters::Filters,
        &localization::LocalizationExperiment,
        &kidnapped::KidnappedExperiment,
        &radiomap::RadioMapExperiment,
    ]
}

/// The names `run` accepts: every experiment's, then `all`.
pub fn names() -> Vec<&'static str> {
    let mut v: Vec<&'static str> = registry().iter().map(|e| e.name()).collect();
    v.push("all");
    v
}

/// The experiment called `name`, or [`Error::UnknownExperiment`] listing the valid names.
pub fn find(name: &str) -> Result<&'static dyn Experiment> {
    registry()
        .into_iter()
        .find(|e| e.name() == name)
        .ok_or_else(|| Error::UnknownExperiment { given: name.to_string(), valid: names().join(", ") })
}

/// Runs `name` (or every experiment, for `all`) with `seed` into `out_dir`.
/// `all` puts each experiment in a subfolder named after it and writes a
/// top-level `report.md` linking them.
pub fn run(name: &str, seed: u64, out_dir: &Path) -> Result<Vec<Outcome>> {
    run_observed(name, seed, out_dir, &mut |_, _| {})
}

/// [`run`], calling `observer(name, finished)` before (`false`) and after
/// (`true`) each experiment, for progress output.
pub fn run_observed(name: &str, seed: u64, out_dir: &Path, observer: &mut dyn FnMut(&str, bool)) -> Result<Vec<Outcome>> {
    run_scaled_observed(name, seed, out_dir, Scale::Full, observer)
}

/// [`run_observed`] at `scale`.
pub fn run_scaled_observed(name: &str, seed: u64, out_dir: &Path, scale: Scale, observer: &mut dyn FnMut(&str, bool)) -> Result<Vec<Outcome>> {
    if name != "all" {
        let e = find(name)?;
        observer(e.name(), false);
        let o = e.run_scaled(seed, out_dir, scale)?;
        observer(e.name(), true);
        return Ok(vec![o]);
    }
    report::create_dir(out_dir)?;
    let mut outcomes = Vec::new();
    for e in registry() {
        observer(e.name(), false);
        outcomes.push(e.run_scaled(seed, &out_dir.join(e.name()), scale)?);
        observer(e.name(), true);
    }
    let mut md = String::new();
    let _ = writeln!(md, "# The thesis's chapter-5 experiments, simulated (seed {seed})\n");
    if scale == Scale::Quick {
        let _ = writeln!(md, "Quick run (`--quick`): a few seeds of the kidnapped-robot experiment, too few to quote.\n");
    }
    let _ = writeln!(md, "Made by `beaconloc experiment all --seed {seed}`. Each folder holds its own report.md, the plots (PNG and SVG) and the CSV behind every plot.\n");
    for o in &outcomes {
        let _ = writeln!(md, "## [{}]({}/report.md)\n", o.title, o.name);
        for (k, v) in &o.headline {
            let _ = writeln!(md, "- {k}: {v}");
        }
        let _ = writeln!(md);
    }
    let top = out_dir.join("report.md");
    report::write_file(&top, md.as_bytes())?;
    Ok(outcomes)
}
