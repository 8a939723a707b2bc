//! `sphereshape demo`: the whole pipeline on built-in generated shapes, a summary table, a
//! picture that shows every stage, and where to look next.

use crate::align::AlignOptions;
use crate::decimate::{decimate, DecimateOptions};
use crate::io::write_mesh;
use crate::kendall::{distance, geodesic, Kind};
use crate::mesh::check::check;
use crate::mesh::Mesh;
use crate::pipeline::{chain, rotation_recovery, ChainOptions};
use crate::procrustes::Group;
use crate::remesh::{quality_report, ParametrizedSurface};
use crate::render::{render, Panel, RenderOptions, View};
use crate::shapes::{bumpy_blob, peanut, torus};
use crate::sphere::rotation::exp_so3;
use crate::texture::{textured_mesh, Texture, TexturedMesh};
use anyhow::Result;
use serde::Serialize;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `demo`.
#[derive(clap::Args)]
pub(crate) struct Args {
    /// Output folder for the meshes, the picture and the summary JSON.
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
    replay_exact: bool,
    param_log2_energy: Option<f64>,
    param_l2_efficiency: Option<f64>,
    param_flips: Option<usize>,
    param_cover_degree: Option<f64>,
    param_time_s: Option<f64>,
    remesh_hausdorff_rel: Option<f64>,
    align_recovery_error_deg: Option<f64>,
    align_time_s: Option<f64>,
}

#[derive(Serialize)]
struct Summary {
    shapes: Vec<ShapeSummary>,
    k_level: u32,
    kendall_distance: f64,
    picture: String,
    time_s: f64,
}

/// K level of the demo's remeshes (2,562 points): fine enough to see the shapes, cheap.
const DEMO_K_LEVEL: u32 = 4;
/// The known rotation (axis-angle vector, radians) the alignment must recover.
const DEMO_ROTATION: [f64; 3] = [0.7, -1.1, 0.4];
/// Recovery tolerance of the check, degrees (the alignment recovers known rotations to
/// < 1e-6°; 0.05° is the documented target).
const RECOVERY_TOL_DEG: f64 = 0.05;
/// Frames of the geodesic strip.
const STRIP_FRAMES: usize = 5;

/// The peanut bent off its axis: a surface of revolution has a continuous symmetry that a
/// near-conformal map carries over to the sphere, and then a known rotation of its sphere cannot
/// be told apart from a rotation about the symmetry axis (the alignment reports the ambiguity).
/// The bend `y += 0.12 (x + 0.9)²` leaves only the mirror symmetry z ↦ −z, which no rotation
/// reproduces, so the recovery check has one answer.
fn bent_peanut(level: u32) -> Mesh {
    let m = peanut(level);
    let bent = m
        .positions()
        .iter()
        .map(|p| [p[0], p[1] + 0.12 * (p[0] + 0.9) * (p[0] + 0.9), p[2]])
        .collect();
    m.with_positions(bent)
        .expect("a bend keeps the vertex count and the faces")
}

/// Prints the table's header.
fn print_header() {
    println!(
        "{:<8} {:>7} {:>7} {:>6} {:>6} {:>9} {:>8} {:>8} {:>7} {:>6} {:>8} {:>9} {:>10}",
        "shape",
        "V",
        "F",
        "genus",
        "valid",
        "collapses",
        "replay",
        "E log2",
        "l2 eff",
        "flips",
        "param s",
        "Hausd. %",
        "align err°"
    );
}

/// Every shape checked and written to `out`; the valid ones decimated (with their exact
/// replay checked): their summaries, and the valid shapes by name.
#[allow(clippy::type_complexity)]
fn check_and_decimate(
    shapes: &[(&str, Mesh)],
    out: &std::path::Path,
) -> Result<(Vec<ShapeSummary>, Vec<(String, Mesh)>)> {
    let mut summaries = Vec::new();
    let mut good: Vec<(String, Mesh)> = Vec::new();
    for (name, mesh) in shapes {
        let report = check(mesh);
        write_mesh(&out.join(format!("{name}.obj")), mesh)?;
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
            replay_exact: false,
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
            let (pm, stats) = decimate(mesh, &DecimateOptions::default())?;
            s.collapses = stats.collapses;
            s.fallback_collapses = stats.fallback_collapses;
            s.decimation_time_s = stats.time_s;
            s.replay_exact = pm.verify_replay().is_ok();
            good.push((name.to_string(), mesh.clone()));
        }
        summaries.push(s);
    }
    Ok((summaries, good))
}

