//! `sphereshape pca INPUTS... --modes k -o DIR`: tangent PCA at the Fréchet mean.

use super::shapes::{load, write_picture, write_preshape_mesh, PictureArgs, ShapeArgs};
use crate::io::write_atomic;
use crate::kendall::karcher_pca;
use crate::plot::{BarChart, LegendPosition};
use crate::render::Panel;
use anyhow::{Context, Result};
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `pca`.
#[derive(clap::Args)]
pub(crate) struct Args {
    /// Shapes in correspondence: meshes sharing one connectivity, or `.npy` clouds (#points by 3).
    #[arg(required = true, num_args = 2..)]
    inputs: Vec<PathBuf>,
    /// Number of principal modes to export (at most the number kept by the decomposition).
    #[arg(long, default_value_t = 3)]
    modes: usize,
    /// Shapes written along each mode at these multiples of its standard deviation.
    #[arg(long, default_value = "-2,-1,1,2", allow_hyphen_values = true)]
    steps: String,
    #[command(flatten)]
    shape: ShapeArgs,
    #[command(flatten)]
    picture: PictureArgs,
    /// Output folder: variance.csv, variance.md, variance.png (bar chart of the variance
    /// explained per mode and cumulated), stats.json, mean.obj, mode{j}_{t}sd.obj, and modes.png:
    /// one row per exported mode j (top to bottom), one column per step t in increasing order
    /// with the mean μ (t = 0) inserted, i.e. the shapes exp_μ(t·σ_j·e_j), one scale, one view.
    #[arg(short = 'o', long)]
    out: PathBuf,
    /// Stats JSON path (default: OUT/stats.json).
    #[arg(long)]
    json: Option<PathBuf>,
}

/// The variance table as CSV (full precision) and Markdown, and the variance chart, in `out`.
fn write_variance(
    out: &std::path::Path,
    pca: &crate::kendall::TangentPca,
    cumulative: &[f64],
    shapes: usize,
) -> Result<()> {
    write_atomic(&out.join("variance.csv"), |w| {
        writeln!(w, "mode,eigenvalue,std_dev,explained,cumulative")?;
        for (j, cum) in cumulative.iter().enumerate() {
            writeln!(
                w,
                "{},{:?},{:?},{:?},{:?}",
                j + 1,
                pca.eigenvalues[j],
                pca.std_devs[j],
                pca.explained[j],
                cum
            )?;
        }
        Ok(())
    })?;
    write_atomic(&out.join("variance.md"), |w| {
        writeln!(
            w,
            "| mode | variance | σ (rad) | explained | cumulative |\n|---|---|---|---|---|"
        )?;
        for (j, cum) in cumulative.iter().enumerate() {
            writeln!(
                w,
                "| {} | {:.4e} | {:.4} | {:.1} % | {:.1} % |",
                j + 1,
                pca.eigenvalues[j],
                pca.std_devs[j],
                100.0 * pca.explained[j],
                100.0 * cum
            )?;
        }
        Ok(())
    })?;
    if !pca.explained.is_empty() {
        let names: Vec<String> = (1..=pca.explained.len()).map(|j| j.to_string()).collect();
        let names: Vec<&str> = names.iter().map(String::as_str).collect();
        let pct = |v: &[f64]| v.iter().map(|e| 100.0 * e).collect::<Vec<f64>>();
        let (each, cum) = (pct(&pca.explained), pct(cumulative));
        let mut chart = BarChart::categories(
            format!("tangent PCA of {} shapes: variance explained", shapes),
            &names,
            &[("per mode", &each), ("cumulative", &cum)],
        );
        chart.x_label = "mode".to_string();
        chart.y_label = "% of the total variance".to_string();
        // The cumulative bars reach 100 % on the right; the left is lower.
        chart.legend = LegendPosition::UpperLeft;
        let p = out.join("variance.png");
        chart
            .write_png(&p, 800, 500)
            .with_context(|| format!("writing {}", p.display()))?;
    }
    Ok(())
}

pub(crate) fn run(a: Args, progress: &super::CliProgress) -> Result<ExitCode> {
    let steps: Vec<f64> = a
        .steps
        .split(',')
        .map(|s| {
            s.trim()
                .parse::<f64>()
                .map_err(|e| anyhow::anyhow!("--steps {s}: {e}"))
        })
        .collect::<Result<_>>()?;
    if let Some(s) = steps.iter().find(|s| !s.is_finite()) {
        anyhow::bail!("--steps: {s} is not a finite number");
    }
    crate::io::prepare_output_dir(&a.out)?;
    let stats_path = super::dir_stats_path(&a.out, a.json.clone());
    super::check_out(&stats_path, "json")?;
    let set = load(&a.inputs, &a.shape, progress)?;
    let run = karcher_pca(&set.clouds, a.shape.group())?;
    let (mean, pca, time_s) = (&run.mean, &run.pca, run.time_s);
    write_preshape_mesh(&a.out.join("mean.obj"), &mean.mean, &set)?;
    let k = a.modes.min(pca.modes.len());
    let mut written = Vec::new();
    for j in 0..k {
        for &s in &steps {
            let shape = pca.mode_shape(j, s)?;
            let p = a.out.join(format!("mode{}_{:+}sd.obj", j + 1, s));
            write_preshape_mesh(&p, &shape, &set)?;
            written.push(p.display().to_string());
        }
    }
    let mut columns: Vec<f64> = steps.iter().copied().chain([0.0]).collect();
    columns.sort_by(f64::total_cmp);
    columns.dedup();
    let mut picture_size = None;
    if let (Some(_), true) = (&set.faces, k > 0) {
        let mut panels = Vec::with_capacity(k * columns.len());
        for j in 0..k {
            for &s in &columns {
                let shape = if s == 0.0 {
                    mean.mean.clone()
                } else {
                    pca.mode_shape(j, s)?
                };
                panels.push(Panel::new(set.mesh_of(&shape).context("faces")??));
            }
        }
        let r = write_picture(
            &a.out.join("modes.png"),
            &panels,
            columns.len() as u32,
            &a.picture,
        )?;
        picture_size = Some((r.image.width, r.image.height));
    }
    let cumulative: Vec<f64> = pca
        .explained
        .iter()
        .scan(0.0, |c, e| {
            *c += e;
            Some(*c)
        })
        .collect();
    write_variance(&a.out, pca, &cumulative, set.clouds.len())?;
    let mut j = run.stats();
    j.inputs = Some(set.names.clone());
    j.mode_meshes = written;
    j.picture_steps = columns;
    j.picture_size = picture_size;
    super::write_json(&stats_path, &j)?;
    let shown: Vec<String> = pca
        .explained
        .iter()
        .take(k)
        .map(|e| format!("{:.1} %", 100.0 * e))
        .collect();
    println!(
        "tangent PCA of {} shapes: {} modes kept, first {k} explain {} ({:.3} s) -> {}",
        set.clouds.len(),
        pca.modes.len(),
        shown.join(", "),
        time_s,
        a.out.display()
    );
    Ok(ExitCode::SUCCESS)
}
