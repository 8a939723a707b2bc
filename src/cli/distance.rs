//! `sphereshape distance INPUTS... [--group o3|so3] [--kind riemannian|full|partial] -o D.csv [--json D.json]`.

use super::shapes::{group_name, load_shapes, parse_group, parse_kind};
use anyhow::Result;
use serde::Serialize;
use sphereshape::io::atomic::write_atomic;
use sphereshape::kendall::{pairwise_distances, Group, Kind};
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `distance`.
#[derive(clap::Args)]
pub struct Args {
    /// Shapes in correspondence: meshes sharing one connectivity, or `.npy` clouds (#points by 3).
    #[arg(required = true, num_args = 2..)]
    inputs: Vec<PathBuf>,
    /// Orthogonal group quotiented out: o3 (rotations and reflections, the seed's default) or so3.
    #[arg(long, default_value = "o3", value_parser = parse_group)]
    group: Group,
    /// riemannian (ρ), full (sin ρ) or partial (2 sin(ρ/2)) Procrustes distance.
    #[arg(long, default_value = "riemannian", value_parser = parse_kind)]
    kind: Kind,
    /// Output CSV: the symmetric matrix, rows and columns in input order, no header.
    #[arg(short = 'o', long)]
    out: PathBuf,
    /// JSON with keys `inputs`, `matrix`, `group`, `kind`, `time_s` (default: OUT.json).
    #[arg(long)]
    json: Option<PathBuf>,
    /// Raw meshes through the whole pipeline first.
    #[command(flatten)]
    chain: super::chain::ChainArgs,
}

#[derive(Serialize)]
struct Json<'a> {
    inputs: Vec<String>,
    matrix: &'a [Vec<f64>],
    group: &'static str,
    kind: &'static str,
    time_s: f64,
}

pub fn run(a: Args) -> Result<ExitCode> {
    let set = load_shapes(&a.inputs, None, &a.chain)?;
    let t = std::time::Instant::now();
    let m = pairwise_distances(&set.clouds, a.group, a.kind)?;
    let time_s = t.elapsed().as_secs_f64();
    write_atomic(&a.out, |w| {
        for row in &m {
            let line: Vec<String> = row.iter().map(|x| format!("{x:?}")).collect();
            writeln!(w, "{}", line.join(","))?;
        }
        Ok(())
    })?;
    let kind = match a.kind {
        Kind::Riemannian => "riemannian",
        Kind::Full => "full",
        Kind::Partial => "partial",
    };
    let j = Json {
        inputs: a.inputs.iter().map(|p| p.display().to_string()).collect(),
        matrix: &m,
        group: group_name(a.group),
        kind,
        time_s,
    };
    super::write_json(&super::stats_path(&a.out, a.json), &j)?;
    println!(
        "{} shapes, {} pairs in {:.4} s ({}, {kind}) -> {}",
        m.len(),
        m.len() * (m.len() - 1) / 2,
        time_s,
        group_name(a.group),
        a.out.display()
    );
    Ok(ExitCode::SUCCESS)
}
