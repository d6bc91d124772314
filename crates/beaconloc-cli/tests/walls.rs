//! `beaconloc locate --walls`: the particle filter's RSSI likelihood with the
//! walls of scenario.yaml, end to end on the twin-rooms preset (two rooms
//! split by a brick wall, the robot kidnapped from one to the other).

mod common;
use common::{bin, ok, run};






/// Mean error of the method's row in `evaluate --json`.
fn mean_error(json: &str, method: &str) -> f64 {
    let v: serde_json::Value = serde_json::from_str(json).unwrap();
    v["methods"][method]["mean"].as_f64().unwrap_or_else(|| panic!("{method} in {json}"))
}

#[test]
fn walls_in_the_likelihood_keep_the_filter_in_the_right_room() {
    let dir = tempfile::tempdir().unwrap();
    let s = dir.path().join("twin");
    ok(bin().args(["simulate", "--preset", "twin-rooms", "--seed", "1", "--out"]).arg(&s));
    let free = dir.path().join("free.csv");
    let walls = dir.path().join("walls.csv");
    let learned = dir.path().join("learned.csv");
    ok(bin().args(["locate", "--method", "pf", "--particles", "1000", "--radio-map", "off"]).arg(&s).arg("--out").arg(&free));
    ok(bin().args(["locate", "--method", "pf", "--particles", "1000", "--walls"]).arg(&s).arg("--out").arg(&walls));
    ok(bin().args(["locate", "--method", "pf", "--particles", "1000"]).arg(&s).arg("--out").arg(&learned));
    let e_free = mean_error(&ok(bin().arg("evaluate").arg(&s).arg(&free).arg("--json")), "pf_ab");
    let e_walls = mean_error(&ok(bin().arg("evaluate").arg(&s).arg(&walls).arg("--json")), "pf_ab");
    let e_learned = mean_error(&ok(bin().arg("evaluate").arg(&s).arg(&learned).arg("--json")), "pf_ab");
    // Measured at seed 1 with 2000 particles: 3.92 m without, 0.82 m with.
    assert!(e_walls < 1.2, "with walls {e_walls}");
    assert!(e_walls < 0.5 * e_free, "with walls {e_walls}, without {e_free}");
    // The default learns a radio map from the survey, walls and furniture
    // included, without being told about them (1000 particles: 0.31 m).
    assert!(e_learned < 0.6 * e_walls, "learned map {e_learned}, walls {e_walls}");
}

#[test]
fn walls_without_walls_or_with_the_range_likelihood_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let s = dir.path().join("lab");
    ok(bin().args(["simulate", "--preset", "thesis-lab", "--seed", "2", "--out"]).arg(&s));
    // The lab has walls: the range likelihood cannot use them (usage error).
    let o = run(bin().args(["locate", "--method", "pf", "--walls", "--likelihood", "range"]).arg(&s));
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("rssi likelihood"));
    // A folder without scenario.yaml: the error names the file.
    std::fs::remove_file(s.join("scenario.yaml")).unwrap();
    let o = run(bin().args(["locate", "--method", "pf", "--walls"]).arg(&s));
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("scenario.yaml"), "{}", String::from_utf8_lossy(&o.stderr));
}
