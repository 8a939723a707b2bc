//! Preconditioned L-BFGS on the unit sphere points of a set of vertices (a product of spheres):
//! the driver shared by the parametrizer's global stage and the untangling of the registration
//! targets.
//!
//! **Method.** Variables are per-vertex tangent-plane displacements; a step moves every free
//! vertex at once, `p ← (p + α d_p) / |p + α d_p|` ([`retract`]). Gradients are ambient tangent
//! vectors `g_u t1 + g_w t2` in the frame `(t1, t2)` of each point ([`TangentBlock`]). Curvature
//! pairs `(s, y)` are stored in ambient 3-D coordinates, projected onto the tangent planes of
//! the new points (vector transport by projection, Absil, Mahony & Sepulchre, "Optimization
//! Algorithms on Matrix Manifolds", 2008, §8.1); the two-loop recursion ([`Memory`]) works on
//! these 3-D fields and its result is projected again. H0 is the block diagonal of the per-vertex
//! 2 × 2 Hessians made positive definite ([`sym2_abs_inverse`], eigenvalue floor [`BLOCK_FLOOR`]
//! of the block's largest): it keeps the local conditioning that makes per-vertex Newton
//! effective, and the pairs add the long-range curvature. A pair is stored when
//! `⟨s, y⟩ > 1e-12 √(⟨s, s⟩⟨y, y⟩)`.
//!
//! **Line search.** Backtracking Armijo ([`armijo`]) from α = 1, capped so that no vertex moves
//! more than [`TangentLbfgs::max_step`], halving on every trial that the problem refuses
//! ([`TangentProblem::value`] returns `None`, e.g. a flipped triangle) or that does not decrease
//! enough; when no trial is accepted the memory is emptied once, else the run stops.
//!
//! **Why here.** The loop is the same numerics for both callers; what differs (the objective,
//! admissibility, how blocks are refreshed, extra moves after a step, the stopping rule) is the
//! [`TangentProblem`]. Reductions are fixed-order sums, so the result does not depend on the
//! thread count.

use super::dual::Scalar;
use super::eigen::sym2_abs_inverse;
use super::lbfgs::{armijo, backtrack, Memory};
use super::vector::{dot, project, retract};

/// Eigenvalue floor of the block preconditioner, relative to the block's largest magnitude:
/// a block with a (near-)zero curvature direction would otherwise ask that vertex for a huge
/// move and cap the common step α of all vertices.
pub(crate) const BLOCK_FLOOR: f64 = 1e-3;

/// The unit sphere point `normalize(p + u t1 + w t2)` for tangent coordinates `(u, w)` in the
/// orthonormal frame `(t1, t2)` of the unit point `p` (`|p + u t1 + w t2|² = 1 + u² + w²`), in
/// any [`Scalar`]: the lift of every Newton and gradient evaluation.
#[inline(always)]
pub(crate) fn lift<D: Scalar>(p: [f64; 3], t1: [f64; 3], t2: [f64; 3], u: D, w: D) -> [D; 3] {
    let inv = (u * u + w * w + 1.0).sqrt().recip();
    [0, 1, 2].map(|i| (u * t1[i] + w * t2[i] + p[i]) * inv)
}

/// Per-vertex derivatives: the ambient gradient and the preconditioner block.
#[derive(Debug, Clone, Copy)]
pub(crate) struct TangentBlock {
    /// Gradient as a tangent vector `g_u t1 + g_w t2`.
    pub grad: [f64; 3],
    /// First tangent axis of the point.
    pub t1: [f64; 3],
    /// Second tangent axis of the point.
    pub t2: [f64; 3],
    /// Inverse of the positive-definite 2 × 2 block in the frame: `[a, b, c]` = [[a, b], [b, c]].
    pub inv: [f64; 3],
}

impl TangentBlock {
    /// From the gradient `g` and Hessian `h` (upper triangle) in the frame `(t1, t2)`; the
    /// inverse block by [`sym2_abs_inverse`] with [`BLOCK_FLOOR`]. A non-finite gradient or
    /// inverse gives a zero block (the vertex does not move).
    #[inline]
    pub(crate) fn new(g: [f64; 2], h: [f64; 3], t1: [f64; 3], t2: [f64; 3]) -> Self {
        let inv = sym2_abs_inverse(h[0], h[1], h[2], BLOCK_FLOOR);
        let ok = g[0].is_finite() && g[1].is_finite() && inv.iter().all(|t| t.is_finite());
        let (g, inv) = if ok { (g, inv) } else { ([0.0; 2], [0.0; 3]) };
        Self::with_inverse(g, inv, t1, t2)
    }

    /// From the gradient `g` in the frame `(t1, t2)` and a kept inverse block `inv`; a
    /// non-finite gradient is replaced by zero.
    #[inline]
    pub(crate) fn with_inverse(g: [f64; 2], inv: [f64; 3], t1: [f64; 3], t2: [f64; 3]) -> Self {
        let g = if g[0].is_finite() && g[1].is_finite() {
            g
        } else {
            [0.0; 2]
        };
        TangentBlock {
            grad: [0, 1, 2].map(|i| g[0] * t1[i] + g[1] * t2[i]),
            t1,
            t2,
            inv,
        }
    }
}

