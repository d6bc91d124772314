//! Motion models: how particles move between two updates.
//!
//! Odometry models follow the thesis (eq. 3.15-3.21) and Probabilistic
//! Robotics table 5.6 (`sample_motion_model_odometry`, p. 136), as nav2_amcl's
//! `DifferentialMotionModel` implements it; [`RandomWalk`] is for tags that
//! have no odometry.

use super::fastmath;
use super::Particles;
use crate::error::{finite, non_negative, Result};
use crate::{wrap_angle, Pose2};
use rand_distr::{Distribution, StandardNormal};

/// Below this translation, m, the heading of the motion is noise, so `rot1`
/// is set to 0 and the whole turn goes into `rot2` (nav2_amcl uses 0.01 m).
pub const MIN_TRANS_FOR_ROT1_M: f64 = 0.01;

/// The thesis's odometry noise `alpha1..alpha4` for [`ThesisOdometry`]
/// (thesis eq. 3.18-3.21, the values of its experiments): the default of the
/// CLI, the ROS node and the simulator's odometry.
pub const THESIS_ALPHA: [f64; 4] = [0.01, 0.005, 0.01, 0.005];

/// nav2_amcl's default odometry noise (`alpha1..alpha4` = 0.2) for
/// [`BookOdometry`].
pub const BOOK_ALPHA: [f64; 4] = [0.2; 4];

/// An odometry increment decomposed as rotate, translate, rotate.
///
/// Reference: thesis eq. 3.15-3.17; Probabilistic Robotics p. 134-136.
///
/// ```
/// use beaconloc::pf::OdomDelta;
/// use beaconloc::Pose2;
/// let d = OdomDelta::between(Pose2::new(0.0, 0.0, 0.0), Pose2::new(1.0, 1.0, 0.0));
/// assert!((d.rot1 - std::f64::consts::FRAC_PI_4).abs() < 1e-12);
/// assert!((d.trans - 2f64.sqrt()).abs() < 1e-12);
/// assert!((d.rot2 + std::f64::consts::FRAC_PI_4).abs() < 1e-12);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct OdomDelta {
    /// First rotation, rad, in [-pi, pi).
    pub rot1: f64,
    /// Translation, m, `>= 0`.
    pub trans: f64,
    /// Second rotation, rad, in [-pi, pi).
    pub rot2: f64,
}

impl OdomDelta {
    /// The increment that takes `prev` to `cur` (both in the odometry frame).
    ///
    /// Requires finite poses; non-finite input gives non-finite fields, which
    /// every [`MotionModel`] here treats as "no motion".
    ///
    /// `rot1 = atan2(y' - y, x' - x) - theta` (0 when the translation is below
    /// [`MIN_TRANS_FOR_ROT1_M`]), `trans = |p' - p|`,
    /// `rot2 = theta' - theta - rot1`, angles wrapped. Driving backwards gives
    /// `rot1` near +-pi; like nav2_amcl the noise models then use the
    /// distance of `rot1` from the nearest of 0 and pi, so backwards motion
    /// is not treated as two half-turns.
    ///
    /// Reference: thesis eq. 3.15-3.17; nav2_amcl `DifferentialMotionModel`.
    pub fn between(prev: Pose2, cur: Pose2) -> Self {
        let dx = cur.x - prev.x;
        let dy = cur.y - prev.y;
        let trans = dx.hypot(dy);
        let rot1 = if trans < MIN_TRANS_FOR_ROT1_M { 0.0 } else { wrap_angle(dy.atan2(dx) - prev.theta) };
        let rot2 = wrap_angle(cur.theta - prev.theta - rot1);
        OdomDelta { rot1, trans, rot2 }
    }

    /// True when all three fields are finite.
    pub fn is_finite(&self) -> bool {
        self.rot1.is_finite() && self.trans.is_finite() && self.rot2.is_finite()
    }

    /// `pose` moved by this increment without noise (thesis eq. 3.21).
    pub fn apply(&self, pose: Pose2) -> Pose2 {
        let a = pose.theta + self.rot1;
        Pose2::new(
            pose.x + self.trans * a.cos(),
            pose.y + self.trans * a.sin(),
            wrap_angle(a + self.rot2),
        )
    }
}

