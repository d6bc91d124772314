//! What a radio map learns from: surveyed points with each beacon's mean
//! RSSI and how often it was heard, from a manual survey
//! (`fingerprints.csv` rows) or from a recording with poses (the robot
//! surveying its own radio while its localization is confident).
//!
//! Requires: finite values (readers validate); rows and samples name
//! beacons by index.

use std::collections::BTreeMap;

use super::gp::{bin_points, TrainPoint, MAX_FIT_POINTS};
use crate::fix::fingerprint::POINT_RESOLUTION_M;
use crate::{FingerprintRow, Point2, RssiSample};

/// One surveyed point.
///
/// Detection is recorded as heard or not at the point, not as a packet
/// rate: the particle filter's evidence is whether a beacon is heard at all
/// within its staleness window (seconds, many advertisements), and a
/// beacon that is heard there at all is heard within it.
#[derive(Debug, Clone, PartialEq)]
pub struct SurveyPoint {
    /// Position, m.
    pub at: Point2,
    /// Per beacon: mean RSSI (dBm) and readings averaged; `None` when the
    /// beacon was not heard there.
    pub rssi: Vec<Option<(f64, u32)>>,
}

impl SurveyPoint {
    /// A point.
    pub fn new(at: Point2, rssi: Vec<Option<(f64, u32)>>) -> Self {
        SurveyPoint { at, rssi }
    }

    /// 1 when beacon `b` was heard here, else 0.
    pub fn heard_rate(&self, b: usize) -> f64 {
        if self.rssi[b].is_some() {
            1.0
        } else {
            0.0
        }
    }
}

/// Groups `fingerprints.csv` rows by point (within
/// [`POINT_RESOLUTION_M`]): per beacon the mean and count.
/// Rows naming a beacon `>= n_beacons` or with non-finite values are
/// skipped and counted (the second value).
pub fn from_fingerprints(rows: &[FingerprintRow], n_beacons: usize) -> (Vec<SurveyPoint>, usize) {
    let key = |r: &FingerprintRow| ((r.x_m / POINT_RESOLUTION_M).round() as i64, (r.y_m / POINT_RESOLUTION_M).round() as i64);
    type Sums = (Point2, Vec<(f64, u32)>);
    let mut by_point: BTreeMap<(i64, i64), Sums> = BTreeMap::new();
    let mut skipped = 0;
    for r in rows {
        if r.beacon >= n_beacons || !r.x_m.is_finite() || !r.y_m.is_finite() || !r.rssi_dbm.is_finite() {
            skipped += 1;
            continue;
        }
        let e = by_point.entry(key(r)).or_insert_with(|| (Point2::new(r.x_m, r.y_m), vec![(0.0, 0); n_beacons]));
        e.1[r.beacon].0 += r.rssi_dbm;
        e.1[r.beacon].1 += 1;
    }
    let points = by_point
        .into_values()
        .map(|(at, v)| SurveyPoint::new(at, v.into_iter().map(|(s, n)| (n > 0).then(|| (s / n as f64, n))).collect()))
        .collect();
    (points, skipped)
}

/// A pose the recording trusts: time and position.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrustedPose {
    /// Time, s.
    pub t_s: f64,
    /// Position, m.
    pub at: Point2,
}

/// Survey points from a recording: the RSSI samples in consecutive windows
/// of `window_s` from the first sample; each window with at least one
/// trusted pose becomes a point at the poses' mean, with each beacon's
/// mean RSSI, heard or not. Windows without a
/// trusted pose, or whose poses spread over more than `max_spread_m`
/// (the robot moved too far to call it one point), are left out.
/// `rssi` and `poses` must be sorted by time. Samples of beacons `>=
/// n_beacons` are ignored.
pub fn from_recording(rssi: &[RssiSample], poses: &[TrustedPose], n_beacons: usize, window_s: f64, max_spread_m: f64) -> Vec<SurveyPoint> {
    let Some(first) = rssi.first() else { return Vec::new() };
    if window_s.is_nan() || window_s <= 0.0 || !window_s.is_finite() {
        return Vec::new();
    }
    let t0 = first.t_s;
    let bin = |t: f64| ((t - t0) / window_s).floor();
    type Window = (Vec<(f64, u32)>, Vec<Point2>);
    let mut windows: BTreeMap<i64, Window> = BTreeMap::new();
    for r in rssi.iter().filter(|r| r.beacon < n_beacons && r.t_s.is_finite() && r.rssi_dbm.is_finite()) {
        let k = bin(r.t_s);
        if k.is_nan() || k.abs() >= 1e15 {
            continue;
        }
        let e = windows.entry(k as i64).or_insert_with(|| (vec![(0.0, 0); n_beacons], Vec::new()));
        e.0[r.beacon].0 += r.rssi_dbm;
        e.0[r.beacon].1 += 1;
    }
    for p in poses.iter().filter(|p| p.t_s.is_finite() && p.at.is_finite()) {
        let k = bin(p.t_s);
        if let Some(e) = (k.abs() < 1e15).then(|| windows.get_mut(&(k as i64))).flatten() {
            e.1.push(p.at);
        }
    }
    windows
        .into_values()
        .filter_map(|(v, ps)| {
            if ps.is_empty() {
                return None;
            }
            let n = ps.len() as f64;
            let at = Point2::new(ps.iter().map(|p| p.x).sum::<f64>() / n, ps.iter().map(|p| p.y).sum::<f64>() / n);
            if ps.iter().any(|p| p.distance(&at) > max_spread_m) {
                return None;
            }
            let rssi = v.into_iter().map(|(s, c)| (c > 0).then(|| (s / c as f64, c))).collect();
            Some(SurveyPoint::new(at, rssi))
        })
        .collect()
}

