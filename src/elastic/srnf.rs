//! Square-root normal fields (SRNF) and their distance.
//!
//! **Formula** (Jermyn, Kurtek, Klassen & Srivastava, "Elastic shape matching of parameterized
//! surfaces using square root normal fields", ECCV 2012): per face `n_f = ½ (q_j − q_i) × (q_k −
//! q_i)` (the area-weighted normal, `|n_f|` = the face's area) and `q_f = n_f / √|n_f|` (`0` for
//! a face of no area), so `Σ_f |q_f|²` is the surface's area. Two shapes on the same faces, each
//! scaled to unit area, are `d = min_R ‖q_A − R q_B‖` apart, `R ∈ SO(3)` (or `O(3)`: the field
//! of a mirrored surface whose faces are turned outward again is `R q`); the minimizer is the
//! orthogonal Procrustes fit of `M = Σ_f q_{A,f} q_{B,f}ᵀ`, and `d = 2 sin(ρ/2)`,
//! `ρ = atan2(√(1 − c²), c)`, `c = tr(Rᵀ M)`.
//!
//! On the same faces, a mirror image `M q` (`det M = −1`) has inward normals and the field
//! `det(M) M q = (−M) q`, a rotation of `q`: the SRNF distance does not tell a shape from its
//! mirror image on the same triangulation, in either group.
//!
//! **Why faces.** `n_f` is the integral of the normal over the face, and
//! `√|n_A| √|n_B|` is the same for any weights of the parameter domain, so the face sum is the
//! faithful discretization of `∫ q_A · q_B`; the fields are `#F by 3` arrays (twice the rows of
//! the vertex clouds on a closed triangulation).
//!
//! **Cost.** The pairwise matrix goes through Kendall's cache-blocked kernel
//! ([`crate::kendall::unit_norm_distance_matrix`]: the same 3 × 3 cross-covariances, over the
//! `#F ≈ 2 #V` faces instead of the vertices, the fields scaled to unit norm but not centred),
//! with its determinism for any thread count.

use super::ElasticError;
use crate::kendall::{unit_norm_distance_matrix, Kind};
use crate::mesh::geometry::{cross, sub};
use crate::procrustes::{orthogonal_fit, Group};
use rayon::prelude::*;

type V3 = [f64; 3];

/// The square-root normal field of the shape `q` (`#V by 3`) on `faces` (`#F by 3`): one vector
/// per face, `#F by 3`.
pub fn srnf_field(q: &[V3], faces: &[[u32; 3]]) -> Vec<V3> {
    faces
        .iter()
        .map(|f| {
            let [i, j, k] = f.map(|v| v as usize);
            let n = cross(sub(q[j], q[i]), sub(q[k], q[i])).map(|t| 0.5 * t);
            let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            if len > 0.0 {
                let s = 1.0 / len.sqrt();
                n.map(|t| t * s)
            } else {
                [0.0; 3]
            }
        })
        .collect()
}

/// The SRNF distance of two shapes and the rotation that attains it.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SrnfDistance {
    /// `min_R ‖q_A − R q_B‖` of the unit-area fields, in `[0, 2]`.
    pub distance: f64,
    /// The optimal `R` (applied to B's field, equivalently to B's positions).
    pub rotation: [[f64; 3]; 3],
    /// The group `R` was taken in.
    pub group: Group,
}

/// The SRNF distance of the shapes `a` and `b` (`#V by 3` each, on the same `faces`), each
/// scaled to unit area first; `group` SO(3) (the default) or O(3). Errors name the shape
/// (0 or 1) with no area or non-finite coordinates.
pub fn srnf_distance(
    a: &[V3],
    b: &[V3],
    faces: &[[u32; 3]],
    group: Group,
) -> Result<SrnfDistance, ElasticError> {
    super::check_shapes(&[a, b], faces)?;
    let (qa, qb) = (srnf_field(a, faces), srnf_field(b, faces));
    let na: f64 = qa
        .iter()
        .map(|x| x[0] * x[0] + x[1] * x[1] + x[2] * x[2])
        .sum();
    let nb: f64 = qb
        .iter()
        .map(|x| x[0] * x[0] + x[1] * x[1] + x[2] * x[2])
        .sum();
    let mut m = [[0.0; 3]; 3];
    for (x, y) in qa.iter().zip(&qb) {
        for r in 0..3 {
            for c in 0..3 {
                m[r][c] += x[r] * y[c];
            }
        }
    }
    let inv = 1.0 / (na * nb).sqrt();
    let m = m.map(|row| row.map(|v| v * inv));
    let fit = orthogonal_fit(&m, group)?;
    // The residual itself, not √(2 − 2c), so that close pairs keep their digits.
    let (sa, sb) = (1.0 / na.sqrt(), 1.0 / nb.sqrt());
    let r = fit.rotation;
    let res: f64 = qa
        .iter()
        .zip(&qb)
        .map(|(x, y)| {
            let mut d2 = 0.0;
            for i in 0..3 {
                let ry = r[i][0] * y[0] + r[i][1] * y[1] + r[i][2] * y[2];
                let d = sa * x[i] - sb * ry;
                d2 += d * d;
            }
            d2
        })
        .sum();
    Ok(SrnfDistance {
        distance: res.sqrt(),
        rotation: r,
        group,
    })
}

