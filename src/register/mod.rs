//! Dense correspondence: bijective non-rigid registration of one spherical parametrization onto
//! another, pairwise ([`register`]) and groupwise to an evolving mean ([`group::register_group`]).
//!
//! Independent parametrizations plus one rotation disagree by 0.07–0.16 √area on articulated
//! pose families (the rotation is not the limit: the best rotation given the ground truth is
//! hardly better); the parametrizations themselves must be deformed. [`register`] finds a
//! diffeomorphism ψ of the sphere so that B's map composed with it puts B's features where A's
//! are, and writes B's new sphere points: the same mesh, a bijective map.
//!
//! 1. **Rigid stage**: [`crate::align::align_to`] (normal fields, coarse search + descent)
//!    gives its screened candidate rotations; each is scored by the first warp step below and the
//!    lowest objective wins, which recovers from a rigid winner on the wrong side of a
//!    near-symmetric shape (front/back of a human body).
//! 2. **Features** ([`features`]): heat kernel signatures from the Laplace–Beltrami eigenpairs
//!    of each surface's cotangent Laplacian, log-standardized per diffusion time. They are
//!    intrinsic, hence pose-invariant, where normal fields change with every bent leg.
//! 3. **Warp** ([`warp`], [`objective`], [`optimize`]): coarse to fine, a composition of steps
//!    normalize(p + Σ c_j e_j(p)) with e_j the tangent fields from gradients of spherical harmonics
//!    ([`harmonics`]), each step's coefficients minimizing the feature mismatch over the vertices
//!    of an icosphere plus a Dirichlet penalty and an area barrier, by L-BFGS whose line search
//!    refuses folds of the warped sample triangulation.
//! 4. **Bijective map** ([`untangle`]): the warp applied to B's vertices flips a few dozen of
//!    B's large thin spherical triangles; the neighbourhoods of the flipped triangles are
//!    untangled from the warped targets themselves, everything else stays exactly at its
//!    target, so the map keeps what the warp achieved. If the untangling fails the homotopy
//!    projection ([`project`]) is the fallback. The output is checked: every triangle strictly
//!    positive (exact orientation test), cover degree 1, unit norms.
//!
//! No vertex index is ever read across the two meshes: A and B may have any connectivity.

pub mod features;
pub mod group;
pub mod harmonics;
pub mod objective;
pub mod optimize;
pub mod project;
pub mod truth;
pub mod untangle;
pub mod warp;

use crate::align::{align_to, AlignError, AlignOptions, AlignResult, AlignTarget};
use crate::mesh::connectivity::Connectivity;
use crate::mesh::geometry::surface_area;
use crate::options::{require, OptionError};
use crate::param::flatten::{Flatten, SurfaceFrame};
use crate::param::metrics::{measure, MapMetrics};
use crate::progress::{phase, Progress, Silent};
use crate::remesh::{ParametrizedSurface, RemeshError};
use crate::sphere::icosphere::icosphere;
use crate::sphere::rotation::{mat_t_vec, mat_vec, rotation_angle, Mat3};
use crate::sphere::spherical::{orientation, signed_area};
use crate::sphere::SphereError;
use features::Spectrum;
use objective::{FeatureField, StepProblem};
use optimize::StepStats;
use serde::{Deserialize, Serialize};
use std::time::Instant;
use thiserror::Error;
use warp::{Step, Warp};

