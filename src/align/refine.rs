//! Geodesic descent on SO(3): R ← R · exp(−δ \[d\]×), with g = dH/dω the gradient of
//! H(R exp(\[ω\]×)) in the basis of the three infinitesimal rotations about x, y, z, and the
//! direction d = g ([`Method::Gradient`], the gradient descent of Mio, Bowers et al.) or d = (G + μI)⁻¹ g with
//! G the Gauss–Newton matrix of H ([`Method::GaussNewton`]: H is a sum of squared residuals, so
//! G is the natural 3 × 3 metric for it; measured slower on real surfaces, whose piecewise-linear
//! normal fields make G reflect the sharpest local variation rather than the landscape at the
//! scale of degrees).
//!
//! Mio, Bowers et al. write the step as exp(−δ A_R) with A_R = Σ_i (∂H/∂t_i) E_i/√2 in the orthonormal
//! basis E_i/√2 of so(3) (Frobenius inner product); our \[g\]× is the same direction, its
//! coordinates scaled by √2, which only rescales δ. Step control: Armijo backtracking
//! (sufficient decrease 1e-4 δ⟨g, d⟩, halving) from a Barzilai–Borwein trial step, capped at
//! [`MAX_STEP_RAD`] of rotation. Stop rule, first met: an accepted step rotating by
//! less than `step_tol` rad; a line search that needs a step below 1e-3 × `step_tol`; or
//! `max_iterations`.

use super::objective::{Evaluation, Evaluator};
use super::AlignError;
use crate::sphere::rotation::{exp_so3, mat_mul, Mat3};

/// Largest rotation of one descent step, radians (10°): the coarse grid is tens of degrees
/// apart, so a candidate's basin is reached in a few steps, while larger steps would jump
/// between basins.
pub(crate) const MAX_STEP_RAD: f64 = 0.1745;

crate::named_enum! {
    /// Direction of the geodesic descent.
    pub enum Method: "descent", default Gradient {
        /// d = g: plain geodesic gradient descent (Mio, Bowers et al., "Parametrization,
        /// alignment and shape of spherical surfaces", section 4).
        Gradient = "gradient",
        /// d = (G + μI)⁻¹ g with the Gauss–Newton matrix G (μ = 1e-9 tr G keeps the solve
        /// defined); falls back to the gradient when G is unavailable (piecewise-constant face
        /// normals).
        GaussNewton = "gauss-newton",
    }
}

/// (G + μI)⁻¹ g by Cramer's rule (3 × 3 SPD), or `None` if G is zero or singular.
fn preconditioned(g: [f64; 3], m: &Mat3) -> Option<[f64; 3]> {
    let tr = m[0][0] + m[1][1] + m[2][2];
    if tr <= 0.0 || !tr.is_finite() {
        return None;
    }
    let mu = 1e-9 * tr;
    let a = [
        [m[0][0] + mu, m[0][1], m[0][2]],
        [m[1][0], m[1][1] + mu, m[1][2]],
        [m[2][0], m[2][1], m[2][2] + mu],
    ];
    let det = a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1])
        - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
        + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
    if det <= 0.0 || !det.is_finite() {
        return None;
    }
    let col = |k: usize| {
        let mut b = a;
        for r in 0..3 {
            b[r][k] = g[r];
        }
        (b[0][0] * (b[1][1] * b[2][2] - b[1][2] * b[2][1])
            - b[0][1] * (b[1][0] * b[2][2] - b[1][2] * b[2][0])
            + b[0][2] * (b[1][0] * b[2][1] - b[1][1] * b[2][0]))
            / det
    };
    Some([col(0), col(1), col(2)])
}

/// Why and where a descent stopped.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Descent {
    /// Final rotation.
    pub rotation: Mat3,
    /// H at the final rotation.
    pub h: f64,
    /// H at the start.
    pub h_start: f64,
    /// U_R at the final rotation.
    pub orthogonal: Mat3,
    /// Whether U_R is a reflection.
    pub reflection: bool,
    /// Accepted steps.
    pub iterations: usize,
    /// Objective evaluations (line-search trials included).
    pub evaluations: usize,
    /// |g| at the end.
    pub gradient_norm: f64,
    /// `"step"` (converged), `"line_search"` (no decrease possible) or `"max_iterations"`.
    pub stop: &'static str,
}

