//! The statistics of a study over its good members, one function per stage: the distance
//! matrix as `distances.csv`, the members' mean size, the Karcher mean (`mean.npy`,
//! `mean.obj`), tangent PCA at the mean, the 2-D classical MDS of the distances, the two
//! farthest members, and the groups ([`GroupStatistics`]: every group's Karcher mean
//! `group_means/GROUP.obj`, its dispersion and outliers, the distances between the group
//! means, PERMANOVA of the grouping on the distance matrix and on each principal mode, the
//! leave-one-out nearest-neighbour classification). Plain data out ([`Statistics`]) for the
//! pictures, the summary and the report.

use super::members::Members;
use crate::io::{write_mesh, write_npy_positions};
use crate::kendall::{
    classical_mds, karcher_mean, tangent_pca, Mds, MeanOptions, MeanResult, TangentPca,
};
use crate::mesh::Mesh;
use crate::pipeline::files::{file_stem, write_text};
use crate::pipeline::PipelineError;
use crate::procrustes::Group;
use crate::stats::{
    group_indices, leave_one_out_1nn, mode_separation, outliers, permanova_with, ModeSeparation,
    NearestNeighbour, Outlier, Permanova, PermanovaOptions, Permutations,
};
use std::path::Path;

/// What the statistics stages compute over the good members.
pub(super) struct Statistics {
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
    /// The groups.
    pub groups: GroupStatistics,
    /// Where the groups differ, the model's quality and the exports.
    pub vertex: super::vertex::VertexStatistics,
}

/// The statistics of the groups of a study (one group when every member is in one).
pub(super) struct GroupStatistics {
    /// Group names, in order of first appearance among the good members.
    pub names: Vec<String>,
    /// Each good member's group (index into `names`).
    pub labels: Vec<usize>,
    /// Each group's Karcher mean (pre-shape in `mean`, in the frame of the overall mean).
    pub means: Vec<MeanResult>,
    /// Each group's mean file, relative to the study folder (`group_means/GROUP.obj`).
    pub mean_files: Vec<String>,
    /// Each good member's Riemannian distance ρ to its group's mean.
    pub to_mean: Vec<f64>,
    /// The distances between the group means (`a by a`).
    pub mean_distances: Vec<Vec<f64>>,
    /// The two group means farthest apart (indices into `names`) and their distance.
    pub far: Option<(usize, usize, f64)>,
    /// PERMANOVA of the grouping on the distance matrix (with two groups or more and more
    /// members than groups).
    pub permanova: Option<Permanova>,
    /// The same test on each principal mode's scores.
    pub modes: Vec<ModeSeparation>,
    /// Leave-one-out 1-nearest-neighbour classification by the distances (two groups or more).
    pub nearest: Option<NearestNeighbour>,
    /// Members far from their group's mean: (member index into the good members, the rule's
    /// figures).
    pub outliers: Vec<(usize, Outlier)>,
}

