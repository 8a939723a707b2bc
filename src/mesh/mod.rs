//! The one mesh type of the crate and its validating constructor.
//!
//! A [`Mesh`] is an indexed triangle set: `positions` (#V by 3, f64) and `faces` (#F by 3, u32,
//! counter-clockwise seen from outside). [`Mesh::new`] only accepts well-formed data (finite
//! coordinates, indices in range, at least one face); topological requirements (closed, manifold,
//! genus 0, ...) are checked separately by [`check::check`] so that a bad surface can still be
//! loaded and diagnosed. Adjacency is derived ([`connectivity::Connectivity`]), never stored here.

pub(crate) mod adjacency;
pub mod check;
pub(crate) mod colouring;
pub(crate) mod connectivity;
pub mod geometry;
pub(crate) mod moments;
pub mod pose;

pub use connectivity::{Collapse, Connectivity};
use thiserror::Error;

/// Errors of the mesh core: malformed data handed to [`Mesh::new`], or a surface that is not a
/// closed, connected, consistently oriented genus-0 2-manifold where one is required.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum MeshError {
    /// The mesh has no vertex or no face.
    #[error("mesh is empty: {vertices} vertices, {faces} faces")]
    Empty {
        /// Number of vertices given.
        vertices: usize,
        /// Number of faces given.
        faces: usize,
    },
    /// A coordinate is NaN or infinite.
    #[error("vertex {vertex} has a non-finite coordinate {value}")]
    NonFinite {
        /// Offending vertex index (0-based).
        vertex: usize,
        /// The offending value.
        value: f64,
    },
    /// A face refers to a vertex that does not exist.
    #[error("face {face} refers to vertex {index}, but the mesh has only {vertices} vertices")]
    IndexOutOfRange {
        /// Offending face index (0-based).
        face: usize,
        /// The out-of-range vertex index.
        index: u64,
        /// Number of vertices.
        vertices: usize,
    },
    /// A new position array does not have one row per vertex.
    #[error("expected {expected} positions (one per vertex), got {got}")]
    CountMismatch {
        /// Number of vertices of the mesh.
        expected: usize,
        /// Number of positions given.
        got: usize,
    },
    /// More vertices or faces than a `u32` index can address.
    #[error("mesh too large for u32 indices: {0} elements")]
    TooLarge(usize),
    /// The collapse of `removed` into `survivor` is not allowed: they are not joined by an edge
    /// with two faces, the link condition fails, or the mesh is already a tetrahedron.
    #[error("cannot collapse vertex {removed} into {survivor}: {reason}")]
    InvalidCollapse {
        /// Vertex that would be removed.
        removed: u32,
        /// Vertex that would survive.
        survivor: u32,
        /// Which condition failed.
        reason: &'static str,
    },
    /// The connectivity structure is inconsistent (found by [`connectivity::Connectivity::validate`]).
    #[error("inconsistent connectivity at {element} {index}: {message}")]
    Inconsistent {
        /// "vertex", "face" or "edge".
        element: &'static str,
        /// Offending element index (for an edge, its first vertex).
        index: u32,
        /// What is wrong.
        message: String,
    },
    /// The surface failed the genus-0 closed-manifold requirements; the text lists every problem.
    #[error("not a closed genus-0 surface: {0}")]
    NotSphere(String),
}

impl MeshError {
    /// Whether the error says that a mesh read fine but is not a closed, connected,
    /// consistently oriented genus-0 2-manifold (exit code 1 of the command line), rather
    /// than malformed data.
    #[cfg_attr(not(feature = "cli"), allow(dead_code))]
    pub(crate) fn is_invalid_surface(&self) -> bool {
        matches!(self, MeshError::NotSphere(_))
    }
}

/// The first difference between the connectivity of two meshes (see
/// [`Mesh::connectivity_diff`]): what the stages that pair a surface with its parametrization,
/// or two poses of one family, report with their own error types.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ConnectivityDiff {
    /// Different vertex counts (self, other).
    VertexCount(usize, usize),
    /// Different face counts (self, other).
    FaceCount(usize, usize),
    /// Face `face` differs: (index, self's face, other's face).
    Face(usize, [u32; 3], [u32; 3]),
}

