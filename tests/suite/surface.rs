//! `sphereshape surface` and label maps where meshes are read: the surface of a label of a
//! NIfTI file written by hand (its documented stats keys, a closed genus-0 mesh of the
//! ellipsoid's volume), the same surface through `param --label`, a torus refused with exit 1,
//! malformed and truncated files refused with exit 2 and nothing written (the fuzz corpus's
//! refused inputs among them), and a study of label maps writing its mean with per-vertex
//! values as VTP, VTK and GIfTI beside the OBJ.

use crate::common::{read_json, run, run_fails, run_ok, stderr};
use std::io::Write;
use std::path::{Path, PathBuf};

fn tmpdir(name: &str) -> PathBuf {
    crate::common::tmpdir("surface", name)
}

/// A single-file NIfTI-1 (uint8, little endian) with 1 mm voxels and the sform translation
/// `origin`; voxel (i, j, k) holds `label(i, j, k)`.
fn nifti(dims: [usize; 3], origin: [f32; 3], label: impl Fn([f64; 3]) -> u8) -> Vec<u8> {
    let mut voxels = Vec::with_capacity(dims.iter().product());
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                voxels.push(label([i as f64, j as f64, k as f64]));
            }
        }
    }
    crate::common::nifti_u8(dims, origin, &voxels)
}

