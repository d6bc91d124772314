//! Properties of the particle filter (`beaconloc::pf`): resampling, motion
//! and measurement models, convergence, recovery, determinism.

use beaconloc::pf::*;
use beaconloc::{seeded_rng, wrap_angle, PathLossModel, Point2, Pose2, SeededRng};
use proptest::prelude::*;
use rand_distr::{Distribution, Normal};

// ---------------------------------------------------------------- resampling

proptest! {
    #[test]
    fn resamplers_keep_count_and_range(
        w in prop::collection::vec(prop_oneof![Just(0.0), 0.0..1.0f64, 1e-300..1e-200f64], 1..200),
        extra in 0usize..50,
        seed in any::<u64>(),
    ) {
        let mut rng = seeded_rng(seed);
        let mut out = Vec::new();
        let total: f64 = w.iter().sum();
        for kind in ResamplerKind::ALL {
            kind.resample(&w, &mut out, &mut rng);
            prop_assert_eq!(out.len(), w.len(), "{}", kind);
            prop_assert!(out.iter().all(|&i| i < w.len()));
            prop_assert!(out.windows(2).all(|p| p[0] <= p[1]), "{} not sorted", kind);
            if total > 0.0 {
                prop_assert!(out.iter().all(|&i| w[i] > 0.0), "{} picked a zero weight: {:?}", kind, out);
            }
            let n = w.len() / 2 + extra;
            kind.resample_n(&w, n, &mut out, &mut rng);
            prop_assert_eq!(out.len(), n);
            prop_assert!(out.iter().all(|&i| i < w.len()));
        }
    }
}

/// Expected copies of particle i is n w_i: the mean over many seeded draws
/// must be within 5 standard errors (multinomial variance bounds all four).
#[test]
fn resamplers_are_unbiased() {
    let raw = [0.3, 0.01, 0.0, 2.0, 0.7, 0.05, 1.3, 0.0, 0.49, 0.15, 3.1, 0.02];
    let total: f64 = raw.iter().sum();
    let w: Vec<f64> = raw.iter().map(|v| v / total).collect();
    let n = w.len();
    let draws = 20_000;
    for kind in ResamplerKind::ALL {
        let mut rng = seeded_rng(42);
        let mut counts = vec![0usize; n];
        let mut out = Vec::new();
        for _ in 0..draws {
            kind.resample(&w, &mut out, &mut rng);
            for &i in &out {
                counts[i] += 1;
            }
        }
        for i in 0..n {
            let expected = n as f64 * w[i];
            let mean = counts[i] as f64 / draws as f64;
            let var = (n as f64 * w[i] * (1.0 - w[i])).max(0.25);
            let tol = 5.0 * (var / draws as f64).sqrt() + 1e-12;
            assert!((mean - expected).abs() < tol, "{kind}: particle {i}: mean {mean} expected {expected} (tol {tol})");
        }
    }
}

/// Systematic and residual resampling copy a particle `floor(n w_i)` or
/// `ceil(n w_i)` times (low variance); multinomial does not promise that.
#[test]
fn low_variance_schemes_stay_within_one_copy() {
    let w = [0.26, 0.1, 0.34, 0.3];
    let mut rng = seeded_rng(9);
    let mut out = Vec::new();
    for kind in [ResamplerKind::Systematic, ResamplerKind::Residual] {
        for _ in 0..500 {
            kind.resample_n(&w, 10, &mut out, &mut rng);
            for (i, wi) in w.iter().enumerate() {
                let c = out.iter().filter(|&&j| j == i).count() as f64;
                assert!(c >= (10.0 * wi).floor() && c <= (10.0 * wi).ceil(), "{kind}: {i} copied {c} times");
            }
        }
    }
}

// ---------------------------------------------------------------- weights

