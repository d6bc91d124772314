//! Laser sweeps and laser-localizer poses between ROS messages and the
//! core types: `sensor_msgs/LaserScan` and [`beaconloc::world::laser::LaserScan`],
//! the laser's mount from `/tf_static`, and `geometry_msgs/PoseWithCovarianceStamped`
//! (nav2 AMCL's `amcl_pose`) and [`beaconloc::PoseEstimate`].
//!
//! Requires nothing. `LaserScan` holds `float32`: a value goes to the
//! message as the nearest `f32` and comes back as the shortest decimal
//! that gives that `f32` (so `0.1` comes back as `0.1`, not
//! `0.10000000149011612`, and a CSV value with up to 6 significant digits
//! crosses a bag unchanged). The beam count is the number of ranges
//! (`angle_max` is written as `angle_min + (n - 1) * angle_increment` and
//! not read); a negative `angle_increment` (a laser sweeping clockwise) is
//! read as the same beams in counter-clockwise order; NaN ranges (REP 117
//! "erroneous") are read as `+inf`, as `scans.csv` reads them; intensities,
//! `time_increment` and `scan_time` are not kept.
//!
//! Reference: ROS `sensor_msgs/msg/LaserScan`, REP 117, REP 105 (frames);
//! nav2_amcl (`amcl_pose`: pose in `map`, 6x6 covariance, row-major).

use std::collections::BTreeMap;

use beaconloc::world::laser::{LaserScan, LaserSpec};
use beaconloc::{Cov2, PoseEstimate, Pose2};

use crate::error::{BagError, Result};
use crate::msg::builtin_interfaces::Time;
use crate::msg::geometry_msgs::{
    Point, Pose, PoseWithCovariance, PoseWithCovarianceStamped, Quaternion, Transform, TransformStamped, Vector3,
};
use crate::msg::sensor_msgs::LaserScan as LaserScanMsg;
use crate::msg::std_msgs::Header;
use crate::msg::RosMessage;

/// `x` as the shortest decimal that reads back as `x` in `f32`, then as
/// the `f64` of that decimal; non-finite values unchanged.
pub fn f64_of_f32(x: f32) -> f64 {
    if !x.is_finite() {
        return f64::from(x);
    }
    match format!("{x}").parse::<f64>() {
        // Checked, not assumed: decimal to f64 to f32 rounds twice.
        Ok(d) if d as f32 == x => d,
        _ => f64::from(x),
    }
}

fn f32_of(name: &str, x: f64) -> Result<f32> {
    let y = x as f32;
    if x.is_finite() && !y.is_finite() {
        return Err(BagError::Encode {
            type_name: LaserScanMsg::TYPE_NAME.into(),
            reason: format!("{name} = {} does not fit a float32", beaconloc_io::format_f64(x)),
        });
    }
    Ok(y)
}

/// The core sweep of a `LaserScan` message, with the laser at `mount` in
/// the robot frame (see the module docs for the conversions).
///
/// Errors (a message the scenario cannot hold, to be counted as a skip):
/// no ranges, a zero or non-finite `angle_increment`, non-finite angles or
/// range limits, `range_min >= range_max`.
pub fn scan_from_msg(m: &LaserScanMsg, mount: Pose2) -> std::result::Result<LaserScan, String> {
    let n = m.ranges.len();
    let mut ranges_m: Vec<f64> =
        m.ranges.iter().map(|&r| if r.is_nan() { f64::INFINITY } else { f64_of_f32(r) }).collect();
    let mut angle_min_rad = f64_of_f32(m.angle_min);
    let mut angle_increment_rad = f64_of_f32(m.angle_increment);
    if angle_increment_rad < 0.0 && n > 0 {
        angle_min_rad += (n - 1) as f64 * angle_increment_rad;
        angle_increment_rad = -angle_increment_rad;
        ranges_m.reverse();
    }
    let spec = LaserSpec {
        angle_min_rad,
        angle_increment_rad,
        n_beams: n,
        range_min_m: f64_of_f32(m.range_min),
        range_max_m: f64_of_f32(m.range_max),
        mount,
    };
    LaserScan::new(m.header.stamp.as_secs_f64(), spec, ranges_m).map_err(|e| e.to_string())
}

/// The `LaserScan` message of a sweep in `frame_id` (no intensities; zero
/// `time_increment` and `scan_time`, which a scenario does not record).
///
/// Errors: a time a ROS stamp cannot hold, a spec value beyond `f32`.
pub fn laser_scan_msg(scan: &LaserScan, frame_id: &str) -> Result<LaserScanMsg> {
    let s = &scan.spec;
    let last = s.angle(s.n_beams.saturating_sub(1));
    Ok(LaserScanMsg {
        header: Header { stamp: Time::from_secs_f64(scan.t_s)?, frame_id: frame_id.to_string() },
        angle_min: f32_of("angle_min", s.angle_min_rad)?,
        angle_max: f32_of("angle_max", last)?,
        angle_increment: f32_of("angle_increment", s.angle_increment_rad)?,
        time_increment: 0.0,
        scan_time: 0.0,
        range_min: f32_of("range_min", s.range_min_m)?,
        range_max: f32_of("range_max", s.range_max_m)?,
        // A finite range beyond f32 becomes inf: no return either way.
        ranges: scan.ranges_m.iter().map(|&r| r as f32).collect(),
        intensities: Vec::new(),
    })
}

