//! `sphereshape align A A_SPHERE B B_SPHERE --level L -o ALIGNED_B_SPHERE [--json STATS]
//! [--axes-level S] [--angles R] [--top K] [--reflections yes|no] [--ground-truth]`.

use crate::align::Method;
use crate::align::{align_stats_with_progress, AlignOptions, Select};
use crate::io::write_mesh;
use crate::procrustes::Group;
use crate::remesh::{NormalSource, ParametrizedSurface};
use crate::report::PairFiles;
use crate::sphere::MAX_LEVEL;
use anyhow::{Context, Result};
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `align`.
#[derive(clap::Args)]
pub(crate) struct Args {
    /// Surface A (the reference).
    a: PathBuf,
    /// A's spherical parametrization (`sphereshape param A -o A_SPHERE`).
    a_sphere: PathBuf,
    /// Surface B (the one whose parametrization is rotated).
    b: PathBuf,
    /// B's spherical parametrization.
    b_sphere: PathBuf,
    /// Level L of the icosphere K whose vertices carry the normal fields (10·4^L + 2 points).
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u32).range(0..=MAX_LEVEL as i64))]
    level: u32,
    /// Output: B's aligned parametrization R̂ s_B (B's vertex order and faces, same format as
    /// `param` output).
    #[arg(short = 'o', long)]
    out: PathBuf,
    /// Stats JSON path (default: OUT with the extension .json).
    #[arg(long)]
    json: Option<PathBuf>,
    /// Icosphere level S of the coarse rotation axes (5·4^S + 1 axes up to sign).
    #[arg(long, default_value_t = AlignOptions::default().axes_level, value_parser = clap::value_parser!(u32).range(0..=6))]
    axes_level: u32,
    /// Number R of coarse angles in [0°, 360°).
    #[arg(long, default_value_t = AlignOptions::default().angles)]
    angles: usize,
    /// Number K of coarse candidates refined by descent.
    #[arg(long, default_value_t = AlignOptions::default().top)]
    top: usize,
    /// Allow reflections in the orthogonal Procrustes U of the normals (`yes`: O(3), the choice
    /// of Mio, Bowers et al.; `no`: SO(3)).
    #[arg(long, default_value = "yes", value_parser = ["yes", "no"])]
    reflections: String,
    /// Normal field: `vertex` (interpolated vertex normals, default) or `face`.
    #[arg(long, value_parser = super::named::<NormalSource>(), default_value_t = NormalSource::Vertex)]
    normal_source: NormalSource,
    /// Cube-map cells per face side of B's tabulated field in the coarse search.
    #[arg(long, default_value_t = AlignOptions::default().grid)]
    grid: usize,
    /// Number of K vertices scored in the coarse search (the first ones: for K in its fixed order,
    /// 642 = the level-3 icosphere).
    #[arg(long, default_value_t = AlignOptions::default().coarse_points)]
    coarse_points: usize,
    /// Descent direction: `gradient` (plain geodesic gradient descent, as Mio, Bowers et al.,
    /// default) or `gauss-newton` (preconditioned by the Gauss–Newton matrix of H).
    #[arg(long, value_parser = super::named::<Method>(), default_value_t = Method::Gradient)]
    descent: Method,
    /// Winner among the screened candidates, by H = Σ_v ‖N_A(v) − U N_B(R̂ᵀv)‖² (the normal
    /// mismatch over K) and ρ (the Kendall distance between A's and B's surface points on K):
    /// `balanced` (default: the lowest-ρ one when its relative gain in ρ exceeds its relative
    /// loss in H, else the lowest-H one), `objective` (lowest H, the rule of Mio, Bowers et al.)
    /// or `shape` (lowest ρ).
    #[arg(long, value_parser = super::named::<Select>(), default_value_t = Select::Balanced)]
    select: Select,
    /// Maximum descent steps per candidate.
    #[arg(long, default_value_t = AlignOptions::default().max_iterations)]
    max_iterations: usize,
    /// A and B share one connectivity (a pose family): also report the correspondence error of
    /// the identity, of R̂ and of the oracle rotation against the known vertex correspondence.
    #[arg(long)]
    ground_truth: bool,
}

pub(crate) fn run(a: Args, progress: &super::CliProgress) -> Result<ExitCode> {
    let stats_path = super::check_outputs(&a.out, crate::io::WRITE_EXTENSIONS, a.json.clone())?;
    let opts = AlignOptions {
        level: a.level,
        axes_level: a.axes_level,
        angles: a.angles,
        top: a.top,
        group: if a.reflections == "yes" {
            Group::O3
        } else {
            Group::SO3
        },
        normals: a.normal_source,
        grid: a.grid,
        coarse_points: a.coarse_points,
        method: a.descent,
        select: a.select,
        max_iterations: a.max_iterations,
        ..AlignOptions::default()
    };
    opts.validate()?;
    let pa = ParametrizedSurface::new(super::load_mesh(&a.a)?, &super::load_mesh(&a.a_sphere)?)
        .with_context(|| format!("{} with {}", a.a.display(), a.a_sphere.display()))?;
    let b_sphere = super::load_mesh(&a.b_sphere)?;
    let pb = ParametrizedSurface::new(super::load_mesh(&a.b)?, &b_sphere)
        .with_context(|| format!("{} with {}", a.b.display(), a.b_sphere.display()))?;
    let mut stats = align_stats_with_progress(&pa, &pb, &opts, a.ground_truth, progress)?;
    stats.files = PairFiles {
        a: Some(a.a.display().to_string()),
        b: Some(a.b.display().to_string()),
    };
    let result = &stats.report.result;
    write_mesh(
        &a.out,
        &b_sphere.with_positions(result.rotate(b_sphere.positions()))?,
    )?;
    println!(
        "align: R̂ = rotation by {:.4}°, H(R̂) = {:.6e} (identity {:.6e}, {:.3e} per point), U {}; {} coarse rotations, {} descent steps; {:.3} s (coarse {:.3} s, refine {:.3} s) -> {}",
        result.rotation_angle_deg,
        result.h,
        result.h_identity,
        result.h_per_point,
        if result.reflection { "a reflection" } else { "a rotation" },
        result.coarse_evaluations,
        result.iterations,
        result.time_s,
        result.coarse_time_s,
        result.refine_time_s,
        a.out.display()
    );
    if let Some(g) = &stats.report.ground_truth {
        println!(
            "ground truth: correspondence error / sqrt(area): identity {:.5}, aligned {:.5}, oracle {:.5} (aligned/oracle {:.3}; R̂ is {:.3}° from the oracle, where H = {:.6e})",
            g.identity_error, g.aligned_error, g.oracle_error, g.aligned_over_oracle, g.aligned_vs_oracle_deg, g.oracle_h
        );
    }
    for w in &stats.report.warnings {
        progress.println(&format!("sphereshape: warning: {w}"));
    }
    super::write_json(&stats_path, &stats)?;
    Ok(ExitCode::SUCCESS)
}
