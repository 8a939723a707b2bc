//! Property tests (proptest) on random closed genus-0 surfaces.
//!
//! A surface is the convex hull of random points on the unit sphere (every point is a hull
//! vertex, so the hull's faces, oriented outward, are a triangulation of the sphere by those
//! points), each vertex then moved along its ray to radius `exp(f(p̂))` for a smooth random
//! field `f`, a few vertices pushed out to thin spikes, and optionally near-degenerate triangles
//! from points placed next to an edge's midpoint or to another point. Moving vertices along
//! their rays multiplies `det[a, b, c]` of every face by the positive product of the radii, so
//! every face keeps its orientation about the origin: the surface stays star-shaped and
//! embedded, and the hull points themselves are a bijective spherical map of it (the truth the
//! remesh and alignment properties use).
//!
//! Properties: decimation replays exactly (and its record round-trips); param is bijective (no
//! face flipped by the exact predicate, cover degree 1, recomputed here); remesh puts every K
//! point in a face that contains it (exact predicate); alignment recovers a random rotation to
//! 0.05°; Kendall's distance is symmetric, zero on similar copies, and invariant to rotation,
//! scale and translation of either input. Case counts are set per property (below): the whole
//! file takes about 11 s in release on 2 cores; proptest shrinks a failure to the smallest point
//! set, field and spike list that still fail.

use proptest::prelude::*;
use proptest::test_runner::Config;
use sphereshape::decimate::{decimate, DecimateOptions, ProgressiveMesh};
use sphereshape::kendall::{distance, Kind};
use sphereshape::mesh::Mesh;
use sphereshape::param::{parametrize, ParamOptions};
use sphereshape::procrustes::Group;
use sphereshape::remesh::{remesh, NormalSource, ParametrizedSurface};
use sphereshape::sphere::rotation::{mat_vec, quaternion_to_matrix, rotation_distance, Mat3};
use sphereshape::sphere::{orientation, signed_area};
use std::f64::consts::PI;

// ------------------------------------------------------------------------------------------
// Random surfaces

/// A unit vector from two numbers in [0, 1): uniform on the sphere (z uniform, angle uniform).
fn unit(u: f64, v: f64) -> [f64; 3] {
    let z = 2.0 * u - 1.0;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let t = 2.0 * PI * v;
    [r * t.cos(), r * t.sin(), z]
}

fn normalize(p: [f64; 3]) -> [f64; 3] {
    let n = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
    [p[0] / n, p[1] / n, p[2] / n]
}

fn coord(p: [f64; 3]) -> robust::Coord3D<f64> {
    robust::Coord3D {
        x: p[0],
        y: p[1],
        z: p[2],
    }
}

/// `orient3d(a, b, c, d)`: positive when `d` is on the inner side of the outward
/// counter-clockwise triangle (a, b, c) (exact, Shewchuk's adaptive predicate).
fn orient(a: [f64; 3], b: [f64; 3], c: [f64; 3], d: [f64; 3]) -> f64 {
    robust::orient3d(coord(a), coord(b), coord(c), coord(d))
}

/// Outward-oriented faces of the convex hull of `points` (incremental construction with the
/// exact predicate, O(n²)), or `None` when four points are coplanar or a point is not a hull
/// vertex (degenerate input, rejected by the strategy).
fn convex_hull(points: &[[f64; 3]]) -> Option<Vec<[u32; 3]>> {
    let n = points.len();
    if n < 4 {
        return None;
    }
    let p = |i: u32| points[i as usize];
    let (a, b, c, d) = (0u32, 1u32, 2u32, 3u32);
    let o = orient(p(a), p(b), p(c), p(d));
    if o == 0.0 {
        return None;
    }
    // (a, b, c) with d on its inner side, then the other three faces consistently.
    let mut faces: Vec<[u32; 3]> = if o > 0.0 {
        vec![[a, b, c], [a, d, b], [b, d, c], [c, d, a]]
    } else {
        vec![[a, c, b], [a, b, d], [b, c, d], [c, a, d]]
    };
    for i in 4..n as u32 {
        let q = p(i);
        let mut visible = vec![false; faces.len()];
        for (k, f) in faces.iter().enumerate() {
            let s = orient(p(f[0]), p(f[1]), p(f[2]), q);
            if s == 0.0 {
                return None;
            }
            visible[k] = s < 0.0;
        }
        if !visible.iter().any(|&v| v) {
            return None;
        }
        // Horizon: directed edges of visible faces whose twin is on a hidden face.
        let mut hidden_edges = std::collections::HashSet::new();
        for (k, f) in faces.iter().enumerate() {
            if !visible[k] {
                for e in 0..3 {
                    hidden_edges.insert((f[e], f[(e + 1) % 3]));
                }
            }
        }
        let mut next = Vec::with_capacity(faces.len() + 2);
        let mut added = Vec::new();
        for (k, f) in faces.iter().enumerate() {
            if visible[k] {
                for e in 0..3 {
                    let (u, v) = (f[e], f[(e + 1) % 3]);
                    if hidden_edges.contains(&(v, u)) {
                        added.push([u, v, i]);
                    }
                }
            } else {
                next.push(*f);
            }
        }
        next.extend(added);
        faces = next;
    }
    // Every point must be a hull vertex: points on the sphere always are, up to ties.
    let mut used = vec![false; n];
    for f in &faces {
        for &v in f {
            used[v as usize] = true;
        }
    }
    used.iter().all(|&u| u).then_some(faces)
}

