//! Tangent PCA at a mean shape (Dryden & Mardia 1998; Fletcher et al. 2004).
//!
//! Every shape is aligned to the mean pre-shape `μ` and log-mapped, `vᵢ = log_μ(Q̂ᵢ)` (vectors of
//! `3n` numbers, horizontal at `μ`); the `vᵢ` are centred on their mean `v̄` (≈ 0 at the Karcher
//! mean) and their covariance `S = (1/k) Σ (vᵢ − v̄)(vᵢ − v̄)ᵀ` (the maximum-likelihood `1/k`
//! normalisation; multiply the eigenvalues by `k/(k − 1)` for the unbiased one) is diagonalised through
//! the `k × k` Gram matrix `G_ab = (1/k)⟨v_a − v̄, v_b − v̄⟩`, which has the same non-zero
//! eigenvalues: with `G a_j = λ_j a_j`, the unit mode is `e_j ∝ Σ_a (a_j)_a (v_a − v̄)`. This costs
//! `O(k² n)` instead of `O(n²)` memory and `O(n³)` time.

use super::align::Group;
use super::geodesic::{exp_unchecked, x_over_sin};
use super::mean::{fit_all, preshape_maps};
use super::preshape::{inner, mat_vec, norm, scan_and_size};
use super::KendallError;
use nalgebra::{DMatrix, SymmetricEigen};
use rayon::prelude::*;
use serde::Serialize;

/// Modes with eigenvalue at most this fraction of the largest are dropped: the Gram matrix
/// carries rounding errors of ~`1e-16` relative to its largest eigenvalue, so a direction whose
/// eigenvalue is within a factor `1e4` of that noise is not determined by the data.
const RANK_REL: f64 = 1e-12;

/// Tangent PCA of a set of shapes at a mean, from [`tangent_pca`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TangentPca {
    /// Group the shapes were aligned in.
    pub group: Group,
    /// The mean pre-shape `μ` (`n by 3`), base point of the tangent space.
    pub mean: Vec<[f64; 3]>,
    /// Variances `λ_j` along the kept modes, descending (`1/k` normalisation).
    pub eigenvalues: Vec<f64>,
    /// Standard deviations `σ_j = √λ_j` (radians).
    pub std_devs: Vec<f64>,
    /// Fraction of the total variance explained by each kept mode, `λ_j / Σ λ`.
    pub explained: Vec<f64>,
    /// Total variance `(1/k) Σᵢ ‖vᵢ − v̄‖²`.
    pub total_variance: f64,
    /// Unit principal modes `e_j` (each `n by 3`, tangent and horizontal at `μ`), with the sign
    /// that makes the largest-magnitude coordinate positive so that runs are reproducible.
    pub modes: Vec<Vec<[f64; 3]>>,
    /// Scores: `scores[i][j] = ⟨vᵢ − v̄, e_j⟩`, shape `i` along mode `j` (`k` rows).
    pub scores: Vec<Vec<f64>>,
    /// `‖v̄‖`, the norm of the tangent mean at `μ` (≈ 0 when `μ` is the Karcher mean; tangent PCA
    /// at a point far from the mean is distorted).
    pub tangent_mean_norm: f64,
}

impl TangentPca {
    /// The shape `exp_μ(t σ_j e_j)` (`n by 3` pre-shape) at `t` standard deviations along mode `j`
    /// (0-based). Errors: [`KendallError::ModeOutOfRange`], [`KendallError::Option`] for a
    /// non-finite `t`.
    pub fn mode_shape(&self, j: usize, t: f64) -> Result<Vec<[f64; 3]>, KendallError> {
        let (Some(e), Some(&sd)) = (self.modes.get(j), self.std_devs.get(j)) else {
            return Err(KendallError::ModeOutOfRange {
                mode: j,
                modes: self.modes.len(),
            });
        };
        if !t.is_finite() {
            return Err(crate::options::OptionError::new("t", t, "must be finite").into());
        }
        let a = t * sd;
        let v: Vec<[f64; 3]> = e.iter().map(|x| [a * x[0], a * x[1], a * x[2]]).collect();
        Ok(exp_unchecked(&self.mean, &v, a.abs()))
    }

    /// [`TangentPca::mode_shape`] for every `t` in `ts`, e.g. `[-2, -1, 0, 1, 2]` for
    /// `μ ± t·σ_j` along mode `j`.
    pub fn mode_shapes(&self, j: usize, ts: &[f64]) -> Result<Vec<Vec<[f64; 3]>>, KendallError> {
        ts.iter().map(|&t| self.mode_shape(j, t)).collect()
    }
}

/// The unit principal direction `Σₐ wₐ logₐ / ‖·‖` of the Gram eigenvector `w`, its sign fixed
/// by the largest-magnitude coordinate (positive), the eigenvector's own sign being arbitrary.
fn mode_of(logs: &[Vec<[f64; 3]>], w: &[f64]) -> Vec<[f64; 3]> {
    let mut e = vec![[0.0f64; 3]; logs.first().map_or(0, |v| v.len())];
    for (v, &wa) in logs.iter().zip(w) {
        for (x, y) in e.iter_mut().zip(v) {
            for c in 0..3 {
                x[c] += wa * y[c];
            }
        }
    }
    let (mut big, mut sign) = (0.0f64, 1.0f64);
    for x in &e {
        for &v in x {
            if v.abs() > big {
                big = v.abs();
                sign = v.signum();
            }
        }
    }
    let s = sign / norm(&e);
    e.iter_mut()
        .for_each(|x| x.iter_mut().for_each(|v| *v *= s));
    e
}

