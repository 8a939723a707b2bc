//! `sphereshape ablate MESH... --energies E,... --flatten F,... --guards G,... -o DIR`: every
//! combination on every mesh, each result scored under every energy.
//!
//! A combination that fails (a mesh that does not load or is not genus 0, an option out of range,
//! a parametrization error) becomes a row with `status = failed` and its error message; the other
//! rows, tables and plots are still written. Exit code: 0 when at least one combination succeeded
//! (and no map has a flip), 1 when a successful map has a flip (cannot happen by construction; a
//! tripwire), 2 when every combination failed.

use anyhow::{Context, Result};
use serde::Serialize;
use sphereshape::io::atomic::write_atomic;
use sphereshape::mesh::Mesh;
use sphereshape::param::{parametrize, Energy, Flatten, LevelStats, MapMetrics, ParamOptions};
use sphereshape::plot::{self, BarChart, LineChart, LineSeries, Panel};
use sphereshape::remesh::{quality_report, remesh_with, NormalSource, ParametrizedSurface};
use sphereshape::sphere::icosphere;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Arguments of `ablate`.
#[derive(clap::Args)]
pub struct Args {
    /// Input meshes (closed genus-0 surfaces).
    #[arg(required = true)]
    meshes: Vec<PathBuf>,
    /// Energies to minimize, comma-separated.
    #[arg(
        long,
        default_value = "log2,stretch,stretch6,symmetric_dirichlet,conformal"
    )]
    energies: String,
    /// Flattenings, comma-separated (exp, chord).
    #[arg(long, default_value = "exp,chord")]
    flatten: String,
    /// Sliver-guard thresholds on Γ/γ, comma-separated; `none` for the pure energy.
    #[arg(long, default_value = "50,none")]
    guards: String,
    /// Output folder: results.csv, results.json, results.md, convergence.csv, one
    /// convergence_<mesh>.png per mesh (objective ÷ its final value, log scale, against
    /// cumulative sweeps; one line per combination, a dot where each level starts) and
    /// summary.png (final log2 energy and max Γ/γ per combination, one bar per mesh).
    #[arg(short = 'o', long)]
    out: PathBuf,
    /// Also remesh every result over the icosphere K of this level and score the remesh
    /// (Hausdorff / bbox diagonal, min-angle statistics, aspect ratio): extra columns in the
    /// tables and one remesh_min_angle_<mesh>.png per mesh (min-angle histogram per
    /// combination). Shows how the energy shapes the triangles a common K pulls back.
    #[arg(long, value_parser = clap::value_parser!(u32).range(0..=7))]
    remesh_level: Option<u32>,
}

/// Triangle quality of one result remeshed over K.
#[derive(Serialize)]
struct RemeshScore {
    level: u32,
    hausdorff_rel: f64,
    mean_min_angle_deg: f64,
    /// Percent of remesh triangles with a min angle below 10°.
    below_10deg_percent: f64,
    /// Percent of remesh triangles with a min angle of at least 45°.
    above_45deg_percent: f64,
    mean_aspect_ratio: f64,
    /// Percent of triangles per 5° min-angle bin (0–5°, …, 55–60°).
    min_angle_hist_percent: Vec<f64>,
}

fn remesh_score(mesh: &Mesh, sphere: &[[f64; 3]], k: &Mesh, level: u32) -> Result<RemeshScore> {
    let ps = ParametrizedSurface::new(mesh.clone(), &mesh.with_positions(sphere.to_vec())?)?;
    let r = remesh_with(&ps, k, NormalSource::Vertex)?;
    let q = quality_report(mesh, &r.mesh);
    let t = &q.remesh_quality;
    let pct: Vec<f64> = t
        .min_angle_hist
        .iter()
        .map(|&c| 100.0 * c as f64 / t.triangles.max(1) as f64)
        .collect();
    let bins = &t.min_angle_bins_deg;
    let sum_where = |keep: &dyn Fn(f64, f64) -> bool| -> f64 {
        pct.iter()
            .enumerate()
            .filter(|(i, _)| keep(bins[*i], bins[*i + 1]))
            .map(|(_, p)| p)
            .sum()
    };
    Ok(RemeshScore {
        level,
        hausdorff_rel: q.hausdorff_rel,
        mean_min_angle_deg: t.mean_min_angle_deg,
        below_10deg_percent: sum_where(&|_, hi| hi <= 10.0),
        above_45deg_percent: sum_where(&|lo, _| lo >= 45.0),
        mean_aspect_ratio: t.mean_aspect_ratio,
        min_angle_hist_percent: pct,
    })
}

