//! Measurement models: how well a particle's position explains the beacons
//! heard at one update.
//!
//! Beacons are landmarks with known identity (thesis eq. 3.22-3.23), their
//! observations are independent, so per-beacon likelihoods multiply
//! (eq. 3.26), i.e. log-likelihoods add.

use super::fastmath::{self, approx};
use super::Particles;
use crate::error::{non_negative, positive, Result};
use crate::rssi::pathloss::MIN_RANGE_M;
use crate::{Error, PathLossModel, Point2};

/// One beacon heard at an update, or (`rssi_dbm = -inf`, see
/// [`BeaconObs::not_heard`]) a beacon that was not: the models that use
/// absence as evidence ([`crate::pf::RadioMapLikelihood`]) read it, the
/// others skip it as they skip any non-finite reading.
///
/// Reference: thesis eq. 3.23 (range and identity), extended with the RSSI it
/// came from and the beacon's path-loss model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BeaconObs {
    /// The beacon's index in the scenario's list (what a radio map is
    /// indexed by).
    pub index: usize,
    /// Beacon position in the map frame, m.
    pub beacon: Point2,
    /// Beacon height minus receiver height, m (0 if unknown).
    pub dz_m: f64,
    /// Filtered RSSI, dBm.
    pub rssi_dbm: f64,
    /// Range from the path-loss model, m.
    pub range_m: f64,
    /// The path-loss model that turned `rssi_dbm` into `range_m`.
    pub model: PathLossModel,
}

impl BeaconObs {
    /// Beacon `index` at `beacon` was not heard at this update.
    pub fn not_heard(index: usize, beacon: Point2, model: PathLossModel) -> Self {
        BeaconObs { index, beacon, dz_m: 0.0, rssi_dbm: f64::NEG_INFINITY, range_m: f64::INFINITY, model }
    }

    /// True for a beacon heard (a finite RSSI), false for
    /// [`BeaconObs::not_heard`].
    pub fn heard(&self) -> bool {
        self.rssi_dbm != f64::NEG_INFINITY
    }

    /// True when every field the range models read is finite and the range
    /// is `>= 0`.
    fn range_usable(&self) -> bool {
        self.beacon.is_finite() && self.dz_m.is_finite() && self.range_m.is_finite() && self.range_m >= 0.0
    }
    /// True when every field the RSSI models read is finite.
    fn rssi_usable(&self) -> bool {
        self.beacon.is_finite() && self.dz_m.is_finite() && self.rssi_dbm.is_finite()
    }
}

/// Particles per block in the vectorized `weigh` loops: the block's three
/// arrays stay in L1 while every beacon is applied to it.
const BLOCK: usize = 512;

/// A measurement model: the log-likelihood of the observations at a position.
///
/// Requires the likelihood to be a density in consistent units (it is only
/// compared between particles and smoothed over time by augmented MCL).
///
/// Reference: Probabilistic Robotics chapter 6; thesis eq. 3.26.
pub trait MeasurementModel {
    /// `ln p(obs | x, y)`.
    fn log_likelihood(&self, x: f64, y: f64, obs: &[BeaconObs]) -> f64;

    /// Adds `ln p(obs | particle)` to every particle's log-weight. Implementors
    /// may override it with a faster loop computing the same values.
    fn weigh(&self, p: &mut Particles, obs: &[BeaconObs]) {
        for i in 0..p.len() {
            p.log_w[i] += self.log_likelihood(p.x[i], p.y[i], obs);
        }
    }
}

/// A Gaussian on the range residual, its standard deviation growing with the
/// measured range: `N(r - r_hat; 0, sigma_m + sigma_rel * r)` with the 3-D
/// expected range `r_hat = sqrt(dx^2 + dy^2 + dz^2)`.
///
/// Requires `sigma_m > 0`, `sigma_rel >= 0`, finite. Observations with a
/// non-finite position, height or range, or a negative range, are ignored.
///
/// Reference: thesis eq. 3.24-3.28 (its 3.28 drops the square on the
/// residual, a typo); the range-proportional term reflects chapter 5.3
/// (the spread grows with distance).
///
/// ```
/// use beaconloc::pf::{BeaconObs, MeasurementModel, RangeGaussian};
/// use beaconloc::{PathLossModel, Point2};
/// let m = RangeGaussian::new(0.5, 0.0).unwrap();
/// let obs = [BeaconObs { index: 0, beacon: Point2::new(3.0, 4.0), dz_m: 0.0, rssi_dbm: -70.0,
///     range_m: 5.0, model: PathLossModel::new(-59.0, 2.0).unwrap() }];
/// let best = m.log_likelihood(0.0, 0.0, &obs);
/// assert!(best > m.log_likelihood(1.0, 0.0, &obs));
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RangeGaussian {
    /// Range-independent standard deviation, m.
    pub sigma_m: f64,
    /// Standard deviation per metre of measured range.
    pub sigma_rel: f64,
}

