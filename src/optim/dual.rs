//! Forward-mode dual numbers in a few variables, for exact gradients and Hessians of small
//! objectives (a vertex's objective in its two tangent-plane coordinates, a face's in the six of
//! its corners).
//!
//! **Formulas.** A dual number carries a value `v`, a gradient `g` and (second order) a symmetric
//! Hessian `H` of some function of the variables. Sums and scalings act on every part; the
//! product rule gives `(ab)' = a b' + b a'`, `(ab)'' = a H_b + b H_a + g_a g_bᵀ + g_b g_aᵀ`, and a
//! scalar function f applied to `x` gives `v = f(x)`, `g = f'(x) g_x`, `H = f'(x) H_x + f''(x)
//! g_x g_xᵀ` (the chain rule in closed form; quotients are `a · (1/b)`). Reference: Fike &
//! Alonso, "The development of hyper-dual numbers for exact second-derivative calculations",
//! AIAA 2011-886.
//!
//! **Types.** [`HyperDual2`] (value, gradient 2, Hessian upper triangle 3) is the per-vertex
//! inner loop's type; [`Dual2`] (first order, about a third of the cost) serves the L-BFGS
//! gradients; [`HyperDual`]`<N>` (full `N × N` Hessian) gives the 6 × 6 Hessian of a face.
//! [`Scalar`] abstracts over them and `f64`, so one energy code serves evaluation and
//! differentiation.
//!
//! **Why written here.** They are fixed-size, allocation-free types that the compiler inlines
//! completely, which is what the optimizer's inner loop needs (general dual-number crates carry
//! optional derivative storage and were 3–5× slower). The operations shared by all three (sums,
//! scalings, quotients, the elementary functions through `chain`) come from one macro over each
//! type's part-wise `map`/`zip`, product rule, `chain` and `atan2`; each type's arithmetic is
//! the same IEEE operations in the same order as before they shared it, so results are bit for
//! bit unchanged.

use std::ops::{Add, AddAssign, Div, Mul, Neg, Sub};

/// Numbers the energy code is written for: `f64` and the dual numbers of this module.
pub(crate) trait Scalar:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + Add<f64, Output = Self>
    + Sub<f64, Output = Self>
    + Mul<f64, Output = Self>
{
    /// A constant (zero derivatives).
    fn cst(x: f64) -> Self;
    /// The value (real part).
    fn re(&self) -> f64;
    /// Square root.
    fn sqrt(self) -> Self;
    /// Natural logarithm.
    fn ln(self) -> Self;
    /// Inverse hyperbolic cosine (argument > 1 for finite derivatives).
    fn acosh(self) -> Self;
    /// `self.atan2(x)`: the angle of (x, self).
    fn atan2(self, x: Self) -> Self;
    /// `1 / self`.
    fn recip(self) -> Self;
    /// A scalar function applied to `self`, given its value `f0` and first and second
    /// derivatives `f1`, `f2` at `self.re()` (the chain rule; plain `f64` returns `f0`).
    fn chain(self, f0: f64, f1: f64, f2: f64) -> Self;
}

impl Scalar for f64 {
    #[inline]
    fn cst(x: f64) -> Self {
        x
    }
    #[inline]
    fn re(&self) -> f64 {
        *self
    }
    #[inline]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline]
    fn ln(self) -> Self {
        f64::ln(self)
    }
    #[inline]
    fn acosh(self) -> Self {
        f64::acosh(self)
    }
    #[inline]
    fn atan2(self, x: Self) -> Self {
        super::atan::atan2(self, x)
    }
    #[inline]
    fn chain(self, f0: f64, _f1: f64, _f2: f64) -> Self {
        f0
    }
    #[inline]
    fn recip(self) -> Self {
        1.0 / self
    }
}

