//! Dense correspondence: bijective non-rigid registration of one spherical parametrization onto
//! another, pairwise ([`register`]) and groupwise to an evolving mean ([`group::register_group`]).
//!
//! Independent parametrizations plus one rotation disagree by 0.07–0.16 √area on articulated
//! pose families (the rotation is not the limit: the best rotation given the ground truth is
//! hardly better); the parametrizations themselves must be deformed. [`register`] finds a
//! diffeomorphism ψ of the sphere so that B's map composed with it puts B's features where A's
//! are, and writes B's new sphere points: the same mesh, a bijective map.
//!
//! 1. **Rigid starts**: [`crate::align::align_to`] (normal fields, coarse search + descent)
//!    gives its screened candidate rotations and a global search over SO(3) of the signatures'
//!    correlation (`global`) adds its own; each distinct one is scored by the first warp step
//!    below; the best of every basin within [`RegisterOptions::finalist_ratio`] of the best is
//!    carried through the whole signature warp and the spectral refinement, and the finalist
//!    with the lowest product of its correspondence's isometric distortion (`distortion`: the
//!    symmetric log² energy of the map from B's surface onto A's) and its final data term wins.
//!    The data term cannot tell an intrinsic near-symmetry from the truth (a body turned front
//!    to back puts the left arm on the right arm at almost the same mismatch); the distortion
//!    can, because the symmetric basin must twist every limb. Near-equal finalists are
//!    reported as ambiguous, and every result has a `confidence`. This also
//!    recovers from a rigid winner on the wrong side of a near-symmetric shape and from rigid
//!    candidates that all lie in wrong basins.
//! 2. **Features** (`features`): heat kernel signatures from the Laplace–Beltrami eigenpairs
//!    of each surface's cotangent Laplacian, log-standardized per diffusion time. They are
//!    intrinsic, hence pose-invariant, where normal fields change with every bent leg.
//! 3. **Warp** (`warp`, `objective`, `optimize`): coarse to fine, a composition of steps
//!    normalize(p + Σ c_j e_j(p)) with e_j the tangent fields from gradients of spherical harmonics
//!    (`harmonics`), each step's coefficients minimizing the feature mismatch over the vertices
//!    of an icosphere plus a Dirichlet penalty and an area barrier, by L-BFGS whose line search
//!    refuses folds of the warped sample triangulation.
//! 4. **Spectral refinement** (`spectral`): ZoomOut's functional-map upsampling (Melzi et
//!    al. 2019) with its point-map step replaced by warp steps of rising degree that minimize
//!    the spectral-embedding distance, k = 10 … 100 eigenfunctions.
//! 5. **Bijective map** ([`untangle`]): the warp applied to B's vertices flips a few dozen of
//!    B's large thin spherical triangles; the neighbourhoods of the flipped triangles are
//!    untangled from the warped targets themselves, everything else stays exactly at its
//!    target, so the map keeps what the warp achieved. If the untangling fails the homotopy
//!    projection (`project`) is the fallback. The output is checked: every triangle strictly
//!    positive (exact orientation test), cover degree 1, unit norms.
//!
//! No vertex index is ever read across the two meshes: A and B may have any connectivity.
//!
//! Layout: the options ([`RegisterOptions`], with the untangling's nested as
//! [`UntangleOptions`]) in `options.rs`, the record ([`Registration`]) and the statistics of the
//! command line and the Python module ([`RegisterStats`]) in `report.rs`, the pairwise driver
//! ([`register`], [`register_to`] with a prepared [`RegisterTarget`], each with a
//! `_with_progress` form) in `pairwise.rs`; the rigid starts, their scores, the finalists and the
//! decision in `candidates.rs`; the finalists' warp and refinement in `finalist.rs`; the
//! bijective final step and its check in `bijective.rs`; one warp schedule's optimization in
//! `optimize.rs`.

mod bijective;
mod candidates;
pub(crate) mod confidence;
pub(crate) mod distortion;
pub(crate) mod features;
mod finalist;
pub(crate) mod global;
pub mod group;
pub(crate) mod harmonics;
pub(crate) mod objective;
pub(crate) mod optimize;
mod options;
mod pairwise;
pub(crate) mod project;
mod report;
pub(crate) mod spectral;
pub mod truth;
pub(crate) mod untangle;
pub(crate) mod warp;

pub(crate) use finalist::FieldPair;

/// What the stage's unit tests share.
#[cfg(test)]
pub(crate) mod test_support {
    use crate::remesh::ParametrizedSurface;

