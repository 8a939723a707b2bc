//! `sphereshape distance INPUTS... [--metric kendall|srnf|h2] [--group o3|so3]
//! [--kind riemannian|full|partial] -o D.csv [--json D.json]`.

use super::shapes::{load, ShapeArgs};
use crate::io::write_atomic;
use crate::kendall::{pairwise_distances, Kind};
use crate::procrustes::Group;
use anyhow::Result;
use serde::Serialize;
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `distance`.
#[derive(clap::Args)]
pub(crate) struct Args {
    /// Shapes in correspondence: meshes sharing one connectivity, or `.npy` clouds (#points by
    /// 3); with `--chain L`, raw meshes of any connectivity.
    #[arg(required = true, num_args = 2..)]
    inputs: Vec<PathBuf>,
    /// riemannian (ρ, the geodesic distance in shape space), full (sin ρ) or partial
    /// (2 sin(ρ/2)) Procrustes distance.
    #[arg(long, value_parser = super::named::<Kind>(), default_value_t = Kind::Riemannian)]
    kind: Kind,
    /// Output CSV: a header row `name,INPUT1,INPUT2,...`, then one row per input starting with
    /// its name; the symmetric matrix in input order.
    #[arg(short = 'o', long)]
    out: PathBuf,
    /// Stats JSON with keys `inputs`, `matrix`, `group`, `kind`, `time_s` (default: OUT with
    /// the extension .json).
    #[arg(long)]
    json: Option<PathBuf>,
    #[command(flatten)]
    shape: ShapeArgs,
    #[command(flatten)]
    metric: super::shapes::MetricArgs,
}

#[derive(Serialize)]
struct Json<'a> {
    inputs: &'a [String],
    matrix: &'a [Vec<f64>],
    metric: crate::elastic::Metric,
    group: Group,
    /// Kendall's distance kind (null for srnf and h2).
    kind: Option<Kind>,
    /// The H² coefficients (null but for h2).
    coefficients: Option<crate::elastic::Coefficients>,
    time_s: f64,
}

/// A CSV field, quoted when it holds a comma, a quote or a line break.
fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

pub(crate) fn run(a: Args, progress: &super::CliProgress) -> Result<ExitCode> {
    let stats_path = super::check_outputs(&a.out, "csv", a.json.clone())?;
    let set = load(&a.inputs, &a.shape, progress)?;
    let t = std::time::Instant::now();
    use crate::elastic::Metric;
    let metric = a.metric.metric;
    if metric != Metric::Kendall && a.kind != Kind::Riemannian {
        anyhow::bail!("--kind is a Kendall distance; --metric {metric} has one distance");
    }
    let geo = a
        .metric
        .geodesic_options(crate::elastic::GeodesicOptions::default())?;
    let m = match metric {
        Metric::Kendall => pairwise_distances(&set.clouds, a.shape.group(), a.kind)?,
        _ => {
            let faces = set.faces.as_deref().ok_or_else(|| {
                anyhow::anyhow!("--metric {metric} needs the shapes' faces: give meshes, or --template MESH with .npy clouds")
            })?;
            crate::elastic::distance_matrix_with_progress(
                &set.clouds,
                Some(faces),
                metric,
                a.shape.group(),
                &geo,
                progress,
            )?
        }
    };
    let time_s = t.elapsed().as_secs_f64();
    write_atomic(&a.out, |w| {
        let header: Vec<String> = set.names.iter().map(|n| csv_field(n)).collect();
        writeln!(w, "name,{}", header.join(","))?;
        for (name, row) in set.names.iter().zip(&m) {
            let line: Vec<String> = row.iter().map(|x| format!("{x:?}")).collect();
            writeln!(w, "{},{}", csv_field(name), line.join(","))?;
        }
        Ok(())
    })?;
    let j = Json {
        inputs: &set.names,
        matrix: &m,
        metric,
        group: a.shape.group(),
        kind: (metric == Metric::Kendall).then_some(a.kind),
        coefficients: (metric == Metric::H2).then_some(geo.coefficients),
        time_s,
    };
    super::write_json(&stats_path, &j)?;
    println!(
        "{} shapes, {} pairs in {:.4} s ({}, {}, {}) -> {}",
        m.len(),
        m.len() * (m.len() - 1) / 2,
        time_s,
        metric,
        a.shape.group(),
        if metric == Metric::Kendall {
            a.kind.to_string()
        } else {
            "one distance".into()
        },
        a.out.display()
    );
    Ok(ExitCode::SUCCESS)
}
