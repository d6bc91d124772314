//! RSSI filters: the thesis's step experiment (section 5.4), noise
//! reduction, irregular sampling, the filter bank, and FilterSpec parsing.

use beaconloc::rssi::filter::{AlphaBeta, FilterBank, FilterSpec, Kalman1D, MovingAverage, Recent, RssiFilter};
use beaconloc::{seeded_rng, Error, PathLossModel};
use proptest::prelude::*;
use rand_distr::{Distribution, Normal};

/// The thesis's 5.4 recording: one sample per second, 40 s at 1 m, 20 s at
/// 2 m, 40 s at 1 m. Returns (t, distance).
fn step_schedule() -> Vec<(f64, f64)> {
    (0..100).map(|k| (k as f64, if (40..60).contains(&k) { 2.0 } else { 1.0 })).collect()
}

fn run(filter: &mut dyn RssiFilter, samples: &[(f64, f64)]) -> Vec<f64> {
    samples.iter().map(|&(t, r)| filter.update(t, r)).collect()
}

/// Samples after the step (at index 40) until the output first covers 90 %
/// of it, counting the first sample at the new level as 1.
fn samples_to_90(out: &[f64], before: f64, after: f64) -> usize {
    let target = before + 0.9 * (after - before);
    out[40..].iter().position(|&v| if after < before { v <= target } else { v >= target }).expect("never reached 90 %") + 1
}

fn noise_free() -> (Vec<(f64, f64)>, f64, f64) {
    let m = PathLossModel::new(-59.0, 2.0).unwrap();
    let s = step_schedule().into_iter().map(|(t, d)| (t, m.rssi_at(d))).collect();
    (s, m.rssi_at(1.0), m.rssi_at(2.0))
}

#[test]
fn step_is_six_db() {
    let (_, near, far) = noise_free();
    assert!((near - far - 6.0206).abs() < 1e-3);
}

#[test]
fn alpha_beta_settings1_reaches_90_percent_in_about_4_samples() {
    let (s, near, far) = noise_free();
    let out = run(&mut AlphaBeta::new(0.35, 0.02).unwrap(), &s);
    let n = samples_to_90(&out, near, far);
    assert!((3..=6).contains(&n), "{n}");
    // The rate state overshoots a step (by about 7 %) and decays with the
    // slow pole 0.93 per sample: within 10 % of the step before it reverses.
    let step = near - far;
    let overshoot = out[40..60].iter().map(|v| far - v).fold(f64::NEG_INFINITY, f64::max);
    assert!(overshoot > 0.0 && overshoot < 0.1 * step, "{overshoot}");
    assert!((out[59] - far).abs() < 0.1 * step, "{}", out[59]);
}

#[test]
fn moving_average_reaches_step_in_n_samples() {
    let (s, near, far) = noise_free();
    for n in [2usize, 5, 10] {
        let out = run(&mut MovingAverage::new(n).unwrap(), &s);
        // Exactly at the new level after n samples, not before.
        assert!((out[40 + n - 1] - far).abs() < 1e-9, "n={n}");
        assert!((out[40 + n - 2] - far).abs() > 0.1, "n={n}");
        // 90 % needs ceil(0.9 n) samples: n for n <= 9.
        assert_eq!(samples_to_90(&out, near, far), (0.9 * n as f64).ceil() as usize, "n={n}");
    }
    let out = run(&mut MovingAverage::new(5).unwrap(), &s);
    assert_eq!(samples_to_90(&out, near, far), 5);
}

#[test]
fn alpha_beta_settings2_is_slower() {
    let (s, near, far) = noise_free();
    let n1 = samples_to_90(&run(&mut AlphaBeta::new(0.35, 0.02).unwrap(), &s), near, far);
    let n2 = samples_to_90(&run(&mut AlphaBeta::new(0.15, 0.005).unwrap(), &s), near, far);
    assert!(n2 > n1 + 3, "settings 1: {n1}, settings 2: {n2}");
}

#[test]
fn kalman_converges_to_each_level() {
    let (s, near, far) = noise_free();
    let out = run(&mut Kalman1D::new(Kalman1D::DEFAULT_Q, Kalman1D::DEFAULT_R).unwrap(), &s);
    assert!((out[39] - near).abs() < 1e-9);
    assert!((out[59] - far).abs() < 0.05, "{}", out[59]);
    assert!((out[99] - near).abs() < 0.01, "{}", out[99]);
    let n = samples_to_90(&out, near, far);
    assert!((3..=12).contains(&n), "{n}");
}

