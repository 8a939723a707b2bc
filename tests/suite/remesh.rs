//! Remeshing over the icosphere K: point location, interpolation, normals, quality report.

use crate::common::round_sig;
use serde::Serialize;
use sphereshape::io::read_mesh;
use sphereshape::mesh::geometry::{cross, dot, norm, normalize, sub, vertex_normals};
use sphereshape::mesh::Mesh;
use sphereshape::remesh::SphereLocator;
use sphereshape::remesh::{
    quality_report, remesh, NormalSource, ParametrizedSurface, Remesh, RemeshError,
};
use sphereshape::shapes::bumpy_blob;
use sphereshape::sphere::icosphere;

/// A real (optimized, non-trivial) parametrization of a small generated surface.
fn blob_with_param() -> (Mesh, Mesh) {
    let surf = bumpy_blob(2);
    let sphere = crate::common::default_sphere(&surf);
    (surf, sphere)
}

/// Remesh of `surface` with its parametrization `sphere` over `k`.
fn remesh_pair(
    surface: &Mesh,
    sphere: &Mesh,
    k: &Mesh,
    normals: NormalSource,
) -> Result<Remesh, RemeshError> {
    remesh(
        &ParametrizedSurface::new(surface.clone(), sphere)?,
        k,
        normals,
    )
}

#[test]
fn remeshing_at_the_own_sphere_points_returns_the_input_vertices() {
    let (surf, sphere) = blob_with_param();
    // K := the parametrization itself, so every query is exactly a vertex of some triangle.
    let r = remesh_pair(&surf, &sphere, &sphere, NormalSource::Vertex).unwrap();
    let diag = sphereshape::mesh::geometry::bbox_diagonal(&surf);
    let mut worst = 0.0f64;
    for (a, b) in r.mesh.positions().iter().zip(surf.positions()) {
        worst = worst.max(norm(sub(*a, *b)));
    }
    assert!(worst <= 1e-12 * diag, "worst vertex error {worst:e}");
    assert_eq!(r.counters.fallbacks, 0);
    // At a vertex the interpolated normal is that vertex's normal.
    let vn = vertex_normals(&surf);
    for (a, b) in r.normals.iter().zip(&vn) {
        assert!(norm(sub(*a, *b)) < 1e-12);
    }
}

#[test]
fn unit_icosphere_remeshed_over_itself_is_the_identity() {
    for level in [0, 2, 4] {
        let k = icosphere(level).unwrap();
        let r = remesh_pair(&k, &k, &k, NormalSource::Vertex).unwrap();
        for (a, b) in r.mesh.positions().iter().zip(k.positions()) {
            assert!(norm(sub(*a, *b)) <= 1e-15, "level {level}: {a:?} vs {b:?}");
        }
        assert_eq!(r.mesh.faces(), k.faces());
    }
    // Finer K over a coarser icosphere: the coarse vertices come first in the fixed order, so
    // they are reproduced exactly, and every other point lies on a chord triangle (radius < 1).
    let coarse = icosphere(2).unwrap();
    let fine = icosphere(4).unwrap();
    let r = remesh_pair(&coarse, &coarse, &fine, NormalSource::Face).unwrap();
    // A point on a chord triangle is no closer to the centre than the nearest face plane.
    let inner = coarse
        .faces()
        .iter()
        .map(|f| {
            let [a, b, c] = f.map(|v| coarse.positions()[v as usize]);
            dot(normalize(cross(sub(b, a), sub(c, a))).unwrap(), a)
        })
        .fold(f64::INFINITY, f64::min);
    for (i, p) in r.mesh.positions().iter().enumerate() {
        if i < coarse.num_vertices() {
            assert!(norm(sub(*p, coarse.positions()[i])) <= 1e-15);
        } else {
            assert!(
                norm(*p) < 1.0 + 1e-15 && norm(*p) >= inner - 1e-15,
                "point {i}: radius {} below the nearest face plane {inner}",
                norm(*p)
            );
        }
    }
    // Face normals of a convex polyhedron point outward: along the position, roughly.
    for (p, n) in r.mesh.positions().iter().zip(&r.normals) {
        assert!(dot(normalize(*p).unwrap(), *n) > 0.95);
    }
}

#[test]
fn every_k_vertex_is_located_in_a_face_that_contains_it() {
    let (_, sphere) = blob_with_param();
    let loc = SphereLocator::new(&sphere).unwrap();
    let k = icosphere(4).unwrap();
    // Queries: K's vertices, the parametrization's own vertices (on three or more faces) and
    // normalized edge midpoints (on or next to an edge).
    let mut queries: Vec<[f64; 3]> = k.positions().to_vec();
    queries.extend_from_slice(sphere.positions());
    for f in sphere.faces() {
        let p = sphere.positions();
        queries.push(
            normalize(sphereshape::mesh::geometry::add(
                p[f[0] as usize],
                p[f[1] as usize],
            ))
            .unwrap(),
        );
    }
    let (found, counters) = loc.locate_all(&queries);
    assert_eq!(counters.fallbacks, 0);
    for (i, (q, l)) in queries.iter().zip(&found).enumerate() {
        assert!(loc.contains(l.face, *q), "query {i} not in its face");
        let s: f64 = l.bary.iter().sum();
        assert!((s - 1.0).abs() < 1e-14 && l.bary.iter().all(|&b| b >= 0.0));
        // Containment by brute force: at least one face, and when several, the point is on a
        // shared boundary, i.e. its located face has a zero barycentric coordinate to rounding.
        let containing: Vec<u32> = (0..sphere.num_faces() as u32)
            .filter(|&f| loc.contains(f, *q))
            .collect();
        assert!(containing.contains(&l.face));
        if containing.len() > 1 {
            let min_b = l.bary.iter().cloned().fold(1.0, f64::min);
            assert!(
                min_b < 1e-12,
                "query {i} in {containing:?}, bary {:?}",
                l.bary
            );
        }
    }
}

