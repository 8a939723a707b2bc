//! The summary of a study ([`StudySummary`], written as `summary.json`): every member's record,
//! the distance matrix, the mean, PCA, MDS, the farthest pair, the pictures, the stage times
//! and the options. With fewer than two good members, a summary of the members only, so the
//! failures are on disk. Messages are kept whole (JSON escapes what it needs).

use super::finish::Statistics;
use super::members::Members;
use super::options::StudyOptions;
use super::records::MemberRecord;
use crate::pipeline::files::write_text;
use crate::pipeline::PipelineError;
use crate::stats::{median, ModeSeparation, Permanova};
use serde::Serialize;
use std::path::Path;

/// The whole study's summary (`summary.json`).
#[derive(Debug, Clone, Serialize)]
pub struct StudySummary {
    /// One object per input, in input order.
    pub shapes: Vec<MemberRecord>,
    /// The good members, in order.
    pub names: Vec<String>,
    /// The reference member's name.
    pub reference: Option<String>,
    /// How the reference was chosen, in words (given, or the medoid of a first rigid pass).
    pub reference_rule: String,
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
    /// The groups: members, mean, dispersion.
    pub groups: Vec<GroupSummary>,
    /// The Kendall distances between the group means (`a by a`, in the order of `groups`).
    pub group_mean_distances: Vec<Vec<f64>>,
    /// The two group means farthest apart (names) and their distance; the geodesic between
    /// them is pictured (`group_geodesic.png`).
    pub group_geodesic: Option<(String, String, f64)>,
    /// PERMANOVA of the grouping on the distance matrix (two groups or more).
    pub permanova: Option<Permanova>,
    /// The same test on each principal mode's scores (in the order of `pca`).
    pub mode_separation: Vec<ModeSeparation>,
    /// Leave-one-out 1-nearest-neighbour classification by the distances (two groups or
    /// more).
    pub nearest_neighbour: Option<NearestSummary>,
    /// Members far from their group's mean (`crate::stats::robust`'s rule), with the reason.
    pub outliers: Vec<OutlierSummary>,
    /// Where the groups differ, vertex by vertex: the statistics, permutations, seed and every
    /// file (per-vertex tables as CSV and `.npy`, the PCA scores and eigenvalues as CSV).
    pub vertex_tests: Option<super::vertex::VertexTestsSummary>,
    /// The model's compactness, generalization and specificity by number of modes.
    pub model_quality: Option<crate::stats::ModelQuality>,
    /// The pictures written, relative to the study folder.
    pub pictures: Vec<String>,
    /// The view of every picture and of the 3D viewer's first frame, with the frame it was
    /// measured in and, with up `auto`, the upright rule's figures and ambiguities.
    pub view: super::upright::StudyView,
    /// Seconds per stage.
    pub time_s: Vec<(String, f64)>,
    /// Damaged cache entries met and recomputed (never used), one sentence each.
    pub cache_warnings: Vec<String>,
    /// The options used.
    pub options: StudyOptions,
}

/// One group in the summary.
#[derive(Debug, Clone, Serialize)]
pub struct GroupSummary {
    /// Its name.
    pub name: String,
    /// Its good members, in order.
    pub members: Vec<String>,
    /// Its Karcher mean's file (`group_means/GROUP.obj`; `mean.obj` for a single group).
    pub mean: String,
    /// Karcher iterations of its mean.
    pub mean_iterations: usize,
    /// Each member's ρ to the group's mean, in the order of `members`.
    pub distances_to_mean: Vec<f64>,
    /// The dispersion: the mean of `distances_to_mean`.
    pub dispersion_mean: f64,
    /// The median of `distances_to_mean`.
    pub dispersion_median: f64,
}

/// Leave-one-out 1-NN classification in the summary.
#[derive(Debug, Clone, Serialize)]
pub struct NearestSummary {
    /// The share of members whose nearest other member is of their group.
    pub accuracy: f64,
    /// The same per group (in the order of `groups`).
    pub per_group: Vec<f64>,
    /// Every member's nearest other member (names, in the order of `names`).
    pub nearest: Vec<String>,
    /// The members classified into another group.
    pub misclassified: Vec<String>,
    /// Members whose nearest distance ties with a member of another group.
    pub ties: usize,
}

