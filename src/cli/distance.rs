//! `sphereshape distance INPUTS... [--group o3|so3] [--kind riemannian|full|partial] -o D.csv [--json D.json]`.

use super::shapes::{load, ShapeArgs};
use anyhow::Result;
use serde::Serialize;
use sphereshape::io::atomic::write_atomic;
use sphereshape::kendall::{pairwise_distances, Kind};
use sphereshape::procrustes::Group;
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `distance`.
#[derive(clap::Args)]
pub struct Args {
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
}

#[derive(Serialize)]
struct Json<'a> {
    inputs: &'a [String],
    matrix: &'a [Vec<f64>],
    group: Group,
    kind: Kind,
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

pub fn run(a: Args, progress: &super::CliProgress) -> Result<ExitCode> {
    let stats_path = super::check_outputs(&a.out, "csv", a.json.clone())?;
    let set = load(&a.inputs, &a.shape, progress)?;
    let t = std::time::Instant::now();
    let m = pairwise_distances(&set.clouds, a.shape.group, a.kind)?;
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
        group: a.shape.group,
        kind: a.kind,
        time_s,
    };
    super::write_json(&stats_path, &j)?;
    println!(
        "{} shapes, {} pairs in {:.4} s ({}, {}) -> {}",
        m.len(),
        m.len() * (m.len() - 1) / 2,
        time_s,
        a.shape.group,
        a.kind,
        a.out.display()
    );
    Ok(ExitCode::SUCCESS)
}