impl RangeGaussian {
    /// A validated model.
    pub fn new(sigma_m: f64, sigma_rel: f64) -> Result<Self> {
        positive("sigma_m", sigma_m)?;
        non_negative("sigma_rel", sigma_rel)?;
        Ok(Self { sigma_m, sigma_rel })
    }

    /// `(-1 / (2 sigma^2), -ln(sigma sqrt(2 pi)))` for one observation.
    #[inline]
    fn consts(&self, o: &BeaconObs) -> (f64, f64) {
        let sigma = self.sigma_m + self.sigma_rel * o.range_m;
        (-0.5 / (sigma * sigma), -(sigma * (2.0 * std::f64::consts::PI).sqrt()).ln())
    }
}

impl MeasurementModel for RangeGaussian {
    fn log_likelihood(&self, x: f64, y: f64, obs: &[BeaconObs]) -> f64 {
        obs.iter()
            .filter(|o| o.range_usable())
            .map(|o| {
                let (k, c) = self.consts(o);
                let dx = o.beacon.x - x;
                let dy = o.beacon.y - y;
                let r_hat = (dx * dx + dy * dy + o.dz_m * o.dz_m).sqrt();
                let e = o.range_m - r_hat;
                c + k * e * e
            })
            .sum()
    }

    fn weigh(&self, p: &mut Particles, obs: &[BeaconObs]) {
        let n = p.len();
        range_weigh(self, &p.x[..n], &p.y[..n], &mut p.log_w[..n], obs);
    }
}

fastmath::multiversion! {
    /// The block loop of [`RangeGaussian::weigh`]: per block of particles,
    /// each beacon's constants once, then a branch-free pass.
    fn range_weigh(m: &RangeGaussian, xs: &[f64], ys: &[f64], lws: &mut [f64], obs: &[BeaconObs]) {
        let norm: f64 = obs.iter().filter(|o| o.range_usable()).map(|o| m.consts(o).1).sum();
        for ((xb, yb), wb) in xs.chunks(BLOCK).zip(ys.chunks(BLOCK)).zip(lws.chunks_mut(BLOCK)) {
            for w in wb.iter_mut() {
                *w += norm;
            }
            for o in obs.iter().filter(|o| o.range_usable()) {
                let (k, _) = m.consts(o);
                let (bx, by, dz2, r) = (o.beacon.x, o.beacon.y, o.dz_m * o.dz_m, o.range_m);
                for ((w, &x), &y) in wb.iter_mut().zip(xb).zip(yb) {
                    let dx = bx - x;
                    let dy = by - y;
                    let e = r - (dx * dx + dy * dy + dz2).sqrt();
                    *w += k * e * e;
                }
            }
        }
    }
}

/// A likelihood in the RSSI domain: the expected RSSI at the particle is
/// `model.rssi_at(r_hat)`, the residual is Gaussian in dB, mixed with a
/// uniform outlier density so that one wall-attenuated beacon cannot drag the
/// estimate away:
/// `p = (1 - eps) N(rssi - rssi_hat; 0, sigma_db) + eps / span_db`.
///
/// Requires `sigma_db > 0`, `0 <= outlier_weight < 1`, `outlier_span_db > 0`,
/// finite. Observations with a non-finite position, height or RSSI are
/// ignored.
///
/// Reference: log-normal shadowing (thesis eq. 2.9-2.12, chapter 5.2); the
/// mixture is the `z_hit`/`z_rand` idea of Probabilistic Robotics p. 156-158
/// and nav2_amcl's laser models.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RssiLogNormal {
    /// Standard deviation of the shadowing, dB.
    pub sigma_db: f64,
    /// Weight `eps` of the uniform outlier term, in [0, 1).
    pub outlier_weight: f64,
    /// Width of the uniform outlier term, dB.
    pub outlier_span_db: f64,
}

