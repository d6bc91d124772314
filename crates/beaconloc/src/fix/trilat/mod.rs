//! Trilateration: a position in the floor plane from ranges to beacons at
//! known positions (thesis sections 3.2-3.9).
//!
//! Four solvers share one problem definition (see [`Solver`]):
//! - [`Solver::Linear`]: the linearized least-squares solution (thesis eq.
//!   3.2-3.4): one circle equation is subtracted from the others, and the
//!   resulting linear system is solved through its normal equations (the
//!   pseudo-inverse when there are more than 3 beacons). It is also the
//!   initial guess of the iterative solvers.
//! - [`Solver::GaussNewton`]: the thesis's "Newton's method" (eq. 3.5-3.9)
//!   with step halving when the cost rises.
//! - [`Solver::LevenbergMarquardt`]: Gauss-Newton with adaptive damping.
//! - [`Solver::Lbfgs`]: L-BFGS with a More-Thuente line search from the
//!   `argmin` crate (the thesis used scipy's L-BFGS).
//!
//! The iterative solvers minimize `C(p) = sum_i w_i f_i(p)^2` with the signed
//! residual `f_i = r_i - |b_i - p|` (the thesis's eq. 3.6 prints `|...|`
//! around it; squaring makes the sign irrelevant for the cost, and the
//! signed form keeps it differentiable). `w_i = 1 / sigma_i^2` when
//! [`TrilatConfig::weighted`], else 1.
//!
//! Heights: when both the receiver's height ([`TrilatConfig::receiver_z_m`])
//! and a beacon's height ([`RangeObs::beacon_z_m`]) are known, the measured
//! slant range is projected to the floor plane,
//! `r_h = sqrt(max(r^2 - dz^2, 0))`, and its standard deviation is
//! propagated to first order, `sigma_h = sigma r / max(r_h, sqrt(r sigma))`
//! (never below `sigma`): the `sqrt(r sigma)` floor is the horizontal spread
//! when the slant range is about the height difference, where the
//! first-order value would be infinite. When either height is unknown, the
//! range is taken as horizontal.
//!
//! ```
//! use beaconloc::fix::trilat::{solve, RangeObs, Solver, TrilatConfig};
//! use beaconloc::Point2;
//! let truth = Point2::new(2.0, 3.0);
//! let beacons = [Point2::new(0.0, 0.0), Point2::new(8.0, 0.0), Point2::new(0.0, 6.0)];
//! let obs: Vec<RangeObs> = beacons
//!     .iter()
//!     .map(|b| RangeObs::new(*b, b.distance(&truth), 0.5).unwrap())
//!     .collect();
//! let fix = solve(&obs, &TrilatConfig::new(Solver::GaussNewton)).unwrap();
//! assert!(fix.position.distance(&truth) < 1e-9);
//! assert!(!fix.outside_area);
//! ```

mod lbfgs;
mod linear;
mod newton;

use crate::error::{finite, positive, Error};
use crate::{Cov2, Point2};

/// One range measurement to a beacon.
///
/// Requires a finite beacon position, a finite `range_m >= 0`, a finite
/// `sigma_m > 0` and, when given, a finite height; [`RangeObs::new`] checks
/// this, and [`solve`] checks it again because the fields are public.
///
/// Reference: thesis section 4.2 (`distances/<filter>` carries the range and
/// the beacon's position in the map frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RangeObs {
    /// Beacon position in the map frame, m.
    pub beacon: Point2,
    /// Beacon height above the floor, m, when known.
    pub beacon_z_m: Option<f64>,
    /// Measured range (slant range when heights are known), m.
    pub range_m: f64,
    /// Standard deviation of `range_m`, m.
    pub sigma_m: f64,
}

impl RangeObs {
    /// A validated range observation without beacon height.
    pub fn new(beacon: Point2, range_m: f64, sigma_m: f64) -> Result<Self, Error> {
        finite("beacon.x", beacon.x)?;
        finite("beacon.y", beacon.y)?;
        crate::error::non_negative("range_m", range_m)?;
        positive("sigma_m", sigma_m)?;
        Ok(Self { beacon, beacon_z_m: None, range_m, sigma_m })
    }

