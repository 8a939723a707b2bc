//! `sphereshape mean INPUTS... -o MEAN.obj [--npy MEAN.npy] [--json M.json] [--method karcher|procrustes]`.

use super::shapes::{group_name, load_shapes, write_preshape_mesh, ShapeArgs};
use anyhow::Result;
use serde::Serialize;
use sphereshape::io::write_npy_positions;
use sphereshape::kendall::{karcher_mean, procrustes_mean, MeanOptions, MeanResult};
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `mean`.
#[derive(clap::Args)]
pub struct Args {
    /// Shapes in correspondence: meshes sharing one connectivity, or `.npy` clouds (#points by 3).
    #[arg(required = true)]
    inputs: Vec<PathBuf>,
    /// Output mesh of the mean shape, scaled to the inputs' mean centroid size.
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
}

#[derive(Serialize)]
struct Json<'a> {
    inputs: Vec<String>,
    group: &'static str,
    #[serde(flatten)]
    result: &'a MeanResult,
    time_s: f64,
}

pub fn run(a: Args) -> Result<ExitCode> {
    let set = load_shapes(&a.inputs, a.shape.template.as_deref())?;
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
    write_preshape_mesh(&a.out, &r.mean, set.mean_size, &set.faces)?;
    if let Some(p) = &a.npy {
        write_npy_positions(p, &r.mean)?;
    }
    let j = Json {
        inputs: a.inputs.iter().map(|p| p.display().to_string()).collect(),
        group: group_name(a.shape.group),
        result: &r,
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
