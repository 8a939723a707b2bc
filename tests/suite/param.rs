//! Spherical parametrization: exact derivatives, bijectivity, determinism, snapshots.

use crate::common::round_sig;
use serde::Serialize;
use sphereshape::io::read_mesh;
use sphereshape::param::{
    parametrize, refine, Energy, FinalSolver, ParamError, ParamOptions, RemeshTerms,
};
use sphereshape::shapes::{bumpy_blob, torus};
use sphereshape::sphere::icosphere;

#[test]
fn icosphere_onto_itself_has_near_zero_energy() {
    let k = icosphere(3).unwrap();
    let r = parametrize(&k, &ParamOptions::default(), &sphereshape::progress::Silent).unwrap();
    assert_eq!(r.metrics.flips, 0);
    assert!((r.metrics.cover_degree - 1.0).abs() < 1e-9);
    // K's flat faces differ from their exp-flattened spherical triangles by a log² energy of
    // 4.5e-6 and a max Γ/γ of 1.0053 (level 3); the map found must be that close to the
    // identity: bounds 1e-5 (2.2 times the measured energy) and 1.01.
    assert!(
        r.metrics.energies["log2"] < 1e-5,
        "{}",
        r.metrics.energies["log2"]
    );
    assert!(
        r.metrics.max_anisotropy < 1.01,
        "{}",
        r.metrics.max_anisotropy
    );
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
            .install(|| parametrize(&m, &opts, &sphereshape::progress::Silent).unwrap())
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
    let newton = parametrize(
        &m,
        &ParamOptions {
            final_solver: FinalSolver::Newton,
            ..Default::default()
        },
        &sphereshape::progress::Silent,
    )
    .unwrap();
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
fn projected_newton_rounds_lower_the_objective_below_the_sweeps() {
    // The default finest-level solver against sweeps alone, same schedule below the finest level
    // (pure energy): the rounds ran, kept the map bijective and ended clearly lower. Measured on
    // fixtures/penguin (3,362 vertices, a thin flipper where the sweeps creep): final objective
    // 0.70482 against 0.72910, so the bound asks for at least 2 % (the gap is 3.3 %).
    let data =
        shared_data_or_return!("projected_newton_rounds_lower_the_objective_below_the_sweeps");
    let m = read_mesh(&data.join("fixtures/penguin.obj")).unwrap().mesh;
    let pure = ParamOptions {
        remesh: None,
        ..Default::default()
    };
    let pn = parametrize(&m, &pure, &sphereshape::progress::Silent).unwrap();
    let sweeps = parametrize(
        &m,
        &ParamOptions {
            final_solver: FinalSolver::Newton,
            ..pure.clone()
        },
        &sphereshape::progress::Silent,
    )
    .unwrap();
    let last =
        |r: &sphereshape::param::Parametrization| *r.levels.last().unwrap().history.last().unwrap();
    assert!(pn.phases.newton_s > 0.0);
    assert_eq!(pn.metrics.flips, 0);
    assert!((pn.metrics.cover_degree - 1.0).abs() < 1e-9);
    assert!(
        last(&pn) < 0.98 * last(&sweeps),
        "{} {}",
        last(&pn),
        last(&sweeps)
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
            .install(|| {
                parametrize(&m, &ParamOptions::default(), &sphereshape::progress::Silent).unwrap()
            })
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
    let a = parametrize(&m, &ParamOptions::default(), &sphereshape::progress::Silent).unwrap();
    let b = parametrize(&m, &ParamOptions::default(), &sphereshape::progress::Silent).unwrap();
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
        &sphereshape::progress::Silent,
    )
    .unwrap();
    assert_eq!(seeded.metrics.flips, 0);
    assert_ne!(seeded.sphere[0], a.sphere[0]);
    assert!(matches!(
        parametrize(
            &torus(16, 8),
            &ParamOptions::default(),
            &sphereshape::progress::Silent
        ),
        Err(ParamError::Input(_))
    ));
    let (p, f) = m.into_parts();
    let inward =
        sphereshape::mesh::Mesh::new(p, f.iter().map(|t| [t[0], t[2], t[1]]).collect()).unwrap();
    assert!(matches!(
        parametrize(
            &inward,
            &ParamOptions::default(),
            &sphereshape::progress::Silent
        ),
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
        &sphereshape::progress::Silent,
    )
    .unwrap();
    let r = refine(&m, &stretch.sphere, &ParamOptions::default()).unwrap();
    assert_eq!(r.metrics.flips, 0);
    assert!((r.metrics.cover_degree - 1.0).abs() < 1e-9);
    // The log2 descent lowers the stretch map's log2 energy.
    let (before, after) = (stretch.metrics.energies["log2"], r.metrics.energies["log2"]);
    assert!(after < before * 0.99, "{before} -> {after}");
    // Refining a converged map of the same energy changes it little (the pure energy: under the
    // remesh terms the energy alone need not fall).
    let pure = ParamOptions {
        remesh: None,
        ..Default::default()
    };
    let base = parametrize(&m, &pure, &sphereshape::progress::Silent).unwrap();
    let again = refine(&m, &base.sphere, &pure).unwrap();
    let e0 = base.metrics.energies["log2"];
    let e1 = again.metrics.energies["log2"];
    assert!(e1 <= e0 * (1.0 + 1e-9) && e1 >= e0 * 0.95, "{e0} -> {e1}");
    // Bad initial maps are refused with the offending index.
    let short = &base.sphere[1..];
    assert!(matches!(
        refine(&m, short, &ParamOptions::default()),
        Err(ParamError::InitSize { .. })
    ));
    let mut scaled = base.sphere.clone();
    scaled[5] = scaled[5].map(|t| t * 1.1);
    assert!(matches!(
        refine(&m, &scaled, &ParamOptions::default()),
        Err(ParamError::InitNotUnit { vertex: 5, .. })
    ));
    // A mirrored map has every triangle flipped.
    let mirrored: Vec<[f64; 3]> = base.sphere.iter().map(|p| [-p[0], p[1], p[2]]).collect();
    assert!(matches!(
        refine(&m, &mirrored, &ParamOptions::default()),
        Err(ParamError::InitFlipped { face: 0 })
    ));
}

#[derive(Serialize)]
struct Rounded {
    energy: f64,
    flips: usize,
    cover_degree: f64,
    l2_efficiency: f64,
    max_anisotropy_within_guard: bool,
    energies: Vec<(String, f64)>,
}

#[test]
fn fixtures_are_bijective_under_every_energy_with_snapshots() {
    let data = shared_data_or_return!("fixtures_are_bijective_under_every_energy_with_snapshots");
    for name in ["spot_low", "hand_lowres_closed"] {
        let mesh = read_mesh(&data.join(format!("fixtures/{name}.obj")))
            .unwrap()
            .mesh;
        for &energy in Energy::ALL {
            let opts = ParamOptions {
                energy,
                ..Default::default()
            };
            let r = parametrize(&mesh, &opts, &sphereshape::progress::Silent).unwrap();
            let m = &r.metrics;
            assert_eq!(m.flips, 0, "{name} {energy:?}");
            assert!(
                (m.cover_degree - 1.0).abs() < 1e-9,
                "{name} {energy:?}: {}",
                m.cover_degree
            );
            // Three significant digits: the map is bit-identical across thread counts and runs
            // (default_output_is_independent_of_the_thread_count), so the rounding only hides
            // the last bits while any change of the converged map shows (one digit let a
            // stretch6 energy move between 2500 and 3500 unseen).
            let s = Rounded {
                energy: round_sig(m.energies[energy.name()], 3),
                flips: m.flips,
                cover_degree: (m.cover_degree * 1e6).round() / 1e6,
                l2_efficiency: round_sig(m.l2_efficiency, 3),
                // The final guard pass squeezes every triangle below the guard's threshold τ = 50
                // unless its rounds run out (ParamOptions::polish_rounds): what the code aims at,
                // not a looser 60.
                max_anisotropy_within_guard: m.max_anisotropy <= 50.0,
                energies: m
                    .energies
                    .iter()
                    .map(|(k, v)| (k.clone(), round_sig(*v, 3)))
                    .collect(),
            };
            insta::assert_json_snapshot!(format!("param_{name}_{}", energy.name()), s);
        }
    }
}

/// Every genus-0 mesh of `../shared/data`, `hard/` included (about 2–3 minutes in release).
#[test]
fn every_shared_genus0_mesh_is_parametrized_bijectively() {
    let data = shared_data_or_return!("every_shared_genus0_mesh_is_parametrized_bijectively");
    let mut count = 0;
    for path in crate::common::all_obj(&data) {
        let name = path.strip_prefix(&data).unwrap().display().to_string();
        if name.contains("negative_") {
            continue;
        }
        let mesh = read_mesh(&path).unwrap().mesh;
        let r = parametrize(
            &mesh,
            &ParamOptions::default(),
            &sphereshape::progress::Silent,
        )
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
    let dir = crate::common::tmpdir("param", "ablate");
    let blob = dir.join("blob.obj");
    let ring = dir.join("ring.obj");
    sphereshape::io::write_mesh(&blob, &bumpy_blob(1)).unwrap();
    // Genus 1: every combination on it fails.
    sphereshape::io::write_mesh(&ring, &torus(12, 6)).unwrap();
    let ablate = |meshes: &[&std::path::Path], out: &std::path::Path| {
        crate::common::run(
            [
                args!["ablate"],
                crate::common::path_args(meshes),
                crate::common::ONE_ABLATION.map(Into::into).to_vec(),
                args!["-o", out],
            ]
            .concat(),
        )
    };
    let out = dir.join("mixed");
    let o = ablate(&[&ring, &blob], &out);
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
    crate::common::assert_files(
        &out,
        &[
            "results.json",
            "convergence.csv",
            "summary.png",
            "convergence_blob.png",
        ],
    );
    let o = ablate(&[&ring], &dir.join("all_failed"));
    assert_eq!(o.status.code(), Some(2));
    assert!(dir.join("all_failed").join("results.csv").is_file());
    std::fs::remove_dir_all(&dir).ok();
}

/// The default remesh-aware terms against the pure energy (`remesh: None`, the default) on two
/// shared fixtures remeshed over K level 4: far fewer remesh slivers (min angle below 5°) and a
/// smaller Hausdorff distance, for a log2 energy a few per cent higher; both bijective. The
/// Hausdorff distance is a maximum over points and moves by 10–15 % between equally good maps
/// (the seeds of the initial tetrahedron), so the figures are means over 8 seeds. Measured:
/// spot_low slivers 1.64 % → 0.002 %, Hausdorff 1.91 → 1.71 % (0.89×; one seed ranges over
/// 1.67–2.14 % and 1.56–1.84 %); bunny_low 3.54 → 0.015 %, 2.07 → 1.59 % (0.77×).
#[test]
fn remesh_terms_cut_the_slivers_and_the_distance_of_the_remesh() {
    use sphereshape::remesh::{quality_report, remesh, NormalSource, ParametrizedSurface};
    let data =
        shared_data_or_return!("remesh_terms_cut_the_slivers_and_the_distance_of_the_remesh");
    let k = icosphere(4).unwrap();
    const SEEDS: u64 = 8;
    for name in ["spot_low", "bunny_low"] {
        let mesh = read_mesh(&data.join(format!("fixtures/{name}.obj")))
            .unwrap()
            .mesh;
        // Means over the seeds of (log2 energy, Hausdorff distance, slivers %).
        let score = |remesh_terms: Option<RemeshTerms>| {
            let mut sum = [0.0; 3];
            for seed in 0..SEEDS {
                let opts = ParamOptions {
                    remesh: remesh_terms,
                    seed,
                    ..Default::default()
                };
                let r = parametrize(&mesh, &opts, &sphereshape::progress::Silent).unwrap();
                assert_eq!(r.metrics.flips, 0, "{name}");
                assert!((r.metrics.cover_degree - 1.0).abs() < 1e-9, "{name}");
                let ps = ParametrizedSurface::from_points(mesh.clone(), r.sphere).unwrap();
                let q = quality_report(&mesh, &remesh(&ps, &k, NormalSource::Vertex).unwrap().mesh);
                sum[0] += r.metrics.energies["log2"];
                sum[1] += q.hausdorff_rel;
                sum[2] += q.remesh_quality.below_5deg_percent;
            }
            sum.map(|x| x / SEEDS as f64)
        };
        let [e0, h0, s0] = score(None);
        let [e1, h1, s1] = score(Some(RemeshTerms::default()));
        assert!(
            s0 > 1.0 && s1 < 0.05 * s0,
            "{name}: slivers {s0} % -> {s1} %"
        );
        assert!(h1 < 0.93 * h0, "{name}: Hausdorff {h0} -> {h1}");
        assert!(e1 > e0 && e1 < 1.12 * e0, "{name}: log2 {e0} -> {e1}");
    }
}