/// Static transforms by child frame: (parent frame, child in parent).
/// A later transform of the same child replaces an earlier one, as tf2's
/// buffer does.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StaticTree(BTreeMap<String, (String, Pose2)>);

impl StaticTree {
    /// Adds the transforms of one `TFMessage`.
    pub fn add(&mut self, transforms: &[TransformStamped]) {
        for t in transforms {
            let q = t.transform.rotation;
            let yaw = q.yaw().unwrap_or(0.0);
            let v = t.transform.translation;
            self.0.insert(
                t.child_frame_id.trim_start_matches('/').to_string(),
                (t.header.frame_id.trim_start_matches('/').to_string(), Pose2::new(v.x, v.y, yaw)),
            );
        }
    }

    /// The pose of `frame` in `root`, composing the planar part of every
    /// transform up to `root` (the identity when `frame` is `root`);
    /// `None` when `root` is not on `frame`'s way up.
    pub fn pose_in(&self, frame: &str, root: &str) -> Option<Pose2> {
        let (mut cur, root) = (frame.trim_start_matches('/'), root.trim_start_matches('/'));
        let mut pose = Pose2::new(0.0, 0.0, 0.0);
        for _ in 0..64 {
            if cur == root {
                return Some(pose);
            }
            let (parent, t) = self.0.get(cur)?;
            let (s, c) = t.theta.sin_cos();
            pose = Pose2::new(t.x + c * pose.x - s * pose.y, t.y + s * pose.x + c * pose.y, beaconloc::wrap_angle(t.theta + pose.theta));
            cur = parent;
        }
        None
    }

    /// The pose of `frame` in the root of its tree (the robot's base frame
    /// for a laser), composing the planar part (x, y, yaw) of every
    /// transform on the way; `None` when `frame` has no transform.
    pub fn pose_in_root(&self, frame: &str) -> Option<Pose2> {
        let mut cur = frame.trim_start_matches('/');
        let mut pose = Pose2::new(0.0, 0.0, 0.0);
        let mut found = false;
        // A depth bound instead of cycle bookkeeping: real trees are a few links deep.
        for _ in 0..64 {
            let Some((parent, t)) = self.0.get(cur) else { break };
            let (s, c) = t.theta.sin_cos();
            pose = Pose2::new(t.x + c * pose.x - s * pose.y, t.y + s * pose.x + c * pose.y, beaconloc::wrap_angle(t.theta + pose.theta));
            cur = parent;
            found = true;
        }
        found.then_some(pose)
    }
}

/// The static transforms `base_frame -> laser frame` for the distinct
/// mounts of `scans` (none when every mount is zero), and each scan's
/// frame: `laser` for the first mount, `laser_1`, `laser_2`... for others.
pub fn mount_frames(scans: &[LaserScan], base_frame: &str, stamp: Time) -> (Vec<TransformStamped>, Vec<String>) {
    let mut mounts: Vec<Pose2> = Vec::new();
    let mut frames = Vec::with_capacity(scans.len());
    for s in scans {
        let k = match mounts.iter().position(|m| *m == s.spec.mount) {
            Some(k) => k,
            None => {
                mounts.push(s.spec.mount);
                mounts.len() - 1
            }
        };
        frames.push(if k == 0 { "laser".to_string() } else { format!("laser_{k}") });
    }
    let transforms = mounts
        .iter()
        .enumerate()
        .map(|(k, m)| TransformStamped {
            header: Header { stamp, frame_id: base_frame.to_string() },
            child_frame_id: if k == 0 { "laser".to_string() } else { format!("laser_{k}") },
            transform: Transform { translation: Vector3 { x: m.x, y: m.y, z: 0.0 }, rotation: Quaternion::from_yaw(m.theta) },
        })
        .collect();
    (transforms, frames)
}

/// The estimate of an `amcl_pose` message: x, y, yaw (none for a zero
/// quaternion), method `method`, covariance from the (x, y) block of the
/// 6x6 matrix. `None` (a counted skip) for a non-finite position or
/// covariance, or a negative variance.
pub fn pose_estimate_of(m: &PoseWithCovarianceStamped, method: &str) -> Option<PoseEstimate> {
    let p = m.pose.pose.position;
    let c = &m.pose.covariance;
    let cov = Cov2 { xx: c[0], yy: c[7], xy: c[1] };
    let ok = p.x.is_finite() && p.y.is_finite() && cov.xx >= 0.0 && cov.yy >= 0.0 && cov.xy.is_finite() && cov.xx.is_finite() && cov.yy.is_finite();
    ok.then(|| PoseEstimate {
        t_s: m.header.stamp.as_secs_f64(),
        x_m: p.x,
        y_m: p.y,
        theta_rad: m.pose.pose.orientation.yaw(),
        method: method.to_string(),
        covariance: Some(cov),
    })
}