/// Tangent PCA of `k` configurations (each `n by 3`, in correspondence) at the configuration
/// `mean` (normally [`crate::kendall::MeanResult::mean`]; normalised to a pre-shape here), with
/// alignment in `group`. See the module docs for the method.
///
/// At most `k − 1` modes are kept (the centred tangent vectors span at most that many
/// dimensions), and only those with eigenvalue above `1e-12` of the largest.
/// Errors: [`KendallError::NoShapes`]; per shape (index in `shapes`, the `mean` being index `k`):
/// [`KendallError::Empty`], [`KendallError::NonFinite`], [`KendallError::Degenerate`],
/// [`KendallError::SizeMismatch`]; [`KendallError::Decomposition`] if the eigen-solver fails.
pub fn tangent_pca<S: AsRef<[[f64; 3]]> + Sync>(
    shapes: &[S],
    mean: &[[f64; 3]],
    group: Group,
) -> Result<TangentPca, KendallError> {
    let maps = preshape_maps(shapes)?;
    let k = shapes.len();
    let n = shapes[0].as_ref().len();
    let (sc, size) = scan_and_size(mean, k)?;
    if mean.len() != n {
        return Err(KendallError::SizeMismatch {
            shape: k,
            expected: n,
            got: mean.len(),
        });
    }
    let tm = sc.to_preshape(size);
    let mu: Vec<[f64; 3]> = mean.iter().map(|x| tm.apply(x)).collect();

    let fits = fit_all(&mu, shapes, &maps, group)?;
    let mut logs: Vec<Vec<[f64; 3]>> = shapes
        .par_iter()
        .zip(&fits)
        .map(|(s, f)| {
            let (kf, c) = (x_over_sin(f.rho), f.cos());
            s.as_ref()
                .iter()
                .zip(&mu)
                .map(|(y, m)| {
                    let e = mat_vec(&f.fit.rotation, &f.ty.apply(y));
                    let d = f.tx.apply(m);
                    [
                        kf * (e[0] - c * d[0]),
                        kf * (e[1] - c * d[1]),
                        kf * (e[2] - c * d[2]),
                    ]
                })
                .collect()
        })
        .collect();

    let inv_k = 1.0 / k as f64;
    let mut vbar = vec![[0.0f64; 3]; n];
    for v in &logs {
        for (b, x) in vbar.iter_mut().zip(v) {
            for c in 0..3 {
                b[c] += x[c] * inv_k;
            }
        }
    }
    let tangent_mean_norm = norm(&vbar);
    logs.par_iter_mut().for_each(|v| {
        for (x, b) in v.iter_mut().zip(&vbar) {
            for c in 0..3 {
                x[c] -= b[c];
            }
        }
    });

    let pairs: Vec<(usize, usize)> = (0..k).flat_map(|a| (a..k).map(move |b| (a, b))).collect();
    let entries: Vec<f64> = pairs
        .par_iter()
        .map(|&(a, b)| inner(&logs[a], &logs[b]) * inv_k)
        .collect();
    let mut gram = DMatrix::<f64>::zeros(k, k);
    for (&(a, b), &g) in pairs.iter().zip(&entries) {
        gram[(a, b)] = g;
        gram[(b, a)] = g;
    }
    let total_variance = gram.trace();
    let eig =
        SymmetricEigen::try_new(gram, f64::EPSILON, 0).ok_or(KendallError::Decomposition {
            what: "Gram eigen-decomposition",
        })?;
    let mut order: Vec<usize> = (0..k).collect();
    order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let lmax = eig.eigenvalues[order[0]].max(0.0);
    let kept: Vec<usize> = order
        .into_iter()
        .take(k.saturating_sub(1))
        .filter(|&j| eig.eigenvalues[j] > RANK_REL * lmax && eig.eigenvalues[j] > 0.0)
        .collect();

    let modes: Vec<Vec<[f64; 3]>> = kept
        .par_iter()
        .map(|&j| mode_of(&logs, eig.eigenvectors.column(j).as_slice()))
        .collect();
    let eigenvalues: Vec<f64> = kept.iter().map(|&j| eig.eigenvalues[j]).collect();
    let std_devs = eigenvalues.iter().map(|l| l.sqrt()).collect();
    let explained = eigenvalues.iter().map(|l| l / total_variance).collect();
    let scores = logs
        .iter()
        .map(|v| modes.iter().map(|e| inner(v, e)).collect())
        .collect();
    Ok(TangentPca {
        group,
        mean: mu,
        eigenvalues,
        std_devs,
        explained,
        total_variance,
        modes,
        scores,
        tangent_mean_norm,
    })
}
