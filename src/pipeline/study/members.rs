//! The per-member part of a study ([`study_members`]), one function per stage: read, check and
//! parametrize every member ([`param_cached`]), pick the reference, align every good member to
//! it, optionally register the aligned members groupwise, and remesh every good member over K.
//! Every stage goes through the on-disk [`Cache`] and isolates its failures: a member that fails
//! is marked [`MemberStatus::Failed`] with the library's message and the study goes on.
//!
//! **Cache keys** (content hashes, [`crate::pipeline::cache::key`]): the parametrization by the
//! file's hash and the parametrization options; the alignment by the member's and the
//! reference's parametrization keys, the alignment options and the matching level; the
//! registration by its options and every good member's parametrization key and rotation; the
//! remesh by the parametrization key, the rotation, K's level, the quality flag and (with
//! registration) the registration key.

use super::options::StudyOptions;
use super::records::{
    AlignSummary, MemberRecord, MemberStatus, ParamSummary, RegisterSummary, RemeshSummary,
};
use crate::align::{align_to, AlignTarget};
use crate::io::{read_mesh, write_npy_positions, IoError};
use crate::mesh::Mesh;
use crate::options::OptionError;
use crate::param::{parametrize, ParamOptions, ParamReport};
use crate::pipeline::cache::{file_hash, key, points_from_bytes, points_to_bytes, Cache, Key};
use crate::pipeline::PipelineError;
use crate::progress::Progress;
use crate::register::group::{register_group_with_progress, GroupOptions, MemberCheck};
use crate::remesh::{quality_report, remesh, NormalSource, ParametrizedSurface};
use crate::sphere::icosphere;
use crate::sphere::rotation::{mat_t_vec, mat_vec, Mat3, IDENTITY};
use rayon::prelude::*;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The per-member part of a study ([`study_members`]). Serializable without its point clouds
/// and K, which [`Members::reload`] restores from the study folder, so a distributed runner can
/// hand it from one process to another.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Members {
    /// One record per input, in input order.
    pub records: Vec<MemberRecord>,
    /// Indices (into `records`) of the good members, in order.
    pub good: Vec<usize>,
    /// Their remeshes over K (`#K by 3` each), in the order of `good`.
    #[serde(skip)]
    pub clouds: Vec<Vec<[f64; 3]>>,
    /// The reference member (index into `records`), if any member parametrized.
    pub reference: Option<usize>,
    /// How the reference was chosen, in words ([`StudyOptions::reference`]).
    pub reference_rule: String,
    /// K's level.
    pub level: u32,
    /// K.
    #[serde(skip, default = "empty_k")]
    pub k: Mesh,
    /// Seconds per stage: param, reference, align, register, remesh.
    pub times: Vec<(String, f64)>,
    /// Damaged cache entries that were met and recomputed ([`Cache::warnings`]).
    #[serde(default)]
    pub cache_warnings: Vec<String>,
}

fn empty_k() -> Mesh {
    icosphere(0).unwrap_or_else(|_| unreachable!("level 0 exists"))
}

impl Members {
    /// Restores K and the good members' clouds from the `.npy` files of the study folder `out`
    /// (after deserializing).
    pub fn reload(&mut self, out: &Path) -> Result<(), PipelineError> {
        self.k = icosphere(self.level)?;
        self.clouds = self
            .cloud_paths(out)
            .iter()
            .map(|p| crate::io::read_npy_points(p))
            .collect::<Result<_, _>>()?;
        Ok(())
    }

    /// The names of the good members, in order.
    pub fn names(&self) -> Vec<String> {
        self.good
            .iter()
            .map(|&i| self.records[i].name.clone())
            .collect()
    }

    /// The `.npy` files of the good members' remeshes (absolute, under the study folder).
    pub fn cloud_paths(&self, out: &Path) -> Vec<PathBuf> {
        self.good
            .iter()
            .filter_map(|&i| self.records[i].remesh.as_ref().map(|r| out.join(&r.points)))
            .collect()
    }
}

/// Whether `f` is a mesh file by its extension (`.obj`, `.ply`, `.off`, `.stl`, `.gii`, `.vtk`,
/// `.vtp`, any case) or a label map ([`crate::volume::is_label_map_path`]).
fn is_mesh_file(f: &Path) -> bool {
    f.is_file()
        && (f.extension().is_some_and(|x| {
            ["obj", "ply", "off", "stl", "gii", "vtk", "vtp"]
                .contains(&x.to_string_lossy().to_ascii_lowercase().as_str())
        }) || crate::volume::is_label_map_path(f))
}

