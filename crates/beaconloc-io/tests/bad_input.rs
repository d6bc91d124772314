//! One test per kind of bad (or unusual but valid) input: each checks the
//! error variant and that the message names the file, the line and the
//! column a user has to look at.

use std::fs;
use std::path::Path;

use beaconloc_io::{read_beacons, read_poses, read_scenario, IoError, LoadReport};
use tempfile::TempDir;

const BEACONS: &str = "id,x,y\nA,0,0\nB,4,0\nC,0,3\n";

/// A scenario folder holding `files` (name, contents).
fn folder(files: &[(&str, &str)]) -> TempDir {
    let dir = tempfile::tempdir().expect("tempdir");
    for (name, text) in files {
        fs::write(dir.path().join(name), text).expect("write fixture");
    }
    dir
}

fn read_err(files: &[(&str, &str)]) -> IoError {
    let dir = folder(files);
    match read_scenario(dir.path()) {
        Ok((s, _)) => panic!("expected an error, read {s:?}"),
        Err(e) => e,
    }
}

#[track_caller]
fn assert_names(e: &IoError, needle: &str) {
    let msg = e.to_string();
    assert!(msg.contains(needle), "message `{msg}` does not contain `{needle}`");
}

#[test]
fn malformed_number_names_file_line_column_and_value() {
    let e = read_err(&[("beacons.csv", BEACONS), ("rssi.csv", "t,beacon,rssi\n0.1,A,-70\n0.2,B,-7x\n")]);
    match &e {
        IoError::Parse { line, column, value, .. } => {
            assert_eq!(*line, 3);
            assert_eq!(column.as_deref(), Some("rssi"));
            assert_eq!(value, "-7x");
        }
        other => panic!("wrong kind: {other:?}"),
    }
    assert_names(&e, "rssi.csv line 3, column `rssi`: `-7x` is not a number");
}

#[test]
fn nan_is_rejected_in_every_spelling() {
    for nan in ["nan", "NaN", "NAN", "-nan"] {
        let odom = format!("t,x,y,theta\n0,0,0,0\n0.1,0,0,{nan}\n");
        let e = read_err(&[("beacons.csv", BEACONS), ("odom.csv", &odom)]);
        match &e {
            IoError::NonFinite { line, column, value, .. } => {
                assert_eq!((*line, column.as_str(), value.as_str()), (3, "theta", nan));
            }
            other => panic!("{nan}: wrong kind: {other:?}"),
        }
        assert_names(&e, "odom.csv line 3, column `theta`");
    }
}

#[test]
fn infinities_and_overflow_are_rejected() {
    for inf in ["inf", "-inf", "+inf", "infinity", "Inf", "1e999", "-1e400"] {
        let truth = format!("t,x,y\n0,1,1\n1,{inf},1\n");
        let e = read_err(&[("beacons.csv", BEACONS), ("truth.csv", &truth)]);
        assert!(matches!(&e, IoError::NonFinite { line: 3, column, .. } if column == "x"), "{inf}: {e:?}");
        assert_names(&e, "truth.csv line 3, column `x`");
        assert_names(&e, inf);
    }
}

#[test]
fn nan_in_beacons_csv_is_rejected() {
    let e = read_err(&[("beacons.csv", "id,x,y\nA,0,0\nB,nan,0\n")]);
    assert!(matches!(&e, IoError::NonFinite { line: 3, column, .. } if column == "x"), "{e:?}");
    assert_names(&e, "beacons.csv line 3, column `x`");
}

#[test]
fn missing_column_names_file_and_column() {
    let e = read_err(&[("beacons.csv", BEACONS), ("rssi.csv", "t,beacon,rsi\n0.1,A,-70\n")]);
    match &e {
        IoError::MissingColumn { path, column, .. } => {
            assert_eq!(column, "rssi");
            assert!(path.ends_with("rssi.csv"));
        }
        other => panic!("wrong kind: {other:?}"),
    }
    assert_names(&e, "rssi.csv line 1 (header), column `rssi`");
    assert_names(&e, "t,beacon,rsi");
}

