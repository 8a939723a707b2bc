//! Command-line front end: argument parsing, error reporting and shared helpers. Each subcommand
//! lives in its own file and only translates between files and the library API.

mod ablate;
mod align;
mod chain;
mod check;
mod decimate;
mod demo;
mod distance;
mod geodesic;
mod icosphere;
mod mean;
mod param;
mod pca;
mod remesh;
mod render;
mod shape_pictures;
mod shapes;
mod texture;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;
use sphereshape::io::{atomic::write_atomic, read_mesh};
use sphereshape::mesh::Mesh;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Shape analysis of closed genus-zero surfaces: check, decimate, parametrize over the sphere,
/// remesh, align, compare.
#[derive(Parser)]
#[command(name = "sphereshape", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Diagnose a mesh: counts, Euler characteristic, genus, components, boundary and
    /// non-manifold elements, orientation, degenerate and duplicate faces, area, volume, bounding
    /// box. Exit code 0 only for a closed, connected, consistently oriented genus-0 2-manifold
    /// without degenerate faces; 1 when the mesh has problems (all listed); 2 when it cannot be read.
    Check(check::Args),
    /// Progressive decimation by quadric-ordered half-edge collapses down to N vertices
    /// (the tetrahedron by default), with the collapse record for exact replay.
    Decimate(decimate::Args),
    /// Parametrize a genus-0 surface over the unit sphere, minimizing a distortion energy
    /// (default: the symmetric log² energy with exponential-map flattening), bijectively.
    Param(param::Args),
    /// Remesh a parametrized surface over the icosphere K: φ(v) and the surface normal for every
    /// vertex v of K (ordered point cloud in correspondence), with distances to the input and
    /// triangle quality.
    Remesh(remesh::Args),
    /// Align B's parametrization to A's by a rotation of the sphere that matches their normal
    /// fields (coarse search over rotations, then geodesic gradient descent on SO(3)).
    Align(align::Args),
    /// Write the unit icosphere K of a given level (10·4^L + 2 vertices, fixed vertex order).
    Icosphere(icosphere::Args),
    /// Ablation: every energy × flattening × sliver-guard combination on every mesh, each result
    /// scored under every energy (CSV, JSON, markdown table, convergence curves as CSV and PNG,
    /// summary bar chart PNG).
    Ablate(ablate::Args),
    /// Kendall shape distances between shapes in correspondence (symmetric matrix, in parallel).
    Distance(distance::Args),
    /// Frames along the Kendall shape-space geodesic between two shapes (seed eq. 20).
    Geodesic(geodesic::Args),
    /// Fréchet (Karcher) mean shape (seed eq. 21), or the full Procrustes mean.
    Mean(mean::Args),
    /// Tangent PCA at the Fréchet mean: variance table and shapes along the principal modes.
    Pca(pca::Args),
    /// Run the existing stages on built-in generated shapes and report what they did.
    Demo(demo::Args),
    /// Texture a surface through its spherical parametrization: equirectangular UVs split at
    /// the seam and the poles, written as OBJ + MTL + PNG (procedural or user texture).
    Texture(texture::Args),
    /// Render meshes side by side into one PNG (CPU z-buffer, Lambert shading, optional
    /// wireframe and texture, supersampled).
    Render(render::Args),
}

/// Entry point: runs the subcommand, prints errors as one line, maps outcomes to exit codes.
pub fn run() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Check(a) => check::run(a),
        Command::Decimate(a) => decimate::run(a),
        Command::Icosphere(a) => icosphere::run(a),
        Command::Param(a) => param::run(a),
        Command::Remesh(a) => remesh::run(a),
        Command::Align(a) => align::run(a),
        Command::Demo(a) => demo::run(a),
        Command::Ablate(a) => ablate::run(a),
        Command::Distance(a) => distance::run(a),
        Command::Geodesic(a) => geodesic::run(a),
        Command::Mean(a) => mean::run(a),
        Command::Pca(a) => pca::run(a),
        Command::Texture(a) => texture::run(a),
        Command::Render(a) => render::run(a),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("sphereshape: error: {e:#}");
            ExitCode::from(2)
        }
    }
}

/// Reads a mesh file (OBJ, PLY, OFF, STL) into the validated mesh type.
pub(crate) fn load_mesh(path: &Path) -> Result<Mesh> {
    Ok(read_mesh(path)?.mesh)
}

/// Writes `value` as pretty JSON, atomically. Floats keep full precision (serde_json prints the
/// shortest representation that reads back to the same f64).
pub(crate) fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<()> {
    let text = serde_json::to_string_pretty(value)?;
    write_atomic(path, |w| {
        use std::io::Write;
        w.write_all(text.as_bytes())?;
        w.write_all(b"\n")
    })
    .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

/// `OUT` + `.json`: where stats go when no `--json` path is given, next to the output.
pub(crate) fn stats_path(out: &Path, explicit: Option<PathBuf>) -> PathBuf {
    explicit.unwrap_or_else(|| {
        let mut s = out.as_os_str().to_owned();
        s.push(".json");
        PathBuf::from(s)
    })
}

/// Parses `WxH` (e.g. `2048x1024`) into positive (width, height).
pub(crate) fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let bad = || format!("expected WxH with positive integers, e.g. 800x600, got `{s}`");
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(bad)?;
    let w: u32 = w.trim().parse().map_err(|_| bad())?;
    let h: u32 = h.trim().parse().map_err(|_| bad())?;
    if w == 0 || h == 0 {
        return Err(bad());
    }
    Ok((w, h))
}

/// A progress bar on stderr for `len` steps (hidden automatically when stderr is not a terminal).
pub(crate) fn progress_bar(len: u64, what: &str) -> ProgressBar {
    let pb = ProgressBar::new(len);
    if let Ok(style) =
        ProgressStyle::with_template("{msg:>12} [{bar:40}] {pos}/{len} ({elapsed}, eta {eta})")
    {
        pb.set_style(style.progress_chars("=> "));
    }
    pb.set_message(what.to_string());
    pb
}
