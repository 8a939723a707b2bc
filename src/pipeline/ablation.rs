//! The ablation grid: every energy × flattening × sliver guard × remesh-terms combination of the
//! parametrization on every mesh, each map scored under every energy and, optionally, by the
//! quality of its remesh over the icosphere K (Hausdorff distance to the input, min-angle
//! statistics, aspect ratios).
//!
//! A combination that fails (a mesh that does not load or is not genus 0, an option out of
//! range, a parametrization error) becomes a row with status `failed` and its error message; the
//! other rows are still computed. [`Ablation::write_report`] writes the tables and charts.

use super::PipelineError;
use crate::io::read_mesh;
use crate::mesh::Mesh;
use crate::param::pareto::RemeshTradeoff;
use crate::param::{
    parametrize, Energy, Flatten, LevelStats, MapMetrics, ParamOptions, RemeshTerms,
};
use crate::progress::{Progress, Silent};
use crate::remesh::{quality_report, remesh, NormalSource, ParametrizedSurface};
use crate::sphere::icosphere;
use serde::Serialize;
use std::path::PathBuf;

/// Options of [`ablate`]: the grid and the remesh scoring.
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AblationOptions {
    /// Energies minimized (default: all of [`Energy::ALL`]).
    pub energies: Vec<Energy>,
    /// Flattenings (default: both, exp and chord).
    pub flattens: Vec<Flatten>,
    /// Sliver-guard thresholds on Γ/γ, `None` for the pure energy (default: 50 and none).
    pub guards: Vec<Option<f64>>,
    /// Remesh-aware terms ([`RemeshTerms`]), `None` for the pure energy (default: only `None`,
    /// the parametrization's default). They replace `base.remesh`.
    pub remesh_terms: Vec<Option<RemeshTerms>>,
    /// Remesh every result over the icosphere K of this level and score the remesh (default:
    /// none).
    pub remesh_level: Option<u32>,
    /// The other parametrization options, shared by every combination (default:
    /// [`ParamOptions::default`]).
    pub base: ParamOptions,
}

impl Default for AblationOptions {
    fn default() -> Self {
        AblationOptions {
            energies: Energy::ALL.to_vec(),
            flattens: Flatten::ALL.to_vec(),
            guards: vec![Some(50.0), None],
            remesh_terms: vec![None],
            remesh_level: None,
            base: ParamOptions::default(),
        }
    }
}

/// Triangle quality of one result remeshed over K.
#[derive(Debug, Clone, Serialize)]
pub struct RemeshScore {
    /// K level.
    pub level: u32,
    /// Two-sided Hausdorff distance remesh ↔ input / the input's bounding-box diagonal.
    pub hausdorff_rel: f64,
    /// Mean over remesh triangles of the smallest angle, degrees.
    pub mean_min_angle_deg: f64,
    /// Percent of remesh triangles with a min angle below 5°.
    pub below_5deg_percent: f64,
    /// Percent of remesh triangles with a min angle below 10°.
    pub below_10deg_percent: f64,
    /// Percent of remesh triangles with a min angle of at least 45°.
    pub above_45deg_percent: f64,
    /// Mean aspect ratio R/(2r) of the remesh triangles (1 for equilateral).
    pub mean_aspect_ratio: f64,
    /// Worst aspect ratio R/(2r).
    pub worst_aspect_ratio: f64,
    /// Percent of triangles per 5° min-angle bin (0–5°, …, 55–60°).
    pub min_angle_hist_percent: Vec<f64>,
}

/// Scores the map `sphere` of `mesh` by its remesh over `k` (level `level`).
pub(crate) fn remesh_score(
    mesh: &Mesh,
    sphere: &[[f64; 3]],
    k: &Mesh,
    level: u32,
) -> Result<RemeshScore, PipelineError> {
    let ps = ParametrizedSurface::from_points(mesh.clone(), sphere.to_vec())?;
    let r = remesh(&ps, k, NormalSource::Vertex)?;
    let q = quality_report(mesh, &r.mesh);
    let t = &q.remesh_quality;
    let pct: Vec<f64> = t
        .min_angle_hist
        .iter()
        .map(|&c| 100.0 * c as f64 / t.triangles.max(1) as f64)
        .collect();
    let bins = &t.min_angle_bins_deg;
    let sum_where = |keep: &dyn Fn(f64, f64) -> bool| -> f64 {
        pct.iter()
            .enumerate()
            .filter(|(i, _)| keep(bins[*i], bins[*i + 1]))
            .map(|(_, p)| p)
            .sum()
    };
    Ok(RemeshScore {
        level,
        hausdorff_rel: q.hausdorff_rel,
        mean_min_angle_deg: t.mean_min_angle_deg,
        below_5deg_percent: t.below_5deg_percent,
        below_10deg_percent: t.below_10deg_percent,
        above_45deg_percent: sum_where(&|lo, _| lo >= 45.0),
        mean_aspect_ratio: t.mean_aspect_ratio,
        worst_aspect_ratio: t.worst_aspect_ratio,
        min_angle_hist_percent: pct,
    })
}

