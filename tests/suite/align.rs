//! Alignment of parametrizations by their normal fields: gradient, rotation recovery, the inner
//! Procrustes, ground truth.

use crate::common::default_sphere;
use sphereshape::align::Evaluator;
use sphereshape::align::{
    align_to, correspondence_error, oracle_rotation, AlignError, AlignOptions, AlignResult,
    AlignTarget, Select,
};
use sphereshape::io::read_mesh;
use sphereshape::mesh::Mesh;
use sphereshape::optim::{SplitMix64, GOLDEN_GAMMA};
use sphereshape::procrustes::Group;
use sphereshape::remesh::{remesh, NormalSource, ParametrizedSurface, Remesh};
use sphereshape::shapes::bumpy_blob;
use sphereshape::sphere::icosphere;
use sphereshape::sphere::rotation::{
    exp_so3, mat_mul, mat_t_vec, mat_vec, quaternion_to_matrix, rotation_distance, Mat3,
};

/// A seeded rotation (SplitMix64 → quaternion), never the identity.
fn seeded_rotation(seed: u64) -> Mat3 {
    let mut rng = SplitMix64::new(seed.wrapping_add(GOLDEN_GAMMA));
    quaternion_to_matrix([0; 4].map(|_| rng.uniform() - 0.5))
}

/// The alignment by the lowest-H rule of Mio, Bowers et al. with only A's normals on K.
fn align_by_h(
    na: &[[f64; 3]],
    k: &[[f64; 3]],
    pb: &ParametrizedSurface,
) -> Result<AlignResult, AlignError> {
    let target = AlignTarget {
        k: k.to_vec(),
        normals: na.to_vec(),
        positions: None,
    };
    let opts = AlignOptions {
        select: Select::Objective,
        ..AlignOptions::default()
    };
    align_to(&target, pb, &opts)
}

/// A's side of an alignment from its remesh over `k` (with its surface points when `positions`).
fn target_of(ra: &Remesh, k: &Mesh, positions: bool) -> AlignTarget {
    AlignTarget {
        k: k.positions().to_vec(),
        normals: ra.normals.clone(),
        positions: positions.then(|| ra.mesh.positions().to_vec()),
    }
}

/// B = A with its sphere points s replaced by R_trueᵀ s: then φ_B,R(p) = φ_B(Rᵀp) =
/// φ_A(R_true Rᵀ p) equals φ_A exactly at R = R_true, which alignment must recover.
fn rotated_sphere(sphere: &Mesh, r_true: &Mat3) -> Mesh {
    sphere
        .with_positions(
            sphere
                .positions()
                .iter()
                .map(|p| {
                    let q = mat_t_vec(r_true, *p);
                    let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2]).sqrt();
                    [q[0] / n, q[1] / n, q[2] / n]
                })
                .collect(),
        )
        .unwrap()
}

fn recover(surf_a: &Mesh, sphere: &Mesh, surf_b: &Mesh, r_true: &Mat3, level: u32) -> (f64, f64) {
    let pa = ParametrizedSurface::new(surf_a.clone(), sphere).unwrap();
    let pb = ParametrizedSurface::new(surf_b.clone(), &rotated_sphere(sphere, r_true)).unwrap();
    let k = icosphere(level).unwrap();
    let na = remesh(&pa, &k, NormalSource::Vertex).unwrap().normals;
    let res = align_by_h(&na, k.positions(), &pb).unwrap();
    assert!(res.h <= res.h_identity);
    (
        rotation_distance(&res.rotation, r_true).to_degrees(),
        res.time_s,
    )
}

