//! What several subcommands share: the usage error and its one
//! constructor, clap value parsers for the core's choices and lists,
//! loading a scenario (or a bag), the path-loss models of its beacons, its
//! walls and map, running `locate`'s methods; the pipeline flags ([`Tuning`]) and the bag flags
//! ([`BagArgs`]) in their own files.

mod bag;
pub mod output;
mod tuning;

use std::path::Path;
use std::str::FromStr;
use std::sync::Arc;

use anyhow::{bail, Context, Result};
use clap::builder::{PossibleValuesParser, TypedValueParser};

use beaconloc::choice::Choice;
use beaconloc::rssi::filter::FilterSpec;
use beaconloc::pipeline::{self, resolve_models, Calibrate, LocateConfig, Method, ModelSource};
use beaconloc::{PathLossModel, PoseEstimate, Scenario};

use crate::progress::Bar;

pub use bag::{default_poses_path, load_if_bag, read_bag_with, BagArgs};
pub use output::{check_out_dir, check_out_file, ForceArg};
pub use tuning::Tuning;

/// A mistake in the command line (exit code 2), as opposed to bad data.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct UsageError(pub String);

/// A usage error (exit code 2) saying `msg`.
pub fn usage(msg: impl Into<String>) -> anyhow::Error {
    anyhow::Error::new(UsageError(msg.into()))
}

/// The clap value parser of a core [`Choice`]: `--help` lists
/// [`Choice::names`], and any other value is a usage error naming them.
pub fn choice<T>() -> impl TypedValueParser<Value = T>
where
    T: Choice + FromStr<Err = beaconloc::Error> + Clone + Send + Sync + 'static,
{
    PossibleValuesParser::new(T::names()).try_map(|s| s.parse::<T>())
}

/// `--method`: methods, comma separated, or `all`.
#[derive(Debug, Clone, PartialEq)]
pub struct MethodList(pub Vec<Method>);

impl FromStr for MethodList {
    type Err = beaconloc::Error;
    fn from_str(s: &str) -> std::result::Result<Self, Self::Err> {
        if s.trim() == "all" {
            return Ok(MethodList(Method::all()));
        }
        s.split(',').filter(|p| !p.trim().is_empty()).map(str::parse).collect::<std::result::Result<_, _>>().map(MethodList)
    }
}

/// `--filter`: RSSI filters, comma separated.
#[derive(Debug, Clone, PartialEq)]
pub struct FilterList(pub Vec<FilterSpec>);

impl FromStr for FilterList {
    type Err = beaconloc::Error;
    fn from_str(s: &str) -> std::result::Result<Self, Self::Err> {
        s.split(',').filter(|p| !p.trim().is_empty()).map(str::parse).collect::<std::result::Result<_, _>>().map(FilterList)
    }
}

/// The public recordings `import` reads and `bench-dataset` scores. (The
/// variants carry `//` comments, not doc comments: clap would print those
/// as a long list in `--help`, where the flag's own help already says it.)
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Dataset {
    // The UJI BLE RSS database (Mendoza-Silva et al. 2019): fingerprints of
    // a library and an office.
    #[value(name = "uji-ble-2018")]
    UjiBle2018,
    // The Danis et al. tracks: 12 receivers, one moving beacon, camera truth.
    #[value(name = "danis-tetam")]
    DanisTetam,
}

/// Odometry noise `alpha1..alpha4` as a flag takes it: `A1,A2,A3,A4`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Alpha(pub [f64; 4]);

impl FromStr for Alpha {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        let v: Vec<f64> =
            s.split(',').map(|p| p.trim().parse::<f64>()).collect::<std::result::Result<_, _>>().map_err(|e| e.to_string())?;
        v.try_into().map(Alpha).map_err(|_| "expected 4 comma-separated numbers".to_string())
    }
}

impl std::fmt::Display for Alpha {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0.map(|a| a.to_string()).join(","))
    }
}

