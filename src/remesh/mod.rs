//! Remeshing a parametrized surface over a common spherical triangulation K (an icosphere).
//!
//! Given a surface M (#V by 3 positions, #F faces) and its bijective spherical parametrization
//! (the same faces, positions on the unit sphere, as written by `sphereshape param`), every
//! vertex v of K is located in the spherical triangle of the parametrization that contains it
//! ([`locate::SphereLocator`]); its barycentric coordinates, taken by central projection onto
//! that triangle's chord plane, interpolate the surface position φ(v) and the surface normal
//! N(v). Every surface remeshed over the same K is then an ordered point cloud (#K by 3) in
//! correspondence through the sphere: the input of alignment and Kendall shape analysis.
//!
//! Quality: `distance::compare_surfaces` (two-sided sampled Hausdorff and RMS distance to the
//! input) and `quality::triangle_quality` (min-angle histogram, aspect ratios).

pub(crate) mod distance;
pub(crate) mod locate;
pub(crate) mod quality;

use crate::mesh::geometry::{add, bbox_diagonal, normalize, scale, triangle_cross, vertex_normals};
use crate::mesh::{Mesh, MeshError};
pub use locate::{LocateCounters, Location, SphereLocator};
pub use quality::TriangleQuality;
use serde::Serialize;
use std::time::Instant;
use thiserror::Error;

/// Errors of the remeshing stage, each naming the offending element.
#[derive(Debug, Error)]
pub enum RemeshError {
    /// A mesh given to the stage is malformed or not a closed oriented manifold.
    #[error(transparent)]
    Mesh(#[from] MeshError),
    /// A parametrization point is not on the unit sphere.
    #[error("sphere vertex {vertex} has radius {radius}, not 1: this is not a spherical parametrization")]
    NotOnSphere {
        /// Offending vertex.
        vertex: usize,
        /// Its distance to the origin.
        radius: f64,
    },
    /// A spherical triangle of the parametrization is flipped or degenerate (exact predicate).
    #[error("spherical triangle {face} of the parametrization is flipped or degenerate: the map is not bijective")]
    Flipped {
        /// Offending face.
        face: usize,
    },
    /// The spherical triangles do not cover the sphere exactly once.
    #[error("the parametrization covers the sphere {degree} times, not once")]
    CoverDegree {
        /// Σ signed spherical areas / 4π.
        degree: f64,
    },
    /// Surface and parametrization disagree in size.
    #[error("the surface has {surface} {what} but the parametrization has {sphere}")]
    CountMismatch {
        /// "vertices" or "faces".
        what: &'static str,
        /// Count in the surface.
        surface: usize,
        /// Count in the parametrization.
        sphere: usize,
    },
    /// Surface and parametrization have different faces.
    #[error("face {face} differs between the surface {surface:?} and the parametrization {sphere:?}: the sphere must keep the surface's vertex order and faces")]
    FaceMismatch {
        /// Offending face.
        face: usize,
        /// The face in the surface.
        surface: [u32; 3],
        /// The face in the parametrization.
        sphere: [u32; 3],
    },
    /// A K vertex is not a usable direction (zero or non-finite).
    #[error("K vertex {vertex} is not a nonzero finite direction")]
    BadQuery {
        /// Offending K vertex.
        vertex: usize,
    },
}

crate::named_enum! {
    /// Which surface normal is carried over to K.
    pub enum NormalSource: "normal_source", default Vertex {
        /// Default. Area-weighted vertex normals of the input (Σ of incident face cross
        /// products, normalized), interpolated with the barycentric coordinates of φ(v) and
        /// renormalized: a continuous field over the sphere, so small rotations change it
        /// smoothly (what the alignment's descent needs).
        Vertex = "vertex",
        /// The unit normal of the input face that contains φ(v): piecewise constant, exact on
        /// flat parts, discontinuous across edges (a point on an edge takes the face it was
        /// located in).
        Face = "face",
    }
}

/// A surface remeshed over K.
#[derive(Debug, Clone)]
pub struct Remesh {
    /// φ(v) for every vertex v of K, with K's faces (#K by 3 positions).
    pub mesh: Mesh,
    /// Unit outward surface normal at φ(v) (#K by 3), from the chosen [`NormalSource`].
    pub normals: Vec<[f64; 3]>,
    /// Containing face and barycentric coordinates of every K vertex.
    pub locations: Vec<Location>,
    /// Walk statistics of the point location.
    pub counters: LocateCounters,
    /// Seconds to build the locator (checks, adjacency, cube-map seeds).
    pub index_time_s: f64,
    /// Seconds to locate all K vertices and interpolate positions and normals.
    pub locate_time_s: f64,
}

/// Checks that `sphere` is a parametrization of `surface`: same vertex count, same faces.
pub(crate) fn check_pair(surface: &Mesh, sphere: &Mesh) -> Result<(), RemeshError> {
    use crate::mesh::ConnectivityDiff as D;
    match surface.connectivity_diff(sphere) {
        None => Ok(()),
        Some(D::VertexCount(a, b)) => Err(RemeshError::CountMismatch {
            what: "vertices",
            surface: a,
            sphere: b,
        }),
        Some(D::FaceCount(a, b)) => Err(RemeshError::CountMismatch {
            what: "faces",
            surface: a,
            sphere: b,
        }),
        Some(D::Face(face, a, b)) => Err(RemeshError::FaceMismatch {
            face,
            surface: a,
            sphere: b,
        }),
    }
}

/// Σ λ_i values[corner i] for a location in a mesh with `faces`.
#[inline]
pub fn interpolate(loc: &Location, faces: &[[u32; 3]], values: &[[f64; 3]]) -> [f64; 3] {
    let t = faces[loc.face as usize];
    let mut out = [0.0; 3];
    for k in 0..3 {
        out = add(out, scale(values[t[k] as usize], loc.bary[k]));
    }
    out
}

/// A surface with its parametrization's locator and normals, ready to be sampled anywhere on
/// the sphere (by [`remesh`], and repeatedly by the alignment stage).
#[derive(Debug, Clone)]
pub struct ParametrizedSurface {
    /// The surface (#V by 3).
    pub surface: Mesh,
    /// Point locator over the parametrization.
    pub locator: SphereLocator,
    /// Area-weighted unit vertex normals of the surface (#V by 3).
    pub vertex_normals: Vec<[f64; 3]>,
    /// Seconds to check the pair and build the locator.
    pub index_time_s: f64,
}

impl ParametrizedSurface {
    /// Checks that `sphere` is a parametrization of `surface` (same vertex count and faces, see
    /// `check_pair`) and builds the locator (see [`SphereLocator::new`] for its checks: unit
    /// points, every spherical triangle positive by the exact predicate, cover degree 1).
    pub fn new(surface: Mesh, sphere: &Mesh) -> Result<Self, RemeshError> {
        let t0 = Instant::now();
        check_pair(&surface, sphere)?;
        let locator = SphereLocator::new(sphere)?;
        let vertex_normals = vertex_normals(&surface);
        Ok(ParametrizedSurface {
            surface,
            locator,
            vertex_normals,
            index_time_s: t0.elapsed().as_secs_f64(),
        })
    }

