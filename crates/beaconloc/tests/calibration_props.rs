//! Path-loss calibration: exact recovery, outlier rejection, noise
//! estimation, two-point interpolation, conditioning and polynomial fits.

use beaconloc::rssi::calibration::{
    fit_least_squares, fit_polynomial, fit_polynomial_in, fit_pooled, fit_two_point, samples_by_beacon, Conditioning,
    FitMethod, PolyVariable,
};
use beaconloc::{seeded_rng, CalibrationSample, Error, PathLossModel};
use proptest::prelude::*;
use rand::Rng;
use rand_distr::{Distribution, Normal};

/// Distances of a typical survey, 0.5 to 6 m, `per_point` samples each.
fn survey(model: &PathLossModel, per_point: usize) -> Vec<(f64, f64)> {
    let ds = [0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0];
    ds.iter().flat_map(|&d| std::iter::repeat_n((d, model.rssi_at(d)), per_point)).collect()
}

fn with_noise(samples: &[(f64, f64)], sigma: f64, seed: u64) -> Vec<(f64, f64)> {
    let mut rng = seeded_rng(seed);
    let n = Normal::new(0.0, sigma).unwrap();
    samples.iter().map(|&(d, r)| (d, r + n.sample(&mut rng))).collect()
}

fn ssr_log_linear(model: &PathLossModel, samples: &[(f64, f64)]) -> f64 {
    samples.iter().map(|&(d, r)| (r - model.rssi_at(d)).powi(2)).sum()
}

proptest! {
    #[test]
    fn least_squares_recovers_exact_model(a in -80.0f64..-40.0, n in 1.2f64..4.0) {
        let truth = PathLossModel::new(a, n).unwrap();
        let fit = fit_least_squares(&survey(&truth, 3), 3.0).unwrap();
        prop_assert!((fit.model.rssi_at_1m_dbm - a).abs() < 1e-9);
        prop_assert!((fit.model.path_loss_exponent - n).abs() < 1e-9);
        prop_assert_eq!(fit.n_rejected, 0);
        prop_assert!(fit.residual_sigma_db < 1e-9);
        prop_assert!(fit.conditioning.ok, "{:?}", fit.conditioning);
        prop_assert_eq!(fit.method, FitMethod::LeastSquares);
    }

    #[test]
    fn two_point_reproduces_exact_model(a in -80.0f64..-40.0, n in 1.2f64..4.0) {
        let truth = PathLossModel::new(a, n).unwrap();
        let fit = fit_two_point(&survey(&truth, 2)).unwrap();
        prop_assert!((fit.model.rssi_at_1m_dbm - a).abs() < 1e-9);
        prop_assert!((fit.model.path_loss_exponent - n).abs() < 1e-9);
        prop_assert!(fit.residual_sigma_db < 1e-9);
        prop_assert_eq!(fit.n_used, 4);
        // Eq. 2.8 written out, at a distance between the two points.
        let (d1, d2, d) = (0.5f64, 6.0f64, 2.7f64);
        let (p1, p2) = (truth.rssi_at(d1), truth.rssi_at(d2));
        let eq_2_8 = (p1 - p2) * (d.log10() - d2.log10()) / (d1.log10() - d2.log10()) + p2;
        prop_assert!((fit.model.rssi_at(d) - eq_2_8).abs() < 1e-9);
    }

    #[test]
    fn polynomial_in_log_distance_fits_at_least_as_well_as_log_linear(
        seed in 0u64..1000, order in 2usize..=3,
    ) {
        // Order 1 in log10(d) is the log-distance model: nested, so never worse.
        let truth = PathLossModel::new(-60.0, 2.2).unwrap();
        let s = with_noise(&survey(&truth, 4), 3.0, seed);
        let ls = fit_least_squares(&s, f64::INFINITY).unwrap();
        let poly = fit_polynomial_in(&s, order, PolyVariable::Log10Distance).unwrap();
        let ssr_poly = poly.rms_residual_db.powi(2) * s.len() as f64;
        prop_assert!(ssr_poly <= ssr_log_linear(&ls.model, &s) * (1.0 + 1e-9) + 1e-9);
    }

    #[test]
    fn polynomial_order3_fits_at_least_as_well_as_order2(seed in 0u64..1000) {
        let truth = PathLossModel::new(-55.0, 2.5).unwrap();
        let s = with_noise(&survey(&truth, 3), 3.0, seed);
        for var in [PolyVariable::Distance, PolyVariable::Log10Distance] {
            let p2 = fit_polynomial_in(&s, 2, var).unwrap();
            let p3 = fit_polynomial_in(&s, 3, var).unwrap();
            prop_assert!(p3.rms_residual_db <= p2.rms_residual_db + 1e-9);
        }
    }
}

