//! The radio map: for each beacon, the expected RSSI, its spread and the
//! probability of hearing the beacon at all, as functions of the
//! receiver's position, learned from a survey (`fingerprints.csv`) or from
//! any recording with poses ([`survey`]).
//!
//! The beacon's calibrated log-distance model is the prior mean; a
//! Gaussian process ([`gp`]) learns the residual (walls, furniture,
//! shadowing), so near the survey the map follows the building and far
//! from it the map falls back to path loss. The detection probability is a
//! kernel-weighted average of how often the beacon was heard at the
//! surveyed points, with the path-loss model's prediction against the
//! receiver's floor as its prior. Everything is precomputed onto a grid
//! ([`RssiMap`]), so a lookup is constant time.
//!
//! Pure: no I/O. `beaconloc-io` reads and writes maps (`radiomap.csv`),
//! `beaconloc-experiments` draws them.
//!
//! Reference: B. Ferris, D. Haehnel, D. Fox, "Gaussian Processes for Signal
//! Strength-Based Location Estimation", RSS 2006.
//!
//! # Example
//! ```
//! use beaconloc::radiomap::{survey::SurveyPoint, MapConfig, RssiMap};
//! use beaconloc::{Beacon, PathLossModel, Point2};
//!
//! let beacons = vec![Beacon::new("A", 0.0, 0.0), Beacon::new("B", 8.0, 0.0)];
//! let m = PathLossModel::DEFAULT;
//! let mut points = Vec::new();
//! for i in 0..9 {
//!     for j in 0..5 {
//!         let at = Point2::new(i as f64, j as f64);
//!         // Beacon B sits behind a wall for x < 4: 10 dB weaker there.
//!         let b = m.rssi_at(at.distance(&beacons[1].position).max(0.5)) - if at.x < 4.0 { 10.0 } else { 0.0 };
//!         points.push(SurveyPoint::new(at, vec![Some((m.rssi_at(at.distance(&beacons[0].position).max(0.5)), 5)), Some((b, 5))]));
//!     }
//! }
//! let map = RssiMap::fit(&beacons, &[m, m], &points, &MapConfig::default()).unwrap();
//! let (mean, _sd, _p) = map.lookup(1, Point2::new(1.0, 2.0));
//! assert!((mean - (m.rssi_at(Point2::new(1.0, 2.0).distance(&beacons[1].position)) - 10.0)).abs() < 2.0);
//! ```

pub mod gp;
pub mod survey;

use crate::error::{Error, Result};
use crate::{Beacon, PathLossModel, Point2};
use gp::{bin_points, Gp, Hyper, TrainPoint, MAX_FIT_POINTS};
use survey::SurveyPoint;

/// Largest number of grid cells a map holds (per beacon); larger areas get
/// a coarser grid.
pub const MAX_CELLS: usize = 250_000;

/// Detection probabilities are kept in `[P_MIN, 1 - P_MIN]`: no position
/// makes hearing or missing a beacon impossible.
pub const P_MIN: f64 = 0.02;

/// [`MapConfig::moving_sd_db`]'s default, dB: chosen on the simulator's
/// presets (`beaconloc experiment radiomap`), not on recordings.
pub const MOVING_SD_DB: f64 = 3.0;

/// How [`RssiMap::fit`] builds a map.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MapConfig {
    /// Grid cell size, m (made coarser when the area would need more than
    /// [`MAX_CELLS`] cells); `None`: a third of the survey's typical
    /// spacing, within 0.15-1 m.
    pub resolution_m: Option<f64>,
    /// The grid covers the survey and the beacons grown by this margin, m.
    pub margin_m: f64,
    /// Smallest spread a cell may have, dB.
    pub min_sd_db: f64,
    /// Spread added (in quadrature) to every cell for what a survey of
    /// parked readings cannot see: a moving receiver's filtered RSSI lags
    /// its position, and the body and antenna turn with the robot, dB.
    pub moving_sd_db: f64,
    /// Refit each beacon's log-distance prior on the survey when it has
    /// enough points (else the given model stays the prior).
    pub refit_prior: bool,
}

