//! Stage *param*: every member read (a label map through its surface), checked and
//! parametrized, through the cache.

use super::records::{MemberRecord, ParamSummary};
use super::work::*;
use crate::io::read_mesh;
use crate::mesh::pose::{in_canonical_pose, Pose};
use crate::mesh::Mesh;
use crate::param::{parametrize, ParamOptions, ParamReport};
use crate::pipeline::cache::{file_hash, key, Cache, Key};
use crate::pipeline::PipelineError;
use crate::sphere::rotation::IDENTITY;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Part of every parametrization key: the map is of the member in its canonical pose.
const POSED: &str = "canonical pose";

/// Stage *read*: the mesh of a member file (a label map gives its surface with `surface`),
/// moved into its canonical pose ([`crate::mesh::pose`]), so that nothing a study computes
/// depends on the frame of the member's file; and the pose (`None`, the mesh as read, when no
/// triangle has positive area: the check or the parametrization then says why).
pub(super) fn read_member(
    path: &Path,
    surface: &crate::volume::SurfaceOptions,
) -> Result<(Mesh, Option<Pose>), PipelineError> {
    let mesh = if crate::volume::is_label_map_path(path) {
        crate::volume::surface_from_file(path, surface)?.mesh
    } else {
        read_mesh(path)?.mesh
    };
    match in_canonical_pose(&mesh) {
        Some(posed) => {
            let (m, pose) = posed?;
            Ok((m, Some(pose)))
        }
        None => Ok((mesh, None)),
    }
}

/// Stage *check*: the member must be a closed, oriented genus-0 manifold.
pub(super) fn check_member(mesh: &Mesh) -> Result<(), PipelineError> {
    mesh.require_genus_zero()?;
    Ok(())
}

/// Stage *param*: the spherical parametrization of a checked mesh, and its summary.
pub(super) fn param_member(
    mesh: &Mesh,
    opts: &ParamOptions,
) -> Result<(Vec<[f64; 3]>, ParamSummary), PipelineError> {
    let p = parametrize(mesh, opts, &crate::progress::Silent)?;
    let r: ParamReport = p.report(mesh.num_faces(), opts);
    let summary = ParamSummary {
        vertices: r.vertices,
        faces: r.faces,
        energy: r.energy,
        flips: r.metrics.flips,
        cover_degree: r.metrics.cover_degree,
        max_anisotropy: r.metrics.max_anisotropy,
        time_s: r.time_s,
        cached: false,
    };
    Ok((p.sphere, summary))
}

/// What [`param_cached`] returns.
#[derive(Debug, Clone)]
pub struct ParamCached {
    /// The parametrization's cache key.
    pub key: Key,
    /// The member's mesh, in its canonical pose.
    pub mesh: Mesh,
    /// That pose (`None` when no triangle has positive area).
    pub pose: Option<Pose>,
    /// Its sphere points (`#V by 3`).
    pub sphere: Vec<[f64; 3]>,
    /// Its summary.
    pub summary: ParamSummary,
}

/// The parametrization of one mesh file through the cache (`cache/param`), in the mesh's
/// canonical pose: its key, posed mesh, pose, sphere points and report; computed and stored
/// when missing (the stages read, check, param). Used by
/// [`study_members`](super::study_members) and by distributed runners that parametrize the
/// members elsewhere (the same key, the same bytes).
pub fn param_cached(
    path: &Path,
    cache: &Cache,
    opts: &ParamOptions,
) -> Result<ParamCached, PipelineError> {
    param_cached_with(path, cache, opts, &crate::volume::SurfaceOptions::default())
}

/// [`param_cached`] with the options that make a label-map member's surface (part of its
/// cache key; a mesh file's key does not depend on them).
pub(crate) fn param_cached_with(
    path: &Path,
    cache: &Cache,
    opts: &ParamOptions,
    surface: &crate::volume::SurfaceOptions,
) -> Result<ParamCached, PipelineError> {
    let hash = file_hash(path)?;
    let opts_json = serde_json::to_string(opts).unwrap_or_default();
    let k = if crate::volume::is_label_map_path(path) {
        let surface_json = serde_json::to_string(surface).unwrap_or_default();
        key("param", &[POSED, &hash, &opts_json, &surface_json])
    } else {
        key("param", &[POSED, &hash, &opts_json])
    };
    let (mesh, pose) = read_member(path, surface)?;
    let mark = |s: &mut ParamSummary| s.cached = true;
    let (sphere, summary) = match cache_get(cache, "param", &k, mesh.num_vertices(), mark) {
        Some(hit) => hit,
        None => {
            check_member(&mesh)?;
            let (sphere, summary) = param_member(&mesh, opts)?;
            cache_put(cache, "param", &k, &sphere, &summary)?;
            (sphere, summary)
        }
    };
    Ok(ParamCached {
        key: k,
        mesh,
        pose,
        sphere,
        summary,
    })
}

/// Every member through [`param_cached`], `jobs` at a time (phase "param"); failures marked
/// on their records.
pub(super) fn param_stage(
    s: &Stages,
    paths: &[PathBuf],
    records: &mut [MemberRecord],
) -> Vec<Work> {
    s.progress.begin("param", Some(paths.len() as u64));
    let params = in_batches(paths.to_vec(), s.opts.jobs, s.progress, |p| {
        let t0 = Instant::now();
        let res = param_cached_with(&p, s.cache, &s.opts.param, &s.opts.surface);
        (res, t0.elapsed().as_secs_f64())
    });
    s.progress.end();
    let mut work = Vec::with_capacity(paths.len());
    for (rec, (res, dt)) in records.iter_mut().zip(params) {
        match res {
            Ok(p) => {
                rec.time_s += if p.summary.cached { 0.0 } else { dt };
                rec.param = Some(p.summary);
                rec.pose = p.pose;
                work.push(Work {
                    mesh: Some(p.mesh),
                    param_key: Some(p.key),
                    sphere: Some(p.sphere),
                    rotation: IDENTITY,
                    cloud: None,
                });
            }
            Err(e) => {
                rec.fail(&e.to_string());
                work.push(Work::failed());
            }
        }
    }
    work
}
