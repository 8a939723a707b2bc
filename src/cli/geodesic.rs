//! `sphereshape geodesic A B --frames N -o DIR [--metric kendall|h2] [--coefficients C]
//! [--options GEODESIC.json] [--texture T] [--view AZ,EL] [--size WxH]`: frames along the
//! geodesic, Kendall's Λ(t) or the H² path of least energy, as meshes, arrays and one PNG strip.

use super::shapes::{load, require_k, write_picture, write_preshape_mesh, PictureArgs, ShapeArgs};
use crate::elastic::{
    h2_geodesic_stats, GeodesicOptions, GeodesicReport, GeodesicStats, KendallLength, Metric, Strip,
};
use crate::io::write_npy_positions;
use crate::kendall::geodesic;
use crate::mesh::Mesh;
use crate::render::Panel;
use crate::texture::{textured_mesh, write_textured, Texture, TexturedMesh};
use anyhow::{Context, Result};
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `geodesic`.
#[derive(clap::Args)]
pub(crate) struct Args {
    /// First shape (mesh or `.npy` cloud): Λ(0).
    a: PathBuf,
    /// Second shape, in correspondence with the first: Λ(1) is its optimally aligned pre-shape.
    b: PathBuf,
    /// Number of frames, t = k/(N − 1) (default: the options' `frames`, 9).
    #[arg(long)]
    frames: Option<usize>,
    /// H² options as a JSON file (the library's GeodesicOptions, the keys of
    /// `sphereshape.defaults()["h2_geodesic"]`, any subset); the flags override it.
    #[arg(long, value_name = "JSON")]
    options: Option<PathBuf>,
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

/// The H² options: the library's defaults, then the JSON file, then the flags.
fn options(a: &Args) -> Result<GeodesicOptions> {
    let mut base: GeodesicOptions =
        super::shapes::options_file(a.options.as_deref(), "geodesic options")?;
    if let Some(f) = a.frames {
        base.frames = f;
    }
    if let Some(g) = a.shape.group {
        base.group = g;
    }
    a.metric.geodesic_options(base)
}

/// The frames and the record of the geodesic under `metric` (Kendall's or H²'s; SRNF has none).
fn geodesic_of(
    set: &crate::pipeline::ShapeSet,
    opts: &GeodesicOptions,
    metric: Metric,
    progress: &super::CliProgress,
) -> Result<(Vec<Vec<[f64; 3]>>, GeodesicStats)> {
    let n_frames = opts.frames;
    Ok(match metric {
        Metric::Kendall => {
            let t = std::time::Instant::now();
            let g = geodesic(&set.clouds[0], &set.clouds[1], opts.group)?;
            let frames = g.frames(n_frames);
            let report = GeodesicReport {
                metric: Metric::Kendall,
                kendall: Some(KendallLength {
                    group: opts.group,
                    rho: g.rho,
                    distance: g.rho,
                }),
                h2: None,
                time_s: t.elapsed().as_secs_f64(),
            };
            (frames, GeodesicStats::new(report))
        }
        Metric::H2 => {
            let faces = set.faces.as_deref().ok_or_else(|| {
                anyhow::anyhow!("--metric h2 needs the shapes' faces: give meshes, or --template MESH with .npy clouds")
            })?;
            let mut st = h2_geodesic_stats(&set.clouds[0], &set.clouds[1], faces, opts, progress)?;
            let frames = st.report.take_frames();
            (frames, st)
        }
        Metric::Srnf => anyhow::bail!(
            "--metric srnf has no geodesic here (the SRNF map is not invertible): use --metric kendall or --metric h2"
        ),
    })
}

/// H² frames are at unit area: the scale that shows and writes them at the inputs' mean
/// √area (none for Kendall's).
fn h2_scale(stats: &GeodesicStats, set: &crate::pipeline::ShapeSet) -> Option<f64> {
    match (&stats.report.h2, &set.faces) {
        (Some(_), Some(f)) => {
            let s: f64 = set
                .clouds
                .iter()
                .map(|c| crate::elastic::geodesic::area(c, f).sqrt())
                .sum();
            Some(s / set.clouds.len() as f64)
        }
        _ => None,
    }
}

/// The line printed after a geodesic: its length, the group, the frames, the time, the
/// texture, the folder and the strip's size.
fn summary_line(
    stats: &GeodesicStats,
    opts: &GeodesicOptions,
    n_frames: usize,
    a: &Args,
) -> String {
    let (width, height) = stats
        .files
        .strip
        .as_ref()
        .map_or((0, 0), |s| (s.width, s.height));
    let report = &stats.report;
    let length = match &report.h2 {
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
        None => format!(
            "geodesic of length ρ = {:.6}",
            report.kendall.map_or(f64::NAN, |k| k.distance)
        ),
    };
    format!(
        "{length} ({}), {} frames in {:.4} s{} -> {} (strip {}x{})",
        opts.group,
        n_frames,
        report.time_s,
        a.texture
            .as_deref()
            .map(|t| format!(", textured with {t} through K"))
            .unwrap_or_default(),
        a.out.display(),
        width,
        height
    )
}

pub(crate) fn run(a: Args, progress: &super::CliProgress) -> Result<ExitCode> {
    let opts = options(&a)?;
    let n_frames = opts.frames;
    // Before any work, so a bad texture name, an unwritable folder or a non-K input fails at
    // once.
    let texture = a.texture.as_deref().map(Texture::from_arg).transpose()?;
    crate::io::prepare_output_dir(&a.out)?;
    let stats_path = super::dir_stats_path(&a.out, a.json.clone());
    super::check_out(&stats_path, "json")?;
    let set = load(&[a.a.clone(), a.b.clone()], &a.shape, progress)?;
    let k = match &texture {
        Some(_) => Some(require_k(&set, "--texture")?),
        None => None,
    };
    let (frames, mut stats) = geodesic_of(&set, &opts, a.metric.metric, progress)?;
    let h2_scale = h2_scale(&stats, &set);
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
        let tk = i as f64 / (n_frames - 1) as f64;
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
                crate::io::write_mesh(&p, &mesh)?;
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
    stats.files.strip = Some(Strip {
        path: strip_path.display().to_string(),
        width: r.image.width,
        height: r.image.height,
        textured: texture.is_some(),
        panels: r.panels,
        time_s: t.elapsed().as_secs_f64(),
    });
    stats.files.a = Some(a.a.display().to_string());
    stats.files.b = Some(a.b.display().to_string());
    stats.files.frames = Some(listed);
    stats.files.k_level = k.as_ref().map(|(l, _)| *l);
    stats.files.texture = a.texture.clone();
    // The peak memory after the frames and the picture, not only the geodesic's.
    stats.peak_memory_bytes = crate::report::peak_memory_bytes();
    super::write_json(&stats_path, &stats)?;
    println!("{}", summary_line(&stats, &opts, n_frames, &a));
    Ok(ExitCode::SUCCESS)
}