#[test]
fn missing_beacons_csv_is_named() {
    let e = read_err(&[("rssi.csv", "t,beacon,rssi\n0.1,A,-70\n")]);
    assert!(matches!(&e, IoError::MissingFile { path, .. } if path.ends_with("beacons.csv")), "{e:?}");
    assert_names(&e, "beacons.csv: file not found");
}

#[test]
fn missing_optional_files_give_empty_series() {
    let dir = folder(&[("beacons.csv", BEACONS)]);
    let (s, report) = read_scenario(dir.path()).expect("beacons only");
    assert_eq!(s.beacons.len(), 3);
    assert!(s.rssi.is_empty() && s.odom.is_empty() && s.truth.is_empty());
    assert!(s.calibration.is_empty() && s.fingerprints.is_empty());
    assert_eq!(report.files_read, ["beacons.csv"]);
    assert_eq!(report.files_absent.len(), 5);
}

#[test]
fn reading_one_missing_file_directly_says_what_it_is_for() {
    let dir = folder(&[("beacons.csv", BEACONS)]);
    let beacons = read_beacons(dir.path()).expect("beacons");
    let e = beaconloc_io::read_rssi(&dir.path().join("rssi.csv"), &beacons, &mut LoadReport::default()).unwrap_err();
    assert!(matches!(&e, IoError::MissingFile { needed_for, .. } if needed_for == "RSSI samples"), "{e:?}");
    assert_names(&e, "rssi.csv: file not found (needed for RSSI samples)");
}

#[test]
fn wrong_field_count_names_the_line() {
    let e = read_err(&[("beacons.csv", BEACONS), ("rssi.csv", "t,beacon,rssi\n0.1,A,-70\n0.2,B,-71\n0.3,C,-72,9\n")]);
    assert!(matches!(&e, IoError::FieldCount { line: 4, expected: 3, found: 4, .. }), "{e:?}");
    assert_names(&e, "rssi.csv line 4: 4 fields, but the header has 3");

    let e = read_err(&[("beacons.csv", "id,x,y\nA,0,0\nB,1\n")]);
    assert!(matches!(&e, IoError::FieldCount { line: 3, expected: 3, found: 2, .. }), "{e:?}");
    assert_names(&e, "beacons.csv line 3");
}

#[test]
fn blank_lines_and_quoted_newlines_keep_editor_line_numbers() {
    // Line 2 is blank and the id on line 3 spans two lines, so the bad value
    // is on line 6 as an editor shows it.
    let e = read_err(&[("beacons.csv", "id,x,y\n\n\"A\nA\",0,0\nB,1,1\nC,x1,1\n")]);
    assert!(matches!(&e, IoError::Parse { line: 6, .. }), "{e:?}");
    assert_names(&e, "beacons.csv line 6, column `x`: `x1` is not a number");
}

#[test]
fn unknown_beacon_rows_are_skipped_and_counted() {
    let dir = folder(&[
        ("beacons.csv", BEACONS),
        ("rssi.csv", "t,beacon,rssi\n0.1,A,-70\n0.2,Z,-71\n0.3,Z,-72\n0.4,B,-60\n0.5,Y,-80\n"),
        ("calibration.csv", "beacon,distance,rssi\nA,1,-59\nQ,2,-65\n"),
        ("fingerprints.csv", "x,y,beacon,rssi\n0,0,A,-60\n0,0,Z,-61\n"),
    ]);
    let (s, report) = read_scenario(dir.path()).expect("valid scenario");
    assert_eq!(s.rssi.len(), 2);
    assert_eq!((s.rssi[0].beacon, s.rssi[1].beacon), (0, 1));
    assert_eq!(s.calibration.len(), 1);
    assert_eq!(s.fingerprints.len(), 1);
    let rssi = &report.unknown_beacon_rows["rssi.csv"];
    assert_eq!((rssi["Z"], rssi["Y"]), (2, 1));
    assert_eq!(report.unknown_beacon_rows["calibration.csv"]["Q"], 1);
    assert_eq!(report.unknown_beacon_rows["fingerprints.csv"]["Z"], 1);
    assert_eq!(report.skipped_rows(), 5);
    let text = report.to_string();
    for line in [
        "rssi.csv: 2 rows for unknown beacon `Z` skipped",
        "rssi.csv: 1 row for unknown beacon `Y` skipped",
        "calibration.csv: 1 row for unknown beacon `Q` skipped",
        "fingerprints.csv: 1 row for unknown beacon `Z` skipped",
    ] {
        assert!(text.lines().any(|l| l == line), "report `{text}` lacks `{line}`");
    }
    assert!(!report.is_clean());
}