/// Errors of the registration stage.
#[derive(Debug, Error)]
pub enum RegisterError {
    /// The rigid stage failed (invalid surfaces, options).
    #[error(transparent)]
    Align(#[from] AlignError),
    /// A surface/parametrization pair is invalid.
    #[error(transparent)]
    Remesh(#[from] RemeshError),
    /// An icosphere level is out of range.
    #[error(transparent)]
    Sphere(#[from] SphereError),
    /// The Kendall mean of the group failed.
    #[error(transparent)]
    Kendall(#[from] crate::kendall::KendallError),
    /// An option is out of its range.
    #[error(transparent)]
    Option(#[from] OptionError),
    /// A vertex has zero (or non-finite) area: its Laplacian row is undefined.
    #[error("surface {surface}: vertex {vertex} has zero or non-finite area (unreferenced or in degenerate faces only)")]
    Degenerate {
        /// 0 = A, 1 = B (or the member index in a group).
        surface: usize,
        /// Offending vertex.
        vertex: usize,
    },
    /// The eigensolver or the Cholesky factorization failed.
    #[error("surface {surface}: the Laplace–Beltrami eigensolver failed (degenerate geometry?)")]
    Eigen {
        /// 0 = A, 1 = B (or the member index).
        surface: usize,
    },
    /// The output map failed its final check (a defect: every move is checked).
    #[error("registered map: face {face} is flipped or degenerate")]
    Flipped {
        /// Offending face.
        face: usize,
    },
    /// The output map does not cover the sphere once (a defect).
    #[error("registered map covers the sphere {degree} times")]
    CoverDegree {
        /// Σ signed areas / 4π.
        degree: f64,
    },
    /// A group needs at least two members.
    #[error("groupwise registration needs at least 2 surfaces, got {0}")]
    TooFewMembers(usize),
}

impl RegisterError {
    /// Whether the error is a result failing its own check (flipped face, cover degree), the
    /// command line's exit code 1; every other error is bad input or options (exit 2).
    pub fn is_failed_check(&self) -> bool {
        matches!(
            self,
            RegisterError::Flipped { .. } | RegisterError::CoverDegree { .. }
        )
    }
}

/// One warp step of the schedule: harmonic degree and penalty weight.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StepSpec {
    /// Highest spherical-harmonic degree L (2L(L+2) coefficients).
    pub degree: usize,
    /// Penalty weight λ of Σ l(l+1) c².
    pub lambda: f64,
}

/// Options of [`register`] (every field has a default; JSON objects may give any subset).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RegisterOptions {
    /// Options of the rigid stage (default [`AlignOptions::default`]: normal fields on the
    /// level-5 icosphere, where the rigid alignment was measured).
    pub align: AlignOptions,
    /// Score every screened rigid candidate by the first warp step and keep the lowest
    /// (default true: on `smpl_pair` the rigid winner puts the woman's back on the man's front,
    /// 0.52 √area after registration, the rescored candidate 0.025); false keeps the rigid
    /// stage's own winner.
    pub score_candidates: bool,
    /// Laplace–Beltrami eigenpairs per surface (default 100: on horse_ref → horse-05 / cat-04
    /// / human pair the registered error is 0.0259 / 0.0302 / 0.0249 √area with 60 eigenpairs
    /// and 0.0227 / 0.0290 / 0.0236 with 100; 30 gives 0.0274 / 0.0364 / 0.0257).
    pub eigenpairs: usize,
    /// Diffusion times of the heat kernel signatures (default 8; 16 gave 0.0243 instead of
    /// 0.0227 on horse-05).
    pub times: usize,
    /// Level of the icosphere whose vertices are the objective's samples (default 4: 2,562
    /// points, ~4° apart, finer than the finest step's fields).
    pub sample_level: u32,
    /// Warp steps, coarse to fine (default degrees 4, 4, 8, 8 with λ = 0.01).
    pub schedule: Vec<StepSpec>,
    /// Weight μ of the per-step area-distortion barrier (μ/#faces) Σ ln²(det/det₀) over the
    /// sample triangulation (default 1: horse-05 0.0427 √area against 0.0446 at μ = 0.1 and
    /// 0.0430 at μ = 10; without a barrier the fold-refusing line search stalls at 0.0609).
    pub barrier: f64,
    /// L-BFGS iteration cap per warp step (default 100).
    pub max_iterations: usize,
    /// Relative decrease per iteration below which a warp step stops (after 3 in a row; default
    /// 1e-5).
    pub tol: f64,
    /// Regularity weight μ of the untangling ([`untangle`], default 1: the data and the
    /// regularity terms are both counted per element, a vertex one edge from its target against
    /// a triangle at twice its reference's distortion).
    pub untangle_weight: f64,
    /// Cap on the untangling's ε rounds (default 30; the shared pose pairs need 2–3).
    pub untangle_rounds: usize,
    /// Cap on the L-BFGS iterations of one untangling round (default 100).
    pub untangle_iterations: usize,
    /// Path steps N of the fallback homotopy projection ([`project`], default 16).
    pub projection_steps: usize,
    /// Cap on the fallback projection's final passes (default 30).
    pub projection_passes: usize,
}

impl Default for RegisterOptions {
    fn default() -> Self {
        RegisterOptions {
            align: AlignOptions::default(),
            score_candidates: true,
            eigenpairs: 100,
            times: 8,
            sample_level: 4,
            schedule: vec![
                StepSpec {
                    degree: 4,
                    lambda: 1e-2,
                },
                StepSpec {
                    degree: 4,
                    lambda: 1e-2,
                },
                StepSpec {
                    degree: 8,
                    lambda: 1e-2,
                },
                StepSpec {
                    degree: 8,
                    lambda: 1e-2,
                },
            ],
            barrier: 1.0,
            max_iterations: 100,
            tol: 1e-5,
            untangle_weight: 1.0,
            untangle_rounds: 30,
            untangle_iterations: 100,
            projection_steps: 16,
            projection_passes: 30,
        }
    }
}

impl RegisterOptions {
    /// Checks every option's range.
    pub fn validate(&self) -> Result<(), OptionError> {
        self.align.validate()?;
        require(
            self.eigenpairs >= 2,
            "eigenpairs",
            self.eigenpairs,
            "at least 2 (the constant and one mode)",
        )?;
        require(
            self.times >= 1,
            "times",
            self.times,
            "at least one diffusion time",
        )?;
        require(
            self.sample_level <= 6,
            "sample_level",
            self.sample_level,
            "at most 6 (40,962 samples)",
        )?;
        require(
            !self.schedule.is_empty(),
            "schedule",
            "[]",
            "at least one warp step",
        )?;
        for s in &self.schedule {
            require(
                (1..=32).contains(&s.degree),
                "schedule.degree",
                s.degree,
                "between 1 and 32",
            )?;
            require(
                s.lambda >= 0.0 && s.lambda.is_finite(),
                "schedule.lambda",
                s.lambda,
                "finite and non-negative",
            )?;
        }
        for (name, v) in [
            ("barrier", self.barrier),
            ("tol", self.tol),
            ("untangle_weight", self.untangle_weight),
        ] {
            require(
                v >= 0.0 && v.is_finite(),
                name,
                v,
                "finite and non-negative",
            )?;
        }
        require(
            self.untangle_weight > 0.0,
            "untangle_weight",
            self.untangle_weight,
            "positive",
        )?;
        require(
            self.projection_steps >= 1,
            "projection_steps",
            self.projection_steps,
            "at least 1",
        )?;
        Ok(())
    }
}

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
}

/// Seconds per phase of [`register`].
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
    /// Mean arc between the output and the targets, radians.
    pub mean_gap: f64,
    /// Largest arc between the output and the targets, radians.
    pub max_gap: f64,
}

/// Result of [`register`].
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

/// Features of a surface: row-major #V × times.
pub(crate) fn flat(rows: &[Vec<f64>]) -> Vec<f64> {
    rows.iter().flatten().copied().collect()
}

/// Features of `field` sampled at the directions `q`.
pub(crate) fn sample_field(field: &FeatureField, q: &[[f64; 3]]) -> Vec<f64> {
    use rayon::prelude::*;
    let d = field.dim;
    let rows: Vec<Vec<f64>> = q
        .par_iter()
        .map(|&p| {
            let mut out = vec![0.0; d];
            let loc = field.locator.locate(p);
            field.eval(p, loc.face, &mut out, None);
            out
        })
        .collect();
    rows.into_iter().flatten().collect()
}

/// The symmetric log² energy and max anisotropy of `sphere` as a map of `mesh` (surface scaled
/// to area 4π, exponential-map flattening, as the parametrizer measures it).
pub(crate) fn map_metrics(mesh: &crate::mesh::Mesh, sphere: &[[f64; 3]]) -> MapMetrics {
    let s = (4.0 * std::f64::consts::PI / surface_area(mesh)).sqrt();
    let x = mesh.positions();
    let frames: Vec<SurfaceFrame> = mesh
        .faces()
        .iter()
        .map(|f| SurfaceFrame::new(f.map(|v| x[v as usize].map(|t| t * s))))
        .collect();
    measure(mesh.faces(), &frames, sphere, Flatten::Exp, 1.0 / 3.0)
}

/// A's side of a registration, prepared once and reused for every B registered onto it: A
/// remeshed over K (the rigid stage's target), A's diffusion times and signatures.
pub struct RegisterTarget<'a> {
    /// A with its parametrization.
    pub surface: &'a ParametrizedSurface,
    /// The rigid stage's target (A's normals and points over K).
    pub align: AlignTarget,
    /// Diffusion times of the signatures (A's spectrum; B's signatures use the same).
    pub times: Vec<f64>,
    /// A's signatures, #V_A rows of `times.len()` values, row-major.
    pub features: Vec<f64>,
}

