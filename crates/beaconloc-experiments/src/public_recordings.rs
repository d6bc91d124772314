//! Accuracy on public recordings (what `beaconloc bench-dataset` prints):
//! beaconloc's estimators beside naive baselines, on data imported from the
//! UJI BLE RSS database and the Danis et al. tracks.
//!
//! - [`uji_benchmark`]: fingerprinting on the upstream benchmark split.
//!   beaconloc's kNN and weighted kNN on two radio maps (mean per surveyed
//!   point, the thesis's 3.1; every scan its own reference), one map per
//!   transmit power when beacons used several, per phone, and leave one
//!   phone out with and without the phones' offsets (fitted as
//!   `calibrate --from-truth` does, on the training scans only), beside a
//!   [`NaiveKnn`] on raw RSSI.
//! - [`danis_track`]: leave one track out. Path-loss models calibrated from
//!   truth on the other tracks (per receiver, and one pooled model),
//!   trilateration and the particle filter on the held-out track, beside a
//!   [`NaiveKnn`] whose radio map is the other tracks' 1-s windows
//!   ([`windows`]).
//!
//! Requires the data in core types: the caller reads the files (the
//! importers of `beaconloc-io`) and converts a survey's scans into
//! [`SurveyScan`]s.
//!
//! ```
//! use beaconloc::Point2;
//! use beaconloc_experiments::public_recordings::NaiveKnn;
//!
//! let reference = vec![
//!     (vec![Some(-50.0), None], Point2::new(0.0, 0.0)),
//!     (vec![None, Some(-50.0)], Point2::new(4.0, 0.0)),
//! ];
//! let knn = NaiveKnn { reference, k: 1, missing_dbm: -100.0 };
//! assert_eq!(knn.locate(&[Some(-55.0), None]), Point2::new(0.0, 0.0));
//! ```

use std::collections::BTreeMap;

use beaconloc::rssi::calibration::from_truth::{fit_from_truth, readings_from_truth, FromTruthConfig, FromTruthFit, TruthReading};
use beaconloc::fix::fingerprint::{self, KnnConfig, RadioMap};
use beaconloc::pipeline::{self, LocateConfig, Method};
use beaconloc::pipeline::metrics::{self, ErrorStats};
use beaconloc::fix::trilat::Solver;
use beaconloc::{FingerprintRow, PathLossModel, Point2, Scenario};
use beaconloc::radiomap::survey::{self, TrustedPose};
use beaconloc::radiomap::{cross_validate, MapConfig, RssiMap};

use crate::Result;

/// The naive baseline: every reference a fingerprint, Euclidean distance
/// on raw RSSI with a beacon not heard counted as `missing_dbm`, the mean
/// position of the `k` nearest (ties to the earlier reference).
#[derive(Debug, Clone, PartialEq)]
pub struct NaiveKnn {
    /// RSSI per beacon (`None`: not heard) and where it was taken.
    pub reference: Vec<(Vec<Option<f64>>, Point2)>,
    /// Neighbours averaged.
    pub k: usize,
    /// RSSI of a beacon not heard, dBm.
    pub missing_dbm: f64,
}

impl NaiveKnn {
    /// The estimate for the RSSI vector `query` (NaN without references).
    pub fn locate(&self, query: &[Option<f64>]) -> Point2 {
        let v = |o: Option<f64>| o.unwrap_or(self.missing_dbm);
        let mut d: Vec<(f64, usize)> = self
            .reference
            .iter()
            .enumerate()
            .map(|(i, (r, _))| (r.iter().zip(query).map(|(a, b)| (v(*a) - v(*b)).powi(2)).sum::<f64>(), i))
            .collect();
        d.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let k = d.len().min(self.k);
        let (sx, sy) = d[..k].iter().fold((0.0, 0.0), |(x, y), &(_, i)| (x + self.reference[i].1.x, y + self.reference[i].1.y));
        Point2::new(sx / k as f64, sy / k as f64)
    }
}