    /// The same observation with a known beacon height, m.
    pub fn with_height(self, beacon_z_m: f64) -> Result<Self, Error> {
        finite("beacon_z_m", beacon_z_m)?;
        Ok(Self { beacon_z_m: Some(beacon_z_m), ..self })
    }
}

/// Which algorithm [`solve`] uses.
///
/// Reference: thesis sections 3.2-3.9 and 4.2 (the solver is a node
/// parameter). Parsed from `linear`, `gauss-newton` (`gn`),
/// `levenberg-marquardt` (`lm`) or `lbfgs`.
///
/// ```
/// use beaconloc::fix::trilat::Solver;
/// assert_eq!("gn".parse::<Solver>().unwrap(), Solver::GaussNewton);
/// assert_eq!(Solver::LevenbergMarquardt.to_string(), "levenberg-marquardt");
/// assert!("simplex".parse::<Solver>().is_err());
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Solver {
    /// Linearized least squares, closed form (thesis eq. 3.2-3.4).
    Linear,
    /// Gauss-Newton with step halving (thesis eq. 3.5-3.9).
    GaussNewton,
    /// Levenberg-Marquardt with adaptive damping (Nielsen's update).
    LevenbergMarquardt,
    /// L-BFGS with a More-Thuente line search (`argmin`).
    Lbfgs,
}

impl Solver {
    /// Every solver, in the order of the documentation.
    pub const ALL: [Solver; 4] = [Solver::Linear, Solver::GaussNewton, Solver::LevenbergMarquardt, Solver::Lbfgs];

    /// The valid names for parsing, as listed in errors.
    pub const VALID_NAMES: &'static str = "linear, gauss-newton (gn), levenberg-marquardt (lm), lbfgs";

    /// The canonical name, as parsed and displayed.
    pub fn name(self) -> &'static str {
        match self {
            Solver::Linear => "linear",
            Solver::GaussNewton => "gauss-newton",
            Solver::LevenbergMarquardt => "levenberg-marquardt",
            Solver::Lbfgs => "lbfgs",
        }
    }
}

impl std::fmt::Display for Solver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Solver {
    type Err = Error;
    /// Case-insensitive; unknown names give [`Error::UnknownChoice`].
    fn from_str(s: &str) -> Result<Self, Error> {
        match s.trim().to_ascii_lowercase().as_str() {
            "linear" => Ok(Solver::Linear),
            "gauss-newton" | "gn" => Ok(Solver::GaussNewton),
            "levenberg-marquardt" | "lm" => Ok(Solver::LevenbergMarquardt),
            "lbfgs" | "l-bfgs" => Ok(Solver::Lbfgs),
            _ => Err(Error::UnknownChoice { kind: "solver", given: s.to_string(), valid: Self::VALID_NAMES.into() }),
        }
    }
}

/// Settings of a trilateration solve.
///
/// Requires (checked by [`TrilatConfig::validate`], and by [`solve`]):
/// `max_iterations >= 1`, a finite `tolerance_m > 0`, `min_beacons >= 3`, a
/// finite `area_margin_m >= 0` and a finite `receiver_z_m` when given.
///
/// Reference: thesis section 4.2 (solver chosen by a parameter, at least 3
/// beacons in range).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrilatConfig {
    /// The algorithm.
    pub solver: Solver,
    /// Receiver (antenna) height above the floor, m, when known; with the
    /// beacons' heights it turns slant ranges into floor-plane ranges.
    pub receiver_z_m: Option<f64>,
    /// Iteration limit of the iterative solvers (ignored by `Linear`).
    pub max_iterations: usize,
    /// The iterative solvers stop when a step is shorter than this, m.
    pub tolerance_m: f64,
    /// Fewer observations than this give [`NoFix::TooFewBeacons`].
    pub min_beacons: usize,
    /// A fix farther than this outside the beacons' bounding box is flagged
    /// with [`Fix::outside_area`], m.
    pub area_margin_m: f64,
    /// Weight each range by `1 / sigma^2`; otherwise all weigh the same.
    pub weighted: bool,
}

