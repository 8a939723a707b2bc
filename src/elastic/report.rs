//! The records of the geodesic and mean operations, as the command line writes them
//! (`geodesic`'s `stats.json`, `mean --metric h2`'s JSON) and the Python module returns them
//! (`h2_geodesic`, `mean(metric="h2")`): one [`crate::report::Stats`] each, so both have the
//! same keys by construction (the files are `None` from Python).

use super::geodesic::{h2_geodesic_with_progress, GeodesicOptions, H2Geodesic};
use super::mean::{h2_mean_with_progress, H2Mean, MeanOptions};
use super::metric::Metric;
use super::{Coefficients, ElasticError};
use crate::procrustes::Group;
use crate::progress::Progress;
use crate::report::{MeanFiles, Stats};
use crate::view::PanelStats;
use serde::Serialize;
use std::time::Instant;

type V3 = [f64; 3];

/// The picture of a geodesic: one panel per frame, left to right.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Strip {
    /// The PNG's file.
    pub path: String,
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// Whether the frames are textured through K.
    pub textured: bool,
    /// Where each frame's panel landed.
    pub panels: Vec<PanelStats>,
    /// Seconds to draw and write it.
    pub time_s: f64,
}

/// The files of a geodesic (`None` each for shapes given as arrays, from Python).
#[derive(Debug, Clone, Default, Serialize)]
pub struct GeodesicFiles {
    /// The first shape's file.
    pub a: Option<String>,
    /// The second shape's file.
    pub b: Option<String>,
    /// Each frame's time `t = k/(N − 1)` and mesh file.
    pub frames: Option<Vec<(f64, String)>>,
    /// The level of the icosphere K the shapes are remeshed over (with a texture).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub k_level: Option<u32>,
    /// The texture's name (with a texture).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub texture: Option<String>,
    /// The picture of the frames.
    pub strip: Option<Strip>,
}

/// Kendall's geodesic between two shapes: its length.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct KendallLength {
    /// The group of the alignment.
    pub group: Group,
    /// The Riemannian distance ρ.
    pub rho: f64,
    /// The geodesic distance (ρ).
    pub distance: f64,
}

/// A geodesic under Kendall's or the H² metric: exactly one of `kendall` and `h2` is given,
/// its fields written at the top level.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GeodesicReport {
    /// The metric.
    pub metric: Metric,
    /// Kendall's ρ (for [`Metric::Kendall`]).
    #[serde(flatten)]
    pub kendall: Option<KendallLength>,
    /// The H² path with its energy and how it was found (for [`Metric::H2`]; its frames are not
    /// written).
    #[serde(flatten)]
    pub h2: Option<H2Geodesic>,
    /// Seconds of the geodesic (no file I/O, no rendering).
    pub time_s: f64,
}

impl GeodesicReport {
    /// Moves the H² path's frames out (`T` shapes of `#V by 3`; empty for Kendall),
    /// leaving the report with its figures, as it is written.
    pub fn take_frames(&mut self) -> Vec<Vec<V3>> {
        self.h2
            .as_mut()
            .map(|g| std::mem::take(&mut g.frames))
            .unwrap_or_default()
    }
}

/// The statistics of a geodesic ([`Stats`] of a [`GeodesicReport`]).
pub type GeodesicStats = Stats<GeodesicFiles, GeodesicReport>;

/// The H² geodesic of `super::h2_geodesic_with_progress`, timed, as its statistics (no files
/// named; the command line names them). The path is `report.h2`'s `frames`.
pub fn h2_geodesic_stats(
    a: &[V3],
    b: &[V3],
    faces: &[[u32; 3]],
    options: &GeodesicOptions,
    progress: &dyn Progress,
) -> Result<GeodesicStats, ElasticError> {
    let t = Instant::now();
    let g = h2_geodesic_with_progress(a, b, faces, options, progress)?;
    Ok(Stats::new(GeodesicReport {
        metric: Metric::H2,
        kendall: None,
        h2: Some(g),
        time_s: t.elapsed().as_secs_f64(),
    }))
}

/// The inductive H² mean with its coefficients.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct H2MeanReport {
    /// The metric ([`Metric::H2`]).
    pub metric: Metric,
    /// The coefficients of the geodesics.
    pub coefficients: Coefficients,
    /// The mean and its diagnostics (the mean shape itself is not written).
    #[serde(flatten)]
    pub mean: H2Mean,
    /// Seconds of the mean.
    pub time_s: f64,
}

/// The statistics of an H² mean ([`Stats`] of an [`H2MeanReport`]).
pub type H2MeanStats = Stats<MeanFiles, H2MeanReport>;

/// The inductive H² mean of `super::h2_mean_with_progress`, timed, as its statistics (no
/// files named). The mean shape is `report.mean.mean`.
pub fn h2_mean_stats<S: AsRef<[V3]> + Sync>(
    shapes: &[S],
    faces: &[[u32; 3]],
    options: &MeanOptions,
    progress: &dyn Progress,
) -> Result<H2MeanStats, ElasticError> {
    let t = Instant::now();
    let mean = h2_mean_with_progress(shapes, faces, options, progress)?;
    Ok(Stats::new(H2MeanReport {
        metric: Metric::H2,
        coefficients: options.geodesic.coefficients,
        mean,
        time_s: t.elapsed().as_secs_f64(),
    }))
}
