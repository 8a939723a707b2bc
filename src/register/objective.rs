//! The registration objective of one warp step and its exact gradient.
//!
//! Sample points v (vertices of an icosphere, on B's rigidly aligned sphere) carry B's features
//! F_B(v). A step with coefficients c moves the current sample positions p_v (the images of v
//! under the steps already taken) to q_v = normalize(p_v + Σ_j c_j e_j(p_v)) on A's sphere, where
//! A's features are interpolated: F_A(q) = Σ_i λ_i(q) F_A[corner i] with the central-projection
//! barycentric coordinates of q in the spherical triangle of A's parametrization that contains it
//! (the coordinates used by remeshing, [`crate::remesh::locate`]). The objective is
//!
//! E(c) = (1/W) Σ_v w_v ‖F_A(q_v) − F_B(v)‖² + Σ_j κ_j c_j²,  W = Σ_v w_v,
//!
//! with κ_j = λ l_j(l_j + 1) (the Dirichlet norm of the step's displacement, see
//! [`super::harmonics`]). Gradient: λ(q̃) = M q̃ / (s · q̃) is homogeneous of degree 0 in the
//! unnormalized q̃ = p + Σ c_j e_j, with rows M_0 = b × c, M_1 = c × a, M_2 = a × b and
//! s = M_0 + M_1 + M_2 (a, b, c the triangle's sphere corners), so the normalization drops out
//! and dF/dq̃ = (Σ_i F_i M_i − F(q̃) s) / (s · q̃); then ∂E/∂c_j = (2/W) Σ_v w_v
//! (dF/dq̃ᵀ r_v) · e_j(p_v) + 2κ_j c_j with r_v the residual. The interpolant is continuous and
//! piecewise smooth (its gradient jumps across A's edges), which the line search tolerates.
//!
//! Sums over sample points are taken in fixed chunks in order, so the value and gradient do not
//! depend on the thread count.

use super::harmonics::{field_count, field_degrees, fields_into};
use super::warp::normalize;
use crate::mesh::geometry::{cross, dot};
use crate::remesh::locate::SphereLocator;
use crate::sphere::spherical::orientation;
use rayon::prelude::*;

/// Points per chunk of the fixed-order sums (fixed, so rounding does not depend on threads).
const CHUNK: usize = 256;

/// A per-vertex feature field on a parametrized sphere.
pub(crate) struct FeatureField<'a> {
    /// Locator of the parametrization.
    pub locator: &'a SphereLocator,
    /// Features per vertex (#V rows of `dim` values, row-major).
    pub values: &'a [f64],
    /// Features per vertex.
    pub dim: usize,
}

impl FeatureField<'_> {
    /// The features at the directions `q` (unit vectors), row-major #q × `dim`, each point
    /// located from scratch (in parallel; the result does not depend on the thread count).
    pub(crate) fn sample(&self, q: &[[f64; 3]]) -> Vec<f64> {
        let d = self.dim;
        let rows: Vec<Vec<f64>> = q
            .par_iter()
            .map(|&p| {
                let mut out = vec![0.0; d];
                let loc = self.locator.locate(p);
                self.eval(p, loc.face, &mut out, None);
                out
            })
            .collect();
        rows.into_iter().flatten().collect()
    }

    /// Features at the direction `q` (any nonzero length), with dF/dq when `grad` is given
    /// (`dim` rows of 3), locating from face `hint`; returns the face found.
    pub(crate) fn eval(
        &self,
        q: [f64; 3],
        hint: u32,
        out: &mut [f64],
        grad: Option<&mut [[f64; 3]]>,
    ) -> u32 {
        let mut rng = (hint as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
        let (loc, _, _) = self.locator.walk_from(hint, q, &mut rng);
        let t = self.locator.faces()[loc.face as usize];
        let pts = self.locator.points();
        let (a, b, c) = (pts[t[0] as usize], pts[t[1] as usize], pts[t[2] as usize]);
        let d = self.dim;
        let rows = [
            &self.values[t[0] as usize * d..][..d],
            &self.values[t[1] as usize * d..][..d],
            &self.values[t[2] as usize * d..][..d],
        ];
        for k in 0..d {
            out[k] = loc.bary[0] * rows[0][k] + loc.bary[1] * rows[1][k] + loc.bary[2] * rows[2][k];
        }
        if let Some(g) = grad {
            let m = [cross(b, c), cross(c, a), cross(a, b)];
            let s = [
                m[0][0] + m[1][0] + m[2][0],
                m[0][1] + m[1][1] + m[2][1],
                m[0][2] + m[1][2] + m[2][2],
            ];
            let sq = dot(s, q);
            let inv = if sq.abs() > 1e-300 { 1.0 / sq } else { 0.0 };
            for k in 0..d {
                for x in 0..3 {
                    g[k][x] = (rows[0][k] * m[0][x] + rows[1][k] * m[1][x] + rows[2][k] * m[2][x]
                        - out[k] * s[x])
                        * inv;
                }
            }
        }
        loc.face
    }
}