    /// The surface with its sphere points (#V by 3, the surface's vertex order), e.g. the
    /// [`Parametrization::sphere`](crate::param::Parametrization::sphere) of
    /// [`crate::param::parametrize`]. Checked as [`ParametrizedSurface::new`].
    pub fn from_points(surface: Mesh, sphere: Vec<[f64; 3]>) -> Result<Self, RemeshError> {
        if sphere.len() != surface.num_vertices() {
            return Err(RemeshError::CountMismatch {
                what: "vertices",
                surface: surface.num_vertices(),
                sphere: sphere.len(),
            });
        }
        let sphere_mesh = surface.with_positions(sphere)?;
        Self::new(surface, &sphere_mesh)
    }

    /// The surface with its [`Parametrization`](crate::param::Parametrization).
    pub(crate) fn from_parametrization(
        surface: Mesh,
        parametrization: &crate::param::Parametrization,
    ) -> Result<Self, RemeshError> {
        Self::from_points(surface, parametrization.sphere.clone())
    }

    /// The sphere points of the parametrization (#V by 3).
    pub(crate) fn sphere_points(&self) -> &[[f64; 3]] {
        self.locator.points()
    }

    /// Surface position at a location.
    #[inline]
    pub(crate) fn position(&self, loc: &Location) -> [f64; 3] {
        interpolate(loc, self.surface.faces(), self.surface.positions())
    }

