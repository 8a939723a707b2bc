//! Untangling of the warp's targets: from the target points themselves (a map that flips a few
//! dozen of B's triangles), a nearby map with every triangle strictly positive.
//!
//! Why: the warp ψ is smooth and fold-free on the samples, yet the targets t_v = ψ(R s_B,v) flip
//! 15–55 of B's spherical triangles on the shared pose pairs: large, thin ones (edges up to
//! 1.4 rad in B's map), since B's map composed with ψ is not piecewise linear and the
//! great-circle triangle through three warped vertices turns over where ψ bends its sides. The
//! targets are what the registration achieved (scored on their own they are as good as the
//! warp), so the bijective map should equal them wherever possible and deviate only around the
//! flips. Moving from the rigid map towards the targets by flip-free moves (the homotopy of
//! `super::project`, or flip-free descent on the energy below) stalls where a dense cluster of
//! B's vertices (a leg) must travel 0.7 rad through a fan of thin triangles, and leaves whole
//! regions behind; untangling starts at the targets and only repairs.
//!
//! Reference: V. Garanzha, I. Kaporin, L. Kudryavtseva, F. Protais, N. Ray & D. Sokolov,
//! "Foldover-free maps in 50 lines of code", ACM TOG 40(4) 2021 (the regularized barrier χ and the
//! ε continuation, section 3 and Algorithm 1).
//!
//! Every triangle f is flattened with a sign: for the spherical triangle (a, b, c), the planar
//! edge matrix [[m00, m01], [0, m11]] with m00 = |b − a|, m01 = (b − a)·(c − a)/m00 (the chord
//! triangle) and m11 = 3 det[a, b, c] / (|a + b + c| m00) (the chord triangle's extent across
//! its first side measured perpendicular to its centroid direction): positive exactly when
//! det[a, b, c] > 0, i.e. when the spherical triangle is positively oriented, and smooth through
//! zero, where the flattenings of the parametrizer (which see only lengths and angles) are not.
//! J_f = M(x_f) M(T_f)⁻¹ maps the reference T_f (the target triangle; a flipped one by its
//! mirror image, a degenerate one by the equilateral triangle of its mean side) to the current
//! triangle, D = det J, and
//!
//! F_ε(x) = (1/#V) Σ_v |x_v − t_v|² / h_v² + (μ/#F) Σ_f [ (‖J_f‖² + D_f² + 1) / (2 χ(D_f, ε)) − 2 ],
//!
//! with χ(D, ε) = D for D ≥ ε and ε² / (2ε − D) below (C¹ at ε, → ε²/|D| as D → −∞). The data
//! term measures each vertex's distance to its target in units of h_v, the mean arc length of
//! its target edges ([`data_weights`]; a vertex one edge away costs 1 everywhere, so the spread of
//! a compromise is counted in rings of the mesh, not in radians). The face term is the
//! conformal plus area energy of Garanzha et al. (‖J‖²/D and (D² + 1)/D, each ≥ 2 with equality
//! at a rotation), finite and smooth for every configuration thanks to χ; ε is kept at most
//! `EPS_MAX` so that a triangle equal to its reference (D = 1) sees the exact energy, whose
//! gradient vanishes there: every vertex whose faces all match their targets is stationary.
//!
//! Minimization: only the vertices within `REGION_RINGS` rings of the flipped faces move (the
//! rest stays exactly at the targets); preconditioned L-BFGS on their tangent-plane displacements
//! (the block-diagonal 2×2 Hessians by forward-mode dual numbers as H0, curvature pairs
//! transported by projection: the shared driver `crate::optim::tangent`, as in the parametrizer's
//! global stage) with an Armijo line search (no feasibility test: F_ε is defined everywhere), one
//! run per ε round. Between rounds ε
//! shrinks by the rule of Garanzha et al. (Algorithm 1, with their χ = (D + √(ε² + D²))/2): with
//! σ = max(1 − F_new/F_old, 0.1) and m = (1 − σ) χ(D_min, ε), ε ← 2 √(m (m − D_min)) while
//! D_min < m. The rounds stop as soon as every triangle is strictly positive by the exact
//! orientation test; if the region is too tight it is widened (twice the rings, up to
//! `MAX_RINGS`). Measured per-vertex Newton sweeps instead of L-BFGS stalled on fans of thin
//! triangles (horse-05 with a degree-12 warp step: 6–10 flips left after 30 rounds).
//!
//! Everything is sequential or per-vertex parallel with fixed-order sums, so the result does not
//! depend on the thread count.

use crate::mesh::connectivity::Connectivity;
use crate::optim::dual::{HyperDual2, Scalar};
use crate::optim::tangent::{lift, minimize, TangentBlock, TangentLbfgs, TangentProblem};
use crate::optim::vector::dot;
use crate::sphere::spherical::{arc, orientation, tangent_frame};
use rayon::prelude::*;
use serde::Serialize;

