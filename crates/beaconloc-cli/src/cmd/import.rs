//! `beaconloc import`: public recordings into scenario folders.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use clap::Args;

use beaconloc_io::import::{danis, uji};

use super::common::{usage, Dataset};

/// Arguments of `beaconloc import`.
#[derive(Debug, Args)]
pub struct ImportArgs {
    /// Dataset format: uji-ble-2018 (UJI BLE RSS database: fingerprints of
    /// the library and office zones) or danis-tetam (Danis et al. tracks:
    /// 12 receivers, one moving beacon, camera truth).
    pub format: Dataset,
    /// The dataset's folder (e.g. ../shared/datasets/uji-ble-2018).
    pub src: PathBuf,
    /// Output folder: one scenario folder per zone (OUT/lib, OUT/geo) or per
    /// track (OUT/<track>).
    #[arg(long)]
    pub out: PathBuf,
    /// danis-tetam: the track to import (file trk/<TRACK>_all_sensors.mbd), or all.
    #[arg(long, default_value = "all")]
    pub track: String,
    /// danis-tetam: occupancy grid written as map.yaml + map.pgm: 0.1, 0.2,
    /// 0.5, 1.0 (m per cell, the dataset's `occ/tetam_<RES>.occ`) or none.
    #[arg(long, default_value = "0.1")]
    pub grid: String,
    /// uji-ble-2018: the zone to import: lib, geo or all.
    #[arg(long, default_value = "all")]
    pub zone: String,
    #[command(flatten)]
    pub force: crate::cmd::common::ForceArg,
}

fn check_target(dir: &Path, src: &Path, force: crate::cmd::common::ForceArg) -> Result<()> {
    crate::cmd::common::check_out_dir(dir, &[src], force.force)
}

/// Runs `beaconloc import`.
pub fn run(a: ImportArgs) -> Result<()> {
    match a.format {
        Dataset::UjiBle2018 => import_uji(&a),
        Dataset::DanisTetam => import_danis(&a),
    }
}

fn import_uji(a: &ImportArgs) -> Result<()> {
    let zones: Vec<uji::Zone> = if a.zone == "all" {
        uji::Zone::ALL.to_vec()
    } else {
        vec![uji::Zone::parse(&a.zone).ok_or_else(|| usage(format!("--zone `{}` (valid: lib, geo, all)", a.zone)))?]
    };
    for zone in zones {
        let dir = a.out.join(zone.code());
        check_target(&dir, &a.src, a.force)?;
        let (survey, report) = uji::import_zone(&a.src, zone).with_context(|| format!("importing zone {}", zone.code()))?;
        uji::write_survey(&dir, &survey).with_context(|| format!("writing {}", dir.display()))?;
        let meta = beaconloc_io::ScenarioMeta {
            name: Some(format!("uji-ble-2018/{}", zone.code())),
            description: Some(format!(
                "Imported by beaconloc {} from the UJI BLE RSS database (Mendoza-Silva et al. 2019, CC BY 4.0), zone {}: \
                 {} scans at surveyed points. scans.csv holds device, transmit power, campaign, point, sample and the upstream \
                 benchmark split (splitTrnTst.m); fingerprints.csv the heard beacons per scan.",
                env!("CARGO_PKG_VERSION"),
                zone.code(),
                survey.scans.len()
            )),
            seed: None,
            static_intervals: Vec::new(),
        };
        beaconloc_io::write_meta(&dir, &meta)?;
        eprint!("{report}");
        eprintln!("wrote {}: {} beacons, {} scans", dir.display(), survey.beacons.len(), survey.scans.len());
    }
    Ok(())
}

fn import_danis(a: &ImportArgs) -> Result<()> {
    // Check the flags before reading anything large.
    let grid_file = match a.grid.as_str() {
        "none" => None,
        "0.1" | "0.2" | "0.5" | "1.0" => Some(a.src.join("occ").join(format!("tetam_{}.occ", a.grid))),
        other => return Err(usage(format!("--grid `{other}` (valid: 0.1, 0.2, 0.5, 1.0, none)"))),
    };
    let all = danis::list_tracks(&a.src)?;
    let tracks: Vec<String> = if a.track == "all" {
        all
    } else if all.contains(&a.track) {
        vec![a.track.clone()]
    } else {
        return Err(usage(format!("--track `{}` (valid: {}, all)", a.track, all.join(", "))));
    };
    if tracks.is_empty() {
        bail!("{}: no trk/*_all_sensors.mbd files", a.src.display());
    }
    let grid = grid_file.map(|p| beaconloc_io::read_danis_occ(&p)).transpose()?;
    let receivers = danis::read_receivers(&a.src)?;
    for name in tracks {
        let dir = a.out.join(&name);
        check_target(&dir, &a.src, a.force)?;
        let mut track = danis::import_track(&a.src, &name, &receivers)?;
        if let Some(g) = &grid {
            track.report.notes.push(format!(
                "{:.1} % of the truth positions lie in free cells of the {} m grid",
                100.0 * danis::truth_in_free_space(&track, g),
                a.grid
            ));
        }
        let note = if grid.is_some() { format!(", occupancy grid occ/tetam_{}.occ", a.grid) } else { String::new() };
        danis::write_track(&dir, &track, grid.as_ref(), &note).with_context(|| format!("writing {}", dir.display()))?;
        eprint!("{}", track.report);
        eprintln!(
            "wrote {}: {} beacons (receivers), {} RSSI rows, {} truth rows, mean beacon height {} m",
            dir.display(),
            track.scenario.beacons.len(),
            track.scenario.rssi.len(),
            track.scenario.truth.len(),
            track.mean_z_m().map_or("?".into(), |z| format!("{z:.3}"))
        );
    }
    Ok(())
}
