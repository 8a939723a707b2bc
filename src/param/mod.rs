//! Spherical parametrization of a closed genus-0 surface minimizing a distortion energy
//! (default: the symmetric log² energy with exponential-map flattening of Mio, Bowers et al.,
//! "Parametrization, alignment and shape of spherical surfaces", section 2), coarse to fine as in
//! Praun & Hoppe, "Spherical parametrization and remeshing" (SIGGRAPH 2003).
//!
//! One entry point: [`parametrize`]`(&mesh, &ParamOptions::default())`; [`refine`] runs the
//! finest-level solver from a given bijective map. Both have `_with_progress` forms.
//!
//! The mesh is decimated to a tetrahedron ([`crate::decimate`]), the tetrahedron is embedded on
//! the unit sphere, and the vertex splits are replayed coarse to fine (`schedule.rs`): each
//! restored vertex is inserted strictly inside the kernel of its star (`insert.rs`), then it and
//! its 1-ring are relaxed; every time the vertex count has grown by [`ParamOptions::growth`], all
//! vertices are relaxed by per-vertex Newton sweeps (`optimize.rs`, `level.rs`) until the energy
//! stalls. Every step keeps every spherical triangle positively oriented (exact predicate), so
//! the map stays bijective throughout. Consecutive splits whose neighbourhoods do not interact
//! are inserted in parallel (`batch.rs`, with its correctness argument), with the same result as
//! one after another. The finest level ends with the final guard pass (`polish.rs`). By default
//! the objective adds the `remesh_terms` to the energy (a curvature-weighted stretch and the
//! sphere-area share of anisotropic triangles), so that the map's remesh over an icosphere has
//! fewer slivers and lies closer to the surface; `pareto` finds the trade-offs of an ablation.
//!
//! Symbols: for a triangle, K is the 2 × 2 Jacobian of the affine map from the flattened surface
//! triangle to the flattened sphere triangle, σ1 ≥ σ2 its singular values, `d = det K = σ1σ2`,
//! `f = ‖K‖²_F`; Γ/γ = σ1/σ2 is its anisotropy (the ratio of the largest to the smallest stretch).

mod batch;
mod closed_form;
mod embed;
pub(crate) mod energy;
pub(crate) mod flatten;
mod insert;
mod lbfgs;
mod level;
pub(crate) mod metrics;
mod newton;
mod objective;
mod optimize;
mod options;
pub(crate) mod pareto;
mod polish;
mod refine;
pub(crate) mod remesh_terms;
mod report;
mod schedule;
#[cfg(test)]
mod tests;

pub(crate) use crate::optim::dual::Scalar;
pub use energy::Energy;
pub use flatten::Flatten;
pub use metrics::{vertex_distortion, MapMetrics, VertexDistortion};
pub use options::{FinalSolver, ParamOptions};
pub use refine::refine;
#[cfg_attr(not(feature = "cli"), allow(unused_imports))]
pub(crate) use refine::refine_with_progress;
pub use remesh_terms::RemeshTerms;
pub use report::{ParamFiles, ParamReport, ParamStats};
pub use schedule::parametrize;

use crate::decimate::DecimateError;
use crate::mesh::geometry::surface_area;
use crate::mesh::{Mesh, MeshError};
use crate::options::OptionError;
use flatten::SurfaceFrame;
use serde::Serialize;
use std::f64::consts::PI;
use thiserror::Error;

