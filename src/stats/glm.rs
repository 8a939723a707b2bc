//! The linear model of many responses (one per vertex, or one per principal mode) on a design
//! of covariates, with Freedman–Lane permutation inference for one term.
//!
//! **Model.** For each response `y` (`N` members), `y = Zγ + Xβ + ε` with `Z` the intercept
//! and the nuisance terms, `X` the `r` columns of the tested term. The statistic is the partial
//! F of the term, `F = (SS_X / r) / (SSE / (N − q − r))`, with `SSE` the full model's residual
//! sum of squares and `SS_X` the reduction by adding `X` to `Z` (`q` = columns of `Z`); for a
//! one-column term, the t of its coefficient, `t = β̂ / se(β̂)` (`t² = F`), as statsmodels'
//! OLS reports them (`validation/vertex_reference.py` checks both and the coefficients).
//!
//! **Freedman–Lane** (D. Freedman & D. Lane, "A nonstochastic interpretation of reported
//! significance levels", J. Bus. Econ. Stat. 1, 1983; A. M. Winkler, G. R. Ridgway, M. A.
//! Webster, S. M. Smith & T. E. Nichols, "Permutation inference for the general linear model",
//! NeuroImage 92, 2014, table 2): the residuals of the reduced model `e = R_Z y` are permuted
//! and added to the reduced model's fit, `y* = P e + H_Z y`, and the full model is fitted to
//! `y*`. The statistic of `y*` depends only on `R_Z P e`, so with orthonormal bases `Q_Z` of
//! `Z` and `Q_X` of `R_Z X`, `SS_X* = |Q_Xᵀ P e|²` and `SSE* = |e|² − |Q_Zᵀ P e|² − SS_X*`:
//! a permutation costs `(q + r) · N` multiply-adds per response (the rows of `[Q_Z Q_X]`
//! permuted instead of the data). The p-values are as [`super::vertex`]'s: uncorrected,
//! family-wise by the maximum over the responses, and Benjamini–Hochberg q-values. The
//! permutations are [`super::Permutations`] of the member indices (the same seeded streams),
//! so results are bitwise the same on any number of threads.

use super::design::{orthonormal, Design};
use super::fdr::bh_qvalues;
use super::{Permutations, StatsError};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Relative tolerance of ties (as [`super::vertex`]).
const TIE_REL: f64 = 1e-12;
/// Responses per tile of the permutation loop.
const TILE: usize = 256;
/// Permutations per parallel chunk.
const CHUNK: usize = 32;

/// Options of [`linear_model`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LinearModelOptions {
    /// Permutations `P` (default 9,999).
    pub permutations: usize,
    /// Their seed (default 0).
    pub seed: u64,
    /// The level of the flagged counts (default 0.05).
    pub alpha: f64,
}

impl Default for LinearModelOptions {
    fn default() -> Self {
        LinearModelOptions {
            permutations: 9_999,
            seed: 0,
            alpha: 0.05,
        }
    }
}

/// The result of [`linear_model`] for one term.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LinearModel {
    /// The tested term's name.
    pub term: String,
    /// Its columns `r` (the numerator degrees of freedom).
    pub df_term: usize,
    /// The residual degrees of freedom `N − q − r`.
    pub df_residual: usize,
    /// Responses `m`.
    pub responses: usize,
    /// The term's coefficients per response (`m` rows of `r`; for a categorical term, each
    /// level after the first against the first).
    pub coefficients: Vec<Vec<f64>>,
    /// The statistic per response: t for a one-column term, else F.
    pub statistic: Vec<f64>,
    /// Whether `statistic` is a t (one column) or an F.
    pub is_t: bool,
    /// Uncorrected Freedman–Lane p-values (two-sided for t).
    pub p: Vec<f64>,
    /// Family-wise p-values (the maximum over the responses).
    pub p_fwe: Vec<f64>,
    /// Benjamini–Hochberg q-values of `p`.
    pub q: Vec<f64>,
    /// The maximum F over the responses under each permutation.
    pub null_max: Vec<f64>,
    /// Responses with `p_fwe ≤ alpha`.
    pub flagged_fwe: usize,
    /// Responses with `q ≤ alpha`.
    pub flagged_q: usize,
    /// Permutations `P`.
    pub permutations: usize,
    /// Their seed.
    pub seed: u64,
}

