//! One step's objective on K of level `l` (module documentation of the search: the formula
//! and its exact gradient), evaluated in parallel chunks whose partial sums are added in
//! chunk order.

use crate::mesh::geometry::{cross, dot, sub};
use crate::procrustes::{orthogonal_fit, Group};
use crate::register::harmonics::{field_count, field_degrees, fields_into};
use crate::remesh::ParametrizedSurface;
use crate::sphere::spherical::orientation;
use rayon::prelude::*;

type V3 = [f64; 3];

/// Vertices per chunk of the parallel gradient sums: fixed, so that the sums (chunk partials
/// added in chunk order) do not depend on the thread count.
pub(crate) const CHUNK: usize = 256;
/// The free-form step's Dirichlet weight μ = `FREE_WEIGHT` · λ.
pub(crate) const FREE_WEIGHT: f64 = 1.0;

/// The area ratio τ below which the free-form step's area barrier acts: a face may shrink to a
/// quarter of its area at the step's start before the barrier resists.
pub(crate) const BARRIER_RATIO: f64 = 0.25;
/// The barrier's weight β: a face's share of the data term at K level 5 is about 1e-5 (squared
/// distances of 0.1–0.3 over 20,480 faces), so a face at `r = τ/e` costs ten times what its
/// data could gain by collapsing.
pub(crate) const BARRIER_WEIGHT: f64 = 1e-4;

/// The direction of face `f` of `p`: the normalized sum of its corners (outward on the sphere).
fn face_direction(p: &[V3], f: [u32; 3]) -> V3 {
    let [a, b, c] = f.map(|v| p[v as usize]);
    let s = [a[0] + b[0] + c[0], a[1] + b[1] + c[1], a[2] + b[2] + c[2]];
    let l = dot(s, s).sqrt();
    [s[0] / l, s[1] / l, s[2] / l]
}

/// Whether face `f` of the unit points `p` is turned over on the sphere (or degenerate): the
/// exact orientation test.
fn turned_over(p: &[V3], f: [u32; 3]) -> bool {
    orientation(p[f[0] as usize], p[f[1] as usize], p[f[2] as usize]) <= 0
}

/// Twice the flat area of face `f` of `p` along the direction `n` (negative when turned over).
fn flat_area2(p: &[V3], f: [u32; 3], n: V3) -> f64 {
    let [a, b, c] = f.map(|v| p[v as usize]);
    dot(n, cross(sub(b, a), sub(c, a)))
}

/// One step's problem on K of level `l`.
pub(crate) struct StepObjective<'a> {
    /// B's surface and the locator of its sphere map.
    pub(crate) b: &'a ParametrizedSurface,
    /// K's faces of the step's level.
    pub(crate) faces: &'a [[u32; 3]],
    /// A's field on those faces (not normalized) and its norm.
    pub(crate) qa: &'a [V3],
    pub(crate) qa_norm: f64,
    /// Base points u_v (the current warp at K's points), #N.
    pub(crate) base: &'a [V3],
    /// The gradient fields t_k(u_v) of the pairs (t_k, u_v × t_k), #N·nb/2: the rotated
    /// fields are applied through the cross product, which halves the bytes every evaluation
    /// streams (the rows are 20 MB at level 5, degree 8).
    pub(crate) e: Vec<V3>,
    /// Number of coefficients.
    pub nb: usize,
    /// Penalty weights λ l_j(l_j + 1).
    pub(crate) pen: Vec<f64>,
    pub(crate) group: Group,
    /// Start faces of the walks (the last accepted locations).
    pub(crate) hint: Vec<u32>,
    /// Free-form step (degree 0): every point moves in its tangent plane, `nb = 3 #N`.
    pub(crate) free: bool,
    /// K's edges of the level (free-form steps) and the weight μ of their Dirichlet term.
    pub(crate) edges: Vec<[u32; 2]>,
    pub(crate) mu: f64,
    /// Free-form steps: each face's direction (the normalized sum of its base points) and twice
    /// its flat area at the base points along it (the area barrier's reference).
    pub(crate) base_area: Vec<(V3, f64)>,
    /// Faces of the level already turned over at the base points: a warp that is flip-free on
    /// a finer level of K can turn a coarser level's triangle over (its corners are not a face
    /// of the finer triangulation). They are exempt from the step's flip test, which refuses a
    /// trial only for turning over a face that was not; K's finest level, which bounds the
    /// bijection, is tested in full when the step is applied.
    pub(crate) turned: Vec<bool>,
}

