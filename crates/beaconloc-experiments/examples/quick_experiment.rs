//! One of the thesis's chapter-5 experiments, simulated: RSSI against
//! distance (section 5.3), the quickest, run into a temporary folder; prints
//! its headline numbers, the files it wrote and the first lines of its
//! report.
//!
//! Run with `cargo run --release -p beaconloc-experiments --example quick_experiment`.

use std::error::Error;

fn main() -> Result<(), Box<dyn Error>> {
    let dir = tempfile::tempdir()?;
    let outcomes = beaconloc_experiments::run("rssi-vs-distance", 1, dir.path())?;
    for o in &outcomes {
        println!("{}", o.title);
        for (what, value) in &o.headline {
            println!("  {what}: {value}");
        }
        let names: Vec<String> = o.files.iter().filter_map(|f| f.file_name()).map(|n| n.to_string_lossy().into_owned()).collect();
        println!("  wrote {}", names.join(", "));
    }
    let report = std::fs::read_to_string(dir.path().join("report.md"))?;
    println!();
    for line in report.lines().take(8) {
        println!("{line}");
    }
    Ok(())
}