impl<'a> RegisterTarget<'a> {
    /// Prepares A (rigid-stage target, eigenpairs, signatures) under `opts`.
    pub fn new(a: &'a ParametrizedSurface, opts: &RegisterOptions) -> Result<Self, RegisterError> {
        opts.validate()?;
        let spec = features::spectrum(&a.surface, opts.eigenpairs, 0)?;
        Self::with_spectrum(a, &spec, opts)
    }

    fn with_spectrum(
        a: &'a ParametrizedSurface,
        spec: &Spectrum,
        opts: &RegisterOptions,
    ) -> Result<Self, RegisterError> {
        let times = features::diffusion_times(spec, opts.times);
        let features = flat(&features::heat_signatures(spec, &times));
        let align = AlignTarget::new(a, opts.align.level, opts.align.normals)?;
        Ok(RegisterTarget {
            surface: a,
            align,
            times,
            features,
        })
    }

    fn field(&self) -> FeatureField<'_> {
        FeatureField {
            locator: &self.surface.locator,
            values: &self.features,
            dim: self.times.len(),
        }
    }
}

/// Registers B onto A (see the module documentation): returns B's registered sphere points and
/// the record. `a`, `b`: surfaces with their parametrizations (any connectivity each).
pub fn register(
    a: &ParametrizedSurface,
    b: &ParametrizedSurface,
    opts: &RegisterOptions,
) -> Result<Registration, RegisterError> {
    register_with_progress(a, b, opts, &Silent)
}