/// Descends from `r0` with `method`.
///
/// Step control: the trial step δ starts at 1 for Gauss–Newton (its natural length) and at a 2°
/// rotation for the gradient; after an accepted gradient step the next trial is the
/// Barzilai–Borwein step (Barzilai & Borwein 1988, the secant curvature along the last step),
/// kept within [0.1, 10] × the last step, or double the last step when the secant curvature is
/// not positive; every trial is capped at [`MAX_STEP_RAD`] of rotation and halved until Armijo's
/// sufficient decrease H(new) ≤ H − 1e-4 δ ⟨g, d⟩ holds.
pub(crate) fn descend(
    ev: &mut Evaluator<'_>,
    r0: Mat3,
    method: Method,
    max_iterations: usize,
    step_tol: f64,
) -> Result<Descent, AlignError> {
    let e0 = ev.eval(&r0, true)?;
    let start_evals = ev.evaluations - 1;
    let h_start = e0.h;
    let mut r = r0;
    let mut e: Evaluation = e0;
    let norm3 = |g: [f64; 3]| (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt();
    let mut delta_gradient = if norm3(e.grad) > 0.0 {
        0.035 / norm3(e.grad)
    } else {
        0.0
    };
    let mut iterations = 0;
    let mut stop = "max_iterations";
    while iterations < max_iterations {
        let g = e.grad;
        let gn = norm3(g);
        if gn == 0.0 || !gn.is_finite() {
            stop = "step";
            break;
        }
        let (d, mut delta, newton) = match method {
            Method::GaussNewton => match preconditioned(g, &e.gauss_newton) {
                Some(d) if d[0] * g[0] + d[1] * g[1] + d[2] * g[2] > 0.0 => (d, 1.0, true),
                _ => (g, delta_gradient, false),
            },
            Method::Gradient => (g, delta_gradient, false),
        };
        let dn = norm3(d);
        let slope = d[0] * g[0] + d[1] * g[1] + d[2] * g[2];
        delta = delta.min(MAX_STEP_RAD / dn);
        let mut accepted = None;
        while delta * dn >= 1e-3 * step_tol {
            let rt = mat_mul(&r, &exp_so3([-delta * d[0], -delta * d[1], -delta * d[2]]));
            let et = ev.eval(&rt, true)?;
            if et.h <= e.h - 1e-4 * delta * slope {
                accepted = Some((rt, et));
                break;
            }
            delta *= 0.5;
        }
        let Some((rt, et)) = accepted else {
            stop = "line_search";
            break;
        };
        let angle = delta * dn;
        let g_old = e.grad;
        r = rt;
        e = et;
        iterations += 1;
        if angle < step_tol {
            stop = "step";
            break;
        }
        if !newton {
            // Barzilai–Borwein: with the step s = −δ d and y = g_new − g_old (both in body-frame
            // coordinates of so(3); the frame turns by the step itself, a second-order effect),
            // sᵀs / sᵀy as a multiple of d is δ |d|² / dᵀ(g_old − g_new).
            let y = [
                g_old[0] - e.grad[0],
                g_old[1] - e.grad[1],
                g_old[2] - e.grad[2],
            ];
            let dy = d[0] * y[0] + d[1] * y[1] + d[2] * y[2];
            // The secant curvature of a piecewise-smooth H can be far off after a step across
            // many face boundaries; a factor-10 window around the last accepted step keeps one
            // bad secant from stalling the descent or overshooting into another basin (the
            // Armijo test would still catch it, at the price of many halvings).
            delta_gradient = if dy > 0.0 {
                (delta * dn * dn / dy).clamp(0.1 * delta, 10.0 * delta)
            } else {
                2.0 * delta
            };
        }
    }
    Ok(Descent {
        rotation: r,
        h: e.h,
        h_start,
        orthogonal: e.u,
        reflection: e.reflection,
        iterations,
        evaluations: ev.evaluations - start_evals,
        gradient_norm: norm3(e.grad),
        stop,
    })
}