impl Default for MapConfig {
    /// Cells of a third of the survey's spacing, 2 m margin, 1.5 dB spread
    /// floor, [`MOVING_SD_DB`], prior refit on the survey.
    fn default() -> Self {
        MapConfig { resolution_m: None, margin_m: 2.0, min_sd_db: 1.5, moving_sd_db: MOVING_SD_DB, refit_prior: true }
    }
}

/// What was learned for one beacon.
#[derive(Debug, Clone, PartialEq)]
pub struct BeaconFit {
    /// The log-distance prior mean.
    pub prior: PathLossModel,
    /// The residual GP's hyperparameters; `None`: too few points heard the
    /// beacon, the map is the prior alone.
    pub hyper: Option<Hyper>,
    /// Surveyed points that heard the beacon.
    pub points_heard: usize,
}

/// A regular grid of per-beacon RSSI mean, spread and detection
/// probability (see the module docs).
///
/// Requires: finite values, `sd >= min_sd_db > 0`, probabilities in
/// `[P_MIN, 1 - P_MIN]` (checked by [`RssiMap::from_grid`]).
#[derive(Debug, Clone, PartialEq)]
pub struct RssiMap {
    /// Centre of cell (0, 0), m.
    pub origin: Point2,
    /// Cell size, m.
    pub resolution_m: f64,
    /// Cells along x.
    pub width: usize,
    /// Cells along y.
    pub height: usize,
    /// Beacons mapped (the scenario's order).
    pub n_beacons: usize,
    /// Per beacon: what the fit learned (empty for a map loaded from a file
    /// without that information).
    pub fits: Vec<BeaconFit>,
    /// Beacon-major `n_beacons x cells`: expected RSSI, dBm.
    mean: Vec<f32>,
    /// Spread of one reading, dB.
    sd: Vec<f32>,
    /// Probability of hearing the beacon.
    p_heard: Vec<f32>,
}

/// Grid geometry for an area: `(origin, resolution, width, height)`.
fn grid_for(lo: Point2, hi: Point2, resolution_m: f64) -> (Point2, f64, usize, usize) {
    let mut res = resolution_m;
    loop {
        let w = ((hi.x - lo.x) / res).ceil() as usize + 1;
        let h = ((hi.y - lo.y) / res).ceil() as usize + 1;
        if w.saturating_mul(h) <= MAX_CELLS {
            return (lo, res, w, h);
        }
        res *= 1.25;
    }
}

impl RssiMap {
    /// Cells per beacon.
    pub fn cells(&self) -> usize {
        self.width * self.height
    }

    /// A map from its grid values (beacon-major, `cells()` per beacon),
    /// as a file holds them. Errors: sizes that disagree, a non-finite
    /// value, a spread `<= 0` or a probability outside `[0, 1]`
    /// (probabilities are then clamped to `[P_MIN, 1 - P_MIN]`).
    #[allow(clippy::too_many_arguments)]
    pub fn from_grid(
        origin: Point2,
        resolution_m: f64,
        width: usize,
        height: usize,
        n_beacons: usize,
        mean: Vec<f32>,
        sd: Vec<f32>,
        p_heard: Vec<f32>,
    ) -> Result<Self> {
        crate::error::positive("resolution_m", resolution_m)?;
        if !origin.is_finite() {
            return Err(Error::NonFinite("radio map origin"));
        }
        let cells = width.checked_mul(height).filter(|&c| c > 0 && c <= MAX_CELLS).ok_or(Error::InvalidParameter {
            name: "radio map size",
            value: format!("{width} x {height}"),
            why: "must be 1 to MAX_CELLS (250000) cells",
        })?;
        let n = cells * n_beacons;
        if n_beacons == 0 || mean.len() != n || sd.len() != n || p_heard.len() != n {
            return Err(Error::InvalidParameter { name: "radio map", value: format!("{} values", mean.len()), why: "need cells x beacons values of each kind" });
        }
        if mean.iter().any(|v| !v.is_finite()) || sd.iter().any(|v| v.is_nan() || *v <= 0.0 || !v.is_finite()) {
            return Err(Error::NonFinite("radio map mean or spread (spread must be > 0)"));
        }
        if p_heard.iter().any(|p| !(0.0..=1.0).contains(p)) {
            return Err(Error::InvalidParameter { name: "p_heard", value: "outside [0, 1]".into(), why: "a probability" });
        }
        let p_heard = p_heard.into_iter().map(|p| p.clamp(P_MIN as f32, 1.0 - P_MIN as f32)).collect();
        Ok(RssiMap { origin, resolution_m, width, height, n_beacons, fits: Vec::new(), mean, sd, p_heard })
    }