/// [`register`] reporting its phases ("eigenpairs", "rigid alignment", "rigid candidates",
/// "warp", "untangling", "check") to `progress`. A's and B's eigenpairs are computed in
/// parallel.
pub fn register_with_progress(
    a: &ParametrizedSurface,
    b: &ParametrizedSurface,
    opts: &RegisterOptions,
    progress: &dyn Progress,
) -> Result<Registration, RegisterError> {
    let t0 = Instant::now();
    opts.validate()?;
    let mut times = RegisterTimes::default();
    let t = Instant::now();
    let (sa, sb) = phase(progress, "eigenpairs", None, || {
        rayon::join(
            || features::spectrum(&a.surface, opts.eigenpairs, 0),
            || features::spectrum(&b.surface, opts.eigenpairs, 1),
        )
    });
    let (sa, sb) = (sa?, sb?);
    times.features_s = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let target = RegisterTarget::with_spectrum(a, &sa, opts)?;
    let a_prep = t.elapsed().as_secs_f64();
    let mut r = register_prepared(&target, b, &sb, opts, progress)?;
    r.times.features_s += times.features_s;
    r.times.align_s += a_prep;
    r.time_s = t0.elapsed().as_secs_f64();
    Ok(r)
}

/// Registers B onto a prepared target (A's features computed once for many B, e.g. a family
/// registered to one reference); otherwise as [`register_with_progress`].
pub fn register_to(
    target: &RegisterTarget,
    b: &ParametrizedSurface,
    opts: &RegisterOptions,
    progress: &dyn Progress,
) -> Result<Registration, RegisterError> {
    let t0 = Instant::now();
    opts.validate()?;
    let t = Instant::now();
    let sb = phase(progress, "eigenpairs", None, || {
        features::spectrum(&b.surface, opts.eigenpairs, 1)
    })?;
    let features_s = t.elapsed().as_secs_f64();
    let mut r = register_prepared(target, b, &sb, opts, progress)?;
    r.times.features_s += features_s;
    r.time_s = t0.elapsed().as_secs_f64();
    Ok(r)
}