/// A smooth random field on the sphere: a sum of `a sin(ω·p + φ)` terms with low frequencies.
#[derive(Debug, Clone)]
struct Field(Vec<([f64; 3], f64, f64)>);

impl Field {
    fn at(&self, p: [f64; 3]) -> f64 {
        self.0
            .iter()
            .map(|(w, a, phase)| a * (w[0] * p[0] + w[1] * p[1] + w[2] * p[2] + phase).sin())
            .sum()
    }
}

fn field(max_terms: usize, max_amplitude: f64) -> impl Strategy<Value = Field> {
    prop::collection::vec(
        (
            [-3.0..3.0f64, -3.0..3.0f64, -3.0..3.0f64],
            0.0..max_amplitude,
            0.0..(2.0 * PI),
        ),
        1..=max_terms,
    )
    .prop_map(Field)
}

/// One random surface: the hull points on the sphere (its bijective map) and the displaced
/// surface (printed in full for a failing case).
#[derive(Debug, Clone)]
struct Surface {
    sphere: Vec<[f64; 3]>,
    mesh: Mesh,
}

/// Radii: `exp(field)`, then the spike vertices multiplied by their factors.
fn build(points: Vec<[f64; 3]>, field: &Field, spikes: &[(usize, f64)]) -> Option<Surface> {
    let faces = convex_hull(&points)?;
    // The hull is built with floating-point visibility tests; a sliver face of nearly coplanar
    // points can come out with an exact spherical orientation ≤ 0, and then the points are not
    // a bijective map of the hull. Such draws are rejected (as degenerate hulls), not passed on
    // as maps.
    if flips_and_degree(&faces, &points).0 > 0 {
        return None;
    }
    let mut radius: Vec<f64> = points.iter().map(|&p| field.at(p).exp()).collect();
    for &(v, factor) in spikes {
        let v = v % points.len();
        radius[v] *= factor;
    }
    let positions = points
        .iter()
        .zip(&radius)
        .map(|(p, r)| [r * p[0], r * p[1], r * p[2]])
        .collect();
    let mesh = Mesh::new(positions, faces).ok()?;
    Some(Surface {
        sphere: points,
        mesh,
    })
}

/// Random points on the sphere (`n` in `count`), plus `slivers` points next to the midpoints of
/// arcs between two earlier points and next to earlier points (angular offsets 1e-6 to 1e-3
/// rad), which make near-degenerate triangles.
fn points(
    count: std::ops::RangeInclusive<usize>,
    slivers: usize,
) -> impl Strategy<Value = Vec<[f64; 3]>> {
    (
        prop::collection::vec((0.0..1.0f64, 0.0..1.0f64), count),
        prop::collection::vec(
            (any::<u16>(), any::<u16>(), -6.0..-3.0f64, 0.0..1.0f64),
            0..=slivers,
        ),
    )
        .prop_map(|(uv, near)| {
            let mut pts: Vec<[f64; 3]> = uv.into_iter().map(|(u, v)| unit(u, v)).collect();
            let n = pts.len();
            for (i, j, log_eps, t) in near {
                let (a, b) = (pts[i as usize % n], pts[j as usize % n]);
                let base = if i % 2 == 0 {
                    // Near an arc midpoint: a sliver between the arc's two triangles.
                    normalize([a[0] + b[0], a[1] + b[1], a[2] + b[2]])
                } else {
                    a
                };
                let eps = 10f64.powf(log_eps);
                let dir = normalize(unit(t, 0.5 * t + 0.25));
                pts.push(normalize([
                    base[0] + eps * dir[0],
                    base[1] + eps * dir[1],
                    base[2] + eps * dir[2],
                ]));
            }
            pts
        })
}

/// Random surfaces: hull of `count` points (+ up to `slivers` near-degenerate ones), a field of
/// up to 4 terms of amplitude < 0.2 each, up to `spikes` spikes of factor 1.5 to 3.
fn surfaces(
    count: std::ops::RangeInclusive<usize>,
    slivers: usize,
    spikes: usize,
) -> impl Strategy<Value = Surface> {
    (
        points(count, slivers),
        field(4, 0.2),
        prop::collection::vec((any::<usize>(), 1.5..3.0f64), 0..=spikes),
    )
        .prop_filter_map("degenerate hull", |(pts, f, s)| build(pts, &f, &s))
}

