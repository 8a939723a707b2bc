//! Per-corner texture coordinates without wrap-around: seam splitting and pole handling.
//!
//! Each corner starts from the equirectangular (u, v) of its sphere point
//! ([`sphere_to_uv`]). Per triangle:
//! - **seam**: the u of the corners (ignoring pole corners) are unwrapped onto the shortest arc
//!   of the u circle that covers them (the complement of the largest cyclic gap), shifting some
//!   by ±1; of the two equivalent placements the one that changes fewer corners is kept. A
//!   triangle straddling the antimeridian thus gets e.g. u = 0.98, 0.99, 1.01.
//! - **pole vertex** (a corner with √(x² + y²) ≤ [`POLE_EPS`], where u is meaningless): it
//!   takes the mean of the other corners' unwrapped u, so the triangle maps to the wedge between
//!   their meridians, which is what it covers on the sphere.
//! - **pole inside** (the north or south pole lies inside or on an edge of a triangle without a
//!   pole vertex; tested exactly with the orientation of the pole against the three edges): the
//!   corners' longitudes cover more than half the circle, and no triangle of the UV plane is the
//!   true image (which touches the whole top or bottom row). Such a triangle is *collapsed*: all
//!   corners get the circular mean u of its corners and keep their v, so it samples one meridian
//!   from its lowest to its highest latitude — an unavoidable smear of one triangle, counted in
//!   [`SeamStats::pole_interior_triangles`]. Any other triangle whose u-extent would still be
//!   ≥ ½ (only possible for triangles spanning more than a quarter of the sphere) is collapsed
//!   the same way ([`SeamStats::collapsed_triangles`] counts both).
//!
//! Result: every triangle has u-extent < ½. Corners of one vertex that end up with identical
//! (u, v) share one UV vertex, so only seam and pole vertices are split. Output u may lie
//! slightly outside [0, 1] (up to [−½, 3/2]); textures repeat in u.

use std::collections::HashMap;

use serde::Serialize;

use super::uv::sphere_to_uv;
use super::{TextureError, UNIT_TOLERANCE};
use crate::mesh::geometry::norm;
use crate::mesh::Mesh;
use crate::sphere::spherical::orientation;

/// A sphere point with √(x² + y²) at most this is a pole vertex (its longitude is noise).
pub const POLE_EPS: f64 = 1e-9;

/// A mesh with per-corner texture coordinates (OBJ `f v/vt`): `uvs` is #T by 2 (u, v), and
/// `uv_faces` (#F by 3) gives for each corner of each face its index into `uvs`.
///
/// Built through `TexturedMesh::new`, which checks the UV data against the mesh.
#[derive(Debug, Clone, PartialEq)]
pub struct TexturedMesh {
    mesh: Mesh,
    uvs: Vec<[f64; 2]>,
    uv_faces: Vec<[u32; 3]>,
}

impl TexturedMesh {
    /// Validating constructor: one UV face per mesh face, UV indices in range, finite UVs.
    pub(crate) fn new(
        mesh: Mesh,
        uvs: Vec<[f64; 2]>,
        uv_faces: Vec<[u32; 3]>,
    ) -> Result<Self, TextureError> {
        if uv_faces.len() != mesh.num_faces() {
            return Err(TextureError::InvalidUv(format!(
                "{} UV faces for {} faces",
                uv_faces.len(),
                mesh.num_faces()
            )));
        }
        if let Some(i) = uvs
            .iter()
            .position(|t| !t[0].is_finite() || !t[1].is_finite())
        {
            return Err(TextureError::InvalidUv(format!(
                "UV vertex {i} is not finite: {:?}",
                uvs[i]
            )));
        }
        for (f, t) in uv_faces.iter().enumerate() {
            if let Some(&k) = t.iter().find(|&&k| k as usize >= uvs.len()) {
                return Err(TextureError::InvalidUv(format!(
                    "face {f} refers to UV vertex {k}, but there are {}",
                    uvs.len()
                )));
            }
        }
        Ok(TexturedMesh {
            mesh,
            uvs,
            uv_faces,
        })
    }

    /// The mesh (positions and faces).
    pub fn mesh(&self) -> &Mesh {
        &self.mesh
    }

    /// UV vertices, #T by 2.
    pub fn uvs(&self) -> &[[f64; 2]] {
        &self.uvs
    }

