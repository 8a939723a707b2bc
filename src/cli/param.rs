//! `sphereshape param MESH -o OUT [--energy E] [--flatten F] [--init MAP] [--json STATS]`.

use crate::io::write_mesh;
use crate::param::{
    parametrize, refine_with_progress, Energy, FinalSolver, Flatten, ParamFiles, ParamOptions,
    ParamStats, RemeshTerms,
};
use anyhow::{Context, Result};
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `param`.
#[derive(clap::Args)]
pub(crate) struct Args {
    /// Input mesh: closed, connected, outward-oriented genus-0 surface.
    mesh: PathBuf,
    /// Output mesh: same vertex order and faces as MESH, vertices on the unit sphere (.obj with
    /// round-trip-exact numbers, .ply with doubles, or .off).
    #[arg(short = 'o', long)]
    out: PathBuf,
    /// Energy minimized, per triangle of the singular values σ1 ≥ σ2 of its Jacobian: log2 =
    /// ln²σ1 + ln²σ2 (the symmetric energy of Mio, Bowers et al.), stretch = 1/σ1² + 1/σ2²
    /// (Praun & Hoppe), stretch6 (stretch + compression penalty), symmetric_dirichlet,
    /// conformal.
    #[arg(long, value_parser = super::named::<Energy>(), default_value_t = Energy::Log2)]
    energy: Energy,
    /// Flattening of spherical triangles: exp (exponential map at the vertex of the two
    /// longest arcs, Mio, Bowers et al.) or chord (the planar triangle through the three sphere
    /// points, Praun & Hoppe).
    #[arg(long, value_parser = super::named::<Flatten>(), default_value_t = Flatten::Exp)]
    flatten: Flatten,
    /// Sliver guard: a soft penalty on triangles whose anisotropy Γ/γ = σ1/σ2 exceeds this, or
    /// `none` for the pure energy.
    #[arg(long, default_value = "50", value_parser = parse_guard)]
    max_anisotropy: Guard,
    /// Weight of the stretch6 compression term.
    #[arg(long, default_value_t = ParamOptions::default().stretch6_weight)]
    stretch6_weight: f64,
    /// Guard weight λ.
    #[arg(long, default_value_t = ParamOptions::default().guard_weight)]
    guard_weight: f64,
    /// Relax all vertices each time the vertex count grows by this factor.
    #[arg(long, default_value_t = ParamOptions::default().growth)]
    growth: f64,
    /// Maximum full sweeps at an intermediate level.
    #[arg(long, default_value_t = ParamOptions::default().level_sweeps)]
    level_sweeps: usize,
    /// Maximum full sweeps at the finest level.
    #[arg(long, default_value_t = ParamOptions::default().final_sweeps)]
    final_sweeps: usize,
    /// Solver of the finest level: newton (per-vertex Newton sweeps) or lbfgs (Newton warm-up
    /// sweeps, then global preconditioned L-BFGS).
    #[arg(long, value_parser = super::named::<FinalSolver>(), default_value_t = ParamOptions::default().final_solver)]
    final_solver: FinalSolver,
    /// Newton sweeps at the finest level before the L-BFGS stage.
    #[arg(long, default_value_t = ParamOptions::default().lbfgs_warmup_sweeps)]
    lbfgs_warmup_sweeps: usize,
    /// Iteration cap of the L-BFGS stage.
    #[arg(long, default_value_t = ParamOptions::default().lbfgs_iterations)]
    lbfgs_iterations: usize,
    /// Rounds of the projected Newton stage of the finest level (--final-solver projected_newton)
    #[arg(long, default_value_t = ParamOptions::default().newton_rounds)]
    newton_rounds: usize,
    /// A level stops when a sweep lowers the objective by less than this fraction.
    #[arg(long, default_value_t = ParamOptions::default().tol)]
    tol: f64,
    /// Newton passes over a restored vertex and its neighbours after each split.
    #[arg(long, default_value_t = ParamOptions::default().local_passes)]
    local_passes: usize,
    /// Rounds of the final guard pass on the triangles still above the threshold (0 = off).
    #[arg(long, default_value_t = ParamOptions::default().polish_rounds)]
    polish_rounds: usize,
    /// Over-relaxation ω of the Newton step (0 < ω < 2).
    #[arg(long, default_value_t = ParamOptions::default().over_relaxation)]
    over_relaxation: f64,
    /// Remesh-aware terms added to the energy: `none` (the pure energy, whose maps of different
    /// poses correspond: what `register`, `chain` and `study` need), `on` (a curvature-weighted
    /// stretch and the sphere-area share of triangles with Γ/γ above a knee; fewer slivers and a
    /// smaller Hausdorff distance when one surface is remeshed over the icosphere, see
    /// docs/parametrization-quality.md), or overrides of `on` such as
    /// `feature=0.03:sliver=0.4:knee=8:epsilon=0.005`.
    #[arg(long, default_value = "none", value_parser = parse_remesh_terms)]
    remesh_terms: RemeshArg,
    /// Random seed of the base tetrahedron's rotation on the sphere (0 = canonical position).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Stats JSON path (default: OUT with the extension .json).
    #[arg(long)]
    json: Option<PathBuf>,
    /// Start from this bijective sphere map of MESH (same vertex order and faces, e.g. another
    /// energy's output) instead of the coarse-to-fine schedule: only the finest-level solver
    /// runs (its sweeps, the optional L-BFGS stage and the final guard pass).
    #[arg(long)]
    init: Option<PathBuf>,
    /// Also write the map's per-vertex distortion (`log2_energy` ln²σ1 + ln²σ2,
    /// `angle_distortion` (σ1/σ2 + σ2/σ1)/2, `log_area_ratio` ln σ1σ2: each the area-weighted
    /// mean of the vertex's faces) to this file: .func.gii or .shape.gii (GIfTI data arrays, for
    /// freeview and Workbench beside a .surf.gii), or .vtk, .vtp, .ply (MESH with the values as
    /// point data, for ParaView and 3D Slicer).
    #[arg(long)]
    values: Option<PathBuf>,
}

