//! Cross-check of `check` against trimesh and pymeshlab, through the `.npy` written by
//! `validation/check_reference.py` (run by `validation/test_all.sh` before `cargo test`).

use sphereshape::io::read_mesh;
use sphereshape::io::read_npy_f64_matrix;
use sphereshape::mesh::check::check;
use std::path::PathBuf;

/// Where the pymeshlab wheel's sample bunny sits in the project venv.
fn pymeshlab_bunny() -> Option<PathBuf> {
    let venv = std::env::var("SPHERESHAPE_VENV")
        .map(PathBuf::from)
        .unwrap_or_else(|_| crate::common::root().join("validation/.venv"));
    let lib = venv.join("lib");
    for entry in std::fs::read_dir(lib).ok()?.flatten() {
        let p = entry
            .path()
            .join("site-packages/pymeshlab/tests/sample_meshes/bunny.obj");
        if p.is_file() {
            return Some(p);
        }
    }
    None
}

fn rel_close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * a.abs().max(b.abs()).max(f64::MIN_POSITIVE)
}

#[test]
fn check_agrees_with_trimesh_and_pymeshlab() {
    let test = "check_agrees_with_trimesh_and_pymeshlab";
    let Some(npy) = crate::common::reference_file(test, "check_reference.npy") else {
        return;
    };
    let data = shared_data_or_return!(test);
    let cols: Vec<String> = serde_json::from_slice(
        &std::fs::read(crate::common::root().join("validation/out/check_reference_columns.json"))
            .unwrap(),
    )
    .unwrap();
    let names: Vec<String> = serde_json::from_slice(
        &std::fs::read(crate::common::root().join("validation/out/check_reference_meshes.json"))
            .unwrap(),
    )
    .unwrap();
    let (shape, values) = read_npy_f64_matrix(&npy).unwrap();
    assert_eq!(shape, vec![names.len(), cols.len()]);
    let col = |name: &str| {
        cols.iter()
            .position(|c| c == name)
            .unwrap_or_else(|| panic!("column {name} missing"))
    };
    let mut compared = 0;
    for (i, name) in names.iter().enumerate() {
        let row = &values[i * cols.len()..(i + 1) * cols.len()];
        let path = if let Some(rest) = name.strip_prefix("pymeshlab:") {
            match pymeshlab_bunny() {
                Some(p) => p,
                None => {
                    eprintln!("SKIPPED row {rest}: pymeshlab sample bunny not found in the venv");
                    continue;
                }
            }
        } else {
            data.join(name)
        };
        let r = check(&read_mesh(&path).unwrap().mesh);
        let get = |c: &str| row[col(c)];
        assert_eq!(r.vertices as f64, get("n_vertices"), "{name}");
        assert_eq!(r.faces as f64, get("n_faces"), "{name}");
        assert_eq!(r.edges as f64, get("n_edges"), "{name}");
        assert_eq!(
            r.euler_characteristic as f64 - r.unreferenced_vertices.len() as f64,
            get("euler"),
            "{name}"
        );
        assert_eq!(
            r.boundary_edges.len() as f64,
            get("n_boundary_edges"),
            "{name}"
        );
        assert_eq!(
            r.non_manifold_edges.len() as f64,
            get("n_nonmanifold_edges"),
            "{name}"
        );
        assert_eq!(
            r.unreferenced_vertices.len() as f64,
            get("n_unreferenced_vertices"),
            "{name}"
        );
        let watertight = r.boundary_edges.is_empty() && r.non_manifold_edges.is_empty();
        assert_eq!(watertight as u8 as f64, get("watertight"), "{name}");
        assert_eq!(
            r.consistently_oriented as u8 as f64,
            get("winding_consistent"),
            "{name}"
        );
        assert_eq!(r.components as f64, get("n_components"), "{name}");
        // Areas: sums of the same 6e4 terms in different orders: ~1e-13 relative.
        assert!(
            rel_close(r.area, get("area"), 1e-12),
            "{name}: area {} vs {}",
            r.area,
            get("area")
        );
        if watertight {
            // Ours is computed about the bounding-box centre, trimesh's about the origin.
            assert!(
                rel_close(r.volume, get("volume"), 1e-9),
                "{name}: volume {} vs {}",
                r.volume,
                get("volume")
            );
        }
        for (k, c) in ["bbox_min_x", "bbox_min_y", "bbox_min_z"]
            .iter()
            .enumerate()
        {
            assert_eq!(r.bbox_min[k], get(c), "{name}");
        }
        for (k, c) in ["bbox_max_x", "bbox_max_y", "bbox_max_z"]
            .iter()
            .enumerate()
        {
            assert_eq!(r.bbox_max[k], get(c), "{name}");
        }
        let g = get("genus");
        match r.genus {
            Some(ours) => assert_eq!(ours as f64, g, "{name}"),
            None => assert!(
                g.is_nan() || !watertight,
                "{name}: reference genus {g}, ours undefined"
            ),
        }
        let pml = get("pml_genus");
        // pymeshlab also gives a genus to surfaces with boundary (a disk has genus 0); ours is
        // defined for closed surfaces only.
        if !pml.is_nan() && watertight {
            assert_eq!(
                r.genus.map(|x| x as f64),
                Some(pml),
                "{name}: pymeshlab genus"
            );
        }
        compared += 1;
    }
    assert!(compared >= 60, "only {compared} meshes compared");
}