/// The numbers of a comma-separated flag value such as `--alpha`; `flag`
/// names the flag in the error.
pub fn numbers(flag: &str, s: &str) -> Result<Vec<f64>> {
    s.split(',')
        .map(|p| p.trim().parse::<f64>())
        .collect::<std::result::Result<_, _>>()
        .map_err(|e| usage(format!("--{flag} `{s}`: {e}")))
}

/// Exactly `N` comma-separated numbers.
pub fn list_f64<const N: usize>(flag: &str, s: &str) -> Result<[f64; N]> {
    numbers(flag, s)?.try_into().map_err(|_| usage(format!("--{flag} `{s}`: expected {N} comma-separated numbers")))
}

/// The scenario folder `dir`; what its reader skipped goes to stderr.
pub fn load(dir: &Path) -> Result<Scenario> {
    let (s, report) =
        beaconloc_io::read_scenario(dir).with_context(|| format!("reading scenario {}", dir.display()))?;
    let text = report.to_string();
    if !text.trim().is_empty() {
        eprint!("{text}");
        if !text.ends_with('\n') {
            eprintln!();
        }
    }
    Ok(s)
}

/// Models for every beacon, as [`Tuning::models`] chose, printed to stderr
/// with where each came from.
pub fn models_for(s: &Scenario, choice: (Calibrate, PathLossModel, bool)) -> Vec<PathLossModel> {
    let (calibrate, default, forced) = choice;
    let resolved: Vec<(PathLossModel, ModelSource)> = if forced {
        s.beacons.iter().map(|_| (default, ModelSource::Default)).collect()
    } else {
        resolve_models(s, default, calibrate)
    };
    for (b, (m, src)) in s.beacons.iter().zip(&resolved) {
        eprintln!(
            "beacon {}: rssi_at_1m = {:.2} dBm, n = {:.3} ({})",
            b.id,
            m.rssi_at_1m_dbm,
            m.path_loss_exponent,
            if forced { "--thesis-model".to_string() } else { src.to_string() }
        );
    }
    resolved.into_iter().map(|(m, _)| m).collect()
}

/// Runs every (method, configuration) pair with a progress bar; prints
/// what gave no fix and what was skipped.
pub fn run_all(s: &Scenario, methods: &[Method], configs: &[LocateConfig], models: &[PathLossModel]) -> Result<Vec<PoseEstimate>> {
    let mut all = Vec::new();
    for cfg in configs {
        for m in methods {
            if matches!(m, Method::Knn { .. }) && s.fingerprints.is_empty() {
                eprintln!("{}: skipped, the scenario has no fingerprints.csv", m.label());
                continue;
            }
            let label = pipeline::label(m, &cfg.filter);
            let mut bar = Bar::new(&label);
            let (poses, stats) = pipeline::locate(s, *m, models, cfg, &mut bar).with_context(|| format!("method {label}"))?;
            drop(bar);
            let mut notes = Vec::new();
            for (why, n) in &stats.no_fix {
                notes.push(format!("{n} x no fix: {why}"));
            }
            if stats.outside_area > 0 {
                notes.push(format!("{} fixes flagged outside the beacons' area", stats.outside_area));
            }
            if stats.pf_weight_resets > 0 {
                notes.push(format!("{} weight collapses reset", stats.pf_weight_resets));
            }
            if stats.dropped_samples > 0 {
                notes.push(format!("{} out-of-order samples dropped", stats.dropped_samples));
            }
            eprintln!("{label}: {} estimates{}{}", poses.len(), if notes.is_empty() { "" } else { "; " }, notes.join("; "));
            all.extend(poses);
        }
    }
    Ok(all)
}

/// The walls of `dir/scenario.yaml` as a floor plan; an error names the
/// file and the row when there are none or one is invalid.
pub fn walls_of(dir: &Path) -> Result<beaconloc::world::FloorPlan> {
    let path = dir.join(beaconloc_io::META_FILE);
    let meta = beaconloc_io::read_sim_meta(dir)?.with_context(|| format!("--walls needs {}", path.display()))?;
    if meta.walls.is_empty() {
        bail!("{}: no `walls` (needed by --walls)", path.display());
    }
    Ok(meta.floor_plan(&path)?)
}

