//! Spectral refinement of a registration: ZoomOut's functional-map upsampling, carried out by
//! bijective warps of the sphere instead of vertex-to-vertex nearest neighbours.
//!
//! ZoomOut (Melzi, Ren, Rodolà, Sharma, Wonka & Ovsjanikov, "ZoomOut: spectral upsampling for
//! efficient shape correspondence", SIGGRAPH Asia 2019) alternates, for k = k₀, k₀ + s, …:
//! (1) the functional map C_k = Φ_B,kᵀ M_B Π Φ_A,k of the current point map Π (B → A), the
//! least-squares fit Π Φ_A,k ≈ Φ_B,k C_k; (2) the point map that sends every vertex i of B to
//! argmin_q ‖Φ_A,k(q) − (Φ_B,k C_k)_i‖. Here step (2) is a warp step of the sphere
//! ([`super::objective::StepProblem`] with A's first k eigenfunctions as the feature field and
//! the rows of Φ_B,k C_k as B's features): the same spectral-embedding distance, minimized over
//! a smooth, fold-refusing family (tangent fields of spherical harmonics of the stage's degree)
//! instead of over A's vertices, so the point map stays continuous and bijective and is not
//! quantized to A's vertex spacing.
//!
//! The samples are those of the warp (the vertices of an icosphere on B's aligned sphere), each
//! weighted by B's surface area per sphere area where it lies, so the sum is the surface
//! integral over B; the functional maps are fitted over B's vertices (lumped areas). Both
//! embeddings are scaled by √(4π / k) (the eigenvectors are M-orthonormal on
//! the surface scaled to area 4π, so a row has mean square norm k / 4π): every stage's data
//! term is of order one whatever k, and one penalty weight serves all stages.
//!
//! Cost per stage: C_k is one pass over B's vertices (k² multiply-adds each, 100² at the last
//! stage, 0.08 Gflop at 8k vertices); an evaluation of the warp step is #S × (2L(L+2) × 12 +
//! 6k) flops over the #S samples (2,562 at level 4: 18 Mflop at L = 16) and reads the
//! precomputed fields, #S × 2L(L+2) × 24 bytes (35 MB at L = 16, the bound: memory traffic);
//! L-BFGS takes up to `max_iterations` of them.

use super::features::Spectrum;
use super::objective::{FeatureField, StepProblem};
use super::optimize::{minimize, StepStats};
use super::warp::{Step, Warp};
use crate::progress::Progress;
use crate::remesh::locate::{Location, SphereLocator};
use crate::sphere::rotation::{mat_t_vec, Mat3};
use crate::sphere::spherical::signed_area;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// One stage of the spectral refinement: eigenpairs k, warp degree L, penalty λ.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpectralStep {
    /// Eigenfunctions of each surface in the functional map (k ≤ the registration's eigenpairs).
    pub k: usize,
    /// Highest spherical-harmonic degree of the stage's warp step.
    pub degree: usize,
    /// Penalty weight λ of Σ l(l+1) c².
    pub lambda: f64,
}

/// The first `k` eigenfunctions of `spec` at every vertex, scaled by √(4π / k): #V rows of k
/// values, row-major.
pub(crate) fn embedding(spec: &Spectrum, k: usize) -> Vec<f64> {
    let nv = spec.mass.len();
    let k = k.min(spec.vectors.len());
    let s = (4.0 * std::f64::consts::PI / k.max(1) as f64).sqrt();
    let mut out = vec![0.0; nv * k];
    for (m, phi) in spec.vectors.iter().take(k).enumerate() {
        for i in 0..nv {
            out[i * k + m] = s * phi[i];
        }
    }
    out
}

/// A's scaled embedding (`emb_a`, #V_A × k) interpolated at every direction of `images` (one per
/// vertex of B) in A's map: Π Φ_A,k, #V_B × k.
pub(crate) fn pulled_back(
    emb_a: &[f64],
    k: usize,
    locator: &SphereLocator,
    images: &[[f64; 3]],
) -> Vec<f64> {
    let faces = locator.faces();
    images
        .par_iter()
        .flat_map_iter(|&p| {
            let loc = locator.locate(p);
            let t = faces[loc.face as usize];
            (0..k).map(move |m| {
                (0..3)
                    .map(|c| loc.bary[c] * emb_a[t[c] as usize * k + m])
                    .sum::<f64>()
            })
        })
        .collect()
}