impl std::fmt::Display for ConnectivityDiff {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ConnectivityDiff::VertexCount(a, b) => write!(f, "{a} vertices against {b}"),
            ConnectivityDiff::FaceCount(a, b) => write!(f, "{a} faces against {b}"),
            ConnectivityDiff::Face(i, a, b) => write!(f, "face {i} is {a:?} against {b:?}"),
        }
    }
}

/// Indexed triangle mesh: `positions` is #V by 3 (f64), `faces` is #F by 3 (u32, 0-based,
/// counter-clockwise seen from outside).
///
/// Built only through [`Mesh::new`], so every instance has finite coordinates and in-range
/// indices. Fields are read through accessors to keep that invariant.
#[derive(Debug, Clone, PartialEq)]
pub struct Mesh {
    positions: Vec<[f64; 3]>,
    faces: Vec<[u32; 3]>,
}

impl Mesh {
    /// Validating constructor: rejects empty meshes, NaN/inf coordinates and out-of-range indices,
    /// each with the offending index. Topology is not checked here (see [`check::check`]).
    pub fn new(positions: Vec<[f64; 3]>, faces: Vec<[u32; 3]>) -> Result<Self, MeshError> {
        if positions.is_empty() || faces.is_empty() {
            return Err(MeshError::Empty {
                vertices: positions.len(),
                faces: faces.len(),
            });
        }
        if positions.len() > u32::MAX as usize {
            return Err(MeshError::TooLarge(positions.len()));
        }
        if faces.len() > u32::MAX as usize {
            return Err(MeshError::TooLarge(faces.len()));
        }
        for (i, p) in positions.iter().enumerate() {
            for &c in p {
                if !c.is_finite() {
                    return Err(MeshError::NonFinite {
                        vertex: i,
                        value: c,
                    });
                }
            }
        }
        let nv = positions.len();
        for (i, f) in faces.iter().enumerate() {
            for &k in f {
                if k as usize >= nv {
                    return Err(MeshError::IndexOutOfRange {
                        face: i,
                        index: k as u64,
                        vertices: nv,
                    });
                }
            }
        }
        Ok(Mesh { positions, faces })
    }

    /// `None` when `other` has the same vertex count and the same faces in the same order (its
    /// vertices correspond one to one), else the first difference.
    pub fn connectivity_diff(&self, other: &Mesh) -> Option<ConnectivityDiff> {
        if self.num_vertices() != other.num_vertices() {
            return Some(ConnectivityDiff::VertexCount(
                self.num_vertices(),
                other.num_vertices(),
            ));
        }
        if self.num_faces() != other.num_faces() {
            return Some(ConnectivityDiff::FaceCount(
                self.num_faces(),
                other.num_faces(),
            ));
        }
        self.faces
            .iter()
            .zip(&other.faces)
            .position(|(a, b)| a != b)
            .map(|f| ConnectivityDiff::Face(f, self.faces[f], other.faces[f]))
    }

    /// Vertex positions, #V by 3.
    pub fn positions(&self) -> &[[f64; 3]] {
        &self.positions
    }

    /// Faces, #F by 3, 0-based vertex indices.
    pub fn faces(&self) -> &[[u32; 3]] {
        &self.faces
    }

    /// Number of vertices #V.
    pub fn num_vertices(&self) -> usize {
        self.positions.len()
    }

    /// Number of faces #F.
    pub fn num_faces(&self) -> usize {
        self.faces.len()
    }

    /// Consumes the mesh, returning `(positions, faces)`.
    pub fn into_parts(self) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
        (self.positions, self.faces)
    }

    /// Same faces, new positions (#V by 3, same count); validated like [`Mesh::new`].
    pub fn with_positions(&self, positions: Vec<[f64; 3]>) -> Result<Self, MeshError> {
        if positions.len() != self.positions.len() {
            return Err(MeshError::CountMismatch {
                expected: self.positions.len(),
                got: positions.len(),
            });
        }
        Mesh::new(positions, self.faces.clone())
    }

    /// Checks that this is a closed, connected, consistently oriented, vertex- and edge-manifold
    /// surface of genus 0 without degenerate or duplicate faces: the input every later stage
    /// requires. The error lists every problem found by [`check::check`].
    pub fn require_genus_zero(&self) -> Result<check::CheckReport, MeshError> {
        let report = check::check(self);
        if report.is_valid_sphere() {
            Ok(report)
        } else {
            Err(MeshError::NotSphere(report.problems.join("; ")))
        }
    }
}