/// The last component of `p` as a group name (`"inputs"` when it has none, as for `/` or `.`).
fn folder_name(p: &Path) -> String {
    std::fs::canonicalize(p)
        .ok()
        .as_deref()
        .unwrap_or(p)
        .file_name()
        .map_or_else(|| "inputs".into(), |s| s.to_string_lossy().into_owned())
}

/// Mesh files among `paths`, each with its default group: a folder is expanded to the mesh files
/// it contains (sorted by name; `.obj`, `.ply`, `.off`, `.stl`; not recursive), which form the
/// group named after the folder; a file is its own entry in the group of the folder it is in. A
/// path that does not exist is kept: it becomes a failed member with the reader's message.
pub fn expand_inputs_grouped(paths: &[PathBuf]) -> Vec<(PathBuf, String)> {
    let mut out = Vec::new();
    for p in paths {
        if p.is_dir() {
            let group = folder_name(p);
            let mut inside: Vec<PathBuf> = std::fs::read_dir(p)
                .into_iter()
                .flatten()
                .flatten()
                .map(|e| e.path())
                .filter(|f| is_mesh_file(f))
                .collect();
            inside.sort();
            out.extend(inside.into_iter().map(|f| (f, group.clone())));
        } else {
            let parent = p.parent().filter(|q| !q.as_os_str().is_empty());
            let group = folder_name(parent.unwrap_or(Path::new(".")));
            out.push((p.clone(), group));
        }
    }
    out
}

/// Mesh files among `paths`, with folders expanded ([`expand_inputs_grouped`] without the
/// groups).
pub fn expand_inputs(paths: &[PathBuf]) -> Vec<PathBuf> {
    expand_inputs_grouped(paths)
        .into_iter()
        .map(|(p, _)| p)
        .collect()
}

/// Unique names from file stems (`horse-01`, and `blob_2` for a second `blob`).
fn names_of(paths: &[PathBuf]) -> Vec<String> {
    let stems: Vec<String> = paths
        .iter()
        .map(|p| {
            p.file_stem()
                .map_or_else(|| "input".into(), |s| s.to_string_lossy().into_owned())
        })
        .collect();
    let mut out = Vec::with_capacity(stems.len());
    for (i, s) in stems.iter().enumerate() {
        let before = stems[..i].iter().filter(|t| *t == s).count();
        out.push(if before == 0 {
            s.clone()
        } else {
            format!("{s}_{}", before + 1)
        });
    }
    out
}

/// The state of one member through the stages (internal).
struct Work {
    /// The mesh (after the param stage).
    mesh: Option<Mesh>,
    /// Its parametrization's cache key.
    param_key: Option<Key>,
    /// Its sphere points, `None` once the member failed.
    sphere: Option<Vec<[f64; 3]>>,
    /// R̂ of its alignment (identity for the reference and after registration).
    rotation: Mat3,
    /// Its remesh over K.
    cloud: Option<Vec<[f64; 3]>>,
}

impl Work {
    /// The state of a member whose parametrization failed.
    fn failed() -> Self {
        Work {
            mesh: None,
            param_key: None,
            sphere: None,
            rotation: IDENTITY,
            cloud: None,
        }
    }

    /// The parametrization key, or the empty key.
    fn key(&self) -> Key {
        self.param_key.clone().unwrap_or(Key(String::new()))
    }

    /// The member's mesh with sphere points `sphere` (K when the mesh is missing).
    fn surface(
        &self,
        k: &Mesh,
        sphere: Vec<[f64; 3]>,
    ) -> Result<ParametrizedSurface, PipelineError> {
        let mesh = self.mesh.clone().unwrap_or_else(|| k.clone());
        Ok(ParametrizedSurface::from_points(mesh, sphere)?)
    }

    /// The member's mesh with its (unaligned) sphere points.
    fn parametrized(&self, k: &Mesh) -> Result<ParametrizedSurface, PipelineError> {
        self.surface(k, self.sphere.clone().unwrap_or_default())
    }
}

