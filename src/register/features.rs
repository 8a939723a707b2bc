//! Pose-invariant intrinsic features: heat kernel signatures from the Laplace–Beltrami
//! eigenpairs of the cotangent Laplacian.
//!
//! References: J. Sun, M. Ovsjanikov & L. Guibas, "A concise and provably informative
//! multi-scale signature based on heat diffusion", SGP 2009 (the signature and its time range,
//! section 4); U. Pinkall & K. Polthier, "Computing discrete minimal surfaces and their
//! conjugates", Experimental Math. 1993 (cotangent weights); M. Meyer, M. Desbrun, P. Schröder
//! & A. Barr, "Discrete differential-geometry operators for triangulated 2-manifolds", 2003
//! (lumped barycentric mass).
//!
//! With the surface scaled to area 4π (so that eigenvalues, and hence diffusion times, do not
//! depend on its size), the stiffness matrix L_ij = −½(cot α_ij + cot β_ij), L_ii = −Σ_j L_ij
//! (positive semi-definite: it is the Dirichlet energy of the piecewise-linear hat functions) and
//! the lumped mass M_ii = ⅓ Σ area of the incident faces give the generalized problem
//! L φ = λ M φ. Its smallest eigenpairs are found as the largest of the shift-inverted symmetric
//! operator C = M^{1/2} (L + σM)^{-1} M^{1/2} (eigenvalues 1/(λ + σ), eigenvectors ψ = M^{1/2}φ),
//! applied through a sparse Cholesky factorization of L + σM (faer, AMD ordering), by the
//! Lanczos process with full reorthogonalization; everything runs sequentially, so
//! the result does not depend on the thread count.
//!
//! Why a hand-written Lanczos: faer's partial eigensolver (Krylov–Schur) needed 2.3 s for 60
//! eigenpairs of `sumner_horse_closed/horse-05` (8,431 vertices, one thread) although it applied
//! C only 180 times (0.1 s of sparse solves): its dense restart machinery dominated. One Lanczos
//! pass of 3 × 60 vectors with the reorthogonalization as matrix-vector products gives the same
//! eigenvalues (to 1e-8) in 0.4 s, and 100 eigenpairs in 0.9 s.
//!
//! The heat kernel signature at vertex x and time t is h(x, t) = Σ_k exp(−λ_k t) φ_k(x)²
//! (M-orthonormal φ_k). Features are its logarithm at `times` diffusion times, standardized per
//! time over the surface (area-weighted mean 0, standard deviation 1): the logarithm turns the
//! exponential decay in t into comparable ranges, the standardization removes what is not shape
//! (the overall level, which depends on the truncation and on the area normalization).

use super::RegisterError;
use crate::mesh::geometry::{cross, dot, norm, sub, surface_area, triangle_area};
use crate::mesh::Mesh;
use crate::optim::cholesky::Cholesky;
use faer::dyn_stack::MemBuffer;
use faer::reborrow::ReborrowMut;
use faer::sparse::Triplet;
use faer::Par;

/// Shift σ of the shift-invert operator (surface at area 4π): positive so that L + σM is
/// positive definite (L has the constants in its kernel), small against λ_2 (0.3–2 on the shared
/// meshes at area 4π; 2 for the round sphere), so the wanted eigenvalues 1/(λ + σ) stay well
/// separated.
pub(crate) const SHIFT: f64 = 0.01;

/// Relative residual bound of every wanted Ritz pair: far below the 1e-3 relative precision that
/// matters for signatures standardized per time (and reached within the first 3 × count
/// Lanczos vectors on every shared pose).
pub(crate) const EIGEN_TOL: f64 = 1e-8;

/// First Lanczos basis size, as a multiple of the eigenpairs wanted (3: every shared pose
/// converges there for 20–100 eigenpairs; the basis grows by `count` vectors when not).
pub(crate) const BASIS_FACTOR: usize = 3;

/// Largest Lanczos basis, as a multiple of the eigenpairs wanted (then the solver reports
/// failure).
pub(crate) const MAX_BASIS_FACTOR: usize = 8;

/// Laplace–Beltrami eigenpairs of a surface scaled to area 4π.
#[derive(Debug, Clone)]
pub struct Spectrum {
    /// Eigenvalues λ_0 ≤ λ_1 ≤ ... (λ_0 ≈ 0).
    pub values: Vec<f64>,
    /// M-orthonormal eigenvectors, `vectors[k][i]` = φ_k at vertex i.
    pub vectors: Vec<Vec<f64>>,
    /// Lumped vertex areas (surface at area 4π), #V.
    pub mass: Vec<f64>,
}