/// The symmetric `k × k` matrix of SRNF distances between `shapes` (each `#V by 3` on the same
/// `faces`): every field scaled to unit norm (unit area), the pairs by Kendall's blocked
/// kernel; the diagonal is exactly 0 and the matrix bitwise the same for any thread count.
/// Equal to [`srnf_distance`] to ~1e-12 (the kernel sums in a different order).
pub fn srnf_distance_matrix<S: AsRef<[V3]> + Sync>(
    shapes: &[S],
    faces: &[[u32; 3]],
    group: Group,
) -> Result<Vec<Vec<f64>>, ElasticError> {
    super::check_shapes(shapes, faces)?;
    let fields: Vec<Vec<V3>> = shapes
        .par_iter()
        .map(|s| srnf_field(s.as_ref(), faces))
        .collect();
    Ok(unit_norm_distance_matrix(&fields, group, Kind::Partial)?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sphere::icosphere;

    fn rot(t: f64) -> [[f64; 3]; 3] {
        let (c, s) = (t.cos(), t.sin());
        [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
    }
    fn apply(r: &[[f64; 3]; 3], p: &[V3]) -> Vec<V3> {
        p.iter()
            .map(|x| [0, 1, 2].map(|i| r[i][0] * x[0] + r[i][1] * x[1] + r[i][2] * x[2]))
            .collect()
    }

    /// The field's squared norm is the area; rotations, scalings and translations are at
    /// distance 0; the matrix agrees with the pair function; a mirror image is at distance 0
    /// in O(3) only.
    #[test]
    fn invariances_and_matrix() {
        let s = icosphere(2).unwrap();
        let f = s.faces().to_vec();
        let a: Vec<V3> = s
            .positions()
            .iter()
            .map(|p| {
                [
                    2.0 * p[0],
                    p[1] * (1.0 + 0.3 * p[0]),
                    0.7 * p[2] + 0.2 * p[0] * p[1],
                ]
            })
            .collect();
        let q = srnf_field(&a, &f);
        let n2: f64 = q
            .iter()
            .map(|x| x[0] * x[0] + x[1] * x[1] + x[2] * x[2])
            .sum();
        let area: f64 = f
            .iter()
            .map(|t| {
                let [i, j, k] = t.map(|v| v as usize);
                let (u, v) = (sub(a[j], a[i]), sub(a[k], a[i]));
                let c = [
                    u[1] * v[2] - u[2] * v[1],
                    u[2] * v[0] - u[0] * v[2],
                    u[0] * v[1] - u[1] * v[0],
                ];
                0.5 * (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt()
            })
            .sum();
        assert!((n2 - area).abs() < 1e-13 * area);
        let b: Vec<V3> = apply(&rot(0.7), &a)
            .into_iter()
            .map(|x| [3.0 * x[0] + 1.0, 3.0 * x[1], 3.0 * x[2] - 2.0])
            .collect();
        let d = srnf_distance(&a, &b, &f, Group::SO3).unwrap();
        assert!(d.distance < 1e-7, "{}", d.distance);
        let mirror: Vec<V3> = a.iter().map(|x| [x[0], x[1], -x[2]]).collect();
        // Faces turned outward again for the mirror image.
        let fm: Vec<[u32; 3]> = f.iter().map(|t| [t[0], t[2], t[1]]).collect();
        let c = srnf_field(&a, &f);
        let cm = srnf_field(&mirror, &fm);
        let mut m = [[0.0; 3]; 3];
        for (x, y) in c.iter().zip(&cm) {
            for r in 0..3 {
                for s in 0..3 {
                    m[r][s] += x[r] * y[s];
                }
            }
        }
        let o3 = orthogonal_fit(&m.map(|r| r.map(|v| v / n2)), Group::O3).unwrap();
        assert!((o3.trace - 1.0).abs() < 1e-12);
        let so3 = orthogonal_fit(&m.map(|r| r.map(|v| v / n2)), Group::SO3).unwrap();
        assert!(so3.trace < 0.999);
        // On the same faces the mirror image's normals point inward and its field is
        // `−M q = R q` with `R = −M ∈ SO(3)`: at distance 0 (see the module documentation).
        let other: Vec<V3> = a
            .iter()
            .map(|x| [x[0], x[1] + 0.4 * x[0] * x[0], x[2]])
            .collect();
        let shapes = vec![a.clone(), b.clone(), mirror.clone(), other];
        let mat = srnf_distance_matrix(&shapes, &f, Group::SO3).unwrap();
        assert!(mat[0][2] < 1e-7, "{}", mat[0][2]);
        for i in 0..4 {
            assert_eq!(mat[i][i], 0.0);
            for j in 0..4 {
                let p = srnf_distance(&shapes[i], &shapes[j], &f, Group::SO3)
                    .unwrap()
                    .distance;
                assert!(
                    (mat[i][j] - p).abs() < 1e-9,
                    "{i} {j}: {} vs {p}",
                    mat[i][j]
                );
                assert_eq!(mat[i][j].to_bits(), mat[j][i].to_bits());
            }
        }
        assert!(mat[0][3] > 0.05, "{}", mat[0][3]);
    }
}
