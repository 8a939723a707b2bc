//! `sphereshape study INPUTS... -o DIR [--level L] [--groups CSV] [--reference NAME]
//! [--group o3|so3] [--jobs N] ...`: a whole collection end to end
//! ([`crate::pipeline::study`]).
//!
//! Exit code: 0 when at least two members went through (a failed member is listed in the
//! summary and the report with its reason), 1 when fewer did, 2 for bad options or an output
//! folder that cannot be written.

use super::param::{parse_guard, parse_remesh_terms, Guard, RemeshArg};
use crate::align::{AlignOptions, Select};
use crate::param::{Energy, ParamOptions};
use crate::pipeline::study::{read_covariates_csv, read_groups_csv};
use crate::pipeline::{study, StudyOptions};
use crate::procrustes::Group;
use crate::stats::{PermanovaOptions, QualityOptions, VertexTestOptions};
use anyhow::Result;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `study`.
#[derive(clap::Args)]
pub(crate) struct Args {
    /// Mesh files or folders of them (OBJ, PLY, OFF, STL): any connectivity; a file that cannot
    /// be read or is not a closed genus-0 surface is listed as failed and the study goes on.
    /// Each folder is a group (named after the folder; a file given by itself is in the group of
    /// its folder) unless --groups says otherwise.
    #[arg(required = true)]
    inputs: Vec<PathBuf>,
    /// Output folder: summary.json, distances.csv, mean.obj, mean.npy, group_means/,
    /// report.md, report.html (self-contained: pictures and the 3D viewer embedded), the
    /// pictures (thumbnails, distances, mds, mean, group_means, pca_modes, pca_variance,
    /// group_geodesic, geodesic), the members' remeshes (members/) and the cache (cache/).
    #[arg(short = 'o', long)]
    out: PathBuf,
    /// Level L of the icosphere K the members are remeshed over (10·4^L + 2 points).
    #[arg(long, default_value_t = StudyOptions::default().level, value_parser = clap::value_parser!(u32).range(1..=8))]
    level: u32,
    /// A CSV file of `name,group` rows (name = file stem; a header row `name,group` is
    /// allowed) giving every member's group, instead of the input folders.
    #[arg(long, value_name = "FILE.csv")]
    groups: Option<PathBuf>,
    /// The member every other is aligned to, by name (file stem) or path (default: the medoid
    /// of a first rigid pass, the member with the least sum of Kendall distances to the others).
    #[arg(long)]
    reference: Option<String>,
    /// Group quotiented out in shape space: o3 (rotations and reflections) or so3.
    #[arg(long, value_parser = super::named::<Group>(), default_value_t = Group::O3)]
    group: Group,
    /// Random label permutations of the group tests (PERMANOVA on the distances and on each
    /// principal mode, the per-vertex tests, the covariate tests).
    #[arg(long, default_value_t = PermanovaOptions::default().permutations)]
    permutations: usize,
    /// Seed of the permutations.
    #[arg(long, default_value_t = PermanovaOptions::default().seed)]
    permutation_seed: u64,
    /// Members processed at once (0 = one per worker thread); results do not depend on it.
    #[arg(long, default_value_t = 0)]
    jobs: usize,
    /// Principal modes pictured.
    #[arg(long, default_value_t = StudyOptions::default().pca_modes)]
    pca_modes: usize,
    /// Metric of the distance matrix (PERMANOVA, nearest neighbours, outliers, MDS): kendall,
    /// srnf (square-root normal fields) or h2 (elastic, one path-straightening solve per pair);
    /// the means and modes stay Kendall's (docs/elastic.md).
    #[arg(long, value_parser = super::named::<crate::elastic::Metric>(), default_value_t = crate::elastic::Metric::Kendall)]
    metric: crate::elastic::Metric,
    /// With --metric srnf or h2: compare the members as registered, without the default search
    /// over reparametrizations of every pair (docs/elastic.md).
    #[arg(long)]
    no_reparam: bool,
    /// Skip the remesh quality of every member (Hausdorff distance, slivers).
    #[arg(long)]
    no_quality: bool,
    /// Skip the groupwise registration (by default the aligned members are registered to the
    /// family's evolving Karcher mean by bijective warps of their maps before they are remeshed:
    /// dense correspondence beyond a rotation; the registered maps are cached) and compare the
    /// rigidly aligned members.
    #[arg(long)]
    no_register: bool,
    /// The parametrization's energy (as `param --energy`).
    #[arg(long, value_parser = super::named::<Energy>(), default_value_t = ParamOptions::default().energy)]
    energy: Energy,
    /// The parametrization's sliver guard (as `param --max-anisotropy`): a threshold of Γ/γ or
    /// `none`.
    #[arg(long, default_value = "50", value_parser = parse_guard)]
    max_anisotropy: Guard,
    /// The parametrization's remesh-aware terms (as `param --remesh-terms`): `none` (default:
    /// the pure energy, whose maps of different poses correspond), `on`, or overrides such as
    /// `sliver=0.6`.
    #[arg(long, default_value = "none", value_parser = parse_remesh_terms)]
    remesh_terms: RemeshArg,
    /// A CSV file of covariates: a header `name,COLUMN,...`, then one row per member (name =
    /// file stem), numeric or categorical columns, no missing values. The study then fits the
    /// linear model of the --test term per vertex and per principal mode, the other terms as
    /// nuisance (Freedman–Lane permutations), and PERMANOVA of every term (sequential and
    /// marginal sums of squares).
    #[arg(long, value_name = "FILE.csv")]
    covariates: Option<PathBuf>,
    /// The term tested with --covariates: `group` or a covariate's column name.
    #[arg(long, value_name = "TERM", default_value = "group")]
    test: String,
    /// Skip the per-vertex tests (Hotelling's T², normal displacement t, TFCE).
    #[arg(long)]
    no_vertex_tests: bool,
    /// Skip the threshold-free cluster enhancement of the per-vertex tests (about half their
    /// time).
    #[arg(long)]
    no_tfce: bool,
    /// Align the members for the per-vertex tests without scaling them (a test of form: each
    /// member keeps its centroid size) instead of scaling every member to the mean size.
    #[arg(long)]
    form: bool,
    /// Test every vertex in its local frame: each member's point after the rigid fit of its
    /// geodesic neighbourhood of radius R·√area onto the mean's, so that a region moved
    /// rigidly (an articulated leg, a turned head) is no difference; e.g. 0.16 for bodies in
    /// different poses; R about twice the extent of the effects sought (docs/study.md).
    /// Default: the positions after one global Procrustes fit.
    #[arg(long, value_name = "R")]
    local_radius: Option<f64>,
    /// Skip the model's compactness, generalization and specificity.
    #[arg(long)]
    no_model_quality: bool,
    /// The alignment's winner among its screened candidates (as `align --select`): balanced,
    /// objective or shape.
    #[arg(long, value_parser = super::named::<Select>(), default_value_t = AlignOptions::default().select)]
    select: Select,
    /// Camera azimuth,elevation in degrees of every picture and of the 3D viewer's first
    /// frame, measured in the up frame (`--up`).
    #[arg(long, default_value = "30,20", value_parser = super::view::parse_view, allow_hyphen_values = true)]
    view: (f64, f64),
    /// Up in the pictures and the viewer: auto (the Karcher mean's upright frame, one for every
    /// picture; `summary.json` `view` records it) or a world axis x, y, z, -x, -y, -z.
    #[arg(long, value_parser = super::named::<crate::view::Up>(), default_value_t = crate::view::Up::Auto, allow_hyphen_values = true)]
    up: crate::view::Up,
}

