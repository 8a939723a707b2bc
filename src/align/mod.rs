//! Automatic alignment of two spherical parametrizations by their normal fields (Mio, Bowers et al., "Parametrization, alignment and shape of spherical surfaces",
//! sections 3–4).
//!
//! B is reparametrized by a rotation of the sphere, φ_B,R(p) = φ_B(Rᵀp). For the vertices v of
//! the common icosphere K, with N_A(v) the unit normal of A at φ_A(v) and N_B(v; R) the unit
//! normal of B at φ_B(Rᵀv), the objective is
//!
//! H(R) = Σ_v ‖N_A(v) − U_R N_B(v; R)‖²,
//!
//! with U_R the closed-form orthogonal Procrustes solution (SVD of Σ_v N_A N_Bᵀ = U Σ Wᵀ,
//! U_R = U Wᵀ; reflections allowed by default as in Mio, Bowers et al., SO(3)-only as an option): U_R takes
//! out the rigid rotation between the two surfaces *in space*, R the rotation of B's sphere.
//!
//! 1. **Coarse** (`coarse`): every rotation R(η, θ) with axes η at the vertices of an icosphere
//!    (one per antipodal pair) and angles θ uniform in [0, 2π), scored with B's normal field
//!    tabulated on a cube map (`field::NormalGrid`); the best `top` distinct ones are kept.
//! 2. **Refinement** (`refine`): geodesic gradient descent from each candidate with the exact
//!    normal field (B's point locator) and its analytic gradient (`objective`); the lowest H
//!    wins.
//! 3. **Evaluation** (`truth`): for surfaces sharing one connectivity (pose families), the
//!    correspondence error of a rotation against the known vertex correspondence, and the oracle
//!    rotation.

pub(crate) mod coarse;
pub(crate) mod field;
pub(crate) mod objective;
pub(crate) mod refine;
mod report;
pub(crate) mod truth;

pub use refine::Method;
#[cfg_attr(not(feature = "cli"), allow(unused_imports))]
pub(crate) use report::align_stats_with_progress;
pub use report::{align_stats, AlignReport, AlignStats};
pub use truth::{correspondence_error, ground_truth, oracle_rotation, GroundTruth};

use crate::kendall::KendallError;
use crate::options::{require, OptionError};
use crate::procrustes::Group;
use crate::progress::{Progress, Silent};
use crate::remesh::{NormalSource, ParametrizedSurface, RemeshError};
use crate::sphere::rotation::{rotation_distance, Mat3, IDENTITY};
use crate::sphere::SphereError;
pub use objective::{Evaluation, Evaluator};
use serde::Serialize;
use std::time::Instant;
use thiserror::Error;

