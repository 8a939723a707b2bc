//! `sphereshape param MESH -o OUT [--energy E] [--flatten F] [--stats STATS.json] [--seed S]`.

use anyhow::{Context, Result};
use serde::Serialize;
use sphereshape::io::write_mesh;
use sphereshape::param::{
    parametrize, refine, Energy, FinalSolver, Flatten, LevelStats, MapMetrics, ParamOptions,
};
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `param`.
#[derive(clap::Args)]
pub struct Args {
    /// Input mesh: closed, connected, outward-oriented genus-0 surface.
    mesh: PathBuf,
    /// Output mesh: same vertex order and faces as MESH, vertices on the unit sphere (.obj with
    /// round-trip-exact numbers, or .ply with doubles).
    #[arg(short = 'o', long)]
    out: PathBuf,
    /// Energy: log2 (seed paper, default), stretch, stretch6, symmetric_dirichlet, conformal.
    #[arg(long, default_value = "log2", value_parser = parse_energy)]
    energy: Energy,
    /// Flattening of spherical triangles: exp (seed paper, default) or chord (Praun–Hoppe).
    #[arg(long, default_value = "exp", value_parser = parse_flatten)]
    flatten: Flatten,
    /// Sliver guard: soft penalty on Γ/γ above this threshold, or `none` for the pure energy.
    #[arg(long, default_value = "50")]
    max_anisotropy: String,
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
    /// Solver of the finest level: lbfgs (Newton warm-up sweeps, then global preconditioned
    /// L-BFGS) or newton (per-vertex Newton sweeps only).
    #[arg(long, default_value = ParamOptions::default().final_solver.name(), value_parser = parse_final_solver)]
    final_solver: FinalSolver,
    /// Newton sweeps at the finest level before the L-BFGS stage.
    #[arg(long, default_value_t = ParamOptions::default().lbfgs_warmup_sweeps)]
    lbfgs_warmup_sweeps: usize,
    /// Iteration cap of the L-BFGS stage.
    #[arg(long, default_value_t = ParamOptions::default().lbfgs_iterations)]
    lbfgs_iterations: usize,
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
    /// Seed of the base tetrahedron's rotation (0 = canonical).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Stats JSON path (default: OUT.json).
    #[arg(long)]
    stats: Option<PathBuf>,
    /// Start from this bijective sphere map of MESH (same vertex order and faces, e.g. another
    /// energy's output) instead of the coarse-to-fine schedule: only the finest-level solver
    /// runs (its sweeps, the optional L-BFGS stage and the final guard pass).
    #[arg(long)]
    init: Option<PathBuf>,
}

fn parse_energy(s: &str) -> Result<Energy, String> {
    Energy::from_name(s).ok_or_else(|| {
        format!("unknown energy `{s}` (log2, stretch, stretch6, symmetric_dirichlet, conformal)")
    })
}

fn parse_final_solver(s: &str) -> Result<FinalSolver, String> {
    FinalSolver::from_name(s).ok_or_else(|| format!("unknown final solver `{s}` (lbfgs, newton)"))
}

fn parse_flatten(s: &str) -> Result<Flatten, String> {
    Flatten::from_name(s).ok_or_else(|| format!("unknown flattening `{s}` (exp, chord)"))
}

/// The stats JSON; key names are a contract (see the README).
#[derive(Serialize)]
struct Stats<'a> {
    input: String,
    output: String,
    /// The `--init` map refined, if any (then `levels` has one entry and no decimation ran).
    init: Option<String>,
    vertices: usize,
    faces: usize,
    energy_name: &'static str,
    flatten: &'static str,
    energy: f64,
    #[serde(flatten)]
    metrics: &'a MapMetrics,
    max_anisotropy_threshold: Option<f64>,
    levels: &'a [LevelStats],
    decimation_time_s: f64,
    time_s: f64,
    options: &'a ParamOptions,
}

pub fn run(a: Args) -> Result<ExitCode> {
    let mesh = super::load_mesh(&a.mesh)?;
    let max_anisotropy = match a.max_anisotropy.as_str() {
        "none" => None,
        s => Some(
            s.parse::<f64>()
                .with_context(|| format!("--max-anisotropy {s}: expected a number or `none`"))?,
        ),
    };
    let opts = ParamOptions {
        energy: a.energy,
        flatten: a.flatten,
        stretch6_weight: a.stretch6_weight,
        max_anisotropy,
        guard_weight: a.guard_weight,
        growth: a.growth,
        level_sweeps: a.level_sweeps,
        final_sweeps: a.final_sweeps,
        final_solver: a.final_solver,
        lbfgs_warmup_sweeps: a.lbfgs_warmup_sweeps,
        lbfgs_iterations: a.lbfgs_iterations,
        tol: a.tol,
        local_passes: a.local_passes,
        polish_rounds: a.polish_rounds,
        over_relaxation: a.over_relaxation,
        seed: a.seed,
    };
    let result = match &a.init {
        None => {
            let pb = super::progress_bar(mesh.num_vertices() as u64, "vertex splits");
            let r = parametrize(&mesh, &opts, &mut |done, _| pb.set_position(done as u64));
            pb.finish_and_clear();
            r
        }
        Some(path) => {
            let init = super::load_mesh(path)?;
            if let Some(d) = mesh.connectivity_diff(&init) {
                anyhow::bail!(
                    "--init {}: not a map of {} ({d})",
                    path.display(),
                    a.mesh.display()
                );
            }
            let pb = super::progress_bar(1, "refining");
            let r = refine(&mesh, init.positions(), &opts, &mut |done, _| {
                pb.set_position(done as u64)
            });
            pb.finish_and_clear();
            r
        }
    }
    .with_context(|| format!("parametrizing {}", a.mesh.display()))?;
    let out_mesh = mesh.with_positions(result.sphere.clone())?;
    write_mesh(&a.out, &out_mesh)?;
    let m = &result.metrics;
    let stats = Stats {
        input: a.mesh.display().to_string(),
        output: a.out.display().to_string(),
        init: a.init.as_ref().map(|p| p.display().to_string()),
        vertices: mesh.num_vertices(),
        faces: mesh.num_faces(),
        energy_name: a.energy.name(),
        flatten: a.flatten.name(),
        energy: m.energies[a.energy.name()],
        metrics: m,
        max_anisotropy_threshold: max_anisotropy,
        levels: &result.levels,
        decimation_time_s: result.decimation_time_s,
        time_s: result.time_s,
        options: &opts,
    };
    super::write_json(&super::stats_path(&a.out, a.stats), &stats)?;
    println!(
        "{}: {} energy {:.4} ({} flattening), l2 efficiency {:.4}, max Γ/γ {:.1}, flips {}, cover degree {:.12}, {:.2} s -> {}",
        a.mesh.display(),
        a.energy.name(),
        stats.energy,
        a.flatten.name(),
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