// ------------------------------------------------------------------ UJI

/// Not detected, for the UJI naive baseline, dBm (the database's own
/// convention puts it below every reading).
pub const UJI_NAIVE_MISSING_DBM: f64 = -101.0;

/// One scan of a fingerprint survey at a surveyed point.
#[derive(Debug, Clone, PartialEq)]
pub struct SurveyScan {
    /// The surveyed point.
    pub position: Point2,
    /// The phone that scanned.
    pub device: String,
    /// The beacons' transmit power, dBm.
    pub tx_power_dbm: f64,
    /// RSSI per beacon, `None`: not heard.
    pub rssi_dbm: Vec<Option<f64>>,
}

impl SurveyScan {
    /// Whether the scan heard any beacon.
    pub fn heard_any(&self) -> bool {
        self.rssi_dbm.iter().any(Option::is_some)
    }
}

/// One row of a fingerprinting table.
#[derive(Debug, Clone, PartialEq)]
pub struct FingerprintResult {
    /// The method, e.g. `beaconloc wknn3 (missing = -100)`.
    pub method: String,
    /// The radio map, e.g. `mean per surveyed point`.
    pub map: String,
    /// Errors of the test scans that got a fix.
    pub stats: Option<ErrorStats>,
    /// Test scans without a fix.
    pub no_fix: usize,
}

/// The naive baseline and beaconloc's knn3 on the test scans of one phone.
#[derive(Debug, Clone, PartialEq)]
pub struct DeviceResult {
    /// The phone.
    pub device: String,
    /// [`NaiveKnn`] (k = 3) on the training scans that heard a beacon.
    pub naive: Option<ErrorStats>,
    /// knn3 on the radio map averaged per surveyed point.
    pub knn3: Option<ErrorStats>,
}

/// Leave one phone out: knn3 on a radio map of the other phones.
#[derive(Debug, Clone, PartialEq)]
pub struct CrossDeviceResult {
    /// The held-out phone, whose test scans are the queries.
    pub device: String,
    /// Its offset relative to the map's phones' mean, dB.
    pub offset_db: f64,
    /// With raw RSSI.
    pub raw: Option<ErrorStats>,
    /// With every scan's RSSI minus its phone's offset.
    pub corrected: Option<ErrorStats>,
}

/// Everything [`uji_benchmark`] scores.
#[derive(Debug, Clone, PartialEq)]
pub struct UjiResults {
    /// The naive baseline and beaconloc's kNN variants on every radio map.
    pub rows: Vec<FingerprintResult>,
    /// Per phone (empty with one phone).
    pub per_device: Vec<DeviceResult>,
    /// Leave one phone out (empty with one phone).
    pub cross_device: Vec<CrossDeviceResult>,
}

/// The four kNN variants of the tables: k = 3, 5, plain and weighted.
const KNN_VARIANTS: [(usize, bool); 4] = [(3, false), (3, true), (5, false), (5, true)];

fn knn_label(k: usize, weighted: bool, missing_dbm: f64) -> String {
    format!("beaconloc {}{k} (missing = {missing_dbm})", if weighted { "wknn" } else { "knn" })
}

/// A radio map averaged per surveyed point, each scan's RSSI shifted by `shift(scan)`.
fn point_map(scans: &[&SurveyScan], nb: usize, shift: impl Fn(&SurveyScan) -> f64) -> Result<RadioMap> {
    let rows: Vec<FingerprintRow> = scans
        .iter()
        .flat_map(|s| {
            let sh = shift(s);
            s.rssi_dbm
                .iter()
                .enumerate()
                .filter_map(move |(b, v)| v.map(|v| FingerprintRow { x_m: s.position.x, y_m: s.position.y, beacon: b, rssi_dbm: v - sh }))
        })
        .collect();
    Ok(RadioMap::from_rows(&rows, nb)?)
}

