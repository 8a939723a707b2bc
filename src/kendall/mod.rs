//! Kendall shape space of 3-D point clouds in correspondence.
//!
//! A *configuration* is a cloud of `n` points in correspondence with the other clouds of a study,
//! given as an `n by 3` slice `&[[f64; 3]]` (row `i` is point `i`); this is the format that the
//! remeshing stages produce. Mio, Bowers et al., "Parametrization, alignment and shape of spherical surfaces"
//! (section 5) write the same data as a `3 × n` matrix; every formula below is theirs with
//! `P Qᵀ = Σᵢ pᵢ qᵢᵀ`.
//!
//! * `preshape`: the *pre-shape* of a configuration is the centred cloud scaled to unit
//!   Frobenius norm, a point of the sphere `S^{3n-4}` of centred `n by 3` arrays.
//! * `align`: optimal orthogonal alignment of one pre-shape onto another. From the SVD
//!   `P Qᵀ = V₁ Σ V₂ᵀ` the optimal transform is `Û = V₁ V₂ᵀ` (group [`Group::O3`], reflections
//!   allowed, the default of Mio, Bowers et al.) or, for [`Group::SO3`], `V₁ diag(1, 1, -1) V₂ᵀ` when
//!   `det(V₁)·det(V₂) < 0`. The aligned pre-shape is `Q̂ = Û Q`.
//! * `distance`: Riemannian distance `ρ = atan2(‖Q̂ − cP‖, c)` with `c = ⟨P, Q̂⟩` (never a bare
//!   `arccos c`, which loses half the digits near 0), full Procrustes `sin ρ` and partial Procrustes
//!   `2 sin(ρ/2)` distances, and the parallel pairwise matrix (`blocked`: a
//!   cache-blocked kernel for collections of thousands of clouds, tiles bitwise reproducible).
//! * `geodesic`: log and exp maps on the pre-shape sphere and the shape-space geodesic
//!   `Λ(t) = cos(ρt) P + sin(ρt) (Q̂ − cP)/‖Q̂ − cP‖`.
//! * `mean`: Fréchet (Karcher) mean by gradient descent and the full Procrustes (GPA) mean.
//! * `pca`: tangent PCA at the mean (Dryden & Mardia 1998).
//! * `coordinates`: Procrustes coordinates, every member aligned onto a mean
//!   in the input's units (the data of the per-vertex tests).
//! * `mds`: classical multidimensional scaling of a distance matrix (a 2-D map of who
//!   is close to whom).
//!
//! Every output says which group it was computed in: shape spaces with and without reflections
//! differ whenever `det(P Qᵀ) < 0`.
//!
//! Bad input (an empty cloud, NaN or infinite coordinates, all points equal, clouds of different
//! sizes, ...) is reported as a [`KendallError`]; no function panics on it.
//!
//! References: D. G. Kendall, *Shape manifolds, Procrustean metrics and complex projective
//! spaces*, Bull. London Math. Soc. 16 (1984); I. L. Dryden & K. V. Mardia, *Statistical Shape
//! Analysis*, Wiley 1998 (2nd ed. 2016), chapters 4–7; H. Karcher, *Riemannian center of mass and
//! mollifier smoothing*, CPAM 30 (1977).

pub(crate) mod align;
pub(crate) mod blocked;
pub(crate) mod coordinates;
pub(crate) mod distance;
pub(crate) mod geodesic;
pub(crate) mod mds;
pub(crate) mod mean;
pub(crate) mod pca;
pub(crate) mod preshape;
mod report;

pub use align::{
    align, aligned_preshape, cross_covariance, orthogonal_fit, Alignment, Group, OrthogonalFit,
};
pub use blocked::distance_block;
pub(crate) use blocked::unit_norm_distance_matrix;
pub use coordinates::procrustes_coordinates;
pub use distance::{distance, pairwise_distances, Kind};
pub use geodesic::{exp_map, geodesic, log_aligned, log_map, Geodesic};
pub(crate) use mds::{classical_mds, Mds};
pub use mean::{karcher_mean, procrustes_mean, MeanMethod, MeanOptions, MeanResult, MeanStatus};
pub use pca::{tangent_pca, TangentPca};
pub(crate) use preshape::PRESHAPE_TOL;
pub use preshape::{normalization, preshape, Normalization};
pub use report::{karcher_pca, mean_stats, KarcherPca, MeanReport, PcaStats};

