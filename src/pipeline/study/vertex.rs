//! Stage *where*: the per-vertex tests of a study and what comes with them, over the good
//! members in Procrustes coordinates around the overall Karcher mean
//! ([`crate::stats::Surface`]): the two-sample tests of every pair of groups
//! ([`crate::stats::two_sample_tests`]), with covariates the linear model of the tested term
//! per vertex (the normal displacement) and per principal mode (the tangent-PCA scores) with
//! Freedman–Lane permutations ([`crate::stats::linear_model`]) and PERMANOVA of every term on
//! the distance matrix ([`crate::stats::adonis`], sequential and marginal), the model's
//! compactness, generalization and specificity ([`crate::stats::model_quality`]), and the
//! exports: `pca_scores.csv`, `pca_eigenvalues.csv`, `vertex_tests/*.csv` and `*.npy`.

use super::covariates::design_of;
use super::members::Members;
use super::model::Model;
use super::options::StudyOptions;
use super::tables::{num, write_table};
use crate::kendall::TangentPca;
use crate::pipeline::files::{file_stem, write_text};
use crate::pipeline::PipelineError;
use crate::stats::{
    model_quality, tests_of, Adonis, ModelQuality, Surface, VertexMap, VertexTests,
};
use serde::Serialize;
use std::path::Path;

/// The columns of a contrast's `vertex_tests/A_vs_B.csv` and `.npy`, in order.
pub const CONTRAST_COLUMNS: [&str; 25] = [
    "vertex",
    "mean_x",
    "mean_y",
    "mean_z",
    "normal_x",
    "normal_y",
    "normal_z",
    "difference_x",
    "difference_y",
    "difference_z",
    "effect",
    "t2",
    "t2_p",
    "t2_p_fwe",
    "t2_q",
    "t2_tfce",
    "t2_p_tfce",
    "t",
    "t_p",
    "t_p_fwe",
    "t_q",
    "t_tfce",
    "t_p_tfce",
    "neg_log10_p_fwe",
    "neg_log10_t_p_fwe",
];

/// One pair of groups tested vertex by vertex.
pub(super) struct Contrast {
    /// The two groups (a, b): the effect is b − a.
    pub groups: [String; 2],
    /// The tests.
    pub tests: VertexTests,
    /// The CSV and `.npy` files, relative to the study folder.
    pub files: [String; 2],
}

/// What the stage computes.
pub(super) struct VertexStatistics {
    /// The surface data (members in Procrustes coordinates, the mean, its normals and areas;
    /// read by the pictures).
    #[cfg_attr(not(feature = "pictures"), allow(dead_code))]
    pub surface: Surface,
    /// Every pair of groups.
    pub contrasts: Vec<Contrast>,
    /// With covariates: the model of the tested term.
    pub model: Option<Model>,
    /// With covariates: PERMANOVA of every term, sequential and marginal.
    pub adonis: Option<[Adonis; 2]>,
    /// The model's quality curves.
    pub quality: Option<ModelQuality>,
    /// The export files (PCA scores and eigenvalues), relative to the study folder.
    pub exports: Vec<String>,
}

/// `−log₁₀ p`.
fn neg_log10(p: f64) -> f64 {
    -p.log10()
}

/// The rows of a contrast's table (module docs, [`CONTRAST_COLUMNS`]).
fn contrast_rows(s: &Surface, t: &VertexTests) -> Vec<Vec<f64>> {
    let get = |m: &VertexMap, v: usize| -> [f64; 6] {
        [
            m.statistic[v],
            m.p[v],
            m.p_fwe[v],
            m.q[v],
            m.tfce.get(v).copied().unwrap_or(f64::NAN),
            m.p_tfce.get(v).copied().unwrap_or(f64::NAN),
        ]
    };
    (0..s.mean.len())
        .map(|v| {
            let mut r = vec![v as f64];
            r.extend(s.mean[v]);
            r.extend(s.normals[v]);
            r.extend(t.difference[v]);
            r.push(t.effect[v]);
            r.extend(get(&t.hotelling, v));
            r.extend(get(&t.normal, v));
            r.push(neg_log10(t.hotelling.p_fwe[v]));
            r.push(neg_log10(t.normal.p_fwe[v]));
            r
        })
        .collect()
}

