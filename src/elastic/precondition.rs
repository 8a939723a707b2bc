//! The preconditioner of path straightening: an approximate inverse Hessian of the path
//! energy over the interior shapes, applied as L-BFGS's initial matrix.
//!
//! **Formula.** With the metric frozen at one shape `q̄` (the middle shape of the path) and
//! made isotropic, the path energy is `(T − 1) Σ_i (x_{i+1} − x_i)ᵀ A (x_{i+1} − x_i)` per
//! coordinate, with `A = (a0 + ε) M + c̄ K + a2 K M⁻¹ K`: `M` the lumped vertex areas, `K` the
//! cotangent stiffness (`hᵀ K h = Σ_f a_f |∇h|²`, the first-order terms when all four
//! coefficients are 1), `c̄ = (2 a1 + b1 + 2 c1 + d1)/6` (each coefficient weighted by the
//! dimension of its part of `dh`: 2 shear, 1 stretch, 2 normal, 1 rotation, out of 6) and
//! `ε = 1e-9 (a0 + c̄ + a2)` a ridge. Its Hessian over the `T − 2` interior shapes is
//! `2 (T − 1) K_t ⊗ A` with `K_t = tridiag(−1, 2, −1)`, whose eigenvectors are the discrete
//! sines `φ_k(i) = √(2/(T−1)) sin(π k i/(T − 1))` with eigenvalues
//! `λ_k = 2 − 2 cos(π k/(T − 1))`. So `P⁻¹ r = Σ_k φ_k ⊗ (2 (T − 1) λ_k A)⁻¹ (φ_kᵀ r)`: one
//! sparse Cholesky factorization of `A` (faer, approximate minimum degree ordering) serves
//! every time mode and coordinate, `3 (T − 2)` pairs of triangular solves per application.
//!
//! **Why this one.** The Laplacian term makes the energy's Hessian scale like the
//! bi-Laplacian, whose condition number grows like `#V²`, and the first-order terms like the
//! Laplacian; the space-time operator above takes both and the time coupling out. The exact
//! Gauss–Newton matrix of the frozen metric (the anisotropic 3 × 3 blocks of the first-order
//! terms) was measured as the alternative and lost: on horse_ref → horse-05 with the default
//! preset (both without the scaling γ of [`super::geodesic`]), 1,070 L-BFGS iterations and
//! 5,311 evaluations against 469 iterations with this one (the frozen metric misses how fast
//! `G` grows as a face shrinks, so its steps are too long and the line search halves them).

use super::coefficients::Coefficients;
use super::ElasticError;
use crate::mesh::geometry::{dot, sub};
use crate::optim::cholesky::Cholesky;
use faer::sparse::Triplet;
use rayon::prelude::*;
use std::collections::BTreeMap;

type V3 = [f64; 3];

/// The factored spatial operator `A` and the path's frame count.
pub(crate) struct Preconditioner {
    factor: Cholesky,
    /// `A`'s upper-triangle entries (duplicates summed by the product that uses them).
    #[cfg(test)]
    entries: Vec<(u32, u32, f64)>,
    n: usize,
    frames: usize,
}

/// Lumped areas and the cotangent stiffness (off-diagonal entries `(u, v, K_uv)`, `u < v`,
/// summed per edge) of the shape `q`.
fn stiffness(q: &[V3], faces: &[[u32; 3]]) -> (Vec<f64>, BTreeMap<(usize, usize), f64>) {
    let mut m = vec![0.0; q.len()];
    let mut k = BTreeMap::new();
    for f in faces {
        let c = f.map(|v| v as usize);
        let (e1, e2) = (sub(q[c[1]], q[c[0]]), sub(q[c[2]], q[c[0]]));
        let (g11, g12, g22) = (dot(e1, e1), dot(e1, e2), dot(e2, e2));
        let sd = (g11 * g22 - g12 * g12).max(0.0).sqrt();
        for &v in &c {
            m[v] += sd / 6.0;
        }
        if sd > 0.0 {
            for (u, v, num) in [
                (c[1], c[2], g12),
                (c[2], c[0], g11 - g12),
                (c[0], c[1], g22 - g12),
            ] {
                *k.entry((u.min(v), u.max(v))).or_insert(0.0) -= 0.5 * num / sd;
            }
        }
    }
    (m, k)
}