#[test]
fn outlier_rejection_recovers_model_with_10_percent_shifted() {
    let truth = PathLossModel::new(-62.0, 2.4).unwrap();
    let mut s = survey(&truth, 10);
    let mut rng = seeded_rng(25);
    let shifted = s.len() / 10;
    for i in rand::seq::index::sample(&mut rng, s.len(), shifted) {
        s[i].1 -= 25.0;
    }
    let plain = fit_least_squares(&s, f64::INFINITY).unwrap();
    assert!((plain.model.path_loss_exponent - 2.4).abs() > 0.02 || (plain.model.rssi_at_1m_dbm + 62.0).abs() > 0.5);
    let fit = fit_least_squares(&s, 3.0).unwrap();
    assert_eq!(fit.n_rejected, shifted);
    assert!((fit.model.path_loss_exponent - 2.4).abs() < 1e-9, "{:?}", fit.model);
    assert!((fit.model.rssi_at_1m_dbm + 62.0).abs() < 1e-9);
}

#[test]
fn outlier_rejection_with_noise_and_10_percent_outliers() {
    let truth = PathLossModel::new(-62.0, 2.4).unwrap();
    let mut s = with_noise(&survey(&truth, 30), 2.0, 99);
    for sample in s.iter_mut().step_by(10) {
        sample.1 -= 25.0;
    }
    let fit = fit_least_squares(&s, 3.0).unwrap();
    assert!(fit.n_rejected >= s.len() / 10, "{}", fit.n_rejected);
    assert!(fit.n_rejected <= s.len() / 10 + 5, "{}", fit.n_rejected);
    assert!((fit.model.path_loss_exponent - 2.4).abs() < 3.0 * fit.std_err_exponent + 0.05, "{fit:?}");
    assert!((fit.model.rssi_at_1m_dbm + 62.0).abs() < 3.0 * fit.std_err_rssi_at_1m + 0.2, "{fit:?}");
}

#[test]
fn fitted_sigma_matches_noise() {
    let truth = PathLossModel::new(-59.0, 2.0).unwrap();
    for seed in 0..5 {
        let s = with_noise(&survey(&truth, 30), 3.0, seed);
        let fit = fit_least_squares(&s, 3.0).unwrap();
        assert!((fit.residual_sigma_db / 3.0 - 1.0).abs() < 0.15, "seed {seed}: {}", fit.residual_sigma_db);
        // The standard errors are honest: truth within 3 of them.
        assert!((fit.model.path_loss_exponent - 2.0).abs() < 3.0 * fit.std_err_exponent, "seed {seed}");
        assert!((fit.model.rssi_at_1m_dbm + 59.0).abs() < 3.0 * fit.std_err_rssi_at_1m, "seed {seed}");
        assert!(fit.conditioning.ok, "{:?}", fit.conditioning);
    }
}

#[test]
fn thesis_beacon_c_is_ill_conditioned() {
    // Table 5.1, curve fit: a = 68.215, b = 0.984.
    let c = PathLossModel::from_thesis_ab(68.215, 0.984).unwrap();
    assert!((c.path_loss_exponent - 0.0984).abs() < 1e-12);
    let fit = fit_least_squares(&with_noise(&survey(&c, 20), 2.0, 5), 3.0).unwrap();
    assert!(!fit.conditioning.ok);
    assert!(fit.conditioning.reasons.iter().any(|r| r.contains("exponent")), "{:?}", fit.conditioning);
    assert!(fit.conditioning.reasons.iter().any(|r| r.contains("1 dB")), "{:?}", fit.conditioning);
    assert!(!Conditioning::of_model(&c).ok);
    // Beacon A's fit is fine.
    assert!(Conditioning::of_model(&PathLossModel::from_thesis_ab(50.167, 28.480).unwrap()).ok);
}

