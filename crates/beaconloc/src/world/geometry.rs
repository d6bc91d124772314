//! Points, poses and 2x2 covariances in the map frame (x right, y up,
//! angles counter-clockwise from +x, metres and radians).

use std::f64::consts::PI;

/// A point in the plane, metres.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Point2 {
    /// x, m.
    pub x: f64,
    /// y, m.
    pub y: f64,
}

impl Point2 {
    /// A point from its coordinates.
    pub const fn new(x: f64, y: f64) -> Self {
        Self { x, y }
    }
    /// Euclidean distance to `other`, m.
    pub fn distance(&self, other: &Point2) -> f64 {
        (self.x - other.x).hypot(self.y - other.y)
    }
    /// True when both coordinates are finite.
    pub fn is_finite(&self) -> bool {
        self.x.is_finite() && self.y.is_finite()
    }
}

/// A planar pose: position in metres, heading in radians.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Pose2 {
    /// x, m.
    pub x: f64,
    /// y, m.
    pub y: f64,
    /// Heading, rad, counter-clockwise from +x.
    pub theta: f64,
}

impl Pose2 {
    /// A pose from its components.
    pub const fn new(x: f64, y: f64, theta: f64) -> Self {
        Self { x, y, theta }
    }
    /// The position part.
    pub fn position(&self) -> Point2 {
        Point2::new(self.x, self.y)
    }
}

/// A symmetric 2x2 covariance of a position estimate, m^2.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Cov2 {
    /// Variance of x.
    pub xx: f64,
    /// Variance of y.
    pub yy: f64,
    /// Covariance of x and y.
    pub xy: f64,
}

impl Cov2 {
    /// The eigenvalues, largest first.
    pub fn eigenvalues(&self) -> (f64, f64) {
        let tr = self.xx + self.yy;
        let det = self.xx * self.yy - self.xy * self.xy;
        let disc = (tr * tr / 4.0 - det).max(0.0).sqrt();
        (tr / 2.0 + disc, tr / 2.0 - disc)
    }
}

/// `a` wrapped into [-pi, pi).
pub fn wrap_angle(a: f64) -> f64 {
    let w = (a + PI).rem_euclid(2.0 * PI) - PI;
    if w >= PI {
        w - 2.0 * PI
    } else {
        w
    }
}

/// The part of the segment `a`-`b` inside the axis-aligned box from `lo`
/// to `hi`, as the segment parameters `(t0, t1)` with `0 <= t0 <= t1 <= 1`
/// (the point at `t` is `a + t (b - a)`); `None` when the segment misses
/// the box.
///
/// Requires finite points and `lo <= hi` in each coordinate.
///
/// Reference: Liang and Barsky, "A new concept and method for line
/// clipping", ACM TOG 3(1), 1984.
///
/// ```
/// use beaconloc::world::geometry::clip_to_box;
/// use beaconloc::Point2;
/// let (lo, hi) = (Point2::new(0.0, 0.0), Point2::new(1.0, 1.0));
/// assert_eq!(clip_to_box(Point2::new(-1.0, 0.5), Point2::new(3.0, 0.5), lo, hi), Some((0.25, 0.5)));
/// assert_eq!(clip_to_box(Point2::new(-1.0, 2.0), Point2::new(3.0, 2.0), lo, hi), None);
/// ```
pub fn clip_to_box(a: Point2, b: Point2, lo: Point2, hi: Point2) -> Option<(f64, f64)> {
    let (dx, dy) = (b.x - a.x, b.y - a.y);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [(-dx, a.x - lo.x), (dx, hi.x - a.x), (-dy, a.y - lo.y), (dy, hi.y - a.y)] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
        }
    }
    (t0 <= t1).then_some((t0, t1))
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn wrap_stays_in_range() {
        for k in -20..20 {
            let a = k as f64 * 0.77;
            let w = wrap_angle(a);
            assert!((-PI..PI).contains(&w), "{a} -> {w}");
            assert!(((a - w) / (2.0 * PI)).fract().abs() < 1e-9 || ((a - w) / (2.0 * PI)).fract().abs() > 1.0 - 1e-9);
        }
    }
    #[test]
    fn cov_eigenvalues() {
        let c = Cov2 { xx: 2.0, yy: 1.0, xy: 0.0 };
        assert_eq!(c.eigenvalues(), (2.0, 1.0));
    }
}
