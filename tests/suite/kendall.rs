//! Tests of the Kendall shape-space core: metric properties, invariances, geodesics, log/exp,
//! means, tangent PCA, error handling, and the cross-check against the Python references written
//! by `validation/kendall_reference.py`.
//!
//! All randomness is seeded (splitmix64 below), so every run sees the same clouds.
//!
//! The cross-check reads `validation/out/kendall/` (or the folder in the environment variable
//! `SPHERESHAPE_KENDALL_REFERENCE`), written by
//! `GEOMSTATS_BACKEND=numpy python validation/kendall_reference.py`. Without it the test prints
//! `SKIPPED: run validation/kendall_reference.py first` and passes, unless
//! `SPHERESHAPE_REQUIRE_REFERENCE=1`. Run with `--nocapture` to see the agreement table.

use sphereshape::kendall::{
    align, aligned_preshape, cross_covariance, distance, exp_map, geodesic, karcher_mean,
    log_aligned, log_map, normalization, orthogonal_fit, pairwise_distances, preshape,
    procrustes_mean, tangent_pca, Group, KendallError, Kind, MeanMethod, MeanOptions, MeanStatus,
};
use sphereshape::optim::SplitMix64 as Rng;
use std::path::{Path, PathBuf};

use crate::clouds::{add_quadratic_field, fibonacci_sphere};

type Cloud = Vec<[f64; 3]>;

// ------------------------------------------------------------------------------------- helpers

/// A bumpy, asymmetric ellipsoid deformed by a random smooth (quadratic) displacement field of
/// amplitude `amp`: shapes about `amp` radians apart, with no symmetry.
fn random_shape(n: usize, amp: f64, rng: &mut Rng) -> Cloud {
    let coef: Vec<f64> = (0..27).map(|_| rng.normal() * amp / 3.0).collect();
    fibonacci_sphere(n)
        .into_iter()
        .map(|s| {
            let bump = 1.0 + 0.2 * (3.0 * s[0]).sin() * (2.0 * s[1]).cos();
            let b = [
                s[0] * bump,
                0.7 * s[1] * bump,
                0.5 * s[2] * bump + 0.1 * s[0] * s[0],
            ];
            add_quadratic_field(b, &coef)
        })
        .collect()
}

/// Uniformly random rotation from a normalised Gaussian quaternion.
fn random_rotation(rng: &mut Rng) -> [[f64; 3]; 3] {
    sphereshape::sphere::rotation::quaternion_to_matrix([
        rng.normal(),
        rng.normal(),
        rng.normal(),
        rng.normal(),
    ])
}

fn transform(x: &[[f64; 3]], r: &[[f64; 3]; 3], scale: f64, t: [f64; 3]) -> Cloud {
    x.iter()
        .map(|p| {
            let mut o = [0.0; 3];
            for (i, oi) in o.iter_mut().enumerate() {
                *oi = scale * (r[i][0] * p[0] + r[i][1] * p[1] + r[i][2] * p[2]) + t[i];
            }
            o
        })
        .collect()
}

fn random_similarity(x: &[[f64; 3]], rng: &mut Rng) -> Cloud {
    let r = random_rotation(rng);
    let s = rng.range(0.3, 3.0);
    let t = [
        rng.range(-5.0, 5.0),
        rng.range(-5.0, 5.0),
        rng.range(-5.0, 5.0),
    ];
    transform(x, &r, s, t)
}

fn mirror(x: &[[f64; 3]]) -> Cloud {
    x.iter().map(|p| [-p[0], p[1], p[2]]).collect()
}

fn dot(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(p, q)| p[0] * q[0] + p[1] * q[1] + p[2] * q[2])
        .sum()
}

fn norm(a: &[[f64; 3]]) -> f64 {
    dot(a, a).sqrt()
}

fn max_abs_diff(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .flat_map(|(p, q)| (0..3).map(move |k| (p[k] - q[k]).abs()))
        .fold(0.0, f64::max)
}

fn det3(r: &[[f64; 3]; 3]) -> f64 {
    r[0][0] * (r[1][1] * r[2][2] - r[1][2] * r[2][1])
        - r[0][1] * (r[1][0] * r[2][2] - r[1][2] * r[2][0])
        + r[0][2] * (r[1][0] * r[2][1] - r[1][1] * r[2][0])
}

fn scaled(a: &[[f64; 3]], s: f64) -> Cloud {
    a.iter().map(|p| [s * p[0], s * p[1], s * p[2]]).collect()
}

/// Subtracts from `v`, one after the other, its components along the orthonormal `ortho`
/// (a modified Gram–Schmidt step).
fn subtract_projections(v: &mut Cloud, ortho: &[Cloud]) {
    for o in ortho {
        let c = dot(v, o);
        v.iter_mut()
            .zip(o)
            .for_each(|(x, y)| (0..3).for_each(|k| x[k] -= c * y[k]));
    }
}

