//! The radio channel: path loss, walls, spatially correlated shadowing,
//! per-channel Rician fast fading, receiver noise, offset, integer dBm and
//! the sensitivity floor; plus the receiver's scan schedule.
//!
//! One received advertisement, in dB:
//!
//! ```text
//! rssi = model.rssi_at(range) - walls(beacon, rx) + shadowing_b(rx)
//!        + channel_offset[c] + fading_c + sigma_db * N(0, 1) + rx_offset
//! ```
//!
//! rounded to an integer and dropped below the floor.

use rand::Rng;
use rand_distr::StandardNormal;

use crate::error::{finite, non_negative, positive, Error, Result};
use crate::{PathLossModel, Point2};

/// Spatially correlated log-normal shadowing: a stationary Gaussian random
/// field over the receiver's position, one independent field per beacon,
/// with the exponential autocorrelation `exp(-d / decorrelation_m)` of
/// Gudmundson's model.
///
/// Requires `sigma_db >= 0`, `decorrelation_m > 0`, `modes >= 1`.
/// `sigma_db = 0` turns it off (the default).
///
/// Reference: M. Gudmundson, "Correlation model for shadow fading in mobile
/// radio systems", Electronics Letters 27(23), 1991 (eq. 2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShadowingConfig {
    /// Standard deviation of the shadowing, dB.
    pub sigma_db: f64,
    /// Distance at which the correlation falls to 1/e, m.
    pub decorrelation_m: f64,
    /// Plane waves summed per field (more: closer to Gaussian and to the
    /// exact covariance in one realization; cost is linear).
    pub modes: usize,
    /// The building's own seed: when set, the fields are drawn from it
    /// alone, so every run of the building (each `--seed`) sees the same
    /// shadowing, as drives through one real building do, and a radio map
    /// learned on one drive holds on the next. `None`: drawn from the
    /// run's seed (a new building per run).
    pub building_seed: Option<u64>,
}

impl Default for ShadowingConfig {
    fn default() -> Self {
        ShadowingConfig { sigma_db: 0.0, decorrelation_m: 2.0, modes: 512, building_seed: None }
    }
}

impl ShadowingConfig {
    /// Checks every field's range.
    pub fn validate(&self) -> Result<()> {
        non_negative("shadowing.sigma_db", self.sigma_db)?;
        positive("shadowing.decorrelation_m", self.decorrelation_m)?;
        if self.decorrelation_m < 0.01 {
            return Err(Error::InvalidParameter {
                name: "shadowing.decorrelation_m",
                value: self.decorrelation_m.to_string(),
                why: "must be >= 0.01 m (shorter is white noise: use sigma_db)",
            });
        }
        if self.modes == 0 || self.modes > 100_000 {
            return Err(Error::InvalidParameter { name: "shadowing.modes", value: self.modes.to_string(), why: "must be in 1..=100000" });
        }
        Ok(())
    }
}

/// One realization of the shadowing field of [`ShadowingConfig`].
///
/// Why a field and not Gudmundson's AR(1) along the path: an AR(1) process
/// in distance travelled gives the right correlation along one route but a
/// different value each time the robot comes back to a point, and cannot
/// give a fingerprint survey the shadowing the robot later sees. A field
/// that is a function of position gives both.
///
/// How: a sum of `M` plane waves with random phases (the spectral or
/// "random Fourier feature" method, Shinozuka and Deodatis 1991):
/// `s(x) = sigma sqrt(2 / M) sum_i cos(k_i . x + phi_i)`. When the wave
/// vectors `k_i` are drawn from the field's spectral density, the
/// covariance is exactly `sigma^2 exp(-|h| / L)` on average over
/// realizations. The 2-D spectral density of `exp(-|h| / L)` is the
/// bivariate Cauchy density `(L^2 / 2 pi) (1 + L^2 |k|^2)^(-3/2)`, whose
/// radius has the distribution function `1 - (1 + L^2 r^2)^(-1/2)`. The
/// radii are drawn stratified (one per quantile band) and the directions
/// stratified over a half-turn, so a single realization's spatial
/// correlation is already close to the target. No grid and no bounds:
/// the field is defined everywhere, at a cost of `M` cosines per value.
#[derive(Debug, Clone, PartialEq)]
pub struct ShadowingField {
    /// Wave vectors' x components, rad/m, padded with zero-amplitude waves
    /// to a multiple of [`LANES`].
    kx: Vec<f64>,
    /// Wave vectors' y components, rad/m.
    ky: Vec<f64>,
    /// Phases, rad.
    phase: Vec<f64>,
    /// `sigma sqrt(2 / M)` per wave (0 for the padding).
    amp: Vec<f64>,
}

