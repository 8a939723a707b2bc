//! Mean shapes: the Fréchet (Karcher) mean and the full Procrustes (GPA) mean.
//!
//! * **Karcher mean** ([`karcher_mean`]): the minimiser of `F(μ) = (1/2r) Σᵢ ρ(μ, Qᵢ)²` (Karcher
//!   1977; Le 2001). Gradient descent on the pre-shape sphere,
//!   `μ ← exp_μ(h · (1/r) Σᵢ log_μ(Q̂ᵢ))`, with every `Qᵢ` re-aligned to the current `μ` at every
//!   step (the tangent mean is `−grad F`). The step `h` starts at 1, is halved (and the step
//!   retried) whenever the tangent-mean norm would grow, and doubles back towards 1 after an
//!   accepted step. It stops when the tangent-mean norm `‖(1/r) Σ log_μ(Q̂ᵢ)‖` is at most
//!   [`MeanOptions::tol`] — a norm in radians, *not* scaled by the dimension (geomstats' default
//!   test `‖·‖² ≤ 1e-4 · dim` stops after one step at `n = 40000`).
//! * **Full Procrustes mean** ([`procrustes_mean`]): generalized Procrustes analysis (Gower 1975;
//!   Dryden & Mardia 1998), the arithmetic mean of the full Procrustes fits
//!   `βᵢ Q̂ᵢ` (`βᵢ = cᵢ = ⟨μ, Q̂ᵢ⟩`, the optimal scale) of every shape to the current mean,
//!   renormalised to unit size, iterated. Its fixed point is the dominant eigenvector of
//!   `Σ vec(Q̂ᵢ) vec(Q̂ᵢ)ᵀ`, the minimiser of `Σ sin² ρᵢ` (the squared *full Procrustes* distances),
//!   not of `Σ ρᵢ²`. The two means differ at third order in the spread (`O(ρ³)`): about 1e-4 rad for
//!   shapes 0.1 rad apart, and more for spread data. Its stop test uses the norm of the tangent
//!   part `(1/r) Σ cᵢ (Q̂ᵢ − cᵢ μ)` of the mean fit, the gradient of `(1/2r) Σ sin² ρᵢ`.
//!
//! Both means are defined up to rotation (and reflection in O(3)): the representative returned is
//! the one reached from the starting point, which is the arithmetic mean of all shapes aligned to
//! the first shape, so the result is expressed in the frame of `shapes[0]`.
//! Uniqueness of the Karcher mean is guaranteed only for data concentrated in a small enough ball
//! (Le 2001; a radius of `π/8` for planar shapes), so [`MeanResult::max_distance`] reports the
//! spread: a mean of widely spread shapes may be one of several local minima.

use super::align::{fit_mapped, fit_rotation, Fitted, Group};
use super::geodesic::{sinc, x_over_sin};
use super::preshape::{check_len, mat_vec, norm, scan, sum_sq, Affine};
use super::KendallError;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Points per parallel work item in the tangent-mean accumulation: large enough that rayon's
/// per-task cost (~1 µs) is negligible against the ~0.2 ms of work for 11 shapes, small enough
/// that 40,962 points still split into ten items to balance two or more cores.
const PAR_CHUNK: usize = 4096;

/// The step-size halving gives up (status [`MeanStatus::Stalled`]) below this step: if even a
/// step of `2⁻³⁰ ≈ 1e-9` of the tangent mean does not reduce its norm, the iteration is at the
/// rounding floor or at a saddle, and further halvings would only burn time.
const MIN_STEP: f64 = 1.0 / (1u64 << 30) as f64;

/// Options of [`karcher_mean`] and [`procrustes_mean`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MeanOptions {
    /// Stop when the norm of the tangent mean (radians, not scaled by dimension) is at most this.
    /// Default `1e-12`: four digits above the rounding floor (~`2e-16` at 40,962 points), so the
    /// mean is within ~`1e-12` rad of the exact one (docs/results.md, "Kendall shape space").
    pub tol: f64,
    /// Maximum number of accepted steps. Default `1000`: concentrated data converge in 5–30, so
    /// reaching it means the data are too spread for a reliable mean
    /// ([`MeanStatus::MaxIterations`]).
    pub max_iter: usize,
}

