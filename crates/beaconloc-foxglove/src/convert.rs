//! Core types to Foxglove messages: pure functions, no sockets.
//!
//! Requires: nothing; every function checks its numbers and returns `None`
//! (or skips and counts) instead of building a message that would carry a
//! NaN or an infinity, so a bad estimate is never published.
//!
//! Frames: positions are in the map frame (`map`, x right, y up, angles
//! counter-clockwise from +x, dataset-format.md); the robot is `base_link`,
//! a beacon `beacon/<id>`. A heading `theta` becomes the quaternion of a
//! rotation about +z, `(0, 0, sin(theta/2), cos(theta/2))`; an estimate
//! without a heading (trilateration, fingerprinting) gets the identity.
//!
//! Reference: the message schemas of the Foxglove SDK
//! (<https://docs.foxglove.dev/docs/visualization/message-schemas/introduction>).
//!
//! # Example
//! ```
//! use beaconloc::Cov2;
//! use beaconloc_foxglove::convert::Ellipse;
//!
//! let e = Ellipse::from_cov(&Cov2 { xx: 4.0, yy: 1.0, xy: 0.0 }, 0.95).unwrap();
//! assert!((e.semi_major_m - 2.0 * e.k).abs() < 1e-12);
//! assert!((e.semi_minor_m - 1.0 * e.k).abs() < 1e-12);
//! assert_eq!(e.angle_rad, 0.0);
//! ```

use beaconloc::rssi::filter::FilteredRssi;
use beaconloc::pf::Particles;
use beaconloc::radiomap::RssiMap;
use beaconloc::{Beacon, Cov2, PathLossModel, Point2, PoseEstimate, TruthSample};
use foxglove::messages::{
    line_primitive, log, packed_element_field, Color, CubePrimitive, FrameTransform, FrameTransforms, Grid, KeyValuePair,
    LinePrimitive, Log, PackedElementField, Point3, Pose, PoseInFrame, PosesInFrame, Quaternion, SceneEntity, SceneEntityDeletion, SceneUpdate, SpherePrimitive,
    TextPrimitive, Timestamp, Vector2, Vector3,
};
use serde_json::json;

/// The fixed frame.
pub const MAP_FRAME: &str = "map";
/// The robot's frame.
pub const ROBOT_FRAME: &str = "base_link";
/// Confidence of the published covariance ellipse.
pub const ELLIPSE_CONFIDENCE: f64 = 0.95;
/// Thickness of the flat ellipsoid that draws the ellipse, m.
const ELLIPSE_THICKNESS_M: f64 = 0.02;
/// Id of the covariance ellipse entity.
pub const ELLIPSE_ENTITY: &str = "pose_covariance";

/// The frame of a beacon: `beacon/<id>`.
pub fn beacon_frame(b: &Beacon) -> String {
    format!("beacon/{}", b.id)
}

/// Scenario time to nanoseconds, rounded (Foxglove log times are u64
/// nanoseconds since the epoch). `None` for a negative, non-finite or too
/// large time.
pub fn nanos(t_s: f64) -> Option<u64> {
    // u64 nanoseconds overflow after about 584 years.
    if !(0.0..1.8e10).contains(&t_s) {
        return None;
    }
    Some((t_s * 1e9).round() as u64)
}

/// Scenario time as a Foxglove [`Timestamp`] (rounded to the nanosecond).
pub fn timestamp(t_s: f64) -> Option<Timestamp> {
    let ns = nanos(t_s)?;
    let sec = u32::try_from(ns / 1_000_000_000).ok()?;
    Some(Timestamp::new(sec, (ns % 1_000_000_000) as u32))
}

/// The rotation about +z by `theta_rad`.
pub fn yaw_quaternion(theta_rad: f64) -> Quaternion {
    let h = 0.5 * theta_rad;
    Quaternion { x: 0.0, y: 0.0, z: h.sin(), w: h.cos() }
}

fn identity() -> Quaternion {
    Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 1.0 }
}

fn pose_xy(x: f64, y: f64, z: f64, q: Quaternion) -> Pose {
    Pose { position: Some(Vector3 { x, y, z }), orientation: Some(q) }
}

fn finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

fn color(r: f64, g: f64, b: f64, a: f64) -> Option<Color> {
    Some(Color { r, g, b, a })
}

/// The estimate as a pose in the map frame. `None` when its time or
/// position (or heading, when it has one) is not finite.
pub fn estimate_pose(e: &PoseEstimate, t_offset_s: f64) -> Option<PoseInFrame> {
    let ts = timestamp(e.t_s + t_offset_s)?;
    if !finite(&[e.x_m, e.y_m, e.theta_rad.unwrap_or(0.0)]) {
        return None;
    }
    let q = e.theta_rad.map_or_else(identity, yaw_quaternion);
    Some(PoseInFrame { timestamp: Some(ts), frame_id: MAP_FRAME.into(), pose: Some(pose_xy(e.x_m, e.y_m, 0.0, q)) })
}

