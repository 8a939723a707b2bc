//! The normal field of a parametrized surface as a function on the sphere, N(p) for any unit p:
//! exactly (point location + barycentric interpolation, with its derivative in p for the
//! descent), and tabulated on a cube map for the coarse search.

use crate::mesh::geometry::{cross, dot};
use crate::remesh::locate::Location;
use crate::remesh::{NormalSource, ParametrizedSurface};
use crate::sphere::cubemap::CubeMap;
use crate::sphere::rotation::Mat3;
use rayon::prelude::*;

/// Unit normal at `p` in a located face, and its derivative dN/dp (3 × 3, row-major) for
/// [`NormalSource::Vertex`].
///
/// With the face's sphere corners a, b, c and surface vertex normals n_a, n_b, n_c, the central
/// projection's barycentric coordinates are λ(p) = M p / (s · p), with M's rows b × c, c × a,
/// a × b and s their sum; hence the interpolated normal m(p) = G p / (s · p) with G = [n_a n_b
/// n_c] M, and N = m / |m|. Differentiating: dm/dp = (G − m sᵀ) / (s · p) and
/// dN/dm = (I − N Nᵀ) / |m|. Both are homogeneous of degree 0 in p, as N is.
/// For [`NormalSource::Face`] N is constant in the face and the derivative is 0.
pub(crate) fn normal_and_jacobian(
    ps: &ParametrizedSurface,
    loc: &Location,
    p: [f64; 3],
    source: NormalSource,
) -> ([f64; 3], Mat3) {
    let n = ps.normal(loc, source);
    if source == NormalSource::Face {
        return (n, [[0.0; 3]; 3]);
    }
    let t = ps.surface.faces()[loc.face as usize];
    let sp = ps.locator.points();
    let (a, b, c) = (sp[t[0] as usize], sp[t[1] as usize], sp[t[2] as usize]);
    let rows = [cross(b, c), cross(c, a), cross(a, b)];
    let s = [
        rows[0][0] + rows[1][0] + rows[2][0],
        rows[0][1] + rows[1][1] + rows[2][1],
        rows[0][2] + rows[1][2] + rows[2][2],
    ];
    let sp_dot = dot(s, p);
    let vn = &ps.vertex_normals;
    let nn = [vn[t[0] as usize], vn[t[1] as usize], vn[t[2] as usize]];
    // G = Σ_k n_k row_kᵀ.
    let mut g = [[0.0; 3]; 3];
    for k in 0..3 {
        for i in 0..3 {
            for j in 0..3 {
                g[i][j] += nn[k][i] * rows[k][j];
            }
        }
    }
    let gp = [dot(g[0], p), dot(g[1], p), dot(g[2], p)];
    let m = [gp[0] / sp_dot, gp[1] / sp_dot, gp[2] / sp_dot];
    let mnorm = dot(m, m).sqrt();
    if mnorm == 0.0 || sp_dot == 0.0 {
        return (n, [[0.0; 3]; 3]);
    }
    let mut dm = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            dm[i][j] = (g[i][j] - m[i] * s[j]) / sp_dot;
        }
    }
    let mut jac = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            let mut acc = 0.0;
            for k in 0..3 {
                let proj = if i == k { 1.0 } else { 0.0 } - n[i] * n[k];
                acc += proj * dm[k][j];
            }
            jac[i][j] = acc / mnorm;
        }
    }
    (n, jac)
}

/// The normal field tabulated at the centres of an equiangular cube map (6 n² cells); a lookup
/// returns the value of the query's cell (nearest-cell, no interpolation), so its error is the
/// field's variation over half a cell (45°/n). Used by the coarse search only, where rotations
/// are tens of degrees apart.
#[derive(Debug, Clone)]
pub(crate) struct NormalGrid {
    map: CubeMap,
    normals: Vec<[f64; 3]>,
}

impl NormalGrid {
    /// Tabulates `ps`'s normal field with `n` cells per cube-face side (locations in parallel).
    pub(crate) fn new(ps: &ParametrizedSurface, n: usize, source: NormalSource) -> Self {
        let map = CubeMap::new(n);
        let centres: Vec<[f64; 3]> = (0..map.num_cells()).map(|c| map.cell_center(c)).collect();
        let (locs, _) = ps.locator.locate_all(&centres);
        let normals = locs.par_iter().map(|l| ps.normal(l, source)).collect();
        NormalGrid { map, normals }
    }

    /// The tabulated normal of the cell containing direction `p`.
    #[inline]
    pub(crate) fn lookup(&self, p: [f64; 3]) -> [f64; 3] {
        self.normals[self.map.cell_of(p)]
    }
}