impl TrilatConfig {
    /// Defaults: no receiver height, 50 iterations, 1 µm tolerance (far below
    /// any RSSI ranging error, and GN converges quadratically, so reaching it
    /// costs one or two extra iterations), 3 beacons (the minimum for a
    /// unique planar fix), 2 m area margin, weighted.
    pub fn new(solver: Solver) -> Self {
        Self {
            solver,
            receiver_z_m: None,
            max_iterations: 50,
            tolerance_m: 1e-6,
            min_beacons: 3,
            area_margin_m: 2.0,
            weighted: true,
        }
    }

    /// `Ok` when every field is in its valid range (see the type's docs).
    pub fn validate(&self) -> Result<(), Error> {
        if self.max_iterations == 0 {
            return Err(Error::InvalidParameter { name: "max_iterations", value: "0".into(), why: "must be >= 1" });
        }
        positive("tolerance_m", self.tolerance_m)?;
        if self.min_beacons < 3 {
            return Err(Error::InvalidParameter {
                name: "min_beacons",
                value: self.min_beacons.to_string(),
                why: "must be >= 3 (a planar fix needs 3 beacons)",
            });
        }
        crate::error::non_negative("area_margin_m", self.area_margin_m)?;
        if let Some(z) = self.receiver_z_m {
            finite("receiver_z_m", z)?;
        }
        Ok(())
    }
}

/// A position fix.
///
/// Reference: thesis section 4.2 (`bl_pose`); the covariance follows the
/// usual least-squares error propagation (see [`Fix::covariance`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fix {
    /// Position in the map frame, m.
    pub position: Point2,
    /// Position covariance, m^2: `(J^T W J)^-1` at the solution, multiplied
    /// by `max(1, chi^2 / (n - 2))` when weighted (the ranges' stated sigmas
    /// are the floor, and ranges that disagree more than their sigmas
    /// inflate it), or by `max(s^2, mean sigma_i^2)` with the residual
    /// variance `s^2 = sum f_i^2 / (n - 2)` when unweighted. Either way it
    /// grows when the ranges disagree, and it is not zero for exact ranges.
    pub covariance: Cov2,
    /// Root mean square of the (unweighted) range residuals `f_i`, m.
    pub residual_rms_m: f64,
    /// Iterations the solver took (0 for `Linear`).
    pub iterations: usize,
    /// False when an iterative solver stopped at `max_iterations` or could no
    /// longer decrease the cost before its step fell below `tolerance_m`.
    pub converged: bool,
    /// How many observations went into the fix.
    pub beacons_used: usize,
    /// The fix is farther than `area_margin_m` outside the beacons' bounding
    /// box: usually a sign of bad ranges (thesis section 5.5).
    pub outside_area: bool,
}

/// Why no fix could be computed.
///
/// Reference: thesis section 4.2 (a fix needs at least 3 beacons in range).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum NoFix {
    /// Fewer observations than `min_beacons`.
    #[error("too few beacons in range: have {have}, need {need}")]
    TooFewBeacons {
        /// Observations given.
        have: usize,
        /// `min_beacons` of the configuration.
        need: usize,
    },
    /// The beacons lie on a line (or at one point): the fix is ambiguous
    /// (mirror images across the line). The test: the smallest eigenvalue of
    /// the beacons' scatter matrix is below 1e-6 of the largest.
    #[error("beacons are collinear or coincident: the position is ambiguous")]
    Collinear,
    /// A beacon position, height, range or sigma is NaN or infinite.
    #[error("an observation has a NaN or infinite value")]
    NonFiniteInput,
    /// A finite but invalid observation: negative range or sigma not > 0.
    #[error("observation {index} is invalid: {why}")]
    InvalidInput {
        /// Index of the observation in the slice.
        index: usize,
        /// What is wrong.
        why: &'static str,
    },
    /// The configuration is invalid (see [`TrilatConfig::validate`]).
    #[error("invalid trilateration configuration: {0}")]
    InvalidConfig(Error),
    /// The solver met a singular system or a non-finite value: the ranges
    /// do not determine a position.
    #[error("the solver diverged: the ranges do not determine a position")]
    Diverged,
}

