//! `sphereshape ablate MESH... --energies E,... --flatten F,... --guards G,... -o DIR`: the
//! ablation grid of [`crate::pipeline::ablation`] and its report.
//!
//! Exit code: 0 when at least one combination succeeded (and no map has a flip), 1 when a
//! successful map has a flip (cannot happen by construction; a tripwire), 2 when every
//! combination failed.

use crate::param::{Energy, Flatten, ParamOptions, RemeshTerms};
use crate::pipeline::{ablate, load_inputs, AblationOptions};
use anyhow::Result;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `ablate`.
#[derive(clap::Args)]
pub(crate) struct Args {
    /// Input meshes (closed genus-0 surfaces).
    #[arg(required = true)]
    meshes: Vec<PathBuf>,
    /// Energies to minimize, comma-separated.
    #[arg(long, value_parser = super::named::<Energy>(), value_delimiter = ',', default_values_t = Energy::ALL.to_vec())]
    energies: Vec<Energy>,
    /// Flattenings, comma-separated.
    #[arg(long, value_parser = super::named::<Flatten>(), value_delimiter = ',', default_values_t = Flatten::ALL.to_vec())]
    flatten: Vec<Flatten>,
    /// Sliver-guard thresholds on the anisotropy Γ/γ = σ1/σ2, comma-separated; `none` for the
    /// pure energy.
    #[arg(long, value_delimiter = ',', default_value = "50,none", value_parser = parse_guard)]
    guards: Vec<GuardArg>,
    /// Remesh-aware terms, comma-separated: `none` (the pure energy), `on` or overrides such as
    /// `feature=0.03:knee=10` (as `param --remesh-terms`).
    #[arg(long, value_delimiter = ',', default_value = "none", value_parser = parse_terms)]
    remesh_terms: Vec<TermsArg>,
    /// Output folder: results.csv, results.json, results.md, convergence.csv, one
    /// convergence_<mesh>.png per mesh (objective ÷ its final value, log scale, against
    /// cumulative sweeps; one line per combination, a dot where each level starts),
    /// summary.png (final log2 energy and max Γ/γ per combination, one bar per mesh) and
    /// stats.json.
    #[arg(short = 'o', long)]
    out: PathBuf,
    /// Stats JSON path (default: OUT/stats.json).
    #[arg(long)]
    json: Option<PathBuf>,
    /// Also remesh every result over the icosphere K of this level and score the remesh
    /// (Hausdorff / bbox diagonal, min-angle statistics, aspect ratio): extra columns in the
    /// tables and one remesh_min_angle_<mesh>.png per mesh (min-angle histogram per
    /// combination), and per mesh the Pareto front over (log2 energy, remesh Hausdorff, share
    /// below 5°): a table in results.md and pareto_<mesh>.png, the default marked. Shows how the
    /// energy shapes the triangles a common K pulls back.
    #[arg(long, value_parser = clap::value_parser!(u32).range(0..=7))]
    remesh_level: Option<u32>,
}

/// One `--guards` entry: a threshold or none.
#[derive(Clone, Copy)]
struct GuardArg(Option<f64>);

fn parse_guard(s: &str) -> Result<GuardArg, String> {
    let s = s.trim();
    if s == "none" {
        return Ok(GuardArg(None));
    }
    match s.parse::<f64>() {
        Ok(t) if t > 1.0 => Ok(GuardArg(Some(t))),
        _ => Err(format!("expected a number > 1 or `none`, got `{s}`")),
    }
}

/// One `--remesh-terms` entry.
#[derive(Clone, Copy)]
struct TermsArg(Option<RemeshTerms>);

fn parse_terms(s: &str) -> Result<TermsArg, String> {
    RemeshTerms::parse_spec(s)
        .map(TermsArg)
        .map_err(|e| e.to_string())
}

pub(crate) fn run(a: Args, progress: &super::CliProgress) -> Result<ExitCode> {
    crate::io::prepare_output_dir(&a.out)?;
    let stats_path = super::dir_stats_path(&a.out, a.json.clone());
    super::check_out(&stats_path, "json")?;
    let opts = AblationOptions {
        energies: a.energies.clone(),
        flattens: a.flatten.clone(),
        guards: a.guards.iter().map(|g| g.0).collect(),
        remesh_terms: a.remesh_terms.iter().map(|t| t.0).collect(),
        remesh_level: a.remesh_level,
        base: ParamOptions::default(),
    };
    let t = std::time::Instant::now();
    let inputs = load_inputs(&a.meshes);
    let ablation = ablate(&inputs, &opts, progress)?;
    // A mesh that cannot be read fails every combination with one error: said once.
    let unreadable = |name: &str| inputs.iter().any(|(n, m)| n == name && m.is_err());
    for (name, m) in &inputs {
        if let Err(e) = m {
            progress.println(&format!(
                "sphereshape: ablate: failed: {}",
                super::about(name, e)
            ));
        }
    }
    for r in &ablation.rows {
        if let Some(e) = r.error.as_ref().filter(|_| !unreadable(&r.mesh)) {
            progress.println(&format!("sphereshape: ablate: failed: {e}"));
        }
        if let Some(e) = &r.remesh_error {
            progress.println(&format!(
                "sphereshape: ablate: remesh of {} failed: {e}",
                r.mesh
            ));
        }
    }
    let pictures = ablation.write_report(&a.out)?;
    let mut stats = ablation.stats(pictures.clone(), t.elapsed().as_secs_f64());
    stats.output = Some(a.out.display().to_string());
    let failed = stats.failed;
    super::write_json(&stats_path, &stats)?;
    println!(
        "{} runs ({} failed) -> {}/results.{{csv,json,md}}, convergence.csv, {}",
        ablation.rows.len(),
        failed,
        a.out.display(),
        pictures.join(", ")
    );
    Ok(if failed == ablation.rows.len() {
        ExitCode::from(2)
    } else if ablation.flips() == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}