/// Partial sums in [`ShadowingField::value_db`]: a fixed number, so the
/// summation order (and so the result) does not depend on the CPU, while
/// the loop still vectorizes.
const LANES: usize = 4;

/// Largest `|k| L` kept: the top radial stratum reaches infinity, but
/// waves shorter than `2 pi L / 1000` only shape the correlation at lags
/// below a thousandth of `L`, and capping keeps phases small.
const MAX_KL: f64 = 1e3;

/// Waves per block in [`wave_sum`]: the block's cosines fit in L1.
const BLOCK: usize = 256;

crate::pf::fastmath::multiversion! {
    /// `sum_i amp_i cos(kx_i x + ky_i y + phase_i)` in [`LANES`] partial sums.
    ///
    /// Two passes per block, as in the particle filter's motion model: the
    /// cosines into a buffer (a plain loop, which vectorizes at full
    /// width), then the fixed-order partial sums.
    fn wave_sum(kx: &[f64], ky: &[f64], phase: &[f64], amp: &[f64], x: f64, y: f64) -> f64 {
        let mut acc = [0.0f64; LANES];
        let mut buf = [0.0f64; BLOCK];
        let blocks = kx.chunks(BLOCK).zip(ky.chunks(BLOCK)).zip(phase.chunks(BLOCK)).zip(amp.chunks(BLOCK));
        for (((kx, ky), ph), a) in blocks {
            let m = kx.len();
            for ((((b, &kx), &ky), &ph), &a) in buf[..m].iter_mut().zip(kx).zip(ky).zip(ph).zip(a) {
                let arg = crate::pf::fastmath::wrap_pi(kx * x + ky * y + ph);
                *b = a * crate::pf::fastmath::sin_cos(arg).1;
            }
            for c in buf[..m].chunks_exact(LANES) {
                for j in 0..LANES {
                    acc[j] += c[j];
                }
            }
        }
        (acc[0] + acc[1]) + (acc[2] + acc[3])
    }
}

impl ShadowingField {
    /// Draws a realization of `cfg`.
    pub fn new<R: Rng + ?Sized>(cfg: &ShadowingConfig, rng: &mut R) -> Result<Self> {
        cfg.validate()?;
        let m = cfg.modes;
        let mut angles: Vec<f64> =
            (0..m).map(|i| std::f64::consts::PI * (i as f64 + rng.random::<f64>()) / m as f64).collect();
        // Pair radial and angular strata at random (Fisher-Yates).
        for i in (1..m).rev() {
            let j = rng.random_range(0..=i);
            angles.swap(i, j);
        }
        let padded = m.div_ceil(LANES) * LANES;
        let mut f = ShadowingField {
            kx: Vec::with_capacity(padded),
            ky: Vec::with_capacity(padded),
            phase: Vec::with_capacity(padded),
            amp: Vec::with_capacity(padded),
        };
        let amp = cfg.sigma_db * (2.0 / m as f64).sqrt();
        for (i, angle) in angles.into_iter().enumerate() {
            let q = (i as f64 + rng.random::<f64>()) / m as f64;
            let one_minus = 1.0 - q;
            let kl = if one_minus > 0.0 { (1.0 / (one_minus * one_minus) - 1.0).max(0.0).sqrt().min(MAX_KL) } else { MAX_KL };
            let r = kl / cfg.decorrelation_m;
            f.kx.push(r * angle.cos());
            f.ky.push(r * angle.sin());
            f.phase.push(2.0 * std::f64::consts::PI * rng.random::<f64>());
            f.amp.push(amp);
        }
        for _ in m..padded {
            f.kx.push(0.0);
            f.ky.push(0.0);
            f.phase.push(0.0);
            f.amp.push(0.0);
        }
        Ok(f)
    }

