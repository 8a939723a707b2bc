//! PERMANOVA: the permutation test of a group difference on a distance matrix.
//!
//! **Formula** (M. J. Anderson, "A new method for non-parametric multivariate analysis of
//! variance", Austral Ecology 26, 2001). With `N` members in `a` groups of sizes `n_g` and
//! distances `d_ij`:
//! `SS_T = (1/N) Σ_{i<j} d_ij²`, `SS_W = Σ_g (1/n_g) Σ_{i<j, both in g} d_ij²`,
//! `SS_A = SS_T − SS_W` and the pseudo-F `F = (SS_A/(a − 1)) / (SS_W/(N − a))`. For Euclidean
//! distances this is exactly the one-way ANOVA F of the coordinates (which is how each principal
//! mode's scores are tested by [`mode_separation`]). The p-value is
//! `(1 + #{π : F_π ≥ F}) / (1 + P)` over `P` random permutations π of the labels (the observed
//! labelling counts as one of the equally likely ones, so p is never 0), as scikit-bio's
//! `permanova` computes it; its Monte-Carlo standard error is `√(p(1 − p)/P)`.
//!
//! **Why by hand.** The statistic is a few sums; what matters is that the permutations are
//! seeded and independent of the thread count: permutation `k` is a Fisher–Yates shuffle driven
//! by its own SplitMix64 stream (seed `seed + (k + 1)·0xD1B5_4A32_D192_ED03`, a multiplier
//! other than the generator's increment so that no two streams are shifts of each other), so
//! the p-value is bitwise the same on any number of threads.
//!
//! **Ties.** A permutation that reproduces the observed partition gives the same F up to the
//! rounding of its sums in another order; `F_π ≥ F (1 − 1e-12)` counts it (the sums have at
//! most `N²/2` terms, far below the `1e12` relative error that would confuse two partitions'
//! real differences).
//!
//! **Cost.** `O(N²)` per permutation on the squared distances (precomputed once): 9,999
//! permutations of 21 members take about 2 ms.

use super::{check_matrix, StatsError};
use crate::optim::rng::SplitMix64;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Relative tolerance of a tie between a permutation's F and the observed F (module docs).
const TIE_REL: f64 = 1e-12;

/// Multiplier of the per-permutation seeds (module docs).
const STREAM_MULTIPLIER: u64 = 0xD1B5_4A32_D192_ED03;

/// Options of the permutation tests.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PermanovaOptions {
    /// Random label permutations `P` (default 9,999, as scikit-bio's `permanova`: p-values down
    /// to 1e-4, Monte-Carlo standard error at most 0.005).
    pub permutations: usize,
    /// Seed of the permutations (default 0).
    pub seed: u64,
}

impl Default for PermanovaOptions {
    fn default() -> Self {
        PermanovaOptions {
            permutations: 9_999,
            seed: 0,
        }
    }
}

/// The result of [`permanova`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Permanova {
    /// Members `N`.
    pub members: usize,
    /// Groups `a`.
    pub groups: usize,
    /// The pseudo-F of the observed labels.
    pub pseudo_f: f64,
    /// `(1 + #{F_π ≥ F}) / (1 + P)`.
    pub p_value: f64,
    /// The Monte-Carlo standard error of the p-value, `√(p(1 − p)/P)` (0 without permutations).
    pub p_standard_error: f64,
    /// Permutations `P` drawn.
    pub permutations: usize,
    /// Their seed.
    pub seed: u64,
    /// `SS_T`, `SS_W` and `SS_A = SS_T − SS_W`.
    pub ss_total: f64,
    /// Within-group sum of squares `SS_W`.
    pub ss_within: f64,
    /// Between-group sum of squares `SS_A`.
    pub ss_between: f64,
    /// `SS_A / SS_T`, the share of the squared distances the grouping explains (R²).
    pub r_squared: f64,
}

/// The labels under `P` seeded random permutations (module docs), each a permutation of
/// `labels`; `P` vectors of `N` entries.
#[derive(Debug, Clone)]
pub struct Permutations {
    /// The permuted labels.
    pub labels: Vec<Vec<usize>>,
    /// The options they came from.
    pub options: PermanovaOptions,
}

