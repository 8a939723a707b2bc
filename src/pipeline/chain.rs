//! Raw meshes through the whole pipeline: parametrize each, align each parametrization to the
//! first one's, remesh each over the icosphere K. The remeshes are ordered point clouds in
//! correspondence through K (vertex v of every remesh sits at K's point v of its aligned
//! parametrization), ready for [`crate::kendall`]. With [`ChainOptions::register`], the
//! family is registered groupwise after the alignment ([`crate::register::group`]) and every
//! member is remeshed through its registered map instead.
//!
//! The algorithms never compare vertex indices across inputs: the meshes may have any
//! connectivity.

use super::PipelineError;
use crate::align::{align_to_with_progress, AlignOptions, AlignResult, AlignTarget};
use crate::mesh::Mesh;
use crate::param::{parametrize, ParamOptions, Parametrization};
use crate::progress::Progress;
use crate::register::group::{register_group, GroupOptions, GroupRegistration};
use crate::remesh::{remesh, NormalSource, ParametrizedSurface, Remesh};
use crate::sphere::icosphere;
use crate::sphere::rotation::{mat_t_vec, Mat3, IDENTITY};
use serde::Serialize;
use std::time::Instant;

/// Options of [`chain`].
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ChainOptions {
    /// Level L of the icosphere K the surfaces are remeshed over (10·4^L + 2 points). Default
    /// 5 (10,242 points): within a few tenths of a percent of the bounding-box diagonal on the
    /// shared meshes (Hausdorff 0.06–3.3 %), and where the alignment was evaluated.
    pub level: u32,
    /// Parametrization options (default [`ParamOptions::default`]: the pure log² energy, whose
    /// maps of different poses correspond).
    pub param: ParamOptions,
    /// Alignment options (default: [`AlignOptions::default`]); the normal fields are matched on
    /// K of level `min(level, align.level)`: level 5 (10,242 points) is where the alignment was
    /// evaluated, a finer K only costs time there.
    pub align: AlignOptions,
    /// Normals carried to K with every remesh (default: interpolated vertex normals).
    pub normals: NormalSource,
    /// Groupwise registration of the family after the alignment (default None: the rigid
    /// chain). Its K level is set to `level`.
    pub register: Option<GroupOptions>,
}

impl Default for ChainOptions {
    fn default() -> Self {
        ChainOptions {
            level: 5,
            param: ParamOptions::default(),
            align: AlignOptions::default(),
            normals: NormalSource::Vertex,
            register: None,
        }
    }
}

/// One input through the chain.
#[derive(Debug, Clone)]
pub struct ChainMember {
    /// Its parametrization (sphere points #V by 3, statistics).
    pub parametrization: Parametrization,
    /// The rotation R̂ of its sphere onto the first input's (the identity for the first).
    pub rotation: Mat3,
    /// The alignment (absent for the first input, the reference).
    pub alignment: Option<AlignResult>,
    /// Its registered sphere points (#V by 3, with [`ChainOptions::register`]): the remesh is
    /// taken through them.
    pub registered: Option<Vec<[f64; 3]>>,
    /// Its remesh over K through the aligned parametrization: positions φ(R̂ᵀv) (#K by 3) with
    /// K's faces, and normals.
    pub remesh: Remesh,
    /// Wall time of this member (parametrization + alignment + remesh), seconds.
    pub time_s: f64,
}

impl ChainMember {
    /// The sphere points the remesh was taken through: the registered ones with
    /// [`ChainOptions::register`], else the aligned ones (#V by 3, the input's vertex order).
    pub fn final_sphere(&self) -> Vec<[f64; 3]> {
        self.registered
            .clone()
            .unwrap_or_else(|| self.aligned_sphere())
    }

    /// The aligned sphere points R̂ s (#V by 3, the input's vertex order).
    pub fn aligned_sphere(&self) -> Vec<[f64; 3]> {
        self.parametrization
            .sphere
            .iter()
            .map(|p| crate::sphere::rotation::mat_vec(&self.rotation, *p))
            .collect()
    }
}

/// The result of [`chain`].
#[derive(Debug, Clone)]
pub struct Chain {
    /// K level the members are remeshed over.
    pub level: u32,
    /// The icosphere K (its faces are every remesh's faces).
    pub k: Mesh,
    /// One member per input, in input order.
    pub members: Vec<ChainMember>,
    /// The groupwise registration's record (with [`ChainOptions::register`]).
    pub registration: Option<GroupRegistration>,
    /// Wall time, seconds.
    pub time_s: f64,
}

