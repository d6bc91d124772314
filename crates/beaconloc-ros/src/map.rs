//! The occupancy grid of a scenario's `map.yaml` (ROS `map_server`
//! format) as a `nav_msgs/OccupancyGrid`, for the `/map` topic.
//!
//! Requires a map that [`beaconloc_io::read_map`] accepts: the workspace's
//! one map reader, whose docs give the rules (thresholds, `negate`, `mode`,
//! 8-bit PGM or PNG, `origin` yaw 0). This module only converts the grid:
//! occupied cells become 100, free 0, unknown -1, row-major from the
//! bottom row (the grid's order and `nav_msgs`' alike), with the grid's
//! resolution and origin.
//!
//! Reference: `nav_msgs/msg/OccupancyGrid` and `MapMetaData`.
//!
//! # Example
//! ```no_run
//! let msg = beaconloc_ros::map::load_map("scenario/map.yaml".as_ref(), "map")?;
//! assert_eq!(msg.data.len(), (msg.info.width * msg.info.height) as usize);
//! # Ok::<(), beaconloc_ros::NodeError>(())
//! ```

use std::path::Path;

use beaconloc::world::grid::{Cell, OccupancyGrid as Grid};
use beaconloc_bag::msg::builtin_interfaces::Time;
use beaconloc_bag::msg::geometry_msgs::{Point, Pose, Quaternion};
use beaconloc_bag::msg::nav_msgs::{MapMetaData, OccupancyGrid};
use beaconloc_bag::msg::std_msgs::Header;

use crate::error::{NodeError, Result};

/// The occupancy grid of `yaml` in `frame_id`, read with
/// [`beaconloc_io::read_map`].
pub fn load_map(yaml: &Path, frame_id: &str) -> Result<OccupancyGrid> {
    grid_msg(&beaconloc_io::read_map(yaml)?, frame_id)
}

/// `grid` as a `nav_msgs/OccupancyGrid` in `frame_id`, unstamped (the node
/// stamps it when it publishes).
///
/// Errors: a grid wider or taller than `u32::MAX` cells.
pub fn grid_msg(grid: &Grid, frame_id: &str) -> Result<OccupancyGrid> {
    let (w, h) = (grid.width(), grid.height());
    let too_big = || NodeError::Param { name: "map", value: format!("{w} x {h} cells"), why: "nav_msgs/OccupancyGrid holds at most u32::MAX cells a side".into() };
    let (width, height) = (u32::try_from(w).map_err(|_| too_big())?, u32::try_from(h).map_err(|_| too_big())?);
    let data = grid
        .cells()
        .iter()
        .map(|c| match c {
            Cell::Occupied => 100,
            Cell::Free => 0,
            Cell::Unknown => -1,
        })
        .collect();
    let o = grid.origin();
    Ok(OccupancyGrid {
        header: Header { stamp: Time::default(), frame_id: frame_id.to_string() },
        info: MapMetaData {
            map_load_time: Time::default(),
            resolution: grid.resolution_m() as f32,
            width,
            height,
            // The reader accepts only unrotated maps.
            origin: Pose { position: Point { x: o.x, y: o.y, z: 0.0 }, orientation: Quaternion::from_yaw(0.0) },
        },
        data,
    })
}

/// Most cells of a received map (as [`beaconloc_io::MAX_MAP_CELLS`] for files).
pub const MAX_MAP_CELLS: u64 = beaconloc_io::MAX_MAP_CELLS;

/// The grid of a received `nav_msgs/OccupancyGrid`, cells as nav2_amcl's
/// `convertMap` reads them: 0 free, 100 occupied, anything else unknown.
///
/// Errors (the reason, for a counted skip): a size that does not match
/// the data, more than [`MAX_MAP_CELLS`] cells, a rotated origin, or a
/// resolution or origin the grid refuses.
pub fn grid_of_msg(m: &OccupancyGrid) -> std::result::Result<Grid, String> {
    let (w, h) = (m.info.width as u64, m.info.height as u64);
    if w * h > MAX_MAP_CELLS {
        return Err(format!("{w} x {h} cells: more than {MAX_MAP_CELLS}"));
    }
    if w * h != m.data.len() as u64 {
        return Err(format!("{w} x {h} cells but {} data values", m.data.len()));
    }
    let o = m.info.origin;
    match o.orientation.yaw() {
        Some(yaw) if yaw.abs() < 1e-9 => {}
        _ => return Err("a rotated (or zero-quaternion) origin: only unrotated maps are read".into()),
    }
    if !(beaconloc::is_coordinate(o.position.x) && beaconloc::is_coordinate(o.position.y)) {
        return Err(format!("origin ({}, {}) is not a coordinate within 1e5 m", o.position.x, o.position.y));
    }
    let cells = m
        .data
        .iter()
        .map(|v| match v {
            0 => Cell::Free,
            100 => Cell::Occupied,
            _ => Cell::Unknown,
        })
        .collect();
    Grid::new(f64::from(m.info.resolution), beaconloc::Point2::new(o.position.x, o.position.y), w as usize, h as usize, cells)
        .map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pgm_map_is_flipped_and_thresholded() {
        let dir = tempfile::tempdir().unwrap();
        // 3 x 2: top row black (occupied), white (free), grey (unknown); bottom row white.
        let mut pgm = b"P5\n# a comment\n3 2\n255\n".to_vec();
        pgm.extend([0u8, 254, 205, 254, 254, 254]);
        std::fs::write(dir.path().join("m.pgm"), pgm).unwrap();
        std::fs::write(dir.path().join("map.yaml"), "image: m.pgm\nresolution: 0.05\norigin: [-1.0, -2.0, 0.0]\n").unwrap();
        let g = load_map(&dir.path().join("map.yaml"), "map").unwrap();
        assert_eq!((g.info.width, g.info.height, g.info.resolution), (3, 2, 0.05));
        assert_eq!(g.data, [0, 0, 0, 100, 0, -1]);
        assert_eq!((g.info.origin.position.x, g.info.origin.position.y), (-1.0, -2.0));
        assert_eq!(g.info.origin.orientation, Quaternion::from_yaw(0.0));
        assert_eq!(g.header.frame_id, "map");
    }

    #[test]
    fn bad_maps_are_errors_naming_the_file() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("m.pgm"), b"P5\n3 2\n255\n\x00").unwrap();
        std::fs::write(dir.path().join("map.yaml"), "image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n").unwrap();
        let e = load_map(&dir.path().join("map.yaml"), "map").unwrap_err().to_string();
        assert!(e.contains("m.pgm"), "{e}");
        std::fs::write(dir.path().join("map.yaml"), "image: m.pgm\nresolution: -1\norigin: [0, 0, 0]\n").unwrap();
        let e = load_map(&dir.path().join("map.yaml"), "map").unwrap_err().to_string();
        assert!(e.contains("map.yaml") && e.contains("resolution"), "{e}");
    }

    /// The stricter rules of the one reader, which the hand-written ROS
    /// reader it replaced did not apply.
    #[test]
    fn rotated_maps_and_equal_thresholds_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("m.pgm"), b"P5\n1 1\n255\n\x00").unwrap();
        for (yaml, why) in [
            ("image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0.5]\n", "yaw"),
            ("image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nfree_thresh: 0.5\noccupied_thresh: 0.5\n", "thresholds"),
            ("image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 2\n", "negate"),
        ] {
            std::fs::write(dir.path().join("map.yaml"), yaml).unwrap();
            let e = load_map(&dir.path().join("map.yaml"), "map").unwrap_err().to_string();
            assert!(e.contains("map.yaml") && e.contains(why), "{yaml}: {e}");
        }
    }
}
