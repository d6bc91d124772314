//! Fingerprinting (thesis section 3.1): an offline radio map of averaged
//! RSSI vectors at reference points, and online k-nearest-neighbour
//! localization in signal space.
//!
//! The thesis describes the method but did not build it. Here the search is
//! exact: the map's points are grouped into small blocks that are compact in
//! signal space, each with its bounding box; a query scans (with
//! vectorized `f32` arithmetic) only the blocks whose box is near enough to
//! hold one of the k nearest. See `benches/knn.rs` for its speed.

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
    index: SearchIndex,
}

/// The search structure: the points reordered so that each block of at
/// most [`LEAF`] consecutive points is compact in signal space (the leaf
/// order of a k-d tree), with each block's bounding box. A query computes
/// a lower bound of its distance to every box and scans only the blocks
/// that can still hold one of the k nearest, nearest box first.
#[derive(Debug, Clone, PartialEq)]
struct SearchIndex {
    /// Internal position -> original point index.
    order: Vec<u32>,
    /// Column-major `n_beacons x n_points` RSSI in internal order; NaN marks
    /// an unheard beacon (private: the public view is `RadioMap::rssi`).
    columns: Vec<f32>,
    /// Point coordinates in internal order, for the search radius.
    xs: Vec<f64>,
    ys: Vec<f64>,
    /// Block `b` holds internal positions `starts[b]..starts[b + 1]`.
    starts: Vec<usize>,
    /// Per block and beacon (`b * n_beacons + j`): the range of the heard
    /// values (empty, `lo > hi`, when none is heard) and whether any point
    /// of the block did not hear the beacon.
    box_lo: Vec<f32>,
    box_hi: Vec<f32>,
    box_missing: Vec<bool>,
    /// Per block: `[x_min, x_max, y_min, y_max]` of its points, m.
    extent: Vec<[f64; 4]>,
}

/// Largest number of points in a block of the search index.
const LEAF: usize = 32;

/// The RSSI used to order the points when a beacon is unheard; it affects
/// only how fast the search is, never its result.
const ORDERING_MISSING_DBM: f32 = -100.0;

impl SearchIndex {
    fn build(rssi: &[Option<f64>], points: &[Point2], n_beacons: usize) -> Self {
        let n = points.len();
        let filled = |i: u32, j: usize| rssi[i as usize * n_beacons + j].map_or(ORDERING_MISSING_DBM, |v| v as f32);
        let mut order: Vec<u32> = (0..n as u32).collect();
        let mut starts = vec![0];
        // Iterative k-d partition: split each range at its median along the
        // beacon with the widest spread, until ranges fit in a leaf.
        let mut stack = vec![(0usize, n)];
        let mut leaves = Vec::new();
        while let Some((lo, hi)) = stack.pop() {
            if hi - lo <= LEAF {
                leaves.push((lo, hi));
                continue;
            }
            let slice = &mut order[lo..hi];
            let widest = (0..n_beacons)
                .map(|j| {
                    let (mn, mx) = slice.iter().fold((f32::INFINITY, f32::NEG_INFINITY), |(mn, mx), &i| {
                        let v = filled(i, j);
                        (mn.min(v), mx.max(v))
                    });
                    (mx - mn, j)
                })
                .fold((f32::NEG_INFINITY, 0), |best, c| if c.0 > best.0 { c } else { best })
                .1;
            let mid = slice.len() / 2;
            slice.select_nth_unstable_by(mid, |&a, &b| filled(a, widest).total_cmp(&filled(b, widest)).then(a.cmp(&b)));
            stack.push((lo + mid, hi));
            stack.push((lo, lo + mid));
        }
        leaves.sort_unstable();
        starts.extend(leaves.iter().map(|l| l.1));
        let mut columns = vec![f32::NAN; n * n_beacons];
        for (pos, &i) in order.iter().enumerate() {
            for j in 0..n_beacons {
                if let Some(v) = rssi[i as usize * n_beacons + j] {
                    columns[j * n + pos] = v as f32;
                }
            }
        }
        let n_blocks = leaves.len();
        let mut box_lo = vec![f32::INFINITY; n_blocks * n_beacons];
        let mut box_hi = vec![f32::NEG_INFINITY; n_blocks * n_beacons];
        let mut box_missing = vec![false; n_blocks * n_beacons];
        for (b, &(lo, hi)) in leaves.iter().enumerate() {
            for j in 0..n_beacons {
                for &v in &columns[j * n + lo..j * n + hi] {
                    let c = b * n_beacons + j;
                    if v.is_nan() {
                        box_missing[c] = true;
                    } else {
                        box_lo[c] = box_lo[c].min(v);
                        box_hi[c] = box_hi[c].max(v);
                    }
                }
            }
        }
        let xs: Vec<f64> = order.iter().map(|&i| points[i as usize].x).collect();
        let ys: Vec<f64> = order.iter().map(|&i| points[i as usize].y).collect();
        let extent = leaves
            .iter()
            .map(|&(lo, hi)| {
                let fold = |v: &[f64]| v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
                let ((x0, x1), (y0, y1)) = (fold(&xs[lo..hi]), fold(&ys[lo..hi]));
                [x0, x1, y0, y1]
            })
            .collect();
        Self { order, columns, xs, ys, starts, box_lo, box_hi, box_missing, extent }
    }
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
        let index = SearchIndex::build(&rssi, &points, n_beacons);
        Self { n_beacons, points, rssi, index }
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
/// use beaconloc::fix::fingerprint::{locate, KnnConfig, RadioMap};
/// use beaconloc::Point2;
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

/// The `k` smallest `(distance², original index)` pairs seen, sorted
/// ascending by distance, then index (so ties go to the lower index,
/// whatever order the points are scanned in).
struct TopK {
    k: usize,
    items: Vec<(f32, usize)>,
}

impl TopK {
    fn new(k: usize) -> Self {
        Self { k, items: Vec::with_capacity(k.min(1024) + 1) }
    }