/// Magnitude of a rotation for the noise model, treating a turn by pi (driving
/// backwards) like no turn: `min(|a|, pi - |a|)` for `a` in [-pi, pi]
/// (nav2_amcl `delta_rot1_noise`).
pub fn rotation_noise_magnitude(a: f64) -> f64 {
    let a = wrap_angle(a).abs();
    a.min(std::f64::consts::PI - a)
}

/// A motion model: moves every particle by one noisy sample.
///
/// Requires `p`'s arrays to have the same length. Must be deterministic given
/// the RNG stream.
///
/// Reference: Probabilistic Robotics chapter 5.
pub trait MotionModel {
    /// Moves every particle of `p` by a sample of the motion `delta` that
    /// took `dt_s` seconds.
    fn predict<R: rand::Rng + ?Sized>(&self, p: &mut Particles, delta: &OdomDelta, dt_s: f64, rng: &mut R);
}

/// A motion model chosen at run time (from settings, a flag or a
/// parameter file): dispatches to the model it holds, once per prediction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AnyMotion {
    /// [`ThesisOdometry`].
    Thesis(ThesisOdometry),
    /// [`BookOdometry`].
    Book(BookOdometry),
    /// [`RandomWalk`].
    Walk(RandomWalk),
}

impl MotionModel for AnyMotion {
    fn predict<R: rand::Rng + ?Sized>(&self, p: &mut Particles, delta: &OdomDelta, dt_s: f64, rng: &mut R) {
        match self {
            AnyMotion::Thesis(m) => m.predict(p, delta, dt_s, rng),
            AnyMotion::Book(m) => m.predict(p, delta, dt_s, rng),
            AnyMotion::Walk(m) => m.predict(p, delta, dt_s, rng),
        }
    }
}

/// Particles per block in [`sample_odometry`]: the block's noise fits in L1.
const NOISE_BLOCK: usize = 256;

/// Applies `delta` to every particle with independent zero-mean Gaussian noise
/// of standard deviations `sd = [rot1, trans, rot2]` (thesis eq. 3.18-3.21).
///
/// Two passes per block: draw the noise (serial, the generator's state is a
/// dependency chain), then move the particles (branch-free, vectorized).
fn sample_odometry<R: rand::Rng + ?Sized>(p: &mut Particles, delta: &OdomDelta, sd: [f64; 3], rng: &mut R) {
    let n = p.len();
    let mut noise = [[0.0f64; NOISE_BLOCK]; 3];
    let blocks = p.x[..n].chunks_mut(NOISE_BLOCK).zip(p.y[..n].chunks_mut(NOISE_BLOCK)).zip(p.theta[..n].chunks_mut(NOISE_BLOCK));
    for ((xs, ys), ts) in blocks {
        let m = xs.len();
        let [n1, n2, n3] = &mut noise;
        for ((a, b), c) in n1[..m].iter_mut().zip(&mut n2[..m]).zip(&mut n3[..m]) {
            *a = StandardNormal.sample(rng);
            *b = StandardNormal.sample(rng);
            *c = StandardNormal.sample(rng);
        }
        apply_odometry(xs, ys, ts, &n1[..m], &n2[..m], &n3[..m], delta, sd);
    }
}

fastmath::multiversion! {
    /// The branch-free half of [`sample_odometry`]: moves one block by the
    /// drawn standard-normal noise `e1..e3` scaled by `sd`.
    #[allow(clippy::too_many_arguments)]
    fn apply_odometry(
        xs: &mut [f64],
        ys: &mut [f64],
        ts: &mut [f64],
        e1: &[f64],
        e2: &[f64],
        e3: &[f64],
        delta: &OdomDelta,
        sd: [f64; 3],
    ) {
        let it = xs.iter_mut().zip(ys.iter_mut()).zip(ts.iter_mut()).zip(e1.iter().zip(e2).zip(e3));
        for (((x, y), t), ((&n1, &n2), &n3)) in it {
            let r1 = delta.rot1 - sd[0] * n1;
            let tr = delta.trans - sd[1] * n2;
            let r2 = delta.rot2 - sd[2] * n3;
            let a = *t + r1;
            let (s, c) = fastmath::sin_cos(a);
            *x += tr * c;
            *y += tr * s;
            *t = fastmath::wrap_pi(a + r2);
        }
    }
}