/// A unit tangent vector at pre-shape `p` that is horizontal: centred, orthogonal to `p` and to
/// the three rotation directions `p Aₖ` (Gram–Schmidt against them).
fn horizontal_unit_tangent(p: &[[f64; 3]], rng: &mut Rng) -> Cloud {
    let mut v: Cloud = p
        .iter()
        .map(|_| [rng.normal(), rng.normal(), rng.normal()])
        .collect();
    let n = v.len() as f64;
    let mut basis: Vec<Cloud> = Vec::new();
    for c in 0..3 {
        let mut e = vec![[0.0; 3]; p.len()];
        e.iter_mut().for_each(|x| x[c] = 1.0 / n.sqrt());
        basis.push(e);
    }
    basis.push(p.to_vec());
    for (a, b) in [(0usize, 1usize), (1, 2), (0, 2)] {
        // p Aᵀ for the generator with A[a][b] = 1, A[b][a] = -1: column a gets p_b, column b gets -p_a.
        basis.push(
            p.iter()
                .map(|x| {
                    let mut o = [0.0; 3];
                    o[a] = x[b];
                    o[b] = -x[a];
                    o
                })
                .collect(),
        );
    }
    // Modified Gram–Schmidt of the constraint directions, then project v.
    let mut ortho: Vec<Cloud> = Vec::new();
    for mut b in basis {
        subtract_projections(&mut b, &ortho);
        let nb = norm(&b);
        ortho.push(scaled(&b, 1.0 / nb));
    }
    for _ in 0..2 {
        subtract_projections(&mut v, &ortho);
    }
    let nv = norm(&v);
    scaled(&v, 1.0 / nv)
}

fn exp_at(p: &[[f64; 3]], v: &[[f64; 3]], t: f64) -> Cloud {
    p.iter()
        .zip(v)
        .map(|(a, b)| {
            let mut o = [0.0; 3];
            for k in 0..3 {
                o[k] = t.cos() * a[k] + t.sin() * b[k];
            }
            o
        })
        .collect()
}

const GROUPS: [Group; 2] = [Group::O3, Group::SO3];
const KINDS: [Kind; 3] = [Kind::Riemannian, Kind::Full, Kind::Partial];

// ------------------------------------------------------------------------------------- pre-shape

#[test]
fn preshape_is_centred_unit_and_invariant() {
    let mut rng = Rng(1);
    let x = random_shape(500, 0.3, &mut rng);
    let p = preshape(&x).unwrap();
    let c: [f64; 3] = (0..3)
        .map(|k| p.iter().map(|q| q[k]).sum::<f64>())
        .collect::<Vec<_>>()
        .try_into()
        .unwrap();
    assert!(c.iter().all(|v| v.abs() < 1e-14), "centroid {c:?}");
    assert!((norm(&p) - 1.0).abs() < 1e-14);
    // Translation and scale invariance, over the whole exponent range (power-of-two prescaling).
    for s in [1e-300, 1e-150, 3.7, 1e150, 1e300] {
        let y: Cloud = x
            .iter()
            .map(|q| [s * q[0] + s * 2.0, s * q[1] - s, s * q[2] + 0.5 * s])
            .collect();
        let py = preshape(&y).unwrap();
        assert!(
            max_abs_diff(&p, &py) < 1e-14,
            "scale {s}: {}",
            max_abs_diff(&p, &py)
        );
    }
    let nz = normalization(&x).unwrap();
    let back: Cloud = p
        .iter()
        .map(|q| {
            [
                q[0] * nz.size + nz.centroid[0],
                q[1] * nz.size + nz.centroid[1],
                q[2] * nz.size + nz.centroid[2],
            ]
        })
        .collect();
    assert!(max_abs_diff(&back, &x) < 1e-13);
}

#[test]
fn bad_clouds_are_errors() {
    let mut rng = Rng(2);
    let x = random_shape(40, 0.3, &mut rng);
    assert_eq!(preshape(&[]), Err(KendallError::Empty { shape: 0 }));
    let mut bad = x.clone();
    bad[7][2] = f64::NAN;
    assert!(matches!(
        preshape(&bad),
        Err(KendallError::NonFinite {
            shape: 0,
            point: 7,
            coord: 2,
            ..
        })
    ));
    bad[7][2] = f64::INFINITY;
    assert!(matches!(
        distance(&x, &bad, Group::O3, Kind::Riemannian),
        Err(KendallError::NonFinite {
            shape: 1,
            point: 7,
            coord: 2,
            ..
        })
    ));
    // All points equal, including values whose centring leaves only rounding noise.
    for v in [0.0, 0.1, 1e-3, 12345.678] {
        let eq = vec![[v, -v, 3.0 * v]; 30];
        assert_eq!(
            preshape(&eq),
            Err(KendallError::Degenerate {
                shape: 0,
                points: 30
            }),
            "value {v}"
        );
    }
    assert_eq!(
        preshape(&[[1.0, 2.0, 3.0]]),
        Err(KendallError::Degenerate {
            shape: 0,
            points: 1
        })
    );
    assert_eq!(
        distance(&x, &x[..39], Group::O3, Kind::Riemannian),
        Err(KendallError::SizeMismatch {
            shape: 1,
            expected: 40,
            got: 39
        })
    );
    let shapes = vec![x.clone(), x.clone(), x[..10].to_vec()];
    assert_eq!(
        pairwise_distances(&shapes, Group::O3, Kind::Riemannian),
        Err(KendallError::SizeMismatch {
            shape: 2,
            expected: 40,
            got: 10
        })
    );
    assert_eq!(
        karcher_mean(&shapes, Group::O3, &MeanOptions::default()).unwrap_err(),
        KendallError::SizeMismatch {
            shape: 2,
            expected: 40,
            got: 10
        }
    );
    let none: Vec<Cloud> = Vec::new();
    assert_eq!(
        karcher_mean(&none, Group::O3, &MeanOptions::default()),
        Err(KendallError::NoShapes)
    );
    assert_eq!(
        pairwise_distances(&none, Group::O3, Kind::Full),
        Err(KendallError::NoShapes)
    );
    let opts = MeanOptions {
        tol: f64::NAN,
        ..MeanOptions::default()
    };
    assert!(matches!(
        karcher_mean(&shapes[..2], Group::O3, &opts),
        Err(KendallError::Option(sphereshape::options::OptionError {
            option: "tol",
            ..
        }))
    ));
    let mut m = [[1.0; 3]; 3];
    m[1][2] = f64::NAN;
    assert!(matches!(
        orthogonal_fit(&m, Group::SO3),
        Err(sphereshape::procrustes::ProcrustesError::NonFinite { row: 1, col: 2, .. })
    ));
    // Error messages name the offender.
    let msg = preshape(&bad).unwrap_err().to_string();
    crate::common::assert_mentions(&msg, &["point 7", "coordinate 2"]);
}

