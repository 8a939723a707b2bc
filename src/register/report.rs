//! The record of a registration ([`Registration`]) and its statistics as one serializable
//! report ([`RegisterStats`]): what the command line writes as its stats JSON and the Python
//! module returns as a dict, with the same keys (a contract, see docs/cli.md).

use super::optimize::StepStats;
use super::truth::GroundTruth;
use super::warp::Warp;
use super::{project, untangle, RegisterOptions};
use crate::report::PairFiles;
use crate::sphere::rotation::Mat3;
use serde::Serialize;

/// Score of one rigid candidate.
#[derive(Debug, Clone, Serialize)]
pub struct CandidateScore {
    /// The candidate rotation R (B's aligned points are R s_B).
    pub rotation: Mat3,
    /// Its angle, degrees.
    pub angle_deg: f64,
    /// Feature mismatch at the rotation alone.
    pub rigid: f64,
    /// Objective after the first warp step from it.
    pub first_step: f64,
    /// Where it came from: the rigid stage (`"rigid"`) or the global search of the
    /// signatures' correlation (`"global"`).
    pub source: &'static str,
    /// Feature mismatch after the whole signature warp from it, for the finalists (the
    /// candidates of distinct basins whose first step is within
    /// [`super::RegisterOptions::finalist_ratio`] of the best); `None` otherwise.
    pub warped: Option<f64>,
    /// Spectral-embedding mismatch at the end of the spectral refinement from it (the last
    /// stage's data term), for the finalists when the refinement runs; `None` otherwise.
    pub refined: Option<f64>,
    /// Isometric distortion of the correspondence after the signature warp
    /// (`super::distortion`), for the finalists.
    pub distortion: Option<f64>,
    /// Isometric distortion of the correspondence after the spectral refinement, for the
    /// finalists when the refinement runs.
    pub refined_distortion: Option<f64>,
    /// The decision key of a finalist, D · M: its final distortion times its final data term
    /// (the refined spectral mismatch, or without the refinement the warped signature
    /// mismatch); the lowest wins. `None` for non-finalists.
    pub decision: Option<f64>,
    /// Mean arc (degrees) over B's vertices between this finalist's targets and the winner's:
    /// below [`super::SAME_MAP_DEG`] the two ended at one map; `None` for non-finalists.
    pub arc_to_winner_deg: Option<f64>,
}

/// Seconds per phase of [`super::register`].
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct RegisterTimes {
    /// Rigid stage: A remeshed over K (pairwise only) and the alignment.
    pub align_s: f64,
    /// Eigenpairs and signatures (both surfaces pairwise; B's only with a prepared target).
    pub features_s: f64,
    /// Scoring the rigid candidates by the first warp step.
    pub candidates_s: f64,
    /// The warp schedule from the chosen candidate.
    pub warp_s: f64,
    /// The spectral refinement (`super::spectral`).
    pub spectral_s: f64,
    /// The warp applied to B's vertices and the untangling (or the fallback projection).
    pub untangle_s: f64,
    /// The output check and the log² metrics before and after.
    pub check_s: f64,
}

/// How the bijective map was obtained.
#[derive(Debug, Clone, Serialize)]
pub struct FinalStep {
    /// Faces of B flipped or degenerate at the warped targets (exact test).
    pub target_flips: usize,
    /// The untangling record.
    pub untangle: untangle::UntangleStats,
    /// The fallback projection's record, when the untangling left flips.
    pub projection: Option<project::Projection>,
    /// Whether the spectral refinement's steps were dropped because their targets could not be
    /// untangled and the signature warp's could (the output is then the signature warp's).
    pub spectral_dropped: bool,
    /// Mean arc between the output and the targets, radians.
    pub mean_gap: f64,
    /// Largest arc between the output and the targets, radians.
    pub max_gap: f64,
}

