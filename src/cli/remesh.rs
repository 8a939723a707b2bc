//! `sphereshape remesh MESH SPHERE --level L -o OUT [--npy POINTS.npy] [--normals N.npy]
//! [--normal-source vertex|face] [--json STATS.json] [--no-quality]`.

use anyhow::{Context, Result};
use sphereshape::io::write_mesh;
use sphereshape::io::write_npy_positions;
use sphereshape::remesh::{remesh, NormalSource, ParametrizedSurface, RemeshFiles, RemeshStats};
use sphereshape::sphere::{icosphere, MAX_LEVEL};
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `remesh`.
#[derive(clap::Args)]
pub struct Args {
    /// The input surface (closed genus-0 mesh).
    mesh: PathBuf,
    /// Its spherical parametrization (`sphereshape param MESH -o SPHERE`: same vertex order and
    /// faces, vertices on the unit sphere, every spherical triangle positively oriented).
    sphere: PathBuf,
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
    /// Skip the quality report (distances to the input and triangle quality; seconds on 100k
    /// triangles).
    #[arg(long)]
    no_quality: bool,
}

pub fn run(a: Args) -> Result<ExitCode> {
    if a.no_quality && a.histogram.is_some() {
        anyhow::bail!("--histogram needs the quality report (drop --no-quality)");
    }
    let stats_path =
        super::check_outputs(&a.out, sphereshape::io::WRITE_EXTENSIONS, a.json.clone())?;
    for p in [&a.npy, &a.normals].into_iter().flatten() {
        super::check_out(p, "npy")?;
    }
    if let Some(p) = &a.histogram {
        super::check_out(p, "png")?;
    }
    let surface = super::load_mesh(&a.mesh)?;
    let sphere = super::load_mesh(&a.sphere)?;
    let k = icosphere(a.level)?;
    let context = || {
        format!(
            "remeshing {} over its parametrization {}",
            a.mesh.display(),
            a.sphere.display()
        )
    };
    let ps = ParametrizedSurface::new(surface.clone(), &sphere).with_context(context)?;
    let r = remesh(&ps, &k, a.normal_source).with_context(context)?;
    let report = r.report(&surface, a.level, a.normal_source, !a.no_quality);
    if let (Some(path), Some(q)) = (&a.histogram, &report.quality) {
        let pct = |t: &sphereshape::remesh::TriangleQuality| -> Vec<f64> {
            t.min_angle_hist
                .iter()
                .map(|&c| 100.0 * c as f64 / t.triangles.max(1) as f64)
                .collect()
        };
        let (pi, pr) = (pct(&q.input_quality), pct(&q.remesh_quality));
        let mut chart = sphereshape::plot::BarChart::histogram(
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
    let mut stats = RemeshStats::new(report);
    stats.files = RemeshFiles {
        input: Some(a.mesh.display().to_string()),
        sphere: Some(a.sphere.display().to_string()),
    };
    super::write_json(&stats_path, &stats)?;
    println!(
        "remesh over K level {} ({} vertices): {:.3} s (index {:.3} s, locate+interpolate {:.3} s), mean walk {:.2} faces, {} fallbacks -> {}",
        a.level,
        stats.report.k_vertices,
        stats.report.time_s,
        r.index_time_s,
        r.locate_time_s,
        stats.report.mean_walk,
        r.counters.fallbacks,
        a.out.display()
    );
    if let Some(q) = &stats.report.quality {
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
    for w in &stats.report.warnings {
        eprintln!("sphereshape: warning: {w}");
    }
    Ok(ExitCode::SUCCESS)
}