fn naive(train: &[&SurveyScan]) -> NaiveKnn {
    NaiveKnn { reference: train.iter().map(|s| (s.rssi_dbm.clone(), s.position)).collect(), k: 3, missing_dbm: UJI_NAIVE_MISSING_DBM }
}

/// Fingerprinting on a UJI survey's benchmark split: `train` every
/// training scan, `test` the test scans to score (those that heard a
/// beacon), `beacons` the beacons' positions, `missing_dbm` beaconloc's
/// value for a beacon not heard.
///
/// Requires training scans that heard a beacon; the radio maps are built
/// from those only (the naive baseline is scored on all of them too).
pub fn uji_benchmark(beacons: &[Point2], train: &[&SurveyScan], test: &[&SurveyScan], missing_dbm: f64) -> Result<UjiResults> {
    let nb = beacons.len();
    let heard: Vec<&SurveyScan> = train.iter().copied().filter(|s| s.heard_any()).collect();
    let err = |p: Point2, s: &SurveyScan| p.distance(&s.position);
    let mut rows = Vec::new();
    // Naive baseline, with and without the empty training scans.
    for (label, tr) in [("every training scan", train), ("training scans that heard a beacon", &heard[..])] {
        let knn = naive(tr);
        let e: Vec<f64> = test.iter().map(|q| err(knn.locate(&q.rssi_dbm), q)).collect();
        rows.push(FingerprintResult { method: "naive 3-NN (raw RSSI, missing = -101)".into(), map: label.into(), stats: ErrorStats::from_errors(&e), no_fix: 0 });
    }
    // beaconloc: a radio map averaged per surveyed point (the thesis's 3.1),
    // and one with every scan as its own reference.
    let by_point = point_map(&heard, nb, |_| 0.0)?;
    let per_scan = RadioMap::from_vectors(
        heard.iter().map(|s| s.position).collect(),
        heard.iter().flat_map(|s| s.rssi_dbm.iter().copied()).collect(),
        nb,
    )?;
    for (map_label, map) in [("mean per surveyed point", &by_point), ("every training scan", &per_scan)] {
        for (k, weighted) in KNN_VARIANTS {
            let cfg = KnnConfig { k, weighted, missing_dbm, ..KnnConfig::default() };
            let (e, no_fix) = knn_errors(test, &cfg, |_| Some(map));
            rows.push(FingerprintResult { method: knn_label(k, weighted, missing_dbm), map: map_label.into(), stats: ErrorStats::from_errors(&e), no_fix });
        }
    }
    // Beacons transmitting at several powers (the office): one map per power,
    // each test scan against the map of its own power.
    let mut powers: Vec<f64> = heard.iter().map(|s| s.tx_power_dbm).collect();
    powers.sort_by(f64::total_cmp);
    powers.dedup();
    if powers.len() > 1 {
        let mut maps = Vec::new();
        for &p in &powers {
            let at: Vec<&SurveyScan> = heard.iter().copied().filter(|s| s.tx_power_dbm == p).collect();
            maps.push((p, point_map(&at, nb, |_| 0.0)?));
        }
        for (k, weighted) in KNN_VARIANTS {
            let cfg = KnnConfig { k, weighted, missing_dbm, ..KnnConfig::default() };
            let (e, no_fix) = knn_errors(test, &cfg, |q| maps.iter().find(|(p, _)| *p == q.tx_power_dbm).map(|(_, m)| m));
            rows.push(FingerprintResult {
                method: knn_label(k, weighted, missing_dbm),
                map: "mean per surveyed point and transmit power".into(),
                stats: ErrorStats::from_errors(&e),
                no_fix,
            });
        }
    }
    let mut devices: Vec<&str> = test.iter().map(|s| s.device.as_str()).collect();
    devices.sort();
    devices.dedup();
    let (per_device, cross_device) = if devices.len() > 1 {
        (per_device(&devices, &heard, test, &by_point, missing_dbm), cross_device(beacons, &heard, test, missing_dbm)?)
    } else {
        (Vec::new(), Vec::new())
    };
    Ok(UjiResults { rows, per_device, cross_device })
}