/// Anything that turns range observations into a fix; implemented by
/// [`TrilatConfig`] so that users can plug in their own solver.
///
/// Requires: implementations return [`NoFix`] instead of a non-finite fix.
///
/// Reference: thesis section 4.2 (the trilateration node's solver strategy).
pub trait PositionSolver {
    /// A fix from `obs`.
    fn solve(&self, obs: &[RangeObs]) -> Result<Fix, NoFix>;
}

impl PositionSolver for TrilatConfig {
    fn solve(&self, obs: &[RangeObs]) -> Result<Fix, NoFix> {
        solve(obs, self)
    }
}

/// A fix from `obs` with the configured solver; iterative solvers start at
/// the linearized solution.
///
/// Requires a valid `cfg` and valid observations (see [`RangeObs`]), at
/// least `cfg.min_beacons` of them, not collinear.
///
/// Reference: thesis eq. 3.2-3.9.
pub fn solve(obs: &[RangeObs], cfg: &TrilatConfig) -> Result<Fix, NoFix> {
    solve_impl(obs, cfg, None)
}

/// Like [`solve`], but iterative solvers start at `initial` (e.g. the previous
/// fix of a moving robot) instead of the linearized solution; `Linear`
/// ignores it.
///
/// Requires, besides what [`solve`] requires, a finite `initial`.
///
/// Reference: thesis eq. 3.5-3.9.
pub fn solve_from(obs: &[RangeObs], cfg: &TrilatConfig, initial: Point2) -> Result<Fix, NoFix> {
    if !initial.is_finite() {
        return Err(NoFix::NonFiniteInput);
    }
    solve_impl(obs, cfg, Some(initial))
}

fn solve_impl(obs: &[RangeObs], cfg: &TrilatConfig, initial: Option<Point2>) -> Result<Fix, NoFix> {
    cfg.validate().map_err(NoFix::InvalidConfig)?;
    let geo = check_inputs(obs, cfg)?;
    let model = Model { obs, receiver_z_m: cfg.receiver_z_m, weighted: cfg.weighted };
    let start = match (cfg.solver, initial) {
        (Solver::Linear, _) | (_, None) => linear::solve(&model),
        (_, Some(p)) => Some(p),
    };
    let (position, iterations, converged) = match cfg.solver {
        Solver::Linear => (start.ok_or(NoFix::Collinear)?, 0, true),
        solver => {
            let p0 = start.unwrap_or_else(|| model.weighted_centroid());
            match solver {
                Solver::GaussNewton => newton::gauss_newton(&model, p0, cfg)?,
                Solver::LevenbergMarquardt => newton::levenberg_marquardt(&model, p0, cfg)?,
                _ => lbfgs::lbfgs(&model, p0, cfg)?,
            }
        }
    };
    finish(&model, position, iterations, converged, &geo, cfg)
}

/// What the input check learns about the beacons' layout.
struct Geometry {
    min: Point2,
    max: Point2,
}

/// Below this ratio of the smallest to the largest eigenvalue of the beacons'
/// scatter matrix they count as collinear: the layout's thickness is then
/// under 1/1000 of its length, and range noise moves the fix across the line.
const COLLINEAR_RATIO: f64 = 1e-6;

