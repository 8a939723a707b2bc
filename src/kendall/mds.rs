//! Classical multidimensional scaling (Torgerson 1952; Gower 1966): points in `dims`
//! dimensions whose Euclidean distances best match a distance matrix, for a picture of who is
//! close to whom in shape space.
//!
//! With `D²` the matrix of squared distances and `J = I − 11ᵀ/k` the centring matrix,
//! `B = −½ J D² J` is the Gram matrix of the best embedding; its top `dims` eigenpairs
//! `(λ_i, v_i)` give the coordinates `x_i = √λ_i v_i` (negative eigenvalues, from distances that
//! no Euclidean configuration reproduces exactly, give 0). Each axis' sign is fixed so that its
//! largest-magnitude coordinate is positive: the same matrix always gives the same picture.

use super::KendallError;
use nalgebra::{DMatrix, SymmetricEigen};
use serde::Serialize;

/// Result of [`classical_mds`].
#[derive(Debug, Clone, Serialize)]
pub(crate) struct Mds {
    /// `k` points of `dims` coordinates, in the matrix's order.
    pub points: Vec<Vec<f64>>,
    /// The eigenvalues of `B` kept, descending.
    pub eigenvalues: Vec<f64>,
    /// Share of Σ max(λ, 0) over all eigenvalues carried by the kept ones (1 for a matrix
    /// embeddable in `dims` dimensions).
    pub explained: f64,
}

/// Classical MDS of the symmetric `k × k` distance matrix `d` into `dims` dimensions. Errors:
/// [`KendallError::NoShapes`] for an empty matrix, [`KendallError::SizeMismatch`] for a row of
/// another length, [`KendallError::NonFinite`] for a non-finite entry.
pub(crate) fn classical_mds(d: &[Vec<f64>], dims: usize) -> Result<Mds, KendallError> {
    let k = d.len();
    if k == 0 {
        return Err(KendallError::NoShapes);
    }
    for (i, row) in d.iter().enumerate() {
        if row.len() != k {
            return Err(KendallError::SizeMismatch {
                shape: i,
                expected: k,
                got: row.len(),
            });
        }
        if let Some((j, &v)) = row.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(KendallError::NonFinite {
                shape: i,
                point: j,
                coord: 0,
                value: v,
            });
        }
    }
    let sq = DMatrix::from_fn(k, k, |i, j| {
        let v = 0.5 * (d[i][j] + d[j][i]);
        v * v
    });
    let row_mean: Vec<f64> = (0..k).map(|i| sq.row(i).sum() / k as f64).collect();
    let all_mean = row_mean.iter().sum::<f64>() / k as f64;
    let b = DMatrix::from_fn(k, k, |i, j| {
        -0.5 * (sq[(i, j)] - row_mean[i] - row_mean[j] + all_mean)
    });
    let eig = SymmetricEigen::new(b);
    let mut order: Vec<usize> = (0..k).collect();
    order.sort_by(|&a, &c| {
        eig.eigenvalues[c]
            .total_cmp(&eig.eigenvalues[a])
            .then(a.cmp(&c))
    });
    let dims = dims.min(k);
    let total: f64 = eig.eigenvalues.iter().map(|l| l.max(0.0)).sum();
    let mut points = vec![vec![0.0; dims]; k];
    let mut kept = Vec::with_capacity(dims);
    for (axis, &e) in order.iter().take(dims).enumerate() {
        let lambda = eig.eigenvalues[e];
        kept.push(lambda);
        let v = eig.eigenvectors.column(e);
        let big = (0..k)
            .max_by(|&a, &c| v[a].abs().total_cmp(&v[c].abs()).then(c.cmp(&a)))
            .unwrap_or(0);
        let sign = if v[big] < 0.0 { -1.0 } else { 1.0 };
        let s = lambda.max(0.0).sqrt() * sign;
        for (i, p) in points.iter_mut().enumerate() {
            p[axis] = s * v[i];
        }
    }
    let explained = if total > 0.0 {
        kept.iter().map(|l| l.max(0.0)).sum::<f64>() / total
    } else {
        1.0
    };
    Ok(Mds {
        points,
        eigenvalues: kept,
        explained,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_a_planar_configuration_up_to_isometry() {
        let pts: [[f64; 2]; 5] = [[0.0, 0.0], [3.0, 0.0], [0.0, 4.0], [3.0, 4.0], [1.0, 2.5]];
        let d: Vec<Vec<f64>> = pts
            .iter()
            .map(|a| {
                pts.iter()
                    .map(|b| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt())
                    .collect()
            })
            .collect();
        let m = classical_mds(&d, 2).unwrap();
        assert!((m.explained - 1.0).abs() < 1e-12);
        for (i, (pi, di)) in m.points.iter().zip(&d).enumerate() {
            for (j, (pj, &dij)) in m.points.iter().zip(di).enumerate() {
                let e = ((pi[0] - pj[0]).powi(2) + (pi[1] - pj[1]).powi(2)).sqrt();
                assert!((e - dij).abs() < 1e-12, "{i} {j}: {e} vs {dij}");
            }
        }
        // Deterministic signs: the same matrix, the same picture.
        assert_eq!(classical_mds(&d, 2).unwrap().points, m.points);
    }

    #[test]
    fn errors_name_the_row() {
        assert!(matches!(classical_mds(&[], 2), Err(KendallError::NoShapes)));
        let bad = vec![vec![0.0, 1.0], vec![1.0]];
        assert!(matches!(
            classical_mds(&bad, 2),
            Err(KendallError::SizeMismatch { shape: 1, .. })
        ));
    }
}
