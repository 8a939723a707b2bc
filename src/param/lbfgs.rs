//! Global stage of the finest level: limited-memory BFGS (Nocedal 1980; Liu & Nocedal 1989) on
//! all free sphere points at once, preconditioned by the block diagonal of the per-vertex 2×2
//! Hessians.
//!
//! Variables are per-vertex tangent-plane displacements; a step moves every vertex at once,
//! `p ← normalize(p + α d_p)`. Gradients are the per-vertex gradients of the total objective
//! (the objective restricted to a vertex's incident faces has the same gradient with respect to
//! that vertex as the total), computed by [`vertex_taylor`] in parallel together with the
//! vertex's 2×2 Hessian. Curvature pairs (s, y) are stored in ambient 3-D coordinates, projected
//! onto the tangent planes of the new points when they are stored (vector transport by
//! projection); the two-loop recursion works on these 3-D tangent fields and its result is
//! projected again. The initial inverse Hessian H0 is the inverse of the block-diagonal
//! Hessian made positive definite (eigenvalues replaced by their magnitudes, floored): it keeps
//! the local conditioning that makes the per-vertex Newton sweeps effective, and the stored
//! pairs add the low-frequency (long-range) curvature that Gauss–Seidel damps slowly.
//!
//! Line search: backtracking Armijo from α = 1 (capped so that no vertex moves more than
//! `MAX_STEP` = 0.25 radians), halving on every trial that fails the feasibility test — every live
//! spherical triangle strictly positive by the exact predicate, every edge shorter than
//! [`MAX_ARC`] or not longer than before (the rule of [`crate::sphere::star::star_positive`]) — or
//! fails to decrease enough. The loop itself (two-loop recursion, restart, line search,
//! curvature pairs) is the shared driver [`crate::optim::tangent::minimize`]; this file supplies
//! the objective, the feasibility test, the preconditioner refresh and the held-out vertices'
//! Newton steps. Every reduction that changes the result is a fixed-order sum
//! (faces in fixed chunks summed in chunk order), so the output does not depend on the thread
//! count.

use super::objective::{Objective, Params};
use super::optimize::{sweep, vertex_taylor};
use crate::mesh::connectivity::Connectivity;
use crate::optim::dual::Dual2;
use crate::optim::tangent::{lift, minimize, TangentBlock, TangentLbfgs, TangentProblem};
use crate::optim::vector::dot;
use crate::sphere::spherical::{orientation, tangent_frame};
use crate::sphere::star::MAX_ARC;
use rayon::prelude::*;

/// Largest tangent displacement of any vertex in one line-search trial, a quarter radian (the
/// per-vertex Newton step's bound: the tangent-plane lift distorts beyond).
const MAX_STEP: f64 = 0.25;
/// Step halvings before the line search gives up (2^-40 ≈ 1e-12 of the first trial).
const MAX_HALVINGS: usize = 40;
/// Faces per chunk of the fixed-order objective sum: large enough to amortize the parallel
/// overhead, and fixed so that the sum's rounding does not depend on the thread count.
const CHUNK: usize = 1024;

/// Iterations between refreshes of the block preconditioner's Hessians; in between only
/// gradients are computed (first-order duals, about a third of the cost) and the blocks are
/// reused in the new tangent frames. A stale preconditioner only changes H0, which L-BFGS
/// corrects through its curvature pairs; on `paper/bunny_hr` refreshing every iteration cost
/// 45 % more gradient time for no lower energy.
const PRECOND_REFRESH: usize = 10;

/// Options of [`lbfgs`].
#[derive(Debug, Clone, Copy)]
pub(super) struct LbfgsOptions {
    /// Iteration cap.
    pub max_iters: usize,
    /// Stored curvature pairs (the "m" of L-BFGS).
    pub memory: usize,
    /// Stop when the relative objective decrease of an iteration stays below this for
    /// `patience` consecutive iterations.
    pub tol: f64,
    /// See `tol`.
    pub patience: usize,
    /// Over-relaxation of the Newton steps of the held-out vertices.
    pub omega: f64,
}

/// Objective total over `faces`, summed in fixed chunks combined in chunk order (deterministic).
pub(super) fn total_objective_fixed(obj: &Objective, faces: &[u32]) -> f64 {
    let parts: Vec<f64> = faces
        .par_chunks(CHUNK)
        .map(|ch| {
            ch.iter()
                .map(|&f| {
                    let p = obj.conn.face(f).map(|v| obj.sphere[v as usize]);
                    obj.face::<f64>(f, p)
                })
                .sum::<f64>()
        })
        .collect();
    parts.iter().sum()
}

/// Gradient and positive-definite Hessian block of vertex `v` (second-order duals).
fn local(obj: &Objective, v: u32) -> TangentBlock {
    let p = obj.sphere[v as usize];
    let (t1, t2) = tangent_frame(p);
    let e = vertex_taylor(obj, v);
    TangentBlock::new(e.g, e.h, t1, t2)
}