/// The survey points as `fingerprints.csv` rows (one row per point and
/// heard beacon, the mean RSSI), e.g. to save a self-survey.
pub fn to_fingerprints(points: &[SurveyPoint]) -> Vec<FingerprintRow> {
    points
        .iter()
        .flat_map(|p| p.rssi.iter().enumerate().filter_map(move |(b, r)| r.map(|(v, _)| FingerprintRow { x_m: p.at.x, y_m: p.at.y, beacon: b, rssi_dbm: v })))
        .collect()
}

/// The survey's typical spacing: the median distance from a point to its
/// nearest neighbour (over at most 400 evenly spread points), m; `None`
/// with fewer than 2 points.
pub fn typical_spacing(points: &[SurveyPoint]) -> Option<f64> {
    if points.len() < 2 {
        return None;
    }
    let step = (points.len() / 400).max(1);
    let mut nn: Vec<f64> = points
        .iter()
        .step_by(step)
        .map(|p| points.iter().filter(|q| !std::ptr::eq(*q, p)).map(|q| q.at.distance(&p.at)).fold(f64::INFINITY, f64::min))
        .filter(|d| d.is_finite())
        .collect();
    nn.sort_by(f64::total_cmp);
    nn.get(nn.len() / 2).copied()
}

/// The weakest RSSI the survey reports, minus 1 dB: the receiver's
/// sensitivity as far as the survey tells (-100 dBm when it is empty).
pub fn detection_floor(points: &[SurveyPoint]) -> f64 {
    points.iter().flat_map(|p| p.rssi.iter().flatten().map(|r| r.0)).fold(f64::INFINITY, f64::min).min(-40.0) - 1.0
}

/// Kernel-weighted average of a beacon's detection rate at the surveyed
/// points, blended with a prior probability (Nadaraya-Watson with a
/// pseudo-count).
pub(super) struct HeardSmoother {
    points: Vec<TrainPoint>,
    inv_2l2: f64,
}

/// Weight of the prior probability, in surveyed points.
const PRIOR_WEIGHT: f64 = 0.5;

impl HeardSmoother {
    /// Over `points`' rates for beacon `b`, kernel width `length_m`.
    pub(super) fn new(points: &[SurveyPoint], b: usize, length_m: f64) -> Self {
        let rates: Vec<TrainPoint> = points.iter().map(|p| TrainPoint { at: p.at, value: p.heard_rate(b), count: 1.0 }).collect();
        // Binned like the GP's inputs; the weight of a bin is its points'.
        HeardSmoother { points: bin_points(&rates, MAX_FIT_POINTS), inv_2l2: 0.5 / (length_m * length_m) }
    }

    /// The smoothed rate at `p`, with prior `prior`.
    pub(super) fn at(&self, p: Point2, prior: f64) -> f64 {
        let (mut num, mut den) = (PRIOR_WEIGHT * prior, PRIOR_WEIGHT);
        for t in &self.points {
            let dx = t.at.x - p.x;
            let dy = t.at.y - p.y;
            let w = t.count * crate::pf::fastmath::exp_neg(-(dx * dx + dy * dy) * self.inv_2l2);
            num += w * t.value;
            den += w;
        }
        num / den
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fingerprints_group_by_point_and_count_detections() {
        let row = |x: f64, b: usize, v: f64| FingerprintRow { x_m: x, y_m: 0.0, beacon: b, rssi_dbm: v };
        let rows = vec![row(0.0, 0, -60.0), row(0.0, 0, -62.0), row(0.0, 1, -80.0), row(1.0, 1, -70.0), row(1.0, 5, -70.0), row(f64::NAN, 0, -1.0)];
        let (pts, skipped) = from_fingerprints(&rows, 2);
        assert_eq!(skipped, 2);
        assert_eq!(pts.len(), 2);
        assert_eq!(pts[0].rssi, vec![Some((-61.0, 2)), Some((-80.0, 1))]);
        assert_eq!(pts[0].heard_rate(1), 1.0);
        assert_eq!(pts[1].heard_rate(0), 0.0);
        assert_eq!(pts[1].rssi[0], None);
        assert_eq!(to_fingerprints(&pts).len(), 3);
    }

    #[test]
    fn a_recording_becomes_one_point_per_window_with_a_trusted_pose() {
        let s = |t: f64, b: usize, v: f64| RssiSample { t_s: t, beacon: b, rssi_dbm: v };
        let rssi = vec![s(0.1, 0, -60.0), s(0.5, 0, -64.0), s(1.2, 1, -70.0), s(2.5, 0, -50.0), s(3.5, 0, -55.0)];
        let poses = vec![
            TrustedPose { t_s: 0.2, at: Point2::new(1.0, 1.0) },
            TrustedPose { t_s: 0.8, at: Point2::new(1.2, 1.0) },
            TrustedPose { t_s: 1.5, at: Point2::new(2.0, 1.0) },
            // Window 3 spreads 4 m: left out. Window 2 has no pose.
            TrustedPose { t_s: 3.1, at: Point2::new(0.0, 0.0) },
            TrustedPose { t_s: 3.9, at: Point2::new(4.0, 0.0) },
        ];
        let pts = from_recording(&rssi, &poses, 2, 1.0, 1.0);
        assert_eq!(pts.len(), 2);
        assert!((pts[0].at.x - 1.1).abs() < 1e-12);
        assert_eq!(pts[0].rssi, vec![Some((-62.0, 2)), None]);
        assert_eq!(pts[0].heard_rate(0), 1.0);
        assert_eq!(pts[1].rssi, vec![None, Some((-70.0, 1))]);
        assert!(from_recording(&rssi, &poses, 2, 0.0, 1.0).is_empty());
    }
}