/// The study's options from the flags (the groups and covariates already read).
fn study_options(
    a: &Args,
    groups: Option<std::collections::BTreeMap<String, String>>,
    covariates: Option<crate::pipeline::study::Covariates>,
) -> StudyOptions {
    let defaults = StudyOptions::default();
    let vertex_tests = (!a.no_vertex_tests).then(|| VertexTestOptions {
        permutations: a.permutations,
        seed: a.permutation_seed,
        tfce: if a.no_tfce {
            None
        } else {
            VertexTestOptions::default().tfce
        },
        scale: !a.form,
        local_radius: a.local_radius,
        ..VertexTestOptions::default()
    });
    StudyOptions {
        level: a.level,
        reference: a.reference.clone(),
        groups,
        permanova: PermanovaOptions {
            permutations: a.permutations,
            seed: a.permutation_seed,
        },
        group: a.group,
        jobs: a.jobs,
        pca_modes: a.pca_modes,
        metric: a.metric,
        reparametrize: !a.no_reparam,
        quality: !a.no_quality,
        register: (!a.no_register).then(crate::register::group::GroupOptions::default),
        param: ParamOptions {
            energy: a.energy,
            max_anisotropy: a.max_anisotropy.0,
            remesh: a.remesh_terms.0,
            ..defaults.param.clone()
        },
        align: AlignOptions {
            select: a.select,
            ..defaults.align.clone()
        },
        surface: crate::volume::SurfaceOptions {
            label: super::label(),
            ..Default::default()
        },
        vertex_tests,
        covariates,
        test: Some(a.test.clone()),
        model_quality: (!a.no_model_quality).then(QualityOptions::default),
        view: crate::view::View {
            azimuth_deg: a.view.0,
            elevation_deg: a.view.1,
            up: a.up,
        },
        ..defaults
    }
}

