//! Single-precision √x, eˣ − 1 and ln(1 + x) for `f32`: the control path's other
//! transcendental calls (the predictions' decay, the braking distances, the tilt secants).
//!
//! libm's `sqrtf` has no path to the FPU's square root on 32-bit Arm (it is integer
//! arithmetic there, ~51 Cortex-M4F instructions a call), and its `expm1f`/`log1pf` carry the
//! full-range care of a C library (~54 and ~57 instructions). An adaptive tick calls them
//! ~6, ~13 and ~10 times (`scripts/mcu_profile.sh`). These kernels use the FPU's
//! division for Newton's square root and short polynomials on a reduced argument, all in
//! `f32`. Measured against f64 libm in the tests below: √x within 1 ulp, eˣ − 1 within
//! 1.2e-7 relative over −100 ≤ x ≤ 88 (and down to |x| = 1e-30), ln(1 + x) within 2.2e-7
//! relative over −0.999 ≤ x ≤ 1e6 (likewise). `f64` keeps libm's functions bit for bit.

/// ln 2 = LN2_HI + LN2_LO, LN2_HI short enough that n·LN2_HI is exact for |n| < 2^8.
const LN2_HI: f32 = 0.693_145_75;
const LN2_LO: f32 = 1.428_606_8e-6;
const LOG2_E: f32 = core::f32::consts::LOG2_E;

/// √x. Three Newton steps from a bit-level estimate (within 3.5 %), each with one division:
/// 6e-4, then 2e-7, then rounding. Negative x and NaN give NaN, ±0 and +∞ themselves.
// Out of line, as the three are: inlined at their dozen call sites they cost 4 KB of flash
// and, with the register pressure, more instructions than the calls save.
#[inline(never)]
pub(crate) fn sqrt(x: f32) -> f32 {
    let bits = x.to_bits();
    // Positive, normal and finite: one unsigned comparison of the bits (float comparisons
    // with their NaN cases cost ~25 instructions here).
    if bits.wrapping_sub(0x0080_0000) < 0x7f00_0000 {
        let mut y = f32::from_bits((bits >> 1) + 0x1fbd_1df5);
        y = 0.5 * (y + x / y);
        y = 0.5 * (y + x / y);
        return 0.5 * (y + x / y);
    }
    if x == 0.0 || x == f32::INFINITY {
        x
    } else if x > 0.0 {
        // Subnormal: scaled into the normal range first (√ halves the exponent).
        sqrt(x * 16_777_216.0) * (1.0 / 4096.0)
    } else {
        f32::NAN
    }
}

/// eʳ − 1 for |r| ≤ ln2/2 + a rounding: Taylor to r⁷ (the next term is < 2e-8 relative).
#[inline]
fn expm1_kernel(r: f32) -> f32 {
    let q = ((((((1.0 / 5040.0) * r + 1.0 / 720.0) * r + 1.0 / 120.0) * r + 1.0 / 24.0) * r
        + 1.0 / 6.0)
        * r
        + 0.5)
        * r;
    r + r * q
}

/// eˣ − 1, accurate near 0 (no cancellation). Below −17.4 it is −1 to f32 precision; above
/// 88.72 it overflows to +∞; NaN stays NaN.
#[inline(never)]
pub(crate) fn exp_m1(x: f32) -> f32 {
    // Every test is written so that NaN fails it and falls through to the last branch.
    if x.abs() <= 0.346_573_6 {
        return if x == 0.0 { x } else { expm1_kernel(x) };
    }
    if x > -17.4 && x < 88.0 {
        // eˣ − 1 = 2ⁿ·(eʳ − 1) + (2ⁿ − 1), both parts exact to a rounding.
        let (n, r) = reduce_ln2(x);
        let two_n = pow2(n as i32);
        return two_n * expm1_kernel(r) + (two_n - 1.0);
    }
    if x <= -17.4 {
        -1.0
    } else if x < 88.72 {
        // 2¹²⁸ is not an f32: eˣ = 2·2ⁿ⁻¹·eʳ (−1 is below its precision).
        let (n, r) = reduce_ln2(x);
        2.0 * (pow2(n as i32 - 1) * (expm1_kernel(r) + 1.0))
    } else if x.is_nan() {
        x
    } else {
        f32::INFINITY
    }
}

/// ln(1 + x) for x > −1 (−∞ at −1, NaN below it or for NaN, +∞ for +∞).
#[inline(never)]
pub(crate) fn ln_1p(x: f32) -> f32 {
    if x.abs() < 1e-4 {
        // x − x²/2 + x³/3: the next term is < 3e-13 relative.
        return x * (1.0 - x * (0.5 - x * (1.0 / 3.0)));
    }
    let w = 1.0 + x;
    let bits = w.to_bits();
    // 1 + x positive, normal and finite (x > −1, not +∞, not NaN): one unsigned comparison.
    if bits.wrapping_sub(0x0080_0000) < 0x7f00_0000 {
        // 1 + x = 2ᵉ·m with m in [√½, √2); the rounding of 1 + x is put back as
        // (x − (w − 1))/w.
        let correction = (x - (w - 1.0)) / w;
        // Shifting the bits by √½'s puts the exponent of m's range in the exponent field.
        let shifted = bits.wrapping_add(0x3f80_0000 - 0x3f35_04f3);
        let e = ((shifted >> 23) as i32 - 127) as f32;
        let m = f32::from_bits((shifted & 0x007f_ffff) + 0x3f35_04f3);
        // ln m = 2·atanh(s), s = (m − 1)/(m + 1), |s| ≤ 0.1716: the odd series to s⁹.
        let s = (m - 1.0) / (m + 1.0);
        let z = s * s;
        let series = (((z * (1.0 / 9.0) + 1.0 / 7.0) * z + 1.0 / 5.0) * z + 1.0 / 3.0) * z;
        let two_s = 2.0 * s;
        return e * LN2_HI + ((two_s + two_s * series) + (e * LN2_LO + correction));
    }
    if x == -1.0 {
        f32::NEG_INFINITY
    } else if x == f32::INFINITY {
        x
    } else {
        f32::NAN
    }
}

