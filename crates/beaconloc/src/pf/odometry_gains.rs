//! Odometry that calibrates itself: the systematic scale errors of wheel
//! odometry estimated online from the localizer's own confident poses.
//!
//! A differential-drive robot whose wheel radius is assumed `e_r` too
//! large reports every translation `1 + e_r` times too long; a track width
//! assumed `e_b` too large reports rotations `(1 + e_r) / (1 + e_b)` times
//! the truth (Borenstein and Feng 1996, the `E_d`/`E_b` errors). While the
//! localizer is confident, the calibrator ([`OdometryCalibrator`]) cuts
//! the drive into windows and regresses what the odometry reported on what
//! the localizer saw happen: the turn (summed heading change) of windows
//! that turn at least [`OdometryCalibration::min_turn_rad`], and the chord
//! (start-to-end distance) of windows that drive at least
//! [`OdometryCalibration::min_chord_m`] nearly straight (a chord does not
//! depend on the turn scale when there is no turn). The scales are the
//! least-squares slopes of reported on seen, shrunk towards 1 by a prior
//! worth [`OdometryCalibration::prior_windows`] windows. The filter then
//! predicts with the reported motion divided by them.
//!
//! Why this regression and not the obvious filters, both built first and
//! measured on the simulator's kidnap-twins drives (the notes of issue 13
//! give the numbers): per-particle gains (the augmented-state particle filter)
//! collapse within metres onto wrong values (the static-parameter
//! degeneracy of Liu and West 2001); an extended Kalman filter on pose and
//! gains regresses the other way, seen on reported, and with odometry
//! noise comparable to the motion of one step (the thesis's alphas) that
//! slope is diluted towards 1 (regression dilution): it found a 15 % track
//! error as 1-2 % even from perfect poses. Regressing reported on seen
//! puts the noise where least squares expects it; the seen side's error
//! (a laser pose's few centimetres over a metre-long window) dilutes by a
//! fraction of a percent.
//!
//! What it needs: poses whose error is small against a window, i.e. a
//! laser localizer: the fused filter ([`crate::amcl::FusedConfig`]'s
//! `odometry_calibration`). From BLE poses alone (decimetres, and biased
//! inwards near walls by a radio map's smoothing) the scales came out
//! several percent off on the simulator, so the BLE particle filter does
//! not calibrate.
//!
//! Written here rather than taken from a crate: a few running sums, part
//! of the filters.
//!
//! Reference: Borenstein and Feng, "Measurement and correction of
//! systematic odometry errors in mobile robots", IEEE T-RA 12(6), 1996;
//! Roy and Thrun, "Online self-calibration for mobile robots", ICRA 1999.

use crate::error::{non_negative, positive, Result};
use crate::pf::OdomDelta;
use crate::{wrap_angle, Pose2};

/// How the odometry calibrates itself.
///
/// Requires every field finite, `prior_windows >= 0`, the others `> 0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OdometryCalibration {
    /// A window's chord counts once it reaches this, m.
    pub min_chord_m: f64,
    /// ... if it turned less than this on the way, rad.
    pub max_chord_turn_rad: f64,
    /// A window's turn counts once it reaches this, rad.
    pub min_turn_rad: f64,
    /// A window longer than this is dropped, s (the poses wandered).
    pub max_window_s: f64,
    /// Poses count only with a position std at most this, m.
    pub max_pose_sd_m: f64,
    /// ... and a heading std at most this, rad.
    pub max_pose_sd_rad: f64,
    /// The prior (scale 1) weighs as much as this many windows of the
    /// minimum size.
    pub prior_windows: f64,
}

impl Default for OdometryCalibration {
    /// 1 m chords within 0.15 rad, 0.5 rad turns, 60 s windows, poses
    /// within 0.2 m and 0.1 rad (AMCL's cloud), a prior worth 2 windows.
    /// Chosen on the kidnap-twins drives of seeds 501-512 with the fused
    /// filter; `beaconloc experiment radiomap` checks it on others.
    fn default() -> Self {
        OdometryCalibration {
            min_chord_m: 1.0,
            max_chord_turn_rad: 0.15,
            min_turn_rad: 0.5,
            max_window_s: 60.0,
            max_pose_sd_m: 0.2,
            max_pose_sd_rad: 0.1,
            prior_windows: 2.0,
        }
    }
}

