//! The quality of a linear shape model: compactness, generalization and specificity by the
//! number of modes.
//!
//! **Formulas** (R. H. Davies, C. J. Twining, T. F. Cootes, J. C. Waterton & C. J. Taylor, "A
//! minimum description length approach to statistical shape modeling", IEEE TMI 21, 2002;
//! M. Styner et al., "Evaluation of 3D correspondence methods for model building", IPMI 2003),
//! on the members in Procrustes coordinates `xᵢ` (`#V by 3`, input units; the principal
//! components of the linearised shape space at the mean, as ShapeWorks computes them):
//! - **compactness** `C(m) = Σ_{j ≤ m} λ_j / Σ_j λ_j`, the share of the variance in the first
//!   `m` modes (`λ_j` the eigenvalues of the `1/(N − 1)` covariance);
//! - **generalization** `G(m) = (1/N) Σᵢ ε_m(i)`: each member left out in turn, the model of
//!   the others built, and `ε_m(i) = √(|rᵢ − Π_m rᵢ|² / #V)` the root-mean-square per-vertex
//!   distance between the member and its reconstruction from `m` modes (`rᵢ = xᵢ − x̄_{−i}`,
//!   `Π_m` the projection on the others' first `m` modes), input units;
//! - **specificity** `S(m) = (1/R) Σ_k min_i √(|y_k − xᵢ|² / #V)`: `R` random samples
//!   `y_k = x̄ + Σ_{j ≤ m} b_j e_j` with `b_j ~ N(0, λ_j)` (seeded), each at its nearest member.
//!
//! Everything is computed in the `N by N` Gram matrix of the members (every sample lies in the
//! members' span), so the cost is `O(N² #V)` for the Gram matrix and `O(N⁴ + R N²)` after.
//! Each curve has its standard error (the spread over the members or samples / √count).

use super::StatsError;
use crate::optim::rng::SplitMix64;
use nalgebra::{DMatrix, SymmetricEigen};
use serde::{Deserialize, Serialize};

/// Eigenvalues below this fraction of the largest are rank deficiency (as tangent PCA's).
const RANK_REL: f64 = 1e-12;

/// Options of [`model_quality`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct QualityOptions {
    /// Random samples of the specificity per number of modes (default 1,000).
    pub samples: usize,
    /// Their seed (default 0).
    pub seed: u64,
}

impl Default for QualityOptions {
    fn default() -> Self {
        QualityOptions {
            samples: 1000,
            seed: 0,
        }
    }
}

/// The three curves, by number of modes `m = 1, 2, …`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelQuality {
    /// `C(m)` for `m = 1..=N − 1` (the kept modes).
    pub compactness: Vec<f64>,
    /// `G(m)` for `m = 1..=N − 2`, input units.
    pub generalization: Vec<f64>,
    /// Its standard errors.
    pub generalization_se: Vec<f64>,
    /// `S(m)` for `m = 1..=N − 1`, input units.
    pub specificity: Vec<f64>,
    /// Its standard errors.
    pub specificity_se: Vec<f64>,
    /// The eigenvalues `λ_j` (`1/(N − 1)` covariance, input units²), descending.
    pub eigenvalues: Vec<f64>,
    /// Samples per point of the specificity.
    pub samples: usize,
}

/// Eigen-decomposition of the centred Gram matrix of the members `idx` (from the raw Gram
/// `k`): the eigenvalues (descending, of the Gram matrix itself) and the coefficient vectors,
/// kept above the rank tolerance.
fn centred_eigen(k: &DMatrix<f64>, idx: &[usize]) -> Result<(Vec<f64>, Vec<Vec<f64>>), StatsError> {
    let n = idx.len();
    let mut g = DMatrix::from_fn(n, n, |a, b| k[(idx[a], idx[b])]);
    let rm: Vec<f64> = (0..n).map(|a| g.row(a).sum() / n as f64).collect();
    let all = rm.iter().sum::<f64>() / n as f64;
    for a in 0..n {
        for b in 0..n {
            g[(a, b)] += all - rm[a] - rm[b];
        }
    }
    let e = SymmetricEigen::try_new(g, f64::EPSILON, 0)
        .ok_or(StatsError::TooFewGroups { groups: 0, n })?;
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| e.eigenvalues[b].total_cmp(&e.eigenvalues[a]));
    let top = e.eigenvalues[order[0]].max(0.0);
    let kept: Vec<usize> = order
        .into_iter()
        .take(n - 1)
        .filter(|&j| e.eigenvalues[j] > RANK_REL * top)
        .collect();
    Ok((
        kept.iter().map(|&j| e.eigenvalues[j]).collect(),
        kept.iter()
            .map(|&j| e.eigenvectors.column(j).iter().copied().collect())
            .collect(),
    ))
}

