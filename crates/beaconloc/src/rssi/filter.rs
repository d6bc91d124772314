//! Per-beacon RSSI filters (thesis chapter 2.2 and eq. 4.1-4.5) and a bank
//! holding one filter per beacon with a staleness window.
//!
//! Every filter implements the one-method-plus-accessors [`RssiFilter`]
//! trait, so a user can plug in their own. [`FilterSpec`] is the textual,
//! validated form used by the CLI and method labels (`"ma5"`, `"ab"`), and
//! [`FilterBank`] routes samples to the filter of their beacon.

use std::fmt;
use std::str::FromStr;

use crate::error::{finite, positive, Error, Result};

/// A filter that smooths one beacon's RSSI stream.
///
/// Requires samples in time order with finite values; [`FilterBank`] checks
/// both before calling. A filter given a non-finite sample ignores it (its
/// state is unchanged) and returns its current estimate, or the sample itself
/// when it has none yet; a sample older than the previous one is treated as
/// simultaneous with it.
///
/// Reference: thesis section 4.2.2 (the strategy pattern of `rssi2distance`).
pub trait RssiFilter: Send {
    /// Feeds the sample `rssi_dbm` received at `t_s` and returns the new
    /// filtered value, dBm.
    fn update(&mut self, t_s: f64, rssi_dbm: f64) -> f64;
    /// The current filtered value, or `None` before the first sample.
    fn value(&self) -> Option<f64>;
    /// Forgets every sample, as if newly built.
    fn reset(&mut self);
}

/// Ignored non-finite sample: the current estimate, or the sample itself.
fn ignored(value: Option<f64>, rssi_dbm: f64) -> f64 {
    value.unwrap_or(rssi_dbm)
}

/// No filtering: the most recent sample (the thesis's `recent` strategy).
///
/// Reference: thesis section 4.2.2, filter 1.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Recent {
    last_dbm: Option<f64>,
}

impl Recent {
    /// An empty filter.
    pub fn new() -> Self {
        Self::default()
    }
}

impl RssiFilter for Recent {
    fn update(&mut self, _t_s: f64, rssi_dbm: f64) -> f64 {
        if !rssi_dbm.is_finite() {
            return ignored(self.last_dbm, rssi_dbm);
        }
        self.last_dbm = Some(rssi_dbm);
        rssi_dbm
    }
    fn value(&self) -> Option<f64> {
        self.last_dbm
    }
    fn reset(&mut self) {
        self.last_dbm = None;
    }
}

/// Largest moving-average window accepted, samples: a bound so that a typo
/// on the command line cannot allocate gigabytes.
pub const MAX_MOVING_AVERAGE_N: usize = 10_000;

/// Simple moving average of the last `n` samples (thesis eq. 4.1, `n = 5`).
///
/// Requires `1 <= n <=` [`MAX_MOVING_AVERAGE_N`]. The window counts samples,
/// not seconds, as in the thesis; before `n` samples have arrived it
/// averages those it has. The ring buffer is allocated once, in
/// [`MovingAverage::new`].
///
/// Reference: thesis eq. 4.1.
///
/// ```
/// use beaconloc::rssi::filter::{MovingAverage, RssiFilter};
/// let mut f = MovingAverage::new(2).unwrap();
/// f.update(0.0, -60.0);
/// assert_eq!(f.update(1.0, -70.0), -65.0);
/// assert_eq!(f.update(2.0, -80.0), -75.0);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct MovingAverage {
    window: Box<[f64]>,
    next: usize,
    len: usize,
}

impl MovingAverage {
    /// The thesis's window length.
    pub const DEFAULT_N: usize = 5;

    /// A moving average over `n` samples.
    pub fn new(n: usize) -> Result<Self> {
        if n == 0 || n > MAX_MOVING_AVERAGE_N {
            return Err(Error::InvalidParameter {
                name: "moving_average_n",
                value: n.to_string(),
                why: "must be in 1..=10000",
            });
        }
        Ok(Self { window: vec![0.0; n].into_boxed_slice(), next: 0, len: 0 })
    }

    /// The window length, samples.
    pub fn n(&self) -> usize {
        self.window.len()
    }

    fn mean(&self) -> Option<f64> {
        // Summing the window afresh (instead of keeping a running sum) keeps
        // rounding error from accumulating over hours of samples.
        (self.len > 0).then(|| self.window[..self.len].iter().sum::<f64>() / self.len as f64)
    }
}

