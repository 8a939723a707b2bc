//! Shapes in correspondence for the Kendall shape space: point clouds (#points by 3 each, one
//! order for all) from meshes that share one connectivity, from `.npy` clouds, or from the
//! remeshes of a [`Chain`]; and the icosphere K a set of shapes lives over.

use super::{Chain, PipelineError};
use crate::io::{read_mesh, read_npy_points};
use crate::kendall::normalization;
use crate::mesh::{ConnectivityDiff, Mesh};
use crate::sphere::icosphere::{icosphere, icosphere_vertex_count, MAX_LEVEL};
use std::path::{Path, PathBuf};

/// What to do when shapes that must share a connectivity do not ([`crate::advice::USE_CHAIN`]).
const REMEDY_CHAIN: &str = crate::advice::USE_CHAIN.text;

/// Clouds in correspondence, with the faces they share when they came from meshes.
#[derive(Debug, Clone)]
pub struct ShapeSet {
    /// A name per shape (the file path, or `shape i`), in input order.
    pub names: Vec<String>,
    /// One `n by 3` cloud per shape, in input order.
    pub clouds: Vec<Vec<[f64; 3]>>,
    /// The common faces (from the first mesh input, or the template), if any.
    pub faces: Option<Vec<[u32; 3]>>,
    /// Mean centroid size of the shapes, the size pre-shapes are scaled back to for display.
    pub mean_size: f64,
}

impl ShapeSet {
    /// The icosphere K the shapes live over, when they have K's vertex count 10·4^L + 2 and
    /// exactly K's faces (see [`k_level`]).
    pub fn k_level(&self) -> Option<u32> {
        k_level(
            self.clouds.first().map_or(0, |c| c.len()),
            self.faces.as_deref(),
        )
    }

    /// The mesh of a pre-shape (#points by 3) over the shared faces, scaled by the mean size.
    /// `None` when the shapes have no faces (all `.npy` without a template).
    #[cfg_attr(not(feature = "cli"), allow(dead_code))]
    pub(crate) fn mesh_of(&self, preshape: &[[f64; 3]]) -> Option<Result<Mesh, PipelineError>> {
        let faces = self.faces.as_ref()?;
        let pos = preshape
            .iter()
            .map(|p| p.map(|x| x * self.mean_size))
            .collect();
        Some(Mesh::new(pos, faces.clone()).map_err(PipelineError::from))
    }
}

/// The level L of the icosphere K when `points` is K's vertex count 10·4^L + 2 and `faces` are
/// exactly K's faces; else `None` (also without faces).
pub fn k_level(points: usize, faces: Option<&[[u32; 3]]>) -> Option<u32> {
    let level = (0..=MAX_LEVEL).find(|&l| icosphere_vertex_count(l) == points)?;
    let k = icosphere(level).ok()?;
    (faces? == k.faces()).then_some(level)
}

/// Why shapes are not over K (the sentence after "but"), for messages of features that need
/// shapes remeshed over K.
#[cfg_attr(not(feature = "cli"), allow(dead_code))]
pub(crate) fn why_not_over_k(points: usize, faces: Option<&[[u32; 3]]>) -> String {
    match (0..=MAX_LEVEL).find(|&l| icosphere_vertex_count(l) == points) {
        None => format!("they have {points} points, not 10·4^L + 2 for any level L ≤ {MAX_LEVEL}"),
        Some(l) if faces.is_some() => {
            format!("they have the vertex count of K level {l} ({points}) but not its faces")
        }
        Some(l) => format!(
            "they are .npy clouds of K level {l}'s size without faces ({})",
            crate::advice::USE_TEMPLATE.text
        ),
    }
}

/// Shapes from `meshes` that share one connectivity (same vertex count and faces; the check of
/// every input against the first, with the remedy in the error when they differ).
pub fn shapes_from_meshes(meshes: &[Mesh], names: &[String]) -> Result<ShapeSet, PipelineError> {
    let mut clouds = Vec::with_capacity(meshes.len());
    for (i, m) in meshes.iter().enumerate() {
        if let Some(d) = meshes[0].connectivity_diff(m) {
            return Err(not_in_correspondence(i, name(names, i), &d));
        }
        clouds.push(m.positions().to_vec());
    }
    let faces = meshes.first().map(|m| m.faces().to_vec());
    finish(names_or_default(names, meshes.len()), clouds, faces)
}

