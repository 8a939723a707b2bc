//! Group statistics on a distance matrix: what a study of two or more groups of shapes answers
//! (do the groups differ, how sure are we, who is far from its group). Everything here takes
//! plain data, an `n by n` distance matrix (any metric: Kendall's ρ today) and a group label
//! per member, so that the statistics do not depend on how the distances were computed.
//!
//! - [`permanova`](mod@permanova): Anderson's permutation test of the group difference
//!   (pseudo-F and a p-value from seeded label permutations), and the same test of each
//!   principal mode's scores ([`mode_separation`]);
//! - [`nearest`](mod@nearest): leave-one-out 1-nearest-neighbour classification by the
//!   distances;
//! - [`robust`](mod@robust): medians, the median absolute deviation and the outlier rule of a
//!   group (members far from their group's mean).
//!
//! Bad input (a matrix that is not square, symmetric, finite and non-negative with a zero
//! diagonal; labels of another length; fewer than two groups) is a [`StatsError`] naming the
//! offending indices; nothing here panics on it.

pub mod nearest;
pub mod permanova;
pub mod robust;

pub use nearest::{leave_one_out_1nn, NearestNeighbour};
pub use permanova::{
    mode_separation, permanova, permanova_with, ModeSeparation, Permanova, PermanovaOptions,
    Permutations,
};
pub use robust::{mad, median, outliers, Outlier, OUTLIER_MADS, OUTLIER_MIN_MEMBERS};

use thiserror::Error;

/// Errors of the group statistics.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum StatsError {
    /// The matrix is not square: row `row` has `len` entries, `n` expected.
    #[error("the distance matrix is not square: row {row} has {len} entries, {n} expected")]
    NotSquare {
        /// The offending row.
        row: usize,
        /// Its length.
        len: usize,
        /// The number of rows.
        n: usize,
    },
    /// Entry `(i, j)` is not a distance (negative, not finite, a non-zero diagonal, or not equal
    /// to `(j, i)`).
    #[error("distance ({i}, {j}) = {value} is not a distance: {why}")]
    NotADistance {
        /// Row.
        i: usize,
        /// Column.
        j: usize,
        /// The entry.
        value: f64,
        /// What is wrong with it.
        why: &'static str,
    },
    /// `labels` has `len` entries for `n` members.
    #[error("{len} group labels for {n} members")]
    LabelCount {
        /// Labels given.
        len: usize,
        /// Members.
        n: usize,
    },
    /// Fewer than two groups, or no member left beyond one per group: the statistic is not
    /// defined.
    #[error("{groups} group(s) of {n} members: the test needs at least 2 groups and more members than groups")]
    TooFewGroups {
        /// Groups present.
        groups: usize,
        /// Members.
        n: usize,
    },
    /// Scores of member `member` have `len` entries, `modes` expected.
    #[error("the scores of member {member} have {len} entries, {modes} expected")]
    ScoreCount {
        /// The member.
        member: usize,
        /// Its entries.
        len: usize,
        /// Modes of the first member.
        modes: usize,
    },
}

/// Checks that `d` is an `n by n` distance matrix (square, finite, non-negative, zero diagonal,
/// symmetric to the bit) and that `labels` has `n` entries. Returns `n`.
pub fn check_matrix(d: &[Vec<f64>], labels: &[usize]) -> Result<usize, StatsError> {
    let n = d.len();
    for (i, row) in d.iter().enumerate() {
        if row.len() != n {
            return Err(StatsError::NotSquare {
                row: i,
                len: row.len(),
                n,
            });
        }
        for (j, &x) in row.iter().enumerate() {
            let why = if !x.is_finite() {
                Some("not finite")
            } else if x < 0.0 {
                Some("negative")
            } else if i == j && x != 0.0 {
                Some("a non-zero diagonal")
            } else if x != d[j][i] {
                Some("the matrix is not symmetric")
            } else {
                None
            };
            if let Some(why) = why {
                return Err(StatsError::NotADistance {
                    i,
                    j,
                    value: x,
                    why,
                });
            }
        }
    }
    if labels.len() != n {
        return Err(StatsError::LabelCount {
            len: labels.len(),
            n,
        });
    }
    Ok(n)
}

/// The members (indices) of group `g` among dense `labels`, in order.
pub fn members_of(labels: &[usize], g: usize) -> Vec<usize> {
    (0..labels.len()).filter(|&i| labels[i] == g).collect()
}

/// The distance matrix `|x_i − x_j|` of numbers on a line (`N by N`).
pub fn line_distances(xs: &[f64]) -> Vec<Vec<f64>> {
    xs.iter()
        .map(|a| xs.iter().map(|b| (a - b).abs()).collect())
        .collect()
}

/// Dense group indices `0..a` (in order of first appearance) of arbitrary group names, and the
/// names in that order.
pub fn group_indices<S: AsRef<str>>(names: &[S]) -> (Vec<usize>, Vec<String>) {
    let mut groups: Vec<String> = Vec::new();
    let labels = names
        .iter()
        .map(|g| {
            let g = g.as_ref();
            match groups.iter().position(|x| x == g) {
                Some(i) => i,
                None => {
                    groups.push(g.to_string());
                    groups.len() - 1
                }
            }
        })
        .collect();
    (labels, groups)
}
