//! The SRNF distance modulo reparametrization: B's sphere map composed with a flip-free warp γ
//! of the sphere (and a rotation of B in space) chosen to minimize the SRNF distance to A.
//!
//! **Formula** (Jermyn, Kurtek, Klassen & Srivastava, "Elastic shape matching of parameterized
//! surfaces using square root normal fields", ECCV 2012; Kurtek, Klassen, Ding & Srivastava,
//! "A novel Riemannian framework for shape analysis of 3D objects", CVPR 2010):
//! `d([A], [B]) = min_{O, γ} ‖q_A − O (q_B ∘ γ) √J_γ‖`, the fields at unit area. The SRNF of B
//! reparametrized by γ is `(q_B ∘ γ) √J_γ`, which is exactly the SRNF of the surface B ∘ γ; on
//! the icosphere K that is the field of B remeshed through the composed map, `x_v = B(γ(k_v))`
//! for K's points `k_v` (B's surface interpolated piecewise linearly in B's spherical
//! triangles, by the central-projection barycentric coordinates of [`crate::remesh`]), over
//! K's faces. The objective of a warp step with coefficients `c` is
//!
//! `E(c) = 2 − 2 tr(Oᵀ M)/(‖q_A‖ ‖q_x‖) + λ Σ_j l_j(l_j + 1) c_j²`,
//!
//! `M = Σ_f q_{A,f} q_{x,f}ᵀ`, `O` its orthogonal Procrustes fit, so that the first two terms
//! are the squared SRNF distance of A and B ∘ γ at unit area; the last is the Dirichlet (H¹)
//! norm of the step's displacement ([`crate::register::harmonics`]). The step is
//! `γ_new(k_v) = normalize(u_v + Σ_j c_j e_j(u_v))`, `u_v = γ_old(k_v)`, `e_j` the unit tangent
//! fields of spherical-harmonic degree ≤ L (gradients and rotated gradients; their span holds
//! the rotations of the sphere at degree 1), composed step after step as in
//! [`crate::register::warp`].
//!
//! **Exact gradient.** By the envelope theorem (O maximizes `tr(Oᵀ M)`), with `σ = ‖q_A‖ ‖q_x‖`
//! and `c = tr(Oᵀ M)/σ`: `∂E/∂q_{x,f} = −2 (Oᵀ q_{A,f}/σ − c q_{x,f}/‖q_x‖²)`; through
//! `q = n/√|n|`, `∂q/∂n = (I − ½ n̂ n̂ᵀ)/√|n|`; through `n_f = ½ (x_j − x_i) × (x_k − x_i)` to the
//! vertices; through `x = Σ_i λ_i P_i`, `λ_i = w_i/s`, `w_i = r_i · p` (`r_0 = b × c`,
//! `r_1 = c × a`, `r_2 = a × b` for the spherical triangle `(a, b, c)` of B containing `p`,
//! `s = Σ w_i`) to `∂x/∂p = Σ_i P_i (r_i − λ_i Σ_k r_k)ᵀ / s`; through the normalization
//! `∂p/∂ũ = (I − p pᵀ)/|ũ|`; and `∂ũ/∂c_j = e_j(u_v)`. The interpolation is continuous across
//! B's edges and smooth inside B's triangles, so the gradient is exact almost everywhere.
//! `validation/elastic_reference.py` recomputes value and gradient with numpy (1e-10).
//!
//! **Search.** Coarse to fine ([`ReparamOptions::schedule`]): each step is solved on the
//! first `10·4^l + 2` points of K (K of level `l`, whose points are a prefix of the finer
//! levels') with A's remesh restricted there, by L-BFGS whose Armijo line search refuses any
//! trial that turns a face of K's level-`l` triangulation over (exact orientation test); the
//! accepted step is then applied to all of K's points and halved until no face of the finest K
//! is flipped either. So γ is flip-free on K by exact predicates, and B's sphere map composed
//! with it stays a bijection.
//!
//! **B's new sphere map.** Sampling B at `γ(k_v)` is remeshing B through the sphere map
//! `γ⁻¹ ∘ φ_B`; its points at B's vertices are `γ⁻¹(φ_B(x))`, computed piecewise linearly on
//! the warped triangulation `γ(K)` and reported with the count of B's triangles that it turns
//! over ([`Reparametrization::sphere_flips`]).

use super::ElasticError;
use crate::mesh::geometry::{cross, dot, sub};
use crate::mesh::Mesh;
use crate::procrustes::{orthogonal_fit, Group};
use crate::register::harmonics::{field_count, field_degrees, fields_into};
use crate::register::warp::{step_apply, Scratch, Step, Warp};
use crate::remesh::ParametrizedSurface;
use crate::sphere::icosphere::{icosphere, icosphere_vertex_count};
use crate::sphere::spherical::{orientation, signed_area};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

type V3 = [f64; 3];

