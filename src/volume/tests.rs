//! Label maps with known answers: an ellipsoid (anisotropic voxels, an oblique affine) whose
//! surface has the ellipsoid's volume, area, centre and extent; a torus refused with its genus;
//! a drilled ball whose tunnel is located and closed by `closing`; malformed and truncated files
//! of each format refused with a message that says what is wrong.

use super::*;
use std::io::Write;

mod formats;

type M3 = [[f64; 3]; 3];

/// Rotation by `angle` about the unit vector along `axis` (Rodrigues).
fn rotation(axis: [f64; 3], angle: f64) -> M3 {
    let n = (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt();
    let [x, y, z] = axis.map(|a| a / n);
    let (s, c) = angle.sin_cos();
    let t = 1.0 - c;
    [
        [t * x * x + c, t * x * y - s * z, t * x * z + s * y],
        [t * x * y + s * z, t * y * y + c, t * y * z - s * x],
        [t * x * z - s * y, t * y * z + s * x, t * z * z + c],
    ]
}

fn mat_vec(m: &M3, v: [f64; 3]) -> [f64; 3] {
    std::array::from_fn(|r| m[r][0] * v[0] + m[r][1] * v[1] + m[r][2] * v[2])
}

fn mat_t_vec(m: &M3, v: [f64; 3]) -> [f64; 3] {
    std::array::from_fn(|c| m[0][c] * v[0] + m[1][c] * v[1] + m[2][c] * v[2])
}

fn inverse(m: &M3) -> M3 {
    let d = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
    let c =
        |r0: usize, c0: usize, r1: usize, c1: usize| m[r0][c0] * m[r1][c1] - m[r0][c1] * m[r1][c0];
    [
        [c(1, 1, 2, 2) / d, -c(0, 1, 2, 2) / d, c(0, 1, 1, 2) / d],
        [-c(1, 0, 2, 2) / d, c(0, 0, 2, 2) / d, -c(0, 0, 1, 2) / d],
        [c(1, 0, 2, 1) / d, -c(0, 0, 2, 1) / d, c(0, 0, 1, 1) / d],
    ]
}

/// A single-file NIfTI-1 (`n+1`, little endian, uint8) with the given sform (rows x, y, z),
/// stored as f32 as the format does.
fn nifti1(dims: [usize; 3], sform: &[[f64; 4]; 3], values: &[u8]) -> Vec<u8> {
    let mut h = vec![0u8; 352];
    h[0..4].copy_from_slice(&348i32.to_le_bytes());
    let dim: [i16; 8] = [
        3,
        dims[0] as i16,
        dims[1] as i16,
        dims[2] as i16,
        1,
        1,
        1,
        1,
    ];
    for (k, d) in dim.iter().enumerate() {
        h[40 + 2 * k..42 + 2 * k].copy_from_slice(&d.to_le_bytes());
    }
    h[70..72].copy_from_slice(&2i16.to_le_bytes());
    h[72..74].copy_from_slice(&8i16.to_le_bytes());
    let spacing: Vec<f64> = (0..3)
        .map(|c| {
            (0..3)
                .map(|r| sform[r][c] * sform[r][c])
                .sum::<f64>()
                .sqrt()
        })
        .collect();
    let pixdim = [1.0, spacing[0], spacing[1], spacing[2], 1.0, 1.0, 1.0, 1.0];
    for (k, p) in pixdim.iter().enumerate() {
        h[76 + 4 * k..80 + 4 * k].copy_from_slice(&(*p as f32).to_le_bytes());
    }
    h[108..112].copy_from_slice(&352f32.to_le_bytes());
    h[112..116].copy_from_slice(&1f32.to_le_bytes());
    h[254..256].copy_from_slice(&2i16.to_le_bytes());
    for (r, row) in sform.iter().enumerate() {
        for (c, x) in row.iter().enumerate() {
            let o = 280 + 16 * r + 4 * c;
            h[o..o + 4].copy_from_slice(&(*x as f32).to_le_bytes());
        }
    }
    h[344..348].copy_from_slice(b"n+1\0");
    h.extend_from_slice(values);
    h
}

const SEMI: [f64; 3] = [30.0, 20.0, 15.0];
const CENTRE: [f64; 3] = [12.3, -20.7, 35.1];

/// The ellipsoid's frame (its axes are the columns).
fn ellipsoid_frame() -> M3 {
    rotation([-1.0, 1.0, 0.5], 0.7)
}

/// An ellipsoid of semi-axes [`SEMI`] about [`CENTRE`] in its own frame, as label 3 of a
/// NIfTI-1 file with 0.5 × 0.5 × 2 mm voxels along an oblique frame, plus a small box of
/// label 1 apart from it; the affine as the file stores it (f32).
fn ellipsoid_nifti() -> (Vec<u8>, [[f64; 4]; 3]) {
    let frame = rotation([1.0, 2.0, 3.0], 0.45);
    let zoom = [0.5, 0.5, 2.0];
    let lin: M3 = std::array::from_fn(|r| std::array::from_fn(|c| frame[r][c] * zoom[c]));
    let inv = inverse(&lin);
    let q = ellipsoid_frame();
    // Index range of the ellipsoid along each index axis: row_i · c ± |diag(SEMI) Qᵀ row_iᵀ|.
    let mut lo = [0.0; 3];
    let mut hi = [0.0; 3];
    for i in 0..3 {
        let mid = (0..3).map(|k| inv[i][k] * CENTRE[k]).sum::<f64>();
        let half = (0..3)
            .map(|k| {
                let d: f64 = (0..3).map(|r| inv[i][r] * q[r][k]).sum();
                (SEMI[k] * d).powi(2)
            })
            .sum::<f64>()
            .sqrt();
        lo[i] = (mid - half).floor() - 4.0;
        hi[i] = (mid + half).ceil() + 4.0;
    }
    let dims: [usize; 3] = std::array::from_fn(|i| (hi[i] - lo[i]) as usize + 1);
    let t = mat_vec(&lin, lo);
    let affine: [[f64; 4]; 3] = std::array::from_fn(|r| {
        let row = [lin[r][0], lin[r][1], lin[r][2], t[r]];
        row.map(|x| f64::from(x as f32))
    });
    let mut values = vec![0u8; dims[0] * dims[1] * dims[2]];
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                let ijk = [i as f64, j as f64, k as f64];
                let w: [f64; 3] = std::array::from_fn(|r| {
                    affine[r][0] * ijk[0]
                        + affine[r][1] * ijk[1]
                        + affine[r][2] * ijk[2]
                        + affine[r][3]
                });
                let p = mat_t_vec(&q, [w[0] - CENTRE[0], w[1] - CENTRE[1], w[2] - CENTRE[2]]);
                let e: f64 = (0..3).map(|a| (p[a] / SEMI[a]).powi(2)).sum();
                let v = i + dims[0] * (j + dims[1] * k);
                if e <= 1.0 {
                    values[v] = 3;
                } else if i < 3 && j < 3 && k < 3 {
                    values[v] = 1;
                }
            }
        }
    }
    (nifti1(dims, &affine, &values), affine)
}

