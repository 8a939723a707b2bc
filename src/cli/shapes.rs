//! Shared input handling of the shape-space subcommands: point clouds in correspondence from
//! meshes sharing one connectivity or from `.npy` clouds (#points by 3), and writing pre-shapes
//! back as meshes at the inputs' mean size.

use super::chain::{run_chain, ChainArgs};
use anyhow::{bail, Context, Result};
use sphereshape::io::{read_mesh, read_npy_points, write_mesh};
use sphereshape::kendall::{normalization, Group, Kind};
use sphereshape::mesh::Mesh;
use std::path::{Path, PathBuf};

/// Options shared by the shape-space subcommands that write meshes.
#[derive(clap::Args)]
pub struct ShapeArgs {
    /// Orthogonal group quotiented out: o3 (rotations and reflections, the seed's default) or so3.
    #[arg(long, default_value = "o3", value_parser = parse_group)]
    pub group: Group,
    /// Mesh giving the faces when every input is an `.npy` cloud.
    #[arg(long)]
    pub template: Option<PathBuf>,
    /// Raw meshes through the whole pipeline first.
    #[command(flatten)]
    pub chain: ChainArgs,
}

/// Clouds in correspondence, with the faces they share when they came from meshes.
pub struct ShapeSet {
    /// One `n by 3` cloud per input, in input order.
    pub clouds: Vec<Vec<[f64; 3]>>,
    /// The common faces (from the first mesh input, or `--template`), if any.
    pub faces: Option<Vec<[u32; 3]>>,
    /// Mean centroid size of the inputs, the size pre-shapes are scaled back to.
    pub mean_size: f64,
}

/// Loads every input; meshes must share their faces, all clouds their point count. With
/// `--chain L` the inputs are raw meshes, remeshed over K first ([`run_chain`]).
pub fn load_shapes(
    inputs: &[PathBuf],
    template: Option<&Path>,
    chain: &ChainArgs,
) -> Result<ShapeSet> {
    if let Some(level) = chain.chain {
        if template.is_some() {
            bail!("--template and --chain exclude each other: the chain's remeshes have K's faces");
        }
        let remeshes = run_chain(inputs, level, chain.chain_dir.as_deref())?;
        let faces = remeshes.first().map(|m| m.faces().to_vec());
        let clouds: Vec<Vec<[f64; 3]>> = remeshes
            .into_iter()
            .map(|m| m.positions().to_vec())
            .collect();
        return finish(inputs, clouds, faces);
    }
    let mut clouds = Vec::with_capacity(inputs.len());
    let mut faces: Option<Vec<[u32; 3]>> = None;
    for p in inputs {
        let is_npy = p.extension().is_some_and(|e| e.eq_ignore_ascii_case("npy"));
        let cloud = if is_npy {
            read_npy_points(p)?
        } else {
            let m = read_mesh(p)?.mesh;
            match &faces {
                None => faces = Some(m.faces().to_vec()),
                Some(f) if f.as_slice() != m.faces() => {
                    bail!("{}: its faces differ from the first mesh's; shape inputs must share one connectivity", p.display())
                }
                Some(_) => {}
            }
            m.positions().to_vec()
        };
        if let Some(first) = clouds.first().map(|c: &Vec<[f64; 3]>| c.len()) {
            if cloud.len() != first {
                bail!(
                    "{}: {} points, the first input has {first}",
                    p.display(),
                    cloud.len()
                );
            }
        }
        clouds.push(cloud);
    }
    if let Some(t) = template {
        let m = read_mesh(t)?.mesh;
        if m.num_vertices() != clouds.first().map_or(0, |c| c.len()) {
            bail!(
                "--template {} has {} vertices, the inputs {}",
                t.display(),
                m.num_vertices(),
                clouds[0].len()
            );
        }
        faces = Some(m.faces().to_vec());
    }
    finish(inputs, clouds, faces)
}

/// The [`ShapeSet`] of loaded clouds: their mean centroid size (each cloud checked).
fn finish(
    inputs: &[PathBuf],
    clouds: Vec<Vec<[f64; 3]>>,
    faces: Option<Vec<[u32; 3]>>,
) -> Result<ShapeSet> {
    let mut size = 0.0;
    for (i, c) in clouds.iter().enumerate() {
        size += normalization(c)
            .with_context(|| format!("input {}", inputs[i].display()))?
            .size;
    }
    Ok(ShapeSet {
        mean_size: size / clouds.len().max(1) as f64,
        clouds,
        faces,
    })
}

/// Writes a pre-shape as a mesh scaled by `size` (so a person sees it at the inputs' size).
pub fn write_preshape_mesh(
    path: &Path,
    preshape: &[[f64; 3]],
    size: f64,
    faces: &Option<Vec<[u32; 3]>>,
) -> Result<()> {
    let Some(f) = faces else {
        bail!(
            "{}: the inputs have no faces (all .npy); give --template MESH to write meshes",
            path.display()
        );
    };
    let pos = preshape.iter().map(|p| p.map(|x| x * size)).collect();
    write_mesh(path, &Mesh::new(pos, f.clone())?)?;
    Ok(())
}

/// Parses `o3` / `so3`.
pub fn parse_group(s: &str) -> Result<Group, String> {
    match s {
        "o3" => Ok(Group::O3),
        "so3" => Ok(Group::SO3),
        _ => Err(format!("unknown group `{s}` (o3, so3)")),
    }
}

/// Parses `riemannian` / `full` / `partial`.
pub fn parse_kind(s: &str) -> Result<Kind, String> {
    match s {
        "riemannian" => Ok(Kind::Riemannian),
        "full" => Ok(Kind::Full),
        "partial" => Ok(Kind::Partial),
        _ => Err(format!(
            "unknown distance kind `{s}` (riemannian, full, partial)"
        )),
    }
}

/// Name of a group in outputs.
pub fn group_name(g: Group) -> &'static str {
    match g {
        Group::O3 => "o3",
        Group::SO3 => "so3",
    }
}