    /// A field that is zero everywhere.
    pub fn zero() -> Self {
        ShadowingField { kx: Vec::new(), ky: Vec::new(), phase: Vec::new(), amp: Vec::new() }
    }

    /// The shadowing at `p`, dB. Requires finite `p` within about 1e6 m of
    /// the origin (phases stay below 2^50 rad, where the branch-free
    /// cosine's range reduction holds; [`crate::sim::SimConfig::validate`]
    /// keeps positions within [`crate::sim::MAX_COORD_M`]).
    pub fn value_db(&self, p: Point2) -> f64 {
        if self.kx.is_empty() || self.amp[0] == 0.0 {
            return 0.0;
        }
        wave_sum(&self.kx, &self.ky, &self.phase, &self.amp, p.x, p.y)
    }
}

/// Fast fading: Rician, drawn independently for every packet (and so for
/// every advertising channel), applied to linear power with mean 1.
///
/// `rician_k: None` turns it off (the default). `K = 0` is Rayleigh
/// fading; a large `K` is nearly no fading. The factor can fall with
/// distance, as the direct path weakens against the scattered ones:
/// `K(d) = rician_k * d^(-k_distance_exponent)` (d in m, at least 0.1 m).
///
/// Mean power is preserved, so the mean in dB is lower than the path-loss
/// model by `-E[10 log10 |h|^2]`: 2.51 dB for Rayleigh, less for larger K.
/// A calibration fit absorbs this into `rssi_at_1m`.
///
/// Reference: Rappaport, Wireless Communications, 2nd ed., section 5.6.2
/// (Rician distribution, eq. 5.57-5.59); the 5.57 dB standard deviation of
/// Rayleigh fading in dB is `10 / ln 10 * pi / sqrt 6`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FadingConfig {
    /// Rician K factor at 1 m, linear (power of the direct path over the
    /// scattered power); `None`: no fast fading.
    pub rician_k: Option<f64>,
    /// How fast K falls with distance (0: constant).
    pub k_distance_exponent: f64,
}

impl FadingConfig {
    /// Checks every field's range.
    pub fn validate(&self) -> Result<()> {
        if let Some(k) = self.rician_k {
            non_negative("fading.rician_k", k)?;
        }
        non_negative("fading.k_distance_exponent", self.k_distance_exponent)?;
        Ok(())
    }

    /// K at slant range `range_m`; `None` without fading.
    pub fn k_at(&self, range_m: f64) -> Option<f64> {
        self.rician_k.map(|k| k * range_m.max(0.1).powf(-self.k_distance_exponent))
    }
}

/// A Rician power gain `|h|^2` with mean 1 for factor `k >= 0`:
/// `h = sqrt(K / (K + 1)) + sqrt(1 / (2 (K + 1))) (n1 + i n2)`.
///
/// Reference: Rappaport, Wireless Communications, 2nd ed., eq. 5.57.
pub fn rician_power_gain<R: Rng + ?Sized>(k: f64, rng: &mut R) -> f64 {
    let los = (k / (k + 1.0)).sqrt();
    let s = (0.5 / (k + 1.0)).sqrt();
    let re = los + s * rng.sample::<f64, _>(StandardNormal);
    let im = s * rng.sample::<f64, _>(StandardNormal);
    re * re + im * im
}

/// The three BLE advertising channels (37, 38, 39: 2402, 2426, 2480 MHz).
/// Each advertising event's received copy cycles through them; each has
/// its own fast fading (drawn per packet) and may have a fixed offset, as
/// antennas and multipath differ with frequency.
///
/// Reference: Bluetooth Core Specification 5.3, Vol 6, Part B, section
/// 4.4.2.1 (advertising events on the primary channels 37, 38, 39).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ChannelConfig {
    /// Offset of channels 37, 38, 39, dB (default 0).
    pub offsets_db: [f64; 3],
}

