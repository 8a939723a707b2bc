//! Moments of a surface's area distribution, integrated exactly over each triangle: the
//! centroid and covariance, and the third and fifth moments along an axis. They give the
//! principal axes of a shape independently of how it is triangulated or where its file puts it
//! (the upright view, `crate::view::principal_orientation`; the canonical pose,
//! [`super::pose`]).

use super::geometry::{cross, dot, norm, sub};
use super::Mesh;
use nalgebra::Matrix3;

/// Centroid and covariance of one mesh's surface.
pub(crate) struct Moments {
    /// Area-weighted centroid c.
    pub(crate) centroid: [f64; 3],
    /// Covariance Σ = ∫ (x − c)(x − c)ᵀ dA / A.
    pub(crate) cov: Matrix3<f64>,
}

/// Exact area-weighted centroid and covariance of the surface: over a triangle of area A with
/// corners a, b, c, ∫ x dA = A (a + b + c) / 3 and ∫ x xᵀ dA = A/12 (Σᵢ vᵢvᵢᵀ + (Σᵢ vᵢ)(Σᵢ vᵢ)ᵀ).
pub(crate) fn moments(mesh: &Mesh) -> Option<Moments> {
    let p = mesh.positions();
    // Shift by the first vertex so that large coordinates do not cancel.
    let o = *p.first()?;
    let mut area = 0.0;
    let mut first = [0.0; 3];
    let mut second = Matrix3::<f64>::zeros();
    for f in mesh.faces() {
        let v = f.map(|i| sub(p[i as usize], o));
        let a = 0.5 * norm(cross(sub(v[1], v[0]), sub(v[2], v[0])));
        // Degenerate (or NaN) triangles carry no area.
        if a.is_nan() || a <= 0.0 {
            continue;
        }
        let s = [0, 1, 2].map(|k| v[0][k] + v[1][k] + v[2][k]);
        area += a;
        for k in 0..3 {
            first[k] += a * s[k] / 3.0;
        }
        for i in 0..3 {
            for j in 0..3 {
                let vv: f64 = v.iter().map(|w| w[i] * w[j]).sum();
                second[(i, j)] += a / 12.0 * (vv + s[i] * s[j]);
            }
        }
    }
    if area.is_nan() || area <= 0.0 {
        return None;
    }
    let m = first.map(|x| x / area);
    let mut cov = second / area;
    for i in 0..3 {
        for j in 0..3 {
            cov[(i, j)] -= m[i] * m[j];
        }
    }
    Some(Moments {
        centroid: [0, 1, 2].map(|k| m[k] + o[k]),
        cov,
    })
}

/// ∫ tᵏ dA / A over the surface for t = (x − c)·axis, k = 3 and 5, exact per triangle:
/// ∫_T t³ dA = A/10 h₃(t_a, t_b, t_c) and ∫_T t⁵ dA = A/21 h₅ (hₖ the complete homogeneous
/// symmetric polynomial of the corner values; ∫_T tᵏ = 2A k! 2! / (k + 2)! hₖ).
pub(crate) fn odd_moments(mesh: &Mesh, c: [f64; 3], axis: [f64; 3]) -> (f64, f64) {
    let p = mesh.positions();
    let (mut area, mut m3, mut m5) = (0.0, 0.0, 0.0);
    for f in mesh.faces() {
        let v = f.map(|i| p[i as usize]);
        let a = 0.5 * norm(cross(sub(v[1], v[0]), sub(v[2], v[0])));
        // Degenerate (or NaN) triangles carry no area.
        if a.is_nan() || a <= 0.0 {
            continue;
        }
        let t = v.map(|w| dot(sub(w, c), axis));
        let (mut h3, mut h5) = (0.0, 0.0);
        for i in 0..=5usize {
            for j in 0..=(5 - i) {
                let k = 5 - i - j;
                h5 += t[0].powi(i as i32) * t[1].powi(j as i32) * t[2].powi(k as i32);
                if i + j <= 3 {
                    let k3 = 3 - i - j;
                    h3 += t[0].powi(i as i32) * t[1].powi(j as i32) * t[2].powi(k3 as i32);
                }
            }
        }
        // h3 loops over i + j <= 3 once per (i, j) inside the h5 loop, which visits every
        // (i, j) with i + j <= 5, so every (i, j, 3 − i − j) is counted exactly once.
        area += a;
        m3 += a / 10.0 * h3;
        m5 += a / 21.0 * h5;
    }
    if area > 0.0 {
        (m3 / area, m5 / area)
    } else {
        (0.0, 0.0)
    }
}

/// The principal axes of a covariance `cov` (unit vectors, by decreasing eigenvalue) and their
/// extents √λ (an eigenvalue below 0 by rounding counts as 0).
pub(crate) fn principal_axes(cov: Matrix3<f64>) -> ([[f64; 3]; 3], [f64; 3]) {
    let e = nalgebra::SymmetricEigen::new(cov);
    let mut order = [0usize, 1, 2];
    order.sort_by(|&i, &j| e.eigenvalues[j].total_cmp(&e.eigenvalues[i]));
    let axes = order.map(|i| {
        let c = e.eigenvectors.column(i);
        [c[0], c[1], c[2]]
    });
    (axes, order.map(|i| e.eigenvalues[i].max(0.0).sqrt()))
}

/// The third and fifth moments `(m3, m5)` along an axis of extent σ as skewness-like ratios
/// (m3/σ³, m5/σ⁵), scale-free; σ = 0 is taken as the smallest positive float.
pub(crate) fn standardized(m3: f64, m5: f64, extent: f64) -> (f64, f64) {
    let s = extent.max(f64::MIN_POSITIVE);
    (m3 / s.powi(3), m5 / s.powi(5))
}
