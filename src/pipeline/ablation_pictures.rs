//! The pictures of an ablation's report (with the `pictures` feature): one
//! `convergence_<mesh>.png` per mesh, `summary.png` and, with remesh scores, one
//! `remesh_min_angle_<mesh>.png` and one `pareto_<mesh>.png` per mesh. Without the feature the
//! report has its tables only.

use super::ablation::{Ablation, AblationRow};
use super::files::short_names;
use super::PipelineError;
use crate::param::pareto::{self, Labelled};
use crate::param::{Energy, LevelStats};
use crate::plot::{self, BarChart, LineChart, LineSeries, Panel};
use std::path::Path;

/// Writes the report's pictures into `dir` (the successful runs only: a failed one has no curve
/// and no measures); returns their file names.
pub(super) fn write_pictures(
    ab: &Ablation,
    dir: &Path,
    fronts: &[(String, String, Vec<Labelled>, Vec<usize>)],
) -> Result<Vec<String>, PipelineError> {
    // Plots show the successful runs only (a failed one has no curve and no measures).
    let ok: Vec<&AblationRow> = ab.rows.iter().filter(|r| r.metrics.is_some()).collect();
    let mut pngs = if ok.is_empty() {
        Vec::new()
    } else {
        // Colours by energy × flattening and dashes by guard only with one remesh setting.
        let styles = if ab.options.remesh_terms.len() > 1 {
            usize::MAX
        } else {
            ab.options.guards.len()
        };
        write_plots(dir, &ok, styles)?
    };
    if ab.options.remesh_level.is_some() && !ok.is_empty() {
        pngs.extend(write_remesh_histograms(dir, &ok)?);
    }
    for (mesh, name, items, front) in fronts.iter().filter(|f| !f.2.is_empty()) {
        let [h, s] = pareto::charts(mesh, items, front);
        let file = format!("pareto_{name}.png");
        plot::write_row_png(
            &dir.join(&file),
            &[Panel::Scatter(&h), Panel::Scatter(&s)],
            1600,
            650,
        )?;
        pngs.push(file);
    }
    Ok(pngs)
}

/// Convergence curve of one run: (cumulative sweep, objective ÷ final objective) and the index
/// of the first point of each level. A level's first entry shares its x with the previous
/// level's last one, so the vertical step there is what the insertions changed.
fn curve(levels: &[LevelStats]) -> (Vec<(f64, f64)>, Vec<usize>) {
    let last = levels
        .iter()
        .rev()
        .find_map(|l| l.history.last().copied())
        .unwrap_or(f64::NAN);
    let (mut points, mut starts, mut sweep) = (Vec::new(), Vec::new(), 0usize);
    for l in levels.iter().filter(|l| !l.history.is_empty()) {
        starts.push(points.len());
        for (k, &e) in l.history.iter().enumerate() {
            points.push(((sweep + k) as f64, e / last));
        }
        sweep += l.history.len() - 1;
    }
    (points, starts)
}

/// The meshes of `rows`, each once, in the order of their first row.
fn distinct_meshes<'a>(rows: &[&'a AblationRow]) -> Vec<&'a str> {
    let mut meshes: Vec<&str> = Vec::new();
    for r in rows {
        if !meshes.contains(&r.mesh.as_str()) {
            meshes.push(&r.mesh);
        }
    }
    meshes
}

