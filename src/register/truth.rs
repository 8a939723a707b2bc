//! Ground-truth scoring of a registration for surfaces that share one connectivity (pose
//! families): vertex i of A corresponds to vertex i of B. For scoring only; the registration
//! itself never reads indices across meshes.
//!
//! For A's vertex i with sphere point s_A,i, the map sends it to x̂_i = φ_B'(s_A,i), the point of
//! B whose registered sphere point is s_A,i (located in B's registered sphere, barycentric
//! interpolation of B's positions); the truth is X_B,i. The error is
//! mean_i |x̂_i − X_B,i| / √area(B) (each A vertex counts once), and the fraction of A's vertices
//! within 0.025 √area(B).

use super::RegisterError;
use crate::align::truth::check_same_connectivity;
use crate::mesh::geometry::{norm, sub, surface_area};
use crate::mesh::Mesh;
use crate::remesh::locate::{Location, SphereLocator};
use crate::remesh::{interpolate, ParametrizedSurface};
use serde::Serialize;

/// Threshold of [`Score::within`], relative to √area(B).
pub(crate) const WITHIN: f64 = 0.025;

/// Correspondence error of one map of B.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Score {
    /// Mean over A's vertices of |x̂ − x| / √area(B).
    pub mean: f64,
    /// Median of the same.
    pub median: f64,
    /// Fraction of A's vertices with error ≤ `WITHIN`.
    pub within: f64,
}

/// Scores B's sphere points `b_sphere` (B's order and faces) against the ground truth.
pub fn score(
    a: &ParametrizedSurface,
    b: &ParametrizedSurface,
    b_sphere: &[[f64; 3]],
) -> Result<Score, RegisterError> {
    check_same_connectivity(a, b)?;
    let sm = Mesh::new(b_sphere.to_vec(), b.surface.faces().to_vec())
        .map_err(crate::remesh::RemeshError::from)?;
    let loc = SphereLocator::new(&sm)?;
    let (locs, _) = loc.locate_all(a.locator.points());
    let scale = surface_area(&b.surface).sqrt();
    let bp = b.surface.positions();
    Ok(score_located(&locs, b.surface.faces(), bp, scale))
}

/// The score of located points: point i, located in `locs[i]` on the surface (`faces`,
/// `positions`), against that surface's vertex i, the distances divided by `scale`.
fn score_located(
    locs: &[Location],
    faces: &[[u32; 3]],
    positions: &[[f64; 3]],
    scale: f64,
) -> Score {
    let mut errs: Vec<f64> = locs
        .iter()
        .enumerate()
        .map(|(i, l)| norm(sub(interpolate(l, faces, positions), positions[i])) / scale)
        .collect();
    let n = errs.len().max(1) as f64;
    let mean = errs.iter().sum::<f64>() / n;
    let within = errs.iter().filter(|&&e| e <= WITHIN).count() as f64 / n;
    errs.sort_by(f64::total_cmp);
    let median = errs.get(errs.len() / 2).copied().unwrap_or(0.0);
    Score {
        mean,
        median,
        within,
    }
}

/// The forward error of B's sphere points `b_sphere` (any points, valid map or not): B's vertex
/// i at b_sphere\[i\] is located on A's sphere, giving a point of A; the error is its distance to
/// A's vertex i over √area(A). Needs no bijective map, so it also scores raw warp targets.
pub(crate) fn forward_score(
    a: &ParametrizedSurface,
    b: &ParametrizedSurface,
    b_sphere: &[[f64; 3]],
) -> Result<Score, RegisterError> {
    check_same_connectivity(a, b)?;
    let (locs, _) = a.locator.locate_all(b_sphere);
    let scale = surface_area(&a.surface).sqrt();
    let ap = a.surface.positions();
    Ok(score_located(&locs, a.surface.faces(), ap, scale))
}

/// The ground-truth scores of a registration of B onto A (surfaces of one connectivity).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct GroundTruth {
    /// B's own parametrization, unrotated.
    pub identity: Score,
    /// The rigid stage's rotation R alone.
    pub rigid: Score,
    /// The registered map.
    pub registered: Score,
    /// Forward error (`forward_score`) of the warp's raw targets ψ(R s_B): with
    /// `forward_registered`, what the bijective final step keeps of the warp.
    pub forward_targets: Score,
    /// Forward error of the registered map.
    pub forward_registered: Score,
}

/// Scores the identity, the rigid rotation and the registered map `r` of B onto A against the
/// ground truth (A and B of one connectivity, else an error).
pub fn ground_truth(
    a: &ParametrizedSurface,
    b: &ParametrizedSurface,
    r: &super::Registration,
) -> Result<GroundTruth, RegisterError> {
    let id = b.locator.points();
    let rigid: Vec<[f64; 3]> = id
        .iter()
        .map(|p| crate::sphere::rotation::mat_vec(&r.rotation, *p))
        .collect();
    Ok(GroundTruth {
        identity: score(a, b, id)?,
        rigid: score(a, b, &rigid)?,
        registered: score(a, b, &r.sphere)?,
        forward_targets: forward_score(a, b, &r.targets)?,
        forward_registered: forward_score(a, b, &r.sphere)?,
    })
}
