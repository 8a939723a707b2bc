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
//! [`MAX_ARC`] or not longer than before (the rule of [`super::optimize::star_positive`]) — or
//! fails to decrease enough. Every reduction that changes the result is a fixed-order sum
//! (faces in fixed chunks summed in chunk order), so the output does not depend on the thread
//! count.

use super::hyperdual::{Dual2, HyperDual2};
use super::objective::{Objective, Params};
use super::optimize::{lift, sweep, sym2_eigen, vertex_taylor, MAX_ARC};
use crate::mesh::connectivity::Connectivity;
use crate::sphere::spherical::{orientation, tangent_frame};
use rayon::prelude::*;

/// Largest tangent displacement of any vertex in one line-search trial, a quarter radian (the
/// per-vertex Newton step's bound: the tangent-plane lift distorts beyond).
const MAX_STEP: f64 = 0.25;
/// Armijo sufficient-decrease constant (the usual 1e-4: accept nearly any decrease).
const ARMIJO: f64 = 1e-4;
/// Step halvings before the line search gives up (2^-40 ≈ 1e-12 of the first trial).
const MAX_HALVINGS: usize = 40;
/// Faces per chunk of the fixed-order objective sum: large enough to amortize the parallel
/// overhead, and fixed so that the sum's rounding does not depend on the thread count.
const CHUNK: usize = 1024;
/// Eigenvalue floor of the block preconditioner, relative to the block's largest magnitude:
/// a block with a (near-)zero curvature direction would otherwise ask that vertex for a huge
/// move and cap the common step α of all vertices.
const EIGEN_FLOOR: f64 = 1e-3;

/// Iterations between refreshes of the block preconditioner's Hessians; in between only
/// gradients are computed (first-order duals, about a third of the cost) and the blocks are
/// reused in the new tangent frames. A stale preconditioner only changes H0, which L-BFGS
/// corrects through its curvature pairs; on `paper/bunny_hr` refreshing every iteration cost
/// 45 % more gradient time for no lower energy.
const PRECOND_REFRESH: usize = 10;