/// Per-observation constants of [`RssiLogNormal`].
struct RssiConsts {
    /// `-1 / (2 sigma^2)`.
    k: f64,
    /// `ln((1 - eps) / (sigma sqrt(2 pi)))`.
    ln_hit: f64,
    /// `ln(eps / span)`, `-inf` when `eps = 0`.
    ln_rand: f64,
    /// `(1 - eps) / (sigma sqrt(2 pi))`.
    hit: f64,
    /// `eps / span`.
    rand: f64,
    /// `rssi - rssi_at_1m`: the residual is `c + 5 n log10(d^2)`.
    c: f64,
    /// `5 n / ln 10`.
    slope: f64,
}

/// The width of [`RssiLogNormal`]'s uniform outlier term the pipeline
/// uses, dB: a reading anywhere in a 60 dB window (about the span between a
/// beacon at arm's length and one at the edge of hearing) is equally likely
/// as an outlier.
pub const OUTLIER_SPAN_DB: f64 = 60.0;

impl RssiLogNormal {
    /// A validated model.
    pub fn new(sigma_db: f64, outlier_weight: f64, outlier_span_db: f64) -> Result<Self> {
        positive("sigma_db", sigma_db)?;
        non_negative("outlier_weight", outlier_weight)?;
        if outlier_weight >= 1.0 {
            return Err(Error::InvalidParameter {
                name: "outlier_weight",
                value: outlier_weight.to_string(),
                why: "must be < 1",
            });
        }
        positive("outlier_span_db", outlier_span_db)?;
        Ok(Self { sigma_db, outlier_weight, outlier_span_db })
    }

    fn consts(&self, o: &BeaconObs) -> RssiConsts {
        let s = self.sigma_db;
        RssiConsts {
            k: -0.5 / (s * s),
            ln_hit: ((1.0 - self.outlier_weight) / (s * (2.0 * std::f64::consts::PI).sqrt())).ln(),
            ln_rand: (self.outlier_weight / self.outlier_span_db).ln(),
            hit: (1.0 - self.outlier_weight) / (s * (2.0 * std::f64::consts::PI).sqrt()),
            rand: self.outlier_weight / self.outlier_span_db,
            c: o.rssi_dbm - o.model.rssi_at_1m_dbm,
            slope: 5.0 * o.model.path_loss_exponent / std::f64::consts::LN_10,
        }
    }
}

impl MeasurementModel for RssiLogNormal {
    /// Computed with the reduced-precision `ln`/`exp` of `fastmath::approx`
    /// (log-likelihood within about 1e-10 per beacon of the exact value; see
    /// there for why), in exactly the operations and order of
    /// [`RssiLogNormal::weigh`], so the two agree bit for bit.
    fn log_likelihood(&self, x: f64, y: f64, obs: &[BeaconObs]) -> f64 {
        let mut usable = obs.iter().filter(|o| o.rssi_usable()).peekable();
        let mut total = 0.0;
        if self.outlier_weight == 0.0 {
            for o in usable {
                let k = self.consts(o);
                let e = rssi_residual(&k, o.beacon.x - x, o.beacon.y - y, o.dz_m * o.dz_m);
                total += k.ln_hit + k.k * e * e;
            }
            return total;
        }
        while let Some(first) = usable.peek() {
            let group = rssi_group_size(&self.consts(first));
            let mut prod = 1.0;
            for o in usable.by_ref().take(group) {
                let k = self.consts(o);
                let e = rssi_residual(&k, o.beacon.x - x, o.beacon.y - y, o.dz_m * o.dz_m);
                prod *= rssi_mixture(&k, e);
            }
            total += approx::ln_approx(prod);
        }
        total
    }

    fn weigh(&self, p: &mut Particles, obs: &[BeaconObs]) {
        let n = p.len();
        rssi_weigh(self, &p.x[..n], &p.y[..n], &mut p.log_w[..n], obs);
    }
}