/// One evaluation of a step's objective.
#[derive(Debug, Clone)]
pub(crate) struct StepEval {
    /// E(c) (`+∞` when a face turned over).
    pub value: f64,
    /// The squared distance part of E.
    pub data: f64,
    /// ∂E/∂c (empty when a face turned over).
    pub grad: Vec<f64>,
    /// Faces of the samples turned over (exact test).
    pub flips: usize,
    /// Warped points γ_new(k_v).
    pub points: Vec<V3>,
    /// B at those points.
    pub positions: Vec<V3>,
    /// B's face containing each point.
    pub located: Vec<u32>,
}

impl StepEval {
    /// A trial refused (a face turned over, or no orthogonal fit): E = +∞ and no gradient, with
    /// the samples it was evaluated at.
    fn refused(flips: usize, points: Vec<V3>, positions: Vec<V3>, located: Vec<u32>) -> Self {
        StepEval {
            value: f64::INFINITY,
            data: f64::INFINITY,
            grad: Vec::new(),
            flips,
            points,
            positions,
            located,
        }
    }
}

/// The field `n/√|n|` of one face, and `n`.
#[inline]
pub(crate) fn face_field(x: &[V3], f: [u32; 3]) -> (V3, V3) {
    let [i, j, k] = f.map(|v| v as usize);
    let n = cross(sub(x[j], x[i]), sub(x[k], x[i])).map(|t| 0.5 * t);
    let len = dot(n, n).sqrt();
    if len > 0.0 {
        let s = 1.0 / len.sqrt();
        (n.map(|t| t * s), n)
    } else {
        ([0.0; 3], n)
    }
}

/// The unnormalized weights `r_i` of the central-projection barycentric coordinates of the
/// spherical triangle `t` of `pts`.
#[inline]
fn bary_rows(pts: &[V3], t: [u32; 3]) -> [V3; 3] {
    let (a, b, c) = (pts[t[0] as usize], pts[t[1] as usize], pts[t[2] as usize]);
    [cross(b, c), cross(c, a), cross(a, b)]
}