/// The constructor `var`, the operators and the [`Scalar`] methods common to every dual type, from the type's inherent
/// `constant(x)`, `map(f)` (f on every part), `zip(o, f)` (f on every pair of parts),
/// `chain(f0, f1, f2)` (a scalar function with value f0 and derivatives f1, f2 at the value) and
/// `atan2_dual(x)`; the product `Mul` is written per type.
macro_rules! dual_ops {
    ([$($gen:tt)*] $ty:ty) => {
        impl<$($gen)*> $ty {
            /// The variable number `i` (below the number of variables) with value `x`: gradient
            /// the `i`-th unit vector, Hessian zero.
            #[inline]
            pub(crate) fn var(x: f64, i: usize) -> Self {
                let mut d = Self::constant(x);
                d.g[i] = 1.0;
                d
            }
        }
        impl<$($gen)*> Add for $ty {
            type Output = Self;
            #[inline(always)]
            fn add(self, o: Self) -> Self {
                self.zip(o, |a, b| a + b)
            }
        }
        impl<$($gen)*> Sub for $ty {
            type Output = Self;
            #[inline(always)]
            fn sub(self, o: Self) -> Self {
                self.zip(o, |a, b| a - b)
            }
        }
        impl<$($gen)*> Neg for $ty {
            type Output = Self;
            #[inline(always)]
            fn neg(self) -> Self {
                self.map(|a| -a)
            }
        }
        impl<$($gen)*> Div for $ty {
            type Output = Self;
            #[inline(always)]
            #[allow(clippy::suspicious_arithmetic_impl)] // a / b = a · (1/b), chain rule in recip
            fn div(self, o: Self) -> Self {
                self * o.recip()
            }
        }
        impl<$($gen)*> AddAssign for $ty {
            #[inline(always)]
            fn add_assign(&mut self, o: Self) {
                *self = *self + o;
            }
        }
        impl<$($gen)*> Add<f64> for $ty {
            type Output = Self;
            #[inline(always)]
            fn add(mut self, o: f64) -> Self {
                self.v += o;
                self
            }
        }
        impl<$($gen)*> Sub<f64> for $ty {
            type Output = Self;
            #[inline(always)]
            fn sub(mut self, o: f64) -> Self {
                self.v -= o;
                self
            }
        }
        impl<$($gen)*> Mul<f64> for $ty {
            type Output = Self;
            #[inline(always)]
            fn mul(self, s: f64) -> Self {
                self.map(|a| a * s)
            }
        }
        impl<$($gen)*> Scalar for $ty {
            #[inline(always)]
            fn cst(x: f64) -> Self {
                Self::constant(x)
            }
            #[inline(always)]
            fn re(&self) -> f64 {
                self.v
            }
            #[inline(always)]
            fn sqrt(self) -> Self {
                let s = self.v.sqrt();
                self.chain(s, 0.5 / s, -0.25 / (s * self.v))
            }
            #[inline(always)]
            fn ln(self) -> Self {
                let r = 1.0 / self.v;
                self.chain(self.v.ln(), r, -r * r)
            }
            #[inline(always)]
            fn acosh(self) -> Self {
                let q = self.v * self.v - 1.0;
                let s = q.sqrt();
                self.chain(self.v.acosh(), 1.0 / s, -self.v / (q * s))
            }
            #[inline(always)]
            fn atan2(self, x: Self) -> Self {
                self.atan2_dual(x)
            }
            #[inline(always)]
            fn recip(self) -> Self {
                let r = 1.0 / self.v;
                self.chain(r, -r * r, 2.0 * r * r * r)
            }
            #[inline(always)]
            fn chain(self, f0: f64, f1: f64, f2: f64) -> Self {
                <$ty>::chain(self, f0, f1, f2)
            }
        }
    };
}