/// A ground-truth sample as a pose in the map frame (identity orientation
/// when truth.csv has no `theta`). `None` when not finite.
pub fn truth_pose(s: &TruthSample, t_offset_s: f64) -> Option<PoseInFrame> {
    let ts = timestamp(s.t_s + t_offset_s)?;
    if !finite(&[s.x_m, s.y_m, s.theta_rad.unwrap_or(0.0)]) {
        return None;
    }
    let q = s.theta_rad.map_or_else(identity, yaw_quaternion);
    Some(PoseInFrame { timestamp: Some(ts), frame_id: MAP_FRAME.into(), pose: Some(pose_xy(s.x_m, s.y_m, 0.0, q)) })
}

/// The transform map -> base_link of an estimate. `None` when not finite.
pub fn robot_transform(e: &PoseEstimate, t_offset_s: f64) -> Option<FrameTransforms> {
    let p = estimate_pose(e, t_offset_s)?;
    let pose = p.pose?;
    Some(FrameTransforms {
        transforms: vec![FrameTransform {
            timestamp: p.timestamp,
            parent_frame_id: MAP_FRAME.into(),
            child_frame_id: ROBOT_FRAME.into(),
            translation: pose.position,
            rotation: pose.orientation,
        }],
    })
}

/// The transforms map -> `beacon/<id>`, one per beacon with a finite
/// position (the thesis's `beacon_tf_publisher`, section 4.2).
pub fn beacon_transforms(beacons: &[Beacon], t_s: f64) -> Option<FrameTransforms> {
    let ts = timestamp(t_s)?;
    let transforms = beacons
        .iter()
        .filter(|b| finite(&[b.position.x, b.position.y, b.z_m.unwrap_or(0.0)]))
        .map(|b| FrameTransform {
            timestamp: Some(ts),
            parent_frame_id: MAP_FRAME.into(),
            child_frame_id: beacon_frame(b),
            translation: Some(Vector3 { x: b.position.x, y: b.position.y, z: b.z_m.unwrap_or(0.0) }),
            rotation: Some(identity()),
        })
        .collect();
    Some(FrameTransforms { transforms })
}

/// The particle cloud as poses in the map frame, and how many particles
/// were left out because a coordinate was not finite.
pub fn particle_poses(p: &Particles, t_s: f64) -> Option<(PosesInFrame, usize)> {
    let ts = timestamp(t_s)?;
    let n = p.len();
    let mut poses = Vec::with_capacity(n);
    for i in 0..n {
        let (x, y, th) = (p.x[i], p.y[i], p.theta[i]);
        if finite(&[x, y, th]) {
            poses.push(pose_xy(x, y, 0.0, yaw_quaternion(th)));
        }
    }
    let skipped = n - poses.len();
    Some((PosesInFrame { timestamp: Some(ts), frame_id: MAP_FRAME.into(), poses }, skipped))
}

/// A confidence ellipse of a 2-D Gaussian position.
///
/// Reference: for a 2-D Gaussian, the squared Mahalanobis distance is
/// chi-square with 2 degrees of freedom, whose quantile is
/// `-2 ln(1 - p)`; the ellipse holding probability `p` has semi-axes
/// `k sqrt(lambda_i)`, `k = sqrt(-2 ln(1 - p))`, along the covariance's
/// eigenvectors; the major axis is at `0.5 atan2(2 s_xy, s_xx - s_yy)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ellipse {
    /// Semi-major axis, m.
    pub semi_major_m: f64,
    /// Semi-minor axis, m.
    pub semi_minor_m: f64,
    /// Angle of the major axis from +x, counter-clockwise, rad, in (-pi/2, pi/2].
    pub angle_rad: f64,
    /// The scale from standard deviations to semi-axes.
    pub k: f64,
}

impl Ellipse {
    /// The `confidence` ellipse of `c`. `None` when a term is not finite,
    /// `confidence` is not in (0, 1), or `c` is not positive semi-definite
    /// (beyond rounding).
    pub fn from_cov(c: &Cov2, confidence: f64) -> Option<Ellipse> {
        if !(finite(&[c.xx, c.yy, c.xy]) && confidence > 0.0 && confidence < 1.0) {
            return None;
        }
        let scale = c.xx.abs().max(c.yy.abs()).max(c.xy.abs());
        let tol = 1e-12 * scale;
        if c.xx < -tol || c.yy < -tol || c.xx * c.yy - c.xy * c.xy < -tol * scale {
            return None;
        }
        let (l1, l2) = c.eigenvalues();
        let k = (-2.0 * (1.0 - confidence).ln()).sqrt();
        let e = Ellipse {
            semi_major_m: k * l1.max(0.0).sqrt(),
            semi_minor_m: k * l2.max(0.0).sqrt(),
            angle_rad: 0.5 * (2.0 * c.xy).atan2(c.xx - c.yy),
            k,
        };
        finite(&[e.semi_major_m, e.semi_minor_m, e.angle_rad]).then_some(e)
    }
}

