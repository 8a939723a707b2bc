//! Command-line front end: argument parsing, error reporting, progress, and the conventions
//! every subcommand shares (output checks before work, the stats JSON, exit codes). Each
//! subcommand lives in its own file and only translates between files and the library API.

mod ablate;
mod align;
mod check;
mod decimate;
mod demo;
mod distance;
mod geodesic;
mod icosphere;
mod mean;
mod param;
mod pca;
mod progress;
mod register;
mod remesh;
mod render;
mod shapes;
mod study;
mod surface;
mod texture;
mod view;

use crate::io::write_atomic;
use crate::io::{read_mesh, IoError};
use crate::mesh::{Mesh, MeshError};
use anyhow::{Context, Result};
use clap::{CommandFactory, Parser, Subcommand};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

pub(crate) use progress::CliProgress;

/// The clap parser of a named option value ([`crate::options::NamedEnum`]): the possible
/// values (listed by `--help` and in clap's error for a wrong one) are the names of
/// [`NamedEnum::ALL`](crate::options::NamedEnum::ALL), so the library's one table serves
/// the command line too without the library depending on clap.
pub(crate) fn named<E>() -> impl clap::builder::TypedValueParser<Value = E>
where
    E: crate::options::NamedEnum + Send + Sync,
{
    use clap::builder::TypedValueParser;
    clap::builder::PossibleValuesParser::new(E::ALL.iter().map(|e| e.name()))
        .try_map(|s| E::parse_name(&s))
}

/// Exit codes, the same for every subcommand.
pub(crate) const EXIT_CODES: &str = "\
Exit codes (every subcommand):
  0  success
  1  the input was read but is not a closed, connected, outward-oriented genus-0 2-manifold
     (e.g. a torus: \"genus 1\"), or a result failed its own check (a flipped triangle)
  2  unreadable input, bad usage or option, or an output that cannot be written
     (checked before any work starts)";

/// Shape analysis of closed genus-zero surfaces: check, decimate, parametrize over the sphere,
/// remesh over a common icosphere K, align, compare in Kendall's shape space.
///
/// Every subcommand writing an output also writes a JSON of statistics next to it (`--json
/// PATH`; default: the output's name with the extension `.json`, or `stats.json` inside an
/// output folder). Numbers in files have full precision.
#[derive(Parser)]
#[command(name = "sphereshape", version, about, long_about, after_help = EXIT_CODES)]
struct Cli {
    /// Worker threads for the parallel parts (default: RAYON_NUM_THREADS, else one per core).
    /// Results do not depend on it.
    #[arg(long, global = true, value_name = "N")]
    threads: Option<usize>,
    /// No progress bars or progress lines on stderr (results and warnings are still printed).
    #[arg(long, short = 'q', global = true)]
    quiet: bool,
    /// The label whose surface is used where an input is a label map (.nii, .nii.gz, .nrrd,
    /// .nhdr, .mha, .mhd), extracted with `surface`'s defaults (default: every non-zero voxel).
    #[arg(long, global = true, value_name = "N")]
    label: Option<f64>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Diagnose a mesh: counts, Euler characteristic, genus, components, boundary and
    /// non-manifold elements, orientation, degenerate and duplicate faces, area, volume,
    /// bounding box. Exit 0 only for a closed, connected, consistently oriented genus-0
    /// 2-manifold without degenerate faces; 1 when the mesh has problems (all listed).
    Check(check::Args),
    /// Progressive decimation by quadric-ordered half-edge collapses down to N vertices (the
    /// tetrahedron by default), with the collapse record for exact replay.
    Decimate(decimate::Args),
    /// Parametrize a closed genus-0 surface over the unit sphere, bijectively, minimizing a
    /// distortion energy (default: the symmetric log² energy with exponential-map flattening of
    /// Mio, Bowers et al., "Parametrization, alignment and shape of spherical surfaces"),
    /// coarse to fine as in Praun & Hoppe 2003.
    Param(param::Args),
    /// Remesh a parametrized surface over the icosphere K: φ(v) and the surface normal for
    /// every vertex v of K (an ordered point cloud in correspondence with every other surface
    /// remeshed over the same K), with distances to the input and triangle quality.
    Remesh(remesh::Args),
    /// Align B's parametrization to A's by a rotation R̂ of the sphere that matches their
    /// normal fields (coarse search over rotations, then geodesic descent on SO(3)).
    Align(align::Args),
    /// Register B's parametrization onto A's: rigid alignment, then a bijective warp of the
    /// sphere matching heat kernel signatures (dense correspondence).
    Register(register::Args),
    /// Write the unit icosphere K of a given level (10·4^L + 2 vertices, fixed vertex order).
    Icosphere(icosphere::Args),
    /// Ablation: every energy × flattening × sliver-guard combination on every mesh, each
    /// result scored under every energy (and by its remesh over K), with tables and charts.
    Ablate(ablate::Args),
    /// Kendall shape distances between shapes in correspondence (a symmetric matrix).
    Distance(distance::Args),
    /// Frames along the Kendall shape-space geodesic between two shapes (Mio, Bowers et al.,
    /// eq. 20).
    Geodesic(geodesic::Args),
    /// Fréchet (Karcher) mean shape (Mio, Bowers et al., eq. 21), or the full Procrustes mean.
    Mean(mean::Args),
    /// Tangent PCA at the Fréchet mean: variance table and shapes along the principal modes.
    Pca(pca::Args),
    /// The whole pipeline on built-in generated shapes, with a picture that shows each stage.
    Demo(demo::Args),
    /// A study of a collection of surfaces: every member checked, parametrized, aligned and
    /// remeshed over K (cached; failures listed), then distances, mean, principal modes, a map
    /// of who is close to whom, a geodesic, pictures and a report (report.html).
    Study(study::Args),
    /// Texture a surface through its spherical parametrization: equirectangular UVs split at
    /// the seam and the poles, written as OBJ + MTL + texture PNG.
    Texture(texture::Args),
    /// Render meshes side by side into one PNG (CPU z-buffer, Lambert shading, optional
    /// wireframe, texture and labels).
    Render(render::Args),
    /// The closed genus-0 surface of a label of a label map (NIfTI, NRRD, MetaImage) in world
    /// millimetres: largest component, cavities filled, marching tetrahedra, Taubin smoothing,
    /// decimation; a label with tunnels is refused with its genus and where the tunnels are.
    Surface(surface::Args),
}

/// Entry point: runs the subcommand, prints errors as one line, maps outcomes to exit codes
/// (`EXIT_CODES`).
pub fn run() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            // Help and version go to stdout with code 0; usage errors are code 2 (clap's).
            let _ = e.print();
            return ExitCode::from(if e.use_stderr() { 2 } else { 0 });
        }
    };
    if let Some(n) = cli.threads {
        if n == 0 {
            eprintln!("sphereshape: error: --threads must be at least 1");
            return ExitCode::from(2);
        }
        if let Err(e) = rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
        {
            eprintln!("sphereshape: error: --threads {n}: {e}");
            return ExitCode::from(2);
        }
    }
    let _ = LABEL.set(cli.label);
    let progress = CliProgress::new(cli.quiet);
    let result = match cli.command {
        Command::Check(a) => check::run(a),
        Command::Decimate(a) => decimate::run(a, &progress),
        Command::Icosphere(a) => icosphere::run(a),
        Command::Param(a) => param::run(a, &progress),
        Command::Remesh(a) => remesh::run(a, &progress),
        Command::Align(a) => align::run(a, &progress),
        Command::Register(a) => register::run(a, &progress),
        Command::Demo(a) => demo::run(a, &progress),
        Command::Study(a) => study::run(a, &progress),
        Command::Ablate(a) => ablate::run(a, &progress),
        Command::Distance(a) => distance::run(a, &progress),
        Command::Geodesic(a) => geodesic::run(a, &progress),
        Command::Mean(a) => mean::run(a, &progress),
        Command::Pca(a) => pca::run(a, &progress),
        Command::Texture(a) => texture::run(a),
        Command::Render(a) => render::run(a),
        Command::Surface(a) => surface::run(a),
    };
    progress.clear();
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("sphereshape: error: {}", error_message(&e));
            ExitCode::from(exit_code(&e))
        }
    }
}

