//! Branch-free `sin_cos`, `ln` and `exp` for the particle filter's hot loops.
//!
//! Why this exists: the per-particle work of the filter is a handful of
//! multiplications plus one `sin_cos` (motion model) or a few `ln`/`exp`
//! (RSSI likelihood). The libm calls cost more than everything else together
//! and, being opaque calls, stop LLVM from vectorizing the loops. These
//! versions use only `+ - * /`, comparisons and bit operations, so they inline
//! and vectorize on baseline x86-64 (SSE2) and aarch64.
//!
//! Accuracy (checked by the tests below against `std`): `sin_cos`,
//! `wrap_pi` and `exp_neg` are good to a few ulp, far inside the brief's
//! 1e-6 rad budget; the RSSI likelihood uses the shorter [`approx`] versions,
//! whose documented bound is 1e-10 relative. The coefficients are the classic fdlibm/Cephes
//! minimax ones; range reduction is Cody-Waite with a two-part constant, exact
//! enough for arguments up to about 1e5 rad (the filter keeps headings in
//! [-pi, pi]).
//!
//! Domains are documented per function; callers guarantee them.

// The coefficients are quoted digit for digit from fdlibm and Cephes so they
// can be checked against the sources; the extra digits round to the same f64.
#![allow(clippy::excessive_precision)]

