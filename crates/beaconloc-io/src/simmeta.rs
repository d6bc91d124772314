//! What a simulated scenario's `scenario.yaml` records beside the common
//! keys of [`ScenarioMeta`]: the preset, the kidnappings, the walls, rooms
//! and area (for map plots), and the beacons' true models.
//!
//! The keys sit at the top level of the same file, so a reader that knows
//! only [`ScenarioMeta`] still loads it (it ignores them), and this reader
//! ignores every other key. `beacons_true` uses the shape the peers'
//! generator writes (`id, x, y, z, rssi_at_1m, path_loss_exponent`), so
//! the same tooling reads both.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::{IoError, ScenarioMeta, META_FILE};

/// A kidnapping: at `t` the robot was carried from `from` to `to`
/// (`[x, y, theta]`, map frame) with no odometry of the jump.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct KidnapMeta {
    /// When, s.
    pub t: f64,
    /// True pose before, `[x, y, theta]`.
    pub from: [f64; 3],
    /// True pose after, `[x, y, theta]`.
    pub to: [f64; 3],
}

/// A named axis-aligned area (room, corridor, rack).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RoomMeta {
    /// Its name.
    pub name: String,
    /// Lower-left corner `[x, y]`, m.
    pub min: [f64; 2],
    /// Upper-right corner `[x, y]`, m.
    pub max: [f64; 2],
}

/// A beacon's true radio parameters (not known to the localizer).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BeaconTruthMeta {
    /// The id in beacons.csv.
    pub id: String,
    /// x, m.
    pub x: f64,
    /// y, m.
    pub y: f64,
    /// Height, m.
    #[serde(default)]
    pub z: Option<f64>,
    /// True RSSI at 1 m, dBm.
    pub rssi_at_1m: f64,
    /// True path-loss exponent.
    pub path_loss_exponent: f64,
}

/// The simulator's keys of `scenario.yaml`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SimMeta {
    /// The preset it came from, if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub preset: Option<String>,
    /// The area `[x_min, y_min, x_max, y_max]`, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub area: Option<[f64; 4]>,
    /// Walls as rows `[x1, y1, x2, y2, attenuation_db]`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub walls: Vec<[f64; 5]>,
    /// Named areas.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub rooms: Vec<RoomMeta>,
    /// Kidnappings, in time order.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub kidnaps: Vec<KidnapMeta>,
    /// The beacons' true models.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub beacons_true: Vec<BeaconTruthMeta>,
}

impl SimMeta {
    /// Built from a simulation's configuration and what happened in it.
    pub fn from_sim(cfg: &beaconloc::sim::SimConfig, truth: &beaconloc::sim::SimTruth, preset: Option<&str>) -> Self {
        let (lo, hi) = cfg.area;
        let pose = |p: beaconloc::Pose2| [p.x, p.y, p.theta];
        SimMeta {
            preset: preset.map(str::to_string),
            area: Some([lo.x, lo.y, hi.x, hi.y]),
            walls: cfg.floor_plan.walls.iter().map(|w| [w.a.x, w.a.y, w.b.x, w.b.y, w.attenuation_db]).collect(),
            rooms: cfg
                .floor_plan
                .rooms
                .iter()
                .map(|r| RoomMeta { name: r.name.clone(), min: [r.lo.x, r.lo.y], max: [r.hi.x, r.hi.y] })
                .collect(),
            kidnaps: truth.kidnaps.iter().map(|k| KidnapMeta { t: k.t_s, from: pose(k.from), to: pose(k.to) }).collect(),
            beacons_true: cfg
                .beacons
                .iter()
                .map(|b| BeaconTruthMeta {
                    id: b.beacon.id.to_string(),
                    x: b.beacon.position.x,
                    y: b.beacon.position.y,
                    z: b.beacon.z_m,
                    rssi_at_1m: b.true_model.rssi_at_1m_dbm,
                    path_loss_exponent: b.true_model.path_loss_exponent,
                })
                .collect(),
        }
    }

    /// The `walls` rows as the core's floor plan (the inverse of
    /// [`SimMeta::from_sim`]'s rows); `path` names the file in errors.
    pub fn floor_plan(&self, path: &Path) -> Result<beaconloc::world::FloorPlan, IoError> {
        let mut plan = beaconloc::world::FloorPlan::default();
        for (i, w) in self.walls.iter().enumerate() {
            let wall = beaconloc::world::Wall::new(beaconloc::Point2::new(w[0], w[1]), beaconloc::Point2::new(w[2], w[3]), w[4])
                .map_err(|e| IoError::Yaml { path: path.to_path_buf(), line: None, why: format!("walls[{i}]: {e}") })?;
            plan.add_wall(wall);
        }
        Ok(plan)
    }

    fn check(&self, path: &Path) -> Result<(), IoError> {
        let bad = |why: String| Err(IoError::Yaml { path: path.to_path_buf(), line: None, why });
        for (i, k) in self.kidnaps.iter().enumerate() {
            if !(k.t.is_finite() && k.from.iter().chain(&k.to).all(|v| v.is_finite())) {
                return bad(format!("kidnaps[{i}]: every number must be finite"));
            }
        }
        for (i, w) in self.walls.iter().enumerate() {
            if !w.iter().all(|v| v.is_finite()) {
                return bad(format!("walls[{i}]: every number must be finite"));
            }
        }
        if let Some(a) = self.area {
            if !a.iter().all(|v| v.is_finite()) {
                return bad("area: every number must be finite".into());
            }
        }
        Ok(())
    }
}

#[derive(Serialize)]
struct Both<'a> {
    #[serde(flatten)]
    base: &'a ScenarioMeta,
    #[serde(flatten)]
    sim: &'a SimMeta,
}

/// Writes `dir/scenario.yaml` with the keys of both `meta` and `sim` (to
/// `scenario.yaml.tmp`, then renamed).
pub fn write_sim_meta(dir: &Path, meta: &ScenarioMeta, sim: &SimMeta) -> Result<(), IoError> {
    let path = dir.join(META_FILE);
    meta.parked_intervals(&path)?;
    sim.check(&path)?;
    crate::meta::write_meta_as(dir, &Both { base: meta, sim })
}

/// Reads the simulator's keys of `dir/scenario.yaml`; `Ok(None)` when the
/// file does not exist. Other keys are ignored.
pub fn read_sim_meta(dir: &Path) -> Result<Option<SimMeta>, IoError> {
    let Some((sim, path)) = crate::meta::read_meta_as::<SimMeta>(dir)? else { return Ok(None) };
    sim.check(&path)?;
    Ok(Some(sim))
}