// ------------------------------------------------------------------------------------- distances

#[test]
fn distance_to_itself_is_exactly_zero() {
    let mut rng = Rng(3);
    let x = random_shape(300, 0.3, &mut rng);
    let copy = x.clone();
    for g in GROUPS {
        for k in KINDS {
            assert_eq!(distance(&x, &x, g, k).unwrap(), 0.0);
            assert_eq!(distance(&x, &copy, g, k).unwrap(), 0.0);
        }
    }
    let d = pairwise_distances(
        &[x.clone(), copy, random_shape(300, 0.3, &mut rng)],
        Group::SO3,
        Kind::Full,
    )
    .unwrap();
    assert_eq!(d[0][0], 0.0);
    assert_eq!(d[0][1], 0.0);
    assert!(d[0][2] > 0.01);
    // A moved copy is at distance 0 up to rounding.
    let y = random_similarity(&x, &mut rng);
    assert!(distance(&x, &y, Group::SO3, Kind::Riemannian).unwrap() < 1e-13);
}

#[test]
fn distance_is_symmetric_and_kinds_are_consistent() {
    let mut rng = Rng(4);
    for _ in 0..20 {
        let x = random_shape(200, 0.4, &mut rng);
        let y = random_similarity(&random_shape(200, 0.4, &mut rng), &mut rng);
        for g in GROUPS {
            let rho = distance(&x, &y, g, Kind::Riemannian).unwrap();
            let rho2 = distance(&y, &x, g, Kind::Riemannian).unwrap();
            assert!((rho - rho2).abs() < 1e-14, "{rho} vs {rho2}");
            assert!(rho > 0.0 && rho <= std::f64::consts::FRAC_PI_2);
            let full = distance(&x, &y, g, Kind::Full).unwrap();
            let partial = distance(&x, &y, g, Kind::Partial).unwrap();
            assert!((full - rho.sin()).abs() < 1e-15);
            // Partial Procrustes distance is ‖P − Q̂‖ (rotation fit without scaling).
            let p = preshape(&x).unwrap();
            let (qh, a) = aligned_preshape(&x, &y, g).unwrap();
            let chord = norm(
                &p.iter()
                    .zip(&qh)
                    .map(|(u, v)| [u[0] - v[0], u[1] - v[1], u[2] - v[2]])
                    .collect::<Vec<_>>(),
            );
            assert!((partial - chord).abs() < 1e-14, "{partial} vs {chord}");
            assert!((a.cos - dot(&p, &qh)).abs() < 1e-14);
            assert!(a.cos >= 0.0);
            // Û is orthogonal, with det +1 in SO(3).
            let r = a.rotation;
            for i in 0..3 {
                for j in 0..3 {
                    let e: f64 = (0..3).map(|k| r[i][k] * r[j][k]).sum();
                    assert!((e - if i == j { 1.0 } else { 0.0 }).abs() < 1e-14);
                }
            }
            if g == Group::SO3 {
                assert!((det3(&r) - 1.0).abs() < 1e-14);
                assert!(!a.reflection);
            } else {
                assert!((det3(&r) - if a.reflection { -1.0 } else { 1.0 }).abs() < 1e-14);
            }
        }
    }
}

#[test]
fn distance_is_invariant_under_similarities_and_reflection_only_in_o3() {
    let mut rng = Rng(5);
    for _ in 0..10 {
        let x = random_shape(400, 0.4, &mut rng);
        let y = random_shape(400, 0.4, &mut rng);
        for g in GROUPS {
            for k in KINDS {
                let d0 = distance(&x, &y, g, k).unwrap();
                let dx = distance(&random_similarity(&x, &mut rng), &y, g, k).unwrap();
                let dy = distance(&x, &random_similarity(&y, &mut rng), g, k).unwrap();
                assert!(
                    (d0 - dx).abs() < 1e-13 && (d0 - dy).abs() < 1e-13,
                    "{g:?} {k:?}: {d0} {dx} {dy}"
                );
                let dm = distance(&x, &mirror(&y), g, k).unwrap();
                match g {
                    Group::O3 => assert!((d0 - dm).abs() < 1e-13, "O3 mirror: {d0} vs {dm}"),
                    // These shapes have no mirror symmetry, so the mirror image is far in SO(3).
                    Group::SO3 => assert!((d0 - dm).abs() > 1e-3, "SO3 mirror: {d0} vs {dm}"),
                }
            }
        }
        // A shape and its mirror image: 0 in O(3), not in SO(3).
        let a = align(&x, &mirror(&x), Group::O3).unwrap();
        assert!(a.reflection && a.rho < 1e-13);
        assert!(align(&x, &mirror(&x), Group::SO3).unwrap().rho > 0.1);
    }
}

