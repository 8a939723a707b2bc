//! Point location on a bijective spherical triangulation: which spherical triangle of a
//! parametrization contains a given direction, and its barycentric coordinates.
//!
//! Method: a cube-map grid over the sphere gives each query a nearby start face (a face incident
//! to a vertex of the query's cell), then a *stochastic visibility walk* (Devillers, Pion &
//! Teillaud 2002, "Walking in a triangulation") crosses, from the current face, an edge whose
//! great circle separates it from the query, until no edge does. The sides are decided by the
//! exact sign of `det[a, b, p]` (Shewchuk's orient3d against the origin), so a query on an edge
//! or at a vertex is found in one of the faces that share it, never in none. The walk visits
//! O(√(faces per cell)) faces from a good start; a step cap (4 √#F + 64 steps)
//! followed by an exhaustive scan keeps the answer correct even if a walk ever cycled, and the
//! number of such fallbacks is reported.

use super::RemeshError;
use crate::mesh::adjacency::FaceAdjacency;
use crate::mesh::geometry::{cross, dot};
use crate::mesh::Mesh;
use crate::sphere::cubemap::CubeMap;
use crate::sphere::spherical::{orientation, signed_area};
use rayon::prelude::*;

/// Where a direction lands on the parametrized sphere: the containing face and the barycentric
/// coordinates of the central projection of the direction onto that face's chord plane.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Location {
    /// Containing face (index into the parametrization's faces).
    pub face: u32,
    /// Barycentric coordinates (λ0, λ1, λ2) with respect to the face's corners, each ≥ 0,
    /// summing to 1.
    pub bary: [f64; 3],
}

/// Counters of one batch of locations, for the stats JSON.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct LocateCounters {
    /// Number of queries.
    pub queries: usize,
    /// Faces visited by the walks in total (mean walk length = `steps / queries`).
    pub steps: u64,
    /// Longest walk, in faces visited.
    pub max_steps: u64,
    /// Queries whose walk hit the step cap and were answered by an exhaustive scan.
    pub fallbacks: usize,
}

/// Point locator over the spherical triangulation of a parametrization (sphere points #V by 3,
/// faces #F by 3, every face positively oriented, degree-1 cover).
#[derive(Debug, Clone)]
pub struct SphereLocator {
    points: Vec<[f64; 3]>,
    faces: Vec<[u32; 3]>,
    adj: FaceAdjacency,
    /// Cube map of the start faces.
    grid: CubeMap,
    /// Start face of every cube-map cell (6 n² entries).
    seeds: Vec<u32>,
    max_steps: u64,
}