fn check_inputs(obs: &[RangeObs], cfg: &TrilatConfig) -> Result<Geometry, NoFix> {
    for (index, o) in obs.iter().enumerate() {
        let z_ok = o.beacon_z_m.is_none_or(f64::is_finite);
        if !(o.beacon.is_finite() && o.range_m.is_finite() && o.sigma_m.is_finite() && z_ok) {
            return Err(NoFix::NonFiniteInput);
        }
        if o.range_m < 0.0 {
            return Err(NoFix::InvalidInput { index, why: "range_m must be >= 0" });
        }
        if o.sigma_m <= 0.0 {
            return Err(NoFix::InvalidInput { index, why: "sigma_m must be > 0" });
        }
    }
    if obs.len() < cfg.min_beacons {
        return Err(NoFix::TooFewBeacons { have: obs.len(), need: cfg.min_beacons });
    }
    // Shifting by the first beacon keeps the one-pass scatter sums accurate
    // for map coordinates far from the origin.
    let o0 = obs[0].beacon;
    let (mut sx, mut sy, mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0, 0.0, 0.0);
    let (mut min, mut max) = (o0, o0);
    for o in obs {
        let (dx, dy) = (o.beacon.x - o0.x, o.beacon.y - o0.y);
        sx += dx;
        sy += dy;
        sxx += dx * dx;
        syy += dy * dy;
        sxy += dx * dy;
        min = Point2::new(min.x.min(o.beacon.x), min.y.min(o.beacon.y));
        max = Point2::new(max.x.max(o.beacon.x), max.y.max(o.beacon.y));
    }
    let n = obs.len() as f64;
    let scatter = Cov2 { xx: sxx - sx * sx / n, yy: syy - sy * sy / n, xy: sxy - sx * sy / n };
    let (big, small) = scatter.eigenvalues();
    if !(big > 0.0 && small > COLLINEAR_RATIO * big) {
        return Err(NoFix::Collinear);
    }
    Ok(Geometry { min, max })
}

fn finish(
    model: &Model<'_>,
    position: Point2,
    iterations: usize,
    converged: bool,
    geo: &Geometry,
    cfg: &TrilatConfig,
) -> Result<Fix, NoFix> {
    if !position.is_finite() {
        return Err(NoFix::Diverged);
    }
    let ne = model.normal(position);
    let inv = inverse(&ne).ok_or(NoFix::Diverged)?;
    let n = model.obs.len();
    let dof = (n - 2) as f64;
    let scale = if cfg.weighted {
        (ne.cost / dof).max(1.0)
    } else {
        let mean_var = model.obs.iter().map(|o| model.meas(o).var).sum::<f64>() / n as f64;
        (ne.ssr / dof).max(mean_var)
    };
    let covariance = Cov2 { xx: inv.xx * scale, yy: inv.yy * scale, xy: inv.xy * scale };
    let residual_rms_m = (ne.ssr / n as f64).sqrt();
    if !(covariance.xx.is_finite()
        && covariance.yy.is_finite()
        && covariance.xy.is_finite()
        && residual_rms_m.is_finite())
    {
        return Err(NoFix::Diverged);
    }
    let m = cfg.area_margin_m;
    let outside_area = position.x < geo.min.x - m
        || position.x > geo.max.x + m
        || position.y < geo.min.y - m
        || position.y > geo.max.y + m;
    Ok(Fix { position, covariance, residual_rms_m, iterations, converged, beacons_used: n, outside_area })
}

/// One observation as the solvers use it: beacon, floor-plane range, weight.
#[derive(Debug, Clone, Copy)]
struct Meas {
    x: f64,
    y: f64,
    /// Floor-plane range, m.
    r: f64,
    /// Variance of `r`, m^2.
    var: f64,
    /// Weight in the cost: `1 / var` when weighted, else 1.
    w: f64,
}

/// The normal equations at a point: `H = J^T W J`, `g = J^T W f`, the cost
/// `sum w f^2` and the unweighted `sum f^2`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Normal {
    hxx: f64,
    hxy: f64,
    hyy: f64,
    gx: f64,
    gy: f64,
    cost: f64,
    ssr: f64,
}

/// The least-squares problem shared by all solvers. Derived quantities are
/// recomputed per observation on each pass instead of being cached, so the
/// hot path never allocates.
struct Model<'a> {
    obs: &'a [RangeObs],
    receiver_z_m: Option<f64>,
    weighted: bool,
}