/// An outlier in the summary.
#[derive(Debug, Clone, Serialize)]
pub struct OutlierSummary {
    /// The member.
    pub name: String,
    /// Its group.
    pub group: String,
    /// Its ρ to the group's mean.
    pub distance: f64,
    /// The group's median ρ to its mean.
    pub median: f64,
    /// The threshold median + 3 · 1.4826 · MAD that it exceeds.
    pub threshold: f64,
    /// The reason, in words.
    pub reason: String,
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

/// The summary of a finished study from its members, distance matrix, statistics, pictures
/// and stage times.
pub(super) fn summarize(
    opts: &StudyOptions,
    members: &Members,
    distances: Vec<Vec<f64>>,
    stats: Statistics,
    pictures: Vec<String>,
    time_s: Vec<(String, f64)>,
    view: super::upright::StudyView,
) -> StudySummary {
    let Statistics {
        names,
        mean,
        pca,
        cumulative,
        mds,
        far,
        groups: g,
        vertex,
        ..
    } = stats;
    let vertex_tests = Some(super::vertex::summarize(opts, &vertex));
    let model_quality = vertex.quality.clone();
    let farthest = far.map(|(a, b, d)| (names[a].clone(), names[b].clone(), d));
    let groups = g
        .names
        .iter()
        .enumerate()
        .map(|(k, gname)| {
            let idx = crate::stats::members_of(&g.labels, k);
            let r: Vec<f64> = idx.iter().map(|&i| g.to_mean[i]).collect();
            GroupSummary {
                name: gname.clone(),
                members: idx.iter().map(|&i| names[i].clone()).collect(),
                mean: g.mean_files[k].clone(),
                mean_iterations: g.means[k].iterations,
                dispersion_mean: r.iter().sum::<f64>() / r.len().max(1) as f64,
                dispersion_median: median(&r),
                distances_to_mean: r,
            }
        })
        .collect();
    let nearest_neighbour = g.nearest.map(|nn| NearestSummary {
        accuracy: nn.accuracy,
        per_group: nn.per_group,
        nearest: nn.nearest.iter().map(|&j| names[j].clone()).collect(),
        misclassified: nn.misclassified.iter().map(|&i| names[i].clone()).collect(),
        ties: nn.ties,
    });
    let outliers = g
        .outliers
        .iter()
        .map(|(i, o)| OutlierSummary {
            name: names[*i].clone(),
            group: g.names[g.labels[*i]].clone(),
            distance: o.distance,
            median: o.median,
            threshold: o.threshold,
            reason: format!(
                "ρ = {:.4} to the mean of {}, beyond its median {:.4} + 3 × 1.4826 × MAD = {:.4}",
                o.distance, g.names[g.labels[*i]], o.median, o.threshold
            ),
        })
        .collect();
    StudySummary {
        shapes: members.records.clone(),
        names: names.clone(),
        reference: members.reference.map(|r| members.records[r].name.clone()),
        reference_rule: members.reference_rule.clone(),
        distances,
        mean: "mean.obj".into(),
        mean_iterations: mean.iterations,
        mean_gradient_norm: mean.gradient_norm,
        distances_to_mean: mean.distances,
        pca: PcaSummary {
            variance: pca.explained,
            cumulative,
            std_devs: pca.std_devs,
        },
        mds: mds.points,
        farthest,
        groups,
        group_mean_distances: g.mean_distances,
        group_geodesic: g
            .far
            .map(|(a, b, d)| (g.names[a].clone(), g.names[b].clone(), d)),
        permanova: g.permanova,
        mode_separation: g.modes,
        nearest_neighbour,
        outliers,
        vertex_tests,
        model_quality,
        pictures,
        view,
        time_s,
        cache_warnings: members.cache_warnings.clone(),
        options: opts.clone(),
    }
}

/// Pretty JSON with a final line break to `out/summary.json`.
fn write_json<T: Serialize>(out: &Path, value: &T) -> Result<(), PipelineError> {
    let json = serde_json::to_string_pretty(value).unwrap_or_default();
    write_text(&out.join("summary.json"), &format!("{json}\n"))
}

/// Writes `summary.json`.
pub(super) fn write_summary(out: &Path, summary: &StudySummary) -> Result<(), PipelineError> {
    write_json(out, summary)
}

/// A summary of the members only (when fewer than two succeeded), so the failures are on disk:
/// `shapes`, `names`, `distances`, `time_s`, `options`.
pub(super) fn write_members_summary(
    out: &Path,
    members: &Members,
    opts: &StudyOptions,
    distances: &[Vec<f64>],
) -> Result<(), PipelineError> {
    let j = serde_json::json!({
        "shapes": members.records,
        "reference_rule": members.reference_rule,
        "names": members.names(),
        "distances": distances,
        "time_s": members.times,
        "cache_warnings": members.cache_warnings,
        "options": opts,
    });
    write_json(out, &j)
}
