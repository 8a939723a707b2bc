//! Registration: recovery of a known smooth reparametrization, bijectivity of every output,
//! bit-identity across thread counts, the eigensolver against a dense one, the untangling of
//! flipped targets, groupwise registration, options and CLI errors.

use crate::common::{assert_keys, small_register_options};
use sphereshape::mesh::Connectivity;
use sphereshape::mesh::Mesh;
use sphereshape::param::parametrize;
use sphereshape::register::group::{register_group, GroupOptions};
use sphereshape::register::spectrum;
use sphereshape::register::truth::score;
use sphereshape::register::{data_weights, untangle, UntangleOptions};
use sphereshape::register::{register, RegisterOptions, Registration};
use sphereshape::register::{Step, Warp};
use sphereshape::remesh::ParametrizedSurface;
use sphereshape::sphere::icosphere;
use sphereshape::sphere::rotation::{mat_vec, quaternion_to_matrix};
use sphereshape::sphere::{orientation, signed_area};

/// Flipped faces (exact test), cover degree and worst |‖s‖ − 1| of a map.
fn check_map(faces: &[[u32; 3]], s: &[[f64; 3]]) -> (usize, f64, f64) {
    let mut flips = 0;
    let mut omega = 0.0;
    for f in faces {
        let p = f.map(|v| s[v as usize]);
        if orientation(p[0], p[1], p[2]) <= 0 {
            flips += 1;
        }
        omega += signed_area(p[0], p[1], p[2]);
    }
    let norm = s
        .iter()
        .map(|p| ((p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt() - 1.0).abs())
        .fold(0.0, f64::max);
    (flips, omega / (4.0 * std::f64::consts::PI), norm)
}

fn assert_bijective(mesh: &Mesh, r: &Registration) {
    let (flips, degree, norm) = check_map(mesh.faces(), &r.sphere);
    assert_eq!(flips, 0, "flipped faces in the registered map");
    assert!((degree - 1.0).abs() < 1e-9, "cover degree {degree}");
    assert!(norm < 1e-12, "norm error {norm}");
    assert_eq!(r.flips, 0);
}

/// A known smooth diffeomorphism: one degree-2 warp step (coefficients small enough that
/// |∇v| < 1) after a rotation.
fn known_map(s: &[[f64; 3]]) -> Vec<[f64; 3]> {
    let mut coeffs = vec![0.0; 16];
    coeffs[0] = 0.12;
    coeffs[3] = -0.08;
    coeffs[6] = 0.10;
    coeffs[11] = 0.07;
    let w = Warp {
        steps: vec![Step { degree: 2, coeffs }],
    };
    let r = quaternion_to_matrix([0.9, 0.2, -0.3, 0.25]);
    let rotated: Vec<[f64; 3]> = s.iter().map(|p| mat_vec(&r, *p)).collect();
    w.apply_all(&rotated)
}

fn surface(mesh: Mesh) -> (ParametrizedSurface, Vec<[f64; 3]>) {
    // The maps a family is registered from: the chain's (the pure log² energy).
    let p = parametrize(
        &mesh,
        &sphereshape::param::ParamOptions::default(),
        &sphereshape::progress::Silent,
    )
    .unwrap();
    let sm = mesh.with_positions(p.sphere.clone()).unwrap();
    (ParametrizedSurface::new(mesh, &sm).unwrap(), p.sphere)
}

/// The level-3 peanut, parametrized, and the same surface with its sphere moved by
/// [`known_map`].
fn peanut_and_known_reparametrization() -> (Mesh, ParametrizedSurface, ParametrizedSurface) {
    let mesh = sphereshape::shapes::peanut(3);
    let (a, sa) = surface(mesh.clone());
    let sb = known_map(&sa);
    let b = ParametrizedSurface::new(mesh.clone(), &mesh.with_positions(sb).unwrap()).unwrap();
    (mesh, a, b)
}

#[test]
fn recovers_a_known_reparametrization() {
    let data = shared_data_or_return!("recovers_a_known_reparametrization");
    let mesh = sphereshape::io::read_mesh(&data.join("fixtures/spot_keenan.obj"))
        .unwrap()
        .mesh;
    let (a, sa) = surface(mesh.clone());
    let sb = known_map(&sa);
    assert_eq!(
        check_map(mesh.faces(), &sb).0,
        0,
        "the known map must be bijective"
    );
    let b =
        ParametrizedSurface::new(mesh.clone(), &mesh.with_positions(sb.clone()).unwrap()).unwrap();
    let before = score(&a, &b, &sb).unwrap();
    let r = register(
        &a,
        &b,
        &RegisterOptions::default(),
        &sphereshape::progress::Silent,
    )
    .unwrap();
    assert_bijective(&mesh, &r);
    let after = score(&a, &b, &r.sphere).unwrap();
    eprintln!(
        "known map: before {:.4}, registered {:.5} ({:.1} % within 0.025), {:.2} s",
        before.mean,
        after.mean,
        100.0 * after.within,
        r.time_s
    );
    assert!(
        before.mean > 0.1,
        "the known map must move the correspondence"
    );
    assert!(
        after.mean <= 0.005,
        "registered error {} > 0.005",
        after.mean
    );
}

#[test]
fn bijective_and_thread_count_independent() {
    let (mesh, a, b) = peanut_and_known_reparametrization();
    let runs: Vec<Registration> = [1, 2, 3]
        .iter()
        .map(|&t| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(t)
                .build()
                .unwrap()
                .install(|| {
                    register(
                        &a,
                        &b,
                        &small_register_options(),
                        &sphereshape::progress::Silent,
                    )
                    .unwrap()
                })
        })
        .collect();
    for r in &runs {
        assert_bijective(&mesh, r);
    }
    for r in &runs[1..] {
        assert_eq!(
            r.sphere, runs[0].sphere,
            "output depends on the thread count"
        );
        assert_eq!(r.warp, runs[0].warp);
    }
}

