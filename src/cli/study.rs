//! `sphereshape study INPUTS... -o DIR [--level L] [--reference NAME] [--group o3|so3] [--jobs N]`:
//! a whole collection end to end ([`sphereshape::pipeline::study`]).
//!
//! Exit code: 0 when at least two members went through (a failed member is listed in the
//! summary and the report with its reason), 1 when fewer did, 2 for bad options or an output
//! folder that cannot be written.

use anyhow::Result;
use sphereshape::pipeline::{study, StudyOptions};
use sphereshape::procrustes::Group;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `study`.
#[derive(clap::Args)]
pub struct Args {
    /// Mesh files or folders of them (OBJ, PLY, OFF, STL): any connectivity; a file that cannot
    /// be read or is not a closed genus-0 surface is listed as failed and the study goes on.
    #[arg(required = true)]
    inputs: Vec<PathBuf>,
    /// Output folder: summary.json, distances.csv, mean.obj, mean.npy, report.md, report.html,
    /// the pictures (thumbnails, distances, mds, mean, pca_modes, pca_variance, geodesic), the
    /// members' remeshes (members/) and the cache (cache/).
    #[arg(short = 'o', long)]
    out: PathBuf,
    /// Level L of the icosphere K the members are remeshed over (10·4^L + 2 points).
    #[arg(long, default_value_t = StudyOptions::default().level, value_parser = clap::value_parser!(u32).range(1..=8))]
    level: u32,
    /// The member every other is aligned to, by name (file stem) or path (default: the first
    /// member that parametrizes).
    #[arg(long)]
    reference: Option<String>,
    /// Group quotiented out in shape space: o3 (rotations and reflections) or so3.
    #[arg(long, value_parser = super::named::<Group>(), default_value_t = Group::O3)]
    group: Group,
    /// Members processed at once (0 = one per worker thread); results do not depend on it.
    #[arg(long, default_value_t = 0)]
    jobs: usize,
    /// Principal modes pictured.
    #[arg(long, default_value_t = StudyOptions::default().pca_modes)]
    pca_modes: usize,
    /// Skip the remesh quality of every member (Hausdorff distance, slivers).
    #[arg(long)]
    no_quality: bool,
    /// Skip the groupwise registration (by default the aligned members are registered to the
    /// family's evolving Karcher mean by bijective warps of their maps before they are remeshed:
    /// dense correspondence beyond a rotation; the registered maps are cached) and compare the
    /// rigidly aligned members.
    #[arg(long)]
    no_register: bool,
}

pub fn run(a: Args, progress: &super::CliProgress) -> Result<ExitCode> {
    let opts = StudyOptions {
        level: a.level,
        reference: a.reference.clone(),
        group: a.group,
        jobs: a.jobs,
        pca_modes: a.pca_modes,
        quality: !a.no_quality,
        register: (!a.no_register).then(sphereshape::register::group::GroupOptions::default),
        ..StudyOptions::default()
    };
    opts.validate()?;
    sphereshape::io::prepare_output_dir(&a.out)?;
    match study(&a.inputs, &a.out, &opts, progress) {
        Ok(s) => {
            for m in s.shapes.iter().filter(|m| m.status != "ok") {
                progress.println(&format!(
                    "sphereshape: study: {} failed: {}",
                    m.path,
                    super::reason(&m.path, m.error.as_deref().unwrap_or("no reason given"))
                ));
            }
            for m in &s.shapes {
                if let Some(w) = m.align.as_ref().and_then(|x| x.warning.as_ref()) {
                    progress.println(&format!("sphereshape: warning: {}: {w}", m.name));
                }
            }
            let total: f64 = s.time_s.iter().map(|(_, t)| t).sum();
            println!(
                "study of {} inputs: {} in shape space, {} failed, K level {}, {:.1} s -> {}/report.html",
                s.shapes.len(),
                s.names.len(),
                s.shapes.len() - s.names.len(),
                a.level,
                total,
                a.out.display()
            );
            Ok(ExitCode::SUCCESS)
        }
        Err(sphereshape::pipeline::PipelineError::TooFewInputs { given, .. }) => {
            eprintln!(
                "sphereshape: study: only {given} member(s) went through, at least 2 are needed; see {}/summary.json",
                a.out.display()
            );
            Ok(ExitCode::from(1))
        }
        Err(e) => Err(e.into()),
    }
}
