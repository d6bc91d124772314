//! The radio-map measurement model: each beacon's reading scored against
//! what the map ([`crate::radiomap::RssiMap`]) expects at the particle,
//! with an outlier term, and a beacon not heard scored by the map's
//! probability of missing it there.
//!
//! Per observation of beacon `b` at particle `x`:
//! - heard with RSSI `z`: `p_b(x) ((1 - eps) N(z; mu_b(x), sd_b(x)) + eps / span)`
//! - not heard ([`BeaconObs::not_heard`]): `1 - p_b(x)`
//!
//! and the update's log-likelihood is tempered, `tau * sum ln(...)` with
//! `tau = min(1, budget * dt / n)` for `n` beacons heard and `dt` seconds
//! since the last update: consecutive readings of a filtered RSSI are far
//! from independent, and a map's errors add up over many beacons, so a
//! full-strength product over thirty beacons five times a second makes the
//! cloud collapse on a few particles. The filter takes in at most `budget`
//! beacons' worth of evidence per second, however often it updates.
//!
//! Requires: observation indices `< map.n_beacons` (others are skipped),
//! `0 <= outlier_weight < 1`, `span > 0`, `budget > 0`.
//!
//! Reference: Ferris, Haehnel and Fox, RSS 2006 (GP likelihood); the
//! `z_rand` mixture of Probabilistic Robotics section 6.3; tempered
//! likelihoods as in C. Stachniss et al. and the power posteriors of
//! Friel and Pettitt 2008.

use std::sync::Arc;

use super::fastmath::{self, approx};
use super::measurement::{BeaconObs, MeasurementModel};
use super::Particles;
use crate::error::{positive, Error, Result};
use crate::radiomap::RssiMap;
use crate::Point2;

/// Per cell and beacon: `[mu, -1 / 2 sd^2, p (1 - eps) / (sd sqrt 2pi), p eps / span]`.
type Cell = [f32; 4];

/// The radio-map likelihood (see the module docs).
#[derive(Debug, Clone)]
pub struct RadioMapLikelihood {
    map: Arc<RssiMap>,
    /// Beacon-major tables of [`Cell`] for heard readings.
    heard: Vec<Cell>,
    /// Beacon-major `1 - p` for beacons not heard.
    missed: Vec<f32>,
    budget: f64,
}

/// Particles per block in [`RadioMapLikelihood::weigh`].
const BLOCK: usize = 512;
/// Factors multiplied before one `ln` (each is at least about
/// `P_MIN eps / span` ~ 1e-5, so 16 stay far from underflow).
const GROUP: usize = 16;

impl RadioMapLikelihood {
    /// The model on `map`. Errors: parameters out of range.
    pub fn new(map: Arc<RssiMap>, outlier_weight: f64, span_db: f64, budget: f64) -> Result<Self> {
        crate::error::non_negative("outlier_weight", outlier_weight)?;
        if outlier_weight >= 1.0 {
            return Err(Error::InvalidParameter { name: "outlier_weight", value: outlier_weight.to_string(), why: "must be < 1" });
        }
        positive("outlier_span_db", span_db)?;
        positive("budget", budget)?;
        if budget > 1e6 {
            return Err(Error::InvalidParameter { name: "budget", value: budget.to_string(), why: "must be at most 1e6 beacons" });
        }
        let mut heard = Vec::with_capacity(map.cells() * map.n_beacons);
        let mut missed = Vec::with_capacity(map.cells() * map.n_beacons);
        let norm = (2.0 * std::f64::consts::PI).sqrt();
        for b in 0..map.n_beacons {
            let (mean, sd, p) = map.layer(b);
            for ((&mu, &s), &ph) in mean.iter().zip(sd).zip(p) {
                let (s, ph) = (s as f64, ph as f64);
                heard.push([mu, (-0.5 / (s * s)) as f32, (ph * (1.0 - outlier_weight) / (s * norm)) as f32, (ph * outlier_weight / span_db) as f32]);
                missed.push((1.0 - ph) as f32);
            }
        }
        Ok(RadioMapLikelihood { map, heard, missed, budget })
    }

    /// The map.
    pub fn map(&self) -> &Arc<RssiMap> {
        &self.map
    }

    /// The evidence budget, in beacons per second.
    pub fn budget(&self) -> f64 {
        self.budget
    }

