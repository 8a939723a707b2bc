//! `sphereshape demo`: runs the stages that exist on built-in generated shapes.

use anyhow::Result;
use serde::Serialize;
use sphereshape::align::{align_with_shape, AlignOptions};
use sphereshape::decimate::{decimate, DecimateOptions};
use sphereshape::io::write_mesh;
use sphereshape::kendall::align::Group;
use sphereshape::mesh::check::check;
use sphereshape::mesh::shapes::{bumpy_blob, peanut, torus};
use sphereshape::mesh::Mesh;
use sphereshape::param::{parametrize, ParamOptions};
use sphereshape::remesh::{quality_report, remesh_with, NormalSource, ParametrizedSurface};
use sphereshape::render::{render, Panel, RenderOptions};
use sphereshape::sphere::icosphere;
use sphereshape::sphere::rotation::{exp_so3, mat_t_vec, rotation_distance};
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
    remesh_hausdorff_rel: Option<f64>,
    align_recovery_error_deg: Option<f64>,
    align_time_s: Option<f64>,
}

/// Remesh level of the demo (2562 points) and the known rotation the alignment must recover.
const DEMO_K_LEVEL: u32 = 4;
const DEMO_ROTATION: [f64; 3] = [0.7, -1.1, 0.4];

pub fn run(a: Args) -> Result<ExitCode> {
    std::fs::create_dir_all(&a.out)?;
    let shapes: Vec<(&str, Mesh)> = vec![
        ("blob", bumpy_blob(a.level)),
        ("peanut", peanut(a.level)),
        ("torus", torus(48, 24)),
    ];
    println!("sphereshape demo: check, decimate (progressive mesh), spherical parametrization (log2 energy), remesh over K level {DEMO_K_LEVEL}, alignment recovering a known rotation, Kendall distance");
    println!(
        "{:<8} {:>7} {:>7} {:>6} {:>6} {:>9} {:>9} {:>10} {:>8} {:>8} {:>7} {:>6} {:>8} {:>9} {:>10}",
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
        "param s",
        "Hausd. %",
        "align err°"
    );
    let mut summaries = Vec::new();
    let k = icosphere(DEMO_K_LEVEL)?;
    let mut remeshes: Vec<(String, Mesh, Mesh)> = Vec::new();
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
            remesh_hausdorff_rel: None,
            align_recovery_error_deg: None,
            align_time_s: None,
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

            let sphere = mesh.with_positions(r.sphere.clone())?;
            let ps = ParametrizedSurface::new(mesh.clone(), &sphere)?;
            let rm = remesh_with(&ps, &k, NormalSource::Vertex)?;
            s.remesh_hausdorff_rel = Some(quality_report(&mesh, &rm.mesh).hausdorff_rel);
            let p = a.out.join(format!("{name}_k{DEMO_K_LEVEL}.obj"));
            write_mesh(&p, &rm.mesh)?;
            s.levels_written.push(p.display().to_string());
            // B = the same surface with its sphere turned by Rᵀ: alignment must find R.
            let r_true = exp_so3(DEMO_ROTATION);
            let turned = sphere.with_positions(
                sphere
                    .positions()
                    .iter()
                    .map(|q| mat_t_vec(&r_true, *q))
                    .collect(),
            )?;
            let pb = ParametrizedSurface::new(mesh.clone(), &turned)?;
            let al = align_with_shape(
                &rm.normals,
                Some(rm.mesh.positions()),
                k.positions(),
                &pb,
                &AlignOptions::default(),
                &mut |_, _| {},
            )?;
            s.align_recovery_error_deg =
                Some(rotation_distance(&al.rotation, &r_true).to_degrees());
            s.align_time_s = Some(al.time_s);
            remeshes.push((name.to_string(), mesh.clone(), rm.mesh));
        }
        let opt =
            |x: Option<f64>, prec: usize| x.map_or("-".to_string(), |v| format!("{v:.prec$}"));
        println!(
            "{:<8} {:>7} {:>7} {:>6} {:>6} {:>9} {:>9} {:>10.4} {:>8} {:>8} {:>7} {:>6} {:>8} {:>9} {:>10}",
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
            opt(s.param_time_s, 2),
            opt(s.remesh_hausdorff_rel.map(|h| 100.0 * h), 3),
            s.align_recovery_error_deg
                .map_or("-".to_string(), |e| format!("{e:.1e}"))
        );
        for p in &s.problems {
            println!("         rejected as expected: {p}");
        }
        summaries.push(s);
    }
    let kp = a.out.join(format!("icosphere_L{DEMO_K_LEVEL}.obj"));
    write_mesh(&kp, &k)?;
    println!(
        "icosphere K level {DEMO_K_LEVEL}: {} vertices -> {}",
        k.num_vertices(),
        kp.display()
    );
    if remeshes.len() >= 2 {
        let d = sphereshape::kendall::align::align(
            remeshes[0].2.positions(),
            remeshes[1].2.positions(),
            Group::O3,
        )?;
        println!(
            "Kendall distance between the {} and {} remeshes over K: rho = {:.6}",
            remeshes[0].0, remeshes[1].0, d.rho
        );
    }
    if !remeshes.is_empty() {
        let panels: Vec<Panel> = remeshes
            .iter()
            .flat_map(|(_, m, r)| [Panel::new(m.clone()), Panel::new(r.clone())])
            .collect();
        let opts = RenderOptions {
            width: 300 * panels.len() as u32,
            height: 300,
            ..RenderOptions::default()
        };
        let pic = a.out.join("demo.png");
        render(&panels, &opts)?.image.write_png(&pic)?;
        println!(
            "picture (each shape, then its remesh over K) -> {}",
            pic.display()
        );
    }
    let summary_path = a.out.join("demo.json");
    super::write_json(&summary_path, &summaries)?;
    println!("summary -> {}", summary_path.display());
    let ok = summaries.iter().all(|s| {
        !s.valid
            || (s.replay_exact
                && s.param_flips == Some(0)
                && s.align_recovery_error_deg.is_some_and(|e| e < 0.05))
    });
    Ok(if ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}
