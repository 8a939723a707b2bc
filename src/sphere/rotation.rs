//! Rotations of the sphere: from unit quaternions, the exponential map of so(3) (Rodrigues),
//! the rotation angle (atan2 form), and 3 × 3 matrix helpers (row-major `[[f64; 3]; 3]`).

/// A 3 × 3 matrix, row-major.
pub type Mat3 = [[f64; 3]; 3];

/// The identity matrix.
pub const IDENTITY: Mat3 = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

/// `a · b`.
pub fn mat_mul(a: &Mat3, b: &Mat3) -> Mat3 {
    let mut c = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            c[i][j] = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    c
}

/// `aᵀ`.
pub fn transpose(a: &Mat3) -> Mat3 {
    let mut t = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            t[i][j] = a[j][i];
        }
    }
    t
}

/// `a · v`.
#[inline]
pub fn mat_vec(a: &Mat3, v: [f64; 3]) -> [f64; 3] {
    [
        a[0][0] * v[0] + a[0][1] * v[1] + a[0][2] * v[2],
        a[1][0] * v[0] + a[1][1] * v[1] + a[1][2] * v[2],
        a[2][0] * v[0] + a[2][1] * v[1] + a[2][2] * v[2],
    ]
}

/// `aᵀ · v`.
#[inline]
pub fn mat_t_vec(a: &Mat3, v: [f64; 3]) -> [f64; 3] {
    [
        a[0][0] * v[0] + a[1][0] * v[1] + a[2][0] * v[2],
        a[0][1] * v[0] + a[1][1] * v[1] + a[2][1] * v[2],
        a[0][2] * v[0] + a[1][2] * v[1] + a[2][2] * v[2],
    ]
}

/// `exp(\[ω\]×)`: the rotation by angle |ω| about ω/|ω| (Rodrigues' formula
/// `I + sin θ K + (1 − cos θ) K²` with K the unit axis' cross-product matrix). For |ω| below
/// 1e-8 the series `I + \[ω\]× + \[ω\]×²/2` is used (its error, |ω|³/6 < 1e-24, is below rounding).
pub fn exp_so3(w: [f64; 3]) -> Mat3 {
    let t2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2];
    let t = t2.sqrt();
    let (a, b) = if t < 1e-8 {
        (1.0 - t2 / 6.0, 0.5 - t2 / 24.0)
    } else {
        (t.sin() / t, (1.0 - t.cos()) / t2)
    };
    let k = [[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]];
    let k2 = mat_mul(&k, &k);
    let mut r = IDENTITY;
    for i in 0..3 {
        for j in 0..3 {
            r[i][j] += a * k[i][j] + b * k2[i][j];
        }
    }
    r
}

/// Rotation angle of a rotation matrix, in [0, π]: `atan2(|v|, tr R − 1)` with
/// `v = (R₃₂ − R₂₃, R₁₃ − R₃₁, R₂₁ − R₁₂)` (|v| = 2 sin θ, tr R − 1 = 2 cos θ), accurate for
/// small angles where `acos((tr R − 1)/2)` loses half the digits.
pub(crate) fn rotation_angle(r: &Mat3) -> f64 {
    let v = [r[2][1] - r[1][2], r[0][2] - r[2][0], r[1][0] - r[0][1]];
    let s = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    s.atan2(r[0][0] + r[1][1] + r[2][2] - 1.0)
}

/// Angle of the relative rotation `aᵀ b`, radians (the geodesic distance on SO(3)).
pub fn rotation_distance(a: &Mat3, b: &Mat3) -> f64 {
    rotation_angle(&mat_mul(&transpose(a), b))
}

/// The rotation matrix (rows) of the quaternion `q = [w, x, y, z]`, normalized first (a zero
/// quaternion gives the identity). With `q` drawn from a 4-D standard normal, the rotation is
/// uniformly distributed on SO(3) (Shoemake 1992).
pub fn quaternion_to_matrix(q: [f64; 4]) -> [[f64; 3]; 3] {
    let n = q.iter().map(|c| c * c).sum::<f64>().sqrt();
    if n == 0.0 || !n.is_finite() {
        return [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    }
    let [w, x, y, z] = q.map(|c| c / n);
    [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - w * z),
            2.0 * (x * z + w * y),
        ],
        [
            2.0 * (x * y + w * z),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - w * x),
        ],
        [
            2.0 * (x * z - w * y),
            2.0 * (y * z + w * x),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn is_a_rotation() {
        let r = quaternion_to_matrix([0.3, -1.2, 0.4, 2.0]);
        for i in 0..3 {
            for j in 0..3 {
                let d: f64 = (0..3).map(|k| r[i][k] * r[j][k]).sum();
                assert!((d - if i == j { 1.0 } else { 0.0 }).abs() < 1e-15);
            }
        }
        let det = r[0][0] * (r[1][1] * r[2][2] - r[1][2] * r[2][1])
            - r[0][1] * (r[1][0] * r[2][2] - r[1][2] * r[2][0])
            + r[0][2] * (r[1][0] * r[2][1] - r[1][1] * r[2][0]);
        assert!((det - 1.0).abs() < 1e-14);
        assert_eq!(quaternion_to_matrix([0.0; 4])[0], [1.0, 0.0, 0.0]);
    }

    #[test]
    fn exp_map_and_angle_agree() {
        for (w, expect) in [
            ([0.0, 0.0, 0.3], 0.3),
            ([1e-10, -2e-10, 0.0], 5f64.sqrt() * 1e-10),
            ([1.0, 2.0, -0.5], (5.25f64).sqrt()),
            ([0.0, 3.0, 0.0], 3.0),
        ] {
            let r = exp_so3(w);
            let angle = rotation_angle(&r);
            assert!(
                (angle - expect).abs() < 1e-14 * (1.0 + expect),
                "{w:?}: {angle}"
            );
            let rt = mat_mul(&transpose(&r), &r);
            for i in 0..3 {
                for j in 0..3 {
                    assert!((rt[i][j] - IDENTITY[i][j]).abs() < 1e-15);
                }
            }
            // The axis is fixed.
            let v = mat_vec(&r, w);
            assert!((0..3).all(|k| (v[k] - w[k]).abs() < 1e-14));
        }
        // z-rotation by 90° maps x to y.
        let r = exp_so3([0.0, 0.0, std::f64::consts::FRAC_PI_2]);
        let y = mat_vec(&r, [1.0, 0.0, 0.0]);
        assert!((y[1] - 1.0).abs() < 1e-15 && y[0].abs() < 1e-15);
        assert_eq!(
            mat_t_vec(&r, y).map(|c| (c * 1e12).round()),
            [1e12, 0.0, 0.0]
        );
    }
}