/// The RSSI residual `rssi - rssi_hat` in dB for a particle offset
/// `(dx, dy)` from the beacon (`dz2` the squared height difference):
/// `c + 5 n log10(d^2)`, the range floored at [`MIN_RANGE_M`].
#[inline(always)]
fn rssi_residual(k: &RssiConsts, dx: f64, dy: f64, dz2: f64) -> f64 {
    let min_sq = MIN_RANGE_M * MIN_RANGE_M;
    k.c + k.slope * approx::ln_approx((dx * dx + dy * dy + dz2).max(min_sq))
}

/// One beacon's mixture likelihood `hit exp(-e^2 / 2 sigma^2) + eps / span`.
#[inline(always)]
fn rssi_mixture(k: &RssiConsts, e: f64) -> f64 {
    k.hit * approx::exp_neg_approx(k.k * e * e) + k.rand
}

/// How many beacons' mixture likelihoods [`RssiLogNormal::weigh`] may
/// multiply before taking one `ln`: each factor lies in
/// `[eps / span, hit + eps / span]`, and the product must stay a normal f64.
fn rssi_group_size(k: &RssiConsts) -> usize {
    let worst = k.ln_rand.abs().max((k.hit + k.rand).ln().abs()).max(1.0);
    ((700.0 / worst) as usize).clamp(1, 8)
}