/// The radio map `--radio-map` asks for (`auto`, `off` or a file; see
/// `locate --help`), with one line on stderr saying which measurement
/// model the particle filter will use and why.
pub fn radio_map_for(
    scenario: &Path,
    flag: &str,
    s: &Scenario,
    models: &[PathLossModel],
    cfg: &LocateConfig,
) -> Result<Option<Arc<beaconloc::radiomap::RssiMap>>> {
    let loaded = |path: &Path| -> Result<Arc<beaconloc::radiomap::RssiMap>> {
        let (map, skipped) = beaconloc_io::read_radiomap(path, &s.beacons).with_context(|| format!("reading the radio map {}", path.display()))?;
        let extra = if skipped > 0 { format!(", {skipped} rows of beacons not in the scenario skipped") } else { String::new() };
        eprintln!(
            "measurement model: radio map {} ({} x {} cells of {:.2} m{extra})",
            path.display(),
            map.width,
            map.height,
            map.resolution_m
        );
        Ok(Arc::new(map))
    };
    match flag {
        "off" => {
            eprintln!("measurement model: path loss (--radio-map off)");
            Ok(None)
        }
        "auto" => {
            let file = scenario.join(beaconloc_io::RADIOMAP_FILE);
            if scenario.is_dir() && file.is_file() {
                return loaded(&file).map(Some);
            }
            let choice = pipeline::choose_model(s, models, cfg).context("fitting a radio map on fingerprints.csv")?;
            eprintln!("measurement model: {}", choice.summary);
            Ok(choice.map)
        }
        path => loaded(Path::new(path)).map(Some),
    }
}

/// Reads `map` and puts it in every configuration's particle filter.
pub fn attach_map(configs: &mut [LocateConfig], map: &Path) -> Result<()> {
    let grid = Arc::new(beaconloc_io::read_map(map).with_context(|| format!("reading the map {}", map.display()))?);
    eprintln!(
        "map {}: {} x {} cells of {} m, {} free",
        map.display(),
        grid.width(),
        grid.height(),
        grid.resolution_m(),
        grid.free_cells().len()
    );
    for c in configs {
        c.pf.map = Some(grid.clone());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use beaconloc::pf::ResamplerKind;
    use clap::Parser;

    #[derive(Parser)]
    struct Wrap {
        #[arg(long, value_parser = choice::<ResamplerKind>(), default_value_t = ResamplerKind::Systematic)]
        resampler: ResamplerKind,
        #[arg(long, default_value = "all")]
        method: MethodList,
    }

    #[test]
    fn a_choice_parses_its_names_and_rejects_others_listing_them() {
        let w = Wrap::try_parse_from(["x", "--resampler", "residual", "--method", "trilat,pf"]).unwrap();
        assert_eq!(w.resampler, ResamplerKind::Residual);
        assert_eq!(w.method.0.len(), 2);
        assert_eq!(Wrap::try_parse_from(["x"]).unwrap().method, MethodList(Method::all()));
        let e = Wrap::try_parse_from(["x", "--resampler", "srr"]).err().unwrap();
        assert_eq!(e.kind(), clap::error::ErrorKind::InvalidValue);
        assert!(e.to_string().contains("systematic, stratified, multinomial, residual"), "{e}");
        let e = Wrap::try_parse_from(["x", "--method", "trilat,magic"]).err().unwrap();
        assert!(e.to_string().contains("magic") && e.to_string().contains("trilat-gn"), "{e}");
    }

    #[test]
    fn lists_of_numbers() {
        assert_eq!(list_f64::<2>("a", "1, 2.5").unwrap(), [1.0, 2.5]);
        assert!(format!("{:#}", list_f64::<2>("a", "1").unwrap_err()).contains("expected 2"));
        assert!(format!("{:#}", list_f64::<2>("a", "1,x").unwrap_err()).contains("--a `1,x`"));
    }
}
