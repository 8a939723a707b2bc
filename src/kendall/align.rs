//! Optimal orthogonal alignment of one pre-shape onto another, in O(3) or SO(3).
//!
//! For pre-shapes `P`, `Q` (`n by 3`, written `3 × n` in the formulas) take the SVD of the 3 × 3
//! cross-covariance `M = P Qᵀ = Σᵢ pᵢ qᵢᵀ = V₁ Σ V₂ᵀ`. The orthogonal matrix maximising
//! `⟨P, U Q⟩ = tr(M Uᵀ)` is `Û = V₁ V₂ᵀ` over O(3) (Mio, Bowers et al., "Parametrization,
//! alignment and shape of spherical surfaces", section 5; reflections allowed),
//! with `c = ⟨P, Q̂⟩ = tr Σ`. Over SO(3) the column of `V₁` of the smallest singular value `σ₃` is
//! negated when `det(V₁)·det(V₂) < 0`, giving `c = σ₁ + σ₂ − σ₃` (Kabsch 1976; Umeyama 1991).
//!
//! The fit itself is [`crate::procrustes::orthogonal_fit`] (shared with the alignment of normal
//! fields); this module adds pre-shapes, residuals and distances around it.

use super::preshape::{check_len, cross_cov, mat_vec, residual_sq, scan, Affine, Normalization};
use super::KendallError;
pub use crate::procrustes::{orthogonal_fit, Group, OrthogonalFit};
use serde::Serialize;

/// Result of aligning configuration `q` onto configuration `p` ([`align`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Alignment {
    /// Group the alignment was computed in.
    pub group: Group,
    /// `Û` (row-major): the aligned pre-shape is `q̂ᵢ = Û qᵢ`, with `qᵢ` the pre-shape of `q`.
    pub rotation: [[f64; 3]; 3],
    /// `c = ⟨P, Q̂⟩ = tr Σ` (signed trace in SO(3)); `c ≥ 0` always, as `σ₁ ≥ σ₃`.
    pub cos: f64,
    /// `‖Q̂ − cP‖_F`, computed point by point (it is `sin ρ` in exact arithmetic).
    pub residual: f64,
    /// Riemannian distance `ρ = atan2(‖Q̂ − cP‖, c)` in `[0, π/2]`.
    pub rho: f64,
    /// Singular values of `P Qᵀ`, descending.
    pub singular_values: [f64; 3],
    /// Whether `Û` is a reflection (only possible for [`Group::O3`]).
    pub reflection: bool,
    /// How `p` was mapped to its pre-shape `P`.
    pub p: Normalization,
    /// How `q` was mapped to its pre-shape `Q`.
    pub q: Normalization,
}

/// Alignment of two mapped clouds (internal): the pre-shape maps of both clouds, the fit, the
/// residual `‖Q̂ − cP‖` and `ρ`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Fitted {
    pub tx: Affine,
    pub ty: Affine,
    pub fit: OrthogonalFit,
    pub residual: f64,
    pub rho: f64,
}

impl Fitted {
    /// `c = ⟨P, Q̂⟩`.
    pub(crate) fn cos(&self) -> f64 {
        self.fit.trace
    }

    /// The public record, given the two normalizations.
    pub(crate) fn to_alignment(
        self,
        group: Group,
        p: Normalization,
        q: Normalization,
    ) -> Alignment {
        Alignment {
            group,
            rotation: self.fit.rotation,
            cos: self.fit.trace,
            residual: self.residual,
            rho: self.rho,
            singular_values: self.fit.singular_values,
            reflection: self.fit.reflection,
            p,
            q,
        }
    }
}

/// Core of every alignment: `x`, `y` of equal length, mapped by `cx`, `cy` to centred clouds
/// (the identity for pre-shapes). Returns the pre-shape maps, the fit and `ρ`, and the two centred
/// sizes for the caller's degeneracy check.
pub(crate) fn fit_mapped(
    x: &[[f64; 3]],
    cx: Affine,
    y: &[[f64; 3]],
    cy: Affine,
    group: Group,
) -> Result<(Fitted, f64, f64), KendallError> {
    let (mut f, nx, ny) = fit_rotation(x, cx, y, cy, group)?;
    f.residual = residual_sq(x, f.tx, y, f.ty, &f.fit.rotation, f.fit.trace).sqrt();
    f.rho = f.residual.atan2(f.fit.trace);
    Ok((f, nx, ny))
}

