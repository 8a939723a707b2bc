//! `sphereshape icosphere --level L -o OUT`.

use crate::io::write_mesh;
use crate::sphere::{icosphere, MAX_LEVEL};
use anyhow::Result;
use serde::Serialize;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `icosphere`.
#[derive(clap::Args)]
pub(crate) struct Args {
    /// Subdivision level L (0..=8): 10·4^L + 2 vertices, 20·4^L faces.
    #[arg(long, value_parser = clap::value_parser!(u32).range(0..=MAX_LEVEL as i64))]
    level: u32,
    /// Output mesh (.obj, .ply or .off; unit-norm vertices, faces oriented outward).
    #[arg(short = 'o', long)]
    out: PathBuf,
    /// Stats JSON path (default: OUT with the extension .json).
    #[arg(long)]
    json: Option<PathBuf>,
}

#[derive(Serialize)]
struct Stats {
    level: u32,
    vertices: usize,
    faces: usize,
    output: String,
    time_s: f64,
}

pub(crate) fn run(a: Args) -> Result<ExitCode> {
    let stats_path = super::check_outputs(&a.out, crate::io::WRITE_EXTENSIONS, a.json.clone())?;
    let t = std::time::Instant::now();
    let m = icosphere(a.level)?;
    let time_s = t.elapsed().as_secs_f64();
    write_mesh(&a.out, &m)?;
    let stats = Stats {
        level: a.level,
        vertices: m.num_vertices(),
        faces: m.num_faces(),
        output: a.out.display().to_string(),
        time_s,
    };
    super::write_json(&stats_path, &stats)?;
    println!(
        "icosphere level {}: {} vertices, {} faces -> {}",
        a.level,
        stats.vertices,
        stats.faces,
        a.out.display()
    );
    Ok(ExitCode::SUCCESS)
}