#[test]
fn out_of_order_times_are_sorted_stably_and_counted() {
    let dir = folder(&[
        ("beacons.csv", BEACONS),
        // Rows at t=0.3 and t=0.1 (second one) are earlier than a row above.
        ("rssi.csv", "t,beacon,rssi\n0.1,A,-1\n0.5,A,-2\n0.3,B,-3\n0.1,C,-4\n0.6,A,-5\n"),
        ("odom.csv", "t,x,y,theta\n-1,0,0,0\n-2,1,0,0\n-3,2,0,0\n"),
        ("truth.csv", "t,x,y\n0,0,0\n1,1,1\n2,2,2\n"),
    ]);
    let (s, report) = read_scenario(dir.path()).expect("valid scenario");
    let rssi: Vec<(f64, f64)> = s.rssi.iter().map(|r| (r.t_s, r.rssi_dbm)).collect();
    // Stable: the two t=0.1 rows keep their file order (-1 before -4).
    assert_eq!(rssi, [(0.1, -1.0), (0.1, -4.0), (0.3, -3.0), (0.5, -2.0), (0.6, -5.0)]);
    assert_eq!(report.out_of_order_rows["rssi.csv"], 2);
    let odom_t: Vec<f64> = s.odom.iter().map(|o| o.t_s).collect();
    assert_eq!(odom_t, [-3.0, -2.0, -1.0]);
    assert_eq!(s.odom[0].pose_in_odom.x, 2.0);
    assert_eq!(report.out_of_order_rows["odom.csv"], 2);
    assert!(!report.out_of_order_rows.contains_key("truth.csv"));
    let text = report.to_string();
    assert!(text.contains("rssi.csv: 2 rows out of time order, sorted by t"), "{text}");
}

#[test]
fn duplicate_beacon_id_names_both_lines() {
    let e = read_err(&[("beacons.csv", "id,x,y\nA,0,0\nB,1,0\nA,2,2\n")]);
    assert!(matches!(&e, IoError::DuplicateBeacon { line: 4, id, first_line: 2, .. } if id == "A"), "{e:?}");
    assert_names(&e, "beacons.csv line 4, column `id`: beacon `A` already defined on line 2");
}

#[test]
fn empty_beacon_id_is_a_parse_error() {
    let e = read_err(&[("beacons.csv", "id,x,y\nA,0,0\n  ,1,0\n")]);
    assert!(matches!(&e, IoError::Parse { line: 3, column: Some(c), .. } if c == "id"), "{e:?}");
    assert_names(&e, "beacons.csv line 3, column `id`: is empty");
    let e = read_err(&[("beacons.csv", BEACONS), ("rssi.csv", "t,beacon,rssi\n0,,-70\n")]);
    assert_names(&e, "rssi.csv line 2, column `beacon`: is empty");
}

#[test]
fn half_given_model_is_an_error_naming_the_missing_column() {
    let e = read_err(&[("beacons.csv", "id,x,y,rssi_at_1m,path_loss_exponent\nA,0,0,-59,2\nB,1,0,-60,\n")]);
    assert!(matches!(&e, IoError::Parse { line: 3, column: Some(c), .. } if c == "path_loss_exponent"), "{e:?}");
    assert_names(&e, "beacons.csv line 3, column `path_loss_exponent`");
    assert_names(&e, "`rssi_at_1m` is given");

    let e = read_err(&[("beacons.csv", "id,x,y,rssi_at_1m,path_loss_exponent\nA,0,0,,2\n")]);
    assert!(matches!(&e, IoError::Parse { line: 2, column: Some(c), .. } if c == "rssi_at_1m"), "{e:?}");
    assert_names(&e, "beacons.csv line 2, column `rssi_at_1m`");

    // The exponent column is absent altogether.
    let e = read_err(&[("beacons.csv", "id,x,y,rssi_at_1m\nA,0,0,-59\n")]);
    assert!(matches!(&e, IoError::Parse { line: 2, column: Some(c), .. } if c == "path_loss_exponent"), "{e:?}");
}

