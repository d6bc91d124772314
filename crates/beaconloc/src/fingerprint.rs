//! Fingerprinting (thesis section 3.1): an offline radio map of averaged
//! RSSI vectors at reference points, and online k-nearest-neighbour
//! localization in signal space.
//!
//! The thesis describes the method but did not build it. Here the search is
//! a brute-force scan over a column-major `f32` copy of the map, which the
//! compiler vectorizes; see `benches/knn.rs` for its speed.

use std::collections::HashMap;

use crate::error::{finite, positive, Error, Result};
use crate::{FingerprintRow, Point2};

/// Reference points closer than this are the same point, m.
pub const POINT_RESOLUTION_M: f64 = 1e-6;

/// A radio map: reference points and, for each, the mean RSSI of every
/// beacon heard there.
///
/// Requires at least one point and one beacon, finite values.
///
/// Reference: thesis section 3.1 (`P_ref`); dataset-format.md
/// (`fingerprints.csv`: several rows for the same point and beacon are
/// averaged).
#[derive(Debug, Clone, PartialEq)]
pub struct RadioMap {
    n_beacons: usize,
    points: Vec<Point2>,
    /// Row-major `n_points x n_beacons`, `None` where a beacon was not heard.
    rssi: Vec<Option<f64>>,
    /// Column-major `n_beacons x n_points` copy for the scan; NaN marks an
    /// unheard beacon (private: the public view is `rssi`).
    columns: Vec<f32>,
}

impl RadioMap {
    /// A map from survey rows, in first-appearance order of the points.
    ///
    /// Rows whose coordinates agree to [`POINT_RESOLUTION_M`] belong to the
    /// same point; several rows for the same point and beacon are averaged.
    /// Errors on no rows, `n_beacons == 0`, a non-finite value, or a beacon
    /// index `>= n_beacons`.
    pub fn from_rows(rows: &[FingerprintRow], n_beacons: usize) -> Result<Self> {
        if rows.is_empty() {
            return Err(Error::NotEnoughData("no fingerprint rows".to_string()));
        }
        check_n_beacons(n_beacons)?;
        let mut index: HashMap<(i64, i64), usize> = HashMap::new();
        let mut points = Vec::new();
        let mut sums: Vec<(f64, u32)> = Vec::new();
        for row in rows {
            finite("fingerprint x", row.x_m)?;
            finite("fingerprint y", row.y_m)?;
            finite("fingerprint rssi", row.rssi_dbm)?;
            check_beacon(row.beacon, n_beacons)?;
            let key = ((row.x_m / POINT_RESOLUTION_M).round() as i64, (row.y_m / POINT_RESOLUTION_M).round() as i64);
            let p = *index.entry(key).or_insert_with(|| {
                points.push(Point2::new(key.0 as f64 * POINT_RESOLUTION_M, key.1 as f64 * POINT_RESOLUTION_M));
                sums.extend(std::iter::repeat_n((0.0, 0), n_beacons));
                points.len() - 1
            });
            let cell = &mut sums[p * n_beacons + row.beacon];
            cell.0 += row.rssi_dbm;
            cell.1 += 1;
        }
        let rssi = sums.into_iter().map(|(s, c)| (c > 0).then(|| s / c as f64)).collect();
        Ok(Self::assemble(points, rssi, n_beacons))
    }

    /// A map from points and their row-major `n_points x n_beacons` RSSI
    /// vectors (already averaged), e.g. from a simulator.
    ///
    /// Errors on no points, `n_beacons == 0`, a length mismatch or a
    /// non-finite value.
    pub fn from_vectors(points: Vec<Point2>, rssi: Vec<Option<f64>>, n_beacons: usize) -> Result<Self> {
        if points.is_empty() {
            return Err(Error::NotEnoughData("no reference points".to_string()));
        }
        check_n_beacons(n_beacons)?;
        if rssi.len() != points.len() * n_beacons {
            return Err(Error::InvalidParameter {
                name: "rssi",
                value: rssi.len().to_string(),
                why: "length must be n_points * n_beacons",
            });
        }
        if points.iter().any(|p| !p.is_finite()) {
            return Err(Error::NonFinite("reference point"));
        }
        if rssi.iter().flatten().any(|v| !v.is_finite()) {
            return Err(Error::NonFinite("fingerprint rssi"));
        }
        Ok(Self::assemble(points, rssi, n_beacons))
    }