    /// Per-corner UV indices, #F by 3 (parallel to `mesh().faces()`).
    pub fn uv_faces(&self) -> &[[u32; 3]] {
        &self.uv_faces
    }

    /// The (u, v) of the three corners of face `f`.
    #[inline]
    pub fn corner_uvs(&self, f: usize) -> [[f64; 2]; 3] {
        self.uv_faces[f].map(|k| self.uvs[k as usize])
    }

    /// Largest u-extent (max u − min u over the corners) of any face.
    pub fn max_u_extent(&self) -> f64 {
        (0..self.uv_faces.len())
            .map(|f| u_extent(&self.corner_uvs(f)))
            .fold(0.0, f64::max)
    }

    /// The parts: (mesh, uvs, uv_faces).
    #[cfg_attr(not(feature = "cli"), allow(dead_code))]
    pub(crate) fn into_parts(self) -> (Mesh, Vec<[f64; 2]>, Vec<[u32; 3]>) {
        (self.mesh, self.uvs, self.uv_faces)
    }
}

/// What [`textured_mesh`] did.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct SeamStats {
    /// Surface vertices #V.
    pub vertices: usize,
    /// Faces #F.
    pub faces: usize,
    /// UV vertices #T after splitting (≥ #V).
    pub uv_vertices: usize,
    /// Triangles with at least one corner whose u was shifted by ±1 (antimeridian crossings).
    pub seam_split_triangles: usize,
    /// Triangles with a pole vertex (u from the other corners).
    pub pole_vertex_triangles: usize,
    /// Triangles with a pole strictly inside or on an edge (collapsed to one meridian).
    pub pole_interior_triangles: usize,
    /// All collapsed triangles (pole inside, or u-extent otherwise ≥ ½).
    pub collapsed_triangles: usize,
    /// Largest u-extent of a triangle after splitting (< ½).
    pub max_u_extent: f64,
}

/// Checks that `sphere` is a parametrization of `mesh`: same vertex count, identical faces,
/// every point within `UNIT_TOLERANCE` of the unit sphere.
pub fn check_parametrization(mesh: &Mesh, sphere: &Mesh) -> Result<(), TextureError> {
    use crate::mesh::ConnectivityDiff as D;
    match mesh.connectivity_diff(sphere) {
        Some(D::VertexCount(mesh, sphere)) => {
            Err(TextureError::VertexCountMismatch { mesh, sphere })
        }
        Some(D::FaceCount(mesh, sphere)) => Err(TextureError::FaceCountMismatch { mesh, sphere }),
        Some(D::Face(face, mesh, sphere)) => Err(TextureError::FaceMismatch { face, mesh, sphere }),
        None => check_unit(sphere.positions()),
    }
}

/// Error for the first point farther than `UNIT_TOLERANCE` from the unit sphere.
pub(crate) fn check_unit(points: &[[f64; 3]]) -> Result<(), TextureError> {
    match points.iter().position(|&p| !on_unit_sphere(p)) {
        Some(vertex) => Err(TextureError::NotOnSphere {
            vertex,
            norm: norm(points[vertex]),
        }),
        None => Ok(()),
    }
}

/// Whether | |p| − 1 | ≤ [`UNIT_TOLERANCE`] (false for NaN).
#[inline]
pub(crate) fn on_unit_sphere(p: [f64; 3]) -> bool {
    (norm(p) - 1.0).abs() <= UNIT_TOLERANCE
}

