//! Elastic shape metrics beside Kendall's: square-root normal fields (SRNF) and the
//! second-order Sobolev (H²) elastic metrics, for shapes in correspondence on one triangulation
//! (`#V by 3` positions on shared `#F by 3` faces: the icosphere K after remeshing, or meshes
//! sharing their connectivity). The formulas are in docs/elastic.md.
//!
//! * `srnf`: the field `q = n/√|n|` over the faces (Jermyn, Kurtek, Klassen &
//!   Srivastava, ECCV 2012), its distance up to rotation and the pairwise matrix through
//!   Kendall's blocked kernel.
//! * `coefficients`: the six coefficients `(a0, a1, b1, c1, d1, a2)` and the
//!   named presets.
//! * `h2`: the metric `G_q(h, h)`, the discrete path energy and its exact gradient (Su,
//!   Bauer, Preston, Laga & Klassen, JMIV 2020; Hartman, Sukurdeep, Klassen, Charon & Bauer,
//!   IJCV 2023).
//! * `precondition`: the space-time preconditioner of path straightening.
//! * [`geodesic`](mod@geodesic): H² geodesics and distances by path straightening.
//! * `multilevel`: coarse to fine over the levels of K for shapes remeshed
//!   over it.
//! * `mean`: the inductive H² mean of a family.
//! * `reparam`: the SRNF distance modulo reparametrization, B's sphere map
//!   composed with a flip-free warp of the sphere found coarse to fine.
//! * `metric`: the choice of metric (`kendall`, `srnf`, `h2`) that the distance,
//!   geodesic, mean and study front ends take, and the distance matrix under each.
//! * `report`: the geodesic's and the mean's records as the command line and
//!   Python emit them ([`h2_geodesic_stats`], [`h2_mean_stats`]).
//!
//! The options ([`GeodesicOptions`], [`MeanOptions`], [`Coefficients`]) deserialize from JSON
//! objects of any subset of their fields (the others at their defaults, unknown names an error)
//! and are checked by their `validate`.
//!
//! Bad input (sizes that differ, a face index out of range, NaN coordinates, a face of zero
//! area) is an [`ElasticError`] naming the shape and the face or vertex; nothing panics.

pub(crate) mod coefficients;
pub mod geodesic;
pub(crate) mod h2;
pub(crate) mod mean;
pub(crate) mod metric;
pub(crate) mod multilevel;
pub(crate) mod precondition;
pub(crate) mod reparam;
mod report;
pub(crate) mod srnf;

pub use coefficients::{Coefficients, Preset};
pub use geodesic::{h2_geodesic, GeodesicOptions, H2Geodesic, Stage, StopReason};
pub use h2::{h2_norm2, path_energy};
pub use mean::{h2_mean, H2Mean, MeanOptions};
pub(crate) use metric::distance_matrix_with_progress;
pub use metric::{distance_matrix, Metric};
pub use reparam::{
    srnf_reparametrize, srnf_reparametrize_surface, srnf_step_objective, ReparamOptions,
    ReparamStep, Reparametrization,
};
pub use report::{
    h2_geodesic_stats, h2_mean_stats, GeodesicFiles, GeodesicReport, GeodesicStats, H2MeanReport,
    H2MeanStats, KendallLength, Strip,
};
pub use srnf::{srnf_distance, srnf_distance_matrix, srnf_field, SrnfDistance};

use crate::mesh::geometry::{cross, dot, sub};
use thiserror::Error;

