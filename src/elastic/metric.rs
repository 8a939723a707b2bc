//! The choice of shape metric, and the pairwise distance matrix under each, for the front ends
//! (`distance --metric`, `study --metric`, `ss.distance_matrix(metric=...)`).
//!
//! * `kendall`: the Riemannian distance `ρ` in Kendall's shape space
//!   ([`crate::kendall::pairwise_distances`]); needs no faces.
//! * `srnf`: the SRNF distance ([`super::srnf_distance_matrix`]), unit-area fields, in `[0, 2]`;
//!   for shapes over K with [`GeodesicOptions::reparametrize`] (the default) modulo
//!   reparametrization, every pair by [`super::reparam::srnf_reparametrize`].
//! * `h2`: the H² geodesic distance `√E` ([`super::h2_geodesic`]), one path-straightening solve
//!   per pair, the pairs in parallel; seconds per pair at K level 4 and more at level 5, so a
//!   matrix of many shapes is long (docs/elastic.md gives measured times).

use super::geodesic::{h2_geodesic, GeodesicOptions};
use super::ElasticError;
use crate::kendall::{pairwise_distances, Kind};
use crate::procrustes::Group;
use crate::progress::{Progress, Silent, StepCounter};
use rayon::prelude::*;

type V3 = [f64; 3];

crate::named_enum! {
    /// The shape metric of a distance, geodesic, mean or study.
    pub enum Metric: "metric", default Kendall {
        /// Kendall's shape space of the point clouds (positions up to translation, scale and
        /// rotation).
        Kendall = "kendall",
        /// Square-root normal fields (Jermyn et al., ECCV 2012): the L² distance of
        /// `n/√|n|` over the faces, up to rotation.
        Srnf = "srnf",
        /// The second-order Sobolev elastic metric (Hartman et al., IJCV 2023): geodesic
        /// distance by path straightening.
        H2 = "h2",
    }
}

/// The symmetric matrix of distances between `shapes` (`#V by 3` each, in correspondence)
/// under `metric`: `faces` (`#F by 3`) are needed for `srnf` and `h2`; `group` is the rotation
/// group of the alignment; `geodesic` the H² options (its `group` is replaced by `group`).
pub fn distance_matrix<S: AsRef<[V3]> + Sync>(
    shapes: &[S],
    faces: Option<&[[u32; 3]]>,
    metric: Metric,
    group: Group,
    geodesic: &GeodesicOptions,
) -> Result<Vec<Vec<f64>>, ElasticError> {
    distance_matrix_with_progress(shapes, faces, metric, group, geodesic, &Silent)
}

/// [`distance_matrix`] with progress (a phase of one step per pair for `h2`).
pub(crate) fn distance_matrix_with_progress<S: AsRef<[V3]> + Sync>(
    shapes: &[S],
    faces: Option<&[[u32; 3]]>,
    metric: Metric,
    group: Group,
    geodesic: &GeodesicOptions,
    progress: &dyn Progress,
) -> Result<Vec<Vec<f64>>, ElasticError> {
    if metric == Metric::Kendall {
        return Ok(pairwise_distances(shapes, group, Kind::Riemannian)?);
    }
    let faces = faces.ok_or(ElasticError::NoFaces)?;
    match metric {
        Metric::Srnf
            if geodesic.reparametrize
                && super::multilevel::k_level_of(
                    shapes.first().map_or(0, |s| s.as_ref().len()),
                    faces,
                )
                .is_some() =>
        {
            srnf_reparametrized_matrix(shapes, faces, group, progress)
        }
        Metric::Srnf => super::srnf_distance_matrix(shapes, faces, group),
        _ => {
            let k = shapes.len();
            if k == 0 {
                return Err(ElasticError::NoShapes);
            }
            let o = GeodesicOptions { group, ..*geodesic };
            o.validate()?;
            pairwise_matrix(k, "H² distances", progress, |i, j| {
                let g = h2_geodesic(shapes[i].as_ref(), shapes[j].as_ref(), faces, &o)?;
                Ok(g.distance)
            })
        }
    }
}

/// The SRNF matrix modulo reparametrization: for every pair `i < j`, shape `j` reparametrized
/// onto shape `i` ([`super::reparam::srnf_reparametrize`], default schedule), the pairs in
/// parallel (each pair's search is deterministic, so the matrix is the same for any thread
/// count).
fn srnf_reparametrized_matrix<S: AsRef<[V3]> + Sync>(
    shapes: &[S],
    faces: &[[u32; 3]],
    group: Group,
    progress: &dyn Progress,
) -> Result<Vec<Vec<f64>>, ElasticError> {
    super::check_shapes(shapes, faces)?;
    let k = shapes.len();
    let o = super::reparam::ReparamOptions {
        group,
        ..Default::default()
    };
    pairwise_matrix(
        k,
        "SRNF distances modulo reparametrization",
        progress,
        |i, j| {
            let r = super::reparam::srnf_reparametrize(
                shapes[i].as_ref(),
                shapes[j].as_ref(),
                faces,
                &o,
            )?;
            Ok(r.distance)
        },
    )
}

/// The symmetric `k by k` matrix of `distance(i, j)` over the pairs `i < j` (zero diagonal),
/// the pairs in parallel, a progress step each; a pair's error names the pair's indices
/// ([`renumber`]). Each entry is computed alone, so the matrix is the same for any thread count.
fn pairwise_matrix(
    k: usize,
    label: &str,
    progress: &dyn Progress,
    distance: impl Fn(usize, usize) -> Result<f64, ElasticError> + Sync,
) -> Result<Vec<Vec<f64>>, ElasticError> {
    let pairs: Vec<(usize, usize)> = (0..k)
        .flat_map(|i| (i + 1..k).map(move |j| (i, j)))
        .collect();
    progress.begin(label, Some(pairs.len() as u64));
    let steps = StepCounter::new(progress);
    let d: Result<Vec<f64>, ElasticError> = pairs
        .par_iter()
        .map(|&(i, j)| {
            let x = distance(i, j).map_err(|e| renumber(e, i, j))?;
            steps.step();
            Ok(x)
        })
        .collect();
    progress.end();
    let d = d?;
    let mut m = vec![vec![0.0; k]; k];
    for (&(i, j), &x) in pairs.iter().zip(&d) {
        m[i][j] = x;
        m[j][i] = x;
    }
    Ok(m)
}

/// A pair function's error with shape 0/1 renamed to the pair's indices.
fn renumber(e: ElasticError, i: usize, j: usize) -> ElasticError {
    let map = |s: usize| if s == 0 { i } else { j };
    match e {
        ElasticError::SizeMismatch {
            shape,
            expected,
            got,
        } => ElasticError::SizeMismatch {
            shape: map(shape),
            expected,
            got,
        },
        ElasticError::NonFinite { shape, vertex } => ElasticError::NonFinite {
            shape: map(shape),
            vertex,
        },
        ElasticError::ZeroArea { shape, face } => ElasticError::ZeroArea {
            shape: map(shape),
            face,
        },
        other => other,
    }
}