impl RssiFilter for MovingAverage {
    fn update(&mut self, _t_s: f64, rssi_dbm: f64) -> f64 {
        if !rssi_dbm.is_finite() {
            return ignored(self.mean(), rssi_dbm);
        }
        self.window[self.next] = rssi_dbm;
        self.next = (self.next + 1) % self.window.len();
        self.len = (self.len + 1).min(self.window.len());
        self.mean().unwrap_or(rssi_dbm)
    }
    fn value(&self) -> Option<f64> {
        self.mean()
    }
    fn reset(&mut self) {
        self.next = 0;
        self.len = 0;
    }
}

/// The thesis's "probabilistic" filter: an alpha-beta (g-h) tracker of the
/// RSSI and its rate of change (thesis eq. 4.2-4.5).
///
/// `P_est = P_pred + a (P_k - P_pred)`, `V_est = V_pred + (b / Ts)(P_k - P_pred)`,
/// `P_pred(k+1) = P_est + V_est Ts`, `V_pred(k+1) = V_est`. `Ts` is the real
/// time since this beacon's previous sample (BLE reception is irregular),
/// bounded below by `min_ts_s` so that two samples in the same instant do not
/// divide by zero. The first sample sets `P_est` to itself and `V_est = 0`.
///
/// Requires `0 < a <= 1` and `0 <= b < 2` (the fixed-rate alpha-beta filter
/// is stable for `0 < a <= 1`, `0 < b`, `4 - 2a - b > 0`; `b < 2` satisfies
/// the last for every `a`; `b = 0` is plain exponential smoothing),
/// `min_ts_s > 0`, `max_rate_db_per_s > 0`.
///
/// With irregular `Ts` the fixed-rate stability argument no longer holds: a
/// rate learnt over a 10 ms gap (gain `b / 0.01`) and then extrapolated over
/// a 3 s gap multiplies the error each time, and alternating gaps make the
/// filter diverge. The rate is therefore clamped to `±max_rate_db_per_s`
/// (default [`AlphaBeta::DEFAULT_MAX_RATE_DB_PER_S`], above what a robot
/// moving at 1 m/s half a metre from a beacon produces), which bounds the
/// error for any sequence of gaps. At the thesis's regular 1 s sampling the
/// clamp never acts.
///
/// Reference: thesis eq. 4.2-4.5; "settings 1" a = 0.35, b = 0.02 and
/// "settings 2" a = 0.15, b = 0.005 (section 5.4).
///
/// ```
/// use beaconloc::rssi::filter::{AlphaBeta, RssiFilter};
/// let mut f = AlphaBeta::new(0.35, 0.02).unwrap();
/// assert_eq!(f.update(0.0, -59.0), -59.0);
/// let v = f.update(1.0, -65.0);
/// assert!(v < -59.0 && v > -65.0);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct AlphaBeta {
    a: f64,
    b: f64,
    min_ts_s: f64,
    max_rate_db_per_s: f64,
    state: Option<AlphaBetaState>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct AlphaBetaState {
    t_s: f64,
    p_est_dbm: f64,
    v_est_db_per_s: f64,
}

impl AlphaBeta {
    /// The thesis's chosen "settings 1" a.
    pub const DEFAULT_A: f64 = 0.35;
    /// The thesis's chosen "settings 1" b.
    pub const DEFAULT_B: f64 = 0.02;
    /// Default lower bound on `Ts`, s.
    pub const DEFAULT_MIN_TS_S: f64 = 0.01;
    /// Default bound on the estimated RSSI rate, dB/s.
    pub const DEFAULT_MAX_RATE_DB_PER_S: f64 = 20.0;

    /// A filter with gains `a`, `b` and the default `min_ts_s` and rate bound.
    pub fn new(a: f64, b: f64) -> Result<Self> {
        validate_alpha_beta(a, b)?;
        Ok(Self {
            a,
            b,
            min_ts_s: Self::DEFAULT_MIN_TS_S,
            max_rate_db_per_s: Self::DEFAULT_MAX_RATE_DB_PER_S,
            state: None,
        })
    }

    /// The same filter with another lower bound on `Ts`, s (`> 0`).
    pub fn with_min_ts_s(mut self, min_ts_s: f64) -> Result<Self> {
        self.min_ts_s = positive("min_ts_s", min_ts_s)?;
        Ok(self)
    }

    /// The same filter with another bound on the RSSI rate, dB/s (`> 0`).
    pub fn with_max_rate_db_per_s(mut self, max_rate_db_per_s: f64) -> Result<Self> {
        self.max_rate_db_per_s = positive("max_rate_db_per_s", max_rate_db_per_s)?;
        Ok(self)
    }