/// The PCA exports: `pca_scores.csv` (a row per member: name, group, one score per mode) and
/// `pca_eigenvalues.csv` (a row per mode: eigenvalue, standard deviation, share, cumulated).
fn write_pca(
    out: &Path,
    names: &[String],
    groups: &[String],
    pca: &TangentPca,
    cumulative: &[f64],
) -> Result<Vec<String>, PipelineError> {
    let m = pca.eigenvalues.len();
    let mut csv = String::from("name,group");
    for j in 1..=m {
        csv.push_str(&format!(",mode_{j}"));
    }
    csv.push('\n');
    for ((nm, g), s) in names.iter().zip(groups).zip(&pca.scores) {
        csv.push_str(&crate::io::csv_field(nm));
        csv.push(',');
        csv.push_str(&crate::io::csv_field(g));
        for x in s {
            csv.push(',');
            csv.push_str(&num(*x));
        }
        csv.push('\n');
    }
    write_text(&out.join("pca_scores.csv"), &csv)?;
    let mut csv = String::from("mode,eigenvalue,std_dev,explained,cumulative\n");
    for (j, c) in cumulative.iter().enumerate().take(m) {
        csv.push_str(&format!(
            "{},{},{},{},{}\n",
            j + 1,
            num(pca.eigenvalues[j]),
            num(pca.std_devs[j]),
            num(pca.explained[j]),
            num(*c)
        ));
    }
    write_text(&out.join("pca_eigenvalues.csv"), &csv)?;
    Ok(vec!["pca_scores.csv".into(), "pca_eigenvalues.csv".into()])
}

/// The stage (module docs) over the good `members` with the overall mean pre-shape `mean`,
/// the group of every member `labels` (into `group_names`), the PCA, and the distances.
#[allow(clippy::too_many_arguments)]
pub(super) fn vertex_stage(
    out: &Path,
    opts: &StudyOptions,
    members: &Members,
    mean: &[[f64; 3]],
    labels: &[usize],
    group_names: &[String],
    pca: &TangentPca,
    cumulative: &[f64],
    distances: &[Vec<f64>],
) -> Result<VertexStatistics, PipelineError> {
    let names = members.names();
    let groups: Vec<String> = labels.iter().map(|&l| group_names[l].clone()).collect();
    let exports = write_pca(out, &names, &groups, pca, cumulative)?;
    let vt = opts.vertex_tests.unwrap_or_default();
    let (points, mean_at) =
        crate::kendall::procrustes_coordinates(&members.clouds, mean, opts.group, vt.scale)?;
    let mut surface = Surface::new(points, mean_at, members.k.faces().to_vec())?;
    // Local frames once, for every contrast and the models (each member's fit is its own).
    let tested =
        (opts.vertex_tests.is_some() && group_names.len() >= 2) || opts.covariates.is_some();
    if let (Some(r), true) = (vt.local_radius, tested) {
        surface = surface.localized(r)?;
    }
    let contrasts = match &opts.vertex_tests {
        Some(vo) => contrasts_of(out, &surface, labels, group_names, vo)?,
        None => Vec::new(),
    };
    let (model, adonis_tables) = match &opts.covariates {
        None => (None, None),
        Some(c) => {
            let design = design_of(&names, &groups, Some(c))?;
            let (m, ad) =
                super::model::covariate_model(out, opts, &design, &surface, pca, distances)?;
            (Some(m), Some(ad))
        }
    };
    let quality = match &opts.model_quality {
        Some(q) if names.len() >= 3 => Some(model_quality(&surface.points, q)?),
        _ => None,
    };
    Ok(VertexStatistics {
        surface,
        contrasts,
        model,
        adonis: adonis_tables,
        quality,
        exports,
    })
}

