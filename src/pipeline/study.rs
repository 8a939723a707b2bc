//! A study of a collection of closed genus-0 surfaces, end to end: every member checked,
//! parametrized, aligned to a reference and remeshed over the icosphere K (the per-member
//! stages, cached on disk and isolated: a member that fails is listed with its reason and the
//! study goes on), then over the good members the Kendall distance matrix, the Karcher mean,
//! tangent PCA, a 2-D map of the distances (classical MDS), the geodesic between the two
//! farthest members and compatible textures, written as `summary.json`, CSV, meshes, PNGs and a
//! report (`report.md`, `report.html`).
//!
//! The work is split so that a distributed runner can take the parts that scale:
//! [`study_members`] (the per-member stages), the distance matrix (computed in-process by
//! [`crate::kendall::pairwise_distances`], or tile by tile elsewhere with
//! [`crate::kendall::distance_block`], bitwise equal), and [`study_finish`] (statistics,
//! pictures, report). [`study`] runs the three in-process.
//!
//! **Cache** ([`super::cache`]): the parametrization of a member is keyed by the content hash of
//! its file and the parametrization options; its alignment by its own and the reference's
//! parametrization keys and the alignment options; its remesh by its parametrization key, its
//! rotation and K's level. Rerunning a study recomputes nothing that did not change; changing
//! one file recomputes that member (and, if it is the reference, every alignment); an
//! interrupted study resumes from the last entry written.

use super::ablation::one_line;
use super::cache::{file_hash, key, points_from_bytes, points_to_bytes, Cache, Key};
use super::PipelineError;
use crate::align::{align_to, AlignOptions, AlignTarget};
use crate::io::atomic::write_atomic;
use crate::io::{read_mesh, write_mesh, write_npy_positions, IoError};
use crate::kendall::{classical_mds, geodesic, karcher_mean, tangent_pca, MeanOptions};
use crate::mesh::Mesh;
use crate::options::{require, OptionError};
use crate::param::{parametrize, ParamOptions, ParamReport};
use crate::procrustes::Group;
use crate::progress::Progress;
use crate::register::group::{register_group_with_progress, GroupOptions};
use crate::remesh::{quality_report, remesh, NormalSource, ParametrizedSurface};
use crate::render::{render, Panel, RenderOptions, View};
use crate::sphere::icosphere;
use crate::sphere::rotation::{mat_t_vec, mat_vec, Mat3, IDENTITY};
use crate::texture::{textured_mesh, Texture, TexturedMesh};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Options of a study.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StudyOptions {
    /// Level L of the icosphere K the members are remeshed over. Default 5 (10,242 points, where
    /// the alignment was evaluated; Hausdorff 0.06–3.3 % of the diagonal on the shared meshes).
    pub level: u32,
    /// The member every other is aligned to, by name (file stem) or path. Default: the first
    /// member that parametrizes.
    pub reference: Option<String>,
    /// Group quotiented out in shape space (default O(3), as Mio, Bowers et al.).
    pub group: Group,
    /// Members processed at once (each stage's members in parallel); 0 = one per worker thread.
    /// Default 0. Results do not depend on it.
    pub jobs: usize,
    /// Parametrization options (default [`super::chain::family_param_options`]: the pure log²
    /// energy, whose maps of different poses correspond).
    pub param: ParamOptions,
    /// Alignment options (default [`AlignOptions::default`]); the normal fields are matched on
    /// K of level `min(level, align.level)`.
    pub align: AlignOptions,
    /// Principal modes pictured (default 3).
    pub pca_modes: usize,
    /// Frames of the geodesic between the two farthest members (default 5).
    pub geodesic_frames: usize,
    /// Compute the remesh quality (Hausdorff distance, slivers) of every member (default true:
    /// 0.1–0.3 s per member at level 5).
    pub quality: bool,
    /// Groupwise registration of the aligned members before they are remeshed
    /// ([`crate::register::group`]: every member registered to the family's evolving Karcher
    /// mean over K; its K level is set to `level`). Default `None`: the rigid alignment only.
    /// The registered maps are cached under the keys of every good member and the options, so
    /// a change of one member registers the family again.
    pub register: Option<GroupOptions>,
}

impl Default for StudyOptions {
    fn default() -> Self {
        StudyOptions {
            level: 5,
            reference: None,
            group: Group::O3,
            jobs: 0,
            param: super::chain::family_param_options(),
            align: AlignOptions::default(),
            pca_modes: 3,
            geodesic_frames: 5,
            quality: true,
            register: None,
        }
    }
}

