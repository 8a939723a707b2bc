//! `sphereshape geodesic A B --frames N -o DIR`: frames along the shape-space geodesic Λ(t).

use super::shapes::{group_name, load_shapes, write_preshape_mesh, ShapeArgs};
use anyhow::Result;
use serde::Serialize;
use sphereshape::io::write_npy_positions;
use sphereshape::kendall::geodesic;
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
    /// Output folder: frame_KKK.obj (scaled to the inputs' mean size), frame_KKK.npy (pre-shapes),
    /// geodesic.json.
    #[arg(short = 'o', long)]
    out: PathBuf,
}

#[derive(Serialize)]
struct Json {
    a: String,
    b: String,
    group: &'static str,
    rho: f64,
    frames: Vec<(f64, String)>,
    time_s: f64,
}

pub fn run(a: Args) -> Result<ExitCode> {
    if a.frames < 2 {
        anyhow::bail!("--frames must be at least 2");
    }
    let set = load_shapes(&[a.a.clone(), a.b.clone()], a.shape.template.as_deref())?;
    std::fs::create_dir_all(&a.out)?;
    let t = std::time::Instant::now();
    let g = geodesic(&set.clouds[0], &set.clouds[1], a.shape.group)?;
    let frames = g.frames(a.frames);
    let time_s = t.elapsed().as_secs_f64();
    let mut listed = Vec::new();
    for (k, f) in frames.iter().enumerate() {
        let tk = k as f64 / (a.frames - 1) as f64;
        let p = a.out.join(format!("frame_{k:03}.obj"));
        write_preshape_mesh(&p, f, set.mean_size, &set.faces)?;
        write_npy_positions(&a.out.join(format!("frame_{k:03}.npy")), f)?;
        listed.push((tk, p.display().to_string()));
    }
    let j = Json {
        a: a.a.display().to_string(),
        b: a.b.display().to_string(),
        group: group_name(a.shape.group),
        rho: g.rho,
        frames: listed,
        time_s,
    };
    super::write_json(&a.out.join("geodesic.json"), &j)?;
    println!(
        "geodesic of length ρ = {:.6} ({}), {} frames in {:.4} s -> {}",
        g.rho,
        group_name(a.shape.group),
        a.frames,
        time_s,
        a.out.display()
    );
    Ok(ExitCode::SUCCESS)
}
