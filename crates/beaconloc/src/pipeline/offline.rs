//! The offline localization pipeline: a time-ordered [`Scenario`] in, pose
//! estimates out, for every method the crate has.
//!
//! It feeds the scenario's samples in time order to the streaming
//! [`OnlineLocator`], the engine the live scanner, the replay and the ROS 2
//! node use too, so offline and live give the same poses. Per beacon, RSSI
//! goes through a [`crate::FilterBank`] (with its staleness window), then:
//! - trilateration and fingerprinting produce one fix every `period_s`
//!   from the beacons heard within `window_s`;
//! - the particle filter predicts on every odometry sample that passes the
//!   [`crate::pf::UpdateGate`] (or every `period_s` with a random walk when
//!   there is no odometry) and weighs with the beacons heard since its last
//!   update.
//!
//! Pure: progress goes to a [`LocateObserver`], not to a terminal.

use super::config::{LocateConfig, LocateStats, Method};
use super::merge::{merge, Event};
use super::online::OnlineLocator;
use crate::error::{Error, Result};
use crate::{PathLossModel, PoseEstimate, Scenario};

/// Progress of a long run, for a progress bar (observers instead of prints).
pub trait LocateObserver {
    /// `done_s` of `total_s` seconds of data processed.
    fn progress(&mut self, done_s: f64, total_s: f64);
}

/// An observer that ignores everything.
impl LocateObserver for () {
    fn progress(&mut self, _done_s: f64, _total_s: f64) {}
}

/// Runs `method` over the scenario. `models` gives each beacon's path-loss
/// model (see [`super::resolve_models`]).
pub fn locate<O: LocateObserver>(
    s: &Scenario,
    method: Method,
    models: &[PathLossModel],
    cfg: &LocateConfig,
    observer: &mut O,
) -> Result<(Vec<PoseEstimate>, LocateStats)> {
    cfg.validate()?;
    if models.len() != s.beacons.len() {
        return Err(Error::InvalidParameter {
            name: "models",
            value: models.len().to_string(),
            why: "need one path-loss model per beacon",
        });
    }
    if s.rssi.is_empty() {
        return Err(Error::NotEnoughData("no RSSI samples for known beacons".into()));
    }
    // Readers sort by time (and count what they reordered); a scenario built
    // in code must be sorted too, or time would run backwards in the filters.
    let backwards = |a: f64, b: f64| a.is_nan() || b.is_nan() || a > b;
    if s.rssi.windows(2).any(|w| backwards(w[0].t_s, w[1].t_s)) {
        return Err(Error::InvalidParameter { name: "rssi", value: "unsorted".into(), why: "samples must be sorted by time" });
    }
    if s.odom.windows(2).any(|w| backwards(w[0].t_s, w[1].t_s)) {
        return Err(Error::InvalidParameter { name: "odom", value: "unsorted".into(), why: "samples must be sorted by time" });
    }
    let mut loc = OnlineLocator::new(&s.beacons, models, &s.fingerprints, method, cfg, !s.odom.is_empty())?;
    let t_first = s.rssi[0].t_s;
    let t_last = s.rssi[s.rssi.len() - 1].t_s;
    let total = t_last - t_first;
    let mut out = Vec::new();
    for (k, e) in merge(&s.rssi, &s.odom).enumerate() {
        match e {
            Event::Rssi(r) => loc.push_rssi(r, &mut out),
            Event::Odom(o) => loc.push_odom(o, &mut out),
        }
        if k % 1024 == 0 || matches!(e, Event::Odom(_)) {
            observer.progress((e.t_s() - t_first).clamp(0.0, total), total);
        }
    }
    loc.advance(t_last, &mut out);
    observer.progress(total, total);
    Ok((out, loc.stats()))
}