/// Gradients only (first-order duals), keeping the preconditioner blocks of `old` (their
/// frames are re-taken at the new points, so a block acts in the new tangent plane).
fn gradients(obj: &Objective, verts: &[u32], old: &[TangentBlock]) -> Vec<TangentBlock> {
    verts
        .par_iter()
        .zip(old)
        .with_min_len(256)
        .map(|(&v, o)| {
            let p = obj.sphere[v as usize];
            let (t1, t2) = tangent_frame(p);
            let q = lift(p, t1, t2, Dual2::var(0.0, 0), Dual2::var(0.0, 1));
            let e: Dual2 = obj.vertex_local(v, q);
            TangentBlock::with_inverse(e.g, o.inv, t1, t2)
        })
        .collect()
}

fn derivatives(obj: &Objective, verts: &[u32]) -> Vec<TangentBlock> {
    verts
        .par_iter()
        .with_min_len(256)
        .map(|&v| local(obj, v))
        .collect()
}

/// Is the trial map admissible: every face of `faces` strictly positive (exact predicate) and
/// every edge shorter than [`MAX_ARC`] or not longer than in `old`.
pub(crate) fn feasible(
    conn: &Connectivity,
    old: &[[f64; 3]],
    trial: &[[f64; 3]],
    faces: &[u32],
) -> bool {
    let min_dot = MAX_ARC.cos();
    faces.par_chunks(CHUNK).all(|ch| {
        ch.iter().all(|&f| {
            let c = conn.face(f);
            let p = c.map(|v| trial[v as usize]);
            (0..3).all(|k| {
                let (a, b) = (c[k] as usize, c[(k + 1) % 3] as usize);
                let d = dot(trial[a], trial[b]);
                d > min_dot || d >= dot(old[a], old[b])
            }) && orientation(p[0], p[1], p[2]) > 0
        })
    })
}

/// The global stage as a problem of the shared driver.
struct Global<'a> {
    params: &'a Params<'a>,
    conn: &'a Connectivity,
    verts: &'a [u32],
    faces: &'a [u32],
    frozen: &'a [Vec<u32>],
    opts: &'a LbfgsOptions,
    history: Vec<f64>,
    quiet: usize,
}

impl TangentProblem for Global<'_> {
    fn value(&mut self, current: &[[f64; 3]], trial: &[[f64; 3]]) -> Option<f64> {
        feasible(self.conn, current, trial, self.faces).then(|| {
            total_objective_fixed(
                &Objective {
                    params: self.params,
                    conn: self.conn,
                    sphere: trial,
                },
                self.faces,
            )
        })
    }

    fn blocks(
        &mut self,
        sphere: &[[f64; 3]],
        accepted: usize,
        old: &[TangentBlock],
    ) -> Vec<TangentBlock> {
        let obj = Objective {
            params: self.params,
            conn: self.conn,
            sphere,
        };
        if accepted.is_multiple_of(PRECOND_REFRESH) {
            derivatives(&obj, self.verts)
        } else {
            gradients(&obj, self.verts, old)
        }
    }

    /// The vertices held out of the L-BFGS variables (stiff guard) take one Newton step each.
    fn accepted(&mut self, sphere: &mut [[f64; 3]], trial: &mut [[f64; 3]], e1: f64) -> f64 {
        let mut e1 = e1;
        let frozen = self.frozen;
        if !frozen.is_empty() {
            let mut act = vec![false; sphere.len()];
            for c in frozen {
                for &v in c {
                    act[v as usize] = true;
                }
            }
            e1 -= sweep(
                self.params,
                self.conn,
                sphere,
                frozen,
                &mut act,
                0.0,
                self.opts.omega,
            );
            for &v in self.verts {
                trial[v as usize] = sphere[v as usize];
            }
            for c in frozen {
                for &v in c {
                    trial[v as usize] = sphere[v as usize];
                }
            }
        }
        e1
    }

    fn converged(&mut self, e0: f64, e1: f64) -> bool {
        let rel = (e0 - e1) / e0.abs().max(1e-300);
        self.history.push(e1);
        if rel < self.opts.tol {
            self.quiet += 1;
            self.quiet >= self.opts.patience
        } else {
            self.quiet = 0;
            false
        }
    }
}

/// Runs L-BFGS on the vertices `verts` (all other vertices fixed) over the objective of `params`
/// restricted to `faces` (which must contain every face around every vertex of `verts`).
/// `frozen` are colour classes of vertices held out of the variables: after each accepted
/// iteration they take one Newton step each ([`sweep`], over-relaxation `opts.omega`), class by
/// class; their moves become part of the next curvature pair (a secant pair stays valid for any
/// displacement). Returns the objective after each iteration (the first entry before any).
pub(super) fn lbfgs(
    params: &Params,
    conn: &Connectivity,
    sphere: &mut [[f64; 3]],
    verts: &[u32],
    faces: &[u32],
    frozen: &[Vec<u32>],
    opts: &LbfgsOptions,
) -> Vec<f64> {
    let e0 = total_objective_fixed(
        &Objective {
            params,
            conn,
            sphere,
        },
        faces,
    );
    if verts.is_empty() || !e0.is_finite() {
        return vec![e0];
    }
    let mut prob = Global {
        params,
        conn,
        verts,
        faces,
        frozen,
        opts,
        history: vec![e0],
        quiet: 0,
    };
    let driver = TangentLbfgs {
        max_iters: opts.max_iters,
        memory: opts.memory,
        max_step: MAX_STEP,
        max_halvings: MAX_HALVINGS,
    };
    minimize(&driver, &mut prob, sphere, verts, e0);
    prob.history
}
