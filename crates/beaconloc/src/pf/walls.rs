//! The RSSI likelihood through walls: the log-normal model of
//! [`RssiLogNormal`] with the expected RSSI lowered by the attenuation of
//! every wall between the particle and the beacon.
//!
//! Why: through a wall a beacon is several dB weaker than its path-loss
//! model says, so a filter that ignores walls reads it as farther away and
//! is pulled towards it or, with two similar rooms, into the wrong room.
//! The simulator draws RSSI through the same [`Obstacles`] model
//! ([`crate::sim::simulate_with`]), so simulation and estimation agree about
//! the physics; a map of the walls is all the filter needs.
//!
//! Reference: the wall attenuation factor model (Seidel and Rappaport 1992,
//! Rappaport, Wireless Communications, 2nd ed., section 4.11.2, eq. 4.93);
//! the mixture is the `z_hit`/`z_rand` idea of Probabilistic Robotics
//! p. 156-158.

use super::measurement::{BeaconObs, MeasurementModel};
use super::RssiLogNormal;
use crate::world::Obstacles;
use crate::Point2;

/// [`RssiLogNormal`] with the walls of `obstacles` between particle and
/// beacon: `rssi_hat = model.rssi_at(d) - obstacles.attenuation_db(particle, beacon)`.
///
/// Requires a validated `base`. Observations with a non-finite position,
/// height or RSSI are ignored, as in the base model. Exact `ln`/`exp` (no
/// vectorized path: the wall test per particle and beacon dominates).
///
/// ```
/// use beaconloc::pf::{BeaconObs, MeasurementModel, RssiLogNormal, RssiThroughWalls};
/// use beaconloc::world::{FloorPlan, Material, Wall};
/// use beaconloc::{PathLossModel, Point2};
/// let mut plan = FloorPlan::default();
/// plan.add_wall(Wall::of(Material::Brick, Point2::new(5.0, -10.0), Point2::new(5.0, 10.0)).unwrap());
/// let model = PathLossModel::new(-59.0, 2.0).unwrap();
/// // Heard 8 dB weaker than free space predicts at 6 m: explained by the brick wall.
/// let obs = [BeaconObs { index: 0, beacon: Point2::new(6.0, 0.0), dz_m: 0.0,
///     rssi_dbm: model.rssi_at(6.0) - 8.0, range_m: 0.0, model }];
/// let m = RssiThroughWalls { base: RssiLogNormal::new(3.0, 0.05, 60.0).unwrap(), obstacles: &plan, detection_floor_dbm: None };
/// assert!(m.log_likelihood(0.0, 0.0, &obs) > m.log_likelihood(6.0, 6.0, &obs));
/// ```
#[derive(Debug, Clone, Copy)]
pub struct RssiThroughWalls<'a, O: Obstacles + ?Sized> {
    /// The log-normal model with its outlier term.
    pub base: RssiLogNormal,
    /// The walls.
    pub obstacles: &'a O,
    /// The receiver's sensitivity, dBm: a packet weaker than this is never
    /// heard, so what is heard of a far beacon is its lucky strong packets.
    /// When set, each beacon's Gaussian term is conditioned on detection,
    /// `N(e; 0, sigma) / P(rssi > floor)` (a truncated Gaussian), which
    /// removes that selection bias. `None`: no conditioning.
    pub detection_floor_dbm: Option<f64>,
}

/// `ln P(X > floor)` for `X ~ N(mu, sigma)`, by `erfc` (accurate far in
/// both tails).
fn ln_detection_probability(mu: f64, sigma: f64, floor: f64) -> f64 {
    let z = (mu - floor) / (sigma * std::f64::consts::SQRT_2);
    // P(X > floor) = erfc(-z) / 2; ln taken of a value in (0, 1].
    (0.5 * libm::erfc(-z)).max(f64::MIN_POSITIVE).ln()
}

