//! The track plot on the independent example scenario
//! (../shared/peers/example-scenario, read with beaconloc-io), with poses
//! made by `beaconloc::pipeline` here: the PNG's size and content, the SVG's
//! legend, the bad-extension error, and a scenario without truth.

use std::path::{Path, PathBuf};

use beaconloc::world::grid::{Cell, OccupancyGrid};
use beaconloc::pipeline::{self, resolve_models, Calibrate, LocateConfig, Method};
use beaconloc::{PathLossModel, Point2, PoseEstimate, Scenario};
use beaconloc_experiments::track::{write_track_plot, TrackPlot, MAX_POINTS_PER_SERIES};
use beaconloc_experiments::Error;

fn example() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/peers/example-scenario")
}

/// The example scenario and two methods' poses on it (trilateration and the particle filter).
fn scenario_and_poses() -> (Scenario, Vec<PoseEstimate>) {
    let (s, _) = beaconloc_io::read_scenario(&example()).unwrap();
    let default = PathLossModel::new(-59.0, 2.0).unwrap();
    let models: Vec<PathLossModel> = resolve_models(&s, default, Calibrate::PerBeacon).into_iter().map(|m| m.0).collect();
    let mut poses = Vec::new();
    for method in ["trilat", "pf"] {
        let m: Method = method.parse().unwrap();
        let (mut p, _) = pipeline::locate(&s, m, &models, &LocateConfig::default(), &mut ()).unwrap();
        for e in &mut p {
            e.method = pipeline::label(&m, &beaconloc::FilterSpec::default());
        }
        poses.extend(p);
    }
    (s, poses)
}

/// The 8 m x 6 m room's outline as walls and as a 0.1 m occupancy grid.
fn room() -> (Vec<(f64, f64, f64, f64)>, OccupancyGrid) {
    let walls = vec![(0.0, 0.0, 8.0, 0.0), (8.0, 0.0, 8.0, 6.0), (8.0, 6.0, 0.0, 6.0), (0.0, 6.0, 0.0, 0.0)];
    let (w, h) = (82, 62);
    let cells = (0..w * h)
        .map(|i| {
            let (cx, cy) = (i % w, i / w);
            if cx == 0 || cy == 0 || cx == w - 1 || cy == h - 1 { Cell::Occupied } else { Cell::Free }
        })
        .collect();
    (walls, OccupancyGrid::new(0.1, Point2::new(-0.1, -0.1), w, h, cells).unwrap())
}

const BEACON_RED: [u8; 3] = [214, 39, 40];

#[test]
fn png_has_the_expected_size_and_red_beacons_where_the_beacons_are() {
    let (s, poses) = scenario_and_poses();
    let (walls, grid) = room();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("track.png");
    let plot = TrackPlot { scenario: &s, map: Some(&grid), walls: &walls, poses: &poses };
    let summary = write_track_plot(&plot, &path).unwrap();
    assert!(summary.error_panel);
    let labels: Vec<&str> = summary.methods.iter().map(|m| m.label.as_str()).collect();
    assert_eq!(labels, ["trilat-gn_ab", "pf_ab"]);
    for m in &summary.methods {
        let e = m.error.unwrap_or_else(|| panic!("{} was not scored", m.label));
        assert!(e.count > 10 && e.mean_m < 3.0, "{}: {e:?}", m.label);
        assert_eq!(m.drawn, m.poses.min(MAX_POINTS_PER_SERIES));
    }

    let img = image::open(&path).unwrap().to_rgb8();
    assert_eq!(img.width(), 1200);
    // The map panel, then the 420 px error panel below it.
    assert!(img.height() > 420 + 300, "{}", img.height());
    let area = summary.map_area;
    assert!(area.y_px.1 < (img.height() - 420) as i32, "{area:?}");
    let red_near = |x: f64, y: f64| {
        let (c, r) = area.pixel(x, y);
        let (c, r) = (c.round() as i64, r.round() as i64);
        (r - 6..=r + 6)
            .flat_map(|rr| (c - 6..=c + 6).map(move |cc| (cc, rr)))
            .filter(|&(cc, rr)| cc >= 0 && rr >= 0 && cc < img.width() as i64 && rr < img.height() as i64)
            .filter(|&(cc, rr)| img.get_pixel(cc as u32, rr as u32).0 == BEACON_RED)
            .count()
    };
    for b in &s.beacons {
        let n = red_near(b.position.x, b.position.y);
        assert!(n >= 10, "beacon {}: {n} red pixels around it", b.id);
    }
    // The middle of the room has no beacon.
    assert_eq!(red_near(4.0, 3.0), 0);
    // The occupied cells are drawn: grey at the room's bottom-left corner cell.
    let (c, r) = area.pixel(-0.05, -0.05);
    assert_eq!(img.get_pixel(c.round() as u32, r.round() as u32).0, [127, 127, 127]);
}

