//! Tests of the group statistics through their entry points: PERMANOVA's pseudo-F against a
//! hand computation, a planted group effect (the smallest p-value the permutations can give)
//! and its null (groups with equal means: no permutation separates less), and leave-one-out
//! 1-nearest-neighbour classification on a known answer. Tiny matrices: milliseconds.

use sphereshape::stats::{leave_one_out_1nn, permanova, PermanovaOptions, StatsError};

/// The matrix of distances |x_i − x_j| between points of the real line.
fn line(x: &[f64]) -> Vec<Vec<f64>> {
    x.iter()
        .map(|a| x.iter().map(|b| (a - b).abs()).collect())
        .collect()
}

/// The Euclidean distance matrix of points of the plane.
fn plane(p: &[[f64; 2]]) -> Vec<Vec<f64>> {
    p.iter()
        .map(|a| {
            p.iter()
                .map(|b| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt())
                .collect()
        })
        .collect()
}

/// splitmix64 (Steele, Lea & Flood, OOPSLA 2014) as uniform numbers in [0, 1): seeded data.
fn uniform(seed: u64, n: usize) -> Vec<f64> {
    let mut s = seed;
    (0..n)
        .map(|_| {
            s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = s;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
        })
        .collect()
}

#[test]
fn permanova_pseudo_f_is_the_hand_computation() {
    // Points 0, 1 (group 0) and 5, 6 (group 1) on a line. Anderson (2001): SS_T = (1/N) Σ_{i<j}
    // d², SS_W = Σ_g (1/n_g) Σ_{i<j in g} d², F = (SS_A/(a − 1)) / (SS_W/(N − a)).
    // Σ d² = 1 + 25 + 36 + 16 + 25 + 1 = 104, so SS_T = 26; SS_W = 1/2 + 1/2 = 1; SS_A = 25;
    // F = 25 / (1/2) = 50 and R² = 25/26.
    let d = line(&[0.0, 1.0, 5.0, 6.0]);
    let o = PermanovaOptions {
        permutations: 999,
        seed: 3,
    };
    let r = permanova(&d, &[0, 0, 1, 1], &o).unwrap();
    assert_eq!(
        (r.members, r.groups, r.permutations, r.seed),
        (4, 2, 999, 3)
    );
    assert!((r.ss_total - 26.0).abs() < 1e-13, "{}", r.ss_total);
    assert!((r.ss_within - 1.0).abs() < 1e-13, "{}", r.ss_within);
    assert!((r.ss_between - 25.0).abs() < 1e-13, "{}", r.ss_between);
    assert!((r.pseudo_f - 50.0).abs() < 1e-11, "{}", r.pseudo_f);
    assert!((r.r_squared - 25.0 / 26.0).abs() < 1e-14);
    // Of the 4!/(2!2!) = 6 labellings, two give the observed split (F = 50, the largest): a
    // label permutation reaches F with probability 1/3, so p is near 1/3 (within 3 standard
    // errors √(1/3 · 2/3 / 999) = 0.015), and exactly (1 + #{F_π ≥ F})/(1 + P).
    assert!((r.p_value - 1.0 / 3.0).abs() < 0.045, "p = {}", r.p_value);
    let k = (r.p_value * 1000.0).round();
    assert!((r.p_value - k / 1000.0).abs() < 1e-15);
    assert!((r.p_standard_error - (r.p_value * (1.0 - r.p_value) / 999.0).sqrt()).abs() < 1e-15);
    // Seeded: the same numbers again; the labels' names do not matter, only the partition.
    assert_eq!(permanova(&d, &[0, 0, 1, 1], &o).unwrap(), r);
    assert_eq!(
        permanova(&d, &[1, 1, 0, 0], &o).unwrap().pseudo_f,
        r.pseudo_f
    );
}

#[test]
fn permanova_finds_a_planted_effect() {
    // Two groups of 10 points in the unit square, the second shifted by 3: every within-group
    // distance is below √2 and every between-group distance above 3 − √2, so the observed split
    // has the largest F of all labellings, reached by a random permutation only when it
    // reproduces the split (2 of C(20, 10) = 184,756 labellings). With these seeds none of the
    // 999 does, so p is its smallest value 1/(1 + P).
    let (x, y) = (uniform(1, 20), uniform(2, 20));
    let p: Vec<[f64; 2]> = (0..20)
        .map(|i| [x[i] + if i < 10 { 0.0 } else { 3.0 }, y[i]])
        .collect();
    let labels: Vec<usize> = (0..20).map(|i| usize::from(i >= 10)).collect();
    let o = PermanovaOptions {
        permutations: 999,
        seed: 0,
    };
    let r = permanova(&plane(&p), &labels, &o).unwrap();
    assert_eq!(r.p_value, 1.0 / 1000.0);
    // The shift dominates: SS_A = Σ_g n_g |x̄_g − x̄|² ≈ 20 (3/2)² = 45 against an expected
    // SS_W = 2 groups · 9 · 2 coordinates · 1/12 = 3 (uniform coordinates), so F ≈ 45 · 18 / 3
    // = 270 on average (472 for these draws).
    assert!(r.pseudo_f > 200.0, "F = {}", r.pseudo_f);
    assert!(r.r_squared > 0.9, "R² = {}", r.r_squared);
}

