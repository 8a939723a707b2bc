//! Groupwise registration: every member of a family registered to the family's own evolving
//! template, so that the result does not depend on which member comes first.
//!
//! 1. Features: every member's Laplace–Beltrami eigenpairs, once (members in parallel, each
//!    solve sequential), and its heat kernel signatures at the diffusion times of the first
//!    member, so that all members' features are comparable.
//! 2. Round 0 (the chain): every member after the first is registered to the first
//!    ([`super::register_to`] with the first member prepared once: rigid stage included); the
//!    first keeps its map.
//! 3. Template: the features of the template at the vertices v of K (level
//!    [`GroupOptions::level`]) are the mean over the members of each member's features at its
//!    registered map, F_T(v) = (1/n) Σ_i F_i(φ_i'(v)); its shape is the Karcher mean
//!    ([`crate::kendall::karcher_mean`], O(3)) of the members remeshed over K through their maps.
//!    Both live on K, whose own points are the template's parametrization.
//! 4. Rounds 1, 2, ...: every member is registered to the template by the warp schedule from its
//!    current map (no rigid stage: the maps are already in the template's frame), then the
//!    template is recomputed; stop when the Kendall distance ρ between successive means is below
//!    [`GroupOptions::tol`] or after [`GroupOptions::max_rounds`] rounds.
//!
//! Members are registered in parallel (rayon tasks); each registration is deterministic and
//! independent of the others, so the result does not depend on the thread count.

use super::features::{diffusion_times, heat_signatures, spectrum, Spectrum};
use super::objective::FeatureField;
use super::{
    flat, register_fields, register_prepared, FieldPair, RegisterError, RegisterOptions,
    RegisterTarget,
};
use crate::align::AlignTarget;
use crate::kendall::align::Group;
use crate::kendall::{distance, karcher_mean, Kind, MeanOptions};
use crate::mesh::Mesh;
use crate::progress::{Progress, Silent, StepCounter};
use crate::remesh::{remesh, NormalSource, ParametrizedSurface};
use crate::sphere::icosphere::icosphere;
use crate::sphere::rotation::IDENTITY;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// Options of [`register_group`].
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GroupOptions {
    /// Options of each pairwise registration (default [`RegisterOptions::default`]).
    pub pairwise: RegisterOptions,
    /// Level of K for the template's features and the Karcher mean (default 5, the level the
    /// targets are stated at).
    pub level: u32,
    /// Rounds against the template after the chain (default 2).
    pub max_rounds: usize,
    /// Stop when successive means are closer than this Kendall ρ (default 1e-3 rad).
    pub tol: f64,
}

impl Default for GroupOptions {
    fn default() -> Self {
        GroupOptions {
            pairwise: RegisterOptions::default(),
            level: 5,
            max_rounds: 2,
            tol: 1e-3,
        }
    }
}

impl GroupOptions {
    /// Checks every option: the pairwise options, K's level, a finite non-negative `tol`.
    pub(crate) fn validate(&self) -> Result<(), crate::options::OptionError> {
        self.pairwise.validate()?;
        crate::sphere::icosphere::require_level("level", self.level)?;
        crate::options::require(
            self.tol.is_finite() && self.tol >= 0.0,
            "tol",
            self.tol,
            "must be finite and at least 0",
        )
    }
}

/// One round of [`register_group`].
#[derive(Debug, Clone, Serialize)]
pub struct Round {
    /// Kendall ρ between this round's mean and the previous one (NaN for the chain).
    pub mean_change: f64,
    /// Largest ρ of a member to the mean.
    pub max_rho: f64,
    /// Untangling failures (members whose map came from the fallback projection).
    pub fallbacks: usize,
    /// Seconds.
    pub time_s: f64,
}

/// How sure one member's groupwise registration is: the basin decision is made when the member
/// is registered to the first (the chain), so its confidence is the chain's; the template
/// rounds then start from the chain's map.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct MemberCheck {
    /// The chain registration's confidence (`super::confidence`; `None` for the first
    /// member, the chain's reference).
    pub confidence: Option<f64>,
    /// The chain registration's correspondence distortion onto the first member.
    pub distortion: Option<f64>,
    /// The chain registration's basin margin (`None`: one finalist, or the first member).
    pub basin_margin: Option<f64>,
    /// Correspondence distortion of the final map onto the final round's mean shape (NaN
    /// without template rounds).
    pub distortion_to_mean: f64,
    /// The chain registration's warnings.
    pub warnings: Vec<String>,
}