    /// The gains `(a, b)`.
    pub fn gains(&self) -> (f64, f64) {
        (self.a, self.b)
    }

    /// The estimated rate of change of the RSSI, dB/s, once started.
    pub fn rate_db_per_s(&self) -> Option<f64> {
        self.state.map(|s| s.v_est_db_per_s)
    }
}

fn validate_alpha_beta(a: f64, b: f64) -> Result<()> {
    finite("alpha_beta_a", a)?;
    finite("alpha_beta_b", b)?;
    if !(a > 0.0 && a <= 1.0) {
        return Err(Error::InvalidParameter { name: "alpha_beta_a", value: a.to_string(), why: "must be in (0, 1]" });
    }
    if !(0.0..2.0).contains(&b) {
        return Err(Error::InvalidParameter { name: "alpha_beta_b", value: b.to_string(), why: "must be in [0, 2)" });
    }
    Ok(())
}

impl RssiFilter for AlphaBeta {
    fn update(&mut self, t_s: f64, rssi_dbm: f64) -> f64 {
        if !rssi_dbm.is_finite() || !t_s.is_finite() {
            return ignored(self.value(), rssi_dbm);
        }
        let next = match self.state {
            None => AlphaBetaState { t_s, p_est_dbm: rssi_dbm, v_est_db_per_s: 0.0 },
            Some(s) => {
                let ts = (t_s - s.t_s).max(self.min_ts_s);
                let p_pred = s.p_est_dbm + s.v_est_db_per_s * ts;
                let residual = rssi_dbm - p_pred;
                let v_est = (s.v_est_db_per_s + self.b / ts * residual)
                    .clamp(-self.max_rate_db_per_s, self.max_rate_db_per_s);
                AlphaBetaState { t_s: t_s.max(s.t_s), p_est_dbm: p_pred + self.a * residual, v_est_db_per_s: v_est }
            }
        };
        self.state = Some(next);
        next.p_est_dbm
    }
    fn value(&self) -> Option<f64> {
        self.state.map(|s| s.p_est_dbm)
    }
    fn reset(&mut self) {
        self.state = None;
    }
}

/// A scalar Kalman filter with a random-walk RSSI state: the process
/// variance grows by `process_noise_db2_per_s * dt` between samples, with
/// `dt` the real time since the previous sample.
///
/// Requires `process_noise_db2_per_s > 0` and `measurement_noise_db2 > 0`.
/// The first sample sets the state to itself with variance
/// `measurement_noise_db2`. The ratio of the two noises sets the lag: a
/// larger process noise follows steps faster and smooths less.
///
/// Reference: thesis chapter 2.2 (the Kalman filter named there);
/// Probabilistic Robotics, p. 42 (Table 3.1), in one dimension.
///
/// ```
/// use beaconloc::rssi::filter::{Kalman1D, RssiFilter};
/// let mut f = Kalman1D::new(1.0, 9.0).unwrap();
/// f.update(0.0, -60.0);
/// let v = f.update(1.0, -66.0);
/// assert!(v < -60.0 && v > -66.0);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Kalman1D {
    q_db2_per_s: f64,
    r_db2: f64,
    state: Option<KalmanState>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct KalmanState {
    t_s: f64,
    mean_dbm: f64,
    var_db2: f64,
}

impl Kalman1D {
    /// Default process noise, dB²/s.
    pub const DEFAULT_Q: f64 = 1.0;
    /// Default measurement noise, dB² (3 dB standard deviation, the order of
    /// the thesis's stationary swings, section 5.2).
    pub const DEFAULT_R: f64 = 9.0;

    /// A filter with process noise `q` (dB²/s) and measurement noise `r` (dB²).
    pub fn new(process_noise_db2_per_s: f64, measurement_noise_db2: f64) -> Result<Self> {
        positive("kalman_q", process_noise_db2_per_s)?;
        positive("kalman_r", measurement_noise_db2)?;
        Ok(Self { q_db2_per_s: process_noise_db2_per_s, r_db2: measurement_noise_db2, state: None })
    }

    /// The posterior variance of the filtered RSSI, dB², once started.
    pub fn variance_db2(&self) -> Option<f64> {
        self.state.map(|s| s.var_db2)
    }
}

