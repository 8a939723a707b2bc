//! Second-order forward-mode dual numbers in two variables, for the exact gradient and Hessian
//! of a vertex's objective with respect to its two tangent-plane coordinates.
//!
//! A [`HyperDual2`] carries a value, its gradient (2) and its symmetric Hessian (3 entries); each
//! operation applies the chain rule in closed form. It is a fixed-size, allocation-free type that
//! the compiler inlines completely, which is what the optimizer's inner loop needs (general
//! dual-number crates carry optional derivative storage and were 3–5× slower here).
//! [`Scalar`] abstracts over it and `f64`, so one energy code serves evaluation and
//! differentiation.

use std::ops::{Add, AddAssign, Div, Mul, Neg, Sub};

/// Numbers the energy code is written for: `f64` and [`HyperDual2`].
pub trait Scalar:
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
        f64::atan2(self, x)
    }
    #[inline]
    fn recip(self) -> Self {
        1.0 / self
    }
}

/// Value, gradient `[∂u, ∂w]` and Hessian `[∂uu, ∂uw, ∂ww]` of a function of two variables.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HyperDual2 {
    /// Value.
    pub v: f64,
    /// Gradient.
    pub g: [f64; 2],
    /// Hessian (upper triangle).
    pub h: [f64; 3],
}

impl HyperDual2 {
    /// The variable number `i` (0 or 1) with value `x`.
    #[inline]
    pub fn var(x: f64, i: usize) -> Self {
        let mut g = [0.0; 2];
        g[i] = 1.0;
        HyperDual2 {
            v: x,
            g,
            h: [0.0; 3],
        }
    }

    /// Applies a scalar function with value `f0`, first derivative `f1` and second `f2` at v.
    #[inline]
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
}

impl Add for HyperDual2 {
    type Output = Self;
    #[inline]
    fn add(self, o: Self) -> Self {
        HyperDual2 {
            v: self.v + o.v,
            g: [self.g[0] + o.g[0], self.g[1] + o.g[1]],
            h: [self.h[0] + o.h[0], self.h[1] + o.h[1], self.h[2] + o.h[2]],
        }
    }
}
impl Sub for HyperDual2 {
    type Output = Self;
    #[inline]
    fn sub(self, o: Self) -> Self {
        self + (-o)
    }
}
impl Neg for HyperDual2 {
    type Output = Self;
    #[inline]
    fn neg(self) -> Self {
        HyperDual2 {
            v: -self.v,
            g: [-self.g[0], -self.g[1]],
            h: [-self.h[0], -self.h[1], -self.h[2]],
        }
    }
}
impl Mul for HyperDual2 {
    type Output = Self;
    #[inline]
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
impl Div for HyperDual2 {
    type Output = Self;
    #[inline]
    #[allow(clippy::suspicious_arithmetic_impl)] // a / b = a · (1/b), with the chain rule in recip
    fn div(self, o: Self) -> Self {
        self * o.recip()
    }
}
impl AddAssign for HyperDual2 {
    #[inline]
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}
impl Add<f64> for HyperDual2 {
    type Output = Self;
    #[inline]
    fn add(mut self, o: f64) -> Self {
        self.v += o;
        self
    }
}
impl Sub<f64> for HyperDual2 {
    type Output = Self;
    #[inline]
    fn sub(mut self, o: f64) -> Self {
        self.v -= o;
        self
    }
}
impl Mul<f64> for HyperDual2 {
    type Output = Self;
    #[inline]
    fn mul(self, s: f64) -> Self {
        HyperDual2 {
            v: self.v * s,
            g: [self.g[0] * s, self.g[1] * s],
            h: [self.h[0] * s, self.h[1] * s, self.h[2] * s],
        }
    }
}

impl Scalar for HyperDual2 {
    #[inline]
    fn cst(x: f64) -> Self {
        HyperDual2 {
            v: x,
            g: [0.0; 2],
            h: [0.0; 3],
        }
    }
    #[inline]
    fn re(&self) -> f64 {
        self.v
    }
    #[inline]
    fn sqrt(self) -> Self {
        let s = self.v.sqrt();
        self.chain(s, 0.5 / s, -0.25 / (s * self.v))
    }
    #[inline]
    fn ln(self) -> Self {
        let r = 1.0 / self.v;
        self.chain(self.v.ln(), r, -r * r)
    }
    #[inline]
    fn acosh(self) -> Self {
        let q = self.v * self.v - 1.0;
        let s = q.sqrt();
        self.chain(self.v.acosh(), 1.0 / s, -self.v / (q * s))
    }
    #[inline]
    fn atan2(self, x: Self) -> Self {
        let y = self;
        let r2 = x.v * x.v + y.v * y.v;
        let (fy, fx) = (x.v / r2, -y.v / r2);
        let r4 = r2 * r2;
        let (fyy, fxx, fxy) = (
            -2.0 * x.v * y.v / r4,
            2.0 * x.v * y.v / r4,
            (y.v * y.v - x.v * x.v) / r4,
        );
        let (gy, gx) = (y.g, x.g);
        HyperDual2 {
            v: y.v.atan2(x.v),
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
    #[inline]
    fn recip(self) -> Self {
        let r = 1.0 / self.v;
        self.chain(r, -r * r, 2.0 * r * r * r)
    }
}

/// First-order dual number in two variables: value and gradient `[∂u, ∂w]`. The L-BFGS stage
/// needs gradients at every iteration but Hessian blocks only for its preconditioner, which it
/// refreshes rarely; this type costs about a third of [`HyperDual2`] per operation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dual2 {
    /// Value.
    pub v: f64,
    /// Gradient.
    pub g: [f64; 2],
}

impl Dual2 {
    /// The variable number `i` (0 or 1) with value `x`.
    #[inline]
    pub fn var(x: f64, i: usize) -> Self {
        let mut g = [0.0; 2];
        g[i] = 1.0;
        Dual2 { v: x, g }
    }