/// Result of [`register_group`].
#[derive(Debug, Clone, Serialize)]
pub struct GroupRegistration {
    /// Every member's registered sphere points (its vertex order and faces).
    #[serde(skip)]
    pub spheres: Vec<Vec<[f64; 3]>>,
    /// The final Karcher mean pre-shape over K (#K by 3).
    #[serde(skip)]
    pub mean: Vec<[f64; 3]>,
    /// Every member's remesh over K through its registered map (#K by 3 each).
    #[serde(skip)]
    pub remeshes: Vec<Vec<[f64; 3]>>,
    /// The Karcher mean of round 0 (every member registered to the first) over K.
    #[serde(skip)]
    pub chain_mean: Vec<[f64; 3]>,
    /// Per member, in the members' order: the confidence of its registration.
    pub members: Vec<MemberCheck>,
    /// Per round (the chain first).
    pub rounds: Vec<Round>,
    /// Flipped faces summed over the members' final maps (0).
    pub flips: usize,
    /// Seconds for the eigenpairs of every member.
    pub features_time_s: f64,
    /// Seconds in all.
    pub time_s: f64,
}

/// The members at their current maps, their remeshes over K and the Karcher mean.
type Template = (
    Vec<ParametrizedSurface>,
    Vec<Vec<[f64; 3]>>,
    crate::kendall::MeanResult,
);

/// A member's feature field: its parametrization's locator and its `dim` features per vertex.
fn member_field<'a>(ps: &'a ParametrizedSurface, f: &'a [f64], dim: usize) -> FeatureField<'a> {
    FeatureField {
        locator: &ps.locator,
        values: f,
        dim,
    }
}

/// Remeshes and the Karcher mean of the members at their maps `spheres`.
fn mean_of(
    members: &[ParametrizedSurface],
    spheres: &[Vec<[f64; 3]>],
    k: &Mesh,
) -> Result<Template, RegisterError> {
    let parts: Vec<(ParametrizedSurface, Vec<[f64; 3]>)> = members
        .par_iter()
        .zip(spheres)
        .map(|(m, s)| {
            let sm = m
                .surface
                .with_positions(s.clone())
                .map_err(crate::remesh::RemeshError::from)?;
            let ps = ParametrizedSurface::new(m.surface.clone(), &sm)?;
            let cloud = remesh(&ps, k, NormalSource::Vertex)?
                .mesh
                .positions()
                .to_vec();
            Ok((ps, cloud))
        })
        .collect::<Result<_, RegisterError>>()?;
    let (pss, clouds): (Vec<_>, Vec<_>) = parts.into_iter().unzip();
    let mean = karcher_mean(&clouds, Group::O3, &MeanOptions::default())?;
    Ok((pss, clouds, mean))
}

/// Every member's eigenpairs, in parallel, one progress step each ("eigenpairs").
fn spectra(
    members: &[ParametrizedSurface],
    eigenpairs: usize,
    progress: &dyn Progress,
) -> Result<Vec<Spectrum>, RegisterError> {
    progress.begin("eigenpairs", Some(members.len() as u64));
    let steps = StepCounter::new(progress);
    let specs = members
        .par_iter()
        .enumerate()
        .map(|(i, m)| {
            let s = spectrum(&m.surface, eigenpairs, i);
            steps.step();
            s
        })
        .collect::<Result<_, _>>()?;
    progress.end();
    Ok(specs)
}

/// The chain: every member of `rest` (with its spectrum) registered onto the prepared first
/// member, in parallel ("chain").
fn chain_to(
    target: &RegisterTarget,
    rest: &[ParametrizedSurface],
    specs: &[Spectrum],
    po: &RegisterOptions,
    progress: &dyn Progress,
) -> Result<Vec<super::Registration>, RegisterError> {
    progress.begin("chain", Some(rest.len() as u64));
    let steps = StepCounter::new(progress);
    let chain = rest
        .par_iter()
        .zip(specs)
        .map(|(b, sb)| {
            let r = register_prepared(target, b, sb, po, &Silent);
            steps.step();
            r
        })
        .collect::<Result<_, _>>()?;
    progress.end();
    Ok(chain)
}

/// The template's features on K: the mean of the members' features (`dim` per vertex) at
/// their maps `pss`.
fn template_features(
    pss: &[ParametrizedSurface],
    feats: &[Vec<f64>],
    dim: usize,
    k: &Mesh,
) -> Vec<f64> {
    let sampled: Vec<Vec<f64>> = pss
        .par_iter()
        .zip(feats)
        .map(|(ps, f)| member_field(ps, f, dim).sample(k.positions()))
        .collect();
    let n = pss.len();
    let mut tf = vec![0.0; k.num_vertices() * dim];
    for s in &sampled {
        for (t, x) in tf.iter_mut().zip(s) {
            *t += x / n as f64;
        }
    }
    tf
}