fn validate_alpha(alpha: [f64; 4]) -> Result<[f64; 4]> {
    const NAMES: [&str; 4] = ["alpha1", "alpha2", "alpha3", "alpha4"];
    for (name, a) in NAMES.iter().zip(alpha) {
        non_negative(name, a)?;
    }
    Ok(alpha)
}

/// The thesis's odometry motion model: noise variances grow linearly with the
/// motion, `a1|rot1| + a2|trans|`, `a3|trans| + a4|rot1 + rot2|`,
/// `a1|rot2| + a2|trans|` (rotations measured with
/// [`rotation_noise_magnitude`], so backwards driving is not a half-turn).
///
/// Requires finite `alpha >= 0` (units: rad^2/rad, rad^2/m, m^2/m, m^2/rad).
///
/// Reference: thesis eq. 3.18-3.21 (its 3.21 prints `theta + rot1 rot2`, a
/// typo for the sum).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThesisOdometry {
    /// `[a1, a2, a3, a4]`.
    pub alpha: [f64; 4],
}

impl ThesisOdometry {
    /// A validated model.
    pub fn new(alpha: [f64; 4]) -> Result<Self> {
        Ok(Self { alpha: validate_alpha(alpha)? })
    }

    /// Standard deviations of the noise on `[rot1, trans, rot2]` for `delta`.
    pub fn noise_sd(&self, delta: &OdomDelta) -> [f64; 3] {
        let [a1, a2, a3, a4] = self.alpha;
        let r1 = rotation_noise_magnitude(delta.rot1);
        let r2 = rotation_noise_magnitude(delta.rot2);
        let t = delta.trans.abs();
        let turn = wrap_angle(delta.rot1 + delta.rot2).abs();
        [(a1 * r1 + a2 * t).sqrt(), (a3 * t + a4 * turn).sqrt(), (a1 * r2 + a2 * t).sqrt()]
    }
}

impl MotionModel for ThesisOdometry {
    /// Non-finite `delta` leaves the particles unchanged; `dt_s` is unused.
    fn predict<R: rand::Rng + ?Sized>(&self, p: &mut Particles, delta: &OdomDelta, _dt_s: f64, rng: &mut R) {
        if delta.is_finite() {
            sample_odometry(p, delta, self.noise_sd(delta), rng);
        }
    }
}

/// The book's odometry motion model: noise variances grow with the square of
/// the motion, `a1 rot1^2 + a2 trans^2`, `a3 trans^2 + a4 (rot1^2 + rot2^2)`,
/// `a1 rot2^2 + a2 trans^2` (rotations measured with
/// [`rotation_noise_magnitude`]).
///
/// Requires finite `alpha >= 0` (dimensionless, rad^2/m^2, m^2/rad^2).
///
/// Reference: Probabilistic Robotics table 5.6, p. 136; nav2_amcl
/// `DifferentialMotionModel` (its `alpha1..alpha4`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BookOdometry {
    /// `[a1, a2, a3, a4]`.
    pub alpha: [f64; 4],
}

impl BookOdometry {
    /// A validated model.
    pub fn new(alpha: [f64; 4]) -> Result<Self> {
        Ok(Self { alpha: validate_alpha(alpha)? })
    }

    /// Standard deviations of the noise on `[rot1, trans, rot2]` for `delta`.
    pub fn noise_sd(&self, delta: &OdomDelta) -> [f64; 3] {
        let [a1, a2, a3, a4] = self.alpha;
        let r1 = rotation_noise_magnitude(delta.rot1);
        let r2 = rotation_noise_magnitude(delta.rot2);
        let t = delta.trans;
        [
            (a1 * r1 * r1 + a2 * t * t).sqrt(),
            (a3 * t * t + a4 * (r1 * r1 + r2 * r2)).sqrt(),
            (a1 * r2 * r2 + a2 * t * t).sqrt(),
        ]
    }
}

