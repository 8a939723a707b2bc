//! Tests of the elastic stage through its entry points: the SRNF distance against a closed form,
//! the H² geodesic between a shape and its scaled and translated copy (the constant path), the
//! symmetry of both distances, the H² mean of two shapes against the geodesic's midpoint, the
//! metric dispatch of [`distance_matrix`] against the direct functions, and the options' JSON
//! round trips. Small meshes (the octahedron, the icosphere of level 1 deformed, 42 vertices),
//! so every test takes well under a second in release.

use sphereshape::elastic::{
    distance_matrix, h2_geodesic, h2_geodesic_stats, h2_mean, path_energy, srnf_distance,
    srnf_distance_matrix, Coefficients, ElasticError, GeodesicOptions, MeanOptions, Metric, Preset,
    StopReason,
};
use sphereshape::kendall::{pairwise_distances, Kind};
use sphereshape::procrustes::Group;
use sphereshape::progress::Silent;

type V3 = [f64; 3];

/// The icosphere of level 1 (42 vertices, 80 faces) deformed by a smooth bump of amplitude
/// `amp` along `dir`, stretched by `stretch` in x: shapes with no symmetry, every face of
/// positive area.
fn blob(amp: f64, dir: V3, stretch: f64) -> (Vec<V3>, Vec<[u32; 3]>) {
    let k = sphereshape::sphere::icosphere(1).unwrap();
    let v = k
        .positions()
        .iter()
        .map(|p| {
            let c = p[0] * dir[0] + p[1] * dir[1] + p[2] * dir[2];
            let r = 1.0 + amp * c * c + 0.1 * (2.0 * p[1]).sin();
            [stretch * r * p[0], r * p[1], 0.8 * r * p[2]]
        })
        .collect();
    (v, k.faces().to_vec())
}

/// Small solves: shapes as given (no reparametrization), 5 frames.
fn small() -> GeodesicOptions {
    GeodesicOptions {
        frames: 5,
        reparametrize: false,
        ..Default::default()
    }
}

fn max_abs_diff(a: &[V3], b: &[V3]) -> f64 {
    a.iter()
        .zip(b)
        .flat_map(|(x, y)| (0..3).map(move |d| (x[d] - y[d]).abs()))
        .fold(0.0, f64::max)
}

#[test]
fn srnf_distance_of_a_stretched_octahedron_is_the_closed_form() {
    // Closed form. Stretching by L = diag(s, 1, 1) maps each face's area normal n to
    // cof(L) n = (n_x, s n_y, s n_z), so face (sx, sy, sz) has n_A = (sx, sy, sz)/2 (|n_A| =
    // √3/2) and n_B = (sx, s sy, s sz)/2 (|n_B| = √(1 + 2s²)/2). With q = n/√|n| and the fields
    // scaled to unit norm (Σ|q|² is the area: 4√3 and 4√(1 + 2s²)), every face contributes the
    // same q̂_A·q̂_B, and the sum is c = (1 + 2s)/√(3(1 + 2s²)), the cosine of (1, 1, 1) and
    // (1, s, s). The optimal rotation is the identity: M = Σ q̂_A q̂_Bᵀ sums the eight sign
    // patterns, whose off-diagonal terms cancel, leaving a positive diagonal, whose best
    // orthogonal fit is I in SO(3) and in O(3). So d = ‖q̂_A − q̂_B‖ = √(2 − 2c).
    let (a, f) = crate::common::octahedron();
    for s in [0.5, 2.0, 3.0] {
        let b: Vec<V3> = a.iter().map(|p| [s * p[0], p[1], p[2]]).collect();
        let c = (1.0 + 2.0 * s) / (3.0 * (1.0 + 2.0 * s * s)).sqrt();
        let want = (2.0 - 2.0 * c).sqrt();
        for group in [Group::SO3, Group::O3] {
            let d = srnf_distance(&a, &b, &f, group).unwrap();
            assert!(
                (d.distance - want).abs() < 1e-14,
                "s = {s}, {group}: {} against the closed form {want}",
                d.distance
            );
            for (r, row) in d.rotation.iter().enumerate() {
                for (c, x) in row.iter().enumerate() {
                    let id = if r == c { 1.0 } else { 0.0 };
                    assert!((x - id).abs() < 1e-14, "s = {s}: rotation {:?}", d.rotation);
                }
            }
        }
    }
    // Scale and translation: unit-area fields of a scaled copy are the same field, and the
    // normals do not see a translation.
    let b: Vec<V3> = a
        .iter()
        .map(|p| [2.5 * p[0] + 1.0, 2.5 * p[1] - 3.0, 2.5 * p[2] + 0.5])
        .collect();
    let d = srnf_distance(&a, &b, &f, Group::SO3).unwrap().distance;
    assert!(d < 1e-14, "scaled and translated copy: {d}");
}