/// The model's residuals after the nuisance and its bases: the reduced model's residuals `e`
/// (member-major), their squared norms per response, the rows of [Q_Z Q_X] member-major, the
/// ranks q of the nuisance and r of the term, the residual degrees of freedom and the sizes.
struct Reduced {
    e: Vec<Vec<f64>>,
    ee: Vec<f64>,
    basis: Vec<Vec<f64>>,
    q: usize,
    r: usize,
    df: usize,
    m: usize,
}

impl Reduced {
    /// Residuals of `y` (`n` rows of `m`) after projecting out the orthonormal columns `qz`,
    /// with the bases `qz` and `qx`.
    fn new(y: &[Vec<f64>], qz: &[Vec<f64>], qx: &[Vec<f64>], df: usize) -> Self {
        let (n, m) = (y.len(), y.first().map_or(0, Vec::len));
        let mut e: Vec<Vec<f64>> = y.to_vec();
        for k in 0..m {
            for b in qz {
                let d: f64 = e.iter().zip(b).map(|(row, bi)| bi * row[k]).sum();
                for (row, bi) in e.iter_mut().zip(b) {
                    row[k] -= d * bi;
                }
            }
        }
        let ee: Vec<f64> = (0..m)
            .map(|k| (0..n).map(|i| e[i][k] * e[i][k]).sum())
            .collect();
        let basis: Vec<Vec<f64>> = (0..n)
            .map(|i| qz.iter().chain(qx).map(|b| b[i]).collect())
            .collect();
        Reduced {
            e,
            ee,
            basis,
            q: qz.len(),
            r: qx.len(),
            df,
            m,
        }
    }

    /// F of response `k` from `a`, its (q + r) inner products, and the first X product.
    fn fstat(&self, a: &[f64], k: usize) -> (f64, f64) {
        let (q, r) = (self.q, self.r);
        let ssz: f64 = a[..q].iter().map(|x| x * x).sum();
        let ssx: f64 = a[q..].iter().map(|x| x * x).sum();
        let sse = (self.ee[k] - ssz - ssx).max(0.0);
        let f = if sse > 0.0 {
            (ssx / r as f64) / (sse / self.df as f64)
        } else if ssx > 0.0 {
            f64::INFINITY
        } else {
            0.0
        };
        (f, a[q])
    }

    /// Inner products of the permuted rows with the residuals over one tile of responses:
    /// `out[c][k] = Σ_j Mπ[j][c] e[j][k]`.
    fn products(&self, perm: &[usize], tile: usize, out: &mut [f64]) {
        let first = tile * TILE;
        let w = TILE.min(self.m - first);
        let c = self.q + self.r;
        out[..c * TILE].iter_mut().for_each(|x| *x = 0.0);
        for (i, &j) in perm.iter().enumerate() {
            // Position i receives member j's residual: (P e)_i = e_j.
            let row = &self.e[j][first..first + w];
            for (cc, &b) in self.basis[i].iter().enumerate() {
                let o = &mut out[cc * TILE..cc * TILE + w];
                for (x, &v) in o.iter_mut().zip(row) {
                    *x += b * v;
                }
            }
        }
    }

    /// `f(k, F, lead)` for every response `k` under the permutation `perm`.
    fn each_f(&self, perm: &[usize], buf: &mut [f64], mut f: impl FnMut(usize, f64, f64)) {
        let mut a = vec![0.0; self.q + self.r];
        for tile in 0..self.m.div_ceil(TILE) {
            self.products(perm, tile, buf);
            for j in 0..TILE.min(self.m - tile * TILE) {
                for cc in 0..self.q + self.r {
                    a[cc] = buf[cc * TILE + j];
                }
                let k = tile * TILE + j;
                let (fk, lead) = self.fstat(&a, k);
                f(k, fk, lead);
            }
        }
    }
}

/// The number of responses of `y`, checking one row per member of `n` and rows of one length.
fn response_count(y: &[Vec<f64>], n: usize) -> Result<usize, StatsError> {
    if y.len() != n {
        return Err(StatsError::LabelCount { len: y.len(), n });
    }
    let m = y.first().map_or(0, Vec::len);
    if let Some((member, row)) = y.iter().enumerate().find(|(_, r)| r.len() != m) {
        return Err(StatsError::ScoreCount {
            member,
            len: row.len(),
            modes: m,
        });
    }
    Ok(m)
}