/// The scene update that draws an estimate's covariance ellipse (a flat
/// ellipsoid at the estimate), with the covariance terms as metadata
/// (`var_x`, `var_y`, `cov_xy`, `confidence`). Without a covariance, or
/// with one that gives no ellipse, the update deletes the previous ellipse.
pub fn covariance_scene(e: &PoseEstimate, t_offset_s: f64) -> Option<SceneUpdate> {
    let ts = timestamp(e.t_s + t_offset_s)?;
    if !finite(&[e.x_m, e.y_m]) {
        return None;
    }
    let ellipse = e.covariance.and_then(|c| Ellipse::from_cov(&c, ELLIPSE_CONFIDENCE).map(|el| (c, el)));
    let Some((c, el)) = ellipse else {
        return Some(SceneUpdate {
            deletions: vec![SceneEntityDeletion {
                timestamp: Some(ts),
                r#type: foxglove::messages::scene_entity_deletion::Type::MatchingId as i32,
                id: ELLIPSE_ENTITY.into(),
            }],
            entities: vec![],
        });
    };
    let kv = |k: &str, v: f64| KeyValuePair { key: k.into(), value: format!("{v:?}") };
    Some(SceneUpdate {
        deletions: vec![],
        entities: vec![SceneEntity {
            timestamp: Some(ts),
            frame_id: MAP_FRAME.into(),
            id: ELLIPSE_ENTITY.into(),
            metadata: vec![kv("var_x", c.xx), kv("var_y", c.yy), kv("cov_xy", c.xy), kv("confidence", ELLIPSE_CONFIDENCE)],
            spheres: vec![SpherePrimitive {
                pose: Some(pose_xy(e.x_m, e.y_m, 0.0, yaw_quaternion(el.angle_rad))),
                size: Some(Vector3 { x: 2.0 * el.semi_major_m, y: 2.0 * el.semi_minor_m, z: ELLIPSE_THICKNESS_M }),
                color: color(1.0, 0.5, 0.0, 0.35),
            }],
            ..Default::default()
        }],
    })
}

/// The map: the localization area's outline (the box the particle filter
/// covers) and one cube with a text label per beacon, entity ids `area` and
/// `beacon/<id>`. Beacons with a non-finite position are left out.
pub fn map_scene(beacons: &[Beacon], area: (Point2, Point2), t_s: f64) -> Option<SceneUpdate> {
    let ts = timestamp(t_s)?;
    let mut entities = Vec::with_capacity(beacons.len() + 1);
    let (lo, hi) = area;
    if finite(&[lo.x, lo.y, hi.x, hi.y]) {
        let corners = [(lo.x, lo.y), (hi.x, lo.y), (hi.x, hi.y), (lo.x, hi.y)];
        entities.push(SceneEntity {
            timestamp: Some(ts),
            frame_id: MAP_FRAME.into(),
            id: "area".into(),
            lines: vec![LinePrimitive {
                r#type: line_primitive::Type::LineLoop as i32,
                pose: Some(pose_xy(0.0, 0.0, 0.0, identity())),
                thickness: 0.03,
                scale_invariant: false,
                points: corners.iter().map(|&(x, y)| Point3 { x, y, z: 0.0 }).collect(),
                color: color(0.6, 0.6, 0.6, 1.0),
                ..Default::default()
            }],
            ..Default::default()
        });
    }
    for b in beacons {
        let z = b.z_m.unwrap_or(0.0);
        if !finite(&[b.position.x, b.position.y, z]) {
            continue;
        }
        let at = |dz: f64| Some(pose_xy(b.position.x, b.position.y, z + dz, identity()));
        entities.push(SceneEntity {
            timestamp: Some(ts),
            frame_id: MAP_FRAME.into(),
            id: beacon_frame(b),
            cubes: vec![CubePrimitive {
                pose: at(0.0),
                size: Some(Vector3 { x: 0.15, y: 0.15, z: 0.15 }),
                color: color(0.1, 0.4, 1.0, 1.0),
            }],
            texts: vec![TextPrimitive {
                pose: at(0.3),
                billboard: true,
                font_size: 14.0,
                scale_invariant: true,
                color: color(1.0, 1.0, 1.0, 1.0),
                text: b.id.to_string(),
            }],
            ..Default::default()
        });
    }
    Some(SceneUpdate { deletions: vec![], entities })
}

