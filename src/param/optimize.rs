//! Block-coordinate Newton descent: one vertex at a time, two degrees of freedom in its tangent
//! plane, exact gradient and Hessian by forward-mode dual numbers, backtracking that refuses any
//! step which would flip (or degenerate) an incident spherical triangle or fail to decrease the
//! objective.
//!
//! Moving one vertex while its neighbours stay fixed keeps the map bijective as long as every
//! incident triangle stays positively oriented ([`star_positive`]: the admissible positions are
//! a convex cell containing the current position). Vertices of one colour class of a greedy
//! graph colouring ([`crate::mesh::colouring`]) share no face, so a class is relaxed in
//! parallel.

use super::closed_form::vertex_jet;
use super::flatten::Flatten;
use super::objective::{Objective, Params};
use crate::mesh::connectivity::Connectivity;
use crate::optim::dual::HyperDual2;
use crate::optim::eigen::sym2_eigen;
use crate::optim::tangent::lift;
use crate::sphere::spherical::tangent_frame;
use crate::sphere::star::star_positive;
use rayon::prelude::*;

/// Step halvings before a vertex gives up for this sweep (2^-30 ≈ 1e-9 of the Newton step).
const MAX_HALVINGS: usize = 30;
/// Longest tangent step of one update, a quarter radian: the tangent-plane lift distorts beyond.
const MAX_STEP: f64 = 0.25;
/// The accepted first trial is extended (step doubling) only when its actual decrease exceeds
/// the quadratic model's prediction by this factor, i.e. when the objective is flatter along the
/// step than its Hessian says, as next to a logarithmic barrier. On a locally quadratic objective
/// the ratio is 1 and doubling only costs an evaluation that fails: on `paper/bunny_hr` the
/// unconditional doubling tried 1.22 M extra evaluations of which 0.17 % succeeded; with the
/// test at 1.5 it tries 21 k and succeeds 1.9 k times (1.1 / 1.25 / 2.0 tried 104 k / 48 k /
/// 6 k), and the whole run went from 4.9–5.1 s to 3.9–4.3 s in the same period.
const EXTRAPOLATE_RATIO: f64 = 1.5;
/// Armijo sufficient-decrease constant.
const ARMIJO: f64 = 1e-4;

/// Unit sphere point `normalize(p + u t1 + w t2)` as dual numbers in (u, w) at (0, 0).
fn lifted(p: [f64; 3], t1: [f64; 3], t2: [f64; 3]) -> [HyperDual2; 3] {
    lift(p, t1, t2, HyperDual2::var(0.0, 0), HyperDual2::var(0.0, 1))
}

/// Value, gradient and Hessian of the objective of vertex `v` with respect to the coordinates
/// (u, w) of `normalize(p + u t1 + w t2)` at (0, 0), `(t1, t2)` = [`tangent_frame`] of p: in
/// closed form for the `exp` flattening ([`vertex_jet`]), by dual numbers for `chord`.
#[inline(always)]
pub(super) fn vertex_taylor(obj: &Objective, v: u32) -> HyperDual2 {
    if obj.params.flatten == Flatten::Exp {
        let p = obj.sphere[v as usize];
        vertex_jet(obj, v, tangent_frame(p))
    } else {
        vertex_taylor_dual(obj, v)
    }
}

/// [`vertex_taylor`] by forward-mode dual numbers through the whole flattening, for every
/// flattening: the reference the closed form is tested against.
#[inline(always)]
pub(super) fn vertex_taylor_dual(obj: &Objective, v: u32) -> HyperDual2 {
    let p = obj.sphere[v as usize];
    let (t1, t2) = tangent_frame(p);
    obj.vertex_local(v, lifted(p, t1, t2))
}

/// The objective of vertex `v` moved to `normalize(p + u t1 + w t2)` (for finite differences).
#[cfg(test)]
pub(crate) fn vertex_value_at(obj: &Objective, v: u32, u: f64, w: f64) -> f64 {
    let p = obj.sphere[v as usize];
    let (t1, t2) = tangent_frame(p);
    let q0 = [0, 1, 2].map(|i| p[i] + u * t1[i] + w * t2[i]);
    let n = (q0[0] * q0[0] + q0[1] * q0[1] + q0[2] * q0[2]).sqrt();
    obj.vertex(v, q0.map(|x| x / n))
}

/// Extra arc length allowed to a vertex just restored by a split (0.1 rad): it starts next to
/// its survivor, whose edges may sit exactly at [`MAX_ARC`](crate::sphere::star::MAX_ARC) (the optimizer pushes them there),
/// and every direction into the kernel can lengthen one of them by O(ε). The band up to 2.6 rad
/// is still far from the antipode, and later moves may only shorten such edges.
pub(super) const INSERT_ARC_SLACK: f64 = 0.1;

/// Outcome of one vertex update.
#[derive(Debug, Clone, Copy)]
pub(super) struct Step {
    /// New position (equal to the old one when no step was accepted).
    pub position: [f64; 3],
    /// Objective decrease achieved (≥ 0).
    pub decrease: f64,
}

/// Whether the processor runs the AVX2 + FMA builds of the hot loops ([`newton_step`] and the
/// projected Newton rounds' face terms). The detection is cached by the standard library.
#[cfg(target_arch = "x86_64")]
#[inline]
pub(crate) fn avx2_fma() -> bool {
    std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
}