#[test]
fn triangle_inequality_on_random_triples() {
    let mut rng = Rng(6);
    for _ in 0..40 {
        let s: Vec<Cloud> = (0..3)
            .map(|_| random_similarity(&random_shape(100, 0.8, &mut rng), &mut rng))
            .collect();
        for g in GROUPS {
            for k in KINDS {
                let d = pairwise_distances(&s, g, k).unwrap();
                for (a, b, c) in [(0, 1, 2), (1, 2, 0), (2, 0, 1)] {
                    assert!(d[a][c] <= d[a][b] + d[b][c] + 1e-14, "{g:?} {k:?} {d:?}");
                }
                assert_eq!(d[0][1], d[1][0]);
            }
        }
    }
}

#[test]
fn planar_clouds_align_with_a_proper_rotation_in_so3() {
    // det(P Qᵀ) is 0 up to rounding for planar clouds, so its sign is noise; the sign must come
    // from det(V₁)·det(V₂). A planar cloud's mirror image is a rotation of it, so O(3) and SO(3)
    // distances coincide.
    let mut rng = Rng(7);
    for _ in 0..30 {
        let flat = |rng: &mut Rng| -> Cloud {
            let x: Cloud = random_shape(60, 0.5, rng)
                .into_iter()
                .map(|p| [p[0], p[1], 0.0])
                .collect();
            random_similarity(&x, rng)
        };
        let (x, y) = (flat(&mut rng), flat(&mut rng));
        let m = cross_covariance(&x, &y).unwrap();
        let fit = orthogonal_fit(&m, Group::SO3).unwrap();
        assert!(
            (det3(&fit.rotation) - 1.0).abs() < 1e-13,
            "det {}",
            det3(&fit.rotation)
        );
        assert!(fit.singular_values[2] < 1e-14);
        let a = align(&x, &y, Group::SO3).unwrap();
        let b = align(&x, &y, Group::O3).unwrap();
        assert!((a.rho - b.rho).abs() < 1e-13, "{} vs {}", a.rho, b.rho);
        assert!((det3(&a.rotation) - 1.0).abs() < 1e-13);
    }
}

// ------------------------------------------------------------------------------------- geodesic

#[test]
fn geodesic_endpoints_norm_and_arclength() {
    let mut rng = Rng(8);
    for g in GROUPS {
        let x = random_shape(300, 0.5, &mut rng);
        let y = random_similarity(&random_shape(300, 0.5, &mut rng), &mut rng);
        let geo = geodesic(&x, &y, g).unwrap();
        let p = preshape(&x).unwrap();
        let (qh, a) = aligned_preshape(&x, &y, g).unwrap();
        assert!(geo.point(0.0).unwrap() == p, "Λ(0) = P exactly");
        assert!(max_abs_diff(&geo.point(1.0).unwrap(), &qh) < 1e-14);
        assert!((geo.rho - a.rho).abs() == 0.0);
        let frames = geo.frames(11);
        assert_eq!(frames.len(), 11);
        for (i, f) in frames.iter().enumerate() {
            let t = i as f64 / 10.0;
            assert!((norm(f) - 1.0).abs() < 1e-14);
            let d0 = distance(&x, f, g, Kind::Riemannian).unwrap();
            let d1 = distance(f, &y, g, Kind::Riemannian).unwrap();
            assert!(
                (d0 - t * geo.rho).abs() < 1e-12,
                "t {t}: {d0} vs {}",
                t * geo.rho
            );
            assert!((d1 - (1.0 - t) * geo.rho).abs() < 1e-12);
        }
        // Λ(t) needs no further alignment to P: it is horizontal.
        let f = geo.point(0.3).unwrap();
        assert!((dot(&p, &f) - (0.3 * geo.rho).cos()).abs() < 1e-14);
    }
    // Constant path when Q̂ = P.
    let x = random_shape(50, 0.5, &mut rng);
    let geo = geodesic(&x, &x, Group::O3).unwrap();
    assert_eq!(geo.rho, 0.0);
    assert!(geo.point(0.7).unwrap() == preshape(&x).unwrap());
    assert!(matches!(geo.point(f64::NAN), Err(KendallError::Option(_))));
    assert_eq!(geo.frames(1).len(), 1);
    assert!(geo.frames(0).is_empty());
}

