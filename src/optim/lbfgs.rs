//! Limited-memory BFGS: the curvature-pair memory, the two-loop recursion with a caller's
//! initial inverse Hessian, the restart rule, and the backtracking Armijo line search, shared by
//! the parametrizer's global stage, the untangling of the registration targets and the warp
//! steps of the registration.
//!
//! **Formula.** With the last `m` pairs `s_i = x_{i+1} − x_i`, `y_i = ∇f_{i+1} − ∇f_i` and
//! `ρ_i = 1 / ⟨s_i, y_i⟩`, the direction is `d = −H g` by the two-loop recursion: newest to
//! oldest `α_i = ρ_i ⟨s_i, q⟩`, `q ← q − α_i y_i` from `q = g`; `r = H0 q`; oldest to newest
//! `β_i = ρ_i ⟨y_i, r⟩`, `r ← r + (α_i − β_i) s_i`. Reference: J. Nocedal, "Updating quasi-Newton
//! matrices with limited storage", Math. Comp. 35 (1980); D. C. Liu & J. Nocedal, "On the limited
//! memory BFGS method for large scale optimization", Math. Prog. 45 (1989); Nocedal & Wright,
//! "Numerical Optimization", 2nd ed., Algorithm 7.4 and (3.4) for the Armijo condition
//! `f(x + α d) ≤ f(x) + c α ⟨g, d⟩`, `c` = [`ARMIJO`].
//!
//! **Restart.** When the two-loop direction is not a descent direction (`⟨g, d⟩ ≥ 0` or not
//! finite) and the memory holds pairs, the memory is emptied and `d = −H0 g`. A line search that
//! finds no acceptable step empties it too (the callers stop when it was already empty).
//!
//! **Why shared.** The three optimizers differ in their variables (sphere points or warp
//! coefficients), their `H0` (block-diagonal Hessians or the Barzilai–Borwein scaling
//! `⟨s, y⟩/⟨y, y⟩`), their curvature test and their line-search admissibility, which the callers
//! keep; the memory (a ring buffer of `m` pairs) and the recursion are one code. All inner
//! products are fixed-order sums ([`field_dot`]), so results do not depend on the thread count.

use super::vector::{field_dot, Coord};
use std::collections::VecDeque;

/// Armijo sufficient-decrease constant (the usual 1e-4: accept nearly any decrease).
pub(crate) const ARMIJO: f64 = 1e-4;

/// Whether a trial value `e1` at step `a` along a direction of slope `slope` from the value `e0`
/// passes the Armijo test: finite and `e1 ≤ e0 + ARMIJO · a · slope`.
#[inline]
pub(crate) fn armijo(e0: f64, e1: f64, a: f64, slope: f64) -> bool {
    e1.is_finite() && e1 <= e0 + ARMIJO * a * slope
}

/// Backtracking: tries `trial(a)` for `a = a0, a0/2, …` (`halvings` trials) and returns the first
/// step and result that `trial` accepts (`Some`), or `None`.
#[inline]
pub(crate) fn backtrack<T>(
    a0: f64,
    halvings: usize,
    mut trial: impl FnMut(f64) -> Option<T>,
) -> Option<(f64, T)> {
    let mut a = a0;
    for _ in 0..halvings {
        if let Some(t) = trial(a) {
            return Some((a, t));
        }
        a *= 0.5;
    }
    None
}

/// One stored curvature pair.
#[derive(Debug, Clone)]
struct Pair<E> {
    s: Vec<E>,
    y: Vec<E>,
    rho: f64,
}

/// The L-BFGS memory: at most `capacity` curvature pairs in a ring buffer (the oldest dropped
/// first).
#[derive(Debug, Clone)]
pub(crate) struct Memory<E> {
    pairs: VecDeque<Pair<E>>,
    capacity: usize,
}

impl<E: Coord> Memory<E> {
    /// An empty memory of `capacity` pairs (the "m" of L-BFGS, at least 1).
    pub(crate) fn new(capacity: usize) -> Self {
        Memory {
            pairs: VecDeque::with_capacity(capacity),
            capacity: capacity.max(1),
        }
    }

    /// Stored pairs.
    pub(crate) fn len(&self) -> usize {
        self.pairs.len()
    }

    /// Whether no pair is stored.
    pub(crate) fn is_empty(&self) -> bool {
        self.pairs.is_empty()
    }

    /// Drops every pair (the restart).
    pub(crate) fn clear(&mut self) {
        self.pairs.clear();
    }

    /// Stores the pair `(s, y)` with `ρ = 1/⟨s, y⟩`, dropping the oldest when full. The caller
    /// tests the curvature condition (`⟨s, y⟩` clearly positive) first.
    pub(crate) fn push(&mut self, s: Vec<E>, y: Vec<E>) {
        if self.pairs.len() == self.capacity {
            self.pairs.pop_front();
        }
        let rho = 1.0 / field_dot(&s, &y);
        self.pairs.push_back(Pair { s, y, rho });
    }