/// One round: every member (at its current map) registered onto the template, from the
/// identity, in parallel, one progress step each.
fn to_template(
    template: &ParametrizedSurface,
    tfield: &FeatureField,
    pss: &[ParametrizedSurface],
    feats: &[Vec<f64>],
    ks: &Mesh,
    po: &RegisterOptions,
    progress: &dyn Progress,
) -> Result<Vec<super::Registration>, RegisterError> {
    let steps = StepCounter::new(progress);
    pss.par_iter()
        .zip(feats)
        .map(|(ps, f)| {
            let field = member_field(ps, f, tfield.dim);
            let pair = FieldPair {
                a: template,
                field_a: tfield,
                b: ps,
                field_b: &field,
                ks,
                spectral: None,
            };
            let r = register_fields(&pair, &[IDENTITY], 0, po, &Silent);
            steps.step();
            r
        })
        .collect()
}

/// Registers every member to the family's evolving template (see the module documentation).
/// `members`: the surfaces with their parametrizations (any connectivity each).
///
/// Reports its phases ("eigenpairs", "chain", "round 1", ...) to `progress`, one step per
/// member.
pub fn register_group(
    members: &[ParametrizedSurface],
    opts: &GroupOptions,
    progress: &dyn Progress,
) -> Result<GroupRegistration, RegisterError> {
    let t0 = Instant::now();
    if members.len() < 2 {
        return Err(RegisterError::TooFewMembers(members.len()));
    }
    opts.validate()?;
    let po = &opts.pairwise;
    let k = icosphere(opts.level)?;
    let n = members.len();
    let specs = spectra(members, po.eigenpairs, progress)?;
    let features_time_s = t0.elapsed().as_secs_f64();
    let times = diffusion_times(&specs[0], po.times);
    let feats: Vec<Vec<f64>> = specs
        .par_iter()
        .map(|s| flat(&heat_signatures(s, &times)))
        .collect();
    let dim = times.len();
    // Round 0: the chain to the first member, prepared once.
    let tr = Instant::now();
    let target = RegisterTarget {
        surface: &members[0],
        align: AlignTarget::new(&members[0], po.align.level, po.align.normals)?,
        times: times.clone(),
        features: feats[0].clone(),
        spectrum: specs[0].clone(),
    };
    let chain = chain_to(&target, &members[1..], &specs[1..], po, progress)?;
    let mut fallbacks = chain
        .iter()
        .filter(|r| r.final_step.projection.is_some())
        .count();
    let mut checks: Vec<MemberCheck> = vec![MemberCheck {
        distortion_to_mean: f64::NAN,
        ..MemberCheck::default()
    }];
    checks.extend(chain.iter().map(|r| MemberCheck {
        confidence: Some(r.confidence),
        distortion: Some(r.distortion),
        basin_margin: r.basin_margin,
        distortion_to_mean: f64::NAN,
        warnings: r.warnings.clone(),
    }));
    let mut spheres: Vec<Vec<[f64; 3]>> = vec![members[0].locator.points().to_vec()];
    spheres.extend(chain.into_iter().map(|r| r.sphere));
    let (mut pss, mut clouds, mut mean) = mean_of(members, &spheres, &k)?;
    let chain_mean = mean.mean.clone();
    let mut rounds = vec![Round {
        mean_change: f64::NAN,
        max_rho: mean.max_distance,
        fallbacks,
        time_s: tr.elapsed().as_secs_f64(),
    }];
    let ks = icosphere(po.sample_level)?;
    for round in 0..opts.max_rounds {
        let tr = Instant::now();
        let tf = template_features(&pss, &feats, dim, &k);
        let mean_mesh = k
            .with_positions(mean.mean.clone())
            .map_err(crate::remesh::RemeshError::from)?;
        let template = ParametrizedSurface::new(mean_mesh, &k)?;
        let tfield = FeatureField {
            locator: &template.locator,
            values: &tf,
            dim,
        };
        progress.begin(&format!("round {}", round + 1), Some(n as u64));
        let next = to_template(&template, &tfield, &pss, &feats, &ks, po, progress)?;
        progress.end();
        fallbacks = next
            .iter()
            .filter(|r| r.final_step.projection.is_some())
            .count();
        for (c, r) in checks.iter_mut().zip(&next) {
            c.distortion_to_mean = r.distortion;
        }
        spheres = next.into_iter().map(|r| r.sphere).collect();
        let prev = mean.mean.clone();
        (pss, clouds, mean) = mean_of(members, &spheres, &k)?;
        let change = distance(&prev, &mean.mean, Group::O3, Kind::Riemannian)?;
        rounds.push(Round {
            mean_change: change,
            max_rho: mean.max_distance,
            fallbacks,
            time_s: tr.elapsed().as_secs_f64(),
        });
        if change < opts.tol {
            break;
        }
    }
    let flips = pss
        .par_iter()
        .map(|p| crate::param::metrics::measure_map(&p.surface, p.locator.points()).flips)
        .sum();
    Ok(GroupRegistration {
        spheres,
        mean: mean.mean,
        remeshes: clouds,
        chain_mean,
        members: checks,
        rounds,
        flips,
        features_time_s,
        time_s: t0.elapsed().as_secs_f64(),
    })
}
