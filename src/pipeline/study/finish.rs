//! The statistics of a study over its good members, one function per stage: the distance
//! matrix as `distances.csv`, the members' mean size, the Karcher mean (`mean.npy`,
//! `mean.obj`), tangent PCA at the mean, the 2-D classical MDS of the distances and the two
//! farthest members. Plain data out ([`Statistics`]) for the pictures, the summary and the
//! report.

use super::members::Members;
use crate::io::atomic::write_atomic;
use crate::io::{write_mesh, write_npy_positions};
use crate::kendall::{
    classical_mds, karcher_mean, tangent_pca, Mds, MeanOptions, MeanResult, TangentPca,
};
use crate::mesh::Mesh;
use crate::pipeline::PipelineError;
use crate::procrustes::Group;
use std::io::Write;
use std::path::Path;

/// What the statistics stages compute over the good members.
pub struct Statistics {
    /// The good members' names, in order.
    pub names: Vec<String>,
    /// Their mean size (the centroid size of the clouds, averaged): the scale of the mean and
    /// of every pictured shape.
    #[cfg_attr(not(feature = "pictures"), allow(dead_code))]
    pub size: f64,
    /// The Karcher mean (its pre-shape in `mean.mean`).
    pub mean: MeanResult,
    /// The mean at `size` over K's faces (`mean.obj`).
    #[cfg_attr(not(feature = "pictures"), allow(dead_code))]
    pub mean_mesh: Mesh,
    /// Tangent PCA at the mean.
    pub pca: TangentPca,
    /// Cumulated fractions of the variance explained, per mode.
    pub cumulative: Vec<f64>,
    /// The 2-D classical MDS of the distances.
    pub mds: Mds,
    /// The two farthest members (indices into `names`) and their distance.
    pub far: Option<(usize, usize, f64)>,
}

/// Writes `text` to `path` atomically.
pub(super) fn write_text(path: &Path, text: &str) -> Result<(), PipelineError> {
    write_atomic(path, |w| w.write_all(text.as_bytes()))?;
    Ok(())
}

/// Stage *distances*: the matrix over `names` as `out/distances.csv` (a header row `name,…`,
/// one row per member; names quoted as CSV needs, distances in their shortest round-trip
/// form).
fn write_distances_csv(
    out: &Path,
    names: &[String],
    distances: &[Vec<f64>],
) -> Result<(), PipelineError> {
    let mut csv = String::from("name");
    for nm in names {
        csv.push(',');
        csv.push_str(&crate::io::csv_field(nm));
    }
    csv.push('\n');
    for (nm, row) in names.iter().zip(distances) {
        csv.push_str(&crate::io::csv_field(nm));
        for x in row {
            csv.push_str(&format!(",{x:?}"));
        }
        csv.push('\n');
    }
    write_text(&out.join("distances.csv"), &csv)
}

/// Stage *size*: the mean centroid size of the clouds.
fn mean_size(clouds: &[Vec<[f64; 3]>]) -> Result<f64, PipelineError> {
    let sizes = clouds
        .iter()
        .map(|c| crate::kendall::normalization(c).map(|m| m.size))
        .collect::<Result<Vec<f64>, _>>()?;
    Ok(sizes.iter().sum::<f64>() / clouds.len() as f64)
}

/// Stage *mean*: the Karcher mean of the clouds, written as `out/mean.npy` (the pre-shape) and
/// `out/mean.obj` (at `size`, over K's faces).
fn mean_stage(
    out: &Path,
    members: &Members,
    group: Group,
    size: f64,
) -> Result<(MeanResult, Mesh), PipelineError> {
    let mean = karcher_mean(&members.clouds, group, &MeanOptions::default())?;
    write_npy_positions(&out.join("mean.npy"), &mean.mean)?;
    let mean_mesh = Mesh::new(
        mean.mean.iter().map(|p| p.map(|x| x * size)).collect(),
        members.k.faces().to_vec(),
    )?;
    write_mesh(&out.join("mean.obj"), &mean_mesh)?;
    Ok((mean, mean_mesh))
}

/// Stage *PCA*: tangent PCA of the clouds at the mean, with the cumulated fractions of the
/// variance explained.
fn pca_stage(
    clouds: &[Vec<[f64; 3]>],
    mean: &[[f64; 3]],
    group: Group,
) -> Result<(TangentPca, Vec<f64>), PipelineError> {
    let pca = tangent_pca(clouds, mean, group)?;
    let cumulative = pca
        .explained
        .iter()
        .scan(0.0, |c, e| {
            *c += e;
            Some(*c)
        })
        .collect();
    Ok((pca, cumulative))
}

/// Stage *farthest*: the first pair (i < j, row by row) of largest distance.
fn farthest_pair(distances: &[Vec<f64>]) -> Option<(usize, usize, f64)> {
    let mut far: Option<(usize, usize, f64)> = None;
    for (i, row) in distances.iter().enumerate() {
        for (j, &d) in row.iter().enumerate().skip(i + 1) {
            if far.is_none_or(|(_, _, best)| d > best) {
                far = Some((i, j, d));
            }
        }
    }
    far
}

/// The statistics stages over the (two or more) good `members` and their distance matrix, in
/// order: `distances.csv`, size, mean, PCA, MDS (2-D), the farthest pair.
pub(super) fn statistics(
    out: &Path,
    group: Group,
    members: &Members,
    distances: &[Vec<f64>],
) -> Result<Statistics, PipelineError> {
    let names = members.names();
    let size = mean_size(&members.clouds)?;
    write_distances_csv(out, &names, distances)?;
    let (mean, mean_mesh) = mean_stage(out, members, group, size)?;
    let (pca, cumulative) = pca_stage(&members.clouds, &mean.mean, group)?;
    let mds = classical_mds(distances, 2)?;
    let far = farthest_pair(distances);
    Ok(Statistics {
        names,
        size,
        mean,
        mean_mesh,
        pca,
        cumulative,
        mds,
        far,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_distances_csv_quotes_names_and_keeps_every_bit() {
        let dir = std::env::temp_dir().join(format!("study-finish-csv-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let names = ["a,b".to_string(), "c\"d".to_string()];
        let x = 0.1 + 0.2;
        write_distances_csv(&dir, &names, &[vec![0.0, x], vec![x, 0.0]]).unwrap();
        let csv = std::fs::read_to_string(dir.join("distances.csv")).unwrap();
        assert_eq!(
            csv,
            format!("name,\"a,b\",\"c\"\"d\"\n\"a,b\",0.0,{x:?}\n\"c\"\"d\",{x:?},0.0\n")
        );
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn the_farthest_pair_is_the_first_largest() {
        let d = vec![
            vec![0.0, 2.0, 1.0],
            vec![2.0, 0.0, 2.0],
            vec![1.0, 2.0, 0.0],
        ];
        assert_eq!(farthest_pair(&d), Some((0, 1, 2.0)));
        assert_eq!(farthest_pair(&[vec![0.0]]), None);
    }
}