/// A pose step longer than `JUMP_FACTOR` times the odometry's plus
/// [`JUMP_M`], or a turn larger than `JUMP_FACTOR` times its plus
/// [`JUMP_RAD`], is a jump of the localizer, not motion.
pub const JUMP_FACTOR: f64 = 2.0;
/// See [`JUMP_FACTOR`], m.
pub const JUMP_M: f64 = 0.3;
/// See [`JUMP_FACTOR`], rad.
pub const JUMP_RAD: f64 = 0.3;

/// Scales outside this range are clamped, and a window whose ratio falls
/// outside it is dropped: no real odometry is off by more than a factor
/// of two.
pub const SCALE_RANGE: (f64, f64) = (0.5, 2.0);

impl OdometryCalibration {
    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        positive("min_chord_m", self.min_chord_m)?;
        positive("max_chord_turn_rad", self.max_chord_turn_rad)?;
        positive("min_turn_rad", self.min_turn_rad)?;
        positive("max_window_s", self.max_window_s)?;
        positive("max_pose_sd_m", self.max_pose_sd_m)?;
        positive("max_pose_sd_rad", self.max_pose_sd_rad)?;
        non_negative("prior_windows", self.prior_windows)?;
        Ok(())
    }
}

/// A window being measured: where it started and what happened since.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Window {
    t0: f64,
    seen0: Pose2,
    odom0: Pose2,
    last_seen: Pose2,
    last_odom: Pose2,
    turn_seen: f64,
    turn_odom: f64,
    /// Reached its size: measured at the next pose.
    full: bool,
}

/// Least-squares sums of reported (`y`) on seen (`x`) through the origin.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Fit {
    sxx: f64,
    sxy: f64,
    syy: f64,
    n: usize,
}

impl Fit {
    fn push(&mut self, x: f64, y: f64) {
        if (x * x + y * y).is_finite() {
            self.sxx += x * x;
            self.sxy += x * y;
            self.syy += y * y;
            self.n += 1;
        }
    }

    /// Slope and its std, with a prior slope of 1 worth `prior_xx` of
    /// `sxx`; the std from the windows' residuals (at least 1e-4).
    fn slope(&self, prior_xx: f64) -> (f64, f64) {
        let (sxx, sxy) = (self.sxx + prior_xx, self.sxy + prior_xx);
        if sxx <= 0.0 {
            return (1.0, f64::INFINITY);
        }
        let b = (sxy / sxx).clamp(SCALE_RANGE.0, SCALE_RANGE.1);
        let rss = (self.syy - 2.0 * b * self.sxy + b * b * self.sxx).max(0.0);
        // Until there are two windows, a 10 % spread per unit window.
        let var = if self.n > 1 { rss / (self.n - 1) as f64 } else { 1e-2 };
        (b, (var / sxx).sqrt().max(1e-4))
    }
}

/// The online odometry calibrator: see the module docs.
#[derive(Debug, Clone, PartialEq)]
pub struct OdometryCalibrator {
    cfg: OdometryCalibration,
    window: Option<Window>,
    chords: Fit,
    turns: Fit,
    driven_m: f64,
}

impl OdometryCalibrator {
    /// Scales at 1, nothing seen yet. Errors: an invalid `cfg`.
    pub fn new(cfg: OdometryCalibration) -> Result<Self> {
        cfg.validate()?;
        Ok(OdometryCalibrator { cfg, window: None, chords: Fit::default(), turns: Fit::default(), driven_m: 0.0 })
    }