impl Permutations {
    /// `opts.permutations` seeded shuffles of `labels` (module docs); the same on any number of
    /// threads.
    pub(crate) fn new(labels: &[usize], opts: &PermanovaOptions) -> Self {
        let out = (0..opts.permutations)
            .into_par_iter()
            .map(|k| {
                let mut rng = SplitMix64::new(
                    opts.seed
                        .wrapping_add((k as u64 + 1).wrapping_mul(STREAM_MULTIPLIER)),
                );
                let mut l = labels.to_vec();
                for i in (1..l.len()).rev() {
                    // An index uniform in 0..=i from the top bits: (x · (i + 1)) >> 64.
                    let j = ((rng.next_u64() as u128 * (i as u128 + 1)) >> 64) as usize;
                    l.swap(i, j);
                }
                l
            })
            .collect();
        Permutations {
            labels: out,
            options: *opts,
        }
    }
}

/// Squared distances of the upper triangle, row by row, and the index pairs.
struct Upper {
    /// `(i, j, d_ij²)` for `i < j`.
    pairs: Vec<(usize, usize, f64)>,
    /// Members.
    n: usize,
}

impl Upper {
    fn of(d: &[Vec<f64>]) -> Self {
        let n = d.len();
        let mut pairs = Vec::with_capacity(n * n.saturating_sub(1) / 2);
        for (i, row) in d.iter().enumerate() {
            for (j, &x) in row.iter().enumerate().skip(i + 1) {
                pairs.push((i, j, x * x));
            }
        }
        Upper { pairs, n }
    }

    /// `SS_T`.
    fn total(&self) -> f64 {
        self.pairs.iter().map(|p| p.2).sum::<f64>() / self.n as f64
    }

    /// `SS_W` under `labels` with group sizes `sizes`.
    fn within(&self, labels: &[usize], sizes: &[usize]) -> f64 {
        let mut per = vec![0.0; sizes.len()];
        for &(i, j, x) in &self.pairs {
            if labels[i] == labels[j] {
                per[labels[i]] += x;
            }
        }
        per.iter().zip(sizes).map(|(s, &n)| s / n as f64).sum()
    }
}

/// Group sizes of dense labels, and the check that there are at least 2 groups and more
/// members than groups.
fn sizes_of(labels: &[usize]) -> Result<Vec<usize>, StatsError> {
    let a = labels.iter().max().map_or(0, |m| m + 1);
    let mut sizes = vec![0usize; a];
    for &l in labels {
        sizes[l] += 1;
    }
    let present = sizes.iter().filter(|&&s| s > 0).count();
    if present < 2 || labels.len() <= present || present != a {
        return Err(StatsError::TooFewGroups {
            groups: present,
            n: labels.len(),
        });
    }
    Ok(sizes)
}

/// `F` from the sums of squares.
fn pseudo_f(ss_t: f64, ss_w: f64, n: usize, a: usize) -> f64 {
    ((ss_t - ss_w) / (a - 1) as f64) / (ss_w / (n - a) as f64)
}

/// The p-value and its standard error from the permutations' F values.
fn p_value(f: f64, perm: impl Iterator<Item = f64>, count: usize) -> (f64, f64) {
    let hits = perm.filter(|&fp| fp >= f * (1.0 - TIE_REL)).count();
    let p = (1 + hits) as f64 / (1 + count) as f64;
    let se = if count == 0 {
        0.0
    } else {
        (p * (1.0 - p) / count as f64).sqrt()
    };
    (p, se)
}

/// PERMANOVA of the grouping `labels` (dense, `0..a`, one per member) on the distance matrix
/// `d` (`N by N`), with `P = opts.permutations` seeded permutations (module docs). Errors:
/// [`StatsError`] for a matrix that is not a distance matrix, labels of another length, fewer
/// than 2 groups or no more members than groups.
pub fn permanova(
    d: &[Vec<f64>],
    labels: &[usize],
    opts: &PermanovaOptions,
) -> Result<Permanova, StatsError> {
    permanova_with(d, labels, &Permutations::new(labels, opts))
}

/// [`permanova`] with permutations drawn beforehand (so that several tests share them).
pub(crate) fn permanova_with(
    d: &[Vec<f64>],
    labels: &[usize],
    perms: &Permutations,
) -> Result<Permanova, StatsError> {
    let n = check_matrix(d, labels)?;
    let sizes = sizes_of(labels)?;
    let a = sizes.len();
    let up = Upper::of(d);
    let ss_t = up.total();
    let ss_w = up.within(labels, &sizes);
    let f = pseudo_f(ss_t, ss_w, n, a);
    let fs: Vec<f64> = perms
        .labels
        .par_iter()
        .map(|l| pseudo_f(ss_t, up.within(l, &sizes), n, a))
        .collect();
    let (p, se) = p_value(f, fs.into_iter(), perms.labels.len());
    Ok(Permanova {
        members: n,
        groups: a,
        pseudo_f: f,
        p_value: p,
        p_standard_error: se,
        permutations: perms.labels.len(),
        seed: perms.options.seed,
        ss_total: ss_t,
        ss_within: ss_w,
        ss_between: ss_t - ss_w,
        r_squared: if ss_t > 0.0 {
            (ss_t - ss_w) / ss_t
        } else {
            0.0
        },
    })
}