#[test]
fn log_and_exp_are_inverse_and_accurate_near_zero() {
    let mut rng = Rng(9);
    let x = random_shape(200, 0.5, &mut rng);
    let p = preshape(&x).unwrap();
    let v = horizontal_unit_tangent(&p, &mut rng);
    assert!(exp_map(&p, &vec![[0.0; 3]; p.len()]).unwrap() == p);
    assert!(log_map(&p, &p).unwrap() == vec![[0.0; 3]; p.len()]);
    for eps in [1e-14, 1e-9, 1e-6, 1e-4, 1e-3, 0.1, 1.0, 3.0] {
        let w = scaled(&v, eps);
        let q = exp_map(&p, &w).unwrap();
        assert!((norm(&q) - 1.0).abs() < 1e-14);
        let back = log_map(&p, &q).unwrap();
        let err = max_abs_diff(&back, &w) / eps;
        // Relative error: rounding of q (1e-16 absolute) over a vector of norm eps.
        assert!(err < 1e-15 / eps + 1e-13, "eps {eps}: relative error {err}");
    }
    // Shape log: its norm is ρ and exp of it is Q̂.
    let y = random_similarity(&random_shape(200, 0.5, &mut rng), &mut rng);
    for g in GROUPS {
        let l = log_aligned(&x, &y, g).unwrap();
        let (qh, a) = aligned_preshape(&x, &y, g).unwrap();
        assert!((norm(&l) - a.rho).abs() < 1e-14);
        assert!(max_abs_diff(&exp_map(&p, &l).unwrap(), &qh) < 1e-14);
    }
    // Errors.
    assert!(matches!(
        log_map(&x, &p),
        Err(KendallError::NotPreShape { shape: 0, .. })
    ));
    assert!(matches!(
        exp_map(&p, &p),
        Err(KendallError::NotTangent { shape: 1, .. })
    ));
    let antipode = scaled(&p, -1.0);
    assert!(matches!(
        log_map(&p, &antipode),
        Err(KendallError::CutLocus { .. })
    ));
}

// ------------------------------------------------------------------------------------- means

#[test]
fn mean_of_two_shapes_is_the_geodesic_midpoint() {
    let mut rng = Rng(10);
    for g in GROUPS {
        let x = random_shape(500, 0.5, &mut rng);
        let y = random_similarity(&random_shape(500, 0.5, &mut rng), &mut rng);
        let m = karcher_mean(&[x.clone(), y.clone()], g, &MeanOptions::default()).unwrap();
        assert_eq!(m.status, MeanStatus::Converged);
        assert!(m.gradient_norm <= 1e-12);
        let mid = geodesic(&x, &y, g).unwrap().point(0.5).unwrap();
        let d = distance(&m.mean, &mid, g, Kind::Riemannian).unwrap();
        assert!(d < 1e-12, "{g:?}: {d}");
        let rho = distance(&x, &y, g, Kind::Riemannian).unwrap();
        for r in &m.distances {
            assert!((r - rho / 2.0).abs() < 1e-12);
        }
        assert!((norm(&m.mean) - 1.0).abs() < 1e-14);
    }
}

#[test]
fn mean_of_moved_copies_is_the_shape() {
    let mut rng = Rng(11);
    let x = random_shape(1000, 0.5, &mut rng);
    let copies: Vec<Cloud> = (0..7).map(|_| random_similarity(&x, &mut rng)).collect();
    for g in GROUPS {
        for m in [
            karcher_mean(&copies, g, &MeanOptions::default()).unwrap(),
            procrustes_mean(&copies, g, &MeanOptions::default()).unwrap(),
        ] {
            assert_eq!(m.status, MeanStatus::Converged);
            assert!(distance(&m.mean, &x, g, Kind::Riemannian).unwrap() < 1e-12);
            assert!(m.max_distance < 1e-12);
        }
    }
}

#[test]
fn karcher_and_procrustes_means_converge_and_differ_slightly() {
    let mut rng = Rng(12);
    let shapes: Vec<Cloud> = (0..9)
        .map(|_| random_similarity(&random_shape(2000, 0.6, &mut rng), &mut rng))
        .collect();
    for g in GROUPS {
        let k = karcher_mean(&shapes, g, &MeanOptions::default()).unwrap();
        let p = procrustes_mean(&shapes, g, &MeanOptions::default()).unwrap();
        assert_eq!(
            (k.method, p.method),
            (MeanMethod::Karcher, MeanMethod::FullProcrustes)
        );
        assert_eq!(k.status, MeanStatus::Converged);
        assert_eq!(p.status, MeanStatus::Converged);
        assert!(k.gradient_norm <= 1e-12 && p.gradient_norm <= 1e-12);
        assert!(k.iterations < 50, "{} iterations", k.iterations);
        // The Karcher mean minimises Σρ², the Procrustes mean Σ sin²ρ: each wins on its own cost.
        let sq = |d: &[f64]| d.iter().map(|r| r * r).sum::<f64>();
        let ss = |d: &[f64]| d.iter().map(|r| r.sin().powi(2)).sum::<f64>();
        assert!(sq(&k.distances) <= sq(&p.distances) + 1e-15);
        assert!(ss(&p.distances) <= ss(&k.distances) + 1e-15);
        let gap = distance(&k.mean, &p.mean, g, Kind::Riemannian).unwrap();
        assert!(gap > 1e-8 && gap < 1e-2, "gap {gap}");
        // Tangent mean at the Karcher mean vanishes.
        let sum: Vec<Cloud> = shapes
            .iter()
            .map(|s| log_aligned(&k.mean, s, g).unwrap())
            .collect();
        let mut tm = vec![[0.0; 3]; k.mean.len()];
        for l in &sum {
            tm.iter_mut()
                .zip(l)
                .for_each(|(a, b)| (0..3).for_each(|c| a[c] += b[c] / 9.0));
        }
        assert!(norm(&tm) < 1e-11, "{}", norm(&tm));
    }
    // max_iter is honoured.
    let m = karcher_mean(
        &shapes,
        Group::O3,
        &MeanOptions {
            tol: 0.0,
            max_iter: 2,
        },
    )
    .unwrap();
    assert!(m.iterations <= 2 && m.status != MeanStatus::Converged);
}

