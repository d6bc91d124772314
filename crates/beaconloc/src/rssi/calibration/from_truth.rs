//! Calibration from known poses: fit every beacon's path-loss model and
//! every receiver's RSSI offset from readings taken while the true position
//! was known (a motion-capture run, an AMCL run, a fingerprint survey).
//!
//! Model, per reading of beacon `b` by receiver `r` at true distance `d`:
//! `rssi = A_b + o_r - 10 n_b log10(d) + noise`, with `A_b` the beacon's
//! RSSI at 1 m, `n_b` its path-loss exponent and `o_r` the receiver's offset
//! (receivers of different make differ by up to about 20 dB at 1 m).
//! Offsets are relative to a reference receiver (the one with the most
//! readings, offset 0), since a common shift of all offsets is the same as
//! shifting every `A_b`.
//!
//! The model is linear in its parameters, so it is fitted by iteratively
//! reweighted least squares (IRLS) with a robust loss (Huber or Cauchy, on
//! residuals scaled by a MAD estimate of the noise), box bounds on every
//! parameter (a parameter that leaves its box is clamped to the bound and
//! held there for the rest of that solve), and optionally a Gaussian prior
//! pulling each beacon towards the pooled fit, which keeps beacons heard
//! only over a short span of distances from taking absurd exponents.
//! Two fits are made: one pooled model for all beacons (plus offsets),
//! then the per-beacon models with the pooled one as their prior.
//!
//! Reference: ESPresense-companion's optimizers
//! (`src/Optimizers/*RxAdjAbsorption*.cs`: per-node `rx_adj_rssi` and
//! absorption fitted to known node positions, bounded, regularized towards
//! the middle of the range); Huber, "Robust Statistics" (1981), IRLS
//! (Holland and Welsch 1977); thesis eq. 2.9-2.12 for the model.
//!
//! ```
//! use beaconloc::rssi::calibration::from_truth::{fit_from_truth, FromTruthConfig, TruthReading};
//! let mut readings = Vec::new();
//! for (i, d) in [1.0f64, 2.0, 3.0, 5.0, 8.0].iter().enumerate() {
//!     for r in 0..2 {
//!         let rssi = -60.0 + if r == 1 { 7.0 } else { 0.0 } - 25.0 * d.log10() + (i as f64 - 2.0) * 0.1;
//!         readings.push(TruthReading { beacon: 0, receiver: r, distance_m: *d, rssi_dbm: rssi });
//!     }
//! }
//! let fit = fit_from_truth(&readings, 1, 2, &FromTruthConfig::default()).unwrap();
//! let m = fit.models[0].unwrap();
//! assert!((m.path_loss_exponent - 2.5).abs() < 0.05);
//! assert!((fit.receiver_offsets_db[1] - fit.receiver_offsets_db[0] - 7.0).abs() < 0.1);
//! ```

use crate::error::{Error, Result};
use crate::pipeline::metrics::truth_at;
use crate::{PathLossModel, Point2, Scenario};

/// One RSSI reading with the true transmitter-receiver distance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TruthReading {
    /// Beacon index.
    pub beacon: usize,
    /// Receiver (device) index.
    pub receiver: usize,
    /// True distance, m (3-D when heights are known).
    pub distance_m: f64,
    /// Received signal strength, dBm.
    pub rssi_dbm: f64,
}

/// The robust loss of the IRLS fit, on residuals divided by the noise scale.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RobustLoss {
    /// Plain least squares (every reading weight 1).
    Squared,
    /// Huber: quadratic up to `k` scale units, linear beyond (weight `k / |u|`).
    /// 1.345 gives 95 % efficiency on Gaussian noise.
    Huber {
        /// Threshold, in units of the noise scale.
        k: f64,
    },
    /// Cauchy (Lorentzian): weight `1 / (1 + (u / c)^2)`, redescending, so
    /// gross outliers (a wall between beacon and receiver) count for
    /// almost nothing. 2.385 gives 95 % efficiency on Gaussian noise.
    Cauchy {
        /// Scale, in units of the noise scale.
        c: f64,
    },
}

/// Huber's threshold with 95 % efficiency on Gaussian noise.
pub const HUBER_K: f64 = 1.345;
/// Cauchy's scale with 95 % efficiency on Gaussian noise.
pub const CAUCHY_C: f64 = 2.385;

