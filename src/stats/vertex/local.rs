//! Local frames for the per-vertex tests: every member's point at a vertex re-expressed after
//! the rigid motion that best fits the member's neighbourhood of that vertex onto the mean's.
//!
//! **Why.** After one global Procrustes fit, the displacement of a vertex mixes the local shape
//! with everything that moves the region rigidly: an articulated leg, a bent arm or a turned
//! head sweeps its vertices by a large fraction of the size, and a test of a 2 % bump drowns in
//! it. A per-vertex rigid fit of a geodesic neighbourhood removes what is locally a rigid
//! motion and keeps what changes the neighbourhood's shape: the analogue, for the positions of
//! a population, of the best rotation fitted to each vertex's cell in as-rigid-as-possible
//! deformation (Sorkine & Alexa, "As-rigid-as-possible surface modeling", SGP 2007), here on a
//! wider, weighted neighbourhood. The fit does not see the labels, so the members stay exchangeable and every
//! permutation p-value keeps its meaning.
//!
//! **Formula.** With the mean `m` over K, its vertex areas `a_w`, its total area `A`, and the
//! radius `ρ = r √A` (`r` = [`super::VertexTestOptions::local_radius`]): the neighbourhood of
//! `v` is `N(v) = {w : d(v, w) < ρ}`, `d` the shortest-path distance along the mean's edges
//! (Dijkstra), with the weights `ω_w = a_w (1 − (d/ρ)²)²` (smooth, area-weighted, so the fit
//! does not depend on how densely K samples the region). For member `i` with points `xᵢ`:
//! the weighted centroids `c̄ = Σ ω m / Σ ω` and `cᵢ = Σ ω xᵢ / Σ ω`, the cross-covariance
//! `H = Σ ω (m − c̄)(xᵢ − cᵢ)ᵀ`, its rotation `R ∈ SO(3)` maximising `tr(H Rᵀ)`
//! ([`crate::procrustes::orthogonal_fit`]), and the local point `x̃ᵢ(v) = c̄ + R (xᵢ(v) − cᵢ)`.
//! Proper rotations only: a reflection is never a local motion. `H` is accumulated in one pass
//! from the offsets to `m(v)` and `xᵢ(v)` (the neighbourhood's own origin, so no cancellation
//! at the size of the shape).
//!
//! **Cost.** One bounded Dijkstra per vertex and `12 |N(v)|` multiply–adds per member: with
//! `r = 0.16` over K level 5 (10,242 vertices, about 800 in a neighbourhood) and 22 members,
//! about 2·10⁹ multiply–adds, done once before the permutations (whose cost it does not
//! change). Vertices are independent (rayon), each sum runs in a fixed order: bitwise the same
//! on any number of threads.

use super::super::StatsError;
use crate::procrustes::{orthogonal_fit, Group};
use rayon::prelude::*;
use std::cmp::Ordering;
use std::collections::BinaryHeap;

/// The mean's edges as a symmetric CSR: `start[v]..start[v + 1]` into `(neighbour, length)`.
struct Graph {
    start: Vec<usize>,
    adj: Vec<(u32, f64)>,
}

impl Graph {
    fn new(mean: &[[f64; 3]], faces: &[[u32; 3]]) -> Self {
        let (start, next) = crate::mesh::adjacency::vertex_vertex_csr(mean.len(), faces);
        let mut adj = Vec::with_capacity(next.len());
        for v in 0..mean.len() {
            for &w in &next[start[v]..start[v + 1]] {
                let d = crate::mesh::geometry::sub(mean[v], mean[w as usize]);
                adj.push((w, crate::mesh::geometry::norm(d)));
            }
        }
        Graph { start, adj }
    }
}

/// A heap entry of the bounded Dijkstra, ordered by distance then vertex (a total order, so the
/// visiting order and hence every sum is the same on every run).
#[derive(PartialEq)]
struct Entry(f64, u32);

impl Eq for Entry {}

impl Ord for Entry {
    fn cmp(&self, other: &Self) -> Ordering {
        other.0.total_cmp(&self.0).then(other.1.cmp(&self.1))
    }
}