impl Default for MeanOptions {
    fn default() -> Self {
        MeanOptions {
            tol: 1e-12,
            max_iter: 1000,
        }
    }
}

crate::named_enum! {
    /// Which mean: the Fréchet (Karcher) mean or the full Procrustes mean.
    pub enum MeanMethod: "method", default Karcher {
        /// Fréchet (Karcher, intrinsic) mean: minimises `Σ ρᵢ²` (Mio, Bowers et al.,
        /// "Parametrization, alignment and shape of spherical surfaces", eq. 21).
        Karcher = "karcher",
        /// Full Procrustes (GPA) mean: minimises `Σ sin² ρᵢ`.
        FullProcrustes = "procrustes",
    }
}

/// How the iteration ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum MeanStatus {
    /// The tangent-mean norm reached [`MeanOptions::tol`].
    Converged,
    /// [`MeanOptions::max_iter`] steps were taken without convergence.
    MaxIterations,
    /// The step had to be halved below `2⁻³⁰` without reducing the tangent-mean norm (rounding
    /// floor reached above `tol`, or a saddle).
    Stalled,
}

/// A mean shape with its convergence record.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MeanResult {
    /// Which mean.
    pub method: MeanMethod,
    /// Group the shapes were aligned in.
    pub group: Group,
    /// The mean pre-shape (`n by 3`, centred, unit Frobenius norm), in the frame of `shapes[0]`.
    pub mean: Vec<[f64; 3]>,
    /// Accepted steps taken.
    pub iterations: usize,
    /// Steps rejected by the step-halving rule (always 0 for the Procrustes mean).
    pub rejected_steps: usize,
    /// Final norm of the tangent mean (Karcher: `‖(1/r) Σ log_μ(Q̂ᵢ)‖`; Procrustes:
    /// `‖(1/r) Σ cᵢ (Q̂ᵢ − cᵢ μ)‖`).
    pub gradient_norm: f64,
    /// How the iteration ended.
    pub status: MeanStatus,
    /// Riemannian distance `ρᵢ` of every shape to the mean, in input order.
    pub distances: Vec<f64>,
    /// `maxᵢ ρᵢ`, the spread of the data around the mean (small spread: unique mean).
    pub max_distance: f64,
}

/// Validated input: the per-shape map to its pre-shape.
fn prepare<S: AsRef<[[f64; 3]]> + Sync>(
    shapes: &[S],
    opts: &MeanOptions,
) -> Result<Vec<Affine>, KendallError> {
    if !opts.tol.is_finite() || opts.tol < 0.0 {
        return Err(crate::options::OptionError::new(
            "tol",
            opts.tol,
            "must be finite and non-negative",
        )
        .into());
    }
    preshape_maps(shapes)
}

/// Validate every shape (same size as `shapes[0]`) and return the map to its pre-shape.
pub(crate) fn preshape_maps<S: AsRef<[[f64; 3]]> + Sync>(
    shapes: &[S],
) -> Result<Vec<Affine>, KendallError> {
    let Some(first) = shapes.first() else {
        return Err(KendallError::NoShapes);
    };
    let n = first.as_ref().len();
    shapes
        .par_iter()
        .enumerate()
        .map(|(i, s)| {
            let x = s.as_ref();
            let sc = scan(x, i)?;
            check_len(n, x.len(), i)?;
            let size = sum_sq(x, sc.centring()).sqrt();
            sc.check_size(size, x.len(), i)?;
            Ok(sc.to_preshape(size))
        })
        .collect()
}

/// The per-shape fit of [`fit_each`]: [`fit_mapped`] (exact residuals and `ρ`), or the one-pass
/// [`fit_rotation`] (`ρ` from `√(1 − c²)`, exact enough for the Karcher weights
/// `ρ/sin ρ ≈ 1 + ρ²/6`; [`tangent_combination`] then supplies exact residuals).
type FitFn =
    fn(&[[f64; 3]], Affine, &[[f64; 3]], Affine, Group) -> Result<(Fitted, f64, f64), KendallError>;

