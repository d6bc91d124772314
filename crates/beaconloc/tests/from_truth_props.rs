//! Properties of calibration from known poses
//! (`beaconloc::rssi::calibration::from_truth`): noise-free readings give back
//! the parameters that made them, whatever the loss; a shift of every
//! receiver offset is absorbed by the reference receiver.

use beaconloc::rssi::calibration::from_truth::{fit_from_truth, FromTruthConfig, RobustLoss, TruthReading};
use proptest::prelude::*;

fn readings(beacons: &[(f64, f64)], offsets: &[f64], distances: &[f64]) -> Vec<TruthReading> {
    let mut out = Vec::new();
    for (b, &(a, n)) in beacons.iter().enumerate() {
        for (r, &o) in offsets.iter().enumerate() {
            for &d in distances {
                out.push(TruthReading { beacon: b, receiver: r, distance_m: d, rssi_dbm: a + o - 10.0 * n * d.log10() });
            }
        }
    }
    out
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn noise_free_readings_are_recovered(
        beacons in prop::collection::vec((-80.0..-45.0f64, 1.0..4.0f64), 1..5),
        // Relative offsets stay inside the default bounds (+-30 dB).
        offsets in prop::collection::vec(-14.0..14.0f64, 1..4),
        distances in prop::collection::vec(0.3..20.0f64, 10..14),
        loss in prop_oneof![Just(RobustLoss::Squared), Just(RobustLoss::Huber { k: 1.345 }), Just(RobustLoss::Cauchy { c: 2.385 })],
    ) {
        // Distinct distances, at least two far enough apart to fix the exponent.
        let spread = distances.iter().cloned().fold(f64::NEG_INFINITY, f64::max) / distances.iter().cloned().fold(f64::INFINITY, f64::min);
        prop_assume!(spread > 1.5);
        let r = readings(&beacons, &offsets, &distances);
        let cfg = FromTruthConfig { loss, prior_sigma_rssi_at_1m_db: f64::INFINITY, prior_sigma_exponent: f64::INFINITY, ..FromTruthConfig::default() };
        let fit = fit_from_truth(&r, beacons.len(), offsets.len(), &cfg).unwrap();
        let r0 = fit.reference_receiver;
        prop_assert!(fit.at_bounds.is_empty(), "{:?}", fit.at_bounds);
        for (b, &(a, n)) in beacons.iter().enumerate() {
            let m = fit.models[b].unwrap();
            prop_assert!((m.rssi_at_1m_dbm - (a + offsets[r0])).abs() < 1e-6, "beacon {}: {} vs {}", b, m.rssi_at_1m_dbm, a + offsets[r0]);
            prop_assert!((m.path_loss_exponent - n).abs() < 1e-6);
        }
        for (k, &o) in offsets.iter().enumerate() {
            prop_assert!((fit.receiver_offsets_db[k] - (o - offsets[r0])).abs() < 1e-6);
        }
        if beacons.len() == 1 {
            prop_assert!((fit.pooled.path_loss_exponent - beacons[0].1).abs() < 1e-6);
        }
    }
}