/// [`fit_mapped`] without the residual pass: `residual` and `rho` are set from
/// `‖Q̂ − cP‖ = √(1 − c²)`, which is accurate to ~`1e-16/ρ` relative, i.e. fine for weights that
/// depend on `ρ²` but not for reporting small distances. One pass over the points instead of two.
pub(crate) fn fit_rotation(
    x: &[[f64; 3]],
    cx: Affine,
    y: &[[f64; 3]],
    cy: Affine,
    group: Group,
) -> Result<(Fitted, f64, f64), KendallError> {
    let (m, nx2, ny2) = cross_cov(x, cx, y, cy);
    let (nx, ny) = (nx2.sqrt(), ny2.sqrt());
    // Divide by the sizes measured in this very pass, so that even a slightly non-unit input
    // pre-shape is treated consistently.
    let inv = 1.0 / (nx * ny);
    if !inv.is_finite() {
        // A cloud whose points are all equal centres to exactly zero: no shape to fit (nearly
        // equal points are caught by the callers' size check against the rounding level).
        let shape = usize::from(nx > 0.0 && nx.is_finite());
        return Err(KendallError::Degenerate {
            shape,
            points: x.len(),
        });
    }
    let mp = m.map(|row| row.map(|v| v * inv));
    let fit = orthogonal_fit(&mp, group)?;
    let (tx, ty) = (cx.divided(nx), cy.divided(ny));
    let residual = (1.0 - fit.trace * fit.trace).max(0.0).sqrt();
    let rho = residual.atan2(fit.trace);
    Ok((
        Fitted {
            tx,
            ty,
            fit,
            residual,
            rho,
        },
        nx,
        ny,
    ))
}

/// Validate two raw configurations and align the second onto the first.
pub(crate) fn fit_raw(
    p: &[[f64; 3]],
    q: &[[f64; 3]],
    group: Group,
) -> Result<(Fitted, Normalization, Normalization), KendallError> {
    let sp = scan(p, 0)?;
    let sq = scan(q, 1)?;
    check_len(p.len(), q.len(), 1)?;
    let (f, nx, ny) = fit_mapped(p, sp.centring(), q, sq.centring(), group)?;
    sp.check_size(nx, p.len(), 0)?;
    sq.check_size(ny, q.len(), 1)?;
    Ok((f, sp.normalization(nx), sq.normalization(ny)))
}

/// Cross-covariance `M = P Qᵀ = Σᵢ pᵢ qᵢᵀ` (row-major 3 × 3) of the pre-shapes of two `n by 3`
/// configurations, with centring and scaling fused into the one pass over the points.
///
/// Errors (`shape` 0 for `p`, 1 for `q`): [`KendallError::Empty`], [`KendallError::NonFinite`],
/// [`KendallError::Degenerate`], [`KendallError::SizeMismatch`].
pub fn cross_covariance(p: &[[f64; 3]], q: &[[f64; 3]]) -> Result<[[f64; 3]; 3], KendallError> {
    let sp = scan(p, 0)?;
    let sq = scan(q, 1)?;
    check_len(p.len(), q.len(), 1)?;
    let (m, nx2, ny2) = cross_cov(p, sp.centring(), q, sq.centring());
    let (nx, ny) = (nx2.sqrt(), ny2.sqrt());
    sp.check_size(nx, p.len(), 0)?;
    sq.check_size(ny, q.len(), 1)?;
    let inv = 1.0 / (nx * ny);
    Ok(m.map(|row| row.map(|v| v * inv)))
}

/// Optimally align configuration `q` onto configuration `p` (both `n by 3`, in correspondence) in
/// `group`: pre-shapes `P`, `Q`, then `Û` from the SVD of `P Qᵀ` (see [`orthogonal_fit`]),
/// `c = ⟨P, Q̂⟩`, the residual `‖Q̂ − cP‖` point by point and `ρ = atan2(‖Q̂ − cP‖, c)`.
///
/// Three streaming passes over each cloud and no allocation. Invariant under translation, scale
/// and rotation of either input (and reflection in [`Group::O3`]). Errors as
/// [`cross_covariance`].
pub fn align(p: &[[f64; 3]], q: &[[f64; 3]], group: Group) -> Result<Alignment, KendallError> {
    let (f, np, nq) = fit_raw(p, q, group)?;
    Ok(f.to_alignment(group, np, nq))
}

/// The aligned pre-shape `Q̂ = Û Q` of configuration `q` onto configuration `p` (`n by 3`), with
/// the [`Alignment`]. Errors as [`cross_covariance`].
pub fn aligned_preshape(
    p: &[[f64; 3]],
    q: &[[f64; 3]],
    group: Group,
) -> Result<(Vec<[f64; 3]>, Alignment), KendallError> {
    let (f, np, nq) = fit_raw(p, q, group)?;
    let qh = q
        .iter()
        .map(|x| mat_vec(&f.fit.rotation, &f.ty.apply(x)))
        .collect();
    Ok((qh, f.to_alignment(group, np, nq)))
}