/// Partial derivatives `(f_y, f_x, f_yy, f_xy)` of `f = atan2(y, x)` (and `f_xx = −f_yy`):
/// `f_y = x/r²`, `f_x = −y/r²`, `f_yy = −2xy/r⁴`, `f_xy = (y² − x²)/r⁴` with `r² = x² + y²`.
#[inline(always)]
fn atan2_partials(y: f64, x: f64) -> (f64, f64, f64, f64) {
    let r2 = x * x + y * y;
    let r4 = r2 * r2;
    (x / r2, -y / r2, -2.0 * x * y / r4, (y * y - x * x) / r4)
}

/// Value, gradient `[∂u, ∂w]` and Hessian `[∂uu, ∂uw, ∂ww]` of a function of two variables.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct HyperDual2 {
    /// Value.
    pub v: f64,
    /// Gradient.
    pub g: [f64; 2],
    /// Hessian (upper triangle).
    pub h: [f64; 3],
}

impl HyperDual2 {
    #[inline(always)]
    fn constant(x: f64) -> Self {
        HyperDual2 {
            v: x,
            g: [0.0; 2],
            h: [0.0; 3],
        }
    }

    #[inline(always)]
    fn map(self, f: impl Fn(f64) -> f64) -> Self {
        HyperDual2 {
            v: f(self.v),
            g: self.g.map(&f),
            h: self.h.map(&f),
        }
    }

    #[inline(always)]
    fn zip(self, o: Self, f: impl Fn(f64, f64) -> f64) -> Self {
        HyperDual2 {
            v: f(self.v, o.v),
            g: [f(self.g[0], o.g[0]), f(self.g[1], o.g[1])],
            h: [
                f(self.h[0], o.h[0]),
                f(self.h[1], o.h[1]),
                f(self.h[2], o.h[2]),
            ],
        }
    }

    /// Applies a scalar function with value `f0`, first derivative `f1` and second `f2` at v.
    #[inline(always)]
    fn chain(self, f0: f64, f1: f64, f2: f64) -> Self {
        let [a, b] = self.g;
        HyperDual2 {
            v: f0,
            g: [f1 * a, f1 * b],
            h: [
                f1 * self.h[0] + f2 * a * a,
                f1 * self.h[1] + f2 * a * b,
                f1 * self.h[2] + f2 * b * b,
            ],
        }
    }

    #[inline(always)]
    fn atan2_dual(self, x: Self) -> Self {
        let y = self;
        let (fy, fx, fyy, fxy) = atan2_partials(y.v, x.v);
        let fxx = -fyy;
        let (gy, gx) = (y.g, x.g);
        HyperDual2 {
            v: super::atan::atan2(y.v, x.v),
            g: [fy * gy[0] + fx * gx[0], fy * gy[1] + fx * gx[1]],
            h: [
                fy * y.h[0]
                    + fx * x.h[0]
                    + fyy * gy[0] * gy[0]
                    + fxx * gx[0] * gx[0]
                    + 2.0 * fxy * gx[0] * gy[0],
                fy * y.h[1]
                    + fx * x.h[1]
                    + fyy * gy[0] * gy[1]
                    + fxx * gx[0] * gx[1]
                    + fxy * (gx[0] * gy[1] + gy[0] * gx[1]),
                fy * y.h[2]
                    + fx * x.h[2]
                    + fyy * gy[1] * gy[1]
                    + fxx * gx[1] * gx[1]
                    + 2.0 * fxy * gx[1] * gy[1],
            ],
        }
    }
}

impl Mul for HyperDual2 {
    type Output = Self;
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        let (a, b) = (self, o);
        HyperDual2 {
            v: a.v * b.v,
            g: [a.v * b.g[0] + b.v * a.g[0], a.v * b.g[1] + b.v * a.g[1]],
            h: [
                a.v * b.h[0] + b.v * a.h[0] + 2.0 * a.g[0] * b.g[0],
                a.v * b.h[1] + b.v * a.h[1] + a.g[0] * b.g[1] + a.g[1] * b.g[0],
                a.v * b.h[2] + b.v * a.h[2] + 2.0 * a.g[1] * b.g[1],
            ],
        }
    }
}