    /// Feeds the localizer's pose `seen` at time `t_s` (position std
    /// `sd_m`, heading std `sd_rad`) with the odometry's cumulative pose
    /// `odom` at that time. A pose that is not confident enough, not
    /// finite or older than the last ends the current window without
    /// counting it.
    pub fn observe(&mut self, t_s: f64, seen: Pose2, sd_m: f64, sd_rad: f64, odom: Pose2) {
        let finite = [t_s, seen.x, seen.y, seen.theta, sd_m, sd_rad, odom.x, odom.y, odom.theta].iter().all(|v| v.is_finite());
        let confident = finite && sd_m <= self.cfg.max_pose_sd_m && sd_rad <= self.cfg.max_pose_sd_rad;
        let Some(mut w) = self.window.filter(|w| confident && t_s >= w.t0 && t_s - w.t0 <= self.cfg.max_window_s) else {
            self.window = confident.then(|| Window::at(t_s, seen, odom));
            return;
        };
        let step = OdomDelta::between(w.last_odom, odom);
        // A pose that jumped where the odometry did not (a recovery, an
        // injection winning, a cluster switch) is not motion: drop the
        // window and start a new one here.
        let seen_step = (seen.x - w.last_seen.x).hypot(seen.y - w.last_seen.y);
        let seen_turn = wrap_angle(seen.theta - w.last_seen.theta).abs();
        let odom_turn = wrap_angle(odom.theta - w.last_odom.theta).abs();
        if seen_step > JUMP_FACTOR * step.trans.abs() + JUMP_M || seen_turn > JUMP_FACTOR * odom_turn + JUMP_RAD {
            self.window = Some(Window::at(t_s, seen, odom));
            return;
        }
        self.driven_m += step.trans.abs();
        w.turn_seen += wrap_angle(seen.theta - w.last_seen.theta);
        w.turn_odom += wrap_angle(odom.theta - w.last_odom.theta);
        w.last_seen = seen;
        w.last_odom = odom;
        let chord_seen = (seen.x - w.seen0.x).hypot(seen.y - w.seen0.y);
        let chord_odom = (odom.x - w.odom0.x).hypot(odom.y - w.odom0.y);
        // A window that reached its size at the last pose is measured at
        // this one: measured where it was decided, its end would be the
        // first pose whose noise carried it over the line, and the chords
        // and turns seen would come out long.
        if w.full {
            let plausible = |seen: f64, reported: f64| {
                let r = reported / seen;
                r.is_finite() && r >= SCALE_RANGE.0 && r <= SCALE_RANGE.1
            };
            let turned = w.turn_seen.abs() >= self.cfg.min_turn_rad;
            let long = chord_seen >= self.cfg.min_chord_m;
            if (turned && !plausible(w.turn_seen, w.turn_odom)) || (long && !plausible(chord_seen, chord_odom)) {
                self.window = Some(Window::at(t_s, seen, odom));
                return;
            }
            if turned {
                self.turns.push(w.turn_seen, w.turn_odom);
            }
            if long && w.turn_seen.abs() <= self.cfg.max_chord_turn_rad && w.turn_odom.abs() <= self.cfg.max_chord_turn_rad {
                self.chords.push(chord_seen, chord_odom);
            }
            self.window = Some(Window::at(t_s, seen, odom));
            return;
        }
        w.full = w.turn_seen.abs() >= self.cfg.min_turn_rad || chord_seen >= self.cfg.min_chord_m;
        self.window = Some(w);
    }

    /// `d` corrected by the current scales: the translation divided by
    /// its scale, the net turn by its own, half of the turn's correction
    /// before the translation and half after (an arc's split). Not `rot1`
    /// and `rot2` scaled each: when the translation is tiny (standing, or
    /// turning in place with a little wheel slip) `rot1` is the direction
    /// of that slip, anywhere in `[-pi, pi]`, and scaling it would swing
    /// the heading by a fraction of a turn.
    pub fn corrected(&self, d: &OdomDelta) -> OdomDelta {
        let g = self.gains();
        let half = 0.5 * (g.gain[1] - 1.0) * wrap_angle(d.rot1 + d.rot2);
        OdomDelta { rot1: wrap_angle(d.rot1 + half), trans: d.trans * g.gain[0], rot2: wrap_angle(d.rot2 + half) }
    }

    /// The current estimate.
    pub fn gains(&self) -> OdometryGains {
        let c = self.cfg;
        let (st, sd_t) = self.chords.slope(c.prior_windows * c.min_chord_m * c.min_chord_m);
        let (sr, sd_r) = self.turns.slope(c.prior_windows * c.min_turn_rad * c.min_turn_rad);
        OdometryGains {
            gain: [1.0 / st, 1.0 / sr],
            sd: [sd_t / (st * st), sd_r / (sr * sr)],
            fixes: self.chords.n + self.turns.n,
            driven_m: self.driven_m,
        }
    }
}

impl Window {
    fn at(t0: f64, seen: Pose2, odom: Pose2) -> Self {
        Window { t0, seen0: seen, odom0: odom, last_seen: seen, last_odom: odom, turn_seen: 0.0, turn_odom: 0.0, full: false }
    }
}

