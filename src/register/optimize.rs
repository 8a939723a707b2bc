//! L-BFGS (Nocedal 1980; Liu & Nocedal 1989, two-loop recursion) on the coefficients of one warp
//! step, with a backtracking Armijo line search that also refuses any trial whose warped sample
//! triangulation has a fold (a face not strictly positive by the exact orientation test), so every
//! accepted step of the warp is fold-free on the samples. H0 is the scaling
//! `⟨s, y⟩/⟨y, y⟩` of the newest pair (Nocedal & Wright, "Numerical Optimization", (7.20)); the
//! memory, recursion and restart are [`crate::optim::lbfgs`].

use super::objective::{Evaluation, FeatureField, StepProblem};
use super::warp::{Step, Warp};
use super::{RegisterOptions, StepSpec};
use crate::optim::lbfgs::{armijo, backtrack, Memory};
use crate::optim::vector::field_dot;
use crate::progress::Progress;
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
pub(crate) fn minimize(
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
    let mut mem: Memory<f64> = Memory::new(MEMORY);
    let mut stalls = 0;
    for it in 0..max_iter {
        // Two-loop recursion: d = −H ∇E, H0 = γ I with γ = ⟨s, y⟩/⟨y, y⟩ of the newest pair.
        let k = mem.len();
        let h0 = |m: &Memory<f64>, q: &[f64]| -> Vec<f64> {
            let gamma = match m.last() {
                Some((s, y)) => field_dot(s, y) / field_dot(y, y),
                None => 1.0,
            };
            q.iter().map(|x| x * gamma).collect()
        };
        let (d, slope) = mem.descent(&cur.grad, h0, |r| r.iter().map(|x| -x).collect());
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
        let accepted = backtrack(t, MAX_HALVINGS, |t| {
            let trial: Vec<f64> = c.iter().zip(&d).map(|(ci, di)| ci + t * di).collect();
            let ev = prob.eval(&trial, true);
            stats.evaluations += 1;
            if ev.folds > 0 {
                stats.fold_rejections += 1;
                None
            } else {
                armijo(cur.value, ev.value, t, slope).then_some((trial, ev))
            }
        });
        let Some((_, (trial, ev))) = accepted else {
            break;
        };
        let rel = (cur.value - ev.value) / cur.value.abs().max(1e-300);
        mem.offer_step(&trial, &c, &ev.grad, &cur.grad);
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

/// The warp optimization of a schedule: the warp, per-step stats, the feature mismatch before
/// and after.
#[derive(Clone)]
pub(crate) struct WarpRun {
    pub warp: Warp,
    pub steps: Vec<StepStats>,
    pub before: f64,
    pub after: f64,
}

/// Runs `schedule` on the samples `k` (positions + faces) against A's `field`, `target` being
/// B's features at the samples.
pub(crate) fn run_schedule(
    field: &FeatureField,
    k_pts: &[[f64; 3]],
    k_faces: &[[u32; 3]],
    target: &[f64],
    schedule: &[StepSpec],
    opts: &RegisterOptions,
    progress: &dyn Progress,
) -> WarpRun {
    let n = k_pts.len();
    let weights = vec![1.0 / n as f64; n];
    let mut base = k_pts.to_vec();
    let mut hints: Vec<u32> = base.iter().map(|&p| field.locator.locate(p).face).collect();
    let mut warp = Warp::default();
    let mut steps = Vec::new();
    let mut before = None;
    let mut after = 0.0;
    for (i, spec) in schedule.iter().enumerate() {
        let mut prob = StepProblem::new(
            field,
            base.clone(),
            k_faces,
            spec.degree,
            spec.lambda,
            opts.barrier,
            target,
            &weights,
            hints.clone(),
        );
        let (c, images, st) = minimize(
            &mut prob,
            opts.max_iterations,
            opts.tol,
            spec.lambda,
            spec.degree,
        );
        before.get_or_insert(st.start);
        after = st.data;
        hints = prob.hints.clone();
        base = images;
        warp.steps.push(Step {
            degree: spec.degree,
            coeffs: c,
        });
        steps.push(st);
        progress.advance(i as u64 + 1);
    }
    WarpRun {
        warp,
        steps,
        before: before.unwrap_or(0.0),
        after,
    }
}