/// The two-sample tests of every pair of groups with at least 5 members between them, each
/// written to `vertex_tests/A_vs_B.csv` and `.npy`.
fn contrasts_of(
    out: &Path,
    surface: &Surface,
    labels: &[usize],
    group_names: &[String],
    vo: &crate::stats::VertexTestOptions,
) -> Result<Vec<Contrast>, PipelineError> {
    vo.validate()?;
    let dir = out.join("vertex_tests");
    let a = group_names.len();
    let mut contrasts = Vec::new();
    for ga in 0..a {
        for gb in ga + 1..a {
            let idx: Vec<usize> = (0..labels.len())
                .filter(|&i| labels[i] == ga || labels[i] == gb)
                .collect();
            if idx.len() < 5 {
                continue;
            }
            std::fs::create_dir_all(&dir).map_err(|error| crate::io::IoError::Io {
                path: dir.clone(),
                error,
            })?;
            let sub = Surface {
                points: idx.iter().map(|&i| surface.points[i].clone()).collect(),
                ..surface.clone()
            };
            let l: Vec<usize> = idx.iter().map(|&i| usize::from(labels[i] == gb)).collect();
            let tests = tests_of(&sub, &l, vo)?;
            let stem = format!(
                "vertex_tests/{}_vs_{}",
                file_stem(&group_names[ga]),
                file_stem(&group_names[gb])
            );
            let cols: Vec<String> = CONTRAST_COLUMNS.iter().map(|c| c.to_string()).collect();
            let files = write_table(out, &stem, &cols, &contrast_rows(surface, &tests), true)?;
            contrasts.push(Contrast {
                groups: [group_names[ga].clone(), group_names[gb].clone()],
                tests,
                files: [files[0].clone(), files[1].clone()],
            });
        }
    }
    Ok(contrasts)
}

/// One statistic of a contrast in `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct MapSummary {
    /// What it is.
    pub statistic: String,
    /// Its largest value (of `|t|` for t).
    pub max: f64,
    /// The smallest family-wise p-value.
    pub min_p_fwe: f64,
    /// Vertices with `p_fwe ≤ alpha`.
    pub flagged_fwe: usize,
    /// Vertices with `q ≤ alpha`.
    pub flagged_q: usize,
    /// Vertices with TFCE `p ≤ alpha`.
    pub flagged_tfce: usize,
}

/// One contrast in `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct ContrastSummary {
    /// The groups (a, b); effects are b − a.
    pub groups: [String; 2],
    /// Their sizes.
    pub sizes: [usize; 2],
    /// The per-vertex table (CSV with a header) and the same as `.npy` (`#V by columns`).
    pub files: [String; 2],
    /// The columns of both files.
    pub columns: Vec<String>,
    /// Hotelling's T².
    pub hotelling: MapSummary,
    /// The normal displacement's t.
    pub normal: MapSummary,
    /// The largest `|effect|` (input units).
    pub max_abs_effect: f64,
    /// Vertices with a singular scatter.
    pub degenerate: usize,
}

/// The linear model in `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct ModelSummary {
    /// The tested term.
    pub term: String,
    /// The nuisance terms.
    pub nuisance: Vec<String>,
    /// t (one column) or F.
    pub statistic: String,
    /// The term's degrees of freedom and the residual's.
    pub df: [usize; 2],
    /// Vertices with `p_fwe ≤ alpha` and with `q ≤ alpha`.
    pub vertices_flagged: [usize; 2],
    /// The modes' statistics, uncorrected and family-wise p-values.
    pub modes: Vec<[f64; 3]>,
    /// The files.
    pub files: Vec<String>,
}

