//! The stages chained together, as a library: what a study of several surfaces needs beyond
//! one stage at a time.
//!
//! - `chain`: raw closed genus-0 meshes of any connectivity → parametrization
//!   ([`crate::param`]) → alignment of every parametrization to the first one's
//!   ([`crate::align`]) or, optionally, groupwise registration of the family
//!   ([`crate::register::group`]) → remesh over one icosphere K ([`crate::remesh`]): ordered
//!   point clouds in correspondence, the input of Kendall shape analysis ([`crate::kendall`]).
//! - `shapes`: shapes in correspondence from meshes sharing one connectivity or `.npy` clouds
//!   (with the correspondence check), and recognition of the icosphere K a set of shapes lives
//!   over.
//! - `ablation`: the grid energy × flattening × sliver guard of parametrizations over a set of
//!   meshes, every map scored under every energy and, optionally, by the quality of its remesh
//!   over K; with its report (tables, convergence curves, charts).
//! - [`study`](mod@study): a whole collection end to end (per-member stages with an on-disk
//!   `cache`, statistics, pictures, a report).
//! - `surface`: one surface remeshed over K through a map made for remeshing (the
//!   parametrization with the remesh-aware terms, then its remesh), [`remesh_surface`].
//! - `recovery`: the rotation-recovery check (a surface against its own parametrization
//!   turned by a known rotation).
//!
//! Alignment ground truth for pose families (oracle rotation, correspondence errors) is
//! [`crate::align::truth::ground_truth`].

pub(crate) mod ablation;
#[cfg(feature = "pictures")]
mod ablation_pictures;
/// Without the `pictures` feature an ablation's report has its tables only.
#[cfg(not(feature = "pictures"))]
mod ablation_pictures {
    use super::ablation::Ablation;
    use super::PipelineError;
    use crate::param::pareto::Labelled;
    use std::path::Path;

    /// Writes no picture: the `pictures` feature is off.
    pub(super) fn write_pictures(
        _: &Ablation,
        _: &Path,
        _: &[(String, String, Vec<Labelled>, Vec<usize>)],
    ) -> Result<Vec<String>, PipelineError> {
        Ok(Vec::new())
    }
}
mod ablation_report;
pub(crate) mod cache;
pub(crate) mod chain;
mod files;
pub(crate) mod recovery;
pub(crate) mod shapes;
pub mod study;
pub(crate) mod surface;

#[cfg_attr(not(feature = "cli"), allow(unused_imports))]
pub(crate) use ablation::load_inputs;
pub use ablation::{ablate, Ablation, AblationOptions, AblationRow, AblationStats, RemeshScore};
pub use chain::{chain, Chain, ChainMember, ChainOptions};
pub use recovery::{rotation_recovery, Recovery};
pub use shapes::{k_level, load_shapes, shapes_from_meshes, ShapeSet};
#[cfg_attr(not(feature = "cli"), allow(unused_imports))]
pub(crate) use shapes::{shapes_from_chain, why_not_over_k};
pub use study::{study, study_finish, study_members, Members, StudyOptions, StudySummary};
#[cfg_attr(not(feature = "cli"), allow(unused_imports))]
pub(crate) use surface::remesh_surface_with_progress;
pub use surface::{remesh_surface, SurfaceRemesh, SurfaceRemeshOptions, SurfaceRemeshReport};

use crate::align::AlignError;
use crate::io::IoError;
use crate::kendall::KendallError;
use crate::mesh::MeshError;
use crate::options::OptionError;
use crate::param::ParamError;
use crate::remesh::RemeshError;
use crate::sphere::SphereError;
pub use cache::{Cache, Key};
use thiserror::Error;