#[test]
fn recent_is_the_last_sample() {
    let (s, _, _) = noise_free();
    let out = run(&mut Recent::new(), &s);
    assert!(out.iter().zip(&s).all(|(o, (_, r))| o == r));
}

fn std_dev(v: &[f64]) -> f64 {
    let m = v.iter().sum::<f64>() / v.len() as f64;
    (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64).sqrt()
}

#[test]
fn filters_reduce_steady_state_noise() {
    let mut rng = seeded_rng(54);
    let noise = Normal::new(0.0, 3.0).unwrap();
    let samples: Vec<(f64, f64)> = (0..2000).map(|k| (k as f64, -59.0 + noise.sample(&mut rng))).collect();
    let skip = 50;
    let raw = std_dev(&samples[skip..].iter().map(|s| s.1).collect::<Vec<_>>());
    assert!((raw - 3.0).abs() < 0.3, "{raw}");
    for (name, mut f) in [
        ("ma5", Box::new(MovingAverage::new(5).unwrap()) as Box<dyn RssiFilter>),
        ("ab", Box::new(AlphaBeta::new(0.35, 0.02).unwrap())),
        ("ab2", Box::new(AlphaBeta::new(0.15, 0.005).unwrap())),
        ("kalman", Box::new(Kalman1D::new(1.0, 9.0).unwrap())),
    ] {
        let out = run(f.as_mut(), &samples);
        let sd = std_dev(&out[skip..]);
        assert!(sd < 0.7 * raw, "{name}: {sd} vs raw {raw}");
    }
    // A moving average of 5 independent samples divides the variance by 5.
    let ma = std_dev(&run(&mut MovingAverage::new(5).unwrap(), &samples)[skip..]);
    assert!((ma / raw - 1.0 / 5f64.sqrt()).abs() < 0.05, "{ma}");
}

/// Adversarial gaps: alternating 10 ms and 3 s. Without the rate bound the
/// rate learnt over 10 ms is extrapolated over 3 s and the filter diverges
/// (to 1e300 in a few thousand samples).
#[test]
fn alpha_beta_stays_bounded_with_irregular_ts() {
    let mut rng = seeded_rng(7);
    let (a, b) = (0.35, 0.02);
    let mut f = AlphaBeta::new(a, b).unwrap();
    let vmax = AlphaBeta::DEFAULT_MAX_RATE_DB_PER_S;
    let (noise_db, max_dt) = (5.0, 3.0);
    let mut t = 0.0;
    let mut worst: f64 = 0.0;
    for k in 0..20_000 {
        t += if k % 2 == 0 { 0.01 } else { max_dt };
        let z = -60.0 + rand::Rng::random_range(&mut rng, -noise_db..noise_db);
        let v = f.update(t, z);
        worst = worst.max((v + 60.0).abs());
    }
    // |e_k| <= (1 - a)(|e_(k-1)| + vmax dt) + a |noise|: the fixed point.
    let bound = ((1.0 - a) * vmax * max_dt + a * noise_db) / a;
    assert!(worst.is_finite() && worst <= bound, "worst {worst}, bound {bound}");
}

#[test]
fn alpha_beta_with_jittered_ts_tracks_a_constant() {
    let mut rng = seeded_rng(8);
    let noise = Normal::new(0.0, 3.0).unwrap();
    let mut f = AlphaBeta::new(0.35, 0.02).unwrap();
    let mut t = 0.0;
    let mut out = Vec::new();
    for _ in 0..5000 {
        t += rand::Rng::random_range(&mut rng, 0.05..0.5);
        out.push(f.update(t, -70.0 + noise.sample(&mut rng)));
    }
    let mean = out[100..].iter().sum::<f64>() / (out.len() - 100) as f64;
    assert!((mean + 70.0).abs() < 0.5, "{mean}");
    assert!(out.iter().all(|v| (v + 70.0).abs() < 15.0));
}

#[test]
fn alpha_beta_same_time_samples_do_not_divide_by_zero() {
    let mut f = AlphaBeta::new(0.35, 0.02).unwrap();
    f.update(1.0, -60.0);
    let v = f.update(1.0, -70.0);
    assert!(v.is_finite());
    assert!(f.rate_db_per_s().unwrap().abs() <= AlphaBeta::DEFAULT_MAX_RATE_DB_PER_S);
}

#[test]
fn filters_ignore_non_finite_samples() {
    for spec in ["recent", "ma", "ab", "kalman"] {
        let mut f = spec.parse::<FilterSpec>().unwrap().build().unwrap();
        f.update(0.0, -60.0);
        let before = f.value();
        assert_eq!(Some(f.update(1.0, f64::NAN)), before, "{spec}");
        assert_eq!(f.value(), before, "{spec}");
        f.reset();
        assert_eq!(f.value(), None, "{spec}");
    }
}