/// By name: `huber` (k = [`HUBER_K`]), `cauchy` (c = [`CAUCHY_C`]), `ls`.
impl crate::choice::Choice for RobustLoss {
    const KIND: &'static str = "loss";
    const ALL: &'static [Self] = &[RobustLoss::Huber { k: HUBER_K }, RobustLoss::Cauchy { c: CAUCHY_C }, RobustLoss::Squared];
    fn name(&self) -> &'static str {
        match self {
            RobustLoss::Huber { .. } => "huber",
            RobustLoss::Cauchy { .. } => "cauchy",
            RobustLoss::Squared => "ls",
        }
    }
}

crate::choice_str!(RobustLoss);

impl RobustLoss {
    fn weight(&self, u: f64) -> f64 {
        match *self {
            RobustLoss::Squared => 1.0,
            RobustLoss::Huber { k } => {
                if u.abs() <= k {
                    1.0
                } else {
                    k / u.abs()
                }
            }
            RobustLoss::Cauchy { c } => 1.0 / (1.0 + (u / c) * (u / c)),
        }
    }
}

/// Box bounds `(min, max)` on the fitted parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitBounds {
    /// RSSI at 1 m, dBm.
    pub rssi_at_1m_dbm: (f64, f64),
    /// Path-loss exponent.
    pub path_loss_exponent: (f64, f64),
    /// Receiver offset, dB.
    pub offset_db: (f64, f64),
}

impl Default for FitBounds {
    /// Wide enough for any BLE radio indoors (ESPresense-companion bounds
    /// its `rx_adj_rssi` to -15..20 dB and the absorption to 2.5..3.5; the
    /// exponent range here also admits waveguide corridors, n < 2).
    fn default() -> Self {
        Self { rssi_at_1m_dbm: (-110.0, -20.0), path_loss_exponent: (0.5, 6.0), offset_db: (-30.0, 30.0) }
    }
}

/// Settings of [`fit_from_truth`].
///
/// Requires finite, ordered bounds, a positive loss constant, finite or
/// infinite prior sigmas `> 0`, `max_iterations >= 1`, a finite
/// `min_distance_m > 0` ([`FromTruthConfig::validate`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FromTruthConfig {
    /// Robust loss.
    pub loss: RobustLoss,
    /// Parameter bounds.
    pub bounds: FitBounds,
    /// Std of the prior on each beacon's RSSI at 1 m around the pooled fit,
    /// dB (`f64::INFINITY`: no prior).
    pub prior_sigma_rssi_at_1m_db: f64,
    /// Std of the prior on each beacon's exponent around the pooled fit
    /// (`f64::INFINITY`: no prior).
    pub prior_sigma_exponent: f64,
    /// IRLS iterations at most.
    pub max_iterations: usize,
    /// Stop when no parameter moves by more than this (dB or exponent units).
    pub tolerance: f64,
    /// Distances below this are raised to it, m (the far-field model
    /// diverges at 0).
    pub min_distance_m: f64,
    /// Fewest readings a beacon needs for its own model.
    pub min_readings_per_beacon: usize,
}

impl Default for FromTruthConfig {
    fn default() -> Self {
        Self {
            loss: RobustLoss::Huber { k: 1.345 },
            bounds: FitBounds::default(),
            prior_sigma_rssi_at_1m_db: 10.0,
            prior_sigma_exponent: 1.0,
            max_iterations: 50,
            tolerance: 1e-6,
            min_distance_m: 0.1,
            min_readings_per_beacon: 10,
        }
    }
}

fn check_bound(name: &'static str, (lo, hi): (f64, f64)) -> Result<()> {
    if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
        return Err(Error::InvalidParameter { name, value: format!("({lo}, {hi})"), why: "need finite min <= max" });
    }
    Ok(())
}

