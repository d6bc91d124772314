//! Scoring a localizer around a kidnapping (or from an unknown start):
//! when it recovered, how long that took, how good it was afterwards, and
//! what it did while nothing happened.
//!
//! "Recovered" follows the definition: the error fell below a
//! threshold (0.5 m) and stayed there. A run must also keep it there for
//! `min_hold_s` before the data ends, so a brush with the truth in the last
//! second is not a recovery.

use beaconloc::sim::Route;
use beaconloc::PoseEstimate;

/// What a run did after an event at `t_event_s` (a kidnapping, or the
/// start for global localization).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Recovery {
    /// Time of the first estimate from which the error stays below the
    /// threshold to the end, s (`None`: never).
    pub recovered_at_s: Option<f64>,
    /// `recovered_at_s - t_event_s`, s.
    pub time_to_recover_s: Option<f64>,
    /// Mean error from recovery to the end, m.
    pub error_after_m: Option<f64>,
    /// Estimates after the event.
    pub n_after: usize,
}

/// Position error of each estimate against the route's exact true pose at
/// its time (no interpolation across a kidnapping's jump).
pub fn errors_against(route: &Route, poses: &[PoseEstimate]) -> Vec<(f64, f64)> {
    poses
        .iter()
        .filter(|p| p.t_s.is_finite() && p.x_m.is_finite() && p.y_m.is_finite())
        .map(|p| {
            let q = route.pose_at(p.t_s);
            (p.t_s, ((p.x_m - q.x).powi(2) + (p.y_m - q.y).powi(2)).sqrt())
        })
        .collect()
}

/// Scores `errors` (time-sorted `(t, error)`) after `t_event_s`: the
/// earliest estimate after the event from which every later error is below
/// `threshold_m`, provided at least `min_hold_s` of data follow it.
pub fn recovery(errors: &[(f64, f64)], t_event_s: f64, threshold_m: f64, min_hold_s: f64) -> Recovery {
    let after: Vec<(f64, f64)> = errors.iter().copied().filter(|e| e.0 >= t_event_s).collect();
    let none = Recovery { recovered_at_s: None, time_to_recover_s: None, error_after_m: None, n_after: after.len() };
    let Some(&(t_end, _)) = after.last() else { return none };
    // Walk back from the end while the errors stay below the threshold.
    let mut first_good = after.len();
    while first_good > 0 && after[first_good - 1].1 < threshold_m {
        first_good -= 1;
    }
    if first_good == after.len() {
        return none;
    }
    let t_rec = after[first_good].0;
    if t_end - t_rec < min_hold_s {
        return none;
    }
    let tail = &after[first_good..];
    Recovery {
        recovered_at_s: Some(t_rec),
        time_to_recover_s: Some(t_rec - t_event_s),
        error_after_m: Some(tail.iter().map(|e| e.1).sum::<f64>() / tail.len() as f64),
        n_after: after.len(),
    }
}

/// The median of the finite values, with failures (`None`) counted as
/// infinitely slow: `None` when half or more failed.
pub fn median_with_failures(v: &[Option<f64>]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    let mut x: Vec<f64> = v.iter().map(|t| t.unwrap_or(f64::INFINITY)).collect();
    x.sort_by(f64::total_cmp);
    let n = x.len();
    let m = if n % 2 == 1 { x[n / 2] } else { 0.5 * (x[n / 2 - 1] + x[n / 2]) };
    m.is_finite().then_some(m)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovery_is_the_start_of_the_final_good_stretch() {
        let e = [(0.0, 0.1), (10.0, 5.0), (11.0, 0.3), (12.0, 0.9), (13.0, 0.4), (14.0, 0.2), (30.0, 0.1)].to_vec();
        let r = recovery(&e, 10.0, 0.5, 5.0);
        assert_eq!(r.recovered_at_s, Some(13.0));
        assert_eq!(r.time_to_recover_s, Some(3.0));
        assert!((r.error_after_m.unwrap() - (0.4 + 0.2 + 0.1) / 3.0).abs() < 1e-12);
        assert_eq!(r.n_after, 6);
    }

    #[test]
    fn no_recovery_when_the_end_is_bad_or_too_short() {
        let e = [(10.0, 0.1), (20.0, 0.6)].to_vec();
        assert_eq!(recovery(&e, 10.0, 0.5, 0.0).recovered_at_s, None);
        let e = [(10.0, 2.0), (19.0, 0.1), (20.0, 0.1)].to_vec();
        assert_eq!(recovery(&e, 10.0, 0.5, 5.0).recovered_at_s, None, "only 1 s held");
        assert_eq!(recovery(&e, 10.0, 0.5, 1.0).recovered_at_s, Some(19.0));
        assert_eq!(recovery(&[], 0.0, 0.5, 0.0).n_after, 0);
    }

    #[test]
    fn never_lost_recovers_at_once() {
        let e = [(10.0, 0.1), (11.0, 0.1), (20.0, 0.1)].to_vec();
        assert_eq!(recovery(&e, 10.0, 0.5, 5.0).time_to_recover_s, Some(0.0));
    }

    #[test]
    fn medians_count_failures_as_slow() {
        assert_eq!(median_with_failures(&[Some(1.0), Some(3.0), None]), Some(3.0));
        assert_eq!(median_with_failures(&[Some(1.0), None, None]), None);
        assert_eq!(median_with_failures(&[Some(1.0), Some(2.0)]), Some(1.5));
        assert_eq!(median_with_failures(&[]), None);
    }
}
