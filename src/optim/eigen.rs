//! Closed-form eigen-decomposition of symmetric 2 × 2 matrices, and the inverse of such a matrix
//! made positive definite: the per-vertex Hessian blocks of the sphere optimizers.
//!
//! **Formula.** For `[[a, b], [b, c]]`, `λ = m ± r` with `m = (a + c)/2` and
//! `r = √((a − c)²/4 + b²)`; the eigenvector of `λ1 = m + r` is `(λ1 − c, b)` normalized. The
//! positive-definite modification replaces every eigenvalue by `max(|λ|, floor)` (Nocedal &
//! Wright, "Numerical Optimization", 2nd ed., §3.4, modified Newton with eigenvalue
//! modification), so a saddle or concave block still gives a descent direction on the scale of
//! its true curvature.
//!
//! **Why closed form.** The blocks are 2 × 2 and computed once per vertex per iteration (millions
//! of times per parametrization): the closed form is a handful of operations, branch-free except
//! for the diagonal case, and the same bits on every machine.

/// Eigen-decomposition of the symmetric 2 × 2 matrix [[a, b], [b, c]]: eigenvalues
/// λ1 ≥ λ2 and the unit eigenvector (x, y) of λ1 (that of λ2 is (−y, x)). Closed form: λ = m ± r
/// with m = (a + c)/2, r = √((a − c)²/4 + b²); for |b| ≤ 1e-300 the matrix is diagonal to
/// working precision and the axis of the larger diagonal entry is returned.
pub(crate) fn sym2_eigen(a: f64, b: f64, c: f64) -> (f64, f64, (f64, f64)) {
    let mean = 0.5 * (a + c);
    let rad = (0.25 * (a - c) * (a - c) + b * b).sqrt();
    let (l1, l2) = (mean + rad, mean - rad);
    let v = if b.abs() > 1e-300 {
        let (x, y) = (l1 - c, b);
        let n = (x * x + y * y).sqrt();
        (x / n, y / n)
    } else if a >= c {
        (1.0, 0.0)
    } else {
        (0.0, 1.0)
    };
    (l1, l2, v)
}

/// Inverse `[i00, i01, i11]` of the symmetric 2 × 2 matrix [[a, b], [b, c]] made positive
/// definite: each eigenvalue λ replaced by `max(|λ|, floor)` with
/// `floor = max(rel_floor · max(|λ1|, |λ2|), 1e-300)`, i.e. `H⁻¹ = v1 v1ᵀ / m1 + v2 v2ᵀ / m2`
/// with the eigenvectors of [`sym2_eigen`]. The relative floor (1e-3 in the L-BFGS
/// preconditioners) keeps a block with a (near-)zero curvature direction from asking for a huge
/// move. Entries may be non-finite when the input is; callers test.
#[inline]
pub(crate) fn sym2_abs_inverse(a: f64, b: f64, c: f64, rel_floor: f64) -> [f64; 3] {
    let (l1, l2, (x, y)) = sym2_eigen(a, b, c);
    let top = l1.abs().max(l2.abs());
    let floor = (rel_floor * top).max(1e-300);
    let (m1, m2) = (l1.abs().max(floor), l2.abs().max(floor));
    [
        x * x / m1 + y * y / m2,
        x * y / m1 - x * y / m2,
        y * y / m1 + x * x / m2,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eigenpairs_and_modified_inverse() {
        let (a, b, c) = (2.0, -1.5, -0.5);
        let (l1, l2, (x, y)) = sym2_eigen(a, b, c);
        assert!(l1 >= l2);
        // A v = λ1 v, unit v.
        assert!((a * x + b * y - l1 * x).abs() < 1e-14 && (b * x + c * y - l1 * y).abs() < 1e-14);
        assert!((x * x + y * y - 1.0).abs() < 1e-15);
        assert!((l1 + l2 - (a + c)).abs() < 1e-14 && (l1 * l2 - (a * c - b * b)).abs() < 1e-13);
        // The modified inverse times |A| (eigenvalues |λ|) is the identity.
        let inv = sym2_abs_inverse(a, b, c, 1e-3);
        let (v2x, v2y) = (-y, x);
        let abs = [
            l1.abs() * x * x + l2.abs() * v2x * v2x,
            l1.abs() * x * y + l2.abs() * v2x * v2y,
            l1.abs() * y * y + l2.abs() * v2y * v2y,
        ];
        let p00 = inv[0] * abs[0] + inv[1] * abs[1];
        let p01 = inv[0] * abs[1] + inv[1] * abs[2];
        let p11 = inv[1] * abs[1] + inv[2] * abs[2];
        assert!((p00 - 1.0).abs() < 1e-13 && p01.abs() < 1e-13 && (p11 - 1.0).abs() < 1e-13);
        // Diagonal input: the axis of the larger entry.
        assert_eq!(sym2_eigen(1.0, 0.0, 3.0).2, (0.0, 1.0));
    }
}