/// Area of the ellipsoid by the midpoint rule on (θ, φ): ∫∫ |r_θ × r_φ| dθ dφ with
/// |r_θ × r_φ| = sin θ · sqrt(b²c² sin²θ cos²φ + a²c² sin²θ sin²φ + a²b² cos²θ); the integrand
/// is smooth and periodic in φ, so 2000 × 4000 cells are exact to far below the test's bound.
fn ellipsoid_area(s: [f64; 3]) -> f64 {
    let [a, b, c] = s;
    let (nt, np) = (2000, 4000);
    let (dt, dp) = (
        std::f64::consts::PI / nt as f64,
        2.0 * std::f64::consts::PI / np as f64,
    );
    let mut total = 0.0;
    for i in 0..nt {
        let th = (i as f64 + 0.5) * dt;
        let (st, ct) = th.sin_cos();
        for j in 0..np {
            let ph = (j as f64 + 0.5) * dp;
            let (sp, cp) = ph.sin_cos();
            total += st
                * (b * b * c * c * st * st * cp * cp
                    + a * a * c * c * st * st * sp * sp
                    + a * a * b * b * ct * ct)
                    .sqrt();
        }
    }
    total * dt * dp
}

#[test]
fn ellipsoid_label_has_the_truths_volume_area_centre_and_extent() {
    let (bytes, affine) = ellipsoid_nifti();
    let map = nifti::parse_nifti(Path::new("ellipsoid.nii"), &bytes).unwrap();
    assert_eq!(map.format, "nifti1");
    assert_eq!(map.affine, affine, "the sform is the affine");
    let sp = map.spacing();
    for (s, want) in sp.iter().zip([0.5, 0.5, 2.0]) {
        assert!((s - want).abs() < 1e-6, "spacing {sp:?}");
    }
    let opts = SurfaceOptions {
        label: Some(3.0),
        ..Default::default()
    };
    let s = label_surface(&map, &opts).unwrap();
    let r = &s.report;
    assert_eq!(r.components, 1, "label 1 is not selected");
    assert_eq!(r.cavities, 0);
    s.mesh.require_genus_zero().unwrap();
    let volume = 4.0 / 3.0 * std::f64::consts::PI * SEMI[0] * SEMI[1] * SEMI[2];
    let area = ellipsoid_area(SEMI);
    let dv = (r.volume - volume) / volume;
    let da = (r.area - area) / area;
    let dc = (0..3)
        .map(|k| (r.centroid[k] - CENTRE[k]).powi(2))
        .sum::<f64>()
        .sqrt();
    // Extent along each of the ellipsoid's own axes, from its centre.
    let q = ellipsoid_frame();
    let mut ext = [0.0f64; 3];
    for p in s.mesh.positions() {
        let d = mat_t_vec(&q, [p[0] - CENTRE[0], p[1] - CENTRE[1], p[2] - CENTRE[2]]);
        for a in 0..3 {
            ext[a] = ext[a].max(d[a].abs());
        }
    }
    eprintln!(
        "ellipsoid: {} vertices, volume {:.1} (truth {volume:.1}, {:+.3} %), area {:.1} (truth {area:.1}, {:+.3} %), centre off by {dc:.3} mm, extent {ext:?}, {:.2} s",
        r.vertices, r.volume, 100.0 * dv, r.area, 100.0 * da, r.time_s
    );
    // The targets are 1 %, 3 %, 1 mm and one voxel; the bounds are those of the measured
    // figures (docs/results.md) with a margin: +0.03 %, +0.11 %, 0.03 mm, 0.09 mm.
    assert!(dv.abs() < 0.002, "volume off by {:.3} %", 100.0 * dv);
    assert!(da.abs() < 0.005, "area off by {:.3} %", 100.0 * da);
    assert!(dc < 0.2, "centre off by {dc} mm");
    for a in 0..3 {
        assert!(
            (ext[a] - SEMI[a]).abs() < 0.5,
            "extent along axis {a}: {} vs {}",
            ext[a],
            SEMI[a]
        );
    }
    assert!(r.vertices <= opts.max_vertices);
    // LPS is RAS with x and y negated, the same faces, still outward.
    let lps = label_surface(
        &map,
        &SurfaceOptions {
            space: Space::Lps,
            ..opts.clone()
        },
    )
    .unwrap();
    assert_eq!(lps.mesh.faces(), s.mesh.faces());
    for (p, q) in lps.mesh.positions().iter().zip(s.mesh.positions()) {
        assert_eq!(*p, [-q[0], -q[1], q[2]]);
    }
    assert!((lps.report.volume - r.volume).abs() < 1e-9 * r.volume);
}

