//! `sphereshape render MESH... -o OUT.png [--texture T] [--wireframe] [--view AZ,EL] [--size WxH]`.

use crate::render::{
    render, Frame, Light, Orientation, Panel, PanelStats, RenderOptions, Up, View,
};
use crate::texture::check_unit;
use crate::texture::{read_textured_obj, textured_mesh, Image, Texture};
use anyhow::{bail, Context, Result};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Arguments of `render`.
#[derive(clap::Args)]
pub(crate) struct Args {
    /// Meshes (OBJ, PLY, OFF, STL; an OBJ with `vt` and `mtllib`/`map_Kd` is drawn textured),
    /// one panel each, left to right.
    #[arg(required = true)]
    meshes: Vec<PathBuf>,
    /// Output PNG.
    #[arg(short = 'o', long)]
    out: PathBuf,
    /// Texture for every mesh: checkerboard, latlong, octants, or a PNG. Applied through the
    /// mesh's own UVs (textured OBJ), or through its vertex positions when it lies on the unit
    /// sphere (a parametrization); overrides an OBJ's map_Kd.
    #[arg(long)]
    texture: Option<String>,
    /// Draw the visible edges (left out, with a note, on a panel whose edges are shorter than
    /// 3 pixels on screen, where lines would cover the whole surface).
    #[arg(long)]
    wireframe: bool,
    /// Labels drawn at the top of the panels, comma-separated, in panel order (fewer labels
    /// than panels leave the rest unlabelled).
    #[arg(long, value_delimiter = ',')]
    labels: Vec<String>,
    /// Draw the visible edges on these panels only (1-based, comma-separated, e.g. `2,3`: a
    /// dense input shaded next to its wireframed remesh).
    #[arg(long, value_delimiter = ',')]
    wireframe_panels: Vec<usize>,
    /// Camera azimuth,elevation in degrees, measured in the up frame (`--up`).
    #[arg(long, default_value = "30,20", value_parser = super::view::parse_view, allow_hyphen_values = true)]
    view: (f64, f64),
    /// Up on screen: auto (the meshes' own upright frame: their principal axes, the one of the
    /// two longest that is the more lopsided up, looked at along the thinnest; docs/cli.md) or
    /// a world axis x, y, z, -x, -y, -z.
    #[arg(long, value_parser = super::named::<Up>(), default_value_t = Up::Auto, allow_hyphen_values = true)]
    up: Up,
    /// Image size WxH (default: 600 × 600 per panel, in one row).
    #[arg(long, value_parser = super::parse_size)]
    size: Option<(u32, u32)>,
    /// Panels per row (default: all in one row).
    #[arg(long)]
    columns: Option<u32>,
    /// One scale for all meshes (the largest bounding sphere) instead of fitting each.
    #[arg(long)]
    same_scale: bool,
    /// Supersampling factor s (s × s samples per pixel).
    #[arg(long, default_value_t = 2)]
    supersample: u32,
    /// Light: key (upper left of the viewer) or headlight.
    #[arg(long, value_parser = super::named::<Light>(), default_value_t = Light::Key)]
    light: Light,
    /// Stats JSON path (default: OUT with the extension .json).
    #[arg(long)]
    json: Option<PathBuf>,
}

#[derive(Serialize)]
struct PanelOut<'a> {
    input: String,
    texture: Option<String>,
    #[serde(flatten)]
    stats: &'a PanelStats,
}

#[derive(Serialize)]
struct Stats<'a> {
    output: String,
    width: u32,
    height: u32,
    supersample: u32,
    view: View,
    frame: Frame,
    orientation: Option<Orientation>,
    wireframe: bool,
    same_scale: bool,
    covered_fraction: f64,
    panels: Vec<PanelOut<'a>>,
    load_time_s: f64,
    time_s: f64,
}

