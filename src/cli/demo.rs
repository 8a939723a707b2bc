//! `sphereshape demo`: runs the stages that exist on built-in generated shapes.

use anyhow::Result;
use serde::Serialize;
use sphereshape::decimate::{decimate, DecimateOptions};
use sphereshape::io::write_mesh;
use sphereshape::mesh::check::check;
use sphereshape::mesh::shapes::{bumpy_blob, peanut, torus};
use sphereshape::mesh::Mesh;
use sphereshape::param::{parametrize, ParamOptions};
use sphereshape::sphere::icosphere;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `demo`.
#[derive(clap::Args)]
pub struct Args {
    /// Output folder for the meshes and the summary JSON.
    #[arg(short = 'o', long, default_value = "demo_out")]
    out: PathBuf,
    /// Icosphere level of the generated shapes (10·4^L + 2 vertices).
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u32).range(1..=7))]
    level: u32,
}

#[derive(Serialize)]
struct ShapeSummary {
    name: String,
    vertices: usize,
    faces: usize,
    genus: Option<i64>,
    valid: bool,
    problems: Vec<String>,
    collapses: usize,
    fallback_collapses: usize,
    decimation_time_s: f64,
    collapses_per_second: f64,
    replay_exact: bool,
    levels_written: Vec<String>,
    param_log2_energy: Option<f64>,
    param_l2_efficiency: Option<f64>,
    param_flips: Option<usize>,
    param_cover_degree: Option<f64>,
    param_time_s: Option<f64>,
}

pub fn run(a: Args) -> Result<ExitCode> {
    std::fs::create_dir_all(&a.out)?;
    let shapes: Vec<(&str, Mesh)> = vec![
        ("blob", bumpy_blob(a.level)),
        ("peanut", peanut(a.level)),
        ("torus", torus(48, 24)),
    ];
    println!("sphereshape demo: check, decimate (progressive mesh), spherical parametrization (log2 energy), icosphere K");
    println!(
        "{:<8} {:>7} {:>7} {:>6} {:>6} {:>9} {:>9} {:>10} {:>8} {:>8} {:>7} {:>6} {:>8}",
        "shape",
        "V",
        "F",
        "genus",
        "valid",
        "collapses",
        "fallback",
        "decim. s",
        "replay",
        "E log2",
        "l2 eff",
        "flips",
        "param s"
    );
    let mut summaries = Vec::new();
    for (name, mesh) in shapes {
        let report = check(&mesh);
        let input_path = a.out.join(format!("{name}.obj"));
        write_mesh(&input_path, &mesh)?;
        let mut s = ShapeSummary {
            name: name.to_string(),
            vertices: mesh.num_vertices(),
            faces: mesh.num_faces(),
            genus: report.genus,
            valid: report.is_valid_sphere(),
            problems: report.problems.clone(),
            collapses: 0,
            fallback_collapses: 0,
            decimation_time_s: 0.0,
            collapses_per_second: 0.0,
            replay_exact: false,
            levels_written: vec![input_path.display().to_string()],
            param_log2_energy: None,
            param_l2_efficiency: None,
            param_flips: None,
            param_cover_degree: None,
            param_time_s: None,
        };
        if s.valid {
            let (pm, stats) = decimate(&mesh, &DecimateOptions::default(), &mut |_| {})?;
            s.collapses = stats.collapses;
            s.fallback_collapses = stats.fallback_collapses;
            s.decimation_time_s = stats.time_s;
            s.collapses_per_second = stats.collapses as f64 / stats.time_s.max(1e-12);
            s.replay_exact = pm.verify_replay().is_ok();
            for n in [1000usize, 100, 4] {
                if n <= mesh.num_vertices() {
                    let level = pm.level(n)?;
                    let p = a.out.join(format!("{name}_{n}v.obj"));
                    write_mesh(&p, &level.mesh)?;
                    s.levels_written.push(p.display().to_string());
                }
            }
            let r = parametrize(&mesh, &ParamOptions::default(), &mut |_, _| {})?;
            let p = a.out.join(format!("{name}_sphere.obj"));
            write_mesh(&p, &mesh.with_positions(r.sphere.clone())?)?;
            s.levels_written.push(p.display().to_string());
            s.param_log2_energy = Some(r.metrics.energies["log2"]);
            s.param_l2_efficiency = Some(r.metrics.l2_efficiency);
            s.param_flips = Some(r.metrics.flips);
            s.param_cover_degree = Some(r.metrics.cover_degree);
            s.param_time_s = Some(r.time_s);
        }
        let opt =
            |x: Option<f64>, prec: usize| x.map_or("-".to_string(), |v| format!("{v:.prec$}"));
        println!(
            "{:<8} {:>7} {:>7} {:>6} {:>6} {:>9} {:>9} {:>10.4} {:>8} {:>8} {:>7} {:>6} {:>8}",
            s.name,
            s.vertices,
            s.faces,
            s.genus.map_or("-".into(), |g| g.to_string()),
            if s.valid { "yes" } else { "no" },
            s.collapses,
            s.fallback_collapses,
            s.decimation_time_s,
            if s.valid {
                if s.replay_exact {
                    "exact"
                } else {
                    "FAILED"
                }
            } else {
                "-"
            },
            opt(s.param_log2_energy, 4),
            opt(s.param_l2_efficiency, 3),
            s.param_flips.map_or("-".to_string(), |f| f.to_string()),
            opt(s.param_time_s, 2)
        );
        for p in &s.problems {
            println!("         rejected as expected: {p}");
        }
        summaries.push(s);
    }
    let k = icosphere(3)?;
    let kp = a.out.join("icosphere_L3.obj");
    write_mesh(&kp, &k)?;
    println!(
        "icosphere K level 3: {} vertices -> {}",
        k.num_vertices(),
        kp.display()
    );
    let summary_path = a.out.join("demo.json");
    super::write_json(&summary_path, &summaries)?;
    println!("summary -> {}", summary_path.display());
    let ok = summaries
        .iter()
        .all(|s| !s.valid || (s.replay_exact && s.param_flips == Some(0)));
    Ok(if ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}