    /// The tempering exponent for the observations `obs` of an update
    /// `dt_s` after the last: `min(1, budget * dt / beacons heard)`, `dt`
    /// clamped to [`MIN_INTERVAL_S`, `MAX_INTERVAL_S`].
    pub fn temper(&self, obs: &[BeaconObs], dt_s: f64) -> f64 {
        let heard = obs.iter().filter(|o| o.heard() && self.usable(o)).count();
        let dt = if dt_s.is_finite() { dt_s.clamp(MIN_INTERVAL_S, MAX_INTERVAL_S) } else { 1.0 };
        (self.budget * dt / heard.max(1) as f64).min(1.0)
    }

    /// The model for an update `dt_s` seconds after the last (what the
    /// filters weigh with; the plain [`MeasurementModel`] impl assumes 1 s).
    pub fn over(&self, dt_s: f64) -> OverInterval<'_> {
        OverInterval { model: self, dt_s }
    }

    fn ll_at(&self, x: f64, y: f64, obs: &[BeaconObs], dt_s: f64) -> f64 {
        let (c, _) = self.map.cell(Point2::new(x, y));
        let usable: Vec<BeaconObs> = obs.iter().filter(|o| self.usable(o)).copied().collect();
        self.temper(obs, dt_s) * self.cell_ll(&usable, c)
    }

    /// The untempered log-likelihood of the usable observations `usable`
    /// at cell `c`, in groups of [`GROUP`] factors, in the order
    /// [`RadioMapLikelihood::weigh`]'s loop uses.
    fn cell_ll(&self, usable: &[BeaconObs], c: usize) -> f64 {
        let mut total = 0.0;
        for group in usable.chunks(GROUP) {
            let mut prod = 1.0;
            for o in group {
                prod *= self.factor(o, c);
            }
            total += approx::ln_approx(prod);
        }
        total
    }

    fn weigh_over(&self, p: &mut Particles, obs: &[BeaconObs], dt_s: f64) {
        let n = p.len();
        let usable: Vec<BeaconObs> = obs.iter().filter(|o| self.usable(o)).copied().collect();
        let temper = self.temper(&usable, dt_s);
        map_weigh(self, temper, &p.x[..n], &p.y[..n], &mut p.log_w[..n], &usable);
    }

    /// The likelihood factor of one observation at cell `c`.
    #[inline(always)]
    fn factor(&self, o: &BeaconObs, c: usize) -> f64 {
        let i = o.index * self.map.cells() + c;
        if o.heard() {
            let [mu, k, hit, rand] = self.heard[i];
            let e = o.rssi_dbm - mu as f64;
            hit as f64 * approx::exp_neg_approx(k as f64 * e * e) + rand as f64
        } else {
            self.missed[i] as f64
        }
    }

    /// True when the observation can be scored.
    fn usable(&self, o: &BeaconObs) -> bool {
        o.index < self.map.n_beacons && (o.rssi_dbm.is_finite() || !o.heard())
    }
}

/// Shortest and longest update interval the tempering counts, s.
pub const MIN_INTERVAL_S: f64 = 0.05;
/// See [`MIN_INTERVAL_S`].
pub const MAX_INTERVAL_S: f64 = 5.0;

/// [`RadioMapLikelihood`] for an update a given time after the last.
#[derive(Debug, Clone, Copy)]
pub struct OverInterval<'a> {
    model: &'a RadioMapLikelihood,
    dt_s: f64,
}

impl MeasurementModel for OverInterval<'_> {
    /// In the operations and order of [`MeasurementModel::weigh`], so the
    /// two agree bit for bit.
    fn log_likelihood(&self, x: f64, y: f64, obs: &[BeaconObs]) -> f64 {
        self.model.ll_at(x, y, obs, self.dt_s)
    }

    fn weigh(&self, p: &mut Particles, obs: &[BeaconObs]) {
        self.model.weigh_over(p, obs, self.dt_s)
    }
}

impl MeasurementModel for RadioMapLikelihood {
    /// As an update 1 s after the last ([`RadioMapLikelihood::over`]).
    fn log_likelihood(&self, x: f64, y: f64, obs: &[BeaconObs]) -> f64 {
        self.ll_at(x, y, obs, 1.0)
    }

    fn weigh(&self, p: &mut Particles, obs: &[BeaconObs]) {
        self.weigh_over(p, obs, 1.0)
    }
}

