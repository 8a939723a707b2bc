//! `sphereshape register A A_SPHERE B B_SPHERE --level L -o B_REGISTERED_SPHERE [--json STATS]
//! [--ground-truth]`.

use crate::io::write_mesh;
use crate::register::truth::ground_truth;
use crate::register::{register, RegisterOptions, StepSpec};
use crate::remesh::ParametrizedSurface;
use crate::report::PairFiles;
use crate::sphere::MAX_LEVEL;
use anyhow::{bail, Context, Result};
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `register`.
#[derive(clap::Args)]
pub(crate) struct Args {
    /// Surface A (the reference).
    a: PathBuf,
    /// A's spherical parametrization.
    a_sphere: PathBuf,
    /// Surface B (whose parametrization is registered; any connectivity).
    b: PathBuf,
    /// B's spherical parametrization (need not be aligned: the rigid alignment runs first).
    b_sphere: PathBuf,
    /// Level L of the icosphere K of the rigid alignment (10·4^L + 2 points).
    #[arg(long, default_value_t = RegisterOptions::default().align.level, value_parser = clap::value_parser!(u32).range(0..=MAX_LEVEL as i64))]
    level: u32,
    /// Output: B's registered parametrization (B's vertices and faces, unit sphere points, a
    /// bijective map); `remesh B OUT --level L` puts B in correspondence with A.
    #[arg(short = 'o', long)]
    out: PathBuf,
    /// Stats JSON path (default: OUT with the extension .json).
    #[arg(long)]
    json: Option<PathBuf>,
    /// Options as a JSON file (the library's RegisterOptions; any subset of its fields); the
    /// flags below override it.
    #[arg(long, value_name = "JSON")]
    options: Option<PathBuf>,
    /// Icosphere level of the objective's sample points.
    #[arg(long, value_parser = clap::value_parser!(u32).range(0..=6))]
    sample_level: Option<u32>,
    /// Laplace–Beltrami eigenpairs per surface.
    #[arg(long)]
    eigenpairs: Option<usize>,
    /// Diffusion times of the heat kernel signatures.
    #[arg(long)]
    times: Option<usize>,
    /// Warp steps, coarse to fine, as DEGREE:LAMBDA,... (e.g. 4:0.01,8:0.01).
    #[arg(long, value_parser = parse_schedule)]
    schedule: Option<Schedule>,
    /// Weight of the area-distortion barrier of each warp step.
    #[arg(long)]
    barrier: Option<f64>,
    /// L-BFGS iteration cap per warp step.
    #[arg(long)]
    max_iterations: Option<usize>,
    /// Regularity weight of the untangling of the warp's targets (the option `untangle.weight`).
    #[arg(long)]
    untangle_weight: Option<f64>,
    /// Keep the rigid stage's winner instead of scoring every screened candidate by the warp.
    #[arg(long)]
    no_candidates: bool,
    /// Leave out the global search over SO(3) of the signatures' correlation: only the rigid
    /// stage's candidates are scored (the option `global_search`).
    #[arg(long)]
    no_global_search: bool,
    /// Leave out the spectral refinement after the signature warp (the option `spectral`
    /// emptied).
    #[arg(long)]
    no_spectral: bool,
    /// A and B share one connectivity (a pose family): also report the correspondence error
    /// (mean over A's vertices / √area B, fraction within 0.025) of the identity, the rigid
    /// alignment and the registration. Scoring only.
    #[arg(long)]
    ground_truth: bool,
}

/// A parsed `--schedule` (one value holding every step: clap would read `Option<Vec<_>>` as a
/// repeated flag).
#[derive(Clone)]
struct Schedule(Vec<StepSpec>);

fn parse_schedule(s: &str) -> Result<Schedule, String> {
    s.split(',')
        .map(|t| {
            let (d, l) = t
                .split_once(':')
                .ok_or_else(|| format!("expected DEGREE:LAMBDA, got `{t}`"))?;
            Ok(StepSpec {
                degree: d.trim().parse().map_err(|_| format!("bad degree `{d}`"))?,
                lambda: l.trim().parse().map_err(|_| format!("bad lambda `{l}`"))?,
            })
        })
        .collect::<Result<Vec<_>, String>>()
        .map(Schedule)
}