impl PartialOrd for Entry {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

/// Per-thread scratch of the bounded Dijkstra: distances (infinite when untouched) and the
/// touched vertices, reset after each source.
struct Scratch {
    dist: Vec<f64>,
    touched: Vec<u32>,
    heap: BinaryHeap<Entry>,
}

/// The vertices within `rho` of `v` along the graph with their distances, in settling order.
fn neighbourhood(g: &Graph, v: u32, rho: f64, s: &mut Scratch, out: &mut Vec<(u32, f64)>) {
    out.clear();
    s.dist[v as usize] = 0.0;
    s.touched.push(v);
    s.heap.push(Entry(0.0, v));
    while let Some(Entry(d, u)) = s.heap.pop() {
        if d > s.dist[u as usize] {
            continue;
        }
        out.push((u, d));
        for &(w, len) in &g.adj[g.start[u as usize]..g.start[u as usize + 1]] {
            let nd = d + len;
            if nd < rho && nd < s.dist[w as usize] {
                if s.dist[w as usize].is_infinite() {
                    s.touched.push(w);
                }
                s.dist[w as usize] = nd;
                s.heap.push(Entry(nd, w));
            }
        }
    }
    for &t in &s.touched {
        s.dist[t as usize] = f64::INFINITY;
    }
    s.touched.clear();
}

/// Every member's points in local frames (module docs): `points` (`N`, each `#V by 3`) around
/// `mean` (`#V by 3`) over `faces`, with vertex areas `areas` and radius `radius · √A`.
/// Errors: [`StatsError::LocalFrame`] where a fit fails (non-finite points).
pub(crate) fn local_points(
    points: &[Vec<[f64; 3]>],
    mean: &[[f64; 3]],
    faces: &[[u32; 3]],
    areas: &[f64],
    radius: f64,
) -> Result<Vec<Vec<[f64; 3]>>, StatsError> {
    let nv = mean.len();
    let n = points.len();
    let g = Graph::new(mean, faces);
    let rho = radius * areas.iter().sum::<f64>().sqrt();
    let per_vertex: Vec<Result<Vec<[f64; 3]>, StatsError>> = (0..nv)
        .into_par_iter()
        .map_init(
            || {
                (
                    Scratch {
                        dist: vec![f64::INFINITY; nv],
                        touched: Vec::new(),
                        heap: BinaryHeap::new(),
                    },
                    Vec::new(),
                )
            },
            |(scratch, nb), v| {
                neighbourhood(&g, v as u32, rho, scratch, nb);
                let o = mean[v];
                // The mean's side: weights, their sum, and the weighted centroid offset.
                let w: Vec<f64> = nb
                    .iter()
                    .map(|&(u, d)| {
                        let t = 1.0 - (d / rho) * (d / rho);
                        areas[u as usize] * t * t
                    })
                    .collect();
                let sw: f64 = w.iter().sum();
                let mut cm = [0.0; 3];
                for (&(u, _), &wu) in nb.iter().zip(&w) {
                    let m = mean[u as usize];
                    for k in 0..3 {
                        cm[k] += wu * (m[k] - o[k]);
                    }
                }
                let cm = cm.map(|c| c / sw);
                (0..n)
                    .map(|i| {
                        let x = &points[i];
                        let xv = x[v];
                        // Σ ω (x − x(v)) and Σ ω (m − m(v)) (x − x(v))ᵀ in one pass.
                        let mut sx = [0.0; 3];
                        let mut smx = [[0.0; 3]; 3];
                        for (&(u, _), &wu) in nb.iter().zip(&w) {
                            let (m, p) = (mean[u as usize], x[u as usize]);
                            let dm = [m[0] - o[0], m[1] - o[1], m[2] - o[2]];
                            let dx = [p[0] - xv[0], p[1] - xv[1], p[2] - xv[2]];
                            for a in 0..3 {
                                sx[a] += wu * dx[a];
                                let wm = wu * dm[a];
                                for b in 0..3 {
                                    smx[a][b] += wm * dx[b];
                                }
                            }
                        }
                        let cx = sx.map(|c| c / sw);
                        // H = Σ ω (m − c̄)(x − cᵢ)ᵀ = Σ ω dm dxᵀ − Σω · c̄_off cx_offᵀ.
                        let mut h = [[0.0; 3]; 3];
                        for a in 0..3 {
                            for b in 0..3 {
                                h[a][b] = smx[a][b] - sw * cm[a] * cx[b];
                            }
                        }
                        let r = orthogonal_fit(&h, Group::SO3)
                            .map_err(|source| StatsError::LocalFrame {
                                member: i,
                                vertex: v,
                                source,
                            })?
                            .rotation;
                        // x̃ = c̄ + R (x(v) − cᵢ), with x(v) − cᵢ = −cx (offsets from x(v)).
                        let mut y = [0.0; 3];
                        for a in 0..3 {
                            y[a] = o[a] + cm[a]
                                - (r[a][0] * cx[0] + r[a][1] * cx[1] + r[a][2] * cx[2]);
                        }
                        Ok(y)
                    })
                    .collect()
            },
        )
        .collect();
    let mut out = vec![vec![[0.0; 3]; nv]; n];
    for (v, r) in per_vertex.into_iter().enumerate() {
        for (i, y) in r?.into_iter().enumerate() {
            out[i][v] = y;
        }
    }
    Ok(out)
}
