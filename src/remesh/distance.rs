//! Distances between two surfaces: exact point-to-triangle-mesh distance through an R-tree of
//! triangle bounding boxes (the `rstar` crate), and the two-sided Hausdorff and RMS distances
//! over a fixed, deterministic set of sample points so that an independent script (libigl's
//! `point_mesh_squared_distance`) recomputes the same numbers.

use crate::mesh::geometry::{add, dot, scale, sub};
use crate::mesh::Mesh;
use rayon::prelude::*;
use rstar::{PointDistance, RTree, RTreeObject, AABB};

/// One triangle of the indexed mesh (its corners copied for cache-friendly distance queries).
#[derive(Debug, Clone)]
struct Tri {
    p: [[f64; 3]; 3],
}

impl RTreeObject for Tri {
    type Envelope = AABB<[f64; 3]>;
    fn envelope(&self) -> Self::Envelope {
        let mut lo = self.p[0];
        let mut hi = self.p[0];
        for q in &self.p[1..] {
            for k in 0..3 {
                lo[k] = lo[k].min(q[k]);
                hi[k] = hi[k].max(q[k]);
            }
        }
        AABB::from_corners(lo, hi)
    }
}

impl PointDistance for Tri {
    fn distance_2(&self, point: &[f64; 3]) -> f64 {
        let c = closest_point_on_triangle(*point, self.p[0], self.p[1], self.p[2]);
        let d = sub(*point, c);
        dot(d, d)
    }
}

/// Closest point to `p` on the solid triangle (a, b, c), by the Voronoi-region case analysis of
/// Ericson, *Real-Time Collision Detection* (2005), §5.1.5: vertex regions, then edge regions,
/// then the interior through barycentric coordinates. Degenerate triangles fall into an edge or
/// vertex region and are handled by the same cases.
pub(crate) fn closest_point_on_triangle(
    p: [f64; 3],
    a: [f64; 3],
    b: [f64; 3],
    c: [f64; 3],
) -> [f64; 3] {
    let ab = sub(b, a);
    let ac = sub(c, a);
    let ap = sub(p, a);
    let d1 = dot(ab, ap);
    let d2 = dot(ac, ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = sub(p, b);
    let d3 = dot(ab, bp);
    let d4 = dot(ac, bp);
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return add(a, scale(ab, v));
    }
    let cp = sub(p, c);
    let d5 = dot(ab, cp);
    let d6 = dot(ac, cp);
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return add(a, scale(ac, w));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return add(b, scale(sub(c, b), w));
    }
    let denom = 1.0 / (va + vb + vc);
    let v = vb * denom;
    let w = vc * denom;
    add(a, add(scale(ab, v), scale(ac, w)))
}

/// Exact (to rounding) distance from points to a triangle mesh's surface.
pub(crate) struct SurfaceDistance {
    tree: RTree<Tri>,
}

impl SurfaceDistance {
    /// Indexes the triangles of `mesh` (bulk-loaded R-tree, O(F log F)).
    pub(crate) fn new(mesh: &Mesh) -> Self {
        let p = mesh.positions();
        let tris: Vec<Tri> = mesh
            .faces()
            .iter()
            .map(|f| Tri {
                p: [p[f[0] as usize], p[f[1] as usize], p[f[2] as usize]],
            })
            .collect();
        SurfaceDistance {
            tree: RTree::bulk_load(tris),
        }
    }

    /// Euclidean distance from `q` to the nearest point of the surface.
    pub(crate) fn distance(&self, q: [f64; 3]) -> f64 {
        self.tree
            .nearest_neighbor_with_distance_2(q)
            .map(|(_, d2)| d2.sqrt())
            .unwrap_or(f64::INFINITY)
    }

    /// Distances of many points, in parallel (same order as `queries`).
    pub(crate) fn distances(&self, queries: &[[f64; 3]]) -> Vec<f64> {
        queries.par_iter().map(|&q| self.distance(q)).collect()
    }
}

