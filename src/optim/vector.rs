//! Vector helpers of the optimizers: coordinates (`f64` or a 3-D tangent vector), fixed-order
//! inner products of whole fields, tangent-plane projection and the normalizing retraction onto
//! the unit sphere.
//!
//! **Formulas.** `⟨a, b⟩ = Σ_i a_i · b_i` summed in index order (per 3-D entry `a_i · b_i` is
//! [`dot`]); `Π_p(a) = a − (a · p) p` for a unit point `p`; `R_p(α d) = (p + α d) / |p + α d|`.
//!
//! **Why fixed order.** Every reduction that feeds a decision of an optimizer (a step length,
//! a curvature test) is a sequential sum in index order, so results do not depend on the thread
//! count or the machine.

pub(crate) use crate::mesh::geometry::dot;

/// One coordinate of a field the L-BFGS memory works on: a scalar, or a 3-D tangent vector of a
/// point on the sphere.
pub(crate) trait Coord: Copy {
    /// Inner product of two coordinates.
    fn inner(a: &Self, b: &Self) -> f64;
    /// `y ← y + a x`.
    fn axpy(y: &mut Self, a: f64, x: &Self);
}

impl Coord for f64 {
    #[inline]
    fn inner(a: &Self, b: &Self) -> f64 {
        a * b
    }
    #[inline]
    fn axpy(y: &mut Self, a: f64, x: &Self) {
        *y += a * x;
    }
}

impl Coord for [f64; 3] {
    #[inline]
    fn inner(a: &Self, b: &Self) -> f64 {
        dot(*a, *b)
    }
    #[inline]
    fn axpy(y: &mut Self, a: f64, x: &Self) {
        for t in 0..3 {
            y[t] += a * x[t];
        }
    }
}

/// Fixed-order inner product `Σ_i ⟨a_i, b_i⟩` of two fields (index order).
#[inline]
pub(crate) fn field_dot<E: Coord>(a: &[E], b: &[E]) -> f64 {
    a.iter().zip(b).map(|(x, y)| E::inner(x, y)).sum()
}

/// Projection `a − (a · p) p` of `a` onto the tangent plane at the unit point `p`.
#[inline]
pub(crate) fn project(a: [f64; 3], p: [f64; 3]) -> [f64; 3] {
    let t = dot(a, p);
    [a[0] - t * p[0], a[1] - t * p[1], a[2] - t * p[2]]
}

/// The unit point `(p + a d) / |p + a d|`: a step `a d` from `p` retracted onto the sphere.
#[inline]
pub(crate) fn retract(p: [f64; 3], a: f64, d: [f64; 3]) -> [f64; 3] {
    let q0 = [0, 1, 2].map(|i| p[i] + a * d[i]);
    let n = dot(q0, q0).sqrt();
    q0.map(|x| x / n)
}