/// Fits every shape to the pre-shape `mu` with `fit`, in parallel.
fn fit_each<S: AsRef<[[f64; 3]]> + Sync>(
    mu: &[[f64; 3]],
    shapes: &[S],
    maps: &[Affine],
    group: Group,
    fit: FitFn,
) -> Result<Vec<Fitted>, KendallError> {
    shapes
        .par_iter()
        .zip(maps)
        .map(|(s, &m)| fit(mu, Affine::IDENTITY, s.as_ref(), m, group).map(|r| r.0))
        .collect()
}

/// Align every shape to the pre-shape `mu` (in parallel), with exact residuals and `ρ`.
pub(crate) fn fit_all<S: AsRef<[[f64; 3]]> + Sync>(
    mu: &[[f64; 3]],
    shapes: &[S],
    maps: &[Affine],
    group: Group,
) -> Result<Vec<Fitted>, KendallError> {
    fit_each(mu, shapes, maps, group, fit_mapped)
}

/// `out = (1/r) Σᵢ wᵢ (Q̂ᵢ − cᵢ μ)` with `Q̂ᵢ`, `cᵢ` from `fits`, in parallel over blocks of
/// points; returns `‖out‖`. The same pass measures every residual `‖Q̂ᵢ − cᵢ μ‖` point by point
/// and stores it, with `ρᵢ = atan2(‖Q̂ᵢ − cᵢ μ‖, cᵢ)`, into `fits`. Partial sums are added in block
/// order so the result does not depend on thread scheduling.
fn tangent_combination<S: AsRef<[[f64; 3]]> + Sync>(
    mu: &[[f64; 3]],
    shapes: &[S],
    fits: &mut [Fitted],
    weights: &[f64],
    out: &mut [[f64; 3]],
) -> f64 {
    let inv_r = 1.0 / shapes.len() as f64;
    let r = shapes.len();
    let fits_ro: &[Fitted] = fits;
    // Per block: squared norm of `out` and the squared residual of every shape.
    let partial: Vec<(f64, Vec<f64>)> = out
        .par_chunks_mut(PAR_CHUNK)
        .zip(mu.par_chunks(PAR_CHUNK))
        .enumerate()
        .map(|(ci, (o, m))| {
            let start = ci * PAR_CHUNK;
            let end = start + o.len();
            o.fill([0.0; 3]);
            let mut res = vec![0.0; r];
            for (((s, f), &w), rs) in shapes.iter().zip(fits_ro).zip(weights).zip(res.iter_mut()) {
                let y = &s.as_ref()[start..end];
                let (wr, c) = (w * inv_r, f.cos());
                let mut acc = [0.0f64; 2];
                for (j, ((oj, yj), mj)) in o.iter_mut().zip(y).zip(m).enumerate() {
                    let e = mat_vec(&f.fit.rotation, &f.ty.apply(yj));
                    let d = f.tx.apply(mj);
                    let v = [e[0] - c * d[0], e[1] - c * d[1], e[2] - c * d[2]];
                    acc[j & 1] += v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
                    oj[0] += wr * v[0];
                    oj[1] += wr * v[1];
                    oj[2] += wr * v[2];
                }
                *rs = acc[0] + acc[1];
            }
            (sum_sq(o, Affine::IDENTITY), res)
        })
        .collect();
    let mut total = 0.0;
    let mut res = vec![0.0; r];
    for (g2, rs) in &partial {
        total += g2;
        res.iter_mut().zip(rs).for_each(|(a, b)| *a += b);
    }
    for (f, r2) in fits.iter_mut().zip(res) {
        f.residual = r2.sqrt();
        f.rho = f.residual.atan2(f.fit.trace);
    }
    total.sqrt()
}

/// `normalise(a μ + g)`, or `None` when that is (numerically) zero.
fn normalised_combination(mu: &[[f64; 3]], a: f64, g: &[[f64; 3]]) -> Option<Vec<[f64; 3]>> {
    let v: Vec<[f64; 3]> = mu
        .iter()
        .zip(g)
        .map(|(m, x)| [a * m[0] + x[0], a * m[1] + x[1], a * m[2] + x[2]])
        .collect();
    let nv = norm(&v);
    // A mean fit of norm < 1e-8 means the shapes cancel out (e.g. mirror-symmetric sets in
    // SO(3)); its direction would be dominated by rounding, so the caller keeps its point.
    if nv.is_nan() || nv <= 1e-8 {
        return None;
    }
    Some(
        v.into_iter()
            .map(|x| [x[0] / nv, x[1] / nv, x[2] / nv])
            .collect(),
    )
}