dual_ops!([] HyperDual2);

/// First-order dual number in two variables: value and gradient `[∂u, ∂w]`. The L-BFGS stage
/// needs gradients at every iteration but Hessian blocks only for its preconditioner, which it
/// refreshes rarely; this type costs about a third of `HyperDual2` per operation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dual2 {
    /// Value.
    pub v: f64,
    /// Gradient.
    pub g: [f64; 2],
}

impl Dual2 {
    #[inline(always)]
    fn constant(x: f64) -> Self {
        Dual2 { v: x, g: [0.0; 2] }
    }

    #[inline(always)]
    fn map(self, f: impl Fn(f64) -> f64) -> Self {
        Dual2 {
            v: f(self.v),
            g: self.g.map(f),
        }
    }

    #[inline(always)]
    fn zip(self, o: Self, f: impl Fn(f64, f64) -> f64) -> Self {
        Dual2 {
            v: f(self.v, o.v),
            g: [f(self.g[0], o.g[0]), f(self.g[1], o.g[1])],
        }
    }

    /// Applies a scalar function with value `f0` and derivative `f1` at v (`f2`, the second
    /// derivative, is not carried at first order).
    #[inline(always)]
    fn chain(self, f0: f64, f1: f64, _f2: f64) -> Self {
        Dual2 {
            v: f0,
            g: [f1 * self.g[0], f1 * self.g[1]],
        }
    }

    #[inline(always)]
    fn atan2_dual(self, x: Self) -> Self {
        let y = self;
        let (fy, fx, _, _) = atan2_partials(y.v, x.v);
        Dual2 {
            v: super::atan::atan2(y.v, x.v),
            g: [fy * y.g[0] + fx * x.g[0], fy * y.g[1] + fx * x.g[1]],
        }
    }
}

impl Mul for Dual2 {
    type Output = Self;
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        Dual2 {
            v: self.v * o.v,
            g: [
                self.v * o.g[0] + o.v * self.g[0],
                self.v * o.g[1] + o.v * self.g[1],
            ],
        }
    }
}

dual_ops!([] Dual2);

/// Second-order forward-mode dual number in `N` variables: value, gradient and full symmetric
/// Hessian (`N × N`). [`HyperDual2`] is the two-variable case specialized for the per-vertex
/// inner loop; this general one gives the 6 × 6 Hessian of a face's objective with respect to
/// the tangent coordinates of its three corners, which the projected Newton solve assembles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct HyperDual<const N: usize> {
    /// Value.
    pub v: f64,
    /// Gradient.
    pub g: [f64; N],
    /// Hessian (symmetric, stored in full).
    pub h: [[f64; N]; N],
}

impl<const N: usize> HyperDual<N> {
    #[inline(always)]
    fn constant(x: f64) -> Self {
        HyperDual {
            v: x,
            g: [0.0; N],
            h: [[0.0; N]; N],
        }
    }

    #[inline(always)]
    fn map(mut self, f: impl Fn(f64) -> f64) -> Self {
        self.v = f(self.v);
        for i in 0..N {
            self.g[i] = f(self.g[i]);
            for j in 0..N {
                self.h[i][j] = f(self.h[i][j]);
            }
        }
        self
    }

    #[inline(always)]
    fn zip(mut self, o: Self, f: impl Fn(f64, f64) -> f64) -> Self {
        self.v = f(self.v, o.v);
        for i in 0..N {
            self.g[i] = f(self.g[i], o.g[i]);
            for j in 0..N {
                self.h[i][j] = f(self.h[i][j], o.h[i][j]);
            }
        }
        self
    }