/// The calibrator's estimate of the odometry's gains.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OdometryGains {
    /// `[translation, rotation]` gains: true motion over reported.
    pub gain: [f64; 2],
    /// Their std.
    pub sd: [f64; 2],
    /// Windows the estimate used (chords and turns).
    pub fixes: usize,
    /// Metres of reported translation while confident.
    pub driven_m: f64,
}

impl OdometryGains {
    /// Reported over true translation (the simulator's
    /// `OdometryErrors::translation_scale`).
    pub fn translation_scale(&self) -> f64 {
        1.0 / self.gain[0]
    }

    /// Reported over true rotation.
    pub fn rotation_scale(&self) -> f64 {
        1.0 / self.gain[1]
    }

    /// The relative wheel-radius error these gains mean: `0.03` for a
    /// radius assumed 3 % too large.
    pub fn wheel_radius_error(&self) -> f64 {
        self.translation_scale() - 1.0
    }

    /// The relative track-width error: `0.15` for a track assumed 15 % too
    /// wide (`rotation_scale = (1 + e_r) / (1 + e_b)`).
    pub fn track_error(&self) -> f64 {
        self.translation_scale() / self.rotation_scale() - 1.0
    }

    /// One line for a user: the scales and what they mean.
    pub fn summary(&self) -> String {
        format!(
            "odometry calibration after {:.0} m and {} windows: translation x{:.4} (+-{:.4}), rotation x{:.4} (+-{:.4}) as reported over true: wheel radius {:+.1} %, track {:+.1} %",
            self.driven_m,
            self.fixes,
            self.translation_scale(),
            self.sd[0] / (self.gain[0] * self.gain[0]),
            self.rotation_scale(),
            self.sd[1] / (self.gain[1] * self.gain[1]),
            100.0 * self.wheel_radius_error(),
            100.0 * self.track_error()
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_invert_the_simulators_convention() {
        // Radius 3 % too large, track 15 % too wide: translation x1.03,
        // rotation x1.03 / 1.15.
        let g = OdometryGains { gain: [1.0 / 1.03, 1.15 / 1.03], sd: [0.0; 2], fixes: 3, driven_m: 12.0 };
        assert!((g.wheel_radius_error() - 0.03).abs() < 1e-12);
        assert!((g.track_error() - 0.15).abs() < 1e-12);
        assert!(g.summary().contains("wheel radius +3.0 %, track +15.0 %"), "{}", g.summary());
    }

    /// Drives straight legs and turns with odometry reporting `scale`
    /// times the true motion plus noise, seen with `seen_sd` of position
    /// noise; returns the calibrator.
    fn drive(scale: [f64; 2], seen_sd: f64, legs: usize) -> OdometryCalibrator {
        use rand::Rng;
        use rand_distr::{Distribution, StandardNormal};
        let mut rng = crate::seeded_rng(4);
        let mut c = OdometryCalibrator::new(OdometryCalibration::default()).unwrap();
        let (mut truth, mut odom) = (Pose2::new(0.0, 0.0, 0.0), Pose2::new(5.0, -3.0, 1.0));
        let mut t = 0.0;
        for leg in 0..legs {
            let turn = if leg % 2 == 0 { rng.random_range(0.8..1.6) } else { rng.random_range(-1.6..-0.8) };
            let moves = (0..10).map(|_| (0.0, turn / 10.0)).chain((0..30).map(|_| (0.1, 0.0)));
            for (tr, rot) in moves {
                let n: [f64; 3] = std::array::from_fn(|_| StandardNormal.sample(&mut rng));
                truth = Pose2::new(truth.x + tr * truth.theta.cos(), truth.y + tr * truth.theta.sin(), wrap_angle(truth.theta + rot));
                let (rtr, rrot) = (tr * scale[0] + 0.01 * n[0], rot * scale[1] + 0.01 * n[1]);
                odom = Pose2::new(odom.x + rtr * odom.theta.cos(), odom.y + rtr * odom.theta.sin(), wrap_angle(odom.theta + rrot));
                t += 0.1;
                let m: [f64; 2] = std::array::from_fn(|_| StandardNormal.sample(&mut rng));
                let seen = Pose2::new(truth.x + seen_sd * m[0], truth.y + seen_sd * m[1], wrap_angle(truth.theta + 0.01 * n[2]));
                c.observe(t, seen, seen_sd, 0.01, odom);
            }
        }
        c
    }

    #[test]
    fn recovers_known_scales_from_a_laser_like_localizer() {
        // The bar: within 1 % and 3 %.
        let g = drive([1.03, 1.03 / 1.15], 0.03, 60).gains();
        assert!((g.wheel_radius_error() - 0.03).abs() < 0.01, "{}", g.summary());
        assert!((g.track_error() - 0.15).abs() < 0.03, "{}", g.summary());
        assert!(g.fixes >= 60 && g.driven_m > 150.0, "{}", g.summary());
        // Perfect odometry stays at 1.
        let g = drive([1.0, 1.0], 0.03, 60).gains();
        assert!(g.wheel_radius_error().abs() < 0.01 && g.track_error().abs() < 0.03, "{}", g.summary());
    }

    #[test]
    fn unsure_or_bad_poses_end_a_window_and_count_nothing() {
        let mut c = OdometryCalibrator::new(OdometryCalibration::default()).unwrap();
        let p = |x: f64| Pose2::new(x, 0.0, 0.0);
        c.observe(0.0, p(0.0), 0.05, 0.01, p(0.0));
        c.observe(1.0, p(1.0), 0.5, 0.01, p(1.1)); // unsure: window dropped
        c.observe(2.0, p(3.0), 0.05, 0.01, p(3.3)); // new window starts here
        c.observe(3.0, p(4.0), f64::NAN, 0.01, p(4.4));
        c.observe(4.0, p(5.0), 0.05, 0.01, p(5.5));
        c.observe(100.0, p(9.0), 0.05, 0.01, p(9.9)); // too long: dropped
        c.observe(99.0, p(9.0), 0.05, 0.01, p(9.9)); // backwards in time
        let g = c.gains();
        assert_eq!((g.fixes, g.gain), (0, [1.0, 1.0]));
        // A straight chord reported 10 % long, measured one pose after it
        // was long enough: 2.05 m seen, 2.255 m reported; the prior (at
        // scale 1) shrinks the slope towards 1.
        c.observe(150.0, p(0.0), 1.0, 0.01, p(0.0));
        c.observe(200.0, p(0.0), 0.05, 0.01, p(0.0));
        c.observe(201.0, p(2.0), 0.05, 0.01, p(2.2));
        assert_eq!(c.gains().fixes, 0);
        c.observe(202.0, p(2.05), 0.05, 0.01, p(2.255));
        let g = c.gains();
        assert_eq!(g.fixes, 1);
        let d = OdometryCalibration::default();
        let prior = d.prior_windows * d.min_chord_m * d.min_chord_m;
        let want = (2.05 * 2.255 + prior) / (2.05 * 2.05 + prior);
        assert!((g.translation_scale() - want).abs() < 1e-9, "{}", g.summary());
        assert_eq!(g.rotation_scale(), 1.0);
    }

    #[test]
    fn a_jump_of_the_localizer_is_not_motion() {
        let mut c = OdometryCalibrator::new(OdometryCalibration::default()).unwrap();
        let p = |x: f64| Pose2::new(x, 0.0, 0.0);
        // Driving 0.5 m per pose, then the localizer jumps 7 m (a
        // recovery into the twin room) while the odometry moves 0.5 m.
        c.observe(0.0, p(0.0), 0.05, 0.01, p(0.0));
        c.observe(1.0, p(0.5), 0.05, 0.01, p(0.5));
        c.observe(2.0, p(7.5), 0.05, 0.01, p(1.0));
        c.observe(3.0, p(8.0), 0.05, 0.01, p(1.5));
        c.observe(4.0, p(8.5), 0.05, 0.01, p(2.0));
        c.observe(5.0, p(9.0), 0.05, 0.01, p(2.5));
        let g = c.gains();
        assert_eq!(g.fixes, 1, "{}", g.summary());
        assert!((g.translation_scale() - 1.0).abs() < 1e-12, "{}", g.summary());
    }

    #[test]
    fn validate_refuses_zero_negative_and_nan() {
        assert!(OdometryCalibration::default().validate().is_ok());
        assert!(OdometryCalibration { min_chord_m: 0.0, ..OdometryCalibration::default() }.validate().is_err());
        assert!(OdometryCalibration { prior_windows: -1.0, ..OdometryCalibration::default() }.validate().is_err());
        assert!(OdometryCalibration { max_window_s: f64::NAN, ..OdometryCalibration::default() }.validate().is_err());
    }
}