/// `vertex_tests` in `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct VertexTestsSummary {
    /// How the members were aligned, in words.
    pub alignment: String,
    /// The statistics, in words.
    pub statistics: String,
    /// Permutations, seed and level.
    pub permutations: usize,
    /// Seed.
    pub seed: u64,
    /// The level of the flagged counts.
    pub alpha: f64,
    /// The TFCE exponents `[H, E]`, if any.
    pub tfce: Option<[f64; 2]>,
    /// The radius of the local frames in √area (`None`: the global frame).
    pub local_radius: Option<f64>,
    /// Every pair of groups.
    pub contrasts: Vec<ContrastSummary>,
    /// With covariates: the model of the tested term.
    pub model: Option<ModelSummary>,
    /// With covariates: PERMANOVA of every term, sequential then marginal.
    pub adonis: Vec<Adonis>,
    /// The PCA exports.
    pub exports: Vec<String>,
}

/// The summary of the stage.
pub(super) fn summarize(opts: &StudyOptions, v: &VertexStatistics) -> VertexTestsSummary {
    let vt = opts.vertex_tests.unwrap_or_default();
    let map = |m: &VertexMap, what: &str| MapSummary {
        statistic: what.into(),
        max: m.statistic.iter().fold(0.0f64, |a, &x| a.max(x.abs())),
        min_p_fwe: m.p_fwe.iter().fold(1.0f64, |a, &x| a.min(x)),
        flagged_fwe: m.flagged_fwe,
        flagged_q: m.flagged_q,
        flagged_tfce: m.flagged_tfce,
    };
    VertexTestsSummary {
        alignment: format!(
            "every member's pre-shape aligned onto the Karcher mean's by orthogonal Procrustes in {}, {}{}",
            opts.group,
            if vt.scale {
                "scaled to the members' mean centroid size (shape)"
            } else {
                "at its own centroid size (form)"
            },
            match vt.local_radius {
                Some(r) => format!(
                    "; then at every vertex in its local frame: the rigid fit of its geodesic neighbourhood of radius {r} √area onto the mean's"
                ),
                None => String::new(),
            }
        ),
        statistics: "Hotelling's T² of the 3-D displacement and Student's t of the displacement along the mean's normal; permutation p, max-statistic family-wise p, Benjamini–Hochberg q, TFCE".into(),
        permutations: vt.permutations,
        seed: vt.seed,
        alpha: vt.alpha,
        tfce: vt.tfce.map(|t| [t.h, t.e]),
        local_radius: vt.local_radius,
        contrasts: v
            .contrasts
            .iter()
            .map(|c| ContrastSummary {
                groups: c.groups.clone(),
                sizes: c.tests.sizes,
                files: c.files.clone(),
                columns: CONTRAST_COLUMNS.iter().map(|s| s.to_string()).collect(),
                hotelling: map(&c.tests.hotelling, "T²"),
                normal: map(&c.tests.normal, "t"),
                max_abs_effect: c.tests.effect.iter().fold(0.0f64, |a, &x| a.max(x.abs())),
                degenerate: c.tests.degenerate.len(),
            })
            .collect(),
        model: v.model.as_ref().map(|m| ModelSummary {
            term: m.vertices.term.clone(),
            nuisance: m.nuisance.clone(),
            statistic: if m.vertices.is_t { "t".into() } else { "F".into() },
            df: [m.vertices.df_term, m.vertices.df_residual],
            vertices_flagged: [m.vertices.flagged_fwe, m.vertices.flagged_q],
            modes: m.modes.as_ref().map_or(Vec::new(), |md| {
                (0..md.responses)
                    .map(|j| [md.statistic[j], md.p[j], md.p_fwe[j]])
                    .collect()
            }),
            files: m.files.clone(),
        }),
        adonis: v.adonis.clone().map_or(Vec::new(), |a| a.to_vec()),
        exports: v.exports.clone(),
    }
}