#[test]
fn constructors_validate() {
    assert!(AlphaBeta::new(0.0, 0.02).is_err());
    assert!(AlphaBeta::new(1.1, 0.02).is_err());
    assert!(AlphaBeta::new(1.0, 2.0).is_err());
    assert!(AlphaBeta::new(0.5, -0.1).is_err());
    assert!(AlphaBeta::new(f64::NAN, 0.1).is_err());
    assert!(AlphaBeta::new(1.0, 0.0).is_ok());
    assert!(AlphaBeta::new(0.35, 0.02).unwrap().with_min_ts_s(0.0).is_err());
    assert!(AlphaBeta::new(0.35, 0.02).unwrap().with_max_rate_db_per_s(-1.0).is_err());
    assert!(MovingAverage::new(0).is_err());
    assert!(MovingAverage::new(10_001).is_err());
    assert!(Kalman1D::new(0.0, 9.0).is_err());
    assert!(Kalman1D::new(1.0, f64::INFINITY).is_err());
}

#[test]
fn bank_drops_stale_beacons_and_restarts_them() {
    let mut bank = FilterBank::new(FilterSpec::MovingAverage { n: 5 }, 3, 5.0).unwrap();
    for k in 0..5 {
        bank.push(0, k as f64, -60.0).unwrap();
        bank.push(2, k as f64, -80.0).unwrap();
    }
    let now = bank.current(4.0);
    assert_eq!(now.iter().map(|r| r.beacon).collect::<Vec<_>>(), vec![0, 2]);
    assert_eq!(now[0].last_heard_t_s, 4.0);
    // Beacon 2 keeps talking, beacon 0 falls silent.
    for k in 5..12 {
        bank.push(2, k as f64, -80.0).unwrap();
    }
    assert_eq!(bank.current(9.0).len(), 2, "4 + 5 s: still within max age");
    assert_eq!(bank.current(9.5).iter().map(|r| r.beacon).collect::<Vec<_>>(), vec![2]);
    assert_eq!(bank.current_vector(11.0), vec![None, None, Some(-80.0)]);
    // Heard again: a fresh start, not the mean with the old -60 samples.
    assert_eq!(bank.push(0, 12.0, -70.0).unwrap(), -70.0);
    // Within the window: it averages.
    assert_eq!(bank.push(0, 13.0, -72.0).unwrap(), -71.0);
}

#[test]
fn bank_expire_resets_stale_filters() {
    let mut bank = FilterBank::new(FilterSpec::Recent, 2, 1.0).unwrap();
    bank.push(1, 0.0, -60.0).unwrap();
    bank.expire(0.5);
    assert_eq!(bank.current(0.5).len(), 1);
    bank.expire(2.0);
    assert!(bank.current(0.5).is_empty(), "expired state is gone even for an earlier query");
}

#[test]
fn bank_drops_and_counts_out_of_order_samples() {
    let mut bank = FilterBank::new(FilterSpec::Recent, 1, 10.0).unwrap();
    bank.push(0, 2.0, -60.0).unwrap();
    assert_eq!(bank.push(0, 1.0, -90.0).unwrap(), -60.0);
    assert_eq!(bank.push(0, 1.5, -90.0).unwrap(), -60.0);
    assert_eq!(bank.dropped_out_of_order(), 2);
    assert_eq!(bank.current(2.0)[0].rssi_dbm, -60.0);
    // Equal time is in order.
    assert_eq!(bank.push(0, 2.0, -61.0).unwrap(), -61.0);
    assert_eq!(bank.dropped_out_of_order(), 2);
}

#[test]
fn bank_rejects_bad_input() {
    let mut bank = FilterBank::new(FilterSpec::default(), 2, 5.0).unwrap();
    assert!(matches!(bank.push(2, 0.0, -60.0), Err(Error::InvalidParameter { name: "beacon", .. })));
    assert_eq!(bank.push(0, f64::NAN, -60.0), Err(Error::NonFinite("t_s")));
    assert_eq!(bank.push(0, 0.0, f64::NEG_INFINITY), Err(Error::NonFinite("rssi_dbm")));
    assert!(bank.current(0.0).is_empty(), "rejected samples leave no trace");
    assert!(FilterBank::new(FilterSpec::default(), 2, 0.0).is_err());
    assert!(FilterBank::new(FilterSpec::MovingAverage { n: 0 }, 2, 1.0).is_err());
}

