//! `sphereshape align A A_SPHERE B B_SPHERE --level L -o ALIGNED_B_SPHERE [--json OUT.json]
//! [--axes-level S] [--angles R] [--top K] [--reflections yes|no] [--ground-truth]`.

use anyhow::{bail, Context, Result};
use serde::Serialize;
use sphereshape::align::refine::Method;
use sphereshape::align::{align_with_shape, truth, AlignOptions, AlignResult, Select};
use sphereshape::io::write_mesh;
use sphereshape::kendall::align::Group;
use sphereshape::remesh::{remesh_with, NormalSource, ParametrizedSurface};
use sphereshape::sphere::icosphere::{icosphere, MAX_LEVEL};
use sphereshape::sphere::rotation::{mat_vec, rotation_distance, Mat3};
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `align`.
#[derive(clap::Args)]
pub struct Args {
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
    /// Stats JSON path (default: OUT.json).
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
    /// Allow reflections in the orthogonal Procrustes U of the normals (`yes`: O(3), the seed's
    /// choice; `no`: SO(3)).
    #[arg(long, default_value = "yes", value_parser = ["yes", "no"])]
    reflections: String,
    /// Normal field: `vertex` (interpolated vertex normals, default) or `face`.
    #[arg(long, default_value = "vertex", value_parser = parse_source)]
    normal_source: NormalSource,
    /// Cube-map cells per face side of B's tabulated field in the coarse search.
    #[arg(long, default_value_t = AlignOptions::default().grid)]
    grid: usize,
    /// Number of K vertices scored in the coarse search (the first ones: for K in its fixed order,
    /// 642 = the level-3 icosphere).
    #[arg(long, default_value_t = AlignOptions::default().coarse_points)]
    coarse_points: usize,
    /// Descent direction: `gradient` (the seed's plain geodesic gradient descent, default) or
    /// `gauss-newton` (preconditioned by the Gauss–Newton matrix of H).
    #[arg(long, default_value = "gradient", value_parser = parse_method)]
    descent: Method,
    /// Winner among the screened candidates: `balanced` (default: the lowest-ρ one when its
    /// relative gain in Kendall distance ρ between A's and B's surface points on K exceeds its
    /// relative loss in H, else the lowest-H one), `objective` (lowest H, the seed's rule) or
    /// `shape` (lowest ρ).
    #[arg(long, default_value = "balanced", value_parser = parse_select)]
    select: Select,
    /// Maximum descent steps per candidate.
    #[arg(long, default_value_t = AlignOptions::default().max_iterations)]
    max_iterations: usize,
    /// A and B share one connectivity (a pose family): also report the correspondence error of
    /// the identity, of R̂ and of the oracle rotation against the known vertex correspondence.
    #[arg(long)]
    ground_truth: bool,
}

fn parse_select(s: &str) -> Result<Select, String> {
    Select::from_name(s)
        .ok_or_else(|| format!("unknown selection `{s}` (objective, shape, balanced)"))
}

fn parse_method(s: &str) -> Result<Method, String> {
    Method::from_name(s).ok_or_else(|| format!("unknown descent `{s}` (gauss-newton, gradient)"))
}

fn parse_source(s: &str) -> Result<NormalSource, String> {
    NormalSource::from_name(s).ok_or_else(|| format!("unknown normal source `{s}` (vertex, face)"))
}

#[derive(Serialize)]
struct GroundTruth {
    /// Mean correspondence error / √(area B) of the identity rotation.
    identity_error: f64,
    /// ... of R̂.
    aligned_error: f64,
    /// ... of the oracle rotation.
    oracle_error: f64,
    /// aligned_error / oracle_error.
    aligned_over_oracle: f64,
    /// H at the oracle rotation (compare with `h`: lower means the search missed the oracle's
    /// basin; higher means the normal fields genuinely match better at R̂).
    oracle_h: f64,
    oracle_rotation: Mat3,
    /// Angle between R̂ and the oracle rotation, degrees.
    aligned_vs_oracle_deg: f64,
}

#[derive(Serialize)]
struct Stats {
    a: String,
    b: String,
    level: u32,
    k_vertices: usize,
    #[serde(flatten)]
    result: AlignResult,
    /// Seconds to remesh A over K for N_A (not part of `time_s`).
    remesh_a_time_s: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    ground_truth: Option<GroundTruth>,
}

pub fn run(a: Args) -> Result<ExitCode> {
    let opts = AlignOptions {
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
    if opts.grid == 0 || opts.grid > 4096 {
        bail!("--grid must be between 1 and 4096 cells per cube-face side");
    }
    let pa = ParametrizedSurface::new(super::load_mesh(&a.a)?, &super::load_mesh(&a.a_sphere)?)
        .with_context(|| format!("{} with {}", a.a.display(), a.a_sphere.display()))?;
    let b_sphere = super::load_mesh(&a.b_sphere)?;
    let pb = ParametrizedSurface::new(super::load_mesh(&a.b)?, &b_sphere)
        .with_context(|| format!("{} with {}", a.b.display(), a.b_sphere.display()))?;
    let k = icosphere(a.level)?;
    let ra = remesh_with(&pa, &k, opts.normals)?;
    let remesh_a_time_s = ra.locate_time_s;
    let pb_bar = super::progress_bar(0, "coarse");
    let result = align_with_shape(
        &ra.normals,
        Some(ra.mesh.positions()),
        k.positions(),
        &pb,
        &opts,
        &mut |done, total| {
            pb_bar.set_length(total as u64);
            pb_bar.set_position(done as u64);
        },
    )?;
    pb_bar.finish_and_clear();
    let ground_truth = if a.ground_truth {
        let kp = k.positions();
        let oracle = truth::oracle_rotation(&pa, &pb)?;
        let errors = truth::correspondence_errors(
            &pa,
            &pb,
            kp,
            &[
                sphereshape::sphere::rotation::IDENTITY,
                result.rotation,
                oracle,
            ],
        )?;
        let (identity_error, aligned_error, oracle_error) = (errors[0], errors[1], errors[2]);
        let oracle_h = sphereshape::align::objective::Evaluator::new(
            &ra.normals,
            kp,
            &pb,
            opts.normals,
            opts.group,
        )
        .eval(&oracle, false)?
        .h;
        Some(GroundTruth {
            identity_error,
            aligned_error,
            oracle_error,
            aligned_over_oracle: aligned_error / oracle_error,
            oracle_h,
            oracle_rotation: oracle,
            aligned_vs_oracle_deg: rotation_distance(&result.rotation, &oracle).to_degrees(),
        })
    } else {
        None
    };
    let rotated: Vec<[f64; 3]> = b_sphere
        .positions()
        .iter()
        .map(|p| mat_vec(&result.rotation, *p))
        .collect();
    write_mesh(&a.out, &b_sphere.with_positions(rotated)?)?;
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
    if let Some(g) = &ground_truth {
        println!(
            "ground truth: correspondence error / sqrt(area): identity {:.5}, aligned {:.5}, oracle {:.5} (aligned/oracle {:.3}; R̂ is {:.3}° from the oracle, where H = {:.6e})",
            g.identity_error, g.aligned_error, g.oracle_error, g.aligned_over_oracle, g.aligned_vs_oracle_deg, g.oracle_h
        );
    }
    let stats = Stats {
        a: a.a.display().to_string(),
        b: a.b.display().to_string(),
        level: a.level,
        k_vertices: k.num_vertices(),
        result,
        remesh_a_time_s,
        ground_truth,
    };
    super::write_json(&super::stats_path(&a.out, a.json), &stats)?;
    Ok(ExitCode::SUCCESS)
}