impl Chain {
    /// The remeshed point clouds (#K by 3 each), in input order.
    pub(crate) fn clouds(&self) -> Vec<Vec<[f64; 3]>> {
        self.members
            .iter()
            .map(|m| m.remesh.mesh.positions().to_vec())
            .collect()
    }
}

/// Runs the chain on `meshes` (closed genus-0 surfaces of any connectivity; at least one, two
/// with [`ChainOptions::register`]): each
/// is parametrized (`opts.param`), its parametrization aligned to the first input's
/// (`opts.align`, on K of level `min(opts.level, opts.align.level)`) and remeshed over K of
/// level `opts.level`. Errors name the input ([`PipelineError::Input`]).
///
/// Reports each member as a phase "member i/n" (inside which the stages report their own
/// phases) to `progress`.
pub fn chain(
    meshes: &[Mesh],
    opts: &ChainOptions,
    progress: &dyn Progress,
) -> Result<Chain, PipelineError> {
    if meshes.is_empty() {
        return Err(PipelineError::TooFewInputs {
            given: 0,
            needed: 1,
        });
    }
    if opts.register.is_some() && meshes.len() < 2 {
        return Err(PipelineError::TooFewInputs {
            given: meshes.len(),
            needed: 2,
        });
    }
    opts.param.validate()?;
    opts.align.validate()?;
    if let Some(g) = &opts.register {
        g.pairwise.validate()?;
    }
    let t0 = Instant::now();
    let k = icosphere(opts.level)?;
    let align_level = opts.level.min(opts.align.level);
    let mut target: Option<AlignTarget> = None;
    let mut members = Vec::with_capacity(meshes.len());
    for (i, mesh) in meshes.iter().enumerate() {
        progress.begin(&format!("member {}/{}", i + 1, meshes.len()), None);
        let member = run_member(mesh, &k, align_level, &mut target, opts, progress)
            .map_err(|e| e.for_input(i, format!("input {i}")));
        progress.end();
        members.push(member?);
    }
    let registration = match &opts.register {
        None => None,
        Some(g) => {
            let g = GroupOptions {
                level: opts.level,
                ..g.clone()
            };
            let surfaces: Vec<ParametrizedSurface> = meshes
                .iter()
                .zip(&members)
                .map(|(m, c)| ParametrizedSurface::from_points(m.clone(), c.aligned_sphere()))
                .collect::<Result<_, _>>()?;
            let r = register_group(&surfaces, &g, progress)?;
            for ((member, ps), sphere) in members.iter_mut().zip(&surfaces).zip(&r.spheres) {
                let reg = ParametrizedSurface::from_points(ps.surface.clone(), sphere.clone())?;
                member.remesh = remesh(&reg, &k, opts.normals)?;
                member.registered = Some(sphere.clone());
            }
            Some(r)
        }
    };
    Ok(Chain {
        level: opts.level,
        k,
        members,
        registration,
        time_s: t0.elapsed().as_secs_f64(),
    })
}

/// One member: parametrize, align to `target` (set from the first member), remesh.
fn run_member(
    mesh: &Mesh,
    k: &Mesh,
    align_level: u32,
    target: &mut Option<AlignTarget>,
    opts: &ChainOptions,
    progress: &dyn Progress,
) -> Result<ChainMember, PipelineError> {
    let t0 = Instant::now();
    let parametrization = parametrize(mesh, &opts.param, progress)?;
    let ps = ParametrizedSurface::from_parametrization(mesh.clone(), &parametrization)?;
    let (rotation, alignment) = match target {
        None => {
            *target = Some(AlignTarget::new(&ps, align_level, opts.align.normals)?);
            (IDENTITY, None)
        }
        Some(t) => {
            let r = align_to_with_progress(t, &ps, &opts.align, progress)?;
            (r.rotation, Some(r))
        }
    };
    // The aligned parametrization R̂ s sampled at v is the original one sampled at R̂ᵀv: K is
    // turned instead of building a second locator for the turned sphere.
    let k_turned = k.with_positions(
        k.positions()
            .iter()
            .map(|v| mat_t_vec(&rotation, *v))
            .collect(),
    )?;
    let remesh = remesh(&ps, &k_turned, opts.normals)?;
    Ok(ChainMember {
        parametrization,
        rotation,
        alignment,
        registered: None,
        remesh,
        time_s: t0.elapsed().as_secs_f64(),
    })
}
