//! `sphereshape surface SEG [--label N | --threshold T] -o OUT [--close R] [--smooth N]
//! [--vertices N] [--space ras|lps] [--json STATS]`.

use crate::io::write_mesh;
use crate::volume::{surface_from_file, Space, SurfaceFiles, SurfaceOptions, SurfaceStats};
use anyhow::Result;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `surface` (the label is the global `--label N`).
#[derive(clap::Args)]
pub(crate) struct Args {
    /// Label map: NIfTI-1/2 (.nii, .nii.gz), NRRD (.nrrd, .nhdr) or MetaImage (.mha, .mhd).
    seg: PathBuf,
    /// Output mesh (.obj, .ply, .off, .gii, .vtk, .vtp), world millimetres.
    #[arg(short = 'o', long)]
    out: PathBuf,
    /// Keep the voxels whose value is at least T instead of a label (probability maps,
    /// templates).
    #[arg(long, value_name = "T")]
    threshold: Option<f64>,
    /// Morphological closing by a (2R+1)³ voxel box before the component selection: fills
    /// tunnels up to about 2R voxels wide (0 = off).
    #[arg(long = "close", value_name = "R", default_value_t = SurfaceOptions::default().closing)]
    closing: usize,
    /// Taubin λ|μ smoothing pairs (0 = the raw voxel level set).
    #[arg(long = "smooth", value_name = "N", default_value_t = SurfaceOptions::default().smoothing_iterations)]
    smoothing_iterations: usize,
    /// Decimate to at most this many vertices (0 = keep all).
    #[arg(long = "vertices", value_name = "N", default_value_t = SurfaceOptions::default().max_vertices)]
    max_vertices: usize,
    /// Output coordinates: ras (NIfTI, nibabel, FreeSurfer, Slicer) or lps (ITK, SimpleITK).
    #[arg(long, value_parser = super::named::<Space>(), default_value_t = Space::Ras)]
    space: Space,
    /// Stats JSON path (default: OUT with the extension .json).
    #[arg(long)]
    json: Option<PathBuf>,
}

pub(crate) fn run(a: Args) -> Result<ExitCode> {
    let stats_path = super::check_outputs(&a.out, crate::io::WRITE_EXTENSIONS, a.json.clone())?;
    let opts = SurfaceOptions {
        label: super::label(),
        threshold: a.threshold,
        closing: a.closing,
        smoothing_iterations: a.smoothing_iterations,
        max_vertices: a.max_vertices,
        space: a.space,
        ..SurfaceOptions::default()
    };
    let s = surface_from_file(&a.seg, &opts).map_err(|e| super::volume_error(&a.seg, e))?;
    write_mesh(&a.out, &s.mesh)?;
    let mut stats = SurfaceStats::new(s.report.clone());
    stats.files = SurfaceFiles {
        input: Some(a.seg.display().to_string()),
        output: Some(a.out.display().to_string()),
    };
    super::write_json(&stats_path, &stats)?;
    let r = &s.report;
    println!(
        "{}: {} ({} voxels, {} components, {} cavities filled) -> genus 0, {} vertices, volume {:.1} mm³ (voxels {:.1}), area {:.1} mm², {:.2} s -> {}",
        a.seg.display(),
        r.selection,
        r.voxels,
        r.components,
        r.cavities,
        r.vertices,
        r.volume,
        r.voxel_volume,
        r.area,
        r.time_s,
        a.out.display()
    );
    Ok(ExitCode::SUCCESS)
}