fastmath::multiversion! {
    /// The block loop of [`RssiLogNormal::weigh`]. With an outlier term the
    /// per-beacon likelihoods `hit exp(-e^2 / 2 sigma^2) + eps / span` are
    /// multiplied in groups and one `ln` is taken per group, instead of one
    /// `ln(e^a + e^b)` (an `exp` and a `ln`) per beacon. Each particle's
    /// log-likelihood is summed in `acc` first, in the order
    /// [`RssiLogNormal::log_likelihood`] uses, then added to its log-weight.
    fn rssi_weigh(m: &RssiLogNormal, xs: &[f64], ys: &[f64], lws: &mut [f64], obs: &[BeaconObs]) {
        let mut acc = [0.0f64; BLOCK];
        let mut prod = [1.0f64; BLOCK];
        for ((xb, yb), wb) in xs.chunks(BLOCK).zip(ys.chunks(BLOCK)).zip(lws.chunks_mut(BLOCK)) {
            let acc = &mut acc[..wb.len()];
            acc.fill(0.0);
            let mut usable = obs.iter().filter(|o| o.rssi_usable()).peekable();
            if m.outlier_weight == 0.0 {
                for o in usable {
                    let k = m.consts(o);
                    let (bx, by, dz2) = (o.beacon.x, o.beacon.y, o.dz_m * o.dz_m);
                    for ((a, &x), &y) in acc.iter_mut().zip(xb).zip(yb) {
                        let e = rssi_residual(&k, bx - x, by - y, dz2);
                        *a += k.ln_hit + k.k * e * e;
                    }
                }
            } else {
                let prod = &mut prod[..wb.len()];
                while let Some(first) = usable.peek() {
                    let group = rssi_group_size(&m.consts(first));
                    prod.fill(1.0);
                    for o in usable.by_ref().take(group) {
                        let k = m.consts(o);
                        let (bx, by, dz2) = (o.beacon.x, o.beacon.y, o.dz_m * o.dz_m);
                        for ((p, &x), &y) in prod.iter_mut().zip(xb).zip(yb) {
                            *p *= rssi_mixture(&k, rssi_residual(&k, bx - x, by - y, dz2));
                        }
                    }
                    for (a, &p) in acc.iter_mut().zip(prod.iter()) {
                        *a += approx::ln_approx(p);
                    }
                }
            }
            for (w, &a) in wb.iter_mut().zip(acc.iter()) {
                *w += a;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn obs(bx: f64, by: f64, dz: f64, rssi: f64, range: f64) -> BeaconObs {
        BeaconObs { index: 0, beacon: Point2::new(bx, by), dz_m: dz, rssi_dbm: rssi, range_m: range, model: PathLossModel::new(-59.0, 2.0).unwrap() }
    }

    #[test]
    fn range_gaussian_hand_computed() {
        // sigma = 0.2 + 0.1 * 4 = 0.6; r_hat = sqrt(9 + 16 + 0) = 5 -> e = -1.
        let m = RangeGaussian::new(0.2, 0.1).unwrap();
        let ll = m.log_likelihood(0.0, 0.0, &[obs(3.0, 4.0, 0.0, -70.0, 4.0)]);
        let expected = -(0.6 * (2.0 * std::f64::consts::PI).sqrt()).ln() - 1.0 / (2.0 * 0.36);
        assert!((ll - expected).abs() < 1e-12, "{ll} vs {expected}");
        // dz counts in the 3-D range: sqrt(1 + 0 + 2^2) vs measured sqrt(5).
        let ll3 = m.log_likelihood(0.0, 0.0, &[obs(1.0, 0.0, 2.0, -70.0, 5f64.sqrt())]);
        let sigma = 0.2 + 0.1 * 5f64.sqrt();
        assert!((ll3 + (sigma * (2.0 * std::f64::consts::PI).sqrt()).ln()).abs() < 1e-12);
    }

    #[test]
    fn rssi_hand_computed() {
        // model -59 dBm at 1 m, n = 2: at 10 m expect -79 dBm; reading -76 -> e = 3 dB.
        let s = 4.0;
        let pure = RssiLogNormal::new(s, 0.0, 60.0).unwrap();
        let o = [obs(10.0, 0.0, 0.0, -76.0, 0.0)];
        let g = -(s * (2.0 * std::f64::consts::PI).sqrt()).ln() - 9.0 / (2.0 * s * s);
        // 1e-10: the documented bound of the reduced-precision ln/exp.
        assert!((pure.log_likelihood(0.0, 0.0, &o) - g).abs() < 1e-10);
        let mix = RssiLogNormal::new(s, 0.1, 60.0).unwrap();
        let expected = (0.9 * g.exp() + 0.1 / 60.0).ln();
        assert!((mix.log_likelihood(0.0, 0.0, &o) - expected).abs() < 1e-10);
        // Far in the tail the mixture floors at ln(eps / span).
        let far = [obs(10.0, 0.0, 0.0, 0.0, 0.0)];
        assert!((mix.log_likelihood(0.0, 0.0, &far) - (0.1f64 / 60.0).ln()).abs() < 1e-9);
    }

    #[test]
    fn weigh_matches_log_likelihood() {
        let o = [obs(0.0, 0.0, 1.0, -65.0, 2.0), obs(5.0, 0.0, 0.5, -80.0, 6.0), obs(2.5, 4.0, 0.0, -200.0, 3.0)];
        let mut p = Particles::with_len(1500);
        for i in 0..p.len() {
            p.x[i] = -2.0 + 9.0 * (i as f64 * 0.618).fract();
            p.y[i] = -1.0 + 6.0 * (i as f64 * 0.377).fract();
        }
        p.x[3] = 0.0;
        p.y[3] = 0.0;
        p.log_w.fill(0.0);
        check_weigh(&RangeGaussian::new(0.3, 0.1).unwrap(), &p, &o);
        check_weigh(&RssiLogNormal::new(4.0, 0.05, 50.0).unwrap(), &p, &o);
        check_weigh(&RssiLogNormal::new(4.0, 0.0, 50.0).unwrap(), &p, &o);
        // The RSSI model's scalar path does the same operations: bit-equal.
        for m in [RssiLogNormal::new(4.0, 0.05, 50.0).unwrap(), RssiLogNormal::new(4.0, 0.0, 50.0).unwrap()] {
            let mut q = p.clone();
            m.weigh(&mut q, &o);
            for i in 0..p.len() {
                let want = p.log_w[i] + m.log_likelihood(p.x[i], p.y[i], &o);
                assert_eq!(q.log_w[i].to_bits(), want.to_bits(), "particle {i}");
            }
        }
    }

    /// The fast `weigh` adds exactly (to 1e-9) the per-particle
    /// `log_likelihood`.
    fn check_weigh<M: MeasurementModel>(m: &M, p: &Particles, o: &[BeaconObs]) {
        let mut q = p.clone();
        let expected: Vec<f64> = (0..p.len()).map(|i| p.log_w[i] + m.log_likelihood(p.x[i], p.y[i], o)).collect();
        m.weigh(&mut q, o);
        for (a, b) in q.log_w.iter().zip(&expected) {
            assert!((a - b).abs() <= 1e-9 * b.abs().max(1.0), "{a} vs {b}");
        }
    }

    /// The RSSI log-likelihood with `std`'s `ln`/`exp` and the textbook
    /// `log-sum-exp` mixture, and the error the reduced-precision path may
    /// have against it: per beacon 1e-10 (the `exp` and the final `ln`),
    /// plus the `ln` error of the squared range (1e-11, times `5 n / ln 10`
    /// dB) propagated through `k e^2`, plus rounding of the sum.
    fn rssi_exact(m: &RssiLogNormal, x: f64, y: f64, obs: &[BeaconObs]) -> (f64, f64) {
        let (mut ll, mut tol) = (0.0, 0.0);
        for o in obs {
            let r_hat = ((o.beacon.x - x).powi(2) + (o.beacon.y - y).powi(2) + o.dz_m * o.dz_m).sqrt();
            let e = o.rssi_dbm - o.model.rssi_at(r_hat);
            let s = m.sigma_db;
            let hit = ((1.0 - m.outlier_weight) / (s * (2.0 * std::f64::consts::PI).sqrt())).ln() - 0.5 * e * e / (s * s);
            ll += if m.outlier_weight == 0.0 {
                hit
            } else {
                let rand = (m.outlier_weight / m.outlier_span_db).ln();
                let (hi, lo) = (hit.max(rand), hit.min(rand));
                hi + (lo - hi).exp().ln_1p()
            };
            let de = 1e-11 * 5.0 * o.model.path_loss_exponent / std::f64::consts::LN_10;
            tol += 1e-10 + (e.abs() + de) * de / (s * s);
        }
        (ll, tol + 8.0 * f64::EPSILON * ll.abs())
    }

    /// The reduced-precision RSSI likelihood stays within the propagated
    /// bound of the exact one, over positions near, far from and at the
    /// beacons, residuals from 0 to the far tail, and several sigmas.
    #[test]
    fn rssi_log_likelihood_within_bound_of_exact() {
        let o: Vec<BeaconObs> = [(0.0, 0.0, 1.0, -65.0), (5.0, 0.0, 0.5, -80.0), (2.5, 4.0, 0.0, -200.0), (9.0, 9.0, 0.0, -40.0), (-3.0, 6.0, 2.0, -95.0)]
            .iter()
            .map(|&(x, y, dz, r)| obs(x, y, dz, r, 0.0))
            .collect();
        let mut worst: f64 = 0.0;
        for (s, eps) in [(4.0, 0.05), (4.0, 0.0), (1.0, 0.1), (8.0, 1e-6), (0.5, 0.0)] {
            let m = RssiLogNormal::new(s, eps, 60.0).unwrap();
            for i in 0..200_000 {
                let x = -5.0 + 20.0 * (i as f64 * 0.618_034).fract();
                let y = -5.0 + 20.0 * (i as f64 * 0.377_123).fract();
                let got = m.log_likelihood(x, y, &o);
                let (want, tol) = rssi_exact(&m, x, y, &o);
                worst = worst.max((got - want).abs());
                assert!((got - want).abs() <= tol, "s {s} eps {eps} at ({x}, {y}): {got} vs {want}, tol {tol:e}");
                // With the outlier term the result is bounded regardless of
                // the residual: the plain 1e-10-per-beacon budget holds.
                if eps > 0.0 {
                    assert!((got - want).abs() <= 1e-10 * o.len() as f64 + 8.0 * f64::EPSILON * want.abs(), "{got} vs {want}");
                }
            }
        }
        assert!(worst > 0.0, "the reduced-precision path should differ from std somewhere");
    }

    /// The dispatched (possibly AVX2) `weigh` is bit-identical to the same
    /// operations done one particle at a time in baseline code, so results
    /// do not depend on the CPU.
    #[test]
    fn weigh_is_bit_identical_to_scalar_reference() {
        let o = [obs(0.0, 0.0, 1.0, -65.0, 2.0), obs(5.0, 0.0, 0.5, -80.0, 6.0), obs(2.5, 4.0, 0.0, -120.0, 3.0)];
        let mut p = Particles::with_len(1001);
        for i in 0..p.len() {
            p.x[i] = -2.0 + 9.0 * (i as f64 * 0.618).fract();
            p.y[i] = -1.0 + 6.0 * (i as f64 * 0.377).fract();
            p.log_w[i] = -(i as f64) * 1e-3;
        }
        let rg = RangeGaussian::new(0.3, 0.1).unwrap();
        let mut q = p.clone();
        rg.weigh(&mut q, &o);
        let norm: f64 = o.iter().map(|b| rg.consts(b).1).sum();
        for i in 0..p.len() {
            let mut w = p.log_w[i] + norm;
            for b in &o {
                let (dx, dy) = (b.beacon.x - p.x[i], b.beacon.y - p.y[i]);
                let e = b.range_m - (dx * dx + dy * dy + b.dz_m * b.dz_m).sqrt();
                w += rg.consts(b).0 * e * e;
            }
            assert_eq!(q.log_w[i].to_bits(), w.to_bits(), "range, particle {i}");
        }
        let rl = RssiLogNormal::new(4.0, 0.05, 50.0).unwrap();
        assert_eq!(rssi_group_size(&rl.consts(&o[0])), 8);
        let mut q = p.clone();
        rl.weigh(&mut q, &o);
        for i in 0..p.len() {
            let mut prod = 1.0;
            for b in &o {
                let k = rl.consts(b);
                let (dx, dy) = (b.beacon.x - p.x[i], b.beacon.y - p.y[i]);
                let d2 = (dx * dx + dy * dy + b.dz_m * b.dz_m).max(MIN_RANGE_M * MIN_RANGE_M);
                let e = k.c + k.slope * approx::ln_approx(d2);
                prod *= k.hit * approx::exp_neg_approx(k.k * e * e) + k.rand;
            }
            assert_eq!(q.log_w[i].to_bits(), (p.log_w[i] + approx::ln_approx(prod)).to_bits(), "rssi, particle {i}");
        }
    }

    /// Many beacons with a tiny outlier density: the grouping keeps the
    /// products finite and the result matches the per-beacon sum.
    #[test]
    fn many_beacons_do_not_underflow() {
        let o: Vec<BeaconObs> = (0..40).map(|i| obs(i as f64, 0.0, 0.0, -150.0, 1.0)).collect();
        let m = RssiLogNormal::new(0.5, 1e-12, 100.0).unwrap();
        assert!(rssi_group_size(&m.consts(&o[0])) < 40);
        let mut p = Particles::with_len(3);
        p.log_w.fill(0.0);
        m.weigh(&mut p, &o);
        let expected = m.log_likelihood(0.0, 0.0, &o);
        assert!(expected.is_finite());
        assert!((p.log_w[0] - expected).abs() < 1e-9 * expected.abs(), "{} vs {expected}", p.log_w[0]);
    }


    #[test]
    fn bad_observations_are_ignored() {
        let m = RangeGaussian::new(0.3, 0.0).unwrap();
        let good = obs(1.0, 1.0, 0.0, -60.0, 1.0);
        let ll = m.log_likelihood(0.5, 0.5, &[good]);
        let bad = [good, obs(f64::NAN, 0.0, 0.0, -60.0, 1.0), obs(1.0, 1.0, 0.0, -60.0, -1.0)];
        assert_eq!(m.log_likelihood(0.5, 0.5, &bad), ll);
        let r = RssiLogNormal::new(3.0, 0.1, 50.0).unwrap();
        let ll = r.log_likelihood(0.5, 0.5, &[good]);
        assert_eq!(r.log_likelihood(0.5, 0.5, &[good, obs(1.0, 1.0, 0.0, f64::NEG_INFINITY, 1.0)]), ll);
    }

    #[test]
    fn constructors_validate() {
        assert!(RangeGaussian::new(0.0, 0.1).is_err());
        assert!(RangeGaussian::new(0.1, -0.1).is_err());
        assert!(RssiLogNormal::new(3.0, 1.0, 50.0).is_err());
        assert!(RssiLogNormal::new(3.0, 0.1, 0.0).is_err());
        assert!(RssiLogNormal::new(f64::NAN, 0.1, 10.0).is_err());
    }
}