proptest! {
    #[test]
    fn n_eff_is_between_one_and_n(lw in prop::collection::vec(-50.0..50.0f64, 1..100)) {
        let mut p = Particles::with_len(lw.len());
        p.log_w = lw.clone();
        let ne = p.effective_sample_size();
        prop_assert!(ne >= 1.0 - 1e-9 && ne <= lw.len() as f64 + 1e-9, "{}", ne);
        let w = p.normalized_weights();
        prop_assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn estimates_are_never_nan(
        pts in prop::collection::vec((-10.0..10.0f64, -10.0..10.0f64, -4.0..4.0f64,
            prop_oneof![Just(f64::NAN), Just(f64::NEG_INFINITY), -800.0..10.0f64]), 1..40),
    ) {
        let mut p = Particles::with_len(pts.len());
        for (i, &(x, y, t, w)) in pts.iter().enumerate() {
            p.x[i] = x; p.y[i] = y; p.theta[i] = t; p.log_w[i] = w;
        }
        for kind in [EstimateKind::WeightedMean, EstimateKind::Best, EstimateKind::MeanNearBest { radius_m: 0.5 }] {
            let e = estimate::estimate(&p, kind);
            prop_assert!(e.pose.x.is_finite() && e.pose.y.is_finite() && e.pose.theta.is_finite(), "{:?}", e);
            prop_assert!(e.covariance.xx >= 0.0 && e.covariance.yy >= 0.0 && e.var_theta >= 0.0);
        }
    }
}

#[test]
fn n_eff_extremes() {
    let mut p = Particles::with_len(10);
    assert!((p.effective_sample_size() - 10.0).abs() < 1e-9);
    p.log_w.fill(f64::NEG_INFINITY);
    p.log_w[4] = -3.0;
    assert!((p.effective_sample_size() - 1.0).abs() < 1e-12);
}

// ---------------------------------------------------------------- motion

fn pose_strategy() -> impl Strategy<Value = Pose2> {
    (-20.0..20.0f64, -20.0..20.0f64, -std::f64::consts::PI..std::f64::consts::PI).prop_map(|(x, y, t)| Pose2::new(x, y, t))
}

fn assert_pose_close(a: Pose2, b: Pose2, tol: f64) -> Result<(), TestCaseError> {
    prop_assert!((a.x - b.x).abs() < tol && (a.y - b.y).abs() < tol, "{:?} vs {:?}", a, b);
    prop_assert!(wrap_angle(a.theta - b.theta).abs() < tol, "{:?} vs {:?}", a, b);
    Ok(())
}

proptest! {
    /// Applied without noise (both through `apply` and through the motion
    /// models with zero alphas) the delta reproduces the motion, forwards,
    /// backwards, sideways and in place.
    #[test]
    fn odom_delta_round_trip(prev in pose_strategy(), cur in pose_strategy(), back in any::<bool>()) {
        let cur = if back {
            // Straight backwards from prev.
            Pose2::new(prev.x - 1.5 * prev.theta.cos(), prev.y - 1.5 * prev.theta.sin(), cur.theta)
        } else { cur };
        let d = OdomDelta::between(prev, cur);
        prop_assert!(d.trans >= 0.0);
        assert_pose_close(d.apply(prev), cur, 1e-9)?;
        let models: [&dyn Fn(&mut Particles); 2] = [
            &|p| ThesisOdometry::new([0.0; 4]).unwrap().predict(p, &d, 0.1, &mut seeded_rng(2)),
            &|p| BookOdometry::new([0.0; 4]).unwrap().predict(p, &d, 0.1, &mut seeded_rng(3)),
        ];
        for m in models {
            let mut p = Particles::with_len(3);
            p.x.fill(prev.x); p.y.fill(prev.y); p.theta.fill(prev.theta);
            m(&mut p);
            assert_pose_close(Pose2::new(p.x[2], p.y[2], p.theta[2]), cur, 1e-9)?;
        }
    }
}

#[test]
fn odom_delta_backwards_is_near_pi() {
    let prev = Pose2::new(1.0, 2.0, 0.3);
    let cur = Pose2::new(1.0 - 0.5 * 0.3f64.cos(), 2.0 - 0.5 * 0.3f64.sin(), 0.4);
    let d = OdomDelta::between(prev, cur);
    assert!((d.rot1.abs() - std::f64::consts::PI).abs() < 1e-9, "{d:?}");
    assert!((d.trans - 0.5).abs() < 1e-12);
    let back = d.apply(prev);
    assert!((back.x - cur.x).abs() < 1e-12 && (back.y - cur.y).abs() < 1e-12);
    assert!((back.theta - 0.4).abs() < 1e-12);
}

/// Moves `n` copies of `start` by `delta` and recovers each sample's noisy
/// (rot1, trans, rot2); returns their residuals from `delta`'s, wrapped.
fn sampled_residuals<M: MotionModel>(m: &M, start: Pose2, delta: OdomDelta, n: usize, seed: u64) -> [Vec<f64>; 3] {
    let mut p = Particles::with_len(n);
    p.x.fill(start.x);
    p.y.fill(start.y);
    p.theta.fill(start.theta);
    m.predict(&mut p, &delta, 0.1, &mut seeded_rng(seed));
    let mut r = [Vec::with_capacity(n), Vec::with_capacity(n), Vec::with_capacity(n)];
    for i in 0..n {
        let end = Pose2::new(p.x[i], p.y[i], p.theta[i]);
        let (dx, dy) = (end.x - start.x, end.y - start.y);
        let rot1 = wrap_angle(dy.atan2(dx) - start.theta);
        let trans = dx.hypot(dy);
        let rot2 = wrap_angle(end.theta - start.theta - rot1);
        r[0].push(wrap_angle(rot1 - delta.rot1));
        r[1].push(trans - delta.trans);
        r[2].push(wrap_angle(rot2 - delta.rot2));
    }
    r
}

fn mean_var(v: &[f64]) -> (f64, f64) {
    let m = v.iter().sum::<f64>() / v.len() as f64;
    (m, v.iter().map(|a| (a - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64)
}

fn check_moments(name: &str, r: &[Vec<f64>; 3], sd: [f64; 3]) {
    for k in 0..3 {
        let (m, v) = mean_var(&r[k]);
        let n = r[k].len() as f64;
        let var = sd[k] * sd[k];
        assert!(m.abs() < 5.0 * sd[k] / n.sqrt() + 1e-12, "{name} component {k}: mean {m}, sd {}", sd[k]);
        // Variance of the sample variance of a normal: 2 s^4 / (n - 1).
        assert!((v - var).abs() < 5.0 * var * (2.0 / n).sqrt() + 1e-15, "{name} component {k}: var {v} expected {var}");
    }
}

#[test]
fn thesis_motion_moments_match_analytic() {
    let a = [0.02, 0.01, 0.03, 0.015];
    let m = ThesisOdometry::new(a).unwrap();
    let start = Pose2::new(1.0, -2.0, 0.7);
    let d = OdomDelta { rot1: 0.4, trans: 2.0, rot2: -0.25 };
    let sd = [
        (a[0] * 0.4 + a[1] * 2.0f64).sqrt(),
        (a[2] * 2.0 + a[3] * 0.15f64).sqrt(),
        (a[0] * 0.25 + a[1] * 2.0f64).sqrt(),
    ];
    assert_eq!(m.noise_sd(&d), sd);
    check_moments("thesis", &sampled_residuals(&m, start, d, 200_000, 11), sd);
}

#[test]
fn book_motion_moments_match_analytic_forwards_and_backwards() {
    let a = [0.05, 0.01, 0.02, 0.03];
    let m = BookOdometry::new(a).unwrap();
    let start = Pose2::new(0.0, 0.0, -1.2);
    for (name, d, r1n, r2n) in [
        ("forwards", OdomDelta { rot1: 0.3, trans: 1.5, rot2: 0.5 }, 0.3, 0.5),
        // Backwards: rot1 near pi, rot2 near -pi; the noise sees 0.1 and 0.2.
        ("backwards", OdomDelta { rot1: std::f64::consts::PI - 0.1, trans: 1.5, rot2: -std::f64::consts::PI + 0.2 }, 0.1, 0.2),
    ] {
        let sd = [
            (a[0] * r1n * r1n + a[1] * 1.5 * 1.5f64).sqrt(),
            (a[2] * 1.5 * 1.5 + a[3] * (r1n * r1n + r2n * r2n)).sqrt(),
            (a[0] * r2n * r2n + a[1] * 1.5 * 1.5f64).sqrt(),
        ];
        let got = m.noise_sd(&d);
        for k in 0..3 {
            assert!((got[k] - sd[k]).abs() < 1e-12, "{name}: {got:?} vs {sd:?}");
        }
        check_moments(name, &sampled_residuals(&m, start, d, 200_000, 12), sd);
    }
}

/// The position mean also matches the closed form
/// `E[t cos(theta + r1)] = trans cos(theta + rot1) exp(-s1^2 / 2)`.
#[test]
fn motion_position_mean_matches_closed_form() {
    let m = BookOdometry::new([0.2, 0.0, 0.0, 0.0]).unwrap();
    let d = OdomDelta { rot1: 0.6, trans: 1.0, rot2: 0.0 };
    let s1 = m.noise_sd(&d)[0];
    let n = 400_000;
    let mut p = Particles::with_len(n);
    m.predict(&mut p, &d, 0.1, &mut seeded_rng(5));
    let mx = p.x.iter().sum::<f64>() / n as f64;
    let my = p.y.iter().sum::<f64>() / n as f64;
    let k = (-s1 * s1 / 2.0).exp();
    assert!((mx - 0.6f64.cos() * k).abs() < 3e-3, "{mx}");
    assert!((my - 0.6f64.sin() * k).abs() < 3e-3, "{my}");
}

// ---------------------------------------------------------------- measurement

fn model() -> PathLossModel {
    PathLossModel::new(-59.0, 2.0).unwrap()
}

fn exact_obs(beacons: &[Point2], at: Point2) -> Vec<BeaconObs> {
    beacons
        .iter()
        .map(|&b| {
            let r = b.distance(&at);
            BeaconObs { index: 0, beacon: b, dz_m: 0.0, rssi_dbm: model().rssi_at(r), range_m: r, model: model() }
        })
        .collect()
}

proptest! {
    #[test]
    fn exact_observations_peak_at_truth(
        tx in 0.5..9.5f64, ty in 0.5..9.5f64, ox in -3.0..3.0f64, oy in -3.0..3.0f64,
    ) {
        prop_assume!(ox.hypot(oy) > 1e-3);
        let beacons = [Point2::new(0.0, 0.0), Point2::new(10.0, 0.0), Point2::new(5.0, 10.0)];
        let obs = exact_obs(&beacons, Point2::new(tx, ty));
        let rg = RangeGaussian::new(0.3, 0.05).unwrap();
        let rl = RssiLogNormal::new(4.0, 0.05, 60.0).unwrap();
        prop_assert!(rg.log_likelihood(tx, ty, &obs) > rg.log_likelihood(tx + ox, ty + oy, &obs));
        prop_assert!(rl.log_likelihood(tx, ty, &obs) > rl.log_likelihood(tx + ox, ty + oy, &obs));
    }
}

/// Maximum-likelihood position on a 2 cm grid over the room.
fn grid_argmax<M: MeasurementModel>(m: &M, obs: &[BeaconObs]) -> Point2 {
    let mut best = (f64::NEG_INFINITY, Point2::default());
    for i in 0..=500 {
        for j in 0..=500 {
            let (x, y) = (i as f64 * 0.02, j as f64 * 0.02);
            let ll = m.log_likelihood(x, y, obs);
            if ll > best.0 {
                best = (ll, Point2::new(x, y));
            }
        }
    }
    best.1
}

/// One beacon reads 20 dB too weak (a wall): with the outlier term the
/// maximum-likelihood position stays near the truth, the pure Gaussian is
/// pulled away.
#[test]
fn outlier_term_bounds_one_wrong_beacon() {
    let beacons = [Point2::new(0.0, 0.0), Point2::new(10.0, 0.0), Point2::new(0.0, 10.0), Point2::new(10.0, 10.0), Point2::new(5.0, 0.0)];
    let truth = Point2::new(4.0, 6.0);
    let mut obs = exact_obs(&beacons, truth);
    obs[3].rssi_dbm -= 20.0;
    let robust = grid_argmax(&RssiLogNormal::new(3.0, 0.1, 60.0).unwrap(), &obs);
    let pure = grid_argmax(&RssiLogNormal::new(3.0, 0.0, 60.0).unwrap(), &obs);
    assert!(robust.distance(&truth) < 0.1, "robust estimate {robust:?}");
    assert!(pure.distance(&truth) > 1.0, "pure Gaussian estimate {pure:?} was expected to be pulled away");
}

// ---------------------------------------------------------------- filter

const ROOM: (Point2, Point2) = (Point2::new(0.0, 0.0), Point2::new(10.0, 10.0));
const BEACONS: [Point2; 4] = [Point2::new(0.0, 0.0), Point2::new(10.0, 0.0), Point2::new(0.0, 10.0), Point2::new(10.0, 10.0)];

/// The robot drives a circle of radius 3 m around the room's centre, 0.3 m
/// per step; `phase_jump` moves the truth (not the odometry) half a circle
/// at that step, a kidnapping.
fn truth_at(k: usize, phase_jump: Option<usize>) -> Pose2 {
    let mut phi = 0.1 * k as f64;
    if phase_jump.is_some_and(|j| k >= j) {
        phi += std::f64::consts::PI;
    }
    Pose2::new(5.0 + 3.0 * phi.cos(), 5.0 + 3.0 * phi.sin(), wrap_angle(phi + std::f64::consts::FRAC_PI_2))
}

struct Sim {
    rng: SeededRng,
    range_noise: Normal<f64>,
    odom_noise: Normal<f64>,
}

impl Sim {
    fn new(seed: u64) -> Self {
        Sim { rng: seeded_rng(seed), range_noise: Normal::new(0.0, 0.3).unwrap(), odom_noise: Normal::new(0.0, 0.01).unwrap() }
    }
    fn obs(&mut self, at: Pose2) -> Vec<BeaconObs> {
        BEACONS
            .iter()
            .map(|&b| {
                let r = (b.distance(&at.position()) + self.range_noise.sample(&mut self.rng)).max(0.0);
                BeaconObs { index: 0, beacon: b, dz_m: 0.0, rssi_dbm: model().rssi_at(r), range_m: r, model: model() }
            })
            .collect()
    }
    fn odom(&mut self, k: usize) -> OdomDelta {
        let d = OdomDelta::between(truth_at(k - 1, None), truth_at(k, None));
        OdomDelta {
            rot1: d.rot1 + self.odom_noise.sample(&mut self.rng),
            trans: d.trans * (1.0 + self.odom_noise.sample(&mut self.rng)),
            rot2: d.rot2 + self.odom_noise.sample(&mut self.rng),
        }
    }
}

/// Runs the filter for `steps`, returning the position error of the weighted
/// mean after each step and the outcomes.
fn run<M: MeasurementModel>(cfg: PfConfig, meas: &M, steps: usize, jump: Option<usize>, seed: u64) -> (Vec<f64>, Vec<UpdateOutcome>, ParticleFilter) {
    let mut sim = Sim::new(seed);
    let mut rng = seeded_rng(seed ^ 0x5eed);
    let mut pf = ParticleFilter::new(cfg).unwrap();
    pf.init_uniform(ROOM.0, ROOM.1, &mut rng).unwrap();
    let room = UniformBox::new(ROOM.0, ROOM.1).unwrap();
    let motion = ThesisOdometry::new(beaconloc::pf::motion::THESIS_ALPHA).unwrap();
    let mut errors = Vec::new();
    let mut outcomes = Vec::new();
    for k in 1..=steps {
        pf.predict(&motion, &sim.odom(k), 1.0, &mut rng);
        let truth = truth_at(k, jump);
        let obs = sim.obs(truth);
        outcomes.push(pf.update(meas, &obs, &room, &mut rng));
        let e = pf.estimate(EstimateKind::WeightedMean);
        errors.push(e.pose.position().distance(&truth.position()));
    }
    (errors, outcomes, pf)
}

fn cfg(n: usize) -> PfConfig {
    PfConfig { n_particles: n, jitter_xy_m: 0.02, jitter_theta_rad: 0.01, ..PfConfig::default() }
}

#[test]
fn filter_converges_with_ranges() {
    let (err, _, pf) = run(cfg(2000), &RangeGaussian::new(0.3, 0.0).unwrap(), 60, None, 1);
    let tail = &err[40..];
    let mean = tail.iter().sum::<f64>() / tail.len() as f64;
    assert!(mean < 0.3, "mean error over the last 20 steps {mean}: {err:?}");
    // The heading is only observable through motion; it must be learned too.
    let truth = truth_at(60, None);
    let e = pf.estimate(EstimateKind::MeanNearBest { radius_m: 1.0 });
    assert!(wrap_angle(e.pose.theta - truth.theta).abs() < 0.3, "heading {} vs {}", e.pose.theta, truth.theta);
}

#[test]
fn filter_converges_with_rssi() {
    let (err, _, _) = run(cfg(2000), &RssiLogNormal::new(2.0, 0.05, 60.0).unwrap(), 60, None, 2);
    let tail = &err[40..];
    let mean = tail.iter().sum::<f64>() / tail.len() as f64;
    assert!(mean < 0.3, "mean error over the last 20 steps {mean}: {err:?}");
}

#[test]
fn augmented_mcl_recovers_from_kidnapping() {
    let jump = 40;
    let (err, outcomes, _) = run(cfg(2000), &RangeGaussian::new(0.3, 0.0).unwrap(), 100, Some(jump), 3);
    let before = err[30..jump - 1].iter().sum::<f64>() / (jump - 31) as f64;
    assert!(before < 0.3, "not converged before the kidnapping: {before}");
    assert!(err[jump - 1] > 3.0, "the kidnapping should be visible: {}", err[jump - 1]);
    let injected: usize = outcomes[jump - 1..].iter().map(|o| o.injected).sum();
    assert!(injected > 0, "no particles injected after the kidnapping");
    let after = err[80..].iter().sum::<f64>() / 20.0;
    assert!(after < 0.3, "not re-converged after the kidnapping: {after}: {:?}", &err[jump - 1..]);
}

#[test]
fn without_augmentation_nothing_is_injected() {
    let c = PfConfig { alpha_slow: 0.0, alpha_fast: 0.0, ..cfg(500) };
    let (_, outcomes, _) = run(c, &RangeGaussian::new(0.3, 0.0).unwrap(), 60, Some(30), 4);
    assert!(outcomes.iter().all(|o| o.injected == 0));
}

#[test]
fn same_seed_same_particles() {
    let m = RssiLogNormal::new(3.0, 0.05, 60.0).unwrap();
    let (_, _, a) = run(cfg(300), &m, 15, None, 77);
    let (_, _, b) = run(cfg(300), &m, 15, None, 77);
    let (_, _, c) = run(cfg(300), &m, 15, None, 78);
    assert_eq!(a.particles(), b.particles());
    assert_ne!(a.particles(), c.particles());
}

#[test]
fn resample_threshold_is_honoured() {
    let obs = exact_obs(&BEACONS, Point2::new(3.0, 3.0));
    let m = RangeGaussian::new(0.5, 0.0).unwrap();
    let room = UniformBox::new(ROOM.0, ROOM.1).unwrap();
    for (frac, expect) in [(0.0, false), (1.0, true)] {
        let c = PfConfig { resample_neff_frac: frac, alpha_slow: 0.0, alpha_fast: 0.0, ..cfg(200) };
        let mut pf = ParticleFilter::new(c).unwrap();
        let mut rng = seeded_rng(6);
        pf.init_uniform(ROOM.0, ROOM.1, &mut rng).unwrap();
        let o = pf.update(&m, &obs, &room, &mut rng);
        assert_eq!(o.resampled, expect, "frac {frac}");
        assert!(o.n_eff < 200.0 && o.n_eff >= 1.0);
        assert!(o.mean_likelihood > 0.0 && (o.mean_likelihood.ln() - o.log_mean_likelihood).abs() < 1e-9);
        assert_eq!(pf.particles().len(), 200);
        let w = pf.particles().normalized_weights();
        assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-9);
    }
}

/// A likelihood that is NaN or -inf everywhere.
struct Broken(f64);
impl MeasurementModel for Broken {
    fn log_likelihood(&self, _: f64, _: f64, _: &[BeaconObs]) -> f64 {
        self.0
    }
}

#[test]
fn nan_or_underflowing_likelihood_is_recovered() {
    let room = UniformBox::new(ROOM.0, ROOM.1).unwrap();
    for v in [f64::NAN, f64::NEG_INFINITY] {
        let mut pf = ParticleFilter::new(cfg(100)).unwrap();
        let mut rng = seeded_rng(8);
        pf.init_uniform(ROOM.0, ROOM.1, &mut rng).unwrap();
        let before = pf.particles().clone();
        let o = pf.update(&Broken(v), &[], &room, &mut rng);
        assert!(o.recovered && !o.resampled, "{o:?}");
        assert_eq!(pf.particles().x, before.x);
        assert!(pf.particles().log_w.iter().all(|w| (w + 100f64.ln()).abs() < 1e-12));
        let e = pf.estimate(EstimateKind::WeightedMean);
        assert!(e.pose.x.is_finite() && e.pose.y.is_finite() && e.pose.theta.is_finite());
        // The filter keeps working afterwards.
        let o = pf.update(&RangeGaussian::new(0.3, 0.0).unwrap(), &exact_obs(&BEACONS, Point2::new(2.0, 2.0)), &room, &mut rng);
        assert!(!o.recovered);
    }
}

#[test]
fn config_validation() {
    assert!(PfConfig::default().validate().is_ok());
    let bad = [
        PfConfig { n_particles: 0, ..PfConfig::default() },
        PfConfig { resample_neff_frac: 1.5, ..PfConfig::default() },
        PfConfig { resample_neff_frac: f64::NAN, ..PfConfig::default() },
        PfConfig { alpha_slow: 0.2, alpha_fast: 0.1, ..PfConfig::default() },
        PfConfig { alpha_fast: 1.5, ..PfConfig::default() },
        PfConfig { jitter_xy_m: -0.1, ..PfConfig::default() },
    ];
    for c in bad {
        assert!(ParticleFilter::new(c).is_err(), "{c:?}");
    }
    assert!(PfConfig { alpha_slow: 0.0, alpha_fast: 0.0, ..PfConfig::default() }.validate().is_ok());
    let mut pf = ParticleFilter::new(PfConfig::default()).unwrap();
    let mut rng = seeded_rng(1);
    assert!(pf.init_uniform(Point2::new(1.0, 0.0), Point2::new(0.0, 1.0), &mut rng).is_err());
    assert!(pf.init_gaussian(Pose2::new(f64::NAN, 0.0, 0.0), 1.0, 0.1, &mut rng).is_err());
    assert!(pf.init_gaussian(Pose2::new(0.0, 0.0, 0.0), -1.0, 0.1, &mut rng).is_err());
}

#[test]
fn init_gaussian_spreads_as_asked() {
    let mut pf = ParticleFilter::new(PfConfig { n_particles: 50_000, ..PfConfig::default() }).unwrap();
    pf.init_gaussian(Pose2::new(2.0, -1.0, 3.0), 0.5, 0.2, &mut seeded_rng(3)).unwrap();
    let e = pf.estimate(EstimateKind::WeightedMean);
    assert!((e.pose.x - 2.0).abs() < 0.02 && (e.pose.y + 1.0).abs() < 0.02);
    assert!(wrap_angle(e.pose.theta - 3.0).abs() < 0.01);
    assert!((e.covariance.xx - 0.25).abs() < 0.01 && (e.covariance.yy - 0.25).abs() < 0.01);
    assert!((e.var_theta - 0.04).abs() < 0.003);
}

// ---------------------------------------------------------------- gate

#[test]
fn update_gate_thresholds() {
    let g = UpdateGate::new(0.2, 0.5, 5.0).unwrap();
    let last = Pose2::new(1.0, 1.0, 3.0);
    assert!(!g.should_update(last, last, 0.0));
    assert!(!g.should_update(last, Pose2::new(1.19, 1.0, 3.0), 1.0));
    assert!(g.should_update(last, Pose2::new(1.0, 1.21, 3.0), 1.0));
    assert!(!g.should_update(last, Pose2::new(1.1, 1.1, 3.4), 1.0));
    // 3.0 -> -2.7 is a 0.58 rad turn through pi, not 5.7 rad.
    assert!(g.should_update(last, Pose2::new(1.0, 1.0, -2.7), 1.0));
    assert!(!g.should_update(last, Pose2::new(1.0, 1.0, -2.9), 1.0));
    assert!(g.should_update(last, last, 5.0));
    assert!(!g.should_update(last, last, 4.99));
    assert!(!g.should_update(last, Pose2::new(f64::NAN, 1.0, 3.0), 10.0));
    let never_on_time = UpdateGate::new(0.2, 0.5, f64::INFINITY).unwrap();
    assert!(!never_on_time.should_update(last, last, 1e9));
    assert!(UpdateGate::new(-0.1, 0.5, 1.0).is_err());
    assert!(UpdateGate::new(0.1, f64::NAN, 1.0).is_err());
    assert!(UpdateGate::new(0.1, 0.5, 0.0).is_err());
}
