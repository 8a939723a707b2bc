//! The statistics of the mean and of the tangent PCA as serializable reports ([`MeanStats`],
//! [`PcaStats`]): what the command line writes as its stats JSON and the Python module returns
//! as a dict, with the same keys (a contract, see docs/cli.md).

use super::align::Group;
use super::mean::{karcher_mean, procrustes_mean, MeanMethod, MeanOptions, MeanResult};
use super::pca::{tangent_pca, TangentPca};
use super::KendallError;
use crate::report::{MeanFiles, Stats};
use serde::Serialize;
use std::time::Instant;

/// A mean shape with its convergence record, timed.
#[derive(Debug, Clone, Serialize)]
pub struct MeanReport {
    /// The mean with its convergence record (the mean pre-shape included).
    #[serde(flatten)]
    pub result: MeanResult,
    /// Seconds to compute the mean.
    pub time_s: f64,
}

/// The statistics of a mean shape ([`Stats`] of a [`MeanReport`]; the files are the inputs'
/// names and the picture, `None` for clouds given as arrays, from Python).
pub(crate) type MeanStats = Stats<MeanFiles, MeanReport>;

/// The `method` mean of `shapes` in `group` ([`karcher_mean`] or [`procrustes_mean`]), timed
/// (the inputs' names are `None`; the command line names them).
pub fn mean_stats<S: AsRef<[[f64; 3]]> + Sync>(
    shapes: &[S],
    group: Group,
    method: MeanMethod,
    opts: &MeanOptions,
) -> Result<MeanStats, KendallError> {
    let t = Instant::now();
    let result = match method {
        MeanMethod::Karcher => karcher_mean(shapes, group, opts)?,
        MeanMethod::FullProcrustes => procrustes_mean(shapes, group, opts)?,
    };
    Ok(Stats::new(MeanReport {
        result,
        time_s: t.elapsed().as_secs_f64(),
    }))
}

/// Tangent PCA at the Karcher mean: the mean, the decomposition and the seconds of both.
#[derive(Debug, Clone)]
pub struct KarcherPca {
    /// The Karcher mean (default [`MeanOptions`]).
    pub mean: MeanResult,
    /// The tangent PCA at it.
    pub pca: TangentPca,
    /// Seconds for both.
    pub time_s: f64,
}

/// The Karcher mean of `shapes` in `group` (default [`MeanOptions`]) and the tangent PCA at it
/// ([`tangent_pca`]), timed.
pub fn karcher_pca<S: AsRef<[[f64; 3]]> + Sync>(
    shapes: &[S],
    group: Group,
) -> Result<KarcherPca, KendallError> {
    let t = Instant::now();
    let mean = karcher_mean(shapes, group, &MeanOptions::default())?;
    let pca = tangent_pca(shapes, &mean.mean, group)?;
    Ok(KarcherPca {
        mean,
        pca,
        time_s: t.elapsed().as_secs_f64(),
    })
}

/// The statistics of a tangent PCA: the variances and scores with the inputs' names and the
/// shapes written along the modes.
#[derive(Debug, Clone, Serialize)]
pub struct PcaStats {
    /// The inputs' names (`None` for clouds given as arrays, from Python).
    pub inputs: Option<Vec<String>>,
    /// Group the shapes were aligned in.
    pub group: Group,
    /// Iterations of the Karcher mean.
    pub mean_iterations: usize,
    /// Final tangent-mean norm of the Karcher mean.
    pub mean_gradient_norm: f64,
    /// Variances along the kept modes ([`TangentPca::eigenvalues`]).
    pub eigenvalues: Vec<f64>,
    /// Standard deviations ([`TangentPca::std_devs`]).
    pub std_devs: Vec<f64>,
    /// Fractions of the total variance ([`TangentPca::explained`]).
    pub explained: Vec<f64>,
    /// Total variance ([`TangentPca::total_variance`]).
    pub total_variance: f64,
    /// Scores per shape ([`TangentPca::scores`]).
    pub scores: Vec<Vec<f64>>,
    /// [`TangentPca::tangent_mean_norm`].
    pub tangent_mean_norm: f64,
    /// Files of the shapes written along the modes (empty from Python).
    pub mode_meshes: Vec<String>,
    /// The columns of the modes picture: multiples of σ_j, 0 the mean (empty from Python).
    pub picture_steps: Vec<f64>,
    /// The modes picture's size, when written.
    pub picture_size: Option<(u32, u32)>,
    /// Seconds for the mean and the decomposition.
    pub time_s: f64,
}

impl KarcherPca {
    /// The statistics of this decomposition (no inputs' names, files or picture; the command
    /// line adds them).
    pub fn stats(&self) -> PcaStats {
        let p = &self.pca;
        PcaStats {
            inputs: None,
            group: p.group,
            mean_iterations: self.mean.iterations,
            mean_gradient_norm: self.mean.gradient_norm,
            eigenvalues: p.eigenvalues.clone(),
            std_devs: p.std_devs.clone(),
            explained: p.explained.clone(),
            total_variance: p.total_variance,
            scores: p.scores.clone(),
            tangent_mean_norm: p.tangent_mean_norm,
            mode_meshes: Vec::new(),
            picture_steps: Vec::new(),
            picture_size: None,
            time_s: self.time_s,
        }
    }
}