/// One warp step's problem: fixed sample positions and fields, targets, weights, penalties.
pub(crate) struct StepProblem<'a> {
    /// A's feature field.
    pub field: &'a FeatureField<'a>,
    /// Current sample positions p_v (#S).
    pub base: Vec<[f64; 3]>,
    /// e_j(p_v), #S × nb rows.
    basis: Vec<[f64; 3]>,
    /// Number of fields nb.
    pub nb: usize,
    /// F_B(v), #S × dim.
    pub target: &'a [f64],
    /// Sample weights w_v / W.
    pub weights: &'a [f64],
    /// κ_j per coefficient.
    pub kappa: Vec<f64>,
    /// Located face per sample (walk start of the next evaluation).
    pub hints: Vec<u32>,
    /// Sample triangulation (faces over the samples).
    faces: &'a [[u32; 3]],
    /// det[p_a, p_b, p_c] of every sample face at the base positions.
    det0: Vec<f64>,
    /// Weight μ of the area-distortion barrier (μ / #faces) Σ_f ln²(det_f / det0_f).
    pub mu: f64,
}

/// Value, gradient and images of one evaluation.
pub(crate) struct Evaluation {
    /// E(c) (+∞ when a sample face folds).
    pub value: f64,
    /// Feature part of E (without the penalties).
    pub data: f64,
    /// ∂E/∂c.
    pub grad: Vec<f64>,
    /// q_v.
    pub images: Vec<[f64; 3]>,
    /// Sample faces not strictly positive (exact test).
    pub folds: usize,
}

