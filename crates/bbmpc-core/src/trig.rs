//! Single-precision sine, cosine and tangent for `f32`.
//!
//! libm's `sinf`/`cosf`/`tanf` evaluate their kernels in double precision and carry a
//! Payne–Hanek reduction for huge arguments: on a single-precision FPU (Cortex-M4F) that is
//! software double arithmetic, ~1,500 instructions a call, ~10 KB of flash and a 670 B stack
//! frame. These are Cephes' single-precision algorithms (S. L. Moshier, the `sinf`, `cosf`,
//! `tanf` of the Cephes Math Library): a three-part Cody–Waite reduction by π/4, exact for
//! |x| ≤ 8192 rad, and minimax polynomials on [−π/4, π/4], all in `f32`. Measured against
//! f64 libm in the tests below: sin/cos within 1.2e-7 absolute over |x| ≤ 8192 (the heading
//! frame), tan within 2.5e-7 relative over |x| < 1.55 (tilts). Beyond 8192 rad the reduction
//! loses accuracy gradually (the controller bounds yaw to 1e3 rad).

/// 4/π.
const FOUR_OVER_PI: f32 = 1.273_239_5;
/// π/4 = DP1 + DP2 + DP3, the first two short enough that n·DPi is exact for n < 2^13.
const DP1: f32 = 0.785_156_25;
const DP2: f32 = 2.418_756_5e-4;
const DP3: f32 = 3.774_895e-8;

/// |x| reduced to r ∈ [−π/4, π/4] and its even octant j ∈ {0, 2, 4, 6} (x ≈ r + j·π/4).
#[inline]
fn reduce(ax: f32) -> (f32, u32) {
    // `as` saturates (∞ → i32::MAX) and maps NaN to 0; r is then NaN, as it must be.
    let mut j = (ax * FOUR_OVER_PI) as i32 as u32;
    let mut y = j as f32;
    if j & 1 == 1 {
        j = j.wrapping_add(1);
        y += 1.0;
    }
    (((ax - y * DP1) - y * DP2) - y * DP3, j & 7)
}

#[inline]
fn sin_kernel(r: f32) -> f32 {
    let z = r * r;
    ((-1.951_529_6e-4 * z + 8.332_161e-3) * z - 1.666_665_5e-1) * z * r + r
}

#[inline]
fn cos_kernel(r: f32) -> f32 {
    let z = r * r;
    ((2.443_315_7e-5 * z - 1.388_731_6e-3) * z + 4.166_664_6e-2) * z * z - 0.5 * z + 1.0
}

/// (sin x, cos x).
pub(crate) fn sin_cos(x: f32) -> (f32, f32) {
    let (r, j) = reduce(x.abs());
    let (s, c) = (sin_kernel(r), cos_kernel(r));
    let (sin_ax, cos_x) = match j {
        0 => (s, c),
        2 => (c, -s),
        4 => (-s, -c),
        _ => (-c, s),
    };
    (
        if x.is_sign_negative() {
            -sin_ax
        } else {
            sin_ax
        },
        cos_x,
    )
}

/// tan x.
pub(crate) fn tan(x: f32) -> f32 {
    let (r, j) = reduce(x.abs());
    let z = r * r;
    let mut t = if r.abs() > 1e-4 {
        (((((9.385_402e-3 * z + 3.119_922_3e-3) * z + 2.443_013_5e-2) * z + 5.341_128e-2) * z
            + 1.333_88e-1)
            * z
            + 3.333_315_7e-1)
            * z
            * r
            + r
    } else {
        r
    };
    if j & 2 == 2 {
        t = -1.0 / t;
    }
    if x.is_sign_negative() {
        -t
    } else {
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(lo: f64, hi: f64, n: usize) -> impl Iterator<Item = f32> {
        (0..=n).map(move |i| (lo + (hi - lo) * i as f64 / n as f64) as f32)
    }

    #[test]
    fn sin_cos_match_double_precision() {
        let mut worst: f64 = 0.0;
        for x in grid(-8192.0, 8192.0, 400_000).chain(grid(-7.0, 7.0, 100_000)) {
            let (s, c) = sin_cos(x);
            let xd = x as f64;
            worst = worst
                .max((s as f64 - libm::sin(xd)).abs())
                .max((c as f64 - libm::cos(xd)).abs());
        }
        assert!(worst < 1.2e-7, "worst absolute error {worst:e}");
        assert_eq!(sin_cos(0.0), (0.0, 1.0));
        assert!(sin_cos(-0.0).0.is_sign_negative());
        let (s, c) = sin_cos(f32::NAN);
        assert!(s.is_nan() && c.is_nan());
        let (s, c) = sin_cos(f32::INFINITY);
        assert!(s.is_nan() && c.is_nan());
    }

    #[test]
    fn tan_matches_double_precision_over_tilts() {
        let mut worst: f64 = 0.0;
        for x in grid(-1.55, 1.55, 200_000) {
            let exact = libm::tan(x as f64);
            worst = worst.max(((tan(x) as f64 - exact) / exact.abs().max(1e-30)).abs());
        }
        assert!(worst < 2.5e-7, "worst relative error {worst:e}");
        assert_eq!(tan(0.0), 0.0);
        assert!(tan(-0.0).is_sign_negative());
        assert!(tan(f32::NAN).is_nan());
    }
}