    /// Unit surface normal at a location, from `source`.
    #[inline]
    pub(crate) fn normal(&self, loc: &Location, source: NormalSource) -> [f64; 3] {
        let n = match source {
            NormalSource::Vertex => interpolate(loc, self.surface.faces(), &self.vertex_normals),
            NormalSource::Face => {
                let p = self.surface.positions();
                let t = self.surface.faces()[loc.face as usize];
                triangle_cross(p[t[0] as usize], p[t[1] as usize], p[t[2] as usize])
            }
        };
        // Interpolated unit normals only cancel for a fold of the surface onto itself within
        // one triangle's corners; the face normal is nonzero for a non-degenerate face.
        normalize(n).unwrap_or([0.0; 3])
    }
}

/// Remeshes a parametrized surface over K (`k`: unit-sphere vertices and faces, e.g.
/// [`crate::sphere::icosphere()`]`(level)`): for every vertex v of K, φ(v) and the unit surface
/// normal at φ(v) from `normals` (#K by 3 each), with K's faces. The locator's build time is
/// [`ParametrizedSurface::index_time_s`], reported again in [`Remesh::index_time_s`].
///
/// Cost: per K vertex a walk of a few faces (the locator was built once); in parallel.
pub fn remesh(
    ps: &ParametrizedSurface,
    k: &Mesh,
    normals: NormalSource,
) -> Result<Remesh, RemeshError> {
    use rayon::prelude::*;
    for (i, q) in k.positions().iter().enumerate() {
        if q[0] == 0.0 && q[1] == 0.0 && q[2] == 0.0 {
            return Err(RemeshError::BadQuery { vertex: i });
        }
    }
    let t1 = Instant::now();
    let (locations, counters) = ps.locator.locate_all(k.positions());
    let (positions, normals): (Vec<[f64; 3]>, Vec<[f64; 3]>) = locations
        .par_iter()
        .map(|l| (ps.position(l), ps.normal(l, normals)))
        .unzip();
    let locate_time_s = t1.elapsed().as_secs_f64();
    let mesh = Mesh::new(positions, k.faces().to_vec())?;
    Ok(Remesh {
        mesh,
        normals,
        locations,
        counters,
        index_time_s: ps.index_time_s,
        locate_time_s,
    })
}

/// Quality of a remesh against its input surface.
#[derive(Debug, Clone, Serialize)]
pub struct QualityReport {
    /// Two-sided sampled Hausdorff distance / input bounding-box diagonal.
    pub hausdorff_rel: f64,
    /// Pooled RMS sample distance / input bounding-box diagonal.
    pub rms_rel: f64,
    /// Input bounding-box diagonal (absolute units).
    pub bbox_diagonal: f64,
    /// Absolute distances per direction (remesh → input and input → remesh).
    pub distances: distance::SurfaceComparison,
    /// Triangle quality of the input.
    pub input_quality: quality::TriangleQuality,
    /// Triangle quality of the remesh.
    pub remesh_quality: quality::TriangleQuality,
}

/// A remesh whose share of triangles with a min angle below 5° reaches this percentage gets a
/// warning ([`QualityReport::warnings`]): above what the hard thin shapes reach with the
/// remesh-aware map (docs/results.md, "Measurements behind the defaults").
pub(crate) const SLIVER_WARN_PERCENT: f64 = 20.0;

/// A remesh whose Hausdorff distance to the input reaches this fraction of the input's
/// bounding-box diagonal gets a warning: above what all but the thinnest shared meshes reach at
/// level 5 (docs/results.md, "Measurements behind the defaults").
pub(crate) const HAUSDORFF_WARN_REL: f64 = 0.02;

impl QualityReport {
    /// Percent of remesh triangles with a min angle below 5°
    /// ([`quality::TriangleQuality::below_5deg_percent`] of the remesh).
    pub(crate) fn remesh_below_5deg_percent(&self) -> f64 {
        self.remesh_quality.below_5deg_percent
    }

