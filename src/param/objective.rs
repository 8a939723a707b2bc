//! The objective restricted to one vertex: the sum, over the faces around it, of the area-weighted
//! energy (plus the optional [`remesh_terms`](super::remesh_terms)) plus the sliver guard, as a
//! function of that vertex's sphere position.

use super::energy::Energy;
use super::flatten::{invariants, invariants_one, Flatten, SurfaceFrame};
use super::remesh_terms::Active;
use super::Scalar;
use crate::mesh::connectivity::Connectivity;

/// Soft anisotropy guard: per triangle `λ (t/t_τ − 1)²` when `t = f/(2d) > t_τ`, with
/// `t_τ = (τ + 1/τ)/2` the value of t at anisotropy σ1/σ2 = τ. It is weighted per triangle
/// (1/#F), not by area, because the slivers it prevents are tiny surface triangles that cover a
/// large spherical area, which area weights make almost free.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Guard {
    /// `t_τ = (τ + 1/τ)/2`.
    pub t_max: f64,
    /// Penalty weight λ per triangle.
    pub weight: f64,
}

/// The constant parts of the objective (everything but connectivity and positions).
pub(super) struct Params<'a> {
    /// Surface frames, indexed by face slot.
    pub frames: &'a [SurfaceFrame],
    /// The energy minimized.
    pub energy: Energy,
    /// The flattening.
    pub flatten: Flatten,
    /// stretch6 weight.
    pub w6: f64,
    /// 1 / total surface area (energies are area-weighted means).
    pub inv_area: f64,
    /// The guard, if on.
    pub guard: Option<Guard>,
    /// 1 / #live faces (the guard's per-triangle weight).
    pub inv_faces: f64,
    /// The remesh-aware terms of the level, if on (added to the energy density, area-weighted
    /// like it).
    pub remesh: Option<Active<'a>>,
}

/// The objective over one level: constants, connectivity and current sphere positions.
pub(super) struct Objective<'a> {
    /// Constants.
    pub params: &'a Params<'a>,
    /// Current connectivity (live faces of the level).
    pub conn: &'a Connectivity,
    /// Sphere positions, indexed by vertex slot.
    pub sphere: &'a [[f64; 3]],
}

impl Objective<'_> {
    /// Objective of one face given its three sphere points.
    #[inline(always)]
    pub(super) fn face<D: Scalar>(&self, f: u32, p: [[D; 3]; 3]) -> D {
        let (ff, d) = invariants(p, &self.params.frames[f as usize], self.params.flatten);
        self.face_from_invariants(f, self.conn.face(f), ff, d)
    }

    /// Area-weighted energy (plus remesh terms) plus guard of face `f` with corners `c` from its
    /// Jacobian invariants.
    #[inline(always)]
    pub(crate) fn face_from_invariants<D: Scalar>(&self, f: u32, c: [u32; 3], ff: D, d: D) -> D {
        let prm = self.params;
        let s = &prm.frames[f as usize];
        let mut density = prm.energy.eval(ff, d, prm.w6);
        if let Some(r) = &prm.remesh {
            density += r.density(ff, d, c);
        }
        let mut e = density * (s.area * prm.inv_area);
        if let Some(g) = prm.guard {
            let t = ff / (d * 2.0);
            if t.re() > g.t_max {
                let r = t * (1.0 / g.t_max) - 1.0;
                e += r * r * (g.weight * prm.inv_faces);
            }
        }
        e
    }

    /// [`Objective::vertex`] for dual numbers: the same sum, with the neighbours kept as plain
    /// `f64` so that only vertex `v`'s coordinates carry derivatives
    /// ([`invariants_one`]); equal to `vertex` up to rounding.
    #[inline(always)]
    pub(super) fn vertex_local<V: Scalar>(&self, v: u32, pv: [V; 3]) -> V {
        let mut total = V::cst(0.0);
        for &f in self.conn.vertex_faces(v) {
            let c = self.conn.face(f);
            let j = self.conn.corner_of(f, v);
            let p = [
                self.sphere[c[0] as usize],
                self.sphere[c[1] as usize],
                self.sphere[c[2] as usize],
            ];
            let (ff, d) = invariants_one(
                j,
                pv,
                p,
                &self.params.frames[f as usize],
                self.params.flatten,
            );
            total += self.face_from_invariants(f, c, ff, d);
        }
        total
    }

    /// Objective of vertex `v` placed at `pv` (others at their current positions): the sum over
    /// the faces around v.
    #[inline(always)]
    pub(super) fn vertex<D: Scalar>(&self, v: u32, pv: [D; 3]) -> D {
        let mut total = D::cst(0.0);
        for &f in self.conn.vertex_faces(v) {
            let c = self.conn.face(f);
            let p = c.map(|w| {
                if w == v {
                    pv
                } else {
                    let q = self.sphere[w as usize];
                    [D::cst(q[0]), D::cst(q[1]), D::cst(q[2])]
                }
            });
            total += self.face(f, p);
        }
        total
    }
}
