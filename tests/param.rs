//! Spherical parametrization: exact derivatives, bijectivity, determinism, snapshots.

mod common;

use common::round_sig;
use serde::Serialize;
use sphereshape::io::read_mesh;
use sphereshape::mesh::connectivity::Connectivity;
use sphereshape::mesh::geometry::normalize;
use sphereshape::mesh::shapes::{bumpy_blob, torus};
use sphereshape::param::flatten::SurfaceFrame;
use sphereshape::param::objective::{Guard, Objective, Params};
use sphereshape::param::optimize::{vertex_taylor, vertex_value_at};
use sphereshape::param::{
    parametrize, refine, Energy, FinalSolver, Flatten, ParamError, ParamOptions,
};
use sphereshape::sphere::icosphere;

#[test]
fn vertex_gradients_and_hessians_match_finite_differences() {
    // Surface: a bumpy blob; sphere: its icosphere points, slightly perturbed (a valid map).
    let surf = bumpy_blob(2);
    let k = icosphere(2).unwrap();
    let sphere: Vec<[f64; 3]> = k
        .positions()
        .iter()
        .enumerate()
        .map(|(i, p)| {
            normalize([
                p[0] + 0.01 * ((i * 7) % 5) as f64 / 5.0,
                p[1],
                p[2] + 0.01 * ((i * 3) % 4) as f64 / 4.0,
            ])
            .unwrap()
        })
        .collect();
    let conn = Connectivity::new(&surf);
    let frames: Vec<SurfaceFrame> = surf
        .faces()
        .iter()
        .map(|f| SurfaceFrame::new(f.map(|v| surf.positions()[v as usize])))
        .collect();
    let area: f64 = frames.iter().map(|f| f.area).sum();
    for energy in Energy::ALL {
        for flatten in [Flatten::Exp, Flatten::Chord] {
            for guard in [
                None,
                Some(Guard {
                    t_max: 1.01,
                    weight: 5.0,
                }),
            ] {
                let params = Params {
                    frames: &frames,
                    energy,
                    flatten,
                    w6: 1.0 / 3.0,
                    inv_area: 1.0 / area,
                    guard,
                    inv_faces: 1.0 / frames.len() as f64,
                };
                let obj = Objective {
                    params: &params,
                    conn: &conn,
                    sphere: &sphere,
                };
                for v in [0u32, 17, 61, 150] {
                    let t = vertex_taylor(&obj, v);
                    let f = |u: f64, w: f64| vertex_value_at(&obj, v, u, w);
                    let h = 1e-5;
                    let gu = (f(h, 0.0) - f(-h, 0.0)) / (2.0 * h);
                    let gw = (f(0.0, h) - f(0.0, -h)) / (2.0 * h);
                    let huu = (f(h, 0.0) - 2.0 * f(0.0, 0.0) + f(-h, 0.0)) / (h * h);
                    let hww = (f(0.0, h) - 2.0 * f(0.0, 0.0) + f(0.0, -h)) / (h * h);
                    let huw = (f(h, h) - f(h, -h) - f(-h, h) + f(-h, -h)) / (4.0 * h * h);
                    let scale_g = t.g[0].abs().max(t.g[1].abs()).max(1e-6);
                    let scale_h = t.h.iter().fold(1e-4f64, |m, x| m.max(x.abs()));
                    let ctx = format!("{energy:?} {flatten:?} guard={} v={v}", guard.is_some());
                    assert!(
                        (t.v - f(0.0, 0.0)).abs() <= 1e-14 * t.v.abs().max(1e-12),
                        "{ctx}"
                    );
                    assert!(
                        (t.g[0] - gu).abs() <= 1e-6 * scale_g
                            && (t.g[1] - gw).abs() <= 1e-6 * scale_g,
                        "{ctx}: {:?} vs {gu} {gw}",
                        t.g
                    );
                    assert!(
                        (t.h[0] - huu).abs() <= 1e-3 * scale_h
                            && (t.h[1] - huw).abs() <= 1e-3 * scale_h
                            && (t.h[2] - hww).abs() <= 1e-3 * scale_h,
                        "{ctx}: {:?} vs {huu} {huw} {hww}",
                        t.h
                    );
                }
            }
        }
    }
}

#[test]
fn icosphere_onto_itself_has_near_zero_energy() {
    let k = icosphere(3).unwrap();
    let r = parametrize(&k, &ParamOptions::default(), &mut |_, _| {}).unwrap();
    assert_eq!(r.metrics.flips, 0);
    assert!((r.metrics.cover_degree - 1.0).abs() < 1e-9);
    // The icosphere's flat faces differ from their exp-flattened spherical triangles by ~1e-4.
    assert!(
        r.metrics.energies["log2"] < 1e-3,
        "{}",
        r.metrics.energies["log2"]
    );
    assert!(r.metrics.max_anisotropy < 1.1);
}

