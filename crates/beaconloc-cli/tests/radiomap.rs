//! `beaconloc radiomap build|plot` and `locate --radio-map`, end to end on
//! the real binary: what the default picks and says, files it refuses to
//! overwrite, and the accuracy a learned map buys on a simulated building
//! with walls.

mod common;

use common::{bin, example, ok, run};

fn copy_dir(from: &std::path::Path, to: &std::path::Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        if e.file_type().unwrap().is_file() {
            std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
        }
    }
}

fn stderr_of(cmd: &mut std::process::Command) -> String {
    let out = run(cmd);
    assert!(out.status.success(), "failed: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// Mean error of `label` in `evaluate`'s table.
fn mean_of(table: &str, label: &str) -> f64 {
    let line = table.lines().find(|l| l.split_whitespace().next() == Some(label)).unwrap_or_else(|| panic!("{label} not in\n{table}"));
    line.split_whitespace().nth(2).unwrap().parse().unwrap()
}

/// A room without walls or shadowing (the independent simulator's
/// scenario): the survey's map predicts held-out readings no better than
/// the calibrated path loss, so the default keeps path loss and says so.
#[test]
fn without_structure_the_default_keeps_path_loss_and_says_why() {
    let dir = tempfile::tempdir().unwrap();
    let s = dir.path().join("s");
    copy_dir(&example(), &s);
    let err = stderr_of(bin().args(["locate"]).arg(&s).args(["--method", "pf"]));
    assert!(err.contains("measurement model: path loss (the survey's radio map predicts held-out readings no better"), "{err}");
    let err = stderr_of(bin().args(["locate"]).arg(&s).args(["--method", "pf", "--radio-map", "off", "--force"]));
    assert!(err.contains("measurement model: path loss (--radio-map off)"), "{err}");
    // Trilateration alone: no measurement model to choose, nothing said.
    let err = stderr_of(bin().args(["locate"]).arg(&s).args(["--method", "trilat", "--force"]));
    assert!(!err.contains("measurement model"), "{err}");
}

#[test]
fn build_writes_a_map_locate_uses_it_and_outputs_are_protected() {
    let dir = tempfile::tempdir().unwrap();
    let s = dir.path().join("s");
    copy_dir(&example(), &s);
    let err = stderr_of(bin().args(["radiomap", "build"]).arg(&s));
    assert!(err.contains("learning from survey:") && err.contains("wrote"), "{err}");
    let map = s.join("radiomap.csv");
    let text = std::fs::read_to_string(&map).unwrap();
    assert!(text.starts_with("beacon,x,y,mean_dbm,sd_db,p_heard\n"), "{}", &text[..60]);
    // Again without --force: refused, the file untouched.
    let out = run(bin().args(["radiomap", "build"]).arg(&s));
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("pass --force"), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(std::fs::read_to_string(&map).unwrap(), text);
    // An input is never an output, not even with --force.
    let rssi = std::fs::read(s.join("rssi.csv")).unwrap();
    let out = run(bin().args(["radiomap", "build"]).arg(&s).arg("--out").arg(s.join("rssi.csv")).arg("--force"));
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("an input"), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(std::fs::read(s.join("rssi.csv")).unwrap(), rssi);
    // With a radiomap.csv in the folder, `auto` uses it and says so.
    let err = stderr_of(bin().args(["locate"]).arg(&s).args(["--method", "pf"]));
    assert!(err.contains("measurement model: radio map") && err.contains("radiomap.csv"), "{err}");
    // From truth, into another file; the same map given by path.
    let other = dir.path().join("truth-map.csv");
    let err = stderr_of(bin().args(["radiomap", "build"]).arg(&s).args(["--from", "truth", "--out"]).arg(&other));
    assert!(err.contains("learning from truth.csv"), "{err}");
    let err = stderr_of(bin().args(["locate"]).arg(&s).args(["--method", "pf", "--radio-map"]).arg(&other).arg("--out").arg(dir.path().join("p.csv")));
    assert!(err.contains("truth-map.csv"), "{err}");
    // A corrupt map is an error naming the file and line, not a panic.
    std::fs::write(&other, "beacon,x,y,mean_dbm,sd_db,p_heard\nA,0,0,-60,3,2\n").unwrap();
    let out = run(bin().args(["locate"]).arg(&s).args(["--method", "pf", "--force", "--radio-map"]).arg(&other));
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && e.contains("truth-map.csv line 2") && e.contains("probability"), "{e}");
    // Heat maps: one PNG per beacon.
    let err = stderr_of(bin().args(["radiomap", "plot"]).arg(&s).arg("--out").arg(dir.path().join("png")));
    assert!(err.contains("wrote 3 heat maps"), "{err}");
    assert!(dir.path().join("png/radiomap-A.png").is_file());
}

/// Twin rooms with walls between them and a 0.5 m survey, nothing given
/// about the walls: the default particle filter learns the map and beats
/// 3-NN on the same survey by far (the experiment's 5-seed figure is in
/// docs/radio-map.md; this is seed 1).
#[test]
fn on_a_walled_building_the_default_pf_learns_the_map_and_beats_knn() {
    let dir = tempfile::tempdir().unwrap();
    let s = dir.path().join("twins");
    ok(bin().args(["simulate", "--preset", "twin-rooms", "--seed", "1", "--out"]).arg(&s));
    let err = stderr_of(bin().args(["locate"]).arg(&s).args(["--method", "pf,knn3"]));
    assert!(err.contains("measurement model: radio map from the survey (GP"), "{err}");
    let table = ok(bin().args(["evaluate"]).arg(&s).arg(s.join("poses.csv")));
    let (pf, knn) = (mean_of(&table, "pf_ab"), mean_of(&table, "knn3_ab"));
    assert!(pf < 0.6 * knn, "pf {pf} vs knn3 {knn}\n{table}");
    let err = stderr_of(bin().args(["locate"]).arg(&s).args(["--method", "pf", "--radio-map", "off", "--out"]).arg(dir.path().join("pl.csv")));
    assert!(err.contains("--radio-map off"));
    let table = ok(bin().args(["evaluate"]).arg(&s).arg(dir.path().join("pl.csv")));
    assert!(mean_of(&table, "pf_ab") > 2.0 * pf, "{table}");
}