impl StudyOptions {
    /// Rejects out-of-range options (before any work).
    pub fn validate(&self) -> Result<(), OptionError> {
        require(
            self.level <= crate::sphere::icosphere::MAX_LEVEL,
            "level",
            self.level,
            "must be at most 8",
        )?;
        require(
            self.geodesic_frames >= 2,
            "geodesic_frames",
            self.geodesic_frames,
            "must be at least 2",
        )?;
        self.param.validate()?;
        self.align.validate()?;
        Ok(())
    }
}

/// The parametrization of a member, as recorded in the summary.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ParamSummary {
    /// Vertices of the mesh.
    pub vertices: usize,
    /// Faces of the mesh.
    pub faces: usize,
    /// The minimized energy of the map.
    pub energy: f64,
    /// Flipped triangles (0).
    pub flips: usize,
    /// Cover degree (1).
    pub cover_degree: f64,
    /// Max Γ/γ of the map.
    pub max_anisotropy: f64,
    /// Seconds of the parametrization when it was computed.
    pub time_s: f64,
    /// Whether it came from the cache.
    pub cached: bool,
}

/// The alignment of a member to the reference, as recorded in the summary.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct AlignSummary {
    /// R̂ (rows): the member's aligned sphere points are R̂ s.
    pub rotation: Mat3,
    /// Angle of R̂, degrees.
    pub rotation_angle_deg: f64,
    /// H(R̂) / #K.
    pub h_per_point: f64,
    /// Whether the choice was ambiguous ([`crate::align::AlignResult::ambiguous`]).
    pub ambiguous: bool,
    /// The warning in words, if ambiguous.
    pub warning: Option<String>,
    /// Seconds of the alignment when it was computed.
    pub time_s: f64,
    /// Whether it came from the cache.
    pub cached: bool,
}

/// The remesh of a member over K, as recorded in the summary.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RemeshSummary {
    /// The remesh's point cloud (`#K by 3` `.npy`), relative to the study folder.
    pub points: String,
    /// Hausdorff distance to the input / bounding-box diagonal (with the quality option).
    pub hausdorff_rel: Option<f64>,
    /// Percent of remesh triangles with a min angle below 5° (with the quality option).
    pub below_5deg_percent: Option<f64>,
    /// Warnings about a poor remesh.
    pub warnings: Vec<String>,
    /// Whether it came from the cache.
    pub cached: bool,
}

/// One input of the study.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct MemberRecord {
    /// Its name (file stem, made unique).
    pub name: String,
    /// Its path as given.
    pub path: String,
    /// `ok` or `failed`.
    pub status: String,
    /// The library's message when failed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// Its parametrization.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub param: Option<ParamSummary>,
    /// Its alignment (absent for the reference and for failed members).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub align: Option<AlignSummary>,
    /// Its remesh.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub remesh: Option<RemeshSummary>,
    /// Seconds spent on this member in this run (0 when everything came from the cache).
    pub time_s: f64,
}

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
    /// K's level.
    pub level: u32,
    /// K.
    #[serde(skip, default = "empty_k")]
    pub k: Mesh,
    /// Seconds per stage: param, align, remesh.
    pub times: Vec<(String, f64)>,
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

/// The whole study's summary (`summary.json`).
#[derive(Debug, Clone, Serialize)]
pub struct StudySummary {
    /// One object per input, in input order.
    pub shapes: Vec<MemberRecord>,
    /// The good members, in order.
    pub names: Vec<String>,
    /// The reference member's name.
    pub reference: Option<String>,
    /// The Kendall distance matrix over `names`.
    pub distances: Vec<Vec<f64>>,
    /// The mean shape's file (`mean.obj`; its pre-shape is `mean.npy`).
    pub mean: String,
    /// Karcher mean iterations and final tangent-mean norm.
    pub mean_iterations: usize,
    /// Final tangent-mean norm of the Karcher mean.
    pub mean_gradient_norm: f64,
    /// Each member's ρ to the mean, over `names`.
    pub distances_to_mean: Vec<f64>,
    /// Tangent PCA: variance explained per mode and cumulated.
    pub pca: PcaSummary,
    /// The 2-D classical MDS of the distances: one point per name.
    pub mds: Vec<Vec<f64>>,
    /// The two farthest members (names) and their distance.
    pub farthest: Option<(String, String, f64)>,
    /// The pictures written, relative to the study folder.
    pub pictures: Vec<String>,
    /// Seconds per stage.
    pub time_s: Vec<(String, f64)>,
    /// The options used.
    pub options: StudyOptions,
}