    /// Applies a scalar function with value `f0` and derivative `f1` at v.
    #[inline]
    fn chain(self, f0: f64, f1: f64) -> Self {
        Dual2 {
            v: f0,
            g: [f1 * self.g[0], f1 * self.g[1]],
        }
    }
}

impl Add for Dual2 {
    type Output = Self;
    #[inline]
    fn add(self, o: Self) -> Self {
        Dual2 {
            v: self.v + o.v,
            g: [self.g[0] + o.g[0], self.g[1] + o.g[1]],
        }
    }
}
impl Sub for Dual2 {
    type Output = Self;
    #[inline]
    fn sub(self, o: Self) -> Self {
        Dual2 {
            v: self.v - o.v,
            g: [self.g[0] - o.g[0], self.g[1] - o.g[1]],
        }
    }
}
impl Neg for Dual2 {
    type Output = Self;
    #[inline]
    fn neg(self) -> Self {
        Dual2 {
            v: -self.v,
            g: [-self.g[0], -self.g[1]],
        }
    }
}
impl Mul for Dual2 {
    type Output = Self;
    #[inline]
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
impl Div for Dual2 {
    type Output = Self;
    #[inline]
    #[allow(clippy::suspicious_arithmetic_impl)] // a / b = a · (1/b), with the chain rule in recip
    fn div(self, o: Self) -> Self {
        self * o.recip()
    }
}
impl AddAssign for Dual2 {
    #[inline]
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}
impl Add<f64> for Dual2 {
    type Output = Self;
    #[inline]
    fn add(mut self, o: f64) -> Self {
        self.v += o;
        self
    }
}
impl Sub<f64> for Dual2 {
    type Output = Self;
    #[inline]
    fn sub(mut self, o: f64) -> Self {
        self.v -= o;
        self
    }
}
impl Mul<f64> for Dual2 {
    type Output = Self;
    #[inline]
    fn mul(self, s: f64) -> Self {
        Dual2 {
            v: self.v * s,
            g: [self.g[0] * s, self.g[1] * s],
        }
    }
}

impl Scalar for Dual2 {
    #[inline]
    fn cst(x: f64) -> Self {
        Dual2 { v: x, g: [0.0; 2] }
    }
    #[inline]
    fn re(&self) -> f64 {
        self.v
    }
    #[inline]
    fn sqrt(self) -> Self {
        let s = self.v.sqrt();
        self.chain(s, 0.5 / s)
    }
    #[inline]
    fn ln(self) -> Self {
        self.chain(self.v.ln(), 1.0 / self.v)
    }
    #[inline]
    fn acosh(self) -> Self {
        let s = (self.v * self.v - 1.0).sqrt();
        self.chain(self.v.acosh(), 1.0 / s)
    }
    #[inline]
    fn atan2(self, x: Self) -> Self {
        let y = self;
        let r2 = x.v * x.v + y.v * y.v;
        let (fy, fx) = (x.v / r2, -y.v / r2);
        Dual2 {
            v: y.v.atan2(x.v),
            g: [fy * y.g[0] + fx * x.g[0], fy * y.g[1] + fx * x.g[1]],
        }
    }
    #[inline]
    fn recip(self) -> Self {
        let r = 1.0 / self.v;
        self.chain(r, -r * r)
    }
}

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

/// Second-order forward-mode dual number in `N` variables: value, gradient and full symmetric
/// Hessian (`N × N`). [`HyperDual2`] is the two-variable case specialized for the per-vertex
/// inner loop; this general one gives the 6 × 6 Hessian of a face's objective with respect to
/// the tangent coordinates of its three corners, which the projected Newton solve assembles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HyperDual<const N: usize> {
    /// Value.
    pub v: f64,
    /// Gradient.
    pub g: [f64; N],
    /// Hessian (symmetric, stored in full).
    pub h: [[f64; N]; N],
}

impl<const N: usize> HyperDual<N> {
    /// The variable number `i` (< N) with value `x`.
    #[inline]
    pub fn var(x: f64, i: usize) -> Self {
        let mut g = [0.0; N];
        g[i] = 1.0;
        HyperDual {
            v: x,
            g,
            h: [[0.0; N]; N],
        }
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
}

impl<const N: usize> Add for HyperDual<N> {
    type Output = Self;
    #[inline(always)]
    fn add(mut self, o: Self) -> Self {
        self.v += o.v;
        for i in 0..N {
            self.g[i] += o.g[i];
            for j in 0..N {
                self.h[i][j] += o.h[i][j];
            }
        }
        self
    }
}
impl<const N: usize> Sub for HyperDual<N> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        self + (-o)
    }
}
impl<const N: usize> Neg for HyperDual<N> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        self * -1.0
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
impl<const N: usize> Div for HyperDual<N> {
    type Output = Self;
    #[inline(always)]
    #[allow(clippy::suspicious_arithmetic_impl)] // a / b = a · (1/b), with the chain rule in recip
    fn div(self, o: Self) -> Self {
        self * o.recip()
    }
}
impl<const N: usize> AddAssign for HyperDual<N> {
    #[inline(always)]
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}
impl<const N: usize> Add<f64> for HyperDual<N> {
    type Output = Self;
    #[inline(always)]
    fn add(mut self, o: f64) -> Self {
        self.v += o;
        self
    }
}
impl<const N: usize> Sub<f64> for HyperDual<N> {
    type Output = Self;
    #[inline(always)]
    fn sub(mut self, o: f64) -> Self {
        self.v -= o;
        self
    }
}
impl<const N: usize> Mul<f64> for HyperDual<N> {
    type Output = Self;
    #[inline(always)]
    fn mul(mut self, s: f64) -> Self {
        self.v *= s;
        for i in 0..N {
            self.g[i] *= s;
            for j in 0..N {
                self.h[i][j] *= s;
            }
        }
        self
    }
}

impl<const N: usize> Scalar for HyperDual<N> {
    #[inline(always)]
    fn cst(x: f64) -> Self {
        HyperDual {
            v: x,
            g: [0.0; N],
            h: [[0.0; N]; N],
        }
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
        // ∂/∂y = x/r², ∂/∂x = −y/r²; ∂²/∂y² = −2xy/r⁴ = −∂²/∂x², ∂²/∂x∂y = (y² − x²)/r⁴.
        let y = self;
        let r2 = x.v * x.v + y.v * y.v;
        let (fy, fx) = (x.v / r2, -y.v / r2);
        let r4 = r2 * r2;
        let fyy = -2.0 * x.v * y.v / r4;
        let fxy = (y.v * y.v - x.v * x.v) / r4;
        let mut out = HyperDual {
            v: y.v.atan2(x.v),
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
    #[inline(always)]
    fn recip(self) -> Self {
        let r = 1.0 / self.v;
        self.chain(r, -r * r, 2.0 * r * r * r)
    }
}