impl FromTruthConfig {
    /// Checks the settings.
    pub fn validate(&self) -> Result<()> {
        check_bound("bounds.rssi_at_1m_dbm", self.bounds.rssi_at_1m_dbm)?;
        check_bound("bounds.path_loss_exponent", self.bounds.path_loss_exponent)?;
        check_bound("bounds.offset_db", self.bounds.offset_db)?;
        if self.bounds.path_loss_exponent.0 <= 0.0 {
            return Err(Error::InvalidParameter {
                name: "bounds.path_loss_exponent",
                value: self.bounds.path_loss_exponent.0.to_string(),
                why: "the lower bound must be > 0",
            });
        }
        match self.loss {
            RobustLoss::Squared => {}
            RobustLoss::Huber { k: v } | RobustLoss::Cauchy { c: v } => {
                crate::error::positive("loss constant", v)?;
            }
        }
        for (name, v) in [("prior_sigma_rssi_at_1m_db", self.prior_sigma_rssi_at_1m_db), ("prior_sigma_exponent", self.prior_sigma_exponent)] {
            if v.is_nan() || v <= 0.0 {
                return Err(Error::InvalidParameter { name, value: v.to_string(), why: "must be > 0 (inf: no prior)" });
            }
        }
        if self.max_iterations == 0 {
            return Err(Error::InvalidParameter { name: "max_iterations", value: "0".into(), why: "must be >= 1" });
        }
        crate::error::non_negative("tolerance", self.tolerance)?;
        crate::error::positive("min_distance_m", self.min_distance_m)?;
        Ok(())
    }
}

/// The result of [`fit_from_truth`].
#[derive(Debug, Clone, PartialEq)]
pub struct FromTruthFit {
    /// Each beacon's own model (for the reference receiver; add a
    /// receiver's offset to `rssi_at_1m_dbm` for another), `None` for a
    /// beacon with fewer than `min_readings_per_beacon` readings.
    pub models: Vec<Option<PathLossModel>>,
    /// One model for all beacons, fitted with its own receiver offsets.
    pub pooled: PathLossModel,
    /// Receiver offsets of the per-beacon fit, dB; the reference receiver's
    /// is 0, receivers without readings have 0.
    pub receiver_offsets_db: Vec<f64>,
    /// Receiver offsets of the pooled fit, dB.
    pub pooled_receiver_offsets_db: Vec<f64>,
    /// Index of the reference receiver.
    pub reference_receiver: usize,
    /// Robust (MAD) standard deviation of the per-beacon fit's residuals, dB.
    pub residual_sigma_db: f64,
    /// Same for the pooled fit, dB.
    pub pooled_residual_sigma_db: f64,
    /// Readings per beacon.
    pub readings_per_beacon: Vec<usize>,
    /// Readings per receiver.
    pub readings_per_receiver: Vec<usize>,
    /// Parameters that ended on a bound, e.g. `exponent[3] = 0.5 (min)`.
    pub at_bounds: Vec<String>,
    /// IRLS iterations of the per-beacon fit.
    pub iterations: usize,
    /// Whether the per-beacon fit met the tolerance within `max_iterations`.
    pub converged: bool,
}

/// Where each parameter sits in the solution vector.
struct Layout {
    /// Column of beacon b's A and n; pooled fits share column 0 and 1.
    a_col: Vec<Option<usize>>,
    n_col: Vec<Option<usize>>,
    /// Column of receiver r's offset (`None` for the reference and unheard).
    o_col: Vec<Option<usize>>,
    n_params: usize,
    /// Kind and index of each column, for bounds and messages.
    kinds: Vec<(Kind, usize)>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    RssiAt1m,
    Exponent,
    Offset,
}

impl Layout {
    fn new(pooled: bool, fitted_beacons: &[bool], heard_receivers: &[bool], reference: usize) -> Self {
        let mut kinds = Vec::new();
        let (mut a_col, mut n_col) = (vec![None; fitted_beacons.len()], vec![None; fitted_beacons.len()]);
        if pooled {
            kinds.push((Kind::RssiAt1m, 0));
            kinds.push((Kind::Exponent, 0));
            for b in 0..fitted_beacons.len() {
                if fitted_beacons[b] {
                    a_col[b] = Some(0);
                    n_col[b] = Some(1);
                }
            }
        } else {
            for b in 0..fitted_beacons.len() {
                if fitted_beacons[b] {
                    a_col[b] = Some(kinds.len());
                    kinds.push((Kind::RssiAt1m, b));
                    n_col[b] = Some(kinds.len());
                    kinds.push((Kind::Exponent, b));
                }
            }
        }
        let mut o_col = vec![None; heard_receivers.len()];
        for r in 0..heard_receivers.len() {
            if heard_receivers[r] && r != reference {
                o_col[r] = Some(kinds.len());
                kinds.push((Kind::Offset, r));
            }
        }
        Self { a_col, n_col, o_col, n_params: kinds.len(), kinds }
    }