#[test]
fn both_model_fields_empty_means_uncalibrated() {
    let dir = folder(&[("beacons.csv", "id,x,y,z,rssi_at_1m,path_loss_exponent\nA,0,0,,-59,2\nB,1,0,2.5,,\n")]);
    let b = read_beacons(dir.path()).expect("valid");
    let m = b[0].model.expect("A is calibrated");
    assert_eq!((m.rssi_at_1m_dbm, m.path_loss_exponent), (-59.0, 2.0));
    assert_eq!(b[0].z_m, None);
    assert_eq!(b[1].model, None);
    assert_eq!(b[1].z_m, Some(2.5));
}

#[test]
fn non_positive_exponent_is_a_parse_error() {
    for bad in ["0", "-1.5", "-0"] {
        let text = format!("id,x,y,rssi_at_1m,path_loss_exponent\nA,0,0,-59,2\nB,1,1,-59,{bad}\n");
        let e = read_err(&[("beacons.csv", &text)]);
        match &e {
            IoError::Parse { line, column, value, .. } => {
                assert_eq!((*line, column.as_deref(), value.as_str()), (3, Some("path_loss_exponent"), bad));
            }
            other => panic!("{bad}: wrong kind: {other:?}"),
        }
        assert_names(&e, &format!("beacons.csv line 3, column `path_loss_exponent`: `{bad}` must be > 0"));
    }
}

#[test]
fn non_positive_calibration_distance_is_a_parse_error() {
    for bad in ["0", "-0.5"] {
        let text = format!("beacon,distance,rssi\nA,1,-59\nA,{bad},-50\n");
        let e = read_err(&[("beacons.csv", BEACONS), ("calibration.csv", &text)]);
        assert!(matches!(&e, IoError::Parse { line: 3, column: Some(c), .. } if c == "distance"), "{bad}: {e:?}");
        assert_names(&e, &format!("calibration.csv line 3, column `distance`: `{bad}` must be > 0"));
    }
}

#[test]
fn utf8_bom_is_accepted() {
    let dir = folder(&[
        ("beacons.csv", "\u{feff}id,x,y\nA,0,0\n"),
        ("rssi.csv", "\u{feff}t,beacon,rssi\n0.5,A,-70\n"),
    ]);
    let (s, report) = read_scenario(dir.path()).expect("BOM accepted");
    assert_eq!(s.beacons[0].id.0, "A");
    assert_eq!(s.rssi.len(), 1);
    assert!(report.is_clean(), "{report}");
}

#[test]
fn columns_in_another_order_are_read_by_name() {
    let dir = folder(&[
        ("beacons.csv", "path_loss_exponent,y,id,rssi_at_1m,x\n2.5,3,A,-61,1\n"),
        ("rssi.csv", "rssi,t,beacon\n-70,0.25,A\n"),
        ("odom.csv", "theta,y,t,x\n0.5,2,1,3\n"),
        ("fingerprints.csv", "rssi,beacon,y,x\n-65,A,7,6\n"),
    ]);
    let (s, _) = read_scenario(dir.path()).expect("valid");
    let b = &s.beacons[0];
    assert_eq!((b.id.0.as_str(), b.position.x, b.position.y), ("A", 1.0, 3.0));
    let m = b.model.expect("model");
    assert_eq!((m.rssi_at_1m_dbm, m.path_loss_exponent), (-61.0, 2.5));
    assert_eq!((s.rssi[0].t_s, s.rssi[0].rssi_dbm), (0.25, -70.0));
    let o = s.odom[0];
    assert_eq!((o.t_s, o.pose_in_odom.x, o.pose_in_odom.y, o.pose_in_odom.theta), (1.0, 3.0, 2.0, 0.5));
    let f = s.fingerprints[0];
    assert_eq!((f.x_m, f.y_m, f.rssi_dbm), (6.0, 7.0, -65.0));
}