    /// Offers the pair `(s, y)`: stores it (as [`Memory::push`]) when the curvature condition
    /// `⟨s, y⟩ > 1e-12 ‖s‖ ‖y‖` holds, so that `ρ` stays finite and the two-loop recursion
    /// positive definite (the factor is the relative rounding level of the inner products in
    /// f64, with margin); returns whether it was stored.
    pub(crate) fn offer(&mut self, s: Vec<E>, y: Vec<E>) -> bool {
        let keep = field_dot(&s, &y) > 1e-12 * field_dot(&y, &y).sqrt() * field_dot(&s, &s).sqrt();
        if keep {
            self.push(s, y);
        }
        keep
    }

    /// Offers the step from `x` to `x_new`, whose gradients are `g` and `g_new`:
    /// [`Memory::offer`] of `s = x_new − x`, `y = g_new − g`.
    pub(crate) fn offer_step(&mut self, x_new: &[E], x: &[E], g_new: &[E], g: &[E]) -> bool {
        let diff = |a: &[E], b: &[E]| -> Vec<E> {
            a.iter()
                .zip(b)
                .map(|(p, q)| {
                    let mut d = *p;
                    E::axpy(&mut d, -1.0, q);
                    d
                })
                .collect()
        };
        self.offer(diff(x_new, x), diff(g_new, g))
    }

    /// The newest pair `(s, y)`.
    pub(crate) fn last(&self) -> Option<(&[E], &[E])> {
        self.pairs.back().map(|p| (&p.s[..], &p.y[..]))
    }

    /// `H g` by the two-loop recursion, `h0` applying the initial inverse Hessian to `q`.
    pub(crate) fn direction(&self, g: &[E], h0: impl FnOnce(&[E]) -> Vec<E>) -> Vec<E> {
        let mut q = g.to_vec();
        let mut alpha = vec![0.0; self.pairs.len()];
        for (p, a) in self.pairs.iter().zip(alpha.iter_mut()).rev() {
            *a = p.rho * field_dot(&p.s, &q);
            for (qv, yv) in q.iter_mut().zip(&p.y) {
                E::axpy(qv, -*a, yv);
            }
        }
        let mut r = h0(&q);
        for (p, a) in self.pairs.iter().zip(&alpha) {
            let beta = p.rho * field_dot(&p.y, &r);
            for (rv, sv) in r.iter_mut().zip(&p.s) {
                E::axpy(rv, *a - beta, sv);
            }
        }
        r
    }

    /// The search direction `d = finish(H g)` and its slope `⟨g, d⟩`, with the restart rule:
    /// when that is not a descent direction and pairs are stored, the memory is emptied and
    /// `d = finish(H0 g)`. `h0(memory, q)` applies the initial inverse Hessian (it may read the
    /// memory, e.g. for a scaling by the newest pair); `finish` maps `H g` to the direction
    /// (negation, and a projection where the variables live on a manifold). The caller decides
    /// what a non-descent result means (usually: stop).
    pub(crate) fn descent(
        &mut self,
        g: &[E],
        h0: impl Fn(&Self, &[E]) -> Vec<E>,
        finish: impl Fn(Vec<E>) -> Vec<E>,
    ) -> (Vec<E>, f64) {
        let d = finish(self.direction(g, |q| h0(self, q)));
        let slope = field_dot(g, &d);
        if (slope < 0.0 && slope.is_finite()) || self.is_empty() {
            return (d, slope);
        }
        self.clear();
        let d = finish(self.direction(g, |q| h0(self, q)));
        let slope = field_dot(g, &d);
        (d, slope)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// L-BFGS with H0 = I on a convex quadratic in 4 variables converges far faster than steepest
    /// descent, and the ring buffer keeps the newest pairs.
    #[test]
    fn minimizes_a_quadratic() {
        let diag = [1.0, 3.0, 10.0, 30.0];
        let f = |x: &[f64]| 0.5 * x.iter().zip(&diag).map(|(a, d)| d * a * a).sum::<f64>();
        let grad = |x: &[f64]| -> Vec<f64> { x.iter().zip(&diag).map(|(a, d)| d * a).collect() };
        let mut x = vec![1.0, -1.0, 0.5, 0.2];
        let mut mem = Memory::new(3);
        for _ in 0..50 {
            let g = grad(&x);
            let (d, slope) = mem.descent(&g, |_, q| q.to_vec(), |r| r.iter().map(|t| -t).collect());
            if slope >= 0.0 || slope.is_nan() {
                break;
            }
            let e0 = f(&x);
            let Some((_, xn)) = backtrack(1.0, 40, |a| {
                let xn: Vec<f64> = x.iter().zip(&d).map(|(xi, di)| xi + a * di).collect();
                armijo(e0, f(&xn), a, slope).then_some(xn)
            }) else {
                break;
            };
            let s: Vec<f64> = xn.iter().zip(&x).map(|(a, b)| a - b).collect();
            let gn = grad(&xn);
            let y: Vec<f64> = gn.iter().zip(&g).map(|(a, b)| a - b).collect();
            mem.push(s.clone(), y);
            assert!(mem.len() <= 3);
            assert_eq!(mem.last().unwrap().0, &s[..]);
            x = xn;
        }
        // Steepest descent contracts the error by only about 1 − 1/κ per step here (κ = 30);
        // the curvature pairs bring it to rounding level within the 50 iterations.
        assert!(f(&x) < 1e-10, "{}", f(&x));
    }
}