/// The leave-one-out reconstruction errors (generalization, module docs) from the members'
/// Gram matrix `k`: `errs[m][i]`, member `i` left out and rebuilt from `m + 1` modes of the
/// others, RMS per vertex (`inv_v = 1 / #V`). With `r = x_i − x̄_O` and
/// `e_j = Σ_a α_a (x_a − x̄_O) / √λ_j`, `⟨r, e_j⟩` needs only inner products.
fn leave_one_out_errors(k: &DMatrix<f64>, inv_v: f64) -> Result<Vec<Vec<f64>>, StatsError> {
    let n = k.nrows();
    let modes_g = n - 2;
    let mut errs = vec![Vec::with_capacity(n); modes_g];
    for i in 0..n {
        let others: Vec<usize> = (0..n).filter(|&j| j != i).collect();
        let no = others.len() as f64;
        let (l, v) = centred_eigen(k, &others)?;
        // Inner products of the centred others with x_i, and |x_i − x̄_O|².
        let mean_k = |a: usize| others.iter().map(|&b| k[(a, b)]).sum::<f64>() / no;
        let kbar = others.iter().map(|&a| mean_k(a)).sum::<f64>() / no;
        let ri: Vec<f64> = others
            .iter()
            .map(|&a| k[(a, i)] - mean_k(a) - mean_k(i) + kbar)
            .collect();
        let rr = k[(i, i)] - 2.0 * mean_k(i) + kbar;
        let mut res = rr;
        for m in 0..modes_g {
            if m < l.len() {
                let c: f64 = v[m].iter().zip(&ri).map(|(a, b)| a * b).sum::<f64>() / l[m].sqrt();
                res -= c * c;
            }
            errs[m].push((res.max(0.0) * inv_v).sqrt());
        }
    }
    Ok(errs)
}

/// The mean of `x` and its standard error (`sd / √len`, the sd with `len − 1`).
fn mean_se(x: &[f64]) -> (f64, f64) {
    let c = x.len() as f64;
    let m = x.iter().sum::<f64>() / c;
    let var = x.iter().map(|y| (y - m) * (y - m)).sum::<f64>() / (c - 1.0).max(1.0);
    (m, (var / c).sqrt())
}