fn det3(a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> f64 {
    dot(a, cross(b, c))
}

impl<'a> StepProblem<'a> {
    /// Sets up the step of `degree` with penalty weights `lambda` (Dirichlet) and `mu` (area
    /// barrier over `faces`) at the sample positions `base`.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn new(
        field: &'a FeatureField<'a>,
        base: Vec<[f64; 3]>,
        faces: &'a [[u32; 3]],
        degree: usize,
        lambda: f64,
        mu: f64,
        target: &'a [f64],
        weights: &'a [f64],
        hints: Vec<u32>,
    ) -> Self {
        let nb = field_count(degree);
        let basis: Vec<[f64; 3]> = base
            .par_iter()
            .map_init(
                || (Vec::new(), Vec::new(), Vec::new()),
                |(e, y, g), &p| {
                    fields_into(degree, p, e, y, g);
                    e.clone()
                },
            )
            .flatten()
            .collect();
        let kappa = field_degrees(degree)
            .iter()
            .map(|&l| lambda * (l * (l + 1)) as f64)
            .collect();
        let det0 = faces
            .iter()
            .map(|f| {
                det3(
                    base[f[0] as usize],
                    base[f[1] as usize],
                    base[f[2] as usize],
                )
            })
            .collect();
        StepProblem {
            field,
            base,
            basis,
            nb,
            target,
            weights,
            kappa,
            hints,
            faces,
            det0,
            mu,
        }
    }

    /// Σ_j d_j e_j(p_v): the tangent displacement of sample v for coefficients d.
    pub(crate) fn displacement(&self, v: usize, d: &[f64]) -> [f64; 3] {
        let mut q = [0.0; 3];
        let e = &self.basis[v * self.nb..(v + 1) * self.nb];
        for (dj, ej) in d.iter().zip(e) {
            q[0] += dj * ej[0];
            q[1] += dj * ej[1];
            q[2] += dj * ej[2];
        }
        q
    }

    /// Phase 1 of [`Self::eval`], per sample in fixed chunks: the displaced point q̃, the
    /// features there, the data term Σ w |F(q̃) − F_B|² and its gradient in q̃, the faces found.
    #[allow(clippy::type_complexity)]
    fn data_term(
        &self,
        c: &[f64],
        with_grad: bool,
    ) -> (f64, Vec<[f64; 3]>, Vec<[f64; 3]>, Vec<u32>) {
        let dim = self.field.dim;
        let n = self.base.len();
        let this = self;
        // Phase 1, per sample: image, features, data term and its gradient in q̃.
        struct Part {
            data: f64,
            raw: Vec<[f64; 3]>,
            g3: Vec<[f64; 3]>,
            faces: Vec<u32>,
        }
        let parts: Vec<Part> = (0..n.div_ceil(CHUNK))
            .into_par_iter()
            .map(|ch| {
                let lo = ch * CHUNK;
                let hi = (lo + CHUNK).min(n);
                let mut part = Part {
                    data: 0.0,
                    raw: Vec::with_capacity(hi - lo),
                    g3: Vec::with_capacity(hi - lo),
                    faces: Vec::with_capacity(hi - lo),
                };
                let mut f = vec![0.0; dim];
                let mut df = vec![[0.0; 3]; dim];
                for v in lo..hi {
                    let mut q = this.base[v];
                    let d = this.displacement(v, c);
                    q = [q[0] + d[0], q[1] + d[1], q[2] + d[2]];
                    let face = this.field.eval(
                        q,
                        this.hints[v],
                        &mut f,
                        if with_grad { Some(&mut df) } else { None },
                    );
                    let w = this.weights[v];
                    let t = &this.target[v * dim..(v + 1) * dim];
                    let mut g3 = [0.0; 3];
                    for k in 0..dim {
                        let r = f[k] - t[k];
                        part.data += w * r * r;
                        if with_grad {
                            for x in 0..3 {
                                g3[x] += 2.0 * w * r * df[k][x];
                            }
                        }
                    }
                    part.raw.push(q);
                    part.g3.push(g3);
                    part.faces.push(face);
                }
                part
            })
            .collect();
        let mut data = 0.0;
        let mut raw = Vec::with_capacity(n);
        let mut g3 = Vec::with_capacity(n);
        let mut hint_faces = Vec::with_capacity(n);
        for p in parts {
            data += p.data;
            raw.extend(p.raw);
            g3.extend(p.g3);
            hint_faces.extend(p.faces);
        }
        (data, raw, g3, hint_faces)
    }

    /// Phase 2 of [`Self::eval`], per sample face in a fixed order: the area barrier
    /// (μ/#F) Σ ln²(det/det₀) of the unfolded sample triangulation and its gradient in the
    /// images.
    fn barrier(&self, images: &[[f64; 3]], with_grad: bool) -> (f64, Vec<[f64; 3]>) {
        let n = images.len();
        let mut barrier = 0.0;
        let mut gq = vec![[0.0; 3]; if with_grad && self.mu > 0.0 { n } else { 0 }];
        if self.mu > 0.0 {
            let wf = self.mu / self.faces.len().max(1) as f64;
            for (f, t) in self.faces.iter().enumerate() {
                let p = t.map(|v| images[v as usize]);
                let det = det3(p[0], p[1], p[2]);
                let l = (det / self.det0[f]).ln();
                barrier += wf * l * l;
                if with_grad {
                    // d ln det / d p_i = (p_j × p_k) / det, (i, j, k) cyclic.
                    let s = 2.0 * wf * l / det;
                    for i in 0..3 {
                        let g = cross(p[(i + 1) % 3], p[(i + 2) % 3]);
                        let gv = &mut gq[t[i] as usize];
                        for x in 0..3 {
                            gv[x] += s * g[x];
                        }
                    }
                }
            }
        }
        (barrier, gq)
    }

    /// Phase 3 of [`Self::eval`], per sample in fixed chunks: the gradient chained to the
    /// coefficients (through the normalization for the barrier's part).
    fn chain(
        &self,
        g3: &[[f64; 3]],
        gq: &[[f64; 3]],
        images: &[[f64; 3]],
        raw: &[[f64; 3]],
    ) -> Vec<f64> {
        let n = images.len();
        let nb = self.nb;
        let this = self;
        let mut grad = vec![0.0; nb];
        {
            let partial: Vec<Vec<f64>> = (0..n.div_ceil(CHUNK))
                .into_par_iter()
                .map(|ch| {
                    let lo = ch * CHUNK;
                    let hi = (lo + CHUNK).min(n);
                    let mut gc = vec![0.0; nb];
                    for v in lo..hi {
                        let mut g = g3[v];
                        if !gq.is_empty() {
                            // Through the normalization: dq/dq̃ = (I − q qᵀ)/|q̃|.
                            let q = images[v];
                            let inv = 1.0 / crate::mesh::geometry::norm(raw[v]);
                            let b = gq[v];
                            let d = dot(q, b);
                            for x in 0..3 {
                                g[x] += (b[x] - d * q[x]) * inv;
                            }
                        }
                        let e = &this.basis[v * nb..(v + 1) * nb];
                        for (gj, ej) in gc.iter_mut().zip(e) {
                            *gj += g[0] * ej[0] + g[1] * ej[1] + g[2] * ej[2];
                        }
                    }
                    gc
                })
                .collect();
            for p in partial {
                for (g, x) in grad.iter_mut().zip(&p) {
                    *g += x;
                }
            }
        }
        grad
    }

    /// Evaluates E, its gradient (if `with_grad`) and the images; updates the walk hints.
    pub(crate) fn eval(&mut self, c: &[f64], with_grad: bool) -> Evaluation {
        let (data, raw, g3, hint_faces) = self.data_term(c, with_grad);
        let images: Vec<[f64; 3]> = raw.iter().map(|&q| normalize(q)).collect();
        // Positive triangles can still wrap the sphere twice (a large step of a high-degree
        // warp): a sample triangulation that covers the sphere other than once counts as
        // folded.
        let mut folds = folded_faces(&images, self.faces);
        if folds == 0 && !covers_once(&images, self.faces) {
            folds = 1;
        }
        let (barrier, gq) = if folds == 0 {
            self.barrier(&images, with_grad)
        } else {
            (
                0.0,
                vec![
                    [0.0; 3];
                    if with_grad && self.mu > 0.0 {
                        images.len()
                    } else {
                        0
                    }
                ],
            )
        };
        let mut grad = if with_grad {
            self.chain(&g3, &gq, &images, &raw)
        } else {
            Vec::new()
        };
        let mut pen = 0.0;
        for (j, cj) in c.iter().enumerate() {
            pen += self.kappa[j] * cj * cj;
            if with_grad {
                grad[j] += 2.0 * self.kappa[j] * cj;
            }
        }
        self.hints = hint_faces;
        Evaluation {
            value: if folds > 0 {
                f64::INFINITY
            } else {
                data + pen + barrier
            },
            data,
            grad,
            images,
            folds,
        }
    }
}