/// Cotangent stiffness triplets (upper triangle, both orders merged) and lumped mass of `mesh`
/// scaled to area 4π.
fn cotan_system(mesh: &Mesh) -> (Vec<(usize, usize, f64)>, Vec<f64>) {
    let nv = mesh.num_vertices();
    let s = (4.0 * std::f64::consts::PI / surface_area(mesh)).sqrt();
    let x: Vec<[f64; 3]> = mesh
        .positions()
        .iter()
        .map(|p| [p[0] * s, p[1] * s, p[2] * s])
        .collect();
    let mut mass = vec![0.0; nv];
    let mut diag = vec![0.0; nv];
    let mut off: Vec<(usize, usize, f64)> = Vec::with_capacity(3 * mesh.num_faces());
    for f in mesh.faces() {
        let v = f.map(|i| i as usize);
        let p = v.map(|i| x[i]);
        let a = triangle_area(p[0], p[1], p[2]);
        for &i in &v {
            mass[i] += a / 3.0;
        }
        for c in 0..3 {
            // cot of the angle at corner c, opposite the edge (c+1, c+2): atan2-free form
            // cot = (u·w)/|u×w|, clamped so that a degenerate face does not produce inf.
            let (i, j) = (v[(c + 1) % 3], v[(c + 2) % 3]);
            let u = sub(p[(c + 1) % 3], p[c]);
            let w = sub(p[(c + 2) % 3], p[c]);
            let cot = dot(u, w) / norm(cross(u, w)).max(1e-300);
            let cot = cot.clamp(-1e6, 1e6);
            let wij = 0.5 * cot;
            off.push((i.min(j), i.max(j), -wij));
            diag[i] += wij;
            diag[j] += wij;
        }
    }
    for (i, d) in diag.into_iter().enumerate() {
        off.push((i, i, d));
    }
    (off, mass)
}

/// The shift-inverted operator C = M^{1/2} (L + σM)^{-1} M^{1/2}, applied through the sparse
/// Cholesky factor of L + σM.
struct ShiftInvert {
    factor: Cholesky,
    sqrt_mass: Vec<f64>,
    mem: MemBuffer,
}

impl ShiftInvert {
    /// `out = C x` (sequential: no thread-count dependence).
    fn apply(&mut self, x: &[f64], out: &mut [f64]) {
        for ((o, xi), s) in out.iter_mut().zip(x).zip(&self.sqrt_mass) {
            *o = xi * s;
        }
        self.factor.solve_in_place(out, &mut self.mem);
        for (o, s) in out.iter_mut().zip(&self.sqrt_mass) {
            *o *= s;
        }
    }
}