/// The one line of an error: its message and its causes, `a: b: c`, each said once. A cause
/// whose text the line already contains is left out: the library's errors include their
/// cause in their own message (see [`IoError`]), a transparent wrapper displays its inner
/// error, and a context added here (`parametrizing X`) is followed by the cause it wraps.
pub(crate) fn error_message(e: &anyhow::Error) -> String {
    let mut out = String::new();
    for c in e.chain() {
        let text = c.to_string();
        if text.is_empty() || out.contains(&text) {
            continue;
        }
        if !out.is_empty() {
            out.push_str(": ");
        }
        out.push_str(&text);
    }
    out
}

/// `message` about `subject`: `subject: message`, or `message` alone when it already starts
/// with `subject` (an error about a file names its path).
pub(crate) fn about(subject: &str, message: &str) -> String {
    match message.strip_prefix(subject) {
        Some(rest) if rest.starts_with(':') => message.to_string(),
        _ => format!("{subject}: {message}"),
    }
}

/// An error about `path` without the path it starts with (printed once, before it): `P: reason` →
/// `reason`, `P:LINE: reason` → `line LINE: reason`.
pub(crate) fn reason<'a>(path: &str, error: &'a str) -> std::borrow::Cow<'a, str> {
    let Some(rest) = error.strip_prefix(path) else {
        return error.into();
    };
    if let Some(r) = rest.strip_prefix(": ") {
        return r.into();
    }
    if let Some((line, r)) = rest.strip_prefix(':').and_then(|r| r.split_once(':')) {
        if !line.is_empty() && line.bytes().all(|b| b.is_ascii_digit()) {
            return format!("line {line}:{r}").into();
        }
    }
    error.into()
}