    /// Applies a scalar function with value `f0`, first derivative `f1` and second `f2` at v:
    /// gradient `f1 g`, Hessian `f1 H + f2 g gᵀ`.
    #[inline(always)]
    fn chain(self, f0: f64, f1: f64, f2: f64) -> Self {
        let mut out = HyperDual {
            v: f0,
            g: self.g.map(|x| f1 * x),
            h: self.h,
        };
        for i in 0..N {
            for j in 0..N {
                out.h[i][j] = f1 * self.h[i][j] + f2 * self.g[i] * self.g[j];
            }
        }
        out
    }

    #[inline(always)]
    fn atan2_dual(self, x: Self) -> Self {
        let y = self;
        let (fy, fx, fyy, fxy) = atan2_partials(y.v, x.v);
        let mut out = HyperDual {
            v: super::atan::atan2(y.v, x.v),
            g: [0.0; N],
            h: [[0.0; N]; N],
        };
        for i in 0..N {
            out.g[i] = fy * y.g[i] + fx * x.g[i];
            for j in 0..N {
                out.h[i][j] = fy * y.h[i][j]
                    + fx * x.h[i][j]
                    + fyy * (y.g[i] * y.g[j] - x.g[i] * x.g[j])
                    + fxy * (x.g[i] * y.g[j] + y.g[i] * x.g[j]);
            }
        }
        out
    }
}

impl<const N: usize> Mul for HyperDual<N> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        let mut out = HyperDual {
            v: self.v * o.v,
            g: [0.0; N],
            h: [[0.0; N]; N],
        };
        for i in 0..N {
            out.g[i] = self.v * o.g[i] + o.v * self.g[i];
            for j in 0..N {
                out.h[i][j] = self.v * o.h[i][j]
                    + o.v * self.h[i][j]
                    + self.g[i] * o.g[j]
                    + self.g[j] * o.g[i];
            }
        }
        out
    }
}

dual_ops!([const N: usize] HyperDual<N>);

#[cfg(test)]
mod tests {
    use super::*;

    /// f(u, w) through every operation, against central finite differences.
    fn f<S: Scalar>(u: S, w: S) -> S {
        let a = (u * u + w * 3.0 + 2.0).sqrt();
        let b = (a * w + 1.5).ln();
        let c = (a + 1.2).acosh();
        let d = b.atan2(c - 0.3);
        (d * a + b / c - u.recip() * 0.1) * 1.7
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let (u0, w0) = (0.7, 0.4);
        let r = f(HyperDual2::var(u0, 0), HyperDual2::var(w0, 1));
        assert!((r.v - f(u0, w0)).abs() < 1e-14);
        let h = 1e-5;
        let fu = (f(u0 + h, w0) - f(u0 - h, w0)) / (2.0 * h);
        let fw = (f(u0, w0 + h) - f(u0, w0 - h)) / (2.0 * h);
        assert!(
            (r.g[0] - fu).abs() < 1e-8 && (r.g[1] - fw).abs() < 1e-8,
            "{:?} {fu} {fw}",
            r.g
        );
        let fuu = (f(u0 + h, w0) - 2.0 * f(u0, w0) + f(u0 - h, w0)) / (h * h);
        let fww = (f(u0, w0 + h) - 2.0 * f(u0, w0) + f(u0, w0 - h)) / (h * h);
        let fuw = (f(u0 + h, w0 + h) - f(u0 + h, w0 - h) - f(u0 - h, w0 + h) + f(u0 - h, w0 - h))
            / (4.0 * h * h);
        assert!(
            (r.h[0] - fuu).abs() < 1e-4
                && (r.h[1] - fuw).abs() < 1e-4
                && (r.h[2] - fww).abs() < 1e-4,
            "{:?} {fuu} {fuw} {fww}",
            r.h
        );
        // The first-order type agrees with the second-order one to rounding.
        let q = f(Dual2::var(u0, 0), Dual2::var(w0, 1));
        assert!((q.v - r.v).abs() < 1e-14);
        assert!((q.g[0] - r.g[0]).abs() < 1e-12 && (q.g[1] - r.g[1]).abs() < 1e-12);
    }
}