/// One combination on one mesh.
#[derive(Debug, Clone, Serialize)]
pub struct AblationRow {
    /// The mesh's name (its path for `load_inputs`).
    pub mesh: String,
    /// Its vertex count (0 when it did not load).
    pub vertices: usize,
    /// The energy minimized.
    pub energy_name: Energy,
    /// The flattening.
    pub flatten: Flatten,
    /// The guard threshold (none: the pure energy).
    pub max_anisotropy_threshold: Option<f64>,
    /// The remesh-aware terms (none: the pure energy).
    pub remesh_terms: Option<RemeshTerms>,
    /// `ok` or `failed`.
    pub status: &'static str,
    /// The error of a failed combination (with its causes, one line), else absent.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// The map's measures (absent for a failed combination).
    #[serde(flatten)]
    pub metrics: Option<MapMetrics>,
    /// Parametrization wall time, seconds (NaN for a failed combination).
    pub time_s: f64,
    /// Per-level statistics (convergence histories).
    pub levels: Vec<LevelStats>,
    /// Quality of the result remeshed over K (with [`AblationOptions::remesh_level`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub remesh: Option<RemeshScore>,
    /// Why the remesh score is missing although the map exists (cannot happen for a bijective
    /// map; reported, not hidden).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub remesh_error: Option<String>,
}

impl AblationRow {
    /// `energy flatten guard remesh-terms`, the label of the combination in charts and tables.
    pub(crate) fn label(&self) -> String {
        format!(
            "{} {} {} {}",
            self.energy_name,
            self.flatten,
            guard_name(self.max_anisotropy_threshold),
            remesh_terms_name(self.remesh_terms)
        )
    }

    /// The row's (log² energy, remesh Hausdorff, share below 5°), when it has a map and a remesh
    /// score.
    pub(crate) fn tradeoff(&self) -> Option<RemeshTradeoff> {
        let (m, q) = (self.metrics.as_ref()?, self.remesh.as_ref()?);
        Some(RemeshTradeoff {
            log2_energy: *m.energies.get("log2")?,
            hausdorff_rel: q.hausdorff_rel,
            below_5deg_percent: q.below_5deg_percent,
        })
    }

    /// Whether the row is the parametrization's default ([`ParamOptions::default`]'s energy,
    /// flattening, guard and remesh terms).
    pub(crate) fn is_default(&self) -> bool {
        let d = ParamOptions::default();
        self.energy_name == d.energy
            && self.flatten == d.flatten
            && self.max_anisotropy_threshold == d.max_anisotropy
            && self.remesh_terms == d.remesh
    }
}

/// [`RemeshTerms::spec`], or `none`.
pub(crate) fn remesh_terms_name(t: Option<RemeshTerms>) -> String {
    t.map_or("none".to_string(), |t| t.spec())
}

/// `50` or `none`.
pub(crate) fn guard_name(g: Option<f64>) -> String {
    g.map_or("none".to_string(), |t| t.to_string())
}

/// The rows of an ablation, in mesh-major, then energy, flattening, guard, remesh-terms order.
#[derive(Debug, Clone, Serialize)]
pub struct Ablation {
    /// The options used.
    pub options: AblationOptions,
    /// One row per combination and mesh.
    pub rows: Vec<AblationRow>,
}

/// The statistics of an ablation: the command line's stats JSON and the Python module's dict
/// (which adds the `rows`) are this struct serialized, so their keys are the same.
#[derive(Debug, Clone, Serialize)]
pub struct AblationStats {
    /// The output folder of the report (`None` without one, from Python).
    pub output: Option<String>,
    /// The options used.
    pub options: AblationOptions,
    /// Rows computed (combinations × meshes).
    pub runs: usize,
    /// Rows that failed.
    pub failed: usize,
    /// The pictures of the report ([`Ablation::write_report`]; empty without one).
    pub pictures: Vec<String>,
    /// Seconds for the inputs, the runs and the report.
    pub time_s: f64,
}

impl Ablation {
    /// The statistics of this ablation with the report's `pictures` and the seconds `time_s`
    /// (the output folder is `None`; the command line names it).
    pub fn stats(&self, pictures: Vec<String>, time_s: f64) -> AblationStats {
        AblationStats {
            output: None,
            options: self.options.clone(),
            runs: self.rows.len(),
            failed: self.failed(),
            pictures,
            time_s,
        }
    }

