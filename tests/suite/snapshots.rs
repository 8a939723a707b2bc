//! insta snapshots of rounded `check` and decimation summaries (never raw floats).

use crate::common::round_sig;
use serde::Serialize;
use sphereshape::decimate::{decimate, DecimateOptions};
use sphereshape::io::read_mesh;
use sphereshape::mesh::check::check;
use sphereshape::mesh::Mesh;
use sphereshape::shapes::{bumpy_blob, peanut, torus};

#[derive(Serialize)]
struct Summary {
    vertices: usize,
    edges: usize,
    faces: usize,
    euler_characteristic: i64,
    genus: Option<i64>,
    components: usize,
    boundary_edges: usize,
    non_manifold_edges: usize,
    non_manifold_vertices: usize,
    consistently_oriented: bool,
    degenerate_faces: usize,
    duplicate_faces: usize,
    area: f64,
    volume: f64,
    valid: bool,
    problems: Vec<String>,
}

fn summary(m: &Mesh) -> Summary {
    let r = check(m);
    Summary {
        vertices: r.vertices,
        edges: r.edges,
        faces: r.faces,
        euler_characteristic: r.euler_characteristic,
        genus: r.genus,
        components: r.components,
        boundary_edges: r.boundary_edges.len(),
        non_manifold_edges: r.non_manifold_edges.len(),
        non_manifold_vertices: r.non_manifold_vertices.len(),
        consistently_oriented: r.consistently_oriented,
        degenerate_faces: r.degenerate_faces.len(),
        duplicate_faces: r.duplicate_faces.len(),
        area: round_sig(r.area, 8),
        volume: round_sig(r.volume, 8),
        valid: r.is_valid_sphere(),
        problems: r.problems.clone(),
    }
}

#[test]
fn check_summaries_of_generated_shapes() {
    insta::assert_json_snapshot!("check_blob", summary(&bumpy_blob(3)));
    insta::assert_json_snapshot!("check_peanut", summary(&peanut(3)));
    insta::assert_json_snapshot!("check_torus", summary(&torus(24, 12)));
}

#[test]
fn check_summaries_of_fixtures() {
    let data = shared_data_or_return!("check_summaries_of_fixtures");
    for name in [
        "sphere642",
        "spot_keenan",
        "bunny_low",
        "wingnut",
        "negative_torus_genus1",
        "negative_cube_open",
    ] {
        let m = read_mesh(&data.join(format!("fixtures/{name}.obj")))
            .unwrap()
            .mesh;
        insta::assert_json_snapshot!(format!("check_{name}"), summary(&m));
    }
}

#[derive(Serialize)]
struct DecimationSummary {
    collapses: usize,
    fallback_collapses: usize,
    base_faces: Vec<[u32; 3]>,
    first_collapses: Vec<[u32; 2]>,
    max_cost: f64,
}

#[test]
fn decimation_summaries_of_generated_shapes() {
    for (name, m) in [("blob", bumpy_blob(3)), ("peanut", peanut(3))] {
        let (pm, stats) = decimate(&m, &DecimateOptions::default()).unwrap();
        let s = DecimationSummary {
            collapses: stats.collapses,
            fallback_collapses: stats.fallback_collapses,
            base_faces: pm.base_faces.iter().map(|(_, f)| *f).collect(),
            first_collapses: pm
                .collapses
                .iter()
                .take(8)
                .map(|c| [c.removed, c.survivor])
                .collect(),
            max_cost: round_sig(stats.max_cost, 6),
        };
        insta::assert_json_snapshot!(format!("decimate_{name}"), s);
    }
}