/// Every subcommand's name, for tests and documentation (asked from clap, not listed by hand).
#[allow(dead_code)]
pub(crate) fn subcommand_names() -> Vec<String> {
    Cli::command()
        .get_subcommands()
        .map(|c| c.get_name().to_string())
        .collect()
}

/// 1 when the error says the input is not a closed, outward-oriented genus-0 manifold, else 2.
fn exit_code(e: &anyhow::Error) -> u8 {
    use crate::decimate::DecimateError;
    use crate::param::ParamError;
    use crate::pipeline::PipelineError;
    let invalid = e.chain().any(|c| {
        c.downcast_ref::<MeshError>()
            .is_some_and(MeshError::is_invalid_surface)
            || c.downcast_ref::<DecimateError>()
                .is_some_and(DecimateError::is_invalid_surface)
            || c.downcast_ref::<ParamError>()
                .is_some_and(ParamError::is_invalid_surface)
            || c.downcast_ref::<PipelineError>()
                .is_some_and(PipelineError::is_invalid_surface)
            || c.downcast_ref::<crate::register::RegisterError>()
                .is_some_and(crate::register::RegisterError::is_failed_check)
            || c.downcast_ref::<crate::volume::VolumeError>()
                .is_some_and(crate::volume::VolumeError::is_invalid_surface)
    });
    if invalid {
        1
    } else {
        2
    }
}

/// A label-map error as one line naming `path` once (a read error names it already).
pub(crate) fn volume_error(path: &Path, e: crate::volume::VolumeError) -> anyhow::Error {
    if matches!(e, crate::volume::VolumeError::Io(_)) {
        e.into()
    } else {
        anyhow::Error::new(e).context(path.display().to_string())
    }
}

/// The global `--label N` (set once by [`run`]).
static LABEL: std::sync::OnceLock<Option<f64>> = std::sync::OnceLock::new();

/// The global `--label N`, if given.
pub(crate) fn label() -> Option<f64> {
    LABEL.get().copied().flatten()
}

/// Reads a mesh file (OBJ, PLY, OFF, STL, GIfTI, VTK, VTP) into the validated mesh type, or the
/// surface of `--label` of a label map with `surface`'s defaults.
pub(crate) fn load_mesh(path: &Path) -> Result<Mesh> {
    if crate::volume::is_label_map_path(path) {
        let opts = crate::volume::SurfaceOptions {
            label: label(),
            ..Default::default()
        };
        return Ok(crate::volume::surface_from_file(path, &opts)
            .map_err(|e| volume_error(path, e))?
            .mesh);
    }
    Ok(read_mesh(path)?.mesh)
}

/// Checks an output file before any work (known extension, writable folder).
pub(crate) fn check_out(path: &Path, supported: &'static str) -> Result<(), IoError> {
    crate::io::check_output(path, supported)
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

/// Where the stats JSON of an output `out` goes: the explicit `--json` path, else `out` with its
/// extension replaced by `.json` (`bunny_sphere.obj` → `bunny_sphere.json`).
pub(crate) fn stats_path(out: &Path, explicit: Option<PathBuf>) -> PathBuf {
    explicit.unwrap_or_else(|| out.with_extension("json"))
}

/// Where the stats JSON of an output folder goes: the explicit `--json` path, else
/// `DIR/stats.json`.
pub(crate) fn dir_stats_path(dir: &Path, explicit: Option<PathBuf>) -> PathBuf {
    explicit.unwrap_or_else(|| dir.join("stats.json"))
}

/// Checks `out` and the stats path derived from it before any work; returns the stats path.
pub(crate) fn check_outputs(
    out: &Path,
    supported: &'static str,
    json: Option<PathBuf>,
) -> Result<PathBuf> {
    check_out(out, supported)?;
    let stats = stats_path(out, json);
    if stats == out {
        anyhow::bail!(
            "{}: the output and its stats JSON would be the same file; give --json PATH",
            out.display()
        );
    }
    check_out(&stats, "json")?;
    Ok(stats)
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

#[cfg(test)]
mod advice_test;
#[cfg(test)]
mod tests {
    use super::named;
    use crate::param::Energy;
    use clap::builder::TypedValueParser;
    use std::ffi::OsStr;

    #[test]
    fn named_values_parse_by_their_names_and_list_them_in_order() {
        let cmd = clap::Command::new("t");
        let p = named::<Energy>();
        for &e in Energy::ALL {
            assert_eq!(p.parse_ref(&cmd, None, OsStr::new(e.name())).unwrap(), e);
        }
        assert!(p.parse_ref(&cmd, None, OsStr::new("log3")).is_err());
        let listed: Vec<String> = p
            .possible_values()
            .expect("a closed list")
            .map(|v| v.get_name().to_string())
            .collect();
        let names: Vec<&str> = Energy::ALL.iter().map(|e| e.name()).collect();
        assert_eq!(listed, names);
    }
}
