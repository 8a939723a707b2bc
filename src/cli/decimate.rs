//! `sphereshape decimate MESH --vertices N -o OUT [--json STATS] [--record REC.json]`.

use crate::decimate::{decimate_with_progress, DecimateOptions, DecimateReport};
use crate::io::write_mesh;
use crate::io::write_npy_f64_matrix;
use anyhow::{Context, Result};
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `decimate`.
#[derive(clap::Args)]
pub(crate) struct Args {
    /// Input mesh: closed, connected, consistently oriented genus-0 surface.
    mesh: PathBuf,
    /// Number of vertices of the output level (4 = the tetrahedron). A closed genus-0 mesh with
    /// V vertices has 2V − 4 faces.
    #[arg(long, default_value_t = 4)]
    vertices: usize,
    /// Output mesh at that level (.obj, .ply or .off). Its vertices are a subset of the input's,
    /// with bitwise identical positions, in increasing input order.
    #[arg(short = 'o', long)]
    out: PathBuf,
    /// Stats JSON path (default: OUT with the extension .json). Includes `vertex_ids`: the input
    /// index of each output vertex.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Also decimate all the way to the tetrahedron and write the full collapse record as JSON
    /// (replayable by vertex splits back to the input). Then `time_s` covers the run to the
    /// tetrahedron.
    #[arg(long)]
    record: Option<PathBuf>,
    /// Also write the collapse sequence as a #collapses by 4 float64 `.npy` table of
    /// (removed, survivor, left, right) vertex indices (needs --record).
    #[arg(long, requires = "record")]
    record_npy: Option<PathBuf>,
    /// Refuse a collapse that leaves a moved face with shape quality 4√3A/Σℓ² below this (and
    /// below its quality before).
    #[arg(long, default_value_t = DecimateOptions::default().min_quality)]
    min_quality: f64,
    /// Weight each face's plane quadric by its area instead of 1 (Garland–Heckbert's
    /// area-weighted variant).
    #[arg(long)]
    area_weighted: bool,
}

pub(crate) fn run(a: Args, progress: &super::CliProgress) -> Result<ExitCode> {
    let stats_path = super::check_outputs(&a.out, crate::io::WRITE_EXTENSIONS, a.json.clone())?;
    if let Some(p) = &a.record {
        super::check_out(p, "json")?;
    }
    if let Some(p) = &a.record_npy {
        super::check_out(p, "npy")?;
    }
    let mesh = super::load_mesh(&a.mesh)?;
    if a.vertices > mesh.num_vertices() {
        anyhow::bail!(
            "--vertices {} is more than the input's {} vertices",
            a.vertices,
            mesh.num_vertices()
        );
    }
    let opts = DecimateOptions {
        target_vertices: if a.record.is_some() {
            4
        } else {
            a.vertices.max(4)
        },
        min_quality: a.min_quality,
        area_weighted: a.area_weighted,
    };
    let nv = mesh.num_vertices();
    let (pm, stats) = decimate_with_progress(&mesh, &opts, progress)
        .with_context(|| format!("decimating {}", a.mesh.display()))?;
    let level = pm.level(a.vertices)?;
    write_mesh(&a.out, &level.mesh)?;
    if let Some(rec) = &a.record {
        super::write_json(rec, &pm.record())?;
    }
    if let Some(path) = &a.record_npy {
        let table: Vec<f64> = pm
            .collapses
            .iter()
            .flat_map(|c| [c.removed, c.survivor, c.left, c.right].map(f64::from))
            .collect();
        write_npy_f64_matrix(path, pm.collapses.len(), 4, &table)?;
    }
    let mut out_stats = DecimateReport::new(&pm, &level, &opts, stats.clone());
    out_stats.input = Some(a.mesh.display().to_string());
    out_stats.output = Some(a.out.display().to_string());
    out_stats.record = a.record.as_ref().map(|p| p.display().to_string());
    super::write_json(&stats_path, &out_stats)?;
    println!(
        "{}: {} -> {} vertices ({} faces) in {:.3} s ({} collapses, {} fallback, {:.0} collapses/s) -> {}",
        a.mesh.display(),
        nv,
        level.mesh.num_vertices(),
        level.mesh.num_faces(),
        stats.time_s,
        stats.collapses,
        stats.fallback_collapses,
        out_stats.collapses_per_second,
        a.out.display()
    );
    Ok(ExitCode::SUCCESS)
}