/// Applies the block preconditioner H0 to a tangent field.
pub(crate) fn precondition(blocks: &[TangentBlock], q: &[[f64; 3]]) -> Vec<[f64; 3]> {
    blocks
        .iter()
        .zip(q)
        .map(|(l, &q)| {
            let (qu, qw) = (dot(q, l.t1), dot(q, l.t2));
            let du = l.inv[0] * qu + l.inv[1] * qw;
            let dw = l.inv[1] * qu + l.inv[2] * qw;
            [0, 1, 2].map(|i| du * l.t1[i] + dw * l.t2[i])
        })
        .collect()
}

/// Settings of [`minimize`].
#[derive(Debug, Clone, Copy)]
pub(crate) struct TangentLbfgs {
    /// Iteration cap.
    pub max_iters: usize,
    /// Stored curvature pairs.
    pub memory: usize,
    /// Largest tangent displacement of any vertex in the first trial of a line search, radians.
    pub max_step: f64,
    /// Trials of one line search (each halving the step).
    pub max_halvings: usize,
}

/// What the driver needs of a problem over sphere points.
pub(crate) trait TangentProblem {
    /// The objective at `trial` (the free vertices moved from `current`), or `None` when the
    /// trial is not admissible.
    fn value(&mut self, current: &[[f64; 3]], trial: &[[f64; 3]]) -> Option<f64>;
    /// The blocks of the free vertices at `sphere` after `accepted` accepted iterations (0 for
    /// the start, when `old` is empty; otherwise `old` are the previous blocks).
    fn blocks(
        &mut self,
        sphere: &[[f64; 3]],
        accepted: usize,
        old: &[TangentBlock],
    ) -> Vec<TangentBlock>;
    /// Called after an accepted step (already in `sphere` and `trial`) of objective `e1`: may
    /// move other vertices (in both buffers) and returns the objective after that.
    fn accepted(&mut self, _sphere: &mut [[f64; 3]], _trial: &mut [[f64; 3]], e1: f64) -> f64 {
        e1
    }
    /// Whether to stop after an iteration that went from objective `e0` to `e1`.
    fn converged(&mut self, e0: f64, e1: f64) -> bool;
}

/// Runs the preconditioned L-BFGS on the vertices `verts` of `sphere` (all others fixed) from
/// the objective `e0`; returns the final objective and the number of accepted iterations.
pub(crate) fn minimize(
    opts: &TangentLbfgs,
    prob: &mut impl TangentProblem,
    sphere: &mut [[f64; 3]],
    verts: &[u32],
    e0: f64,
) -> (f64, usize) {
    let mut e0 = e0;
    let mut loc = prob.blocks(sphere, 0, &[]);
    let mut mem = Memory::new(opts.memory);
    let mut trial = sphere.to_vec();
    let mut done = 0;
    for _ in 0..opts.max_iters {
        let g: Vec<[f64; 3]> = loc.iter().map(|l| l.grad).collect();
        let (d, slope) = {
            let at: &[[f64; 3]] = sphere;
            let finish = |r: Vec<[f64; 3]>| -> Vec<[f64; 3]> {
                r.iter()
                    .zip(verts)
                    .map(|(&x, &v)| project(x, at[v as usize]).map(|t| -t))
                    .collect()
            };
            mem.descent(&g, |_, q| precondition(&loc, q), finish)
        };
        if slope >= 0.0 || !slope.is_finite() {
            break;
        }
        let longest = d.iter().map(|x| dot(*x, *x)).fold(0.0, f64::max).sqrt();
        let a0 = if longest > opts.max_step {
            opts.max_step / longest
        } else {
            1.0
        };
        let accepted = backtrack(a0, opts.max_halvings, |a| {
            for (&v, dv) in verts.iter().zip(&d) {
                trial[v as usize] = retract(sphere[v as usize], a, *dv);
            }
            prob.value(sphere, &trial)
                .filter(|&e1| armijo(e0, e1, a, slope))
        });
        let Some((_, e1)) = accepted else {
            // Restore the trial buffer; restart the memory once, else stop.
            for &v in verts {
                trial[v as usize] = sphere[v as usize];
            }
            if mem.is_empty() {
                break;
            }
            mem.clear();
            continue;
        };
        let old: Vec<[f64; 3]> = verts.iter().map(|&v| sphere[v as usize]).collect();
        for &v in verts {
            sphere[v as usize] = trial[v as usize];
        }
        let e1 = prob.accepted(sphere, &mut trial, e1);
        done += 1;
        let new_loc = prob.blocks(sphere, done, &loc);
        // Curvature pair, transported to the new tangent planes by projection.
        let mut s = Vec::with_capacity(verts.len());
        let mut y = Vec::with_capacity(verts.len());
        for (i, &v) in verts.iter().enumerate() {
            let p = sphere[v as usize];
            s.push(project([0, 1, 2].map(|t| p[t] - old[i][t]), p));
            let go = project(loc[i].grad, p);
            let gn = new_loc[i].grad;
            y.push([0, 1, 2].map(|t| gn[t] - go[t]));
        }
        mem.offer(s, y);
        loc = new_loc;
        let stop = prob.converged(e0, e1);
        e0 = e1;
        if stop {
            break;
        }
    }
    (e0, done)
}