    /// A surface with its default parametrization, and the sphere points.
    pub(crate) fn surface(mesh: crate::mesh::Mesh) -> (ParametrizedSurface, Vec<[f64; 3]>) {
        let p = crate::param::parametrize(
            &mesh,
            &crate::param::ParamOptions::default(),
            &crate::progress::Silent,
        )
        .unwrap();
        let sm = mesh.with_positions(p.sphere.clone()).unwrap();
        (ParametrizedSurface::new(mesh, &sm).unwrap(), p.sphere)
    }
}
pub use options::{RegisterOptions, StepSpec, UntangleOptions};
pub(crate) use pairwise::{flat, register_fields, register_prepared};
pub use pairwise::{register, register_to, RegisterTarget};
pub use report::{
    CandidateScore, FinalStep, RegisterReport, RegisterStats, RegisterTimes, Registration,
};
pub use untangle::{data_weights, untangle, UntangleStats};
pub use warp::{Step, Warp};

/// Candidates closer than this (degrees) lie in one basin: only the better is a finalist (the
/// rigid stage's screened candidates are often within a few degrees of each other).
pub(crate) const FINALIST_SEPARATION_DEG: f64 = 20.0;
/// Candidates closer than this (degrees) to an earlier one start the warp at the same place
/// (the first warp step's basin is tens of degrees wide): they are scored once.
pub(crate) const DUPLICATE_DEG: f64 = 5.0;
/// Two finalists whose maps differ by less than this mean arc (degrees, over B's vertices)
/// ended in one basin from different starts: the runner-up of the decision is the best finalist
/// farther than this from the winner (maps of one basin differ by a few degrees, maps of
/// different basins by tens; docs/registration.md).
pub const SAME_MAP_DEG: f64 = 10.0;
/// Two finalists whose warped mismatches are within this fraction are reported as ambiguous
/// (the numerics standard: a 1–5 % margin between candidates is not a decision).
pub(crate) const AMBIGUITY_MARGIN: f64 = 0.05;

/// A final signature mismatch (mean squared difference of the 8 standardized signatures after
/// the signature warp) above this draws a warning: on the registered horse, cat, human and spot
/// pose pairs with errors below 0.025 √area it is 0.009–0.29, on pairs left 0.08–0.3 √area off
/// 0.36–0.64.
pub const MISMATCH_WARNING: f64 = 0.33;

use crate::align::AlignError;
use crate::options::OptionError;
use crate::remesh::RemeshError;
use crate::sphere::SphereError;
pub use features::{spectrum, Spectrum};
use thiserror::Error;

/// Errors of the registration stage.
#[derive(Debug, Error)]
pub enum RegisterError {
    /// The rigid stage failed (invalid surfaces, options).
    #[error(transparent)]
    Align(#[from] AlignError),
    /// A surface/parametrization pair is invalid.
    #[error(transparent)]
    Remesh(#[from] RemeshError),
    /// An icosphere level is out of range.
    #[error(transparent)]
    Sphere(#[from] SphereError),
    /// The Kendall mean of the group failed.
    #[error(transparent)]
    Kendall(#[from] crate::kendall::KendallError),
    /// An option is out of its range.
    #[error(transparent)]
    Option(#[from] OptionError),
    /// A vertex has zero (or non-finite) area: its Laplacian row is undefined.
    #[error("surface {surface}: vertex {vertex} has zero or non-finite area (unreferenced or in degenerate faces only)")]
    Degenerate {
        /// 0 = A, 1 = B (or the member index in a group).
        surface: usize,
        /// Offending vertex.
        vertex: usize,
    },
    /// The eigensolver or the Cholesky factorization failed.
    #[error("surface {surface}: the Laplace–Beltrami eigensolver failed (degenerate geometry?)")]
    Eigen {
        /// 0 = A, 1 = B (or the member index).
        surface: usize,
    },
    /// The output map failed its final check (a defect: every move is checked).
    #[error("registered map: face {face} is flipped or degenerate")]
    Flipped {
        /// Offending face.
        face: usize,
    },
    /// The output map does not cover the sphere once (a defect).
    #[error("registered map covers the sphere {degree} times")]
    CoverDegree {
        /// Σ signed areas / 4π.
        degree: f64,
    },
    /// A group needs at least two members.
    #[error("groupwise registration needs at least 2 surfaces, got {0}")]
    TooFewMembers(usize),
}

impl RegisterError {
    /// Whether the error is a result failing its own check (flipped face, cover degree), the
    /// command line's exit code 1; every other error is bad input or options (exit 2).
    #[cfg_attr(not(feature = "cli"), allow(dead_code))]
    pub(crate) fn is_failed_check(&self) -> bool {
        matches!(
            self,
            RegisterError::Flipped { .. } | RegisterError::CoverDegree { .. }
        )
    }
}
