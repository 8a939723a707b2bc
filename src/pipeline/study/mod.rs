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
//! The files, in the order the data flow (no file uses one after it):
//! - `options`: [`StudyOptions`];
//! - `groups`: the group table from a CSV file ([`read_groups_csv`]);
//! - `records`: what is recorded of a member ([`MemberRecord`], [`MemberStatus`], the stage
//!   summaries);
//! - `members`: the per-member stages read, check, param, align, register, remesh
//!   ([`study_members`], [`param_cached`], [`Members`]);
//! - `finish`: the statistics stages (distances CSV, size, mean, PCA, MDS, farthest pair, the
//!   groups: their means, dispersion, outliers, PERMANOVA, nearest-neighbour classification);
//! - `pictures`: every picture (the only file drawing anything; it returns the files written);
//! - `covariates`: the covariates table from a CSV file (`read_covariates_csv`) and the
//!   design of the members (`design_of`);
//! - `vertex`: where the groups differ, per vertex (the two-sample tests of every pair of
//!   groups, with covariates the linear model and PERMANOVA of every term), the model's
//!   quality and the exports (`pca_scores.csv`, `pca_eigenvalues.csv`, `vertex_tests/`);
//! - `summary`: [`StudySummary`] and `summary.json`;
//! - `upright`: the one view of every picture and of the viewer (the mean's upright frame);
//! - `viewer`: the 3D viewer of `report.html` (three.js, inline; plain data in, HTML out);
//! - `report`: `report.md` and `report.html`.
//!
//! **Cache** (`crate::pipeline::cache`): the parametrization of a member is keyed by the
//! content hash of its file and the parametrization options; its alignment by its own and the
//! reference's parametrization keys and the alignment options; its remesh by its
//! parametrization key, its rotation and K's level. Rerunning a study recomputes nothing that
//! did not change; changing one file recomputes that member (and, if it is the reference, every
//! alignment); an interrupted study resumes from the last entry written.

mod align_stage;
mod covariates;
mod finish;
mod groups;
mod inputs;
mod members;
mod model;
mod options;
mod param_stage;
#[cfg(feature = "pictures")]
mod pictures;
mod register_stage;
mod remesh_stage;
mod work;
/// Without the `pictures` feature a study draws nothing (its report lists no picture).
#[cfg(not(feature = "pictures"))]
mod pictures {
    use super::finish::Statistics;
    use super::{Members, StudyOptions};
    use crate::pipeline::PipelineError;
    use std::path::Path;

    /// Draws nothing: the `pictures` feature is off.
    pub(super) fn draw_all(
        _: &Path,
        _: &StudyOptions,
        _: &Members,
        _: &Statistics,
        _: &[Vec<f64>],
        _: &super::upright::StudyView,
    ) -> Result<Vec<String>, PipelineError> {
        Ok(Vec::new())
    }
}
mod records;
mod report;
mod summary;
mod tables;
mod upright;
mod vertex;
mod viewer;

#[cfg_attr(not(feature = "cli"), allow(unused_imports))]
pub(crate) use covariates::read_covariates_csv;
pub use covariates::{parse_covariates_csv, Covariates};
pub use groups::read_groups_csv;
pub use inputs::expand_inputs;
pub use members::{study_members, Members};
pub use options::StudyOptions;
pub use param_stage::{param_cached, ParamCached};
pub use summary::{GroupSummary, NearestSummary, OutlierSummary, PcaSummary, StudySummary};

use super::PipelineError;
use crate::progress::Progress;
pub use records::{
    AlignSummary, MemberRecord, MemberStatus, ParamSummary, RegisterSummary, RemeshSummary,
};
use std::path::{Path, PathBuf};
use std::time::Instant;
pub use upright::StudyView;
pub use vertex::{ContrastSummary, MapSummary, ModelSummary, VertexTestsSummary, CONTRAST_COLUMNS};

/// The statistics, pictures and report of a study over the good `members`, given their distance
/// matrix `distances` (over `members.names()`; from [`crate::kendall::pairwise_distances`] or
/// assembled from [`crate::kendall::distance_block`] tiles). Writes `summary.json`,
/// `distances.csv`, `mean.obj`, `mean.npy`, the PNGs, `report.md` and `report.html` into `out`.
/// Progress: the phases "statistics" and "pictures". Errors: fewer than two good members
/// ([`PipelineError::TooFewInputs`], after writing a summary of the members).
pub fn study_finish(
    out: &Path,
    opts: &StudyOptions,
    members: &Members,
    distances: Vec<Vec<f64>>,
    progress: &dyn Progress,
) -> Result<StudySummary, PipelineError> {
    let n = members.good.len();
    if n < 2 {
        summary::write_members_summary(out, members, opts, &distances)?;
        return Err(PipelineError::TooFewInputs {
            given: n,
            needed: 2,
        });
    }
    let mut times = members.times.clone();
    progress.begin("statistics", None);
    let t = Instant::now();
    let stats = finish::statistics(out, opts, members, &distances)?;
    times.push(("statistics".to_string(), t.elapsed().as_secs_f64()));
    progress.end();

    progress.begin("pictures", None);
    let t = Instant::now();
    let view = upright::study_view(opts, members, &stats)?;
    let pictures = pictures::draw_all(out, opts, members, &stats, &distances, &view)?;
    times.push(("pictures".to_string(), t.elapsed().as_secs_f64()));
    progress.end();

    let shapes = viewer::viewer_shapes(opts, members, &stats)?;
    let k = &members.k;
    let colorings = vertex::colorings(&stats.vertex);
    let viewer = viewer::viewer_section(k.faces(), k.positions(), &shapes, &colorings, &view);
    let summary = summary::summarize(opts, members, distances, stats, pictures, times, view);
    report::write_report(out, &summary, &viewer)?;
    summary::write_summary(out, &summary)?;
    Ok(summary)
}

/// The whole study in-process: [`study_members`], the distance matrix
/// ([`crate::elastic::distance_matrix`] under the study's metric, Kendall's Riemannian ρ by
/// default, in the study's group; phase "distances"), [`study_finish`].
pub fn study(
    inputs: &[PathBuf],
    out: &Path,
    opts: &StudyOptions,
    progress: &dyn Progress,
) -> Result<StudySummary, PipelineError> {
    let mut members = study_members(inputs, out, opts, progress)?;
    let t = Instant::now();
    progress.begin("distances", None);
    let d = if members.clouds.len() >= 2 {
        crate::elastic::distance_matrix_with_progress(
            &members.clouds,
            Some(members.k.faces()),
            opts.metric,
            opts.group,
            &crate::elastic::GeodesicOptions {
                reparametrize: opts.reparametrize,
                ..Default::default()
            },
            progress,
        )?
    } else {
        Vec::new()
    };
    progress.end();
    members
        .times
        .push(("distances".to_string(), t.elapsed().as_secs_f64()));
    study_finish(out, opts, &members, d, progress)
}