/// Each chained shape's parametrization, remesh and the recovery of a known rotation in its
/// summary; its sphere and remesh written to `out`.
fn measure_members(
    good: &[(String, Mesh)],
    chain: &crate::pipeline::Chain,
    summaries: &mut [ShapeSummary],
    out: &std::path::Path,
) -> Result<()> {
    for ((name, mesh), m) in good.iter().zip(&chain.members) {
        let p = &m.parametrization;
        let s = summaries
            .iter_mut()
            .find(|s| &s.name == name)
            .expect("every good shape has a summary");
        s.param_log2_energy = Some(p.metrics.energies["log2"]);
        s.param_l2_efficiency = Some(p.metrics.l2_efficiency);
        s.param_flips = Some(p.metrics.flips);
        s.param_cover_degree = Some(p.metrics.cover_degree);
        s.param_time_s = Some(p.time_s);
        s.remesh_hausdorff_rel = Some(quality_report(mesh, &m.remesh.mesh).hausdorff_rel);
        let ps = ParametrizedSurface::from_parametrization(mesh.clone(), p)?;
        let rec = rotation_recovery(
            &ps,
            &exp_so3(DEMO_ROTATION),
            &AlignOptions {
                level: DEMO_K_LEVEL,
                ..AlignOptions::default()
            },
        )?;
        s.align_recovery_error_deg = Some(rec.error_deg);
        s.align_time_s = Some(rec.alignment.time_s);
        write_mesh(
            &out.join(format!("{name}_sphere.obj")),
            &mesh.with_positions(p.sphere.clone())?,
        )?;
        write_mesh(
            &out.join(format!("{name}_k{DEMO_K_LEVEL}.obj")),
            &m.remesh.mesh,
        )?;
    }
    Ok(())
}