impl Preconditioner {
    /// Builds and factors `A` at the shape `q` (`#V by 3`) for paths of `frames` shapes.
    pub(crate) fn new(
        q: &[V3],
        faces: &[[u32; 3]],
        c: &Coefficients,
        frames: usize,
    ) -> Result<Self, ElasticError> {
        let n = q.len();
        let (m, k) = stiffness(q, faces);
        if let Some(v) = m.iter().position(|&x| !(x > 0.0 && x.is_finite())) {
            return Err(ElasticError::Degenerate {
                shape: 0,
                vertex: v,
            });
        }
        let cbar = (2.0 * c.a1 + c.b1 + 2.0 * c.c1 + c.d1) / 6.0;
        let eps = 1e-9 * (c.a0 + cbar + c.a2);
        // Rows of K as adjacency lists (with the diagonal), for K M⁻¹ K.
        let mut rows: Vec<Vec<(usize, f64)>> = vec![Vec::new(); n];
        let mut diag = vec![0.0; n];
        for (&(u, v), &w) in &k {
            rows[u].push((v, w));
            rows[v].push((u, w));
            diag[u] -= w;
            diag[v] -= w;
        }
        for (u, r) in rows.iter_mut().enumerate() {
            r.push((u, diag[u]));
        }
        // Upper-triangle triplets; faer sums duplicates.
        let mut trip: Vec<Triplet<usize, usize, f64>> = Vec::with_capacity(40 * n);
        for u in 0..n {
            trip.push(Triplet::new(u, u, (c.a0 + eps) * m[u] + cbar * diag[u]));
        }
        for (&(u, v), &w) in &k {
            trip.push(Triplet::new(u, v, cbar * w));
        }
        if c.a2 > 0.0 {
            for (v, r) in rows.iter().enumerate() {
                let s = c.a2 / m[v];
                for &(a, wa) in r {
                    for &(b, wb) in r {
                        if a <= b {
                            trip.push(Triplet::new(a, b, s * wa * wb));
                        }
                    }
                }
            }
        }
        let factor = Cholesky::new(n, &trip).ok_or(ElasticError::Factorization { vertices: n })?;
        Ok(Preconditioner {
            factor,
            #[cfg(test)]
            entries: trip
                .iter()
                .map(|t| (t.row as u32, t.col as u32, t.val))
                .collect(),
            n,
            frames,
        })
    }

    /// `P x = 2 (T − 1) (K_t ⊗ A) x` for `x` over the interior shapes (`(T − 2)·#V`), the model
    /// Hessian itself (a sparse product): what [`Preconditioner::apply`] inverts, for its test.
    #[cfg(test)]
    fn forward(&self, x: &[V3]) -> Vec<V3> {
        let (n, t) = (self.n, self.frames);
        let inner = t - 2;
        let w = 2.0 * (t - 1) as f64;
        let ax: Vec<Vec<V3>> = (0..inner)
            .map(|i| {
                let xi = &x[i * n..(i + 1) * n];
                let mut y = vec![[0.0; 3]; n];
                for &(a, b, v) in &self.entries {
                    let (a, b) = (a as usize, b as usize);
                    for d in 0..3 {
                        y[a][d] += v * xi[b][d];
                        if a != b {
                            y[b][d] += v * xi[a][d];
                        }
                    }
                }
                y
            })
            .collect();
        let mut out = vec![[0.0; 3]; inner * n];
        for i in 0..inner {
            for (v, o) in out[i * n..(i + 1) * n].iter_mut().enumerate() {
                for d in 0..3 {
                    let mut s = 2.0 * ax[i][v][d];
                    if i > 0 {
                        s -= ax[i - 1][v][d];
                    }
                    if i + 1 < inner {
                        s -= ax[i + 1][v][d];
                    }
                    o[d] = w * s;
                }
            }
        }
        out
    }

