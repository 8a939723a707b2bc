//! `sphereshape ablate MESH... --energies E,... --flatten F,... --guards G,... -o DIR`: every
//! combination on every mesh, each result scored under every energy.

use anyhow::{Context, Result};
use serde::Serialize;
use sphereshape::io::atomic::write_atomic;
use sphereshape::param::{parametrize, Energy, Flatten, LevelStats, MapMetrics, ParamOptions};
use std::io::Write;
use std::path::PathBuf;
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
    /// Output folder: results.csv, results.json, results.md, convergence.csv.
    #[arg(short = 'o', long)]
    out: PathBuf,
}

#[derive(Serialize)]
struct Row {
    mesh: String,
    vertices: usize,
    energy_name: &'static str,
    flatten: &'static str,
    max_anisotropy_threshold: Option<f64>,
    #[serde(flatten)]
    metrics: MapMetrics,
    time_s: f64,
    levels: Vec<LevelStats>,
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
    let total = a.meshes.len() * energies.len() * flattens.len() * guards.len();
    let pb = super::progress_bar(total as u64, "runs");
    let mut rows = Vec::with_capacity(total);
    let mut flips = 0;
    for path in &a.meshes {
        let mesh = super::load_mesh(path)?;
        for &energy in &energies {
            for &flatten in &flattens {
                for &guard in &guards {
                    let opts = ParamOptions {
                        energy,
                        flatten,
                        max_anisotropy: guard,
                        ..Default::default()
                    };
                    let r = parametrize(&mesh, &opts, &mut |_, _| {}).with_context(|| {
                        format!(
                            "{} with {}/{}",
                            path.display(),
                            energy.name(),
                            flatten.name()
                        )
                    })?;
                    flips += r.metrics.flips;
                    rows.push(Row {
                        mesh: path.display().to_string(),
                        vertices: mesh.num_vertices(),
                        energy_name: energy.name(),
                        flatten: flatten.name(),
                        max_anisotropy_threshold: guard,
                        metrics: r.metrics,
                        time_s: r.time_s,
                        levels: r.levels,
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
        write!(w, "mesh,vertices,energy,flatten,guard,flips,cover_degree,l2_efficiency,mean_angle_distortion,mean_abs_log_area_ratio,max_anisotropy,time_s")?;
        for n in &names {
            write!(w, ",E_{n}")?;
        }
        writeln!(w)?;
        for r in &rows {
            let m = &r.metrics;
            write!(
                w,
                "{},{},{},{},{},{},{:?},{:?},{:?},{:?},{:?},{:?}",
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
        writeln!(w)?;
        writeln!(w, "|{}", "---|".repeat(8 + names.len()))?;
        for r in &rows {
            let m = &r.metrics;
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
    println!(
        "{} runs -> {}/results.{{csv,json,md}}, convergence.csv",
        rows.len(),
        a.out.display()
    );
    Ok(if flips == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}