/// Options of [`lbfgs`].
#[derive(Debug, Clone, Copy)]
pub struct LbfgsOptions {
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

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Projection of `a` onto the tangent plane at unit `p`.
fn project(a: [f64; 3], p: [f64; 3]) -> [f64; 3] {
    let t = dot(a, p);
    [a[0] - t * p[0], a[1] - t * p[1], a[2] - t * p[2]]
}

/// Fixed-order dot product of two tangent fields.
fn field_dot(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    a.iter().zip(b).map(|(x, y)| dot(*x, *y)).sum()
}

/// Objective total over `faces`, summed in fixed chunks combined in chunk order (deterministic).
pub fn total_objective_fixed(obj: &Objective, faces: &[u32]) -> f64 {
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

/// Per-vertex derivatives: ambient gradient and the preconditioner block.
struct Local {
    /// Gradient as a tangent vector `g_u t1 + g_w t2`.
    grad: [f64; 3],
    /// Tangent frame of the point.
    t1: [f64; 3],
    t2: [f64; 3],
    /// Inverse of the positive-definite 2×2 block in the frame: `[a, b, c]` = [[a, b], [b, c]].
    inv: [f64; 3],
}

fn local(obj: &Objective, v: u32) -> Local {
    let p = obj.sphere[v as usize];
    let (t1, t2) = tangent_frame(p);
    let e: HyperDual2 = vertex_taylor(obj, v);
    let g = e.g;
    let (a, b, c) = (e.h[0], e.h[1], e.h[2]);
    // Eigen-decomposition, eigenvalues replaced by max(|λ|, floor): the modified block is
    // positive definite and keeps the scale of the true curvature.
    let (l1, l2, (x, y)) = sym2_eigen(a, b, c);
    let top = l1.abs().max(l2.abs());
    let floor = (EIGEN_FLOOR * top).max(1e-300);
    let (m1, m2) = (l1.abs().max(floor), l2.abs().max(floor));
    // H⁻¹ = v1 v1ᵀ / m1 + v2 v2ᵀ / m2 with v1 = (x, y), v2 = (−y, x).
    let inv = [
        x * x / m1 + y * y / m2,
        x * y / m1 - x * y / m2,
        y * y / m1 + x * x / m2,
    ];
    let ok = g[0].is_finite() && g[1].is_finite() && inv.iter().all(|t| t.is_finite());
    let (g, inv) = if ok { (g, inv) } else { ([0.0; 2], [0.0; 3]) };
    Local {
        grad: [0, 1, 2].map(|i| g[0] * t1[i] + g[1] * t2[i]),
        t1,
        t2,
        inv,
    }
}

/// Gradients only (first-order duals), keeping the preconditioner blocks of `old` (their
/// frames are re-taken at the new points, so a block acts in the new tangent plane).
fn gradients(obj: &Objective, verts: &[u32], old: &[Local]) -> Vec<Local> {
    verts
        .par_iter()
        .zip(old)
        .with_min_len(256)
        .map(|(&v, o)| {
            let p = obj.sphere[v as usize];
            let (t1, t2) = tangent_frame(p);
            let q = lift(p, t1, t2, Dual2::var(0.0, 0), Dual2::var(0.0, 1));
            let e: Dual2 = obj.vertex_local(v, q);
            let g = if e.g[0].is_finite() && e.g[1].is_finite() {
                e.g
            } else {
                [0.0; 2]
            };
            Local {
                grad: [0, 1, 2].map(|i| g[0] * t1[i] + g[1] * t2[i]),
                t1,
                t2,
                inv: o.inv,
            }
        })
        .collect()
}

fn derivatives(obj: &Objective, verts: &[u32]) -> Vec<Local> {
    verts
        .par_iter()
        .with_min_len(256)
        .map(|&v| local(obj, v))
        .collect()
}

/// Applies the block preconditioner H0 to a tangent field.
fn precondition(loc: &[Local], q: &[[f64; 3]]) -> Vec<[f64; 3]> {
    loc.iter()
        .zip(q)
        .map(|(l, &q)| {
            let (qu, qw) = (dot(q, l.t1), dot(q, l.t2));
            let du = l.inv[0] * qu + l.inv[1] * qw;
            let dw = l.inv[1] * qu + l.inv[2] * qw;
            [0, 1, 2].map(|i| du * l.t1[i] + dw * l.t2[i])
        })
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

/// Runs L-BFGS on the vertices `verts` (all other vertices fixed) over the objective of `params`
/// restricted to `faces` (which must contain every face around every vertex of `verts`).
/// `frozen` are colour classes of vertices held out of the variables: after each accepted
/// iteration they take one Newton step each ([`sweep`], over-relaxation `opts.omega`), class by
/// class; their moves become part of the next curvature pair (a secant pair stays valid for any
/// displacement). Returns the objective after each iteration (the first entry before any).
pub fn lbfgs(
    params: &Params,
    conn: &Connectivity,
    sphere: &mut [[f64; 3]],
    verts: &[u32],
    faces: &[u32],
    frozen: &[Vec<u32>],
    opts: &LbfgsOptions,
) -> Vec<f64> {
    let n = verts.len();
    let mut e0 = total_objective_fixed(
        &Objective {
            params,
            conn,
            sphere,
        },
        faces,
    );
    let mut history = vec![e0];
    if n == 0 || !e0.is_finite() {
        return history;
    }
    let mut loc = derivatives(
        &Objective {
            params,
            conn,
            sphere,
        },
        verts,
    );
    let mut s_mem: Vec<Vec<[f64; 3]>> = Vec::new();
    let mut y_mem: Vec<Vec<[f64; 3]>> = Vec::new();
    let mut rho_mem: Vec<f64> = Vec::new();
    let mut trial = sphere.to_vec();
    let mut quiet = 0;
    let mut iter = 0usize;
    for _ in 0..opts.max_iters {
        let g: Vec<[f64; 3]> = loc.iter().map(|l| l.grad).collect();
        // Two-loop recursion: d = −H g.
        let mut q = g.clone();
        let k = s_mem.len();
        let mut alpha = vec![0.0; k];
        for i in (0..k).rev() {
            alpha[i] = rho_mem[i] * field_dot(&s_mem[i], &q);
            for (qv, yv) in q.iter_mut().zip(&y_mem[i]) {
                for t in 0..3 {
                    qv[t] -= alpha[i] * yv[t];
                }
            }
        }
        let mut r = precondition(&loc, &q);
        for i in 0..k {
            let beta = rho_mem[i] * field_dot(&y_mem[i], &r);
            for (rv, sv) in r.iter_mut().zip(&s_mem[i]) {
                for t in 0..3 {
                    rv[t] += (alpha[i] - beta) * sv[t];
                }
            }
        }
        let mut d: Vec<[f64; 3]> = r
            .iter()
            .zip(verts)
            .map(|(&x, &v)| project(x, sphere[v as usize]).map(|t| -t))
            .collect();
        let mut slope = field_dot(&g, &d);
        if slope >= 0.0 || !slope.is_finite() {
            if k == 0 {
                break;
            }
            // Not a descent direction: restart from the preconditioned gradient.
            s_mem.clear();
            y_mem.clear();
            rho_mem.clear();
            d = precondition(&loc, &g)
                .iter()
                .zip(verts)
                .map(|(&x, &v)| project(x, sphere[v as usize]).map(|t| -t))
                .collect();
            slope = field_dot(&g, &d);
            if slope >= 0.0 || !slope.is_finite() {
                break;
            }
        }
        let longest = d.iter().map(|x| dot(*x, *x)).fold(0.0, f64::max).sqrt();
        let mut a = if longest > MAX_STEP {
            MAX_STEP / longest
        } else {
            1.0
        };
        let mut accepted = None;
        for _ in 0..MAX_HALVINGS {
            for (&v, dv) in verts.iter().zip(&d) {
                let p = sphere[v as usize];
                let q0 = [0, 1, 2].map(|i| p[i] + a * dv[i]);
                let nq = dot(q0, q0).sqrt();
                trial[v as usize] = q0.map(|x| x / nq);
            }
            if feasible(conn, sphere, &trial, faces) {
                let e1 = total_objective_fixed(
                    &Objective {
                        params,
                        conn,
                        sphere: &trial,
                    },
                    faces,
                );
                if e1.is_finite() && e1 <= e0 + ARMIJO * a * slope {
                    accepted = Some(e1);
                    break;
                }
            }
            a *= 0.5;
        }
        let Some(e1) = accepted else {
            // Restore the trial buffer; restart the memory once, else stop.
            for &v in verts {
                trial[v as usize] = sphere[v as usize];
            }
            if s_mem.is_empty() {
                break;
            }
            s_mem.clear();
            y_mem.clear();
            rho_mem.clear();
            continue;
        };
        let old: Vec<[f64; 3]> = verts.iter().map(|&v| sphere[v as usize]).collect();
        for &v in verts {
            sphere[v as usize] = trial[v as usize];
        }
        // The vertices held out of the L-BFGS variables (stiff guard) take one Newton step each.
        let mut e1 = e1;
        if !frozen.is_empty() {
            let mut act = vec![false; sphere.len()];
            for c in frozen {
                for &v in c {
                    act[v as usize] = true;
                }
            }
            e1 -= sweep(params, conn, sphere, frozen, &mut act, 0.0, opts.omega);
            for &v in verts {
                trial[v as usize] = sphere[v as usize];
            }
            for c in frozen {
                for &v in c {
                    trial[v as usize] = sphere[v as usize];
                }
            }
        }
        iter += 1;
        let obj = Objective {
            params,
            conn,
            sphere,
        };
        let new_loc = if iter.is_multiple_of(PRECOND_REFRESH) {
            derivatives(&obj, verts)
        } else {
            gradients(&obj, verts, &loc)
        };
        // Curvature pair, transported to the new tangent planes by projection.
        let mut s = Vec::with_capacity(n);
        let mut y = Vec::with_capacity(n);
        for (i, &v) in verts.iter().enumerate() {
            let p = sphere[v as usize];
            let sv = [0, 1, 2].map(|t| p[t] - old[i][t]);
            s.push(project(sv, p));
            let go = project(loc[i].grad, p);
            let gn = new_loc[i].grad;
            y.push([0, 1, 2].map(|t| gn[t] - go[t]));
        }
        let sy = field_dot(&s, &y);
        let (ss, yy) = (field_dot(&s, &s), field_dot(&y, &y));
        if sy > 1e-12 * (ss * yy).sqrt() {
            if s_mem.len() == opts.memory {
                s_mem.remove(0);
                y_mem.remove(0);
                rho_mem.remove(0);
            }
            s_mem.push(s);
            y_mem.push(y);
            rho_mem.push(1.0 / sy);
        }
        loc = new_loc;
        let rel = (e0 - e1) / e0.abs().max(1e-300);
        e0 = e1;
        history.push(e1);
        if rel < opts.tol {
            quiet += 1;
            if quiet >= opts.patience {
                break;
            }
        } else {
            quiet = 0;
        }
    }
    history
}