/// The textured mesh of `mesh` with texture coordinates from its sphere points (`sphere`, #V by
/// 3, unit norm within `UNIT_TOLERANCE`), seams and poles handled as in the module doc.
pub fn textured_mesh(
    mesh: &Mesh,
    sphere: &[[f64; 3]],
) -> Result<(TexturedMesh, SeamStats), TextureError> {
    if sphere.len() != mesh.num_vertices() {
        return Err(TextureError::VertexCountMismatch {
            mesh: mesh.num_vertices(),
            sphere: sphere.len(),
        });
    }
    check_unit(sphere)?;
    let mut stats = SeamStats {
        vertices: mesh.num_vertices(),
        faces: mesh.num_faces(),
        ..SeamStats::default()
    };
    let mut uvs: Vec<[f64; 2]> = Vec::with_capacity(mesh.num_vertices() * 21 / 20 + 8);
    let mut uv_faces = Vec::with_capacity(mesh.num_faces());
    let mut index: HashMap<(u32, u64, u64), u32> = HashMap::with_capacity(uvs.capacity());
    for face in mesh.faces() {
        let s = face.map(|k| sphere[k as usize]);
        let fu = face_uvs(s);
        stats.seam_split_triangles += usize::from(fu.seam);
        stats.pole_vertex_triangles += usize::from(fu.pole_vertex);
        stats.pole_interior_triangles += usize::from(fu.pole_interior);
        stats.collapsed_triangles += usize::from(fu.collapsed);
        stats.max_u_extent = stats.max_u_extent.max(u_extent(&fu.uv));
        let mut t = [0u32; 3];
        for k in 0..3 {
            let [u, v] = fu.uv[k];
            // +0.0 so that −0.0 and 0.0 share a UV vertex.
            let key = (face[k], (u + 0.0).to_bits(), (v + 0.0).to_bits());
            t[k] = *index.entry(key).or_insert_with(|| {
                uvs.push([u, v]);
                (uvs.len() - 1) as u32
            });
        }
        uv_faces.push(t);
    }
    if uvs.len() > u32::MAX as usize {
        return Err(TextureError::InvalidUv(format!(
            "{} UV vertices exceed the u32 range",
            uvs.len()
        )));
    }
    stats.uv_vertices = uvs.len();
    Ok((TexturedMesh::new(mesh.clone(), uvs, uv_faces)?, stats))
}

/// Corner texture coordinates of one triangle and how they were obtained.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FaceUv {
    /// (u, v) of the three corners.
    pub uv: [[f64; 2]; 3],
    /// Some corner's u was shifted by ±1.
    pub seam: bool,
    /// Some corner is a pole vertex.
    pub pole_vertex: bool,
    /// A pole lies inside the triangle or on an edge (and no corner is a pole vertex).
    pub pole_interior: bool,
    /// The triangle was collapsed onto one meridian.
    pub collapsed: bool,
}

/// Texture coordinates of the triangle with unit sphere corners `s` (counter-clockwise or
/// not), following the rules of the module doc.
pub fn face_uvs(s: [[f64; 3]; 3]) -> FaceUv {
    let base = s.map(sphere_to_uv);
    let pole = s.map(|p| p[0].hypot(p[1]) <= POLE_EPS);
    let mut out = FaceUv {
        uv: base,
        seam: false,
        pole_vertex: pole.iter().any(|&b| b),
        pole_interior: false,
        collapsed: false,
    };
    let regular: Vec<usize> = (0..3).filter(|&k| !pole[k]).collect();
    if regular.is_empty() {
        // A degenerate triangle on a pole: any u is as good as another.
        for t in &mut out.uv {
            t[0] = 0.5;
        }
        return out;
    }
    out.pole_interior =
        !out.pole_vertex && (contains(s, [0.0, 0.0, 1.0]) || contains(s, [0.0, 0.0, -1.0]));

    let u_reg = unwrap(&regular.iter().map(|&k| base[k][0]).collect::<Vec<_>>());
    for (&k, &u) in regular.iter().zip(&u_reg) {
        out.uv[k][0] = u;
    }
    let mean = u_reg.iter().sum::<f64>() / u_reg.len() as f64;
    for (t, &is_pole) in out.uv.iter_mut().zip(&pole) {
        if is_pole {
            t[0] = mean;
        }
    }
    if out.pole_interior || u_extent(&out.uv) >= 0.5 {
        out.collapsed = true;
        let (sn, cs) = regular.iter().fold((0.0, 0.0), |(a, b), &k| {
            let t = 2.0 * std::f64::consts::PI * base[k][0];
            (a + t.sin(), b + t.cos())
        });
        let m = (f64::atan2(sn, cs) / (2.0 * std::f64::consts::PI)).rem_euclid(1.0);
        for t in &mut out.uv {
            t[0] = m;
        }
    }
    out.seam = (0..3).any(|k| !pole[k] && out.uv[k][0] != base[k][0]) && !out.collapsed;
    out
}

/// Max u − min u over three corners.
#[inline]
fn u_extent(uv: &[[f64; 2]; 3]) -> f64 {
    let lo = uv.iter().map(|t| t[0]).fold(f64::INFINITY, f64::min);
    let hi = uv.iter().map(|t| t[0]).fold(f64::NEG_INFINITY, f64::max);
    hi - lo
}