/// One damped Newton step for vertex `v`, the line search starting at step `omega` (over-
/// relaxation). The Hessian is made positive definite by raising its eigenvalues to at least
/// 1e-8 × the largest magnitude.
///
/// On x86-64 processors with AVX2 and FMA the step runs as code compiled for them (detected at
/// run time, [`avx2_fma`]); the arithmetic is the same IEEE operations in the same
/// order (Rust never contracts a multiply and an add into an FMA), so the result is bit for bit
/// that of the baseline build, which a unit test checks.
#[inline]
pub(super) fn newton_step(obj: &Objective, v: u32, omega: f64) -> Step {
    #[cfg(target_arch = "x86_64")]
    if avx2_fma() {
        // SAFETY: the processor supports AVX2 and FMA (checked just above).
        return unsafe { newton_step_avx2(obj, v, omega) };
    }
    newton_step_body(obj, v, omega)
}

/// [`newton_step`] compiled for AVX2 + FMA (wider registers for the dual-number arithmetic
/// inlined into it).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
pub(crate) fn newton_step_avx2(obj: &Objective, v: u32, omega: f64) -> Step {
    newton_step_body(obj, v, omega)
}

/// [`newton_step`] without the dispatch (the baseline instruction set unless inlined into
/// [`newton_step_avx2`]).
#[inline(always)]
pub(crate) fn newton_step_body(obj: &Objective, v: u32, omega: f64) -> Step {
    let p = obj.sphere[v as usize];
    let (t1, t2) = tangent_frame(p);
    let e = if obj.params.flatten == Flatten::Exp {
        vertex_jet(obj, v, (t1, t2))
    } else {
        obj.vertex_local(v, lifted(p, t1, t2))
    };
    let e0 = e.v;
    let stay = Step {
        position: p,
        decrease: 0.0,
    };
    if !e0.is_finite() {
        return stay;
    }
    let g = e.g;
    let h = [[e.h[0], e.h[1]], [e.h[1], e.h[2]]];
    if g[0] == 0.0 && g[1] == 0.0 {
        return stay;
    }
    let (l1, l2, (v1x, v1y)) = sym2_eigen(h[0][0], 0.5 * (h[0][1] + h[1][0]), h[1][1]);
    let (v2x, v2y) = (-v1y, v1x);
    let floor = 1e-8 * l1.abs().max(l2.abs()).max(1e-300);
    let (m1, m2) = (l1.max(floor), l2.max(floor));
    let g1 = g[0] * v1x + g[1] * v1y;
    let g2 = g[0] * v2x + g[1] * v2y;
    let d = [
        -(g1 / m1) * v1x - (g2 / m2) * v2x,
        -(g1 / m1) * v1y - (g2 / m2) * v2y,
    ];
    let slope = g[0] * d[0] + g[1] * d[1];
    if slope >= 0.0 || !slope.is_finite() {
        return stay;
    }
    let len = (d[0] * d[0] + d[1] * d[1]).sqrt();
    let mut alpha = if len * omega > MAX_STEP {
        MAX_STEP / len
    } else {
        omega
    };
    let lift = |a: f64| {
        let q0 = [0, 1, 2].map(|i| p[i] + a * (d[0] * t1[i] + d[1] * t2[i]));
        let n = (q0[0] * q0[0] + q0[1] * q0[1] + q0[2] * q0[2]).sqrt();
        q0.map(|x| x / n)
    };
    let mut first = true;
    for _ in 0..MAX_HALVINGS {
        let q = lift(alpha);
        if star_positive(obj.conn, obj.sphere, v, p, q, 0.0) {
            let e1: f64 = obj.vertex(v, q);
            if e1.is_finite() && e1 <= e0 + ARMIJO * alpha * slope {
                let mut best = (q, e1);
                // Newton's step on a logarithmic barrier such as ln²(area ratio) only about
                // doubles the distance to the barrier: a vertex a hair from a great circle (a
                // fresh insertion) would need dozens of visits to move away. So when the first
                // trial is accepted and gained clearly more than the quadratic model predicts
                // (the barrier case), keep doubling the step while that still lowers the objective.
                let model = -slope * (alpha - 0.5 * alpha * alpha);
                if first && (e0 - e1) > EXTRAPOLATE_RATIO * model {
                    let mut a = alpha;
                    while 2.0 * a * len <= MAX_STEP {
                        a *= 2.0;
                        let q = lift(a);
                        if !star_positive(obj.conn, obj.sphere, v, p, q, 0.0) {
                            break;
                        }
                        let e2: f64 = obj.vertex(v, q);
                        if e2.is_nan() || e2 >= best.1 {
                            break;
                        }
                        best = (q, e2);
                    }
                }
                return Step {
                    position: best.0,
                    decrease: e0 - best.1,
                };
            }
        }
        first = false;
        alpha *= 0.5;
    }
    stay
}

/// One sweep over the colour classes, each class in parallel, visiting only the vertices
/// marked in `active`. Afterwards `active` marks the vertices worth visiting next time: those
/// whose step lowered the objective by more than `threshold`, and their neighbours (whose
/// objective changed with them). Returns the total objective decrease.
pub(super) fn sweep(
    params: &Params,
    conn: &Connectivity,
    sphere: &mut [[f64; 3]],
    classes: &[Vec<u32>],
    active: &mut Vec<bool>,
    threshold: f64,
    omega: f64,
) -> f64 {
    let mut total = 0.0;
    let mut next = vec![false; active.len()];
    for class in classes {
        let steps: Vec<(u32, Step)> = {
            let obj = Objective {
                params,
                conn,
                sphere,
            };
            let act: &[bool] = active;
            class
                .par_iter()
                .with_min_len(64)
                .filter(|&&v| act[v as usize])
                .map(|&v| (v, newton_step(&obj, v, omega)))
                .collect()
        };
        for (v, s) in steps {
            sphere[v as usize] = s.position;
            total += s.decrease;
            if s.decrease > threshold {
                next[v as usize] = true;
                for &f in conn.vertex_faces(v) {
                    for w in conn.face(f) {
                        next[w as usize] = true;
                    }
                }
            }
        }
    }
    *active = next;
    total
}