impl SphereLocator {
    /// Builds the locator for `sphere` (the parametrization: positions on the unit sphere, the
    /// surface's faces).
    ///
    /// Checks what point location relies on and fails with the offending index otherwise: every
    /// point on the unit sphere within `1e-9` (the parametrization's own tolerance is far
    /// tighter; this only rejects a file that is not a sphere output), the triangulation closed
    /// and oriented, every face strictly positively oriented (exact predicate), and the signed
    /// spherical areas summing to 4π (cover degree 1; checked to 1e-6 relative, while a degree-2
    /// cover would be off by 100 %).
    pub fn new(sphere: &Mesh) -> Result<Self, RemeshError> {
        let points = sphere.positions().to_vec();
        for (i, p) in points.iter().enumerate() {
            let r = dot(*p, *p).sqrt();
            if (r - 1.0).abs() > 1e-9 {
                return Err(RemeshError::NotOnSphere {
                    vertex: i,
                    radius: r,
                });
            }
        }
        let faces = sphere.faces().to_vec();
        let adj = FaceAdjacency::new(sphere)?;
        let mut area = 0.0;
        for (f, t) in faces.iter().enumerate() {
            let (a, b, c) = (
                points[t[0] as usize],
                points[t[1] as usize],
                points[t[2] as usize],
            );
            if orientation(a, b, c) <= 0 {
                return Err(RemeshError::Flipped { face: f });
            }
            area += signed_area(a, b, c);
        }
        let degree = area / (4.0 * std::f64::consts::PI);
        if (degree - 1.0).abs() > 1e-6 {
            return Err(RemeshError::CoverDegree { degree });
        }
        // About two vertices per cell: walks from a seed then cross a handful of faces.
        let grid = CubeMap::new((points.len() as f64 / 12.0).sqrt().floor() as usize);
        let mut seeds = vec![u32::MAX; grid.num_cells()];
        for (v, p) in points.iter().enumerate() {
            let c = grid.cell_of(*p);
            if seeds[c] == u32::MAX {
                if let Some(&f) = adj.vertex_faces(v as u32).first() {
                    seeds[c] = f;
                }
            }
        }
        // Empty cells borrow the seed of the previous non-empty cell in storage order (cells of
        // one cube face are stored row by row, so that is usually a neighbour); correctness does
        // not depend on which start face a cell holds, only the walk length does.
        let mut last = 0u32;
        for s in seeds.iter_mut() {
            if *s == u32::MAX {
                *s = last;
            } else {
                last = *s;
            }
        }
        // A walk crosses O(√F) faces from the worst start; 4√F + 64 leaves a wide margin before
        // declaring a cycle.
        let max_steps = 4 * (faces.len() as f64).sqrt() as u64 + 64;
        Ok(SphereLocator {
            points,
            faces,
            adj,
            grid,
            seeds,
            max_steps,
        })
    }

    /// The sphere points of the parametrization (#V by 3).
    pub fn points(&self) -> &[[f64; 3]] {
        &self.points
    }

    /// The faces of the parametrization (#F by 3).
    pub(crate) fn faces(&self) -> &[[u32; 3]] {
        &self.faces
    }

    /// Exact inside test: the side of each edge's great circle, `s[i]` for the edge opposite
    /// corner `i` (positive: the query is on the face's side).
    #[inline]
    fn sides(&self, f: u32, p: [f64; 3]) -> [i8; 3] {
        let t = self.faces[f as usize];
        let (a, b, c) = (
            self.points[t[0] as usize],
            self.points[t[1] as usize],
            self.points[t[2] as usize],
        );
        [
            orientation(b, c, p),
            orientation(c, a, p),
            orientation(a, b, p),
        ]
    }

    /// Central-projection barycentric coordinates of direction `p` in face `f`:
    /// λ_i ∝ det of the corners with corner i replaced by p (the areas of the sub-triangles of
    /// the chord triangle cut by the ray through p, all scaled by the same factor). Rounding can
    /// make a coordinate that is exactly 0 (query on an edge, as decided by the exact predicate)
    /// come out as −1e-17; those are clamped to 0 before normalizing.
    #[inline]
    pub(crate) fn barycentric(&self, f: u32, p: [f64; 3]) -> [f64; 3] {
        let t = self.faces[f as usize];
        let (a, b, c) = (
            self.points[t[0] as usize],
            self.points[t[1] as usize],
            self.points[t[2] as usize],
        );
        let w = [
            dot(p, cross(b, c)).max(0.0),
            dot(a, cross(p, c)).max(0.0),
            dot(a, cross(b, p)).max(0.0),
        ];
        let s = w[0] + w[1] + w[2];
        if s > 0.0 {
            [w[0] / s, w[1] / s, w[2] / s]
        } else {
            // Only reachable for p at a corner of a face so thin that every sub-determinant
            // underflows; the corner nearest to p is then the answer.
            let d = [dot(a, p), dot(b, p), dot(c, p)];
            let k = if d[0] >= d[1] && d[0] >= d[2] {
                0
            } else if d[1] >= d[2] {
                1
            } else {
                2
            };
            let mut l = [0.0; 3];
            l[k] = 1.0;
            l
        }
    }