#[test]
fn svg_holds_the_legend_labels_and_the_error_panel() {
    let (s, poses) = scenario_and_poses();
    let (walls, _) = room();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("track.SVG");
    let plot = TrackPlot { scenario: &s, map: None, walls: &walls, poses: &poses };
    write_track_plot(&plot, &path).unwrap();
    let svg = std::fs::read_to_string(&path).unwrap();
    assert!(svg.starts_with("<svg"), "{}", &svg[..svg.len().min(80)]);
    for label in ["truth", "beacons", "walls", "trilat-gn_ab", "pf_ab", "Tracks against the ground truth", "Position error against the interpolated ground truth"] {
        assert!(svg.contains(label), "no `{label}` in the SVG");
    }
    assert!(!svg.contains("map: occupied cells"), "no map was given");
    // The error panel's legend names each method's mean error.
    assert!(svg.contains("pf_ab: mean "), "no error legend for pf_ab");
}

#[test]
fn without_truth_the_title_says_so_and_there_is_no_error_panel() {
    let (mut s, poses) = scenario_and_poses();
    s.truth.clear();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("track.svg");
    let summary = write_track_plot(&TrackPlot { scenario: &s, map: None, walls: &[], poses: &poses }, &path).unwrap();
    assert!(!summary.error_panel);
    assert!(summary.methods.iter().all(|m| m.error.is_none()));
    let svg = std::fs::read_to_string(&path).unwrap();
    assert!(svg.contains("no ground truth: no error panel"));
    assert!(!svg.contains("Position error"));
}

#[test]
fn a_million_estimates_make_a_small_svg() {
    let (s, _) = beaconloc_io::read_scenario(&example()).unwrap();
    let poses: Vec<PoseEstimate> = (0..1_000_000)
        .map(|i| {
            let t = i as f64 * 382.0 / 1e6;
            PoseEstimate { t_s: t, x_m: 4.0 + 3.0 * (t / 20.0).cos(), y_m: 3.0 + 2.0 * (t / 20.0).sin(), theta_rad: None, method: "dense".into(), covariance: None }
        })
        .collect();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("dense.svg");
    let summary = write_track_plot(&TrackPlot { scenario: &s, map: None, walls: &[], poses: &poses }, &path).unwrap();
    assert_eq!(summary.methods[0].poses, 1_000_000);
    assert!(summary.methods[0].drawn <= MAX_POINTS_PER_SERIES);
    assert_eq!(summary.methods[0].error.unwrap().count, 1_000_000);
    let bytes = std::fs::metadata(&path).unwrap().len();
    assert!(bytes < 2_000_000, "{bytes} bytes");
}

#[test]
fn an_unknown_extension_is_an_error_naming_the_path() {
    let (s, poses) = scenario_and_poses();
    let dir = tempfile::tempdir().unwrap();
    for name in ["track.jpg", "track"] {
        let path = dir.path().join(name);
        let err = write_track_plot(&TrackPlot { scenario: &s, map: None, walls: &[], poses: &poses }, &path).unwrap_err();
        assert!(matches!(&err, Error::Plot { path: p, .. } if *p == path), "{err:?}");
        assert!(err.to_string().contains(name), "{err}");
        assert!(!path.exists());
    }
}