#[test]
fn extra_unknown_columns_are_ignored_and_reported() {
    let dir = folder(&[
        ("beacons.csv", "id,name,x,y,rssi_at_1M\nA,door,0,0,-59\n"),
        ("rssi.csv", "t,beacon,rssi,channel\n0.1,A,-70,37\n"),
    ]);
    let (s, report) = read_scenario(dir.path()).expect("valid");
    // `rssi_at_1M` is not `rssi_at_1m`: ignored, so the beacon has no model,
    // and the report points at the likely typo.
    assert_eq!(s.beacons[0].model, None);
    assert_eq!(s.rssi[0].rssi_dbm, -70.0);
    assert_eq!(report.ignored_columns["beacons.csv"], ["name", "rssi_at_1M"]);
    assert_eq!(report.ignored_columns["rssi.csv"], ["channel"]);
    assert!(report.to_string().contains("beacons.csv: unknown columns `name`, `rssi_at_1M` ignored"), "{report}");
}

#[test]
fn whitespace_around_fields_and_headers_is_trimmed() {
    let dir = folder(&[("beacons.csv", " id , x ,y\n  A  , 1.5 ,\t2\n"), ("rssi.csv", "t, beacon ,rssi\n 0 , A , -70 \n")]);
    let (s, _) = read_scenario(dir.path()).expect("valid");
    assert_eq!((s.beacons[0].id.0.as_str(), s.beacons[0].position.x, s.beacons[0].position.y), ("A", 1.5, 2.0));
    assert_eq!(s.rssi[0].beacon, 0);
}

#[test]
fn empty_required_number_is_a_parse_error() {
    let e = read_err(&[("beacons.csv", BEACONS), ("truth.csv", "t,x,y\n0,1,\n")]);
    assert!(matches!(&e, IoError::Parse { line: 2, column: Some(c), .. } if c == "y"), "{e:?}");
    assert_names(&e, "truth.csv line 2, column `y`: is empty, a number is required");
}

#[test]
fn empty_files_are_errors() {
    let e = read_err(&[("beacons.csv", "")]);
    assert!(matches!(&e, IoError::Empty { .. }), "{e:?}");
    assert_names(&e, "beacons.csv: empty file");
    let e = read_err(&[("beacons.csv", "id,x,y\n")]);
    assert!(matches!(&e, IoError::Empty { .. }), "{e:?}");
    let e = read_err(&[("beacons.csv", BEACONS), ("odom.csv", "\n\n")]);
    assert!(matches!(&e, IoError::Empty { path } if path.ends_with("odom.csv")), "{e:?}");
    // A header without rows is a valid empty series.
    let dir = folder(&[("beacons.csv", BEACONS), ("odom.csv", "t,x,y,theta\n")]);
    assert!(read_scenario(dir.path()).expect("valid").0.odom.is_empty());
}

#[test]
fn duplicate_column_is_an_error() {
    let e = read_err(&[("beacons.csv", BEACONS), ("rssi.csv", "t,beacon,rssi,rssi\n0,A,-70,-71\n")]);
    assert!(matches!(&e, IoError::DuplicateColumn { column, .. } if column == "rssi"), "{e:?}");
    assert_names(&e, "rssi.csv line 1 (header), column `rssi`");
}

#[test]
fn invalid_utf8_names_line_and_column() {
    let dir = folder(&[("beacons.csv", BEACONS)]);
    fs::write(dir.path().join("rssi.csv"), b"t,beacon,rssi\n0,A,-70\n1,\xff\xfe,-70\n").expect("write");
    let e = read_scenario(dir.path()).unwrap_err();
    assert!(matches!(&e, IoError::Parse { line: 3, column: Some(c), .. } if c == "beacon"), "{e:?}");
    assert_names(&e, "rssi.csv line 3, column `beacon`: is not valid UTF-8");
}

fn poses(text: &str) -> Result<Vec<beaconloc::PoseEstimate>, IoError> {
    let dir = folder(&[("poses.csv", text)]);
    read_poses(&dir.path().join("poses.csv"))
}