/// Cotangent stiffness and lumped mass of `mesh` scaled to area 4π, written here from the
/// formulas (Pinkall & Polthier; Meyer et al.), as dense matrices.
fn dense_laplacian(mesh: &Mesh) -> (nalgebra::DMatrix<f64>, Vec<f64>) {
    let n = mesh.num_vertices();
    let x = mesh.positions();
    let area: f64 = mesh
        .faces()
        .iter()
        .map(|f| {
            let [a, b, c] = f.map(|v| nalgebra::Vector3::from(x[v as usize]));
            0.5 * (b - a).cross(&(c - a)).norm()
        })
        .sum();
    let s = (4.0 * std::f64::consts::PI / area).sqrt();
    let mut l = nalgebra::DMatrix::<f64>::zeros(n, n);
    let mut m = vec![0.0; n];
    for f in mesh.faces() {
        let p = f.map(|v| nalgebra::Vector3::from(x[v as usize]) * s);
        let at = 0.5 * (p[1] - p[0]).cross(&(p[2] - p[0])).norm();
        for k in 0..3 {
            m[f[k] as usize] += at / 3.0;
            let (i, j) = (f[(k + 1) % 3] as usize, f[(k + 2) % 3] as usize);
            let (u, w) = (p[(k + 1) % 3] - p[k], p[(k + 2) % 3] - p[k]);
            let cot = u.dot(&w) / u.cross(&w).norm();
            l[(i, j)] -= 0.5 * cot;
            l[(j, i)] -= 0.5 * cot;
            l[(i, i)] += 0.5 * cot;
            l[(j, j)] += 0.5 * cot;
        }
    }
    (l, m)
}