/// Vertices per chunk of the parallel gradient sums: fixed, so that the sums (chunk partials
/// added in chunk order) do not depend on the thread count.
const CHUNK: usize = 256;
/// Halvings of the line search (2^-30 ≈ 1e-9 of the first trial).
const MAX_HALVINGS: usize = 30;
/// Halvings of an accepted step that flips a face of the finest K (a smooth step that is
/// flip-free on the coarse samples almost never does).
const MAX_FINE_HALVINGS: usize = 20;
/// Curvature pairs of the L-BFGS (the problems have 16–480 unknowns).
const MEMORY: usize = 8;
/// Largest displacement of a point of K in the first trial of a step, radians: keeps the
/// first trial inside the basin of the registered correspondence.
const FIRST_STEP: f64 = 0.02;
/// The same for a free-form step: a tenth of K's level-5 edge (0.038 rad), so that the first
/// trial of a per-point step does not fold the triangulation.
const FIRST_FREE_STEP: f64 = 0.004;
/// The free-form step's Dirichlet weight μ = `FREE_WEIGHT` · λ.
const FREE_WEIGHT: f64 = 1.0;

/// One step of the coarse-to-fine schedule: the K level the step is solved on and the highest
/// spherical-harmonic degree of its fields.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReparamStep {
    /// K level of the samples (capped at the shapes' level).
    pub level: u32,
    /// Highest harmonic degree L (2L(L+2) coefficients, 1 to 16), or 0 for a free-form step:
    /// every point of the level moves in its tangent plane (3 #N unknowns, a Dirichlet term
    /// `λ Σ_edges |d_i − d_j|²` on the displacements), the finer points following by the
    /// displacement prolongated as in `super::multilevel::prolong`.
    pub degree: usize,
}

/// Options of [`srnf_reparametrize`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ReparamOptions {
    /// The steps, coarse to fine (default: degree 4 on K level 3, 8 on level 4, 8 on level 5,
    /// then free-form steps on levels 4 and 5; levels above the shapes' are solved at the
    /// shapes' level).
    pub schedule: Vec<ReparamStep>,
    /// Weight λ of the Dirichlet penalty `Σ_j l_j(l_j + 1) c_j²` of every step (default 1e-5,
    /// against squared distances of 1e-3–1: it only settles directions the data leave free).
    pub lambda: f64,
    /// L-BFGS iterations per step at most (default 200).
    pub max_iterations: usize,
    /// A step stops when the objective fell by less than this, relative, 3 iterations in a
    /// row (default 1e-6).
    pub tolerance: f64,
    /// Group of the rotation O in space (default O(3), as the SRNF distance's).
    pub group: Group,
}

impl Default for ReparamOptions {
    fn default() -> Self {
        ReparamOptions {
            schedule: vec![
                ReparamStep {
                    level: 3,
                    degree: 4,
                },
                ReparamStep {
                    level: 4,
                    degree: 8,
                },
                ReparamStep {
                    level: 5,
                    degree: 8,
                },
                ReparamStep {
                    level: 4,
                    degree: 0,
                },
                ReparamStep {
                    level: 5,
                    degree: 0,
                },
            ],
            lambda: 1e-5,
            max_iterations: 200,
            tolerance: 1e-6,
            group: Group::default(),
        }
    }
}

impl ReparamOptions {
    /// Checks every option.
    pub fn check(&self) -> Result<(), ElasticError> {
        use crate::options::require;
        require(
            !self.schedule.is_empty(),
            "schedule",
            "[]",
            "at least one step",
        )?;
        for s in &self.schedule {
            require(
                s.degree <= 16,
                "degree",
                s.degree,
                "between 1 and 16, or 0 for a free-form step",
            )?;
            require(
                s.level <= crate::sphere::icosphere::MAX_LEVEL,
                "level",
                s.level,
                "at most the icosphere's largest level",
            )?;
        }
        require(
            self.lambda >= 0.0 && self.lambda.is_finite(),
            "lambda",
            self.lambda,
            "finite and ≥ 0",
        )?;
        require(
            self.max_iterations >= 1,
            "max_iterations",
            self.max_iterations,
            "at least 1",
        )?;
        require(
            self.tolerance > 0.0 && self.tolerance.is_finite(),
            "tolerance",
            self.tolerance,
            "finite and > 0",
        )?;
        Ok(())
    }
}

/// Statistics of one step of the search.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReparamStepStats {
    /// K level of the samples.
    pub level: u32,
    /// Harmonic degree.
    pub degree: usize,
    /// L-BFGS iterations accepted.
    pub iterations: usize,
    /// Objective evaluations.
    pub evaluations: usize,
    /// Trials refused because a face of the samples' triangulation turned over.
    pub flip_rejections: usize,
    /// Halvings of the accepted step for flips on the finest K.
    pub fine_halvings: usize,
    /// Squared distance on the step's level at its start and end (penalty excluded).
    pub start: f64,
    /// See `start`.
    pub end: f64,
}