#[test]
fn spec_parses_all_documented_forms() {
    let cases = [
        ("recent", FilterSpec::Recent, "recent"),
        ("moving-average", FilterSpec::MovingAverage { n: 5 }, "ma5"),
        ("ma", FilterSpec::MovingAverage { n: 5 }, "ma5"),
        ("moving_average", FilterSpec::MovingAverage { n: 5 }, "ma5"),
        ("moving-average:10", FilterSpec::MovingAverage { n: 10 }, "ma10"),
        ("ma10", FilterSpec::MovingAverage { n: 10 }, "ma10"),
        ("alpha-beta", FilterSpec::AlphaBeta { a: 0.35, b: 0.02 }, "ab"),
        ("AB", FilterSpec::AlphaBeta { a: 0.35, b: 0.02 }, "ab"),
        ("probabilistic", FilterSpec::AlphaBeta { a: 0.35, b: 0.02 }, "ab"),
        ("alpha-beta:0.15:0.005", FilterSpec::AlphaBeta { a: 0.15, b: 0.005 }, "ab0.15-0.005"),
        ("kalman", FilterSpec::Kalman { q: 1.0, r: 9.0 }, "kalman"),
        (" kalman:0.5:4 ", FilterSpec::Kalman { q: 0.5, r: 4.0 }, "kalman0.5-4"),
    ];
    for (text, spec, label) in cases {
        assert_eq!(text.parse::<FilterSpec>().unwrap(), spec, "{text}");
        assert_eq!(spec.label(), label, "{text}");
    }
}

#[test]
fn spec_rejects_unknown_and_invalid() {
    for bad in ["", "median", "ma:", "ma0", "ma:x", "alpha-beta:0.3", "ab:2:0.1", "kalman:1", "kalman:-1:2", "recent:1", "ma1x"] {
        assert!(bad.parse::<FilterSpec>().is_err(), "{bad}");
    }
    match "median".parse::<FilterSpec>() {
        Err(Error::UnknownChoice { kind, valid, .. }) => {
            assert_eq!(kind, "filter");
            assert!(valid.contains("alpha-beta") && valid.contains("kalman"));
        }
        other => panic!("{other:?}"),
    }
}

fn arb_spec() -> impl Strategy<Value = FilterSpec> {
    prop_oneof![
        Just(FilterSpec::Recent),
        (1usize..=10_000).prop_map(|n| FilterSpec::MovingAverage { n }),
        (1e-6f64..=1.0, 0.0f64..1.999).prop_map(|(a, b)| FilterSpec::AlphaBeta { a, b }),
        (1e-6f64..1e3, 1e-6f64..1e3).prop_map(|(q, r)| FilterSpec::Kalman { q, r }),
    ]
}

proptest! {
    #[test]
    fn spec_display_round_trips(spec in arb_spec()) {
        let text = spec.to_string();
        prop_assert_eq!(text.parse::<FilterSpec>().unwrap(), spec);
    }

    #[test]
    fn filters_stay_within_input_hull_for_averaging(
        values in prop::collection::vec(-100.0f64..-30.0, 1..60),
        n in 1usize..12,
    ) {
        // Moving average and a constant-velocity-free Kalman are convex
        // combinations of the inputs: never outside their range.
        let lo = values.iter().cloned().fold(f64::INFINITY, f64::min);
        let hi = values.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let mut ma = MovingAverage::new(n).unwrap();
        let mut k = Kalman1D::new(1.0, 9.0).unwrap();
        for (i, v) in values.iter().enumerate() {
            let t = i as f64;
            let (a, b) = (ma.update(t, *v), k.update(t, *v));
            prop_assert!(a >= lo - 1e-9 && a <= hi + 1e-9);
            prop_assert!(b >= lo - 1e-9 && b <= hi + 1e-9);
        }
    }

    #[test]
    fn alpha_beta_tracks_a_ramp_without_lag(
        start in -90.0f64..-40.0, rate in -2.0f64..2.0, dt in 0.1f64..2.0,
    ) {
        // A constant-rate ramp is what the alpha-beta model assumes: the
        // tracking error must go to zero (unlike a moving average's lag).
        let mut f = AlphaBeta::new(0.35, 0.02).unwrap();
        let mut last = 0.0;
        for i in 0..600 {
            let t = i as f64 * dt;
            last = f.update(t, start + rate * t) - (start + rate * t);
        }
        prop_assert!(last.abs() < 1e-3, "err {}", last);
    }
}