impl RssiFilter for Kalman1D {
    fn update(&mut self, t_s: f64, rssi_dbm: f64) -> f64 {
        if !rssi_dbm.is_finite() || !t_s.is_finite() {
            return ignored(self.value(), rssi_dbm);
        }
        let next = match self.state {
            None => KalmanState { t_s, mean_dbm: rssi_dbm, var_db2: self.r_db2 },
            Some(s) => {
                let dt = (t_s - s.t_s).max(0.0);
                let prior_var = s.var_db2 + self.q_db2_per_s * dt;
                let gain = prior_var / (prior_var + self.r_db2);
                KalmanState {
                    t_s: t_s.max(s.t_s),
                    mean_dbm: s.mean_dbm + gain * (rssi_dbm - s.mean_dbm),
                    var_db2: (1.0 - gain) * prior_var,
                }
            }
        };
        self.state = Some(next);
        next.mean_dbm
    }
    fn value(&self) -> Option<f64> {
        self.state.map(|s| s.mean_dbm)
    }
    fn reset(&mut self) {
        self.state = None;
    }
}

/// A filter choice in textual, validated form.
///
/// Parses (case-insensitively) `recent`; `moving-average`, `ma`,
/// `moving_average` (N = 5), `moving-average:N`, `maN`; `alpha-beta`, `ab`,
/// `probabilistic` (a = 0.35, b = 0.02), `alpha-beta:A:B`, `ab:A:B`;
/// `kalman` (Q = 1, R = 9), `kalman:Q:R`. [`Display`](fmt::Display) writes the
/// long form with every parameter, which parses back to the same value.
///
/// Reference: thesis section 4.2.2 (filter names `recent`, `moving_average`,
/// `probabilistic`) and section 5.4 (the alpha-beta settings).
///
/// ```
/// use beaconloc::rssi::filter::FilterSpec;
/// let s: FilterSpec = "ab:0.15:0.005".parse().unwrap();
/// assert_eq!(s, FilterSpec::AlphaBeta { a: 0.15, b: 0.005 });
/// assert_eq!(s.to_string(), "alpha-beta:0.15:0.005");
/// assert_eq!("ma".parse::<FilterSpec>().unwrap().label(), "ma5");
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FilterSpec {
    /// [`Recent`].
    Recent,
    /// [`MovingAverage`] over `n` samples.
    MovingAverage {
        /// Window length, samples.
        n: usize,
    },
    /// [`AlphaBeta`] with gains `a`, `b`.
    AlphaBeta {
        /// Position gain.
        a: f64,
        /// Rate gain.
        b: f64,
    },
    /// [`Kalman1D`] with process noise `q` (dB²/s) and measurement noise `r` (dB²).
    Kalman {
        /// Process noise, dB²/s.
        q: f64,
        /// Measurement noise, dB².
        r: f64,
    },
}

const FILTER_FORMS: &str = "recent, moving-average[:N] (ma, maN), alpha-beta[:A:B] (ab), kalman[:Q:R]";

impl Default for FilterSpec {
    /// The thesis's chosen filter: alpha-beta "settings 1".
    fn default() -> Self {
        FilterSpec::AlphaBeta { a: AlphaBeta::DEFAULT_A, b: AlphaBeta::DEFAULT_B }
    }
}

impl FilterSpec {
    /// Checks the parameters, with the same rules as the filters' constructors.
    pub fn validate(&self) -> Result<()> {
        self.build().map(|_| ())
    }

    /// A new, empty filter of this kind.
    pub fn build(&self) -> Result<Box<dyn RssiFilter>> {
        Ok(match *self {
            FilterSpec::Recent => Box::new(Recent::new()),
            FilterSpec::MovingAverage { n } => Box::new(MovingAverage::new(n)?),
            FilterSpec::AlphaBeta { a, b } => Box::new(AlphaBeta::new(a, b)?),
            FilterSpec::Kalman { q, r } => Box::new(Kalman1D::new(q, r)?),
        })
    }

    /// A short name for method labels: `recent`, `ma5`, `ab`, `kalman`;
    /// non-default gains are appended (`ab0.15-0.005`, `kalman2-4`).
    pub fn label(&self) -> String {
        match *self {
            FilterSpec::Recent => "recent".to_string(),
            FilterSpec::MovingAverage { n } => format!("ma{n}"),
            FilterSpec::AlphaBeta { a, b } if a == AlphaBeta::DEFAULT_A && b == AlphaBeta::DEFAULT_B => "ab".to_string(),
            FilterSpec::AlphaBeta { a, b } => format!("ab{a}-{b}"),
            FilterSpec::Kalman { q, r } if q == Kalman1D::DEFAULT_Q && r == Kalman1D::DEFAULT_R => "kalman".to_string(),
            FilterSpec::Kalman { q, r } => format!("kalman{q}-{r}"),
        }
    }
}

