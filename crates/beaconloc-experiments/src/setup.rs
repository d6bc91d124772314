//! The simulated set-ups the experiments run on, and the localization
//! pipeline settings they use: each in one function, so a better simulator
//! preset can replace it in one place.

use beaconloc::pipeline::{LocateConfig, PfSettings};
use beaconloc::pf::ThesisOdometry;
use beaconloc::sim::{self, SimConfig};
use beaconloc::{FilterSpec, Point2};

use crate::Result;

/// The thesis's corridor (experiments 5.2 and 5.3): the simulator's
/// `thesis-corridor` preset (1.5 x 20 m, concrete walls, one beacon at the
/// end, a calibration survey at 0.5-20 m with 100 samples per distance).
pub fn corridor_config() -> SimConfig {
    sim::thesis_corridor()
}

/// The corridor with the thesis's fit of beacon A (table 5.1: a = 50.167,
/// b = 28.480) and only independent log-normal noise per packet, 1.5 dB (no
/// correlated shadowing, fast fading, channel offsets or scan gaps): the
/// analytic reference the experiments' tests check their numbers against
/// (std = `radio.sigma_db`, fits recover the true model).
pub fn gaussian_corridor() -> SimConfig {
    let mut cfg = corridor_config();
    cfg.beacons[0].true_model = beaconloc::PathLossModel { rssi_at_1m_dbm: -50.167, path_loss_exponent: 2.848 };
    cfg.radio.sigma_db = 1.5;
    cfg.radio.shadowing = sim::ShadowingConfig::default();
    cfg.radio.fading = sim::FadingConfig::default();
    cfg.radio.channels = sim::ChannelConfig::default();
    cfg.radio.scan = sim::ScanConfig::default();
    cfg
}

/// The thesis's robotics lab (experiment 5.5): [`sim::thesis_lab`].
pub fn lab_config() -> SimConfig {
    sim::thesis_lab()
}

/// The wheel-odometry noise the simulations draw from: the thesis motion
/// model with the `beaconloc demo` / `simulate` alphas.
pub fn odometry_noise() -> Result<ThesisOdometry> {
    Ok(ThesisOdometry::new(beaconloc::pf::motion::THESIS_ALPHA)?)
}

/// The walls to draw on map plots, as segments: the floor plan's walls,
/// or the outline of the configuration's area when it has none.
pub fn map_walls(cfg: &SimConfig) -> Vec<(Point2, Point2)> {
    if !cfg.floor_plan.walls.is_empty() {
        return cfg.floor_plan.walls.iter().map(|w| (w.a, w.b)).collect();
    }
    let (lo, hi) = cfg.area;
    let c = [lo, Point2::new(hi.x, lo.y), hi, Point2::new(lo.x, hi.y)];
    (0..4).map(|i| (c[i], c[(i + 1) % 4])).collect()
}

/// The pipeline settings `beaconloc locate` uses by default (its `--help`
/// defaults), with the RSSI filter `filter` and particle-filter seed
/// `seed`. The CLI's tests check that the two agree.
pub fn locate_config(filter: FilterSpec, seed: u64) -> Result<LocateConfig> {
    let d = LocateConfig::default();
    let cfg = LocateConfig { filter, pf: PfSettings { seed, ..d.pf }, ..d };
    cfg.validate()?;
    Ok(cfg)
}