#[test]
fn permanova_null_is_not_significant() {
    // The null made exact: 12 points 0, 1, ..., 11 on a line, group 0 = {0, 3, 4, 7, 8, 11}
    // and group 1 = {1, 2, 5, 6, 9, 10}, both of mean 5.5, so SS_A = 0 (for points of a line,
    // SS_A = Σ_g n_g (x̄_g − x̄)²) and F = 0 up to rounding: every permutation's F is at least
    // as large (F_π ≥ 0 = F, a tie counting as ≥), so p is 1.
    let d = line(&(0..12).map(f64::from).collect::<Vec<_>>());
    let labels = [0, 1, 1, 0, 0, 1, 1, 0, 0, 1, 1, 0];
    let o = PermanovaOptions {
        permutations: 999,
        seed: 7,
    };
    let r = permanova(&d, &labels, &o).unwrap();
    assert!(r.pseudo_f.abs() < 1e-12, "F = {}", r.pseudo_f);
    assert!(r.ss_between.abs() < 1e-11, "SS_A = {}", r.ss_between);
    assert_eq!(r.p_value, 1.0);
    // A seeded null with no structure: 20 uniform points of the square, labels alternating.
    let (x, y) = (uniform(11, 20), uniform(12, 20));
    let p: Vec<[f64; 2]> = (0..20).map(|i| [x[i], y[i]]).collect();
    let labels: Vec<usize> = (0..20).map(|i| i % 2).collect();
    let r = permanova(&plane(&p), &labels, &o).unwrap();
    assert!(r.p_value > 0.05, "p = {} (F = {})", r.p_value, r.pseudo_f);
    assert!(r.pseudo_f < 1.5, "F = {}", r.pseudo_f);
}

#[test]
fn permanova_rejects_bad_input() {
    let d = line(&[0.0, 1.0, 5.0, 6.0]);
    let o = PermanovaOptions::default();
    assert!(matches!(
        permanova(&d, &[0, 0, 1], &o),
        Err(StatsError::LabelCount { .. })
    ));
    let mut asym = d.clone();
    asym[0][1] = 2.0;
    assert!(matches!(
        permanova(&asym, &[0, 0, 1, 1], &o),
        Err(StatsError::NotADistance { .. })
    ));
}

#[test]
fn nearest_neighbour_on_a_known_answer() {
    // Points on a line: group 0 at 0, 1, 2 and group 1 at 10, 11, and a member of group 1 at
    // 2.4, nearest to 2 (group 0): it is the one misclassified. Nearest others by hand:
    // 0 → 1, 1 → 0 (distances 1 and 1 to 0 and 2: the tie goes to the lower index, both of
    // group 0, so it is not counted), 2 → 2.4 (index 5), 10 → 11, 11 → 10, 2.4 → 2.
    let d = line(&[0.0, 1.0, 2.0, 10.0, 11.0, 2.4]);
    let labels = [0, 0, 0, 1, 1, 1];
    let r = leave_one_out_1nn(&d, &labels).unwrap();
    assert_eq!(r.nearest, vec![1, 0, 5, 4, 3, 2]);
    // Member 2 (group 0) takes its nearest's group 1, and member 5 (group 1) takes group 0.
    assert_eq!(r.misclassified, vec![2, 5]);
    assert_eq!(r.accuracy, 4.0 / 6.0);
    assert_eq!(r.per_group, vec![2.0 / 3.0, 2.0 / 3.0]);
    assert_eq!(r.ties, 0);
    // A tie across groups: 0, 1, 2 and 13 in group 0, 10, 11, 12 in group 1. Member 5 (at 12)
    // is 1 from 11 (group 1) and from 13 (group 0): it goes to 11, the lower index, and the
    // tie is counted; member 4 (at 11) is 1 from 10 and 12, both of its group: no tie. Member
    // 6 (at 13) is nearest to 12, of group 1: misclassified.
    let d = line(&[0.0, 1.0, 2.0, 10.0, 11.0, 12.0, 13.0]);
    let labels = [0, 0, 0, 1, 1, 1, 0];
    let r = leave_one_out_1nn(&d, &labels).unwrap();
    assert_eq!(r.nearest, vec![1, 0, 1, 4, 3, 4, 5]);
    assert_eq!(r.ties, 1);
    assert_eq!(r.misclassified, vec![6]);
    assert_eq!(r.accuracy, 6.0 / 7.0);
}