/// The group separation along one principal mode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModeSeparation {
    /// The mode (0-based).
    pub mode: usize,
    /// The mean score of each group, in standard deviations of the mode (the scores' own
    /// `1/N` standard deviation).
    pub group_means_sd: Vec<f64>,
    /// The one-way ANOVA F of the scores (PERMANOVA on `|s_i − s_j|`).
    pub f: f64,
    /// Its permutation p-value (the same permutations as the distance matrix's test).
    pub p_value: f64,
    /// The share of the mode's variance between the groups (R²).
    pub r_squared: f64,
}

/// The separation of the groups `labels` along every mode of `scores` (`N` rows of `m`
/// scores: tangent-PCA coordinates), each mode's scores tested as PERMANOVA on their absolute
/// differences with the permutations `perms`. Errors: as [`permanova`], and
/// [`StatsError::ScoreCount`] for rows of unequal length.
pub fn mode_separation(
    scores: &[Vec<f64>],
    labels: &[usize],
    perms: &Permutations,
) -> Result<Vec<ModeSeparation>, StatsError> {
    let n = scores.len();
    if labels.len() != n {
        return Err(StatsError::LabelCount {
            len: labels.len(),
            n,
        });
    }
    let sizes = sizes_of(labels)?;
    let m = scores.first().map_or(0, Vec::len);
    if let Some((member, row)) = scores.iter().enumerate().find(|(_, r)| r.len() != m) {
        return Err(StatsError::ScoreCount {
            member,
            len: row.len(),
            modes: m,
        });
    }
    let mut out = Vec::with_capacity(m);
    for mode in 0..m {
        let s: Vec<f64> = scores.iter().map(|r| r[mode]).collect();
        let t = permanova_with(&super::line_distances(&s), labels, perms)?;
        let mean = s.iter().sum::<f64>() / n as f64;
        let sd = (s.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / n as f64).sqrt();
        let group_means_sd = sizes
            .iter()
            .enumerate()
            .map(|(g, &ng)| {
                let gm = s
                    .iter()
                    .zip(labels)
                    .filter(|(_, &l)| l == g)
                    .map(|(x, _)| x)
                    .sum::<f64>()
                    / ng as f64;
                if sd > 0.0 {
                    (gm - mean) / sd
                } else {
                    0.0
                }
            })
            .collect();
        out.push(ModeSeparation {
            mode,
            group_means_sd,
            f: t.pseudo_f,
            p_value: t.p_value,
            r_squared: t.r_squared,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::stats::line_distances as line;

    #[test]
    fn the_pseudo_f_of_euclidean_distances_is_the_anova_f() {
        let xs = [0.0, 1.0, 2.0, 10.0, 11.5, 13.0];
        let labels = [0, 0, 0, 1, 1, 1];
        let r = permanova(
            &line(&xs),
            &labels,
            &PermanovaOptions {
                permutations: 0,
                seed: 0,
            },
        )
        .unwrap();
        // One-way ANOVA by hand: group means 1 and 11.5, grand mean 6.25.
        let ss_between = 3.0 * (1.0f64 - 6.25).powi(2) + 3.0 * (11.5f64 - 6.25).powi(2);
        let ss_within = (1.0 + 0.0 + 1.0) + (2.25 + 0.0 + 2.25);
        let f = (ss_between / 1.0) / (ss_within / 4.0);
        assert!((r.pseudo_f - f).abs() < 1e-12 * f, "{} {f}", r.pseudo_f);
        assert!((r.ss_within - ss_within).abs() < 1e-12);
        assert_eq!(r.p_value, 1.0);
    }

    #[test]
    fn separated_groups_reach_the_smallest_p_and_mixed_ones_do_not() {
        let xs = [0.0, 1.0, 2.0, 3.0, 10.0, 11.0, 12.0, 13.0];
        let opts = PermanovaOptions {
            permutations: 999,
            seed: 7,
        };
        let sep = permanova(&line(&xs), &[0, 0, 0, 0, 1, 1, 1, 1], &opts).unwrap();
        // Only the observed split and its mirror image (labels swapped) reach the observed F:
        // 2 of the 70 equally likely partitions, so p ≈ 1/35.
        assert!(
            (sep.p_value - 1.0 / 35.0).abs() < 4.0 * sep.p_standard_error,
            "{}",
            sep.p_value
        );
        let mixed = permanova(&line(&xs), &[0, 1, 0, 1, 0, 1, 0, 1], &opts).unwrap();
        assert!(mixed.p_value > 0.3, "{}", mixed.p_value);
        assert!(mixed.pseudo_f < sep.pseudo_f);
    }

    #[test]
    fn the_permutations_are_seeded_and_independent_of_the_thread_count() {
        let labels = [0, 0, 1, 1, 1, 2, 2];
        let opts = PermanovaOptions {
            permutations: 500,
            seed: 3,
        };
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap()
            .install(|| Permutations::new(&labels, &opts));
        let three = rayon::ThreadPoolBuilder::new()
            .num_threads(3)
            .build()
            .unwrap()
            .install(|| Permutations::new(&labels, &opts));
        assert_eq!(one.labels, three.labels);
        for l in &one.labels {
            let mut s = l.clone();
            s.sort_unstable();
            assert_eq!(s, vec![0, 0, 1, 1, 1, 2, 2]);
        }
        let other = Permutations::new(&labels, &PermanovaOptions { seed: 4, ..opts });
        assert_ne!(one.labels, other.labels);
    }

    #[test]
    fn the_shuffle_is_uniform_over_positions() {
        // Where the one member of group 1 lands, over 20,000 shuffles of 5: each position
        // 4,000 times, binomial sd 57; a bias of 2 % would show.
        let opts = PermanovaOptions {
            permutations: 20_000,
            seed: 11,
        };
        let p = Permutations::new(&[1, 0, 0, 0, 0], &opts);
        let mut counts = [0usize; 5];
        for l in &p.labels {
            counts[l.iter().position(|&x| x == 1).unwrap()] += 1;
        }
        for c in counts {
            assert!((c as f64 - 4000.0).abs() < 4.0 * 57.0, "{counts:?}");
        }
    }

    #[test]
    fn bad_input_is_an_error() {
        let d = line(&[0.0, 1.0, 2.0]);
        let o = PermanovaOptions::default();
        assert!(matches!(
            permanova(&d, &[0, 0, 0], &o),
            Err(StatsError::TooFewGroups { groups: 1, n: 3 })
        ));
        assert!(matches!(
            permanova(&d, &[0, 1, 2], &o),
            Err(StatsError::TooFewGroups { .. })
        ));
        assert!(matches!(
            permanova(&d, &[0, 1], &o),
            Err(StatsError::LabelCount { len: 2, n: 3 })
        ));
        let mut bad = d.clone();
        bad[0][2] = f64::NAN;
        assert!(matches!(
            permanova(&bad, &[0, 0, 1], &o),
            Err(StatsError::NotADistance { i: 0, j: 2, .. })
        ));
        let mut asym = d;
        asym[1][2] = 1.5;
        assert!(matches!(
            permanova(&asym, &[0, 0, 1], &o),
            Err(StatsError::NotADistance { i: 1, j: 2, .. })
        ));
    }

    #[test]
    fn each_mode_is_tested_on_its_own_scores() {
        // Mode 0 separates the groups, mode 1 does not.
        let scores = vec![
            vec![-2.0, 0.5],
            vec![-2.1, -0.5],
            vec![-1.9, 0.4],
            vec![2.0, -0.4],
            vec![2.1, 0.6],
            vec![1.9, -0.6],
        ];
        let labels = [0, 0, 0, 1, 1, 1];
        let perms = Permutations::new(
            &labels,
            &PermanovaOptions {
                permutations: 999,
                seed: 1,
            },
        );
        let s = mode_separation(&scores, &labels, &perms).unwrap();
        assert_eq!(s.len(), 2);
        assert!(s[0].p_value < 0.2 && s[0].r_squared > 0.99, "{:?}", s[0]);
        assert!(s[1].p_value > 0.5 && s[1].r_squared < 0.1, "{:?}", s[1]);
        assert!((s[0].group_means_sd[0] + 1.0).abs() < 0.01);
    }
}