/// Errors of the elastic metrics. `shape` is the position of the offending shape in the input
/// (0 and 1 for a pair).
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ElasticError {
    /// No shape given where at least one is needed.
    #[error("no shapes given")]
    NoShapes,
    /// Shapes of different vertex counts.
    #[error("shape {shape} has {got} vertices, expected {expected}")]
    SizeMismatch {
        /// The offending shape.
        shape: usize,
        /// The first shape's vertex count.
        expected: usize,
        /// The offending count.
        got: usize,
    },
    /// A coordinate is NaN or infinite.
    #[error("shape {shape}, vertex {vertex} has a non-finite coordinate")]
    NonFinite {
        /// The offending shape.
        shape: usize,
        /// The offending vertex.
        vertex: usize,
    },
    /// A face names a vertex that does not exist.
    #[error("face {face} names vertex {vertex}, but the shapes have {vertices} vertices")]
    FaceIndex {
        /// The offending face.
        face: usize,
        /// The vertex it names.
        vertex: usize,
        /// Vertices of the shapes.
        vertices: usize,
    },
    /// No faces.
    #[error("no faces given: the elastic metrics need the shapes' triangulation")]
    NoFaces,
    /// A face of a shape has zero area, where the metric is undefined.
    #[error("shape {shape}, face {face} has zero area: the elastic metric is undefined there")]
    ZeroArea {
        /// The offending shape.
        shape: usize,
        /// The offending face.
        face: usize,
    },
    /// A vertex belongs to no face of positive area.
    #[error("shape {shape}, vertex {vertex} has no area around it")]
    Degenerate {
        /// The offending shape.
        shape: usize,
        /// The offending vertex.
        vertex: usize,
    },
    /// The preconditioner's sparse Cholesky factorization failed.
    #[error("the sparse factorization of the {vertices}-vertex preconditioner failed")]
    Factorization {
        /// Vertices of the system.
        vertices: usize,
    },
    /// A face collapsed on the initial path (the straight line between the aligned endpoints
    /// passes through a shape with a face of no area).
    #[error("a face collapses on the straight path between the aligned shapes, where the metric is undefined; more shapes on the path or the other rotation group may avoid it")]
    Collapsed {
        /// The frame, when known.
        frame: Option<usize>,
    },
    /// The reparametrization needs shapes over the icosphere K (10·4^L + 2 points, K's faces).
    #[error("the shapes have {vertices} points but the reparametrization needs shapes remeshed over the icosphere K (10·4^L + 2 points with K's faces)")]
    NotOverK {
        /// Points of the shapes.
        vertices: usize,
    },
    /// B's surface and sphere map are not a bijective parametrization.
    #[error("the surface's sphere map is not a bijective parametrization: {0}")]
    Sphere(String),
    /// An option is out of its range.
    #[error(transparent)]
    Option(#[from] crate::options::OptionError),
    /// The orthogonal Procrustes fit failed.
    #[error(transparent)]
    Procrustes(#[from] crate::procrustes::ProcrustesError),
    /// An error of the Kendall kernel shared by the SRNF matrix.
    #[error(transparent)]
    Kendall(#[from] crate::kendall::KendallError),
}

/// Checks one shape against the faces: finite coordinates, indices in range, every face of
/// positive area.
pub fn check_shape(q: &[[f64; 3]], faces: &[[u32; 3]], shape: usize) -> Result<(), ElasticError> {
    if faces.is_empty() {
        return Err(ElasticError::NoFaces);
    }
    if let Some(v) = q.iter().position(|p| !p.iter().all(|x| x.is_finite())) {
        return Err(ElasticError::NonFinite { shape, vertex: v });
    }
    for (fi, f) in faces.iter().enumerate() {
        for &v in f {
            if v as usize >= q.len() {
                return Err(ElasticError::FaceIndex {
                    face: fi,
                    vertex: v as usize,
                    vertices: q.len(),
                });
            }
        }
        let [i, j, k] = f.map(|v| v as usize);
        let c = cross(sub(q[j], q[i]), sub(q[k], q[i]));
        let n2 = dot(c, c);
        if n2.is_nan() || n2 <= 0.0 {
            return Err(ElasticError::ZeroArea { shape, face: fi });
        }
    }
    Ok(())
}

/// Checks shapes that share `faces`: at least one, each of the first one's vertex count
/// (`SizeMismatch` names the first that is not) and each valid as [`check_shape`] (the error
/// names its index in `shapes`).
pub(crate) fn check_shapes<S: AsRef<[[f64; 3]]>>(
    shapes: &[S],
    faces: &[[u32; 3]],
) -> Result<(), ElasticError> {
    let n = shapes.first().ok_or(ElasticError::NoShapes)?.as_ref().len();
    for (i, s) in shapes.iter().enumerate() {
        let s = s.as_ref();
        if s.len() != n {
            return Err(ElasticError::SizeMismatch {
                shape: i,
                expected: n,
                got: s.len(),
            });
        }
        check_shape(s, faces, i)?;
    }
    Ok(())
}

/// Checks a path of `T` shapes stored one after the other (`T·#V` positions).
pub fn check_path(path: &[[f64; 3]], n: usize, faces: &[[u32; 3]]) -> Result<(), ElasticError> {
    if n == 0 || !path.len().is_multiple_of(n) || path.len() < 2 * n {
        return Err(ElasticError::SizeMismatch {
            shape: 0,
            expected: n,
            got: path.len(),
        });
    }
    for (i, q) in path.chunks(n).enumerate() {
        check_shape(q, faces, i)?;
    }
    Ok(())
}