#[test]
fn flipped_or_double_covers_and_mismatched_pairs_are_rejected() {
    let k = icosphere(2).unwrap();
    // Move one vertex across its neighbours: some triangle flips.
    let mut p = k.positions().to_vec();
    p[0] = [-p[0][0], -p[0][1], -p[0][2]];
    let bad = k.with_positions(p).unwrap();
    assert!(matches!(
        SphereLocator::new(&bad),
        Err(RemeshError::Flipped { .. })
    ));
    // Not on the sphere.
    let blob = bumpy_blob(2);
    assert!(matches!(
        SphereLocator::new(&blob),
        Err(RemeshError::NotOnSphere { .. })
    ));
    // Different faces between surface and sphere.
    let mut faces = k.faces().to_vec();
    faces.swap(0, 1);
    let other = Mesh::new(k.positions().to_vec(), faces).unwrap();
    let e = ParametrizedSurface::new(k.clone(), &other).unwrap_err();
    assert!(
        matches!(e, RemeshError::FaceMismatch { face: 0, .. }),
        "{e}"
    );
    let e = ParametrizedSurface::new(icosphere(1).unwrap(), &k).unwrap_err();
    assert!(e.to_string().contains("vertices"), "{e}");
}

#[test]
fn remesh_of_a_blob_converges_to_the_surface() {
    // A deformed icosphere is parametrized bijectively by the icosphere it was made from;
    // remeshing over finer K gets closer to the input.
    let surf = bumpy_blob(3);
    let sphere = icosphere(3).unwrap();
    let ps = ParametrizedSurface::new(surf.clone(), &sphere).unwrap();
    let mut last = f64::INFINITY;
    for level in [1, 2, 3] {
        let r = remesh(&ps, &icosphere(level).unwrap(), NormalSource::Vertex).unwrap();
        let q = quality_report(&surf, &r.mesh);
        assert!(q.hausdorff_rel < last, "level {level}: {}", q.hausdorff_rel);
        assert!(q.rms_rel <= q.hausdorff_rel);
        last = q.hausdorff_rel;
    }
    // At level 3 K is the blob's own triangulation, and at level 4 a refinement of it: the
    // remesh lies on the input (distance ≈ 0).
    let r = remesh(&ps, &icosphere(4).unwrap(), NormalSource::Vertex).unwrap();
    let h = quality_report(&surf, &r.mesh).hausdorff_rel;
    assert!(h < 1e-12, "{h:e}");
}

#[derive(Serialize)]
struct QualitySnapshot {
    mesh: String,
    level: u32,
    hausdorff_rel: f64,
    rms_rel: f64,
    remesh_min_angle_mean_deg: f64,
    remesh_min_angle_hist_percent: Vec<f64>,
    remesh_mean_aspect: f64,
    fallbacks: usize,
}

#[test]
fn fixture_remesh_quality_snapshot() {
    let data = shared_data_or_return!("fixture_remesh_quality_snapshot");
    let mut snaps = Vec::new();
    for name in ["spot_low", "bunny_low"] {
        let surf = read_mesh(&data.join(format!("fixtures/{name}.obj")))
            .unwrap()
            .mesh;
        let sphere = crate::common::default_sphere(&surf);
        let level = 4;
        let r = remesh_pair(
            &surf,
            &sphere,
            &icosphere(level).unwrap(),
            NormalSource::Vertex,
        )
        .unwrap();
        let q = quality_report(&surf, &r.mesh);
        assert!(q.hausdorff_rel < 0.05, "{name}: {}", q.hausdorff_rel);
        snaps.push(QualitySnapshot {
            mesh: name.into(),
            level,
            hausdorff_rel: round_sig(q.hausdorff_rel, 3),
            rms_rel: round_sig(q.rms_rel, 3),
            remesh_min_angle_mean_deg: round_sig(q.remesh_quality.mean_min_angle_deg, 3),
            // Percent of triangles per 5° bin, to 0.1 %: robust to the last bits of the map.
            remesh_min_angle_hist_percent: q
                .remesh_quality
                .min_angle_hist
                .iter()
                .map(|&c| (1000.0 * c as f64 / r.mesh.num_faces() as f64).round() / 10.0)
                .collect(),
            remesh_mean_aspect: round_sig(q.remesh_quality.mean_aspect_ratio, 3),
            fallbacks: r.counters.fallbacks,
        });
    }
    insta::assert_json_snapshot!("fixture_remesh_quality", snaps);
}
