//! Automatic alignment of two spherical parametrizations by their normal fields (seed sections
//! 3–4).
//!
//! B is reparametrized by a rotation of the sphere, φ_B,R(p) = φ_B(Rᵀp). For the vertices v of
//! the common icosphere K, with N_A(v) the unit normal of A at φ_A(v) and N_B(v; R) the unit
//! normal of B at φ_B(Rᵀv), the objective is
//!
//! H(R) = Σ_v ‖N_A(v) − U_R N_B(v; R)‖²,
//!
//! with U_R the closed-form orthogonal Procrustes solution (SVD of Σ_v N_A N_Bᵀ = U Σ Wᵀ,
//! U_R = U Wᵀ; reflections allowed by default as in the seed, SO(3)-only as an option): U_R takes
//! out the rigid rotation between the two surfaces *in space*, R the rotation of B's sphere.
//!
//! 1. **Coarse** ([`coarse`]): every rotation R(η, θ) with axes η at the vertices of an icosphere
//!    (one per antipodal pair) and angles θ uniform in [0, 2π), scored with B's normal field
//!    tabulated on a cube map ([`field::NormalGrid`]); the best `top` distinct ones are kept.
//! 2. **Refinement** ([`refine`]): geodesic gradient descent from each candidate with the exact
//!    normal field (B's point locator) and its analytic gradient ([`objective`]); the lowest H
//!    wins.
//! 3. **Evaluation** ([`truth`]): for surfaces sharing one connectivity (pose families), the
//!    correspondence error of a rotation against the known vertex correspondence, and the oracle
//!    rotation.

pub mod coarse;
pub mod field;
pub mod objective;
pub mod refine;
pub mod truth;