/// Dot product in fixed order.
fn dotv(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// A deterministic start vector for the `run`-th Lanczos run: a golden-ratio ramp (components
/// along every eigenvector; it breaks the symmetries a constant vector would share with the
/// mesh), a different phase per run.
fn start_vector(n: usize, run: usize) -> Vec<f64> {
    let phase = 0.381_966_011_25 * run as f64;
    (0..n)
        .map(|i| 1.0 + 0.5 * ((i as f64) * 0.618_033_988_75 + phase).fract())
        .collect()
}

/// One Lanczos run with full reorthogonalization (C. Lanczos, J. Res. Nat. Bur. Standards 45,
/// 1950; every new vector orthogonalized twice against the whole basis and against `locked`,
/// the classical Gram–Schmidt "twice is enough" of Giraud, Langou & Rozložník 2005) on `op`
/// restricted to the orthogonal complement of the orthonormal columns `locked`, without
/// restarts: the basis grows by `step` vectors from `BASIS_FACTOR` × `want` until the residual
/// bound |β_m s_mi| (Parlett, "The Symmetric Eigenvalue Problem", section 13.2) of each of the
/// `want` largest Ritz pairs is below [`EIGEN_TOL`] times its Ritz value, or the basis is
/// exhausted. Returns the converged Ritz pairs among the `want` largest (descending), and
/// whether all `want` converged.
fn lanczos_run(
    op: &mut ShiftInvert,
    locked: &faer::Mat<f64>,
    want: usize,
    cap: usize,
    run: usize,
) -> (Vec<(f64, Vec<f64>)>, bool) {
    use faer::linalg::matmul::matmul;
    use faer::{Accum, Mat};
    let n = locked.nrows();
    let room = n - locked.ncols();
    let cap = cap.min(room).max(1);
    let want = want.min(cap);
    let step = want.max(10);
    let mut basis = Mat::<f64>::zeros(n, cap + 1);
    let mut w = Mat::<f64>::zeros(n, 1);
    let mut c = Mat::<f64>::zeros(cap + 1 + locked.ncols(), 1);
    // w ← w − Q (Qᵀ w) for Q = [locked, basis[:, ..len]], twice.
    let orthogonalize = |w: &mut Mat<f64>, c: &mut Mat<f64>, basis: &Mat<f64>, len: usize| {
        for _ in 0..2 {
            for q in [locked.as_ref(), basis.as_ref().subcols(0, len)] {
                if q.ncols() == 0 {
                    continue;
                }
                let mut cc = c.as_mut().subrows_mut(0, q.ncols());
                matmul(
                    cc.rb_mut(),
                    Accum::Replace,
                    q.transpose(),
                    w.as_ref(),
                    1.0,
                    Par::Seq,
                );
                matmul(w.as_mut(), Accum::Add, q, cc.as_ref(), -1.0, Par::Seq);
            }
        }
    };
    let v0 = start_vector(n, run);
    for i in 0..n {
        w[(i, 0)] = v0[i];
    }
    orthogonalize(&mut w, &mut c, &basis, 0);
    let n0 = (0..n).map(|i| w[(i, 0)] * w[(i, 0)]).sum::<f64>().sqrt();
    for i in 0..n {
        basis[(i, 0)] = w[(i, 0)] / n0;
    }
    let mut len = 1;
    let mut alpha: Vec<f64> = Vec::new();
    let mut beta: Vec<f64> = Vec::new();
    let mut x = vec![0.0; n];
    let mut y = vec![0.0; n];
    let mut target = (BASIS_FACTOR * want).min(cap);
    let mut invariant = false;
    loop {
        while len <= target && !invariant {
            let j = len - 1;
            for i in 0..n {
                x[i] = basis[(i, j)];
            }
            op.apply(&x, &mut y);
            let a = dotv(&y, &x);
            alpha.push(a);
            for i in 0..n {
                w[(i, 0)] = y[i];
            }
            // The three-term recurrence is contained in the full orthogonalization.
            orthogonalize(&mut w, &mut c, &basis, len);
            let b = (0..n).map(|i| w[(i, 0)] * w[(i, 0)]).sum::<f64>().sqrt();
            beta.push(b);
            if b <= 1e-14 * a.abs().max(1e-300) || len == cap {
                // Invariant subspace (exact Ritz pairs) or the basis is full.
                invariant = b <= 1e-14 * a.abs().max(1e-300);
                break;
            }
            for i in 0..n {
                basis[(i, len)] = w[(i, 0)] / b;
            }
            len += 1;
        }
        let m = alpha.len();
        let eig = tridiagonal_eigen(&alpha, &beta);
        let mut idx: Vec<usize> = (0..m).collect();
        idx.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
        idx.truncate(want);
        let last = if invariant { 0.0 } else { beta[m - 1] };
        let ok: Vec<bool> = idx
            .iter()
            .map(|&i| {
                (last * eig.eigenvectors[(m - 1, i)]).abs() <= EIGEN_TOL * eig.eigenvalues[i].abs()
            })
            .collect();
        let all = idx.len() == want && ok.iter().all(|&o| o);
        if all || invariant || m >= cap {
            let good: Vec<usize> = idx
                .iter()
                .zip(&ok)
                .filter(|(_, &o)| o)
                .map(|(&i, _)| i)
                .collect();
            return (ritz_pairs(&basis, &eig, &good), all);
        }
        target = (target + step).min(cap);
    }
}

/// The eigen-decomposition of the symmetric tridiagonal matrix with diagonal `alpha` and
/// off-diagonal `beta` (its first `alpha.len() − 1` entries).
fn tridiagonal_eigen(alpha: &[f64], beta: &[f64]) -> nalgebra::SymmetricEigen<f64, nalgebra::Dyn> {
    let m = alpha.len();
    let mut t = nalgebra::DMatrix::<f64>::zeros(m, m);
    for i in 0..m {
        t[(i, i)] = alpha[i];
        if i + 1 < m {
            t[(i, i + 1)] = beta[i];
            t[(i + 1, i)] = beta[i];
        }
    }
    nalgebra::SymmetricEigen::new(t)
}

/// The Ritz pairs of the tridiagonal eigenpairs `good` of `eig`: each eigenvalue with the
/// Lanczos basis (its first `m` columns, m the tridiagonal's size) times the eigenvector.
fn ritz_pairs(
    basis: &faer::Mat<f64>,
    eig: &nalgebra::SymmetricEigen<f64, nalgebra::Dyn>,
    good: &[usize],
) -> Vec<(f64, Vec<f64>)> {
    use faer::linalg::matmul::matmul;
    use faer::{Accum, Mat};
    let (n, m) = (basis.nrows(), eig.eigenvalues.len());
    let mut s = Mat::<f64>::zeros(m, good.len());
    for (col, &i) in good.iter().enumerate() {
        for k in 0..m {
            s[(k, col)] = eig.eigenvectors[(k, i)];
        }
    }
    let mut ritz = Mat::<f64>::zeros(n, good.len());
    matmul(
        ritz.as_mut(),
        Accum::Replace,
        basis.as_ref().subcols(0, m),
        s.as_ref(),
        1.0,
        Par::Seq,
    );
    good.iter()
        .enumerate()
        .map(|(col, &i)| (eig.eigenvalues[i], (0..n).map(|r| ritz[(r, col)]).collect()))
        .collect()
}

/// The `count` largest eigenpairs of the symmetric positive operator `op` (descending), or
/// None when the solver does not converge within [`MAX_BASIS_FACTOR`] × `count` vectors.
///
/// A single-vector Krylov space holds one direction of every eigenspace, so a multiple
/// eigenvalue (exact symmetries of a mesh: the round sphere's l(l + 1) has multiplicity 2l + 1)
/// would be found once. So the converged pairs are locked and a deflated run from a new start
/// vector looks for eigenvalues above the smallest accepted one; whatever it finds joins the set,
/// until a deflated run finds nothing above it. On meshes without exact symmetry this costs one
/// short extra run.
fn lanczos(op: &mut ShiftInvert, n: usize, count: usize) -> Option<(Vec<f64>, Vec<Vec<f64>>)> {
    let cap = (MAX_BASIS_FACTOR * count).min(n);
    let mut pairs: Vec<(f64, Vec<f64>)> = Vec::new();
    let mut run = 0;
    loop {
        let mut locked = faer::Mat::<f64>::zeros(n, pairs.len());
        for (j, (_, v)) in pairs.iter().enumerate() {
            for i in 0..n {
                locked[(i, j)] = v[i];
            }
        }
        // The first run asks for everything; a deflated run only needs its top pairs to tell
        // whether anything above the smallest accepted eigenvalue was missed.
        let want = if pairs.is_empty() {
            count
        } else {
            (count - pairs.len().min(count)).max(1).min(count)
        };
        let (found, converged) = lanczos_run(op, &locked, want, cap, run);
        run += 1;
        if pairs.is_empty() && !converged {
            return None;
        }
        let floor = if pairs.len() >= count {
            pairs[count - 1].0
        } else {
            f64::NEG_INFINITY
        };
        let new: Vec<(f64, Vec<f64>)> = found
            .into_iter()
            .filter(|(mu, _)| *mu > floor * (1.0 + EIGEN_TOL))
            .collect();
        if new.is_empty() || pairs.len() + new.len() >= n || run > count {
            if pairs.len() < count {
                return None;
            }
            pairs.truncate(count);
            let (values, vectors) = pairs.into_iter().unzip();
            return Some((values, vectors));
        }
        pairs.extend(new);
        pairs.sort_by(|a, b| b.0.total_cmp(&a.0));
        // Keep the accepted vectors orthonormal after merging (the deflated run's vectors are
        // orthogonal to the locked ones up to rounding): one Gram–Schmidt pass.
        for j in 0..pairs.len() {
            let (head, tail) = pairs.split_at_mut(j);
            let v = &mut tail[0].1;
            for (_, q) in head.iter() {
                let c = dotv(q, v);
                v.iter_mut().zip(q).for_each(|(a, b)| *a -= c * b);
            }
            let nv = dotv(v, v).sqrt();
            v.iter_mut().for_each(|a| *a /= nv);
        }
    }
}

/// The `count` smallest Laplace–Beltrami eigenpairs of `mesh` (scaled to area 4π), sorted by
/// eigenvalue. `which` names the surface in errors (0 = A, 1 = B, or a member index).
pub fn spectrum(mesh: &Mesh, count: usize, which: usize) -> Result<Spectrum, RegisterError> {
    let nv = mesh.num_vertices();
    let count = count.min(nv.saturating_sub(1)).max(1);
    let (trip, mass) = cotan_system(mesh);
    if let Some(v) = mass.iter().position(|&m| !(m > 0.0 && m.is_finite())) {
        return Err(RegisterError::Degenerate {
            surface: which,
            vertex: v,
        });
    }
    let mut entries: Vec<Triplet<usize, usize, f64>> = trip
        .iter()
        .map(|&(i, j, v)| Triplet::new(i, j, v))
        .collect();
    for (i, m) in mass.iter().enumerate() {
        entries.push(Triplet::new(i, i, SHIFT * m));
    }
    let factor = Cholesky::new(nv, &entries).ok_or(RegisterError::Eigen { surface: which })?;
    let sqrt_mass: Vec<f64> = mass.iter().map(|m| m.sqrt()).collect();
    let mem = factor.scratch();
    let mut op = ShiftInvert {
        factor,
        sqrt_mass,
        mem,
    };
    let (mu, psi) = lanczos(&mut op, nv, count).ok_or(RegisterError::Eigen { surface: which })?;
    // μ = 1/(λ + σ) → λ = 1/μ − σ; φ = M^{-1/2} ψ.
    let mut pairs: Vec<(f64, Vec<f64>)> = mu
        .iter()
        .zip(psi)
        .map(|(&m, v)| {
            let lam = 1.0 / m - SHIFT;
            let mut phi: Vec<f64> = v.iter().zip(&op.sqrt_mass).map(|(x, s)| x / s).collect();
            // M-normalize (the Lanczos vectors are unit in the Euclidean norm of ψ).
            let n: f64 = phi
                .iter()
                .zip(&mass)
                .map(|(p, m)| p * p * m)
                .sum::<f64>()
                .sqrt();
            for p in phi.iter_mut() {
                *p /= n;
            }
            (lam, phi)
        })
        .collect();
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (values, vectors) = pairs.into_iter().unzip();
    Ok(Spectrum {
        values,
        vectors,
        mass,
    })
}

/// Diffusion times for the signatures: `count` times log-spaced between 4 ln 10 / λ_max and
/// 4 ln 10 / λ_1 (Sun, Ovsjanikov & Guibas 2009, section 4: at the smallest time the truncated
/// series still holds e^{-4 ln 10} = 1e-4 of its last term, at the largest the signature is
/// dominated by the first non-constant mode).
pub(crate) fn diffusion_times(spec: &Spectrum, count: usize) -> Vec<f64> {
    let l1 = spec.values.get(1).copied().unwrap_or(1.0).max(1e-6);
    let lmax = spec.values.last().copied().unwrap_or(1.0).max(l1 * 1.0001);
    let (t0, t1) = (4.0 * 10f64.ln() / lmax, 4.0 * 10f64.ln() / l1);
    if count == 1 {
        return vec![(t0 * t1).sqrt()];
    }
    (0..count)
        .map(|i| t0 * (t1 / t0).powf(i as f64 / (count - 1) as f64))
        .collect()
}

/// Log-standardized heat kernel signatures (see the module documentation): `out[i]` holds the
/// `times.len()` features of vertex i.
pub(crate) fn heat_signatures(spec: &Spectrum, times: &[f64]) -> Vec<Vec<f64>> {
    let nv = spec.mass.len();
    let total: f64 = spec.mass.iter().sum();
    let mut out = vec![vec![0.0; times.len()]; nv];
    for (j, &t) in times.iter().enumerate() {
        let w: Vec<f64> = spec
            .values
            .iter()
            .map(|l| (-l.max(0.0) * t).exp())
            .collect();
        let mut col: Vec<f64> = (0..nv)
            .map(|i| {
                let h: f64 = spec
                    .vectors
                    .iter()
                    .zip(&w)
                    .map(|(phi, wk)| wk * phi[i] * phi[i])
                    .sum();
                h.max(1e-300).ln()
            })
            .collect();
        let mean: f64 = col.iter().zip(&spec.mass).map(|(c, m)| c * m).sum::<f64>() / total;
        let var: f64 = col
            .iter()
            .zip(&spec.mass)
            .map(|(c, m)| (c - mean) * (c - mean) * m)
            .sum::<f64>()
            / total;
        let sd = var.sqrt().max(1e-12);
        for c in col.iter_mut() {
            *c = (*c - mean) / sd;
        }
        for i in 0..nv {
            out[i][j] = col[i];
        }
    }
    out
}