impl<O: Obstacles + ?Sized> MeasurementModel for RssiThroughWalls<'_, O> {
    fn log_likelihood(&self, x: f64, y: f64, obs: &[BeaconObs]) -> f64 {
        let s = self.base.sigma_db;
        let eps = self.base.outlier_weight;
        let hit = (1.0 - eps) / (s * (2.0 * std::f64::consts::PI).sqrt());
        let rand = eps / self.base.outlier_span_db;
        let here = Point2::new(x, y);
        let mut total = 0.0;
        for o in obs {
            if !(o.beacon.is_finite() && o.dz_m.is_finite() && o.rssi_dbm.is_finite()) {
                continue;
            }
            let (dx, dy) = (o.beacon.x - x, o.beacon.y - y);
            let loss = self.obstacles.attenuation_db(here, o.beacon);
            let mu = o.model.rssi_at_sq(dx * dx + dy * dy + o.dz_m * o.dz_m) - loss;
            let e = o.rssi_dbm - mu;
            let mut z = -0.5 * e * e / (s * s);
            if let Some(floor) = self.detection_floor_dbm {
                z -= ln_detection_probability(mu, s, floor);
            }
            // ln(hit e^z + rand) without underflow far in the tail.
            total += if rand > 0.0 {
                let a = hit.ln() + z;
                let b = rand.ln();
                let m = a.max(b);
                m + ((a - m).exp() + (b - m).exp()).ln()
            } else {
                hit.ln() + z
            };
        }
        total
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::{FloorPlan, Material, NoObstacles, Wall};
    use crate::PathLossModel;
    use proptest::prelude::*;

    fn obs(b: Point2, rssi: f64) -> BeaconObs {
        BeaconObs { index: 0, beacon: b, dz_m: 0.0, rssi_dbm: rssi, range_m: 0.0, model: PathLossModel::new(-59.0, 2.0).unwrap() }
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 200, rng_seed: proptest::test_runner::RngSeed::Fixed(0x3a11), ..ProptestConfig::default() })]
        /// Without walls it is the base model (which uses a fast ln/exp: 1e-9).
        #[test]
        fn without_walls_it_is_the_base_model(
            x in -20.0..20.0f64, y in -20.0..20.0f64, rssi in -100.0..-40.0f64,
            bx in -20.0..20.0f64, by in -20.0..20.0f64, eps in 0.0..0.5f64,
        ) {
            let base = RssiLogNormal::new(4.0, eps, 60.0).unwrap();
            let o = [obs(Point2::new(bx, by), rssi), obs(Point2::new(by, bx), rssi - 7.0)];
            let m = RssiThroughWalls { base, obstacles: &NoObstacles, detection_floor_dbm: None };
            let (a, b) = (m.log_likelihood(x, y, &o), base.log_likelihood(x, y, &o));
            prop_assert!((a - b).abs() < 1e-8 * (1.0 + b.abs()), "{a} vs {b}");
        }
    }

    #[test]
    fn a_wall_explains_a_weak_beacon_and_picks_the_right_room() {
        // Two rooms split by a concrete wall at x = 5; beacon in the right room.
        let mut plan = FloorPlan::default();
        plan.add_wall(Wall::of(Material::Concrete, Point2::new(5.0, -10.0), Point2::new(5.0, 10.0)).unwrap());
        let model = PathLossModel::new(-59.0, 2.0).unwrap();
        let beacon = Point2::new(7.0, 0.0);
        // The robot at (2, 0), 5 m away behind the wall: 12 dB of extra loss.
        let heard = model.rssi_at(5.0) - 12.0;
        let base = RssiLogNormal::new(3.0, 0.0, 60.0).unwrap();
        let walls = RssiThroughWalls { base, obstacles: &plan, detection_floor_dbm: None };
        let o = [obs(beacon, heard)];
        // Free-space model: the best explanation is ~20 m away (in neither room).
        let free_best = model.range_for(heard);
        assert!(free_best > 15.0, "{free_best}");
        // With the wall, the true position explains it exactly.
        let at_truth = walls.log_likelihood(2.0, 0.0, &o);
        let mirrored = walls.log_likelihood(12.0, 0.0, &o); // same distance, same room as the beacon
        // 12 dB unexplained at 3 dB: 12^2 / (2 * 3^2) = 8 nats.
        assert!((at_truth - mirrored - 8.0).abs() < 1e-9, "{at_truth} vs {mirrored}");
        assert!(base.log_likelihood(12.0, 0.0, &o) >= base.log_likelihood(2.0, 0.0, &o) - 1e-9);
    }

    #[test]
    fn detection_probability_matches_the_normal_cdf() {
        // P(X > mu) = 1/2; one sigma below the mean: 0.841344746.
        assert!((ln_detection_probability(-80.0, 4.0, -80.0) - 0.5f64.ln()).abs() < 1e-12);
        assert!((ln_detection_probability(-76.0, 4.0, -80.0) - 0.841_344_746_068_543_f64.ln()).abs() < 1e-9);
        // Far below the floor: finite, very negative.
        let far = ln_detection_probability(-200.0, 4.0, -80.0);
        assert!(far.is_finite() && far < -400.0, "{far}");
    }

    #[test]
    fn conditioning_on_detection_removes_the_selection_bias() {
        // A beacon whose expected RSSI is below the floor is heard only on
        // strong packets: the truncated model keeps the far position
        // plausible, the plain one calls it impossible.
        let plan = FloorPlan::default();
        let model = PathLossModel::new(-59.0, 2.0).unwrap();
        let base = RssiLogNormal::new(4.0, 0.0, 60.0).unwrap();
        let plain = RssiThroughWalls { base, obstacles: &plan, detection_floor_dbm: None };
        let cond = RssiThroughWalls { detection_floor_dbm: Some(-95.0), ..plain };
        // At 100 m the model expects -99 dBm; heard at -94 (5 dB lucky).
        let o = [obs(Point2::new(100.0, 0.0), -94.0)];
        assert!((model.rssi_at(100.0) + 99.0).abs() < 1e-9);
        let gain_far = cond.log_likelihood(0.0, 0.0, &o) - plain.log_likelihood(0.0, 0.0, &o);
        // 10 m away the model expects -79 dBm, far above the floor: no change.
        let gain_near = cond.log_likelihood(90.0, 0.0, &o) - plain.log_likelihood(90.0, 0.0, &o);
        assert!(gain_far > 1.0, "{gain_far}");
        // -ln P(N(-79, 4) > -95) = -ln Phi(4) = 3.2e-5.
        assert!(gain_near > 0.0 && gain_near < 1e-4, "{gain_near}");
    }

    #[test]
    fn non_finite_observations_are_ignored() {
        let plan = FloorPlan::default();
        let m = RssiThroughWalls { base: RssiLogNormal::new(3.0, 0.05, 60.0).unwrap(), obstacles: &plan, detection_floor_dbm: None };
        let good = obs(Point2::new(1.0, 1.0), -62.0);
        let bad = obs(Point2::new(f64::NAN, 1.0), -62.0);
        let nan_rssi = obs(Point2::new(1.0, 1.0), f64::NAN);
        assert_eq!(m.log_likelihood(0.0, 0.0, &[good, bad, nan_rssi]), m.log_likelihood(0.0, 0.0, &[good]));
        // Far in the tail it stays finite (the outlier term).
        assert!(m.log_likelihood(0.0, 0.0, &[obs(Point2::new(0.5, 0.0), 200.0)]).is_finite());
    }
}