/// The functional map C = Φ_B,kᵀ M_B P (k × k, row-major; P = Π Φ_A,k from [`pulled_back`],
/// `emb_b` B's scaled embedding) and B's features Φ_B,k C (#V_B × k): the least-squares fit of
/// P in B's first k eigenfunctions, both in the scaled units.
pub(crate) fn functional_map(
    emb_b: &[f64],
    mass_b: &[f64],
    p: &[f64],
    k: usize,
) -> (Vec<f64>, Vec<f64>) {
    let nv = mass_b.len();
    // The scaled embedding is orthonormal for the inner product (k / 4π) Σ_i m_i x_i y_i.
    let w = k as f64 / (4.0 * std::f64::consts::PI);
    let chunks: Vec<Vec<f64>> = (0..nv.div_ceil(CHUNK))
        .into_par_iter()
        .map(|ch| {
            let mut c = vec![0.0; k * k];
            for i in ch * CHUNK..((ch + 1) * CHUNK).min(nv) {
                let m = w * mass_b[i];
                let (b, a) = (&emb_b[i * k..][..k], &p[i * k..][..k]);
                for r in 0..k {
                    let br = m * b[r];
                    for (cv, av) in c[r * k..][..k].iter_mut().zip(a) {
                        *cv += br * av;
                    }
                }
            }
            c
        })
        .collect();
    let mut c = vec![0.0; k * k];
    for part in chunks {
        for (x, y) in c.iter_mut().zip(&part) {
            *x += y;
        }
    }
    let target: Vec<f64> = (0..nv)
        .into_par_iter()
        .flat_map_iter(|i| {
            let b = &emb_b[i * k..][..k];
            let c = &c;
            (0..k).map(move |col| (0..k).map(|r| b[r] * c[r * k + col]).sum::<f64>())
        })
        .collect();
    (c, target)
}

/// Points per chunk of the fixed-order sums (fixed, so rounding does not depend on threads).
const CHUNK: usize = 256;

/// What the refinement needs of the two surfaces and of the samples.
pub(crate) struct SpectralPair<'a> {
    /// A's eigenpairs.
    pub a: &'a Spectrum,
    /// A's parametrization (where B's images are located).
    pub locator: &'a SphereLocator,
    /// B's eigenpairs.
    pub b: &'a Spectrum,
    /// B's parametrization.
    pub locator_b: &'a SphereLocator,
}

/// Outcome of the refinement: the warp steps taken (apply after the earlier ones) and their
/// stats.
pub(crate) struct Refinement {
    /// Steps, first applied first.
    pub steps: Vec<Step>,
    /// Per-stage optimizer stats.
    pub stats: Vec<StepStats>,
}