#[test]
fn poses_read_with_optional_theta_and_covariance() {
    let p = poses("t,x,y,theta,method,var_x,var_y,cov_xy\n0,1,2,,trilat,0.5,0.25,-0.1\n1,1,2,0.3,pf,,,\n").expect("valid");
    assert_eq!(p[0].theta_rad, None);
    assert_eq!(p[0].method, "trilat");
    let c = p[0].covariance.expect("covariance");
    assert_eq!((c.xx, c.yy, c.xy), (0.5, 0.25, -0.1));
    assert_eq!((p[1].theta_rad, p[1].covariance), (Some(0.3), None));
    let p = poses("method,t,x,y,theta\nfp,0,1,2,0\n").expect("no covariance columns");
    assert_eq!(p[0].covariance, None);
}

#[test]
fn poses_partial_covariance_is_an_error() {
    let e = poses("t,x,y,theta,method,var_x,var_y,cov_xy\n0,1,2,0,pf,0.5,,0\n").unwrap_err();
    assert!(matches!(&e, IoError::Parse { line: 2, column: Some(c), .. } if c == "var_y"), "{e:?}");
    assert_names(&e, "poses.csv line 2, column `var_y`");
    let e = poses("t,x,y,theta,method,var_x\n0,1,2,0,pf,0.5\n").unwrap_err();
    assert!(matches!(&e, IoError::Parse { line: 2, column: Some(c), .. } if c == "var_y"), "{e:?}");
}

#[test]
fn poses_negative_variance_and_empty_method_are_errors() {
    let e = poses("t,x,y,theta,method,var_x,var_y,cov_xy\n0,1,2,0,pf,-0.5,1,0\n").unwrap_err();
    assert_names(&e, "poses.csv line 2, column `var_x`: `-0.5` must be >= 0");
    let e = poses("t,x,y,theta,method\n0,1,2,0,\n").unwrap_err();
    assert_names(&e, "poses.csv line 2, column `method`: is empty");
    let e = poses("t,x,y,method\n0,1,2,pf\n").unwrap_err();
    assert!(matches!(&e, IoError::MissingColumn { column, .. } if column == "theta"), "{e:?}");
}

#[test]
fn read_beacons_accepts_the_file_or_its_folder() {
    let dir = folder(&[("beacons.csv", BEACONS)]);
    let from_dir = read_beacons(dir.path()).expect("dir");
    let from_file = read_beacons(&dir.path().join("beacons.csv")).expect("file");
    assert_eq!(from_dir, from_file);
    assert_eq!(from_dir.len(), 3);
    let e = read_beacons(Path::new("/nonexistent/beacons.csv")).unwrap_err();
    assert!(matches!(e, IoError::MissingFile { .. }));
}

// Hostile input (issue 15): absurd-but-finite values and timestamps in
// the wrong unit.

#[test]
fn times_in_nanoseconds_since_the_epoch_are_converted_and_noted() {
    let ns = |s: f64| format!("{}", ((1.766e9 + s) * 1e9) as u64);
    let rssi = format!("t,beacon,rssi\n{},A,-70\n{},B,-71\n{},C,-72\n", ns(0.0), ns(0.5), ns(1.0));
    let odom = format!("t,x,y,theta\n{},0,0,0\n{},0.1,0,0\n", ns(0.0), ns(1.0));
    let dir = folder(&[("beacons.csv", BEACONS), ("rssi.csv", &rssi), ("odom.csv", &odom)]);
    let (s, report) = read_scenario(dir.path()).unwrap();
    assert!((s.rssi[1].t_s - (1.766e9 + 0.5)).abs() < 1e-5, "{}", s.rssi[1].t_s);
    assert!((s.odom[1].t_s - (1.766e9 + 1.0)).abs() < 1e-5);
    let text = report.to_string();
    assert!(text.contains("rssi.csv:t: times in nanoseconds since the epoch, converted to seconds"), "{text}");
    assert!(!report.is_clean());
}

