//! Coarse to fine over the levels of the icosphere K: for shapes remeshed over K (K's vertex
//! count and faces), the H² path is first straightened on a coarser K and its displacement from
//! the straight line carried to the finer levels as the starting path.
//!
//! **Method.** K's vertices of level `l` are a prefix of level `l + 1`'s, each new vertex the
//! (normalized) midpoint of an edge of level `l` ([`mod@crate::sphere::icosphere`]); so the first
//! `10·4^l + 2` vertices of a shape over K of level `L` are that shape over K of level `l`. The
//! path is solved at level [`COARSEST`] (coarse to fine in time there), then at each finer
//! level from the straight line plus the coarser solution's displacement `q_i − ((1 − t_i) q_0 +
//! t_i q_{T−1})`, prolongated by keeping the old vertices' values and giving each new vertex the
//! mean of its edge's two ends.
//!
//! **Why.** The slow modes of path straightening are the smooth, large motions (a limb turning),
//! which L-BFGS on the fine level resolves only over thousands of iterations once sliver faces
//! of a remesh make the problem stiff; on the coarse level they cost few iterations of a cheap
//! evaluation, and the fine levels then only correct the detail (measured in docs/elastic.md).

use crate::sphere::icosphere::{icosphere, icosphere_vertex_count, MAX_LEVEL};
use std::collections::HashMap;

type V3 = [f64; 3];

/// The coarsest level solved (642 vertices).
pub(crate) const COARSEST: u32 = 3;

/// The level `L` of K when `faces` are exactly K's faces of level `L` for `n` vertices.
pub(crate) fn k_level_of(n: usize, faces: &[[u32; 3]]) -> Option<u32> {
    let l = (0..=MAX_LEVEL).find(|&l| icosphere_vertex_count(l) == n)?;
    let k = icosphere(l).ok()?;
    (k.faces() == faces).then_some(l)
}

/// The two parents (level `l` vertices) of every vertex added at level `l + 1`, in order.
pub(crate) fn parents(level: u32) -> Vec<[u32; 2]> {
    let Ok(k) = icosphere(level) else {
        return Vec::new();
    };
    let mut seen: HashMap<u64, ()> = HashMap::new();
    let mut out = Vec::new();
    for &[a, b, c] in k.faces() {
        for (u, v) in [(a, b), (b, c), (c, a)] {
            let key = ((u.min(v) as u64) << 32) | u.max(v) as u64;
            if seen.insert(key, ()).is_none() {
                out.push([u.min(v), u.max(v)]);
            }
        }
    }
    out
}

/// The prefix of a shape over K for the coarser level `l`.
pub(crate) fn restrict(q: &[V3], level: u32) -> Vec<V3> {
    q[..icosphere_vertex_count(level)].to_vec()
}

/// A field over K of level `l` carried to level `l + 1` (old vertices keep their values, each
/// new one the mean of its parents').
pub(crate) fn prolong(x: &[V3], level: u32) -> Vec<V3> {
    let mut out = x.to_vec();
    for [u, v] in parents(level) {
        let (a, b) = (x[u as usize], x[v as usize]);
        out.push([
            0.5 * (a[0] + b[0]),
            0.5 * (a[1] + b[1]),
            0.5 * (a[2] + b[2]),
        ]);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The parents reproduce K: every new vertex of level l + 1 is the normalized mean of its
    /// parents, and the prefix of level l + 1 is level l.
    #[test]
    fn parents_rebuild_the_next_level() {
        for l in 0..4 {
            let (k, k1) = (icosphere(l).unwrap(), icosphere(l + 1).unwrap());
            assert_eq!(&k1.positions()[..k.num_vertices()], k.positions());
            let p = parents(l);
            assert_eq!(k.num_vertices() + p.len(), k1.num_vertices());
            let pro = prolong(k.positions(), l);
            for (v, x) in pro.iter().enumerate().skip(k.num_vertices()) {
                let n = (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt();
                let y = k1.positions()[v];
                for d in 0..3 {
                    assert!((x[d] / n - y[d]).abs() < 1e-15);
                }
            }
            assert_eq!(k_level_of(k1.num_vertices(), k1.faces()), Some(l + 1));
            assert_eq!(k_level_of(k.num_vertices(), k1.faces()), None);
        }
    }
}
