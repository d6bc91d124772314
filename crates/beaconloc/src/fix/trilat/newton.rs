//! Gauss-Newton (thesis eq. 3.5-3.9) and Levenberg-Marquardt.
//!
//! Both accumulate the 2x2 `H = J^T W J` and `g = J^T W f` in one pass over
//! the observations ([`Model::normal`]), so an iteration costs one pass and
//! no allocation.

use super::{solve2, Model, NoFix, Normal, TrilatConfig};
use crate::Point2;

/// Step halvings before Gauss-Newton gives up on a direction: 2^-60 of a
/// step is below the resolution of an f64 position.
const MAX_HALVINGS: usize = 60;

/// A full Gauss-Newton step is kept when it achieves at least this fraction
/// of the decrease its quadratic model predicts.
const GOOD_DECREASE: f64 = 0.25;

/// `(position, iterations, converged)` by Gauss-Newton from `p0`.
///
/// Step `delta = -(J^T W J)^-1 J^T W f` (thesis eq. 3.9, `R_{k+1} = R_k -
/// (J^T J)^-1 J^T f` with `J = df/dp`), with step control: the full step is
/// kept when it achieves at least [`GOOD_DECREASE`] of the predicted
/// decrease; otherwise the step length `t` minimizes the parabola through
/// `C(0)`, `C'(0)` and `C(1)` (kept within [0.1, 0.9]), which stops the
/// overshooting of plain Gauss-Newton when the residuals are large next to
/// a beacon; while the cost rises, `t` is halved. The solve stops when the
/// taken step is shorter than `tolerance_m`. A singular `J^T W J` (all
/// beacons seen in one direction) gives [`NoFix::Diverged`].
pub(super) fn gauss_newton(model: &Model<'_>, p0: Point2, cfg: &TrilatConfig) -> Result<(Point2, usize, bool), NoFix> {
    let tol = cfg.tolerance_m;
    let mut p = p0;
    let mut ne = model.normal(p);
    for it in 1..=cfg.max_iterations {
        let (dx, dy) = solve2(ne.hxx, ne.hxy, ne.hyy, -ne.gx, -ne.gy).ok_or(NoFix::Diverged)?;
        let len = dx.hypot(dy);
        if !len.is_finite() {
            return Err(NoFix::Diverged);
        }
        let at = |t: f64| Point2::new(p.x + t * dx, p.y + t * dy);
        // With H delta = -g the model's decrease is -g.delta = delta^T H delta >= 0.
        let predicted = -(ne.gx * dx + ne.gy * dy);
        let full = model.normal(at(1.0));
        let (mut t, mut trial) = (1.0, full);
        if ne.cost - full.cost < GOOD_DECREASE * predicted {
            // Parabola phi(t) = C + phi'(0) t + a t^2 with phi'(0) = -2 predicted.
            let a = full.cost - ne.cost + 2.0 * predicted;
            if a > 0.0 {
                let t_min = (predicted / a).clamp(0.1, 0.9);
                let mid = model.normal(at(t_min));
                if mid.cost < full.cost {
                    (t, trial) = (t_min, mid);
                }
            }
        }
        let mut halvings = 0;
        while trial.cost > ne.cost {
            // Once the trial step is below the tolerance the minimum along
            // this direction is located to within it.
            if t * len < tol {
                return Ok((p, it, true));
            }
            if halvings == MAX_HALVINGS {
                return Ok((p, it, false));
            }
            t *= 0.5;
            halvings += 1;
            trial = model.normal(at(t));
        }
        p = at(t);
        ne = trial;
        if t * len < tol {
            return Ok((p, it, true));
        }
    }
    Ok((p, cfg.max_iterations, false))
}

/// `(position, iterations, converged)` by Levenberg-Marquardt from `p0`.
///
/// Solves `(H + lambda D) delta = -g` with Marquardt's scaling `D = diag(H)`
/// (floored so a zero diagonal still damps), accepts the step when the gain
/// ratio `rho = actual / predicted` cost decrease is positive, and adapts
/// `lambda` by Nielsen's rule (`lambda *= max(1/3, 1 - (2 rho - 1)^3)` on
/// success, `lambda *= nu, nu *= 2` on failure). Each trial counts as an
/// iteration. Stops when a step is shorter than `tolerance_m`.
///
/// Reference: H. B. Nielsen, "Damping parameter in Marquardt's method",
/// IMM-REP-1999-05, DTU (1999); K. Madsen, H. B. Nielsen, O. Tingleff,
/// "Methods for non-linear least squares problems" (2004), section 3.2.
pub(super) fn levenberg_marquardt(
    model: &Model<'_>,
    p0: Point2,
    cfg: &TrilatConfig,
) -> Result<(Point2, usize, bool), NoFix> {
    let tol = cfg.tolerance_m;
    let mut p = p0;
    let mut ne = model.normal(p);
    let mut lambda = 1e-3;
    let mut nu = 2.0;
    for it in 1..=cfg.max_iterations {
        let floor = 1e-12 * (ne.hxx + ne.hyy).max(f64::MIN_POSITIVE);
        let (dxx, dyy) = (ne.hxx.max(floor), ne.hyy.max(floor));
        let Some((dx, dy)) = solve2(ne.hxx + lambda * dxx, ne.hxy, ne.hyy + lambda * dyy, -ne.gx, -ne.gy) else {
            // Only a non-finite H gets here (the damped matrix is positive
            // definite otherwise).
            return Err(NoFix::Diverged);
        };
        if !(dx.is_finite() && dy.is_finite()) {
            return Err(NoFix::Diverged);
        }
        let step = dx.hypot(dy);
        let q = Point2::new(p.x + dx, p.y + dy);
        let nq = model.normal(q);
        let actual = ne.cost - nq.cost;
        let predicted = predicted_decrease(&ne, dx, dy);
        if actual > 0.0 && predicted > 0.0 {
            let rho = actual / predicted;
            p = q;
            ne = nq;
            lambda *= (1.0 / 3.0f64).max(1.0 - (2.0 * rho - 1.0).powi(3));
            nu = 2.0;
        } else {
            lambda *= nu;
            nu *= 2.0;
            if !lambda.is_finite() {
                return Ok((p, it, step < tol));
            }
        }
        if step < tol {
            return Ok((p, it, true));
        }
    }
    Ok((p, cfg.max_iterations, false))
}

/// Decrease of the quadratic model of `C = sum w f^2` along `delta`:
/// `C(p + delta) ~ C + 2 g.delta + delta^T H delta`.
#[inline(always)]
fn predicted_decrease(ne: &Normal, dx: f64, dy: f64) -> f64 {
    let hd = ne.hxx * dx * dx + 2.0 * ne.hxy * dx * dy + ne.hyy * dy * dy;
    -(2.0 * (ne.gx * dx + ne.gy * dy) + hd)
}