/// The rigid stage, B's signatures, the warp and the bijective map, with B's spectrum given.
pub(crate) fn register_prepared(
    target: &RegisterTarget,
    b: &ParametrizedSurface,
    sb: &Spectrum,
    opts: &RegisterOptions,
    progress: &dyn Progress,
) -> Result<Registration, RegisterError> {
    let t0 = Instant::now();
    let t = Instant::now();
    let al = phase(progress, "rigid alignment", None, || {
        align_to(&target.align, b, &opts.align, progress)
    })?;
    let align_s = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let fb = flat(&features::heat_signatures(sb, &target.times));
    let features_s = t.elapsed().as_secs_f64();
    let field_b = FeatureField {
        locator: &b.locator,
        values: &fb,
        dim: target.times.len(),
    };
    let ks = icosphere(opts.sample_level)?;
    let (rotations, winner) = candidates(&al, opts);
    let mut r = register_fields(
        &target.field(),
        b,
        &field_b,
        &ks,
        &rotations,
        winner,
        opts,
        progress,
    )?;
    r.times.align_s = align_s;
    r.times.features_s = features_s;
    r.time_s = t0.elapsed().as_secs_f64();
    Ok(r)
}

/// The rotations to score: every screened candidate of `al` (or its winner alone), and the
/// index of the rigid stage's own choice among them.
fn candidates(al: &AlignResult, opts: &RegisterOptions) -> (Vec<Mat3>, usize) {
    if opts.score_candidates && !al.refinements.is_empty() {
        let r: Vec<Mat3> = al.refinements.iter().map(|d| d.rotation).collect();
        let w = al.best.min(r.len() - 1);
        (r, w)
    } else {
        (vec![al.rotation], 0)
    }
}