/// Largest `/beaconloc/radio_map` message, bytes: a larger map is sent
/// with every `step`-th cell of each axis (see [`radio_map_grid`]).
pub const MAX_RADIO_MAP_BYTES: usize = 16 << 20;

/// The radio map as one `foxglove.Grid` in the map frame, for the 3D
/// panel's "color by" field: `strongest_dbm` (the highest expected RSSI
/// of any beacon, an overview) and per beacon `<id>/mean_dbm`,
/// `<id>/sd_db` and `<id>/p_heard`, all float32, row-major from the
/// grid's corner. A map whose message would pass `max_bytes` keeps every
/// `step`-th cell along each axis (cells `step` times larger); the step is
/// returned (the cell size says it too). `None` when the
/// beacons are not the map's or the time is not finite.
pub fn radio_map_grid(map: &RssiMap, beacons: &[Beacon], t_s: f64, max_bytes: usize) -> Option<(Grid, usize)> {
    if beacons.len() != map.n_beacons || map.cells() == 0 {
        return None;
    }
    let ts = timestamp(t_s)?;
    let n_fields = 1 + 3 * beacons.len();
    let cell_stride = 4 * n_fields;
    let mut step = 1;
    let size = |k: usize| map.width.div_ceil(k).saturating_mul(map.height.div_ceil(k)).saturating_mul(cell_stride);
    while size(step) > max_bytes && step < map.width.max(map.height) {
        step += 1;
    }
    let (w, h) = (map.width.div_ceil(step), map.height.div_ceil(step));
    let layers: Vec<_> = (0..beacons.len()).map(|b| map.layer(b)).collect();
    let mut data = Vec::with_capacity(w * h * cell_stride);
    for j in 0..h {
        for i in 0..w {
            let c = (j * step) * map.width + i * step;
            let strongest = layers.iter().map(|l| l.0[c]).fold(f32::NEG_INFINITY, f32::max);
            data.extend_from_slice(&strongest.to_le_bytes());
            for l in &layers {
                for v in [l.0[c], l.1[c], l.2[c]] {
                    data.extend_from_slice(&v.to_le_bytes());
                }
            }
        }
    }
    let float = packed_element_field::NumericType::Float32 as i32;
    let mut fields = vec![PackedElementField { name: "strongest_dbm".into(), offset: 0, r#type: float }];
    for (k, b) in beacons.iter().enumerate() {
        for (f, name) in ["mean_dbm", "sd_db", "p_heard"].iter().enumerate() {
            fields.push(PackedElementField { name: format!("{}/{name}", b.id), offset: (4 * (1 + 3 * k + f)) as u32, r#type: float });
        }
    }
    let cell_m = map.resolution_m * step as f64;
    // The map's origin is the centre of cell (0, 0); the grid's pose is its corner.
    let corner = (map.origin.x - 0.5 * cell_m, map.origin.y - 0.5 * cell_m);
    if !finite(&[corner.0, corner.1, cell_m]) {
        return None;
    }
    let grid = Grid {
        timestamp: Some(ts),
        frame_id: MAP_FRAME.into(),
        pose: Some(pose_xy(corner.0, corner.1, 0.0, identity())),
        column_count: u32::try_from(w).ok()?,
        cell_size: Some(Vector2 { x: cell_m, y: cell_m }),
        row_stride: u32::try_from(w * cell_stride).ok()?,
        cell_stride: u32::try_from(cell_stride).ok()?,
        fields,
        data: data.into(),
    };
    Some((grid, step))
}

/// The JSON schema of the `/beaconloc/distances` messages.
pub fn distances_schema() -> serde_json::Value {
    json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "beaconloc.Distances",
        "description": "Per-beacon filtered RSSI and the range the path-loss model gives for it, for every beacon heard within the staleness window (the thesis's distances/<filter> topic)",
        "type": "object",
        "required": ["t_s", "filter", "beacons"],
        "properties": {
            "t_s": {"type": "number", "description": "scenario time, s"},
            "filter": {"type": "string", "description": "RSSI filter label, e.g. ab"},
            "beacons": {
                "type": "array",
                "items": {
                    "type": "object",
                    "required": ["id", "x_m", "y_m", "rssi_dbm", "distance_m", "last_heard_t_s"],
                    "properties": {
                        "id": {"type": "string"},
                        "x_m": {"type": "number", "description": "beacon position in the map frame, m"},
                        "y_m": {"type": "number"},
                        "rssi_dbm": {"type": "number", "description": "filtered RSSI, dBm"},
                        "distance_m": {"type": "number", "description": "range from the beacon's path-loss model, m"},
                        "last_heard_t_s": {"type": "number", "description": "time of the beacon's last accepted sample, s"}
                    }
                }
            }
        }
    })
}

/// One `/beaconloc/distances` message, and how many beacons were left out
/// (an index outside `beacons`/`models`, or a non-finite value).
pub fn distances(
    t_s: f64,
    filter: &str,
    current: &[FilteredRssi],
    beacons: &[Beacon],
    models: &[PathLossModel],
) -> Option<(serde_json::Value, usize)> {
    if !t_s.is_finite() {
        return None;
    }
    let mut rows = Vec::with_capacity(current.len());
    let mut skipped = 0;
    for f in current {
        let (Some(b), Some(m)) = (beacons.get(f.beacon), models.get(f.beacon)) else {
            skipped += 1;
            continue;
        };
        let d = m.range_for(f.rssi_dbm);
        if !finite(&[b.position.x, b.position.y, f.rssi_dbm, d, f.last_heard_t_s]) {
            skipped += 1;
            continue;
        }
        rows.push(json!({
            "id": b.id.to_string(), "x_m": b.position.x, "y_m": b.position.y,
            "rssi_dbm": f.rssi_dbm, "distance_m": d, "last_heard_t_s": f.last_heard_t_s,
        }));
    }
    Some((json!({"t_s": t_s, "filter": filter, "beacons": rows}), skipped))
}

/// A log line for the Foxglove Log panel, from `beaconloc`.
pub fn log_message(t_s: f64, level: log::Level, message: impl Into<String>) -> Option<Log> {
    Some(Log {
        timestamp: Some(timestamp(t_s)?),
        level: level as i32,
        message: message.into(),
        name: "beaconloc".into(),
        ..Default::default()
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

    fn est(x: f64, y: f64, theta: Option<f64>, cov: Option<Cov2>) -> PoseEstimate {
        PoseEstimate { t_s: 1.5, x_m: x, y_m: y, theta_rad: theta, method: "pf_ab".into(), covariance: cov }
    }

    /// A 5 x 3 map of two beacons whose values name their cell and beacon.
    fn small_map() -> RssiMap {
        let (w, h) = (5, 3);
        let mut mean = Vec::new();
        for b in 0..2 {
            for c in 0..w * h {
                mean.push(-(c as f32) - 100.0 * b as f32);
            }
        }
        let sd = vec![4.0; 2 * w * h];
        let p = (0..2 * w * h).map(|i| 0.5 + 0.01 * i as f32).collect();
        RssiMap::from_grid(Point2::new(1.0, 2.0), 0.5, w, h, 2, mean, sd, p).unwrap()
    }

    fn f32_at(g: &Grid, i: usize, j: usize, field: usize) -> f32 {
        let at = j * g.row_stride as usize + i * g.cell_stride as usize + 4 * field;
        f32::from_le_bytes(g.data[at..at + 4].try_into().unwrap())
    }

    #[test]
    fn the_radio_map_grid_holds_every_cell_and_shrinks_past_the_limit() {
        let m = small_map();
        let beacons = [Beacon::new("a", 0.0, 0.0), Beacon::new("b", 3.0, 3.0)];
        let (g, step) = radio_map_grid(&m, &beacons, 2.0, usize::MAX).unwrap();
        assert_eq!(step, 1);
        let names: Vec<&str> = g.fields.iter().map(|f| f.name.as_str()).collect();
        assert_eq!(names, ["strongest_dbm", "a/mean_dbm", "a/sd_db", "a/p_heard", "b/mean_dbm", "b/sd_db", "b/p_heard"]);
        assert_eq!((g.column_count, g.cell_stride, g.row_stride, g.data.len()), (5, 28, 140, 420));
        let corner = g.pose.as_ref().unwrap().position.as_ref().unwrap();
        assert_eq!((corner.x, corner.y), (0.75, 1.75));
        // Cell (3, 2): index 13 of beacon a (-13 dBm) and of beacon b (-113 dBm).
        assert_eq!(f32_at(&g, 3, 2, 1), -13.0);
        assert_eq!(f32_at(&g, 3, 2, 4), -113.0);
        assert_eq!(f32_at(&g, 3, 2, 0), -13.0);
        assert_eq!(f32_at(&g, 3, 2, 6), m.lookup(1, m.cell_center(3, 2)).2 as f32);
        // A limit below the full grid keeps every second cell: 3 x 2 cells of 1 m.
        let (g2, step2) = radio_map_grid(&m, &beacons, 2.0, 420 - 1).unwrap();
        assert_eq!((step2, g2.column_count, g2.data.len()), (2, 3, 6 * 28));
        assert_eq!(g2.cell_size.unwrap().x, 1.0);
        assert_eq!(f32_at(&g2, 1, 1, 1), -12.0);
        // Beacons that are not the map's, and a time that is not finite.
        assert!(radio_map_grid(&m, &beacons[..1], 2.0, usize::MAX).is_none());
        assert!(radio_map_grid(&m, &beacons, f64::NAN, usize::MAX).is_none());
    }

    /// R(theta) diag(a, b) R(theta)^T.
    fn rotated(a: f64, b: f64, theta: f64) -> Cov2 {
        let (s, c) = theta.sin_cos();
        Cov2 { xx: a * c * c + b * s * s, yy: a * s * s + b * c * c, xy: (a - b) * s * c }
    }

    fn pose_values(p: &Pose) -> Vec<f64> {
        let (v, q) = (p.position.unwrap(), p.orientation.unwrap());
        vec![v.x, v.y, v.z, q.x, q.y, q.z, q.w]
    }

    #[test]
    fn ellipse_of_a_diagonal_covariance_is_axis_aligned() {
        let e = Ellipse::from_cov(&Cov2 { xx: 4.0, yy: 1.0, xy: 0.0 }, 0.95).unwrap();
        // chi-square(2) 95 % quantile is 5.991.
        assert!((e.k * e.k - 5.991_464_547_107_979).abs() < 1e-12);
        assert!((e.semi_major_m - 2.0 * e.k).abs() < 1e-12);
        assert!((e.semi_minor_m - e.k).abs() < 1e-12);
        assert_eq!(e.angle_rad, 0.0);
        // y the larger: the major axis is along y.
        let e = Ellipse::from_cov(&Cov2 { xx: 1.0, yy: 9.0, xy: 0.0 }, 0.95).unwrap();
        assert!((e.semi_major_m - 3.0 * e.k).abs() < 1e-12);
        assert!((e.angle_rad - FRAC_PI_2).abs() < 1e-12);
    }

    #[test]
    fn ellipse_of_a_rotated_covariance_recovers_axes_and_angle() {
        // Variances 4 and 1 along axes at 30 degrees: s_xx = 3.25,
        // s_yy = 1.75, s_xy = 1.5 * sqrt(3) / 2.
        let c = Cov2 { xx: 3.25, yy: 1.75, xy: 0.75 * 3f64.sqrt() };
        let e = Ellipse::from_cov(&c, 0.95).unwrap();
        assert!((e.semi_major_m / e.k - 2.0).abs() < 1e-12, "{e:?}");
        assert!((e.semi_minor_m / e.k - 1.0).abs() < 1e-12, "{e:?}");
        assert!((e.angle_rad - PI / 6.0).abs() < 1e-12, "{e:?}");
        // Equal variances, positive correlation: the major axis at 45 degrees.
        let e = Ellipse::from_cov(&Cov2 { xx: 2.0, yy: 2.0, xy: 1.0 }, 0.5).unwrap();
        assert!((e.angle_rad - FRAC_PI_4).abs() < 1e-12);
        assert!((e.semi_major_m - e.k * 3f64.sqrt()).abs() < 1e-12);
        assert!((e.semi_minor_m - e.k).abs() < 1e-12);
        // 50 %: k^2 = 2 ln 2.
        assert!((e.k * e.k - 2.0 * 2f64.ln()).abs() < 1e-12);
    }

    #[test]
    fn ellipse_refuses_bad_covariances() {
        for c in [
            Cov2 { xx: f64::NAN, yy: 1.0, xy: 0.0 },
            Cov2 { xx: 1.0, yy: f64::INFINITY, xy: 0.0 },
            Cov2 { xx: -1.0, yy: 1.0, xy: 0.0 },
            Cov2 { xx: 1.0, yy: 1.0, xy: 2.0 },
        ] {
            assert!(Ellipse::from_cov(&c, 0.95).is_none(), "{c:?}");
        }
        assert!(Ellipse::from_cov(&Cov2 { xx: 1.0, yy: 1.0, xy: 0.0 }, 1.0).is_none());
        assert!(Ellipse::from_cov(&Cov2 { xx: 1.0, yy: 1.0, xy: 0.0 }, f64::NAN).is_none());
        // A singular covariance is a degenerate (flat) ellipse, not an error.
        let e = Ellipse::from_cov(&Cov2 { xx: 1.0, yy: 1.0, xy: 1.0 }, 0.95).unwrap();
        assert!(e.semi_minor_m.abs() < 1e-6);
    }

    #[test]
    fn estimate_pose_carries_position_and_heading() {
        let p = estimate_pose(&est(1.0, 2.0, Some(FRAC_PI_2), None), 0.0).unwrap();
        assert_eq!(p.frame_id, "map");
        let ts = p.timestamp.unwrap();
        assert_eq!((ts.sec(), ts.nsec()), (1, 500_000_000));
        let v = pose_values(&p.pose.unwrap());
        let h = FRAC_PI_4.sin();
        for (got, want) in v.iter().zip([1.0, 2.0, 0.0, 0.0, 0.0, h, h]) {
            assert!((got - want).abs() < 1e-15, "{v:?}");
        }
        // No heading: identity orientation.
        let p = estimate_pose(&est(1.0, 2.0, None, None), 0.0).unwrap();
        assert_eq!(pose_values(&p.pose.unwrap())[3..], [0.0, 0.0, 0.0, 1.0]);
    }

    #[test]
    fn non_finite_estimates_are_not_converted() {
        for e in [est(f64::NAN, 0.0, None, None), est(0.0, f64::INFINITY, None, None), est(0.0, 0.0, Some(f64::NAN), None)] {
            assert!(estimate_pose(&e, 0.0).is_none());
            assert!(robot_transform(&e, 0.0).is_none());
        }
        let mut e = est(0.0, 0.0, None, None);
        e.t_s = f64::NAN;
        assert!(estimate_pose(&e, 0.0).is_none());
        assert!(covariance_scene(&e, 0.0).is_none());
        e.t_s = -1.0;
        assert!(estimate_pose(&e, 0.0).is_none());
        assert!(estimate_pose(&e, 1.0).is_some(), "the offset makes the time representable");
    }

    #[test]
    fn covariance_scene_deletes_the_ellipse_without_a_covariance() {
        let u = covariance_scene(&est(1.0, 1.0, None, None), 0.0).unwrap();
        assert!(u.entities.is_empty());
        assert_eq!(u.deletions[0].id, ELLIPSE_ENTITY);
        let u = covariance_scene(&est(1.0, 1.0, None, Some(Cov2 { xx: f64::NAN, yy: 1.0, xy: 0.0 })), 0.0).unwrap();
        assert!(u.entities.is_empty(), "a NaN covariance is not drawn");
    }

    #[test]
    fn covariance_scene_metadata_round_trips() {
        let c = Cov2 { xx: 0.1234567890123, yy: 0.02, xy: -0.0031 };
        let u = covariance_scene(&est(1.0, 1.0, None, Some(c)), 0.0).unwrap();
        let md = &u.entities[0].metadata;
        let get = |k: &str| md.iter().find(|kv| kv.key == k).unwrap().value.parse::<f64>().unwrap();
        assert_eq!((get("var_x"), get("var_y"), get("cov_xy")), (c.xx, c.yy, c.xy));
        let s = u.entities[0].spheres[0].size.unwrap();
        let el = Ellipse::from_cov(&c, ELLIPSE_CONFIDENCE).unwrap();
        assert_eq!((s.x, s.y), (2.0 * el.semi_major_m, 2.0 * el.semi_minor_m));
    }

    #[test]
    fn map_scene_has_every_beacon_and_the_area() {
        let mut beacons = vec![Beacon::new("A", 1.0, 2.0), Beacon::new("B", 3.0, 4.0), Beacon::new("bad", f64::NAN, 0.0)];
        beacons[1].z_m = Some(2.5);
        let u = map_scene(&beacons, (Point2::new(0.0, 1.0), Point2::new(4.0, 5.0)), 0.0).unwrap();
        let ids: Vec<&str> = u.entities.iter().map(|e| e.id.as_str()).collect();
        assert_eq!(ids, ["area", "beacon/A", "beacon/B"]);
        let b = &u.entities[2];
        assert_eq!(pose_values(&b.cubes[0].pose.unwrap())[..3], [3.0, 4.0, 2.5]);
        assert_eq!(b.texts[0].text, "B");
        assert_eq!(u.entities[0].lines[0].points.len(), 4);
    }

    #[test]
    fn particles_skip_non_finite_and_count_them() {
        let mut p = Particles::with_len(4);
        p.x[1] = f64::NAN;
        p.theta[3] = f64::INFINITY;
        p.y[2] = 7.0;
        let (m, skipped) = particle_poses(&p, 2.0).unwrap();
        assert_eq!((m.poses.len(), skipped), (2, 2));
        assert_eq!(m.poses[1].position.unwrap().y, 7.0);
    }

    #[test]
    fn distances_skip_non_finite_and_unknown_beacons() {
        let beacons = vec![Beacon::new("A", 1.0, 2.0)];
        let models = vec![PathLossModel::new(-59.0, 2.0).unwrap()];
        let cur = [
            FilteredRssi { beacon: 0, rssi_dbm: -79.0, last_heard_t_s: 0.9 },
            FilteredRssi { beacon: 5, rssi_dbm: -60.0, last_heard_t_s: 0.9 },
            FilteredRssi { beacon: 0, rssi_dbm: f64::NAN, last_heard_t_s: 0.9 },
        ];
        let (v, skipped) = distances(1.0, "ab", &cur, &beacons, &models).unwrap();
        assert_eq!(skipped, 2);
        let rows = v["beacons"].as_array().unwrap();
        assert_eq!(rows.len(), 1);
        // -59 - 20 log10(d) = -79: d = 10 m.
        assert!((rows[0]["distance_m"].as_f64().unwrap() - 10.0).abs() < 1e-12);
        assert_eq!(rows[0]["id"], "A");
        assert!(serde_json::to_string(&v).unwrap().parse::<serde_json::Value>().is_ok());
    }

    #[test]
    fn timestamps_round_to_the_nanosecond() {
        // 0.3 * 1e9 is 299999999.99999994 in floating point.
        assert_eq!(nanos(0.3), Some(300_000_000));
        assert_eq!(nanos(-0.1), None);
        assert_eq!(nanos(f64::NAN), None);
        let t = timestamp(12.000000001).unwrap();
        assert_eq!((t.sec(), t.nsec()), (12, 1));
    }

    fn all_pose_values_finite(p: &PoseInFrame) -> bool {
        pose_values(p.pose.as_ref().unwrap()).iter().all(|v| v.is_finite())
    }

    proptest! {
        #[test]
        fn any_finite_estimate_converts(
            x in -1e6f64..1e6, y in -1e6f64..1e6, th in proptest::option::of(-100f64..100.0),
            t in 0f64..1e9, a in 0f64..1e4, b in 0f64..1e4, rho in -1f64..1.0,
        ) {
            let cov = Cov2 { xx: a, yy: b, xy: rho * (a * b).sqrt() };
            let mut e = est(x, y, th, Some(cov));
            e.t_s = t;
            let p = estimate_pose(&e, 0.0).unwrap();
            prop_assert!(all_pose_values_finite(&p));
            let q = p.pose.unwrap().orientation.unwrap();
            prop_assert!((q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w - 1.0).abs() < 1e-12);
            prop_assert!(robot_transform(&e, 0.0).is_some());
            let u = covariance_scene(&e, 0.0).unwrap();
            for ent in &u.entities {
                let s = ent.spheres[0].size.unwrap();
                prop_assert!(s.x.is_finite() && s.y.is_finite() && s.x >= s.y && s.y >= 0.0);
            }
        }

        #[test]
        fn any_estimate_converts_without_panic_and_never_to_nan(
            x in proptest::num::f64::ANY, y in proptest::num::f64::ANY,
            th in proptest::option::of(proptest::num::f64::ANY), t in proptest::num::f64::ANY,
            a in proptest::num::f64::ANY, b in proptest::num::f64::ANY, c in proptest::num::f64::ANY,
        ) {
            let mut e = est(x, y, th, Some(Cov2 { xx: a, yy: b, xy: c }));
            e.t_s = t;
            if let Some(p) = estimate_pose(&e, 0.0) {
                prop_assert!(all_pose_values_finite(&p));
            }
            if let Some(u) = covariance_scene(&e, 0.0) {
                for ent in &u.entities {
                    let s = ent.spheres[0].size.unwrap();
                    let p = ent.spheres[0].pose.unwrap();
                    prop_assert!(s.x.is_finite() && s.y.is_finite() && s.z.is_finite());
                    prop_assert!(pose_values(&p).iter().all(|v| v.is_finite()));
                    for kv in &ent.metadata {
                        prop_assert!(kv.value.parse::<f64>().unwrap().is_finite());
                    }
                }
            }
        }

        #[test]
        fn ellipse_reconstructs_the_covariance(a in 1e-6f64..1e3, b in 1e-6f64..1e3, theta in -PI..PI) {
            let c = rotated(a, b, theta);
            let e = Ellipse::from_cov(&c, 0.95).unwrap();
            let (l1, l2) = ((e.semi_major_m / e.k).powi(2), (e.semi_minor_m / e.k).powi(2));
            let back = rotated(l1, l2, e.angle_rad);
            let tol = 1e-9 * a.max(b);
            prop_assert!((back.xx - c.xx).abs() < tol && (back.yy - c.yy).abs() < tol && (back.xy - c.xy).abs() < tol,
                "{c:?} -> {e:?} -> {back:?}");
        }
    }
}
