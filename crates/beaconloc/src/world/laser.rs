//! A planar laser range finder: its geometry ([`LaserSpec`]) and one sweep
//! ([`LaserScan`]), shared by the simulator ([`crate::sim`]), the laser
//! Monte Carlo localizer ([`crate::amcl`]) and the adapters (scans.csv,
//! `sensor_msgs/LaserScan`).
//!
//! Conventions follow `sensor_msgs/LaserScan`: beam `i` points at
//! `angle_min + i * angle_increment` in the laser frame, counter-clockwise
//! from the laser's +x; a range outside `[range_min, range_max]` or not
//! finite is "no return" (ROS drivers report `inf`, `nan` or `range_max`
//! for it).
//!
//! Reference: ROS `sensor_msgs/msg/LaserScan`; Hokuyo URG-04LX-UG01
//! specification (240 degrees, 0.352 degree steps, 20-4000 mm, +-30 mm to
//! 1 m then 3 % of the reading), the thesis robot's laser (section 4.1).

use crate::error::{finite, positive, Error, Result};
use crate::Pose2;

/// Geometry of a laser range finder and where it sits on the robot.
///
/// Requires `n_beams >= 1`, finite angles, `angle_increment > 0`,
/// `0 <= range_min < range_max`, finite mount pose ([`LaserSpec::validate`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LaserSpec {
    /// Angle of the first beam in the laser frame, rad.
    pub angle_min_rad: f64,
    /// Angle between consecutive beams, rad (> 0: beams sweep counter-clockwise).
    pub angle_increment_rad: f64,
    /// Number of beams per sweep.
    pub n_beams: usize,
    /// Shortest valid range, m.
    pub range_min_m: f64,
    /// Longest valid range, m.
    pub range_max_m: f64,
    /// The laser's pose in the robot (base) frame.
    pub mount: Pose2,
}

/// The most beams one sweep may have (a 0.1 degree lidar has 3600): a
/// sweep of a billion beams is a typo, and would be 8 GB.
pub const MAX_SPEC_BEAMS: usize = 65_536;

impl LaserSpec {
    /// The Hokuyo URG-04LX-UG01 at the robot's centre, facing forward: 240
    /// degrees in 682 steps of 360/1024 degrees, 0.02-4.0 m (the thesis's
    /// robot; Hokuyo's 5.6 m mode is off in its default setting).
    pub fn urg_04lx() -> Self {
        let inc = 2.0 * std::f64::consts::PI / 1024.0;
        LaserSpec {
            angle_min_rad: -(681.0 / 2.0) * inc,
            angle_increment_rad: inc,
            n_beams: 682,
            range_min_m: 0.02,
            range_max_m: 4.0,
            mount: Pose2::new(0.0, 0.0, 0.0),
        }
    }

    /// Checks every field (see the type's docs).
    pub fn validate(&self) -> Result<()> {
        if self.n_beams == 0 {
            return Err(Error::InvalidParameter { name: "n_beams", value: "0".into(), why: "must be >= 1" });
        }
        if self.n_beams > MAX_SPEC_BEAMS {
            return Err(Error::InvalidParameter {
                name: "n_beams",
                value: self.n_beams.to_string(),
                why: "must be <= 65536 (a 0.1 degree lidar has 3600)",
            });
        }
        finite("angle_min_rad", self.angle_min_rad)?;
        positive("angle_increment_rad", self.angle_increment_rad)?;
        finite("range_min_m", self.range_min_m)?;
        positive("range_max_m", self.range_max_m)?;
        if !(self.range_min_m >= 0.0 && self.range_min_m < self.range_max_m) {
            return Err(Error::InvalidParameter {
                name: "range_min_m",
                value: self.range_min_m.to_string(),
                why: "must be >= 0 and < range_max_m",
            });
        }
        finite("mount.x", self.mount.x)?;
        finite("mount.y", self.mount.y)?;
        finite("mount.theta", self.mount.theta)?;
        Ok(())
    }