#[test]
fn lbfgs_final_stage_is_bijective_and_independent_of_the_thread_count() {
    let m = bumpy_blob(3);
    let opts = ParamOptions {
        final_solver: FinalSolver::Lbfgs,
        ..Default::default()
    };
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| parametrize(&m, &opts, &mut |_, _| {}).unwrap())
    };
    let (a, b) = (run(1), run(3));
    let bits = |r: &sphereshape::param::Parametrization| {
        r.sphere
            .iter()
            .map(|p| p.map(f64::to_bits))
            .collect::<Vec<_>>()
    };
    assert_eq!(bits(&a), bits(&b));
    assert_eq!(a.metrics.flips, 0);
    assert!((a.metrics.cover_degree - 1.0).abs() < 1e-9);
    // The stage ran (iterations were recorded) and did not end above the Newton-only map.
    let newton = parametrize(&m, &ParamOptions::default(), &mut |_, _| {}).unwrap();
    let last =
        |r: &sphereshape::param::Parametrization| *r.levels.last().unwrap().history.last().unwrap();
    assert!(
        last(&a) <= last(&newton) * (1.0 + 1e-3),
        "{} {}",
        last(&a),
        last(&newton)
    );
}

#[test]
fn default_output_is_independent_of_the_thread_count() {
    // Parallel colour classes and parallel insertion batches must not change a single bit.
    let m = bumpy_blob(3);
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| parametrize(&m, &ParamOptions::default(), &mut |_, _| {}).unwrap())
    };
    let bits = |r: &sphereshape::param::Parametrization| {
        r.sphere
            .iter()
            .map(|p| p.map(f64::to_bits))
            .collect::<Vec<_>>()
    };
    let one = bits(&run(1));
    assert_eq!(one, bits(&run(2)));
    assert_eq!(one, bits(&run(3)));
}

#[test]
fn output_is_deterministic_and_rejects_bad_input() {
    let m = bumpy_blob(3);
    let a = parametrize(&m, &ParamOptions::default(), &mut |_, _| {}).unwrap();
    let b = parametrize(&m, &ParamOptions::default(), &mut |_, _| {}).unwrap();
    assert_eq!(
        a.sphere
            .iter()
            .map(|p| p.map(f64::to_bits))
            .collect::<Vec<_>>(),
        b.sphere
            .iter()
            .map(|p| p.map(f64::to_bits))
            .collect::<Vec<_>>()
    );
    assert_eq!(a.metrics.flips, 0);
    let seeded = parametrize(
        &m,
        &ParamOptions {
            seed: 7,
            ..Default::default()
        },
        &mut |_, _| {},
    )
    .unwrap();
    assert_eq!(seeded.metrics.flips, 0);
    assert_ne!(seeded.sphere[0], a.sphere[0]);
    assert!(matches!(
        parametrize(&torus(16, 8), &ParamOptions::default(), &mut |_, _| {}),
        Err(ParamError::Input(_))
    ));
    let (p, f) = m.into_parts();
    let inward =
        sphereshape::mesh::Mesh::new(p, f.iter().map(|t| [t[0], t[2], t[1]]).collect()).unwrap();
    assert!(matches!(
        parametrize(&inward, &ParamOptions::default(), &mut |_, _| {}),
        Err(ParamError::InwardOrientation(_))
    ));
}

#[test]
fn refine_descends_from_another_energy_and_rejects_bad_maps() {
    let m = bumpy_blob(3);
    let stretch = parametrize(
        &m,
        &ParamOptions {
            energy: Energy::Stretch,
            ..Default::default()
        },
        &mut |_, _| {},
    )
    .unwrap();
    let r = refine(
        &m,
        &stretch.sphere,
        &ParamOptions::default(),
        &mut |_, _| {},
    )
    .unwrap();
    assert_eq!(r.metrics.flips, 0);
    assert!((r.metrics.cover_degree - 1.0).abs() < 1e-9);
    // The log2 descent lowers the stretch map's log2 energy.
    let (before, after) = (stretch.metrics.energies["log2"], r.metrics.energies["log2"]);
    assert!(after < before * 0.99, "{before} -> {after}");
    // Refining a converged map of the same energy changes it little.
    let base = parametrize(&m, &ParamOptions::default(), &mut |_, _| {}).unwrap();
    let again = refine(&m, &base.sphere, &ParamOptions::default(), &mut |_, _| {}).unwrap();
    let e0 = base.metrics.energies["log2"];
    let e1 = again.metrics.energies["log2"];
    assert!(e1 <= e0 * (1.0 + 1e-9) && e1 >= e0 * 0.95, "{e0} -> {e1}");
    // Bad initial maps are refused with the offending index.
    let short = &base.sphere[1..];
    assert!(matches!(
        refine(&m, short, &ParamOptions::default(), &mut |_, _| {}),
        Err(ParamError::InitSize { .. })
    ));
    let mut scaled = base.sphere.clone();
    scaled[5] = scaled[5].map(|t| t * 1.1);
    assert!(matches!(
        refine(&m, &scaled, &ParamOptions::default(), &mut |_, _| {}),
        Err(ParamError::InitNotUnit { vertex: 5, .. })
    ));
    // A mirrored map has every triangle flipped.
    let mirrored: Vec<[f64; 3]> = base.sphere.iter().map(|p| [-p[0], p[1], p[2]]).collect();
    assert!(matches!(
        refine(&m, &mirrored, &ParamOptions::default(), &mut |_, _| {}),
        Err(ParamError::InitFlipped { face: 0 })
    ));
}

