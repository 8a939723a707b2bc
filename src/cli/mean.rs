//! `sphereshape mean INPUTS... -o MEAN.obj [--npy MEAN.npy] [--json M.json] [--method karcher|procrustes]
//! [--metric kendall|h2] [--options MEAN.json]`.

use super::shapes::{load, write_preshape_mesh, PictureArgs, ShapeArgs};
use crate::io::write_npy_positions;
use crate::kendall::{aligned_preshape, mean_stats, MeanMethod, MeanOptions, MeanResult};
use crate::pipeline::ShapeSet;
use crate::render::{render, Image, Panel};
use anyhow::{bail, Context, Result};
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `mean`.
#[derive(clap::Args)]
pub(crate) struct Args {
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
    /// Stats JSON with keys `iterations`, `gradient_norm`, `distances`, `time_s`, ... (default:
    /// OUT with the extension .json).
    #[arg(long)]
    json: Option<PathBuf>,
    /// karcher (Fréchet mean, minimizes Σρ², Mio, Bowers et al., eq. 21) or procrustes (full
    /// Procrustes / GPA mean, minimizes Σ sin²ρ).
    #[arg(long, value_parser = super::named::<MeanMethod>(), default_value_t = MeanMethod::Karcher)]
    method: MeanMethod,
    /// Stop when the tangent-mean norm is at most this (radians, not scaled by dimension;
    /// default: the options' `tol`).
    #[arg(long)]
    tol: Option<f64>,
    /// Options as a JSON file, any subset of their fields: Kendall's mean options (the keys of
    /// `sphereshape.defaults()["mean"]`), or with `--metric h2` the H² mean's (the keys of
    /// `sphereshape.defaults()["h2_mean"]`: `geodesic`, `frechet`); the flags override it.
    #[arg(long, value_name = "JSON")]
    options: Option<PathBuf>,
    #[command(flatten)]
    shape: ShapeArgs,
    #[command(flatten)]
    metric: super::shapes::MetricArgs,
    /// H² (`--metric h2`): shapes on each geodesic of the inductive mean (default: the options'
    /// `geodesic.frames`, 9).
    #[arg(long)]
    frames: Option<usize>,
    /// Also write a PNG: the inputs (each optimally aligned onto the mean, in input order), then
    /// the mean in a warmer colour, one row, one scale, one view (`--view`, `--up`, `--size`).
    #[arg(long)]
    png: Option<PathBuf>,
    #[command(flatten)]
    picture: PictureArgs,
}

