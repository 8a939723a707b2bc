//! Shape distances: Riemannian `ρ`, full Procrustes `sin ρ`, partial Procrustes `2 sin(ρ/2)`, and
//! the parallel pairwise matrix.
//!
//! `ρ = atan2(‖Q̂ − cP‖, c)` with `c = ⟨P, Q̂⟩` after optimal alignment ([`crate::kendall::align()`]).
//! Both arguments of the atan2 are computed directly, so `ρ` keeps about 1e-11 relative accuracy
//! down to `ρ ≈ 1e-9` and below; `arccos(c)` instead returns exactly 0 below `ρ ≈ 1e-8`, as `c`
//! rounds to 1, and is off by about 1e-2 relative at `ρ ≈ 1e-7` (Mio, Bowers et al. and Dryden &
//! Mardia 1998 write `ρ = arccos(tr Σ)`: the same quantity, not the same computation).

use super::align::{fit_raw, Group};
use super::KendallError;

crate::named_enum! {
    /// Which Procrustes distance (the variants of R shapes' `procdist`).
    pub enum Kind: "kind", default Riemannian {
        /// Riemannian distance `ρ ∈ [0, π/2]`, the geodesic distance in shape space.
        Riemannian = "riemannian",
        /// Full Procrustes distance `sin ρ` (the residual after optimal similarity fit of `Q` to
        /// a unit-size `P`).
        Full = "full",
        /// Partial Procrustes distance `2 sin(ρ/2) = ‖P − Q̂‖` (rotation fit only, no scaling).
        Partial = "partial",
    }
}

impl Kind {
    /// The distance of this kind for a Riemannian distance `rho`.
    pub(crate) fn of_rho(self, rho: f64) -> f64 {
        match self {
            Kind::Riemannian => rho,
            Kind::Full => rho.sin(),
            Kind::Partial => 2.0 * (0.5 * rho).sin(),
        }
    }
}

/// Shape distance between two `n by 3` configurations in correspondence: pre-shapes, optimal
/// alignment in `group`, then `kind` of `ρ = atan2(‖Q̂ − cP‖, c)`.
///
/// `d(X, X) = 0` exactly for equal inputs; a moved copy gives `~1e-16 √n` (the accuracy of the
/// SVD's rotation), and `ρ` down to `1e-9` keeps ~`1e-8` relative accuracy or better. Invariant
/// under translation, scale, rotation (and, for [`Group::O3`], reflection) of either input.
/// About 0.3 ms for 40,962 points (one validation pass over each cloud, one fused
/// cross-covariance pass, one residual pass). Errors (`shape` 0 for `p`, 1 for `q`): [`KendallError::Empty`],
/// [`KendallError::NonFinite`], [`KendallError::Degenerate`], [`KendallError::SizeMismatch`].
pub fn distance(
    p: &[[f64; 3]],
    q: &[[f64; 3]],
    group: Group,
    kind: Kind,
) -> Result<f64, KendallError> {
    let (f, _, _) = fit_raw(p, q, group)?;
    // The SVD of P Pᵀ returns Û = I only to rounding, which would leave a residual of ~1e-16;
    // equal inputs are recognised instead (the comparison stops at the first differing value).
    if p == q {
        return Ok(0.0);
    }
    Ok(kind.of_rho(f.rho))
}

/// Symmetric `k × k` matrix of shape distances between `k` configurations (each `n by 3`, all in
/// correspondence): entry `[i][j]` is the distance of `shapes[i]` and `shapes[j]` in `group`, of
/// `kind`.
///
/// Every cloud is normalised once; the pairs' cross-covariances come from the cache-blocked kernel
/// of `super::blocked` (tiles in parallel, bitwise independent of the thread count and of
/// tiling), close pairs (`ρ < 1e-2`) from the exact residual path of [`distance`], so the
/// accuracy near 0 is that of [`distance`]; other entries agree with it to ~`1e-14` relative.
/// The diagonal is exactly 0 and `[i][j]` and `[j][i]` are the same number. Errors: those of
/// [`distance`], `shape` being the index in `shapes`; [`KendallError::NoShapes`] for an empty
/// slice.
pub fn pairwise_distances<S>(
    shapes: &[S],
    group: Group,
    kind: Kind,
) -> Result<Vec<Vec<f64>>, KendallError>
where
    S: AsRef<[[f64; 3]]> + Sync,
{
    super::blocked::distance_matrix(shapes, group, kind)
}
