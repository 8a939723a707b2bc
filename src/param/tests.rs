//! Unit tests of the solver internals: exact derivatives of the per-vertex objective (energies,
//! guard, remesh terms).

use super::flatten::{invariants, SurfaceFrame};
use super::objective::{Guard, Objective, Params};
use super::optimize::{vertex_taylor, vertex_value_at};
use super::remesh_terms::{feature_weights, Active};
use super::{Energy, Flatten};
use crate::mesh::connectivity::Connectivity;
use crate::mesh::geometry::normalize;
use crate::mesh::Mesh;
use crate::shapes::bumpy_blob;
use crate::sphere::icosphere;

/// A bumpy blob (its icosphere's connectivity), its surface frames and total area, and a valid
/// map: the icosphere points moved by the deterministic offsets `amp` (x, y, z amplitudes) and
/// renormalized.
fn blob_and_map(amp: [f64; 3]) -> (Mesh, Vec<[f64; 3]>, Vec<SurfaceFrame>, f64) {
    let surf = bumpy_blob(2);
    let k = icosphere(2).unwrap();
    let sphere: Vec<[f64; 3]> = k
        .positions()
        .iter()
        .enumerate()
        .map(|(i, p)| {
            normalize([
                p[0] + amp[0] * ((i * 7) % 5) as f64 / 5.0,
                p[1] - amp[1] * ((i * 5) % 3) as f64 / 3.0,
                p[2] + amp[2] * ((i * 3) % 4) as f64 / 4.0,
            ])
            .unwrap()
        })
        .collect();
    let frames: Vec<SurfaceFrame> = surf
        .faces()
        .iter()
        .map(|f| SurfaceFrame::new(f.map(|v| surf.positions()[v as usize])))
        .collect();
    let area: f64 = frames.iter().map(|f| f.area).sum();
    (surf, sphere, frames, area)
}

/// Remesh terms with a knee low enough (Γ/γ 1.2) that the sliver step is active on many faces.
fn sliver_terms(weights: &[f64]) -> Active<'_> {
    Active {
        weights,
        feature_weight: 0.3,
        t_knee: 0.5 * (1.2 + 1.0 / 1.2),
        price: 2.0,
    }
}

/// The map composed with a Möbius dilation about the north pole (stereographic projection from
/// it, the plane scaled by `s`, back): conformal and orientation-preserving, so still a valid
/// map, with triangles from about 1/s to about s times their size.
fn dilated(sphere: &[[f64; 3]], s: f64) -> Vec<[f64; 3]> {
    sphere
        .iter()
        .map(|p| {
            let (x, y) = (s * p[0] / (1.0 - p[2]), s * p[1] / (1.0 - p[2]));
            let r2 = x * x + y * y;
            [
                2.0 * x / (r2 + 1.0),
                2.0 * y / (r2 + 1.0),
                (r2 - 1.0) / (r2 + 1.0),
            ]
        })
        .collect()
}