#[test]
fn spectrum_matches_a_dense_eigensolver() {
    let mesh = sphereshape::shapes::bumpy_blob(2);
    let (l, m) = dense_laplacian(&mesh);
    let n = m.len();
    // M^{-1/2} L M^{-1/2} is symmetric with the generalized eigenvalues.
    let c = nalgebra::DMatrix::from_fn(n, n, |i, j| l[(i, j)] / (m[i] * m[j]).sqrt());
    let dense = nalgebra::SymmetricEigen::new(c);
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| dense.eigenvalues[a].total_cmp(&dense.eigenvalues[b]));
    let count = 20;
    let s = spectrum(&mesh, count, 0).unwrap();
    assert_eq!(s.values.len(), count);
    for k in 0..count {
        let want = dense.eigenvalues[order[k]];
        let got = s.values[k];
        assert!(
            (got - want).abs() <= 1e-8 * want.abs().max(1.0),
            "eigenvalue {k}: {got} vs dense {want}"
        );
        // M-orthonormal, and the same vector up to sign where the eigenvalue is simple.
        let norm: f64 = (0..n).map(|i| s.vectors[k][i].powi(2) * s.mass[i]).sum();
        assert!((norm - 1.0).abs() < 1e-10, "vector {k}: M-norm² {norm}");
        let simple = (k == 0 || want - dense.eigenvalues[order[k - 1]] > 1e-6 * want.max(1.0))
            && (k + 1 == n || dense.eigenvalues[order[k + 1]] - want > 1e-6 * want.max(1.0));
        if simple {
            let d = dense.eigenvectors.column(order[k]);
            let overlap: f64 = (0..n)
                .map(|i| s.vectors[k][i] * s.mass[i].sqrt() * d[i])
                .sum();
            assert!(
                (overlap.abs() - 1.0).abs() < 1e-7,
                "vector {k}: overlap {overlap}"
            );
        }
    }
    // On the round sphere at area 4π the eigenvalues are l(l + 1) with multiplicity 2l + 1; the
    // cotangent Laplacian converges to them at second order in the edge length (the icosphere's
    // edges halve per level, so the error falls by about 4 per level).
    let errors: Vec<f64> = [2, 3, 4]
        .iter()
        .map(|&level| {
            let s = spectrum(&icosphere(level).unwrap(), 9, 0).unwrap();
            assert!(s.values[0].abs() < 1e-9, "constant mode {}", s.values[0]);
            (1..9)
                .map(|k| {
                    let exact = if k < 4 { 2.0 } else { 6.0 };
                    (s.values[k] - exact).abs() / exact
                })
                .fold(0.0, f64::max)
        })
        .collect();
    eprintln!("sphere eigenvalue errors at levels 2, 3, 4: {errors:?}");
    assert!(errors[2] < 3e-3, "{errors:?}");
    for w in errors.windows(2) {
        assert!(w[1] < w[0] / 3.0, "not second order: {errors:?}");
    }
}

/// The icosphere of level 3 as a map of itself, with vertex 0 pushed across its star so that
/// its faces flip.
fn flipped_targets() -> (Mesh, Vec<[f64; 3]>) {
    let k = icosphere(3).unwrap();
    let mut t = k.positions().to_vec();
    let conn = Connectivity::new(&k);
    let ring = conn.one_ring(0);
    // Past the farthest neighbour: the star of vertex 0 folds over.
    let far = ring[0] as usize;
    let p = t[0];
    let q = t[far];
    let d = [q[0] - p[0], q[1] - p[1], q[2] - p[2]];
    let r = [p[0] + 1.6 * d[0], p[1] + 1.6 * d[1], p[2] + 1.6 * d[2]];
    let n = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
    t[0] = r.map(|x| x / n);
    (k, t)
}

#[test]
fn untangling_resolves_flipped_targets_locally() {
    let (k, t) = flipped_targets();
    let conn = Connectivity::new(&k);
    let before = check_map(k.faces(), &t).0;
    assert!(before > 0, "the targets must flip faces");
    let w = data_weights(&conn, &t);
    let mut s = t.clone();
    let opts = UntangleOptions {
        weight: 1.0,
        rounds: 30,
        iterations: 100,
    };
    let st = untangle(&conn, &mut s, &t, &w, &opts);
    assert_eq!(st.target_flips, before);
    assert_eq!(st.flips, 0);
    let (flips, degree, norm) = check_map(k.faces(), &s);
    assert_eq!(flips, 0);
    assert!((degree - 1.0).abs() < 1e-9 && norm < 1e-12);
    // Only the region around the flipped faces moves; everything else stays exactly put.
    let moved = s.iter().zip(&t).filter(|(a, b)| a != b).count();
    assert!(
        moved > 0 && moved <= st.region,
        "{moved} moved, region {}",
        st.region
    );
    assert!(st.region < k.num_vertices() / 4, "region {}", st.region);
}

