//! The study's covariate model (`--covariates`): the linear model of the tested term per vertex
//! of K (the normal displacement) and per principal mode (the tangent-PCA scores), with
//! Freedman–Lane permutations ([`crate::stats::linear_model`]), PERMANOVA of every term on the
//! distance matrix ([`crate::stats::adonis`], sequential and marginal), and their tables
//! (`vertex_tests/model_TERM.csv`, `.npy`, `_modes.csv`).

use super::options::StudyOptions;
use super::tables::write_table;
use crate::kendall::TangentPca;
use crate::options::OptionError;
use crate::pipeline::files::file_stem;
use crate::pipeline::PipelineError;
use crate::stats::{
    adonis, linear_model, Adonis, Design, LinearModel, LinearModelOptions, PermanovaOptions,
    SumsOfSquares, Surface,
};
use std::path::Path;

/// The linear model of the tested term with the covariates.
pub(super) struct Model {
    /// The nuisance terms.
    pub nuisance: Vec<String>,
    /// Per vertex (the normal displacement).
    pub vertices: LinearModel,
    /// Per principal mode (the scores).
    pub modes: Option<LinearModel>,
    /// The files: per-vertex CSV and `.npy`, per-mode CSV.
    pub files: Vec<String>,
}

/// The permutations of the covariate tests: the per-vertex tests' count.
fn vt_perm(opts: &StudyOptions) -> usize {
    opts.vertex_tests
        .map_or(opts.permanova.permutations, |v| v.permutations)
}

/// With covariates: the linear model of the tested term (`--test`, default the groups) per
/// vertex (the normal displacement) and per principal mode, written to
/// `vertex_tests/model_TERM.csv` (and `_modes`), and PERMANOVA of every term on `distances`.
pub(super) fn covariate_model(
    out: &Path,
    opts: &StudyOptions,
    design: &Design,
    surface: &Surface,
    pca: &TangentPca,
    distances: &[Vec<f64>],
) -> Result<(Model, [Adonis; 2]), PipelineError> {
    let want = opts.test.clone().unwrap_or_else(|| "group".into());
    let term = design.term(&want).ok_or_else(|| {
        OptionError::new(
            "test",
            &want,
            format!(
                "is not a term of the design; the terms are {}",
                design
                    .terms
                    .iter()
                    .map(|t| t.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        )
    })?;
    let lo = LinearModelOptions {
        permutations: vt_perm(opts),
        seed: opts.permanova.seed,
        alpha: opts.vertex_tests.unwrap_or_default().alpha,
    };
    // The normal displacement of every member at every vertex.
    let y: Vec<Vec<f64>> = surface
        .points
        .iter()
        .map(|p| {
            (0..p.len())
                .map(|v| {
                    let (x, m, nu) = (p[v], surface.mean[v], surface.normals[v]);
                    (x[0] - m[0]) * nu[0] + (x[1] - m[1]) * nu[1] + (x[2] - m[2]) * nu[2]
                })
                .collect()
        })
        .collect();
    let per_vertex = linear_model(&y, design, term, &lo)?;
    let modes = if pca.scores.first().is_some_and(|r| !r.is_empty()) {
        Some(linear_model(&pca.scores, design, term, &lo)?)
    } else {
        None
    };
    let tname = file_stem(&design.terms[term].name);
    let files = write_model_tables(out, &tname, surface, &per_vertex, modes.as_ref())?;
    let po = PermanovaOptions {
        permutations: vt_perm(opts),
        seed: opts.permanova.seed,
    };
    let ad = [
        adonis(distances, design, SumsOfSquares::Sequential, &po)?,
        adonis(distances, design, SumsOfSquares::Marginal, &po)?,
    ];
    let nuisance = design
        .terms
        .iter()
        .enumerate()
        .filter(|&(k, _)| k != term)
        .map(|(_, t)| t.name.clone())
        .collect();
    Ok((
        Model {
            nuisance,
            vertices: per_vertex,
            modes,
            files,
        },
        ad,
    ))
}

/// `vertex_tests/model_TERM.csv` and `.npy` (vertex, mean, coefficients, statistic, p, p_fwe,
/// q) and, with the modes' model, `vertex_tests/model_TERM_modes.csv`; the files written.
fn write_model_tables(
    out: &Path,
    tname: &str,
    surface: &Surface,
    per_vertex: &LinearModel,
    modes: Option<&LinearModel>,
) -> Result<Vec<String>, PipelineError> {
    let dir = out.join("vertex_tests");
    std::fs::create_dir_all(&dir).map_err(|error| crate::io::IoError::Io {
        path: dir.clone(),
        error,
    })?;
    let coef_cols = |lm: &LinearModel| -> Vec<String> {
        (0..lm.df_term)
            .map(|j| format!("coefficient_{j}"))
            .collect()
    };
    let rows_of = |lm: &LinearModel, first: &[Vec<f64>]| -> Vec<Vec<f64>> {
        (0..lm.responses)
            .map(|k| {
                let mut r = first[k].clone();
                r.extend(&lm.coefficients[k]);
                r.extend([lm.statistic[k], lm.p[k], lm.p_fwe[k], lm.q[k]]);
                r
            })
            .collect()
    };
    let mut cols: Vec<String> = ["vertex", "mean_x", "mean_y", "mean_z"]
        .map(String::from)
        .to_vec();
    cols.extend(coef_cols(per_vertex));
    let stat = if per_vertex.is_t { "t" } else { "f" };
    cols.extend([stat, "p", "p_fwe", "q"].map(String::from));
    let first: Vec<Vec<f64>> = (0..surface.mean.len())
        .map(|v| {
            let m = surface.mean[v];
            vec![v as f64, m[0], m[1], m[2]]
        })
        .collect();
    let mut files = write_table(
        out,
        &format!("vertex_tests/model_{tname}"),
        &cols,
        &rows_of(per_vertex, &first),
        true,
    )?;
    if let Some(md) = modes {
        let mut cols = vec!["mode".to_string()];
        cols.extend(coef_cols(md));
        cols.extend([stat, "p", "p_fwe", "q"].map(String::from));
        let first: Vec<Vec<f64>> = (0..md.responses).map(|j| vec![(j + 1) as f64]).collect();
        files.extend(write_table(
            out,
            &format!("vertex_tests/model_{tname}_modes"),
            &cols,
            &rows_of(md, &first),
            false,
        )?);
    }
    Ok(files)
}
