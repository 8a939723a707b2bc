//! `sphereshape remesh MESH [SPHERE] --level L -o OUT [--npy POINTS.npy] [--normals N.npy]
//! [--normal-source vertex|face] [--json STATS.json] [--no-quality]`; without SPHERE the map is
//! made for the remesh ([`crate::pipeline::remesh_surface`], `--remesh-terms`,
//! `--sphere-out`).

use crate::io::write_mesh;
use crate::io::write_npy_positions;
use crate::param::ParamOptions;
use crate::pipeline::{remesh_surface_with_progress, SurfaceRemeshOptions};
use crate::remesh::{
    remesh, NormalSource, ParametrizedSurface, Remesh, RemeshFiles, RemeshReport, RemeshStats,
};
use crate::sphere::{icosphere, MAX_LEVEL};
use anyhow::{Context, Result};
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `remesh`.
#[derive(clap::Args)]
pub(crate) struct Args {
    /// The input surface (closed genus-0 mesh).
    mesh: PathBuf,
    /// Its spherical parametrization, used as it is (e.g. `register`'s output, or `sphereshape
    /// param MESH -o SPHERE`: same vertex order and faces, vertices on the unit sphere, every
    /// spherical triangle positively oriented). Without it the map is made for the remesh:
    /// `param`'s defaults plus the remesh-aware terms (`--remesh-terms`), whose remeshes have
    /// fewer slivers and a smaller Hausdorff distance than those of `param`'s default map, which
    /// is made for correspondence.
    sphere: Option<PathBuf>,
    /// Level L of the icosphere K (10·4^L + 2 vertices, the order of `sphereshape icosphere`).
    #[arg(long, value_parser = clap::value_parser!(u32).range(0..=MAX_LEVEL as i64))]
    level: u32,
    /// Output mesh: φ(v) for every vertex v of K, with K's faces (.obj 17 digits, .ply doubles).
    #[arg(short = 'o', long)]
    out: PathBuf,
    /// Also write the ordered point cloud φ(K) (#K by 3, float64 .npy).
    #[arg(long)]
    npy: Option<PathBuf>,
    /// Also write the unit surface normals at φ(K) (#K by 3, float64 .npy).
    #[arg(long)]
    normals: Option<PathBuf>,
    /// Normals carried to K: `vertex` (interpolated area-weighted vertex normals, continuous;
    /// default) or `face` (normal of the containing input face, piecewise constant).
    #[arg(long, value_parser = super::named::<NormalSource>(), default_value_t = NormalSource::Vertex)]
    normal_source: NormalSource,
    /// Stats JSON path (default: OUT with the extension .json).
    #[arg(long)]
    json: Option<PathBuf>,
    /// Also draw the min-angle histograms of the input and the remesh (percent of triangles per
    /// 5° bin) into this PNG (needs the quality report).
    #[arg(long)]
    histogram: Option<PathBuf>,
    /// Without SPHERE: the remesh-aware terms of the map made for the remesh, as `param
    /// --remesh-terms` (`on`: their defaults; `none`: `param`'s default map; or
    /// `key=value[:key=value...]` with keys feature, sliver, knee, epsilon).
    #[arg(long, value_parser = super::param::parse_remesh_terms)]
    remesh_terms: Option<super::param::RemeshArg>,
    /// Without SPHERE: also write the map made for the remesh (the input's vertices and faces,
    /// unit sphere points), which `texture` and `render` take.
    #[arg(long)]
    sphere_out: Option<PathBuf>,
    /// Skip the quality report (distances to the input and triangle quality; seconds on 100k
    /// triangles).
    #[arg(long)]
    no_quality: bool,
}