/// Coefficients β = R⁻¹ Q_Xᵀ e per response (back substitution): by the Frisch–Waugh–Lovell
/// theorem the full model's coefficients of X.
fn coefficients(qx: &[Vec<f64>], rx: &[Vec<f64>], e: &[Vec<f64>], m: usize) -> Vec<Vec<f64>> {
    let (n, r) = (e.len(), qx.len());
    (0..m)
        .map(|k| {
            let u: Vec<f64> = qx
                .iter()
                .map(|b| (0..n).map(|i| b[i] * e[i][k]).sum())
                .collect();
            let mut beta = vec![0.0; r];
            for i in (0..r).rev() {
                let mut s = u[i];
                for j in i + 1..r {
                    s -= rx[i][j] * beta[j];
                }
                beta[i] = s / rx[i][i];
            }
            beta
        })
        .collect()
}

/// The linear model of the responses `y` (`N` rows of `m`: row `i` is member `i`'s responses)
/// on `design`, testing the term `term` with the other terms as nuisance (module docs).
/// Errors: [`StatsError::LabelCount`] for rows of another count, [`StatsError::ScoreCount`]
/// for rows of unequal length, [`StatsError::Collinear`] for a term in the span of the
/// others, [`StatsError::TooFewGroups`] without residual degrees of freedom.
pub fn linear_model(
    y: &[Vec<f64>],
    design: &Design,
    term: usize,
    opts: &LinearModelOptions,
) -> Result<LinearModel, StatsError> {
    let n = design.members;
    let m = response_count(y, n)?;
    let t = design.terms.get(term).ok_or(StatsError::Collinear {
        term: format!("#{term} (no such term)"),
    })?;
    let zcols = design.columns((0..design.terms.len()).filter(|&k| k != term));
    let collinear = || StatsError::Collinear {
        term: t.name.clone(),
    };
    let (qz, _) = orthonormal(&zcols, &[]).map_err(|_| StatsError::Collinear {
        term: "the nuisance terms".into(),
    })?;
    let (qx, rx) = orthonormal(&t.columns, &qz).map_err(|_| collinear())?;
    let (q, r) = (qz.len(), qx.len());
    if n <= q + r {
        return Err(StatsError::TooFewGroups { groups: r + 1, n });
    }
    let df = n - q - r;
    let model = Reduced::new(y, &qz, &qx, df);
    let identity: Vec<usize> = (0..n).collect();
    let mut buf = vec![0.0; (q + r) * TILE];
    let mut obs_f = vec![0.0; m];
    let mut obs_lead = vec![0.0; m];
    model.each_f(&identity, &mut buf, |k, f, lead| {
        (obs_f[k], obs_lead[k]) = (f, lead);
    });
    let perms = Permutations::new(
        &identity,
        &super::PermanovaOptions {
            permutations: opts.permutations,
            seed: opts.seed,
        },
    );
    let chunks: Vec<std::ops::Range<usize>> = (0..opts.permutations)
        .step_by(CHUNK)
        .map(|s| s..(s + CHUNK).min(opts.permutations))
        .collect();
    let outs: Vec<(Vec<u32>, Vec<f64>)> = chunks
        .par_iter()
        .map(|rg| {
            let mut counts = vec![0u32; m];
            let mut maxes = vec![0.0f64; rg.len()];
            let mut buf = vec![0.0; (q + r) * TILE];
            for (slot, kp) in rg.clone().enumerate() {
                model.each_f(&perms.labels[kp], &mut buf, |k, f, _| {
                    counts[k] += u32::from(f >= obs_f[k] * (1.0 - TIE_REL));
                    maxes[slot] = maxes[slot].max(f);
                });
            }
            (counts, maxes)
        })
        .collect();
    let mut counts = vec![0u64; m];
    let mut null_max = Vec::with_capacity(opts.permutations);
    for (c, mx) in outs {
        for k in 0..m {
            counts[k] += u64::from(c[k]);
        }
        null_max.extend(mx);
    }
    let denom = (1 + opts.permutations) as f64;
    let p: Vec<f64> = counts.iter().map(|&c| (1 + c) as f64 / denom).collect();
    let mut sorted = null_max.clone();
    sorted.sort_by(f64::total_cmp);
    let p_fwe: Vec<f64> = obs_f
        .iter()
        .map(|&f| {
            let below = sorted.partition_point(|&x| x < f * (1.0 - TIE_REL));
            (1 + sorted.len() - below) as f64 / denom
        })
        .collect();
    let q_values = bh_qvalues(&p);
    let is_t = r == 1;
    let statistic: Vec<f64> = if is_t {
        obs_f
            .iter()
            .zip(&obs_lead)
            .map(|(f, l)| l.signum() * f.sqrt())
            .collect()
    } else {
        obs_f.clone()
    };
    let count = |x: &[f64]| x.iter().filter(|&&p| p <= opts.alpha).count();
    Ok(LinearModel {
        term: t.name.clone(),
        df_term: r,
        df_residual: df,
        responses: m,
        coefficients: coefficients(&qx, &rx, &model.e, m),
        statistic,
        is_t,
        flagged_fwe: count(&p_fwe),
        flagged_q: count(&q_values),
        p,
        p_fwe,
        q: q_values,
        null_max,
        permutations: opts.permutations,
        seed: opts.seed,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optim::rng::SplitMix64;

    /// Responses with a known age effect and group effect; OLS by the normal equations.
    fn data(n: usize, m: usize, seed: u64) -> (Vec<Vec<f64>>, Design, Vec<f64>) {
        let mut rng = SplitMix64::new(seed);
        let age: Vec<f64> = (0..n).map(|_| rng.range(20.0, 80.0)).collect();
        let grp: Vec<&str> = (0..n).map(|i| if i % 2 == 0 { "a" } else { "b" }).collect();
        let y = (0..n)
            .map(|i| {
                (0..m)
                    .map(|k| {
                        let eff = if k < m / 2 { 0.05 } else { 0.0 };
                        1.0 + eff * age[i] + 0.3 * rng.normal()
                    })
                    .collect()
            })
            .collect();
        let d = Design::new(n)
            .categorical("group", &grp)
            .unwrap()
            .numeric("age", &age)
            .unwrap();
        (y, d, age)
    }

    #[test]
    fn t_and_coefficients_equal_ordinary_least_squares() {
        let (y, d, age) = data(15, 6, 1);
        let r = linear_model(
            &y,
            &d,
            1,
            &LinearModelOptions {
                permutations: 0,
                ..Default::default()
            },
        )
        .unwrap();
        let x = nalgebra::DMatrix::from_fn(15, 3, |i, j| match j {
            0 => 1.0,
            1 => d.terms[0].columns[0][i],
            _ => age[i],
        });
        let xtx_inv = (x.transpose() * &x).try_inverse().unwrap();
        assert_eq!((r.coefficients.len(), r.statistic.len()), (6, 6));
        for (k, (coefficient, statistic)) in r.coefficients.iter().zip(&r.statistic).enumerate() {
            let yk = nalgebra::DVector::from_fn(15, |i, _| y[i][k]);
            let beta = &xtx_inv * x.transpose() * &yk;
            let res = &yk - &x * &beta;
            let s2 = res.dot(&res) / 12.0;
            let t = beta[2] / (s2 * xtx_inv[(2, 2)]).sqrt();
            assert!((coefficient[0] - beta[2]).abs() < 1e-12, "{k}");
            assert!((statistic - t).abs() < 1e-10 * t.abs().max(1.0), "{k}");
        }
        assert_eq!((r.df_term, r.df_residual), (1, 12));
    }

    #[test]
    fn the_effect_is_found_in_the_responses_that_carry_it() {
        let (y, d, _) = data(24, 40, 2);
        let o = LinearModelOptions {
            permutations: 999,
            seed: 3,
            alpha: 0.05,
        };
        let age = linear_model(&y, &d, 1, &o).unwrap();
        let grp = linear_model(&y, &d, 0, &o).unwrap();
        assert!(
            age.p_fwe[..20].iter().all(|&p| p <= 0.05),
            "{:?}",
            age.p_fwe
        );
        assert!(age.p_fwe[20..].iter().filter(|&&p| p <= 0.05).count() <= 1);
        assert!(grp.flagged_fwe <= 1, "{}", grp.flagged_fwe);
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap()
            .install(|| linear_model(&y, &d, 1, &o).unwrap());
        assert_eq!(one, age);
    }

    #[test]
    fn a_collinear_term_is_an_error() {
        let d = Design::new(4)
            .numeric("x", &[1.0, 2.0, 3.0, 4.0])
            .unwrap()
            .numeric("x2", &[2.0, 4.0, 6.0, 8.0])
            .unwrap();
        let y = vec![vec![1.0]; 4];
        assert!(matches!(
            linear_model(&y, &d, 1, &LinearModelOptions::default()),
            Err(StatsError::Collinear { .. })
        ));
    }
}
