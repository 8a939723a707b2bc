//! Per-triangle distortion energies, written in terms of the two invariants of the 2×2 Jacobian
//! `K` of the affine map surface triangle → flattened sphere triangle: `d = det K = σ1σ2` and
//! `f = ‖K‖_F² = σ1² + σ2²` (σ1 ≥ σ2 its singular values). Every formula is generic over
//! [`Scalar`] so that the optimizer gets exact gradients and Hessians by forward-mode
//! differentiation, and plain `f64` evaluates the same code.

use super::Scalar;

crate::named_enum! {
    /// Distortion energy of one triangle (all are area-weighted means over the surface
    /// triangles).
    pub enum Energy: "energy", default Log2 {
        /// The symmetric energy of Mio, Bowers et al. ("Parametrization, alignment and shape of
        /// spherical surfaces", section 2) `ln²σ1 + ln²σ2 = ½[ln²d + acosh²(f/2d)]`: symmetric in
        /// stretch and compression (invariant under K → K⁻¹), zero only for a local isometry.
        Log2 = "log2",
        /// Praun & Hoppe (2003) / Sander et al. (2001) L2 stretch of the sphere → surface map,
        /// `1/σ1² + 1/σ2² = f/d²` (its singular values are 1/σ2 ≥ 1/σ1).
        Stretch = "stretch",
        /// Stretch plus a compression penalty `w(σ1⁶ + σ2⁶) = w(f³ − 3d²f)`, which is dominated by
        /// Γ⁶ = σ1⁶ for anisotropic triangles. The default weight `w = 1/3` is the one that makes
        /// the isometry a critical point of every per-direction term `σ⁻² + wσ⁶` (derivative
        /// −2 + 6w = 0), so the penalty does not bias undistorted triangles; see
        /// [`ParamOptions::stretch6_weight`](super::ParamOptions::stretch6_weight).
        Stretch6 = "stretch6",
        /// Symmetric Dirichlet `σ1² + σ2² + σ1⁻² + σ2⁻² = f + f/d²` (Smith & Schaefer 2015).
        SymmetricDirichlet = "symmetric_dirichlet",
        /// Conformal distortion `σ1/σ2 + σ2/σ1 = f/d` (2 for a conformal map; blind to area).
        Conformal = "conformal",
    }
}

impl Energy {
    /// Value of the energy for invariants `f = σ1² + σ2²`, `d = σ1σ2 > 0`; `w6` is the stretch6
    /// compression weight.
    #[inline(always)]
    pub(crate) fn eval<D: Scalar>(self, f: D, d: D, w6: f64) -> D {
        match self {
            Energy::Log2 => {
                let ld = d.ln();
                (ld * ld + acosh_sq(f / (d * 2.0))) * 0.5
            }
            Energy::Stretch => f / (d * d),
            Energy::Stretch6 => f / (d * d) + (f * f * f - d * d * f * 3.0) * w6,
            Energy::SymmetricDirichlet => f + f / (d * d),
            Energy::Conformal => f / d,
        }
    }
}

/// `acosh²(c)` for `c ≥ 1`, smooth through `c = 1` where acosh itself has an infinite slope:
/// below `c = 1 + 1e-4` the series `2x − x²/3 + 4x³/45 − x⁴/35` (x = c − 1, truncation error
/// below 1e-16 relative there) replaces it, and it also extends smoothly to the `c < 1` that
/// rounding can produce.
#[inline(always)]
pub(crate) fn acosh_sq<D: Scalar>(c: D) -> D {
    let x = c - 1.0;
    if x.re() < 1e-4 {
        x * (((x * (-1.0 / 35.0) + 4.0 / 45.0) * x - 1.0 / 3.0) * x + 2.0)
    } else {
        let a = c.acosh();
        a * a
    }
}

/// Anisotropy `σ1/σ2 = t + √(t² − 1)` with `t = f/(2d)` (≥ 1).
#[inline]
pub(crate) fn anisotropy(f: f64, d: f64) -> f64 {
    let t = (f / (2.0 * d)).max(1.0);
    t + (t * t - 1.0).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn svd_energy(e: Energy, s1: f64, s2: f64) -> f64 {
        match e {
            Energy::Log2 => s1.ln().powi(2) + s2.ln().powi(2),
            Energy::Stretch => s1.powi(-2) + s2.powi(-2),
            Energy::Stretch6 => s1.powi(-2) + s2.powi(-2) + (s1.powi(6) + s2.powi(6)) / 3.0,
            Energy::SymmetricDirichlet => s1 * s1 + s2 * s2 + s1.powi(-2) + s2.powi(-2),
            Energy::Conformal => s1 / s2 + s2 / s1,
        }
    }

    #[test]
    fn closed_forms_match_singular_values() {
        for &(s1, s2) in &[
            (1.0, 1.0),
            (2.0, 0.5),
            (1.3, 1.2999),
            (10.0, 0.01),
            (1.0 + 1e-6, 1.0),
        ] {
            let (f, d) = (s1 * s1 + s2 * s2, s1 * s2);
            for &e in Energy::ALL {
                let a = e.eval(f, d, 1.0 / 3.0);
                let b = svd_energy(e, s1, s2);
                assert!(
                    (a - b).abs() <= 1e-12 * b.abs().max(1.0),
                    "{e:?} {s1} {s2}: {a} vs {b}"
                );
            }
        }
        assert!((anisotropy(4.25, 1.0) - 4.0).abs() < 1e-12);
    }

    #[test]
    fn acosh_sq_is_smooth_at_the_switch() {
        // f64 acosh loses ~1e-12 relative here (cancellation in c² − 1), so compare at 1e-10:
        // the series is the more accurate side.
        let exact = |c: f64| c.acosh().powi(2);
        for c in [1.0 + 0.999_999e-4, 1.0 + 1.000_001e-4, 1.0 + 1e-3, 1.5] {
            let rel = (acosh_sq(c) - exact(c)).abs() / exact(c);
            assert!(rel < 1e-10, "{c}: {rel}");
        }
        // Continuity across the switch: the jump is the slope (≈ 2) times the step.
        let (below, above) = (acosh_sq(1.0 + 0.999_999e-4), acosh_sq(1.0 + 1.000_001e-4));
        assert!(((above - below) / 2e-10 - 2.0).abs() < 1e-3);
        assert_eq!(acosh_sq(1.0), 0.0);
    }
}