/// Tangent PCA in the summary.
#[derive(Debug, Clone, Serialize)]
pub struct PcaSummary {
    /// Fraction of the total variance per mode.
    pub variance: Vec<f64>,
    /// Cumulated fractions.
    pub cumulative: Vec<f64>,
    /// Standard deviation per mode, radians.
    pub std_devs: Vec<f64>,
}

/// Mesh files among `paths`, with folders expanded to the mesh files they contain (sorted by
/// name; `.obj`, `.ply`, `.off`, `.stl`; not recursive). A path that does not exist is kept:
/// it becomes a failed member with the reader's message.
pub fn expand_inputs(paths: &[PathBuf]) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for p in paths {
        if p.is_dir() {
            let mut inside: Vec<PathBuf> = std::fs::read_dir(p)
                .into_iter()
                .flatten()
                .flatten()
                .map(|e| e.path())
                .filter(|f| {
                    f.is_file()
                        && f.extension().is_some_and(|x| {
                            ["obj", "ply", "off", "stl"]
                                .contains(&x.to_string_lossy().to_ascii_lowercase().as_str())
                        })
                })
                .collect();
            inside.sort();
            out.extend(inside);
        } else {
            out.push(p.clone());
        }
    }
    out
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

fn io_err(path: &Path, e: std::io::Error) -> PipelineError {
    PipelineError::Io(IoError::Io {
        path: path.to_path_buf(),
        error: e,
    })
}