/// The advertising channel numbers, in the order events cycle through them.
pub const ADV_CHANNELS: [u8; 3] = [37, 38, 39];

/// When the receiver listens. The thesis's listener scanned for a fixed
/// time, returned, and started the next scan: packets between scan calls
/// were lost. The schedule: listen `window_s`, then be deaf for
/// `gap_s + U(0, gap_jitter_s)`, repeat. `gap_s = gap_jitter_s = 0`
/// (the default) is continuous scanning.
///
/// Reference: thesis section 4.2.1 (beacon_listener's scan loop).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScanConfig {
    /// Length of one scan, s.
    pub window_s: f64,
    /// Fixed deaf time between scans, s.
    pub gap_s: f64,
    /// Extra random deaf time, uniform in [0, this], s.
    pub gap_jitter_s: f64,
}

impl Default for ScanConfig {
    fn default() -> Self {
        ScanConfig { window_s: 1.0, gap_s: 0.0, gap_jitter_s: 0.0 }
    }
}

impl ScanConfig {
    /// Checks every field's range.
    pub fn validate(&self) -> Result<()> {
        positive("scan.window_s", self.window_s)?;
        non_negative("scan.gap_s", self.gap_s)?;
        non_negative("scan.gap_jitter_s", self.gap_jitter_s)?;
        Ok(())
    }

    /// True when the receiver never stops listening.
    pub fn is_continuous(&self) -> bool {
        self.gap_s == 0.0 && self.gap_jitter_s == 0.0
    }
}

/// The scan windows of one run, drawn from a [`ScanConfig`].
#[derive(Debug, Clone, PartialEq)]
pub struct ScanSchedule {
    /// `(start, end)` of each window, sorted; empty: always listening.
    windows: Vec<(f64, f64)>,
}

impl ScanSchedule {
    /// Windows covering `[0, duration_s]`.
    pub fn new<R: Rng + ?Sized>(cfg: &ScanConfig, duration_s: f64, rng: &mut R) -> Result<Self> {
        cfg.validate()?;
        let mut windows = Vec::new();
        if !cfg.is_continuous() {
            let mut t = 0.0;
            while t <= duration_s {
                windows.push((t, t + cfg.window_s));
                t += cfg.window_s + cfg.gap_s + cfg.gap_jitter_s * rng.random::<f64>();
            }
        }
        Ok(ScanSchedule { windows })
    }

    /// Always listening.
    pub fn continuous() -> Self {
        ScanSchedule { windows: Vec::new() }
    }

    /// True when the receiver listens at `t_s`.
    pub fn listening(&self, t_s: f64) -> bool {
        if self.windows.is_empty() {
            return true;
        }
        let i = self.windows.partition_point(|w| w.0 <= t_s);
        i > 0 && t_s < self.windows[i - 1].1
    }
}

/// Radio channel and advertising parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RadioConfig {
    /// Receiver noise, std in dB, drawn independently per packet (what the
    /// fading and shadowing below do not model).
    pub sigma_db: f64,
    /// Probability that an advertisement is not received.
    pub loss_prob: f64,
    /// Receiver sensitivity: weaker packets are not received, dBm.
    pub floor_dbm: f64,
    /// Advertising interval, s (the thesis's beacons: 0.1 s).
    pub adv_interval_s: f64,
    /// BLE's random advertising delay, uniform in [0, this], s (spec: 10 ms).
    pub adv_jitter_s: f64,
    /// Offset of this receiver's RSSI against the beacons' calibration, dB.
    pub rx_offset_db: f64,
    /// Receiver height above the floor, m (beacons without a height are taken
    /// to be at this height).
    pub rx_z_m: f64,
    /// Spatially correlated shadowing (off by default).
    pub shadowing: ShadowingConfig,
    /// Fast fading (off by default).
    pub fading: FadingConfig,
    /// Per-channel offsets (0 by default).
    pub channels: ChannelConfig,
    /// The receiver's scan schedule (continuous by default).
    pub scan: ScanConfig,
    /// Round RSSI to integer dBm, as receivers report it (default true).
    pub integer_dbm: bool,
}