/// Unwraps values on the unit circle ℝ/ℤ onto the shortest covering arc; of the two placements
/// (starting in [0, 1) or in [−1, 0)) the one that changes fewer of the given values is used.
fn unwrap(u: &[f64]) -> Vec<f64> {
    let n = u.len();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| u[a].total_cmp(&u[b]));
    // The largest cyclic gap ends at order[start]: the arc runs from there around.
    let mut start = 0;
    let mut best = u[order[0]] + 1.0 - u[order[n - 1]];
    for i in 1..n {
        let gap = u[order[i]] - u[order[i - 1]];
        if gap > best {
            best = gap;
            start = i;
        }
    }
    let mut out = u.to_vec();
    for (rank, &k) in order.iter().enumerate() {
        if rank < start {
            out[k] += 1.0;
        }
    }
    let changed = |d: f64| out.iter().zip(u).filter(|(a, b)| **a + d != **b).count();
    if changed(-1.0) < changed(0.0) {
        for x in &mut out {
            *x -= 1.0;
        }
    }
    out
}

/// Whether the unit vector `p` lies in the closed spherical triangle `s` (exact orientations):
/// no edge sees `p` on the side opposite to the triangle's own orientation.
fn contains(s: [[f64; 3]; 3], p: [f64; 3]) -> bool {
    let t = orientation(s[0], s[1], s[2]);
    if t == 0 {
        return false;
    }
    (0..3).all(|k| orientation(s[k], s[(k + 1) % 3], p) != -t)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::texture::uv::uv_to_sphere;

    fn pt(lon_deg: f64, lat_deg: f64) -> [f64; 3] {
        let (lo, la) = (lon_deg.to_radians(), lat_deg.to_radians());
        [la.cos() * lo.cos(), la.cos() * lo.sin(), la.sin()]
    }

    #[test]
    fn ordinary_triangle_keeps_its_uvs() {
        let s = [pt(10.0, 0.0), pt(20.0, 0.0), pt(15.0, 10.0)];
        let f = face_uvs(s);
        assert!(!f.seam && !f.pole_vertex && !f.pole_interior && !f.collapsed);
        assert_eq!(f.uv, s.map(sphere_to_uv));
    }

    #[test]
    fn antimeridian_triangle_is_shifted_by_one() {
        let s = [pt(178.0, 0.0), pt(-178.0, 0.0), pt(179.0, 3.0)];
        let f = face_uvs(s);
        assert!(f.seam && !f.collapsed);
        assert!(u_extent(&f.uv) < 0.02, "{:?}", f.uv);
        // Only the corner on the other side moved, by exactly +1.
        let b = s.map(sphere_to_uv);
        assert_eq!(f.uv[0], b[0]);
        assert_eq!(f.uv[2], b[2]);
        assert_eq!(f.uv[1][0], b[1][0] + 1.0);
        for (k, &t) in f.uv.iter().enumerate() {
            let q = uv_to_sphere(t);
            assert!(crate::mesh::geometry::norm(crate::mesh::geometry::sub(q, s[k])) < 1e-12);
        }
    }

    #[test]
    fn pole_vertex_takes_the_mean_u_and_pole_inside_is_collapsed() {
        let s = [[0.0, 0.0, 1.0], pt(170.0, 80.0), pt(-170.0, 80.0)];
        let f = face_uvs(s);
        assert!(f.pole_vertex && !f.collapsed && f.seam);
        assert!((f.uv[0][0] - (f.uv[1][0] + f.uv[2][0]) / 2.0).abs() < 1e-15);
        assert!(u_extent(&f.uv) < 0.06);
        let s = [pt(0.0, 80.0), pt(120.0, 80.0), pt(240.0, 80.0)];
        let f = face_uvs(s);
        assert!(f.pole_interior && f.collapsed);
        assert_eq!(u_extent(&f.uv), 0.0);
        // Same triangle clockwise: still contains the pole.
        let f = face_uvs([s[0], s[2], s[1]]);
        assert!(f.pole_interior);
        // A triangle around the south pole seen from the north is not "containing" the north pole.
        let f = face_uvs([pt(0.0, -80.0), pt(120.0, -80.0), pt(240.0, -80.0)]);
        assert!(f.pole_interior && f.uv.iter().all(|t| t[1] < 0.1));
    }
}