#[test]
fn h2_geodesic_to_a_scaled_translated_copy_is_the_constant_path() {
    // Both endpoints are centred and scaled to unit area, so a copy scaled by 3 and translated
    // is the same endpoint: the geodesic is the constant path at A's unit-area shape, of energy
    // 0. The straight line is that path already; the solve moves it by rounding only (its
    // energy ~1e-30) until no step decreases it.
    let (a, f) = blob(0.3, [0.6, 0.8, 0.0], 1.3);
    let b: Vec<V3> = a
        .iter()
        .map(|p| [3.0 * p[0] + 2.0, 3.0 * p[1] - 1.0, 3.0 * p[2] + 4.0])
        .collect();
    let g = h2_geodesic(&a, &b, &f, &small()).unwrap();
    assert_eq!(g.frames.len(), 5);
    assert!(g.energy < 1e-24, "energy {}", g.energy);
    assert_eq!(g.distance, g.energy.max(0.0).sqrt());
    for (i, q) in g.frames.iter().enumerate() {
        let e = max_abs_diff(q, &g.frames[0]);
        assert!(e < 1e-14, "frame {i} is {e} from A");
    }
    let area: f64 = f
        .iter()
        .map(|t| {
            let [i, j, k] = t.map(|v| v as usize);
            let (p, q, r) = (g.frames[0][i], g.frames[0][j], g.frames[0][k]);
            let u = [q[0] - p[0], q[1] - p[1], q[2] - p[2]];
            let w = [r[0] - p[0], r[1] - p[1], r[2] - p[2]];
            let c = [
                u[1] * w[2] - u[2] * w[1],
                u[2] * w[0] - u[0] * w[2],
                u[0] * w[1] - u[1] * w[0],
            ];
            0.5 * (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt()
        })
        .sum();
    assert!((area - 1.0).abs() < 1e-13, "frame 0's area {area}");
    for r in 0..3 {
        for c in 0..3 {
            let id = if r == c { 1.0 } else { 0.0 };
            assert!((g.rotation[r][c] - id).abs() < 1e-12, "{:?}", g.rotation);
        }
    }
}

#[test]
fn h2_geodesic_lowers_the_straight_line_and_reports_its_own_path() {
    let (a, f) = blob(0.0, [1.0, 0.0, 0.0], 1.0);
    let (b, _) = blob(0.6, [0.0, 0.6, 0.8], 1.4);
    let o = small();
    let g = h2_geodesic(&a, &b, &f, &o).unwrap();
    assert!(g.converged, "{:?}", g.stages);
    assert!(g.stages.iter().all(|s| s.stop != StopReason::MaxIterations));
    // Monotone descent from the straight line (every accepted step passes Armijo's test).
    assert!(
        g.energy < g.linear_energy,
        "{} against {}",
        g.energy,
        g.linear_energy
    );
    assert!(g.energy > 0.0);
    for s in &g.stages {
        assert!(s.energy <= s.energy_start, "{s:?}");
    }
    // The reported energy is the path energy of the frames it returns.
    let n = a.len();
    let e = path_energy(&g.frames.concat(), n, &f, &o.coefficients, None, None);
    assert_eq!(e, g.energy);
    assert_eq!(g.distance, g.energy.sqrt());
    // The step terms add up to the energy; a geodesic has constant speed, so they are about
    // equal.
    assert_eq!(g.step_energies.len(), 4);
    let sum: f64 = g.step_energies.iter().sum();
    assert!(
        (sum - g.energy).abs() < 1e-12 * g.energy,
        "{sum} against {}",
        g.energy
    );
    let (lo, hi) = g
        .step_energies
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(l, h), &x| (l.min(x), h.max(x)));
    assert!(hi / lo < 1.01, "steps {:?}", g.step_energies);
    // Endpoints: A at unit area, and the rotation orthogonal.
    let r = g.rotation;
    for i in 0..3 {
        for j in 0..3 {
            let d: f64 = (0..3).map(|k| r[i][k] * r[j][k]).sum();
            let id = if i == j { 1.0 } else { 0.0 };
            assert!((d - id).abs() < 1e-12);
        }
    }
}