/// A binary volume of `dims` voxels of 1 mm at the origin, as a label map.
fn binary_map(dims: [usize; 3], inside: impl Fn([f64; 3]) -> bool) -> LabelMap {
    let mut values = Vec::with_capacity(dims[0] * dims[1] * dims[2]);
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                values.push(f64::from(u8::from(inside([i as f64, j as f64, k as f64]))));
            }
        }
    }
    LabelMap {
        dims,
        values,
        affine: [
            [1.0, 0.0, 0.0, 0.0],
            [0.0, 1.0, 0.0, 0.0],
            [0.0, 0.0, 1.0, 0.0],
        ],
        format: "nifti1",
    }
}

#[test]
fn torus_label_is_refused_with_its_genus() {
    let map = binary_map([48, 48, 20], |p| {
        let (x, y, z) = (p[0] - 23.5, p[1] - 23.5, p[2] - 9.5);
        let rho = (x * x + y * y).sqrt() - 15.0;
        rho * rho + z * z <= 36.0
    });
    match label_surface(&map, &SurfaceOptions::default()) {
        Err(e @ VolumeError::Genus { .. }) => {
            assert!(e.is_invalid_surface());
            let text = e.to_string();
            assert!(text.contains("genus 1"), "{text}");
            assert!(text.contains("--close"), "{text}");
            // The hole is 18 mm wide: no closing of radius ≤ 3 closes it.
            let VolumeError::Genus { genus, handles, .. } = e else {
                unreachable!()
            };
            assert_eq!(genus, 1);
            assert!(handles.is_empty(), "{handles:?}");
        }
        other => panic!("expected a genus error, got {other:?}"),
    }
}