#[derive(Serialize)]
struct Rounded {
    energy: f64,
    flips: usize,
    cover_degree: f64,
    l2_efficiency: f64,
    max_anisotropy_below_threshold: bool,
    energies: Vec<(String, f64)>,
}

#[test]
fn fixtures_are_bijective_under_every_energy_with_snapshots() {
    let Some(data) =
        common::shared_data("fixtures_are_bijective_under_every_energy_with_snapshots")
    else {
        return;
    };
    for name in ["spot_low", "hand_lowres_closed"] {
        let mesh = read_mesh(&data.join(format!("fixtures/{name}.obj")))
            .unwrap()
            .mesh;
        for energy in Energy::ALL {
            let opts = ParamOptions {
                energy,
                ..Default::default()
            };
            let r = parametrize(&mesh, &opts, &mut |_, _| {}).unwrap();
            let m = &r.metrics;
            assert_eq!(m.flips, 0, "{name} {energy:?}");
            assert!(
                (m.cover_degree - 1.0).abs() < 1e-9,
                "{name} {energy:?}: {}",
                m.cover_degree
            );
            let s = Rounded {
                energy: round_sig(m.energies[energy.name()], 2),
                flips: m.flips,
                cover_degree: (m.cover_degree * 1e6).round() / 1e6,
                l2_efficiency: round_sig(m.l2_efficiency, 2),
                max_anisotropy_below_threshold: m.max_anisotropy < 60.0,
                energies: m
                    .energies
                    .iter()
                    .map(|(k, v)| (k.clone(), round_sig(*v, 1)))
                    .collect(),
            };
            insta::assert_json_snapshot!(format!("param_{name}_{}", energy.name()), s);
        }
    }
}

/// Every genus-0 mesh of `../shared/data`, `hard/` included (about 2–3 minutes in release).
#[test]
fn every_shared_genus0_mesh_is_parametrized_bijectively() {
    let Some(data) = common::shared_data("every_shared_genus0_mesh_is_parametrized_bijectively")
    else {
        return;
    };
    let mut count = 0;
    for path in common::all_obj(&data) {
        let name = path.strip_prefix(&data).unwrap().display().to_string();
        if name.contains("negative_") {
            continue;
        }
        let mesh = read_mesh(&path).unwrap().mesh;
        let r = parametrize(&mesh, &ParamOptions::default(), &mut |_, _| {})
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(r.metrics.flips, 0, "{name}");
        assert!(
            (r.metrics.cover_degree - 1.0).abs() < 1e-9,
            "{name}: cover degree {}",
            r.metrics.cover_degree
        );
        eprintln!(
            "{name}: log2 {:.4} l2 {:.4} max Γ/γ {:.1} {:.2} s",
            r.metrics.energies["log2"], r.metrics.l2_efficiency, r.metrics.max_anisotropy, r.time_s
        );
        count += 1;
    }
    assert!(count >= 58, "{count}");
}

/// `ablate` keeps going past a failed combination: the failure is a row marked `failed` with its
/// message, the other rows and files are written, and the exit code is non-zero (2) only when
/// every combination failed.
#[test]
fn ablate_records_failed_combinations_and_keeps_going() {
    let dir = std::env::temp_dir().join(format!("sphereshape_param_ablate_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let blob = dir.join("blob.obj");
    let ring = dir.join("ring.obj");
    sphereshape::io::write_mesh(&blob, &bumpy_blob(1)).unwrap();
    // Genus 1: every combination on it fails.
    sphereshape::io::write_mesh(&ring, &torus(12, 6)).unwrap();
    let run = |meshes: &[&std::path::Path], out: &std::path::Path| {
        std::process::Command::new(env!("CARGO_BIN_EXE_sphereshape"))
            .arg("ablate")
            .args(meshes)
            .args([
                "--energies",
                "log2",
                "--flatten",
                "exp",
                "--guards",
                "50",
                "-o",
            ])
            .arg(out)
            .output()
            .unwrap()
    };
    let out = dir.join("mixed");
    let o = run(&[&ring, &blob], &out);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(out.join("results.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 3, "{csv}");
    let columns = lines[0].split(',').count();
    assert!(
        lines[1].contains(",failed,") && lines[1].contains("genus"),
        "{csv}"
    );
    assert!(lines[2].contains(",ok,"), "{csv}");
    assert!(
        lines.iter().all(|l| l.split(',').count() == columns),
        "{csv}"
    );
    assert!(std::fs::read_to_string(out.join("results.md"))
        .unwrap()
        .contains("failed:"));
    for f in [
        "results.json",
        "convergence.csv",
        "summary.png",
        "convergence_blob.png",
    ] {
        assert!(out.join(f).is_file(), "{f}");
    }
    let o = run(&[&ring], &dir.join("all_failed"));
    assert_eq!(o.status.code(), Some(2));
    assert!(dir.join("all_failed").join("results.csv").is_file());
    std::fs::remove_dir_all(&dir).ok();
}