#[test]
fn analytic_gradient_matches_finite_differences() {
    let surf = bumpy_blob(3);
    let sphere = default_sphere(&surf);
    let pa = ParametrizedSurface::new(surf.clone(), &sphere).unwrap();
    let k = icosphere(4).unwrap();
    let na = remesh(&pa, &k, NormalSource::Vertex).unwrap().normals;
    let pb = ParametrizedSurface::new(surf, &rotated_sphere(&sphere, &seeded_rotation(3))).unwrap();
    for group in [Group::O3, Group::SO3] {
        let mut ev = Evaluator::new(&na, k.positions(), &pb, NormalSource::Vertex, group);
        let r = seeded_rotation(11);
        let g = ev.eval(&r, true).unwrap().grad;
        let h = 1e-6;
        for axis in 0..3 {
            let mut w = [0.0; 3];
            w[axis] = h;
            let hp = ev.eval(&mat_mul(&r, &exp_so3(w)), false).unwrap().h;
            w[axis] = -h;
            let hm = ev.eval(&mat_mul(&r, &exp_so3(w)), false).unwrap().h;
            let fd = (hp - hm) / (2.0 * h);
            // The field is piecewise smooth (C0 across faces), so central differences over
            // 1e-6 rad are exact to O(h) only where no K point crosses an edge: a relative
            // tolerance of 1e-3 of |g| still catches any sign or factor error.
            let gn = (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt();
            assert!(
                (fd - g[axis]).abs() <= 1e-3 * gn,
                "{group:?} axis {axis}: analytic {} vs FD {fd}",
                g[axis]
            );
        }
    }
}

#[test]
fn recovers_a_known_rotation_of_a_generated_surface() {
    let surf = bumpy_blob(3);
    let sphere = default_sphere(&surf);
    for seed in [1, 2, 3] {
        let r_true = seeded_rotation(seed);
        let (err, _) = recover(&surf, &sphere, &surf, &r_true, 4);
        assert!(err < 0.05, "seed {seed}: {err}°");
    }
}

#[test]
fn the_inner_procrustes_absorbs_a_rigid_motion_of_b() {
    // B is A rotated in space by Q (and its sphere rotated by R_true): R̂ = R_true and U = Q.
    let surf = bumpy_blob(3);
    let sphere = default_sphere(&surf);
    let q = seeded_rotation(42);
    let moved = surf
        .with_positions(
            surf.positions()
                .iter()
                .map(|p| {
                    let x = mat_vec(&q, *p);
                    [x[0] + 3.0, x[1] - 1.0, x[2]]
                })
                .collect(),
        )
        .unwrap();
    let r_true = seeded_rotation(7);
    let pa = ParametrizedSurface::new(surf.clone(), &sphere).unwrap();
    let pb = ParametrizedSurface::new(moved, &rotated_sphere(&sphere, &r_true)).unwrap();
    let k = icosphere(4).unwrap();
    let na = remesh(&pa, &k, NormalSource::Vertex).unwrap().normals;
    let res = align_by_h(&na, k.positions(), &pb).unwrap();
    assert!(rotation_distance(&res.rotation, &r_true).to_degrees() < 0.05);
    // U maps B's normals onto A's: U = Qᵀ.
    let qt = sphereshape::sphere::rotation::transpose(&q);
    assert!(rotation_distance(&res.orthogonal, &qt).to_degrees() < 0.05);
    assert!(!res.reflection);
    // Ground truth (same connectivity): the oracle is R_true and its error is ~0, far below
    // the identity's.
    let oracle = oracle_rotation(&pa, &pb).unwrap();
    assert!(rotation_distance(&oracle, &r_true).to_degrees() < 1e-6);
    let e_id = correspondence_error(
        &pa,
        &pb,
        k.positions(),
        &sphereshape::sphere::rotation::IDENTITY,
    )
    .unwrap();
    let e_al = correspondence_error(&pa, &pb, k.positions(), &res.rotation).unwrap();
    assert!(e_al < 1e-4 && e_id > 0.1, "aligned {e_al}, identity {e_id}");
}

#[test]
fn rotation_recovery_on_the_fixtures_and_paper_meshes() {
    let data = shared_data_or_return!("rotation_recovery_on_the_fixtures_and_paper_meshes");
    let mut worst = 0.0f64;
    for (i, name) in [
        "fixtures/spot_keenan",
        "fixtures/spot_low",
        "fixtures/blub_low",
        "fixtures/bunny_low",
        "fixtures/penguin",
        "fixtures/hand_lowres_closed",
        "fixtures/wingnut",
        "paper/spot_hr",
        "paper/bunny_hr",
    ]
    .iter()
    .enumerate()
    {
        let surf = read_mesh(&data.join(format!("{name}.obj"))).unwrap().mesh;
        let sphere = default_sphere(&surf);
        let r_true = seeded_rotation(100 + i as u64);
        let (err, t) = recover(&surf, &sphere, &surf, &r_true, 5);
        eprintln!("{name}: recovered within {err:.2e}° in {t:.3} s");
        assert!(err < 0.05, "{name}: {err}°");
        worst = worst.max(err);
    }
    eprintln!("worst recovery error {worst:.2e}°");
}

#[test]
fn mismatched_connectivity_is_an_error_for_ground_truth() {
    let a = icosphere(2).unwrap();
    let b = icosphere(3).unwrap();
    let pa = ParametrizedSurface::new(a.clone(), &a).unwrap();
    let pb = ParametrizedSurface::new(b.clone(), &b).unwrap();
    assert!(oracle_rotation(&pa, &pb).is_err());
    let k = icosphere(1).unwrap();
    let e = align_by_h(&[[0.0, 0.0, 1.0]], k.positions(), &pb).unwrap_err();
    assert!(e.to_string().contains("normals"), "{e}");
}

#[test]
fn alignment_is_the_same_on_one_and_two_threads() {
    let surf = bumpy_blob(3);
    let sphere = default_sphere(&surf);
    let pa = ParametrizedSurface::new(surf.clone(), &sphere).unwrap();
    let pb = ParametrizedSurface::new(surf, &rotated_sphere(&sphere, &seeded_rotation(9))).unwrap();
    let k = icosphere(4).unwrap();
    let na = remesh(&pa, &k, NormalSource::Vertex).unwrap().normals;
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| align_by_h(&na, k.positions(), &pb).unwrap())
    };
    let (one, two) = (run(1), run(2));
    assert_eq!(one.rotation, two.rotation);
    assert_eq!(one.h.to_bits(), two.h.to_bits());
    assert_eq!(one.evaluations, two.evaluations);
}