/// Linear interpolation between colour stops (`t ∈ [0, 1]`, clamped; NaN at the first stop).
fn stops(t: f64, c: &[[f64; 3]]) -> [u8; 3] {
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = t * (c.len() - 1) as f64;
    let i = (x.floor() as usize).min(c.len() - 2);
    let f = x - i as f64;
    [0, 1, 2].map(|k| (c[i][k] + f * (c[i + 1][k] - c[i][k])).round() as u8)
}

/// The colour of `−log₁₀ p` scaled to `t ∈ [0, 1]`: light grey (not significant) through
/// yellow and orange to dark red.
pub(super) fn p_colour(t: f64) -> [u8; 3] {
    stops(
        t,
        &[
            [235.0, 235.0, 235.0],
            [254.0, 224.0, 139.0],
            [244.0, 109.0, 67.0],
            [165.0, 0.0, 38.0],
        ],
    )
}

/// The colour of an effect scaled to `t ∈ [0, 1]` (0.5 = none): blue (b inside a), white, red
/// (b outside a).
pub(super) fn effect_colour(t: f64) -> [u8; 3] {
    stops(
        if t.is_finite() { t } else { 0.5 },
        &[
            [33.0, 102.0, 172.0],
            [255.0, 255.0, 255.0],
            [178.0, 24.0, 43.0],
        ],
    )
}

/// A per-vertex colouring of K for the viewer: its name, one colour per K point and the range
/// in words.
pub(super) struct Coloring {
    /// The menu entry.
    pub label: String,
    /// One colour per K point.
    pub colors: Vec<[u8; 3]>,
    /// What the colours mean.
    pub legend: String,
}

/// The viewer's colourings of every contrast (−log₁₀ p_FWE of T² and of t, the effect) and
/// of the covariate model (−log₁₀ p_FWE of the term), on the scales of the pictures.
pub(super) fn colorings(v: &VertexStatistics) -> Vec<Coloring> {
    let mut out = Vec::new();
    let nlp = |p: &[f64], top: f64| -> Vec<[u8; 3]> {
        p.iter().map(|&x| p_colour(-x.log10() / top)).collect()
    };
    for c in &v.contrasts {
        let t = &c.tests;
        let pair = format!("{} vs {}", c.groups[0], c.groups[1]);
        let top = ((1 + t.permutations) as f64).log10();
        out.push(Coloring {
            label: format!("−log10 p_FWE, T² ({pair})"),
            colors: nlp(&t.hotelling.p_fwe, top),
            legend: format!(
                "grey 0 to dark red {top:.2} (p = 1/(1 + permutations)); p = 0.05 at 1.30"
            ),
        });
        out.push(Coloring {
            label: format!("−log10 p_FWE, normal t ({pair})"),
            colors: nlp(&t.normal.p_fwe, top),
            legend: format!("grey 0 to dark red {top:.2}; p = 0.05 at 1.30"),
        });
        let emax = t
            .effect
            .iter()
            .fold(0.0f64, |a, x| a.max(x.abs()))
            .max(f64::MIN_POSITIVE);
        out.push(Coloring {
            label: format!("effect {} − {}", c.groups[1], c.groups[0]),
            colors: t
                .effect
                .iter()
                .map(|&e| effect_colour(0.5 + 0.5 * e / emax))
                .collect(),
            legend: format!(
                "normal displacement of {} against {}: blue −{emax:.4} (inside), white 0, red +{emax:.4} (outside), input units",
                c.groups[1], c.groups[0]
            ),
        });
    }
    if let Some(m) = &v.model {
        let top = ((1 + m.vertices.permutations) as f64).log10();
        out.push(Coloring {
            label: format!("−log10 p_FWE, {} (covariates)", m.vertices.term),
            colors: nlp(&m.vertices.p_fwe, top),
            legend: format!(
                "the term {} after {}: grey 0 to dark red {top:.2}",
                m.vertices.term,
                if m.nuisance.is_empty() {
                    "the intercept".to_string()
                } else {
                    m.nuisance.join(", ")
                }
            ),
        });
    }
    out
}