    fn assemble(points: Vec<Point2>, rssi: Vec<Option<f64>>, n_beacons: usize) -> Self {
        let n = points.len();
        let mut columns = vec![f32::NAN; n * n_beacons];
        for (i, row) in rssi.chunks_exact(n_beacons).enumerate() {
            for (j, v) in row.iter().enumerate() {
                if let Some(v) = v {
                    columns[j * n + i] = *v as f32;
                }
            }
        }
        Self { n_beacons, points, rssi, columns }
    }

    /// Number of reference points.
    pub fn n_points(&self) -> usize {
        self.points.len()
    }

    /// Number of beacons per vector.
    pub fn n_beacons(&self) -> usize {
        self.n_beacons
    }

    /// The reference points.
    pub fn points(&self) -> &[Point2] {
        &self.points
    }

    /// The averaged RSSI vector of point `i` (`None`: beacon not heard there).
    /// Panics when `i >= n_points()`, like slice indexing.
    pub fn vector(&self, i: usize) -> &[Option<f64>] {
        &self.rssi[i * self.n_beacons..(i + 1) * self.n_beacons]
    }

    /// Signal-space distance (thesis eq. 3.1) between `observed` and point
    /// `i`, with `missing_dbm` standing in for unheard beacons on both sides.
    fn signal_distance(&self, i: usize, observed: &[Option<f64>], missing_dbm: f64) -> f64 {
        self.vector(i)
            .iter()
            .zip(observed)
            .map(|(r, o)| (r.unwrap_or(missing_dbm) - o.unwrap_or(missing_dbm)).powi(2))
            .sum::<f64>()
            .sqrt()
    }
}

fn check_n_beacons(n_beacons: usize) -> Result<()> {
    if n_beacons == 0 {
        return Err(Error::InvalidParameter { name: "n_beacons", value: "0".to_string(), why: "must be >= 1" });
    }
    Ok(())
}

fn check_beacon(beacon: usize, n_beacons: usize) -> Result<()> {
    if beacon >= n_beacons {
        return Err(Error::InvalidParameter { name: "beacon", value: beacon.to_string(), why: "beacon index out of range" });
    }
    Ok(())
}

/// Settings of the k-nearest-neighbour search.
///
/// Requires `k >= 1`, a finite `missing_dbm`, a finite `search_radius_m > 0`
/// when given ([`KnnConfig::validate`]).
///
/// Reference: thesis section 3.1 (K = 1 or the centroid of the K nearest;
/// search limited to a radius around the previous fix).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KnnConfig {
    /// Number of neighbours.
    pub k: usize,
    /// Weight the centroid by `1 / (signal distance + eps)` instead of
    /// equally.
    pub weighted: bool,
    /// RSSI standing in for an unheard beacon, on both the map's and the
    /// observation's side, dBm. Below any real reading, so that "not heard"
    /// reads as "far", never as a strong signal.
    pub missing_dbm: f64,
    /// Consider only reference points within this radius of the previous
    /// fix, m (all points when no previous fix is given or none is inside).
    pub search_radius_m: Option<f64>,
    /// Fewest beacons that must be heard for a fix.
    pub min_beacons: usize,
}

impl Default for KnnConfig {
    fn default() -> Self {
        Self { k: 3, weighted: false, missing_dbm: -100.0, search_radius_m: None, min_beacons: 1 }
    }
}

