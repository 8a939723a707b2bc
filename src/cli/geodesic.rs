//! `sphereshape geodesic A B --frames N -o DIR [--metric kendall|h2] [--coefficients C]
//! [--texture T] [--view AZ,EL] [--size WxH]`: frames along the geodesic, Kendall's Λ(t) or the
//! H² path of least energy, as meshes, arrays and one PNG strip.

use super::shapes::{load, require_k, write_picture, write_preshape_mesh, PictureArgs, ShapeArgs};
use anyhow::{Context, Result};
use serde::Serialize;
use sphereshape::elastic::{h2_geodesic_with_progress, GeodesicOptions, H2Geodesic, Metric};
use sphereshape::io::write_npy_positions;
use sphereshape::kendall::geodesic;
use sphereshape::mesh::Mesh;
use sphereshape::procrustes::Group;
use sphereshape::render::{Panel, PanelStats};
use sphereshape::texture::{textured_mesh, write_textured, Texture, TexturedMesh};
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `geodesic`.
#[derive(clap::Args)]
pub struct Args {
    /// First shape (mesh or `.npy` cloud): Λ(0).
    a: PathBuf,
    /// Second shape, in correspondence with the first: Λ(1) is its optimally aligned pre-shape.
    b: PathBuf,
    /// Number of frames, t = k/(N − 1).
    #[arg(long, default_value_t = 9)]
    frames: usize,
    #[command(flatten)]
    shape: ShapeArgs,
    #[command(flatten)]
    metric: super::shapes::MetricArgs,
    /// Texture the frames (checkerboard, latlong, octants, or an equirectangular PNG) through the
    /// icosphere K's own sphere points: vertex v of every frame gets the UV of K's point v, so
    /// the texture follows the correspondence. Needs shapes remeshed over K (K's vertex count
    /// and faces); frame_KKK.obj then carries `vt` with frame_KKK.mtl and frame_KKK.png.
    #[arg(long)]
    texture: Option<String>,
    /// Resolution WxH of the PNG written next to each textured frame (procedural textures; a
    /// user PNG is re-encoded as is).
    #[arg(long, default_value = "2048x1024", value_parser = super::parse_size)]
    resolution: (u32, u32),
    #[command(flatten)]
    picture: PictureArgs,
    /// Output folder: frame_KKK.obj (scaled to the inputs' mean size), frame_KKK.npy (Kendall:
    /// pre-shapes; h2: the path's shapes at unit area), strip.png (one panel per frame, left to
    /// right, one scale, one view), stats.json.
    #[arg(short = 'o', long)]
    out: PathBuf,
    /// Stats JSON path (default: OUT/stats.json).
    #[arg(long)]
    json: Option<PathBuf>,
}

#[derive(Serialize)]
struct Strip {
    path: String,
    width: u32,
    height: u32,
    textured: bool,
    panels: Vec<PanelStats>,
    time_s: f64,
}

#[derive(Serialize)]
struct Json {
    a: String,
    b: String,
    metric: Metric,
    group: Group,
    /// Kendall: the Riemannian distance ρ (null for h2).
    rho: Option<f64>,
    /// The geodesic distance under the metric (ρ for Kendall, √E for H²).
    distance: f64,
    /// H²: the path energy, its history, stages and per-step energies (null for kendall).
    h2: Option<H2Geodesic>,
    frames: Vec<(f64, String)>,
    #[serde(skip_serializing_if = "Option::is_none")]
    k_level: Option<u32>,
    #[serde(skip_serializing_if = "Option::is_none")]
    texture: Option<String>,
    strip: Strip,
    /// Geodesic and frames only (no file I/O, no rendering).
    time_s: f64,
}