/// Step halvings of the line search (2^-30 ≈ 1e-9 of the first trial).
const MAX_HALVINGS: usize = 30;
/// Longest tangent step of one update, radians (as in the parametrizer).
const MAX_STEP: f64 = 0.25;
/// Rings of vertices around the flipped faces that the untangling moves first (the rest stays
/// at the targets).
pub(crate) const REGION_RINGS: usize = 4;
/// Widest region, in rings.
pub(crate) const MAX_RINGS: usize = 32;
/// Curvature pairs of the L-BFGS.
pub(crate) const MEMORY: usize = 8;
/// Largest ε: the regularized χ replaces D only below ε, so ε below the reference's
/// determinant 1 leaves every triangle that is at least half its reference area on the exact
/// barrier (and a triangle equal to its reference exactly stationary).
pub(crate) const EPS_MAX: f64 = 0.5;

pub(crate) use super::options::UntangleOptions;

/// Outcome of [`untangle`].
#[derive(Debug, Clone, Serialize)]
pub struct UntangleStats {
    /// Faces flipped or degenerate at the targets (exact test).
    pub target_flips: usize,
    /// Faces flipped or degenerate at the end (0 on success).
    pub flips: usize,
    /// ε rounds run.
    pub rounds: usize,
    /// L-BFGS iterations run, over all rounds.
    pub iterations: usize,
    /// Vertices free to move (the rest stays at the targets).
    pub region: usize,
}

/// Signed chord flattening (see the module documentation): `(m00, m01, m11)`.
#[inline]
fn flatten<V: Scalar>(p: [[V; 3]; 3]) -> (V, V, V) {
    let sub = |a: [V; 3], b: [V; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    let dot = |a: [V; 3], b: [V; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let cross = |a: [V; 3], b: [V; 3]| {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    };
    let e1 = sub(p[1], p[0]);
    let e2 = sub(p[2], p[0]);
    let l1 = dot(e1, e1).sqrt();
    let det = dot(p[0], cross(p[1], p[2]));
    let s = [
        p[0][0] + p[1][0] + p[2][0],
        p[0][1] + p[1][1] + p[2][1],
        p[0][2] + p[1][2] + p[2][2],
    ];
    let sn = dot(s, s).sqrt();
    (l1, dot(e1, e2) / l1, det * 3.0 / (sn * l1))
}

/// The untangling problem.
struct Problem<'a> {
    conn: &'a Connectivity,
    targets: &'a [[f64; 3]],
    /// Data weights 1 / (#V h_v²).
    data_w: &'a [f64],
    /// Inverse reference edge matrices [i00, i01, i11] per face slot.
    inv: Vec<[f64; 3]>,
    /// μ / #F.
    face_w: f64,
}

impl Problem<'_> {
    /// Energy of face f at the points p.
    #[inline]
    fn face<V: Scalar>(&self, f: u32, p: [[V; 3]; 3], eps: f64) -> V {
        let (m00, m01, m11) = flatten(p);
        let [i00, i01, i11] = self.inv[f as usize];
        let k00 = m00 * i00;
        let k01 = m00 * i01 + m01 * i11;
        let k11 = m11 * i11;
        let tr = k00 * k00 + k01 * k01 + k11 * k11;
        let d = k00 * k11;
        let chi = if d.re() >= eps {
            d
        } else {
            // ε² / (2ε − D): value ε and slope 1 at D = ε (C¹), → ε²/|D| as D → −∞.
            (V::cst(2.0 * eps) - d).recip() * (eps * eps)
        };
        ((tr + d * d + 1.0) / (chi * 2.0) - 2.0) * self.face_w
    }

    /// Energy of vertex v at pv (neighbours at `sphere`).
    #[inline]
    fn local<V: Scalar>(&self, sphere: &[[f64; 3]], v: u32, pv: [V; 3], eps: f64) -> V {
        let t = self.targets[v as usize];
        let mut e = (V::cst(1.0) - (pv[0] * t[0] + pv[1] * t[1] + pv[2] * t[2]))
            * (2.0 * self.data_w[v as usize]);
        for &f in self.conn.vertex_faces(v) {
            let c = self.conn.face(f);
            let p = c.map(|w| {
                if w == v {
                    pv
                } else {
                    sphere[w as usize].map(V::cst)
                }
            });
            e += self.face(f, p, eps);
        }
        e
    }

    /// det J of face f.
    fn det(&self, sphere: &[[f64; 3]], f: u32) -> f64 {
        let (m00, _, m11) = flatten(self.conn.face(f).map(|w| sphere[w as usize]));
        let [i00, _, i11] = self.inv[f as usize];
        m00 * i00 * m11 * i11
    }
}

