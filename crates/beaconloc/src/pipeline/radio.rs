//! Which BLE measurement model a run uses when the data offer a choice: a
//! radio map learned from the scenario's survey, or the path-loss model.
//!
//! The survey decides, never the run being scored: a map is fitted on the
//! survey ([`crate::radiomap::RssiMap::fit`]) and both models predict
//! held-out blocks of the survey ([`crate::radiomap::cross_validate`]); the
//! map is used only when it predicts them better. [`ModelChoice::summary`]
//! says what was chosen and why, for the user's stderr.

use std::sync::Arc;

use super::config::LocateConfig;
use crate::error::Result;
use crate::pf::measurement::OUTLIER_SPAN_DB;
use crate::radiomap::{cross_validate, survey, Comparison, MapConfig, RssiMap};
use crate::{PathLossModel, Scenario};

/// The measurement model chosen for a run.
#[derive(Debug, Clone)]
pub struct ModelChoice {
    /// The radio map to use; `None`: the path-loss model.
    pub map: Option<Arc<RssiMap>>,
    /// The held-out comparison that decided (none without a survey).
    pub comparison: Option<Comparison>,
    /// One line for the user: which model and why.
    pub summary: String,
}

/// Fits a radio map on `s.fingerprints` and keeps it when it predicts
/// held-out survey readings better than `models` do. No survey: the
/// path-loss model. Errors: only a survey that cannot be fitted at all
/// (non-finite values a reader would have refused).
pub fn choose_model(s: &Scenario, models: &[PathLossModel], cfg: &LocateConfig) -> Result<ModelChoice> {
    if s.fingerprints.is_empty() {
        return Ok(ModelChoice { map: None, comparison: None, summary: "path loss (no survey in fingerprints.csv)".into() });
    }
    let (points, _skipped) = survey::from_fingerprints(&s.fingerprints, s.beacons.len());
    let map = RssiMap::fit(&s.beacons, models, &points, &MapConfig::default())?;
    let (sigma, eps) = cfg.pf.rssi_spread_and_outlier(cfg.sigma_db);
    let c = cross_validate(&s.beacons, models, &points, &map, sigma, eps, OUTLIER_SPAN_DB)?;
    let why = format!(
        "held-out survey log-likelihood {:.2} vs {:.2} for path loss, {} readings at {} points",
        c.map_lpd, c.path_loss_lpd, c.n, points.len()
    );
    Ok(if c.map_wins() {
        ModelChoice { summary: format!("radio map from the survey ({}; {why})", describe(&map)), map: Some(Arc::new(map)), comparison: Some(c) }
    } else {
        ModelChoice { map: None, comparison: Some(c), summary: format!("path loss (the survey's radio map predicts held-out readings no better: {why})") }
    })
}

/// The kernels and length scales of a fitted map, e.g. `GP matern32,
/// length 1.5-3 m`.
pub fn describe(map: &RssiMap) -> String {
    let hypers: Vec<_> = map.fits.iter().filter_map(|f| f.hyper).collect();
    if hypers.is_empty() {
        return "path-loss prior only".into();
    }
    let mut kernels: Vec<&str> = hypers.iter().map(|h| h.kernel.name()).collect();
    kernels.sort_unstable();
    kernels.dedup();
    let lo = hypers.iter().map(|h| h.length_m).fold(f64::INFINITY, f64::min);
    let hi = hypers.iter().map(|h| h.length_m).fold(f64::NEG_INFINITY, f64::max);
    let len = if (hi - lo).abs() < 1e-9 { format!("{lo} m") } else { format!("{lo}-{hi} m") };
    format!("GP {}, length {len}, {:.2} m cells", kernels.join("/"), map.resolution_m)
}
