//! Admissible moves of one vertex of a spherical triangulation: the test that keeps a map
//! bijective under single-vertex updates (the parametrizer's Newton sweeps and insertions, the
//! registration's flip-free projection).
//!
//! **Why it suffices.** Moving one vertex while its neighbours stay fixed keeps the map
//! bijective as long as every incident triangle stays positively oriented: the admissible
//! positions are the intersection of the open hemispheres `{q : det[q, r_i, r_i+1] > 0}`, a
//! convex cell containing the current position, so the star cannot jump to a configuration that
//! winds twice. The sign is exact ([`orientation`], Shewchuk's adaptive predicate).
//!
//! **Arc bound.** The exponential map of the sphere is singular at the antipode: a spherical
//! triangle with two sides near π is a degenerate lune that an `exp` flattening sees as a fat
//! planar triangle, so an energy minimizer can park vertices there at almost no cost
//! ("near-antipodal slivers"). Edges are therefore kept below `MAX_ARC`.

use super::spherical::orientation;
use crate::mesh::connectivity::Connectivity;
use crate::mesh::geometry::dot;

/// Longest admissible great-circle arc of an edge, 2.5 rad (143°): bounding arcs keeps every
/// triangle where its flattening measures it; 2.5 rad is well above the base tetrahedron's
/// 1.91 rad, so no sensible configuration is excluded.
pub(crate) const MAX_ARC: f64 = 2.5;

/// Is moving vertex `v` from `from` to `q` admissible: every face around it positively oriented
/// (exact predicate), and every edge at it shorter than [`MAX_ARC`] or at least not longer than
/// it was at `from` (so that an edge already at the bound can always be repaired); `slack` is
/// added to the bound (the parametrizer's insertions allow 0.1 rad).
#[inline(always)]
pub(crate) fn star_positive(
    conn: &Connectivity,
    sphere: &[[f64; 3]],
    v: u32,
    from: [f64; 3],
    q: [f64; 3],
    slack: f64,
) -> bool {
    let min_dot = (MAX_ARC + slack).cos();
    conn.vertex_faces(v).iter().all(|&f| {
        let c = conn.face(f);
        let p = c.map(|w| if w == v { q } else { sphere[w as usize] });
        c.iter().all(|&w| {
            w == v || {
                let r = sphere[w as usize];
                let d = dot(q, r);
                d > min_dot || d >= dot(from, r)
            }
        }) && orientation(p[0], p[1], p[2]) > 0
    })
}
