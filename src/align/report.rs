//! The statistics of an alignment as one serializable report ([`AlignStats`]): what the
//! command line writes as its stats JSON and the Python module returns as a dict, with the same
//! keys (a contract, see docs/cli.md).

use super::{
    align_to_with_progress, ground_truth, AlignError, AlignOptions, AlignResult, AlignTarget,
    GroundTruth,
};
use crate::progress::{Progress, Silent};
use crate::remesh::ParametrizedSurface;
use crate::report::{PairFiles, Stats};
use serde::Serialize;
use std::time::Instant;

/// The statistics of an alignment as the command line writes them and the Python module
/// returns them: the files of A and B, the [`AlignReport`] and the peak memory.
pub type AlignStats = Stats<PairFiles, AlignReport>;

/// The report of an alignment of B onto A: the result with K, the time to remesh A over K,
/// the ground truth when asked for and the warnings.
#[derive(Debug, Clone, Serialize)]
pub struct AlignReport {
    /// Level of the icosphere K.
    pub level: u32,
    /// K's vertices (10·4^level + 2).
    pub k_vertices: usize,
    /// The alignment.
    #[serde(flatten)]
    pub result: AlignResult,
    /// Seconds to remesh A over K for N_A (not part of `time_s`).
    pub remesh_a_time_s: f64,
    /// The correspondence errors against the shared connectivity, when asked for.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ground_truth: Option<GroundTruth>,
    /// Why the result may be wrong (an ambiguous choice between candidates), in words.
    pub warnings: Vec<String>,
}

/// Aligns B onto A ([`super::align`]: A remeshed over K of `opts.level`, timed) and, with
/// `with_ground_truth` (A and B of one connectivity), scores the result against the shared
/// connectivity ([`ground_truth`]). The files are `None`; the command line names them.
pub fn align_stats(
    a: &ParametrizedSurface,
    b: &ParametrizedSurface,
    opts: &AlignOptions,
    with_ground_truth: bool,
) -> Result<AlignStats, AlignError> {
    align_stats_with_progress(a, b, opts, with_ground_truth, &Silent)
}

/// [`align_stats`] reporting the phases of `align_to_with_progress` to `progress`.
pub(crate) fn align_stats_with_progress(
    a: &ParametrizedSurface,
    b: &ParametrizedSurface,
    opts: &AlignOptions,
    with_ground_truth: bool,
    progress: &dyn Progress,
) -> Result<AlignStats, AlignError> {
    opts.validate()?;
    let t = Instant::now();
    let target = AlignTarget::new(a, opts.level, opts.normals)?;
    let remesh_a_time_s = t.elapsed().as_secs_f64();
    let result = align_to_with_progress(&target, b, opts, progress)?;
    let ground_truth = if with_ground_truth {
        Some(ground_truth(a, b, &target, &result)?)
    } else {
        None
    };
    Ok(Stats::new(AlignReport {
        level: opts.level,
        k_vertices: target.k.len(),
        warnings: result.warning().into_iter().collect(),
        result,
        remesh_a_time_s,
        ground_truth,
    }))
}