/// The state of one member through the stages (internal).
struct Work {
    mesh: Option<Mesh>,
    param_key: Option<Key>,
    sphere: Option<Vec<[f64; 3]>>,
    rotation: Mat3,
    cloud: Option<Vec<[f64; 3]>>,
    t: f64,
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

/// What [`param_cached`] returns: the parametrization's cache key, the mesh, its sphere points
/// (`#V by 3`) and its summary.
pub type ParamCached = (Key, Mesh, Vec<[f64; 3]>, ParamSummary);

/// The parametrization of one mesh file through the cache (`cache/param`): its key, sphere
/// points and report; computed and stored when missing. Used by [`study_members`] and by
/// distributed runners that parametrize the members elsewhere (the same key, the same bytes).
pub fn param_cached(
    path: &Path,
    cache: &Cache,
    opts: &ParamOptions,
) -> Result<ParamCached, PipelineError> {
    let hash = file_hash(path)?;
    let opts_json = serde_json::to_string(opts).unwrap_or_default();
    let k = key("param", &[&hash, &opts_json]);
    let mesh = read_mesh(path)?.mesh;
    if let (Some(b), Some(j)) = (
        cache.get("param", &k, "bin"),
        cache.get("param", &k, "json"),
    ) {
        if let (Some(s), Ok(mut summary)) = (
            points_from_bytes(&b),
            serde_json::from_slice::<ParamSummary>(&j),
        ) {
            if s.len() == mesh.num_vertices() {
                summary.cached = true;
                return Ok((k, mesh, s, summary));
            }
        }
    }
    let report = mesh.require_genus_zero();
    if let Err(e) = report {
        return Err(e.into());
    }
    let p = parametrize(&mesh, opts)?;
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
    cache.put("param", &k, "bin", &points_to_bytes(&p.sphere))?;
    cache.put(
        "param",
        &k,
        "json",
        serde_json::to_string(&summary)
            .unwrap_or_default()
            .as_bytes(),
    )?;
    Ok((k, mesh, p.sphere, summary))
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
    opts.validate()?;
    let paths = expand_inputs(inputs);
    if paths.is_empty() {
        return Err(PipelineError::TooFewInputs {
            given: 0,
            needed: 2,
        });
    }
    crate::io::prepare_output_dir(out)?;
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
    let cache = Cache::new(out.join("cache"));
    let members_dir = out.join("members");
    std::fs::create_dir_all(&members_dir).map_err(|e| io_err(&members_dir, e))?;
    let mut records: Vec<MemberRecord> = names
        .iter()
        .zip(&paths)
        .map(|(n, p)| MemberRecord {
            name: n.clone(),
            path: p.display().to_string(),
            status: "ok".into(),
            error: None,
            param: None,
            align: None,
            remesh: None,
            time_s: 0.0,
        })
        .collect();
    let mut times = Vec::new();

    // 1. Parametrize (through the cache).
    let t = Instant::now();
    progress.begin("param", Some(paths.len() as u64));
    let params = in_batches(paths.clone(), opts.jobs, progress, |p| {
        let t0 = Instant::now();
        (
            param_cached(&p, &cache, &opts.param),
            t0.elapsed().as_secs_f64(),
        )
    });
    progress.end();
    times.push(("param".to_string(), t.elapsed().as_secs_f64()));
    let mut work: Vec<Work> = Vec::with_capacity(paths.len());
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
                    t: 0.0,
                });
            }
            Err(e) => {
                rec.status = "failed".into();
                rec.error = Some(one_line(&e.to_string()));
                work.push(Work {
                    mesh: None,
                    param_key: None,
                    sphere: None,
                    rotation: IDENTITY,
                    cloud: None,
                    t: 0.0,
                });
            }
        }
    }
    let reference = match &opts.reference {
        Some(r) => records
            .iter()
            .position(|m| (m.name == *r || m.path == *r) && m.status == "ok"),
        None => records.iter().position(|m| m.status == "ok"),
    };

    // 2. Align every good member to the reference.
    let t = Instant::now();
    let k = icosphere(opts.level)?;
    if let Some(r) = reference {
        let ps_ref = ParametrizedSurface::from_points(
            work[r].mesh.clone().unwrap_or_else(|| k.clone()),
            work[r].sphere.clone().unwrap_or_default(),
        )?;
        let target = AlignTarget::new(
            &ps_ref,
            opts.level.min(opts.align.level),
            opts.align.normals,
        )?;
        let ref_key = work[r].param_key.clone().unwrap_or(Key(String::new()));
        let align_json = serde_json::to_string(&opts.align).unwrap_or_default();
        let level = opts.level.min(opts.align.level).to_string();
        let todo: Vec<usize> = (0..work.len())
            .filter(|&i| i != r && work[i].sphere.is_some())
            .collect();
        progress.begin("align", Some(todo.len() as u64));
        let jobs: Vec<(usize, &Work)> = todo.iter().map(|&i| (i, &work[i])).collect();
        let aligned = in_batches(jobs, opts.jobs, progress, |(i, w)| {
            let t0 = Instant::now();
            let pk = w.param_key.clone().unwrap_or(Key(String::new()));
            let ak = key("align", &[&pk.0, &ref_key.0, &align_json, &level]);
            if let Some(b) = cache.get("align", &ak, "json") {
                if let Ok(mut s) = serde_json::from_slice::<AlignSummary>(&b) {
                    s.cached = true;
                    return (i, Ok(s), 0.0);
                }
            }
            let res = (|| -> Result<AlignSummary, PipelineError> {
                let ps = ParametrizedSurface::from_points(
                    w.mesh.clone().unwrap_or_else(|| k.clone()),
                    w.sphere.clone().unwrap_or_default(),
                )?;
                let a = align_to(&target, &ps, &opts.align)?;
                let s = AlignSummary {
                    rotation: a.rotation,
                    rotation_angle_deg: a.rotation_angle_deg,
                    h_per_point: a.h_per_point,
                    ambiguous: a.ambiguous,
                    warning: a.warning(),
                    time_s: a.time_s,
                    cached: false,
                };
                cache.put(
                    "align",
                    &ak,
                    "json",
                    serde_json::to_string(&s).unwrap_or_default().as_bytes(),
                )?;
                Ok(s)
            })();
            (i, res, t0.elapsed().as_secs_f64())
        });
        progress.end();
        for (i, res, dt) in aligned {
            match res {
                Ok(s) => {
                    work[i].rotation = s.rotation;
                    records[i].time_s += dt;
                    records[i].align = Some(s);
                }
                Err(e) => {
                    records[i].status = "failed".into();
                    records[i].error = Some(one_line(&format!("alignment: {e}")));
                    work[i].sphere = None;
                }
            }
        }
    }
    times.push(("align".to_string(), t.elapsed().as_secs_f64()));

    // 2b. With `register`: the aligned members registered groupwise; their registered maps
    // (already in the reference's frame) replace the aligned ones.
    let mut register_key = None;
    if let Some(g) = &opts.register {
        let t = Instant::now();
        let g = GroupOptions {
            level: opts.level,
            ..g.clone()
        };
        let good: Vec<usize> = (0..work.len())
            .filter(|&i| work[i].sphere.is_some())
            .collect();
        let mut parts = vec![serde_json::to_string(&g).unwrap_or_default()];
        for &i in &good {
            parts.push(work[i].param_key.clone().unwrap_or(Key(String::new())).0);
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
                cache
                    .get("register", &member_key(j), "bin")
                    .and_then(|b| points_from_bytes(&b))
                    .filter(|p| p.len() == n)
            })
            .collect();
        let spheres = match cached {
            Some(s) if good.len() >= 2 => s,
            _ if good.len() < 2 => Vec::new(),
            _ => {
                let surfaces: Vec<ParametrizedSurface> = good
                    .iter()
                    .map(|&i| {
                        let w = &work[i];
                        let aligned = w
                            .sphere
                            .as_ref()
                            .map(|s| s.iter().map(|p| mat_vec(&w.rotation, *p)).collect())
                            .unwrap_or_default();
                        ParametrizedSurface::from_points(
                            w.mesh.clone().unwrap_or_else(|| k.clone()),
                            aligned,
                        )
                    })
                    .collect::<Result<_, _>>()?;
                let r = register_group_with_progress(&surfaces, &g, progress)?;
                for (j, sphere) in r.spheres.iter().enumerate() {
                    cache.put("register", &member_key(j), "bin", &points_to_bytes(sphere))?;
                }
                r.spheres
            }
        };
        for (&i, sphere) in good.iter().zip(spheres) {
            work[i].sphere = Some(sphere);
            work[i].rotation = IDENTITY;
        }
        register_key = Some(gk.0);
        times.push(("register".to_string(), t.elapsed().as_secs_f64()));
    }

    // 3. Remesh over K through the aligned (or registered) parametrization.
    let t = Instant::now();
    let todo: Vec<usize> = (0..work.len())
        .filter(|&i| work[i].sphere.is_some())
        .collect();
    progress.begin("remesh", Some(todo.len() as u64));
    let level = opts.level.to_string();
    let jobs: Vec<(usize, &Work)> = todo.iter().map(|&i| (i, &work[i])).collect();
    let remeshed = in_batches(jobs, opts.jobs, progress, |(i, w)| {
        let t0 = Instant::now();
        let res = (|| -> Result<(Vec<[f64; 3]>, RemeshSummary), PipelineError> {
            let pk = w.param_key.clone().unwrap_or(Key(String::new()));
            let rot = serde_json::to_string(&w.rotation).unwrap_or_default();
            let q = opts.quality.to_string();
            let rk = match &register_key {
                None => key("remesh", &[&pk.0, &rot, &level, &q]),
                Some(g) => key("remesh", &[&pk.0, &rot, &level, &q, g]),
            };
            if let (Some(b), Some(j)) = (
                cache.get("remesh", &rk, "bin"),
                cache.get("remesh", &rk, "json"),
            ) {
                if let (Some(p), Ok(mut s)) = (
                    points_from_bytes(&b),
                    serde_json::from_slice::<RemeshSummary>(&j),
                ) {
                    if p.len() == k.num_vertices() {
                        s.cached = true;
                        return Ok((p, s));
                    }
                }
            }
            let mesh = w.mesh.clone().unwrap_or_else(|| k.clone());
            let ps = ParametrizedSurface::from_points(
                mesh.clone(),
                w.sphere.clone().unwrap_or_default(),
            )?;
            // The aligned parametrization R̂ s sampled at v is the original sampled at R̂ᵀv.
            let k_turned = k.with_positions(
                k.positions()
                    .iter()
                    .map(|v| mat_t_vec(&w.rotation, *v))
                    .collect(),
            )?;
            let r = remesh(&ps, &k_turned, NormalSource::Vertex)?;
            let (hausdorff_rel, below_5deg_percent, warnings) = if opts.quality {
                let qr = quality_report(&mesh, &r.mesh);
                (
                    Some(qr.hausdorff_rel),
                    Some(qr.remesh_below_5deg_percent()),
                    qr.warnings(),
                )
            } else {
                (None, None, Vec::new())
            };
            let s = RemeshSummary {
                points: String::new(),
                hausdorff_rel,
                below_5deg_percent,
                warnings,
                cached: false,
            };
            cache.put("remesh", &rk, "bin", &points_to_bytes(r.mesh.positions()))?;
            cache.put(
                "remesh",
                &rk,
                "json",
                serde_json::to_string(&s).unwrap_or_default().as_bytes(),
            )?;
            Ok((r.mesh.positions().to_vec(), s))
        })();
        (i, res, t0.elapsed().as_secs_f64())
    });
    progress.end();
    for (i, res, dt) in remeshed {
        match res {
            Ok((p, mut s)) => {
                let file = format!("members/{}_k{}.npy", records[i].name, opts.level);
                write_npy_positions(&out.join(&file), &p)?;
                s.points = file;
                if !s.cached {
                    records[i].time_s += dt;
                }
                records[i].remesh = Some(s);
                work[i].cloud = Some(p);
            }
            Err(e) => {
                records[i].status = "failed".into();
                records[i].error = Some(one_line(&format!("remesh: {e}")));
            }
        }
        work[i].t = dt;
    }
    times.push(("remesh".to_string(), t.elapsed().as_secs_f64()));
    let good: Vec<usize> = (0..records.len())
        .filter(|&i| records[i].status == "ok" && work[i].cloud.is_some())
        .collect();
    let clouds = good
        .iter()
        .map(|&i| work[i].cloud.clone().unwrap_or_default())
        .collect();
    Ok(Members {
        records,
        good,
        clouds,
        reference,
        level: opts.level,
        k,
        times,
    })
}