#[test]
fn conditioning_flags_few_distances_and_large_std_err() {
    let truth = PathLossModel::new(-59.0, 2.0).unwrap();
    let two: Vec<(f64, f64)> = survey(&truth, 3).into_iter().filter(|s| s.0 == 1.0 || s.0 == 2.0).collect();
    let fit = fit_least_squares(&two, 3.0).unwrap();
    assert!(fit.conditioning.reasons.iter().any(|r| r.contains("distinct")), "{:?}", fit.conditioning);
    // Close distances and a curvature residual (+1, -2, +1 dB): the exponent
    // stays plausible but is poorly determined.
    let close: Vec<(f64, f64)> =
        [(1.0, 1.0), (1.05, -2.0), (1.1, 1.0)].iter().map(|&(d, e)| (d, truth.rssi_at(d) + e)).collect();
    let fit = fit_least_squares(&close, f64::INFINITY).unwrap();
    assert!((1.0..=6.0).contains(&fit.model.path_loss_exponent), "{fit:?}");
    assert!(fit.conditioning.reasons.iter().any(|r| r.contains("standard error")), "{:?}", fit.conditioning);
    // Two samples: no degrees of freedom.
    let fit = fit_least_squares(&[(1.0, -59.0), (2.0, -65.0)], 3.0).unwrap();
    assert!(fit.residual_sigma_db.is_infinite() && fit.std_err_exponent.is_infinite());
    assert!(!fit.conditioning.ok);
}

#[test]
fn fits_reject_bad_input() {
    let ok = [(1.0, -59.0), (2.0, -65.0), (3.0, -68.0)];
    assert!(matches!(fit_least_squares(&[], 3.0), Err(Error::NotEnoughData(_))));
    assert_eq!(fit_least_squares(&[(f64::NAN, -60.0), (2.0, -65.0)], 3.0), Err(Error::NonFinite("distance_m")));
    assert_eq!(fit_least_squares(&[(1.0, f64::INFINITY), (2.0, -65.0)], 3.0), Err(Error::NonFinite("rssi_dbm")));
    assert!(matches!(fit_least_squares(&[(0.0, -60.0), (2.0, -65.0)], 3.0), Err(Error::InvalidParameter { .. })));
    assert!(matches!(fit_least_squares(&[(-1.0, -60.0), (2.0, -65.0)], 3.0), Err(Error::InvalidParameter { .. })));
    assert!(matches!(fit_least_squares(&[(2.0, -60.0), (2.0, -65.0)], 3.0), Err(Error::NotEnoughData(_))));
    assert!(fit_least_squares(&ok, 0.0).is_err());
    assert!(fit_least_squares(&ok, f64::NAN).is_err());
    assert!(matches!(fit_least_squares(&[(1.0, -70.0), (2.0, -60.0), (3.0, -55.0)], 3.0), Err(Error::IllConditioned(_))));
    assert!(matches!(fit_two_point(&[(2.0, -60.0), (2.0, -65.0)]), Err(Error::NotEnoughData(_))));
    assert!(matches!(fit_two_point(&[(1.0, -70.0), (2.0, -60.0)]), Err(Error::IllConditioned(_))));
    assert!(fit_two_point(&[(1.0, f64::NAN), (2.0, -60.0)]).is_err());
    assert!(fit_polynomial(&ok, 1).is_err());
    assert!(fit_polynomial(&ok, 4).is_err());
    assert!(matches!(fit_polynomial(&ok, 3), Err(Error::NotEnoughData(_))));
    assert!(fit_polynomial(&ok, 2).is_ok());
}

#[test]
fn polynomial_in_distance_is_not_nested_with_log_linear() {
    // Thesis eq. 2.3 is a polynomial in d. On exactly log-shaped data over a
    // wide range it fits worse than the log-distance model (which is exact):
    // "polynomial residual <= log-linear residual" holds only for the
    // polynomial in log10(d).
    let truth = PathLossModel::new(-59.0, 2.0).unwrap();
    let s: Vec<(f64, f64)> = [0.2, 0.5, 1.0, 2.0, 4.0, 8.0, 15.0].iter().map(|&d| (d, truth.rssi_at(d))).collect();
    let ls = fit_least_squares(&s, 3.0).unwrap();
    let poly = fit_polynomial(&s, 3).unwrap();
    assert!(ssr_log_linear(&ls.model, &s) < 1e-18);
    assert!(poly.rms_residual_db > 0.5, "{}", poly.rms_residual_db);
    let poly_log = fit_polynomial_in(&s, 3, PolyVariable::Log10Distance).unwrap();
    assert!(poly_log.rms_residual_db < 1e-9);
}