/// kNN errors of `queries`, each against the map `map_of` gives it (none:
/// no fix), and the count without a fix.
fn knn_errors<'m>(queries: &[&SurveyScan], cfg: &KnnConfig, map_of: impl Fn(&SurveyScan) -> Option<&'m RadioMap>) -> (Vec<f64>, usize) {
    let mut e = Vec::new();
    let mut no_fix = 0;
    for q in queries {
        match map_of(q).map(|m| fingerprint::locate(m, &q.rssi_dbm, cfg, None)) {
            Some(Ok(fix)) => e.push(fix.position.distance(&q.position)),
            _ => no_fix += 1,
        }
    }
    (e, no_fix)
}

/// The naive baseline and knn3 on the point-averaged map, test scans of
/// one phone at a time.
fn per_device(devices: &[&str], heard: &[&SurveyScan], test: &[&SurveyScan], by_point: &RadioMap, missing_dbm: f64) -> Vec<DeviceResult> {
    let knn = naive(heard);
    let cfg = KnnConfig { k: 3, weighted: false, missing_dbm, ..KnnConfig::default() };
    devices
        .iter()
        .map(|d| {
            let q: Vec<&SurveyScan> = test.iter().copied().filter(|s| s.device == *d).collect();
            let naive: Vec<f64> = q.iter().map(|s| knn.locate(&s.rssi_dbm).distance(&s.position)).collect();
            let ours: Vec<f64> =
                q.iter().filter_map(|s| fingerprint::locate(by_point, &s.rssi_dbm, &cfg, None).ok().map(|f| f.position.distance(&s.position))).collect();
            DeviceResult { device: d.to_string(), naive: ErrorStats::from_errors(&naive), knn3: ErrorStats::from_errors(&ours) }
        })
        .collect()
}

/// Leave one phone out: the radio map (mean per surveyed point) from the
/// other phones' training scans, queries from the held-out phone's test
/// scans, with raw RSSI and with every scan's RSSI minus its phone's offset.
/// The offsets come from `calibrate --from-truth`'s fit on the training
/// scans only (all phones, at the training campaign's points), so the test
/// points stay unseen.
fn cross_device(beacons: &[Point2], train: &[&SurveyScan], test: &[&SurveyScan], missing_dbm: f64) -> Result<Vec<CrossDeviceResult>> {
    let mut devices: Vec<String> = train.iter().map(|s| s.device.clone()).collect();
    devices.sort();
    devices.dedup();
    let dev = |name: &str| devices.iter().position(|d| d == name);
    let mut readings = Vec::new();
    for s in train {
        let Some(r) = dev(&s.device) else { continue };
        for (b, v) in s.rssi_dbm.iter().enumerate() {
            if let Some(v) = v {
                let d = s.position.distance(&beacons[b]);
                readings.push(TruthReading { beacon: b, receiver: r, distance_m: d.max(0.01), rssi_dbm: *v });
            }
        }
    }
    let fit = fit_from_truth(&readings, beacons.len(), devices.len(), &FromTruthConfig::default())?;
    let offset = |name: &str| dev(name).map_or(0.0, |r| fit.receiver_offsets_db[r]);
    let mut out = Vec::new();
    for held in &devices {
        let map_scans: Vec<&SurveyScan> = train.iter().copied().filter(|s| s.device != *held).collect();
        let queries: Vec<&SurveyScan> = test.iter().copied().filter(|s| s.device == *held).collect();
        if map_scans.is_empty() || queries.is_empty() {
            continue;
        }
        let cfg = KnnConfig { k: 3, weighted: false, missing_dbm, ..KnnConfig::default() };
        let mut stats = Vec::new();
        for corrected in [false, true] {
            let shift = |s: &SurveyScan| if corrected { offset(&s.device) } else { 0.0 };
            let map = point_map(&map_scans, beacons.len(), shift)?;
            let e: Vec<f64> = queries
                .iter()
                .filter_map(|q| {
                    let sh = shift(q);
                    let obs: Vec<Option<f64>> = q.rssi_dbm.iter().map(|v| v.map(|v| v - sh)).collect();
                    fingerprint::locate(&map, &obs, &cfg, None).ok().map(|f| f.position.distance(&q.position))
                })
                .collect();
            stats.push(ErrorStats::from_errors(&e));
        }
        let others: Vec<f64> = devices.iter().filter(|d| *d != held).map(|d| offset(d)).collect();
        let rel = offset(held) - others.iter().sum::<f64>() / others.len().max(1) as f64;
        out.push(CrossDeviceResult { device: held.clone(), offset_db: rel, raw: stats[0], corrected: stats[1] });
    }
    Ok(out)
}