#[test]
fn drilled_ball_tunnel_is_located_and_closed() {
    // A ball of radius 12 voxels with a one-voxel shaft along z through its centre.
    let c = 16.0;
    let map = binary_map([33, 33, 33], |p| {
        let d = [p[0] - c, p[1] - c, p[2] - c];
        d[0] * d[0] + d[1] * d[1] + d[2] * d[2] <= 144.0 && !(d[0] == 0.0 && d[1] == 0.0)
    });
    let opts = SurfaceOptions {
        blur: 0.0,
        ..Default::default()
    };
    let Err(VolumeError::Genus { genus, handles, .. }) = label_surface(&map, &opts) else {
        panic!("the shaft is a tunnel");
    };
    assert_eq!(genus, 1);
    let h = handles
        .iter()
        .find(|h| ((h.centre[0] - c).powi(2) + (h.centre[1] - c).powi(2)).sqrt() < 1.0)
        .unwrap_or_else(|| panic!("no handle on the shaft: {handles:?}"));
    assert_eq!(h.closing, 1);
    assert_eq!(h.genus_drop, 1);
    assert!((h.centre[2] - c).abs() < 1.5, "{h:?}");
    let closed = label_surface(&map, &SurfaceOptions { closing: 1, ..opts }).unwrap();
    closed.mesh.require_genus_zero().unwrap();
    assert!(
        closed.report.voxels_closed >= 23,
        "the shaft's 23 voxels are filled"
    );
}

#[test]
fn cavity_is_filled_and_small_component_dropped() {
    // A hollow ball (shell 4..10 voxels) and a separate 2³ cube.
    let map = binary_map([30, 30, 30], |p| {
        let d = ((p[0] - 12.0).powi(2) + (p[1] - 12.0).powi(2) + (p[2] - 12.0).powi(2)).sqrt();
        (4.0..=10.0).contains(&d)
            || (p[0] >= 26.0
                && p[1] >= 26.0
                && p[2] >= 26.0
                && p[0] < 28.0
                && p[1] < 28.0
                && p[2] < 28.0)
    });
    let s = label_surface(&map, &SurfaceOptions::default()).unwrap();
    assert_eq!(s.report.components, 2);
    assert_eq!(s.report.voxels_dropped, 8);
    assert_eq!(s.report.cavities, 1);
    assert!(s.report.voxels_filled > 200, "{}", s.report.voxels_filled);
    s.mesh.require_genus_zero().unwrap();
}

#[test]
fn empty_selection_lists_the_values_present() {
    let map = binary_map([8, 8, 8], |p| p[0] > 3.0);
    let e = label_surface(
        &map,
        &SurfaceOptions {
            label: Some(7.0),
            ..Default::default()
        },
    )
    .unwrap_err();
    let text = e.to_string();
    assert!(matches!(e, VolumeError::Empty { .. }), "{e:?}");
    assert!(text.contains("label 7") && text.contains("0, 1"), "{text}");
}

