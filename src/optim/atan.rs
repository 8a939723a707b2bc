//! `atan2` as inlinable straight-line code: the arctangent of the parametrizer's arcs (three per
//! face evaluation, `atan2(|a × b|, a·b)`), which as a libm call was 12–13 % of the samples of a
//! parametrization (glibc's `__ieee754_atan2`, an out-of-line call with its own exact fallback
//! paths that the compiler cannot schedule around).
//!
//! **Formula.** Moshier's arctangent (Cephes, "Methods and Programs for Mathematical Functions",
//! 1989, `atan.c`): the argument `t = y/|x|` is reduced to `|t'| ≤ 0.66` by `t' = −|x|/y` (base
//! π/2) above tan(3π/8), `t' = (y − |x|)/(y + |x|)` (base π/4) above 0.66 (both computed from y
//! and |x| directly, one rounding each), then `atan t' = t' + t' z P(z)/Q(z)`, `z = t'²`, with the
//! published degree-4/5 rational minimax coefficients (stated relative error 1.8e-16), and the
//! base's low-order bits added back. Quadrants by `π − a` for `x < 0` and the sign of y.
//!
//! **Error.** Measured against libm over the range used (unit test: arcs from 1e-12 to π − 1e-9
//! rad on the unit circle and random points of the plane): at most 2 ulp of the libm result. The
//! tolerances that matter downstream (the optimizer's relative 1e-9, the tests' 1e-12) are four or
//! more orders of magnitude above it.
//!
//! **Cost.** One or two divisions, two independent Horner chains (degree 4 and 5), three
//! compares, all inlined into the caller: in the parametrizer's profile the arctangent no longer
//! shows as a function of its own, where libm's took 11–13 % of the samples.

use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

/// tan(3π/8) = 1 + √2.
const T3P8: f64 = 2.414_213_562_373_095;
/// π/2 − `FRAC_PI_2` (the bits of π/2 below f64's precision).
const MOREBITS: f64 = 6.123_233_995_736_766e-17;
/// Numerator coefficients of `P(z)`, highest degree first.
const P: [f64; 5] = [
    -8.750_608_600_031_904e-1,
    -1.615_753_718_733_365e1,
    -7.500_855_792_314_705e1,
    -1.228_866_684_490_136e2,
    -6.485_021_904_942_025e1,
];
/// Denominator coefficients of `Q(z)` below its leading 1, highest degree first.
const Q: [f64; 5] = [
    2.485_846_490_142_306e1,
    1.650_270_098_316_988_5e2,
    4.328_810_604_912_903e2,
    4.853_903_996_359_137e2,
    1.945_506_571_482_614e2,
];

/// `atan2(y, x)`: the angle of the point (x, y) in (−π, π], within 2 ulp of libm's; `atan2(±0,
/// +0) = ±0`, `atan2(±0, −0 or negative) = ±π`, NaN in gives NaN.
#[inline(always)]
pub(crate) fn atan2(y: f64, x: f64) -> f64 {
    let ay = y.abs();
    let ax = x.abs();
    let (base, t, more) = if ay > T3P8 * ax {
        (FRAC_PI_2, -ax / ay, MOREBITS)
    } else if ay <= 0.66 * ax {
        (0.0, if ay == 0.0 { 0.0 } else { ay / ax }, 0.0)
    } else {
        (FRAC_PI_4, (ay - ax) / (ay + ax), 0.5 * MOREBITS)
    };
    let z = t * t;
    let p = (((P[0] * z + P[1]) * z + P[2]) * z + P[3]) * z + P[4];
    let q = ((((z + Q[0]) * z + Q[1]) * z + Q[2]) * z + Q[3]) * z + Q[4];
    let a = base + (t + t * z * p / q + more);
    let a = if x.is_sign_negative() {
        (PI - a) + 2.0 * MOREBITS
    } else {
        a
    };
    if y.is_sign_negative() {
        -a
    } else {
        a
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance in units in the last place between two finite doubles of the same sign.
    fn ulps(a: f64, b: f64) -> u64 {
        (a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs()
    }

    #[test]
    fn within_two_ulp_of_libm_over_the_arcs_and_the_plane() {
        let mut worst = 0;
        let mut count = 0;
        // Arcs between unit vectors, atan2(sin θ, cos θ), from 1e-12 to π − 1e-9, geometrically
        // and uniformly spaced (the parametrizer's range: both arguments of either sign of cos).
        let mut check = |y: f64, x: f64| {
            let (a, b) = (atan2(y, x), y.atan2(x));
            let e = ulps(a, b);
            assert!(e <= 2, "atan2({y:e}, {x:e}) = {a:e}, libm {b:e}: {e} ulp");
            worst = worst.max(e);
            count += 1;
        };
        for i in 0..200_000 {
            let g = 1e-12 * (PI / 1e-12).powf(i as f64 / 200_000.0);
            let u = (i as f64 + 0.5) / 200_000.0 * (PI - 1e-9);
            for th in [g.min(PI - 1e-9), u] {
                check(th.sin(), th.cos());
            }
        }
        // Seeded points of the plane (all four quadrants, magnitudes over 20 decades).
        let mut state = 0x853c_49e6_748f_ea9b_u64;
        let mut rnd = || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..200_000 {
            let y = (rnd() - 0.5) * 10f64.powf(20.0 * rnd() - 10.0);
            let x = (rnd() - 0.5) * 10f64.powf(20.0 * rnd() - 10.0);
            check(y, x);
        }
        assert_eq!(count, 600_000);
        eprintln!("worst {worst} ulp over {count} arguments");
        // Exact cases.
        assert_eq!(atan2(0.0, 1.0), 0.0);
        assert_eq!(atan2(0.0, -1.0), PI);
        assert_eq!(atan2(1.0, 0.0), FRAC_PI_2);
        assert_eq!(atan2(-1.0, 0.0), -FRAC_PI_2);
        assert_eq!(atan2(0.0, 0.0), 0.0);
        assert!(atan2(f64::NAN, 1.0).is_nan() && atan2(1.0, f64::NAN).is_nan());
    }
}