fn rotation() -> impl Strategy<Value = Mat3> {
    [-1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64]
        .prop_filter("quaternion too short", |q| {
            q.iter().map(|c| c * c).sum::<f64>() > 1e-2
        })
        .prop_map(quaternion_to_matrix)
}

/// Exact-predicate flips and cover degree of a spherical map (recomputed independently of
/// the library's metrics).
fn flips_and_degree(faces: &[[u32; 3]], sphere: &[[f64; 3]]) -> (usize, f64) {
    let mut flips = 0;
    let mut area = 0.0;
    for f in faces {
        let [a, b, c] = f.map(|v| sphere[v as usize]);
        if orientation(a, b, c) <= 0 {
            flips += 1;
        }
        area += signed_area(a, b, c);
    }
    (flips, area / (4.0 * PI))
}

// ------------------------------------------------------------------------------------------
// Properties

/// `n` cases, or `PROPTEST_CASES` when set (deeper runs: `PROPTEST_CASES=1000`); proptest's own
/// reading of that variable is overridden by an explicit case count.
fn cases(n: u32) -> Config {
    let n = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(n);
    Config::with_cases(n)
}

proptest! {
    // A few milliseconds per case (decimation of up to 300 vertices and two replays, location
    // of 1,284 points).
    #![proptest_config(cases(128))]

    /// Decimation to the tetrahedron replays exactly, from the record too.
    #[test]
    fn decimation_replays_exactly(s in surfaces(20..=250, 8, 3)) {
        let (pm, stats) = decimate(&s.mesh, &DecimateOptions::default()).unwrap();
        prop_assert_eq!(pm.base_vertices(), 4);
        prop_assert_eq!(stats.collapses, s.mesh.num_vertices() - 4);
        pm.verify_replay().unwrap();
        let back = ProgressiveMesh::from_record(s.mesh.clone(), pm.record()).unwrap();
        let mid = (4 + s.mesh.num_vertices()) / 2;
        let level = back.level(mid).unwrap();
        prop_assert_eq!(level.mesh.num_vertices(), mid);
        level.mesh.require_genus_zero().unwrap();
    }

    /// Every K point (level 3, 642 points, and a random rotation of it) lands in a face of the
    /// map that contains it by the exact predicate, with barycentric weights in [0, 1].
    #[test]
    fn remesh_locates_every_k_point(s in surfaces(12..=300, 8, 3), r in rotation()) {
        let ps = ParametrizedSurface::from_points(s.mesh.clone(), s.sphere.clone()).unwrap();
        let k = sphereshape::sphere::icosphere(3).unwrap();
        let turned = k.with_positions(k.positions().iter().map(|&q| mat_vec(&r, q)).collect()).unwrap();
        for k in [&k, &turned] {
            let out = remesh(&ps, k, NormalSource::Vertex).unwrap();
            for (i, (loc, &q)) in out.locations.iter().zip(k.positions()).enumerate() {
                let [a, b, c] = s.mesh.faces()[loc.face as usize].map(|v| s.sphere[v as usize]);
                prop_assert!(
                    orientation(a, b, q) >= 0 && orientation(b, c, q) >= 0 && orientation(c, a, q) >= 0,
                    "K point {} placed in face {} that does not contain it", i, loc.face
                );
                prop_assert!(loc.bary.iter().all(|&w| (0.0..=1.0).contains(&w)));
                prop_assert!((loc.bary.iter().sum::<f64>() - 1.0).abs() < 1e-12);
            }
        }
    }
}

proptest! {
    // 0.02–0.05 s per case at 200 vertices (a full coarse-to-fine parametrization).
    #![proptest_config(cases(48))]

    /// The parametrization is bijective: no face flipped (exact predicate), cover degree 1.
    #[test]
    fn param_is_bijective(s in surfaces(20..=400, 8, 4)) {
        let r = parametrize(&s.mesh, &ParamOptions::default(), &sphereshape::progress::Silent).unwrap();
        let (flips, degree) = flips_and_degree(s.mesh.faces(), &r.sphere);
        prop_assert_eq!(flips, 0);
        // The degree of a flip-free closed map is an integer; the rounding of the sum of at most
        // 820 signed areas (each below 4π, rounded to 1e-16 relative) stays below 1e-12
        // (measured: 2.2e-16).
        prop_assert!((degree - 1.0).abs() < 1e-12, "cover degree {}", degree);
        prop_assert_eq!(r.metrics.flips, 0);
    }
}