/// Inverse of the reference edge matrix of the target triangle p: its signed chord flattening,
/// with m11 replaced by |m11| (a flipped target is replaced by its mirror image) and a degenerate
/// one by the equilateral triangle of the same mean side.
fn reference_inverse(p: [[f64; 3]; 3]) -> [f64; 3] {
    let (a, b, c) = flatten(p);
    let (a, b, c) = if a > 0.0 && c.abs() > 1e-12 * a {
        (a, b, c.abs())
    } else {
        let l = ((arc(p[0], p[1]) + arc(p[1], p[2]) + arc(p[2], p[0])) / 3.0).max(1e-9);
        (l, 0.5 * l, 0.5 * 3f64.sqrt() * l)
    };
    [1.0 / a, -b / (a * c), 1.0 / c]
}

/// Data weights 1 / (#V h_v²), h_v the mean arc length of the target edges at v (see the module
/// documentation); a zero mean length (all neighbours on one target point) is bounded by 1e-9
/// rad instead of dividing by zero.
pub fn data_weights(conn: &Connectivity, targets: &[[f64; 3]]) -> Vec<f64> {
    let nv = targets.len();
    let mut len_sum = vec![0.0; nv];
    let mut len_cnt = vec![0u32; nv];
    for (_, c) in conn.live_face_list() {
        for i in 0..3 {
            let (a, b) = (c[i] as usize, c[(i + 1) % 3] as usize);
            let l = arc(targets[a], targets[b]);
            len_sum[a] += l;
            len_sum[b] += l;
            len_cnt[a] += 1;
            len_cnt[b] += 1;
        }
    }
    (0..nv)
        .map(|v| {
            let h = len_sum[v] / len_cnt[v].max(1) as f64;
            1.0 / (nv as f64 * h.max(1e-9).powi(2))
        })
        .collect()
}

/// Faces not strictly positive (exact test).
fn flipped(conn: &Connectivity, sphere: &[[f64; 3]]) -> Vec<u32> {
    conn.live_face_list()
        .into_iter()
        .filter(|(_, c)| {
            let p = c.map(|w| sphere[w as usize]);
            orientation(p[0], p[1], p[2]) <= 0
        })
        .map(|(f, _)| f)
        .collect()
}

impl Problem<'_> {
    /// Gradient and positive-definite Hessian block of every vertex of `verts` (second-order
    /// duals in the tangent coordinates, the inverse block floored at 1e-3 of its largest
    /// eigenvalue magnitude).
    fn derivatives(&self, sphere: &[[f64; 3]], verts: &[u32], eps: f64) -> Vec<TangentBlock> {
        verts
            .par_iter()
            .with_min_len(64)
            .map(|&v| {
                let p = sphere[v as usize];
                let (t1, t2) = tangent_frame(p);
                let pv = lift(p, t1, t2, HyperDual2::var(0.0, 0), HyperDual2::var(0.0, 1));
                let e = self.local(sphere, v, pv, eps);
                TangentBlock::new(e.g, e.h, t1, t2)
            })
            .collect()
    }

    /// Energy over the data of `verts` and the faces `faces`, in fixed order.
    fn region_energy(&self, sphere: &[[f64; 3]], verts: &[u32], faces: &[u32], eps: f64) -> f64 {
        let mut e = 0.0;
        for &v in verts {
            let (x, t) = (sphere[v as usize], self.targets[v as usize]);
            e += (1.0 - dot(x, t)) * 2.0 * self.data_w[v as usize];
        }
        for &f in faces {
            e += self.face::<f64>(f, self.conn.face(f).map(|w| sphere[w as usize]), eps);
        }
        e
    }
}

/// One ε round as a problem of the shared L-BFGS driver.
struct Round<'a> {
    prob: &'a Problem<'a>,
    verts: &'a [u32],
    faces: &'a [u32],
    eps: f64,
}

impl TangentProblem for Round<'_> {
    fn value(&mut self, _current: &[[f64; 3]], trial: &[[f64; 3]]) -> Option<f64> {
        Some(
            self.prob
                .region_energy(trial, self.verts, self.faces, self.eps),
        )
    }

    fn blocks(&mut self, sphere: &[[f64; 3]], _: usize, _: &[TangentBlock]) -> Vec<TangentBlock> {
        self.prob.derivatives(sphere, self.verts, self.eps)
    }

    fn converged(&mut self, e0: f64, e1: f64) -> bool {
        (e0 - e1) / e0.abs().max(1e-300) < 1e-6
    }
}

