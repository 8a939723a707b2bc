//! The alignment objective H(R) = Σ_v ‖N_A(v) − U_R N_B(Rᵀv)‖² (Mio, Bowers et al., "Parametrization, alignment and shape of spherical surfaces", sections 3–4) with the
//! closed-form orthogonal Procrustes U_R inside, evaluated exactly through B's point locator,
//! and its gradient on SO(3).

use super::field::normal_and_jacobian;
use super::AlignError;
use crate::mesh::geometry::cross;
use crate::procrustes::{orthogonal_fit, Group};
use crate::remesh::{NormalSource, ParametrizedSurface};
use crate::sphere::rotation::{exp_so3, mat_mul, mat_t_vec, Mat3};
use rayon::prelude::*;

/// K vertices per partial sum of the parallel reductions (fixed, so sums are combined in the
/// same order on any number of threads).
const CHUNK: usize = 512;

/// H and U_R from the cross-covariance `m = Σ_v N_A(v) N_B(v; R)ᵀ` and the squared norms:
/// H = Σ‖N_A‖² + Σ‖N_B‖² − 2 max_U tr(m Uᵀ) (the maximum from [`orthogonal_fit`]: σ₁+σ₂+σ₃ in
/// O(3), σ₁+σ₂−σ₃ when SO(3) has to flip). Returns (H, U, whether U is a reflection).
pub(crate) fn h_from_cov(
    m: &Mat3,
    na2: f64,
    nb2: f64,
    group: Group,
) -> Result<(f64, Mat3, bool), AlignError> {
    let fit = orthogonal_fit(m, group)?;
    // Rounding can make H a tiny negative number at a perfect match.
    Ok((
        (na2 + nb2 - 2.0 * fit.trace).max(0.0),
        fit.rotation,
        fit.reflection,
    ))
}

/// One exact evaluation of the objective.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Evaluation {
    /// H(R).
    pub h: f64,
    /// U_R (rows).
    pub u: Mat3,
    /// Whether U_R is a reflection.
    pub reflection: bool,
    /// dH/dω of H(R exp(\[ω\]×)) at ω = 0 (zero when not requested).
    pub grad: [f64; 3],
    /// Gauss–Newton approximation of the Hessian of H in ω, 2 Σ_v B_vᵀ B_v with
    /// B_v = J_v \[p_v\]× the derivative of N_B(v; R exp(\[ω\]×)) (U's variation neglected); zero
    /// when the gradient is not requested or the field is piecewise constant.
    pub gauss_newton: Mat3,
}

/// Exact evaluator of H over K for a fixed pair; keeps, per K vertex, the face where the last
/// evaluation located it, so that re-locating under a nearby rotation is a walk of a step or two.
pub struct Evaluator<'a> {
    a: &'a [[f64; 3]],
    k: &'a [[f64; 3]],
    b: &'a ParametrizedSurface,
    source: NormalSource,
    group: Group,
    na2: f64,
    hints: Vec<u32>,
    /// Per K vertex: (p = Rᵀv, N_B(p), dN_B/dp), reused by the gradient pass.
    work: Vec<([f64; 3], [f64; 3], Mat3)>,
    /// Number of evaluations so far.
    pub evaluations: usize,
}