#[test]
fn polynomial_fits_curved_data_better_than_log_linear() {
    // Near-field bump then a plateau (the thesis's 5.3: flat above 2 m):
    // a cubic in d follows it, a straight line in log d does not.
    let mut rng = seeded_rng(11);
    let truth = |d: f64| -50.0 - 12.0 * d + 2.5 * d * d - 0.15 * d * d * d;
    let s: Vec<(f64, f64)> = (0..60)
        .map(|i| {
            let d = 0.5 + 0.1 * i as f64;
            (d, truth(d) + rng.random_range(-0.5..0.5))
        })
        .collect();
    let ls = fit_least_squares(&s, f64::INFINITY).unwrap();
    for order in [2, 3] {
        let p = fit_polynomial(&s, order).unwrap();
        let ssr_poly = p.rms_residual_db.powi(2) * s.len() as f64;
        assert!(ssr_poly <= ssr_log_linear(&ls.model, &s), "order {order}");
    }
    let p3 = fit_polynomial(&s, 3).unwrap();
    for (c, t) in p3.coeffs.iter().zip([-50.0, -12.0, 2.5, -0.15]) {
        assert!((c - t).abs() < 0.15 * t.abs().max(1.0), "{:?}", p3.coeffs);
    }
}

#[test]
fn polynomial_recovers_exact_coefficients_and_inverts() {
    let coeffs = [-45.0, -9.0, 0.8, -0.03];
    let f = |d: f64| coeffs.iter().rev().fold(0.0, |acc, c| acc * d + c);
    let s: Vec<(f64, f64)> = (1..=25).map(|i| (0.3 * i as f64, f(0.3 * i as f64))).collect();
    let p = fit_polynomial(&s, 3).unwrap();
    for (c, t) in p.coeffs.iter().zip(coeffs) {
        assert!((c - t).abs() < 1e-8, "{:?}", p.coeffs);
    }
    assert!(p.residual_sigma_db < 1e-9);
    assert!(p.is_monotone());
    for d in [0.3, 1.0, 2.345, 7.5] {
        assert!((p.rssi_at(d) - f(d)).abs() < 1e-9);
        let back = p.range_for(f(d)).unwrap();
        assert!((back - d).abs() < 1e-9, "{d} -> {back}");
    }
    assert_eq!(p.range_for(f(0.3) + 1.0), None, "above the fitted range");
    assert_eq!(p.range_for(f(7.5) - 1.0), None, "below the fitted range");
    assert_eq!(p.range_for(f64::NAN), None);
}

#[test]
fn non_monotone_polynomial_does_not_invert() {
    // A parabola with its vertex inside the range.
    let s: Vec<(f64, f64)> = (0..=10).map(|i| (1.0 + 0.4 * i as f64, -60.0 + (1.0 + 0.4 * i as f64 - 3.0).powi(2))).collect();
    let p = fit_polynomial(&s, 2).unwrap();
    assert!(!p.is_monotone());
    assert_eq!(p.range_for(-59.0), None);
}

#[test]
fn pooled_fit_and_grouping() {
    let a = PathLossModel::new(-60.0, 2.0).unwrap();
    let rows: Vec<CalibrationSample> = survey(&a, 2)
        .into_iter()
        .enumerate()
        .map(|(i, (d, r))| CalibrationSample { beacon: i % 2, distance_m: d, rssi_dbm: r })
        .collect();
    let groups = samples_by_beacon(&rows, 2).unwrap();
    assert_eq!(groups[0].len() + groups[1].len(), rows.len());
    let fit = fit_pooled(&groups, 3.0).unwrap();
    assert!((fit.model.path_loss_exponent - 2.0).abs() < 1e-9);
    assert!(samples_by_beacon(&rows, 1).is_err());
}

#[test]
fn fit_method_parses() {
    assert_eq!("ls".parse::<FitMethod>().unwrap(), FitMethod::LeastSquares);
    assert_eq!("interpolation".parse::<FitMethod>().unwrap(), FitMethod::TwoPoint);
    assert_eq!("poly3".parse::<FitMethod>().unwrap(), FitMethod::Polynomial { order: 3 });
    for m in [FitMethod::LeastSquares, FitMethod::TwoPoint, FitMethod::Polynomial { order: 2 }] {
        assert_eq!(m.to_string().parse::<FitMethod>().unwrap(), m);
    }
    assert!(matches!("spline".parse::<FitMethod>(), Err(Error::UnknownChoice { .. })));
}
