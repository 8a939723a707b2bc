//! Ground-truth evaluation of an alignment for two surfaces with identical connectivity (pose
//! families): vertex i of A corresponds to vertex i of B, so the true image of any point of A is
//! known.
//!
//! For a K vertex v, φ_A(v) lies in face f of A with barycentric coordinates λ; its true image on
//! B is Σ λ_i X_B\[f_i\] (the same face of B). The aligned parametrization sends v to φ_B(Rᵀv).
//! The correspondence error of R is the mean over K of |φ_B(Rᵀv) − Σ λ_i X_B\[f_i\]|, divided by
//! √(area of B) so that it does not depend on the size of the surface.
//!
//! Oracle rotation: the rotation that best maps B's sphere points onto A's for corresponding
//! vertices, R_o = argmax_R Σ_i w_i ⟨s_A,i, R s_B,i⟩ over SO(3) (Kabsch, with w_i the vertex area
//! of A, a third of the incident face areas), i.e. the least-squares best rotation given the
//! ground truth; then R_o s_B,i ≈ s_A,i and φ_B(R_oᵀ s_A,i) ≈ X_B,i.

use super::AlignError;
use crate::mesh::geometry::{norm, sub, surface_area, triangle_area};
use crate::procrustes::{orthogonal_fit, Group};
use crate::remesh::{interpolate, ParametrizedSurface, RemeshError};
use crate::sphere::rotation::{mat_t_vec, Mat3};

/// Checks that A and B have the same faces (hence the same vertex correspondence).
pub(crate) fn check_same_connectivity(
    a: &ParametrizedSurface,
    b: &ParametrizedSurface,
) -> Result<(), AlignError> {
    crate::remesh::check_pair(&a.surface, &b.surface).map_err(|e| match e {
        RemeshError::FaceMismatch {
            face,
            surface,
            sphere,
        } => AlignError::NotSameConnectivity {
            face,
            a: surface,
            b: sphere,
        },
        other => AlignError::Remesh(other),
    })
}

/// Mean correspondence error of rotation `r` over the K vertices `k`, relative to √(area B).
pub fn correspondence_error(
    a: &ParametrizedSurface,
    b: &ParametrizedSurface,
    k: &[[f64; 3]],
    r: &Mat3,
) -> Result<f64, AlignError> {
    Ok(correspondence_errors(a, b, k, std::slice::from_ref(r))?[0])
}

/// [`correspondence_error`] of several rotations: the true images of φ_A(K) are located once.
pub(crate) fn correspondence_errors(
    a: &ParametrizedSurface,
    b: &ParametrizedSurface,
    k: &[[f64; 3]],
    rotations: &[Mat3],
) -> Result<Vec<f64>, AlignError> {
    check_same_connectivity(a, b)?;
    let scale = surface_area(&b.surface).sqrt();
    let (la, _) = a.locator.locate_all(k);
    let truth: Vec<[f64; 3]> = la
        .iter()
        .map(|l| interpolate(l, b.surface.faces(), b.surface.positions()))
        .collect();
    rotations
        .iter()
        .map(|r| {
            let q: Vec<[f64; 3]> = k.iter().map(|v| mat_t_vec(r, *v)).collect();
            let (lb, _) = b.locator.locate_all(&q);
            // Per-point errors summed in order: independent of the thread count.
            let sum: f64 = lb
                .iter()
                .zip(&truth)
                .map(|(l, t)| norm(sub(b.position(l), *t)))
                .sum();
            Ok(sum / k.len().max(1) as f64 / scale)
        })
        .collect()
}

/// The oracle rotation (see the module documentation).
pub fn oracle_rotation(
    a: &ParametrizedSurface,
    b: &ParametrizedSurface,
) -> Result<Mat3, AlignError> {
    check_same_connectivity(a, b)?;
    let pa = a.surface.positions();
    let mut w = vec![0.0; pa.len()];
    for f in a.surface.faces() {
        let ar = triangle_area(pa[f[0] as usize], pa[f[1] as usize], pa[f[2] as usize]) / 3.0;
        for &v in f {
            w[v as usize] += ar;
        }
    }
    let (sa, sb) = (a.locator.points(), b.locator.points());
    let mut m = [[0.0; 3]; 3];
    for i in 0..sa.len() {
        for r in 0..3 {
            for c in 0..3 {
                m[r][c] += w[i] * sa[i][r] * sb[i][c];
            }
        }
    }
    Ok(orthogonal_fit(&m, Group::SO3)?.rotation)
}

/// The ground-truth evaluation of an alignment of B to A for surfaces sharing one connectivity
/// ([`ground_truth`]).
#[derive(Debug, Clone, serde::Serialize)]
pub struct GroundTruth {
    /// Mean correspondence error / √(area B) of the identity rotation.
    pub identity_error: f64,
    /// ... of the aligned rotation R̂.
    pub aligned_error: f64,
    /// ... of the oracle rotation.
    pub oracle_error: f64,
    /// `aligned_error / oracle_error`.
    pub aligned_over_oracle: f64,
    /// H at the oracle rotation (compare with the result's `h`: lower means the search missed
    /// the oracle's basin; higher means the normal fields genuinely match better at R̂).
    pub oracle_h: f64,
    /// The oracle rotation (rows).
    pub oracle_rotation: Mat3,
    /// Angle between R̂ and the oracle rotation, degrees.
    pub aligned_vs_oracle_deg: f64,
}

/// Scores the alignment `result` of `b` to `a` (computed against `target`, A's side on K)
/// against the known vertex correspondence: correspondence errors of the identity, of R̂ and of
/// the oracle rotation over K, and H at the oracle. A and B must share their faces
/// ([`AlignError::NotSameConnectivity`]).
pub fn ground_truth(
    a: &ParametrizedSurface,
    b: &ParametrizedSurface,
    target: &super::AlignTarget,
    result: &super::AlignResult,
) -> Result<GroundTruth, AlignError> {
    let oracle = oracle_rotation(a, b)?;
    let errors = correspondence_errors(
        a,
        b,
        &target.k,
        &[crate::sphere::rotation::IDENTITY, result.rotation, oracle],
    )?;
    let oracle_h = super::objective::Evaluator::new(
        &target.normals,
        &target.k,
        b,
        result.options.normals,
        result.options.group,
    )
    .eval(&oracle, false)?
    .h;
    Ok(GroundTruth {
        identity_error: errors[0],
        aligned_error: errors[1],
        oracle_error: errors[2],
        aligned_over_oracle: errors[1] / errors[2],
        oracle_h,
        oracle_rotation: oracle,
        aligned_vs_oracle_deg: crate::sphere::rotation::rotation_distance(
            &result.rotation,
            &oracle,
        )
        .to_degrees(),
    })
}