    /// Applies `P⁻¹` to `r`, the gradient over the interior shapes (`(T − 2)·#V` vectors, shape
    /// after shape). Each (mode, coordinate) solve is independent and exact, so the result does
    /// not depend on the thread count.
    pub(crate) fn apply(&self, r: &[V3]) -> Vec<V3> {
        let (n, t) = (self.n, self.frames);
        let inner = t - 2;
        let w = (t - 1) as f64;
        let norm = (2.0 / w).sqrt();
        let phi = |k: usize, i: usize| norm * (std::f64::consts::PI * (k * i) as f64 / w).sin();
        // Columns (mode k, coordinate d): the projected right-hand sides, solved in parallel.
        let cols: Vec<Vec<f64>> = (0..inner * 3)
            .into_par_iter()
            .map(|col| {
                let (k, d) = (col / 3 + 1, col % 3);
                let lam = 2.0 - 2.0 * (std::f64::consts::PI * k as f64 / w).cos();
                let scale = 1.0 / (2.0 * w * lam);
                let mut x = vec![0.0; n];
                for i in 0..inner {
                    let p = phi(k, i + 1) * scale;
                    for (xv, rv) in x.iter_mut().zip(&r[i * n..(i + 1) * n]) {
                        *xv += p * rv[d];
                    }
                }
                self.factor
                    .solve_in_place(&mut x, &mut self.factor.scratch());
                x
            })
            .collect();
        let mut out = vec![[0.0; 3]; inner * n];
        for i in 0..inner {
            for k in 1..=inner {
                let p = phi(k, i + 1);
                for d in 0..3 {
                    let x = &cols[(k - 1) * 3 + d];
                    for (o, xv) in out[i * n..(i + 1) * n].iter_mut().zip(x) {
                        o[d] += p * xv;
                    }
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optim::rng::SplitMix64;
    use crate::sphere::icosphere;

    /// `P⁻¹` inverts the operator it models: applied to `2 (T − 1) (K_t ⊗ A) x` it gives back
    /// `x` (checked through the quadratic form `xᵀ A x` of an isotropic metric, where `A` is
    /// exactly the matrix of `G`: a0 = 1, the four first-order coefficients 1, a2 = 0).
    #[test]
    fn inverts_the_model_operator() {
        let s = icosphere(1).unwrap();
        let (q, f) = (s.positions().to_vec(), s.faces().to_vec());
        let n = q.len();
        let c = Coefficients::from_array([1.0, 1.0, 1.0, 1.0, 1.0, 0.0]);
        let t = 5;
        let pre = Preconditioner::new(&q, &f, &c, t).unwrap();
        let mut r = SplitMix64::new(4);
        let x: Vec<V3> = (0..(t - 2) * n)
            .map(|_| [r.symmetric(), r.symmetric(), r.symmetric()])
            .collect();
        // The gradient of (T − 1) Σ_i G_q(x_{i+1} − x_i) with fixed zero endpoints.
        let mut path = vec![[0.0; 3]; t * n];
        path[n..(t - 1) * n].copy_from_slice(&x);
        let w = (t - 1) as f64;
        let mut g = vec![[0.0; 3]; t * n];
        for i in 0..t - 1 {
            let h: Vec<V3> = (0..n)
                .map(|v| sub(path[(i + 1) * n + v], path[i * n + v]))
                .collect();
            // ∇_h G_q(h, h) by central differences of the exact quadratic form.
            for v in 0..n {
                for d in 0..3 {
                    let mut hp = h.clone();
                    let mut hm = h.clone();
                    hp[v][d] += 1e-4;
                    hm[v][d] -= 1e-4;
                    let gd = (crate::elastic::h2::h2_norm2(&q, &hp, &f, &c)
                        - crate::elastic::h2::h2_norm2(&q, &hm, &f, &c))
                        / 2e-4;
                    g[(i + 1) * n + v][d] += w * gd;
                    g[i * n + v][d] -= w * gd;
                }
            }
        }
        let back = pre.apply(&g[n..(t - 1) * n]);
        // And `forward` is the operator `apply` inverts.
        let again = pre.apply(&pre.forward(&x));
        let err2 = again
            .iter()
            .zip(&x)
            .map(|(a, b)| dot(sub(*a, *b), sub(*a, *b)))
            .sum::<f64>()
            .sqrt();
        let err = back
            .iter()
            .zip(&x)
            .map(|(a, b)| dot(sub(*a, *b), sub(*a, *b)))
            .sum::<f64>()
            .sqrt();
        let norm = x.iter().map(|a| dot(*a, *a)).sum::<f64>().sqrt();
        assert!(err < 1e-6 * norm, "{err:e} vs {norm}");
        assert!(err2 < 1e-9 * norm, "{err2:e} vs {norm}");
    }
}