// ---------------------------------------------------------------- Danis

/// Not heard, for the Danis naive baseline, dBm.
pub const DANIS_NAIVE_MISSING_DBM: f64 = -100.0;

/// Mean RSSI per beacon in 1-s windows from the first sample, with the mean
/// true position in each window (windows without truth are left out): the
/// naive baseline's fingerprints.
pub fn windows(s: &Scenario) -> Vec<(Vec<Option<f64>>, Point2)> {
    let Some(first) = s.rssi.first() else { return Vec::new() };
    let t0 = first.t_s;
    // Per window: per-beacon (sum, count), and the truth's x sum, y sum, count.
    type Bin = (Vec<(f64, u32)>, f64, f64, u32);
    let mut bins: BTreeMap<i64, Bin> = BTreeMap::new();
    let nb = s.beacons.len();
    for r in &s.rssi {
        let k = ((r.t_s - t0) / 1.0).floor() as i64;
        let e = bins.entry(k).or_insert_with(|| (vec![(0.0, 0); nb], 0.0, 0.0, 0));
        e.0[r.beacon].0 += r.rssi_dbm;
        e.0[r.beacon].1 += 1;
    }
    for t in &s.truth {
        let k = ((t.t_s - t0) / 1.0).floor() as i64;
        if let Some(e) = bins.get_mut(&k) {
            e.1 += t.x_m;
            e.2 += t.y_m;
            e.3 += 1;
        }
    }
    bins.into_values()
        .filter(|e| e.3 > 0)
        .map(|(v, sx, sy, n)| (v.into_iter().map(|(s, c)| (c > 0).then(|| s / c as f64)).collect(), Point2::new(sx / n as f64, sy / n as f64)))
        .collect()
}

/// Path-loss models from truth on `train` (one receiver: the robot).
fn fit_on(train: &[&Scenario], receiver_z_m: Option<f64>) -> Result<FromTruthFit> {
    let mut readings = Vec::new();
    for t in train {
        readings.extend(readings_from_truth(t, receiver_z_m, 0).0);
    }
    let n = train.first().map_or(0, |t| t.beacons.len());
    Ok(fit_from_truth(&readings, n, 1, &FromTruthConfig::default())?)
}

/// One row of a track's table.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackResult {
    /// The method, e.g. `particle filter + map`.
    pub method: String,
    /// Where its models (or radio map) came from.
    pub models: String,
    /// Its errors against the track's truth.
    pub stats: Option<ErrorStats>,
}

/// What [`danis_track`] scores on one held-out track.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackResults {
    /// The naive baseline, then each method with per-receiver and pooled models.
    pub rows: Vec<TrackResult>,
    /// The calibration from the other tracks' truth.
    pub fit: FromTruthFit,
}