/// The starting point: `shapes[0]`'s pre-shape, moved to the normalised arithmetic mean of all
/// pre-shapes aligned to it (one GPA step without scaling), which is within `O(ρ²)` of both means.
fn initial_mean<S: AsRef<[[f64; 3]]> + Sync>(
    shapes: &[S],
    maps: &[Affine],
    group: Group,
) -> Result<Vec<[f64; 3]>, KendallError> {
    let mu0: Vec<[f64; 3]> = shapes[0]
        .as_ref()
        .iter()
        .map(|x| maps[0].apply(x))
        .collect();
    if shapes.len() == 1 {
        return Ok(mu0);
    }
    let mut fits = fit_each(&mu0, shapes, maps, group, fit_rotation)?;
    let mut g = vec![[0.0; 3]; mu0.len()];
    let ones = vec![1.0; shapes.len()];
    tangent_combination(&mu0, shapes, &mut fits, &ones, &mut g);
    let a = fits.iter().map(Fitted::cos).sum::<f64>() / shapes.len() as f64;
    Ok(normalised_combination(&mu0, a, &g).unwrap_or(mu0))
}

/// The loop state that goes into a [`MeanResult`].
struct Outcome {
    iterations: usize,
    rejected_steps: usize,
    gradient_norm: f64,
    status: MeanStatus,
}

fn result(
    method: MeanMethod,
    group: Group,
    mean: Vec<[f64; 3]>,
    fits: &[Fitted],
    o: Outcome,
) -> MeanResult {
    let distances: Vec<f64> = fits.iter().map(|f| f.rho).collect();
    let max_distance = distances.iter().copied().fold(0.0, f64::max);
    MeanResult {
        method,
        group,
        mean,
        iterations: o.iterations,
        rejected_steps: o.rejected_steps,
        gradient_norm: o.gradient_norm,
        status: o.status,
        distances,
        max_distance,
    }
}

/// Fréchet (Karcher) mean shape of `r` configurations (each `n by 3`, in correspondence) in
/// `group`, by gradient descent on the pre-shape sphere (see the module docs):
/// `μ ← exp_μ(h · (1/r) Σᵢ log_μ(Q̂ᵢ))`, re-aligning every shape to `μ` at every step, halving `h`
/// when the tangent-mean norm would grow, stopping when it is ≤ `opts.tol` or after
/// `opts.max_iter` steps.
///
/// Returns the mean pre-shape, iterations, final tangent-mean norm and every shape's `ρ` to the
/// mean. Errors: [`KendallError::NoShapes`]; [`KendallError::Option`] for a negative or
/// non-finite `tol`; per shape (index in `shapes`): [`KendallError::Empty`],
/// [`KendallError::NonFinite`], [`KendallError::Degenerate`], [`KendallError::SizeMismatch`].
pub fn karcher_mean<S: AsRef<[[f64; 3]]> + Sync>(
    shapes: &[S],
    group: Group,
    opts: &MeanOptions,
) -> Result<MeanResult, KendallError> {
    let maps = prepare(shapes, opts)?;
    let mut mu = initial_mean(shapes, &maps, group)?;
    let n = mu.len();
    let mut grad = vec![[0.0; 3]; n];
    let mut cand_grad = vec![[0.0; 3]; n];
    let eval =
        |mu: &[[f64; 3]], out: &mut [[f64; 3]]| -> Result<(Vec<Fitted>, f64), KendallError> {
            let mut fits = fit_each(mu, shapes, &maps, group, fit_rotation)?;
            let w: Vec<f64> = fits.iter().map(|f| x_over_sin(f.rho)).collect();
            let g = tangent_combination(mu, shapes, &mut fits, &w, out);
            Ok((fits, g))
        };
    let (mut fits, mut gnorm) = eval(&mu, &mut grad)?;
    let (mut iterations, mut rejected, mut step) = (0usize, 0usize, 1.0f64);
    let status = loop {
        if gnorm <= opts.tol {
            break MeanStatus::Converged;
        }
        if iterations >= opts.max_iter {
            break MeanStatus::MaxIterations;
        }
        let theta = step * gnorm;
        let k = step * sinc(theta);
        let c = theta.cos();
        let mut cand: Vec<[f64; 3]> = mu
            .iter()
            .zip(&grad)
            .map(|(m, g)| {
                [
                    c * m[0] + k * g[0],
                    c * m[1] + k * g[1],
                    c * m[2] + k * g[2],
                ]
            })
            .collect();
        // exp keeps the norm at 1 only to rounding; renormalising stops the drift from
        // accumulating over many steps.
        let nc = norm(&cand);
        cand.iter_mut()
            .for_each(|x| x.iter_mut().for_each(|v| *v /= nc));
        let (cfits, cnorm) = eval(&cand, &mut cand_grad)?;
        if cnorm.is_nan() || cnorm > gnorm {
            rejected += 1;
            step *= 0.5;
            if step < MIN_STEP {
                break MeanStatus::Stalled;
            }
            continue;
        }
        mu = cand;
        std::mem::swap(&mut grad, &mut cand_grad);
        fits = cfits;
        gnorm = cnorm;
        iterations += 1;
        step = (2.0 * step).min(1.0);
    };
    let o = Outcome {
        iterations,
        rejected_steps: rejected,
        gradient_norm: gnorm,
        status,
    };
    Ok(result(MeanMethod::Karcher, group, mu, &fits, o))
}