// ------------------------------------------------------------------------------------- PCA

#[test]
fn pca_recovers_a_known_mode() {
    let mut rng = Rng(13);
    let base = random_shape(800, 0.5, &mut rng);
    let mu = preshape(&base).unwrap();
    let e = horizontal_unit_tangent(&mu, &mut rng);
    let ts = [-0.3, -0.2, -0.12, -0.05, 0.05, 0.12, 0.2, 0.3];
    let shapes: Vec<Cloud> = ts
        .iter()
        .map(|&t| random_similarity(&exp_at(&mu, &e, t), &mut rng))
        .collect();
    let sd = (ts.iter().map(|t| t * t).sum::<f64>() / ts.len() as f64).sqrt();
    for g in GROUPS {
        // At the true mean ...
        let pca = tangent_pca(&shapes, &mu, g).unwrap();
        assert!(pca.explained[0] > 1.0 - 1e-12, "{:?}", pca.explained);
        assert!((dot(&pca.modes[0], &e).abs() - 1.0).abs() < 1e-12);
        assert!((pca.std_devs[0] - sd).abs() < 1e-12);
        for (i, &t) in ts.iter().enumerate() {
            assert!((pca.scores[i][0].abs() - t.abs()).abs() < 1e-12);
            let s = pca
                .mode_shape(0, pca.scores[i][0] / pca.std_devs[0])
                .unwrap();
            assert!(distance(&s, &shapes[i], g, Kind::Riemannian).unwrap() < 1e-12);
        }
        // ... and at the estimated Karcher mean (the symmetric set's mean is μ).
        let m = karcher_mean(&shapes, g, &MeanOptions::default()).unwrap();
        assert!(distance(&m.mean, &mu, g, Kind::Riemannian).unwrap() < 1e-12);
        let pca = tangent_pca(&shapes, &m.mean, g).unwrap();
        assert!(pca.tangent_mean_norm < 1e-12);
        assert!(pca.explained[0] > 1.0 - 1e-12);
        assert!((pca.std_devs[0] - sd).abs() < 1e-12);
        let plus = pca.mode_shape(0, 1.0).unwrap();
        let minus = pca.mode_shape(0, -1.0).unwrap();
        assert!((distance(&plus, &minus, g, Kind::Riemannian).unwrap() - 2.0 * sd).abs() < 1e-12);
        assert!(matches!(
            pca.mode_shape(7, 1.0),
            Err(KendallError::ModeOutOfRange { mode: 7, .. })
        ));
        assert!(pca.mode_shapes(0, &[-2.0, 0.0, 2.0]).unwrap()[1] == pca.mean);
    }
}

#[test]
fn pca_variances_add_up() {
    let mut rng = Rng(14);
    let shapes: Vec<Cloud> = (0..11)
        .map(|_| random_similarity(&random_shape(300, 0.5, &mut rng), &mut rng))
        .collect();
    let m = karcher_mean(&shapes, Group::O3, &MeanOptions::default()).unwrap();
    let pca = tangent_pca(&shapes, &m.mean, Group::O3).unwrap();
    assert!(pca.modes.len() <= 10);
    assert!((pca.explained.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    // Total variance = (1/k) Σ ρᵢ² at the Karcher mean (the tangent vectors have norm ρᵢ).
    let v = m.distances.iter().map(|r| r * r).sum::<f64>() / 11.0;
    assert!((pca.total_variance - v).abs() < 1e-14);
    for w in pca.eigenvalues.windows(2) {
        assert!(w[0] >= w[1]);
    }
    for (i, a) in pca.modes.iter().enumerate() {
        for (j, b) in pca.modes.iter().enumerate() {
            assert!((dot(a, b) - if i == j { 1.0 } else { 0.0 }).abs() < 1e-10);
        }
        assert!(dot(a, &pca.mean).abs() < 1e-13);
    }
    assert!(matches!(
        tangent_pca(&shapes, &shapes[0][..5], Group::O3),
        Err(KendallError::SizeMismatch { shape: 11, .. })
    ));
}

#[test]
fn outputs_serialize_to_json() {
    let mut rng = Rng(15);
    let shapes: Vec<Cloud> = (0..3).map(|_| random_shape(20, 0.5, &mut rng)).collect();
    let m = karcher_mean(&shapes, Group::SO3, &MeanOptions::default()).unwrap();
    let j = serde_json::to_string(&m).unwrap();
    assert!(
        j.contains("\"group\":\"so3\"") && j.contains("\"method\":\"karcher\""),
        "{j}"
    );
    let pca = tangent_pca(&shapes, &m.mean, Group::SO3).unwrap();
    assert!(serde_json::to_string(&pca).unwrap().contains("explained"));
    let a = align(&shapes[0], &shapes[1], Group::O3).unwrap();
    assert!(serde_json::to_string(&a)
        .unwrap()
        .contains("\"group\":\"o3\""));
    let g = geodesic(&shapes[0], &shapes[1], Group::O3).unwrap();
    assert!(serde_json::to_string(&g).unwrap().contains("direction"));
    let o: MeanOptions =
        serde_json::from_str(&serde_json::to_string(&MeanOptions::default()).unwrap()).unwrap();
    assert_eq!(o, MeanOptions::default());
}

// ------------------------------------------------------------------------------------- cross-check

struct Npy {
    shape: Vec<usize>,
    data: Vec<f64>,
}

fn load(dir: &Path, name: &str) -> Npy {
    let path = dir.join(format!("{name}.npy"));
    let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let npy = npyz::NpyFile::new(&bytes[..]).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let shape = npy.shape().iter().map(|&s| s as usize).collect();
    let data = npy
        .into_vec::<f64>()
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    Npy { shape, data }
}

impl Npy {
    fn clouds(&self) -> Vec<Cloud> {
        let (m, n) = match self.shape[..] {
            [m, n, 3] => (m, n),
            [n, 3] => (1, n),
            _ => panic!("not a cloud array: {:?}", self.shape),
        };
        (0..m)
            .map(|i| {
                (0..n)
                    .map(|j| {
                        let o = 3 * (i * n + j);
                        [self.data[o], self.data[o + 1], self.data[o + 2]]
                    })
                    .collect()
            })
            .collect()
    }
    fn cloud(&self) -> Cloud {
        self.clouds().remove(0)
    }
}

fn reference_dir() -> Option<PathBuf> {
    let dir = std::env::var_os("SPHERESHAPE_KENDALL_REFERENCE")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("validation/out/kendall"));
    if dir.join("n50").join("clouds.npy").exists() {
        return Some(dir);
    }
    if std::env::var("SPHERESHAPE_REQUIRE_REFERENCE").as_deref() == Ok("1") {
        panic!(
            "reference folder {} missing: run validation/kendall_reference.py first",
            dir.display()
        );
    }
    eprintln!("SKIPPED: run validation/kendall_reference.py first");
    None
}

fn group_name(g: Group) -> &'static str {
    match g {
        Group::O3 => "O3",
        Group::SO3 => "SO3",
    }
}