/// The `PoseWithCovarianceStamped` of an estimate in `frame_id`: no heading
/// is a zero quaternion, the covariance fills the (x, y) block (zero when
/// the estimate has none).
pub fn pose_with_covariance_msg(e: &PoseEstimate, frame_id: &str) -> Result<PoseWithCovarianceStamped> {
    let mut covariance = [0.0; 36];
    if let Some(c) = e.covariance {
        covariance[0] = c.xx;
        covariance[1] = c.xy;
        covariance[6] = c.xy;
        covariance[7] = c.yy;
    }
    Ok(PoseWithCovarianceStamped {
        header: Header { stamp: Time::from_secs_f64(e.t_s)?, frame_id: frame_id.to_string() },
        pose: PoseWithCovariance {
            pose: Pose {
                position: Point { x: e.x_m, y: e.y_m, z: 0.0 },
                orientation: e.theta_rad.map_or(Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 0.0 }, Quaternion::from_yaw),
            },
            covariance,
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn msg(angle_min: f32, inc: f32, ranges: Vec<f32>) -> LaserScanMsg {
        LaserScanMsg { angle_min, angle_increment: inc, range_min: 0.02, range_max: 4.0, ranges, ..Default::default() }
    }

    #[test]
    fn clockwise_scans_are_read_counter_clockwise() {
        let m = msg(1.0, -0.5, vec![1.0, 2.0, 3.0]);
        let s = scan_from_msg(&m, Pose2::default()).unwrap();
        assert_eq!(s.ranges_m, [3.0, 2.0, 1.0]);
        assert_eq!((s.spec.angle_min_rad, s.spec.angle_increment_rad), (0.0, 0.5));
        // The same beam points the same way.
        assert_eq!(s.spec.angle(2), 1.0);
    }

    #[test]
    fn messages_the_scenario_cannot_hold_are_errors() {
        assert!(scan_from_msg(&msg(0.0, 0.1, vec![]), Pose2::default()).is_err());
        assert!(scan_from_msg(&msg(0.0, 0.0, vec![1.0]), Pose2::default()).is_err());
        assert!(scan_from_msg(&msg(f32::NAN, 0.1, vec![1.0]), Pose2::default()).is_err());
        let mut m = msg(0.0, 0.1, vec![1.0]);
        m.range_max = 0.0;
        assert!(scan_from_msg(&m, Pose2::default()).is_err());
        let s = scan_from_msg(&msg(0.0, 0.1, vec![f32::NAN, f32::NEG_INFINITY]), Pose2::default()).unwrap();
        assert_eq!(s.ranges_m, [f64::INFINITY, f64::NEG_INFINITY]);
    }

    #[test]
    fn mounts_compose_up_the_static_tree() {
        let t = |parent: &str, child: &str, x: f64, yaw: f64| TransformStamped {
            header: Header { frame_id: parent.into(), ..Default::default() },
            child_frame_id: child.into(),
            transform: Transform { translation: Vector3 { x, y: 0.0, z: 0.3 }, rotation: Quaternion::from_yaw(yaw) },
        };
        let mut tree = StaticTree::default();
        tree.add(&[t("base_link", "mast", 0.1, std::f64::consts::FRAC_PI_2), t("mast", "/laser", 0.2, 0.5)]);
        let p = tree.pose_in_root("laser").unwrap();
        assert!((p.x - 0.1).abs() < 1e-12 && (p.y - 0.2).abs() < 1e-12, "{p:?}");
        assert!((p.theta - (std::f64::consts::FRAC_PI_2 + 0.5)).abs() < 1e-12);
        assert_eq!(tree.pose_in_root("camera"), None);
        // A cycle ends at the depth bound instead of looping.
        tree.add(&[t("laser", "base_link", 0.0, 0.0)]);
        assert!(tree.pose_in_root("laser").is_some());
    }

    proptest! {
        #[test]
        fn f32_values_come_back_as_their_shortest_decimal(bits in any::<u32>()) {
            let x = f32::from_bits(bits);
            let d = f64_of_f32(x);
            prop_assert!(d as f32 == x || (x.is_nan() && d.is_nan()));
            if x.is_finite() {
                prop_assert_eq!(format!("{d}").parse::<f32>().unwrap(), x);
            }
        }

        #[test]
        fn short_decimals_cross_a_float32_unchanged(m in -999_999i64..999_999, e in -8i32..4) {
            // Up to 6 significant digits, as a CSV written by hand or by a driver holds.
            let d: f64 = format!("{m}e{e}").parse().unwrap();
            prop_assert_eq!(f64_of_f32(d as f32), d);
        }
    }
}