/// Compactness, generalization and specificity of the linear model of `points` (`N ≥ 3`
/// members in Procrustes coordinates, `#V by 3` each; module docs). Errors:
/// [`StatsError::TooFewGroups`] for fewer than 3 members, [`StatsError::CloudSize`].
pub fn model_quality(
    points: &[Vec<[f64; 3]>],
    opts: &QualityOptions,
) -> Result<ModelQuality, StatsError> {
    let n = points.len();
    if n < 3 {
        return Err(StatsError::TooFewGroups { groups: 1, n });
    }
    let nv = points[0].len();
    if let Some((member, p)) = points.iter().enumerate().find(|(_, p)| p.len() != nv) {
        return Err(StatsError::CloudSize {
            member,
            len: p.len(),
            expected: nv,
        });
    }
    let dot = |a: &[[f64; 3]], b: &[[f64; 3]]| {
        a.iter()
            .zip(b)
            .map(|(x, y)| x[0] * y[0] + x[1] * y[1] + x[2] * y[2])
            .sum::<f64>()
    };
    let mut k = DMatrix::<f64>::zeros(n, n);
    for a in 0..n {
        for b in a..n {
            let x = dot(&points[a], &points[b]);
            k[(a, b)] = x;
            k[(b, a)] = x;
        }
    }
    let inv_v = 1.0 / nv as f64;
    let all: Vec<usize> = (0..n).collect();
    let (lam, vecs) = centred_eigen(&k, &all)?;
    let total: f64 = lam.iter().sum();
    let eigenvalues: Vec<f64> = lam.iter().map(|l| l / (n - 1) as f64).collect();
    let compactness: Vec<f64> = lam
        .iter()
        .scan(0.0, |c, l| {
            *c += l;
            Some(*c / total)
        })
        .collect();

    let errs = leave_one_out_errors(&k, inv_v)?;
    let (generalization, generalization_se) = errs.iter().map(|e| mean_se(e)).unzip();

    // Specificity: scores of the members on the full model's modes, s_ij = √λ_j α_j[i].
    let scores: Vec<Vec<f64>> = (0..n)
        .map(|i| {
            lam.iter()
                .zip(&vecs)
                .map(|(l, v)| l.sqrt() * v[i])
                .collect()
        })
        .collect();
    let sq: Vec<f64> = scores
        .iter()
        .map(|s| s.iter().map(|x| x * x).sum())
        .collect();
    let mut rng = SplitMix64::new(opts.seed);
    let mut specificity = Vec::with_capacity(lam.len());
    let mut specificity_se = Vec::with_capacity(lam.len());
    for m in 1..=lam.len() {
        let d: Vec<f64> = (0..opts.samples)
            .map(|_| {
                let b: Vec<f64> = eigenvalues[..m]
                    .iter()
                    .map(|l| l.sqrt() * rng.normal())
                    .collect();
                let bb: f64 = b.iter().map(|x| x * x).sum();
                (0..n)
                    .map(|i| {
                        let cross: f64 = b.iter().zip(&scores[i]).map(|(x, y)| x * y).sum();
                        ((bb - 2.0 * cross + sq[i]).max(0.0) * inv_v).sqrt()
                    })
                    .fold(f64::INFINITY, f64::min)
            })
            .collect();
        let (a, b) = if d.is_empty() {
            (0.0, 0.0)
        } else {
            mean_se(&d)
        };
        specificity.push(a);
        specificity_se.push(b);
    }
    Ok(ModelQuality {
        compactness,
        generalization,
        generalization_se,
        specificity,
        specificity_se,
        eigenvalues,
        samples: opts.samples,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_two_mode_family_is_generalized_by_two_modes() {
        // Members x = base + a·u + b·w (two fixed directions), so two modes explain all.
        let nv = 50;
        let mut rng = SplitMix64::new(4);
        let base: Vec<[f64; 3]> = (0..nv)
            .map(|_| [rng.normal(), rng.normal(), rng.normal()])
            .collect();
        let u: Vec<[f64; 3]> = (0..nv)
            .map(|_| [rng.normal(), rng.normal(), rng.normal()])
            .collect();
        let w: Vec<[f64; 3]> = (0..nv)
            .map(|_| [rng.normal(), rng.normal(), rng.normal()])
            .collect();
        let pts: Vec<Vec<[f64; 3]>> = (0..8)
            .map(|_| {
                let (a, b) = (rng.normal(), 0.3 * rng.normal());
                (0..nv)
                    .map(|v| [0, 1, 2].map(|c| base[v][c] + a * u[v][c] + b * w[v][c]))
                    .collect()
            })
            .collect();
        let q = model_quality(
            &pts,
            &QualityOptions {
                samples: 200,
                seed: 1,
            },
        )
        .unwrap();
        assert_eq!(q.eigenvalues.len(), 2);
        assert!((q.compactness[1] - 1.0).abs() < 1e-12);
        assert!(q.generalization[0] > q.generalization[1]);
        assert!(q.generalization[1] < 1e-6, "{:?}", q.generalization);
        assert!(q.specificity.iter().all(|s| s.is_finite() && *s >= 0.0));
    }
}