pub(crate) fn run(a: Args, progress: &super::CliProgress) -> Result<ExitCode> {
    let stats_path = super::check_outputs(&a.out, "obj, ply, off, npy", a.json.clone())?;
    if let Some(p) = &a.npy {
        super::check_out(p, "npy")?;
    }
    if let Some(p) = &a.png {
        super::check_out(p, "png")?;
    }
    let set = load(&a.inputs, &a.shape, progress)?;
    match a.metric.metric {
        crate::elastic::Metric::Kendall => {}
        crate::elastic::Metric::H2 => return h2_mean(&a, &set, &stats_path, progress),
        m => bail!("--metric {m}: the mean is computed under --metric kendall or --metric h2"),
    }
    if set.faces.is_none() && a.png.is_some() {
        bail!("--png: the inputs have no faces (all .npy); give --template MESH");
    }
    let mut opts: MeanOptions = super::shapes::options_file(a.options.as_deref(), "mean options")?;
    if let Some(t) = a.tol {
        opts.tol = t;
    }
    let mut j = mean_stats(&set.clouds, a.shape.group(), a.method, &opts)?;
    let (r, time_s) = (&j.report.result, j.report.time_s);
    if a.out
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("npy"))
    {
        write_npy_positions(&a.out, &r.mean)?;
    } else {
        write_preshape_mesh(&a.out, &r.mean, &set)?;
    }
    if let Some(p) = &a.npy {
        write_npy_positions(p, &r.mean)?;
    }
    if let Some(p) = &a.png {
        mean_picture(p, &set, r, &a.picture).with_context(|| format!("writing {}", p.display()))?;
    }
    let (iterations, gradient_norm, max_distance) = (r.iterations, r.gradient_norm, r.max_distance);
    j.files.inputs = Some(set.names.clone());
    j.files.png = a.png.as_ref().map(|p| p.display().to_string());
    j.peak_memory_bytes = crate::report::peak_memory_bytes();
    super::write_json(&stats_path, &j)?;
    println!(
        "{} mean of {} shapes: {} iterations, tangent-mean norm {:.3e}, max ρ to the mean {:.4}, {:.4} s -> {}",
        a.method,
        set.clouds.len(),
        iterations,
        gradient_norm,
        max_distance,
        time_s,
        a.out.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// `mean --metric h2`: the inductive H² mean, written at the inputs' mean √area.
fn h2_mean(
    a: &Args,
    set: &ShapeSet,
    stats_path: &std::path::Path,
    progress: &super::CliProgress,
) -> Result<ExitCode> {
    use crate::elastic::{geodesic::area, h2_mean_stats, MeanOptions};
    let faces = set.faces.as_deref().ok_or_else(|| {
        anyhow::anyhow!(
            "--metric h2 needs the shapes' faces: give meshes, or --template MESH with .npy clouds"
        )
    })?;
    let mut o: MeanOptions = super::shapes::options_file(a.options.as_deref(), "H² mean options")?;
    if let Some(f) = a.frames {
        o.geodesic.frames = f;
    }
    if let Some(g) = a.shape.group {
        o.geodesic.group = g;
    }
    o.geodesic = a.metric.geodesic_options(o.geodesic)?;
    let mut stats = h2_mean_stats(&set.clouds, faces, &o, progress)?;
    let scale = set
        .clouds
        .iter()
        .map(|c| area(c, faces).sqrt())
        .sum::<f64>()
        / set.clouds.len() as f64;
    let m = &stats.report.mean;
    let mesh = crate::mesh::Mesh::new(
        m.mean.iter().map(|p| p.map(|x| x * scale)).collect(),
        faces.to_vec(),
    )?;
    if a.out
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("npy"))
    {
        write_npy_positions(&a.out, &m.mean)?;
    } else {
        crate::io::write_mesh(&a.out, &mesh)?;
    }
    if let Some(p) = &a.npy {
        write_npy_positions(p, &m.mean)?;
    }
    if let Some(p) = &a.png {
        let panels: Vec<Panel> = vec![Panel::new(mesh.clone())];
        super::shapes::write_picture(p, &panels, 1, &a.picture)?;
    }
    stats.files.inputs = Some(set.names.clone());
    stats.files.png = a.png.as_ref().map(|p| p.display().to_string());
    stats.peak_memory_bytes = crate::report::peak_memory_bytes();
    super::write_json(stats_path, &stats)?;
    let (m, time_s) = (&stats.report.mean, stats.report.time_s);
    println!(
        "H² inductive mean of {} shapes: Fréchet function {}, {} iterations{}, {:.2} s -> {}",
        set.clouds.len(),
        m.frechet.map_or("-".into(), |f| format!("{f:.6e}")),
        m.iterations,
        if m.converged {
            ""
        } else {
            " (a geodesic did not converge)"
        },
        time_s,
        a.out.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// The inputs aligned onto the mean, then the mean, in one row at one scale. The mean is
/// rendered apart with its own colour and blitted into the last panel's rectangle, which
/// [`crate::render::grid_layout`] places exactly where a single render would.
fn mean_picture(
    path: &std::path::Path,
    set: &ShapeSet,
    r: &MeanResult,
    picture: &PictureArgs,
) -> Result<()> {
    let n = set.clouds.len() + 1;
    let mesh_of = |p: &[[f64; 3]]| -> Result<crate::mesh::Mesh> {
        Ok(set.mesh_of(p).context("shapes without faces")??)
    };
    let mut panels = Vec::with_capacity(n);
    for c in &set.clouds {
        let (q, _) = aligned_preshape(&r.mean, c, r.group)?;
        panels.push(Panel::new(mesh_of(&q)?));
    }
    let mean_panel = Panel::new(mesh_of(&r.mean)?);
    let opts = picture.options(n as u32, 1);
    let rects = crate::render::grid_layout(n, opts.columns, opts.width, opts.height);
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
    // The mean in the frame of the whole row, not its own.
    solo.frame = Some(whole.frame);
    let common = whole.panels[n - 1].radius;
    let cam = crate::render::Camera::in_frame(&opts.view, &whole.frame);
    let own = crate::view::normalization_in(&all[n - 1].mesh, &cam).1;
    solo.fill = opts.fill * own / common.max(f64::MIN_POSITIVE);
    let mean_img: Image = render(&all[n - 1..], &solo)?.image;
    let mut img = whole.image;
    img.blit(&mean_img, last[0], last[1]);
    img.write_png(path)?;
    super::view::print_view_notes(whole.orientation.as_ref());
    Ok(())
}