/// Whether the positively oriented triangulation `faces` over `pts` covers the sphere once:
/// Σ signed areas (Van Oosterom–Strackee) / 4π within 0.5 of 1 (it is an integer up to
/// rounding when no face is flipped).
pub(crate) fn covers_once(pts: &[[f64; 3]], faces: &[[u32; 3]]) -> bool {
    let omega: f64 = faces
        .par_chunks(CHUNK)
        .map(|ch| {
            ch.iter()
                .map(|f| {
                    crate::sphere::spherical::signed_area(
                        pts[f[0] as usize],
                        pts[f[1] as usize],
                        pts[f[2] as usize],
                    )
                })
                .sum::<f64>()
        })
        .collect::<Vec<f64>>()
        .iter()
        .sum();
    (omega / (4.0 * std::f64::consts::PI) - 1.0).abs() < 0.5
}

/// Number of faces of `faces` (over the points `pts`) that are not strictly positively oriented
/// (exact predicate): folds of a warped sample triangulation.
pub(crate) fn folded_faces(pts: &[[f64; 3]], faces: &[[u32; 3]]) -> usize {
    faces
        .par_iter()
        .filter(|f| orientation(pts[f[0] as usize], pts[f[1] as usize], pts[f[2] as usize]) <= 0)
        .count()
}