/// Stage *groups*: every group's Karcher mean (aligned onto the overall mean `overall` and
/// written as `out/group_means/GROUP.obj` at `size`), its members' distances to it, the
/// distances between the means, the outliers of every group, and (with two groups or more)
/// PERMANOVA on `distances` and on the PCA `scores`, and the 1-NN classification.
#[allow(clippy::too_many_arguments)]
fn group_stage(
    out: &Path,
    members: &Members,
    group: Group,
    size: f64,
    overall: &MeanResult,
    distances: &[Vec<f64>],
    scores: &[Vec<f64>],
    test: &PermanovaOptions,
) -> Result<GroupStatistics, PipelineError> {
    let of: Vec<&str> = members
        .good
        .iter()
        .map(|&i| members.records[i].group.as_str())
        .collect();
    let (labels, names) = group_indices(&of);
    let a = names.len();
    let dir = out.join("group_means");
    if a > 1 {
        std::fs::create_dir_all(&dir).map_err(|error| crate::io::IoError::Io {
            path: dir.clone(),
            error,
        })?;
    }
    let mut means = Vec::with_capacity(a);
    let mut mean_files = Vec::with_capacity(a);
    let mut to_mean = vec![0.0; labels.len()];
    for (g, gname) in names.iter().enumerate() {
        let idx = crate::stats::members_of(&labels, g);
        let mut m = if a == 1 {
            overall.clone()
        } else {
            let clouds: Vec<&[[f64; 3]]> =
                idx.iter().map(|&i| members.clouds[i].as_slice()).collect();
            karcher_mean(&clouds, group, &MeanOptions::default())?
        };
        if a > 1 {
            m.mean = crate::kendall::aligned_preshape(&overall.mean, &m.mean, group)?.0;
        }
        for (j, &i) in idx.iter().enumerate() {
            to_mean[i] = m.distances[j];
        }
        let file = if a == 1 {
            "mean.obj".to_string()
        } else {
            let clouds: Vec<&[[f64; 3]]> =
                idx.iter().map(|&i| members.clouds[i].as_slice()).collect();
            let mut file = format!("group_means/{}.obj", file_stem(gname));
            if mean_files.contains(&file) {
                file = format!("group_means/{}_{g}.obj", file_stem(gname));
            }
            write_group_mean(
                out,
                &file,
                &m.mean,
                &overall.mean,
                &clouds,
                members.k.faces(),
                (group, size),
            )?;
            file
        };
        means.push(m);
        mean_files.push(file);
    }
    let mean_distances = distances_between(&means, group)?;
    let far = farthest_pair(&mean_distances);
    let mut flagged = Vec::new();
    for g in 0..a {
        let idx = crate::stats::members_of(&labels, g);
        let r: Vec<f64> = idx.iter().map(|&i| to_mean[i]).collect();
        flagged.extend(outliers(&r).into_iter().map(|o| (idx[o.index], o)));
    }
    flagged.sort_by_key(|(i, _)| *i);
    let tested = a >= 2 && labels.len() > a;
    let (permanova, modes, nearest) = if tested {
        let perms = Permutations::new(&labels, test);
        (
            Some(permanova_with(distances, &labels, &perms)?),
            if scores.first().is_some_and(|r| !r.is_empty()) {
                mode_separation(scores, &labels, &perms)?
            } else {
                Vec::new()
            },
            Some(leave_one_out_1nn(distances, &labels)?),
        )
    } else {
        (None, Vec::new(), None)
    };
    Ok(GroupStatistics {
        names,
        labels,
        means,
        mean_files,
        to_mean,
        mean_distances,
        far: if a >= 2 { far } else { None },
        permanova,
        modes,
        nearest,
        outliers: flagged,
    })
}

/// A group's mean `mean` (pre-shape, scaled by `size`, over K's `faces`) written as `file`
/// under `out`, with its per-vertex values: the members' distances to it ([`mean_values`]) and
/// its distance to the overall mean `overall`.
fn write_group_mean(
    out: &Path,
    file: &str,
    mean: &[[f64; 3]],
    overall: &[[f64; 3]],
    clouds: &[&[[f64; 3]]],
    faces: &[[u32; 3]],
    (group, size): (Group, f64),
) -> Result<(), PipelineError> {
    let mesh = Mesh::new(
        mean.iter().map(|p| p.map(|x| x * size)).collect(),
        faces.to_vec(),
    )?;
    write_mesh(&out.join(file), &mesh)?;
    let mut values = mean_values(mean, clouds, group, size)?;
    values.insert(
        "distance_to_overall_mean_mm".to_string(),
        mean.iter()
            .zip(overall)
            .map(|(p, q)| size * (0..3).map(|a| (p[a] - q[a]).powi(2)).sum::<f64>().sqrt())
            .collect(),
    );
    write_with_values(out, file, &mesh, &values)
}

/// The Riemannian Kendall distances between the group means (symmetric, zero diagonal).
fn distances_between(means: &[MeanResult], group: Group) -> Result<Vec<Vec<f64>>, PipelineError> {
    let a = means.len();
    let mut d = vec![vec![0.0; a]; a];
    for i in 0..a {
        for j in i + 1..a {
            let x = crate::kendall::distance(
                &means[i].mean,
                &means[j].mean,
                group,
                crate::kendall::Kind::Riemannian,
            )?;
            d[i][j] = x;
            d[j][i] = x;
        }
    }
    Ok(d)
}