fastmath::multiversion! {
    /// The block loop of [`RadioMapLikelihood::weigh`]: each particle's cell
    /// once per block, then per observation a gather and a few flops.
    fn map_weigh(m: &RadioMapLikelihood, temper: f64, xs: &[f64], ys: &[f64], lws: &mut [f64], obs: &[BeaconObs]) {
        let mut cells = [0usize; BLOCK];
        let mut acc = [0.0f64; BLOCK];
        let mut prod = [1.0f64; BLOCK];
        for ((xb, yb), wb) in xs.chunks(BLOCK).zip(ys.chunks(BLOCK)).zip(lws.chunks_mut(BLOCK)) {
            let len = wb.len();
            for ((c, &x), &y) in cells.iter_mut().zip(xb).zip(yb) {
                *c = m.map.cell(Point2::new(x, y)).0;
            }
            let acc = &mut acc[..len];
            acc.fill(0.0);
            for group in obs.chunks(GROUP) {
                let prod = &mut prod[..len];
                prod.fill(1.0);
                for o in group {
                    for (p, &c) in prod.iter_mut().zip(&cells[..len]) {
                        *p *= m.factor(o, c);
                    }
                }
                for (a, &p) in acc.iter_mut().zip(prod.iter()) {
                    *a += approx::ln_approx(p);
                }
            }
            for (w, &a) in wb.iter_mut().zip(acc.iter()) {
                *w += temper * a;
            }
        }
    }
}

/// Where injected particles come from on a radio map (sensor resetting):
/// grid cells drawn in proportion to the tempered likelihood of the
/// update's observations there, a uniform position within the cell, a
/// uniform heading. The distribution is built on the first draw of an
/// update, so updates that inject nothing pay nothing.
///
/// Reference: S. Lenser and M. Veloso, "Sensor resetting localization for
/// poorly modelled mobile robots", ICRA 2000; Probabilistic Robotics
/// section 8.3.5 (drawing from the measurement model).
pub struct MapLikelihoodSource<'a> {
    model: &'a RadioMapLikelihood,
    obs: &'a [BeaconObs],
    dt_s: f64,
    cdf: std::cell::OnceCell<Vec<f64>>,
}

impl RadioMapLikelihood {
    /// The sensor-resetting source for the observations `obs` of an update
    /// `dt_s` after the last.
    pub fn source<'a>(&'a self, obs: &'a [BeaconObs], dt_s: f64) -> MapLikelihoodSource<'a> {
        MapLikelihoodSource { model: self, obs, dt_s, cdf: std::cell::OnceCell::new() }
    }
}

impl MapLikelihoodSource<'_> {
    fn cdf(&self) -> &[f64] {
        self.cdf.get_or_init(|| {
            let map = &self.model.map;
            let usable: Vec<BeaconObs> = self.obs.iter().filter(|o| self.model.usable(o)).copied().collect();
            let temper = self.model.temper(&usable, self.dt_s);
            let ll: Vec<f64> = (0..map.cells()).map(|c| temper * self.model.cell_ll(&usable, c)).collect();
            let best = ll.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let mut acc = 0.0;
            ll.iter()
                .map(|l| {
                    acc += fastmath::exp_neg((l - best).min(0.0));
                    acc
                })
                .collect()
        })
    }
}

