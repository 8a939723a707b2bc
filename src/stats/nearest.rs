//! Leave-one-out 1-nearest-neighbour classification by a distance matrix: each member gets the
//! group of its nearest other member. The share classified correctly measures how well the
//! distances separate the groups without any model (Cover & Hart, "Nearest neighbor pattern
//! classification", IEEE Trans. Inf. Theory 13, 1967). Ties in distance go to the lower index,
//! and are counted so that a result that hinges on them can be seen. `O(N²)`.

use super::{check_matrix, StatsError};
use serde::{Deserialize, Serialize};

/// The result of [`leave_one_out_1nn`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NearestNeighbour {
    /// Members classified correctly, over all members (0 to 1).
    pub accuracy: f64,
    /// The same per group (dense group index order).
    pub per_group: Vec<f64>,
    /// Each member's nearest other member (index).
    pub nearest: Vec<usize>,
    /// The members classified into another group than their own (indices).
    pub misclassified: Vec<usize>,
    /// Members whose nearest distance is shared by another member of a different group (the
    /// tie went to the lower index).
    pub ties: usize,
}

/// Leave-one-out 1-NN classification of the members of `d` (`N by N`, `N ≥ 2`) labelled with
/// dense group indices `labels`. Errors: a matrix that is not a distance matrix or labels of
/// another length ([`StatsError`]), fewer than 2 members ([`StatsError::TooFewGroups`]).
pub fn leave_one_out_1nn(d: &[Vec<f64>], labels: &[usize]) -> Result<NearestNeighbour, StatsError> {
    let n = check_matrix(d, labels)?;
    if n < 2 {
        return Err(StatsError::TooFewGroups { groups: 1, n });
    }
    let a = labels.iter().max().map_or(0, |m| m + 1);
    let mut right = vec![0usize; a];
    let mut size = vec![0usize; a];
    let mut nearest = Vec::with_capacity(n);
    let mut misclassified = Vec::new();
    let mut ties = 0;
    for (i, row) in d.iter().enumerate() {
        let mut best: Option<(usize, f64)> = None;
        for (j, &x) in row.iter().enumerate() {
            if j != i && best.is_none_or(|(_, b)| x < b) {
                best = Some((j, x));
            }
        }
        let (j, dj) = best.unwrap_or((i, 0.0));
        if row
            .iter()
            .enumerate()
            .any(|(k, &x)| k != i && k != j && x == dj && labels[k] != labels[j])
        {
            ties += 1;
        }
        nearest.push(j);
        size[labels[i]] += 1;
        if labels[j] == labels[i] {
            right[labels[i]] += 1;
        } else {
            misclassified.push(i);
        }
    }
    Ok(NearestNeighbour {
        accuracy: right.iter().sum::<usize>() as f64 / n as f64,
        per_group: right
            .iter()
            .zip(&size)
            .map(|(&r, &s)| if s > 0 { r as f64 / s as f64 } else { 0.0 })
            .collect(),
        nearest,
        misclassified,
        ties,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::stats::line_distances as line;

    #[test]
    fn each_member_takes_its_nearest_neighbours_group() {
        // The member at 6 is nearer group 1 (7) than its own (2); the member at 7 is as near 6
        // (group 0) as 8 (group 1): a tie across groups, which goes to the lower index.
        let d = line(&[0.0, 1.0, 2.0, 6.0, 7.0, 8.0, 9.0]);
        let r = leave_one_out_1nn(&d, &[0, 0, 0, 0, 1, 1, 1]).unwrap();
        assert_eq!(r.nearest, vec![1, 0, 1, 4, 3, 4, 5]);
        assert_eq!(r.misclassified, vec![3, 4]);
        assert!((r.accuracy - 5.0 / 7.0).abs() < 1e-15);
        assert_eq!(r.per_group, vec![0.75, 2.0 / 3.0]);
        assert_eq!(r.ties, 1);
    }

    #[test]
    fn ties_across_groups_are_counted() {
        let d = line(&[0.0, 1.0, 2.0]);
        let r = leave_one_out_1nn(&d, &[0, 1, 0]).unwrap();
        // Member 1 is at distance 1 from both 0 and 2, which share a group: no tie across
        // groups; member 0 and 2 have a unique nearest.
        assert_eq!(r.ties, 0);
        let r = leave_one_out_1nn(&d, &[0, 0, 1]).unwrap();
        assert_eq!(r.ties, 1);
        assert_eq!(r.nearest[1], 0);
    }
}