use crate::kendall::align::Group;
use crate::kendall::KendallError;
use crate::remesh::{NormalSource, ParametrizedSurface, RemeshError};
use crate::sphere::rotation::{rotation_distance, Mat3, IDENTITY};
use crate::sphere::SphereError;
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
    Kendall(#[from] KendallError),
    /// An option is out of its range.
    #[error("option {name} = {value}: {reason}")]
    BadOption {
        /// Option name.
        name: &'static str,
        /// Given value.
        value: String,
        /// What is wrong.
        reason: &'static str,
    },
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

/// Options of [`align`].
#[derive(Debug, Clone, Serialize)]
pub struct AlignOptions {
    /// Icosphere level S of the coarse axes (default 2: 162 axes, 81 up to sign, ~17° apart).
    pub axes_level: u32,
    /// Number R of coarse angles in [0, 2π) (default 12: 30° apart).
    pub angles: usize,
    /// Number of coarse candidates refined (default 6: with 3 the balanced rule misses the
    /// right basin on one of the 19 pose pairs measured, sumner_cat cat-05).
    pub top: usize,
    /// O(3) (reflections allowed in U_R, the seed's choice, default) or SO(3).
    pub group: Group,
    /// Normal field of the surfaces (default: interpolated vertex normals, continuous).
    pub normals: NormalSource,
    /// Cube-map cells per face side of B's tabulated normal field for the coarse stage
    /// (default 64: 24,576 cells, ~1.4° wide, far below the coarse spacing).
    pub grid: usize,
    /// Number of K vertices used by the coarse search: the first `coarse_points` of K (default
    /// 642; for an icosphere K in its fixed hierarchical order these are exactly the vertices
    /// of the level-3 icosphere, ~8° apart, plenty for rotations 30° apart). All of K if K
    /// has fewer.
    pub coarse_points: usize,
    /// Descent direction (default: the seed's plain geodesic gradient descent; Gauss–Newton
    /// preconditioning is available but measured slower on real surfaces, see README).
    pub method: refine::Method,
    /// How the winning candidate is chosen after screening (default [`Select::Balanced`]; the
    /// seed's rule is [`Select::Objective`]). See README, Alignment, for the measurements.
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
            axes_level: 2,
            angles: 12,
            top: 6,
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

/// Rule choosing the winner among the screened candidates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Select {
    /// Lowest H (normal-field mismatch), the seed's rule.
    Objective,
    /// Lowest Kendall distance ρ between A's and B's surface points over the screening points
    /// (B at its candidate rotation): the shape-space distance the alignment feeds. Needs A's
    /// positions on K ([`align_with_shape`]). Measured on sumner_cat cat-05, whose lowest-H
    /// rotation is 99° from the oracle: with `top` 6 the lowest-ρ candidate is 15° from it.
    Shape,
    /// Between the lowest-H candidate (i) and the lowest-ρ one (j): j when its relative gain in
    /// shape distance exceeds its relative loss in H, ρ_i / ρ_j > H_j / H_i, else i. Both
    /// quantities are ratios of the same measure, so the rule has no constant to tune.
    Balanced,
}

impl Select {
    /// Parses `objective`, `shape` or `balanced`.
    pub fn from_name(s: &str) -> Option<Self> {
        match s {
            "objective" => Some(Select::Objective),
            "shape" => Some(Select::Shape),
            "balanced" => Some(Select::Balanced),
            _ => None,
        }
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

/// Result of [`align`].
#[derive(Debug, Clone, Serialize)]
pub struct AlignResult {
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

/// Aligns B to A: finds R̂ minimizing H (see the module documentation).
///
/// `a_normals`: N_A at the vertices of K (#K by 3, e.g. [`crate::remesh::Remesh::normals`]);
/// `k`: K's unit vertices (#K by 3); `b`: surface B with its parametrization.
/// `progress(done, total)` is called during the coarse search. Without A's surface points the
/// winner is always chosen by H ([`Select::Objective`], whatever `opts.select` says); use
/// [`align_with_shape`] for the other rules.
pub fn align(
    a_normals: &[[f64; 3]],
    k: &[[f64; 3]],
    b: &ParametrizedSurface,
    opts: &AlignOptions,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<AlignResult, AlignError> {
    let by_h = AlignOptions {
        select: Select::Objective,
        ..opts.clone()
    };
    align_with_shape(a_normals, None, k, b, &by_h, progress)
}

/// [`align`] with A's surface points on K (`a_positions`, #K by 3, e.g. A's remesh), needed by
/// [`Select::Shape`] (an error without them).
pub fn align_with_shape(
    a_normals: &[[f64; 3]],
    a_positions: Option<&[[f64; 3]]>,
    k: &[[f64; 3]],
    b: &ParametrizedSurface,
    opts: &AlignOptions,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<AlignResult, AlignError> {
    if opts.select != Select::Objective && a_positions.is_none_or(|p| p.len() != k.len()) {
        return Err(AlignError::BadOption {
            name: "select",
            value: format!("{:?}", opts.select).to_lowercase(),
            reason: "needs A's surface points at every K vertex",
        });
    }
    if a_normals.len() != k.len() {
        return Err(AlignError::CountMismatch {
            normals: a_normals.len(),
            k: k.len(),
        });
    }
    if opts.top == 0 {
        return Err(AlignError::BadOption {
            name: "top",
            value: "0".into(),
            reason: "at least one candidate must be refined",
        });
    }
    let t0 = Instant::now();
    let rotations = coarse::coarse_rotations(opts.axes_level, opts.angles)?;
    let grid = field::NormalGrid::new(b, opts.grid, opts.normals);
    // Scored in chunks so the progress bar moves; each chunk is parallel inside.
    let mut scores = Vec::with_capacity(rotations.len());
    let chunk = 64;
    let nc = opts.coarse_points.clamp(1, k.len());
    for (i, c) in rotations.chunks(chunk).enumerate() {
        scores.extend(coarse::coarse_scores(
            c,
            &a_normals[..nc],
            &k[..nc],
            opts.group,
            |p| grid.lookup(p),
        )?);
        progress(((i + 1) * chunk).min(rotations.len()), rotations.len());
    }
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
    let coarse_time_s = t0.elapsed().as_secs_f64();

    let t1 = Instant::now();
    let ns = opts.screen_points.clamp(1, k.len());
    let mut screen =
        objective::Evaluator::new(&a_normals[..ns], &k[..ns], b, opts.normals, opts.group);
    let mut refinements = Vec::with_capacity(candidates.len());
    for c in &candidates {
        refinements.push(refine::descend(
            &mut screen,
            c.rotation.rotation,
            opts.method,
            opts.max_iterations,
            opts.screen_tol.max(opts.step_tol),
        )?);
    }
    let screen_rho = match (opts.select, a_positions) {
        (Select::Shape | Select::Balanced, Some(ap)) => {
            let mut rhos = Vec::with_capacity(refinements.len());
            for d in &refinements {
                let q: Vec<[f64; 3]> = k[..ns]
                    .iter()
                    .map(|v| crate::sphere::rotation::mat_t_vec(&d.rotation, *v))
                    .collect();
                let (locs, _) = b.locator.locate_all(&q);
                let bp: Vec<[f64; 3]> = locs.iter().map(|l| b.position(l)).collect();
                rhos.push(crate::kendall::align::align(&ap[..ns], &bp, opts.group)?.rho);
            }
            Some(rhos)
        }
        _ => None,
    };
    let argmin = |key: &dyn Fn(usize) -> f64| {
        (0..refinements.len())
            .min_by(|&i, &j| key(i).total_cmp(&key(j)))
            .unwrap_or(0)
    };
    let by_h = argmin(&|i| refinements[i].h);
    let lead = match (&screen_rho, opts.select) {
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
    polish.iterations += first.iterations;
    polish.evaluations += first.evaluations;
    let screen_h: Vec<f64> = refinements.iter().map(|r| r.h).collect();
    refinements[lead] = polish;
    let refine_time_s = t1.elapsed().as_secs_f64();
    let time_s = t0.elapsed().as_secs_f64();
    let best = lead;
    let h_identity = ev.eval(&IDENTITY, false)?.h;
    let d = &refinements[best];
    Ok(AlignResult {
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
        coarse_evaluations: rotations.len(),
        coarse_time_s,
        refine_time_s,
        time_s,
        options: opts.clone(),
    })
}