impl<'a> StepObjective<'a> {
    /// The objective of one warp step of `degree` at the base points `base` (K's first
    /// `base.len()` points warped by the steps so far), with K's `faces` of that level and A's
    /// field `qa` on them.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn new(
        b: &'a ParametrizedSurface,
        faces: &'a [[u32; 3]],
        qa: &'a [V3],
        base: &'a [V3],
        degree: usize,
        lambda: f64,
        group: Group,
        hint: Vec<u32>,
    ) -> Self {
        let free = degree == 0;
        let nb = if free {
            3 * base.len()
        } else {
            field_count(degree)
        };
        let edges = if free { edges_of(faces) } else { Vec::new() };
        // The points of c = 0 exactly as `warp_and_sample` forms them.
        let start: Vec<V3> = base
            .iter()
            .map(|&u| {
                let len = dot(u, u).sqrt();
                u.map(|t| t / len)
            })
            .collect();
        let turned: Vec<bool> = faces.iter().map(|&f| turned_over(&start, f)).collect();
        let base_area = if free {
            faces
                .iter()
                .map(|&f| {
                    let n = face_direction(base, f);
                    (n, flat_area2(base, f, n))
                })
                .collect()
        } else {
            Vec::new()
        };
        let e: Vec<V3> = if free {
            Vec::new()
        } else {
            base.par_iter()
                .flat_map_iter(|&p| {
                    let (mut out, mut y, mut g) = (Vec::new(), Vec::new(), Vec::new());
                    fields_into(degree, p, &mut out, &mut y, &mut g);
                    out.into_iter().step_by(2)
                })
                .collect()
        };
        let pen = field_degrees(degree)
            .into_iter()
            .map(|l| lambda * (l * (l + 1)) as f64)
            .collect();
        let qa_norm = qa.iter().map(|q| dot(*q, *q)).sum::<f64>().sqrt();
        let hint = if hint.len() == base.len() {
            hint
        } else {
            vec![u32::MAX; base.len()]
        };
        StepObjective {
            b,
            faces,
            qa,
            qa_norm,
            base,
            e,
            nb,
            pen,
            group,
            hint,
            free,
            edges,
            mu: lambda * FREE_WEIGHT,
            base_area,
            turned,
        }
    }

    /// Faces of the level turned over at the step's start (exempt from its flip test).
    pub(crate) fn turned_at_start(&self) -> usize {
        self.turned.iter().filter(|&&t| t).count()
    }

    /// The regularizer: `Σ_j pen_j c_j²` (harmonic) or `μ Σ_edges |d_i − d_j|²` plus the area
    /// barrier (free-form), and its gradient added into `g` when given.
    pub(crate) fn penalty(&self, c: &[f64], g: Option<&mut [f64]>) -> f64 {
        if !self.free {
            let v = c.iter().zip(&self.pen).map(|(x, w)| w * x * x).sum();
            if let Some(g) = g {
                for ((gj, x), w) in g.iter_mut().zip(c).zip(&self.pen) {
                    *gj += 2.0 * w * x;
                }
            }
            return v;
        }
        let mut g = g;
        let barrier = self.area_barrier(c, g.as_deref_mut());
        let mut v = 0.0;
        for &[i, j] in &self.edges {
            let (i, j) = (3 * i as usize, 3 * j as usize);
            for d in 0..3 {
                let t = c[i + d] - c[j + d];
                v += t * t;
                if let Some(g) = g.as_deref_mut() {
                    g[i + d] += 2.0 * self.mu * t;
                    g[j + d] -= 2.0 * self.mu * t;
                }
            }
        }
        self.mu * v + barrier
    }

    /// The free-form step's area barrier: `β Σ_f ln²(r_f / τ)` over the faces whose area
    /// ratio `r_f` (the flat area of the displaced points `u_v + P_v c_v` over the base's) fell
    /// below `τ`, zero elsewhere (continuous with its gradient). The data term of the SRNF can
    /// lower itself by collapsing a face, and a collapsed face stops the search: every later
    /// trial turns it over. Its gradient is added into `g` when given.
    pub(crate) fn area_barrier(&self, c: &[f64], g: Option<&mut [f64]>) -> f64 {
        let beta = BARRIER_WEIGHT;
        let x: Vec<V3> = (0..self.base.len())
            .map(|v| {
                let d = self.displacement(v, c);
                let u = self.base[v];
                [u[0] + d[0], u[1] + d[1], u[2] + d[2]]
            })
            .collect();
        let mut v = 0.0;
        let mut g = g;
        for ((f, &(n, a0)), &turned) in self.faces.iter().zip(&self.base_area).zip(&self.turned) {
            if turned || a0 <= 0.0 {
                // Turned over at the start: no reference area (exempt from the flip test too).
                continue;
            }
            let a = flat_area2(&x, *f, n);
            let r = a / a0;
            if r >= BARRIER_RATIO || r <= 0.0 {
                continue;
            }
            let t = (r / BARRIER_RATIO).ln();
            v += beta * t * t;
            if let Some(g) = g.as_deref_mut() {
                // d(2A)/dx_0 = n × (x_2 − x_1), cyclically; through x_v = u_v + P_v c_v.
                let w = 2.0 * beta * t / a;
                let [i, j, k] = f.map(|q| q as usize);
                for (p, (q0, q1)) in [(i, (k, j)), (j, (i, k)), (k, (j, i))] {
                    let da = cross(n, sub(x[q0], x[q1]));
                    let u = self.base[p];
                    let s = dot(da, u);
                    for d in 0..3 {
                        g[3 * p + d] += w * (da[d] - s * u[d]);
                    }
                }
            }
        }
        v
    }

    /// The displacement `Σ_j d_j e_j(u_v)` of point v: `Σ_k d_2k t_k + u × Σ_k d_2k+1 t_k`.
    pub(crate) fn displacement(&self, v: usize, d: &[f64]) -> V3 {
        if self.free {
            let u = self.base[v];
            let x = [d[3 * v], d[3 * v + 1], d[3 * v + 2]];
            let s = dot(x, u);
            return [x[0] - s * u[0], x[1] - s * u[1], x[2] - s * u[2]];
        }
        let h = self.nb / 2;
        let row = &self.e[v * h..(v + 1) * h];
        let (mut a, mut r) = ([0.0; 3], [0.0; 3]);
        for (c, e) in d.chunks_exact(2).zip(row) {
            for k in 0..3 {
                a[k] += c[0] * e[k];
                r[k] += c[1] * e[k];
            }
        }
        let ur = cross(self.base[v], r);
        [a[0] + ur[0], a[1] + ur[1], a[2] + ur[2]]
    }

    /// Per point of K: the warped point p = normalize(u + Σ c_j e_j(u)), B's surface point
    /// there (central-projection barycentric interpolation in B's spherical triangle), B's face
    /// and |u + d| (the normalization's length).
    fn warp_and_sample(&self, c: &[f64]) -> Vec<(V3, V3, u32, f64)> {
        let n = self.base.len();
        let sp = self.b.sphere_points();
        let bf = self.b.surface.faces();
        let bp = self.b.surface.positions();
        (0..n)
            .into_par_iter()
            .map(|v| {
                let d = self.displacement(v, c);
                let u = self.base[v];
                let w = [u[0] + d[0], u[1] + d[1], u[2] + d[2]];
                let len = dot(w, w).sqrt();
                let p = w.map(|t| t / len);
                let mut rng = (v as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
                let loc = self.b.locator.walk_from(self.hint[v], p, &mut rng).0;
                let t = bf[loc.face as usize];
                let r = bary_rows(sp, t);
                let wts = [dot(r[0], p), dot(r[1], p), dot(r[2], p)];
                let s = wts[0] + wts[1] + wts[2];
                let mut x = [0.0; 3];
                for k in 0..3 {
                    let l = wts[k] / s;
                    let q = bp[t[k] as usize];
                    x[0] += l * q[0];
                    x[1] += l * q[1];
                    x[2] += l * q[2];
                }
                (p, x, loc.face, len)
            })
            .collect()
    }

    /// The SRNF of `positions` over K's faces (each face's q and n), the scatter
    /// M = Σ_f q_{A,f} q_fᵀ and ‖q‖².
    #[allow(clippy::type_complexity)]
    fn fields_and_scatter(&self, positions: &[V3]) -> (Vec<(V3, V3)>, [[f64; 3]; 3], f64) {
        let fields: Vec<(V3, V3)> = self
            .faces
            .iter()
            .map(|&f| face_field(positions, f))
            .collect();
        let mut m = [[0.0; 3]; 3];
        let mut nq2 = 0.0;
        for ((q, _), a) in fields.iter().zip(self.qa) {
            nq2 += dot(*q, *q);
            for r in 0..3 {
                for s in 0..3 {
                    m[r][s] += a[r] * q[s];
                }
            }
        }
        (fields, m, nq2)
    }

    /// ∂E/∂x per vertex of K (the scatter over faces is sequential: fixed order), at the fit
    /// `o` with trace `cc`, σ = ‖q_A‖ ‖q_x‖ and ‖q_x‖² = `nq2`.
    fn position_gradient(
        &self,
        fields: &[(V3, V3)],
        x: &[V3],
        o: [[f64; 3]; 3],
        cc: f64,
        sigma: f64,
        nq2: f64,
    ) -> Vec<V3> {
        let n = x.len();
        let mut gx = vec![[0.0; 3]; n];
        for ((f, (q, nf)), a) in self.faces.iter().zip(fields).zip(self.qa) {
            // Oᵀ a
            let ota = [0, 1, 2].map(|s| o[0][s] * a[0] + o[1][s] * a[1] + o[2][s] * a[2]);
            let gq = [0, 1, 2].map(|d| -2.0 * (ota[d] / sigma - cc * q[d] / nq2));
            let len = dot(*nf, *nf).sqrt();
            if len <= 0.0 {
                continue;
            }
            let nh = nf.map(|t| t / len);
            let pr = dot(nh, gq);
            let rs = 1.0 / len.sqrt();
            let gn = [0, 1, 2].map(|d| (gq[d] - 0.5 * pr * nh[d]) * rs);
            let [i, j, k] = f.map(|v| v as usize);
            let e1 = sub(x[j], x[i]);
            let e2 = sub(x[k], x[i]);
            let gj = cross(e2, gn).map(|t| 0.5 * t);
            let gk = cross(gn, e1).map(|t| 0.5 * t);
            for d in 0..3 {
                gx[j][d] += gj[d];
                gx[k][d] += gk[d];
                gx[i][d] -= gj[d] + gk[d];
            }
        }
        gx
    }

    /// ∂E/∂c from ∂E/∂x: back through the interpolation and the normalization, in fixed
    /// chunks (per point for a free-form step).
    fn coefficient_gradient(
        &self,
        points: &[V3],
        located: &[u32],
        per: &[(V3, V3, u32, f64)],
        gx: &[V3],
    ) -> Vec<f64> {
        let n = points.len();
        let sp = self.b.sphere_points();
        let bf = self.b.surface.faces();
        let bp = self.b.surface.positions();
        let partial: Vec<Vec<f64>> = (0..n.div_ceil(CHUNK))
            .into_par_iter()
            .map(|ch| {
                let mut g = vec![0.0; if self.free { 3 * CHUNK } else { self.nb }];
                for v in ch * CHUNK..((ch + 1) * CHUNK).min(n) {
                    let p = points[v];
                    let t = bf[located[v] as usize];
                    let r = bary_rows(sp, t);
                    let rr = [0, 1, 2].map(|d| r[0][d] + r[1][d] + r[2][d]);
                    let s = dot(rr, p);
                    let mut gp = [0.0; 3];
                    for kk in 0..3 {
                        let lam = dot(r[kk], p) / s;
                        let pg = dot(bp[t[kk] as usize], gx[v]);
                        for d in 0..3 {
                            gp[d] += pg * (r[kk][d] - lam * rr[d]) / s;
                        }
                    }
                    let len = per[v].3;
                    let pp = dot(p, gp);
                    let gu = [0, 1, 2].map(|d| (gp[d] - pp * p[d]) / len);
                    if self.free {
                        // d is tangent at u: the gradient projected there.
                        let u = self.base[v];
                        let su = dot(gu, u);
                        let o = 3 * (v - ch * CHUNK);
                        for d in 0..3 {
                            g[o + d] = gu[d] - su * u[d];
                        }
                        continue;
                    }
                    // ∂/∂d_2k = t_k · gu, ∂/∂d_2k+1 = (u × t_k) · gu = t_k · (gu × u).
                    let h = self.nb / 2;
                    let row = &self.e[v * h..(v + 1) * h];
                    let gr = cross(gu, self.base[v]);
                    for (gj, e) in g.chunks_exact_mut(2).zip(row) {
                        gj[0] += dot(*e, gu);
                        gj[1] += dot(*e, gr);
                    }
                }
                g
            })
            .collect();
        let mut g = vec![0.0; self.nb];
        if self.free {
            for (ch, part) in partial.into_iter().enumerate() {
                let o = 3 * ch * CHUNK;
                let len = (3 * n - o).min(3 * CHUNK);
                g[o..o + len].copy_from_slice(&part[..len]);
            }
        } else {
            for part in partial {
                for (a, b) in g.iter_mut().zip(part) {
                    *a += b;
                }
            }
        }
        g
    }

    /// Value and (with `grad`) gradient of E at `c`.
    pub(crate) fn eval(&self, c: &[f64], grad: bool) -> StepEval {
        let per = self.warp_and_sample(c);
        let points: Vec<V3> = per.iter().map(|t| t.0).collect();
        let positions: Vec<V3> = per.iter().map(|t| t.1).collect();
        let located: Vec<u32> = per.iter().map(|t| t.2).collect();
        let flips = self
            .faces
            .par_iter()
            .zip(&self.turned)
            .filter(|(&f, &turned)| !turned && turned_over(&points, f))
            .count();
        if flips > 0 {
            return StepEval::refused(flips, points, positions, located);
        }
        let (fields, m, nq2) = self.fields_and_scatter(&positions);
        let sigma = self.qa_norm * nq2.sqrt();
        let fit = match orthogonal_fit(&m.map(|r| r.map(|x| x / sigma)), self.group) {
            Ok(f) => f,
            Err(_) => return StepEval::refused(flips, points, positions, located),
        };
        let o = fit.rotation;
        let cc = fit.trace;
        let data = 2.0 - 2.0 * cc;
        let mut out = StepEval {
            value: data,
            data,
            grad: Vec::new(),
            flips,
            points,
            positions,
            located,
        };
        // The penalty once per evaluation: its value, and its gradient added into the data's.
        if !grad {
            out.value += self.penalty(c, None);
            return out;
        }
        let gx = self.position_gradient(&fields, &out.positions, o, cc, sigma, nq2);
        let mut g = self.coefficient_gradient(&out.points, &out.located, &per, &gx);
        out.value += self.penalty(c, Some(&mut g));
        out.grad = g;
        out
    }
}

/// The edges of `faces`, each once, in order of first appearance.
pub(crate) fn edges_of(faces: &[[u32; 3]]) -> Vec<[u32; 2]> {
    let mut seen = std::collections::HashSet::new();
    let mut out = Vec::new();
    for &[a, b, c] in faces {
        for (u, v) in [(a, b), (b, c), (c, a)] {
            if seen.insert((u.min(v), u.max(v))) {
                out.push([u.min(v), u.max(v)]);
            }
        }
    }
    out
}
