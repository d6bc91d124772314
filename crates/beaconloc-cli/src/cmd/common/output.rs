//! Output safety, the same on every command: nothing is written over an
//! input, over anything that is not a regular file, or over an existing
//! file or into a folder that holds files without `--force`.

use std::path::{Path, PathBuf};

use anyhow::{bail, Result};
use clap::Args;

/// `--force`: one flag, one meaning on every command that writes.
#[derive(Debug, Args, Clone, Copy, Default)]
pub struct ForceArg {
    /// Replace existing output files (or write into an output folder that
    /// holds files). Never replaces an input, nor anything that is not a
    /// regular file (a symlink, folder or device).
    #[arg(long)]
    pub force: bool,
}

/// The files of a scenario folder that are inputs of some command
/// (`radiomap.csv` is one for `locate` and `run`, which pass it by name:
/// it is what `radiomap build` writes).
pub const SCENARIO_INPUTS: [&str; 12] = [
    "beacons.csv",
    "rssi.csv",
    "odom.csv",
    "truth.csv",
    "calibration.csv",
    "fingerprints.csv",
    "amcl_poses.csv",
    "scans.csv",
    "scenario.yaml",
    "map.yaml",
    "map.pgm",
    "sim.yaml",
];

/// `p` made absolute with its links resolved, as far as it exists (a file
/// that does not exist yet: its folder resolved, its name appended).
fn resolved(p: &Path) -> Option<PathBuf> {
    if let Ok(c) = std::fs::canonicalize(p) {
        return Some(c);
    }
    let parent = match p.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    Some(std::fs::canonicalize(parent).ok()?.join(p.file_name()?))
}

/// The input files `inputs` stand for: a file itself, a folder its
/// [`SCENARIO_INPUTS`].
fn input_files(inputs: &[&Path]) -> Vec<PathBuf> {
    let mut v = Vec::new();
    for i in inputs {
        if i.is_dir() {
            v.extend(SCENARIO_INPUTS.iter().filter_map(|n| resolved(&i.join(n))));
        } else if let Some(r) = resolved(i) {
            v.push(r);
        }
    }
    v
}

/// Checks `out` may be written as a file (see the module docs); `inputs`
/// are the command's input files and scenario folders.
pub fn check_out_file(out: &Path, inputs: &[&Path], force: bool) -> Result<()> {
    if let Some(o) = resolved(out) {
        if input_files(inputs).contains(&o) {
            bail!("{}: is an input of this command; choose another output", out.display());
        }
    }
    match std::fs::symlink_metadata(out) {
        Ok(m) if !m.file_type().is_file() => {
            bail!("{}: exists and is not a regular file (a symlink, folder or device); choose another output", out.display())
        }
        Ok(_) if !force => bail!("{}: exists; pass --force to replace it, or choose another output", out.display()),
        _ => Ok(()),
    }
}

/// Checks `out` may be written as a folder: not an input folder, not a
/// file or link, and (without `force`) empty if it exists.
pub fn check_out_dir(out: &Path, inputs: &[&Path], force: bool) -> Result<()> {
    match std::fs::symlink_metadata(out) {
        Err(_) => return Ok(()),
        Ok(m) if !m.file_type().is_dir() => {
            bail!("{}: exists and is not a folder (a file, symlink or device); choose another output folder", out.display())
        }
        Ok(_) => {}
    }
    let o = resolved(out);
    for i in inputs {
        if o.is_some() && resolved(i) == o {
            bail!("{}: is an input of this command; choose another output folder", out.display());
        }
    }
    let n = std::fs::read_dir(out).map(|d| d.count()).unwrap_or(0);
    if n > 0 && !force {
        bail!("{}: holds {n} entries; pass --force to write into it (files of the same names are replaced), or choose an empty folder", out.display());
    }
    if force {
        for f in input_files(inputs) {
            if o.as_ref().is_some_and(|o| f.parent() == Some(o.as_path())) {
                bail!("{}: holds this command's input {}; choose another output folder", out.display(), f.display());
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inputs_links_and_existing_files_are_refused() {
        let d = tempfile::tempdir().unwrap();
        let scen = d.path().join("s");
        std::fs::create_dir(&scen).unwrap();
        std::fs::write(scen.join("rssi.csv"), "t,beacon,rssi\n").unwrap();
        let e = check_out_file(&scen.join("rssi.csv"), &[&scen], true).unwrap_err().to_string();
        assert!(e.contains("is an input"), "{e}");
        // Through another spelling of the same path.
        let e = check_out_file(&scen.join("../s/rssi.csv"), &[&scen], true).unwrap_err().to_string();
        assert!(e.contains("is an input"), "{e}");
        assert!(check_out_file(&scen.join("poses.csv"), &[&scen], false).is_ok());
        std::fs::write(scen.join("poses.csv"), "x").unwrap();
        assert!(check_out_file(&scen.join("poses.csv"), &[&scen], false).unwrap_err().to_string().contains("--force"));
        assert!(check_out_file(&scen.join("poses.csv"), &[&scen], true).is_ok());
        #[cfg(unix)]
        {
            std::os::unix::fs::symlink(scen.join("poses.csv"), d.path().join("l.csv")).unwrap();
            let e = check_out_file(&d.path().join("l.csv"), &[], true).unwrap_err().to_string();
            assert!(e.contains("not a regular file"), "{e}");
        }
        let e = check_out_dir(&scen, &[], false).unwrap_err().to_string();
        assert!(e.contains("holds 2 entries"), "{e}");
        assert!(check_out_dir(&scen, &[&scen], true).is_err());
        assert!(check_out_dir(&d.path().join("new"), &[], false).is_ok());
    }
}