/// Leave one track out: models fitted from truth on `train` (the other
/// tracks, same beacons in the same order), then each of `methods` but
/// fingerprinting on `test` with `cfg`, once with the per-receiver models
/// and once with the pooled one, beside the naive baseline. `with_map`
/// only names the particle filter's rows (`cfg` carries the map).
pub fn danis_track(
    train: &[&Scenario],
    test: &Scenario,
    methods: &[Method],
    cfg: &LocateConfig,
    receiver_z_m: Option<f64>,
    with_map: bool,
) -> Result<TrackResults> {
    let fit = fit_on(train, receiver_z_m)?;
    let nb = test.beacons.len();
    let own: Vec<PathLossModel> = fit.models.iter().map(|m| m.unwrap_or(fit.pooled)).collect();
    let pooled = vec![fit.pooled; nb];
    let knn = NaiveKnn { reference: train.iter().flat_map(|t| windows(t)).collect(), k: 3, missing_dbm: DANIS_NAIVE_MISSING_DBM };
    let naive: Vec<f64> = windows(test).iter().map(|(q, truth)| knn.locate(q).distance(truth)).collect();
    let mut rows = vec![TrackResult {
        method: "naive 3-NN fingerprints".into(),
        models: "radio map: other tracks' 1-s windows".into(),
        stats: ErrorStats::from_errors(&naive),
    }];
    for m in methods {
        if matches!(m, Method::Knn { .. }) {
            continue;
        }
        for (label, models) in [("per receiver, from truth", &own), ("pooled, from truth", &pooled)] {
            let (poses, _stats) = pipeline::locate(test, *m, models, cfg, &mut ())?;
            let eval = metrics::evaluate(&test.truth, &poses);
            let stats = eval.values().next().and_then(|e| e.stats);
            let method = match m {
                Method::ParticleFilter if with_map => "particle filter + map".to_string(),
                Method::ParticleFilter => "particle filter".to_string(),
                Method::Trilateration(Solver::GaussNewton) => "trilateration (Gauss-Newton)".to_string(),
                other => other.label(),
            };
            rows.push(TrackResult { method, models: label.into(), stats });
        }
        if matches!(m, Method::ParticleFilter) {
            rows.push(radio_map_row(train, test, &own, cfg, with_map)?);
        }
    }
    Ok(TrackResults { rows, fit })
}