    fn bounds(&self, b: &FitBounds, k: usize) -> (f64, f64) {
        match self.kinds[k].0 {
            Kind::RssiAt1m => b.rssi_at_1m_dbm,
            Kind::Exponent => b.path_loss_exponent,
            Kind::Offset => b.offset_db,
        }
    }
}

/// A reading ready for the solver: its columns and the design values.
struct Row {
    a: usize,
    n: usize,
    o: Option<usize>,
    /// `-10 log10 d`.
    x: f64,
    y: f64,
}

/// Gaussian prior rows: parameter column, mean, weight `1 / sigma^2` (in
/// units where the readings have weight `1 / scale^2`).
struct Prior {
    col: usize,
    mean: f64,
    inv_var: f64,
}

/// Weighted least squares over `rows` (weights `w`) plus `priors`, with the
/// parameters in `fixed` held at their values in `theta`. Solves the
/// normal equations by Cholesky; errors when they are singular.
fn solve_wls(rows: &[Row], w: &[f64], priors: &[Prior], n_params: usize, fixed: &[Option<f64>], scale_sq: f64) -> Result<Vec<f64>> {
    let mut ata = vec![0.0; n_params * n_params];
    let mut aty = vec![0.0; n_params];
    let add = |cols: &[(usize, f64)], y: f64, wt: f64, ata: &mut [f64], aty: &mut [f64]| {
        // Move fixed parameters to the right-hand side.
        let mut y = y;
        for &(c, v) in cols {
            if let Some(f) = fixed[c] {
                y -= v * f;
            }
        }
        for &(ci, vi) in cols {
            if fixed[ci].is_some() {
                continue;
            }
            aty[ci] += wt * vi * y;
            for &(cj, vj) in cols {
                if fixed[cj].is_none() {
                    ata[ci * n_params + cj] += wt * vi * vj;
                }
            }
        }
    };
    for (r, &wt) in rows.iter().zip(w) {
        let mut cols = [(r.a, 1.0), (r.n, r.x), (0, 0.0)];
        let len = if let Some(o) = r.o {
            cols[2] = (o, 1.0);
            3
        } else {
            2
        };
        add(&cols[..len], r.y, wt / scale_sq, &mut ata, &mut aty);
    }
    for p in priors {
        add(&[(p.col, 1.0)], p.mean, p.inv_var, &mut ata, &mut aty);
    }
    for (c, f) in fixed.iter().enumerate() {
        if f.is_some() {
            ata[c * n_params + c] = 1.0;
            aty[c] = 0.0;
        }
    }
    let x = cholesky_solve(&mut ata, &aty, n_params)
        .ok_or_else(|| Error::IllConditioned("the readings do not determine every parameter (a beacon heard at one distance only, or a receiver that hears no beacon another receiver hears)".into()))?;
    Ok(x.into_iter().enumerate().map(|(c, v)| fixed[c].unwrap_or(v)).collect())
}

/// Solves `A x = b` for symmetric positive definite `A` (overwritten by its
/// Cholesky factor); `None` when `A` is not numerically positive definite.
fn cholesky_solve(a: &mut [f64], b: &[f64], n: usize) -> Option<Vec<f64>> {
    let max_diag = (0..n).map(|i| a[i * n + i].abs()).fold(0.0, f64::max);
    let tiny = max_diag * 1e-12;
    for j in 0..n {
        let mut d = a[j * n + j];
        for k in 0..j {
            d -= a[j * n + k] * a[j * n + k];
        }
        // NaN fails this test too: not positive definite.
        if d.is_nan() || d <= tiny {
            return None;
        }
        let d = d.sqrt();
        a[j * n + j] = d;
        for i in j + 1..n {
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= a[i * n + k] * a[j * n + k];
            }
            a[i * n + j] = s / d;
        }
    }
    let mut y = b.to_vec();
    for i in 0..n {
        for k in 0..i {
            y[i] -= a[i * n + k] * y[k];
        }
        y[i] /= a[i * n + i];
    }
    for i in (0..n).rev() {
        for k in i + 1..n {
            y[i] -= a[k * n + i] * y[k];
        }
        y[i] /= a[i * n + i];
    }
    Some(y)
}