#[derive(serde::Serialize)]
struct AlignSnapshot {
    pair: String,
    coarse_evaluations: usize,
    candidates: usize,
    best: usize,
    h_per_point: f64,
    h_identity_per_point: f64,
    rotation_angle_deg: f64,
    aligned_over_oracle: f64,
}

#[test]
fn spot_arap_alignment_snapshot() {
    let data = shared_data_or_return!("spot_arap_alignment_snapshot");
    let fam = data.join("family/spot_arap");
    let load = |n: &str| read_mesh(&fam.join(format!("{n}.obj"))).unwrap().mesh;
    let a = load("spot-arap-00-reference");
    let b = load("spot-arap-03-head-down");
    let pa = ParametrizedSurface::new(a.clone(), &default_sphere(&a)).unwrap();
    let pb = ParametrizedSurface::new(b.clone(), &default_sphere(&b)).unwrap();
    let k = icosphere(4).unwrap();
    // The default rule (balanced) needs A's surface points too.
    let ra = remesh(&pa, &k, NormalSource::Vertex).unwrap();
    let res = align_to(&target_of(&ra, &k, true), &pb, &AlignOptions::default()).unwrap();
    let oracle = oracle_rotation(&pa, &pb).unwrap();
    let e_al = correspondence_error(&pa, &pb, k.positions(), &res.rotation).unwrap();
    let e_or = correspondence_error(&pa, &pb, k.positions(), &oracle).unwrap();
    assert!(e_al <= 1.5 * e_or, "aligned {e_al} vs oracle {e_or}");
    let n = k.num_vertices() as f64;
    let snap = AlignSnapshot {
        pair: "spot-arap-00-reference / spot-arap-03-head-down, K level 4".into(),
        coarse_evaluations: res.coarse_evaluations,
        candidates: res.candidates.len(),
        best: res.best,
        h_per_point: crate::common::round_sig(res.h / n, 3),
        h_identity_per_point: crate::common::round_sig(res.h_identity / n, 3),
        rotation_angle_deg: (res.rotation_angle_deg * 10.0).round() / 10.0,
        aligned_over_oracle: crate::common::round_sig(e_al / e_or, 2),
    };
    insta::assert_json_snapshot!("spot_arap_alignment", snap);
}

#[test]
fn shape_selection_recovers_a_known_rotation_and_needs_positions() {
    let surf = bumpy_blob(3);
    let sphere = default_sphere(&surf);
    let pa = ParametrizedSurface::new(surf.clone(), &sphere).unwrap();
    let r_true = seeded_rotation(5);
    let pb = ParametrizedSurface::new(surf, &rotated_sphere(&sphere, &r_true)).unwrap();
    let k = icosphere(4).unwrap();
    let ra = remesh(&pa, &k, NormalSource::Vertex).unwrap();
    let opts = AlignOptions {
        select: Select::Shape,
        top: 6,
        ..AlignOptions::default()
    };
    let res = align_to(&target_of(&ra, &k, true), &pb, &opts).unwrap();
    assert!(rotation_distance(&res.rotation, &r_true).to_degrees() < 0.05);
    let rho = res.screen_rho.as_ref().unwrap();
    assert_eq!(rho.len(), res.candidates.len());
    // The winner has the smallest screened shape distance, ~0 for a pure reparametrization.
    assert!(rho[res.best] < 1e-6, "{rho:?}");
    assert!(rho.iter().all(|&r| r >= rho[res.best]));
    let e = align_to(&target_of(&ra, &k, false), &pb, &opts).unwrap_err();
    assert!(e.to_string().contains("select"), "{e}");
}