/// Distortion of the warp γ on K: the log ratio of the spherical area of every warped face to
/// its own.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct WarpDistortion {
    /// Mean |ln(area(γ(f)) / area(f))| over K's faces.
    pub mean_abs_log_area: f64,
    /// Largest |ln(area(γ(f)) / area(f))|.
    pub max_abs_log_area: f64,
    /// Largest arc (radians) a point of K moved.
    pub max_displacement: f64,
    /// Faces of K turned over by γ (exact test): 0.
    pub flips: usize,
}

/// The result of [`srnf_reparametrize`].
#[derive(Debug, Clone, Serialize)]
pub struct Reparametrization {
    /// SRNF distance before the search (γ the identity, unit-area fields, best rotation).
    pub distance_before: f64,
    /// SRNF distance of A and B ∘ γ (full K level, the residual form).
    pub distance: f64,
    /// The rotation O applied to B ∘ γ.
    pub rotation: [[f64; 3]; 3],
    /// The harmonic steps of γ (first applied first); a free-form step is in `targets` only.
    pub warp: Warp,
    /// γ(k_v) for every point of K (#K by 3): where B's old sphere map is sampled.
    pub targets: Vec<V3>,
    /// B ∘ γ over K (#K by 3, B's positions not rotated): B remeshed through its new map.
    pub resampled: Vec<V3>,
    /// B's new sphere map `γ⁻¹ ∘ φ_B` at B's vertices (#V_B by 3).
    pub sphere: Vec<V3>,
    /// B's spherical triangles turned over by the new sphere map (exact test; the piecewise
    /// linear inverse of γ on K may turn a thin triangle of B that γ itself keeps).
    pub sphere_flips: usize,
    /// Distortion of γ on K.
    pub distortion: WarpDistortion,
    /// One record per step of the schedule.
    pub steps: Vec<ReparamStepStats>,
    /// Wall time, seconds.
    pub time_s: f64,
}

/// What a distance, geodesic or mean reports of a reparametrization.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ReparamSummary {
    /// SRNF distance before the search.
    pub distance_before: f64,
    /// SRNF distance after it.
    pub distance: f64,
    /// Distortion of γ on K.
    pub distortion: WarpDistortion,
    /// B's triangles turned over by its new sphere map.
    pub sphere_flips: usize,
    /// Seconds.
    pub time_s: f64,
}

impl Reparametrization {
    /// The summary of the record.
    pub fn summary(&self) -> ReparamSummary {
        ReparamSummary {
            distance_before: self.distance_before,
            distance: self.distance,
            distortion: self.distortion,
            sphere_flips: self.sphere_flips,
            time_s: self.time_s,
        }
    }
}

/// One step's problem on K of level `l`.
pub(crate) struct StepObjective<'a> {
    /// B's surface and the locator of its sphere map.
    b: &'a ParametrizedSurface,
    /// K's faces of the step's level.
    faces: &'a [[u32; 3]],
    /// A's field on those faces (not normalized) and its norm.
    qa: &'a [V3],
    qa_norm: f64,
    /// Base points u_v (the current warp at K's points), #N.
    base: &'a [V3],
    /// Fields e_j(u_v), #N·nb.
    e: Vec<V3>,
    /// Number of coefficients.
    pub nb: usize,
    /// Penalty weights λ l_j(l_j + 1).
    pen: Vec<f64>,
    group: Group,
    /// Start faces of the walks (the last accepted locations).
    hint: Vec<u32>,
    /// Free-form step (degree 0): every point moves in its tangent plane, `nb = 3 #N`.
    free: bool,
    /// K's edges of the level (free-form steps) and the weight μ of their Dirichlet term.
    edges: Vec<[u32; 2]>,
    mu: f64,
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