#[test]
fn elastic_distances_are_symmetric() {
    let (a, f) = blob(0.0, [1.0, 0.0, 0.0], 1.0);
    let (b, _) = blob(0.6, [0.0, 0.6, 0.8], 1.4);
    // SRNF: min_R ‖q̂_A − R q̂_B‖ = min_R ‖Rᵀ q̂_A − q̂_B‖, the same fit transposed.
    for group in [Group::SO3, Group::O3] {
        let ab = srnf_distance(&a, &b, &f, group).unwrap().distance;
        let ba = srnf_distance(&b, &a, &f, group).unwrap().distance;
        assert!(ab > 0.01);
        assert!((ab - ba).abs() < 1e-14, "{group}: {ab} against {ba}");
    }
    // H²: the energy is the same along a path and its reverse, and the energy, its gradient and
    // the preconditioner do not see the rotation that aligns the endpoints, so the solve from B
    // to A is the mirror image of the solve from A to B in exact arithmetic: the distances
    // agree to rounding, amplified by the iterations.
    let o = GeodesicOptions {
        tolerance: 1e-10,
        ..small()
    };
    let ab = h2_geodesic(&a, &b, &f, &o).unwrap();
    let ba = h2_geodesic(&b, &a, &f, &o).unwrap();
    let rel = (ab.distance - ba.distance).abs() / ab.distance;
    assert!(
        rel < 1e-10,
        "{} against {} ({rel:e})",
        ab.distance,
        ba.distance
    );
    // The same in the matrix, which solves i < j only and mirrors it.
    let m = distance_matrix(&[&a, &b], Some(&f), Metric::H2, Group::O3, &o).unwrap();
    assert_eq!(m[0][1], m[1][0]);
    assert_eq!(m[0][0], 0.0);
}

#[test]
fn h2_mean_of_two_shapes_is_the_geodesic_midpoint() {
    // The inductive mean of two shapes is the point at t = 1/2 of the geodesic from the first
    // (at unit area) to the second: with T = 5 the geodesic has 2⌈4/2⌉ + 1 = 5 shapes and the
    // mean is its frame 2, reached by the same solve (the first member at unit area again is A
    // to rounding). Its H² distances to both members are half the geodesic's length (each half
    // of a geodesic is a geodesic), up to the discretization: a half solved with 5 shapes
    // against 2 steps of the whole path (0.06 % apart on these shapes).
    let (a, f) = blob(0.0, [1.0, 0.0, 0.0], 1.0);
    let (b, _) = blob(0.5, [0.0, 0.6, 0.8], 1.3);
    let geodesic = small();
    let g = h2_geodesic(&a, &b, &f, &geodesic).unwrap();
    let m = h2_mean(
        &[&a, &b],
        &f,
        &MeanOptions {
            geodesic,
            frechet: true,
        },
    )
    .unwrap();
    assert!(m.converged);
    assert_eq!(m.step_energies.len(), 1);
    let e = max_abs_diff(&m.mean, &g.frames[2]);
    assert!(e < 1e-12, "mean is {e} from the geodesic's midpoint");
    assert!((m.step_energies[0] - g.energy).abs() < 1e-12 * g.energy);
    let d = m.distances.as_ref().unwrap();
    assert_eq!(d.len(), 2);
    for (i, x) in d.iter().enumerate() {
        let rel = (x - 0.5 * g.distance).abs() / g.distance;
        assert!(rel < 2e-3, "member {i}: {x} against {} / 2", g.distance);
    }
    let frechet = m.frechet.unwrap();
    assert!((frechet - d.iter().map(|x| x * x).sum::<f64>()).abs() < 1e-15);
}

#[test]
fn metric_dispatch_gives_the_direct_functions_numbers() {
    let shapes: Vec<Vec<V3>> = [
        (0.0, [1.0, 0.0, 0.0], 1.0),
        (0.5, [0.0, 0.6, 0.8], 1.3),
        (0.4, [0.8, 0.0, 0.6], 0.9),
    ]
    .iter()
    .map(|&(amp, dir, s)| blob(amp, dir, s).0)
    .collect();
    let f = blob(0.0, [1.0, 0.0, 0.0], 1.0).1;
    let o = small();
    for group in [Group::O3, Group::SO3] {
        let k = distance_matrix(&shapes, None, Metric::Kendall, group, &o).unwrap();
        assert_eq!(
            k,
            pairwise_distances(&shapes, group, Kind::Riemannian).unwrap()
        );
        let s = distance_matrix(&shapes, Some(&f), Metric::Srnf, group, &o).unwrap();
        assert_eq!(s, srnf_distance_matrix(&shapes, &f, group).unwrap());
        for i in 0..3 {
            for j in 0..3 {
                if i != j {
                    let d = srnf_distance(&shapes[i], &shapes[j], &f, group).unwrap();
                    assert!((s[i][j] - d.distance).abs() < 1e-12, "{i} {j}");
                }
            }
        }
    }
    // h2: the options' group replaced by the matrix's; each entry is that pair's solve.
    let m = distance_matrix(&shapes, Some(&f), Metric::H2, Group::SO3, &o).unwrap();
    let so3 = GeodesicOptions {
        group: Group::SO3,
        ..o
    };
    for i in 0..3 {
        assert_eq!(m[i][i], 0.0);
        for j in i + 1..3 {
            let g = h2_geodesic(&shapes[i], &shapes[j], &f, &so3).unwrap();
            assert_eq!(m[i][j], g.distance, "{i} {j}");
            assert_eq!(m[j][i], g.distance);
        }
    }
    // The stats entry point runs the same solve.
    let st = h2_geodesic_stats(&shapes[0], &shapes[1], &f, &so3, &Silent).unwrap();
    assert_eq!(st.report.metric, Metric::H2);
    assert_eq!(st.report.h2.as_ref().unwrap().distance, m[0][1]);
    // The elastic metrics need faces.
    assert_eq!(
        distance_matrix(&shapes, None, Metric::Srnf, Group::O3, &o),
        Err(ElasticError::NoFaces)
    );
}