/// The sample points of a surface used for the Hausdorff and RMS distances, in this order:
/// every vertex (#V), the midpoint of every undirected edge taken once, in the order of the
/// faces and of their edges (i, i+1) where the first endpoint is the smaller index (#E, for a
/// closed manifold every edge is met exactly once that way), and every face centroid (#F).
/// Vertices of a remesh lie on the input surface, so the edge and face samples are what measure
/// its chords cutting through the input.
pub(crate) fn surface_samples(mesh: &Mesh) -> Vec<[f64; 3]> {
    let p = mesh.positions();
    let mut out = p.to_vec();
    for f in mesh.faces() {
        for i in 0..3 {
            let (a, b) = (f[i], f[(i + 1) % 3]);
            if a < b {
                out.push(scale(add(p[a as usize], p[b as usize]), 0.5));
            }
        }
    }
    for f in mesh.faces() {
        let s = add(add(p[f[0] as usize], p[f[1] as usize]), p[f[2] as usize]);
        out.push(scale(s, 1.0 / 3.0));
    }
    out
}

/// One direction of the sampled surface distance.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct OneSided {
    /// Number of sample points.
    pub samples: usize,
    /// Largest sample distance (absolute units).
    pub max: f64,
    /// Root mean square of the sample distances (absolute units).
    pub rms: f64,
}

/// Two-sided surface distance between meshes A and B, sampled with [`surface_samples`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SurfaceComparison {
    /// Samples of A against the surface of B.
    pub a_to_b: OneSided,
    /// Samples of B against the surface of A.
    pub b_to_a: OneSided,
    /// Hausdorff distance max(a_to_b.max, b_to_a.max) (absolute).
    pub hausdorff: f64,
    /// RMS over the samples of both sides pooled: √((Σ d_A² + Σ d_B²) / (n_A + n_B)) (absolute).
    pub rms: f64,
}

fn one_sided(samples: &[[f64; 3]], target: &SurfaceDistance) -> (OneSided, f64) {
    let d = target.distances(samples);
    let max = d.iter().cloned().fold(0.0, f64::max);
    let sum2: f64 = d.iter().map(|x| x * x).sum();
    (
        OneSided {
            samples: d.len(),
            max,
            rms: (sum2 / d.len().max(1) as f64).sqrt(),
        },
        sum2,
    )
}

/// Two-sided sampled Hausdorff and RMS distances between two surfaces.
pub(crate) fn compare_surfaces(a: &Mesh, b: &Mesh) -> SurfaceComparison {
    let (da, db) = rayon::join(|| SurfaceDistance::new(a), || SurfaceDistance::new(b));
    let sa = surface_samples(a);
    let sb = surface_samples(b);
    let (ab, s2a) = one_sided(&sa, &db);
    let (ba, s2b) = one_sided(&sb, &da);
    SurfaceComparison {
        a_to_b: ab,
        b_to_a: ba,
        hausdorff: ab.max.max(ba.max),
        rms: ((s2a + s2b) / (ab.samples + ba.samples).max(1) as f64).sqrt(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closest_point_regions() {
        let (a, b, c) = ([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]);
        // Interior: straight projection.
        assert_eq!(
            closest_point_on_triangle([0.25, 0.25, 3.0], a, b, c),
            [0.25, 0.25, 0.0]
        );
        // Vertex regions.
        assert_eq!(closest_point_on_triangle([-1.0, -1.0, 0.5], a, b, c), a);
        assert_eq!(closest_point_on_triangle([2.0, -0.5, 0.0], a, b, c), b);
        assert_eq!(closest_point_on_triangle([-0.5, 2.0, 0.0], a, b, c), c);
        // Edge regions.
        assert_eq!(
            closest_point_on_triangle([0.5, -1.0, 0.0], a, b, c),
            [0.5, 0.0, 0.0]
        );
        let q = closest_point_on_triangle([1.0, 1.0, 0.0], a, b, c);
        assert!((q[0] - 0.5).abs() < 1e-15 && (q[1] - 0.5).abs() < 1e-15);
    }

    #[test]
    fn brute_force_agrees_with_the_tree() {
        let m = crate::sphere::icosphere::icosphere(2).unwrap();
        let sd = SurfaceDistance::new(&m);
        let mut s = 12345u64;
        for _ in 0..200 {
            let mut q = [0.0; 3];
            for x in q.iter_mut() {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                *x = ((s >> 11) as f64 / (1u64 << 53) as f64) * 3.0 - 1.5;
            }
            let p = m.positions();
            let brute = m
                .faces()
                .iter()
                .map(|f| {
                    let c = closest_point_on_triangle(
                        q,
                        p[f[0] as usize],
                        p[f[1] as usize],
                        p[f[2] as usize],
                    );
                    dot(sub(q, c), sub(q, c)).sqrt()
                })
                .fold(f64::INFINITY, f64::min);
            assert!((sd.distance(q) - brute).abs() <= 1e-15 * (1.0 + brute));
        }
    }
}