#[test]
fn options_are_validated() {
    let bad = [
        SurfaceOptions {
            label: Some(1.0),
            threshold: Some(0.5),
            ..Default::default()
        },
        SurfaceOptions {
            lambda: 1.0,
            ..Default::default()
        },
        SurfaceOptions {
            mu: -0.4,
            ..Default::default()
        },
        SurfaceOptions {
            max_vertices: 3,
            ..Default::default()
        },
        SurfaceOptions {
            blur: -1.0,
            ..Default::default()
        },
        SurfaceOptions {
            label: Some(f64::NAN),
            ..Default::default()
        },
    ];
    for o in bad {
        assert!(o.validate().is_err(), "{o:?}");
    }
    SurfaceOptions::default().validate().unwrap();
    let o: SurfaceOptions = serde_json::from_str(r#"{"label": 2, "space": "lps"}"#).unwrap();
    assert_eq!((o.label, o.space), (Some(2.0), Space::Lps));
    assert!(serde_json::from_str::<SurfaceOptions>(r#"{"lable": 2}"#).is_err());
}

/// A seeded pseudo-random binary grid (a 64-bit linear congruential generator, Knuth's MMIX
/// constants) with about `density` of its interior points on, padded by one background point.
fn random_grid(n: [usize; 3], density: f64, seed: u64) -> grid::Grid {
    let mut state = seed;
    let mut on = vec![false; n[0] * n[1] * n[2]];
    for k in 1..n[2] - 1 {
        for j in 1..n[1] - 1 {
            for i in 1..n[0] - 1 {
                state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let u = (state >> 11) as f64 / (1u64 << 53) as f64;
                on[i + n[0] * (j + n[1] * k)] = u < density;
            }
        }
    }
    grid::Grid {
        n,
        pad: 1,
        lo: [0; 3],
        on,
    }
}

/// Components by a flood fill over the 14 neighbours ±(0/1 offsets), seeded in grid order: the
/// definition, written independently of the run-based labelling.
fn flood_components(g: &grid::Grid, value: bool) -> (Vec<u32>, Vec<usize>) {
    let n = g.n;
    let mut comp = vec![u32::MAX; g.on.len()];
    let mut sizes = Vec::new();
    for s in 0..g.on.len() {
        if g.on[s] != value || comp[s] != u32::MAX {
            continue;
        }
        let id = sizes.len() as u32;
        comp[s] = id;
        let mut stack = vec![s];
        let mut size = 0;
        while let Some(p) = stack.pop() {
            size += 1;
            let c = [p % n[0], (p / n[0]) % n[1], p / (n[0] * n[1])].map(|x| x as i64);
            for d in grid::DIRS {
                for sign in [1, -1] {
                    let q: [i64; 3] = std::array::from_fn(|a| c[a] + sign * d[a]);
                    if (0..3).all(|a| q[a] >= 0 && q[a] < n[a] as i64) {
                        let qi = q[0] as usize + n[0] * (q[1] as usize + n[1] * q[2] as usize);
                        if g.on[qi] == value && comp[qi] == u32::MAX {
                            comp[qi] = id;
                            stack.push(qi);
                        }
                    }
                }
            }
        }
        sizes.push(size);
    }
    (comp, sizes)
}

#[test]
fn run_labelling_matches_a_flood_fill() {
    // Sparse and dense grids give many components of the rarer value, of every shape.
    let mut most = [0usize; 2];
    for (seed, density) in [(1u64, 0.2), (2, 0.35), (3, 0.5), (4, 0.7), (7, 0.88)] {
        let g = random_grid([13, 11, 9], density, seed);
        for value in [true, false] {
            let (comp, sizes) = g.components_of(value);
            let (want, want_sizes) = flood_components(&g, value);
            assert_eq!(sizes, want_sizes, "seed {seed}, value {value}");
            assert_eq!(comp, want, "seed {seed}, value {value}");
            most[usize::from(value)] = most[usize::from(value)].max(sizes.len());
        }
    }
    assert!(most.iter().all(|&m| m > 10), "components found: {most:?}");
}

#[test]
fn extraction_is_a_closed_oriented_manifold_with_the_counted_euler_characteristic() {
    for (seed, density) in [(5u64, 0.3), (6, 0.6)] {
        let g = random_grid([12, 10, 9], density, seed);
        let ex = tetra::extract(&g);
        let (edges, tris) = tetra::euler_counts(&g, [0; 3], g.n);
        assert_eq!(ex.vertices2.len() as i64, edges);
        assert_eq!(ex.faces.len() as i64, tris);
        // Every directed edge once, and its opposite once: closed and consistently oriented.
        let mut directed = std::collections::HashSet::new();
        for f in &ex.faces {
            for k in 0..3 {
                assert!(
                    directed.insert((f[k], f[(k + 1) % 3])),
                    "{f:?} repeats an edge"
                );
            }
        }
        for &(a, b) in &directed {
            assert!(directed.contains(&(b, a)), "edge ({a}, {b}) has one face");
        }
        // Each vertex is the midpoint of its (inside, outside) grid edge.
        for (v2, &(a, b)) in ex.vertices2.iter().zip(&ex.edges) {
            assert!(g.on[a] && !g.on[b]);
            let c = |p: usize| [p % g.n[0], (p / g.n[0]) % g.n[1], p / (g.n[0] * g.n[1])];
            let (ca, cb) = (c(a), c(b));
            assert_eq!(*v2, std::array::from_fn(|k| (ca[k] + cb[k]) as i64));
        }
    }
}

#[test]
fn surface_does_not_depend_on_the_thread_count() {
    // The hollow ball and cube of the cavity test, off-centre in a larger volume (so the
    // bounding-box crop matters), through every step with a small vertex budget.
    let map = binary_map([40, 36, 34], |p| {
        let d = ((p[0] - 18.0).powi(2) + (p[1] - 15.0).powi(2) + (p[2] - 14.0).powi(2)).sqrt();
        (4.0..=10.0).contains(&d) || (p[0] >= 30.0 && p[1] >= 28.0 && p[2] >= 26.0 && p[2] < 28.0)
    });
    let opts = SurfaceOptions {
        max_vertices: 800,
        ..Default::default()
    };
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| label_surface(&map, &opts).unwrap())
    };
    let one = run(1);
    let three = run(3);
    assert_eq!(one.mesh.faces(), three.mesh.faces());
    assert_eq!(one.mesh.positions(), three.mesh.positions());
    assert_eq!(one.report.raw_vertices, three.report.raw_vertices);
    assert_eq!(one.report.components, 2);
    assert_eq!(one.report.cavities, 1);
    one.mesh.require_genus_zero().unwrap();
}