/// Coordinates of mean `b` aligned onto mean `a` (means are defined up to rotation).
fn aligned_gap(a: &[[f64; 3]], b: &[[f64; 3]], g: Group) -> f64 {
    max_abs_diff(a, &aligned_preshape(a, b, g).unwrap().0)
}

#[test]
fn cross_check_against_python_references() {
    let Some(root) = reference_dir() else { return };
    for case in ["n50", "n40962"] {
        let dir = root.join(case);
        let clouds = load(&dir, "clouds").clouds();
        let m = clouds.len();
        let k = 11;
        let mut report: Vec<(String, f64, f64)> = Vec::new();
        let mut check = |what: String, err: f64, tol: f64| {
            assert!(err <= tol, "{case} {what}: {err:e} > {tol:e}");
            report.push((what, err, tol));
        };

        let ps = load(&dir, "preshapes").clouds();
        let e = clouds
            .iter()
            .zip(&ps)
            .map(|(c, p)| max_abs_diff(&preshape(c).unwrap(), p))
            .fold(0.0, f64::max);
        check("pre-shapes (numpy), max abs".into(), e, 1e-14);

        for g in GROUPS {
            let refd = load(&dir, &format!("dist_{}", group_name(g)));
            for (ki, kind) in KINDS.iter().enumerate() {
                let d = pairwise_distances(&clouds, g, *kind).unwrap();
                let reference = &refd.data[ki * m * m..(ki + 1) * m * m];
                let e = d
                    .iter()
                    .flatten()
                    .zip(reference)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0f64, f64::max);
                check(
                    format!("{g:?} {kind:?} distances (numpy), max abs"),
                    e,
                    1e-12,
                );
            }
        }
        let disp = load(&dir, "scipy_disparity");
        let e = (0..m)
            .map(|j| {
                (distance(&clouds[0], &clouds[j], Group::O3, Kind::Full)
                    .unwrap()
                    .powi(2)
                    - disp.data[j])
                    .abs()
            })
            .fold(0.0, f64::max);
        check(
            "O3 sin²ρ vs scipy.spatial.procrustes disparity, max abs".into(),
            e,
            1e-12,
        );

        let ts = load(&dir, "geodesic_t").data;
        for g in GROUPS {
            for j in [1, m - 1] {
                let refg = load(&dir, &format!("geodesic_{}_{j}", group_name(g))).clouds();
                let geo = geodesic(&clouds[0], &clouds[j], g).unwrap();
                let e = ts
                    .iter()
                    .zip(&refg)
                    .map(|(&t, r)| max_abs_diff(&geo.point(t).unwrap(), r))
                    .fold(0.0, f64::max);
                check(format!("{g:?} geodesic 0→{j} (numpy), max abs"), e, 1e-12);
            }
            let l = log_aligned(&clouds[0], &clouds[1], g).unwrap();
            let e = max_abs_diff(&l, &load(&dir, &format!("log_{}", group_name(g))).cloud());
            check(format!("{g:?} log (numpy), max abs"), e, 1e-12);
        }

        for g in GROUPS {
            let gn = group_name(g);
            let km = karcher_mean(&clouds[..k], g, &MeanOptions::default()).unwrap();
            assert_eq!(km.status, MeanStatus::Converged);
            let refm = load(&dir, &format!("karcher_{gn}")).cloud();
            check(
                format!("{g:?} Karcher mean (numpy), max abs after alignment"),
                aligned_gap(&km.mean, &refm, g),
                1e-9,
            );
            let refr = load(&dir, &format!("karcher_{gn}_rho")).data;
            let e = km
                .distances
                .iter()
                .zip(&refr)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            check(
                format!("{g:?} Karcher ρᵢ to mean (numpy), max abs"),
                e,
                1e-9,
            );
            let pm = procrustes_mean(&clouds[..k], g, &MeanOptions::default()).unwrap();
            let refp = load(&dir, &format!("gpa_{gn}")).cloud();
            check(
                format!("{g:?} Procrustes mean (numpy), max abs after alignment"),
                aligned_gap(&pm.mean, &refp, g),
                1e-9,
            );

            // PCA at the numpy mean, so that frames coincide; modes compared up to sign.
            let pca = tangent_pca(&clouds[..k], &refm, g).unwrap();
            let lam = load(&dir, &format!("pca_{gn}_eigenvalues")).data;
            let modes = load(&dir, &format!("pca_{gn}_modes")).clouds();
            assert_eq!(pca.eigenvalues.len(), lam.len());
            let e = pca
                .eigenvalues
                .iter()
                .zip(&lam)
                .map(|(a, b)| (a - b).abs() / lam[0])
                .fold(0.0, f64::max);
            check(
                format!("{g:?} PCA eigenvalues (numpy SVD route), max abs / λ₁"),
                e,
                1e-10,
            );
            let mut e = 0.0f64;
            for (j, (a, b)) in pca.modes.iter().zip(&modes).enumerate() {
                // A mode is determined to ~1e-16 λ₁ / gap; compare only well-separated ones.
                let gap = [
                    j.checked_sub(1).map(|i| lam[i] - lam[j]),
                    lam.get(j + 1).map(|l| lam[j] - l),
                ]
                .into_iter()
                .flatten()
                .fold(f64::INFINITY, f64::min);
                if gap > 1e-3 * lam[0] {
                    let s = dot(a, b).signum();
                    e = e.max(max_abs_diff(a, &scaled(b, s)));
                }
            }
            check(
                format!("{g:?} PCA modes (numpy SVD route), max abs up to sign"),
                e,
                1e-9,
            );
        }

        if dir.join("geomstats_dist_SO3.npy").exists() {
            let gd = load(&dir, "geomstats_dist_SO3").data;
            let e = (0..m)
                .map(|j| {
                    (distance(&clouds[0], &clouds[j], Group::SO3, Kind::Riemannian).unwrap()
                        - gd[j])
                        .abs()
                })
                .fold(0.0, f64::max);
            check("SO3 distances (geomstats), max abs".into(), e, 1e-12);
            let gg = load(&dir, "geomstats_geodesic_SO3_1").clouds();
            let geo = geodesic(&clouds[0], &clouds[1], Group::SO3).unwrap();
            let e = ts
                .iter()
                .zip(&gg)
                .map(|(&t, r)| max_abs_diff(&geo.point(t).unwrap(), r))
                .fold(0.0, f64::max);
            check("SO3 geodesic (geomstats), max abs".into(), e, 1e-12);
            let gm = load(&dir, "geomstats_karcher_SO3").cloud();
            let km = karcher_mean(&clouds[..k], Group::SO3, &MeanOptions::default()).unwrap();
            check(
                "SO3 Karcher mean (geomstats), max abs after alignment".into(),
                aligned_gap(&km.mean, &gm, Group::SO3),
                1e-9,
            );
        }

        // Tiny distances: exact ρ by construction (Q = exp_P(ρv), v horizontal).
        let base = load(&dir, "tiny_base").cloud();
        let tiny = load(&dir, "tiny_clouds").clouds();
        let rho = load(&dir, "tiny_rho").data;
        let np_acos = load(&dir, "tiny_rho_numpy_arccos").data;
        let np_atan = load(&dir, "tiny_rho_numpy_atan2").data;
        let mut worst = 0.0f64;
        eprintln!("{case} tiny ρ: exact | rel. err. Rust atan2 (O3, SO3) | numpy atan2 | Rust arccos(c) | numpy arccos(tr Σ)");
        for (i, q) in tiny.iter().enumerate() {
            let mut rel = [0.0; 2];
            for (gi, g) in GROUPS.into_iter().enumerate() {
                let d = distance(&base, q, g, Kind::Riemannian).unwrap();
                rel[gi] = (d - rho[i]).abs() / rho[i];
            }
            let acos = align(&base, q, Group::O3)
                .unwrap()
                .cos
                .clamp(-1.0, 1.0)
                .acos();
            let acos_rel = (acos - rho[i]).abs() / rho[i];
            eprintln!(
                "  {:9.3e} | {:9.2e} {:9.2e} | {:9.2e} | {:9.2e} | {:9.2e}",
                rho[i],
                rel[0],
                rel[1],
                (np_atan[i] - rho[i]).abs() / rho[i],
                acos_rel,
                (np_acos[i] - rho[i]).abs() / rho[i]
            );
            worst = worst.max(rel[0]).max(rel[1]);
            if rho[i] <= 1e-8 {
                // The arccos form cannot resolve these: c rounds to 1 or to one ulp below it.
                assert!(
                    acos_rel > 1e-2,
                    "arccos unexpectedly accurate at ρ = {}: {acos_rel}",
                    rho[i]
                );
            }
        }
        check(
            "tiny ρ (1e-9..1e-3) vs exact, max relative".into(),
            worst,
            1e-5,
        );

        eprintln!("{case}: agreement (error ≤ tolerance)");
        for (what, err, tol) in &report {
            eprintln!("  {what}: {err:.2e} ≤ {tol:.0e}");
        }
    }
}
