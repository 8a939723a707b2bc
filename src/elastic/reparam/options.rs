//! The options of the search over reparametrizations and its records.

use super::ElasticError;
use crate::procrustes::Group;
use crate::register::warp::Warp;
use serde::{Deserialize, Serialize};

type V3 = [f64; 3];

/// One step of the coarse-to-fine schedule: the K level the step is solved on and the highest
/// spherical-harmonic degree of its fields.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReparamStep {
    /// K level of the samples (capped at the shapes' level).
    pub level: u32,
    /// Highest harmonic degree L (2L(L+2) coefficients, 1 to 16), or 0 for a free-form step:
    /// every point of the level moves in its tangent plane (3 #N unknowns, a Dirichlet term
    /// `λ Σ_edges |d_i − d_j|²` on the displacements), the finer points following by the
    /// displacement prolongated as in `super::multilevel::prolong`.
    pub degree: usize,
}

/// Options of [`srnf_reparametrize`](super::srnf_reparametrize).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ReparamOptions {
    /// The steps, coarse to fine (default: degree 4 on K level 3, 8 on level 4, 8 on level 5,
    /// then free-form steps on levels 4 and 5; levels above the shapes' are solved at the
    /// shapes' level).
    pub schedule: Vec<ReparamStep>,
    /// Weight λ of the Dirichlet penalty `Σ_j l_j(l_j + 1) c_j²` of every step (default 1e-5,
    /// against squared distances of 1e-3–1: it only settles directions the data leave free).
    pub lambda: f64,
    /// L-BFGS iterations per step at most (default 200).
    pub max_iterations: usize,
    /// A step stops when the objective fell by less than this, relative, 3 iterations in a
    /// row (default 1e-6).
    pub tolerance: f64,
    /// Group of the rotation O in space (default O(3), as the SRNF distance's).
    pub group: Group,
}

impl Default for ReparamOptions {
    fn default() -> Self {
        ReparamOptions {
            schedule: vec![
                ReparamStep {
                    level: 3,
                    degree: 4,
                },
                ReparamStep {
                    level: 4,
                    degree: 8,
                },
                ReparamStep {
                    level: 5,
                    degree: 8,
                },
                ReparamStep {
                    level: 4,
                    degree: 0,
                },
                ReparamStep {
                    level: 5,
                    degree: 0,
                },
            ],
            lambda: 1e-5,
            max_iterations: 200,
            tolerance: 1e-6,
            group: Group::default(),
        }
    }
}

impl ReparamOptions {
    /// Checks every option.
    pub(crate) fn check(&self) -> Result<(), ElasticError> {
        use crate::options::require;
        require(
            !self.schedule.is_empty(),
            "schedule",
            "[]",
            "at least one step",
        )?;
        for s in &self.schedule {
            require(
                s.degree <= 16,
                "degree",
                s.degree,
                "between 1 and 16, or 0 for a free-form step",
            )?;
            require(
                s.level <= crate::sphere::icosphere::MAX_LEVEL,
                "level",
                s.level,
                "at most the icosphere's largest level",
            )?;
        }
        require(
            self.lambda >= 0.0 && self.lambda.is_finite(),
            "lambda",
            self.lambda,
            "finite and ≥ 0",
        )?;
        require(
            self.max_iterations >= 1,
            "max_iterations",
            self.max_iterations,
            "at least 1",
        )?;
        require(
            self.tolerance > 0.0 && self.tolerance.is_finite(),
            "tolerance",
            self.tolerance,
            "finite and > 0",
        )?;
        Ok(())
    }
}

/// Statistics of one step of the search.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReparamStepStats {
    /// K level of the samples.
    pub level: u32,
    /// Harmonic degree.
    pub degree: usize,
    /// L-BFGS iterations accepted.
    pub iterations: usize,
    /// Objective evaluations.
    pub evaluations: usize,
    /// Trials refused because a face of the samples' triangulation turned over.
    pub flip_rejections: usize,
    /// Faces of the samples' triangulation already turned over at the step's start (a warp
    /// flip-free on a finer level can turn a coarser level's triangle over); exempt from the
    /// flip test, which refuses only new ones.
    pub turned_at_start: usize,
    /// Halvings of the accepted step for flips on the finest K.
    pub fine_halvings: usize,
    /// Squared distance on the step's level at its start and end (penalty excluded).
    pub start: f64,
    /// See `start`.
    pub end: f64,
}

/// Distortion of the warp γ on K: the log ratio of the spherical area of every warped face to
/// its own.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct WarpDistortion {
    /// Mean |ln(area(γ(f)) / area(f))| over K's faces.
    pub mean_abs_log_area: f64,
    /// Largest |ln(area(γ(f)) / area(f))|.
    pub max_abs_log_area: f64,
    /// Largest arc (radians) a point of K moved.
    pub max_displacement: f64,
    /// Faces of K turned over by γ (exact test): 0.
    pub flips: usize,
}

/// The result of [`srnf_reparametrize`](super::srnf_reparametrize).
#[derive(Debug, Clone, Serialize)]
pub struct Reparametrization {
    /// SRNF distance before the search (γ the identity, unit-area fields, best rotation).
    pub distance_before: f64,
    /// SRNF distance of A and B ∘ γ (full K level, the residual form).
    pub distance: f64,
    /// The rotation O applied to B ∘ γ.
    pub rotation: [[f64; 3]; 3],
    /// The harmonic steps of γ (first applied first); a free-form step is in `targets` only.
    pub warp: Warp,
    /// γ(k_v) for every point of K (#K by 3): where B's old sphere map is sampled.
    pub targets: Vec<V3>,
    /// B ∘ γ over K (#K by 3, B's positions not rotated): B remeshed through its new map.
    pub resampled: Vec<V3>,
    /// B's new sphere map `γ⁻¹ ∘ φ_B` at B's vertices (#V_B by 3).
    pub sphere: Vec<V3>,
    /// B's spherical triangles turned over by the new sphere map (exact test; the piecewise
    /// linear inverse of γ on K may turn a thin triangle of B that γ itself keeps).
    pub sphere_flips: usize,
    /// Distortion of γ on K.
    pub distortion: WarpDistortion,
    /// One record per step of the schedule.
    pub steps: Vec<ReparamStepStats>,
    /// Wall time, seconds.
    pub time_s: f64,
}

/// What a distance, geodesic or mean reports of a reparametrization.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ReparamSummary {
    /// SRNF distance before the search.
    pub distance_before: f64,
    /// SRNF distance after it.
    pub distance: f64,
    /// Distortion of γ on K.
    pub distortion: WarpDistortion,
    /// B's triangles turned over by its new sphere map.
    pub sphere_flips: usize,
    /// Seconds.
    pub time_s: f64,
}

impl Reparametrization {
    /// The summary of the record.
    pub(crate) fn summary(&self) -> ReparamSummary {
        ReparamSummary {
            distance_before: self.distance_before,
            distance: self.distance,
            distortion: self.distortion,
            sphere_flips: self.sphere_flips,
            time_s: self.time_s,
        }
    }
}