/// The warp optimization of a schedule: the warp, per-step stats, the feature mismatch before
/// and after.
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
        let (c, images, st) = optimize::minimize(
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

/// Scores `rotations` by the first schedule step, runs the full schedule from the best
/// (`winner` is the index of the rigid stage's own choice) and makes the bijective map.
#[allow(clippy::too_many_arguments)]
pub(crate) fn register_fields(
    field_a: &FeatureField,
    b: &ParametrizedSurface,
    field_b: &FeatureField,
    ks: &crate::mesh::Mesh,
    rotations: &[Mat3],
    winner: usize,
    opts: &RegisterOptions,
    progress: &dyn Progress,
) -> Result<Registration, RegisterError> {
    let t0 = Instant::now();
    let mut times = RegisterTimes::default();
    let kp = ks.positions();
    let target_of = |r: &Mat3| -> Vec<f64> {
        let q: Vec<[f64; 3]> = kp.iter().map(|v| mat_t_vec(r, *v)).collect();
        sample_field(field_b, &q)
    };
    let t = Instant::now();
    let mut scores = Vec::new();
    let mut best = (f64::INFINITY, winner);
    if rotations.len() > 1 {
        progress.begin("rigid candidates", Some(rotations.len() as u64));
        for (i, r) in rotations.iter().enumerate() {
            let target = target_of(r);
            let first = run_schedule(
                field_a,
                kp,
                ks.faces(),
                &target,
                &opts.schedule[..1],
                opts,
                &Silent,
            );
            let score = first.steps.first().map_or(first.before, |s| s.value);
            scores.push(CandidateScore {
                rotation: *r,
                angle_deg: rotation_angle(r).to_degrees(),
                rigid: first.before,
                first_step: score,
            });
            if score < best.0 {
                best = (score, i);
            }
            progress.advance(i as u64 + 1);
        }
        progress.end();
    }
    times.candidates_s = t.elapsed().as_secs_f64();
    let rotation = rotations[best.1];
    let t = Instant::now();
    let target = target_of(&rotation);
    progress.begin("warp", Some(opts.schedule.len() as u64));
    let run = run_schedule(
        field_a,
        kp,
        ks.faces(),
        &target,
        &opts.schedule,
        opts,
        progress,
    );
    progress.end();
    times.warp_s = t.elapsed().as_secs_f64();
    let mut r = bijective_map(b, &rotation, &run, opts, progress, &mut times)?;
    r.rigid_winner = best.1 == winner;
    r.candidates = scores;
    r.times = times;
    r.time_s = t0.elapsed().as_secs_f64();
    Ok(r)
}

/// Applies the warp to B's rotated vertices, makes the map bijective (untangling, else the
/// homotopy projection), checks and measures it.
fn bijective_map(
    b: &ParametrizedSurface,
    rotation: &Mat3,
    run: &WarpRun,
    opts: &RegisterOptions,
    progress: &dyn Progress,
    times: &mut RegisterTimes,
) -> Result<Registration, RegisterError> {
    let t = Instant::now();
    let start: Vec<[f64; 3]> = b
        .locator
        .points()
        .iter()
        .map(|p| mat_vec(rotation, *p))
        .collect();
    let conn = Connectivity::new(&b.surface);
    let targets = run.warp.apply_all(&start);
    let weights = untangle::data_weights(&conn, &targets);
    let mut sphere = targets.clone();
    let untangled = phase(progress, "untangling", None, || {
        untangle::untangle(
            &conn,
            &mut sphere,
            &targets,
            &weights,
            &untangle::UntangleOptions {
                weight: opts.untangle_weight,
                rounds: opts.untangle_rounds,
                iterations: opts.untangle_iterations,
            },
        )
    });
    let projection = if untangled.flips > 0 {
        // The fallback: the homotopy along the warp path from the rigid map, whose every move is
        // flip-free.
        sphere = start.clone();
        let n = opts.projection_steps;
        let path = |k: usize| -> Vec<[f64; 3]> {
            let s = k as f64 / n as f64;
            Warp {
                steps: run
                    .warp
                    .steps
                    .iter()
                    .map(|st| Step {
                        degree: st.degree,
                        coeffs: st.coeffs.iter().map(|c| c * s).collect(),
                    })
                    .collect(),
            }
            .apply_all(&start)
        };
        Some(phase(progress, "projection", None, || {
            project::project(&conn, &mut sphere, &path, n, opts.projection_passes)
        }))
    } else {
        None
    };
    times.untangle_s = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let faces = b.surface.faces();
    let mut omega = 0.0;
    for (f, c) in faces.iter().enumerate() {
        let p = c.map(|v| sphere[v as usize]);
        if orientation(p[0], p[1], p[2]) <= 0 {
            return Err(RegisterError::Flipped { face: f });
        }
        omega += signed_area(p[0], p[1], p[2]);
    }
    let degree = omega / (4.0 * std::f64::consts::PI);
    if (degree - 1.0).abs() > 1e-6 {
        return Err(RegisterError::CoverDegree { degree });
    }
    let (before, after) = phase(progress, "check", None, || {
        rayon::join(
            || map_metrics(&b.surface, &start),
            || map_metrics(&b.surface, &sphere),
        )
    });
    let gaps: Vec<f64> = sphere
        .iter()
        .zip(&targets)
        .map(|(a, b)| crate::sphere::spherical::arc(*a, *b))
        .collect();
    times.check_s = t.elapsed().as_secs_f64();
    let log2 = |m: &MapMetrics| m.energies.get("log2").copied().unwrap_or(f64::NAN);
    Ok(Registration {
        rotation: *rotation,
        rotation_angle_deg: rotation_angle(rotation).to_degrees(),
        rigid_winner: true,
        candidates: Vec::new(),
        warp: run.warp.clone(),
        iterations: run.steps.iter().map(|s| s.iterations).sum(),
        steps: run.steps.clone(),
        objective_before: run.before,
        objective_after: run.after,
        final_step: FinalStep {
            target_flips: untangled.target_flips,
            untangle: untangled,
            projection,
            mean_gap: gaps.iter().sum::<f64>() / gaps.len().max(1) as f64,
            max_gap: gaps.iter().copied().fold(0.0, f64::max),
        },
        flips: after.flips,
        cover_degree: after.cover_degree,
        log2_before: log2(&before),
        log2_after: log2(&after),
        max_anisotropy_before: before.max_anisotropy,
        max_anisotropy_after: after.max_anisotropy,
        times: RegisterTimes::default(),
        time_s: 0.0,
        options: opts.clone(),
        sphere,
        targets,
    })
}
