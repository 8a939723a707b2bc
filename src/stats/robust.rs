//! Robust summaries of a group: the median, the median absolute deviation, and the outlier rule
//! of a study (a member whose distance to its group's mean is far beyond the group's typical
//! one).
//!
//! **Rule** (the Hampel identifier: F. R. Hampel, "The influence curve and its role in robust
//! estimation", JASA 69, 1974): with `r_i` the distances of a group's members to the group's
//! mean, `m = median(r)` and `MAD = median|r_i − m|`, member `i` is an outlier when
//! `r_i > m + k · 1.4826 · MAD` with `k = 3` ([`OUTLIER_MADS`]); `1.4826 MAD` estimates the
//! standard deviation of normal data, so `k = 3` flags about 1 in 700 normal members. A group
//! of fewer than [`OUTLIER_MIN_MEMBERS`] members has no outlier rule: the MAD of 3 values is
//! the distance of one of them to the middle one, and no robust spread can be estimated.

use serde::{Deserialize, Serialize};

/// `k` of the outlier rule (module docs).
pub(crate) const OUTLIER_MADS: f64 = 3.0;

/// The normal consistency factor of the MAD, `1/Φ⁻¹(3/4)`.
pub(crate) const MAD_TO_SD: f64 = 1.482_602_218_505_602;

/// The smallest group that gets an outlier rule (module docs).
pub(crate) const OUTLIER_MIN_MEMBERS: usize = 4;

/// The median of `x` (the mean of the two middle values for an even count); NaN when empty.
pub(crate) fn median(x: &[f64]) -> f64 {
    if x.is_empty() {
        return f64::NAN;
    }
    let mut s = x.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    }
}

/// The median absolute deviation `median|x_i − median(x)|` (unscaled); NaN when empty.
pub(crate) fn mad(x: &[f64]) -> f64 {
    let m = median(x);
    let dev: Vec<f64> = x.iter().map(|v| (v - m).abs()).collect();
    median(&dev)
}

/// A member flagged by [`outliers`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Outlier {
    /// Its index in the input.
    pub index: usize,
    /// Its distance to the group's mean.
    pub distance: f64,
    /// The threshold `m + k · 1.4826 · MAD` it exceeds.
    pub threshold: f64,
    /// The group's median distance `m`.
    pub median: f64,
}

/// The outliers among `distances` (one group's members' distances to their mean) by the rule of
/// the module docs; none for fewer than `OUTLIER_MIN_MEMBERS` members. When the MAD is 0
/// (more than half the members at one distance) every member beyond that distance is flagged
/// only if it is beyond it by more than 1e-12 relative, so exact copies are never outliers.
pub fn outliers(distances: &[f64]) -> Vec<Outlier> {
    if distances.len() < OUTLIER_MIN_MEMBERS {
        return Vec::new();
    }
    let m = median(distances);
    let threshold = m + OUTLIER_MADS * MAD_TO_SD * mad(distances);
    let threshold = threshold.max(m * (1.0 + 1e-12));
    distances
        .iter()
        .enumerate()
        .filter(|(_, &r)| r > threshold)
        .map(|(index, &distance)| Outlier {
            index,
            distance,
            threshold,
            median: m,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_and_mad_of_known_sets() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), 2.5);
        assert!(median(&[]).is_nan());
        // |x − 2| = 1, 1, 0, 2, 5 → median 1.
        assert_eq!(mad(&[1.0, 3.0, 2.0, 4.0, 7.0]), 1.0);
        // The consistency factor: 1/Φ⁻¹(0.75), Φ⁻¹(0.75) = 0.6744897501960817.
        assert!((MAD_TO_SD * 0.674_489_750_196_081_7 - 1.0).abs() < 1e-15);
    }

    #[test]
    fn the_far_member_is_flagged_with_its_threshold() {
        let r = [0.10, 0.11, 0.12, 0.105, 0.115, 0.30];
        let o = outliers(&r);
        assert_eq!(o.len(), 1);
        assert_eq!(o[0].index, 5);
        // m = 0.1125, MAD = 0.0075 (|r − m| = .0125 .0025 .0075 .0075 .0025 .1875).
        let t = 0.1125 + 3.0 * MAD_TO_SD * 0.0075;
        assert!((o[0].threshold - t).abs() < 1e-15, "{}", o[0].threshold);
        assert!(r[..5].iter().all(|&x| x < t));
    }

    #[test]
    fn small_groups_and_copies_have_no_outliers() {
        assert!(outliers(&[0.1, 0.1, 5.0]).is_empty());
        assert!(outliers(&[0.2, 0.2, 0.2, 0.2]).is_empty());
        // MAD 0 with one member beyond the common distance: flagged.
        let o = outliers(&[0.2, 0.2, 0.2, 0.2, 0.5]);
        assert_eq!(o.len(), 1);
    }
}