    /// The grid's values of beacon `b`: `(mean, sd, p_heard)` slices of
    /// `cells()` values, row-major from the origin.
    pub fn layer(&self, b: usize) -> (&[f32], &[f32], &[f32]) {
        let c = self.cells();
        let r = b * c..(b + 1) * c;
        (&self.mean[r.clone()], &self.sd[r.clone()], &self.p_heard[r])
    }

    /// The cell nearest to `p` (clamped to the grid) and whether `p` lies
    /// on the grid.
    #[inline]
    pub fn cell(&self, p: Point2) -> (usize, bool) {
        let fx = ((p.x - self.origin.x) / self.resolution_m).round();
        let fy = ((p.y - self.origin.y) / self.resolution_m).round();
        let inside = fx >= 0.0 && fy >= 0.0 && fx < self.width as f64 && fy < self.height as f64;
        // NaN clamps to 0 through the saturating cast.
        let ix = (fx.max(0.0) as usize).min(self.width - 1);
        let iy = (fy.max(0.0) as usize).min(self.height - 1);
        (iy * self.width + ix, inside)
    }

    /// Centre of cell `(ix, iy)`, m.
    pub fn cell_center(&self, ix: usize, iy: usize) -> Point2 {
        Point2::new(self.origin.x + ix as f64 * self.resolution_m, self.origin.y + iy as f64 * self.resolution_m)
    }

    /// Beacon `b`'s `(mean dBm, sd dB, p_heard)` at the cell nearest `p`.
    pub fn lookup(&self, b: usize, p: Point2) -> (f64, f64, f64) {
        let (c, _) = self.cell(p);
        let i = b * self.cells() + c;
        (self.mean[i] as f64, self.sd[i] as f64, self.p_heard[i] as f64)
    }

