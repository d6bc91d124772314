//! Writing without destroying: temporary files that cannot collide with a
//! user's, and targets that must be regular files.
//!
//! Every writer of this crate writes to a temporary file beside its target,
//! syncs it and renames it over the target, so a crash leaves the old file
//! or the new one. The temporary name is `.NAME.<pid>-<n>.beaconloc-tmp`,
//! created exclusively (`O_EXCL`): an existing file of that name (a user's
//! `NAME.tmp` never is one) is skipped, never truncated or removed. A target
//! that exists and is not a regular file (a symlink, a folder, a device) is
//! refused: renaming over it would replace a link or a device node with a
//! plain file.

use std::fs::{File, OpenOptions};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use crate::IoError;

type Result<T> = std::result::Result<T, IoError>;

static COUNTER: AtomicU64 = AtomicU64::new(0);

fn invalid(path: &Path, why: &str) -> IoError {
    IoError::Io { path: path.to_path_buf(), source: std::io::Error::new(std::io::ErrorKind::InvalidInput, why.to_string()) }
}

/// Refuses a `path` that exists and is not a regular file.
pub fn ensure_replaceable(path: &Path) -> Result<()> {
    match std::fs::symlink_metadata(path) {
        Ok(m) if !m.file_type().is_file() => {
            Err(invalid(path, "exists and is not a regular file (a symlink, folder or device); beaconloc replaces only regular files"))
        }
        _ => Ok(()),
    }
}

/// A new, exclusively created temporary file beside `path` (see the module
/// docs), after checking `path` may be replaced. The caller renames it over
/// `path` when complete, or removes it.
pub fn create_temp_beside(path: &Path) -> Result<(PathBuf, File)> {
    ensure_replaceable(path)?;
    let Some(name) = path.file_name() else { return Err(invalid(path, "not a file path")) };
    let pid = std::process::id();
    for _ in 0..64 {
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let mut tmp_name = std::ffi::OsString::from(".");
        tmp_name.push(name);
        tmp_name.push(format!(".{pid}-{n}.beaconloc-tmp"));
        let tmp = path.with_file_name(tmp_name);
        match OpenOptions::new().write(true).create_new(true).open(&tmp) {
            Ok(f) => return Ok((tmp, f)),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(IoError::Io { path: tmp, source: e }),
        }
    }
    Err(invalid(path, "no free temporary name beside it after 64 tries"))
}

/// Writes `bytes` to `path` atomically: a temporary file beside it,
/// synced, renamed over it.
pub fn write_bytes_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let (tmp, mut f) = create_temp_beside(path)?;
    let io = |e| IoError::Io { path: tmp.clone(), source: e };
    let result = std::io::Write::write_all(&mut f, bytes).and_then(|()| f.sync_all()).map_err(io);
    let result = result.and_then(|()| std::fs::rename(&tmp, path).map_err(|e| IoError::Io { path: path.to_path_buf(), source: e }));
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_users_tmp_file_survives_and_a_symlink_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("poses.csv");
        let users = dir.path().join("poses.csv.tmp");
        std::fs::write(&users, "mine").unwrap();
        write_bytes_atomic(&target, b"new").unwrap();
        assert_eq!(std::fs::read_to_string(&users).unwrap(), "mine");
        assert_eq!(std::fs::read_to_string(&target).unwrap(), "new");
        let n = std::fs::read_dir(dir.path()).unwrap().count();
        assert_eq!(n, 2, "no temporary file left behind");
        #[cfg(unix)]
        {
            let link = dir.path().join("link.csv");
            std::os::unix::fs::symlink(&users, &link).unwrap();
            let e = write_bytes_atomic(&link, b"x").unwrap_err().to_string();
            assert!(e.contains("not a regular file"), "{e}");
            assert_eq!(std::fs::read_to_string(&users).unwrap(), "mine");
            assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink());
            let e = write_bytes_atomic(Path::new("/dev/null"), b"x").unwrap_err().to_string();
            assert!(e.contains("not a regular file"), "{e}");
        }
    }
}
