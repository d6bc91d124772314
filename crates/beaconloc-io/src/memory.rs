//! Whether the contents of a file fit in the memory the machine has.
//!
//! The readers hold a whole scenario (and a bag, its messages) in memory. A
//! file larger than the machine can hold must be an error saying so, not an
//! allocation the kernel answers by killing the process: before reading,
//! the memory a file will take (its size times a factor per format) is
//! compared with what the system can give now (`MemAvailable` of
//! `/proc/meminfo`, Linux; elsewhere the check is skipped).

use std::path::Path;

use crate::IoError;

/// Memory the system can give now, bytes (`MemAvailable`); `None` where
/// that is not known.
pub fn available_bytes() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    kib.checked_mul(1024)
}

/// Refuses `path` when reading it would take more memory than the system
/// has available: `factor` bytes of memory per byte of the file (rows and
/// decoded messages are larger than their text); `what` names the use.
pub fn check_fits(path: &Path, factor: u64, what: &str) -> Result<(), IoError> {
    let Ok(meta) = std::fs::metadata(path) else { return Ok(()) };
    let need = meta.len().saturating_mul(factor);
    // Small files never need the look at /proc.
    if need < (256 << 20) {
        return Ok(());
    }
    match available_bytes() {
        Some(avail) if need > avail => Err(IoError::TooLarge { path: path.to_path_buf(), what: what.to_string(), need_bytes: need, available_bytes: avail }),
        _ => Ok(()),
    }
}

/// Bytes as GB with one decimal (for messages).
pub fn gb(bytes: u64) -> String {
    format!("{:.1} GB", bytes as f64 / 1e9)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_beyond_the_memory_is_refused_with_both_sizes() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("big.csv");
        let f = std::fs::File::create(&p).unwrap();
        // Sparse: a terabyte of length, no disk used.
        f.set_len(1 << 40).unwrap();
        if available_bytes().is_some() {
            let e = check_fits(&p, 3, "the advertisements").unwrap_err().to_string();
            assert!(e.contains("3298.5 GB") && e.contains("available"), "{e}");
        }
        std::fs::write(&p, "t,beacon,rssi\n").unwrap();
        assert!(check_fits(&p, 3, "the advertisements").is_ok());
    }
}