#[test]
fn one_timestamp_in_another_unit_is_refused_by_line_not_looped_over() {
    let mut rssi = String::from("t,beacon,rssi\n");
    for k in 0..200 {
        let t = if k == 98 { "1e16".to_string() } else { format!("{}", 0.1 * k as f64) };
        rssi.push_str(&format!("{t},A,-70\n"));
    }
    let e = read_err(&[("beacons.csv", BEACONS), ("rssi.csv", &rssi)]);
    assert_names(&e, "rssi.csv line 100, column `t`: `10000000000000000`");
    assert_names(&e, "looks like microseconds since the epoch");
}

#[test]
fn files_on_different_clocks_are_refused() {
    let rssi = "t,beacon,rssi\n1766000000,A,-70\n1766000001,B,-70\n";
    let odom = "t,x,y,theta\n0,0,0,0\n1,0.1,0,0\n";
    let e = read_err(&[("beacons.csv", BEACONS), ("rssi.csv", rssi), ("odom.csv", odom)]);
    assert!(matches!(e, IoError::Inconsistent { .. }), "{e:?}");
    assert_names(&e, "the files do not share a clock: odom.csv starts at t = 0 s and rssi.csv ends at t = 1766000001 s");
}

#[test]
fn absurd_coordinates_and_rssi_are_refused_with_their_place() {
    let e = read_err(&[("beacons.csv", "id,x,y\nA,0,0\nB,1e308,0\n")]);
    assert_names(&e, "beacons.csv line 3, column `x`: `1e308` is beyond 100000 m");
    for (bad, col) in [("1e308", "rssi"), ("81", "rssi"), ("-128", "rssi")] {
        let rssi = format!("t,beacon,rssi\n0,A,-70\n0.1,B,{bad}\n");
        let e = read_err(&[("beacons.csv", BEACONS), ("rssi.csv", &rssi)]);
        assert_names(&e, &format!("rssi.csv line 3, column `{col}`: `{bad}` is outside [-127, 20] dBm"));
    }
    let e = read_err(&[("beacons.csv", BEACONS), ("fingerprints.csv", "x,y,beacon,rssi\n1,1,A,-70\n1,-2e200,A,-70\n")]);
    assert_names(&e, "fingerprints.csv line 3, column `y`: `-2e200` is beyond");
    let e = read_err(&[("beacons.csv", BEACONS), ("calibration.csv", "beacon,distance,rssi\nA,1,-60\nA,2,+81\n")]);
    assert_names(&e, "calibration.csv line 3, column `rssi`: `+81` is outside");
    let e = read_err(&[("beacons.csv", BEACONS), ("truth.csv", "t,x,y\n0,0,0\n1,1e300,0\n")]);
    assert_names(&e, "truth.csv line 3, column `x`");
    // A beacon model no radio or building has: used to run to exit 0 with
    // every range collapsed.
    for (a, n, col, why) in [("1e308", "2", "rssi_at_1m", "is outside [-127, 20] dBm"), ("81", "2", "rssi_at_1m", "is outside"), ("-60", "1e308", "path_loss_exponent", "is above 10")] {
        let b = format!("id,x,y,rssi_at_1m,path_loss_exponent\nA,0,0,-60,2\nB,5,0,{a},{n}\n");
        let e = read_err(&[("beacons.csv", &b)]);
        assert_names(&e, &format!("beacons.csv line 3, column `{col}`: `{}` {why}", if col == "rssi_at_1m" { a } else { n }));
    }
}

#[test]
fn a_map_resolution_of_1e_300_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let mut pgm = b"P5\n2 2\n255\n".to_vec();
    pgm.extend([254u8, 254, 0, 254]);
    fs::write(dir.path().join("map.pgm"), pgm).unwrap();
    let yaml = "image: map.pgm\nmode: trinary\nresolution: 1e-300\norigin: [0.0, 0.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n";
    fs::write(dir.path().join("map.yaml"), yaml).unwrap();
    let e = beaconloc_io::read_map(&dir.path().join("map.yaml")).unwrap_err();
    assert_names(&e, "map.yaml");
    assert_names(&e, "must be within [0.001, 100] m per cell");
    fs::write(dir.path().join("map.yaml"), yaml.replace("1e-300", "0.05")).unwrap();
    assert!(beaconloc_io::read_map(&dir.path().join("map.yaml")).is_ok());
}