    /// Fits a map: one residual GP per beacon over its prior (`models`,
    /// refit on the survey when `cfg.refit_prior`), the detection
    /// probability, all on a grid covering the survey and the beacons.
    ///
    /// Errors: no surveyed points, a point with a different beacon count,
    /// no beacons, or a non-finite position.
    pub fn fit(beacons: &[Beacon], models: &[PathLossModel], points: &[SurveyPoint], cfg: &MapConfig) -> Result<RssiMap> {
        if let Some(r) = cfg.resolution_m {
            crate::error::positive("resolution_m", r)?;
        }
        crate::error::non_negative("margin_m", cfg.margin_m)?;
        crate::error::positive("min_sd_db", cfg.min_sd_db)?;
        crate::error::non_negative("moving_sd_db", cfg.moving_sd_db)?;
        if beacons.is_empty() || models.len() != beacons.len() {
            return Err(Error::InvalidParameter { name: "models", value: models.len().to_string(), why: "need one model per beacon, at least one beacon" });
        }
        if points.is_empty() {
            return Err(Error::NotEnoughData("a radio map needs surveyed points".into()));
        }
        if let Some(p) = points.iter().find(|p| p.rssi.len() != beacons.len() || !p.at.is_finite()) {
            return Err(Error::InvalidParameter { name: "survey point", value: format!("({}, {})", p.at.x, p.at.y), why: "needs a finite position and one entry per beacon" });
        }
        let (mut lo, mut hi) = (Point2::new(f64::INFINITY, f64::INFINITY), Point2::new(f64::NEG_INFINITY, f64::NEG_INFINITY));
        for p in points.iter().map(|p| p.at).chain(beacons.iter().map(|b| b.position)) {
            lo = Point2::new(lo.x.min(p.x), lo.y.min(p.y));
            hi = Point2::new(hi.x.max(p.x), hi.y.max(p.y));
        }
        if !lo.is_finite() || !hi.is_finite() {
            return Err(Error::NonFinite("beacon position"));
        }
        let m = cfg.margin_m;
        let resolution = cfg.resolution_m.unwrap_or_else(|| survey::typical_spacing(points).map_or(0.25, |h| (h / 3.0).clamp(0.15, 1.0)));
        let (origin, res, width, height) = grid_for(Point2::new(lo.x - m, lo.y - m), Point2::new(hi.x + m, hi.y + m), resolution);
        let floor = survey::detection_floor(points);
        let mut map = RssiMap {
            origin,
            resolution_m: res,
            width,
            height,
            n_beacons: beacons.len(),
            fits: Vec::new(),
            mean: Vec::with_capacity(width * height * beacons.len()),
            sd: Vec::with_capacity(width * height * beacons.len()),
            p_heard: Vec::with_capacity(width * height * beacons.len()),
        };
        // Beacons are independent: fitted on every core, joined in order,
        // so the map does not depend on the thread count.
        let threads = std::thread::available_parallelism().map_or(1, |n| n.get()).clamp(1, beacons.len());
        let layers: Vec<Result<(BeaconFit, Layer)>> = std::thread::scope(|sc| {
            let handles: Vec<_> = (0..threads)
                .map(|t| {
                    let map = &map;
                    sc.spawn(move || {
                        (t..beacons.len())
                            .step_by(threads)
                            .map(|b| {
                                let fit = fit_beacon(b, &beacons[b], models[b], points, cfg)?;
                                let layer = map.layer_of(&beacons[b], &fit, points, b, floor, cfg);
                                Ok((b, fit.summary, layer))
                            })
                            .collect::<Vec<Result<(usize, BeaconFit, Layer)>>>()
                    })
                })
                .collect();
            let mut all: Vec<Option<Result<(BeaconFit, Layer)>>> = (0..beacons.len()).map(|_| None).collect();
            for h in handles {
                for r in h.join().unwrap_or_else(|_| vec![Err(Error::NotEnoughData("a radio-map worker panicked".into()))]) {
                    match r {
                        Ok((b, f, l)) => all[b] = Some(Ok((f, l))),
                        Err(e) => return vec![Err(e)],
                    }
                }
            }
            all.into_iter().map(|r| r.unwrap_or_else(|| Err(Error::NotEnoughData("a radio-map layer is missing".into())))).collect()
        });
        for r in layers {
            let (fit, layer) = r?;
            map.mean.extend(layer.mean);
            map.sd.extend(layer.sd);
            map.p_heard.extend(layer.p_heard);
            map.fits.push(fit);
        }
        Ok(map)
    }

    /// Beacon `b`'s grid values.
    fn layer_of(&self, beacon: &Beacon, fit: &Fitted, points: &[SurveyPoint], b: usize, floor: f64, cfg: &MapConfig) -> Layer {
        let (min_sd, extra_sd) = (cfg.min_sd_db, cfg.moving_sd_db);
        let (w, h) = (self.width, self.height);
        let prior = fit.summary.prior;
        let noise = fit.gp.as_ref().map_or(fit.fallback_sd, |g| g.hyper.noise_db);
        let variance = fit.gp.as_ref().map(|g| coarse_variance(self, g));
        // The detection prior's spread: the whole residual's.
        let spread = fit.gp.as_ref().map_or(fit.fallback_sd, |g| (g.hyper.signal_db.powi(2) + g.hyper.noise_db.powi(2)).sqrt());
        let heard = survey::HeardSmoother::new(points, b, fit.gp.as_ref().map_or(2.0, |g| g.hyper.length_m.max(1.0)));
        let mut layer = Layer { mean: Vec::with_capacity(w * h), sd: Vec::with_capacity(w * h), p_heard: Vec::with_capacity(w * h) };
        for iy in 0..h {
            for ix in 0..w {
                let p = self.cell_center(ix, iy);
                let d = p.distance(&beacon.position).max(crate::rssi::pathloss::MIN_RANGE_M);
                let prior_db = prior.rssi_at(d);
                let (mean, var) = match (&fit.gp, &variance) {
                    (Some(g), Some(v)) => (prior_db + g.mean(p), v.at(ix, iy)),
                    _ => (prior_db, 0.0),
                };
                let sd = (noise * noise + var + extra_sd * extra_sd).sqrt().max(min_sd);
                let p0 = normal_sf((floor - mean) / spread);
                let ph = heard.at(p, p0).clamp(P_MIN, 1.0 - P_MIN);
                layer.mean.push(mean as f32);
                layer.sd.push(sd as f32);
                layer.p_heard.push(ph as f32);
            }
        }
        layer
    }
}