/// Writes `text` to `path` atomically.
fn write_text(path: &Path, text: &str) -> Result<(), PipelineError> {
    write_atomic(path, |w| w.write_all(text.as_bytes()))?;
    Ok(())
}

/// A CSV field, quoted when needed.
fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// The statistics, pictures and report of a study over the good `members`, given their distance
/// matrix `distances` (over `members.names()`; from [`crate::kendall::pairwise_distances`] or
/// assembled from [`crate::kendall::distance_block`] tiles). Writes `summary.json`,
/// `distances.csv`, `mean.obj`, `mean.npy`, the PNGs, `report.md` and `report.html` into `out`.
/// Errors: fewer than two good members ([`PipelineError::TooFewInputs`]).
pub fn study_finish(
    out: &Path,
    opts: &StudyOptions,
    members: &Members,
    distances: Vec<Vec<f64>>,
    progress: &dyn Progress,
) -> Result<StudySummary, PipelineError> {
    let names = members.names();
    let n = names.len();
    if n < 2 {
        write_summary(out, members, opts, &names, &distances, None)?;
        return Err(PipelineError::TooFewInputs {
            given: n,
            needed: 2,
        });
    }
    let mut times = members.times.clone();
    let clouds = &members.clouds;
    let faces = members.k.faces().to_vec();
    let size = clouds
        .iter()
        .map(|c| crate::kendall::normalization(c).map(|m| m.size))
        .collect::<Result<Vec<f64>, _>>()?
        .iter()
        .sum::<f64>()
        / n as f64;
    progress.begin("statistics", None);
    let t = Instant::now();
    let mut csv = String::from("name");
    for nm in &names {
        csv.push(',');
        csv.push_str(&csv_field(nm));
    }
    csv.push('\n');
    for (nm, row) in names.iter().zip(&distances) {
        csv.push_str(&csv_field(nm));
        for x in row {
            csv.push_str(&format!(",{x:?}"));
        }
        csv.push('\n');
    }
    write_text(&out.join("distances.csv"), &csv)?;
    let mean = karcher_mean(clouds, opts.group, &MeanOptions::default())?;
    write_npy_positions(&out.join("mean.npy"), &mean.mean)?;
    let mean_mesh = Mesh::new(
        mean.mean.iter().map(|p| p.map(|x| x * size)).collect(),
        faces.clone(),
    )?;
    write_mesh(&out.join("mean.obj"), &mean_mesh)?;
    let pca = tangent_pca(clouds, &mean.mean, opts.group)?;
    let cumulative: Vec<f64> = pca
        .explained
        .iter()
        .scan(0.0, |c, e| {
            *c += e;
            Some(*c)
        })
        .collect();
    let mds = classical_mds(&distances, 2)?;
    let mut far: Option<(usize, usize, f64)> = None;
    for (i, row) in distances.iter().enumerate() {
        for (j, &d) in row.iter().enumerate().skip(i + 1) {
            if far.is_none_or(|(_, _, best)| d > best) {
                far = Some((i, j, d));
            }
        }
    }
    times.push(("statistics".to_string(), t.elapsed().as_secs_f64()));
    progress.end();

    progress.begin("pictures", None);
    let t = Instant::now();
    let k = &members.k;
    let tex = Texture::from_arg("checkerboard").map_err(|e| {
        PipelineError::Option(OptionError::new("texture", "checkerboard", e.to_string()))
    })?;
    let (k_tex, _) = textured_mesh(k, k.positions())
        .map_err(|e| PipelineError::Option(OptionError::new("texture", "K", e.to_string())))?;
    let (_, uvs, uv_faces) = k_tex.into_parts();
    let textured = |p: &[[f64; 3]], label: String| -> Result<Panel, PipelineError> {
        let mesh = Mesh::new(p.to_vec(), faces.clone())?;
        let tm = TexturedMesh::new(mesh, uvs.clone(), uv_faces.clone())
            .map_err(|e| PipelineError::Option(OptionError::new("texture", "K", e.to_string())))?;
        Ok(Panel::textured(tm, tex.clone()).labelled(label))
    };
    let view = View::default();
    let mut pictures = Vec::new();
    // Thumbnails: every member textured through K (one checkerboard: squares on corresponding
    // parts), in a grid.
    let cols = (n as f64).sqrt().ceil() as u32;
    let rows = (n as u32).div_ceil(cols);
    // Each member optimally aligned onto the mean (in the study's group), at the mean size, so
    // the thumbnails share one frame.
    let panels: Vec<Panel> = clouds
        .iter()
        .zip(&names)
        .map(|(c, nm)| {
            let (q, _) = crate::kendall::aligned_preshape(&mean.mean, c, opts.group)?;
            let p: Vec<[f64; 3]> = q.iter().map(|x| x.map(|v| v * size)).collect();
            textured(&p, nm.clone())
        })
        .collect::<Result<_, _>>()?;
    let opts_r = RenderOptions {
        width: 240 * cols,
        height: 240 * rows,
        columns: Some(cols),
        fill: 0.8,
        view,
        ..RenderOptions::default()
    };
    render(&panels, &opts_r)?
        .image
        .write_png(&out.join("thumbnails.png"))?;
    pictures.push("thumbnails.png".to_string());
    // The distance heat map and the MDS map.
    let mut hm = crate::plot::HeatMap::new(
        format!("Kendall distance ρ ({}), {} shapes", opts.group, n),
        names.clone(),
        distances.clone(),
    );
    hm.value_label = "ρ (rad)".into();
    hm.write_png(
        &out.join("distances.png"),
        (300 + 28 * n as u32).clamp(400, 1600),
    )?;
    pictures.push("distances.png".to_string());
    let mut sc = crate::plot::ScatterChart::new("Classical MDS of the distances");
    sc.x_label = "MDS 1".into();
    sc.y_label = "MDS 2".into();
    let mut series = crate::plot::ScatterSeries::new(
        "members",
        mds.points
            .iter()
            .map(|p| (p[0], p.get(1).copied().unwrap_or(0.0)))
            .collect(),
    );
    series.labels = names.clone();
    sc.series.push(series);
    sc.legend = crate::plot::LegendPosition::Hidden;
    sc.write_png(&out.join("mds.png"), 900, 700)?;
    pictures.push("mds.png".to_string());
    // The mean.
    let mean_panel = Panel::new(mean_mesh.clone()).labelled("Karcher mean");
    render(
        &[mean_panel],
        &RenderOptions {
            width: 400,
            height: 400,
            fill: 0.8,
            view,
            ..RenderOptions::default()
        },
    )?
    .image
    .write_png(&out.join("mean.png"))?;
    pictures.push("mean.png".to_string());
    // PCA modes at -2σ, mean, +2σ, and the variance chart.
    let modes = opts.pca_modes.min(pca.modes.len());
    if modes > 0 {
        let mut panels = Vec::new();
        for j in 0..modes {
            for t in [-2.0, 0.0, 2.0] {
                let shape = if t == 0.0 {
                    mean.mean.clone()
                } else {
                    pca.mode_shape(j, t)?
                };
                let p: Vec<[f64; 3]> = shape.iter().map(|q| q.map(|x| x * size)).collect();
                let label = if t == 0.0 {
                    format!("mode {} mean", j + 1)
                } else {
                    format!("mode {} {t:+}σ", j + 1)
                };
                panels.push(textured(&p, label)?);
            }
        }
        render(
            &panels,
            &RenderOptions {
                width: 3 * 260,
                height: 260 * modes as u32,
                columns: Some(3),
                same_scale: true,
                fill: 0.8,
                view,
                ..RenderOptions::default()
            },
        )?
        .image
        .write_png(&out.join("pca_modes.png"))?;
        pictures.push("pca_modes.png".to_string());
        let cats: Vec<String> = (1..=pca.explained.len()).map(|j| j.to_string()).collect();
        let cats_ref: Vec<&str> = cats.iter().map(String::as_str).collect();
        let each: Vec<f64> = pca.explained.iter().map(|e| 100.0 * e).collect();
        let cum: Vec<f64> = cumulative.iter().map(|e| 100.0 * e).collect();
        let mut bc = crate::plot::BarChart::categories(
            "variance explained per mode",
            &cats_ref,
            &[("per mode", &each), ("cumulative", &cum)],
        );
        bc.x_label = "mode".into();
        bc.y_label = "% of the total variance".into();
        bc.legend = crate::plot::LegendPosition::UpperLeft;
        bc.write_png(&out.join("pca_variance.png"), 800, 450)?;
        pictures.push("pca_variance.png".to_string());
    }
    // The geodesic between the two farthest members.
    if let Some((a, b, _)) = far {
        let g = geodesic(&clouds[a], &clouds[b], opts.group)?;
        let frames = g.frames(opts.geodesic_frames);
        let last = (frames.len() - 1).max(1) as f64;
        let panels: Vec<Panel> = frames
            .iter()
            .enumerate()
            .map(|(i, f)| {
                let p: Vec<[f64; 3]> = f.iter().map(|q| q.map(|x| x * size)).collect();
                textured(&p, format!("t = {:.2}", i as f64 / last))
            })
            .collect::<Result<_, _>>()?;
        render(
            &panels,
            &RenderOptions {
                width: 240 * panels.len() as u32,
                height: 260,
                same_scale: true,
                fill: 0.8,
                view,
                ..RenderOptions::default()
            },
        )?
        .image
        .write_png(&out.join("geodesic.png"))?;
        pictures.push("geodesic.png".to_string());
    }
    times.push(("pictures".to_string(), t.elapsed().as_secs_f64()));
    progress.end();

    let summary = StudySummary {
        shapes: members.records.clone(),
        names: names.clone(),
        reference: members.reference.map(|r| members.records[r].name.clone()),
        distances,
        mean: "mean.obj".into(),
        mean_iterations: mean.iterations,
        mean_gradient_norm: mean.gradient_norm,
        distances_to_mean: mean.distances.clone(),
        pca: PcaSummary {
            variance: pca.explained.clone(),
            cumulative,
            std_devs: pca.std_devs.clone(),
        },
        mds: mds.points,
        farthest: far.map(|(a, b, d)| (names[a].clone(), names[b].clone(), d)),
        pictures,
        time_s: times,
        options: opts.clone(),
    };
    super::study_report::write_report(out, &summary)?;
    let json = serde_json::to_string_pretty(&summary).unwrap_or_default();
    write_text(&out.join("summary.json"), &format!("{json}\n"))?;
    Ok(summary)
}