impl KnnConfig {
    /// Checks the settings.
    pub fn validate(&self) -> Result<()> {
        if self.k == 0 {
            return Err(Error::InvalidParameter { name: "k", value: "0".to_string(), why: "must be >= 1" });
        }
        finite("missing_dbm", self.missing_dbm)?;
        if let Some(r) = self.search_radius_m {
            positive("search_radius_m", r)?;
        }
        Ok(())
    }
}

/// Offset added to signal distances before inverting them into weights,
/// dB: keeps an exact match finite while letting it dominate.
pub const WEIGHT_EPS_DB: f64 = 1e-3;

/// A fingerprinting fix.
#[derive(Debug, Clone, PartialEq)]
pub struct KnnFix {
    /// Estimated position, m.
    pub position: Point2,
    /// The neighbours used: map point index and signal distance (dB),
    /// nearest first.
    pub neighbours: Vec<(usize, f64)>,
    /// Root-mean-square distance of the neighbours from the fix (weighted
    /// like the centroid), m: how much the neighbours disagree. It is 0 for
    /// `k = 1` and does not include the survey grid's spacing.
    pub spread_m: f64,
}

/// Points scanned per block: the block's distances stay in L1 cache.
const BLOCK: usize = 256;

/// Locates `observed` (filtered RSSI per beacon, `None`: not heard) in the
/// radio map by k nearest neighbours in signal space.
///
/// Requires `observed.len() == map.n_beacons()`, finite observed values, a
/// valid `cfg`, at least `cfg.min_beacons` heard beacons, and a finite
/// `previous` when given. Distance is the Euclidean distance of thesis eq.
/// 3.1 with `cfg.missing_dbm` for unheard beacons on both sides; the `k`
/// nearest are ranked in `f32` (ties go to the lower point index) and their
/// distances reported in `f64`; the fix is their centroid, weighted by
/// `1 / (distance + WEIGHT_EPS_DB)` when `cfg.weighted`. With
/// `cfg.search_radius_m` and `previous`, only points within the radius of
/// `previous` are candidates, unless none is.
///
/// Reference: thesis eq. 3.1 and section 3.1.
///
/// ```
/// use beaconloc::{fingerprint::{locate, KnnConfig, RadioMap}, Point2};
/// let map = RadioMap::from_vectors(
///     vec![Point2::new(0.0, 0.0), Point2::new(4.0, 0.0)],
///     vec![Some(-50.0), Some(-70.0), Some(-70.0), Some(-50.0)],
///     2,
/// ).unwrap();
/// let cfg = KnnConfig { k: 1, ..KnnConfig::default() };
/// let fix = locate(&map, &[Some(-52.0), Some(-69.0)], &cfg, None).unwrap();
/// assert_eq!(fix.position, Point2::new(0.0, 0.0));
/// ```
pub fn locate(map: &RadioMap, observed: &[Option<f64>], cfg: &KnnConfig, previous: Option<Point2>) -> Result<KnnFix> {
    cfg.validate()?;
    if observed.len() != map.n_beacons {
        return Err(Error::InvalidParameter {
            name: "observed",
            value: observed.len().to_string(),
            why: "length must equal the map's number of beacons",
        });
    }
    if observed.iter().flatten().any(|v| !v.is_finite()) {
        return Err(Error::NonFinite("observed rssi"));
    }
    let heard = observed.iter().flatten().count();
    if heard < cfg.min_beacons {
        return Err(Error::NotEnoughData(format!("{heard} beacons heard, {} required", cfg.min_beacons)));
    }
    if previous.is_some_and(|p| !p.is_finite()) {
        return Err(Error::NonFinite("previous fix"));
    }
    let query: Vec<f32> = observed.iter().map(|o| o.unwrap_or(cfg.missing_dbm) as f32).collect();
    let missing = cfg.missing_dbm as f32;
    let mut best = TopK::new(cfg.k);
    let radius_hits = match (cfg.search_radius_m, previous) {
        (Some(r), Some(p)) => scan_within(map, &query, missing, p, r, &mut best),
        _ => false,
    };
    if !radius_hits {
        scan_all(map, &query, missing, &mut best);
    }
    let mut neighbours: Vec<(usize, f64)> =
        best.items.iter().map(|&(_, i)| (i, map.signal_distance(i, observed, cfg.missing_dbm))).collect();
    neighbours.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
    let weights: Vec<f64> = neighbours
        .iter()
        .map(|&(_, d)| if cfg.weighted { 1.0 / (d + WEIGHT_EPS_DB) } else { 1.0 })
        .collect();
    let w_sum: f64 = weights.iter().sum();
    let (sx, sy) = neighbours.iter().zip(&weights).fold((0.0, 0.0), |(sx, sy), (&(i, _), w)| {
        (sx + w * map.points[i].x, sy + w * map.points[i].y)
    });
    let position = Point2::new(sx / w_sum, sy / w_sum);
    let spread_sq: f64 = neighbours
        .iter()
        .zip(&weights)
        .map(|(&(i, _), w)| {
            let d = map.points[i].distance(&position);
            w * d * d
        })
        .sum::<f64>()
        / w_sum;
    Ok(KnnFix { position, neighbours, spread_m: spread_sq.sqrt() })
}