impl MotionModel for BookOdometry {
    /// Non-finite `delta` leaves the particles unchanged; `dt_s` is unused.
    fn predict<R: rand::Rng + ?Sized>(&self, p: &mut Particles, delta: &OdomDelta, _dt_s: f64, rng: &mut R) {
        if delta.is_finite() {
            sample_odometry(p, delta, self.noise_sd(delta), rng);
        }
    }
}

/// Brownian motion for a tag without odometry: each coordinate gets
/// independent Gaussian noise with variance growing linearly in time,
/// `sigma^2 dt`.
///
/// Requires finite sigmas `>= 0`.
///
/// Reference: the constant-position (Wiener process) model, e.g.
/// Probabilistic Robotics section 3.2 with no control input.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RandomWalk {
    /// Position diffusion, m / sqrt(s).
    pub sigma_xy_m_per_sqrt_s: f64,
    /// Heading diffusion, rad / sqrt(s).
    pub sigma_theta_rad_per_sqrt_s: f64,
}

impl RandomWalk {
    /// A validated model.
    pub fn new(sigma_xy_m_per_sqrt_s: f64, sigma_theta_rad_per_sqrt_s: f64) -> Result<Self> {
        non_negative("sigma_xy_m_per_sqrt_s", sigma_xy_m_per_sqrt_s)?;
        non_negative("sigma_theta_rad_per_sqrt_s", sigma_theta_rad_per_sqrt_s)?;
        Ok(Self { sigma_xy_m_per_sqrt_s, sigma_theta_rad_per_sqrt_s })
    }
}