/// Per-vertex values of a mean written beside its OBJ: for every vertex v of the mean μ (at
/// `size`, over K's faces), with Q̂ᵢ each member's pre-shape aligned onto μ
/// ([`crate::kendall::aligned_preshape`]) and r the members:
/// - `distance_to_mean_mm` = (1/r) Σᵢ size · |Q̂ᵢ[v] − μ[v]|, the members' mean distance;
/// - `rms_distance_to_mean_mm` = size · sqrt((1/r) Σᵢ |Q̂ᵢ[v] − μ[v]|²);
/// - `extra`: further named values (the principal mode, the distance to the overall mean).
fn mean_values(
    mean: &[[f64; 3]],
    clouds: &[&[[f64; 3]]],
    group: Group,
    size: f64,
) -> Result<std::collections::BTreeMap<String, Vec<f64>>, PipelineError> {
    let n = mean.len();
    let mut sum = vec![0.0; n];
    let mut sq = vec![0.0; n];
    for c in clouds {
        let (q, _) = crate::kendall::aligned_preshape(mean, c, group)?;
        for v in 0..n {
            let d2: f64 = (0..3).map(|a| (q[v][a] - mean[v][a]).powi(2)).sum();
            sum[v] += d2.sqrt();
            sq[v] += d2;
        }
    }
    let r = clouds.len().max(1) as f64;
    let mut values = std::collections::BTreeMap::new();
    values.insert(
        "distance_to_mean_mm".to_string(),
        sum.iter().map(|s| size * s / r).collect(),
    );
    values.insert(
        "rms_distance_to_mean_mm".to_string(),
        sq.iter().map(|s| size * (s / r).sqrt()).collect(),
    );
    Ok(values)
}

/// Writes `mesh` with its per-vertex `values` beside `obj` (`X.obj`): `X.vtp` and `X.vtk` with
/// the values as point data, `X.surf.gii` and `X.func.gii` (one array per value, in name
/// order), the formats of ParaView, 3D Slicer, freeview and Connectome Workbench.
fn write_with_values(
    out: &Path,
    obj: &str,
    mesh: &Mesh,
    values: &std::collections::BTreeMap<String, Vec<f64>>,
) -> Result<(), PipelineError> {
    let stem = obj.strip_suffix(".obj").unwrap_or(obj);
    crate::io::write_mesh_with_values(&out.join(format!("{stem}.vtp")), mesh, values)?;
    crate::io::write_mesh_with_values(&out.join(format!("{stem}.vtk")), mesh, values)?;
    crate::io::write_gifti_surface(&out.join(format!("{stem}.surf.gii")), mesh)?;
    crate::io::write_gifti_data(
        &out.join(format!("{stem}.func.gii")),
        mesh.num_vertices(),
        values,
    )?;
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
/// order: `distances.csv`, size, mean, PCA, MDS (2-D), the farthest pair, the groups (with the
/// permutation tests `test`).
pub(super) fn statistics(
    out: &Path,
    opts: &super::options::StudyOptions,
    members: &Members,
    distances: &[Vec<f64>],
) -> Result<Statistics, PipelineError> {
    let (group, test) = (opts.group, &opts.permanova);
    let names = members.names();
    let size = mean_size(&members.clouds)?;
    write_distances_csv(out, &names, distances)?;
    let (mean, mean_mesh) = mean_stage(out, members, group, size)?;
    let (pca, cumulative) = pca_stage(&members.clouds, &mean.mean, group)?;
    let clouds: Vec<&[[f64; 3]]> = members.clouds.iter().map(Vec::as_slice).collect();
    let mut values = mean_values(&mean.mean, &clouds, group, size)?;
    if let (Some(e), Some(sd)) = (pca.modes.first(), pca.std_devs.first()) {
        // One standard deviation along the first mode: the tangent vector σ₁ e₁ (radians on
        // the pre-shape sphere, ≈ a displacement of the unit-size shape), at the mean's size.
        values.insert(
            "pca_mode1_sd_mm".to_string(),
            e.iter()
                .map(|d| size * sd * (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt())
                .collect(),
        );
    }
    write_with_values(out, "mean.obj", &mean_mesh, &values)?;
    let mds = classical_mds(distances, 2)?;
    let far = farthest_pair(distances);
    let groups = group_stage(
        out,
        members,
        group,
        size,
        &mean,
        distances,
        &pca.scores,
        test,
    )?;
    let vertex = super::vertex::vertex_stage(
        out,
        opts,
        members,
        &mean.mean,
        &groups.labels,
        &groups.names,
        &pca,
        &cumulative,
        distances,
    )?;
    Ok(Statistics {
        names,
        size,
        mean,
        mean_mesh,
        pca,
        cumulative,
        mds,
        far,
        groups,
        vertex,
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