/// Writes convergence_<mesh>.png per mesh and summary.png; returns the file names.
fn write_plots(
    out: &Path,
    rows: &[&AblationRow],
    n_guards: usize,
) -> Result<Vec<String>, PipelineError> {
    let meshes = distinct_meshes(rows);
    let short = short_names(&meshes);
    let label = |r: &AblationRow| r.label();
    let mut written = Vec::new();
    for (mesh, name) in meshes.iter().zip(&short) {
        let runs: Vec<&AblationRow> = rows.iter().copied().filter(|r| r.mesh == *mesh).collect();
        let mut chart = LineChart::new(format!("Convergence: {mesh}"));
        chart.x_label = "sweeps, cumulative over levels (dot: a level starts)".into();
        chart.y_label = "objective / its final value".into();
        // The same guards run for every energy × flattening, so with one or two guards a
        // colour is an energy × flattening and a dash the second guard (`none` by default).
        let mut pairs: Vec<(Energy, crate::param::Flatten)> = Vec::new();
        let mut guards: Vec<Option<f64>> = Vec::new();
        for (i, r) in runs.iter().enumerate() {
            let (points, markers) = curve(&r.levels);
            let mut s = LineSeries::new(label(r), points);
            s.markers = markers;
            let pair = (r.energy_name, r.flatten);
            if !pairs.contains(&pair) {
                pairs.push(pair);
            }
            if !guards.contains(&r.max_anisotropy_threshold) {
                guards.push(r.max_anisotropy_threshold);
            }
            if n_guards <= 2 {
                let p = pairs.iter().position(|q| *q == pair).unwrap_or(0);
                s.color = Some(plot::palette(p));
                s.dashed = guards.first() != Some(&r.max_anisotropy_threshold);
            } else {
                s.color = Some(plot::palette(i));
            }
            chart.series.push(s);
        }
        // A log axis shows the early decay and the final approach alike; it needs every ratio
        // positive, which a zero final objective would break.
        chart.log_y = chart
            .series
            .iter()
            .all(|s| s.points.iter().all(|p| p.1 > 0.0 && p.1.is_finite()));
        let file = format!("convergence_{name}.png");
        chart.write_png(&out.join(&file), 1200, 800)?;
        written.push(file);
    }

    let combos: Vec<String> = {
        let mut c: Vec<String> = Vec::new();
        for r in rows {
            if !c.contains(&label(r)) {
                c.push(label(r));
            }
        }
        c
    };
    let value = |mesh: &str, combo: &str, f: &dyn Fn(&AblationRow) -> f64| {
        rows.iter()
            .find(|r| r.mesh == mesh && label(r) == combo)
            .map_or(0.0, |r| f(r))
    };
    let per_mesh = |f: &dyn Fn(&AblationRow) -> f64| -> Vec<Vec<f64>> {
        meshes
            .iter()
            .map(|m| combos.iter().map(|c| value(m, c, f)).collect())
            .collect()
    };
    let log2 = per_mesh(&|r| {
        r.metrics
            .as_ref()
            .and_then(|m| m.energies.get("log2").copied())
            .unwrap_or(f64::NAN)
    });
    let aniso = per_mesh(&|r| r.metrics.as_ref().map_or(f64::NAN, |m| m.max_anisotropy));
    let cats: Vec<&str> = combos.iter().map(String::as_str).collect();
    let series = |v: &[Vec<f64>]| -> Vec<(String, Vec<f64>)> {
        short.iter().cloned().zip(v.iter().cloned()).collect()
    };
    let make = |title: &str, y: &str, v: &[Vec<f64>]| {
        let s = series(v);
        let refs: Vec<(&str, &[f64])> = s.iter().map(|(n, v)| (n.as_str(), v.as_slice())).collect();
        let mut c = BarChart::categories(title, &cats, &refs);
        c.y_label = y.into();
        c
    };
    let e = make("Final log2 energy (every map scored)", "log2 energy", &log2);
    let g = make("Max anisotropy Γ/γ", "max Γ/γ", &aniso);
    let width = (600 + 60 * combos.len() as u32).clamp(1000, 4000);
    plot::write_row_png(
        &out.join("summary.png"),
        &[Panel::Bars(&e), Panel::Bars(&g)],
        width,
        700,
    )?;
    written.push("summary.png".into());
    Ok(written)
}

/// One `remesh_min_angle_<mesh>.png` per mesh: the min-angle histogram of the remesh over K of
/// every successful combination (percent of triangles per 5° bin).
fn write_remesh_histograms(
    out: &Path,
    rows: &[&AblationRow],
) -> Result<Vec<String>, PipelineError> {
    let meshes = distinct_meshes(rows);
    let short = short_names(&meshes);
    let edges: Vec<f64> = (0..=12).map(|i| 5.0 * i as f64).collect();
    let mut written = Vec::new();
    for (mesh, name) in meshes.iter().zip(&short) {
        let series: Vec<(String, &[f64])> = rows
            .iter()
            .filter(|r| r.mesh == *mesh)
            .filter_map(|r| {
                r.remesh
                    .as_ref()
                    .map(|q| (r.label(), q.min_angle_hist_percent.as_slice()))
            })
            .collect();
        if series.is_empty() {
            continue;
        }
        let refs: Vec<(&str, &[f64])> = series.iter().map(|(n, v)| (n.as_str(), *v)).collect();
        let level = rows
            .iter()
            .find_map(|r| r.remesh.as_ref().map(|q| q.level))
            .unwrap_or(0);
        let mut chart = crate::plot::bars::BarChart::histogram(
            format!("{mesh}: min angle of the remesh over K level {level}"),
            &edges,
            &refs,
        );
        chart.x_label = "smallest angle of the triangle (degrees)".into();
        chart.y_label = "% of triangles".into();
        let file = format!("remesh_min_angle_{name}.png");
        chart.write_png(&out.join(&file), 1200, 600)?;
        written.push(file);
    }
    Ok(written)
}