#[test]
fn valid_targets_are_kept_exactly() {
    let k = icosphere(3).unwrap();
    let conn = Connectivity::new(&k);
    let t = known_map(k.positions());
    assert_eq!(check_map(k.faces(), &t).0, 0);
    let w = data_weights(&conn, &t);
    let mut s = t.clone();
    let st = untangle(
        &conn,
        &mut s,
        &t,
        &w,
        &UntangleOptions {
            weight: 1.0,
            rounds: 30,
            iterations: 100,
        },
    );
    assert_eq!((st.target_flips, st.flips, st.rounds), (0, 0, 0));
    assert_eq!(s, t, "a valid target map must come out unchanged");
}

#[test]
fn groupwise_members_are_bijective() {
    let (mesh, a, b) = peanut_and_known_reparametrization();
    let opts = GroupOptions {
        pairwise: small_register_options(),
        level: 3,
        max_rounds: 1,
        ..GroupOptions::default()
    };
    let g = register_group(&[a, b], &opts, &sphereshape::progress::Silent).unwrap();
    assert_eq!(g.flips, 0);
    assert_eq!(g.spheres.len(), 2);
    assert_eq!(g.rounds.len(), 2);
    for s in &g.spheres {
        let (flips, degree, _) = check_map(mesh.faces(), s);
        assert_eq!(flips, 0);
        assert!((degree - 1.0).abs() < 1e-9);
    }
    assert!(g.rounds[1].mean_change.is_finite());
    let one = register_group(
        std::slice::from_ref(&surface(mesh).0),
        &opts,
        &sphereshape::progress::Silent,
    );
    assert!(matches!(
        one,
        Err(sphereshape::register::RegisterError::TooFewMembers(1))
    ));
}

