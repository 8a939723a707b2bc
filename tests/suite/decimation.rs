//! Progressive decimation: invariants after every collapse, exact replay, levels, records.

use sphereshape::decimate::{decimate, DecimateOptions, ProgressiveMesh, Record};
use sphereshape::io::read_mesh;
use sphereshape::mesh::check::DEGENERATE_REL;
use sphereshape::mesh::geometry::{dot, norm, sub, triangle_cross};
use sphereshape::mesh::Connectivity;
use sphereshape::mesh::Mesh;
use sphereshape::shapes::{bumpy_blob, peanut};

fn degenerate(p: &[[f64; 3]], f: [u32; 3]) -> bool {
    let [a, b, c] = f.map(|v| p[v as usize]);
    let l2 = [sub(a, b), sub(b, c), sub(c, a)]
        .iter()
        .map(|d| dot(*d, *d))
        .fold(0.0, f64::max);
    norm(triangle_cross(a, b, c)) <= DEGENERATE_REL * l2
}

/// Decimates to the tetrahedron, replaying the collapses on a fresh connectivity and validating
/// the whole structure (closed, oriented, manifold, χ = 2) after every single collapse; checks
/// that no non-fallback collapse leaves a degenerate face and that the replay is exact.
fn full_invariants(name: &str, mesh: &Mesh) -> ProgressiveMesh {
    let (pm, stats) = decimate(mesh, &DecimateOptions::default()).unwrap();
    assert_eq!(pm.base_vertices(), 4, "{name}");
    assert_eq!(stats.collapses, mesh.num_vertices() - 4);
    let mut c = Connectivity::new(mesh);
    c.validate().unwrap();
    for (i, rec) in pm.collapses.iter().enumerate() {
        let again = c.collapse(rec.removed, rec.survivor).unwrap();
        assert_eq!(&again, rec, "{name}: collapse {i} differs on replay");
        c.validate()
            .unwrap_or_else(|e| panic!("{name}: after collapse {i}: {e}"));
        if !pm.fallback[i] {
            for &f in &rec.faces_changed {
                assert!(
                    !degenerate(mesh.positions(), c.face(f)),
                    "{name}: collapse {i} made face {f} degenerate"
                );
            }
        }
    }
    assert_eq!(c.live_vertices(), 4);
    assert_eq!(c.live_faces(), 4);
    // Vertex splits back up, validating on the way.
    for (i, rec) in pm.collapses.iter().enumerate().rev() {
        c.split(rec).unwrap();
        if i % 97 == 0 {
            c.validate()
                .unwrap_or_else(|e| panic!("{name}: after split {i}: {e}"));
        }
    }
    for (fi, f) in mesh.faces().iter().enumerate() {
        assert_eq!(c.face(fi as u32), *f, "{name}: face {fi}");
    }
    pm.verify_replay().unwrap();
    pm
}

#[test]
fn generated_shapes_keep_invariants_after_every_collapse() {
    full_invariants("blob", &bumpy_blob(3));
    full_invariants("peanut", &peanut(3));
}

#[test]
fn fixtures_keep_invariants_after_every_collapse() {
    let data = shared_data_or_return!("fixtures_keep_invariants_after_every_collapse");
    for entry in crate::common::all_obj(&data.join("fixtures")) {
        let name = entry.file_name().unwrap().to_string_lossy().to_string();
        if name.starts_with("negative_") {
            continue;
        }
        let mesh = read_mesh(&entry).unwrap().mesh;
        full_invariants(&name, &mesh);
    }
}

#[test]
fn bunny_hr_reaches_the_tetrahedron_and_replays_bitwise() {
    let data = shared_data_or_return!("bunny_hr_reaches_the_tetrahedron_and_replays_bitwise");
    let mesh = read_mesh(&data.join("paper/bunny_hr.obj")).unwrap().mesh;
    assert_eq!(mesh.num_vertices(), 29834);
    let (pm, stats) = decimate(&mesh, &DecimateOptions::default()).unwrap();
    assert_eq!(pm.base_vertices(), 4);
    assert_eq!(stats.collapses, 29830);
    let restored = pm.replay_all().unwrap();
    let (back, ids) = restored.to_mesh(mesh.positions()).unwrap();
    assert_eq!(ids, (0..29834).collect::<Vec<u32>>());
    // Bitwise: compare the bit patterns, not approximate values.
    for (a, b) in back.positions().iter().zip(mesh.positions()) {
        assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits));
    }
    assert_eq!(back.faces(), mesh.faces());
    // Levels: subsets of the input with identical positions, each a valid genus-0 mesh.
    for n in [4usize, 100, 1000, 15000] {
        let lvl = pm.level(n).unwrap();
        assert_eq!(lvl.mesh.num_vertices(), n);
        assert_eq!(lvl.mesh.num_faces(), 2 * n - 4);
        lvl.mesh.require_genus_zero().unwrap();
        for (i, &id) in lvl.vertex_ids.iter().enumerate() {
            assert_eq!(
                lvl.mesh.positions()[i].map(f64::to_bits),
                mesh.positions()[id as usize].map(f64::to_bits)
            );
        }
    }
    // The record survives JSON and is checked on load.
    let json = serde_json::to_string(&pm.record()).unwrap();
    let rec: Record = serde_json::from_str(&json).unwrap();
    let pm2 = ProgressiveMesh::from_record(mesh.clone(), rec).unwrap();
    assert_eq!(pm2.collapses, pm.collapses);
    let mut bad: Record = serde_json::from_str(&json).unwrap();
    bad.collapses.swap(10, 20000);
    assert!(ProgressiveMesh::from_record(mesh, bad).is_err());
}

#[test]
fn decimation_is_deterministic() {
    let m = peanut(3);
    let (a, _) = decimate(&m, &DecimateOptions::default()).unwrap();
    let (b, _) = decimate(&m, &DecimateOptions::default()).unwrap();
    assert_eq!(a.collapses, b.collapses);
    assert_eq!(
        a.costs.iter().map(|c| c.to_bits()).collect::<Vec<_>>(),
        b.costs.iter().map(|c| c.to_bits()).collect::<Vec<_>>()
    );
}