/// Shapes from the remeshes of a [`Chain`] (K's faces).
#[cfg_attr(not(feature = "cli"), allow(dead_code))]
pub(crate) fn shapes_from_chain(
    chain: &Chain,
    names: &[String],
) -> Result<ShapeSet, PipelineError> {
    finish(
        names_or_default(names, chain.members.len()),
        chain.clouds(),
        Some(chain.k.faces().to_vec()),
    )
}

/// Loads shapes in correspondence from files: meshes sharing one connectivity (OBJ, PLY, OFF,
/// STL) or `.npy` clouds (#points by 3), mixed freely as long as every shape has the same point
/// count and every mesh the same faces. `template` (a mesh with as many vertices) gives the
/// faces when every input is a cloud. Errors name the offending file.
pub fn load_shapes(paths: &[PathBuf], template: Option<&Path>) -> Result<ShapeSet, PipelineError> {
    let names: Vec<String> = paths.iter().map(|p| p.display().to_string()).collect();
    let mut clouds: Vec<Vec<[f64; 3]>> = Vec::with_capacity(paths.len());
    let mut first_mesh: Option<(usize, Mesh)> = None;
    for (i, p) in paths.iter().enumerate() {
        let is_npy = p.extension().is_some_and(|e| e.eq_ignore_ascii_case("npy"));
        let cloud = if is_npy {
            read_npy_points(p).map_err(|e| PipelineError::from(e).for_input(i, &names[i]))?
        } else {
            let m = read_mesh(p)
                .map_err(|e| PipelineError::from(e).for_input(i, &names[i]))?
                .mesh;
            match &first_mesh {
                None => first_mesh = Some((i, m.clone())),
                Some((_, f)) => {
                    if let Some(d) = f.connectivity_diff(&m) {
                        return Err(not_in_correspondence(i, names[i].clone(), &d));
                    }
                }
            }
            m.positions().to_vec()
        };
        if let Some(first) = clouds.first() {
            if cloud.len() != first.len() {
                return Err(PipelineError::NotInCorrespondence {
                    index: i,
                    name: names[i].clone(),
                    what: format!(
                        "{} points, the first input has {}",
                        cloud.len(),
                        first.len()
                    ),
                    remedy: REMEDY_CHAIN,
                });
            }
        }
        clouds.push(cloud);
    }
    let mut faces = first_mesh.map(|(_, m)| m.faces().to_vec());
    if let Some(t) = template {
        let m = read_mesh(t)?.mesh;
        let n = clouds.first().map_or(0, |c| c.len());
        if m.num_vertices() != n {
            return Err(PipelineError::NotInCorrespondence {
                index: paths.len(),
                name: t.display().to_string(),
                what: format!(
                    "the template has {} vertices, the inputs {n}",
                    m.num_vertices()
                ),
                remedy: "",
            });
        }
        faces = Some(m.faces().to_vec());
    }
    finish(names, clouds, faces)
}

fn name(names: &[String], i: usize) -> String {
    names
        .get(i)
        .cloned()
        .unwrap_or_else(|| format!("shape {i}"))
}

fn names_or_default(names: &[String], n: usize) -> Vec<String> {
    (0..n).map(|i| name(names, i)).collect()
}

fn not_in_correspondence(index: usize, name: String, d: &ConnectivityDiff) -> PipelineError {
    PipelineError::NotInCorrespondence {
        index,
        name,
        what: format!("its connectivity differs from the first input's ({d})"),
        remedy: REMEDY_CHAIN,
    }
}

/// The [`ShapeSet`] of loaded clouds: their mean centroid size (each cloud checked).
fn finish(
    names: Vec<String>,
    clouds: Vec<Vec<[f64; 3]>>,
    faces: Option<Vec<[u32; 3]>>,
) -> Result<ShapeSet, PipelineError> {
    let mut size = 0.0;
    for (i, c) in clouds.iter().enumerate() {
        size += normalization(c)
            .map_err(|e| PipelineError::from(e).for_input(i, &names[i]))?
            .size;
    }
    Ok(ShapeSet {
        mean_size: size / clouds.len().max(1) as f64,
        names,
        clouds,
        faces,
    })
}
