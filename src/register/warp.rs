//! The warp of the sphere: a composition ψ = ψ_S ∘ … ∘ ψ_1 of small steps, each
//! ψ_k(p) = normalize(p + Σ_j c_kj e_j(p)) with e_j the unit tangent fields of spherical-harmonic
//! degree ≤ L_k (`super::harmonics`).
//!
//! Composing small smooth steps instead of one large displacement follows Kurtek et al. (IEEE TMI
//! 2011, section III-B: the reparametrization is updated by γ ← γ ∘ (id + ε v) with v in the span
//! of harmonic gradient fields) and Spherical Demons (B. T. T. Yeo, M. R. Sabuncu, T. Vercauteren,
//! N. Ayache, B. Fischl & P. Golland, IEEE TMI 2010): each step is close to the identity, so its
//! Jacobian stays positive where a single large field would fold, and the composition reaches
//! large deformations (a leg swinging by 30°) that one smooth field of low degree cannot.
//! A step with |∇v| < 1 everywhere is a diffeomorphism; the optimizer checks folds on the
//! sample triangulation (exact orientation test) and the final projection (`super::project`)
//! makes the map of B's vertices bijective whatever the warp does between samples.

use super::harmonics::fields_into;
use rayon::prelude::*;
use serde::Serialize;

/// One step of the warp: harmonic degree and the 2L(L+2) field coefficients.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Step {
    /// Highest spherical-harmonic degree L of the step's fields.
    pub degree: usize,
    /// Coefficients c_j of the fields, in the order of the harmonics' tangent fields e_j (degree by degree, as the harmonics module lists them).
    pub coeffs: Vec<f64>,
}

/// ψ_k(p) for one step.
#[inline]
pub(crate) fn step_apply(step: &Step, p: [f64; 3], scratch: &mut Scratch) -> [f64; 3] {
    fields_into(
        step.degree,
        p,
        &mut scratch.e,
        &mut scratch.y,
        &mut scratch.g,
    );
    let mut q = p;
    for (c, e) in step.coeffs.iter().zip(&scratch.e) {
        q[0] += c * e[0];
        q[1] += c * e[1];
        q[2] += c * e[2];
    }
    normalize(q)
}

/// Unit vector along q (q is p plus a tangent vector, so |q| ≥ 1 and never 0).
#[inline]
pub(crate) fn normalize(q: [f64; 3]) -> [f64; 3] {
    let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2]).sqrt();
    [q[0] / n, q[1] / n, q[2] / n]
}

/// Scratch buffers for evaluating tangent fields.
#[derive(Debug, Default, Clone)]
pub(crate) struct Scratch {
    /// Fields.
    pub e: Vec<[f64; 3]>,
    /// Harmonic values.
    pub y: Vec<f64>,
    /// Harmonic gradients.
    pub g: Vec<[f64; 3]>,
}

/// The composed warp ψ = ψ_S ∘ … ∘ ψ_1 (steps in the order they are applied).
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Warp {
    /// The steps, first applied first.
    pub steps: Vec<Step>,
}

impl Warp {
    /// ψ(p).
    pub fn apply(&self, p: [f64; 3]) -> [f64; 3] {
        let mut s = Scratch::default();
        self.steps.iter().fold(p, |q, st| step_apply(st, q, &mut s))
    }

    /// ψ at every point, in parallel (each point independently: no thread-count dependence).
    pub fn apply_all(&self, pts: &[[f64; 3]]) -> Vec<[f64; 3]> {
        pts.par_iter()
            .map_init(Scratch::default, |s, &p| {
                self.steps.iter().fold(p, |q, st| step_apply(st, q, s))
            })
            .collect()
    }
}
