//! Stage *param*: every member read (a label map through its surface), checked and
//! parametrized, through the cache.

use super::records::{MemberRecord, ParamSummary};
use super::work::*;
use crate::io::read_mesh;
use crate::mesh::Mesh;
use crate::param::{parametrize, ParamOptions, ParamReport};
use crate::pipeline::cache::{file_hash, key, Cache, Key};
use crate::pipeline::PipelineError;
use crate::sphere::rotation::IDENTITY;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Stage *read*: the mesh of a member file; a label map gives its surface with `surface`.
pub(super) fn read_member(
    path: &Path,
    surface: &crate::volume::SurfaceOptions,
) -> Result<Mesh, PipelineError> {
    if crate::volume::is_label_map_path(path) {
        return Ok(crate::volume::surface_from_file(path, surface)?.mesh);
    }
    Ok(read_mesh(path)?.mesh)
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
    let p = parametrize(mesh, opts)?;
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

/// What [`param_cached`] returns: the parametrization's cache key, the mesh, its sphere points
/// (`#V by 3`) and its summary.
pub(crate) type ParamCached = (Key, Mesh, Vec<[f64; 3]>, ParamSummary);

/// The parametrization of one mesh file through the cache (`cache/param`): its key, sphere
/// points and report; computed and stored when missing (the stages read, check, param). Used
/// by [`study_members`](super::study_members) and by distributed runners that parametrize the members elsewhere (the
/// same key, the same bytes).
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
        key("param", &[&hash, &opts_json, &surface_json])
    } else {
        key("param", &[&hash, &opts_json])
    };
    let mesh = read_member(path, surface)?;
    let mark = |s: &mut ParamSummary| s.cached = true;
    if let Some((s, summary)) = cache_get(cache, "param", &k, mesh.num_vertices(), mark) {
        return Ok((k, mesh, s, summary));
    }
    check_member(&mesh)?;
    let (sphere, summary) = param_member(&mesh, opts)?;
    cache_put(cache, "param", &k, &sphere, &summary)?;
    Ok((k, mesh, sphere, summary))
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
            Ok((k, mesh, sphere, summary)) => {
                rec.time_s += if summary.cached { 0.0 } else { dt };
                rec.param = Some(summary);
                work.push(Work {
                    mesh: Some(mesh),
                    param_key: Some(k),
                    sphere: Some(sphere),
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