/// The field `n/√|n|` of one face, and `n`.
#[inline]
fn face_field(x: &[V3], f: [u32; 3]) -> (V3, V3) {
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
        let e: Vec<V3> = if free {
            Vec::new()
        } else {
            base.par_iter()
                .flat_map_iter(|&p| {
                    let (mut out, mut y, mut g) = (Vec::new(), Vec::new(), Vec::new());
                    fields_into(degree, p, &mut out, &mut y, &mut g);
                    out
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
        }
    }

    /// The regularizer: `Σ_j pen_j c_j²` (harmonic) or `μ Σ_edges |d_i − d_j|²` (free-form),
    /// and its gradient added into `g` when given.
    fn penalty(&self, c: &[f64], g: Option<&mut [f64]>) -> f64 {
        if !self.free {
            let v = c.iter().zip(&self.pen).map(|(x, w)| w * x * x).sum();
            if let Some(g) = g {
                for ((gj, x), w) in g.iter_mut().zip(c).zip(&self.pen) {
                    *gj += 2.0 * w * x;
                }
            }
            return v;
        }
        let mut v = 0.0;
        let mut g = g;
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
        self.mu * v
    }

    /// The displacement `Σ_j d_j e_j(u_v)` of point v.
    fn displacement(&self, v: usize, d: &[f64]) -> V3 {
        if self.free {
            let u = self.base[v];
            let x = [d[3 * v], d[3 * v + 1], d[3 * v + 2]];
            let s = dot(x, u);
            return [x[0] - s * u[0], x[1] - s * u[1], x[2] - s * u[2]];
        }
        let row = &self.e[v * self.nb..(v + 1) * self.nb];
        let mut t = [0.0; 3];
        for (c, e) in d.iter().zip(row) {
            t[0] += c * e[0];
            t[1] += c * e[1];
            t[2] += c * e[2];
        }
        t
    }

    /// Value and (with `grad`) gradient of E at `c`.
    pub(crate) fn eval(&self, c: &[f64], grad: bool) -> StepEval {
        let n = self.base.len();
        let sp = self.b.sphere_points();
        let bf = self.b.surface.faces();
        let bp = self.b.surface.positions();
        // Warp, locate, interpolate.
        let per: Vec<(V3, V3, u32, f64)> = (0..n)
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
            .collect();
        let points: Vec<V3> = per.iter().map(|t| t.0).collect();
        let positions: Vec<V3> = per.iter().map(|t| t.1).collect();
        let located: Vec<u32> = per.iter().map(|t| t.2).collect();
        let flips = self
            .faces
            .par_iter()
            .filter(|f| {
                orientation(
                    points[f[0] as usize],
                    points[f[1] as usize],
                    points[f[2] as usize],
                ) <= 0
            })
            .count();
        let penalty = self.penalty(c, None);
        if flips > 0 {
            return StepEval {
                value: f64::INFINITY,
                data: f64::INFINITY,
                grad: Vec::new(),
                flips,
                points,
                positions,
                located,
            };
        }
        let fields: Vec<(V3, V3)> = self
            .faces
            .iter()
            .map(|&f| face_field(&positions, f))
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
        let sigma = self.qa_norm * nq2.sqrt();
        let fit = match orthogonal_fit(&m.map(|r| r.map(|x| x / sigma)), self.group) {
            Ok(f) => f,
            Err(_) => {
                return StepEval {
                    value: f64::INFINITY,
                    data: f64::INFINITY,
                    grad: Vec::new(),
                    flips,
                    points,
                    positions,
                    located,
                }
            }
        };
        let o = fit.rotation;
        let cc = fit.trace;
        let data = 2.0 - 2.0 * cc;
        let value = data + penalty;
        let mut out = StepEval {
            value,
            data,
            grad: Vec::new(),
            flips,
            points,
            positions,
            located,
        };
        if !grad {
            return out;
        }
        // ∂E/∂x per vertex (the scatter over faces is sequential: fixed order).
        let mut gx = vec![[0.0; 3]; n];
        for ((f, (q, nf)), a) in self.faces.iter().zip(&fields).zip(self.qa) {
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
            let x = &out.positions;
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
        // Back through the interpolation and the normalization to c, in fixed chunks.
        let partial: Vec<Vec<f64>> = (0..n.div_ceil(CHUNK))
            .into_par_iter()
            .map(|ch| {
                let mut g = vec![0.0; if self.free { 3 * CHUNK } else { self.nb }];
                for v in ch * CHUNK..((ch + 1) * CHUNK).min(n) {
                    let p = out.points[v];
                    let t = bf[out.located[v] as usize];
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
                    let row = &self.e[v * self.nb..(v + 1) * self.nb];
                    for (gj, e) in g.iter_mut().zip(row) {
                        *gj += dot(*e, gu);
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
        self.penalty(c, Some(&mut g));
        out.grad = g;
        out
    }
}

/// L-BFGS on one step from c = 0; returns the coefficients, the last evaluation and the stats.
fn minimize_step(
    prob: &StepObjective,
    opts: &ReparamOptions,
    level: u32,
    degree: usize,
) -> (Vec<f64>, StepEval, ReparamStepStats) {
    use crate::optim::lbfgs::{armijo, backtrack, Memory};
    use crate::optim::vector::field_dot;
    let mut c = vec![0.0; prob.nb];
    let mut cur = prob.eval(&c, true);
    let mut st = ReparamStepStats {
        level,
        degree,
        iterations: 0,
        evaluations: 1,
        flip_rejections: 0,
        fine_halvings: 0,
        start: cur.data,
        end: cur.data,
    };
    if !cur.value.is_finite() {
        return (c, cur, st);
    }
    let mut mem: Memory<f64> = Memory::new(MEMORY);
    let mut stalls = 0;
    for _ in 0..opts.max_iterations {
        let h0 = |m: &Memory<f64>, q: &[f64]| -> Vec<f64> {
            let gamma = match m.last() {
                Some((s, y)) => field_dot(s, y) / field_dot(y, y),
                None => 1.0,
            };
            q.iter().map(|x| x * gamma).collect()
        };
        let fresh = mem.is_empty();
        let (d, slope) = mem.descent(&cur.grad, h0, |r| r.iter().map(|x| -x).collect());
        if slope.is_nan() || slope >= 0.0 {
            break;
        }
        let mut t0 = 1.0;
        if fresh {
            let disp = (0..prob.base.len())
                .map(|v| {
                    let x = prob.displacement(v, &d);
                    dot(x, x).sqrt()
                })
                .fold(0.0f64, f64::max);
            if disp > 0.0 {
                t0 = if prob.free {
                    FIRST_FREE_STEP
                } else {
                    FIRST_STEP
                } / disp;
            }
        }
        let acc = backtrack(t0, MAX_HALVINGS, |t| {
            let trial: Vec<f64> = c.iter().zip(&d).map(|(a, b)| a + t * b).collect();
            let ev = prob.eval(&trial, true);
            st.evaluations += 1;
            if ev.flips > 0 {
                st.flip_rejections += 1;
                return None;
            }
            armijo(cur.value, ev.value, t, slope).then_some((trial, ev))
        });
        let Some((_, (trial, ev))) = acc else {
            if mem.is_empty() {
                break;
            }
            mem.clear();
            continue;
        };
        let s: Vec<f64> = trial.iter().zip(&c).map(|(a, b)| a - b).collect();
        let y: Vec<f64> = ev.grad.iter().zip(&cur.grad).map(|(a, b)| a - b).collect();
        let rel = (cur.value - ev.value) / cur.value.abs().max(1e-300);
        if field_dot(&s, &y) > 1e-12 * field_dot(&y, &y).sqrt() * field_dot(&s, &s).sqrt() {
            mem.push(s, y);
        }
        c = trial;
        cur = ev;
        st.iterations += 1;
        if rel < opts.tolerance {
            stalls += 1;
            if stalls >= 3 {
                break;
            }
        } else {
            stalls = 0;
        }
    }
    st.end = cur.data;
    (c, cur, st)
}

/// The SRNF field of `x` on `faces` (see [`super::srnf_field`]).
fn field(x: &[V3], faces: &[[u32; 3]]) -> Vec<V3> {
    faces.iter().map(|&f| face_field(x, f).0).collect()
}

/// The level L of K when `n` is K's vertex count, else an error.
fn k_of(n: usize) -> Result<(u32, Mesh), ElasticError> {
    let l = (0..=crate::sphere::icosphere::MAX_LEVEL)
        .find(|&l| icosphere_vertex_count(l) == n)
        .ok_or(ElasticError::NotOverK { vertices: n })?;
    Ok((
        l,
        icosphere(l).map_err(|_| ElasticError::NotOverK { vertices: n })?,
    ))
}

/// The SRNF distance of `a` and `b` modulo reparametrization, for shapes over the icosphere
/// K (`#K by 3` each, with K's `faces`, e.g. the remeshes of a chain): B's remesh is taken as
/// its surface with K as its sphere map, composed with the warp γ found by
/// [`srnf_reparametrize_surface`]. Errors: shapes not over K, shapes of no area.
pub fn srnf_reparametrize(
    a: &[V3],
    b: &[V3],
    faces: &[[u32; 3]],
    opts: &ReparamOptions,
) -> Result<Reparametrization, ElasticError> {
    super::check_shape(b, faces, 1)?;
    if a.len() != b.len() {
        return Err(ElasticError::SizeMismatch {
            shape: 1,
            expected: a.len(),
            got: b.len(),
        });
    }
    let (_, k) = k_of(a.len())?;
    if k.faces() != faces {
        return Err(ElasticError::NotOverK { vertices: a.len() });
    }
    let surface =
        Mesh::new(b.to_vec(), faces.to_vec()).map_err(|e| ElasticError::Sphere(e.to_string()))?;
    let ps =
        ParametrizedSurface::new(surface, &k).map_err(|e| ElasticError::Sphere(e.to_string()))?;
    srnf_reparametrize_surface(a, &ps, opts)
}

/// The SRNF distance of `a` (`#K by 3` over the icosphere K, K's faces) and the parametrized
/// surface `b` (any mesh with a bijective sphere map, e.g. a chain member's surface and its
/// registered sphere points) modulo reparametrization: `min_{O, γ} ‖q_A − O q(B ∘ γ)‖` over
/// flip-free warps γ of the sphere, coarse to fine (see the module documentation). With γ the
/// identity, B ∘ γ is B's remesh over K.
pub fn srnf_reparametrize_surface(
    a: &[V3],
    b: &ParametrizedSurface,
    opts: &ReparamOptions,
) -> Result<Reparametrization, ElasticError> {
    let t0 = std::time::Instant::now();
    opts.check()?;
    let (level, k) = k_of(a.len())?;
    super::check_shape(a, k.faces(), 0)?;
    let kp = k.positions();
    // The warp so far at every point of K, and the walks' hints.
    let mut cur: Vec<V3> = kp.to_vec();
    let mut hint: Vec<u32> = vec![u32::MAX; kp.len()];
    let mut steps = Vec::new();
    let mut stats = Vec::new();
    let mut levels: Vec<(u32, Mesh, Vec<V3>)> = Vec::new();
    for spec in &opts.schedule {
        let l = spec.level.min(level);
        if !levels.iter().any(|x| x.0 == l) {
            let kl = icosphere(l).map_err(|_| ElasticError::NotOverK { vertices: a.len() })?;
            let qa = field(&a[..kl.num_vertices()], kl.faces());
            levels.push((l, kl, qa));
        }
        let (_, kl, qa) = levels.iter().find(|x| x.0 == l).expect("pushed above");
        let nl = kl.num_vertices();
        let prob = StepObjective::new(
            b,
            kl.faces(),
            qa,
            &cur[..nl],
            spec.degree,
            opts.lambda,
            opts.group,
            hint[..nl].to_vec(),
        );
        let (mut c, ev, st) = minimize_step(&prob, opts, l, spec.degree);
        let free = prob.free;
        if !ev.value.is_finite() && st.iterations == 0 {
            // The start itself is undefined (a face of B ∘ γ of no area on this level).
            return Err(ElasticError::ZeroArea { shape: 1, face: 0 });
        }
        let mut st = st;
        hint[..nl].copy_from_slice(&ev.located);
        drop(prob);
        if free {
            // The accepted points are the warp on level l; the finer points follow by the
            // displacement prolongated level by level (each new point the mean of its edge's
            // ends), halved while the finest K flips.
            if !(ev.flips == 0 && ev.value.is_finite()) {
                stats.push(st);
                continue;
            }
            let mut disp: Vec<V3> = ev
                .points
                .iter()
                .zip(&cur)
                .map(|(p, u)| sub(*p, *u))
                .collect();
            for m in l..level {
                disp = super::multilevel::prolong(&disp, m);
            }
            let mut scale = 1.0;
            let mut halvings = 0;
            loop {
                let moved: Vec<V3> = cur
                    .par_iter()
                    .zip(&disp)
                    .map(|(u, d)| {
                        let w = [
                            u[0] + scale * d[0],
                            u[1] + scale * d[1],
                            u[2] + scale * d[2],
                        ];
                        let n = dot(w, w).sqrt();
                        w.map(|t| t / n)
                    })
                    .collect();
                if count_flips(&moved, k.faces()) == 0 {
                    cur = moved;
                    break;
                }
                if halvings >= MAX_FINE_HALVINGS {
                    break;
                }
                halvings += 1;
                scale *= 0.5;
            }
            st.fine_halvings = halvings;
            stats.push(st);
            continue;
        }
        // Apply to all of K, halving while the finest K flips.
        let mut halvings = 0;
        let next = loop {
            let step = Step {
                degree: spec.degree,
                coeffs: c.clone(),
            };
            let moved: Vec<V3> = cur
                .par_iter()
                .map_init(Scratch::default, |s, &p| step_apply(&step, p, s))
                .collect();
            let flips = count_flips(&moved, k.faces());
            if flips == 0 || halvings >= MAX_FINE_HALVINGS {
                break (moved, step, flips);
            }
            halvings += 1;
            c.iter_mut().for_each(|x| *x *= 0.5);
        };
        st.fine_halvings = halvings;
        if next.2 == 0 {
            cur = next.0;
            steps.push(next.1);
        }
        stats.push(st);
    }
    // Final: B at γ(K), the distances before and after on the full level.
    let (resampled, located) = sample(b, &cur, &hint);
    let identity = sample(b, kp, &vec![u32::MAX; kp.len()]).0;
    let d0 = super::srnf_distance(a, &identity, k.faces(), opts.group)?;
    let d1 = super::srnf_distance(a, &resampled, k.faces(), opts.group)?;
    let _ = located;
    let distortion = distortion(kp, &cur, k.faces());
    let (sphere, sphere_flips) = new_sphere_map(b, &k, &cur);
    Ok(Reparametrization {
        distance_before: d0.distance,
        distance: d1.distance,
        rotation: d1.rotation,
        warp: Warp { steps },
        targets: cur,
        resampled,
        sphere,
        sphere_flips,
        distortion,
        steps: stats,
        time_s: t0.elapsed().as_secs_f64(),
    })
}

/// The edges of `faces`, each once, in order of first appearance.
fn edges_of(faces: &[[u32; 3]]) -> Vec<[u32; 2]> {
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

/// B at the points `pts` (walks from `hint`), and the faces located.
fn sample(b: &ParametrizedSurface, pts: &[V3], hint: &[u32]) -> (Vec<V3>, Vec<u32>) {
    pts.par_iter()
        .enumerate()
        .map(|(v, &p)| {
            let mut rng = (v as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
            let loc = b.locator.walk_from(hint[v], p, &mut rng).0;
            (b.position(&loc), loc.face)
        })
        .unzip()
}

/// Faces of `faces` not strictly positive at `pts` (exact test).
fn count_flips(pts: &[V3], faces: &[[u32; 3]]) -> usize {
    faces
        .par_iter()
        .filter(|f| orientation(pts[f[0] as usize], pts[f[1] as usize], pts[f[2] as usize]) <= 0)
        .count()
}

/// Log-area distortion of the warp taking `from` to `to` on `faces`.
fn distortion(from: &[V3], to: &[V3], faces: &[[u32; 3]]) -> WarpDistortion {
    let mut sum = 0.0;
    let mut max = 0.0f64;
    for f in faces {
        let [i, j, k] = f.map(|v| v as usize);
        let a0 = signed_area(from[i], from[j], from[k]);
        let a1 = signed_area(to[i], to[j], to[k]);
        let r = if a1 > 0.0 {
            (a1 / a0).ln().abs()
        } else {
            f64::INFINITY
        };
        sum += r;
        max = max.max(r);
    }
    let disp = from
        .iter()
        .zip(to)
        .map(|(a, b)| crate::sphere::spherical::arc(*a, *b))
        .fold(0.0f64, f64::max);
    WarpDistortion {
        mean_abs_log_area: sum / faces.len() as f64,
        max_abs_log_area: max,
        max_displacement: disp,
        flips: count_flips(to, faces),
    }
}

/// B's new sphere map γ⁻¹ ∘ φ_B at B's vertices, piecewise linear on γ(K), and the count of
/// B's triangles it turns over.
fn new_sphere_map(b: &ParametrizedSurface, k: &Mesh, warped: &[V3]) -> (Vec<V3>, usize) {
    let Ok(wk) = Mesh::new(warped.to_vec(), k.faces().to_vec()) else {
        return (b.sphere_points().to_vec(), usize::MAX);
    };
    let Ok(loc) = crate::remesh::locate::SphereLocator::new(&wk) else {
        return (b.sphere_points().to_vec(), usize::MAX);
    };
    let (locs, _) = loc.locate_all(b.sphere_points());
    let kp = k.positions();
    let sphere: Vec<V3> = locs
        .iter()
        .map(|l| {
            let p = crate::remesh::interpolate(l, k.faces(), kp);
            let n = dot(p, p).sqrt();
            p.map(|t| t / n)
        })
        .collect();
    let flips = count_flips(&sphere, b.surface.faces());
    (sphere, flips)
}

/// The objective of one warp step and its gradient, for checking against an independent
/// implementation: A's shape `a` on K's `faces` of one level (`#N by 3`), B's parametrized
/// surface `b`, the base points `base` (`#N by 3`, unit: the warp so far at K's points), the
/// step's `degree`, penalty weight `lambda`, `group` and coefficients `c` (2L(L+2)). Returns
/// `(E(c), ∂E/∂c)`; `E = +∞` and an empty gradient when a face of the warped points turns over.
#[allow(clippy::too_many_arguments)]
pub fn srnf_step_objective(
    a: &[V3],
    faces: &[[u32; 3]],
    b: &ParametrizedSurface,
    base: &[V3],
    degree: usize,
    lambda: f64,
    group: Group,
    c: &[f64],
) -> Result<(f64, Vec<f64>), ElasticError> {
    super::check_shape(a, faces, 0)?;
    if base.len() != a.len() {
        return Err(ElasticError::SizeMismatch {
            shape: 1,
            expected: a.len(),
            got: base.len(),
        });
    }
    let nb = if degree == 0 {
        3 * base.len()
    } else {
        field_count(degree)
    };
    crate::options::require(
        c.len() == nb,
        "coefficients",
        c.len(),
        "2L(L+2) numbers for the degree L (3 #N for a free-form step, degree 0)",
    )?;
    let qa = field(a, faces);
    let prob = StepObjective::new(b, faces, &qa, base, degree, lambda, group, Vec::new());
    let ev = prob.eval(c, true);
    Ok((ev.value, ev.grad))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optim::rng::SplitMix64;

    /// A smooth, non-convex test shape over the points `k` (bumps of low degree and an
    /// anisotropic stretch).
    fn shape(k: &[V3]) -> Vec<V3> {
        k.iter()
            .map(|p| {
                let r = 1.0 + 0.25 * (3.0 * p[0]).sin() * p[1] + 0.2 * p[2] * p[2];
                [1.6 * r * p[0], r * p[1], 0.8 * r * p[2] + 0.1 * p[0] * p[1]]
            })
            .collect()
    }

    /// A random smooth warp step of `degree` moving no point by more than `amp` radians.
    fn random_step(k: &[V3], degree: usize, amp: f64, seed: u64) -> Step {
        let mut rng = SplitMix64::new(seed);
        let nb = field_count(degree);
        let mut c: Vec<f64> = (0..nb).map(|_| rng.normal()).collect();
        let mut s = Scratch::default();
        let mut m = 0.0f64;
        for &p in k {
            fields_into(degree, p, &mut s.e, &mut s.y, &mut s.g);
            let mut d = [0.0; 3];
            for (ci, e) in c.iter().zip(&s.e) {
                for t in 0..3 {
                    d[t] += ci * e[t];
                }
            }
            m = m.max(dot(d, d).sqrt());
        }
        c.iter_mut().for_each(|x| *x *= amp / m);
        Step { degree, coeffs: c }
    }

    fn rot(t: f64) -> [[f64; 3]; 3] {
        let (c, s) = (t.cos(), t.sin());
        [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]
    }

    /// The gradient of a step's objective matches central differences of its value, in
    /// random directions, at a point away from c = 0.
    #[test]
    fn step_gradient_matches_finite_differences() {
        let k = icosphere(3).unwrap();
        let kp = k.positions();
        let a = shape(kp);
        // B: another smooth shape over a warped sphere map.
        let psi = random_step(kp, 3, 0.2, 7);
        let mut s = Scratch::default();
        let sigma: Vec<V3> = kp.iter().map(|&p| step_apply(&psi, p, &mut s)).collect();
        let bpos: Vec<V3> = shape(kp).iter().map(|p| [p[0], 1.1 * p[1], p[2]]).collect();
        let b =
            ParametrizedSurface::from_points(Mesh::new(bpos, k.faces().to_vec()).unwrap(), sigma)
                .unwrap();
        for degree in [3, 0] {
            let mut rng = SplitMix64::new(3);
            let nb = if degree == 0 {
                3 * kp.len()
            } else {
                field_count(degree)
            };
            let c: Vec<f64> = (0..nb)
                .map(|_| if degree == 0 { 0.002 } else { 0.01 } * rng.normal())
                .collect();
            let (e0, g) =
                srnf_step_objective(&a, k.faces(), &b, kp, degree, 1e-3, Group::SO3, &c).unwrap();
            assert!(e0.is_finite() && e0 > 0.01, "{e0}");
            let h = 1e-6;
            for trial in 0..4 {
                let dir: Vec<f64> = (0..c.len()).map(|_| rng.normal()).collect();
                let at = |t: f64| {
                    let x: Vec<f64> = c.iter().zip(&dir).map(|(a, b)| a + t * b).collect();
                    srnf_step_objective(&a, k.faces(), &b, kp, degree, 1e-3, Group::SO3, &x)
                        .unwrap()
                        .0
                };
                let fd = (at(h) - at(-h)) / (2.0 * h);
                let an: f64 = g.iter().zip(&dir).map(|(a, b)| a * b).sum();
                assert!(
                    (fd - an).abs() < 1e-5 * an.abs().max(1e-3),
                    "{degree} {trial}: fd {fd} vs {an}"
                );
            }
        }
    }

    /// A shape and itself under a known random smooth diffeomorphism of the sphere (and a
    /// rotation in space) end at distance ≈ 0, flip-free, and the warp found is the known one.
    #[test]
    fn recovers_a_known_diffeomorphism() {
        let k = icosphere(3).unwrap();
        let kp = k.positions();
        let a = shape(kp);
        let psi = random_step(kp, 3, 0.25, 11);
        let mut s = Scratch::default();
        let sigma: Vec<V3> = kp.iter().map(|&p| step_apply(&psi, p, &mut s)).collect();
        assert_eq!(count_flips(&sigma, k.faces()), 0);
        let r = rot(0.6);
        let bpos: Vec<V3> = a
            .iter()
            .map(|p| [0, 1, 2].map(|i| r[i][0] * p[0] + r[i][1] * p[1] + r[i][2] * p[2]))
            .collect();
        let b = ParametrizedSurface::from_points(
            Mesh::new(bpos, k.faces().to_vec()).unwrap(),
            sigma.clone(),
        )
        .unwrap();
        let opts = ReparamOptions {
            schedule: vec![
                ReparamStep {
                    level: 3,
                    degree: 3,
                },
                ReparamStep {
                    level: 3,
                    degree: 6,
                },
            ],
            lambda: 0.0,
            max_iterations: 500,
            tolerance: 1e-12,
            group: Group::SO3,
        };
        let rp = srnf_reparametrize_surface(&a, &b, &opts).unwrap();
        assert!(rp.distance_before > 0.2, "{}", rp.distance_before);
        assert!(
            rp.distance < 1e-3,
            "{} from {}",
            rp.distance,
            rp.distance_before
        );
        assert_eq!(rp.distortion.flips, 0);
        // γ(k_v) is where the known ψ put k_v.
        let err = rp
            .targets
            .iter()
            .zip(&sigma)
            .map(|(x, y)| crate::sphere::spherical::arc(*x, *y))
            .fold(0.0f64, f64::max);
        assert!(err < 1e-2, "largest arc error {err}");
        // O undoes the rotation.
        for (j, row) in r.iter().enumerate() {
            for (i, x) in row.iter().enumerate() {
                assert!((rp.rotation[i][j] - x).abs() < 1e-3);
            }
        }
    }
}