/// Errors of the alignment stage.
#[derive(Debug, Error)]
pub enum AlignError {
    /// A surface/parametrization pair is invalid (see [`RemeshError`]).
    #[error(transparent)]
    Remesh(#[from] RemeshError),
    /// The axes icosphere level is out of range.
    #[error(transparent)]
    Sphere(#[from] SphereError),
    /// A non-finite normal reached the Procrustes step.
    #[error(transparent)]
    Procrustes(#[from] crate::procrustes::ProcrustesError),
    /// The Kendall distance of the shape-based selection failed (degenerate surface points).
    #[error(transparent)]
    Kendall(#[from] KendallError),
    /// An option is out of its range.
    #[error(transparent)]
    Option(#[from] OptionError),
    /// The two surfaces of a ground-truth evaluation do not share their faces.
    #[error(
        "face {face} of A is {a:?} but of B is {b:?}: ground truth needs identical connectivity"
    )]
    NotSameConnectivity {
        /// Offending face.
        face: usize,
        /// The face in A.
        a: [u32; 3],
        /// The face in B.
        b: [u32; 3],
    },
    /// N_A does not have one normal per K vertex.
    #[error("{normals} normals of A for {k} K vertices")]
    CountMismatch {
        /// Number of normals given.
        normals: usize,
        /// Number of K vertices.
        k: usize,
    },
}

/// Options of [`align`] and [`align_to`].
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AlignOptions {
    /// Level L of the icosphere K whose vertices carry the normal fields (10·4^L + 2 points).
    /// Default 5 (10,242 points; finer K only costs time). Used by [`align`] and
    /// [`AlignTarget::new`].
    pub level: u32,
    /// Icosphere level S of the coarse axes (default 2: 162 axes, 81 up to sign, ~17° apart).
    pub axes_level: u32,
    /// Number R of coarse angles in [0, 2π) (default 12: 30° apart).
    pub angles: usize,
    /// Number of coarse candidates refined (default 12). Fewer can leave every refined
    /// candidate of a pose pair in one front/back basin (docs/results.md, "Measurements behind
    /// the defaults").
    pub top: usize,
    /// O(3) (reflections allowed in U_R, the choice of Mio, Bowers et al., default) or SO(3).
    pub group: Group,
    /// Normal field of the surfaces (default: interpolated vertex normals, continuous).
    pub normals: NormalSource,
    /// Cube-map cells per face side of B's tabulated normal field for the coarse stage
    /// (default 64: 24,576 cells, ~1.4° wide, far below the coarse spacing).
    pub grid: usize,
    /// K vertices used by the coarse search: the first `coarse_points` of K, all of K if fewer.
    /// Default 642: in K's hierarchical order exactly the level-3 icosphere, ~8° apart, plenty
    /// for coarse rotations 30° apart.
    pub coarse_points: usize,
    /// Descent direction (default: plain geodesic gradient descent as in Mio, Bowers et al.;
    /// Gauss–Newton
    /// preconditioning is available but measured slower on real surfaces, see README).
    pub method: refine::Method,
    /// How the winning candidate is chosen after screening (default [`Select::Balanced`]; the
    /// rule of Mio, Bowers et al. is [`Select::Objective`]). See docs/results.md, Alignment, for the
    /// measurements.
    pub select: Select,
    /// Maximum descent steps per candidate (default 300).
    pub max_iterations: usize,
    /// Descent of the winning candidate stops after a step rotating by less than this, radians
    /// (default 1e-9, i.e. 6e-8°, far below the 0.05° recovery target).
    pub step_tol: f64,
    /// Every candidate first descends until a step rotates by less than this, radians (default
    /// 1e-5, 6e-4°: enough to rank the basins); only the best is then polished to `step_tol`
    /// with all of K.
    pub screen_tol: f64,
    /// K vertices used while screening the candidates: the first `screen_points` (default 2562,
    /// the level-4 icosphere for K in its fixed order: 4× cheaper evaluations at level 5, and
    /// the polish on all of K then starts next to its minimum).
    pub screen_points: usize,
}

impl Default for AlignOptions {
    fn default() -> Self {
        AlignOptions {
            level: 5,
            axes_level: 2,
            angles: 12,
            top: 12,
            group: Group::O3,
            normals: NormalSource::Vertex,
            grid: 64,
            coarse_points: 642,
            method: refine::Method::Gradient,
            select: Select::Balanced,
            max_iterations: 300,
            step_tol: 1e-9,
            screen_tol: 1e-5,
            screen_points: 2562,
        }
    }
}

crate::named_enum! {
    /// Rule choosing the winner among the screened candidates.
    pub enum Select: "select", default Balanced {
        /// Lowest H (normal-field mismatch), the rule of Mio, Bowers et al. ("Parametrization,
        /// alignment and shape of spherical surfaces", section 4).
        Objective = "objective",
        /// Lowest Kendall distance ρ between A's and B's surface points over the screening
        /// points (B at its candidate rotation): the shape-space distance the alignment feeds.
        /// Needs A's positions on K ([`AlignTarget::positions`]). Measured on sumner_cat cat-05, whose
        /// lowest-H rotation is 99° from the oracle: with `top` 6 the lowest-ρ candidate is 15°
        /// from it.
        Shape = "shape",
        /// Between the lowest-H candidate (i) and the lowest-ρ one (j): j when its relative gain
        /// in shape distance exceeds its relative loss in H, ρ_i / ρ_j > H_j / H_i, else i. Both
        /// quantities are ratios of the same measure, so the rule has no constant to tune.
        Balanced = "balanced",
    }
}

/// A coarse candidate and its score on the tabulated field.
#[derive(Debug, Clone, Serialize)]
pub struct Candidate {
    /// The coarse rotation.
    #[serde(flatten)]
    pub rotation: coarse::CoarseRotation,
    /// H(R) on the tabulated normal field.
    pub h: f64,
}

/// Candidates screened farther than this from the winner lie in another basin of H (the coarse
/// angular spacing is 30°, and a screened descent moves a candidate by at most a few degrees
/// inside its basin), so agreement with them is not agreement with the winner.
pub(crate) const AMBIGUITY_MIN_DEG: f64 = 30.0;

/// A candidate in another basin is a competitor when its screened H is within this relative
/// margin of the winner's (or below it): the right basin and its 180° flip differ by a few
/// per cent in H where front and back look alike to the normals, by far more where the shape
/// decides, and 5 % separates the two kinds (docs/results.md, "Measurements behind the
/// defaults").
pub(crate) const AMBIGUITY_H_MARGIN: f64 = 0.05;

/// Absolute part of the near-equal test, per screening point (H / #points is a mean squared
/// normal mismatch): candidates within this of the winner match about as perfectly as the
/// surfaces allow, whatever the ratio. An ellipsoid aligned to itself: the winner's H is 0 and
/// its half-turns have 2.7e-6 per point (two parametrizations of one surface are not exactly
/// symmetric); real pose pairs have 0.026–1.0 per point at their best, so 1e-3 (an RMS normal
/// mismatch of 1.8°) adds less than the 5 % margin on every one of them.
pub(crate) const AMBIGUITY_H_FLOOR: f64 = 1e-3;

/// A screened candidate that disagrees with the winner: in another basin (more than
/// `AMBIGUITY_MIN_DEG` away) and nearly as good by one of the two measures, or the best by one
/// of them. Its presence makes [`AlignResult::ambiguous`] true.
#[derive(Debug, Clone, Serialize)]
pub struct Competitor {
    /// Index of the candidate (into [`AlignResult::candidates`]).
    pub index: usize,
    /// Angle between its screened rotation and the winner's, degrees.
    pub angle_to_winner_deg: f64,
    /// Its screened H (on the screening points).
    pub h: f64,
    /// Its screened H over the winner's screened H (absent when the winner's is 0).
    pub h_ratio: Option<f64>,
    /// Its Kendall ρ on the screening points (with the shape-based rules).
    pub rho: Option<f64>,
    /// Why it competes: `"lowest H"`, `"lowest rho"` or `"near-equal H"`.
    pub reason: &'static str,
}

/// The competitors of the winner `best` among the screened candidates (see [`Competitor`]).
fn competitors(
    points: usize,
    best: usize,
    by_h: usize,
    screened: &[refine::Descent],
    screen_h: &[f64],
    screen_rho: Option<&[f64]>,
) -> Vec<Competitor> {
    let min_angle = AMBIGUITY_MIN_DEG.to_radians();
    let by_rho = screen_rho.map(|r| {
        (0..r.len())
            .min_by(|&i, &j| r[i].total_cmp(&r[j]))
            .unwrap_or(best)
    });
    let hw = screen_h[best];
    let floor = AMBIGUITY_H_FLOOR * points as f64;
    let mut out = Vec::new();
    for j in 0..screened.len() {
        if j == best {
            continue;
        }
        let angle = rotation_distance(&screened[j].rotation, &screened[best].rotation);
        if angle <= min_angle {
            continue;
        }
        let reason = if j == by_h {
            "lowest H"
        } else if Some(j) == by_rho {
            "lowest rho"
        } else if screen_h[j] <= (1.0 + AMBIGUITY_H_MARGIN) * hw + floor {
            "near-equal H"
        } else {
            continue;
        };
        out.push(Competitor {
            index: j,
            angle_to_winner_deg: angle.to_degrees(),
            h: screen_h[j],
            h_ratio: (hw > 0.0).then(|| screen_h[j] / hw),
            rho: screen_rho.map(|r| r[j]),
            reason,
        });
    }
    out
}

/// Result of [`align`].
#[derive(Debug, Clone, Serialize)]
pub struct AlignResult {
    /// Whether another screened candidate, in another basin of H, is nearly as good or the
    /// best by one of the two measures (see [`Competitor`]): the winner may be a symmetric
    /// flip of the right rotation (front/back of a near-symmetric shape). Check the result, or
    /// rerun with `select` set to the other rule.
    pub ambiguous: bool,
    /// The candidates that make the result ambiguous (empty when it is not).
    pub competitors: Vec<Competitor>,
    /// R̂ (rows): B's aligned sphere points are R̂ s_B.
    pub rotation: Mat3,
    /// U_R̂ (rows): maps B's normals (and, up to translation, B itself) onto A's.
    pub orthogonal: Mat3,
    /// Whether U_R̂ is a reflection.
    pub reflection: bool,
    /// H(R̂) (exact field).
    pub h: f64,
    /// H(I) (exact field).
    pub h_identity: f64,
    /// H(R̂) / #K: mean squared normal mismatch per K vertex (0 to 4).
    pub h_per_point: f64,
    /// Angle of R̂, degrees.
    pub rotation_angle_deg: f64,
    /// The top coarse candidates, best first.
    pub candidates: Vec<Candidate>,
    /// The descent from each candidate (same order); H of the screening phases is on the
    /// first `screen_points` of K, the winner's final H on all of K.
    pub refinements: Vec<refine::Descent>,
    /// H of each candidate at the end of its screening descent (on the screening points).
    pub screen_h: Vec<f64>,
    /// With [`Select::Shape`]: Kendall ρ of each screened candidate (on the screening points).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub screen_rho: Option<Vec<f64>>,
    /// Index of the winning candidate.
    pub best: usize,
    /// Number of coarse rotations evaluated.
    pub coarse_evaluations: usize,
    /// Descent steps summed over candidates.
    pub iterations: usize,
    /// Exact evaluations summed over candidates.
    pub evaluations: usize,
    /// Seconds: tabulating B's field + coarse scoring.
    pub coarse_time_s: f64,
    /// Seconds: refinement of all candidates.
    pub refine_time_s: f64,
    /// Seconds: coarse + refinement (no file I/O, no remesh of A).
    pub time_s: f64,
    /// The options used.
    pub options: AlignOptions,
}

impl AlignResult {
    /// B's aligned sphere points R̂ s (#V by 3) from its sphere points `sphere`.
    pub fn rotate(&self, sphere: &[[f64; 3]]) -> Vec<[f64; 3]> {
        sphere
            .iter()
            .map(|p| crate::sphere::rotation::mat_vec(&self.rotation, *p))
            .collect()
    }

    /// A one-paragraph warning for a person when the result is [`AlignResult::ambiguous`].
    pub fn warning(&self) -> Option<String> {
        if !self.ambiguous {
            return None;
        }
        let list: Vec<String> =
            self.competitors
                .iter()
                .map(|c| {
                    format!(
                    "candidate {} ({}, {:.0}° from the chosen rotation, H {} the chosen one's{})",
                    c.index,
                    c.reason,
                    c.angle_to_winner_deg,
                    c.h_ratio.map_or("equal to".to_string(), |r| format!("{r:.2}×")),
                    c.rho.map_or(String::new(), |r| format!(", Kendall ρ {r:.4}"))
                )
                })
                .collect();
        Some(format!(
            "the alignment is ambiguous: {} disagree with the chosen rotation by more than {AMBIGUITY_MIN_DEG:.0}°. {}",
            list.join("; "),
            crate::advice::ALIGN_AMBIGUOUS.text
        ))
    }
}

impl AlignOptions {
    /// Rejects out-of-range options.
    pub fn validate(&self) -> Result<(), OptionError> {
        crate::sphere::icosphere::require_level("level", self.level)?;
        require(
            self.axes_level <= 6,
            "axes_level",
            self.axes_level,
            "must be at most 6",
        )?;
        require(
            self.angles >= 2,
            "angles",
            self.angles,
            "at least 2 angles are needed",
        )?;
        require(
            self.top >= 1,
            "top",
            self.top,
            "at least one candidate must be refined",
        )?;
        require(
            (1..=4096).contains(&self.grid),
            "grid",
            self.grid,
            "must be between 1 and 4096 cells per cube-face side",
        )?;
        require(
            self.coarse_points >= 1,
            "coarse_points",
            self.coarse_points,
            "must be at least 1",
        )?;
        require(
            self.screen_points >= 1,
            "screen_points",
            self.screen_points,
            "must be at least 1",
        )?;
        require(
            self.max_iterations >= 1,
            "max_iterations",
            self.max_iterations,
            "must be at least 1",
        )?;
        require(
            self.step_tol.is_finite() && self.step_tol > 0.0,
            "step_tol",
            self.step_tol,
            "must be finite and > 0",
        )?;
        require(
            self.screen_tol.is_finite() && self.screen_tol >= 0.0,
            "screen_tol",
            self.screen_tol,
            "must be finite and ≥ 0",
        )?;
        Ok(())
    }
}

/// A's side of an alignment, computed once and reused for every B aligned to the same A: K's
/// unit vertices, N_A and A's surface points at them (#K by 3 each).
#[derive(Debug, Clone)]
pub struct AlignTarget {
    /// K's vertices (#K by 3, unit).
    pub k: Vec<[f64; 3]>,
    /// N_A(v) for every K vertex v (#K by 3, unit).
    pub normals: Vec<[f64; 3]>,
    /// φ_A(v) for every K vertex v (#K by 3); needed by [`Select::Shape`] and
    /// [`Select::Balanced`].
    pub positions: Option<Vec<[f64; 3]>>,
}

impl AlignTarget {
    /// A remeshed over the icosphere K of `level` with normals from `normals` (see
    /// [`crate::remesh::remesh`]).
    pub fn new(
        a: &ParametrizedSurface,
        level: u32,
        normals: NormalSource,
    ) -> Result<Self, AlignError> {
        let k = crate::sphere::icosphere(level)?;
        let r = crate::remesh::remesh(a, &k, normals)?;
        Ok(AlignTarget {
            k: k.positions().to_vec(),
            normals: r.normals,
            positions: Some(r.mesh.positions().to_vec()),
        })
    }
}

/// Aligns B's parametrization to A's: finds the rotation R̂ of B's sphere minimizing H (see the
/// module documentation), with A remeshed over the icosphere K of level `opts.level`. B's
/// aligned sphere points are R̂ s_B ([`AlignResult::rotate`]).
///
/// Errors: a surface/parametrization pair that is not a bijective parametrization
/// ([`AlignError::Remesh`]), an option out of range ([`AlignError::Option`]).
pub fn align(
    a: &ParametrizedSurface,
    b: &ParametrizedSurface,
    opts: &AlignOptions,
) -> Result<AlignResult, AlignError> {
    opts.validate()?;
    let target = AlignTarget::new(a, opts.level, opts.normals)?;
    align_to(&target, b, opts)
}

/// [`align`] to a precomputed [`AlignTarget`] (`opts.level` is not used: K is the target's).
pub fn align_to(
    target: &AlignTarget,
    b: &ParametrizedSurface,
    opts: &AlignOptions,
) -> Result<AlignResult, AlignError> {
    align_to_with_progress(target, b, opts, &Silent)
}

/// Checks that `target` fits the options: A's normals at every K vertex, and A's surface
/// points there when the selection needs them.
fn check_target(target: &AlignTarget, opts: &AlignOptions) -> Result<(), AlignError> {
    let (a_normals, k) = (target.normals.as_slice(), target.k.as_slice());
    let a_positions = target.positions.as_deref();
    if opts.select != Select::Objective && a_positions.is_none_or(|p| p.len() != k.len()) {
        return Err(OptionError::new(
            "select",
            opts.select,
            "needs A's surface points at every K vertex (AlignTarget::positions)",
        )
        .into());
    }
    if a_normals.len() != k.len() {
        return Err(AlignError::CountMismatch {
            normals: a_normals.len(),
            k: k.len(),
        });
    }
    Ok(())
}

/// The coarse search: every rotation of the grid scored on the first `coarse_points` of K
/// (in chunks, so that the progress moves; each chunk is parallel inside), and the best `top`
/// distinct ones; with the number of rotations scored.
fn coarse_candidates(
    target: &AlignTarget,
    b: &ParametrizedSurface,
    opts: &AlignOptions,
    progress: &dyn Progress,
) -> Result<(Vec<Candidate>, usize), AlignError> {
    let (a_normals, k) = (target.normals.as_slice(), target.k.as_slice());
    let rotations = coarse::coarse_rotations(opts.axes_level, opts.angles)?;
    let grid = field::NormalGrid::new(b, opts.grid, opts.normals);
    let mut scores = Vec::with_capacity(rotations.len());
    let chunk = 64;
    let nc = opts.coarse_points.clamp(1, k.len());
    progress.begin("coarse search", Some(rotations.len() as u64));
    for (i, c) in rotations.chunks(chunk).enumerate() {
        scores.extend(coarse::coarse_scores(
            c,
            &a_normals[..nc],
            &k[..nc],
            opts.group,
            |p| grid.lookup(p),
        )?);
        progress.advance(((i + 1) * chunk).min(rotations.len()) as u64);
    }
    progress.end();
    let mut order: Vec<usize> = (0..rotations.len()).collect();
    order.sort_by(|&i, &j| scores[i].total_cmp(&scores[j]).then(i.cmp(&j)));
    // Distinct candidates: skip one within 3/4 of the angular spacing of a better one (it would
    // descend into the same basin).
    let min_sep = 0.75 * 2.0 * std::f64::consts::PI / opts.angles as f64;
    let mut candidates: Vec<Candidate> = Vec::new();
    for &i in &order {
        if candidates.len() == opts.top {
            break;
        }
        let r = &rotations[i].rotation;
        if candidates
            .iter()
            .all(|c| rotation_distance(&c.rotation.rotation, r) >= min_sep)
        {
            candidates.push(Candidate {
                rotation: rotations[i],
                h: scores[i],
            });
        }
    }
    Ok((candidates, rotations.len()))
}

/// Kendall ρ between A's surface points `ap` at the screening points `k` and B's at their
/// images under each refined rotation.
fn screen_rhos(
    refinements: &[refine::Descent],
    k: &[[f64; 3]],
    ap: &[[f64; 3]],
    b: &ParametrizedSurface,
    group: Group,
) -> Result<Vec<f64>, AlignError> {
    let mut rhos = Vec::with_capacity(refinements.len());
    for d in refinements {
        let q: Vec<[f64; 3]> = k
            .iter()
            .map(|v| crate::sphere::rotation::mat_t_vec(&d.rotation, *v))
            .collect();
        let (locs, _) = b.locator.locate_all(&q);
        let bp: Vec<[f64; 3]> = locs.iter().map(|l| b.position(l)).collect();
        rhos.push(crate::kendall::align::align(ap, &bp, group)?.rho);
    }
    Ok(rhos)
}

/// The candidate to polish under `select` (lowest H, lowest ρ, or the balanced choice between
/// them), and the lowest-H one.
fn select_lead(
    refinements: &[refine::Descent],
    screen_rho: Option<&[f64]>,
    select: Select,
) -> (usize, usize) {
    let argmin = |key: &dyn Fn(usize) -> f64| {
        (0..refinements.len())
            .min_by(|&i, &j| key(i).total_cmp(&key(j)))
            .unwrap_or(0)
    };
    let by_h = argmin(&|i| refinements[i].h);
    let lead = match (screen_rho, select) {
        (Some(r), Select::Shape) => argmin(&|i| r[i]),
        (Some(r), Select::Balanced) => {
            let by_rho = argmin(&|i| r[i]);
            let (hi, hj) = (refinements[by_h].h, refinements[by_rho].h);
            if r[by_rho] > 0.0 && hi > 0.0 && r[by_h] / r[by_rho] > hj / hi {
                by_rho
            } else {
                by_h
            }
        }
        _ => by_h,
    };
    (lead, by_h)
}

/// [`align_to`] reporting the phases "coarse search" and "refinement" to `progress`.
pub(crate) fn align_to_with_progress(
    target: &AlignTarget,
    b: &ParametrizedSurface,
    opts: &AlignOptions,
    progress: &dyn Progress,
) -> Result<AlignResult, AlignError> {
    opts.validate()?;
    check_target(target, opts)?;
    let (a_normals, k) = (target.normals.as_slice(), target.k.as_slice());
    let a_positions = target.positions.as_deref();
    let t0 = Instant::now();
    let (candidates, coarse_evaluations) = coarse_candidates(target, b, opts, progress)?;
    let coarse_time_s = t0.elapsed().as_secs_f64();

    let t1 = Instant::now();
    let ns = opts.screen_points.clamp(1, k.len());
    let mut screen =
        objective::Evaluator::new(&a_normals[..ns], &k[..ns], b, opts.normals, opts.group);
    let mut refinements = Vec::with_capacity(candidates.len());
    progress.begin("refinement", Some(candidates.len() as u64 + 1));
    for c in &candidates {
        refinements.push(refine::descend(
            &mut screen,
            c.rotation.rotation,
            opts.method,
            opts.max_iterations,
            opts.screen_tol.max(opts.step_tol),
        )?);
        progress.advance(refinements.len() as u64);
    }
    let screen_rho = match (opts.select, a_positions) {
        (Select::Shape | Select::Balanced, Some(ap)) => Some(screen_rhos(
            &refinements,
            &k[..ns],
            &ap[..ns],
            b,
            opts.group,
        )?),
        _ => None,
    };
    let (lead, by_h) = select_lead(&refinements, screen_rho.as_deref(), opts.select);
    let mut ev = objective::Evaluator::new(a_normals, k, b, opts.normals, opts.group);
    let first = refinements[lead].clone();
    let mut polish = refine::descend(
        &mut ev,
        first.rotation,
        opts.method,
        opts.max_iterations,
        opts.step_tol,
    )?;
    // One record per candidate; the winner's covers both phases (its h_start is H on all of K
    // where the polish started).
    progress.advance(candidates.len() as u64 + 1);
    progress.end();
    polish.iterations += first.iterations;
    polish.evaluations += first.evaluations;
    let screen_h: Vec<f64> = refinements.iter().map(|r| r.h).collect();
    refinements[lead] = polish;
    let refine_time_s = t1.elapsed().as_secs_f64();
    let time_s = t0.elapsed().as_secs_f64();
    let best = lead;
    let h_identity = ev.eval(&IDENTITY, false)?.h;
    let d = &refinements[best];
    let competitors = competitors(
        ns,
        best,
        by_h,
        &refinements,
        &screen_h,
        screen_rho.as_deref(),
    );
    Ok(AlignResult {
        ambiguous: !competitors.is_empty(),
        competitors,
        rotation: d.rotation,
        orthogonal: d.orthogonal,
        reflection: d.reflection,
        h: d.h,
        h_identity,
        h_per_point: d.h / k.len().max(1) as f64,
        rotation_angle_deg: crate::sphere::rotation::rotation_angle(&d.rotation).to_degrees(),
        iterations: refinements.iter().map(|r| r.iterations).sum(),
        evaluations: refinements.iter().map(|r| r.evaluations).sum(),
        candidates,
        refinements: refinements.clone(),
        screen_h,
        screen_rho,
        best,
        coarse_evaluations,
        coarse_time_s,
        refine_time_s,
        time_s,
        options: opts.clone(),
    })
}