fn mad_sigma(residuals: &mut [f64]) -> f64 {
    if residuals.is_empty() {
        return 0.0;
    }
    residuals.iter_mut().for_each(|r| *r = r.abs());
    residuals.sort_by(f64::total_cmp);
    let n = residuals.len();
    let med = if n % 2 == 1 { residuals[n / 2] } else { 0.5 * (residuals[n / 2 - 1] + residuals[n / 2]) };
    1.4826 * med
}

struct Solved {
    theta: Vec<f64>,
    scale: f64,
    iterations: usize,
    converged: bool,
    at_bound: Vec<bool>,
}

/// IRLS with bounds: each iteration solves the weighted problem, then
/// clamps and holds the parameters outside their box until none is.
fn irls(rows: &[Row], priors: &[Prior], layout: &Layout, cfg: &FromTruthConfig) -> Result<Solved> {
    let p = layout.n_params;
    let mut w = vec![1.0; rows.len()];
    let mut theta: Vec<f64> = Vec::new();
    let mut scale: f64 = 1.0;
    let mut at_bound = vec![false; p];
    let mut converged = false;
    let mut iterations = 0;
    let mut residuals = vec![0.0; rows.len()];
    for it in 0..cfg.max_iterations {
        iterations = it + 1;
        let mut fixed: Vec<Option<f64>> = vec![None; p];
        let next = loop {
            let x = solve_wls(rows, &w, priors, p, &fixed, scale * scale)?;
            let mut clamped = false;
            for k in 0..p {
                let (lo, hi) = layout.bounds(&cfg.bounds, k);
                if fixed[k].is_none() && (x[k] < lo || x[k] > hi) {
                    fixed[k] = Some(x[k].clamp(lo, hi));
                    clamped = true;
                }
            }
            if !clamped {
                break x;
            }
        };
        at_bound = fixed.iter().map(|f| f.is_some()).collect();
        for (res, r) in residuals.iter_mut().zip(rows) {
            *res = r.y - (next[r.a] + next[r.n] * r.x + r.o.map_or(0.0, |o| next[o]));
        }
        let moved = if theta.is_empty() { f64::INFINITY } else { theta.iter().zip(&next).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max) };
        theta = next;
        // The scale comes from the residuals of the current solution, so the
        // loss's threshold adapts to the data's real noise.
        let mut abs = residuals.clone();
        scale = mad_sigma(&mut abs).max(1e-6);
        for (wt, res) in w.iter_mut().zip(&residuals) {
            *wt = cfg.loss.weight(res / scale);
        }
        if moved <= cfg.tolerance {
            converged = true;
            break;
        }
    }
    Ok(Solved { theta, scale, iterations, converged, at_bound })
}