/// x = n·ln2 + r with n an integer and |r| ≤ ln2/2 (+ a rounding): (n, r).
#[inline]
fn reduce_ln2(x: f32) -> (f32, f32) {
    let n = round(x * LOG2_E);
    (n, (x - n * LN2_HI) - n * LN2_LO)
}

/// x rounded to the nearest integer (|x| < 2^22): adding and taking away 1.5·2²³ leaves
/// no fraction bits (round to nearest even, as the FPU rounds).
#[inline]
fn round(x: f32) -> f32 {
    const SHIFT: f32 = 12_582_912.0;
    (x + SHIFT) - SHIFT
}

/// 2ⁿ for −126 ≤ n ≤ 127.
#[inline]
fn pow2(n: i32) -> f32 {
    f32::from_bits(((n + 127) as u32) << 23)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(lo: f64, hi: f64, n: usize) -> impl Iterator<Item = f32> {
        (0..=n).map(move |i| (lo + (hi - lo) * i as f64 / n as f64) as f32)
    }

    /// Geometric grid of positive numbers from `lo` to `hi`.
    fn geometric(lo: f64, hi: f64, n: usize) -> impl Iterator<Item = f32> {
        let r = (hi / lo).ln() / n as f64;
        (0..=n).map(move |i| (lo * (r * i as f64).exp()) as f32)
    }

    #[test]
    fn sqrt_is_within_one_ulp() {
        for x in geometric(1e-44, 3e38, 400_000).chain(grid(0.0, 4.0, 100_000)) {
            let exact = libm::sqrt(x as f64);
            let got = sqrt(x) as f64;
            let ulp = (exact as f32).to_bits();
            let ulp = (f32::from_bits(ulp + 1) - f32::from_bits(ulp)) as f64;
            assert!(
                (got - exact).abs() <= ulp,
                "sqrt({x:e}) = {got:e}, exact {exact:e}"
            );
        }
        assert_eq!(sqrt(0.0), 0.0);
        assert!(sqrt(-0.0).is_sign_negative());
        assert_eq!(sqrt(f32::INFINITY), f32::INFINITY);
        assert!(sqrt(-1.0).is_nan() && sqrt(f32::NAN).is_nan() && sqrt(f32::NEG_INFINITY).is_nan());
        assert_eq!(sqrt(4.0), 2.0);
    }

    #[test]
    fn exp_m1_matches_double_precision() {
        let mut worst: f64 = 0.0;
        let small = geometric(1e-30, 1.0, 50_000).flat_map(|x| [x, -x]);
        for x in grid(-100.0, 88.0, 400_000)
            .chain(grid(-1.0, 1.0, 100_000))
            .chain(small)
        {
            let exact = libm::expm1(x as f64);
            if exact.is_infinite() {
                continue;
            }
            worst = worst.max(((exp_m1(x) as f64 - exact) / exact.abs().max(1e-38)).abs());
        }
        assert!(worst < 1.5e-7, "worst relative error {worst:e}");
        assert_eq!(exp_m1(0.0), 0.0);
        assert!(exp_m1(-0.0).is_sign_negative());
        assert_eq!(exp_m1(-1e3), -1.0);
        assert_eq!(exp_m1(1e3), f32::INFINITY);
        assert!(exp_m1(f32::NAN).is_nan());
    }

    #[test]
    fn ln_1p_matches_double_precision() {
        let mut worst: f64 = 0.0;
        let small = geometric(1e-30, 0.5, 50_000).flat_map(|x| [x, -x]);
        let wide = geometric(1e-3, 1e6, 200_000);
        for x in grid(-0.999, 4.0, 400_000).chain(small).chain(wide) {
            let exact = libm::log1p(x as f64);
            let err = (ln_1p(x) as f64 - exact).abs();
            worst = worst.max(err / exact.abs().max(1e-38));
        }
        assert!(worst < 2.5e-7, "worst relative error {worst:e}");
        assert_eq!(ln_1p(0.0), 0.0);
        assert!(ln_1p(-0.0).is_sign_negative());
        assert_eq!(ln_1p(-1.0), f32::NEG_INFINITY);
        assert_eq!(ln_1p(f32::INFINITY), f32::INFINITY);
        assert!(ln_1p(-2.0).is_nan() && ln_1p(f32::NAN).is_nan());
    }
}