#[derive(Serialize)]
struct Row {
    mesh: String,
    vertices: usize,
    energy_name: &'static str,
    flatten: &'static str,
    max_anisotropy_threshold: Option<f64>,
    /// `ok` or `failed`.
    status: &'static str,
    /// The error of a failed combination (with its causes), else absent.
    #[serde(skip_serializing_if = "Option::is_none")]
    error: Option<String>,
    /// The map's measures (absent for a failed combination).
    #[serde(flatten)]
    metrics: Option<MapMetrics>,
    time_s: f64,
    levels: Vec<LevelStats>,
    /// Quality of the result remeshed over K (with `--remesh-level`).
    #[serde(skip_serializing_if = "Option::is_none")]
    remesh: Option<RemeshScore>,
}

/// One line of an error and its causes (`a: b: c`), for tables and CSV (commas become `;`).
fn one_line(e: &anyhow::Error) -> String {
    format!("{e:#}")
        .replace(['\n', '\r'], " ")
        .replace(',', ";")
}

fn list<T>(s: &str, parse: impl Fn(&str) -> Option<T>, what: &str) -> Result<Vec<T>> {
    s.split(',')
        .map(|x| parse(x.trim()).with_context(|| format!("unknown {what} `{x}`")))
        .collect()
}

pub fn run(a: Args) -> Result<ExitCode> {
    let energies = list(&a.energies, Energy::from_name, "energy")?;
    let flattens = list(&a.flatten, Flatten::from_name, "flattening")?;
    let guards = list(
        &a.guards,
        |g| {
            if g == "none" {
                Some(None)
            } else {
                g.parse::<f64>().ok().map(Some)
            }
        },
        "guard",
    )?;
    std::fs::create_dir_all(&a.out)?;
    let k = a.remesh_level.map(icosphere).transpose()?;
    let total = a.meshes.len() * energies.len() * flattens.len() * guards.len();
    let pb = super::progress_bar(total as u64, "runs");
    let mut rows = Vec::with_capacity(total);
    let mut flips = 0;
    for path in &a.meshes {
        let loaded = super::load_mesh(path);
        for &energy in &energies {
            for &flatten in &flattens {
                for &guard in &guards {
                    let opts = ParamOptions {
                        energy,
                        flatten,
                        max_anisotropy: guard,
                        ..Default::default()
                    };
                    let run = loaded
                        .as_ref()
                        .map_err(|e| anyhow::anyhow!("{e:#}"))
                        .and_then(|mesh| {
                            parametrize(mesh, &opts, &mut |_, _| {}).map_err(anyhow::Error::from)
                        })
                        .with_context(|| {
                            format!(
                                "{} with {}/{}",
                                path.display(),
                                energy.name(),
                                flatten.name()
                            )
                        });
                    let vertices = loaded.as_ref().map_or(0, |m| m.num_vertices());
                    let row = Row {
                        mesh: path.display().to_string(),
                        vertices,
                        energy_name: energy.name(),
                        flatten: flatten.name(),
                        max_anisotropy_threshold: guard,
                        status: "ok",
                        error: None,
                        metrics: None,
                        time_s: f64::NAN,
                        levels: Vec::new(),
                        remesh: None,
                    };
                    rows.push(match run {
                        Ok(r) => {
                            flips += r.metrics.flips;
                            let remesh = match (&k, &loaded, a.remesh_level) {
                                (Some(k), Ok(mesh), Some(level)) => {
                                    // A map that cannot be remeshed (it would have to be
                                    // non-bijective) keeps its row, without remesh columns.
                                    match remesh_score(mesh, &r.sphere, k, level) {
                                        Ok(q) => Some(q),
                                        Err(e) => {
                                            pb.suspend(|| {
                                                eprintln!(
                                                    "sphereshape: ablate: remesh of {} failed: {e:#}",
                                                    path.display()
                                                )
                                            });
                                            None
                                        }
                                    }
                                }
                                _ => None,
                            };
                            Row {
                                metrics: Some(r.metrics),
                                time_s: r.time_s,
                                levels: r.levels,
                                remesh,
                                ..row
                            }
                        }
                        Err(e) => {
                            pb.suspend(|| eprintln!("sphereshape: ablate: failed: {e:#}"));
                            Row {
                                status: "failed",
                                error: Some(one_line(&e)),
                                ..row
                            }
                        }
                    });
                    pb.inc(1);
                }
            }
        }
    }
    pb.finish_and_clear();
    let names: Vec<&str> = Energy::ALL.iter().map(|e| e.name()).collect();
    let guard_str = |g: Option<f64>| g.map_or("none".to_string(), |t| t.to_string());
    write_atomic(&a.out.join("results.csv"), |w| {
        write!(w, "mesh,vertices,energy,flatten,guard,status,error,flips,cover_degree,l2_efficiency,mean_angle_distortion,mean_abs_log_area_ratio,max_anisotropy,time_s")?;
        for n in &names {
            write!(w, ",E_{n}")?;
        }
        if a.remesh_level.is_some() {
            write!(w, ",remesh_level,remesh_hausdorff_rel,remesh_mean_min_angle_deg,remesh_below_10deg_percent,remesh_above_45deg_percent,remesh_mean_aspect_ratio")?;
        }
        writeln!(w)?;
        for r in &rows {
            let Some(m) = &r.metrics else {
                // A failed combination: its keys and error, the measures empty.
                writeln!(
                    w,
                    "{},{},{},{},{},failed,{}{}",
                    r.mesh,
                    r.vertices,
                    r.energy_name,
                    r.flatten,
                    guard_str(r.max_anisotropy_threshold),
                    r.error.as_deref().unwrap_or(""),
                    ",".repeat(7 + names.len() + if a.remesh_level.is_some() { 6 } else { 0 })
                )?;
                continue;
            };
            write!(
                w,
                "{},{},{},{},{},ok,,{},{:?},{:?},{:?},{:?},{:?},{:?}",
                r.mesh,
                r.vertices,
                r.energy_name,
                r.flatten,
                guard_str(r.max_anisotropy_threshold),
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
                    ",{},{:?},{:?},{:?},{:?},{:?}",
                    q.level,
                    q.hausdorff_rel,
                    q.mean_min_angle_deg,
                    q.below_10deg_percent,
                    q.above_45deg_percent,
                    q.mean_aspect_ratio
                )?;
            }
            writeln!(w)?;
        }
        Ok(())
    })?;
    super::write_json(&a.out.join("results.json"), &rows)?;
    write_atomic(&a.out.join("results.md"), |w| {
        write!(
            w,
            "| mesh | minimized | flatten | guard | flips | l2 eff | max Γ/γ | time s |"
        )?;
        for n in &names {
            write!(w, " E {n} |")?;
        }
        let extra = if a.remesh_level.is_some() {
            write!(
                w,
                " remesh Hausdorff % | min angle mean | < 10° % | ≥ 45° % | mean R/2r |"
            )?;
            5
        } else {
            0
        };
        writeln!(w)?;
        writeln!(w, "|{}", "---|".repeat(8 + names.len() + extra))?;
        for r in &rows {
            let Some(m) = &r.metrics else {
                writeln!(
                    w,
                    "| {} | {} | {} | {} | failed: {} |{}",
                    r.mesh,
                    r.energy_name,
                    r.flatten,
                    guard_str(r.max_anisotropy_threshold),
                    r.error.as_deref().unwrap_or("").replace('|', "/"),
                    " |".repeat(3 + names.len() + extra)
                )?;
                continue;
            };
            write!(
                w,
                "| {} | {} | {} | {} | {} | {:.4} | {:.1} | {:.2} |",
                r.mesh,
                r.energy_name,
                r.flatten,
                guard_str(r.max_anisotropy_threshold),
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
                    " {:.3} | {:.1}° | {:.1} | {:.1} | {:.2} |",
                    100.0 * q.hausdorff_rel,
                    q.mean_min_angle_deg,
                    q.below_10deg_percent,
                    q.above_45deg_percent,
                    q.mean_aspect_ratio
                )?;
            }
            writeln!(w)?;
        }
        Ok(())
    })?;
    write_atomic(&a.out.join("convergence.csv"), |w| {
        writeln!(
            w,
            "mesh,energy,flatten,guard,level_vertices,sweep,objective"
        )?;
        for r in &rows {
            for l in &r.levels {
                for (k, e) in l.history.iter().enumerate() {
                    writeln!(
                        w,
                        "{},{},{},{},{},{},{:?}",
                        r.mesh,
                        r.energy_name,
                        r.flatten,
                        guard_str(r.max_anisotropy_threshold),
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
    let ok: Vec<&Row> = rows.iter().filter(|r| r.metrics.is_some()).collect();
    let failed = rows.len() - ok.len();
    let mut pngs = if ok.is_empty() {
        Vec::new()
    } else {
        write_plots(&a.out, &ok, guards.len())?
    };
    if a.remesh_level.is_some() && !ok.is_empty() {
        pngs.extend(write_remesh_histograms(&a.out, &ok)?);
    }
    println!(
        "{} runs ({} failed) -> {}/results.{{csv,json,md}}, convergence.csv, {}",
        rows.len(),
        failed,
        a.out.display(),
        pngs.join(", ")
    );
    Ok(if ok.is_empty() {
        ExitCode::from(2)
    } else if flips == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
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
fn write_plots(out: &Path, rows: &[&Row], n_guards: usize) -> Result<Vec<String>> {
    let mut meshes: Vec<&str> = Vec::new();
    for r in rows {
        if !meshes.contains(&r.mesh.as_str()) {
            meshes.push(&r.mesh);
        }
    }
    let short = short_names(&meshes);
    let guard_str = |g: Option<f64>| g.map_or("none".to_string(), |t| t.to_string());
    let label = |r: &Row| {
        format!(
            "{} {} {}",
            r.energy_name,
            r.flatten,
            guard_str(r.max_anisotropy_threshold)
        )
    };
    let mut written = Vec::new();
    for (mesh, name) in meshes.iter().zip(&short) {
        let runs: Vec<&Row> = rows.iter().copied().filter(|r| r.mesh == *mesh).collect();
        let mut chart = LineChart::new(format!("Convergence: {mesh}"));
        chart.x_label = "sweeps, cumulative over levels (dot: a level starts)".into();
        chart.y_label = "objective / its final value".into();
        // The same guards run for every energy × flattening, so with one or two guards a
        // colour is an energy × flattening and a dash the second guard (`none` by default).
        let mut pairs: Vec<(&str, &str)> = Vec::new();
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
        chart
            .write_png(&out.join(&file), 1200, 800)
            .with_context(|| format!("plotting {file}"))?;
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
    let value = |mesh: &str, combo: &str, f: &dyn Fn(&Row) -> f64| {
        rows.iter()
            .find(|r| r.mesh == mesh && label(r) == combo)
            .map_or(0.0, |r| f(r))
    };
    let per_mesh = |f: &dyn Fn(&Row) -> f64| -> Vec<Vec<f64>> {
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
    )
    .context("plotting summary.png")?;
    written.push("summary.png".into());
    Ok(written)
}

/// One `remesh_min_angle_<mesh>.png` per mesh: the min-angle histogram of the remesh over K of
/// every successful combination (percent of triangles per 5° bin).
fn write_remesh_histograms(out: &Path, rows: &[&Row]) -> Result<Vec<String>> {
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
                r.remesh.as_ref().map(|q| {
                    (
                        format!(
                            "{}/{}/{}",
                            r.energy_name,
                            r.flatten,
                            r.max_anisotropy_threshold
                                .map_or("none".to_string(), |t| t.to_string())
                        ),
                        q.min_angle_hist_percent.as_slice(),
                    )
                })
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
        let mut chart = sphereshape::plot::bars::BarChart::histogram(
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