/// Loads one input as a panel; returns it and the name of the texture used.
fn load_panel(
    path: &Path,
    texture: Option<&Texture>,
    arg: Option<&str>,
) -> Result<(Panel, Option<String>)> {
    let is_obj = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("obj"));
    let has_vt = is_obj
        && std::fs::read(path)
            .with_context(|| format!("reading {}", path.display()))?
            .split(|&b| b == b'\n')
            .any(|l| l.trim_ascii_start().starts_with(b"vt "));
    if has_vt {
        let obj = read_textured_obj(path)?;
        if let Some(tm) = obj.textured {
            let (tex, name) = match (texture, &obj.texture) {
                (Some(t), _) => (Some(t.clone()), arg.map(str::to_string)),
                (None, Some(png)) => (
                    Some(Texture::Image(
                        Image::read_png(png)
                            .with_context(|| format!("texture of {}", path.display()))?,
                    )),
                    Some(png.display().to_string()),
                ),
                (None, None) => (None, None),
            };
            return Ok(match tex {
                Some(t) => (Panel::textured(tm, t), name),
                None => (Panel::new(obj.mesh), None),
            });
        }
    }
    let mesh = super::load_mesh(path)?;
    let Some(t) = texture else {
        return Ok((Panel::new(mesh), None));
    };
    if let Err(e) = check_unit(mesh.positions()) {
        bail!(
            "{}: no texture coordinates and not on the unit sphere ({e}); texture it with `sphereshape texture MESH SPHERE` first",
            path.display()
        );
    }
    let (tm, _) = textured_mesh(&mesh, mesh.positions())?;
    Ok((Panel::textured(tm, t.clone()), arg.map(str::to_string)))
}

pub(crate) fn run(a: Args) -> Result<ExitCode> {
    let stats_path = super::check_outputs(&a.out, "png", a.json.clone())?;
    let t0 = std::time::Instant::now();
    let texture = a.texture.as_deref().map(Texture::from_arg).transpose()?;
    let mut panels = Vec::with_capacity(a.meshes.len());
    let mut names = Vec::with_capacity(a.meshes.len());
    if let Some(&bad) = a
        .wireframe_panels
        .iter()
        .find(|&&i| i == 0 || i > a.meshes.len())
    {
        anyhow::bail!(
            "--wireframe-panels {bad}: panels are numbered 1 to {}",
            a.meshes.len()
        );
    }
    if a.labels.len() > a.meshes.len() {
        anyhow::bail!(
            "--labels: {} labels for {} panels",
            a.labels.len(),
            a.meshes.len()
        );
    }
    for (i, p) in a.meshes.iter().enumerate() {
        let (mut panel, name) = load_panel(p, texture.as_ref(), a.texture.as_deref())?;
        panel.label = a.labels.get(i).filter(|l| !l.is_empty()).cloned();
        if !a.wireframe_panels.is_empty() {
            panel.wireframe = Some(a.wireframe_panels.contains(&(i + 1)));
        }
        panels.push(panel);
        names.push(name);
    }
    let load_time_s = t0.elapsed().as_secs_f64();
    let n = panels.len() as u32;
    let cols = a.columns.unwrap_or(n).clamp(1, n.max(1));
    let rows = n.div_ceil(cols);
    let (width, height) = a.size.unwrap_or((600 * cols, 600 * rows));
    let opts = RenderOptions {
        width,
        height,
        columns: a.columns,
        view: View {
            azimuth_deg: a.view.0,
            elevation_deg: a.view.1,
            up: a.up,
        },
        wireframe: a.wireframe,
        supersample: a.supersample,
        light: a.light,
        same_scale: a.same_scale,
        ..RenderOptions::default()
    };
    let t = std::time::Instant::now();
    let r = render(&panels, &opts)?;
    let time_s = t.elapsed().as_secs_f64();
    r.image.write_png(&a.out)?;
    let stats = Stats {
        output: a.out.display().to_string(),
        width,
        height,
        supersample: a.supersample,
        view: opts.view,
        frame: r.frame,
        orientation: r.orientation.clone(),
        wireframe: a.wireframe,
        same_scale: a.same_scale,
        covered_fraction: r.covered_fraction,
        panels: a
            .meshes
            .iter()
            .zip(&r.panels)
            .zip(names)
            .map(|((p, s), name)| PanelOut {
                input: p.display().to_string(),
                texture: name,
                stats: s,
            })
            .collect(),
        load_time_s,
        time_s,
    };
    super::write_json(&stats_path, &stats)?;
    super::view::print_view_notes(r.orientation.as_ref());
    for (p, st) in a.meshes.iter().zip(&r.panels) {
        if st.wireframe_omitted {
            eprintln!(
                "sphereshape: note: {}: wireframe left out, its edges are {:.1} px long on screen (at least {} needed); use a larger --size or a coarser mesh",
                p.display(),
                st.median_edge_px,
                crate::render::MIN_WIRE_EDGE_PX
            );
        }
    }
    println!(
        "{} panel(s), {}x{}, covered {:.3}, render {:.3} s -> {}",
        n,
        width,
        height,
        r.covered_fraction,
        time_s,
        a.out.display()
    );
    Ok(ExitCode::SUCCESS)
}
