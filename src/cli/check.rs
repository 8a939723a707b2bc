//! `sphereshape check MESH [--json PATH|-]`.

use crate::mesh::check::check;
use anyhow::Result;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `check`.
#[derive(clap::Args)]
pub(crate) struct Args {
    /// Mesh file (.obj, .ply, .off, .stl).
    mesh: PathBuf,
    /// Also write the full report as JSON (all element indices included) to PATH, or to stdout
    /// with `-` (then the text report is not printed).
    #[arg(long, value_name = "PATH")]
    json: Option<PathBuf>,
}

pub(crate) fn run(a: Args) -> Result<ExitCode> {
    let to_stdout = a.json.as_deref() == Some(std::path::Path::new("-"));
    if let (Some(p), false) = (&a.json, to_stdout) {
        super::check_out(p, "json")?;
    }
    let mesh = super::load_mesh(&a.mesh)?;
    let mut j = check(&mesh).stats();
    j.path = Some(a.mesh.display().to_string());
    let (r, valid) = (&j.report, j.valid);
    if to_stdout {
        println!("{}", serde_json::to_string_pretty(&j)?);
    } else {
        if let Some(p) = &a.json {
            super::write_json(p, &j)?;
        }
        let name = a.mesh.display();
        if valid {
            println!("{name}: OK, closed connected genus-0 surface");
        } else {
            println!("{name}: NOT a valid genus-0 surface");
        }
        let genus = r.genus.map_or("undefined".to_string(), |g| g.to_string());
        println!(
            "  vertices {}  edges {}  faces {}  Euler characteristic {}  genus {}  components {}",
            r.vertices, r.edges, r.faces, r.euler_characteristic, genus, r.components
        );
        println!(
            "  boundary edges {}  non-manifold edges {}  non-manifold vertices {}  orientation {}",
            r.boundary_edges.len(),
            r.non_manifold_edges.len(),
            r.non_manifold_vertices.len(),
            if r.consistently_oriented {
                "consistent"
            } else {
                "INCONSISTENT"
            }
        );
        println!(
            "  degenerate faces {}  duplicate faces {}  unreferenced vertices {}",
            r.degenerate_faces.len(),
            r.duplicate_faces.len(),
            r.unreferenced_vertices.len()
        );
        println!(
            "  area {}  volume {}  bbox [{}, {}, {}] .. [{}, {}, {}]",
            r.area,
            r.volume,
            r.bbox_min[0],
            r.bbox_min[1],
            r.bbox_min[2],
            r.bbox_max[0],
            r.bbox_max[1],
            r.bbox_max[2]
        );
        for p in &r.problems {
            println!("  problem: {p}");
        }
        for w in &r.warnings {
            println!("  warning: {w}");
        }
    }
    Ok(if valid {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}
