//! L-BFGS (Nocedal 1980; Liu & Nocedal 1989, two-loop recursion) on the coefficients of one warp
//! step, with a backtracking Armijo line search that also refuses any trial whose warped sample
//! triangulation has a fold (a face not strictly positive by the exact orientation test), so every
//! accepted step of the warp is fold-free on the samples.

use super::objective::{Evaluation, StepProblem};

/// Armijo sufficient-decrease constant (the usual 1e-4).
const ARMIJO: f64 = 1e-4;
/// Halvings before the line search gives up (2^-30 ≈ 1e-9 of the first trial).
const MAX_HALVINGS: usize = 30;
/// Curvature pairs kept (3–20 is the usual range; the problems have 48–1,248 unknowns).
const MEMORY: usize = 8;
/// Largest displacement of a sample point in one trial step, radians: the first trial of the
/// first iteration is scaled to move no point by more than this (later ones take the L-BFGS
/// scale), which keeps the first steps inside the basin of the feature match.
const FIRST_STEP: f64 = 0.05;

/// Outcome of one step's optimization.
#[derive(Debug, Clone, serde::Serialize)]
pub struct StepStats {
    /// Harmonic degree of the step.
    pub degree: usize,
    /// Penalty weight λ.
    pub lambda: f64,
    /// Iterations accepted.
    pub iterations: usize,
    /// Objective evaluations.
    pub evaluations: usize,
    /// Trial steps refused because the sample triangulation folded.
    pub fold_rejections: usize,
    /// E at c = 0 (data term only: the step starts at the identity).
    pub start: f64,
    /// Feature term at the end.
    pub data: f64,
    /// E at the end.
    pub value: f64,
}

/// Minimizes the step's objective from c = 0; returns the coefficients, final images and stats.
/// `tol` is the relative decrease below which it stops (after 3 such iterations in a row);
/// `max_iter` the iteration cap.
pub fn minimize(
    prob: &mut StepProblem,
    max_iter: usize,
    tol: f64,
    lambda: f64,
    degree: usize,
) -> (Vec<f64>, Vec<[f64; 3]>, StepStats) {
    let nb = prob.nb;
    let mut c = vec![0.0; nb];
    let mut cur: Evaluation = prob.eval(&c, true);
    let mut stats = StepStats {
        degree,
        lambda,
        iterations: 0,
        evaluations: 1,
        fold_rejections: 0,
        start: cur.value,
        data: cur.data,
        value: cur.value,
    };
    let mut s_hist: Vec<Vec<f64>> = Vec::new();
    let mut y_hist: Vec<Vec<f64>> = Vec::new();
    let mut stalls = 0;
    let dotv = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    for it in 0..max_iter {
        // Two-loop recursion: d = −H ∇E.
        let mut q = cur.grad.clone();
        let k = s_hist.len();
        let mut alpha = vec![0.0; k];
        for i in (0..k).rev() {
            let rho = 1.0 / dotv(&y_hist[i], &s_hist[i]);
            alpha[i] = rho * dotv(&s_hist[i], &q);
            for (qj, yj) in q.iter_mut().zip(&y_hist[i]) {
                *qj -= alpha[i] * yj;
            }
        }
        let gamma = if k > 0 {
            dotv(&s_hist[k - 1], &y_hist[k - 1]) / dotv(&y_hist[k - 1], &y_hist[k - 1])
        } else {
            1.0
        };
        for qj in q.iter_mut() {
            *qj *= gamma;
        }
        for i in 0..k {
            let rho = 1.0 / dotv(&y_hist[i], &s_hist[i]);
            let beta = rho * dotv(&y_hist[i], &q);
            for (qj, sj) in q.iter_mut().zip(&s_hist[i]) {
                *qj += (alpha[i] - beta) * sj;
            }
        }
        let mut d: Vec<f64> = q.iter().map(|x| -x).collect();
        let mut slope = dotv(&d, &cur.grad);
        if slope >= 0.0 || !slope.is_finite() {
            d = cur.grad.iter().map(|x| -x).collect();
            slope = dotv(&d, &cur.grad);
            s_hist.clear();
            y_hist.clear();
        }
        if slope == 0.0 {
            break;
        }
        let mut t = 1.0;
        if it == 0 || k == 0 {
            // Scale so that the largest sample displacement is FIRST_STEP.
            let disp = max_displacement(prob, &d);
            if disp > 0.0 {
                t = FIRST_STEP / disp;
            }
        }
        let mut accepted = None;
        for _ in 0..MAX_HALVINGS {
            let trial: Vec<f64> = c.iter().zip(&d).map(|(ci, di)| ci + t * di).collect();
            let ev = prob.eval(&trial, true);
            stats.evaluations += 1;
            if ev.folds > 0 {
                stats.fold_rejections += 1;
            } else if ev.value.is_finite() && ev.value <= cur.value + ARMIJO * t * slope {
                accepted = Some((trial, ev));
                break;
            }
            t *= 0.5;
        }
        let Some((trial, ev)) = accepted else {
            break;
        };
        let s: Vec<f64> = trial.iter().zip(&c).map(|(a, b)| a - b).collect();
        let y: Vec<f64> = ev.grad.iter().zip(&cur.grad).map(|(a, b)| a - b).collect();
        let rel = (cur.value - ev.value) / cur.value.abs().max(1e-300);
        if dotv(&s, &y) > 1e-12 * dotv(&y, &y).sqrt() * dotv(&s, &s).sqrt() {
            s_hist.push(s);
            y_hist.push(y);
            if s_hist.len() > MEMORY {
                s_hist.remove(0);
                y_hist.remove(0);
            }
        }
        c = trial;
        cur = ev;
        stats.iterations += 1;
        if rel < tol {
            stalls += 1;
            if stalls >= 3 {
                break;
            }
        } else {
            stalls = 0;
        }
    }
    stats.data = cur.data;
    stats.value = cur.value;
    (c, cur.images, stats)
}

/// Largest |Σ_j d_j e_j(p_v)| over the samples.
fn max_displacement(prob: &StepProblem, d: &[f64]) -> f64 {
    let mut m = 0.0f64;
    for v in 0..prob.base.len() {
        let disp = prob.displacement(v, d);
        m = m.max((disp[0] * disp[0] + disp[1] * disp[1] + disp[2] * disp[2]).sqrt());
    }
    m
}
