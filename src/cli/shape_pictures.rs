//! Pictures of the shape-space subcommands: strips and grids of pre-shapes rendered with one
//! scale and one fixed view, and recognition of clouds that live over the icosphere K (whose
//! own sphere points then texture every shape compatibly).

use anyhow::{bail, Context, Result};
use sphereshape::mesh::Mesh;
use sphereshape::render::{render, Panel, RenderOptions, Rendered, Up, View};
use sphereshape::sphere::icosphere::{icosphere, icosphere_vertex_count, MAX_LEVEL};
use std::path::Path;

/// Picture options shared by `geodesic`, `pca` and `mean` (the same meaning as in `render`).
#[derive(clap::Args, Clone)]
pub struct PictureArgs {
    /// Camera azimuth,elevation in degrees of the picture (one fixed view for every panel).
    #[arg(long, default_value = "30,20", value_parser = super::render::parse_view, allow_hyphen_values = true)]
    pub view: (f64, f64),
    /// World axis pointing up in the picture: y or z.
    #[arg(long, default_value = "y", value_parser = super::render::parse_up)]
    pub up: Up,
    /// Picture size WxH (default: 320 × 320 per panel).
    #[arg(long, value_parser = super::parse_size)]
    pub size: Option<(u32, u32)>,
}

impl PictureArgs {
    /// Render options for `columns × rows` panels, all at one scale (the largest bounding
    /// sphere), so growth and shrinkage along a path stay visible.
    pub fn options(&self, columns: u32, rows: u32) -> RenderOptions {
        let (width, height) = self.size.unwrap_or((320 * columns, 320 * rows));
        RenderOptions {
            width,
            height,
            columns: Some(columns),
            view: View {
                azimuth_deg: self.view.0,
                elevation_deg: self.view.1,
                up: self.up,
            },
            same_scale: true,
            ..RenderOptions::default()
        }
    }
}

/// The icosphere K that a set of shapes is remeshed over: its level and its mesh, when the
/// shapes have K's vertex count 10·4^L + 2 and exactly K's faces.
pub fn k_of(points: usize, faces: Option<&[[u32; 3]]>) -> Option<(u32, Mesh)> {
    let level = (0..=MAX_LEVEL).find(|&l| icosphere_vertex_count(l) == points)?;
    let k = icosphere(level).ok()?;
    (faces? == k.faces()).then_some((level, k))
}

/// [`k_of`], or the one-line error of `--texture` on shapes that are not over K.
pub fn require_k(points: usize, faces: Option<&[[u32; 3]]>) -> Result<(u32, Mesh)> {
    if let Some(k) = k_of(points, faces) {
        return Ok(k);
    }
    let why = match (0..=MAX_LEVEL).find(|&l| icosphere_vertex_count(l) == points) {
        None => format!("they have {points} points, not 10·4^L + 2 for any level L ≤ {MAX_LEVEL}"),
        Some(l) if faces.is_some() => {
            format!("they have the vertex count of K level {l} ({points}) but not its faces")
        }
        Some(l) => format!(
            "they are .npy clouds of K level {l}'s size without faces (give --template K_MESH)"
        ),
    };
    bail!(
        "--texture needs shapes remeshed over the icosphere K (`sphereshape remesh --level L`), but {why}"
    )
}

/// The mesh of a pre-shape scaled by `size` over the given faces.
pub fn shape_mesh(preshape: &[[f64; 3]], size: f64, faces: &[[u32; 3]]) -> Result<Mesh> {
    let pos = preshape.iter().map(|p| p.map(|x| x * size)).collect();
    Ok(Mesh::new(pos, faces.to_vec())?)
}

/// Renders the panels (row-major, `columns` per row) and writes the PNG atomically.
pub fn write_picture(
    path: &Path,
    panels: &[Panel],
    columns: u32,
    args: &PictureArgs,
) -> Result<Rendered> {
    let columns = columns.max(1);
    let rows = (panels.len() as u32).div_ceil(columns).max(1);
    let r = render(panels, &args.options(columns, rows))
        .with_context(|| format!("rendering {}", path.display()))?;
    r.image.write_png(path)?;
    Ok(r)
}
