//! The report of an ablation: `results.csv`, `results.json`, `results.md`, `convergence.csv`,
//! one `convergence_<mesh>.png` per mesh, `summary.png` and, with remesh scores, one
//! `remesh_min_angle_<mesh>.png` and one `pareto_<mesh>.png` per mesh (the Pareto front over log²
//! energy, remesh Hausdorff and share of remesh slivers, also tabulated in `results.md`, see
//! [`crate::param::pareto`]). Every file is written atomically.

use super::ablation::{guard_name, remesh_terms_name, Ablation, AblationRow};
use super::PipelineError;
use crate::io::atomic::write_atomic;
use crate::io::IoError;
use crate::param::pareto::{self, Labelled};
use crate::param::{Energy, LevelStats};
use crate::plot::{self, BarChart, LineChart, LineSeries, Panel};
use serde::Serialize;
use std::io::Write;
use std::path::Path;

/// Writes `value` as pretty JSON (floats in their shortest round-trip form), atomically.
pub(crate) fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<(), IoError> {
    let text = serde_json::to_string_pretty(value).map_err(|e| IoError::Format {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    write_atomic(path, |w| {
        w.write_all(text.as_bytes())?;
        w.write_all(b"\n")
    })
}

impl Ablation {
    /// Writes the report into `dir` (created if missing); returns the names of the PNGs written.
    pub fn write_report(&self, dir: &Path) -> Result<Vec<String>, PipelineError> {
        std::fs::create_dir_all(dir).map_err(|error| IoError::Io {
            path: dir.to_path_buf(),
            error,
        })?;
        let names: Vec<&str> = Energy::ALL.iter().map(|e| e.name()).collect();
        write_atomic(&dir.join("results.csv"), |w| {
            write!(w, "mesh,vertices,energy,flatten,guard,remesh_terms,status,error,flips,cover_degree,l2_efficiency,mean_angle_distortion,mean_abs_log_area_ratio,max_anisotropy,time_s")?;
            for n in &names {
                write!(w, ",E_{n}")?;
            }
            if self.options.remesh_level.is_some() {
                write!(w, ",remesh_level,remesh_hausdorff_rel,remesh_mean_min_angle_deg,remesh_below_5deg_percent,remesh_below_10deg_percent,remesh_above_45deg_percent,remesh_mean_aspect_ratio")?;
            }
            writeln!(w)?;
            for r in &self.rows {
                let Some(m) = &r.metrics else {
                    // A failed combination: its keys and error, the measures empty.
                    writeln!(
                        w,
                        "{},{},{},{},{},{},failed,{}{}",
                        r.mesh,
                        r.vertices,
                        r.energy_name.name(),
                        r.flatten.name(),
                        guard_name(r.max_anisotropy_threshold),
                        remesh_terms_name(r.remesh_terms),
                        r.error.as_deref().unwrap_or(""),
                        ",".repeat(
                            7 + names.len()
                                + if self.options.remesh_level.is_some() {
                                    7
                                } else {
                                    0
                                }
                        )
                    )?;
                    continue;
                };
                write!(
                    w,
                    "{},{},{},{},{},{},ok,,{},{:?},{:?},{:?},{:?},{:?},{:?}",
                    r.mesh,
                    r.vertices,
                    r.energy_name.name(),
                    r.flatten.name(),
                    guard_name(r.max_anisotropy_threshold),
                    remesh_terms_name(r.remesh_terms),
                    m.flips,
                    m.cover_degree,
                    m.l2_efficiency,
                    m.mean_angle_distortion,
                    m.mean_abs_log_area_ratio,
                    m.max_anisotropy,
                    r.time_s
                )?;
                for n in &names {
                    write!(w, ",{:?}", m.energies[*n])?;
                }
                if let Some(q) = &r.remesh {
                    write!(
                        w,
                        ",{},{:?},{:?},{:?},{:?},{:?},{:?}",
                        q.level,
                        q.hausdorff_rel,
                        q.mean_min_angle_deg,
                        q.below_5deg_percent,
                        q.below_10deg_percent,
                        q.above_45deg_percent,
                        q.mean_aspect_ratio
                    )?;
                }
                writeln!(w)?;
            }
            Ok(())
        })?;
        write_json(&dir.join("results.json"), &self.rows)?;
        let fronts = self.pareto_fronts();
        write_atomic(&dir.join("results.md"), |w| {
            write!(
                w,
                "| mesh | minimized | flatten | guard | remesh terms | flips | l2 eff | max Γ/γ | time s |"
            )?;
            for n in &names {
                write!(w, " E {n} |")?;
            }
            let extra = if self.options.remesh_level.is_some() {
                write!(
                    w,
                    " remesh Hausdorff % | min angle mean | < 5° % | < 10° % | ≥ 45° % | mean R/2r |"
                )?;
                6
            } else {
                0
            };
            writeln!(w)?;
            writeln!(w, "|{}", "---|".repeat(9 + names.len() + extra))?;
            for r in &self.rows {
                let Some(m) = &r.metrics else {
                    writeln!(
                        w,
                        "| {} | {} | {} | {} | {} | failed: {} |{}",
                        r.mesh,
                        r.energy_name.name(),
                        r.flatten.name(),
                        guard_name(r.max_anisotropy_threshold),
                        remesh_terms_name(r.remesh_terms),
                        r.error.as_deref().unwrap_or("").replace('|', "/"),
                        " |".repeat(3 + names.len() + extra)
                    )?;
                    continue;
                };
                write!(
                    w,
                    "| {} | {} | {} | {} | {} | {} | {:.4} | {:.1} | {:.2} |",
                    r.mesh,
                    r.energy_name.name(),
                    r.flatten.name(),
                    guard_name(r.max_anisotropy_threshold),
                    remesh_terms_name(r.remesh_terms),
                    m.flips,
                    m.l2_efficiency,
                    m.max_anisotropy,
                    r.time_s
                )?;
                for n in &names {
                    write!(w, " {:.4} |", m.energies[*n])?;
                }
                if let Some(q) = &r.remesh {
                    write!(
                        w,
                        " {:.3} | {:.1}° | {:.2} | {:.1} | {:.1} | {:.2} |",
                        100.0 * q.hausdorff_rel,
                        q.mean_min_angle_deg,
                        q.below_5deg_percent,
                        q.below_10deg_percent,
                        q.above_45deg_percent,
                        q.mean_aspect_ratio
                    )?;
                }
                writeln!(w)?;
            }
            for (mesh, _, items, front) in &fronts {
                pareto::write_markdown(w, mesh, items, front)?;
            }
            Ok(())
        })?;
        write_atomic(&dir.join("convergence.csv"), |w| {
            writeln!(
                w,
                "mesh,energy,flatten,guard,remesh_terms,level_vertices,sweep,objective"
            )?;
            for r in &self.rows {
                for l in &r.levels {
                    for (k, e) in l.history.iter().enumerate() {
                        writeln!(
                            w,
                            "{},{},{},{},{},{},{},{:?}",
                            r.mesh,
                            r.energy_name.name(),
                            r.flatten.name(),
                            guard_name(r.max_anisotropy_threshold),
                            remesh_terms_name(r.remesh_terms),
                            l.vertices,
                            k,
                            e
                        )?;
                    }
                }
            }
            Ok(())
        })?;
        // Plots show the successful runs only (a failed one has no curve and no measures).
        let ok: Vec<&AblationRow> = self.rows.iter().filter(|r| r.metrics.is_some()).collect();
        let mut pngs = if ok.is_empty() {
            Vec::new()
        } else {
            // Colours by energy × flattening and dashes by guard only with one remesh setting.
            let styles = if self.options.remesh_terms.len() > 1 {
                usize::MAX
            } else {
                self.options.guards.len()
            };
            write_plots(dir, &ok, styles)?
        };
        if self.options.remesh_level.is_some() && !ok.is_empty() {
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

    /// Per mesh with remesh scores: its name, its short file name, its scored rows as
    /// [`Labelled`] results and the indices of their Pareto front ([`pareto::pareto_front`]).
    pub fn pareto_fronts(&self) -> Vec<(String, String, Vec<Labelled>, Vec<usize>)> {
        let mut meshes: Vec<&str> = Vec::new();
        for r in self.rows.iter().filter(|r| r.tradeoff().is_some()) {
            if !meshes.contains(&r.mesh.as_str()) {
                meshes.push(&r.mesh);
            }
        }
        let short = short_names(&meshes);
        meshes
            .iter()
            .zip(short)
            .map(|(&mesh, name)| {
                let items: Vec<Labelled> = self
                    .rows
                    .iter()
                    .filter(|r| r.mesh == mesh)
                    .filter_map(|r| {
                        Some(Labelled {
                            label: r.label(),
                            tradeoff: r.tradeoff()?,
                            is_default: r.is_default(),
                        })
                    })
                    .collect();
                let points: Vec<_> = items.iter().map(|i| i.tradeoff).collect();
                let front = pareto::pareto_front(&points);
                (mesh.to_string(), name, items, front)
            })
            .collect()
    }
}

/// File-name-safe short name of each mesh path (its stem, non-alphanumerics as `_`), made
/// unique by a numeric suffix when two inputs share a stem.
fn short_names(paths: &[&str]) -> Vec<String> {
    let stems: Vec<String> = paths
        .iter()
        .map(|p| {
            let stem = Path::new(p)
                .file_stem()
                .map_or_else(|| "mesh".into(), |s| s.to_string_lossy().into_owned());
            stem.chars()
                .map(|c| {
                    if c.is_ascii_alphanumeric() || c == '-' {
                        c
                    } else {
                        '_'
                    }
                })
                .collect()
        })
        .collect();
    stems
        .iter()
        .enumerate()
        .map(|(i, s)| {
            if stems.iter().filter(|t| *t == s).count() > 1 {
                format!("{s}_{}", i + 1)
            } else {
                s.clone()
            }
        })
        .collect()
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

/// Writes convergence_<mesh>.png per mesh and summary.png; returns the file names.
fn write_plots(
    out: &Path,
    rows: &[&AblationRow],
    n_guards: usize,
) -> Result<Vec<String>, PipelineError> {
    let mut meshes: Vec<&str> = Vec::new();
    for r in rows {
        if !meshes.contains(&r.mesh.as_str()) {
            meshes.push(&r.mesh);
        }
    }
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
    let mut meshes: Vec<&str> = Vec::new();
    for r in rows {
        if !meshes.contains(&r.mesh.as_str()) {
            meshes.push(&r.mesh);
        }
    }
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