/// What the command prints after a study: the failed members, the cache's and the view's
/// notes, the alignment warnings, the summary line, the group test and the vertex tests.
fn report(s: &crate::pipeline::StudySummary, a: &Args, progress: &super::CliProgress) {
    for m in s.shapes.iter().filter(|m| m.status != "ok") {
        progress.println(&format!(
            "sphereshape: study: {} failed: {}",
            m.path,
            super::reason(&m.path, m.error.as_deref().unwrap_or("no reason given"))
        ));
    }
    for w in &s.cache_warnings {
        progress.println(&format!("sphereshape: warning: {w}"));
    }
    for n in s.view.orientation.iter().flat_map(|o| &o.notes) {
        progress.println(&format!("sphereshape: note: view: {n}"));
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
    if let Some(t) = &s.permanova {
        println!(
            "groups: {}; PERMANOVA pseudo-F {:.4}, p = {:.4} ({} permutations){}",
            s.groups
                .iter()
                .map(|g| format!("{} ({})", g.name, g.members.len()))
                .collect::<Vec<_>>()
                .join(", "),
            t.pseudo_f,
            t.p_value,
            t.permutations,
            s.nearest_neighbour
                .as_ref()
                .map_or(String::new(), |n| format!(
                    "; leave-one-out nearest neighbour {:.1} %",
                    100.0 * n.accuracy
                ))
        );
    }
    if let Some(v) = &s.vertex_tests {
        for c in &v.contrasts {
            println!(
                "where {} and {} differ: {} vertices of {} at family-wise α = {} (T²), {} (normal t), {} (TFCE of T²) -> {}",
                c.groups[0],
                c.groups[1],
                c.hotelling.flagged_fwe,
                10 * 4usize.pow(a.level) + 2,
                v.alpha,
                c.normal.flagged_fwe,
                c.hotelling.flagged_tfce,
                c.files[0]
            );
        }
        if let Some(m) = &v.model {
            println!(
                "covariates: {} after {}: {} vertices at family-wise α = {} -> {}",
                m.term,
                if m.nuisance.is_empty() {
                    "the intercept".to_string()
                } else {
                    m.nuisance.join(", ")
                },
                m.vertices_flagged[0],
                v.alpha,
                m.files.first().map_or("", String::as_str)
            );
        }
    }
}

pub(crate) fn run(a: Args, progress: &super::CliProgress) -> Result<ExitCode> {
    let groups = match &a.groups {
        Some(p) => Some(read_groups_csv(p)?),
        None => None,
    };
    let covariates = match &a.covariates {
        Some(p) => Some(read_covariates_csv(p)?),
        None => None,
    };
    let opts = study_options(&a, groups, covariates);
    opts.validate()?;
    crate::io::prepare_output_dir(&a.out)?;
    match study(&a.inputs, &a.out, &opts, progress) {
        Ok(s) => {
            report(&s, &a, progress);
            Ok(ExitCode::SUCCESS)
        }
        Err(crate::pipeline::PipelineError::TooFewInputs { given, .. }) => {
            eprintln!(
                "sphereshape: study: only {given} member(s) went through, at least 2 are needed; see {}/summary.json",
                a.out.display()
            );
            Ok(ExitCode::from(1))
        }
        Err(e) => Err(e.into()),
    }
}