/// One beacon's grid values.
struct Layer {
    mean: Vec<f32>,
    sd: Vec<f32>,
    p_heard: Vec<f32>,
}

/// One beacon's fit, with the GP kept for the grid.
struct Fitted {
    summary: BeaconFit,
    gp: Option<Gp>,
    /// Spread when there is no GP, dB.
    fallback_sd: f64,
}

/// Fewest surveyed points that must hear a beacon for a residual GP.
const MIN_GP_POINTS: usize = 5;
/// Fewest points, and log10-distance spread, for refitting the prior.
const MIN_PRIOR_POINTS: usize = 10;
const MIN_PRIOR_LOG_SPREAD: f64 = 0.3;

/// Fits beacon `b`: the prior (refit when asked and possible), then the
/// residual GP on the points that heard it.
fn fit_beacon(b: usize, beacon: &Beacon, given: PathLossModel, points: &[SurveyPoint], cfg: &MapConfig) -> Result<Fitted> {
    let heard: Vec<(Point2, f64, f64)> = points.iter().filter_map(|p| p.rssi[b].map(|(v, n)| (p.at, v, n as f64))).collect();
    let dist = |at: Point2| at.distance(&beacon.position).max(crate::rssi::pathloss::MIN_RANGE_M);
    let mut prior = given;
    if cfg.refit_prior && heard.len() >= MIN_PRIOR_POINTS {
        // The near field (under 0.5 m) is not log-distance: left out of the fit.
        let far: Vec<(f64, f64, f64)> = heard.iter().filter(|h| dist(h.0) >= 0.5).map(|&(at, v, n)| (dist(at).log10(), v, n)).collect();
        if let Some(m) = (far.len() >= MIN_PRIOR_POINTS).then(|| weighted_log_fit(&far)).flatten() {
            prior = m;
        }
    }
    let train: Vec<TrainPoint> = heard.iter().map(|&(at, v, n)| TrainPoint { at, value: v - prior.rssi_at(dist(at)), count: n }).collect();
    let rms = (train.iter().map(|t| t.value * t.value).sum::<f64>() / train.len().max(1) as f64).sqrt();
    let fallback_sd = if train.is_empty() { crate::pipeline::LocateConfig::default().sigma_db } else { rms.max(cfg.min_sd_db) };
    let gp = if train.len() >= MIN_GP_POINTS { Some(Gp::fit(bin_points(&train, MAX_FIT_POINTS), None)?) } else { None };
    Ok(Fitted { summary: BeaconFit { prior, hyper: gp.as_ref().map(|g| g.hyper), points_heard: heard.len() }, gp, fallback_sd })
}

/// Count-weighted least squares of RSSI on `log10 d`: the log-distance
/// model, or `None` when the distances span too little or the exponent
/// leaves 0.5-8 (a fit that would extrapolate badly).
fn weighted_log_fit(v: &[(f64, f64, f64)]) -> Option<PathLossModel> {
    let w: f64 = v.iter().map(|t| t.2).sum();
    let mx = v.iter().map(|t| t.0 * t.2).sum::<f64>() / w;
    let my = v.iter().map(|t| t.1 * t.2).sum::<f64>() / w;
    let sxx: f64 = v.iter().map(|t| t.2 * (t.0 - mx).powi(2)).sum();
    let sxy: f64 = v.iter().map(|t| t.2 * (t.0 - mx) * (t.1 - my)).sum();
    let lo = v.iter().map(|t| t.0).fold(f64::INFINITY, f64::min);
    let hi = v.iter().map(|t| t.0).fold(f64::NEG_INFINITY, f64::max);
    if hi - lo < MIN_PRIOR_LOG_SPREAD || sxx.is_nan() || sxx <= 0.0 {
        return None;
    }
    let slope = sxy / sxx;
    let n = -slope / 10.0;
    if !(0.5..=8.0).contains(&n) {
        return None;
    }
    PathLossModel::new(my - slope * mx, n).ok()
}