/// Prints one row of the table per shape, with the problems of the rejected ones.
fn print_rows(summaries: &[ShapeSummary]) {
    for s in summaries {
        let opt =
            |x: Option<f64>, prec: usize| x.map_or("-".to_string(), |v| format!("{v:.prec$}"));
        println!(
            "{:<8} {:>7} {:>7} {:>6} {:>6} {:>9} {:>8} {:>8} {:>7} {:>6} {:>8} {:>9} {:>10}",
            s.name,
            s.vertices,
            s.faces,
            s.genus.map_or("-".into(), |g| g.to_string()),
            if s.valid { "yes" } else { "no" },
            s.collapses,
            match (s.valid, s.replay_exact) {
                (false, _) => "-",
                (true, true) => "exact",
                (true, false) => "FAILED",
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
    }
}

/// A small study of the generated shapes (the blob at two resolutions, the peanut and the
/// torus, which is listed as failed): distances, mean, modes, a report, under `out/study`.
fn demo_study(out: &std::path::Path, level: u32, progress: &super::CliProgress) -> Result<()> {
    let coarse = out.join("blob_coarse.obj");
    write_mesh(&coarse, &bumpy_blob(level.saturating_sub(1).max(1)))?;
    let members = vec![
        out.join("blob.obj"),
        coarse,
        out.join("peanut.obj"),
        out.join("torus.obj"),
    ];
    let study_dir = out.join("study");
    let st = crate::pipeline::study(
        &members,
        &study_dir,
        &crate::pipeline::StudyOptions {
            level: DEMO_K_LEVEL,
            ..Default::default()
        },
        progress,
    )?;
    println!(
        "study of {} generated shapes ({} in shape space, the torus refused): report -> {}",
        st.shapes.len(),
        st.names.len(),
        study_dir.join("report.html").display()
    );
    Ok(())
}

pub(crate) fn run(a: Args, progress: &super::CliProgress) -> Result<ExitCode> {
    let t0 = std::time::Instant::now();
    crate::io::prepare_output_dir(&a.out)?;
    let shapes: Vec<(&str, Mesh)> = vec![
        ("blob", bumpy_blob(a.level)),
        ("peanut", bent_peanut(a.level)),
        ("torus", torus(48, 24)),
    ];
    println!(
        "sphereshape demo: check → decimate (progressive mesh, exact replay) → parametrize over the sphere (log² energy) → remesh over K level {DEMO_K_LEVEL} → align (recovering a known rotation) → Kendall distance and geodesic"
    );
    print_header();
    let (mut summaries, good) = check_and_decimate(&shapes, &a.out)?;
    // The pipeline on the genus-0 shapes: parametrize, align to the first, remesh over K.
    let meshes: Vec<Mesh> = good.iter().map(|(_, m)| m.clone()).collect();
    let chain = chain(
        &meshes,
        &ChainOptions {
            level: DEMO_K_LEVEL,
            ..ChainOptions::default()
        },
        progress,
    )?;
    measure_members(&good, &chain, &mut summaries, &a.out)?;
    print_rows(&summaries);
    let clouds = chain.clouds();
    let rho = distance(&clouds[0], &clouds[1], Group::O3, Kind::Riemannian)?;
    println!(
        "Kendall distance between the {} and {} remeshes over K: ρ = {rho:.6}",
        good[0].0, good[1].0
    );
    let pic = a.out.join("demo.png");
    picture(&pic, &good, &chain)?;
    println!("picture of every stage -> {}", pic.display());
    let summary = Summary {
        shapes: summaries,
        k_level: DEMO_K_LEVEL,
        kendall_distance: rho,
        picture: pic.display().to_string(),
        time_s: t0.elapsed().as_secs_f64(),
    };
    let summary_path = a.out.join("demo.json");
    super::write_json(&summary_path, &summary)?;
    println!("summary -> {}", summary_path.display());
    demo_study(&a.out, a.level, progress)?;
    println!(
        "next: your own mesh: `sphereshape check MESH`, then `sphereshape param MESH -o MESH_sphere.obj`, \
         `sphereshape remesh MESH MESH_sphere.obj --level 5 -o MESH_k5.obj`; a family of shapes: \
         `sphereshape study FOLDER -o study/` (distances, mean, modes, report.html). \
         Guides: README.md (quick start), docs/cli.md (every command), docs/pipeline.md (how each stage works), \
         docs/glossary.md (symbols)"
    );
    let ok = summary.shapes.iter().all(|s| {
        !s.valid
            || (s.replay_exact
                && s.param_flips == Some(0)
                && s.align_recovery_error_deg
                    .is_some_and(|e| e < RECOVERY_TOL_DEG))
    });
    Ok(if ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

/// The teaching picture: row 1 follows the first shape through the pipeline (input, its
/// parametrization textured with a checkerboard, its remesh over K with the wireframe, the
/// checkerboard carried back to the surface, the second shape textured through its aligned
/// parametrization: the same squares land on corresponding parts); row 2 is the Kendall geodesic
/// between the two remeshes, textured through K.
fn picture(
    path: &std::path::Path,
    good: &[(String, Mesh)],
    chain: &crate::pipeline::Chain,
) -> Result<()> {
    let tex = Texture::from_arg("checkerboard")?;
    let (a_name, a_mesh) = &good[0];
    let (b_name, b_mesh) = &good[1];
    let ma = &chain.members[0];
    let mb = &chain.members[1];
    let sphere_a = a_mesh.with_positions(ma.parametrization.sphere.clone())?;
    let (sphere_tex, _) = textured_mesh(&sphere_a, sphere_a.positions())?;
    let (a_tex, _) = textured_mesh(a_mesh, &ma.parametrization.sphere)?;
    let (b_tex, _) = textured_mesh(b_mesh, &mb.aligned_sphere())?;
    let mut row1 = vec![
        Panel::new(a_mesh.clone()).labelled(format!("1 input: {a_name}")),
        Panel::textured(sphere_tex, tex.clone()).labelled("2 its map onto the sphere"),
        {
            let mut p = Panel::new(ma.remesh.mesh.clone())
                .labelled(format!("3 remesh over K level {}", chain.level));
            p.wireframe = Some(true);
            p
        },
        Panel::textured(a_tex, tex.clone()).labelled("4 texture carried back"),
        Panel::textured(b_tex, tex.clone()).labelled(format!("5 {b_name}, aligned map")),
    ];
    // The geodesic between the two remeshes, each frame a mesh over K textured through K's own
    // points, so a square stays on the same part along the path.
    let clouds = chain.clouds();
    let g = geodesic(&clouds[0], &clouds[1], Group::O3)?;
    let scale = crate::kendall::normalization(&clouds[0])?.size;
    let k = &chain.k;
    let (k_tex, _) = textured_mesh(k, k.positions())?;
    let (_, uvs, uv_faces) = k_tex.into_parts();
    for (i, f) in g.frames(STRIP_FRAMES).iter().enumerate() {
        let pos: Vec<[f64; 3]> = f.iter().map(|p| p.map(|x| x * scale)).collect();
        let mesh = Mesh::new(pos, k.faces().to_vec())?;
        let tm = TexturedMesh::new(mesh, uvs.clone(), uv_faces.clone())?;
        let t = i as f64 / (STRIP_FRAMES - 1) as f64;
        row1.push(Panel::textured(tm, tex.clone()).labelled(format!("6 geodesic t = {t:.2}")));
    }
    let opts = RenderOptions {
        width: 5 * 300,
        height: 2 * 300,
        columns: Some(5),
        // Room for the labels above the shapes.
        fill: 0.8,
        view: View {
            azimuth_deg: 30.0,
            elevation_deg: 20.0,
            ..View::default()
        },
        ..RenderOptions::default()
    };
    render(&row1, &opts)?.image.write_png(path)?;
    Ok(())
}
