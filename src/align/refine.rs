//! Geodesic gradient descent on SO(3): R ← R · exp(−δ [g]×), with g = dH/dω the gradient of
//! H(R exp([ω]×)) in the basis of the three infinitesimal rotations about x, y, z.
//!
//! The seed writes the step as exp(−δ A_R) with A_R = Σ_i (∂H/∂t_i) E_i/√2 in the orthonormal
//! basis E_i/√2 of so(3) (Frobenius inner product); our [g]× is the same direction, its
//! coordinates scaled by √2, which only rescales δ. Step control: Armijo backtracking
//! (sufficient decrease 1e-4 δ|g|², halving), the next trial step doubled after an accepted one
//! and capped at [`MAX_STEP_RAD`] of rotation. Stop rule, first met: an accepted step rotating by
//! less than `step_tol` rad; a line search that needs a step below 1e-3 × `step_tol`; or
//! `max_iterations`.

use super::objective::{Evaluation, Evaluator};
use super::AlignError;
use crate::sphere::rotation::{exp_so3, mat_mul, Mat3};

/// Largest rotation of one descent step, radians (10°): the coarse grid is tens of degrees
/// apart, so a candidate's basin is reached in a few steps, while larger steps would jump
/// between basins.
pub const MAX_STEP_RAD: f64 = 0.1745;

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

/// Descends from `r0`.
pub fn descend(
    ev: &mut Evaluator<'_>,
    r0: Mat3,
    max_iterations: usize,
    step_tol: f64,
) -> Result<Descent, AlignError> {
    let e0 = ev.eval(&r0, true)?;
    let start_evals = ev.evaluations - 1;
    let h_start = e0.h;
    let mut r = r0;
    let mut e: Evaluation = e0;
    let gnorm = |g: [f64; 3]| (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt();
    // First trial: a 2° rotation.
    let mut delta = if gnorm(e.grad) > 0.0 {
        0.035 / gnorm(e.grad)
    } else {
        0.0
    };
    let mut iterations = 0;
    let mut stop = "max_iterations";
    while iterations < max_iterations {
        let g = e.grad;
        let gn = gnorm(g);
        if gn == 0.0 || !gn.is_finite() {
            stop = "step";
            break;
        }
        delta = delta.min(MAX_STEP_RAD / gn);
        let mut accepted = None;
        while delta * gn >= 1e-3 * step_tol {
            let rt = mat_mul(&r, &exp_so3([-delta * g[0], -delta * g[1], -delta * g[2]]));
            let et = ev.eval(&rt, true)?;
            if et.h <= e.h - 1e-4 * delta * gn * gn {
                accepted = Some((rt, et));
                break;
            }
            delta *= 0.5;
        }
        let Some((rt, et)) = accepted else {
            stop = "line_search";
            break;
        };
        let angle = delta * gn;
        r = rt;
        e = et;
        iterations += 1;
        if angle < step_tol {
            stop = "step";
            break;
        }
        delta *= 2.0;
    }
    Ok(Descent {
        rotation: r,
        h: e.h,
        h_start,
        orthogonal: e.u,
        reflection: e.reflection,
        iterations,
        evaluations: ev.evaluations - start_evals,
        gradient_norm: gnorm(e.grad),
        stop,
    })
}