/// Errors of the parametrization stage.
#[derive(Debug, Error)]
pub enum ParamError {
    /// The input is not a valid genus-0 surface.
    #[error(transparent)]
    Input(#[from] MeshError),
    /// Decimation failed.
    #[error(transparent)]
    Decimate(#[from] DecimateError),
    /// Faces are oriented inward (negative volume); the sphere orientation would be mirrored.
    #[error("faces are oriented inward (signed volume {0:e} < 0): flip every face first")]
    InwardOrientation(f64),
    /// The base mesh is not a tetrahedron (count of live vertices).
    #[error("base mesh has {0} vertices, expected a tetrahedron")]
    BaseNotTetrahedron(usize),
    /// No flip-free position was found for a restored vertex.
    #[error("could not insert vertex {vertex} next to {survivor} without a flip")]
    Insertion {
        /// Restored vertex.
        vertex: u32,
        /// Its survivor.
        survivor: u32,
    },
    /// An option is out of range.
    #[error(transparent)]
    Option(#[from] OptionError),
    /// The initial map of [`refine`] has the wrong number of points.
    #[error("initial map has {got} points, the mesh has {expected} vertices")]
    InitSize {
        /// Points in the initial map.
        got: usize,
        /// Vertices of the mesh.
        expected: usize,
    },
    /// A point of the initial map of [`refine`] is not on the unit sphere.
    #[error("initial map point {vertex} has norm {norm} (must be 1 within 1e-9)")]
    InitNotUnit {
        /// Offending vertex.
        vertex: u32,
        /// Its norm.
        norm: f64,
    },
    /// A spherical triangle of the initial map of [`refine`] is not positively oriented.
    #[error("initial map face {face} is flipped or degenerate on the sphere")]
    InitFlipped {
        /// Offending face.
        face: u32,
    },
    /// The initial map of [`refine`] covers the sphere more than once.
    #[error("initial map has cover degree {0} (must be 1)")]
    InitCover(f64),
    /// The sphere map given to [`vertex_distortion`] has the wrong number of points.
    #[error("the sphere map has {got} points, the mesh has {expected} vertices")]
    MapSize {
        /// Points in the map.
        got: usize,
        /// Vertices of the mesh.
        expected: usize,
    },
    /// A point of the sphere map given to [`vertex_distortion`] is not a finite point on the
    /// unit sphere.
    #[error("sphere map point {vertex} has norm {norm} (must be 1 within 1e-6)")]
    MapNotUnit {
        /// Offending vertex.
        vertex: u32,
        /// Its norm.
        norm: f64,
    },
}

impl ParamError {
    /// Whether the input is not a closed, outward-oriented genus-0 manifold (see
    /// [`MeshError::is_invalid_surface`]; an inward-oriented surface counts too).
    #[cfg_attr(not(feature = "cli"), allow(dead_code))]
    pub(crate) fn is_invalid_surface(&self) -> bool {
        match self {
            ParamError::Input(e) => e.is_invalid_surface(),
            ParamError::Decimate(e) => e.is_invalid_surface(),
            ParamError::InwardOrientation(_) => true,
            _ => false,
        }
    }
}

/// Statistics of one level of the coarse-to-fine schedule.
#[derive(Debug, Clone, Serialize)]
pub struct LevelStats {
    /// Vertices at this level.
    pub vertices: usize,
    /// Chosen energy of the level map after its sweeps and, at the finest level, the final guard
    /// pass (pure energy, without the guard).
    pub energy: f64,
    /// Full sweeps run at this level (plus L-BFGS iterations or projected Newton rounds at the
    /// finest level with [`FinalSolver::Lbfgs`] or [`FinalSolver::ProjectedNewton`]).
    pub sweeps: usize,
    /// Objective (energy + guard) after each sweep (and, at the finest level, after each L-BFGS
    /// iteration or projected Newton round), the first entry before any sweep.
    pub history: Vec<f64>,
    /// Wall time spent since the previous level (insertions + sweeps), seconds.
    pub time_s: f64,
}

/// Wall time of each phase of a parametrization, seconds; they add up to
/// [`Parametrization::time_s`] up to bookkeeping (a few milliseconds).
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct PhaseTimes {
    /// Checking the input (topology, orientation, options).
    pub check_s: f64,
    /// Decimation to the tetrahedron.
    pub decimation_s: f64,
    /// Vertex splits: placing every restored vertex and its local Newton passes.
    pub insertion_s: f64,
    /// Full relaxations of the intermediate levels.
    pub level_sweeps_s: f64,
    /// Newton sweeps of the finest level.
    pub final_sweeps_s: f64,
    /// The L-BFGS stage of the finest level (with [`FinalSolver::Lbfgs`]).
    pub lbfgs_s: f64,
    /// The projected Newton rounds of the finest level (with [`FinalSolver::ProjectedNewton`]).
    pub newton_s: f64,
    /// The final guard pass.
    pub polish_s: f64,
    /// Measuring the final map ([`MapMetrics`]).
    pub metrics_s: f64,
}

/// Result of [`parametrize`] and [`refine`].
#[derive(Debug, Clone)]
pub struct Parametrization {
    /// Sphere point of every input vertex (#V by 3, unit norm), same order as the input.
    pub sphere: Vec<[f64; 3]>,
    /// Per-level statistics, coarse to fine.
    pub levels: Vec<LevelStats>,
    /// Measures of the final map.
    pub metrics: MapMetrics,
    /// Wall time per phase.
    pub phases: PhaseTimes,
    /// Wall time of the decimation, seconds.
    pub decimation_time_s: f64,
    /// Total wall time (decimation included), seconds.
    pub time_s: f64,
}

/// Surface frames of every face of `mesh` scaled to total area 4π (the finest level's scale).
fn input_frames(mesh: &Mesh) -> Vec<SurfaceFrame> {
    let x = mesh.positions();
    let scale = (4.0 * PI / surface_area(mesh)).sqrt();
    mesh.faces()
        .iter()
        .map(|f| SurfaceFrame::new(f.map(|v| x[v as usize].map(|t| t * scale))))
        .collect()
}

/// Checks the options and that `mesh` is a closed, outward-oriented genus-0 surface.
fn check_input(mesh: &Mesh, opts: &ParamOptions) -> Result<(), ParamError> {
    opts.validate()?;
    let report = mesh.require_genus_zero()?;
    if report.volume < 0.0 {
        return Err(ParamError::InwardOrientation(report.volume));
    }
    Ok(())
}
