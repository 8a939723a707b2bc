//! Coarse search over rotations of the sphere: R(η, θ) for axes η at the vertices of an
//! icosphere and angles θ uniform in [0, 2π), each rotation evaluated once.

use super::objective::h_from_cov;
use super::AlignError;
use crate::procrustes::Group;
use crate::sphere::icosphere::icosphere;
use crate::sphere::rotation::{exp_so3, mat_t_vec, Mat3, IDENTITY};
use rayon::prelude::*;

/// One rotation of the coarse set.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct CoarseRotation {
    /// Unit axis η (`[0, 0, 0]` for the identity).
    pub axis: [f64; 3],
    /// Angle θ, degrees, in [0, 360).
    pub angle_deg: f64,
    /// The rotation matrix (rows).
    pub rotation: Mat3,
}

/// The coarse rotation set: the identity once, then for each axis η among the vertices of the
/// level-`axes_level` icosphere *one per antipodal pair* (the rotation (η, θ) equals
/// (−η, 2π − θ), so keeping both halves of the pairs would evaluate every rotation twice) the
/// angles θ_j = 2πj / `angles`, j = 1 … angles − 1 (θ = 0 is the identity for every axis).
/// Size: 1 + (5·4^S + 1)(R − 1).
pub(crate) fn coarse_rotations(
    axes_level: u32,
    angles: usize,
) -> Result<Vec<CoarseRotation>, AlignError> {
    if angles < 2 {
        return Err(crate::options::OptionError::new(
            "angles",
            angles,
            "at least 2 angles are needed",
        )
        .into());
    }
    let k = icosphere(axes_level)?;
    let mut out = vec![CoarseRotation {
        axis: [0.0; 3],
        angle_deg: 0.0,
        rotation: IDENTITY,
    }];
    for &e in k.positions() {
        // One representative per pair {η, −η}: the first nonzero coordinate positive. Icosphere
        // vertices come in exact antipodal pairs (the construction is centrally symmetric).
        let first = if e[0] != 0.0 {
            e[0]
        } else if e[1] != 0.0 {
            e[1]
        } else {
            e[2]
        };
        if first < 0.0 {
            continue;
        }
        for j in 1..angles {
            let theta = 2.0 * std::f64::consts::PI * j as f64 / angles as f64;
            out.push(CoarseRotation {
                axis: e,
                angle_deg: theta.to_degrees(),
                rotation: exp_so3([e[0] * theta, e[1] * theta, e[2] * theta]),
            });
        }
    }
    Ok(out)
}

/// H(R) of every coarse rotation with B's normal field given by `lookup` (the tabulated grid),
/// in parallel over rotations. `a` = N_A on K, `k` = K's vertices.
pub(crate) fn coarse_scores<F>(
    rotations: &[CoarseRotation],
    a: &[[f64; 3]],
    k: &[[f64; 3]],
    group: Group,
    lookup: F,
) -> Result<Vec<f64>, AlignError>
where
    F: Fn([f64; 3]) -> [f64; 3] + Sync,
{
    rotations
        .par_iter()
        .map(|r| {
            let mut m = [[0.0; 3]; 3];
            let mut nb2 = 0.0;
            for (av, kv) in a.iter().zip(k) {
                let n = lookup(mat_t_vec(&r.rotation, *kv));
                nb2 += n[0] * n[0] + n[1] * n[1] + n[2] * n[2];
                for i in 0..3 {
                    for j in 0..3 {
                        m[i][j] += av[i] * n[j];
                    }
                }
            }
            let na2: f64 = a
                .iter()
                .map(|v| v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
                .sum();
            Ok(h_from_cov(&m, na2, nb2, group)?.0)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sphere::rotation::rotation_distance;

    #[test]
    fn no_rotation_is_evaluated_twice() {
        let rs = coarse_rotations(1, 12).unwrap();
        // 42 axes → 21 pairs, 11 non-zero angles each, plus the identity.
        assert_eq!(rs.len(), 1 + 21 * 11);
        for i in 0..rs.len() {
            for j in 0..i {
                let d = rotation_distance(&rs[i].rotation, &rs[j].rotation);
                assert!(d > 1e-6, "rotations {i} and {j} coincide");
            }
        }
    }
}