/// `P(Z > z)` for a standard normal (Abramowitz-Stegun 7.1.26 via erfc,
/// absolute error below 1.5e-7).
fn normal_sf(z: f64) -> f64 {
    0.5 * libm::erfc(z / std::f64::consts::SQRT_2)
}

/// The GP's mean variance on a coarser grid (at most
/// [`VARIANCE_BUDGET`] flops), bilinearly interpolated to the map's.
struct CoarseVariance {
    stride: usize,
    w: usize,
    values: Vec<f64>,
}

/// Flops one beacon's variance grid may cost (a triangular solve of the
/// training points per coarse cell).
const VARIANCE_BUDGET: f64 = 3e7;

fn coarse_variance(map: &RssiMap, gp: &Gp) -> CoarseVariance {
    let n = gp.points().len() as f64;
    let per_cell = 0.5 * n * n + 10.0 * n;
    let cells = (map.width * map.height) as f64;
    let stride = ((cells * per_cell / VARIANCE_BUDGET).sqrt().ceil() as usize).max(1);
    let w = (map.width - 1) / stride + 2;
    let h = (map.height - 1) / stride + 2;
    let mut values = Vec::with_capacity(w * h);
    for cy in 0..h {
        for cx in 0..w {
            let p = Point2::new(map.origin.x + (cx * stride) as f64 * map.resolution_m, map.origin.y + (cy * stride) as f64 * map.resolution_m);
            values.push(gp.mean_variance(p));
        }
    }
    CoarseVariance { stride, w, values }
}

impl CoarseVariance {
    fn at(&self, ix: usize, iy: usize) -> f64 {
        let (cx, fx) = (ix / self.stride, (ix % self.stride) as f64 / self.stride as f64);
        let (cy, fy) = (iy / self.stride, (iy % self.stride) as f64 / self.stride as f64);
        let v = |x: usize, y: usize| self.values[y * self.w + x];
        let a = v(cx, cy) * (1.0 - fx) + v(cx + 1, cy) * fx;
        let b = v(cx, cy + 1) * (1.0 - fx) + v(cx + 1, cy + 1) * fx;
        a * (1.0 - fy) + b * fy
    }
}

/// How well a radio map and the plain path-loss model predict held-out
/// survey readings ([`cross_validate`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Comparison {
    /// Mean log predictive density of a held-out reading under the map.
    pub map_lpd: f64,
    /// The same under the path-loss model with the filter's spread.
    pub path_loss_lpd: f64,
    /// Held-out (point, beacon) readings scored.
    pub n: usize,
}

impl Comparison {
    /// True when the map predicts held-out readings better, by at least
    /// [`MIN_GAIN_NATS`] per reading.
    pub fn map_wins(&self) -> bool {
        self.n > 0 && self.map_lpd > self.path_loss_lpd + MIN_GAIN_NATS
    }
}

/// The held-out gain per reading a map must show to replace path loss,
/// nats: a map that only matches path loss is not worth its grid.
pub const MIN_GAIN_NATS: f64 = 0.02;

/// Spatial blocks of this size form the cross-validation folds, m.
pub const CV_BLOCK_M: f64 = 3.0;
/// Folds of [`cross_validate`].
pub const CV_FOLDS: usize = 5;