/// The `k` smallest `(distance², index)` pairs seen, sorted ascending.
struct TopK {
    k: usize,
    items: Vec<(f32, usize)>,
}

impl TopK {
    fn new(k: usize) -> Self {
        Self { k, items: Vec::with_capacity(k.min(1024) + 1) }
    }

    /// Current admission threshold: a candidate must be strictly below it.
    #[inline]
    fn threshold(&self) -> f32 {
        if self.items.len() < self.k {
            f32::INFINITY
        } else {
            self.items[self.items.len() - 1].0
        }
    }

    /// Indices arrive in increasing order, so inserting after equal
    /// distances keeps ties with the lower index first.
    fn offer(&mut self, d2: f32, i: usize) {
        if self.items.len() == self.k && d2 >= self.threshold() {
            return;
        }
        let pos = self.items.partition_point(|&(d, _)| d <= d2);
        self.items.insert(pos, (d2, i));
        self.items.truncate(self.k);
    }
}

fn scan_all(map: &RadioMap, query: &[f32], missing: f32, best: &mut TopK) {
    let n = map.points.len();
    let mut d2 = [0f32; BLOCK];
    let mut start = 0;
    while start < n {
        let len = BLOCK.min(n - start);
        let block = &mut d2[..len];
        block.fill(0.0);
        for (j, &q) in query.iter().enumerate() {
            let col = &map.columns[j * n + start..j * n + start + len];
            for (acc, &r) in block.iter_mut().zip(col) {
                // Branch-free select, so the loop vectorizes.
                let r = if r.is_nan() { missing } else { r };
                let diff = r - q;
                *acc += diff * diff;
            }
        }
        let threshold = best.threshold();
        for (off, &d) in block.iter().enumerate() {
            if d < threshold {
                best.offer(d, start + off);
            }
        }
        start += len;
    }
}

/// Scans only the points within `radius_m` of `centre`; false when there is none.
fn scan_within(map: &RadioMap, query: &[f32], missing: f32, centre: Point2, radius_m: f64, best: &mut TopK) -> bool {
    let n = map.points.len();
    let r2 = radius_m * radius_m;
    let mut any = false;
    for (i, p) in map.points.iter().enumerate() {
        let (dx, dy) = (p.x - centre.x, p.y - centre.y);
        if dx * dx + dy * dy > r2 {
            continue;
        }
        any = true;
        let d2: f32 = query
            .iter()
            .enumerate()
            .map(|(j, &q)| {
                let r = map.columns[j * n + i];
                let diff = if r.is_nan() { missing } else { r } - q;
                diff * diff
            })
            .sum();
        best.offer(d2, i);
    }
    any
}