/// `--max-anisotropy`: a threshold or none.
#[derive(Clone, Copy)]
pub(super) struct Guard(pub(super) Option<f64>);

pub(super) fn parse_guard(s: &str) -> Result<Guard, String> {
    if s == "none" {
        return Ok(Guard(None));
    }
    s.parse::<f64>()
        .map(|t| Guard(Some(t)))
        .map_err(|_| format!("expected a number > 1 or `none`, got `{s}`"))
}

/// `--remesh-terms`: a specification of [`RemeshTerms::parse_spec`].
#[derive(Clone, Copy)]
pub(super) struct RemeshArg(pub(super) Option<RemeshTerms>);

pub(super) fn parse_remesh_terms(s: &str) -> Result<RemeshArg, String> {
    RemeshTerms::parse_spec(s)
        .map(RemeshArg)
        .map_err(|e| e.to_string())
}

pub(crate) fn run(a: Args, progress: &super::CliProgress) -> Result<ExitCode> {
    let stats_path = super::check_outputs(&a.out, crate::io::WRITE_EXTENSIONS, a.json.clone())?;
    if let Some(v) = &a.values {
        super::check_out(v, crate::io::VERTEX_VALUE_EXTENSIONS)
            .map_err(|e| anyhow::anyhow!("--values: {e}"))?;
        if v == &a.out || v == &stats_path {
            anyhow::bail!(
                "--values {}: the same file as another output; give another name",
                v.display()
            );
        }
    }
    let opts = ParamOptions {
        energy: a.energy,
        flatten: a.flatten,
        stretch6_weight: a.stretch6_weight,
        max_anisotropy: a.max_anisotropy.0,
        guard_weight: a.guard_weight,
        growth: a.growth,
        level_sweeps: a.level_sweeps,
        final_sweeps: a.final_sweeps,
        final_solver: a.final_solver,
        lbfgs_warmup_sweeps: a.lbfgs_warmup_sweeps,
        lbfgs_iterations: a.lbfgs_iterations,
        newton_rounds: a.newton_rounds,
        tol: a.tol,
        local_passes: a.local_passes,
        polish_rounds: a.polish_rounds,
        over_relaxation: a.over_relaxation,
        seed: a.seed,
        remesh: a.remesh_terms.0,
    };
    opts.validate()?;
    let mesh = super::load_mesh(&a.mesh)?;
    let result = match &a.init {
        None => parametrize(&mesh, &opts, progress),
        Some(path) => {
            let init = super::load_mesh(path)?;
            if let Some(d) = mesh.connectivity_diff(&init) {
                anyhow::bail!(
                    "--init {}: not a map of {} ({d})",
                    path.display(),
                    a.mesh.display()
                );
            }
            refine_with_progress(&mesh, init.positions(), &opts, progress)
        }
    }
    .with_context(|| format!("parametrizing {}", a.mesh.display()))?;
    let out_mesh = mesh.with_positions(result.sphere.clone())?;
    let values = match &a.values {
        Some(_) => Some(crate::param::vertex_distortion(&mesh, &result.sphere)?),
        None => None,
    };
    write_mesh(&a.out, &out_mesh)?;
    if let (Some(path), Some(v)) = (&a.values, &values) {
        crate::io::write_vertex_values(path, &mesh, &v.by_name())?;
    }
    let mut stats = ParamStats::new(result.report(mesh.num_faces(), &opts));
    stats.files = ParamFiles {
        input: Some(a.mesh.display().to_string()),
        output: Some(a.out.display().to_string()),
        init: a.init.as_ref().map(|p| p.display().to_string()),
        values: a.values.as_ref().map(|p| p.display().to_string()),
    };
    super::write_json(&stats_path, &stats)?;
    let m = &result.metrics;
    println!(
        "{}: {} energy {:.4} ({} flattening), l2 efficiency {:.4}, max Γ/γ {:.1}, flips {}, cover degree {:.12}, {:.2} s -> {}",
        a.mesh.display(),
        a.energy,
        stats.report.energy,
        a.flatten,
        m.l2_efficiency,
        m.max_anisotropy,
        m.flips,
        m.cover_degree,
        result.time_s,
        a.out.display()
    );
    Ok(if m.flips == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}