/// Full Procrustes mean shape (generalized Procrustes analysis) of `r` configurations (each
/// `n by 3`, in correspondence) in `group`: `μ ← normalise((1/r) Σᵢ cᵢ Q̂ᵢ)` with `Q̂ᵢ` aligned to
/// the current `μ` and `cᵢ = ⟨μ, Q̂ᵢ⟩` the full Procrustes scale, until the tangent part
/// `‖(1/r) Σᵢ cᵢ (Q̂ᵢ − cᵢ μ)‖` is ≤ `opts.tol` or `opts.max_iter` steps were taken.
///
/// It minimises `Σ sin² ρᵢ` (the Karcher mean minimises `Σ ρᵢ²`; see the module docs for the
/// difference). Errors as [`karcher_mean`].
pub fn procrustes_mean<S: AsRef<[[f64; 3]]> + Sync>(
    shapes: &[S],
    group: Group,
    opts: &MeanOptions,
) -> Result<MeanResult, KendallError> {
    let maps = prepare(shapes, opts)?;
    let mut mu = initial_mean(shapes, &maps, group)?;
    let mut g = vec![[0.0; 3]; mu.len()];
    let mut iterations = 0usize;
    let r = shapes.len() as f64;
    loop {
        let mut fits = fit_each(&mu, shapes, &maps, group, fit_rotation)?;
        let c: Vec<f64> = fits.iter().map(Fitted::cos).collect();
        let gnorm = tangent_combination(&mu, shapes, &mut fits, &c, &mut g);
        let status = if gnorm <= opts.tol {
            Some(MeanStatus::Converged)
        } else if iterations >= opts.max_iter {
            Some(MeanStatus::MaxIterations)
        } else {
            None
        };
        let outcome = |status| Outcome {
            iterations,
            rejected_steps: 0,
            gradient_norm: gnorm,
            status,
        };
        if let Some(status) = status {
            return Ok(result(
                MeanMethod::FullProcrustes,
                group,
                mu,
                &fits,
                outcome(status),
            ));
        }
        // (1/r) Σ cᵢ Q̂ᵢ = a μ + g with a = (1/r) Σ cᵢ².
        let a = c.iter().map(|v| v * v).sum::<f64>() / r;
        match normalised_combination(&mu, a, &g) {
            Some(next) => mu = next,
            None => {
                let o = outcome(MeanStatus::Stalled);
                return Ok(result(MeanMethod::FullProcrustes, group, mu, &fits, o));
            }
        }
        iterations += 1;
    }
}