/// Result of [`super::register`].
#[derive(Debug, Clone, Serialize)]
pub struct Registration {
    /// B's registered sphere points (#V_B by 3, unit norm, B's order and faces).
    #[serde(skip)]
    pub sphere: Vec<[f64; 3]>,
    /// The warp's targets ψ(R s_B) (#V_B by 3; a valid map only where they do not flip).
    #[serde(skip)]
    pub targets: Vec<[f64; 3]>,
    /// The rotation R of the rigid stage that the warp starts from.
    pub rotation: Mat3,
    /// Its angle, degrees.
    pub rotation_angle_deg: f64,
    /// Whether R is the rigid stage's own winner.
    pub rigid_winner: bool,
    /// Every screened rigid candidate's score.
    pub candidates: Vec<CandidateScore>,
    /// Whether the runner-up finalist's decision key (D · M) is within
    /// `super::AMBIGUITY_MARGIN` of the winner's: two basins the decision cannot tell apart
    /// (reported, not hidden).
    pub ambiguous: bool,
    /// Isometric distortion D of the output correspondence, B's surface onto A's
    /// (`super::distortion::correspondence_distortion`: area-weighted mean of ln² σ₁ + ln² σ₂
    /// over B's faces, both surfaces at unit area; 0 for an isometry). In the template rounds of
    /// a groupwise registration A is the mean shape.
    pub distortion: f64,
    /// Relative margin of the basin decision, (K₂ − K₁) / K₁ between the runner-up finalist's
    /// decision key K₂ (D · M, [`CandidateScore::decision`]) and the winner's K₁; `None` with a
    /// single finalist.
    pub basin_margin: Option<f64>,
    /// Confidence in the correspondence, in [0, 1] (`super::confidence`): the weaker of the
    /// basin decision's margin and the output's distortion, each mapped linearly between the
    /// levels that the benchmark separates (docs/registration.md). Below
    /// `super::confidence::WARN_BELOW` the result carries a warning.
    pub confidence: f64,
    /// What the caller should know about this result, in words (ambiguous finalists, a final
    /// signature mismatch above [`super::MISMATCH_WARNING`], a confidence below
    /// `super::confidence::WARN_BELOW`); empty when all is well.
    pub warnings: Vec<String>,
    /// The warp ψ.
    pub warp: Warp,
    /// Per warp step.
    pub steps: Vec<StepStats>,
    /// L-BFGS iterations summed over the steps.
    pub iterations: usize,
    /// Feature mismatch over the samples at the rigid alignment.
    pub objective_before: f64,
    /// Feature mismatch over the samples after the warp.
    pub objective_after: f64,
    /// How the bijective map was obtained from the warp's targets.
    pub final_step: FinalStep,
    /// Flipped faces of the output (exact test; always 0).
    pub flips: usize,
    /// Cover degree of the output (Σ signed areas / 4π; 1).
    pub cover_degree: f64,
    /// Symmetric log² energy of B's map before (rigid) and after registration.
    pub log2_before: f64,
    /// See `log2_before`.
    pub log2_after: f64,
    /// Max anisotropy Γ/γ before.
    pub max_anisotropy_before: f64,
    /// Max anisotropy Γ/γ after.
    pub max_anisotropy_after: f64,
    /// Seconds per phase.
    pub times: RegisterTimes,
    /// Seconds in all.
    pub time_s: f64,
    /// The options used.
    pub options: RegisterOptions,
}

/// The report of a registration: the rigid stage's K level, the record and the ground-truth
/// scores when asked for.
#[derive(Debug, Clone, Serialize)]
pub struct RegisterReport {
    /// Level of the icosphere K of the rigid stage.
    pub level: u32,
    /// The record (B's sphere points and the warp's targets are not serialized).
    #[serde(flatten)]
    pub result: Registration,
    /// The ground-truth scores, when asked for (surfaces of one connectivity).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ground_truth: Option<GroundTruth>,
}

/// The statistics of a registration: the files of A and B, the [`RegisterReport`] and the peak
/// memory. The command line's stats JSON and the Python module's stats dict are this struct
/// serialized, so their keys are the same.
pub type RegisterStats = crate::report::Stats<PairFiles, RegisterReport>;

impl Registration {
    /// The statistics of this registration with its `ground_truth` scores, if any (the files
    /// are `None`; the command line names them).
    pub fn stats(self, ground_truth: Option<GroundTruth>) -> RegisterStats {
        crate::report::Stats::new(RegisterReport {
            level: self.options.align.level,
            result: self,
            ground_truth,
        })
    }
}