impl Default for RadioConfig {
    fn default() -> Self {
        RadioConfig {
            sigma_db: 4.0,
            loss_prob: 0.1,
            floor_dbm: -100.0,
            adv_interval_s: 0.1,
            adv_jitter_s: 0.01,
            rx_offset_db: 0.0,
            rx_z_m: 0.0,
            shadowing: ShadowingConfig::default(),
            fading: FadingConfig::default(),
            channels: ChannelConfig::default(),
            scan: ScanConfig::default(),
            integer_dbm: true,
        }
    }
}

impl RadioConfig {
    /// Checks every field's range.
    pub fn validate(&self) -> Result<()> {
        non_negative("sigma_db", self.sigma_db)?;
        non_negative("loss_prob", self.loss_prob)?;
        if self.loss_prob >= 1.0 {
            return Err(Error::InvalidParameter {
                name: "loss_prob",
                value: self.loss_prob.to_string(),
                why: "must be in [0, 1)",
            });
        }
        finite("floor_dbm", self.floor_dbm)?;
        positive("adv_interval_s", self.adv_interval_s)?;
        non_negative("adv_jitter_s", self.adv_jitter_s)?;
        finite("rx_offset_db", self.rx_offset_db)?;
        finite("rx_z_m", self.rx_z_m)?;
        for o in self.channels.offsets_db {
            finite("channels.offsets_db", o)?;
        }
        self.shadowing.validate()?;
        self.fading.validate()?;
        self.scan.validate()?;
        Ok(())
    }

    /// One RSSI draw of the per-packet part of the channel: for a beacon
    /// whose true model is `model` at slant range `range_m`, with
    /// `extra_db` already known (minus walls, plus shadowing and the
    /// channel's offset), on top of which come fast fading, receiver noise
    /// and the receiver offset; integer dBm when `integer_dbm`. `None` when
    /// the packet falls below the sensitivity floor.
    pub fn draw_rssi_with<R: Rng + ?Sized>(&self, model: &PathLossModel, range_m: f64, extra_db: f64, rng: &mut R) -> Option<f64> {
        let fading_db = match self.fading.k_at(range_m) {
            Some(k) => 10.0 * rician_power_gain(k, rng).max(1e-30).log10(),
            None => 0.0,
        };
        let noise: f64 = if self.sigma_db > 0.0 { rng.sample(StandardNormal) } else { 0.0 };
        let raw = model.rssi_at(range_m) + extra_db + fading_db + self.rx_offset_db + self.sigma_db * noise;
        let rssi = if self.integer_dbm { raw.round() } else { raw };
        (rssi >= self.floor_dbm).then_some(rssi)
    }

    /// [`RadioConfig::draw_rssi_with`] in line of sight, without shadowing,
    /// on a channel with no offset.
    pub fn draw_rssi<R: Rng + ?Sized>(&self, model: &PathLossModel, range_m: f64, rng: &mut R) -> Option<f64> {
        self.draw_rssi_with(model, range_m, 0.0, rng)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stats(v: &[f64]) -> (f64, f64) {
        let n = v.len() as f64;
        let m = v.iter().sum::<f64>() / n;
        let var = v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0);
        (m, var.sqrt())
    }

    #[test]
    fn rayleigh_keeps_mean_power_and_has_the_known_db_spread() {
        let mut rng = crate::seeded_rng(11);
        let g: Vec<f64> = (0..200_000).map(|_| rician_power_gain(0.0, &mut rng)).collect();
        let (mean_power, _) = stats(&g);
        assert!((mean_power - 1.0).abs() < 0.01, "{mean_power}");
        let db: Vec<f64> = g.iter().map(|x| 10.0 * x.log10()).collect();
        let (mean_db, sd_db) = stats(&db);
        // E[10 log10 X] = -10 gamma / ln 10 for X ~ Exp(1); sd = 10/ln10 * pi/sqrt 6.
        let exp_mean = -10.0 * 0.5772156649 / std::f64::consts::LN_10;
        let exp_sd = 10.0 / std::f64::consts::LN_10 * std::f64::consts::PI / 6f64.sqrt();
        assert!((exp_sd - 5.57).abs() < 0.01);
        eprintln!("Rayleigh: mean power {mean_power:.4}, dB mean {mean_db:.3} (want {exp_mean:.3}), dB sd {sd_db:.3} (want {exp_sd:.3})");
        assert!((mean_db - exp_mean).abs() < 0.05, "{mean_db} vs {exp_mean}");
        assert!((sd_db - exp_sd).abs() < 0.05, "{sd_db} vs {exp_sd}");
    }