impl fmt::Display for FilterSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // f64's Display is the shortest string that parses back exactly,
        // which makes the round trip lossless.
        match *self {
            FilterSpec::Recent => f.write_str("recent"),
            FilterSpec::MovingAverage { n } => write!(f, "moving-average:{n}"),
            FilterSpec::AlphaBeta { a, b } => write!(f, "alpha-beta:{a}:{b}"),
            FilterSpec::Kalman { q, r } => write!(f, "kalman:{q}:{r}"),
        }
    }
}

fn parse_number<T: FromStr>(name: &'static str, s: &str) -> Result<T> {
    s.trim().parse().map_err(|_| Error::InvalidParameter { name, value: s.to_string(), why: "not a number" })
}

impl FromStr for FilterSpec {
    type Err = Error;

    fn from_str(s: &str) -> Result<Self> {
        let lower = s.trim().to_ascii_lowercase();
        let mut parts = lower.split(':');
        let head = parts.next().unwrap_or("");
        let args: Vec<&str> = parts.collect();
        let unknown = || Error::UnknownChoice { kind: "filter", given: s.to_string(), valid: FILTER_FORMS.into() };
        let spec = match (head, args.as_slice()) {
            ("recent", []) => FilterSpec::Recent,
            ("moving-average" | "moving_average" | "ma", []) => FilterSpec::MovingAverage { n: MovingAverage::DEFAULT_N },
            ("moving-average" | "moving_average" | "ma", [n]) => FilterSpec::MovingAverage { n: parse_number("moving_average_n", n)? },
            ("alpha-beta" | "ab" | "probabilistic", []) => FilterSpec::default(),
            ("alpha-beta" | "ab" | "probabilistic", [a, b]) => {
                FilterSpec::AlphaBeta { a: parse_number("alpha_beta_a", a)?, b: parse_number("alpha_beta_b", b)? }
            }
            ("kalman", []) => FilterSpec::Kalman { q: Kalman1D::DEFAULT_Q, r: Kalman1D::DEFAULT_R },
            ("kalman", [q, r]) => FilterSpec::Kalman { q: parse_number("kalman_q", q)?, r: parse_number("kalman_r", r)? },
            (h, []) if h.len() > 2 && h.starts_with("ma") && h[2..].bytes().all(|c| c.is_ascii_digit()) => {
                FilterSpec::MovingAverage { n: parse_number("moving_average_n", &h[2..])? }
            }
            _ => return Err(unknown()),
        };
        spec.validate()?;
        Ok(spec)
    }
}

/// One beacon's current filtered RSSI, from [`FilterBank::current`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilteredRssi {
    /// Beacon index (into `Scenario::beacons`).
    pub beacon: usize,
    /// Filtered RSSI, dBm.
    pub rssi_dbm: f64,
    /// When the beacon's last accepted sample was received, s.
    pub last_heard_t_s: f64,
}

/// One filter per beacon, with a staleness window.
///
/// Requires a valid [`FilterSpec`] and `max_age_s > 0` (finite). A beacon not
/// heard for more than `max_age_s` is out of range: [`FilterBank::current`]
/// leaves it out, and its filter is reset, so that it restarts from its next
/// sample instead of blending in a value from long ago (the thesis's
/// `beacon_listener` drops old entries the same way, section 4.2.1).
///
/// Samples of one beacon must come in time order. A sample older than that
/// beacon's last accepted one is dropped, not an error (BLE stacks and bag
/// replays reorder a few packets); [`FilterBank::dropped_out_of_order`]
/// counts them. Equal times are accepted.
///
/// Reference: thesis section 4.2.2 (`rssi2distance`).
///
/// ```
/// use beaconloc::rssi::filter::{FilterBank, FilterSpec};
/// let mut bank = FilterBank::new(FilterSpec::Recent, 2, 5.0).unwrap();
/// bank.push(1, 0.0, -70.0).unwrap();
/// assert_eq!(bank.current(3.0).len(), 1);
/// assert!(bank.current(6.0).is_empty());
/// ```
pub struct FilterBank {
    spec: FilterSpec,
    max_age_s: f64,
    filters: Vec<Box<dyn RssiFilter>>,
    last_heard_t_s: Vec<Option<f64>>,
    dropped_out_of_order: u64,
}

