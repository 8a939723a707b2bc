//! Garland–Heckbert (1997) error quadrics.
//!
//! The quadric of a plane n·x + d = 0 (|n| = 1) is Q = (n nᵀ, d n, d²); its value at x is the
//! squared distance of x to the plane. A vertex accumulates the (optionally area-weighted)
//! quadrics of its incident faces; a collapse that moves vertex a onto b costs (Q_a + Q_b)(x_b).

use crate::mesh::geometry::{cross, dot, norm, sub};

/// Symmetric 4×4 quadric stored as its 10 distinct coefficients: the 3×3 block
/// `[a00 a01 a02; a11 a12; a22]`, the vector `b` and the scalar `c`, so that
/// `Q(x) = xᵀ A x + 2 bᵀ x + c`.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct Quadric {
    a: [f64; 6],
    b: [f64; 3],
    c: f64,
}

impl Quadric {
    /// Quadric of the plane of triangle (p0, p1, p2), weighted by the triangle's area when
    /// `area_weighted` (else by 1). A degenerate triangle gives the zero quadric.
    pub(crate) fn of_triangle(
        p0: [f64; 3],
        p1: [f64; 3],
        p2: [f64; 3],
        area_weighted: bool,
    ) -> Self {
        let c = cross(sub(p1, p0), sub(p2, p0));
        let len = norm(c);
        if len == 0.0 || !len.is_finite() {
            return Quadric::default();
        }
        let n = [c[0] / len, c[1] / len, c[2] / len];
        let d = -dot(n, p0);
        let w = if area_weighted { 0.5 * len } else { 1.0 };
        Quadric {
            a: [
                w * n[0] * n[0],
                w * n[0] * n[1],
                w * n[0] * n[2],
                w * n[1] * n[1],
                w * n[1] * n[2],
                w * n[2] * n[2],
            ],
            b: [w * d * n[0], w * d * n[1], w * d * n[2]],
            c: w * d * d,
        }
    }

    /// Sum of two quadrics.
    #[inline]
    pub(crate) fn add(&self, o: &Quadric) -> Quadric {
        let mut r = *self;
        for k in 0..6 {
            r.a[k] += o.a[k];
        }
        for k in 0..3 {
            r.b[k] += o.b[k];
        }
        r.c += o.c;
        r
    }

    /// Value `xᵀ A x + 2 bᵀ x + c` at `x`: the area-weighted sum of squared distances of x to the
    /// accumulated planes. Clamped at 0, which rounding can undercut.
    #[inline]
    pub(crate) fn eval(&self, x: [f64; 3]) -> f64 {
        let a = &self.a;
        let v = a[0] * x[0] * x[0]
            + a[3] * x[1] * x[1]
            + a[5] * x[2] * x[2]
            + 2.0 * (a[1] * x[0] * x[1] + a[2] * x[0] * x[2] + a[4] * x[1] * x[2])
            + 2.0 * dot(self.b, x)
            + self.c;
        v.max(0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quadric_is_squared_plane_distance_times_area() {
        // Triangle in the plane z = 1 with area 2.
        let q = Quadric::of_triangle([0.0, 0.0, 1.0], [2.0, 0.0, 1.0], [0.0, 2.0, 1.0], true);
        assert!((q.eval([5.0, -3.0, 4.0]) - 2.0 * 9.0).abs() < 1e-12);
        assert_eq!(q.eval([0.3, 0.7, 1.0]), 0.0);
        let u = Quadric::of_triangle([0.0, 0.0, 1.0], [2.0, 0.0, 1.0], [0.0, 2.0, 1.0], false);
        assert!((u.eval([5.0, -3.0, 4.0]) - 9.0).abs() < 1e-12);
        let qq = q.add(&q);
        assert!((qq.eval([0.0, 0.0, 0.0]) - 4.0).abs() < 1e-12);
    }
}