/// Fits every beacon's path-loss model and every receiver's offset to
/// readings at known distances (see the module documentation).
///
/// Requires readings with beacon indices `< n_beacons`, receiver indices
/// `< n_receivers`, finite values and distances `> 0`, at least 3 readings,
/// and a valid `cfg`. Beacons with fewer than `cfg.min_readings_per_beacon`
/// readings get no model of their own (`None`) and take part only in the
/// pooled fit. Errors when the readings do not determine the parameters
/// (every reading at the same distance, say).
pub fn fit_from_truth(readings: &[TruthReading], n_beacons: usize, n_receivers: usize, cfg: &FromTruthConfig) -> Result<FromTruthFit> {
    cfg.validate()?;
    if readings.len() < 3 {
        return Err(Error::NotEnoughData(format!("{} readings with known distance, need at least 3", readings.len())));
    }
    let mut per_beacon = vec![0usize; n_beacons];
    let mut per_receiver = vec![0usize; n_receivers];
    for r in readings {
        if r.beacon >= n_beacons {
            return Err(Error::InvalidParameter { name: "beacon", value: r.beacon.to_string(), why: "beacon index out of range" });
        }
        if r.receiver >= n_receivers {
            return Err(Error::InvalidParameter { name: "receiver", value: r.receiver.to_string(), why: "receiver index out of range" });
        }
        crate::error::positive("distance_m", r.distance_m)?;
        crate::error::finite("rssi_dbm", r.rssi_dbm)?;
        per_beacon[r.beacon] += 1;
        per_receiver[r.receiver] += 1;
    }
    let reference = (0..n_receivers).max_by_key(|&r| (per_receiver[r], std::cmp::Reverse(r))).unwrap_or(0);
    let heard: Vec<bool> = per_receiver.iter().map(|&c| c > 0).collect();
    let rows_for = |layout: &Layout| -> Vec<Row> {
        readings
            .iter()
            .filter_map(|r| {
                Some(Row {
                    a: layout.a_col[r.beacon]?,
                    n: layout.n_col[r.beacon]?,
                    o: layout.o_col[r.receiver],
                    x: -10.0 * r.distance_m.max(cfg.min_distance_m).log10(),
                    y: r.rssi_dbm,
                })
            })
            .collect()
    };

    let all = vec![true; n_beacons];
    let pooled_layout = Layout::new(true, &all, &heard, reference);
    let pooled_rows = rows_for(&pooled_layout);
    let pooled = irls(&pooled_rows, &[], &pooled_layout, cfg)?;
    let pooled_model = PathLossModel::new(pooled.theta[0], pooled.theta[1])?;
    let offsets = |layout: &Layout, theta: &[f64]| -> Vec<f64> {
        layout.o_col.iter().map(|c| c.map_or(0.0, |c| theta[c])).collect()
    };

    let own: Vec<bool> = per_beacon.iter().map(|&c| c > 0 && c >= cfg.min_readings_per_beacon).collect();
    let layout = Layout::new(false, &own, &heard, reference);
    let mut at_bounds = Vec::new();
    let describe = |layout: &Layout, solved: &Solved, prefix: &str, out: &mut Vec<String>| {
        for (k, &hit) in solved.at_bound.iter().enumerate() {
            if hit {
                let (kind, i) = layout.kinds[k];
                let (lo, _) = layout.bounds(&cfg.bounds, k);
                let name = match kind {
                    Kind::RssiAt1m => "rssi_at_1m",
                    Kind::Exponent => "exponent",
                    Kind::Offset => "offset",
                };
                let side = if solved.theta[k] <= lo { "min" } else { "max" };
                out.push(format!("{prefix}{name}[{i}] = {} ({side})", solved.theta[k]));
            }
        }
    };
    describe(&pooled_layout, &pooled, "pooled ", &mut at_bounds);
    if layout.n_params == layout.o_col.iter().flatten().count() {
        // No beacon has enough readings for its own model.
        return Ok(FromTruthFit {
            models: vec![None; n_beacons],
            pooled: pooled_model,
            receiver_offsets_db: offsets(&pooled_layout, &pooled.theta),
            pooled_receiver_offsets_db: offsets(&pooled_layout, &pooled.theta),
            reference_receiver: reference,
            residual_sigma_db: pooled.scale,
            pooled_residual_sigma_db: pooled.scale,
            readings_per_beacon: per_beacon,
            readings_per_receiver: per_receiver,
            at_bounds,
            iterations: pooled.iterations,
            converged: pooled.converged,
        });
    }
    let rows = rows_for(&layout);
    // A Gaussian prior in the parameters' own units (1 / sigma^2, so
    // sigma = inf gives weight 0), against readings weighted by 1 / noise^2:
    // the MAP estimate, whose pull fades as a beacon's readings grow.
    let mut priors = Vec::new();
    for b in 0..n_beacons {
        if let (Some(a), Some(n)) = (layout.a_col[b], layout.n_col[b]) {
            priors.push(Prior { col: a, mean: pooled.theta[0], inv_var: 1.0 / cfg.prior_sigma_rssi_at_1m_db.powi(2) });
            priors.push(Prior { col: n, mean: pooled.theta[1], inv_var: 1.0 / cfg.prior_sigma_exponent.powi(2) });
        }
    }
    let per = irls(&rows, &priors, &layout, cfg)?;
    describe(&layout, &per, "", &mut at_bounds);
    let models = layout
        .a_col
        .iter()
        .zip(&layout.n_col)
        .map(|(a, n)| match (a, n) {
            (Some(a), Some(n)) => PathLossModel::new(per.theta[*a], per.theta[*n]).map(Some),
            _ => Ok(None),
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(FromTruthFit {
        models,
        pooled: pooled_model,
        receiver_offsets_db: offsets(&layout, &per.theta),
        pooled_receiver_offsets_db: offsets(&pooled_layout, &pooled.theta),
        reference_receiver: reference,
        residual_sigma_db: per.scale,
        pooled_residual_sigma_db: pooled.scale,
        readings_per_beacon: per_beacon,
        readings_per_receiver: per_receiver,
        at_bounds,
        iterations: per.iterations,
        converged: per.converged,
    })
}

/// Readings with known distance from a scenario's RSSI and ground truth:
/// each RSSI sample inside the truth's time span is paired with the truth
/// linearly interpolated at its time (3-D distance when the beacon's and the
/// receiver's heights are known). All come from receiver `receiver`.
/// Returns the readings and how many samples fell outside the truth's span.
///
/// Reference: dataset-format.md (truth interpolation, as `evaluate` does).
pub fn readings_from_truth(s: &Scenario, receiver_z_m: Option<f64>, receiver: usize) -> (Vec<TruthReading>, usize) {
    let mut out = Vec::with_capacity(s.rssi.len());
    let mut outside = 0;
    for r in &s.rssi {
        let Some(p) = truth_at(&s.truth, r.t_s) else {
            outside += 1;
            continue;
        };
        let Some(b) = s.beacons.get(r.beacon) else {
            outside += 1;
            continue;
        };
        let d2 = squared_distance(b.position, p)
            + match (b.z_m, receiver_z_m) {
                (Some(z), Some(rz)) => (z - rz) * (z - rz),
                _ => 0.0,
            };
        out.push(TruthReading { beacon: r.beacon, receiver, distance_m: d2.sqrt(), rssi_dbm: r.rssi_dbm });
    }
    (out, outside)
}

fn squared_distance(a: Point2, b: Point2) -> f64 {
    (a.x - b.x) * (a.x - b.x) + (a.y - b.y) * (a.y - b.y)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;
    use rand_distr::{Distribution, Normal};

    /// Beacons with their own (A, n), receivers with offsets, Gaussian noise
    /// plus 5 % gross outliers (20-40 dB too weak, a wall in between).
    fn simulated(seed: u64, n_beacons: usize, offsets: &[f64]) -> (Vec<TruthReading>, Vec<(f64, f64)>) {
        let mut rng = crate::seeded_rng(seed);
        let truth: Vec<(f64, f64)> =
            (0..n_beacons).map(|_| (rng.random_range(-75.0..-50.0), rng.random_range(1.5..3.5))).collect();
        let noise = Normal::new(0.0, 3.0).unwrap();
        let mut out = Vec::new();
        for _ in 0..4000 {
            let b = rng.random_range(0..n_beacons);
            let r = rng.random_range(0..offsets.len());
            let d: f64 = rng.random_range(0.5..15.0);
            let (a, n) = truth[b];
            let mut rssi = a + offsets[r] - 10.0 * n * d.log10() + noise.sample(&mut rng);
            if rng.random::<f64>() < 0.05 {
                rssi -= rng.random_range(20.0..40.0);
            }
            out.push(TruthReading { beacon: b, receiver: r, distance_m: d, rssi_dbm: rssi });
        }
        (out, truth)
    }

    #[test]
    fn recovers_simulated_parameters_with_outliers() {
        for seed in 0..5 {
            let offsets = [0.0, -12.0, 7.5];
            let (readings, truth) = simulated(seed, 6, &offsets);
            for loss in [RobustLoss::Huber { k: 1.345 }, RobustLoss::Cauchy { c: 2.385 }] {
                let cfg = FromTruthConfig { loss, prior_sigma_rssi_at_1m_db: f64::INFINITY, prior_sigma_exponent: f64::INFINITY, ..Default::default() };
                let fit = fit_from_truth(&readings, 6, 3, &cfg).unwrap();
                assert!(fit.converged, "seed {seed} {loss:?}");
                let r0 = fit.reference_receiver;
                for (b, &(a, n)) in truth.iter().enumerate() {
                    let m = fit.models[b].unwrap();
                    // Models are relative to the reference receiver.
                    let a_fit = m.rssi_at_1m_dbm - offsets[r0];
                    let tol_a = if matches!(loss, RobustLoss::Cauchy { .. }) { 1.5 } else { 2.5 };
                    assert!((a_fit - a).abs() < tol_a, "seed {seed} {loss:?} beacon {b}: A {a_fit} vs {a}");
                    assert!((m.path_loss_exponent - n).abs() < 0.3, "seed {seed} {loss:?} beacon {b}: n {} vs {n}", m.path_loss_exponent);
                }
                for r in 0..3 {
                    let rel = fit.receiver_offsets_db[r] - (offsets[r] - offsets[r0]);
                    assert!(rel.abs() < 1.0, "seed {seed} {loss:?} receiver {r}: {rel}");
                }
                assert!((fit.residual_sigma_db - 3.0).abs() < 1.0, "sigma {}", fit.residual_sigma_db);
            }
        }
    }

    #[test]
    fn robust_loss_beats_least_squares_on_outliers() {
        let (readings, truth) = simulated(11, 4, &[0.0]);
        let err = |loss| {
            let cfg = FromTruthConfig { loss, prior_sigma_rssi_at_1m_db: f64::INFINITY, prior_sigma_exponent: f64::INFINITY, ..Default::default() };
            let fit = fit_from_truth(&readings, 4, 1, &cfg).unwrap();
            truth.iter().enumerate().map(|(b, &(a, _))| (fit.models[b].unwrap().rssi_at_1m_dbm - a).abs()).sum::<f64>()
        };
        assert!(err(RobustLoss::Cauchy { c: 2.385 }) < err(RobustLoss::Squared));
    }

    #[test]
    fn bounds_hold() {
        // Readings that want an exponent of 8.
        let readings: Vec<TruthReading> = (1..40)
            .map(|i| {
                let d = i as f64 * 0.3;
                TruthReading { beacon: 0, receiver: 0, distance_m: d, rssi_dbm: -50.0 - 80.0 * d.log10() }
            })
            .collect();
        let cfg = FromTruthConfig { prior_sigma_exponent: f64::INFINITY, ..Default::default() };
        let fit = fit_from_truth(&readings, 1, 1, &cfg).unwrap();
        assert_eq!(fit.models[0].unwrap().path_loss_exponent, 6.0);
        assert_eq!(fit.pooled.path_loss_exponent, 6.0);
        assert!(fit.at_bounds.iter().any(|s| s.contains("exponent[0]")), "{:?}", fit.at_bounds);
    }

    #[test]
    fn prior_pulls_sparse_beacons_to_the_pooled_model() {
        let (mut readings, _) = simulated(3, 3, &[0.0]);
        // Beacon 3: 12 readings all near 2 m, biased weak: alone its exponent is undetermined.
        for i in 0..12 {
            readings.push(TruthReading { beacon: 3, receiver: 0, distance_m: 2.0 + 0.01 * i as f64, rssi_dbm: -80.0 + (i % 3) as f64 });
        }
        let fit = fit_from_truth(&readings, 4, 1, &FromTruthConfig::default()).unwrap();
        let m = fit.models[3].unwrap();
        assert!((m.path_loss_exponent - fit.pooled.path_loss_exponent).abs() < 1.0, "{m:?} vs {:?}", fit.pooled);
    }

    #[test]
    fn rejects_bad_input() {
        let good = TruthReading { beacon: 0, receiver: 0, distance_m: 1.0, rssi_dbm: -60.0 };
        let cfg = FromTruthConfig::default();
        assert!(fit_from_truth(&[good, good], 1, 1, &cfg).is_err());
        let bad = [good, good, TruthReading { distance_m: 0.0, ..good }];
        assert!(fit_from_truth(&bad, 1, 1, &cfg).is_err());
        let bad = [good, good, TruthReading { rssi_dbm: f64::NAN, ..good }];
        assert!(fit_from_truth(&bad, 1, 1, &cfg).is_err());
        let bad = [good, good, TruthReading { beacon: 1, ..good }];
        assert!(fit_from_truth(&bad, 1, 1, &cfg).is_err());
        // Every reading at one distance: the exponent is undetermined.
        assert!(matches!(fit_from_truth(&[good, good, good], 1, 1, &cfg), Err(Error::IllConditioned(_))));
        let mut c = cfg;
        c.bounds.path_loss_exponent = (3.0, 2.0);
        assert!(c.validate().is_err());
        c = cfg;
        c.loss = RobustLoss::Huber { k: 0.0 };
        assert!(c.validate().is_err());
    }
}
