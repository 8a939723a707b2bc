//! The statistics of a parametrization as one serializable record: what the command line writes
//! as its stats JSON and the Python module returns as a dict, with the same keys (a contract,
//! see docs/cli.md).

use super::{Energy, Flatten, LevelStats, MapMetrics, ParamOptions, Parametrization, PhaseTimes};
use crate::report::Stats;
use serde::Serialize;

/// A phase counts in [`ParamReport::time_notes`] from this share of the total time on.
const NOTE_SHARE: f64 = 0.15;

/// Statistics of a [`Parametrization`] under the options that made it.
#[derive(Debug, Clone, Serialize)]
pub struct ParamReport {
    /// Vertices of the mesh.
    pub vertices: usize,
    /// Faces of the mesh.
    pub faces: usize,
    /// The energy minimized.
    pub energy_name: Energy,
    /// The flattening.
    pub flatten: Flatten,
    /// The minimized energy of the final map (pure, no guard).
    pub energy: f64,
    /// Every measure of the final map (flips, cover degree, every energy, ...).
    #[serde(flatten)]
    pub metrics: MapMetrics,
    /// The guard's threshold τ on Γ/γ (none: the pure energy).
    pub max_anisotropy_threshold: Option<f64>,
    /// Per-level statistics, coarse to fine.
    pub levels: Vec<LevelStats>,
    /// Wall time per phase, seconds.
    pub phases: PhaseTimes,
    /// Where the time went, in words: the phases above 15 % of the total, largest first, with
    /// what drove each.
    pub time_notes: Vec<String>,
    /// Wall time of the decimation, seconds.
    pub decimation_time_s: f64,
    /// Total wall time, seconds.
    pub time_s: f64,
    /// The options used.
    pub options: ParamOptions,
}

impl Parametrization {
    /// The statistics of this parametrization of a mesh with `faces` faces, made with `opts`.
    pub fn report(&self, faces: usize, opts: &ParamOptions) -> ParamReport {
        ParamReport {
            vertices: self.sphere.len(),
            faces,
            energy_name: opts.energy,
            flatten: opts.flatten,
            energy: self.metrics.energies[opts.energy.name()],
            metrics: self.metrics.clone(),
            max_anisotropy_threshold: opts.max_anisotropy,
            levels: self.levels.clone(),
            phases: self.phases,
            time_notes: time_notes(&self.phases, &self.levels, self.time_s, opts),
            decimation_time_s: self.decimation_time_s,
            time_s: self.time_s,
            options: opts.clone(),
        }
    }
}

/// The files of a parametrization.
#[derive(Debug, Clone, Default, Serialize)]
pub struct ParamFiles {
    /// The mesh's file.
    pub input: Option<String>,
    /// The output file.
    pub output: Option<String>,
    /// The file of the initial map refined, if any (then `levels` has one entry and no
    /// decimation ran).
    pub init: Option<String>,
    /// The per-vertex distortion file (`param --values`), if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub values: Option<String>,
}

/// The statistics of a parametrization as the command line writes them and the Python module
/// returns them ([`Stats::new`] of a [`ParamReport`]).
pub type ParamStats = Stats<ParamFiles, ParamReport>;

/// Words on where the time went: the phases above [`NOTE_SHARE`] of the total, with what drives
/// each (sweep counts against their caps, levels).
fn time_notes(
    p: &PhaseTimes,
    levels: &[LevelStats],
    total: f64,
    opts: &ParamOptions,
) -> Vec<String> {
    let sweeps = levels.last().map_or(0, |l| l.sweeps);
    let capped = levels
        .iter()
        .take(levels.len().saturating_sub(1))
        .filter(|l| l.sweeps >= opts.level_sweeps)
        .count();
    let intermediate = levels.len().saturating_sub(1);
    let phases = [
        ("decimation", p.decimation_s, String::new()),
        (
            "vertex splits",
            p.insertion_s,
            "placing each restored vertex inside the kernel of its star and its local Newton passes"
                .to_string(),
        ),
        (
            "intermediate levels",
            p.level_sweeps_s,
            format!(
                "{intermediate} levels, {capped} of them stopped by the cap of {} sweeps (--level-sweeps) before the tolerance",
                opts.level_sweeps
            ),
        ),
        (
            "final sweeps",
            p.final_sweeps_s,
            if sweeps >= opts.final_sweeps {
                format!(
                    "{sweeps} sweeps: the cap (--final-sweeps) was reached while the objective was still falling"
                )
            } else {
                format!("{sweeps} sweeps until one gained less than tol = {}", opts.tol)
            },
        ),
        ("L-BFGS stage", p.lbfgs_s, String::new()),
        ("projected Newton rounds", p.newton_s, String::new()),
        ("final guard pass", p.polish_s, String::new()),
    ];
    let mut notes: Vec<(f64, String)> = phases
        .iter()
        .filter(|(_, t, _)| total > 0.0 && *t >= NOTE_SHARE * total)
        .map(|(name, t, why)| {
            let share = 100.0 * t / total;
            let s = if why.is_empty() {
                format!("{name}: {t:.2} s ({share:.0} %)")
            } else {
                format!("{name}: {t:.2} s ({share:.0} %): {why}")
            };
            (*t, s)
        })
        .collect();
    notes.sort_by(|a, b| b.0.total_cmp(&a.0));
    let n = levels.last().map_or(0, |l| l.vertices);
    let mut out = vec![format!(
        "{n} vertices in {total:.2} s: {:.3} ms per vertex (the schedule is near-linear in the vertex count; compare meshes by this rate)",
        1e3 * total / n.max(1) as f64
    )];
    out.extend(notes.into_iter().map(|(_, s)| s));
    out
}