impl Model<'_> {
    #[inline(always)]
    fn meas(&self, o: &RangeObs) -> Meas {
        let (r, sigma) = match (self.receiver_z_m, o.beacon_z_m) {
            (Some(rz), Some(bz)) => project_range(o.range_m, o.sigma_m, bz - rz),
            _ => (o.range_m, o.sigma_m),
        };
        let var = sigma * sigma;
        let w = if self.weighted { 1.0 / var } else { 1.0 };
        Meas { x: o.beacon.x, y: o.beacon.y, r, var, w }
    }

    /// Residual `f = r - d` and the unit vector `u = (p - b) / d` (zero when
    /// `p` is on the beacon, where the Jacobian is undefined); the Jacobian
    /// row is `-u`.
    #[inline(always)]
    fn residual(m: &Meas, p: Point2) -> (f64, f64, f64) {
        let (dx, dy) = (p.x - m.x, p.y - m.y);
        let d = (dx * dx + dy * dy).sqrt();
        if d > 0.0 {
            (m.r - d, dx / d, dy / d)
        } else {
            (m.r, 0.0, 0.0)
        }
    }

    #[inline]
    fn cost(&self, p: Point2) -> f64 {
        self.obs
            .iter()
            .map(|o| {
                let m = self.meas(o);
                let (f, _, _) = Self::residual(&m, p);
                m.w * f * f
            })
            .sum()
    }

    #[inline]
    fn normal(&self, p: Point2) -> Normal {
        let mut ne = Normal { hxx: 0.0, hxy: 0.0, hyy: 0.0, gx: 0.0, gy: 0.0, cost: 0.0, ssr: 0.0 };
        for o in self.obs {
            let m = self.meas(o);
            let (f, ux, uy) = Self::residual(&m, p);
            let (wux, wuy) = (m.w * ux, m.w * uy);
            ne.hxx += wux * ux;
            ne.hxy += wux * uy;
            ne.hyy += wuy * uy;
            // J = -u, so J^T W f = -sum w f u.
            ne.gx -= wux * f;
            ne.gy -= wuy * f;
            ne.cost += m.w * f * f;
            ne.ssr += f * f;
        }
        ne
    }

    fn weighted_centroid(&self) -> Point2 {
        let (mut sw, mut sx, mut sy) = (0.0, 0.0, 0.0);
        for o in self.obs {
            let w = 1.0 / self.meas(o).var;
            sw += w;
            sx += w * o.beacon.x;
            sy += w * o.beacon.y;
        }
        Point2::new(sx / sw, sy / sw)
    }
}

/// Floor-plane range and its sigma from a slant range and the height
/// difference (see the module docs for the formula and why).
#[inline]
fn project_range(r: f64, sigma: f64, dz: f64) -> (f64, f64) {
    let rh = (r * r - dz * dz).max(0.0).sqrt();
    let den = rh.max((r * sigma).sqrt());
    let sigma_h = if den > 0.0 { (sigma * r / den).max(sigma) } else { sigma };
    (rh, sigma_h)
}

/// A symmetric 2x2 matrix counts as singular below this ratio of its
/// determinant to its squared trace (about its eigenvalue ratio).
const SINGULAR_RATIO: f64 = 1e-14;

/// `H^-1`, or `None` when `H` is singular or not finite.
#[inline]
fn inverse(ne: &Normal) -> Option<Cov2> {
    let det = ne.hxx * ne.hyy - ne.hxy * ne.hxy;
    let tr = ne.hxx + ne.hyy;
    if !det.is_finite() || det <= SINGULAR_RATIO * tr * tr {
        return None;
    }
    Some(Cov2 { xx: ne.hyy / det, yy: ne.hxx / det, xy: -ne.hxy / det })
}

/// Solves `A x = b` for a symmetric 2x2 `A = [[a, c], [c, d]]`; `None` when
/// singular (see [`SINGULAR_RATIO`]).
#[inline(always)]
fn solve2(a: f64, c: f64, d: f64, bx: f64, by: f64) -> Option<(f64, f64)> {
    let det = a * d - c * c;
    let tr = a + d;
    if det.is_nan() || det <= SINGULAR_RATIO * tr * tr {
        return None;
    }
    Some(((d * bx - c * by) / det, (a * by - c * bx) / det))
}

#[cfg(test)]
mod tests;
