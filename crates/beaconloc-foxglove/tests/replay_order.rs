//! The replay order gives the offline pipeline's poses: feeding
//! `replay::events` to an `OnlineLocator` reproduces `locate::locate` on
//! the independent example scenario (../shared/peers/example-scenario).

use std::path::PathBuf;

use beaconloc::pipeline::{self, resolve_models, Calibrate, LocateConfig, Method};
use beaconloc::pipeline::online::OnlineLocator;
use beaconloc::{PathLossModel, Scenario};
use beaconloc_foxglove::replay::{events, Event};

fn example() -> Option<Scenario> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/peers/example-scenario");
    if !dir.join("beacons.csv").exists() {
        assert!(std::env::var("CI").as_deref() != Ok("true"), "CI: {} is missing", dir.display());
        eprintln!("skipped: {} is missing (it sits beside the repository in CI)", dir.display());
        return None;
    }
    Some(beaconloc_io::read_scenario(&dir).expect("example scenario").0)
}

fn replayed(s: &Scenario, method: Method, models: &[PathLossModel], cfg: &LocateConfig) -> Vec<beaconloc::PoseEstimate> {
    let mut loc = OnlineLocator::new(&s.beacons, models, &s.fingerprints, method, cfg, !s.odom.is_empty()).unwrap();
    let mut out = Vec::new();
    for e in events(s) {
        match e {
            Event::Rssi(r) => loc.push_rssi(r, &mut out),
            Event::Odom(o) => loc.push_odom(o, &mut out),
            Event::Truth(_) => {}
        }
    }
    loc.advance(s.rssi.last().unwrap().t_s, &mut out);
    out
}

#[test]
fn replay_order_gives_the_poses_of_locate() {
    let Some(s) = example() else { return };
    let default = PathLossModel::new(-59.0, 2.0).unwrap();
    let models: Vec<PathLossModel> = resolve_models(&s, default, Calibrate::PerBeacon).into_iter().map(|(m, _)| m).collect();
    let mut cfg = LocateConfig::default();
    cfg.pf.core.n_particles = 300;
    for method in ["pf", "trilat-gn", "knn3"] {
        let method: Method = method.parse().unwrap();
        let (want, _) = pipeline::locate(&s, method, &models, &cfg, &mut ()).unwrap();
        let got = replayed(&s, method, &models, &cfg);
        assert!(!want.is_empty());
        assert_eq!(got, want, "{}", method.label());
    }
}

#[test]
fn every_sample_is_replayed_once_in_time_order() {
    let Some(s) = example() else { return };
    let ev = events(&s);
    assert_eq!(ev.len(), s.rssi.len() + s.odom.len() + s.truth.len());
    assert!(ev.windows(2).all(|w| w[0].t_s() <= w[1].t_s()));
    let n_rssi = ev.iter().filter(|e| matches!(e, Event::Rssi(_))).count();
    assert_eq!(n_rssi, s.rssi.len());
}
