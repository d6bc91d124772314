//! Simulator configuration files (YAML) for `beaconloc simulate --config`.
//!
//! A file either describes a whole scenario or starts from a preset
//! (`preset: office`) and overrides some of it. Sections and their fields
//! override the base field by field; lists (beacons, points, walls...)
//! replace the base's list. Unknown keys are errors (a typo must not be
//! ignored silently); every error names the file, and the line or the
//! field. The commented example `examples/sim-config.yaml` lists every key.
//!
//! ```yaml
//! preset: thesis-lab        # optional base
//! radio:
//!   shadowing: {sigma_db: 3.0, decorrelation_m: 2.0}
//!   fading: {rician_k: 4.0}
//! route:
//!   kidnaps: [{t: 100.0, to: [5.0, 3.0, 1.57]}]
//! ```

use std::path::Path;

use serde::Deserialize;

use beaconloc::sim::{
    self, FadingConfig, Kidnap, LaserConfig, OdometryConfig, OdometryErrors, RadioConfig, RouteConfig, ShadowingConfig, SimBeacon,
    SimConfig,
};
use beaconloc::world::{Door, FloorPlan, Material, Room, Side};
use beaconloc::{Beacon, PathLossModel, Point2, Pose2};

use crate::IoError;

/// A configuration file, read and validated.
#[derive(Debug, Clone, PartialEq)]
pub struct SimFile {
    /// The simulation to run.
    pub config: SimConfig,
    /// `name:` (default: the preset's name, or the file's stem).
    pub name: String,
    /// `description:`, if given.
    pub description: Option<String>,
    /// The base preset, if `preset:` was given.
    pub preset: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileSpec {
    preset: Option<String>,
    name: Option<String>,
    description: Option<String>,
    /// `[x_min, y_min, x_max, y_max]`.
    area: Option<[f64; 4]>,
    beacons: Option<Vec<BeaconSpec>>,
    floor_plan: Option<FloorPlanSpec>,
    radio: Option<RadioSpec>,
    route: Option<RouteSpec>,
    odometry: Option<OdometrySpec>,
    calibration: Option<CalibrationSpec>,
    fingerprints: Option<FingerprintSpec>,
    laser: Option<LaserSpecFile>,
}

/// `laser:` — a 2-D laser on the robot (scans.csv and map.yaml). Every key
/// optional: the URG-04LX at 10 Hz and its noise are the defaults.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct LaserSpecFile {
    enabled: Option<bool>,
    rate_hz: Option<f64>,
    angle_min_rad: Option<f64>,
    angle_increment_rad: Option<f64>,
    n_beams: Option<usize>,
    range_min_m: Option<f64>,
    range_max_m: Option<f64>,
    /// `[x, y, theta]` of the laser in the robot frame.
    mount: Option<[f64; 3]>,
    sigma_m: Option<f64>,
    sigma_rel: Option<f64>,
    p_dropout: Option<f64>,
    p_short: Option<f64>,
    quantum_m: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct BeaconSpec {
    id: String,
    x: f64,
    y: f64,
    z: Option<f64>,
    rssi_at_1m: f64,
    path_loss_exponent: f64,
    /// Write the true model to beacons.csv (default: the localizer must calibrate).
    #[serde(default)]
    known_model: bool,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FloorPlanSpec {
    #[serde(default)]
    walls: Vec<WallSpec>,
    #[serde(default)]
    rooms: Vec<RoomSpec>,
    #[serde(default)]
    corridors: Vec<CorridorSpec>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct WallSpec {
    from: [f64; 2],
    to: [f64; 2],
    material: Option<String>,
    attenuation_db: Option<f64>,
    /// Openings `[offset_m, width_m]` from `from`.
    #[serde(default)]
    gaps: Vec<[f64; 2]>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RoomSpec {
    name: String,
    min: [f64; 2],
    max: [f64; 2],
    material: Option<String>,
    attenuation_db: Option<f64>,
    #[serde(default)]
    doors: Vec<DoorSpec>,
    /// Only a label: no walls (they are given elsewhere).
    #[serde(default)]
    label_only: bool,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct DoorSpec {
    side: String,
    offset_m: f64,
    width_m: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct CorridorSpec {
    name: String,
    min: [f64; 2],
    max: [f64; 2],
    material: String,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RadioSpec {
    sigma_db: Option<f64>,
    loss_prob: Option<f64>,
    floor_dbm: Option<f64>,
    adv_interval_s: Option<f64>,
    adv_jitter_s: Option<f64>,
    rx_offset_db: Option<f64>,
    rx_z_m: Option<f64>,
    integer_dbm: Option<bool>,
    shadowing: Option<ShadowingSpec>,
    fading: Option<FadingSpec>,
    channel_offsets_db: Option<[f64; 3]>,
    scan: Option<ScanSpec>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ShadowingSpec {
    sigma_db: Option<f64>,
    decorrelation_m: Option<f64>,
    modes: Option<usize>,
    building_seed: Option<u64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FadingSpec {
    /// false turns fast fading off.
    enabled: Option<bool>,
    rician_k: Option<f64>,
    k_distance_exponent: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ScanSpec {
    window_s: Option<f64>,
    gap_s: Option<f64>,
    gap_jitter_s: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RouteSpec {
    /// `[x, y, theta]`.
    start: Option<[f64; 3]>,
    points: Option<Vec<[f64; 2]>>,
    dwell_s: Option<f64>,
    speed_mps: Option<f64>,
    turn_rate_rps: Option<f64>,
    truth_rate_hz: Option<f64>,
    odom_rate_hz: Option<f64>,
    kidnaps: Option<Vec<KidnapSpec>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct KidnapSpec {
    t: f64,
    to: [f64; 3],
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct OdometrySpec {
    alpha: Option<[f64; 4]>,
    translation_scale: Option<f64>,
    rotation_scale: Option<f64>,
    /// Instead of the two scales: relative wheel-radius and track-width errors.
    wheel_radius_error: Option<f64>,
    track_width_error: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct CalibrationSpec {
    distances_m: Option<Vec<f64>>,
    samples: Option<usize>,
    heading_rad: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FingerprintSpec {
    enabled: Option<bool>,
    spacing_m: Option<f64>,
    samples: Option<usize>,
}

fn set<T>(dst: &mut T, v: Option<T>) {
    if let Some(v) = v {
        *dst = v;
    }
}

fn pt(v: [f64; 2]) -> Point2 {
    Point2::new(v[0], v[1])
}

/// Reads and validates a simulator configuration file.
pub fn read_sim_config(path: &Path) -> Result<SimFile, IoError> {
    let text = std::fs::read_to_string(path).map_err(|e| IoError::Io { path: path.to_path_buf(), source: e })?;
    parse_sim_config(&text, path)
}

/// An error of one field: its name in the file (`radio.fading.rician_k`,
/// `beacons[2] (id b3)`) and why it is rejected. [`parse_sim_config`]
/// turns it into an [`IoError::Yaml`] naming the file.
type FieldError = (String, String);

fn bad(field: &str, why: impl Into<String>) -> FieldError {
    (field.to_string(), why.into())
}

/// [`read_sim_config`] on text already read; `path` is for messages.
pub fn parse_sim_config(text: &str, path: &Path) -> Result<SimFile, IoError> {
    let mut spec: FileSpec = serde_yaml_ng::from_str(text).map_err(|e| IoError::Yaml {
        path: path.to_path_buf(),
        line: e.location().map(|l| l.line() as u64),
        why: e.to_string(),
    })?;
    let field = |(field, why): FieldError| IoError::Yaml { path: path.to_path_buf(), line: None, why: format!("field `{field}`: {why}") };
    let (preset, description) = (spec.preset.take(), spec.description.take());
    let name = spec
        .name
        .take()
        .or_else(|| preset.clone())
        .or_else(|| path.file_stem().map(|s| s.to_string_lossy().to_string()))
        .unwrap_or_else(|| "simulated".into());
    let mut cfg = match &preset {
        Some(p) => sim::preset(p).map_err(|e| field(bad("preset", e.to_string())))?,
        None => SimConfig::default(),
    };
    apply_sections(&mut cfg, spec).map_err(field)?;
    Ok(SimFile { config: cfg, name, description, preset })
}

/// Overrides `cfg` with every section `s` gives (its `preset`, `name` and
/// `description` already taken), in a fixed order: the first bad field
/// reported does not depend on the order of the keys in the file. Then
/// checks the whole configuration.
fn apply_sections(cfg: &mut SimConfig, s: FileSpec) -> Result<(), FieldError> {
    if let Some(a) = s.area {
        cfg.area = area(a)?;
    }
    if let Some(bs) = s.beacons {
        cfg.beacons = beacons(bs)?;
    }
    if let Some(fp) = s.floor_plan {
        cfg.floor_plan = floor_plan(fp)?;
    }
    if let Some(r) = s.radio {
        apply_radio(&mut cfg.radio, r)?;
    }
    if let Some(r) = s.route {
        apply_route(&mut cfg.route, r)?;
    }
    if let Some(o) = s.odometry {
        apply_odometry(&mut cfg.odometry, o)?;
    }
    if let Some(c) = s.calibration {
        apply_calibration(cfg, c)?;
    }
    if let Some(f) = s.fingerprints {
        apply_fingerprints(cfg, f)?;
    }
    if let Some(l) = s.laser {
        apply_laser(&mut cfg.laser, l)?;
    }
    if cfg.beacons.is_empty() {
        return Err(bad("beacons", "no beacons (give a list, or a `preset:` to start from)"));
    }
    cfg.validate().map_err(|e| bad("(configuration)", e.to_string()))
}

/// `area: [x_min, y_min, x_max, y_max]`.
fn area(a: [f64; 4]) -> Result<(Point2, Point2), FieldError> {
    if !(a.iter().all(|v| v.is_finite()) && a[0] < a[2] && a[1] < a[3]) {
        return Err(bad("area", format!("{a:?}: expected finite [x_min, y_min, x_max, y_max] with min < max")));
    }
    Ok((Point2::new(a[0], a[1]), Point2::new(a[2], a[3])))
}

/// `beacons:` replaces the base's list; ids non-empty and unique.
fn beacons(bs: Vec<BeaconSpec>) -> Result<Vec<SimBeacon>, FieldError> {
    let mut seen = std::collections::HashSet::new();
    let mut out = Vec::with_capacity(bs.len());
    for (i, b) in bs.into_iter().enumerate() {
        let name = format!("beacons[{i}] (id {})", b.id);
        if b.id.trim().is_empty() || !seen.insert(b.id.clone()) {
            return Err(bad(&name, "ids must be non-empty and unique"));
        }
        let model = PathLossModel::new(b.rssi_at_1m, b.path_loss_exponent).map_err(|e| bad(&name, e.to_string()))?;
        if !(b.x.is_finite() && b.y.is_finite() && b.z.is_none_or(f64::is_finite)) {
            return Err(bad(&name, "x, y and z must be finite"));
        }
        let beacon = Beacon { z_m: b.z, model: b.known_model.then_some(model), ..Beacon::new(b.id.as_str(), b.x, b.y) };
        out.push(SimBeacon { beacon, true_model: model });
    }
    Ok(out)
}

/// `radio:`, field by field over the base's radio.
fn apply_radio(radio: &mut RadioConfig, r: RadioSpec) -> Result<(), FieldError> {
    set(&mut radio.sigma_db, r.sigma_db);
    set(&mut radio.loss_prob, r.loss_prob);
    set(&mut radio.floor_dbm, r.floor_dbm);
    set(&mut radio.adv_interval_s, r.adv_interval_s);
    set(&mut radio.adv_jitter_s, r.adv_jitter_s);
    set(&mut radio.rx_offset_db, r.rx_offset_db);
    set(&mut radio.rx_z_m, r.rx_z_m);
    set(&mut radio.integer_dbm, r.integer_dbm);
    set(&mut radio.channels.offsets_db, r.channel_offsets_db);
    if let Some(s) = r.shadowing {
        let sh: &mut ShadowingConfig = &mut radio.shadowing;
        set(&mut sh.sigma_db, s.sigma_db);
        set(&mut sh.decorrelation_m, s.decorrelation_m);
        set(&mut sh.modes, s.modes);
        set(&mut sh.building_seed, s.building_seed.map(Some));
    }
    if let Some(f) = r.fading {
        apply_fading(&mut radio.fading, f)?;
    }
    if let Some(s) = r.scan {
        set(&mut radio.scan.window_s, s.window_s);
        set(&mut radio.scan.gap_s, s.gap_s);
        set(&mut radio.scan.gap_jitter_s, s.gap_jitter_s);
    }
    radio.validate().map_err(|e| bad("radio", e.to_string()))
}

/// `radio.fading:`; `enabled: false` turns fast fading off, `enabled: true`
/// needs a K factor (given here or by the base).
fn apply_fading(fading: &mut FadingConfig, f: FadingSpec) -> Result<(), FieldError> {
    if f.rician_k.is_some() {
        fading.rician_k = f.rician_k;
    }
    if f.enabled == Some(false) {
        fading.rician_k = None;
    } else if f.enabled == Some(true) && fading.rician_k.is_none() {
        return Err(bad("radio.fading.rician_k", "fading enabled without a K factor"));
    }
    set(&mut fading.k_distance_exponent, f.k_distance_exponent);
    Ok(())
}

/// `route:`; `points` and `kidnaps` replace the base's lists.
fn apply_route(route: &mut RouteConfig, r: RouteSpec) -> Result<(), FieldError> {
    if let Some(s) = r.start {
        route.start = Pose2::new(s[0], s[1], s[2]);
    }
    if let Some(p) = r.points {
        route.points = p.into_iter().map(pt).collect();
    }
    set(&mut route.dwell_s, r.dwell_s);
    set(&mut route.speed_mps, r.speed_mps);
    set(&mut route.turn_rate_rps, r.turn_rate_rps);
    set(&mut route.truth_rate_hz, r.truth_rate_hz);
    set(&mut route.odom_rate_hz, r.odom_rate_hz);
    if let Some(k) = r.kidnaps {
        route.kidnaps = k.into_iter().map(|k| Kidnap { t_s: k.t, to: Pose2::new(k.to[0], k.to[1], k.to[2]) }).collect();
    }
    route.validate().map_err(|e| bad("route", e.to_string()))
}

/// `odometry:`; the systematic errors as scales or as wheel errors, not both.
fn apply_odometry(odometry: &mut OdometryConfig, o: OdometrySpec) -> Result<(), FieldError> {
    set(&mut odometry.alpha, o.alpha);
    if o.wheel_radius_error.is_some() || o.track_width_error.is_some() {
        if o.translation_scale.is_some() || o.rotation_scale.is_some() {
            return Err(bad("odometry", "give either the scales or the wheel errors, not both"));
        }
        odometry.errors =
            OdometryErrors::from_wheel_errors(o.wheel_radius_error.unwrap_or(0.0), o.track_width_error.unwrap_or(0.0))
                .map_err(|e| bad("odometry", e.to_string()))?;
    }
    set(&mut odometry.errors.translation_scale, o.translation_scale);
    set(&mut odometry.errors.rotation_scale, o.rotation_scale);
    odometry.errors.validate().map_err(|e| bad("odometry", e.to_string()))?;
    beaconloc::pf::ThesisOdometry::new(odometry.alpha).map_err(|e| bad("odometry.alpha", e.to_string()))?;
    Ok(())
}

/// `calibration:`; every distance > 0.
fn apply_calibration(cfg: &mut SimConfig, c: CalibrationSpec) -> Result<(), FieldError> {
    set(&mut cfg.calibration_distances_m, c.distances_m);
    set(&mut cfg.calibration_samples, c.samples);
    if c.heading_rad.is_some() {
        cfg.calibration_heading_rad = c.heading_rad;
    }
    for (i, &d) in cfg.calibration_distances_m.iter().enumerate() {
        if !(d.is_finite() && d > 0.0) {
            return Err(bad(&format!("calibration.distances_m[{i}]"), format!("{d}: must be > 0")));
        }
    }
    Ok(())
}

/// `fingerprints:`; `enabled: false` drops the survey.
fn apply_fingerprints(cfg: &mut SimConfig, f: FingerprintSpec) -> Result<(), FieldError> {
    if f.spacing_m.is_some() {
        cfg.fingerprint_spacing_m = f.spacing_m;
    }
    set(&mut cfg.fingerprint_samples, f.samples);
    if f.enabled == Some(false) {
        cfg.fingerprint_spacing_m = None;
    }
    if let Some(h) = cfg.fingerprint_spacing_m {
        if !(h.is_finite() && h > 0.0) {
            return Err(bad("fingerprints.spacing_m", format!("{h}: must be > 0")));
        }
    }
    Ok(())
}

/// `laser:`; over the base's laser, or the default one when the base has none.
fn apply_laser(laser: &mut Option<LaserConfig>, l: LaserSpecFile) -> Result<(), FieldError> {
    if l.enabled == Some(false) {
        *laser = None;
        return Ok(());
    }
    let mut c = laser.take().unwrap_or_default();
    set(&mut c.rate_hz, l.rate_hz);
    set(&mut c.spec.angle_min_rad, l.angle_min_rad);
    set(&mut c.spec.angle_increment_rad, l.angle_increment_rad);
    set(&mut c.spec.n_beams, l.n_beams);
    set(&mut c.spec.range_min_m, l.range_min_m);
    set(&mut c.spec.range_max_m, l.range_max_m);
    if let Some(m) = l.mount {
        c.spec.mount = Pose2::new(m[0], m[1], m[2]);
    }
    set(&mut c.noise.sigma_m, l.sigma_m);
    set(&mut c.noise.sigma_rel, l.sigma_rel);
    set(&mut c.noise.p_dropout, l.p_dropout);
    set(&mut c.noise.p_short, l.p_short);
    set(&mut c.noise.quantum_m, l.quantum_m);
    c.validate().map_err(|e| bad("laser", e.to_string()))?;
    *laser = Some(c);
    Ok(())
}

fn material_db(material: &Option<String>, attenuation_db: Option<f64>) -> Result<f64, String> {
    match (material, attenuation_db) {
        (Some(_), Some(_)) => Err("give `material` or `attenuation_db`, not both".into()),
        (Some(m), None) => m.parse::<Material>().map(Material::attenuation_db).map_err(|e| e.to_string()),
        (None, Some(db)) => Ok(db),
        (None, None) => Err("needs `material` or `attenuation_db`".into()),
    }
}

fn floor_plan(fp: FloorPlanSpec) -> Result<FloorPlan, FieldError> {
    let mut plan = FloorPlan::default();
    for (i, w) in fp.walls.iter().enumerate() {
        let f = || format!("floor_plan.walls[{i}]");
        let db = material_db(&w.material, w.attenuation_db).map_err(|e| (f(), e))?;
        let gaps: Vec<(f64, f64)> = w.gaps.iter().map(|g| (g[0], g[1])).collect();
        plan.add_wall_with_gaps(pt(w.from), pt(w.to), db, &gaps).map_err(|e| (f(), e.to_string()))?;
    }
    for (i, r) in fp.rooms.iter().enumerate() {
        let f = || format!("floor_plan.rooms[{i}] ({})", r.name);
        if r.label_only {
            if r.material.is_some() || r.attenuation_db.is_some() || !r.doors.is_empty() {
                return Err((f(), "a label_only room has no walls, so no material or doors".into()));
            }
            let (lo, hi) = (pt(r.min), pt(r.max));
            if !(lo.is_finite() && hi.is_finite() && lo.x < hi.x && lo.y < hi.y) {
                return Err((f(), "min must be below and left of max".into()));
            }
            plan.rooms.push(Room { name: r.name.clone(), lo, hi });
            continue;
        }
        let db = material_db(&r.material, r.attenuation_db).map_err(|e| (f(), e))?;
        let doors = r
            .doors
            .iter()
            .map(|d| Ok(Door { side: d.side.parse::<Side>().map_err(|e| e.to_string())?, offset_m: d.offset_m, width_m: d.width_m }))
            .collect::<Result<Vec<_>, String>>()
            .map_err(|e| (f(), e))?;
        plan.add_room_db(&r.name, pt(r.min), pt(r.max), db, &doors).map_err(|e| (f(), e.to_string()))?;
    }
    for (i, c) in fp.corridors.iter().enumerate() {
        let f = || format!("floor_plan.corridors[{i}] ({})", c.name);
        let m = c.material.parse::<Material>().map_err(|e| (f(), e.to_string()))?;
        plan.add_corridor(&c.name, pt(c.min), pt(c.max), m).map_err(|e| (f(), e.to_string()))?;
    }
    plan.validate().map_err(|e| ("floor_plan".to_string(), e.to_string()))?;
    Ok(plan)
}
