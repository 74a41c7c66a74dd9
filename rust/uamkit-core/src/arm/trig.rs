//! `sin` and `cos` of a joint angle together, without a libm call: reduction by `π/2` in
//! three parts (Cody–Waite) and the Taylor polynomials on `|r| ≤ π/4`, truncated where
//! the next term is below 1e-17 of the result. Within 2 ulp of libm's `sin_cos` (tested);
//! the arm evaluates it three times per time point, where libm's costs ~200 instructions.

/// `2/π`.
const FRAC_2_PI: f64 = std::f64::consts::FRAC_2_PI;
/// `π/2` split in three: `P1`, `P2` carry 33 significant bits each (so `k P1`, `k P2` are
/// exact for `|k| < 2^20`), `P3` the rest rounded to 53 bits.
const P1: f64 = f64::from_bits(0x3FF9_21FB_5440_0000);
const P2: f64 = f64::from_bits(0x3DD0_B461_1A60_0000);
const P3: f64 = f64::from_bits(0x3BA3_198A_2E03_7073);
/// `1.5 · 2^52`: adding and subtracting it rounds to the nearest integer (`|x| < 2^51`).
const ROUND: f64 = 6_755_399_441_055_744.0;
/// Largest `|x|` (rad) reduced here; beyond it (and for non-finite `x`) libm is used.
const FAST_MAX: f64 = 1.0e5;

/// `(sin r, cos r)` for `|r| ≤ π/4 (1 + 1e-9)`.
#[inline]
fn kernel(r: f64) -> (f64, f64) {
    // Taylor coefficients (-1)^n / (2n+1)! and (-1)^n / (2n)!.
    const S: [f64; 8] = [
        -1.0 / 6.0,
        1.0 / 120.0,
        -1.0 / 5040.0,
        1.0 / 362_880.0,
        -1.0 / 39_916_800.0,
        1.0 / 6_227_020_800.0,
        -1.0 / 1_307_674_368_000.0,
        1.0 / 355_687_428_096_000.0,
    ];
    const C: [f64; 7] = [
        1.0 / 24.0,
        -1.0 / 720.0,
        1.0 / 40_320.0,
        -1.0 / 3_628_800.0,
        1.0 / 479_001_600.0,
        -1.0 / 87_178_291_200.0,
        1.0 / 20_922_789_888_000.0,
    ];
    let z = r * r;
    let mut ps = S[7];
    for c in S[..7].iter().rev() {
        ps = ps * z + c;
    }
    let mut pc = C[6];
    for c in C[..6].iter().rev() {
        pc = pc * z + c;
    }
    (r + r * z * ps, (1.0 - 0.5 * z) + z * z * pc)
}

/// `(sin x, cos x)` of an angle `x` (rad), as `f64::sin_cos` (within 2 ulp).
#[inline]
pub(crate) fn sin_cos(x: f64) -> (f64, f64) {
    // NaN and ±inf take libm's path.
    if !x.is_finite() || x.abs() > FAST_MAX {
        return x.sin_cos();
    }
    let shifted = x * FRAC_2_PI + ROUND;
    let k = shifted - ROUND;
    let quadrant = shifted.to_bits() & 3;
    let r = ((x - k * P1) - k * P2) - k * P3;
    let (s, c) = kernel(r);
    match quadrant {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    use super::*;

    /// Distance in units in the last place of `b` (at least the ulp of 1e-300).
    fn ulps(a: f64, b: f64) -> f64 {
        let ulp = f64::from_bits(b.abs().max(1e-300).to_bits() + 1) - b.abs().max(1e-300);
        (a - b).abs() / ulp
    }

    #[test]
    fn exact_and_special_values() {
        assert_eq!(sin_cos(0.0), (0.0, 1.0));
        let (s, c) = sin_cos(std::f64::consts::FRAC_PI_2);
        assert_eq!((s, c), std::f64::consts::FRAC_PI_2.sin_cos());
        assert!(c.abs() < 1e-16);
        for x in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let (s, c) = sin_cos(x);
            assert!(s.is_nan() && c.is_nan(), "{x}");
        }
        // Beyond the fast range libm answers, exactly.
        for x in [3.0e5, -1.0e5 - 1e-6, 1.0e10, -1.0e17, 1.0e300] {
            assert_eq!(sin_cos(x), x.sin_cos(), "{x}");
        }
    }

    #[test]
    fn the_quadrant_boundaries_agree_with_libm() {
        // Around every multiple of π/4 up to 400 rad (where the reduction switches).
        for k in -512..512 {
            for d in [-1e-12, 0.0, 1e-12] {
                let x = k as f64 * std::f64::consts::FRAC_PI_4 + d;
                let (s, c) = sin_cos(x);
                let (s0, c0) = x.sin_cos();
                assert!(
                    (s - s0).abs() <= 2.3e-16 && (c - c0).abs() <= 2.3e-16,
                    "x = {x}"
                );
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(4096))]

        /// Within 2 ulp of libm where the result is not tiny, within 2.3e-16 absolute
        /// everywhere, for every angle the fast path takes.
        #[test]
        fn agrees_with_libm(x in -FAST_MAX..FAST_MAX) {
            let (s, c) = sin_cos(x);
            let (s0, c0) = x.sin_cos();
            prop_assert!((s - s0).abs() <= 2.3e-16, "sin {x}: {s} vs {s0}");
            prop_assert!((c - c0).abs() <= 2.3e-16, "cos {x}: {c} vs {c0}");
            if s0.abs() > 1e-3 {
                prop_assert!(ulps(s, s0) <= 2.0, "sin {x}: {} ulp", ulps(s, s0));
            }
            if c0.abs() > 1e-3 {
                prop_assert!(ulps(c, c0) <= 2.0, "cos {x}: {} ulp", ulps(c, c0));
            }
        }

        /// Small angles keep full relative accuracy (sin x ≈ x).
        #[test]
        fn small_angles(x in -1e-3..1e-3f64) {
            let (s, _) = sin_cos(x);
            prop_assert!(ulps(s, x.sin()) <= 1.0, "sin {x}");
        }
    }
}