impl super::ParticleSource for MapLikelihoodSource<'_> {
    fn sample<R: rand::Rng + ?Sized>(&self, rng: &mut R) -> crate::Pose2 {
        let cdf = self.cdf();
        let total = cdf.last().copied().unwrap_or(0.0);
        let map = &self.model.map;
        let u = rng.random::<f64>() * total;
        let c = cdf.partition_point(|&v| v <= u).min(map.cells() - 1);
        let (ix, iy) = (c % map.width, c / map.width);
        let centre = map.cell_center(ix, iy);
        let h = map.resolution_m;
        let x = centre.x + h * (rng.random::<f64>() - 0.5);
        let y = centre.y + h * (rng.random::<f64>() - 0.5);
        let t = std::f64::consts::PI * (2.0 * rng.random::<f64>() - 1.0);
        crate::Pose2::new(x, y, t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::PathLossModel;

    fn map() -> Arc<RssiMap> {
        // 4 x 3 cells of 1 m, two beacons; beacon 1 rarely heard at x = 0.
        let mut mean = Vec::new();
        let mut p = Vec::new();
        for b in 0..2 {
            for _y in 0..3 {
                for x in 0..4 {
                    mean.push(-50.0 - 5.0 * x as f32 - 10.0 * b as f32);
                    p.push(if b == 1 && x == 0 { 0.1 } else { 0.95 });
                }
            }
        }
        Arc::new(RssiMap::from_grid(Point2::new(0.0, 0.0), 1.0, 4, 3, 2, mean, vec![2.0; 24], p).unwrap())
    }

    fn obs(index: usize, rssi: f64) -> BeaconObs {
        BeaconObs { index, beacon: Point2::new(0.0, 0.0), dz_m: 0.0, rssi_dbm: rssi, range_m: 1.0, model: PathLossModel::DEFAULT }
    }

    #[test]
    fn hand_computed_heard_and_not_heard() {
        let m = RadioMapLikelihood::new(map(), 0.05, 60.0, 1.0).unwrap();
        // Cell (2, 1): beacon 0 expects -60; a reading of -63 is 1.5 sd off.
        let g = 0.95 * (0.95 * (-0.5f64 * 1.5 * 1.5).exp() / (2.0 * (2.0 * std::f64::consts::PI).sqrt()) + 0.05 / 60.0);
        let ll = m.log_likelihood(2.1, 0.9, &[obs(0, -63.0)]);
        assert!((ll - g.ln()).abs() < 1e-6, "{ll} vs {}", g.ln());
        // Not hearing beacon 1 at x = 0 is likely (0.9); at x = 3 unlikely (0.05).
        let miss = BeaconObs::not_heard(1, Point2::new(0.0, 0.0), PathLossModel::DEFAULT);
        assert!((m.log_likelihood(0.0, 1.0, &[miss]) - 0.9f64.ln()).abs() < 1e-6);
        assert!((m.log_likelihood(3.0, 1.0, &[miss]) - 0.05f64.ln()).abs() < 1e-6);
        // A budget of half a beacon halves the log-likelihood; unknown
        // beacons are skipped; two beacons heard on a budget of one: 1/2.
        let half = RadioMapLikelihood::new(map(), 0.05, 60.0, 0.5).unwrap();
        assert!((half.log_likelihood(2.1, 0.9, &[obs(0, -63.0), obs(7, -60.0)]) - 0.5 * g.ln()).abs() < 1e-6);
        let one = RadioMapLikelihood::new(map(), 0.05, 60.0, 1.0).unwrap();
        let two = [obs(0, -63.0), obs(0, -63.0), miss];
        assert!((one.log_likelihood(2.1, 0.9, &two) - 0.5 * (2.0 * g.ln() + 0.05f64.ln())).abs() < 1e-6);
    }

    #[test]
    fn weigh_is_bit_identical_to_log_likelihood() {
        let m = RadioMapLikelihood::new(map(), 0.05, 60.0, 0.7).unwrap();
        let m = m.over(0.4);
        let mut o: Vec<BeaconObs> = (0..40).map(|i| obs(i % 2, -55.0 - i as f64)).collect();
        o.push(BeaconObs::not_heard(1, Point2::new(0.0, 0.0), PathLossModel::DEFAULT));
        o.push(obs(0, f64::NAN));
        let mut p = Particles::with_len(1300);
        for i in 0..p.len() {
            p.x[i] = -1.0 + 6.0 * (i as f64 * 0.618).fract();
            p.y[i] = -1.0 + 5.0 * (i as f64 * 0.377).fract();
            p.log_w[i] = -(i as f64) * 1e-3;
        }
        let mut q = p.clone();
        m.weigh(&mut q, &o);
        for i in 0..p.len() {
            let want = p.log_w[i] + m.log_likelihood(p.x[i], p.y[i], &o);
            assert_eq!(q.log_w[i].to_bits(), want.to_bits(), "particle {i}");
            assert!(want.is_finite());
        }
    }

    #[test]
    fn the_resetting_source_draws_where_the_readings_fit() {
        use crate::pf::ParticleSource;
        let m = RadioMapLikelihood::new(map(), 0.01, 60.0, 5.0).unwrap();
        // Beacon 0 reads -65, expected at x = 3 (cells -50 - 5x); beacon 1 reads
        // -75, expected there too (-60 - 5x).
        let o = [obs(0, -65.0), obs(1, -75.0)];
        let src = m.source(&o, 1.0);
        let mut rng = crate::seeded_rng(4);
        let xs: Vec<f64> = (0..2000).map(|_| src.sample(&mut rng).x).collect();
        let near = xs.iter().filter(|x| (**x - 3.0).abs() <= 0.5).count();
        assert!(near > 1800, "{near} of 2000 near x = 3");
        assert!(xs.iter().all(|x| (-0.5..=3.5).contains(x)));
    }

    #[test]
    fn validates() {
        assert!(RadioMapLikelihood::new(map(), 1.0, 60.0, 1.0).is_err());
        assert!(RadioMapLikelihood::new(map(), 0.1, 0.0, 1.0).is_err());
        assert!(RadioMapLikelihood::new(map(), 0.1, 60.0, 0.0).is_err());
        assert!(RadioMapLikelihood::new(map(), 0.1, 60.0, f64::NAN).is_err());
    }
}
