//! Linearized least squares (thesis eq. 3.2-3.4).
//!
//! Each circle `|p - b_i|^2 = r_i^2` minus the reference circle `k` is
//! linear in `p`: with `q = p - b_k` and `a_i = b_i - b_k`,
//! `a_i . q = (|a_i|^2 + r_k^2 - r_i^2) / 2`. Working relative to `b_k`
//! avoids squaring large map coordinates. With more than 3 beacons the
//! system is overdetermined and its least-squares solution
//! `q = (A^T W A)^-1 A^T W c` is the pseudo-inverse solution of thesis
//! eq. 3.4; the 2x2 normal matrix is accumulated on the fly.

use super::{solve2, Model};
use crate::Point2;

/// The linearized solution, or `None` when the system is singular.
///
/// The reference circle is the observation with the smallest variance (the
/// first one on ties, so the first one when all sigmas are equal): its
/// error enters every differenced row. Row `i` is weighted by
/// `1 / (var_i + var_k)` when the model is weighted, the inverse variance of
/// `r_i - r_k` to first order (a diagonal approximation: the rows share the
/// reference's error).
pub(super) fn solve(model: &Model<'_>) -> Option<Point2> {
    let mut k = 0;
    let mut best = f64::INFINITY;
    for (i, o) in model.obs.iter().enumerate() {
        let var = model.meas(o).var;
        if var < best {
            best = var;
            k = i;
        }
    }
    let mk = model.meas(&model.obs[k]);
    let (mut axx, mut axy, mut ayy, mut bx, mut by) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for (i, o) in model.obs.iter().enumerate() {
        if i == k {
            continue;
        }
        let m = model.meas(o);
        let (ax, ay) = (m.x - mk.x, m.y - mk.y);
        let c = 0.5 * (ax * ax + ay * ay + mk.r * mk.r - m.r * m.r);
        let w = if model.weighted { 1.0 / (m.var + mk.var) } else { 1.0 };
        axx += w * ax * ax;
        axy += w * ax * ay;
        ayy += w * ay * ay;
        bx += w * ax * c;
        by += w * ay * c;
    }
    let (qx, qy) = solve2(axx, axy, ayy, bx, by)?;
    let p = Point2::new(mk.x + qx, mk.y + qy);
    p.is_finite().then_some(p)
}