/// A summary of the members only (when fewer than two succeeded), so the failures are on disk.
fn write_summary(
    out: &Path,
    members: &Members,
    opts: &StudyOptions,
    names: &[String],
    distances: &[Vec<f64>],
    _extra: Option<()>,
) -> Result<(), PipelineError> {
    let j = serde_json::json!({
        "shapes": members.records,
        "names": names,
        "distances": distances,
        "time_s": members.times,
        "options": opts,
    });
    write_text(
        &out.join("summary.json"),
        &format!("{}\n", serde_json::to_string_pretty(&j).unwrap_or_default()),
    )
}

/// The whole study in-process: [`study_members`], the distance matrix, [`study_finish`].
pub fn study(
    inputs: &[PathBuf],
    out: &Path,
    opts: &StudyOptions,
    progress: &dyn Progress,
) -> Result<StudySummary, PipelineError> {
    let members = study_members(inputs, out, opts, progress)?;
    let t = Instant::now();
    progress.begin("distances", None);
    let d = if members.clouds.len() >= 2 {
        crate::kendall::pairwise_distances(
            &members.clouds,
            opts.group,
            crate::kendall::Kind::Riemannian,
        )?
    } else {
        Vec::new()
    };
    progress.end();
    let mut members = members;
    members
        .times
        .push(("distances".to_string(), t.elapsed().as_secs_f64()));
    study_finish(out, opts, &members, d, progress)
}