/// The options: defaults, then the JSON file, then the flags.
fn options(a: &Args) -> Result<RegisterOptions> {
    let mut o = match &a.options {
        Some(p) => {
            let text =
                std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
            serde_json::from_str::<RegisterOptions>(&text)
                .with_context(|| format!("{}: not valid register options", p.display()))?
        }
        None => RegisterOptions::default(),
    };
    o.align.level = a.level;
    o.score_candidates &= !a.no_candidates;
    o.global_search &= !a.no_global_search;
    if a.no_spectral {
        o.spectral.clear();
    }
    macro_rules! set {
        ($($f:ident),*) => { $( if let Some(v) = a.$f { o.$f = v; } )* };
    }
    set!(sample_level, eigenpairs, times, barrier, max_iterations);
    if let Some(v) = a.untangle_weight {
        o.untangle.weight = v;
    }
    if let Some(Schedule(s)) = &a.schedule {
        if s.is_empty() {
            bail!("--schedule needs at least one step");
        }
        o.schedule = s.clone();
    }
    o.validate()?;
    Ok(o)
}

pub(crate) fn run(a: Args, progress: &super::CliProgress) -> Result<ExitCode> {
    let stats_path = super::check_outputs(&a.out, crate::io::WRITE_EXTENSIONS, a.json.clone())?;
    let opts = options(&a)?;
    let pa = ParametrizedSurface::new(super::load_mesh(&a.a)?, &super::load_mesh(&a.a_sphere)?)
        .with_context(|| format!("{} with {}", a.a.display(), a.a_sphere.display()))?;
    let b_sphere = super::load_mesh(&a.b_sphere)?;
    let pb = ParametrizedSurface::new(super::load_mesh(&a.b)?, &b_sphere)
        .with_context(|| format!("{} with {}", a.b.display(), a.b_sphere.display()))?;
    let result = register(&pa, &pb, &opts, progress)?;
    let ground_truth = if a.ground_truth {
        Some(ground_truth(&pa, &pb, &result)?)
    } else {
        None
    };
    write_mesh(&a.out, &b_sphere.with_positions(result.sphere.clone())?)?;
    let t = &result.times;
    let fs = &result.final_step;
    println!(
        "register: rotation {:.2}° ({}), objective {:.5} -> {:.5}, {} iterations; {} of B's faces flipped at the warp's targets, {}; flips {}, cover degree {:.12}, log2 {:.4} -> {:.4}; {:.2} s (align {:.2}, features {:.2}, candidates {:.2}, warp {:.2}, spectral {:.2}, untangling {:.2}, check {:.2}) -> {}",
        result.rotation_angle_deg,
        if result.rigid_winner { "rigid winner" } else { "rescored candidate" },
        result.objective_before,
        result.objective_after,
        result.iterations,
        fs.target_flips,
        if fs.projection.is_some() {
            "untangling failed, homotopy projection used"
        } else {
            "untangled"
        },
        result.flips,
        result.cover_degree,
        result.log2_before,
        result.log2_after,
        result.time_s,
        t.align_s,
        t.features_s,
        t.candidates_s,
        t.warp_s,
        t.spectral_s,
        t.untangle_s,
        t.check_s,
        a.out.display()
    );
    println!(
        "register: confidence {:.2} (correspondence distortion {:.4}, basin margin {})",
        result.confidence,
        result.distortion,
        result
            .basin_margin
            .map_or("none: one finalist".to_string(), |m| format!(
                "{:.0} %",
                100.0 * m
            )),
    );
    if let Some(g) = &ground_truth {
        println!(
            "ground truth (mean / within 0.025): identity {:.4} / {:.1} %, rigid {:.4} / {:.1} %, registered {:.4} / {:.1} % (median {:.4})",
            g.identity.mean,
            100.0 * g.identity.within,
            g.rigid.mean,
            100.0 * g.rigid.within,
            g.registered.mean,
            100.0 * g.registered.within,
            g.registered.median
        );
        println!(
            "forward (B's vertices on A): warp targets {:.4} / {:.1} %, registered {:.4} / {:.1} %",
            g.forward_targets.mean,
            100.0 * g.forward_targets.within,
            g.forward_registered.mean,
            100.0 * g.forward_registered.within
        );
    }
    for w in &result.warnings {
        progress.println(&format!("sphereshape: warning: {w}"));
    }
    let mut stats = result.stats(ground_truth);
    stats.files = PairFiles {
        a: Some(a.a.display().to_string()),
        b: Some(a.b.display().to_string()),
    };
    super::write_json(&stats_path, &stats)?;
    Ok(ExitCode::SUCCESS)
}