use thiserror::Error;

/// Errors of the Kendall shape-space functions.
///
/// `shape` fields name the offending cloud: its position in the input slice for functions taking a
/// collection, `0` for the first and `1` for the second cloud argument of functions taking a pair
/// (for [`exp_map`] the tangent vector is argument `1`), and `shapes.len()` for the `mean`
/// argument of [`tangent_pca`]. Point and coordinate indices are 0-based.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum KendallError {
    /// A cloud has no point.
    #[error("cloud {shape} is empty")]
    Empty {
        /// Index of the offending cloud.
        shape: usize,
    },
    /// A collection of clouds is empty where at least one is needed.
    #[error("no shapes given")]
    NoShapes,
    /// A coordinate is NaN or infinite.
    #[error("cloud {shape}, point {point}, coordinate {coord} is not finite ({value})")]
    NonFinite {
        /// Index of the offending cloud.
        shape: usize,
        /// Index of the offending point.
        point: usize,
        /// Offending coordinate (0 = x, 1 = y, 2 = z).
        coord: usize,
        /// The offending value.
        value: f64,
    },
    /// All points of a cloud are equal (to working precision), so it has no shape.
    #[error(
        "cloud {shape} of {points} points is degenerate: all points are equal to working precision"
    )]
    Degenerate {
        /// Index of the offending cloud.
        shape: usize,
        /// Number of points of the cloud.
        points: usize,
    },
    /// Two clouds do not have the same number of points, so they cannot be in correspondence.
    #[error("cloud {shape} has {got} points, expected {expected}")]
    SizeMismatch {
        /// Index of the offending cloud.
        shape: usize,
        /// Number of points of the reference cloud (the first one).
        expected: usize,
        /// Number of points of the offending cloud.
        got: usize,
    },
    /// A cloud that must be a pre-shape is not centred or not of unit norm within
    /// `PRESHAPE_TOL`.
    #[error(
        "cloud {shape} is not a pre-shape: centroid norm {centroid_norm:e}, Frobenius norm {norm} \
         (tolerance {PRESHAPE_TOL:e}); normalise it with kendall::preshape"
    )]
    NotPreShape {
        /// Index of the offending cloud.
        shape: usize,
        /// Euclidean norm of the centroid, times `√n`.
        centroid_norm: f64,
        /// Frobenius norm of the cloud.
        norm: f64,
    },
    /// A tangent vector is not tangent to the pre-shape sphere at its base point (not centred, or
    /// not orthogonal to the base point) within `PRESHAPE_TOL` relative to its norm.
    #[error(
        "vector {shape} is not tangent at the base point: centroid norm {centroid_norm:e}, \
         inner product with the base point {inner:e}"
    )]
    NotTangent {
        /// Index of the offending argument.
        shape: usize,
        /// Euclidean norm of the centroid of the vector, times `√n`.
        centroid_norm: f64,
        /// `⟨v, P⟩`.
        inner: f64,
    },
    /// The sphere log is asked for a point (nearly) antipodal to the base point, where the
    /// direction of the geodesic is undefined.
    #[error("log map undefined: the point is antipodal to the base point (cos = {cos}, residual {residual:e})")]
    CutLocus {
        /// `⟨P, Q⟩`.
        cos: f64,
        /// `‖Q − ⟨P, Q⟩ P‖`.
        residual: f64,
    },
    /// An option is out of its valid range.
    #[error(transparent)]
    Option(#[from] crate::options::OptionError),
    /// The orthogonal Procrustes fit failed (a non-finite cross-covariance, from overflow).
    #[error(transparent)]
    Procrustes(#[from] crate::procrustes::ProcrustesError),
    /// A principal mode index is out of range.
    #[error("mode {mode} requested, but only {modes} modes were kept")]
    ModeOutOfRange {
        /// Requested mode (0-based).
        mode: usize,
        /// Number of modes kept.
        modes: usize,
    },
    /// A dense decomposition (3 × 3 SVD, Gram eigen-decomposition) did not converge. It cannot
    /// happen on finite input; it is an error and not a panic so that a library bug cannot abort
    /// a batch run.
    #[error("{what} did not converge")]
    Decomposition {
        /// Which decomposition failed.
        what: &'static str,
    },
}