    /// Warnings for a person when the remesh is poor: many slivers
    /// (`SLIVER_WARN_PERCENT`) or a large distance to the input (`HAUSDORFF_WARN_REL`),
    /// each with what helps. Empty for a good remesh.
    pub(crate) fn warnings(&self) -> Vec<String> {
        let mut out = Vec::new();
        let slivers = self.remesh_below_5deg_percent();
        if slivers >= SLIVER_WARN_PERCENT {
            out.push(format!(
                "{slivers:.1} % of the remesh triangles have a min angle below 5° (worst aspect \
                 ratio {:.3e}): the parametrization is strongly anisotropic on thin parts. {}",
                self.remesh_quality.worst_aspect_ratio,
                crate::advice::REMESH_SLIVERS.text
            ));
        }
        if self.hausdorff_rel >= HAUSDORFF_WARN_REL {
            out.push(format!(
                "the remesh is {:.2} % of the bounding-box diagonal away from the input \
                 (Hausdorff): thin parts get too few points of K. {}",
                100.0 * self.hausdorff_rel,
                crate::advice::REMESH_HAUSDORFF.text
            ));
        }
        out
    }
}

/// The statistics of a remesh as one serializable record (the stats JSON of the command line,
/// the stats dict of the Python module; same keys).
#[derive(Debug, Clone, Serialize)]
pub struct RemeshReport {
    /// K level.
    pub level: u32,
    /// K's vertices.
    pub k_vertices: usize,
    /// K's faces.
    pub k_faces: usize,
    /// Normals carried to K.
    pub normal_source: NormalSource,
    /// Locator construction + location + interpolation, seconds (no file I/O).
    pub time_s: f64,
    /// Locator construction, seconds.
    pub index_time_s: f64,
    /// Location + interpolation, seconds.
    pub locate_time_s: f64,
    /// Walk statistics.
    pub locate: LocateCounters,
    /// Mean faces visited per query.
    pub mean_walk: f64,
    /// Hausdorff distance / bounding-box diagonal (with the quality report).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub hausdorff_rel: Option<f64>,
    /// RMS distance / bounding-box diagonal (with the quality report).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rms_rel: Option<f64>,
    /// Percent of remesh triangles with a min angle below 5° (with the quality report).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub below_5deg_percent: Option<f64>,
    /// Percent of remesh triangles with a min angle below 10° (with the quality report).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub below_10deg_percent: Option<f64>,
    /// The quality report.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub quality: Option<QualityReport>,
    /// Seconds to compute the quality report.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub quality_time_s: Option<f64>,
    /// Warnings about a poor remesh (`QualityReport::warnings`).
    pub warnings: Vec<String>,
}

impl Remesh {
    /// The statistics of this remesh over K of `level` of the surface `input`, with the quality
    /// report (distances and triangle quality; seconds on 100k triangles) when `quality`.
    pub fn report(
        &self,
        input: &Mesh,
        level: u32,
        normal_source: NormalSource,
        quality: bool,
    ) -> RemeshReport {
        let (q, quality_time_s) = if quality {
            let t = Instant::now();
            let q = quality_report(input, &self.mesh);
            (Some(q), Some(t.elapsed().as_secs_f64()))
        } else {
            (None, None)
        };
        RemeshReport {
            level,
            k_vertices: self.mesh.num_vertices(),
            k_faces: self.mesh.num_faces(),
            normal_source,
            time_s: self.index_time_s + self.locate_time_s,
            index_time_s: self.index_time_s,
            locate_time_s: self.locate_time_s,
            locate: self.counters,
            mean_walk: self.counters.steps as f64 / self.counters.queries.max(1) as f64,
            hausdorff_rel: q.as_ref().map(|q| q.hausdorff_rel),
            rms_rel: q.as_ref().map(|q| q.rms_rel),
            below_5deg_percent: q.as_ref().map(|q| q.remesh_below_5deg_percent()),
            below_10deg_percent: q.as_ref().map(|q| q.remesh_quality.below_10deg_percent),
            warnings: q.as_ref().map_or_else(Vec::new, |q| q.warnings()),
            quality: q,
            quality_time_s,
        }
    }
}

/// The files of a remesh.
#[derive(Debug, Clone, Default, Serialize)]
pub struct RemeshFiles {
    /// The surface's file.
    pub input: Option<String>,
    /// The file of its parametrization.
    pub sphere: Option<String>,
}

/// The statistics of a remesh as the command line writes them and the Python module returns
/// them ([`crate::report::Stats::new`] of a [`RemeshReport`]).
pub type RemeshStats = crate::report::Stats<RemeshFiles, RemeshReport>;

/// Distances (`distance::compare_surfaces`, remesh as A, input as B) and triangle quality.
pub fn quality_report(input: &Mesh, remesh: &Mesh) -> QualityReport {
    let diag = bbox_diagonal(input);
    let d = distance::compare_surfaces(remesh, input);
    QualityReport {
        hausdorff_rel: d.hausdorff / diag,
        rms_rel: d.rms / diag,
        bbox_diagonal: diag,
        distances: d,
        input_quality: quality::triangle_quality(input),
        remesh_quality: quality::triangle_quality(remesh),
    }
}