/// Scores the map against the path-loss model on readings it did not
/// see: the survey's points are split into [`CV_FOLDS`] folds of
/// [`CV_BLOCK_M`] blocks; each fold is predicted by a GP fitted (with the
/// full fit's hyperparameters) on the others, and by `models`. Both means
/// are scored with the same spread `sigma_db`, as the path-loss particle
/// filter scores a reading (a Gaussian mixed with the outlier term
/// `outlier_weight / span_db`): the comparison is of what each model
/// expects, not of how confident it claims to be.
pub fn cross_validate(
    beacons: &[Beacon],
    models: &[PathLossModel],
    points: &[SurveyPoint],
    map: &RssiMap,
    sigma_db: f64,
    outlier_weight: f64,
    span_db: f64,
) -> Result<Comparison> {
    let fold_of = |p: Point2| {
        let (bx, by) = ((p.x / CV_BLOCK_M).floor() as i64, (p.y / CV_BLOCK_M).floor() as i64);
        (bx.wrapping_mul(7).wrapping_add(by.wrapping_mul(13))).rem_euclid(CV_FOLDS as i64) as usize
    };
    let score = |e: f64, sd: f64| ((1.0 - outlier_weight) * (-0.5 * (e / sd).powi(2)).exp() / (sd * (2.0 * std::f64::consts::PI).sqrt()) + outlier_weight / span_db).ln();
    let (mut map_sum, mut pl_sum, mut n) = (0.0, 0.0, 0usize);
    for (b, beacon) in beacons.iter().enumerate() {
        let Some(fit) = map.fits.get(b) else { continue };
        let dist = |at: Point2| at.distance(&beacon.position).max(crate::rssi::pathloss::MIN_RANGE_M);
        for fold in 0..CV_FOLDS {
            let (test, train): (Vec<&SurveyPoint>, Vec<&SurveyPoint>) = points.iter().filter(|p| p.rssi[b].is_some()).partition(|p| fold_of(p.at) == fold);
            if test.is_empty() {
                continue;
            }
            let tp: Vec<TrainPoint> =
                train.iter().filter_map(|p| p.rssi[b].map(|(v, c)| TrainPoint { at: p.at, value: v - fit.prior.rssi_at(dist(p.at)), count: c as f64 })).collect();
            let gp = match fit.hyper {
                Some(h) if tp.len() >= MIN_GP_POINTS => Gp::fit(bin_points(&tp, MAX_FIT_POINTS), Some(h)).ok(),
                _ => None,
            };
            for p in test {
                let Some((v, _)) = p.rssi[b] else { continue };
                let d = dist(p.at);
                let mu = match &gp {
                    Some(g) => fit.prior.rssi_at(d) + g.mean(p.at),
                    None => fit.prior.rssi_at(d),
                };
                map_sum += score(v - mu, sigma_db);
                pl_sum += score(v - models[b].rssi_at(d), sigma_db);
                n += 1;
            }
        }
    }
    let nf = n.max(1) as f64;
    Ok(Comparison { map_lpd: map_sum / nf, path_loss_lpd: pl_sum / nf, n })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn walled(beacons: &[Beacon], m: PathLossModel, spacing: f64) -> Vec<SurveyPoint> {
        let mut points = Vec::new();
        let n = (10.0 / spacing) as usize;
        for i in 0..=n {
            for j in 0..=(6.0 / spacing) as usize {
                let at = Point2::new(i as f64 * spacing, j as f64 * spacing);
                let rssi = beacons
                    .iter()
                    .map(|b| {
                        let wall = if (at.x < 5.0) != (b.position.x < 5.0) { 12.0 } else { 0.0 };
                        let v = m.rssi_at(at.distance(&b.position).max(0.5)) - wall;
                        (v > -95.0).then_some((v, 10))
                    })
                    .collect();
                points.push(SurveyPoint::new(at, rssi));
            }
        }
        points
    }

    #[test]
    fn learns_a_wall_and_cross_validation_prefers_the_map() {
        let beacons = vec![Beacon::new("A", 1.0, 3.0), Beacon::new("B", 9.0, 3.0), Beacon::new("C", 5.0, 0.0)];
        let m = PathLossModel::DEFAULT;
        let points = walled(&beacons, m, 0.5);
        let map = RssiMap::fit(&beacons, &[m; 3], &points, &MapConfig::default()).unwrap();
        // Beacon A seen from x = 8 (behind the wall): about 12 dB below free space.
        let p = Point2::new(8.0, 3.0);
        let (mean, sd, ph) = map.lookup(0, p);
        let free = m.rssi_at(p.distance(&beacons[0].position));
        assert!((mean - (free - 12.0)).abs() < 3.0, "{mean} vs {}", free - 12.0);
        assert!(sd >= 1.5 && ph > 0.9, "{sd} {ph}");
        let c = cross_validate(&beacons, &[m; 3], &points, &map, 4.0, 0.05, 60.0).unwrap();
        assert!(c.map_wins(), "{c:?}");
        assert!(c.n > 100);
    }

    #[test]
    fn free_space_survey_does_not_favour_the_map_by_much_and_extrapolates_to_the_prior() {
        let beacons = vec![Beacon::new("A", 0.0, 0.0), Beacon::new("B", 10.0, 6.0)];
        let m = PathLossModel::new(-60.0, 2.2).unwrap();
        let mut rng = crate::seeded_rng(9);
        use rand_distr::{Distribution, StandardNormal};
        let mut points = Vec::new();
        for i in 0..=10 {
            for j in 0..=6 {
                let at = Point2::new(i as f64, j as f64);
                let rssi = beacons.iter().map(|b| Some((m.rssi_at(at.distance(&b.position).max(0.5)) + 4.0 * Distribution::<f64>::sample(&StandardNormal, &mut rng), 1))).collect();
                points.push(SurveyPoint::new(at, rssi));
            }
        }
        let map = RssiMap::fit(&beacons, &[m; 2], &points, &MapConfig { margin_m: 20.0, ..MapConfig::default() }).unwrap();
        // Far outside the survey: the prior.
        let far = Point2::new(28.0, 24.0);
        let (mean, _, _) = map.lookup(0, far);
        let prior = map.fits[0].prior.rssi_at(far.distance(&beacons[0].position));
        assert!((mean - prior).abs() < 0.5, "{mean} vs {prior}");
        assert!((map.fits[0].prior.path_loss_exponent - 2.2).abs() < 0.4, "{:?}", map.fits[0]);
    }

    #[test]
    fn detection_probability_follows_where_the_beacon_was_heard() {
        let beacons = vec![Beacon::new("A", 1.0, 3.0), Beacon::new("B", 9.0, 3.0)];
        let m = PathLossModel::DEFAULT;
        let mut points = walled(&beacons, m, 0.5);
        // Beacon B never heard left of x = 3.
        for p in points.iter_mut().filter(|p| p.at.x < 3.0) {
            p.rssi[1] = None;
        }
        let map = RssiMap::fit(&beacons, &[m; 2], &points, &MapConfig::default()).unwrap();
        let (_, _, left) = map.lookup(1, Point2::new(0.5, 3.0));
        let (_, _, right) = map.lookup(1, Point2::new(8.0, 3.0));
        assert!(left < 0.3 && right > 0.9, "{left} {right}");
    }

    #[test]
    fn from_grid_validates() {
        let o = Point2::new(0.0, 0.0);
        assert!(RssiMap::from_grid(o, 0.5, 2, 2, 1, vec![-60.0; 4], vec![2.0; 4], vec![0.5; 4]).is_ok());
        assert!(RssiMap::from_grid(o, 0.5, 2, 2, 1, vec![-60.0; 3], vec![2.0; 4], vec![0.5; 4]).is_err());
        assert!(RssiMap::from_grid(o, 0.5, 2, 2, 1, vec![f32::NAN; 4], vec![2.0; 4], vec![0.5; 4]).is_err());
        assert!(RssiMap::from_grid(o, 0.5, 2, 2, 1, vec![-60.0; 4], vec![0.0; 4], vec![0.5; 4]).is_err());
        assert!(RssiMap::from_grid(o, 0.5, 2, 2, 1, vec![-60.0; 4], vec![2.0; 4], vec![1.5; 4]).is_err());
        assert!(RssiMap::from_grid(o, 0.5, 100_000, 100_000, 1, vec![], vec![], vec![]).is_err());
        assert!(RssiMap::from_grid(o, 0.0, 2, 2, 1, vec![-60.0; 4], vec![2.0; 4], vec![0.5; 4]).is_err());
    }

    #[test]
    fn lookup_clamps_outside_and_nan() {
        let o = Point2::new(0.0, 0.0);
        let map = RssiMap::from_grid(o, 1.0, 3, 2, 1, vec![-50.0, -51.0, -52.0, -53.0, -54.0, -55.0], vec![2.0; 6], vec![0.5; 6]).unwrap();
        assert_eq!(map.cell(Point2::new(2.2, 0.9)), (5, true));
        assert_eq!(map.cell(Point2::new(99.0, -5.0)), (2, false));
        assert!(!map.cell(Point2::new(f64::NAN, f64::NAN)).1);
        assert_eq!(map.lookup(0, Point2::new(1.0, 1.0)).0, -54.0);
    }
}