    #[test]
    fn rician_mean_power_is_one_and_large_k_means_no_fading() {
        let mut rng = crate::seeded_rng(12);
        let mut prev_sd = f64::INFINITY;
        for k in [1.0, 4.0, 10.0, 1000.0] {
            let g: Vec<f64> = (0..100_000).map(|_| rician_power_gain(k, &mut rng)).collect();
            let (m, sd) = stats(&g);
            assert!((m - 1.0).abs() < 0.01, "K {k}: mean power {m}");
            // Var |h|^2 = (2K + 1) / (K + 1)^2 for unit mean power.
            let want = (2.0 * k + 1.0).sqrt() / (k + 1.0);
            assert!((sd - want).abs() < 0.02 * want.max(0.05), "K {k}: sd {sd} vs {want}");
            let db: Vec<f64> = g.iter().map(|x| 10.0 * x.log10()).collect();
            let (_, sd_db) = stats(&db);
            assert!(sd_db < prev_sd, "dB spread must fall with K");
            prev_sd = sd_db;
        }
        assert!(prev_sd < 0.2, "K = 1000: {prev_sd} dB");
    }

    #[test]
    fn k_falls_with_distance() {
        let f = FadingConfig { rician_k: Some(10.0), k_distance_exponent: 1.0 };
        assert_eq!(f.k_at(1.0), Some(10.0));
        assert!((f.k_at(5.0).unwrap() - 2.0).abs() < 1e-12);
        assert_eq!(FadingConfig::default().k_at(5.0), None);
        assert!(FadingConfig { rician_k: Some(-1.0), k_distance_exponent: 0.0 }.validate().is_err());
    }

    #[test]
    fn shadowing_field_is_a_function_of_position() {
        let cfg = ShadowingConfig { sigma_db: 4.0, decorrelation_m: 2.0, modes: 64, building_seed: None };
        let f = ShadowingField::new(&cfg, &mut crate::seeded_rng(1)).unwrap();
        let p = Point2::new(3.0, -2.0);
        assert_eq!(f.value_db(p), f.value_db(p));
        assert_ne!(f.value_db(p), f.value_db(Point2::new(3.0, 2.0)));
        assert_eq!(ShadowingField::zero().value_db(p), 0.0);
        let off = ShadowingField::new(&ShadowingConfig::default(), &mut crate::seeded_rng(1)).unwrap();
        assert_eq!(off.value_db(p), 0.0);
        assert!(ShadowingConfig { modes: 0, ..cfg }.validate().is_err());
        assert!(ShadowingConfig { decorrelation_m: 0.0, ..cfg }.validate().is_err());
    }

    #[test]
    fn scan_gaps_make_the_receiver_deaf_between_windows() {
        let cfg = ScanConfig { window_s: 1.0, gap_s: 0.5, gap_jitter_s: 0.0 };
        let s = ScanSchedule::new(&cfg, 10.0, &mut crate::seeded_rng(0)).unwrap();
        assert!(s.listening(0.0) && s.listening(0.99) && !s.listening(1.2) && s.listening(1.6) && !s.listening(2.7));
        // Six whole periods of 1.5 s.
        let deaf = (0..9_000).filter(|&i| !s.listening(i as f64 * 0.001)).count();
        assert!((deaf as f64 / 9_000.0 - 1.0 / 3.0).abs() < 0.01, "{deaf}");
        assert!(ScanSchedule::continuous().listening(123.0));
        assert!(ScanConfig { window_s: 0.0, ..cfg }.validate().is_err());
    }
}
