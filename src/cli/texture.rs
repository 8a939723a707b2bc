//! `sphereshape texture MESH SPHERE -o OUT.obj [--texture T] [--resolution WxH] [--json STATS]`.

use crate::texture::check_parametrization;
use crate::texture::{textured_mesh, write_textured, SeamStats, Texture};
use anyhow::{Context, Result};
use serde::Serialize;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `texture`.
#[derive(clap::Args)]
pub(crate) struct Args {
    /// Surface mesh (OBJ, PLY, OFF, STL).
    mesh: PathBuf,
    /// Its parametrization: same vertex order and faces, points on the unit sphere (the output
    /// of `sphereshape param MESH`).
    sphere: PathBuf,
    /// Output OBJ; OUT.mtl and the texture image OUT_texture.png are written next to it.
    #[arg(short = 'o', long)]
    out: PathBuf,
    /// Texture: checkerboard, latlong, octants (procedural), or an equirectangular PNG file.
    #[arg(long, default_value = "checkerboard")]
    texture: String,
    /// Resolution WxH of a procedural texture image.
    #[arg(long, default_value = "2048x1024", value_parser = super::parse_size)]
    resolution: (u32, u32),
    /// Also write per-vertex normals (`vn`, area-weighted) and `f v/vt/vn` corners.
    #[arg(long)]
    normals: bool,
    /// Stats JSON path (default: OUT with the extension .json).
    #[arg(long)]
    json: Option<PathBuf>,
}

#[derive(Serialize)]
struct Stats {
    mesh: String,
    sphere: String,
    output: String,
    mtl: String,
    png: String,
    texture: String,
    texture_width: u32,
    texture_height: u32,
    #[serde(flatten)]
    seam: SeamStats,
    time_s: f64,
}

pub(crate) fn run(a: Args) -> Result<ExitCode> {
    let stats_path = super::check_outputs(&a.out, "obj", a.json.clone())?;
    let t = std::time::Instant::now();
    let mesh = super::load_mesh(&a.mesh)?;
    let sphere = super::load_mesh(&a.sphere)?;
    check_parametrization(&mesh, &sphere).with_context(|| {
        format!(
            "{} is not a parametrization of {}",
            a.sphere.display(),
            a.mesh.display()
        )
    })?;
    let texture = Texture::from_arg(&a.texture)?;
    let image = texture.to_image(a.resolution)?;
    let (tm, seam) = textured_mesh(&mesh, sphere.positions())?;
    let paths = write_textured(&a.out, &tm, &image, a.normals)?;
    let stats = Stats {
        mesh: a.mesh.display().to_string(),
        sphere: a.sphere.display().to_string(),
        output: paths.obj.display().to_string(),
        mtl: paths.mtl.display().to_string(),
        png: paths.png.display().to_string(),
        texture: a.texture.clone(),
        texture_width: image.width,
        texture_height: image.height,
        seam,
        time_s: t.elapsed().as_secs_f64(),
    };
    super::write_json(&stats_path, &stats)?;
    println!(
        "{}: {} vertices, {} faces, {} uv vertices ({} seam-split, {} pole-vertex, {} pole-inside triangles), texture {} {}x{}, {:.2} s -> {}",
        a.mesh.display(),
        stats.seam.vertices,
        stats.seam.faces,
        stats.seam.uv_vertices,
        stats.seam.seam_split_triangles,
        stats.seam.pole_vertex_triangles,
        stats.seam.pole_interior_triangles,
        a.texture,
        image.width,
        image.height,
        stats.time_s,
        paths.obj.display()
    );
    Ok(ExitCode::SUCCESS)
}