impl MotionModel for RandomWalk {
    /// Ignores `delta`. A `dt_s` that is not finite and `> 0` leaves the
    /// particles unchanged.
    fn predict<R: rand::Rng + ?Sized>(&self, p: &mut Particles, _delta: &OdomDelta, dt_s: f64, rng: &mut R) {
        if finite("dt_s", dt_s).is_err() || dt_s <= 0.0 {
            return;
        }
        let sxy = self.sigma_xy_m_per_sqrt_s * dt_s.sqrt();
        let st = self.sigma_theta_rad_per_sqrt_s * dt_s.sqrt();
        let n = p.len();
        let (xs, ys, ts) = (&mut p.x[..n], &mut p.y[..n], &mut p.theta[..n]);
        for ((x, y), t) in xs.iter_mut().zip(ys.iter_mut()).zip(ts.iter_mut()) {
            let n1: f64 = StandardNormal.sample(rng);
            let n2: f64 = StandardNormal.sample(rng);
            *x += sxy * n1;
            *y += sxy * n2;
            if st > 0.0 {
                let n3: f64 = StandardNormal.sample(rng);
                *t = fastmath::wrap_pi(*t + st * n3);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::seeded_rng;
    use std::f64::consts::PI;

    fn one(pose: Pose2, n: usize) -> Particles {
        let mut p = Particles::with_len(n);
        p.x.fill(pose.x);
        p.y.fill(pose.y);
        p.theta.fill(pose.theta);
        p
    }

    #[test]
    fn between_small_translation_has_no_rot1() {
        let d = OdomDelta::between(Pose2::new(1.0, 1.0, 0.3), Pose2::new(1.001, 1.0, 0.8));
        assert_eq!(d.rot1, 0.0);
        assert!((d.rot2 - 0.5).abs() < 1e-12);
    }

    #[test]
    fn backwards_rotation_noise_is_small() {
        let d = OdomDelta::between(Pose2::new(0.0, 0.0, 0.0), Pose2::new(-1.0, 0.0, 0.0));
        assert!((d.rot1.abs() - PI).abs() < 1e-12);
        assert!(rotation_noise_magnitude(d.rot1) < 1e-12);
        assert!(rotation_noise_magnitude(d.rot2) < 1e-12);
        let sd = BookOdometry::new([0.1, 0.0, 0.1, 0.1]).unwrap().noise_sd(&d);
        assert!(sd[0] < 1e-6 && (sd[1] - 0.1f64.sqrt()).abs() < 1e-6);
    }

    #[test]
    fn constructors_validate() {
        assert!(ThesisOdometry::new([0.1, -0.1, 0.0, 0.0]).is_err());
        assert!(BookOdometry::new([f64::NAN, 0.0, 0.0, 0.0]).is_err());
        assert!(RandomWalk::new(-1.0, 0.0).is_err());
        assert!(RandomWalk::new(0.1, f64::INFINITY).is_err());
        assert!(RandomWalk::new(0.1, 0.0).is_ok());
    }

    #[test]
    fn non_finite_input_leaves_particles() {
        let mut p = one(Pose2::new(1.0, 2.0, 0.5), 4);
        let before = p.clone();
        let mut rng = seeded_rng(1);
        let bad = OdomDelta { rot1: f64::NAN, trans: 1.0, rot2: 0.0 };
        BookOdometry::new([0.1; 4]).unwrap().predict(&mut p, &bad, 1.0, &mut rng);
        ThesisOdometry::new([0.1; 4]).unwrap().predict(&mut p, &bad, 1.0, &mut rng);
        RandomWalk::new(0.1, 0.1).unwrap().predict(&mut p, &bad, f64::NAN, &mut rng);
        RandomWalk::new(0.1, 0.1).unwrap().predict(&mut p, &bad, -1.0, &mut rng);
        assert_eq!(p, before);
    }

    /// The blocked, dispatched (possibly AVX2) odometry sampler is
    /// bit-identical to drawing and moving one particle at a time.
    #[test]
    fn odometry_sampler_is_bit_identical_to_scalar_reference() {
        let n = 3 * NOISE_BLOCK + 17;
        let mut p = Particles::with_len(n);
        for i in 0..n {
            p.x[i] = i as f64 * 0.01;
            p.y[i] = -(i as f64) * 0.02;
            p.theta[i] = wrap_angle(i as f64 * 0.1);
        }
        let d = OdomDelta { rot1: 0.2, trans: 0.7, rot2: -0.4 };
        let m = BookOdometry::new([0.1, 0.02, 0.05, 0.01]).unwrap();
        let sd = m.noise_sd(&d);
        let mut q = p.clone();
        m.predict(&mut q, &d, 1.0, &mut seeded_rng(21));
        let mut rng = seeded_rng(21);
        for i in 0..n {
            let e: [f64; 3] = [StandardNormal.sample(&mut rng), StandardNormal.sample(&mut rng), StandardNormal.sample(&mut rng)];
            let a = p.theta[i] + (d.rot1 - sd[0] * e[0]);
            let tr = d.trans - sd[1] * e[1];
            let (s, c) = fastmath::sin_cos(a);
            assert_eq!(q.x[i].to_bits(), (p.x[i] + tr * c).to_bits(), "x {i}");
            assert_eq!(q.y[i].to_bits(), (p.y[i] + tr * s).to_bits(), "y {i}");
            assert_eq!(q.theta[i].to_bits(), fastmath::wrap_pi(a + (d.rot2 - sd[2] * e[2])).to_bits(), "theta {i}");
        }
    }

    #[test]
    fn random_walk_variance_grows_with_dt() {
        let n = 100_000;
        let mut p = one(Pose2::new(0.0, 0.0, 0.0), n);
        let mut rng = seeded_rng(5);
        RandomWalk::new(0.2, 0.1).unwrap().predict(&mut p, &OdomDelta::default(), 4.0, &mut rng);
        let var = |v: &[f64]| v.iter().map(|a| a * a).sum::<f64>() / n as f64;
        // sigma^2 dt = 0.04 * 4 = 0.16; theta: 0.01 * 4 = 0.04. Std error ~0.5%.
        assert!((var(&p.x) - 0.16).abs() < 0.16 * 0.03, "{}", var(&p.x));
        assert!((var(&p.y) - 0.16).abs() < 0.16 * 0.03);
        assert!((var(&p.theta) - 0.04).abs() < 0.04 * 0.03);
    }
}