impl fmt::Debug for FilterBank {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("FilterBank")
            .field("spec", &self.spec)
            .field("max_age_s", &self.max_age_s)
            .field("last_heard_t_s", &self.last_heard_t_s)
            .field("dropped_out_of_order", &self.dropped_out_of_order)
            .finish_non_exhaustive()
    }
}

impl FilterBank {
    /// A bank of `n_beacons` empty filters built from `spec`.
    pub fn new(spec: FilterSpec, n_beacons: usize, max_age_s: f64) -> Result<Self> {
        positive("max_age_s", max_age_s)?;
        let filters = (0..n_beacons).map(|_| spec.build()).collect::<Result<Vec<_>>>()?;
        Ok(Self { spec, max_age_s, filters, last_heard_t_s: vec![None; n_beacons], dropped_out_of_order: 0 })
    }

    /// The filter kind.
    pub fn spec(&self) -> FilterSpec {
        self.spec
    }

    /// Number of beacons.
    pub fn n_beacons(&self) -> usize {
        self.filters.len()
    }

    /// The staleness window, s.
    pub fn max_age_s(&self) -> f64 {
        self.max_age_s
    }

    /// Feeds a sample of `beacon` and returns its filtered RSSI, dBm.
    ///
    /// Errors on a non-finite time or RSSI and on a beacon index out of
    /// range. A sample older than the beacon's last one is dropped (counted
    /// in [`FilterBank::dropped_out_of_order`]) and the unchanged filtered
    /// value is returned.
    pub fn push(&mut self, beacon: usize, t_s: f64, rssi_dbm: f64) -> Result<f64> {
        finite("t_s", t_s)?;
        finite("rssi_dbm", rssi_dbm)?;
        if beacon >= self.filters.len() {
            return Err(Error::InvalidParameter {
                name: "beacon",
                value: beacon.to_string(),
                why: "beacon index out of range",
            });
        }
        let filter = &mut self.filters[beacon];
        if let Some(last) = self.last_heard_t_s[beacon] {
            if t_s < last {
                if let Some(v) = filter.value() {
                    self.dropped_out_of_order += 1;
                    return Ok(v);
                }
            } else if t_s - last > self.max_age_s {
                filter.reset();
            }
        }
        self.last_heard_t_s[beacon] = Some(t_s);
        Ok(filter.update(t_s, rssi_dbm))
    }

    /// The beacons heard within `max_age_s` before `t_s`, in index order.
    ///
    /// A beacon whose last sample is later than `t_s` is included (its age
    /// is negative, not stale).
    pub fn current(&self, t_s: f64) -> Vec<FilteredRssi> {
        self.iter_fresh(t_s).collect()
    }

    /// The filtered RSSI of every beacon at `t_s` (`None`: stale or never
    /// heard), the shape [`crate::fix::fingerprint::locate`] takes.
    pub fn current_vector(&self, t_s: f64) -> Vec<Option<f64>> {
        let mut out = vec![None; self.filters.len()];
        for r in self.iter_fresh(t_s) {
            out[r.beacon] = Some(r.rssi_dbm);
        }
        out
    }

    /// Resets the filters of the beacons stale at `t_s`, and forgets when
    /// they were last heard. [`FilterBank::push`] does this for the beacon
    /// it is given; call this to release stale state eagerly.
    pub fn expire(&mut self, t_s: f64) {
        for (filter, last) in self.filters.iter_mut().zip(self.last_heard_t_s.iter_mut()) {
            if last.is_some_and(|l| t_s - l > self.max_age_s) {
                filter.reset();
                *last = None;
            }
        }
    }

    /// Resets every filter.
    pub fn reset(&mut self) {
        self.filters.iter_mut().for_each(|f| f.reset());
        self.last_heard_t_s.iter_mut().for_each(|l| *l = None);
    }

    /// How many samples were dropped for being older than their beacon's
    /// last accepted sample.
    pub fn dropped_out_of_order(&self) -> u64 {
        self.dropped_out_of_order
    }

    fn iter_fresh(&self, t_s: f64) -> impl Iterator<Item = FilteredRssi> + '_ {
        self.filters.iter().zip(&self.last_heard_t_s).enumerate().filter_map(move |(beacon, (filter, last))| {
            let last = (*last)?;
            if t_s - last > self.max_age_s {
                return None;
            }
            Some(FilteredRssi { beacon, rssi_dbm: filter.value()?, last_heard_t_s: last })
        })
    }
}