/// Errors of the pipeline: a stage's error, or one about a particular input (its index and
/// name, with the stage's error inside).
#[derive(Debug, Error)]
pub enum PipelineError {
    /// Reading or writing a file.
    #[error(transparent)]
    Io(#[from] IoError),
    /// A malformed mesh, or one that is not a closed genus-0 manifold.
    #[error(transparent)]
    Mesh(#[from] MeshError),
    /// The parametrization stage.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// The remeshing stage.
    #[error(transparent)]
    Remesh(#[from] RemeshError),
    /// The alignment stage.
    #[error(transparent)]
    Align(#[from] AlignError),
    /// The registration stage.
    #[error(transparent)]
    Register(#[from] crate::register::RegisterError),
    /// The shape-space stage.
    #[error(transparent)]
    Kendall(#[from] KendallError),
    /// The group statistics.
    #[error(transparent)]
    Stats(#[from] crate::stats::StatsError),
    /// The elastic metrics (a study's distances under `srnf` or `h2`).
    #[error(transparent)]
    Elastic(#[from] crate::elastic::ElasticError),
    /// The icosphere K.
    #[error(transparent)]
    Sphere(#[from] SphereError),
    /// A label map member's surface.
    #[error(transparent)]
    Volume(#[from] crate::volume::VolumeError),
    /// An option out of range.
    #[error(transparent)]
    Option(#[from] OptionError),
    #[cfg(feature = "pictures")]
    /// Drawing a chart.
    #[error(transparent)]
    Plot(#[from] crate::plot::PlotError),
    #[cfg(feature = "pictures")]
    /// Rendering a picture.
    #[error(transparent)]
    Render(#[from] crate::render::RenderError),
    /// Textures and images.
    #[error(transparent)]
    Texture(#[from] crate::texture::TextureError),
    /// Input `index` (named `name`) failed. The message is the stage's, prefixed with the name
    /// unless it already starts with it (a file's error names its path).
    #[error("{}", named(name, source))]
    Input {
        /// Position of the input (0-based).
        index: usize,
        /// Its name (file path or given name).
        name: String,
        /// What failed.
        source: Box<PipelineError>,
    },
    /// No inputs were given where at least `needed` are required.
    #[error("{needed} or more inputs are needed, {given} given")]
    TooFewInputs {
        /// Inputs given.
        given: usize,
        /// Inputs needed.
        needed: usize,
    },
    /// Shapes that must be in correspondence are not.
    #[error("{name}: {what}; shapes must be in correspondence (one connectivity, or .npy clouds of one size){}{remedy}", if remedy.is_empty() { "" } else { "; " })]
    NotInCorrespondence {
        /// Position of the offending input.
        index: usize,
        /// Its name.
        name: String,
        /// How it differs from the first input.
        what: String,
        /// What to do about it.
        remedy: &'static str,
    },
}

impl PipelineError {
    /// Whether an input is not a closed, outward-oriented genus-0 manifold (see
    /// [`MeshError::is_invalid_surface`]).
    #[cfg_attr(not(feature = "cli"), allow(dead_code))]
    pub(crate) fn is_invalid_surface(&self) -> bool {
        match self {
            PipelineError::Mesh(e) => e.is_invalid_surface(),
            PipelineError::Param(e) => e.is_invalid_surface(),
            PipelineError::Volume(e) => e.is_invalid_surface(),
            PipelineError::Input { source, .. } => source.is_invalid_surface(),
            _ => false,
        }
    }
}

impl PipelineError {
    /// Wraps `self` as the error of input `index` named `name`.
    pub(crate) fn for_input(self, index: usize, name: impl Into<String>) -> Self {
        PipelineError::Input {
            index,
            name: name.into(),
            source: Box::new(self),
        }
    }

    /// The innermost stage error (through [`PipelineError::Input`]).
    pub fn root(&self) -> &PipelineError {
        match self {
            PipelineError::Input { source, .. } => source.root(),
            e => e,
        }
    }
}

/// `message` as the error of `name`: `name: message`, or `message` alone when it already starts
/// with `name` (each fact said once).
fn named(name: &str, message: &impl std::fmt::Display) -> String {
    let m = message.to_string();
    match m.strip_prefix(name) {
        Some(rest) if rest.starts_with(':') => m,
        _ => format!("{name}: {m}"),
    }
}
