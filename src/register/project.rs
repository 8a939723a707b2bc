//! Flip-free projection of B's warped vertices: turns target sphere positions (the warp applied
//! to B's vertices, which may flip thin triangles even where the warp has no fold) into a
//! bijective map as close to them as a valid triangulation allows.
//!
//! Homotopy with single-vertex moves. Start from a bijective map x⁰ (B's rigidly aligned
//! parametrization); the path is the warp with every step's coefficients scaled by k/N,
//! k = 1..N, applied to x⁰ (every intermediate map is itself a composition of small smooth
//! steps). At each path point every vertex tries to move to its goal; a move is accepted only if
//! the vertex's star stays strictly positively oriented by the exact predicate (and no edge gets
//! longer than the parametrizer's bound, [`star_positive`]); otherwise the
//! farthest admissible fraction of the arc towards the goal is found by [`BISECTIONS`] bisection
//! steps and half of it is taken (a margin that leaves the neighbours room), or the vertex stays.
//! After the last path point, passes continue at the targets until no vertex moves by more than
//! [`MIN_MOVE`] or the pass cap is reached. Vertices of one colour class of a greedy colouring
//! share no face and are moved in parallel.
//!
//! Correctness (as in the parametrizer's per-vertex Newton sweeps): moving one vertex inside the
//! open convex cell where its star is positive keeps every triangle positive and the star
//! winding once around it, so the map stays a degree-1 orientation-preserving triangulation of
//! the sphere after every accepted move; unit norms are kept by construction. Each decision reads
//! only the vertex's neighbours, which belong to other colour classes, so the result does not
//! depend on the thread count.
//!
//! Why a homotopy: the targets move neighbouring vertices by almost the same amount (the warp is
//! smooth), so along the path each vertex's move is small against the distance to its star's
//! boundary except in the few thin triangles the warp's anisotropic Jacobian flips; a single jump
//! from x⁰ to t would be blocked by neighbours that have not moved yet.

use crate::mesh::colouring::colour_classes;
use crate::mesh::connectivity::Connectivity;
use crate::sphere::star::star_positive;
use rayon::prelude::*;
use serde::Serialize;

/// Bisection steps on the admissible fraction of a refused move (2^-8 resolution).
pub(crate) const BISECTIONS: usize = 8;

/// Moves shorter than this (radians) do not count as progress when deciding whether another
/// final pass is worth running (1e-9 rad is 6e-6 of the finest K edge at level 8).
pub(crate) const MIN_MOVE: f64 = 1e-9;

/// Result of [`project`].
#[derive(Debug, Clone, Serialize)]
pub struct Projection {
    /// Faces of B flipped or degenerate at the targets themselves (exact test).
    pub target_flips: usize,
    /// Passes run (path steps plus final passes).
    pub passes: usize,
    /// Vertices that did not reach their target (gap above 1e-12 rad).
    pub off_target: usize,
    /// Largest gap between a vertex and its target, radians.
    pub max_gap: f64,
    /// Mean gap over all vertices, radians.
    pub mean_gap: f64,
}

fn blend(a: [f64; 3], b: [f64; 3], t: f64) -> [f64; 3] {
    let q = [
        (1.0 - t) * a[0] + t * b[0],
        (1.0 - t) * a[1] + t * b[1],
        (1.0 - t) * a[2] + t * b[2],
    ];
    let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2]).sqrt();
    if n > 0.0 {
        [q[0] / n, q[1] / n, q[2] / n]
    } else {
        a
    }
}

fn gap(a: [f64; 3], b: [f64; 3]) -> f64 {
    crate::sphere::spherical::arc(a, b)
}

/// Projects the path `path(k)` (k = 1..=steps; `path(steps)` are the final targets) onto
/// bijective maps (see the module documentation), starting from the bijective map `sphere`
/// (modified in place); `max_passes` caps the final passes at the targets.
pub(crate) fn project(
    conn: &Connectivity,
    sphere: &mut [[f64; 3]],
    path: &dyn Fn(usize) -> Vec<[f64; 3]>,
    steps: usize,
    max_passes: usize,
) -> Projection {
    let nv = sphere.len();
    let order: Vec<u32> = (0..nv as u32).collect();
    let classes = colour_classes(conn, &order);
    let mut passes = 0;
    let steps = steps.max(1);
    // One pass: every vertex moves to its goal, or to the farthest admissible point of the arc
    // towards it (bisection on the fraction, BISECTIONS times), or stays.
    let pass = |sphere: &mut [[f64; 3]], goals: &[[f64; 3]]| -> usize {
        let mut moved = 0;
        for class in &classes {
            let updates: Vec<(u32, [f64; 3])> = {
                let sph: &[[f64; 3]] = sphere;
                class
                    .par_iter()
                    .with_min_len(64)
                    .filter_map(|&v| {
                        let cur = sph[v as usize];
                        let goal = goals[v as usize];
                        if cur == goal {
                            return None;
                        }
                        if star_positive(conn, sph, v, cur, goal, 0.0) {
                            return Some((v, goal));
                        }
                        let (mut lo, mut hi) = (0.0, 1.0);
                        for _ in 0..BISECTIONS {
                            let mid = 0.5 * (lo + hi);
                            if star_positive(conn, sph, v, cur, blend(cur, goal, mid), 0.0) {
                                lo = mid;
                            } else {
                                hi = mid;
                            }
                        }
                        // Keep a margin from the star's boundary (half the admissible fraction)
                        // so that neighbours still have room to move.
                        let q = blend(cur, goal, 0.5 * lo);
                        (lo > 0.0 && q != cur && star_positive(conn, sph, v, cur, q, 0.0))
                            .then_some((v, q))
                    })
                    .collect()
            };
            moved += updates
                .iter()
                .filter(|(v, q)| gap(sphere[*v as usize], *q) > MIN_MOVE)
                .count();
            for (v, q) in updates {
                sphere[v as usize] = q;
            }
        }
        moved
    };
    let mut goals = Vec::new();
    for k in 1..=steps {
        goals = path(k);
        pass(sphere, &goals);
        passes += 1;
    }
    for _ in 0..max_passes {
        passes += 1;
        if pass(sphere, &goals) == 0 {
            break;
        }
    }
    let targets = &goals;
    let gaps: Vec<f64> = sphere
        .iter()
        .zip(targets)
        .map(|(a, b)| gap(*a, *b))
        .collect();
    let target_flips = conn
        .live_face_list()
        .iter()
        .filter(|(_, f)| {
            let p = f.map(|v| targets[v as usize]);
            crate::sphere::spherical::orientation(p[0], p[1], p[2]) <= 0
        })
        .count();
    Projection {
        target_flips,
        passes,
        off_target: gaps.iter().filter(|&&g| g > 1e-12).count(),
        max_gap: gaps.iter().copied().fold(0.0, f64::max),
        mean_gap: gaps.iter().sum::<f64>() / nv.max(1) as f64,
    }
}