proptest! {
    // 0.1–0.8 s per case (alignment over K level 4, 2,562 points).
    #![proptest_config(cases(24))]

    /// Alignment of a surface to a copy of itself with its sphere turned by a random rotation
    /// recovers that rotation to the documented 0.05°. A shape with a rotational symmetry
    /// (e.g. a field varying along one direction only) has several right answers, so the
    /// random field is added to an asymmetric base: the bumpy blob's
    /// `0.25 sin 3x cos 2y + 0.1 sin 5z` (as three sines), with the surface stretched by 2
    /// along x (a linear map of positive determinant keeps it embedded, so the hull points stay
    /// a bijective map of it).
    #[test]
    fn align_recovers_a_random_rotation(
        pts in points(150..=300, 0),
        extra in field(3, 0.1),
        r in rotation(),
    ) {
        let mut terms = extra.0.clone();
        terms.extend([
            ([3.0, 2.0, 0.0], 0.125, 0.0),
            ([3.0, -2.0, 0.0], 0.125, 0.0),
            ([0.0, 0.0, 5.0], 0.1, 0.0),
        ]);
        let Some(s) = build(pts, &Field(terms), &[]) else {
            return Err(TestCaseError::reject("degenerate hull"));
        };
        let stretched = s
            .mesh
            .with_positions(s.mesh.positions().iter().map(|p| [2.0 * p[0], p[1], p[2]]).collect())
            .unwrap();
        let ps = ParametrizedSurface::from_points(stretched, s.sphere.clone()).unwrap();
        let opts = sphereshape::align::AlignOptions { level: 4, ..Default::default() };
        let rec = sphereshape::pipeline::rotation_recovery(&ps, &r, &opts).unwrap();
        prop_assert!(rec.error_deg <= 0.05, "recovered to {}°", rec.error_deg);
        prop_assert!(rotation_distance(&rec.alignment.rotation, &r).to_degrees() <= 0.05);
    }
}

fn similar(x: &[[f64; 3]], r: &Mat3, scale: f64, t: [f64; 3]) -> Vec<[f64; 3]> {
    x.iter()
        .map(|&p| {
            let q = mat_vec(r, p);
            [
                scale * q[0] + t[0],
                scale * q[1] + t[1],
                scale * q[2] + t[2],
            ]
        })
        .collect()
}

proptest! {
    #![proptest_config(cases(256))]

    /// Kendall's distance between two random surfaces over the same directions (shapes in
    /// correspondence): symmetric, zero on similar copies, invariant to similarity transforms
    /// of either input, for both groups and all three kinds.
    #[test]
    fn kendall_distance_is_a_similarity_invariant_metric(
        pts in points(8..=200, 0),
        fa in field(4, 0.3),
        fb in field(4, 0.3),
        r in rotation(),
        log_scale in -3.0..3.0f64,
        t in [-10.0..10.0f64, -10.0..10.0f64, -10.0..10.0f64],
    ) {
        let x: Vec<[f64; 3]> = pts.iter().map(|&p| { let r = fa.at(p).exp(); [r * p[0], r * p[1], r * p[2]] }).collect();
        let y: Vec<[f64; 3]> = pts.iter().map(|&p| { let r = fb.at(p).exp(); [r * p[0], r * p[1], r * p[2]] }).collect();
        let scale = log_scale.exp();
        let moved = similar(&x, &r, scale, t);
        for group in [Group::O3, Group::SO3] {
            for kind in [Kind::Riemannian, Kind::Full, Kind::Partial] {
                let d = distance(&x, &y, group, kind).unwrap();
                let d_yx = distance(&y, &x, group, kind).unwrap();
                // Symmetric: the optimal rotation of y onto x is the inverse of x onto y and ρ
                // comes from the same singular values, so only rounding differs (measured
                // 2.4e-16 over these cases; bound 1e-14).
                prop_assert!((d - d_yx).abs() <= 1e-14, "{:?} {:?}: {} vs {}", group, kind, d, d_yx);
                // Zero on a similar copy up to the rounding of the moved coordinates: up to
                // |t| / s ≈ 10 / e⁻³ = 200 times the shape's size, times ~1e-16 √n (n ≤ 200)
                // gives 3e-13 (measured: 4e-14); bound 1e-12.
                let zero = distance(&x, &moved, group, kind).unwrap();
                prop_assert!(zero <= 1e-12, "{:?} {:?}: d(x, sRx + t) = {}", group, kind, zero);
                // Invariant under a similarity of either input, with the same rounding budget
                // (measured: 6.4e-15).
                let d1 = distance(&moved, &y, group, kind).unwrap();
                let d2 = distance(&x, &similar(&y, &r, 1.0 / scale, [t[2], t[0], t[1]]), group, kind).unwrap();
                prop_assert!((d1 - d).abs() <= 1e-12 && (d2 - d).abs() <= 1e-12, "{:?} {:?}: {} / {} vs {}", group, kind, d1, d2, d);
            }
        }
    }
}