/// Runs the `schedule` after the warp so far. `vertices`: B's vertices on A's sphere under the
/// warp so far (the functional maps are fitted over them); `samples`: the objective's sample
/// points on B's aligned sphere (`rotation` turns B's sphere into that frame) with their
/// triangulation, `images` their images under the warp so far. `mu`: weight of the area
/// barrier; `max_iterations`, `tol`: as the warp's steps ([`super::optimize::minimize`]).
#[allow(clippy::too_many_arguments)]
pub(crate) fn refine(
    pair: &SpectralPair,
    mut vertices: Vec<[f64; 3]>,
    samples: (&[[f64; 3]], &[[u32; 3]]),
    rotation: &Mat3,
    mut images: Vec<[f64; 3]>,
    schedule: &[SpectralStep],
    (mu, max_iterations, tol): (f64, usize, f64),
    progress: &dyn Progress,
) -> Refinement {
    let (points, faces) = samples;
    // Each sample's place in B's map, and B's area per sphere area there as its weight (the
    // sum is then the surface integral over B).
    let locs: Vec<Location> = points
        .par_iter()
        .map(|p| pair.locator_b.locate(mat_t_vec(rotation, *p)))
        .collect();
    let density = area_density(pair.b, pair.locator_b);
    let mut weights: Vec<f64> = locs.iter().map(|l| density[l.face as usize]).collect();
    let total: f64 = weights.iter().sum();
    weights.iter_mut().for_each(|w| *w /= total);
    let fb = pair.locator_b.faces();
    let mut steps = Vec::new();
    let mut stats = Vec::new();
    for (i, st) in schedule.iter().enumerate() {
        let k = st.k.min(pair.a.vectors.len()).min(pair.b.vectors.len());
        let emb_a = embedding(pair.a, k);
        let emb_b = embedding(pair.b, k);
        let p = pulled_back(&emb_a, k, pair.locator, &vertices);
        let (_, fitted) = functional_map(&emb_b, &pair.b.mass, &p, k);
        let target: Vec<f64> = locs
            .par_iter()
            .flat_map_iter(|l| {
                let t = fb[l.face as usize];
                let fitted = &fitted;
                (0..k).map(move |m| {
                    (0..3)
                        .map(|c| l.bary[c] * fitted[t[c] as usize * k + m])
                        .sum::<f64>()
                })
            })
            .collect();
        let field = FeatureField {
            locator: pair.locator,
            values: &emb_a,
            dim: k,
        };
        let hints: Vec<u32> = images
            .par_iter()
            .map(|&q| pair.locator.locate(q).face)
            .collect();
        let mut prob = StepProblem::new(
            &field,
            images.clone(),
            faces,
            st.degree,
            st.lambda,
            mu,
            &target,
            &weights,
            hints,
        );
        let (c, img, s) = minimize(&mut prob, max_iterations, tol, st.lambda, st.degree);
        images = img;
        let step = Step {
            degree: st.degree,
            coeffs: c,
        };
        vertices = Warp {
            steps: vec![step.clone()],
        }
        .apply_all(&vertices);
        steps.push(step);
        stats.push(s);
        progress.advance(i as u64 + 1);
    }
    Refinement { steps, stats }
}

/// B's surface area per spherical area at every face of B's map: the mean over the face's
/// corners of (lumped vertex area) / (a third of the spherical areas of the vertex's faces).
fn area_density(b: &Spectrum, locator: &SphereLocator) -> Vec<f64> {
    let pts = locator.points();
    let faces = locator.faces();
    let mut star = vec![0.0; pts.len()];
    for f in faces {
        let a = signed_area(pts[f[0] as usize], pts[f[1] as usize], pts[f[2] as usize]).abs();
        for &v in f {
            star[v as usize] += a / 3.0;
        }
    }
    faces
        .iter()
        .map(|f| {
            f.iter()
                .map(|&v| b.mass[v as usize] / star[v as usize].max(1e-300))
                .sum::<f64>()
                / 3.0
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use crate::register::test_support::surface;

    #[test]
    fn functional_map_of_the_identity_is_the_identity() {
        use super::{embedding, functional_map, pulled_back};
        use crate::register::features::spectrum;
        // B = A with its own map: every vertex lands on itself, so Π = I and C = Φᵀ M Φ = I (the
        // eigenvectors are M-orthonormal); the fitted features are A's own embedding.
        let mesh = crate::shapes::bumpy_blob(2);
        let (a, sa) = surface(mesh.clone());
        let spec = spectrum(&mesh, 20, 0).unwrap();
        for k in [5, 20] {
            let e = embedding(&spec, k);
            let p = pulled_back(&e, k, &a.locator, &sa);
            let worst_p = p
                .iter()
                .zip(&e)
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f64::max);
            assert!(worst_p < 1e-9, "pull-back through the identity: {worst_p}");
            let (c, fitted) = functional_map(&e, &spec.mass, &p, k);
            for i in 0..k {
                for j in 0..k {
                    let want = if i == j { 1.0 } else { 0.0 };
                    assert!(
                        (c[i * k + j] - want).abs() < 1e-8,
                        "C[{i}][{j}] = {}",
                        c[i * k + j]
                    );
                }
            }
            let worst = fitted
                .iter()
                .zip(&e)
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f64::max);
            assert!(worst < 1e-8, "fitted features: {worst}");
        }
    }
}