#[test]
fn options_deserialize_with_defaults() {
    let o: RegisterOptions =
        serde_json::from_str(r#"{"eigenpairs": 40, "align": {"level": 4}}"#).unwrap();
    assert_eq!(o.eigenpairs, 40);
    assert_eq!(o.align.level, 4);
    assert_eq!(o.times, RegisterOptions::default().times);
    assert_eq!(o.schedule, RegisterOptions::default().schedule);
    let bad = serde_json::from_str::<RegisterOptions>(r#"{"eigen_pairs": 40}"#);
    assert!(bad.unwrap_err().to_string().contains("eigen_pairs"));
    // The untangling's options nest as the rigid stage's do; missing fields keep defaults.
    let o: RegisterOptions = serde_json::from_str(r#"{"untangle": {"rounds": 5}}"#).unwrap();
    assert_eq!(o.untangle.rounds, 5);
    assert_eq!(o.untangle.weight, UntangleOptions::default().weight);
    assert_eq!(o.untangle.iterations, UntangleOptions::default().iterations);
    let flat = serde_json::from_str::<RegisterOptions>(r#"{"untangle_weight": 2.0}"#);
    assert!(flat.unwrap_err().to_string().contains("untangle_weight"));
    let e = RegisterOptions {
        untangle: UntangleOptions {
            weight: 0.0,
            ..UntangleOptions::default()
        },
        ..RegisterOptions::default()
    }
    .validate()
    .unwrap_err();
    assert_eq!(e.option, "untangle.weight");
    let e = RegisterOptions {
        eigenpairs: 1,
        ..RegisterOptions::default()
    }
    .validate()
    .unwrap_err();
    assert_eq!(e.option, "eigenpairs");
    let g: GroupOptions = serde_json::from_str(r#"{"max_rounds": 3}"#).unwrap();
    assert_eq!(g.max_rounds, 3);
}

/// `dir/NAMES[0]` (a level-2 peanut) and `dir/NAMES[1]` (a bumpy blob of `blob_level`).
fn peanut_and_blob(
    dir: &std::path::Path,
    names: [&str; 2],
    blob_level: u32,
) -> (std::path::PathBuf, std::path::PathBuf) {
    let (a, b) = (dir.join(names[0]), dir.join(names[1]));
    sphereshape::io::write_mesh(&a, &sphereshape::shapes::peanut(2)).unwrap();
    sphereshape::io::write_mesh(&b, &sphereshape::shapes::bumpy_blob(blob_level)).unwrap();
    (a, b)
}

/// Runs the binary with `args`: its exit code and stderr.
fn code_and_stderr(args: Vec<std::ffi::OsString>) -> (Option<i32>, String) {
    let o = crate::common::run(args);
    (o.status.code(), crate::common::stderr(&o))
}

#[test]
fn cli_rejects_mismatched_and_invalid_inputs() {
    let dir = crate::common::tmpdir("register", "cli");
    let (a, b) = peanut_and_blob(&dir, ["a.obj", "b.obj"], 3);
    let sphere = |m: &std::path::Path, s: &std::path::Path| {
        assert!(crate::common::status(args!["param", "-q", m, "-o", s]).success());
    };
    let (sa, sb) = (dir.join("a_sphere.obj"), dir.join("b_sphere.obj"));
    sphere(&a, &sa);
    sphere(&b, &sb);
    let out = dir.join("out.obj");
    let run = |args: &[&std::path::Path], extra: &[&str]| {
        code_and_stderr(
            [
                args!["register", "-q"],
                crate::common::path_args(args),
                args!["--level", "2", "-o", &out],
                crate::common::path_args(extra),
            ]
            .concat(),
        )
    };
    // B's mesh with A's sphere: vertex counts differ.
    let (code, err) = run(&[&a, &sa, &b, &sa], &[]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("vertices"), "{err}");
    assert!(!out.exists(), "nothing may be written on error");
    // Invalid option.
    let (code, err) = run(&[&a, &sa, &b, &sb], &["--eigenpairs", "1"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("eigenpairs"), "{err}");
    assert!(!out.exists());
    // An options file with an unknown field.
    let opts = dir.join("opts.json");
    std::fs::write(&opts, r#"{"eigen_pairs": 30}"#).unwrap();
    let (code, err) = run(&[&a, &sa, &b, &sb], &["--options", opts.to_str().unwrap()]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("eigen_pairs"), "{err}");
    assert!(!out.exists());
    // A valid run (options from a file, a flag on top) writes a bijective map and its stats.
    std::fs::write(&opts, r#"{"eigenpairs": 30, "sample_level": 3}"#).unwrap();
    let (code, err) = run(
        &[&a, &sa, &b, &sb],
        &["--options", opts.to_str().unwrap(), "--sample-level", "2"],
    );
    assert_eq!(code, Some(0), "{err}");
    let m = sphereshape::io::read_mesh(&out).unwrap().mesh;
    let (flips, degree, _) = check_map(m.faces(), m.positions());
    assert_eq!(flips, 0);
    assert!((degree - 1.0).abs() < 1e-9);
    let stats: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("out.json")).unwrap()).unwrap();
    assert_keys(
        &stats,
        &[
            "time_s",
            "times",
            "iterations",
            "objective_before",
            "objective_after",
            "flips",
            "log2_before",
            "log2_after",
            "rotation",
            "final_step",
            "options",
        ],
    );
    assert_eq!(stats["options"]["eigenpairs"], 30);
    assert_eq!(stats["options"]["sample_level"], 2);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn chain_with_registration_remeshes_through_bijective_maps() {
    use sphereshape::pipeline::{chain, ChainOptions};
    use sphereshape::remesh::{remesh, NormalSource};
    let meshes = [
        sphereshape::shapes::peanut(3),
        sphereshape::shapes::bumpy_blob(3),
    ];
    let opts = ChainOptions {
        level: 3,
        register: Some(GroupOptions {
            pairwise: small_register_options(),
            max_rounds: 1,
            ..GroupOptions::default()
        }),
        ..ChainOptions::default()
    };
    let c = chain(&meshes, &opts, &sphereshape::progress::Silent).unwrap();
    let g = c.registration.as_ref().expect("the registration's record");
    assert_eq!(g.flips, 0);
    for (mesh, m) in meshes.iter().zip(&c.members) {
        let s = m.registered.as_ref().expect("a registered map per member");
        assert_eq!(s.len(), mesh.num_vertices());
        let (flips, degree, norm) = check_map(mesh.faces(), s);
        assert_eq!(flips, 0, "flipped faces in a registered map");
        assert!((degree - 1.0).abs() < 1e-9, "cover degree {degree}");
        assert!(norm < 1e-12, "norm error {norm}");
        assert_eq!(&m.final_sphere(), s);
        // The remesh is taken through the registered map, not the aligned one.
        let ps = ParametrizedSurface::new(mesh.clone(), &mesh.with_positions(s.clone()).unwrap())
            .unwrap();
        let k = remesh(&ps, &c.k, NormalSource::Vertex).unwrap();
        assert_eq!(k.mesh.positions(), m.remesh.mesh.positions());
    }
    // The non-reference member's map was moved by the warp.
    assert_ne!(c.members[1].final_sphere(), c.members[1].aligned_sphere());
    // One input cannot be registered groupwise: refused before any work.
    let one = chain(&meshes[..1], &opts, &sphereshape::progress::Silent);
    assert!(
        matches!(
            one,
            Err(sphereshape::pipeline::PipelineError::TooFewInputs {
                given: 1,
                needed: 2
            })
        ),
        "{one:?}"
    );
}

#[test]
fn cli_chain_register_writes_bijective_maps_or_nothing() {
    let dir = crate::common::tmpdir("register", "chain");
    let (a, b) = peanut_and_blob(&dir, ["peanut.obj", "blob.obj"], 2);
    let run = |inputs: &[&std::path::Path], out: &std::path::Path, cdir: &std::path::Path| {
        let cmd = if out.extension().is_some_and(|e| e == "csv") {
            "distance"
        } else {
            "mean"
        };
        code_and_stderr(
            [
                args![cmd, "-q"],
                crate::common::path_args(inputs),
                args!["--chain", "2", "--register", "--chain-dir", cdir, "-o", out],
            ]
            .concat(),
        )
    };
    let files = |d: &std::path::Path| std::fs::read_dir(d).map_or(0, |r| r.count());
    // A single input cannot be registered groupwise.
    let (out, cdir) = (dir.join("one.obj"), dir.join("one"));
    let (code, err) = run(&[&a], &out, &cdir);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("2 or more inputs"), "{err}");
    assert!(!out.exists() && files(&cdir) == 0, "nothing may be written");
    assert!(!dir.join("one.json").exists());
    // An unreadable input.
    let bad = dir.join("bad.obj");
    std::fs::write(&bad, "v 0 0 0\nf 1 2 3\n").unwrap();
    let (out, cdir) = (dir.join("bad.csv"), dir.join("bad"));
    let (code, err) = run(&[&a, &bad], &out, &cdir);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("bad.obj"), "{err}");
    assert!(!out.exists() && files(&cdir) == 0, "nothing may be written");
    // Two inputs: every registered map written is bijective on its input's faces.
    let (out, cdir) = (dir.join("d.csv"), dir.join("chain"));
    let (code, err) = run(&[&a, &b], &out, &cdir);
    assert_eq!(code, Some(0), "{err}");
    assert!(out.is_file());
    for stem in ["peanut", "blob"] {
        let m = sphereshape::io::read_mesh(&cdir.join(format!("{stem}_registered_sphere.obj")))
            .unwrap()
            .mesh;
        let (flips, degree, _) = check_map(m.faces(), m.positions());
        assert_eq!(flips, 0, "{stem}: flipped faces");
        assert!((degree - 1.0).abs() < 1e-9, "{stem}: cover degree {degree}");
        assert_eq!(
            sphereshape::io::read_mesh(&cdir.join(format!("{stem}_k2.obj")))
                .unwrap()
                .mesh
                .num_vertices(),
            162
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}