#[test]
fn elastic_options_round_trip_through_json() {
    let g = GeodesicOptions {
        coefficients: Preset::Bend.coefficients(),
        frames: 7,
        group: Group::SO3,
        tolerance: 1e-9,
        window: 4,
        max_iterations: 77,
        reparametrize: false,
    };
    let text = serde_json::to_string(&g).unwrap();
    assert_eq!(serde_json::from_str::<GeodesicOptions>(&text).unwrap(), g);
    assert_eq!(
        serde_json::from_str::<GeodesicOptions>("{}").unwrap(),
        GeodesicOptions::default()
    );
    let m = MeanOptions {
        geodesic: g,
        frechet: false,
    };
    let text = serde_json::to_string(&m).unwrap();
    assert_eq!(serde_json::from_str::<MeanOptions>(&text).unwrap(), m);
    // A nested subset: the other fields at the defaults.
    let m: MeanOptions = serde_json::from_str(r#"{"geodesic": {"frames": 3}}"#).unwrap();
    assert_eq!(m.geodesic.frames, 3);
    assert_eq!(m.frechet, MeanOptions::default().frechet);
    assert_eq!(
        m.geodesic.coefficients,
        GeodesicOptions::default().coefficients
    );
    // Coefficients: the object written, read back; a preset's name, the text form, six
    // numbers and a subset of the names read too.
    let c = Coefficients::from_array([0.5, 1.0, 2.0, 3.0, 4.0, 0.25]);
    let text = serde_json::to_string(&c).unwrap();
    assert_eq!(
        text,
        r#"{"a0":0.5,"a1":1.0,"b1":2.0,"c1":3.0,"d1":4.0,"a2":0.25}"#
    );
    assert_eq!(serde_json::from_str::<Coefficients>(&text).unwrap(), c);
    let read = |s: &str| serde_json::from_str::<Coefficients>(s);
    assert_eq!(read(r#""bend""#).unwrap(), Preset::Bend.coefficients());
    assert_eq!(read(r#""0.5,1,2,3,4,0.25""#).unwrap(), c);
    assert_eq!(read("[0.5, 1, 2, 3, 4, 0.25]").unwrap(), c);
    let sub = read(r#"{"a2": 1.0}"#).unwrap();
    let want = Coefficients {
        a2: 1.0,
        ..Default::default()
    };
    assert_eq!(sub, want);
    let o: GeodesicOptions = serde_json::from_str(r#"{"coefficients": "h1"}"#).unwrap();
    assert_eq!(o.coefficients, Preset::H1.coefficients());
    // Unknown names, wrong lengths and values out of range are errors, naming what is wrong.
    for (bad, says) in [
        (r#"{"frame": 3}"#, "frame"),
        (r#"{"coefficients": {"a3": 1}}"#, "a3"),
        (r#"{"coefficients": [1, 2, 3]}"#, "six numbers"),
        (r#"{"coefficients": [1, 2, 3, 4, 5, 6, 7]}"#, "six numbers"),
        (r#"{"coefficients": {"a0": 0}}"#, "a0 > 0"),
        (r#"{"coefficients": "stiff"}"#, "stiff"),
        (r#"{"group": "so2"}"#, "so2"),
    ] {
        let e = serde_json::from_str::<GeodesicOptions>(bad).unwrap_err();
        assert!(e.to_string().contains(says), "{bad}: {e}");
    }
    assert!(serde_json::from_str::<MeanOptions>(r#"{"frechet": true, "x": 1}"#).is_err());
    // Ranges the types do not express are validate's.
    for bad in [
        GeodesicOptions {
            frames: 1,
            ..Default::default()
        },
        GeodesicOptions {
            tolerance: 0.0,
            ..Default::default()
        },
        GeodesicOptions {
            window: 0,
            ..Default::default()
        },
    ] {
        assert!(matches!(bad.validate(), Err(ElasticError::Option(_))));
        let m = MeanOptions {
            geodesic: bad,
            ..Default::default()
        };
        assert!(m.validate().is_err());
    }
    assert!(GeodesicOptions::default().validate().is_ok());
    assert!(Coefficients::from_array([1.0, -1.0, 0.0, 0.0, 0.0, 0.0])
        .validate()
        .is_err());
}
