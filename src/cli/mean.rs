//! `sphereshape mean INPUTS... -o MEAN.obj [--npy MEAN.npy] [--json M.json] [--method karcher|procrustes]`.

use super::shape_pictures::{shape_mesh, PictureArgs};
use super::shapes::{group_name, load_shapes, write_preshape_mesh, ShapeArgs};
use anyhow::{bail, Context, Result};
use serde::Serialize;
use sphereshape::io::write_npy_positions;
use sphereshape::kendall::{
    aligned_preshape, karcher_mean, procrustes_mean, MeanOptions, MeanResult,
};
use sphereshape::render::{render, Image, Panel};
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `mean`.
#[derive(clap::Args)]
pub struct Args {
    /// Shapes in correspondence: meshes sharing one connectivity, or `.npy` clouds (#points by 3).
    #[arg(required = true)]
    inputs: Vec<PathBuf>,
    /// Output mesh of the mean shape, scaled to the inputs' mean centroid size; an `.npy` path
    /// gets the mean pre-shape instead (so `.npy` inputs need no --template).
    #[arg(short = 'o', long)]
    out: PathBuf,
    /// Also write the mean pre-shape (centred, unit Frobenius norm) as #points by 3 `.npy`.
    #[arg(long)]
    npy: Option<PathBuf>,
    /// JSON with keys `iterations`, `gradient_norm`, `distances`, `time_s`, ... (default: OUT.json).
    #[arg(long)]
    json: Option<PathBuf>,
    /// karcher (Fréchet mean, minimizes Σρ², the seed's eq. 21) or procrustes (full Procrustes
    /// / GPA mean, minimizes Σ sin²ρ).
    #[arg(long, default_value = "karcher")]
    method: String,
    /// Stop when the tangent-mean norm is at most this (radians, not scaled by dimension).
    #[arg(long, default_value_t = MeanOptions::default().tol)]
    tol: f64,
    #[command(flatten)]
    shape: ShapeArgs,
    /// Also write a PNG: the inputs (each optimally aligned onto the mean, in input order), then
    /// the mean in a warmer colour, one row, one scale, one view (`--view`, `--up`, `--size`).
    #[arg(long)]
    png: Option<PathBuf>,
    #[command(flatten)]
    picture: PictureArgs,
}

#[derive(Serialize)]
struct Json<'a> {
    inputs: Vec<String>,
    group: &'static str,
    #[serde(flatten)]
    result: &'a MeanResult,
    #[serde(skip_serializing_if = "Option::is_none")]
    png: Option<String>,
    time_s: f64,
}

pub fn run(a: Args) -> Result<ExitCode> {
    let set = load_shapes(&a.inputs, a.shape.template.as_deref(), &a.shape.chain)?;
    let opts = MeanOptions {
        tol: a.tol,
        ..Default::default()
    };
    let t = std::time::Instant::now();
    let r = match a.method.as_str() {
        "karcher" => karcher_mean(&set.clouds, a.shape.group, &opts)?,
        "procrustes" => procrustes_mean(&set.clouds, a.shape.group, &opts)?,
        m => anyhow::bail!("unknown --method {m} (karcher, procrustes)"),
    };
    let time_s = t.elapsed().as_secs_f64();
    if a.out
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("npy"))
    {
        write_npy_positions(&a.out, &r.mean)?;
    } else {
        write_preshape_mesh(&a.out, &r.mean, set.mean_size, &set.faces)?;
    }
    if let Some(p) = &a.npy {
        write_npy_positions(p, &r.mean)?;
    }
    if let Some(p) = &a.png {
        let Some(faces) = &set.faces else {
            bail!("--png: the inputs have no faces (all .npy); give --template MESH");
        };
        mean_picture(p, &set.clouds, &r, faces, set.mean_size, &a.picture)
            .with_context(|| format!("writing {}", p.display()))?;
    }
    let j = Json {
        inputs: a.inputs.iter().map(|p| p.display().to_string()).collect(),
        group: group_name(a.shape.group),
        result: &r,
        png: a.png.as_ref().map(|p| p.display().to_string()),
        time_s,
    };
    super::write_json(&super::stats_path(&a.out, a.json), &j)?;
    println!(
        "{} mean of {} shapes: {} iterations, tangent-mean norm {:.3e}, max ρ to the mean {:.4}, {:.4} s -> {}",
        a.method,
        set.clouds.len(),
        r.iterations,
        r.gradient_norm,
        r.max_distance,
        time_s,
        a.out.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// The inputs aligned onto the mean, then the mean, in one row at one scale. The mean is
/// rendered apart with its own colour and blitted into the last panel's rectangle, which
/// [`sphereshape::render::grid_layout`] places exactly where a single render would.
fn mean_picture(
    path: &std::path::Path,
    clouds: &[Vec<[f64; 3]>],
    r: &MeanResult,
    faces: &[[u32; 3]],
    size: f64,
    picture: &PictureArgs,
) -> Result<()> {
    let n = clouds.len() + 1;
    let mut panels = Vec::with_capacity(n);
    for c in clouds {
        let (q, _) = aligned_preshape(&r.mean, c, r.group)?;
        panels.push(Panel::new(shape_mesh(&q, size, faces)?));
    }
    let mean_panel = Panel::new(shape_mesh(&r.mean, size, faces)?);
    let opts = picture.options(n as u32, 1);
    let rects = sphereshape::render::grid_layout(n, opts.columns, opts.width, opts.height);
    // The mean is drawn alone with its fill shrunk by its bounding radius over the common one,
    // which gives it the same pixels per unit as the inputs.
    let mut all = panels.clone();
    all.push(mean_panel);
    let whole = render(&all, &opts)?;
    let last = rects[n - 1];
    let mut solo = opts.clone();
    solo.width = last[2];
    solo.height = last[3];
    solo.columns = None;
    solo.same_scale = false;
    solo.base_color = [235, 170, 120];
    let common = whole.panels[n - 1].radius;
    let own = sphereshape::render::camera::normalization(&all[n - 1].mesh).1;
    solo.fill = opts.fill * own / common.max(f64::MIN_POSITIVE);
    let mean_img: Image = render(&all[n - 1..], &solo)?.image;
    let mut img = whole.image;
    img.blit(&mean_img, last[0], last[1]);
    img.write_png(path)?;
    Ok(())
}