/// Preconditioned L-BFGS (memory [`MEMORY`]) on the vertices `verts` for `iters` iterations at
/// most, stopping when an iteration lowers the energy by less than 1e-6 (relative); returns the
/// energies before and after and the iterations run.
fn lbfgs_round(
    prob: &Problem,
    sphere: &mut [[f64; 3]],
    verts: &[u32],
    faces: &[u32],
    eps: f64,
    iters: usize,
) -> (f64, f64, usize) {
    let e_start = prob.region_energy(sphere, verts, faces, eps);
    let driver = TangentLbfgs {
        max_iters: iters,
        memory: MEMORY,
        max_step: MAX_STEP,
        max_halvings: MAX_HALVINGS,
    };
    let mut round = Round {
        prob,
        verts,
        faces,
        eps,
    };
    let (e_end, done) = minimize(&driver, &mut round, sphere, verts, e_start);
    (e_start, e_end, done)
}

/// The vertices within `rings` rings of the vertices of `faces`, sorted, and every face around
/// them.
fn region(conn: &Connectivity, faces: &[u32], rings: usize) -> (Vec<u32>, Vec<u32>) {
    let nv = conn.num_vertex_slots();
    let mut mark = vec![false; nv];
    let mut front: Vec<u32> = faces.iter().flat_map(|&f| conn.face(f)).collect();
    for &v in &front {
        mark[v as usize] = true;
    }
    let mut ring = Vec::new();
    for _ in 0..rings {
        let mut next = Vec::new();
        for &v in &front {
            conn.one_ring_into(v, &mut ring);
            for &w in &ring {
                if !mark[w as usize] {
                    mark[w as usize] = true;
                    next.push(w);
                }
            }
        }
        front = next;
    }
    let verts: Vec<u32> = (0..nv as u32).filter(|&v| mark[v as usize]).collect();
    let mut fmark = vec![false; conn.num_face_slots()];
    for &v in &verts {
        for &f in conn.vertex_faces(v) {
            fmark[f as usize] = true;
        }
    }
    let fs = (0..fmark.len() as u32)
        .filter(|&f| fmark[f as usize])
        .collect();
    (verts, fs)
}

/// Untangles `sphere` (on entry the targets, or any map near them) towards `targets` with data
/// weights `data_w` (see the module documentation).
pub fn untangle(
    conn: &Connectivity,
    sphere: &mut [[f64; 3]],
    targets: &[[f64; 3]],
    data_w: &[f64],
    opts: &UntangleOptions,
) -> UntangleStats {
    let (mu, rounds, iters) = (opts.weight, opts.rounds, opts.iterations);
    let faces = conn.live_face_list();
    let mut inv = vec![[0.0; 3]; conn.num_face_slots()];
    for &(f, c) in &faces {
        inv[f as usize] = reference_inverse(c.map(|w| targets[w as usize]));
    }
    let prob = Problem {
        conn,
        targets,
        data_w,
        inv,
        face_w: mu / faces.len().max(1) as f64,
    };
    let target_flips = flipped(conn, targets).len();
    let mut bad = flipped(conn, sphere);
    let mut total = 0;
    let mut round = 0;
    let mut rings = REGION_RINGS;
    let mut region_size = 0;
    // A region too tight for the flips to resolve is widened (twice as many rings, ε from the
    // start again), up to MAX_RINGS.
    while !bad.is_empty() && rings <= MAX_RINGS && round < rounds {
        let (verts, rfaces) = region(conn, &bad, rings);
        region_size = region_size.max(verts.len());
        let mut eps = EPS_MAX;
        let mut attempt = 0;
        while !bad.is_empty() && round < rounds && attempt < rounds.div_ceil(2) {
            round += 1;
            attempt += 1;
            let (e_old, e_new, it) = lbfgs_round(&prob, sphere, &verts, &rfaces, eps, iters);
            total += it;
            let dmin = rfaces
                .iter()
                .map(|&f| prob.det(sphere, f))
                .fold(f64::INFINITY, f64::min);
            bad = flipped(conn, sphere);
            let sigma = (1.0 - e_new / e_old).max(0.1);
            // The update rule of Garanzha et al. with their χ (≈ ε²/(4|D|) for D ≪ −ε, so that
            // ε shrinks by about √(1 − σ) per round even while a determinant is far below zero).
            let chi = 0.5 * (dmin + (dmin * dmin + eps * eps).sqrt());
            let m = (1.0 - sigma) * chi;
            eps = if dmin < m {
                (2.0 * (m * (m - dmin)).sqrt()).min(EPS_MAX)
            } else {
                1e-8
            };
        }
        rings *= 2;
    }
    UntangleStats {
        target_flips,
        flips: bad.len(),
        rounds: round,
        iterations: total,
        region: region_size,
    }
}