impl<'a> Evaluator<'a> {
    /// Evaluator for N_A on K (`a`, #K by 3), K's vertices `k` and surface B.
    pub fn new(
        a: &'a [[f64; 3]],
        k: &'a [[f64; 3]],
        b: &'a ParametrizedSurface,
        source: NormalSource,
        group: Group,
    ) -> Self {
        let na2 = a
            .iter()
            .map(|v| v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
            .sum();
        Evaluator {
            a,
            k,
            b,
            source,
            group,
            na2,
            hints: vec![u32::MAX; k.len()],
            work: vec![([0.0; 3], [0.0; 3], [[0.0; 3]; 3]); k.len()],
            evaluations: 0,
        }
    }

    /// H(R), U_R and, when `gradient`, dH/dω. The gradient holds U fixed at U_R, which is exact
    /// because U_R minimizes H over the group (envelope theorem): with p_v = Rᵀv, the rotation
    /// R exp(\[ω\]×) moves p_v by −ω × p_v, so with |N_B| ≡ 1,
    /// dH/dω = −2 Σ_v ⟨N_A(v), U_R dN_B/dp (p_v × ·)⟩ = 2 Σ_v p_v × (J_vᵀ U_Rᵀ N_A(v)).
    /// For [`NormalSource::Face`] (piecewise-constant field, J = 0 almost everywhere) the gradient
    /// is taken by central differences with a 1e-3 rad step (0.06°, several K spacings at the
    /// usual levels, so the differences see the field's jumps averaged).
    pub fn eval(&mut self, r: &Mat3, gradient: bool) -> Result<Evaluation, AlignError> {
        self.evaluations += 1;
        let b = self.b;
        let source = self.source;
        let k = self.k;
        self.work
            .par_iter_mut()
            .zip(self.hints.par_iter_mut())
            .enumerate()
            .for_each(|(i, (w, hint))| {
                let p = mat_t_vec(r, k[i]);
                let mut rng = (i as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
                let (loc, _, _) = b.locator.walk_from(*hint, p, &mut rng);
                *hint = loc.face;
                let (n, j) = if gradient && source == NormalSource::Vertex {
                    normal_and_jacobian(b, &loc, p, source)
                } else {
                    (b.normal(&loc, source), [[0.0; 3]; 3])
                };
                *w = (p, n, j);
            });
        // Partial sums over fixed chunks, combined in chunk order: the result does not depend on
        // the thread count or on work stealing (a rayon fold/reduce tree would).
        let partial: Vec<(Mat3, f64)> = self
            .work
            .par_chunks(CHUNK)
            .zip(self.a.par_chunks(CHUNK))
            .map(|(ws, avs)| {
                let mut m = [[0.0; 3]; 3];
                let mut s = 0.0;
                for ((_, n, _), av) in ws.iter().zip(avs) {
                    for i in 0..3 {
                        for j in 0..3 {
                            m[i][j] += av[i] * n[j];
                        }
                    }
                    s += n[0] * n[0] + n[1] * n[1] + n[2] * n[2];
                }
                (m, s)
            })
            .collect();
        let mut m = [[0.0; 3]; 3];
        let mut nb2 = 0.0;
        for (pm, ps) in &partial {
            for i in 0..3 {
                for j in 0..3 {
                    m[i][j] += pm[i][j];
                }
            }
            nb2 += ps;
        }
        let (h, u, reflection) = h_from_cov(&m, self.na2, nb2, self.group)?;
        let mut grad = [0.0; 3];
        let mut gauss_newton = [[0.0; 3]; 3];
        if gradient {
            if source == NormalSource::Vertex {
                let partial: Vec<([f64; 3], Mat3)> = self
                    .work
                    .par_chunks(CHUNK)
                    .zip(self.a.par_chunks(CHUNK))
                    .map(|(ws, avs)| {
                        let mut g = [0.0; 3];
                        let mut gn = [[0.0; 3]; 3];
                        for ((p, _, j), av) in ws.iter().zip(avs) {
                            let c = mat_t_vec(&u, *av);
                            let jt_c = mat_t_vec(j, c);
                            let d = cross(*p, jt_c);
                            for i in 0..3 {
                                g[i] += d[i];
                            }
                            // B = J [p]×: column i is J (p × e_i).
                            let px = [[0.0, -p[2], p[1]], [p[2], 0.0, -p[0]], [-p[1], p[0], 0.0]];
                            let b = mat_mul(j, &px);
                            for r in 0..3 {
                                for q in 0..3 {
                                    gn[r][q] +=
                                        b[0][r] * b[0][q] + b[1][r] * b[1][q] + b[2][r] * b[2][q];
                                }
                            }
                        }
                        (g, gn)
                    })
                    .collect();
                let mut g = [0.0; 3];
                let mut gn = [[0.0; 3]; 3];
                for (pg, pm) in &partial {
                    for i in 0..3 {
                        g[i] += pg[i];
                        for q in 0..3 {
                            gn[i][q] += pm[i][q];
                        }
                    }
                }
                grad = g.map(|x| 2.0 * x);
                gauss_newton = gn.map(|row| row.map(|x| 2.0 * x));
            } else {
                let step = 1e-3;
                for axis in 0..3 {
                    let mut w = [0.0; 3];
                    w[axis] = step;
                    let rp = mat_mul(r, &exp_so3(w));
                    w[axis] = -step;
                    let rm = mat_mul(r, &exp_so3(w));
                    let hp = self.eval(&rp, false)?.h;
                    let hm = self.eval(&rm, false)?.h;
                    grad[axis] = (hp - hm) / (2.0 * step);
                }
            }
        }
        Ok(Evaluation {
            h,
            u,
            reflection,
            grad,
            gauss_newton,
        })
    }
}