/// What every stage shares: the options, the cache, K and the progress sink.
struct Stages<'a> {
    opts: &'a StudyOptions,
    cache: &'a Cache,
    k: &'a Mesh,
    progress: &'a dyn Progress,
}

/// Runs `f` over `items` `jobs` at a time (0: all at once), reporting each finished batch.
fn in_batches<T: Send, R: Send>(
    items: Vec<T>,
    jobs: usize,
    progress: &dyn Progress,
    f: impl Fn(T) -> R + Sync + Send,
) -> Vec<R> {
    let batch = if jobs == 0 {
        rayon::current_num_threads().max(1)
    } else {
        jobs
    };
    let mut out = Vec::with_capacity(items.len());
    let mut it = items.into_iter().peekable();
    while it.peek().is_some() {
        let chunk: Vec<T> = it.by_ref().take(batch).collect();
        out.extend(chunk.into_par_iter().map(&f).collect::<Vec<R>>());
        progress.advance(out.len() as u64);
    }
    out
}

/// Points and summary of a cache entry (`stage/key.bin` and `.json`) with `n` points, marked
/// cached; `None` when missing, unreadable or of another size.
fn cache_get<S: DeserializeOwned>(
    cache: &Cache,
    stage: &str,
    k: &Key,
    n: usize,
    mark: impl Fn(&mut S),
) -> Option<(Vec<[f64; 3]>, S)> {
    let p = points_from_bytes(&cache.get(stage, k, "bin")?)?;
    let mut s = serde_json::from_slice::<S>(&cache.get(stage, k, "json")?).ok()?;
    if p.len() != n {
        return None;
    }
    mark(&mut s);
    Some((p, s))
}

/// Stores points and summary as a cache entry (`stage/key.bin` and `.json`).
fn cache_put<S: Serialize>(
    cache: &Cache,
    stage: &str,
    k: &Key,
    points: &[[f64; 3]],
    summary: &S,
) -> Result<(), PipelineError> {
    cache.put(stage, k, "bin", &points_to_bytes(points))?;
    cache.put(
        stage,
        k,
        "json",
        serde_json::to_string(summary)
            .unwrap_or_default()
            .as_bytes(),
    )?;
    Ok(())
}

/// Stage *read*: the mesh of a member file; a label map gives its surface with `surface`.
fn read_member(
    path: &Path,
    surface: &crate::volume::SurfaceOptions,
) -> Result<Mesh, PipelineError> {
    if crate::volume::is_label_map_path(path) {
        return Ok(crate::volume::surface_from_file(path, surface)?.mesh);
    }
    Ok(read_mesh(path)?.mesh)
}

/// Stage *check*: the member must be a closed, oriented genus-0 manifold.
fn check_member(mesh: &Mesh) -> Result<(), PipelineError> {
    mesh.require_genus_zero()?;
    Ok(())
}