    /// Rows that failed.
    pub(crate) fn failed(&self) -> usize {
        self.rows.iter().filter(|r| r.metrics.is_none()).count()
    }

    /// Flipped triangles summed over the successful maps (0 by construction: a tripwire).
    #[cfg_attr(not(feature = "cli"), allow(dead_code))]
    pub(crate) fn flips(&self) -> usize {
        self.rows
            .iter()
            .filter_map(|r| r.metrics.as_ref())
            .map(|m| m.flips)
            .sum()
    }
}

/// A mesh to ablate: its name and the mesh, or why it could not be loaded.
pub(crate) type AblationInput = (String, Result<Mesh, String>);

/// Loads mesh files as ablation inputs: a file that does not load becomes an input whose rows
/// fail with its error, so the others still run.
#[cfg_attr(not(feature = "cli"), allow(dead_code))]
pub(crate) fn load_inputs(paths: &[PathBuf]) -> Vec<AblationInput> {
    paths
        .iter()
        .map(|p| {
            let m = read_mesh(p)
                .map(|l| l.mesh)
                .map_err(|e| one_line(&e.to_string()));
            (p.display().to_string(), m)
        })
        .collect()
}

/// The ablation grid over `inputs` (see the module documentation).
///
/// Reports one phase "ablation" (one step per combination, the combination as the note) to
/// `progress`.
pub fn ablate(
    inputs: &[AblationInput],
    opts: &AblationOptions,
    progress: &dyn Progress,
) -> Result<Ablation, PipelineError> {
    opts.base.validate()?;
    let k = opts.remesh_level.map(icosphere).transpose()?;
    for t in opts.remesh_terms.iter().flatten() {
        t.validate()?;
    }
    let total = inputs.len()
        * opts.energies.len()
        * opts.flattens.len()
        * opts.guards.len()
        * opts.remesh_terms.len();
    progress.begin("ablation", Some(total as u64));
    let mut rows = Vec::with_capacity(total);
    for (name, loaded) in inputs {
        for &energy in &opts.energies {
            for &flatten in &opts.flattens {
                for (&guard, &remesh) in opts
                    .guards
                    .iter()
                    .flat_map(|g| opts.remesh_terms.iter().map(move |t| (g, t)))
                {
                    let popts = ParamOptions {
                        energy,
                        flatten,
                        max_anisotropy: guard,
                        remesh,
                        ..opts.base.clone()
                    };
                    progress.note(&format!(
                        "{name}: {energy} {flatten} {} {}",
                        guard_name(guard),
                        remesh_terms_name(remesh)
                    ));
                    let mut row = AblationRow {
                        mesh: name.clone(),
                        vertices: loaded.as_ref().map_or(0, |m| m.num_vertices()),
                        energy_name: energy,
                        flatten,
                        max_anisotropy_threshold: guard,
                        remesh_terms: remesh,
                        status: "ok",
                        error: None,
                        metrics: None,
                        time_s: f64::NAN,
                        levels: Vec::new(),
                        remesh: None,
                        remesh_error: None,
                    };
                    // A file that cannot be read fails every combination with its own error
                    // (which names the file); a failed parametrization names the combination.
                    let run = loaded.as_ref().map_err(|e| e.clone()).and_then(|mesh| {
                        parametrize(mesh, &popts, &Silent).map_err(|e| {
                            format!(
                                "{name} with {energy}/{flatten}: {}",
                                one_line(&e.to_string())
                            )
                        })
                    });
                    match run {
                        Ok(r) => {
                            if let (Some(k), Ok(mesh), Some(level)) =
                                (&k, loaded, opts.remesh_level)
                            {
                                match remesh_score(mesh, &r.sphere, k, level) {
                                    Ok(q) => row.remesh = Some(q),
                                    Err(e) => row.remesh_error = Some(one_line(&e.to_string())),
                                }
                            }
                            row.metrics = Some(r.metrics);
                            row.time_s = r.time_s;
                            row.levels = r.levels;
                        }
                        Err(e) => {
                            row.status = "failed";
                            row.error = Some(e);
                        }
                    }
                    rows.push(row);
                    progress.advance(rows.len() as u64);
                }
            }
        }
    }
    progress.end();
    Ok(Ablation {
        options: opts.clone(),
        rows,
    })
}

/// One line (newlines become spaces) for tables and CSV (commas become `;`).
pub(crate) fn one_line(s: &str) -> String {
    s.replace(['\n', '\r'], " ").replace(',', ";")
}
