//! Global localization with the laser: converges on an asymmetric map,
//! stays ambiguous between twin rooms (the motivation for BLE).

mod amcl_fixtures;

use std::sync::Arc;

use amcl_fixtures::*;
use beaconloc::amcl::{Aggregation, AmclConfig, FusedConfig, FusedLocalizer, FusionMode, LikelihoodField, LikelihoodFieldConfig};
use beaconloc::world::grid::OccupancyGrid;
use beaconloc::world::laser::LaserSpec;
use beaconloc::pipeline::LocateConfig;
use beaconloc::pf::BookOdometry;
use beaconloc::{seeded_rng, OdomSample, Point2, Pose2};

/// Drives a circle for `duration_s` with 5 Hz scans and 10 Hz odometry
/// through a laser-only localizer started by global localization, calling
/// `look(localizer, truth)` after every update; returns it with the final
/// truth.
fn drive(
    g: Arc<OccupancyGrid>,
    centre: Point2,
    seed: u64,
    duration_s: f64,
    field_cfg: LikelihoodFieldConfig,
    mut look: impl FnMut(&FusedLocalizer<LikelihoodField, BookOdometry>, Pose2),
) -> (FusedLocalizer<LikelihoodField, BookOdometry>, Pose2) {
    let field = LikelihoodField::new(&g, field_cfg).unwrap();
    let cfg = FusedConfig {
        mode: FusionMode::LaserOnly,
        amcl: AmclConfig { max_particles: 5000, ..AmclConfig::default() },
        seed,
        ..FusedConfig::default()
    };
    let motion = BookOdometry::new(beaconloc::pf::motion::BOOK_ALPHA).unwrap();
    let mut loc = FusedLocalizer::new(g.clone(), field, motion, &[], &[], &LocateConfig::default(), cfg).unwrap();
    let mut rng = seeded_rng(1000 + seed);
    let spec = LaserSpec::urg_04lx();
    let (r, w) = (0.8, 0.375);
    let mut prev = on_circle(centre, r, 0.0, w, 0.0);
    let mut odom = Pose2::new(0.0, 0.0, 0.0);
    let mut truth = prev;
    let steps = (duration_s / 0.1).round() as usize;
    for k in 0..=steps {
        let t = k as f64 * 0.1;
        truth = on_circle(centre, r, 0.0, w, t);
        odom = integrate_odom(odom, prev, truth, 0.02, &mut rng);
        prev = truth;
        loc.push_odom(OdomSample { t_s: t, pose_in_odom: odom });
        if k.is_multiple_of(2) && loc.push_scan(&scan(&g, spec, truth, t, 0.02, &mut rng)).is_some() {
            look(&loc, truth);
        }
    }
    (loc, truth)
}

#[test]
fn global_localization_converges_on_an_asymmetric_map() {
    let g = Arc::new(l_room());
    for seed in [1, 2, 3] {
        let (loc, truth) = drive(g.clone(), Point2::new(2.2, 2.0), seed, 30.0, LikelihoodFieldConfig::default(), |_, _| {});
        let e = loc.estimate();
        let (d, a) = errors(e.pose, truth);
        let s = loc.stats();
        assert!(d < 0.3 && a < 10f64.to_radians(), "seed {seed}: {d:.3} m, {:.1} deg, {e:?} {s:?}", a.to_degrees());
        // Converged, so KLD shrank the set from 5000.
        assert!(loc.particles().len() < 2000, "seed {seed}: {} particles", loc.particles().len());
        assert!(s.updates > 20 && s.skipped_scans == 0 && s.weight_resets == 0, "{s:?}");
    }
}

/// Share of the particles in room 2, and share within 0.5 m of the truth
/// or of its twin in the other room.
fn shares(loc: &FusedLocalizer<LikelihoodField, BookOdometry>, truth: Pose2) -> (f64, f64) {
    let p = loc.particles();
    let n = p.len() as f64;
    let twin = Point2::new(if truth.x < ROOM_SHIFT_M { truth.x + ROOM_SHIFT_M } else { truth.x - ROOM_SHIFT_M }, truth.y);
    let near = |i: usize, q: Point2| Point2::new(p.x[i], p.y[i]).distance(&q) < 0.5;
    let in_room2 = (0..p.len()).filter(|&i| p.x[i] > ROOM_SHIFT_M).count() as f64 / n;
    let explained = (0..p.len()).filter(|&i| near(i, truth.position()) || near(i, twin)).count() as f64 / n;
    (in_room2, explained)
}

/// With nav2's flat `1 + sum pz^3` weighting the laser localizes up to
/// the room: the particles gather at the truth and at its twin in the
/// other room, and both rooms keep a real share.
#[test]
fn twin_rooms_stay_ambiguous_for_the_laser() {
    let g = Arc::new(twin_rooms());
    let nav2 = LikelihoodFieldConfig { aggregation: Aggregation::Nav2Cubed, ..LikelihoodFieldConfig::default() };
    for seed in 1..=4 {
        let (loc, truth) = drive(g.clone(), Point2::new(2.0, 2.0), seed, 30.0, nav2, |_, _| {});
        let (in_room2, explained) = shares(&loc, truth);
        assert!(explained > 0.8, "seed {seed}: {explained} {:?}", loc.estimate());
        assert!((0.1..=0.9).contains(&in_room2), "seed {seed}: {in_room2} of the particles in room 2");
        assert!(loc.estimate().n_clusters >= 2, "{:?}", loc.estimate());
    }
}

/// With the book's product of densities the laser is as blind to the room
/// but overconfident: the first resampling keeps the best few particles,
/// all in one room, chosen by the noise. Every run ends at the truth or at
/// its twin; over 8 seeds both happen (5 right, 3 wrong when written).
#[test]
fn twin_rooms_product_model_picks_a_room_at_random() {
    let g = Arc::new(twin_rooms());
    let mut wrong_room = 0;
    for seed in 1..=8 {
        let (loc, truth) = drive(g.clone(), Point2::new(2.0, 2.0), seed, 30.0, LikelihoodFieldConfig::default(), |_, _| {});
        let (_, explained) = shares(&loc, truth);
        let e = loc.estimate();
        assert!(explained > 0.8, "seed {seed}: {explained} {e:?}");
        let twin = Point2::new(truth.x + ROOM_SHIFT_M, truth.y);
        let (d_truth, d_twin) = (e.pose.position().distance(&truth.position()), e.pose.position().distance(&twin));
        assert!(d_truth.min(d_twin) < 0.3, "seed {seed}: {e:?}");
        if d_twin < d_truth {
            wrong_room += 1;
        }
    }
    assert!((1..=7).contains(&wrong_room), "the laser chose the wrong room {wrong_room} times of 8");
}