#[test]
fn vertex_gradients_and_hessians_match_finite_differences() {
    // Surface: a bumpy blob; sphere: its icosphere points, slightly perturbed (a valid map).
    let (surf, sphere, frames, area) = blob_and_map([0.01, 0.0, 0.01]);
    let conn = Connectivity::new(&surf);
    let weights = feature_weights(&surf);
    let terms = sliver_terms(&weights);
    let above = surf
        .faces()
        .iter()
        .zip(&frames)
        .filter(|(f, fr)| {
            let (ff, d): (f64, f64) = invariants(f.map(|v| sphere[v as usize]), fr, Flatten::Exp);
            ff / (2.0 * d) > terms.t_knee
        })
        .count();
    assert!(
        above * 5 > surf.num_faces(),
        "sliver step active on {above} faces only"
    );
    for &energy in Energy::ALL {
        for flatten in [Flatten::Exp, Flatten::Chord] {
            for (guard, remesh) in [
                (None, None),
                (
                    Some(Guard {
                        t_max: 1.01,
                        weight: 5.0,
                    }),
                    None,
                ),
                (None, Some(terms)),
            ] {
                let params = Params {
                    frames: &frames,
                    energy,
                    flatten,
                    w6: 1.0 / 3.0,
                    inv_area: 1.0 / area,
                    guard,
                    inv_faces: 1.0 / frames.len() as f64,
                    remesh,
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
                    let ctx = format!(
                        "{energy:?} {flatten:?} guard={} remesh={} v={v}",
                        guard.is_some(),
                        remesh.is_some()
                    );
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

#[cfg(target_arch = "x86_64")]
#[test]
fn avx2_newton_steps_are_bit_identical_to_the_baseline_build() {
    use super::optimize::{avx2_fma, newton_step_avx2, newton_step_body};
    if !avx2_fma() {
        eprintln!("skipped: this processor has no AVX2 + FMA");
        return;
    }
    // A valid map a little away from the optimum, so that most steps move.
    let (surf, sphere, frames, area) = blob_and_map([0.02, 0.01, 0.02]);
    let conn = Connectivity::new(&surf);
    let mut moved = 0;
    for &energy in Energy::ALL {
        for flatten in [Flatten::Exp, Flatten::Chord] {
            let params = Params {
                frames: &frames,
                energy,
                flatten,
                w6: 1.0 / 3.0,
                inv_area: 1.0 / area,
                guard: Some(Guard {
                    t_max: 1.01,
                    weight: 5.0,
                }),
                inv_faces: 1.0 / frames.len() as f64,
                remesh: None,
            };
            let obj = Objective {
                params: &params,
                conn: &conn,
                sphere: &sphere,
            };
            for v in 0..surf.num_vertices() as u32 {
                let a = newton_step_body(&obj, v, 1.6);
                // SAFETY: AVX2 and FMA were detected above.
                let b = unsafe { newton_step_avx2(&obj, v, 1.6) };
                assert_eq!(
                    (a.position.map(f64::to_bits), a.decrease.to_bits()),
                    (b.position.map(f64::to_bits), b.decrease.to_bits()),
                    "{energy:?} {flatten:?} v={v}"
                );
                moved += usize::from(a.decrease > 0.0);
            }
        }
    }
    // The comparison covers real steps, not only vertices that stay.
    assert!(moved > 1000, "only {moved} steps moved");
}

#[test]
fn closed_form_vertex_expansion_matches_the_dual_numbers() {
    use super::closed_form::vertex_jet;
    use super::optimize::vertex_taylor_dual;
    use crate::sphere::spherical::tangent_frame;
    // The blob's map under Möbius dilations (s = 30: arcs from about 0.01 to more than 1 rad).
    let (surf, sphere, frames, area) = blob_and_map([0.02, 0.01, 0.02]);
    let conn = Connectivity::new(&surf);
    let weights = feature_weights(&surf);
    let terms = sliver_terms(&weights);
    let mut checked = 0;
    let mut worst = 0.0_f64;
    for s in [1.0, 5.0, 30.0] {
        let map = dilated(&sphere, s);
        for &energy in Energy::ALL {
            for (guard, remesh) in [
                (None, None),
                (
                    Some(Guard {
                        t_max: 1.01,
                        weight: 5.0,
                    }),
                    Some(terms),
                ),
            ] {
                let params = Params {
                    frames: &frames,
                    energy,
                    flatten: Flatten::Exp,
                    w6: 1.0 / 3.0,
                    inv_area: 1.0 / area,
                    guard,
                    inv_faces: 1.0 / frames.len() as f64,
                    remesh,
                };
                let obj = Objective {
                    params: &params,
                    conn: &conn,
                    sphere: &map,
                };
                for v in 0..surf.num_vertices() as u32 {
                    let a = vertex_taylor_dual(&obj, v);
                    let b = vertex_jet(&obj, v, tangent_frame(map[v as usize]));
                    let scale =
                        a.g.iter()
                            .chain(&a.h)
                            .fold(a.v.abs(), |m, x| m.max(x.abs()));
                    let dev = [a.v - b.v, a.g[0] - b.g[0], a.g[1] - b.g[1]]
                        .into_iter()
                        .chain((0..3).map(|i| a.h[i] - b.h[i]))
                        .fold(0.0_f64, |m, x| m.max(x.abs()))
                        / scale;
                    // The largest deviation measured is 5.6e-15 of the scale.
                    assert!(
                        dev <= 1e-13,
                        "s={s} {energy:?} guard={} v={v}: {a:?} vs {b:?}",
                        guard.is_some()
                    );
                    worst = worst.max(dev);
                    checked += 1;
                }
            }
        }
    }
    assert_eq!(checked, 3 * Energy::ALL.len() * 2 * surf.num_vertices());
    eprintln!("largest deviation {worst:e} of the scale over {checked} expansions");
}

#[test]
fn closed_form_face_jets_match_the_dual_numbers() {
    use super::closed_form::face_invariants6;
    use super::newton::face_invariants_dual;
    use crate::sphere::spherical::tangent_frame;
    // The maps of the per-vertex test (Möbius dilations of the blob's map, arcs from about 0.01
    // to more than 1 rad), every face, every pattern of moving and fixed corners.
    let (surf, sphere, frames, area) = blob_and_map([0.02, 0.01, 0.02]);
    let conn = Connectivity::new(&surf);
    let mut checked = 0;
    let mut worst = 0.0_f64;
    for s in [1.0, 5.0, 30.0] {
        let map = dilated(&sphere, s);
        let params = Params {
            frames: &frames,
            energy: Energy::Log2,
            flatten: Flatten::Exp,
            w6: 1.0 / 3.0,
            inv_area: 1.0 / area,
            guard: None,
            inv_faces: 1.0 / frames.len() as f64,
            remesh: None,
        };
        let obj = Objective {
            params: &params,
            conn: &conn,
            sphere: &map,
        };
        for f in 0..surf.num_faces() as u32 {
            let c = conn.face(f);
            for pattern in 1..8u32 {
                let frame: [Option<([f64; 3], [f64; 3])>; 3] = std::array::from_fn(|k| {
                    (pattern >> k & 1 == 1).then(|| tangent_frame(map[c[k] as usize]))
                });
                let a = face_invariants_dual(&obj, f, frame);
                let b = face_invariants6(&obj, f, frame);
                for (x, y) in [(a.0, b.0), (a.1, b.1)] {
                    let scale =
                        x.g.iter()
                            .chain(x.h.iter().flatten())
                            .fold(x.v.abs(), |m, t| m.max(t.abs()));
                    let mut dev = (x.v - y.v).abs();
                    for i in 0..6 {
                        dev = dev.max((x.g[i] - y.g[i]).abs());
                        for j in 0..6 {
                            dev = dev.max((x.h[i][j] - y.h[i][j]).abs());
                        }
                    }
                    let dev = dev / scale;
                    // The largest deviation measured is 2.4e-13 of the scale (mostly the dual
                    // path's own rounding, 4e-13 off a 60-digit reference on det K).
                    assert!(
                        dev <= 1e-12,
                        "s={s} f={f} pattern={pattern}: {x:?} vs {y:?}"
                    );
                    worst = worst.max(dev);
                }
                checked += 1;
            }
        }
    }
    assert_eq!(checked, 3 * 7 * surf.num_faces());
    eprintln!("largest deviation {worst:e} of the scale over {checked} faces");
}

/// `vertex_distortion`: the vertex means, weighted by the vertices' face areas, re-aggregate
/// to the map's area-weighted means (`MapMetrics`), to rounding; a uniform scaling of the
/// surface changes nothing (the surface is scaled to area 4π); a map of the wrong size or off
/// the sphere (NaN included) is refused with the offending vertex.
#[test]
fn vertex_distortion_reaggregates_to_the_map_means_and_refuses_bad_maps() {
    let (surf, sphere, _, _) = blob_and_map([0.05, 0.04, 0.03]);
    let m = super::metrics::measure_map(&surf, &sphere);
    let v = super::vertex_distortion(&surf, &sphere).unwrap();
    let s2 = 4.0 * std::f64::consts::PI / crate::mesh::geometry::surface_area(&surf);
    let mut w = vec![0.0; surf.num_vertices()];
    for f in surf.faces() {
        let fr = SurfaceFrame::new(f.map(|i| surf.positions()[i as usize]));
        for &i in f {
            w[i as usize] += fr.area * s2;
        }
    }
    let mean = |x: &[f64]| -> f64 {
        x.iter().zip(&w).map(|(a, b)| a * b).sum::<f64>() / w.iter().sum::<f64>()
    };
    let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
    assert!(rel(mean(&v.log2_energy), m.energies["log2"]) < 1e-12);
    assert!(rel(mean(&v.angle_distortion), m.mean_angle_distortion) < 1e-12);
    assert!(v.angle_distortion.iter().all(|&a| a >= 1.0));
    // The area ratios are of the surface scaled to 4π: their face-area-weighted mean of ln
    // is at most 0 (Jensen), and is not 0 for this map.
    assert!(mean(&v.log_area_ratio) < 0.0);
    let scaled = surf
        .with_positions(
            surf.positions()
                .iter()
                .map(|p| p.map(|t| 3.0 * t))
                .collect(),
        )
        .unwrap();
    let v3 = super::vertex_distortion(&scaled, &sphere).unwrap();
    for (a, b) in v.log2_energy.iter().zip(&v3.log2_energy) {
        assert!((a - b).abs() <= 1e-12 * a.abs().max(1e-3));
    }
    let short = &sphere[..sphere.len() - 1];
    let e = super::vertex_distortion(&surf, short).unwrap_err();
    assert!(matches!(e, super::ParamError::MapSize { got, expected } if got + 1 == expected));
    let mut bad = sphere.clone();
    bad[17] = [f64::NAN, 0.0, 0.0];
    let e = super::vertex_distortion(&surf, &bad).unwrap_err();
    assert!(
        matches!(e, super::ParamError::MapNotUnit { vertex: 17, .. }),
        "{e}"
    );
    bad[17] = [1.0 + 1e-5, 0.0, 0.0];
    assert!(super::vertex_distortion(&surf, &bad).is_err());
}