pub fn run(a: Args, progress: &super::CliProgress) -> Result<ExitCode> {
    if a.frames < 2 {
        anyhow::bail!("--frames must be at least 2");
    }
    // Before any work, so a bad texture name, an unwritable folder or a non-K input fails at
    // once.
    let texture = a.texture.as_deref().map(Texture::from_arg).transpose()?;
    sphereshape::io::prepare_output_dir(&a.out)?;
    let stats_path = super::dir_stats_path(&a.out, a.json.clone());
    super::check_out(&stats_path, "json")?;
    let set = load(&[a.a.clone(), a.b.clone()], &a.shape, progress)?;
    let k = match &texture {
        Some(_) => Some(require_k(&set, "--texture")?),
        None => None,
    };
    let t = std::time::Instant::now();
    let (frames, rho, h2) = match a.metric.metric {
        Metric::Kendall => {
            let g = geodesic(&set.clouds[0], &set.clouds[1], a.shape.group)?;
            (g.frames(a.frames), Some(g.rho), None)
        }
        Metric::H2 => {
            let faces = set.faces.as_deref().ok_or_else(|| {
                anyhow::anyhow!("--metric h2 needs the shapes' faces: give meshes, or --template MESH with .npy clouds")
            })?;
            let o = GeodesicOptions {
                frames: a.frames,
                group: a.shape.group,
                ..a.metric.geodesic_options()?
            };
            let g = h2_geodesic_with_progress(&set.clouds[0], &set.clouds[1], faces, &o, progress)?;
            (g.frames.clone(), None, Some(g))
        }
        Metric::Srnf => anyhow::bail!(
            "--metric srnf has no geodesic here (the SRNF map is not invertible): use --metric kendall or --metric h2"
        ),
    };
    let time_s = t.elapsed().as_secs_f64();
    // H² frames are at unit area: shown and written at the inputs' mean √area.
    let h2_scale = match (&h2, &set.faces) {
        (Some(_), Some(f)) => {
            let s: f64 = set
                .clouds
                .iter()
                .map(|c| sphereshape::elastic::geodesic::area(c, f).sqrt())
                .sum();
            Some(s / set.clouds.len() as f64)
        }
        _ => None,
    };
    let mesh_of = |f: &[[f64; 3]]| -> Option<Result<Mesh>> {
        match (h2_scale, &set.faces) {
            (Some(s), Some(faces)) => Some(
                Mesh::new(f.iter().map(|p| p.map(|x| x * s)).collect(), faces.clone())
                    .map_err(anyhow::Error::from),
            ),
            _ => set.mesh_of(f).map(|r| r.map_err(anyhow::Error::from)),
        }
    };
    // The UVs depend on K only: computed once and shared by every frame.
    let uv = match &k {
        Some((_, km)) => Some(textured_mesh(km, km.positions())?.0.into_parts()),
        None => None,
    };
    let image = match &texture {
        Some(t) => Some(t.to_image(a.resolution)?),
        None => None,
    };
    let mut listed = Vec::new();
    let mut panels = Vec::with_capacity(frames.len());
    for (i, f) in frames.iter().enumerate() {
        let tk = i as f64 / (a.frames - 1) as f64;
        let p = a.out.join(format!("frame_{i:03}.obj"));
        match (&uv, &texture, &image, &set.faces) {
            (Some((_, uvs, uv_faces)), Some(tex), Some(img), Some(_)) => {
                let mesh = mesh_of(f).context("faces")??;
                let tm = TexturedMesh::new(mesh, uvs.clone(), uv_faces.clone())?;
                write_textured(&p, &tm, img, false)
                    .with_context(|| format!("writing {}", p.display()))?;
                panels.push(Panel::textured(tm, tex.clone()));
            }
            _ if h2_scale.is_some() => {
                let mesh = mesh_of(f).context("faces")??;
                sphereshape::io::write_mesh(&p, &mesh)?;
                panels.push(Panel::new(mesh));
            }
            _ => {
                write_preshape_mesh(&p, f, &set)?;
                if let Some(mesh) = set.mesh_of(f) {
                    panels.push(Panel::new(mesh?));
                }
            }
        }
        write_npy_positions(&a.out.join(format!("frame_{i:03}.npy")), f)?;
        listed.push((tk, p.display().to_string()));
    }
    let strip_path = a.out.join("strip.png");
    let t = std::time::Instant::now();
    let r = write_picture(&strip_path, &panels, panels.len() as u32, &a.picture)?;
    let strip = Strip {
        path: strip_path.display().to_string(),
        width: r.image.width,
        height: r.image.height,
        textured: texture.is_some(),
        panels: r.panels,
        time_s: t.elapsed().as_secs_f64(),
    };
    let j = Json {
        a: a.a.display().to_string(),
        b: a.b.display().to_string(),
        metric: a.metric.metric,
        group: a.shape.group,
        rho,
        distance: rho.or(h2.as_ref().map(|g| g.distance)).unwrap_or(f64::NAN),
        h2,
        frames: listed,
        k_level: k.as_ref().map(|(l, _)| *l),
        texture: a.texture.clone(),
        strip,
        time_s,
    };
    super::write_json(&stats_path, &j)?;
    let length = match &j.h2 {
        Some(g) => format!(
            "H² geodesic of length {:.6} (energy {:.6e}, {} iterations, {})",
            g.distance,
            g.energy,
            g.stages.iter().map(|s| s.iterations).sum::<usize>(),
            if g.converged {
                "converged"
            } else {
                "not converged"
            }
        ),
        None => format!("geodesic of length ρ = {:.6}", j.distance),
    };
    println!(
        "{length} ({}), {} frames in {:.4} s{} -> {} (strip {}x{})",
        a.shape.group,
        a.frames,
        time_s,
        a.texture
            .as_deref()
            .map(|t| format!(", textured with {t} through K"))
            .unwrap_or_default(),
        a.out.display(),
        j.strip.width,
        j.strip.height
    );
    Ok(ExitCode::SUCCESS)
}
