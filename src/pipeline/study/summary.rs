//! The summary of a study ([`StudySummary`], written as `summary.json`): every member's record,
//! the distance matrix, the mean, PCA, MDS, the farthest pair, the pictures, the stage times
//! and the options. With fewer than two good members, a summary of the members only, so the
//! failures are on disk. Messages are kept whole (JSON escapes what it needs).

use super::finish::{write_text, Statistics};
use super::members::Members;
use super::options::StudyOptions;
use super::records::MemberRecord;
use crate::pipeline::PipelineError;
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

/// The summary of a finished study from its members, distance matrix, statistics, pictures
/// and stage times.
pub(super) fn summarize(
    opts: &StudyOptions,
    members: &Members,
    distances: Vec<Vec<f64>>,
    stats: Statistics,
    pictures: Vec<String>,
    time_s: Vec<(String, f64)>,
) -> StudySummary {
    let Statistics {
        names,
        mean,
        pca,
        cumulative,
        mds,
        far,
        ..
    } = stats;
    let farthest = far.map(|(a, b, d)| (names[a].clone(), names[b].clone(), d));
    StudySummary {
        shapes: members.records.clone(),
        names,
        reference: members.reference.map(|r| members.records[r].name.clone()),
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
        pictures,
        time_s,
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
        "names": members.names(),
        "distances": distances,
        "time_s": members.times,
        "options": opts,
    });
    write_json(out, &j)
}