    /// Distance of the k-th best so far (infinite until k are found): a
    /// point farther than this cannot enter.
    #[inline]
    fn threshold(&self) -> f32 {
        if self.items.len() < self.k {
            f32::INFINITY
        } else {
            self.items[self.items.len() - 1].0
        }
    }

    #[inline]
    fn offer(&mut self, d2: f32, i: usize) {
        if self.items.len() == self.k {
            let (wd, wi) = self.items[self.k - 1];
            if (d2, i) >= (wd, wi) {
                return;
            }
        }
        let pos = self.items.partition_point(|&e| e < (d2, i));
        self.items.insert(pos, (d2, i));
        self.items.truncate(self.k);
    }
}

/// Lower bound of the squared signal distance from `query` to any point
/// of block `b`. Rounded f32 arithmetic is monotone, so it never exceeds
/// the distance the scan computes for a point of the block.
#[inline]
fn block_lower_bound(ix: &SearchIndex, n_beacons: usize, b: usize, query: &[f32], missing: f32) -> f32 {
    let mut lb = 0.0f32;
    for (j, &q) in query.iter().enumerate() {
        let c = b * n_beacons + j;
        let (mut lo, mut hi) = (ix.box_lo[c], ix.box_hi[c]);
        if ix.box_missing[c] {
            lo = lo.min(missing);
            hi = hi.max(missing);
        }
        let gap = (lo - q).max(q - hi).max(0.0);
        lb += gap * gap;
    }
    lb
}

fn scan_block(ix: &SearchIndex, b: usize, query: &[f32], missing: f32, best: &mut TopK) {
    let n = ix.order.len();
    let (start, end) = (ix.starts[b], ix.starts[b + 1]);
    let mut d2 = [0f32; LEAF];
    let block = &mut d2[..end - start];
    for (j, &q) in query.iter().enumerate() {
        let col = &ix.columns[j * n + start..j * n + end];
        for (acc, &r) in block.iter_mut().zip(col) {
            // Branch-free select, so the loop vectorizes.
            let r = if r.is_nan() { missing } else { r };
            let diff = r - q;
            *acc += diff * diff;
        }
    }
    for (off, &d) in block.iter().enumerate() {
        if d <= best.threshold() {
            best.offer(d, ix.order[start + off] as usize);
        }
    }
}

fn scan_all(map: &RadioMap, query: &[f32], missing: f32, best: &mut TopK) {
    let ix = &map.index;
    let n_blocks = ix.starts.len() - 1;
    let bounds: Vec<f32> = (0..n_blocks).map(|b| block_lower_bound(ix, map.n_beacons, b, query, missing)).collect();
    // The nearest box first, so the threshold is tight from the start.
    let first = bounds.iter().enumerate().fold(0, |m, (b, &lb)| if lb < bounds[m] { b } else { m });
    scan_block(ix, first, query, missing, best);
    for (b, &lb) in bounds.iter().enumerate() {
        // Equal is not enough to skip: a point at the threshold distance
        // with a lower index still enters.
        if b != first && lb <= best.threshold() {
            scan_block(ix, b, query, missing, best);
        }
    }
}

/// Scans only the points within `radius_m` of `centre`, skipping blocks
/// whose extent is outside the radius or whose signal box is too far;
/// false when no point is inside the radius.
fn scan_within(map: &RadioMap, query: &[f32], missing: f32, centre: Point2, radius_m: f64, best: &mut TopK) -> bool {
    let ix = &map.index;
    let n = ix.order.len();
    let r2 = radius_m * radius_m;
    let mut any = false;
    for (b, e) in ix.extent.iter().enumerate() {
        let gx = (e[0] - centre.x).max(centre.x - e[1]).max(0.0);
        let gy = (e[2] - centre.y).max(centre.y - e[3]).max(0.0);
        if gx * gx + gy * gy > r2 {
            continue;
        }
        // The block may hold points inside the radius even when its signal
        // box is too far; `any` must see them before that shortcut.
        let mut inside = [0usize; LEAF];
        let mut n_inside = 0;
        for pos in ix.starts[b]..ix.starts[b + 1] {
            let (dx, dy) = (ix.xs[pos] - centre.x, ix.ys[pos] - centre.y);
            if dx * dx + dy * dy <= r2 {
                inside[n_inside] = pos;
                n_inside += 1;
            }
        }
        any |= n_inside > 0;
        if n_inside == 0 || block_lower_bound(ix, map.n_beacons, b, query, missing) > best.threshold() {
            continue;
        }
        for &pos in &inside[..n_inside] {
            let mut d2 = 0.0f32;
            for (j, &q) in query.iter().enumerate() {
                let r = ix.columns[j * n + pos];
                let diff = if r.is_nan() { missing } else { r } - q;
                d2 += diff * diff;
            }
            best.offer(d2, ix.order[pos] as usize);
        }
    }
    any
}
