//! Orthogonal Procrustes in 3-D: the orthogonal matrix that best maps one set of vectors onto
//! another, in O(3) or SO(3). A leaf module: the alignment of normal fields ([`crate::align`])
//! and the Kendall shape space ([`crate::kendall`]) both build on it.
//!
//! For a 3 × 3 cross-covariance `M = Σᵢ pᵢ qᵢᵀ = V₁ Σ V₂ᵀ` (SVD), the orthogonal `U` maximising
//! `Σᵢ ⟨pᵢ, U qᵢ⟩ = tr(M Uᵀ)` is `Û = V₁ V₂ᵀ` over O(3) (Mio, Bowers et al., "Parametrization,
//! alignment and shape of spherical surfaces", section 5: reflections allowed), with maximum
//! `tr Σ`. Over SO(3) the column of `V₁` of the smallest singular value `σ₃` is negated when
//! `det(V₁)·det(V₂) < 0`, giving `σ₁ + σ₂ − σ₃` (Kabsch 1976; Umeyama 1991).
//!
//! The sign is read from `det(V₁)·det(V₂)`, the product of two exactly-±1 determinants of
//! orthogonal factors, never from `det(M)`: for (nearly) planar sets `det(M) = σ₁σ₂σ₃·(±1)` is
//! tiny or exactly zero and its sign is rounding noise.

use nalgebra::Matrix3;
use serde::Serialize;
use thiserror::Error;

crate::named_enum! {
    /// The group of orthogonal transforms allowed (and, in shape space, quotiented out).
    pub enum Group: "group", default O3 {
        /// O(3): rotations and reflections, `Û = V₁ V₂ᵀ` (the default of Mio, Bowers et al.):
        /// in shape space the space of *reflection* shapes, where a cloud and its mirror image
        /// have distance 0.
        O3 = "o3",
        /// SO(3): rotations only (Kendall's usual shape space; geomstats' only choice).
        SO3 = "so3",
    }
}

/// Errors of [`orthogonal_fit`].
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ProcrustesError {
    /// An entry of the cross-covariance is NaN or infinite.
    #[error("cross-covariance entry ({row}, {col}) is not finite ({value})")]
    NonFinite {
        /// Row of the offending entry.
        row: usize,
        /// Column of the offending entry.
        col: usize,
        /// The offending value.
        value: f64,
    },
    /// The 3 × 3 SVD did not converge (cannot happen for finite input; reported, not panicked).
    #[error("3 × 3 SVD did not converge")]
    Decomposition,
}

/// Optimal orthogonal transform for a 3 × 3 cross-covariance, the output of [`orthogonal_fit`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct OrthogonalFit {
    /// `Û`, row-major, in O(3) or SO(3) as asked; apply it to vectors as `q̂ᵢ = Û qᵢ`.
    pub rotation: [[f64; 3]; 3],
    /// `max_U tr(M Uᵀ) = tr(M Ûᵀ)`: `σ₁ + σ₂ + σ₃`, or `σ₁ + σ₂ − σ₃` when SO(3) had to flip.
    pub trace: f64,
    /// Singular values of `M`, descending.
    pub singular_values: [f64; 3],
    /// Whether `Û` is a reflection (`det Û = −1`); always `false` for [`Group::SO3`].
    pub reflection: bool,
}

/// Optimal orthogonal transform for a 3 × 3 cross-covariance `M = Σᵢ pᵢ qᵢᵀ` (row-major
/// `m[r][c]`): see the module documentation. `Û` maximises `tr(M Uᵀ)` over `group`.
pub fn orthogonal_fit(m: &[[f64; 3]; 3], group: Group) -> Result<OrthogonalFit, ProcrustesError> {
    for (row, r) in m.iter().enumerate() {
        for (col, &value) in r.iter().enumerate() {
            if !value.is_finite() {
                return Err(ProcrustesError::NonFinite { row, col, value });
            }
        }
    }
    let mat = Matrix3::new(
        m[0][0], m[0][1], m[0][2], m[1][0], m[1][1], m[1][2], m[2][0], m[2][1], m[2][2],
    );
    // The unordered variant: the sorting variant panics on NaN, and only the index of the
    // smallest singular value is needed.
    let svd = mat
        .try_svd_unordered(true, true, f64::EPSILON, 0)
        .ok_or(ProcrustesError::Decomposition)?;
    let (Some(mut u), Some(v_t)) = (svd.u, svd.v_t) else {
        return Err(ProcrustesError::Decomposition);
    };
    let s = svd.singular_values;
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| s[b].total_cmp(&s[a]));
    let sigma = [s[order[0]], s[order[1]], s[order[2]]];
    let smallest = order[2];
    let det_sign = u.determinant() * v_t.determinant();
    let mut trace = sigma[0] + sigma[1] + sigma[2];
    let mut reflection = det_sign < 0.0;
    if group == Group::SO3 && reflection {
        u.column_mut(smallest).neg_mut();
        trace = sigma[0] + sigma[1] - sigma[2];
        reflection = false;
    }
    let r = u * v_t;
    Ok(OrthogonalFit {
        rotation: [
            [r[(0, 0)], r[(0, 1)], r[(0, 2)]],
            [r[(1, 0)], r[(1, 1)], r[(1, 2)]],
            [r[(2, 0)], r[(2, 1)], r[(2, 2)]],
        ],
        trace,
        singular_values: sigma,
        reflection,
    })
}