    /// Angle of beam `i` in the laser frame, rad.
    pub fn angle(&self, i: usize) -> f64 {
        self.angle_min_rad + i as f64 * self.angle_increment_rad
    }

    /// True when `r` is a valid return (finite, within `[range_min, range_max)`).
    pub fn is_return(&self, r: f64) -> bool {
        r.is_finite() && r >= self.range_min_m && r < self.range_max_m
    }

    /// The laser's pose in the map frame when the robot is at `robot`.
    pub fn laser_pose(&self, robot: Pose2) -> Pose2 {
        let (s, c) = robot.theta.sin_cos();
        Pose2::new(
            robot.x + c * self.mount.x - s * self.mount.y,
            robot.y + s * self.mount.x + c * self.mount.y,
            crate::wrap_angle(robot.theta + self.mount.theta),
        )
    }
}

/// One sweep of a laser: when it was taken and a range per beam.
///
/// Requires `ranges_m.len() == spec.n_beams` ([`LaserScan::new`] checks);
/// ranges that are not returns (see [`LaserSpec::is_return`]) are kept as
/// given and skipped by the models.
#[derive(Debug, Clone, PartialEq)]
pub struct LaserScan {
    /// Time of the sweep, s.
    pub t_s: f64,
    /// The laser's geometry.
    pub spec: LaserSpec,
    /// One range per beam, m.
    pub ranges_m: Vec<f64>,
}

impl LaserScan {
    /// A scan, checking the spec, the time and the number of ranges.
    pub fn new(t_s: f64, spec: LaserSpec, ranges_m: Vec<f64>) -> Result<Self> {
        finite("t_s", t_s)?;
        spec.validate()?;
        if ranges_m.len() != spec.n_beams {
            return Err(Error::InvalidParameter {
                name: "ranges_m",
                value: format!("{} ranges", ranges_m.len()),
                why: "must have one range per beam (spec.n_beams)",
            });
        }
        Ok(LaserScan { t_s, spec, ranges_m })
    }

    /// Number of beams that are valid returns.
    pub fn n_returns(&self) -> usize {
        self.ranges_m.iter().filter(|&&r| self.spec.is_return(r)).count()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn urg_04lx_spans_240_degrees() {
        let s = LaserSpec::urg_04lx();
        s.validate().unwrap();
        let span = s.angle(s.n_beams - 1) - s.angle(0);
        assert!((span.to_degrees() - 681.0 * 360.0 / 1024.0).abs() < 1e-9, "{}", span.to_degrees());
        assert!((s.angle(0) + s.angle(s.n_beams - 1)).abs() < 1e-12, "symmetric about forward");
    }

    #[test]
    fn bad_specs_and_scans_are_errors() {
        let mut s = LaserSpec::urg_04lx();
        s.range_min_m = 5.0;
        assert!(s.validate().is_err());
        let mut s = LaserSpec::urg_04lx();
        s.angle_increment_rad = f64::NAN;
        assert!(s.validate().is_err());
        assert!(LaserScan::new(0.0, LaserSpec::urg_04lx(), vec![1.0; 3]).is_err());
        assert!(LaserScan::new(f64::INFINITY, LaserSpec::urg_04lx(), vec![1.0; 682]).is_err());
    }

    #[test]
    fn mount_offset_rotates_with_the_robot() {
        let s = LaserSpec { mount: Pose2::new(0.2, 0.0, 0.0), ..LaserSpec::urg_04lx() };
        let p = s.laser_pose(Pose2::new(1.0, 1.0, std::f64::consts::FRAC_PI_2));
        assert!((p.x - 1.0).abs() < 1e-12 && (p.y - 1.2).abs() < 1e-12);
        let scan = LaserScan::new(0.0, s, vec![1.0, f64::INFINITY].into_iter().cycle().take(682).collect()).unwrap();
        assert_eq!(scan.n_returns(), 341);
    }
}