pub(crate) fn run(a: Args, progress: &super::CliProgress) -> Result<ExitCode> {
    if a.no_quality && a.histogram.is_some() {
        anyhow::bail!("--histogram needs the quality report (drop --no-quality)");
    }
    if a.sphere.is_some() && (a.remesh_terms.is_some() || a.sphere_out.is_some()) {
        anyhow::bail!(
            "--remesh-terms and --sphere-out are for a remesh without SPHERE (the map made for \
             the remesh); with SPHERE the given map is used as it is"
        );
    }
    let stats_path = super::check_outputs(&a.out, crate::io::WRITE_EXTENSIONS, a.json.clone())?;
    for p in [&a.npy, &a.normals].into_iter().flatten() {
        super::check_out(p, "npy")?;
    }
    if let Some(p) = &a.histogram {
        super::check_out(p, "png")?;
    }
    if let Some(p) = &a.sphere_out {
        super::check_outputs(p, crate::io::WRITE_EXTENSIONS, None)?;
    }
    let surface = super::load_mesh(&a.mesh)?;
    let files = RemeshFiles {
        input: Some(a.mesh.display().to_string()),
        sphere: a
            .sphere
            .as_ref()
            .or(a.sphere_out.as_ref())
            .map(|p| p.display().to_string()),
    };
    let (r, report) = match &a.sphere {
        Some(sphere_path) => {
            let sphere = super::load_mesh(sphere_path)?;
            let k = icosphere(a.level)?;
            let context = || {
                format!(
                    "remeshing {} over its parametrization {}",
                    a.mesh.display(),
                    sphere_path.display()
                )
            };
            let ps = ParametrizedSurface::new(surface.clone(), &sphere).with_context(context)?;
            let r = remesh(&ps, &k, a.normal_source).with_context(context)?;
            let report = r.report(&surface, a.level, a.normal_source, !a.no_quality);
            write_outputs(&a, &r, &report)?;
            let mut stats = RemeshStats::new(report);
            stats.files = files;
            super::write_json(&stats_path, &stats)?;
            (r, stats.report)
        }
        None => {
            let mut param = ParamOptions::for_remeshing();
            if let Some(t) = a.remesh_terms {
                param.remesh = t.0;
            }
            let opts = SurfaceRemeshOptions {
                level: a.level,
                param,
                normals: a.normal_source,
                quality: !a.no_quality,
            };
            let s = remesh_surface_with_progress(&surface, &opts, progress)
                .with_context(|| format!("remeshing {}", a.mesh.display()))?;
            write_outputs(&a, &s.remesh, &s.report.remesh)?;
            if let Some(p) = &a.sphere_out {
                let map = crate::mesh::Mesh::new(
                    s.parametrization.sphere.clone(),
                    surface.faces().to_vec(),
                )?;
                write_mesh(p, &map)?;
            }
            let p = &s.report.parametrization;
            println!(
                "map made for the remesh: log2 energy {:.4}, max Γ/γ {:.1}, flips {}, cover degree {:.12}, {:.2} s",
                p.energy,
                p.metrics.max_anisotropy,
                p.metrics.flips,
                p.metrics.cover_degree,
                p.time_s
            );
            let mut stats = crate::report::Stats::new(s.report);
            stats.files = files;
            super::write_json(&stats_path, &stats)?;
            (s.remesh, stats.report.remesh)
        }
    };
    print_summary(&a, &r, &report);
    for w in &report.warnings {
        eprintln!("sphereshape: warning: {w}");
    }
    Ok(ExitCode::SUCCESS)
}

/// The remesh, its point and normal arrays and the histogram picture.
fn write_outputs(a: &Args, r: &Remesh, report: &RemeshReport) -> Result<()> {
    if let (Some(path), Some(q)) = (&a.histogram, &report.quality) {
        let pct = |t: &crate::remesh::TriangleQuality| -> Vec<f64> {
            t.min_angle_hist
                .iter()
                .map(|&c| 100.0 * c as f64 / t.triangles.max(1) as f64)
                .collect()
        };
        let (pi, pr) = (pct(&q.input_quality), pct(&q.remesh_quality));
        let mut chart = crate::plot::BarChart::histogram(
            format!(
                "min angle per triangle: {} and its remesh over K level {}",
                a.mesh.display(),
                a.level
            ),
            &q.remesh_quality.min_angle_bins_deg,
            &[("input", &pi), ("remesh", &pr)],
        );
        chart.x_label = "smallest angle of the triangle (degrees)".into();
        chart.y_label = "% of triangles".into();
        chart.write_png(path, 900, 500)?;
    }
    write_mesh(&a.out, &r.mesh)?;
    if let Some(p) = &a.npy {
        write_npy_positions(p, r.mesh.positions())?;
    }
    if let Some(p) = &a.normals {
        write_npy_positions(p, &r.normals)?;
    }
    Ok(())
}

/// The summary lines on stdout.
fn print_summary(a: &Args, r: &Remesh, report: &RemeshReport) {
    println!(
        "remesh over K level {} ({} vertices): {:.3} s (index {:.3} s, locate+interpolate {:.3} s), mean walk {:.2} faces, {} fallbacks -> {}",
        a.level,
        report.k_vertices,
        report.time_s,
        r.index_time_s,
        r.locate_time_s,
        report.mean_walk,
        r.counters.fallbacks,
        a.out.display()
    );
    if let Some(q) = &report.quality {
        println!(
            "distance to input: Hausdorff {:.4e} ({:.4} % of bbox diagonal), RMS {:.4e} ({:.4} %)",
            q.distances.hausdorff,
            100.0 * q.hausdorff_rel,
            q.distances.rms,
            100.0 * q.rms_rel
        );
        for (name, t) in [("input", &q.input_quality), ("remesh", &q.remesh_quality)] {
            println!(
                "{name:>7}: {} triangles, min angle mean {:.2}° worst {:.2}°, aspect R/2r mean {:.3} worst {:.3}",
                t.triangles, t.mean_min_angle_deg, t.worst_min_angle_deg, t.mean_aspect_ratio, t.worst_aspect_ratio
            );
            let hist: Vec<String> = t
                .min_angle_hist
                .iter()
                .enumerate()
                .map(|(i, c)| {
                    format!(
                        "{:.0}-{:.0}°:{:.1}%",
                        t.min_angle_bins_deg[i],
                        t.min_angle_bins_deg[i + 1],
                        100.0 * *c as f64 / t.triangles.max(1) as f64
                    )
                })
                .collect();
            println!("         min-angle histogram {}", hist.join(" "));
        }
    }
}