/// Stage *param*: the spherical parametrization of a checked mesh, and its summary.
fn param_member(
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
pub type ParamCached = (Key, Mesh, Vec<[f64; 3]>, ParamSummary);

/// The parametrization of one mesh file through the cache (`cache/param`): its key, sphere
/// points and report; computed and stored when missing (the stages read, check, param). Used
/// by [`study_members`] and by distributed runners that parametrize the members elsewhere (the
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
pub fn param_cached_with(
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
fn param_stage(s: &Stages, paths: &[PathBuf], records: &mut [MemberRecord]) -> Vec<Work> {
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

/// The reference: the named member if it parametrized, else (without a name) the first good
/// member.
fn choose_reference(records: &[MemberRecord], reference: Option<&str>) -> Option<usize> {
    match reference {
        Some(r) => records
            .iter()
            .position(|m| (m.name == r || m.path == r) && m.is_ok()),
        None => records.iter().position(MemberRecord::is_ok),
    }
}

/// One member aligned to `target` through the cache (`cache/align`, key `ak`).
fn align_member(
    s: &Stages,
    target: &AlignTarget,
    w: &Work,
    ak: &Key,
) -> Result<AlignSummary, PipelineError> {
    if let Some(b) = s.cache.get("align", ak, "json") {
        if let Ok(mut a) = serde_json::from_slice::<AlignSummary>(&b) {
            a.cached = true;
            return Ok(a);
        }
    }
    let a = align_to(target, &w.parametrized(s.k)?, &s.opts.align)?;
    let summary = AlignSummary {
        rotation: a.rotation,
        rotation_angle_deg: a.rotation_angle_deg,
        h_per_point: a.h_per_point,
        ambiguous: a.ambiguous,
        warning: a.warning(),
        time_s: a.time_s,
        cached: false,
    };
    s.cache.put(
        "align",
        ak,
        "json",
        serde_json::to_string(&summary)
            .unwrap_or_default()
            .as_bytes(),
    )?;
    Ok(summary)
}

/// Stage *align*: every good member but the reference `r` aligned to it (phase "align"); a
/// failure drops the member.
fn align_stage(
    s: &Stages,
    work: &mut [Work],
    records: &mut [MemberRecord],
    r: usize,
) -> Result<(), PipelineError> {
    let level = s.opts.level.min(s.opts.align.level);
    let target = AlignTarget::new(&work[r].parametrized(s.k)?, level, s.opts.align.normals)?;
    let ref_key = work[r].key();
    let align_json = serde_json::to_string(&s.opts.align).unwrap_or_default();
    let level = level.to_string();
    let todo: Vec<(usize, &Work)> = work
        .iter()
        .enumerate()
        .filter(|(i, w)| *i != r && w.sphere.is_some())
        .collect();
    s.progress.begin("align", Some(todo.len() as u64));
    let aligned = in_batches(todo, s.opts.jobs, s.progress, |(i, w)| {
        let t0 = Instant::now();
        let ak = key("align", &[&w.key().0, &ref_key.0, &align_json, &level]);
        let res = align_member(s, &target, w, &ak);
        let dt = match &res {
            Ok(a) if a.cached => 0.0,
            _ => t0.elapsed().as_secs_f64(),
        };
        (i, res, dt)
    });
    s.progress.end();
    for (i, res, dt) in aligned {
        match res {
            Ok(a) => {
                work[i].rotation = a.rotation;
                records[i].time_s += dt;
                records[i].align = Some(a);
            }
            Err(e) => {
                records[i].fail(&format!("alignment: {e}"));
                work[i].sphere = None;
            }
        }
    }
    Ok(())
}

/// Stage *register*: the aligned good members registered groupwise with `g` (its level set to
/// the study's), through the cache (`cache/register`); their registered maps (already in the
/// reference's frame) replace the aligned ones. Returns the registration's key.
fn register_stage(
    s: &Stages,
    work: &mut [Work],
    records: &mut [MemberRecord],
    g: &GroupOptions,
) -> Result<String, PipelineError> {
    let g = GroupOptions {
        level: s.opts.level,
        ..g.clone()
    };
    let good: Vec<usize> = (0..work.len())
        .filter(|&i| work[i].sphere.is_some())
        .collect();
    let mut parts = vec![serde_json::to_string(&g).unwrap_or_default()];
    for &i in &good {
        parts.push(work[i].key().0);
        parts.push(serde_json::to_string(&work[i].rotation).unwrap_or_default());
    }
    let refs: Vec<&str> = parts.iter().map(String::as_str).collect();
    let gk = key("register", &refs);
    let member_key = |j: usize| Key(format!("{}-{j}", gk.0));
    let cached: Option<Vec<Vec<[f64; 3]>>> = good
        .iter()
        .enumerate()
        .map(|(j, &i)| {
            let n = work[i].sphere.as_ref().map_or(0, Vec::len);
            s.cache
                .get("register", &member_key(j), "bin")
                .and_then(|b| points_from_bytes(&b))
                .filter(|p| p.len() == n)
        })
        .collect();
    // The members' registration checks beside their maps (absent from caches written before
    // them: the checks are then unknown, the maps still valid).
    let cached_checks: Vec<MemberCheck> = (0..good.len())
        .map(|j| {
            s.cache
                .get("register", &member_key(j), "json")
                .and_then(|b| serde_json::from_slice(&b).ok())
                .unwrap_or_default()
        })
        .collect();
    let from_cache = cached.is_some();
    let (spheres, checks) = match cached {
        Some(c) if good.len() >= 2 => (c, cached_checks),
        _ if good.len() < 2 => (Vec::new(), Vec::new()),
        _ => {
            let surfaces: Vec<ParametrizedSurface> = good
                .iter()
                .map(|&i| {
                    let w = &work[i];
                    let aligned = w
                        .sphere
                        .as_ref()
                        .map(|sp| sp.iter().map(|p| mat_vec(&w.rotation, *p)).collect())
                        .unwrap_or_default();
                    w.surface(s.k, aligned)
                })
                .collect::<Result<_, _>>()?;
            let r = register_group_with_progress(&surfaces, &g, s.progress)?;
            for (j, (sphere, check)) in r.spheres.iter().zip(&r.members).enumerate() {
                s.cache
                    .put("register", &member_key(j), "bin", &points_to_bytes(sphere))?;
                let json = serde_json::to_vec(check).unwrap_or_default();
                s.cache.put("register", &member_key(j), "json", &json)?;
            }
            (r.spheres, r.members)
        }
    };
    let summaries: Vec<Option<RegisterSummary>> = good
        .par_iter()
        .zip(&spheres)
        .zip(&checks)
        .map(|((&i, sphere), check)| {
            let w = &work[i];
            let mesh = w.mesh.as_ref()?;
            let aligned: Vec<[f64; 3]> = w
                .sphere
                .as_ref()?
                .iter()
                .map(|p| mat_vec(&w.rotation, *p))
                .collect();
            let before = crate::param::metrics::measure_map(mesh, &aligned);
            let after = crate::param::metrics::measure_map(mesh, sphere);
            let moved: f64 = aligned
                .iter()
                .zip(sphere)
                .map(|(a, b)| crate::sphere::spherical::arc(*a, *b))
                .sum::<f64>()
                / aligned.len().max(1) as f64;
            let log2 = |m: &crate::param::metrics::MapMetrics| {
                m.energies.get("log2").copied().unwrap_or(f64::NAN)
            };
            Some(RegisterSummary {
                log2_before: log2(&before),
                log2_after: log2(&after),
                max_anisotropy_after: after.max_anisotropy,
                flips: after.flips,
                cover_degree: after.cover_degree,
                mean_move_deg: moved.to_degrees(),
                confidence: check.confidence,
                distortion: check.distortion,
                warnings: check.warnings.clone(),
                cached: from_cache,
            })
        })
        .collect();
    for ((&i, sphere), summary) in good.iter().zip(spheres).zip(summaries) {
        work[i].sphere = Some(sphere);
        work[i].rotation = IDENTITY;
        records[i].register = summary;
    }
    Ok(gk.0)
}

/// One member remeshed over K through its aligned (or registered) parametrization and the
/// cache (`cache/remesh`), with its quality report when asked.
fn remesh_member(
    s: &Stages,
    w: &Work,
    register_key: Option<&str>,
) -> Result<(Vec<[f64; 3]>, RemeshSummary), PipelineError> {
    let pk = w.key();
    let rot = serde_json::to_string(&w.rotation).unwrap_or_default();
    let level = s.opts.level.to_string();
    let q = s.opts.quality.to_string();
    let rk = match register_key {
        None => key("remesh", &[&pk.0, &rot, &level, &q]),
        Some(g) => key("remesh", &[&pk.0, &rot, &level, &q, g]),
    };
    let mark = |r: &mut RemeshSummary| r.cached = true;
    if let Some(hit) = cache_get(s.cache, "remesh", &rk, s.k.num_vertices(), mark) {
        return Ok(hit);
    }
    let ps = w.parametrized(s.k)?;
    // The aligned parametrization R̂ s sampled at v is the original sampled at R̂ᵀv.
    let k_turned = s.k.with_positions(
        s.k.positions()
            .iter()
            .map(|v| mat_t_vec(&w.rotation, *v))
            .collect(),
    )?;
    let r = remesh(&ps, &k_turned, NormalSource::Vertex)?;
    let (hausdorff_rel, below_5deg_percent, warnings) = if s.opts.quality {
        let qr = quality_report(&ps.surface, &r.mesh);
        (
            Some(qr.hausdorff_rel),
            Some(qr.remesh_below_5deg_percent()),
            qr.warnings(),
        )
    } else {
        (None, None, Vec::new())
    };
    let summary = RemeshSummary {
        points: String::new(),
        hausdorff_rel,
        below_5deg_percent,
        warnings,
        cached: false,
    };
    cache_put(s.cache, "remesh", &rk, r.mesh.positions(), &summary)?;
    Ok((r.mesh.positions().to_vec(), summary))
}

/// Stage *remesh*: every good member over K (phase "remesh"), its cloud written to
/// `out/members/NAME_kL.npy`; a failure drops the member.
fn remesh_stage(
    s: &Stages,
    out: &Path,
    work: &mut [Work],
    records: &mut [MemberRecord],
    register_key: Option<&str>,
) -> Result<(), PipelineError> {
    let todo: Vec<(usize, &Work)> = work
        .iter()
        .enumerate()
        .filter(|(_, w)| w.sphere.is_some())
        .collect();
    s.progress.begin("remesh", Some(todo.len() as u64));
    let remeshed = in_batches(todo, s.opts.jobs, s.progress, |(i, w)| {
        let t0 = Instant::now();
        let res = remesh_member(s, w, register_key);
        (i, res, t0.elapsed().as_secs_f64())
    });
    s.progress.end();
    for (i, res, dt) in remeshed {
        match res {
            Ok((p, mut r)) => {
                let file = format!("members/{}_k{}.npy", records[i].name, s.opts.level);
                write_npy_positions(&out.join(&file), &p)?;
                r.points = file;
                if !r.cached {
                    records[i].time_s += dt;
                }
                records[i].remesh = Some(r);
                work[i].cloud = Some(p);
            }
            Err(e) => records[i].fail(&format!("remesh: {e}")),
        }
    }
    Ok(())
}

/// What [`prepare`] returns: the member files, their unique names and their groups.
type Prepared = (Vec<PathBuf>, Vec<String>, Vec<String>);

/// The inputs of a study: validated options, the expanded paths with their unique names and
/// groups, the named reference among them, the output and members folders prepared.
fn prepare(inputs: &[PathBuf], out: &Path, opts: &StudyOptions) -> Result<Prepared, PipelineError> {
    opts.validate()?;
    let (paths, mut groups): (Vec<PathBuf>, Vec<String>) =
        expand_inputs_grouped(inputs).into_iter().unzip();
    if paths.is_empty() {
        return Err(PipelineError::TooFewInputs {
            given: 0,
            needed: 2,
        });
    }
    let names = names_of(&paths);
    if let Some(r) = &opts.reference {
        if !names
            .iter()
            .zip(&paths)
            .any(|(n, p)| n == r || p.display().to_string() == *r)
        {
            return Err(OptionError::new(
                "reference",
                r,
                format!("is not one of the inputs ({})", names.join(", ")),
            )
            .into());
        }
    }
    if let Some(table) = &opts.groups {
        let missing: Vec<&str> = names
            .iter()
            .filter(|n| !table.contains_key(*n))
            .map(String::as_str)
            .collect();
        if !missing.is_empty() {
            return Err(OptionError::new(
                "groups",
                format!("a table of {} names", table.len()),
                format!("has no group for {}", missing.join(", ")),
            )
            .into());
        }
        groups = names.iter().map(|n| table[n].clone()).collect();
    }
    crate::io::prepare_output_dir(out)?;
    let members_dir = out.join("members");
    std::fs::create_dir_all(&members_dir).map_err(|error| IoError::Io {
        path: members_dir.clone(),
        error,
    })?;
    Ok((paths, names, groups))
}

/// The member's rigidly aligned map remeshed over `k` (for the medoid pass).
fn coarse_cloud(s: &Stages, w: &Work, k: &Mesh) -> Result<Vec<[f64; 3]>, PipelineError> {
    let ps = w.parametrized(s.k)?;
    let k_turned = k.with_positions(
        k.positions()
            .iter()
            .map(|v| mat_t_vec(&w.rotation, *v))
            .collect(),
    )?;
    Ok(remesh(&ps, &k_turned, NormalSource::Vertex)?
        .mesh
        .positions()
        .to_vec())
}

/// Stage *reference* (without a named one): every good member aligned to `first`, remeshed over
/// K of level [`super::options::MEDOID_LEVEL`], and the member with the least sum of Kendall
/// distances to the others (ties to the earlier input). Returns it and the rule in words.
fn medoid_reference(
    s: &Stages,
    work: &mut [Work],
    records: &mut [MemberRecord],
    first: usize,
) -> Result<(usize, String), PipelineError> {
    align_stage(s, work, records, first)?;
    let level = s.opts.level.min(super::options::MEDOID_LEVEL);
    let k = icosphere(level)?;
    let good: Vec<usize> = (0..work.len())
        .filter(|&i| work[i].sphere.is_some())
        .collect();
    let clouds: Vec<Vec<[f64; 3]>> = good
        .par_iter()
        .map(|&i| coarse_cloud(s, &work[i], &k))
        .collect::<Result<_, _>>()?;
    if clouds.len() < 3 {
        return Ok((
            first,
            "the first member that parametrizes (fewer than 3 members)".into(),
        ));
    }
    let d = crate::kendall::pairwise_distances(
        &clouds,
        s.opts.group,
        crate::kendall::Kind::Riemannian,
    )?;
    let sums: Vec<f64> = d.iter().map(|row| row.iter().sum()).collect();
    let mut best = 0;
    for (j, &x) in sums.iter().enumerate() {
        if x < sums[best] {
            best = j;
        }
    }
    let medoid = good[best];
    let rule = format!(
        "the medoid of a first rigid pass (every member aligned to {} and remeshed over K level {level}; least sum of Kendall distances, {:.4})",
        records[first].name, sums[best]
    );
    Ok((medoid, rule))
}

/// Runs `f`, recording its seconds under `stage` in `times`.
fn timed<R>(times: &mut Vec<(String, f64)>, stage: &str, f: impl FnOnce() -> R) -> R {
    let t = Instant::now();
    let r = f();
    times.push((stage.to_string(), t.elapsed().as_secs_f64()));
    r
}

/// The per-member stages of a study of `inputs` (files or folders) into `out`: check and
/// parametrize every member, align every good one to the reference, remesh over K; each
/// member's remesh is written to `out/members/NAME_kL.npy`. Progress: the phases "param",
/// "align", "remesh" (one step per member).
pub fn study_members(
    inputs: &[PathBuf],
    out: &Path,
    opts: &StudyOptions,
    progress: &dyn Progress,
) -> Result<Members, PipelineError> {
    let (paths, names, groups) = prepare(inputs, out, opts)?;
    let cache = Cache::new(out.join("cache"));
    let k = icosphere(opts.level)?;
    let s = Stages {
        opts,
        cache: &cache,
        k: &k,
        progress,
    };
    let mut records: Vec<MemberRecord> = names
        .iter()
        .zip(&paths)
        .zip(groups)
        .map(|((n, p), g)| MemberRecord::new(n.clone(), p.display().to_string(), g))
        .collect();
    let mut times = Vec::new();
    let mut work = timed(&mut times, "param", || {
        param_stage(&s, &paths, &mut records)
    });
    // Without a named reference the first pass aligns to the first good member; the medoid's
    // alignment is kept when the medoid is that member, redone otherwise.
    let mut aligned = false;
    let chosen = choose_reference(&records, opts.reference.as_deref());
    let (reference, reference_rule) = match (&opts.reference, chosen) {
        (_, None) => (None, String::new()),
        (Some(_), Some(r)) => (Some(r), "given by name".to_string()),
        (None, Some(first)) => {
            let (m, rule) = timed(&mut times, "reference", || {
                medoid_reference(&s, &mut work, &mut records, first)
            })?;
            aligned = m == first;
            if !aligned {
                records[m].align = None;
                work[m].rotation = IDENTITY;
            }
            (Some(m), rule)
        }
    };
    timed(&mut times, "align", || match reference {
        Some(r) if !aligned => align_stage(&s, &mut work, &mut records, r),
        _ => Ok(()),
    })?;
    let register_key = match &opts.register {
        Some(g) => Some(timed(&mut times, "register", || {
            register_stage(&s, &mut work, &mut records, g)
        })?),
        None => None,
    };
    timed(&mut times, "remesh", || {
        remesh_stage(&s, out, &mut work, &mut records, register_key.as_deref())
    })?;
    let good: Vec<usize> = (0..records.len())
        .filter(|&i| records[i].status == MemberStatus::Ok && work[i].cloud.is_some())
        .collect();
    let clouds = good
        .iter()
        .map(|&i| work[i].cloud.take().unwrap_or_default())
        .collect();
    Ok(Members {
        records,
        good,
        clouds,
        reference,
        reference_rule,
        level: opts.level,
        k,
        times,
        cache_warnings: cache.warnings(),
    })
}
