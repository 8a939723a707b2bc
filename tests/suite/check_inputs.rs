//! `check` on synthetic bad inputs and on every mesh of `../shared/data`.

use crate::common::octahedron;
use sphereshape::io::read_mesh;
use sphereshape::mesh::check::{check, CheckReport};
use sphereshape::mesh::{Mesh, MeshError};
use sphereshape::shapes::{bumpy_blob, torus};

/// Asserts that one of the report's problems mentions `text`.
fn assert_problem(r: &CheckReport, text: &str) {
    assert!(
        r.problems.iter().any(|m| m.contains(text)),
        "`{text}` in none of {:?}",
        r.problems
    );
}

#[test]
fn valid_octahedron_passes() {
    let (p, f) = octahedron();
    let r = check(&Mesh::new(p, f).unwrap());
    assert!(r.is_valid_sphere(), "{:?}", r.problems);
    assert_eq!(
        (
            r.vertices,
            r.edges,
            r.faces,
            r.euler_characteristic,
            r.genus
        ),
        (6, 12, 8, 2, Some(0))
    );
    assert!((r.volume - 4.0 / 3.0).abs() < 1e-14);
    assert!((r.area - 8.0 * 3f64.sqrt() / 2.0).abs() < 1e-14);
}

#[test]
fn open_mesh_names_its_boundary_edges() {
    let (p, mut f) = octahedron();
    f.remove(0);
    let r = check(&Mesh::new(p, f).unwrap());
    assert!(!r.is_valid_sphere());
    assert_eq!(r.boundary_edges, vec![[0, 2], [0, 4], [2, 4]]);
    assert!(r.problems[0].starts_with("open: 3 boundary edges"));
    assert_eq!(r.genus, None);
}

#[test]
fn non_manifold_edge_is_found() {
    // A fin: an extra triangle on edge (0, 2) with a new apex.
    let (mut p, mut f) = octahedron();
    p.push([1.0, 1.0, 1.0]);
    f.push([0, 2, 6]);
    let r = check(&Mesh::new(p, f).unwrap());
    assert_eq!(r.non_manifold_edges, vec![[0, 2]]);
    assert!(r
        .problems
        .iter()
        .any(|m| m.contains("non-manifold edges") && m.contains("(0, 2)")));
}

#[test]
fn bow_tie_vertex_is_found() {
    // Two octahedra sharing exactly one vertex (vertex 0 of the first = vertex 1 of the second).
    let (p, f) = octahedron();
    let mut pos = p.clone();
    let mut faces = f.clone();
    let off = pos.len() as u32;
    for q in &p {
        pos.push([q[0] + 2.0, q[1], q[2]]);
    }
    for t in &f {
        faces.push(t.map(|v| if v == 1 { 0 } else { v + off }));
    }
    let r = check(&Mesh::new(pos, faces).unwrap());
    assert_eq!(r.non_manifold_vertices, vec![0]);
    assert!(r.unreferenced_vertices.contains(&(off + 1)));
    assert!(!r.is_valid_sphere());
}

#[test]
fn two_components_are_counted() {
    let (p, f) = octahedron();
    let mut pos = p.clone();
    let mut faces = f.clone();
    let off = pos.len() as u32;
    pos.extend(p.iter().map(|q| [q[0] + 5.0, q[1], q[2]]));
    faces.extend(f.iter().map(|t| t.map(|v| v + off)));
    let r = check(&Mesh::new(pos, faces).unwrap());
    assert_eq!(r.components, 2);
    assert_eq!(r.euler_characteristic, 4);
    assert_problem(&r, "2 connected components");
}

#[test]
fn torus_has_genus_one() {
    let r = check(&torus(24, 12));
    assert_eq!(r.genus, Some(1));
    assert_eq!(r.euler_characteristic, 0);
    assert_problem(&r, "genus 1");
}

#[test]
fn one_flipped_face_is_named() {
    let m = bumpy_blob(2);
    let (p, mut f) = m.into_parts();
    f[17].swap(1, 2);
    let r = check(&Mesh::new(p, f).unwrap());
    assert!(!r.consistently_oriented);
    assert_eq!(r.inconsistent_edges.len(), 3);
    assert_eq!(r.flipped_faces, vec![17]);
    assert_problem(&r, "flipping 1 faces fixes it: 17");
}

#[test]
fn duplicate_face_is_named() {
    let (p, mut f) = octahedron();
    f.push([4, 0, 2]);
    let r = check(&Mesh::new(p, f).unwrap());
    assert_eq!(r.duplicate_faces, vec![[0, 8]]);
    assert!(!r.is_valid_sphere());
}

#[test]
fn degenerate_faces_are_named() {
    // Collinear corners: move vertex 4 onto the segment between 0 and 2.
    let (mut p, f) = octahedron();
    p[4] = [0.5, 0.5, 0.0];
    let r = check(&Mesh::new(p, f.clone()).unwrap());
    assert_eq!(r.degenerate_faces, vec![0]);
    // Repeated vertex index.
    let (p, mut f2) = octahedron();
    f2[3] = [3, 3, 4];
    let r = check(&Mesh::new(p, f2).unwrap());
    assert!(r.degenerate_faces.contains(&3));
}

#[test]
fn nan_and_out_of_range_are_refused_by_the_constructor() {
    let (mut p, f) = octahedron();
    p[3][1] = f64::NAN;
    assert!(matches!(
        Mesh::new(p, f.clone()),
        Err(MeshError::NonFinite { vertex: 3, .. })
    ));
    let (p, mut f) = octahedron();
    f[5][2] = 6;
    assert!(matches!(
        Mesh::new(p, f),
        Err(MeshError::IndexOutOfRange {
            face: 5,
            index: 6,
            ..
        })
    ));
    assert!(matches!(
        Mesh::new(vec![], vec![]),
        Err(MeshError::Empty { .. })
    ));
}

#[test]
fn every_shared_mesh_parses_and_passes_check_except_the_negatives() {
    let data = shared_data_or_return!("every_shared_mesh_parses_and_passes_check");
    let files = crate::common::all_obj(&data);
    assert!(
        files.len() >= 60,
        "expected the full shared set, found {}",
        files.len()
    );
    for path in files {
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        let mesh = read_mesh(&path)
            .unwrap_or_else(|e| panic!("{name}: {e}"))
            .mesh;
        let r = check(&mesh);
        match name.as_str() {
            "negative_torus_genus1.obj" => {
                assert_eq!(r.genus, Some(1), "{name}");
                assert!(r.boundary_edges.is_empty());
                assert!(!r.is_valid_sphere());
            }
            "negative_cube_open.obj" => {
                assert!(!r.boundary_edges.is_empty(), "{name}");
                assert!(r.problems[0].starts_with("open:"));
            }
            _ => {
                assert!(r.is_valid_sphere(), "{name}: {:?}", r.problems);
                assert!(r.volume > 0.0, "{name}: inward orientation");
            }
        }
    }
}