    /// Locates one direction `p` (nonzero; need not be unit), walking from the seed of its
    /// cube-map cell; `rng` picks the first edge tested at each step (stochastic walk) and is
    /// advanced. Returns the location, the number of faces visited and whether the exhaustive
    /// fallback answered.
    pub(crate) fn locate_counted(&self, p: [f64; 3], rng: &mut u64) -> (Location, u64, bool) {
        self.walk_from(self.seeds[self.grid.cell_of(p)], p, rng)
    }

    /// Locates direction `p` walking from face `start` (e.g. where a nearby query landed: the
    /// alignment stage re-locates K under slightly different rotations, and a walk from the
    /// previous face is one or two steps). Same result guarantees as
    /// [`SphereLocator::locate_counted`]; an out-of-range `start` falls back to the grid seed.
    pub(crate) fn walk_from(
        &self,
        start: u32,
        p: [f64; 3],
        rng: &mut u64,
    ) -> (Location, u64, bool) {
        let mut f = if (start as usize) < self.faces.len() {
            start
        } else {
            self.seeds[self.grid.cell_of(p)]
        };
        let mut came_from = u32::MAX;
        let mut steps = 0u64;
        while steps < self.max_steps {
            steps += 1;
            let s = self.sides(f, p);
            // xorshift64: deterministic per query, varied per step.
            *rng ^= *rng << 13;
            *rng ^= *rng >> 7;
            *rng ^= *rng << 17;
            let start = (*rng % 3) as usize;
            let nb = self.adj.neighbors(f);
            let mut next = None;
            for k in 0..3 {
                let i = (start + k) % 3;
                if s[i] < 0 && nb[i] != came_from {
                    next = Some(nb[i]);
                    break;
                }
            }
            match next {
                None => {
                    if s.iter().all(|&x| x >= 0) {
                        return (
                            Location {
                                face: f,
                                bary: self.barycentric(f, p),
                            },
                            steps,
                            false,
                        );
                    }
                    // Only the edge we came through is negative: impossible with exact signs
                    // (we crossed it because p was on this side), but stepping back is safe.
                    came_from = u32::MAX;
                }
                Some(g) => {
                    came_from = f;
                    f = g;
                }
            }
        }
        (self.scan(p), steps, true)
    }

    /// Exhaustive location: the first face whose three exact sides are non-negative.
    fn scan(&self, p: [f64; 3]) -> Location {
        for f in 0..self.faces.len() as u32 {
            if self.sides(f, p).iter().all(|&x| x >= 0) {
                return Location {
                    face: f,
                    bary: self.barycentric(f, p),
                };
            }
        }
        // A closed degree-1 positive triangulation covers the sphere, so some face contains p;
        // reaching here means p is the zero vector, for which every side is 0 and face 0 is
        // returned above. Kept total for safety.
        Location {
            face: 0,
            bary: [1.0 / 3.0; 3],
        }
    }

    /// Locates one direction (see `SphereLocator::locate_counted`).
    pub fn locate(&self, p: [f64; 3]) -> Location {
        let mut rng = 0x9E37_79B9_7F4A_7C15;
        self.locate_counted(p, &mut rng).0
    }

    /// Locates every query in parallel; the stochastic choices are seeded by the query index,
    /// so the result does not depend on the thread count.
    pub fn locate_all(&self, queries: &[[f64; 3]]) -> (Vec<Location>, LocateCounters) {
        let res: Vec<(Location, u64, bool)> = queries
            .par_iter()
            .enumerate()
            .map(|(i, &p)| {
                let mut rng = (i as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
                self.locate_counted(p, &mut rng)
            })
            .collect();
        let mut c = LocateCounters {
            queries: queries.len(),
            ..Default::default()
        };
        let mut out = Vec::with_capacity(res.len());
        for (l, s, fb) in res {
            c.steps += s;
            c.max_steps = c.max_steps.max(s);
            c.fallbacks += fb as usize;
            out.push(l);
        }
        (out, c)
    }

    /// Whether direction `p` lies in face `f` or on its boundary (exact).
    pub fn contains(&self, f: u32, p: [f64; 3]) -> bool {
        self.sides(f, p).iter().all(|&x| x >= 0)
    }
}
