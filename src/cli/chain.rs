//! `--chain L` of the shape-space subcommands: raw meshes of any connectivity through the whole
//! pipeline (parametrize, align to the first input, remesh over K) before the shape analysis.

use anyhow::{Context, Result};
use sphereshape::align::{align_with_shape, AlignOptions};
use sphereshape::io::npy::write_npy_positions;
use sphereshape::io::write_mesh;
use sphereshape::mesh::Mesh;
use sphereshape::param::{parametrize, ParamOptions};
use sphereshape::remesh::{remesh_with, NormalSource, ParametrizedSurface};
use sphereshape::sphere::icosphere::icosphere;
use sphereshape::sphere::rotation::{mat_t_vec, mat_vec, IDENTITY};
use std::path::{Path, PathBuf};

/// Level of K on which the normal fields are matched: level 5 (10,242 points) is where the
/// alignment was evaluated (README, Alignment); finer K only costs time there.
const ALIGN_LEVEL_MAX: u32 = 5;

/// A point or unit vector in 3-D.
type Point = [f64; 3];

/// Options of the chain from raw meshes.
#[derive(clap::Args, Clone, Debug)]
pub struct ChainArgs {
    /// Inputs are raw closed genus-0 meshes (any connectivity): parametrize each (default
    /// `param` options), align each parametrization to the first input's (`align` defaults, at
    /// K level min(L, 5)), remesh each over the icosphere K of level L, then analyse the remeshes.
    #[arg(long, value_name = "L", value_parser = clap::value_parser!(u32).range(1..=8))]
    pub chain: Option<u32>,
    /// With `--chain`: also write, per input, its sphere (`NAME_sphere.obj`), aligned sphere
    /// (`NAME_aligned_sphere.obj`) and remesh over K (`NAME_kL.obj`, `NAME_kL.npy`) into DIR.
    #[arg(long, value_name = "DIR", requires = "chain")]
    pub chain_dir: Option<PathBuf>,
}

/// The remeshes of `inputs` over K of `level` (faces: K's), in input order.
pub fn run_chain(inputs: &[PathBuf], level: u32, dir: Option<&Path>) -> Result<Vec<Mesh>> {
    let k = icosphere(level)?;
    let k_align = icosphere(level.min(ALIGN_LEVEL_MAX))?;
    if let Some(d) = dir {
        std::fs::create_dir_all(d).with_context(|| format!("creating {}", d.display()))?;
    }
    let t0 = std::time::Instant::now();
    let pb = super::progress_bar(inputs.len() as u64, "chain");
    // A's normals and surface points on the alignment K.
    let mut reference: Option<(Vec<Point>, Vec<Point>)> = None;
    let mut out = Vec::with_capacity(inputs.len());
    for p in inputs {
        let mesh = super::load_mesh(p)?;
        let r = parametrize(&mesh, &ParamOptions::default(), &mut |_, _| {})
            .with_context(|| format!("parametrizing {}", p.display()))?;
        let sphere = mesh.with_positions(r.sphere)?;
        let ps = ParametrizedSurface::new(mesh.clone(), &sphere)?;
        let rotation = match &reference {
            None => {
                let ra = remesh_with(&ps, &k_align, NormalSource::Vertex)?;
                reference = Some((ra.normals, ra.mesh.positions().to_vec()));
                IDENTITY
            }
            Some((na, xa)) => {
                let res = align_with_shape(
                    na,
                    Some(xa),
                    k_align.positions(),
                    &ps,
                    &AlignOptions::default(),
                    &mut |_, _| {},
                )
                .with_context(|| format!("aligning {} to {}", p.display(), inputs[0].display()))?;
                res.rotation
            }
        };
        // The aligned parametrization R̂ s sampled at v is the original one sampled at R̂ᵀv: K is
        // turned instead of building a second locator for the turned sphere.
        let k_turned = k.with_positions(
            k.positions()
                .iter()
                .map(|v| mat_t_vec(&rotation, *v))
                .collect(),
        )?;
        let rm = remesh_with(&ps, &k_turned, NormalSource::Vertex)?;
        if let Some(d) = dir {
            let stem = p
                .file_stem()
                .map_or_else(|| "input".into(), |s| s.to_string_lossy().into_owned());
            write_mesh(&d.join(format!("{stem}_sphere.obj")), &sphere)?;
            let aligned = sphere.with_positions(
                sphere
                    .positions()
                    .iter()
                    .map(|q| mat_vec(&rotation, *q))
                    .collect(),
            )?;
            write_mesh(&d.join(format!("{stem}_aligned_sphere.obj")), &aligned)?;
            write_mesh(&d.join(format!("{stem}_k{level}.obj")), &rm.mesh)?;
            write_npy_positions(&d.join(format!("{stem}_k{level}.npy")), rm.mesh.positions())?;
        }
        out.push(rm.mesh);
        pb.inc(1);
    }
    pb.finish_and_clear();
    println!(
        "chain: {} inputs parametrized, aligned to {} and remeshed over K level {level} ({} points) in {:.2} s",
        inputs.len(),
        inputs[0].display(),
        k.num_vertices(),
        t0.elapsed().as_secs_f64()
    );
    Ok(out)
}