/// The particle filter on a radio map learned from the other tracks (each
/// 1-s window at its mean true position, [`survey::from_recording`]) over
/// the per-receiver models; its `models` cell says whether held-out blocks
/// of that survey preferred the map to path loss
/// ([`beaconloc::radiomap::cross_validate`]), which is what `locate`'s
/// default would then use.
fn radio_map_row(train: &[&Scenario], test: &Scenario, own: &[PathLossModel], cfg: &LocateConfig, with_map: bool) -> Result<TrackResult> {
    let nb = test.beacons.len();
    let mut points = Vec::new();
    for t in train {
        let poses: Vec<TrustedPose> = t.truth.iter().map(|p| TrustedPose { t_s: p.t_s, at: Point2::new(p.x_m, p.y_m) }).collect();
        points.extend(survey::from_recording(&t.rssi, &poses, nb, 1.0, 0.75));
    }
    let map = RssiMap::fit(&test.beacons, own, &points, &MapConfig::default())?;
    let (sigma, eps) = cfg.pf.rssi_spread_and_outlier(cfg.sigma_db);
    let c = cross_validate(&test.beacons, own, &points, &map, sigma, eps, beaconloc::pf::measurement::OUTLIER_SPAN_DB)?;
    let mut with = cfg.clone();
    with.pf.radio_map = Some(std::sync::Arc::new(map));
    let (poses, _) = pipeline::locate(test, Method::ParticleFilter, own, &with, &mut ())?;
    let stats = metrics::evaluate(&test.truth, &poses).values().next().and_then(|e| e.stats);
    Ok(TrackResult {
        method: if with_map { "particle filter + map + radio map".into() } else { "particle filter + radio map".into() },
        models: format!(
            "radio map: other tracks' truth, {} windows (held-out {:.2} vs {:.2} path loss: {})",
            points.len(),
            c.map_lpd,
            c.path_loss_lpd,
            if c.map_wins() { "map chosen" } else { "path loss chosen" }
        ),
        stats,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scan(x: f64, device: &str, rssi: &[Option<f64>]) -> SurveyScan {
        SurveyScan { position: Point2::new(x, 0.0), device: device.into(), tx_power_dbm: 0.0, rssi_dbm: rssi.to_vec() }
    }

    #[test]
    fn naive_knn_averages_the_nearest_and_breaks_ties_by_order() {
        let reference = (0..4).map(|i| (vec![Some(-50.0 - 5.0 * i as f64)], Point2::new(i as f64, 0.0))).collect();
        let knn = NaiveKnn { reference, k: 3, missing_dbm: -100.0 };
        // Nearest to -56: -55 (x 1), -60 (x 2), -50 (x 0).
        assert_eq!(knn.locate(&[Some(-56.0)]), Point2::new(1.0, 0.0));
        // Not heard counts as -100: the farthest reference (-65) wins first.
        let one = NaiveKnn { k: 1, ..knn.clone() };
        assert_eq!(one.locate(&[None]), Point2::new(3.0, 0.0));
        // Equal distances: the earlier reference.
        let tie = NaiveKnn { reference: vec![(vec![Some(-50.0)], Point2::new(0.0, 0.0)), (vec![Some(-60.0)], Point2::new(9.0, 0.0))], k: 1, missing_dbm: -100.0 };
        assert_eq!(tie.locate(&[Some(-55.0)]), Point2::new(0.0, 0.0));
    }

    #[test]
    fn uji_benchmark_recovers_surveyed_points_from_their_own_scans() {
        let beacons = [Point2::new(0.0, 0.0), Point2::new(10.0, 0.0)];
        let train: Vec<SurveyScan> = (0..=10).map(|i| scan(i as f64, "A", &[Some(-40.0 - 3.0 * i as f64), Some(-70.0 + 3.0 * i as f64)])).collect();
        let test = [scan(3.0, "A", &[Some(-49.0), Some(-61.0)]), scan(0.0, "A", &[None, None])];
        let tr: Vec<&SurveyScan> = train.iter().collect();
        let te: Vec<&SurveyScan> = test.iter().filter(|s| s.heard_any()).collect();
        let r = uji_benchmark(&beacons, &tr, &te, -100.0).unwrap();
        // Naive twice, then 4 kNN variants on each of two maps; one phone and one power.
        assert_eq!(r.rows.len(), 2 + 8);
        assert!(r.per_device.is_empty() && r.cross_device.is_empty());
        let knn1 = &r.rows[2];
        assert_eq!(knn1.method, "beaconloc knn3 (missing = -100)");
        // The three nearest points of x = 3 are 2, 3, 4: mean 3, no error.
        assert!(knn1.stats.unwrap().mean_m < 1e-9, "{knn1:?}");
        assert_eq!(knn1.no_fix, 0);
    }

    #[test]
    fn windows_average_each_second_with_its_truth() {
        let mut s = Scenario { beacons: vec![beaconloc::Beacon::new("a", 0.0, 0.0), beaconloc::Beacon::new("b", 1.0, 0.0)], ..Scenario::default() };
        for (t, b, r) in [(0.0, 0, -50.0), (0.5, 0, -60.0), (1.2, 1, -70.0), (2.5, 0, -40.0)] {
            s.rssi.push(beaconloc::RssiSample { t_s: t, beacon: b, rssi_dbm: r });
        }
        for (t, x) in [(0.2, 1.0), (0.8, 3.0), (1.5, 5.0)] {
            s.truth.push(beaconloc::TruthSample { t_s: t, x_m: x, y_m: 0.0, theta_rad: None });
        }
        let w = windows(&s);
        // The third window has no truth and is left out.
        assert_eq!(w, vec![(vec![Some(-55.0), None], Point2::new(2.0, 0.0)), (vec![None, Some(-70.0)], Point2::new(5.0, 0.0))]);
    }
}