/// Defines `fn $name(args)` that runs `$body` compiled twice: for the
/// baseline target and with AVX2 enabled, picked at run time.
///
/// Why: the hot loops vectorize, and AVX2 doubles the lanes over baseline
/// SSE2, but a library cannot assume `-C target-cpu`. FMA is deliberately
/// not enabled: fused multiply-adds round differently, and the project
/// promises the same output for the same seed on every machine. With AVX2
/// alone both versions execute the same IEEE operations in the same order,
/// so their results are bit-identical (tested in `measurement`).
macro_rules! multiversion {
    ($(#[$m:meta])* $vis:vis fn $name:ident($($arg:ident : $ty:ty),* $(,)?) $(-> $ret:ty)? $body:block) => {
        $(#[$m])*
        $vis fn $name($($arg: $ty),*) $(-> $ret)? {
            #[inline(always)]
            fn portable($($arg: $ty),*) $(-> $ret)? $body
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx2")]
            // `unsafe fn` rather than a safe `target_feature` fn, which
            // needs Rust 1.86 (the workspace's rust-version is 1.85).
            unsafe fn avx2($($arg: $ty),*) $(-> $ret)? {
                portable($($arg),*)
            }
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU supports AVX2, checked just above; that is
                // the only requirement of a `target_feature` function.
                return unsafe { avx2($($arg),*) };
            }
            portable($($arg),*)
        }
    };
}
pub(crate) use multiversion;

/// 1.5 * 2^52: adding and subtracting it rounds an `f64` of magnitude below
/// 2^51 to the nearest integer (no SSE4.1 `roundsd` needed), and the sum's low
/// mantissa bits hold that integer in two's complement.
const ROUND_MAGIC: f64 = 6_755_399_441_055_744.0;

const FRAC_2_PI: f64 = std::f64::consts::FRAC_2_PI;
/// pi/2 split so that `q * PIO2_HI` is exact for |q| < 2^20 (fdlibm `pio2_1`).
const PIO2_HI: f64 = 1.570_796_326_734_125_614_17e0;
const PIO2_LO: f64 = 6.077_100_506_506_192_249_32e-11;

// Cephes sin.c coefficients, valid on [-pi/4, pi/4].
const S1: f64 = -1.666_666_666_666_663_072_95e-1;
const S2: f64 = 8.333_333_333_322_118_588_78e-3;
const S3: f64 = -1.984_126_982_958_953_859_96e-4;
const S4: f64 = 2.755_731_362_138_572_452_13e-6;
const S5: f64 = -2.505_074_776_285_780_728_66e-8;
const S6: f64 = 1.589_623_015_765_465_680_60e-10;
const C1: f64 = 4.166_666_666_666_659_292_18e-2;
const C2: f64 = -1.388_888_888_887_305_641_16e-3;
const C3: f64 = 2.480_158_728_885_170_453_48e-5;
const C4: f64 = -2.755_731_417_929_673_881_12e-7;
const C5: f64 = 2.087_570_084_197_473_167_78e-9;
const C6: f64 = -1.135_853_652_138_768_173_00e-11;

/// `(sin a, cos a)` for finite |a| < 1e5.
#[inline(always)]
pub(crate) fn sin_cos(a: f64) -> (f64, f64) {
    let qf = (a * FRAC_2_PI + ROUND_MAGIC) - ROUND_MAGIC;
    let r = (a - qf * PIO2_HI) - qf * PIO2_LO;
    let z = r * r;
    let z2 = z * z;
    let z4 = z2 * z2;
    // Estrin's scheme instead of Horner: same coefficients, a third of the
    // dependency depth, which is what limits this loop.
    let ps = (S1 + S2 * z) + z2 * (S3 + S4 * z) + z4 * (S5 + S6 * z);
    let pc = (C1 + C2 * z) + z2 * (C3 + C4 * z) + z4 * (C5 + C6 * z);
    let s = r + r * z * ps;
    let c = 1.0 - 0.5 * z + z2 * pc;
    // Quadrant q mod 4 selects the rotation by q * pi/2; done with selects so
    // the loop body stays branch-free.
    let q = (qf + ROUND_MAGIC).to_bits() & 3;
    let (s1, c1) = if q & 1 == 0 { (s, c) } else { (c, -s) };
    let sign_s = if q & 2 == 0 { 1.0 } else { -1.0 };
    (sign_s * s1, sign_s * c1)
}

/// `a` wrapped into [-pi, pi] for finite |a| < 2^50 (the filter's
/// headings; cheaper than [`crate::wrap_angle`]'s `rem_euclid`).
#[inline(always)]
pub(crate) fn wrap_pi(a: f64) -> f64 {
    use std::f64::consts::TAU;
    let k = (a * (1.0 / TAU) + ROUND_MAGIC) - ROUND_MAGIC;
    a - k * TAU
}

const LN2_HI: f64 = 6.931_471_803_691_238_164_90e-1;
const LN2_LO: f64 = 1.908_214_929_270_587_700_02e-10;
/// `exp(x)` for `x <= 0` (values below -708 are treated as -708, so the
/// result is never below about 3e-308 instead of underflowing to 0).
#[inline(always)]
pub(crate) fn exp_neg(x: f64) -> f64 {
    let x = x.max(-708.0);
    let kr = x * std::f64::consts::LOG2_E + ROUND_MAGIC;
    let kf = kr - ROUND_MAGIC;
    let r = (x - kf * LN2_HI) - kf * LN2_LO;
    // Taylor to degree 12 on |r| <= ln2/2 (truncation below 1e-16
    // relative), evaluated with Estrin's scheme for a short dependency chain.
    let r2 = r * r;
    let r4 = r2 * r2;
    let r8 = r4 * r4;
    let q0 = (1.0 + r) + r2 * (0.5 + r * (1.0 / 6.0));
    let q1 = (1.0 / 24.0 + r * (1.0 / 120.0)) + r2 * (1.0 / 720.0 + r * (1.0 / 5040.0));
    let q2 = (1.0 / 40320.0 + r * (1.0 / 362_880.0)) + r2 * (1.0 / 3_628_800.0 + r * (1.0 / 39_916_800.0));
    let p = q0 + r4 * q1 + r8 * (q2 + r4 * (1.0 / 479_001_600.0));
    let scale = f64::from_bits(kr.to_bits().wrapping_add(1023) << 52);
    p * scale
}

/// Reduced-precision `ln` and `exp` for the RSSI likelihood, where the
/// argument is a squared range or a product of mixture likelihoods.
///
/// Why: the RSSI weigh spends nearly all its time in five `ln` and five
/// `exp` per particle. The log-likelihood only ranks particles against each
/// other and is smoothed over time; an error of 1e-10 in it changes no
/// weight by more than 1e-10 relative, far below the Monte Carlo noise of
/// any particle count. Shorter polynomials (4 coefficients instead of 7 for
/// `ln`, degree 7 instead of 12 for `exp`) cut the instruction count by
/// about a third. Same operations on every target, no FMA: deterministic.
///
/// Error bounds (proved by `approx_bounds_*` below on a dense grid plus
/// random samples; the polynomial truncation bounds are from the fits):
/// - [`ln_approx`]: `|ln_approx(x) - ln x| <= 1e-11` absolute, and
///   `<= 2e-11 |ln x|` relative, for positive normal finite `x`.
/// - [`exp_neg_approx`]: `|exp_neg_approx(x) / e^x - 1| <= 1e-10` for
///   `-708 <= x <= 0`.
pub(crate) mod approx {
    use super::ROUND_MAGIC;

    // Chebyshev interpolant (degree 3 in z = s^2 on [0, (3 - 2 sqrt 2)^2]) of
    // (2 atanh(s) - 2 s) / s^3 = 2/3 + 2/5 z + 2/7 z^2 + ...; truncation
    // error times |s^3| <= 5.9e-12 in ln.
    const P0: f64 = 0.666_666_665_544_970_7;
    const P1: f64 = 0.400_001_218_398_103_65;
    const P2: f64 = 0.285_508_208_157_485_3;
    const P3: f64 = 0.233_304_672_189_516_28;

    /// `ln x` within 1e-11 absolute for positive, finite, normal `x`: the
    /// exponent by bit operations, the mantissa `m` in [sqrt(1/2), sqrt 2)
    /// through `s = (m - 1) / (m + 1)`, `ln m = 2 atanh s`.
    #[inline(always)]
    pub(crate) fn ln_approx(x: f64) -> f64 {
        let bits = x.to_bits();
        // Offset so the mantissa lands in [sqrt(1/2), sqrt(2)) and the shifted
        // exponent is non-negative (logical shifts vectorize, arithmetic ones
        // on 64-bit lanes do not on SSE2).
        let u = bits.wrapping_sub(0x3fe6_a09e_667f_3bcd).wrapping_add(0x400 << 52);
        let e = u >> 52;
        let m = f64::from_bits(bits.wrapping_sub(e.wrapping_sub(1024) << 52));
        let k = f64::from_bits(e | 0x4330_0000_0000_0000) - (4_503_599_627_370_496.0 + 1024.0);
        let f = m - 1.0;
        let s = f / (2.0 + f);
        let z = s * s;
        let p = (P0 + P1 * z) + (z * z) * (P2 + P3 * z);
        // One-part ln 2: |k| <= 1075, so k * LN_2 is off by < 1.2e-13.
        k * std::f64::consts::LN_2 + (2.0 * s + s * z * p)
    }

    // Chebyshev interpolant of e^r, degree 7 on [-ln2/2, ln2/2]: relative
    // truncation error <= 5.6e-11.
    const E0: f64 = 0.999_999_999_959_561_7;
    const E1: f64 = 0.999_999_999_995_508_4;
    const E2: f64 = 0.500_000_010_772_923;
    const E3: f64 = 0.166_666_667_863_133_78;
    const E4: f64 = 0.041_666_218_319_198_93;
    const E5: f64 = 0.008_333_283_537_936_83;
    const E6: f64 = 0.001_394_857_833_042_791;
    const E7: f64 = 0.000_199_075_696_759_795_07;

    /// `e^x` within 1e-10 relative for `x <= 0` (values below -708 are
    /// treated as -708, as in [`super::exp_neg`], so it never underflows).
    #[inline(always)]
    pub(crate) fn exp_neg_approx(x: f64) -> f64 {
        let x = x.max(-708.0);
        let kr = x * std::f64::consts::LOG2_E + ROUND_MAGIC;
        let kf = kr - ROUND_MAGIC;
        // One-part ln 2: |kf| <= 1022, the product is off by < 6e-14,
        // which is the relative error it adds.
        let r = x - kf * std::f64::consts::LN_2;
        let r2 = r * r;
        let r4 = r2 * r2;
        let p = ((E0 + E1 * r) + r2 * (E2 + E3 * r)) + r4 * ((E4 + E5 * r) + r2 * (E6 + E7 * r));
        let scale = f64::from_bits(kr.to_bits().wrapping_add(1023) << 52);
        p * scale
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sin_cos_matches_std() {
        let mut max_err: f64 = 0.0;
        let n = 200_000;
        for i in 0..=n {
            let a = -40.0 + 80.0 * i as f64 / n as f64;
            let (s, c) = sin_cos(a);
            max_err = max_err.max((s - a.sin()).abs()).max((c - a.cos()).abs());
        }
        assert!(max_err < 1e-15, "max error {max_err}");
        for a in [0.0, -0.0, std::f64::consts::FRAC_PI_4, std::f64::consts::PI, -std::f64::consts::PI, 1e4 + 0.3] {
            let (s, c) = sin_cos(a);
            assert!((s - a.sin()).abs() < 1e-12 && (c - a.cos()).abs() < 1e-12, "{a}");
        }
    }

    #[test]
    fn wrap_pi_matches_wrap_angle() {
        for i in -1000..1000 {
            let a = i as f64 * 0.0377;
            let w = wrap_pi(a);
            assert!(w.abs() <= std::f64::consts::PI + 1e-15);
            assert!((w.sin() - a.sin()).abs() < 1e-12 && (w.cos() - a.cos()).abs() < 1e-12);
        }
    }

    #[test]
    fn exp_neg_matches_std() {
        let mut max_rel: f64 = 0.0;
        for i in 0..=100_000 {
            let x = -700.0 * i as f64 / 100_000.0;
            max_rel = max_rel.max((exp_neg(x) - x.exp()).abs() / x.exp());
        }
        assert!(max_rel < 1e-15, "max relative error {max_rel}");
        assert_eq!(exp_neg(0.0), 1.0);
        assert!(exp_neg(-1e9) > 0.0 && exp_neg(-1e9) < 1e-307);
    }

    /// xorshift64: deterministic random bits for the sample checks.
    fn next(state: &mut u64) -> u64 {
        *state ^= *state << 13;
        *state ^= *state >> 7;
        *state ^= *state << 17;
        *state
    }

    /// Checks `ln_approx` at `x`: absolute error <= 1e-11, relative <= 2e-11.
    fn check_ln_approx(x: f64) {
        let (got, want) = (approx::ln_approx(x), x.ln());
        let err = (got - want).abs();
        assert!(err <= 1e-11 && err <= 2e-11 * want.abs(), "ln_approx({x:e}) = {got} vs {want}");
    }

    #[test]
    fn approx_bounds_ln() {
        // Dense over one binade and its neighbours (the mantissa is all the
        // polynomial sees), including both ends of the reduction interval.
        let n = 1_000_000;
        for i in 0..=n {
            let x = 0.5 + 3.5 * i as f64 / n as f64;
            if x != 1.0 {
                check_ln_approx(x);
            }
        }
        let s2 = std::f64::consts::SQRT_2;
        for x in [s2, s2 * (1.0 + 1e-16), s2 * (1.0 - 1e-16), 0.5 * s2, 1.0 + 1e-15, 1.0 - 1e-15, 1e-300, 1e300, f64::MIN_POSITIVE, f64::MAX] {
            check_ln_approx(x);
        }
        assert_eq!(approx::ln_approx(1.0), 0.0);
        // Random normal doubles over the whole exponent range.
        let mut st = 0x9e37_79b9_7f4a_7c15u64;
        for _ in 0..1_000_000 {
            let bits = next(&mut st) & !(1u64 << 63);
            let x = f64::from_bits(bits);
            if x.is_normal() && x != 1.0 {
                check_ln_approx(x);
            }
        }
    }

    #[test]
    fn approx_bounds_exp_neg() {
        let check = |x: f64| {
            let (got, want) = (approx::exp_neg_approx(x), x.exp());
            assert!((got / want - 1.0).abs() <= 1e-10, "exp_neg_approx({x}) = {got:e} vs {want:e}");
        };
        // Dense: 2e6 points over [-708, 0] (several per reduction interval)
        // plus a finer grid over the interval next to 0.
        let n = 2_000_000;
        for i in 0..=n {
            check(-708.0 * i as f64 / n as f64);
            check(-std::f64::consts::LN_2 * i as f64 / n as f64);
        }
        let mut st = 0x2545_f491_4f6c_dd1du64;
        for _ in 0..1_000_000 {
            let u = (next(&mut st) >> 11) as f64 / (1u64 << 53) as f64;
            check(-708.0 * u * u);
        }
        assert!(approx::exp_neg_approx(-1e9) > 0.0 && approx::exp_neg_approx(-1e9) < 1e-307);
    }
}