/// An ellipsoid of semi-axes `s` (mm) at the centre of a 1 mm grid, label 2, with a 2³ box of
/// label 5 in a corner.
fn ellipsoid(dir: &Path, name: &str, s: [f64; 3]) -> PathBuf {
    let dims = s.map(|a| 2 * a.ceil() as usize + 6);
    let c = dims.map(|d| (d as f64 - 1.0) / 2.0);
    let bytes = nifti(dims, [-10.0, 20.0, 5.0], |p| {
        let e: f64 = (0..3).map(|a| ((p[a] - c[a]) / s[a]).powi(2)).sum();
        if e <= 1.0 {
            2
        } else if p.iter().all(|&x| x < 2.0) {
            5
        } else {
            0
        }
    });
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

#[test]
fn surface_of_a_label_is_a_closed_genus_zero_mesh_with_its_documented_stats() {
    let d = tmpdir("ellipsoid");
    let seg = ellipsoid(&d, "seg.nii", [12.0, 9.0, 7.0]);
    let out = d.join("s.obj");
    let o = run_ok(args!["surface", &seg, "--label", "2", "-o", &out]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("genus 0"));
    let j = read_json(&d.join("s.json"));
    let keys: Vec<String> = j.as_object().unwrap().keys().cloned().collect();
    let mut listed = crate::cli::documented_stats_keys("surface");
    listed.retain(|k| k != "peak_memory_bytes" || cfg!(target_os = "linux"));
    listed.sort();
    assert_eq!(keys, listed, "s.json vs docs/cli.md");
    assert_eq!(j["selection"], "label 2");
    assert_eq!(j["components"], 1);
    assert_eq!(j["space"], "ras");
    let truth = 4.0 / 3.0 * std::f64::consts::PI * 12.0 * 9.0 * 7.0;
    let volume = j["volume"].as_f64().unwrap();
    assert!((volume - truth).abs() < 0.02 * truth, "{volume} vs {truth}");
    // The centre in world mm: the grid's centre (dims − 1)/2 = (14.5, 11.5, 9.5) plus the
    // sform's translation.
    let c = j["centroid"].as_array().unwrap();
    let want = [-10.0 + 14.5, 20.0 + 11.5, 5.0 + 9.5];
    for (x, w) in c.iter().zip(want) {
        assert!((x.as_f64().unwrap() - w).abs() < 0.1, "{c:?} vs {want:?}");
    }
    let mesh = sphereshape::io::read_mesh(&out).unwrap().mesh;
    mesh.require_genus_zero().unwrap();
    assert_eq!(mesh.num_vertices() as u64, j["vertices"].as_u64().unwrap());
    // The same surface as VTP and GIfTI, and through `param` with the global --label.
    for ext in ["vtp", "surf.gii"] {
        let p = d.join(format!("s.{ext}"));
        run_ok(args![
            "surface",
            &seg,
            "--label",
            "2",
            "-o",
            &p,
            "--json",
            d.join(format!("{ext}.json"))
        ]);
        let m = sphereshape::io::read_mesh(&p).unwrap().mesh;
        assert_eq!(m.faces(), mesh.faces(), "{ext}");
    }
    let sphere = d.join("sphere.obj");
    run_ok(args!["param", &seg, "--label", "2", "-o", &sphere]);
    let sp = sphereshape::io::read_mesh(&sphere).unwrap().mesh;
    assert_eq!(
        sp.faces(),
        mesh.faces(),
        "param reads the label's surface with the same defaults"
    );
    // Without --label every non-zero voxel counts: two components, the larger kept.
    run_ok(args!["surface", &seg, "-o", d.join("all.obj")]);
    let j = read_json(&d.join("all.json"));
    assert_eq!(
        (j["components"].as_u64(), j["voxels_dropped"].as_u64()),
        (Some(2), Some(8))
    );
}

#[test]
fn surface_refuses_a_torus_and_bad_files_without_writing() {
    let d = tmpdir("refusals");
    let torus = d.join("torus.nii");
    std::fs::write(
        &torus,
        nifti([44, 44, 18], [0.0; 3], |p| {
            let (x, y, z) = (p[0] - 21.5, p[1] - 21.5, p[2] - 8.5);
            let rho = (x * x + y * y).sqrt() - 14.0;
            u8::from(rho * rho + z * z <= 25.0)
        }),
    )
    .unwrap();
    let out = d.join("t.obj");
    run_fails(args!["surface", &torus, "-o", &out], 1, "genus 1");
    assert!(!out.exists() && !d.join("t.json").exists());
    run_fails(args!["param", &torus, "-o", &out], 1, "genus 1");
    // Garbage, a truncated file, a truncated gzip, an empty label: exit 2, the path named once.
    let good = nifti([6, 6, 6], [0.0; 3], |p| u8::from(p[0] > 2.0));
    let garbage = d.join("garbage.nii");
    std::fs::write(&garbage, b"this is not a label map").unwrap();
    let cut = d.join("cut.nii");
    std::fs::write(&cut, &good[..good.len() - 10]).unwrap();
    let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
    gz.write_all(&good).unwrap();
    let gz = gz.finish().unwrap();
    let cut_gz = d.join("cut.nii.gz");
    std::fs::write(&cut_gz, &gz[..gz.len() / 2]).unwrap();
    let good_path = d.join("good.nii");
    std::fs::write(&good_path, &good).unwrap();
    for (bad, label, says) in [
        (&garbage, None, "not a NIfTI file"),
        (&cut, None, "truncated"),
        (&cut_gz, None, "gzip"),
        (&good_path, Some("7"), "no voxel is selected"),
        (&d.join("missing.nrrd"), None, "missing.nrrd"),
    ] {
        let mut a = args!["surface", bad, "-o", &out];
        if let Some(l) = label {
            a.extend(args!["--label", l]);
        }
        let o = run(&a);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{}: {err}", bad.display());
        assert!(err.contains(says), "{}: {err}", bad.display());
        assert_eq!(err.matches(&bad.display().to_string()).count(), 1, "{err}");
        assert!(!err.contains("panicked"), "{err}");
        assert!(!out.exists() && !d.join("t.json").exists());
    }
    // An output it cannot write is refused before any work.
    run_fails(
        args!["surface", &good_path, "-o", d.join("x.png")],
        2,
        "x.png",
    );
    run_fails(
        args!["surface", &good_path, "-o", &out, "--close", "99"],
        2,
        "closing",
    );
}

#[test]
fn a_study_of_label_maps_writes_its_mean_with_values_as_vtp_vtk_and_gifti() {
    let d = tmpdir("study");
    let inputs = d.join("segs");
    std::fs::create_dir_all(&inputs).unwrap();
    for (k, s) in [[10.0, 8.0, 6.0], [11.0, 8.0, 5.5], [9.0, 8.5, 6.5]]
        .iter()
        .enumerate()
    {
        ellipsoid(&inputs, &format!("e{k}.nii.gz"), *s);
        // gzip the file in place (the name says .nii.gz).
        let p = inputs.join(format!("e{k}.nii.gz"));
        let raw = std::fs::read(&p).unwrap();
        let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
        gz.write_all(&raw).unwrap();
        std::fs::write(&p, gz.finish().unwrap()).unwrap();
    }
    let out = d.join("st");
    run_ok(args![
        "study",
        &inputs,
        "--label",
        "2",
        "--level",
        "2",
        "--no-register",
        "--pca-modes",
        "1",
        "-o",
        &out
    ]);
    let s = read_json(&out.join("summary.json"));
    assert_eq!(s["names"].as_array().unwrap().len(), 3, "{s}");
    let obj = sphereshape::io::read_mesh(&out.join("mean.obj"))
        .unwrap()
        .mesh;
    let vtp = sphereshape::io::read_mesh(&out.join("mean.vtp")).unwrap();
    let vtk = sphereshape::io::read_mesh(&out.join("mean.vtk")).unwrap();
    let gii = sphereshape::io::read_mesh(&out.join("mean.surf.gii"))
        .unwrap()
        .mesh;
    let func = sphereshape::io::read_gifti_data(&out.join("mean.func.gii")).unwrap();
    for m in [&vtp.mesh, &vtk.mesh, &gii] {
        assert_eq!(m.faces(), obj.faces());
        assert_eq!(m.positions(), obj.positions());
    }
    let names = [
        "distance_to_mean_mm",
        "pca_mode1_sd_mm",
        "rms_distance_to_mean_mm",
    ];
    assert_eq!(vtp.vertex_properties.keys().collect::<Vec<_>>(), names);
    assert_eq!(vtp.vertex_properties, vtk.vertex_properties);
    for (name, v) in &vtp.vertex_properties {
        assert_eq!(v.len(), obj.num_vertices());
        // The GIfTI data array keeps the values (float32 when they fit it exactly, else f64).
        let g = &func[name];
        assert_eq!(g, v, "{name}");
        assert!(v.iter().all(|x| x.is_finite() && *x >= 0.0), "{name}");
    }
    let mean = &vtp.vertex_properties["distance_to_mean_mm"];
    let rms = &vtp.vertex_properties["rms_distance_to_mean_mm"];
    // The mean of distances is at most their root mean square, and the shapes differ.
    assert!(mean.iter().zip(rms).all(|(m, r)| *m <= r * (1.0 + 1e-12)));
    assert!(mean.iter().sum::<f64>() > 0.0);
}

/// The fuzz corpus's readers through the command line: every file of `fixtures/fuzz/` that a
/// mesh or label-map reader refuses (its `crash-*`, `alloc-*` and `fixture-*` inputs, and every
/// seed cut to a quarter, a half and all but its last byte) makes `param` (a mesh) or
/// `surface` (a label map) exit 2 with one line naming the file, and write nothing.
#[test]
fn every_refused_fuzz_input_exits_2_naming_the_file_and_writes_nothing() {
    let d = tmpdir("fuzz_corpus");
    let corpus = crate::common::root().join("fixtures/fuzz");
    // Every corpus folder but those of the non-file inputs (npy arrays, the collapse record
    // and the --init map, read by other commands).
    let mut targets: Vec<String> = std::fs::read_dir(&corpus)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|t| !t.starts_with("npy_") && t != "record" && t != "init_map")
        .collect();
    targets.sort();
    assert_eq!(targets.len(), 12, "{targets:?}");
    let (mut refused, mut seen) = (0, 0);
    for target in &targets {
        let mut files: Vec<PathBuf> = std::fs::read_dir(corpus.join(target))
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        files.sort();
        for file in files {
            let name = file.file_name().unwrap().to_string_lossy().into_owned();
            let bytes = std::fs::read(&file).unwrap();
            let mut inputs = vec![(name.clone(), bytes.clone())];
            if name.starts_with("ok-") {
                for (cut, len) in [
                    ("quarter", bytes.len() / 4),
                    ("half", bytes.len() / 2),
                    ("last", bytes.len() - 1),
                ] {
                    inputs.push((format!("cut-{cut}-{name}"), bytes[..len].to_vec()));
                }
            }
            for (name, bytes) in inputs {
                seen += 1;
                let path = d.join(&name);
                let label_map = sphereshape::volume::is_label_map_path(&path);
                let parsed = if label_map {
                    let no_file = |p: &Path| -> Result<Vec<u8>, sphereshape::io::IoError> {
                        panic!("{}: reads {}", name, p.display())
                    };
                    sphereshape::volume::parse_label_map(&path, &bytes, &no_file).err()
                } else {
                    sphereshape::io::parse_mesh(&path, &bytes).err()
                };
                let Some(error) = parsed else { continue };
                refused += 1;
                std::fs::write(&path, &bytes).unwrap();
                let out = d.join("out.obj");
                let o = if label_map {
                    run(args!["surface", &path, "--label", "1", "-o", &out])
                } else {
                    run(args!["param", &path, "-o", &out])
                };
                let err = stderr(&o);
                assert_eq!(o.status.code(), Some(2), "{name}: {err}");
                assert_eq!(err.trim_end().lines().count(), 1, "{name}: {err}");
                assert!(err.contains(&error.to_string()), "{name}: {err} / {error}");
                assert_eq!(err.matches(&path.display().to_string()).count(), 1, "{err}");
                let left: Vec<_> = std::fs::read_dir(&d)
                    .unwrap()
                    .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                    .filter(|n| n.starts_with("out"))
                    .collect();
                assert!(left.is_empty(), "{name}: wrote {left:?}");
                std::fs::remove_file(&path).unwrap();
            }
        }
    }
    // The cut seeds alone are 3 per seed; most are refused (a cut binary file always is).
    assert!(refused >= seen / 2, "{refused} of {seen} refused");
    eprintln!("{refused} of {seen} corpus inputs refused, each with exit 2");
}
