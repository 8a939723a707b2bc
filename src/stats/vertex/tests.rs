//! Tests of the parent module.

use super::*;
use crate::optim::rng::SplitMix64;

/// `n` noisy copies of K level `level` (unit sphere), group 1 with an outward bump of
/// `amp` around the north pole (cosine profile of angular radius 0.5).
fn planted(level: u32, na: usize, nb: usize, amp: f64, seed: u64) -> (Surface, Vec<usize>) {
    let k = crate::sphere::icosphere(level).unwrap();
    let mut rng = SplitMix64::new(seed);
    let mut points = Vec::new();
    let mut labels = Vec::new();
    for i in 0..na + nb {
        let g = usize::from(i >= na);
        let p: Vec<[f64; 3]> = k
            .positions()
            .iter()
            .map(|x| {
                let ang = x[2].clamp(-1.0, 1.0).acos();
                let bump = if g == 1 && ang < 0.5 {
                    amp * 0.5 * (1.0 + (std::f64::consts::PI * ang / 0.5).cos())
                } else {
                    0.0
                };
                let r = 1.0 + bump;
                [
                    r * x[0] + 0.01 * rng.normal(),
                    r * x[1] + 0.01 * rng.normal(),
                    r * x[2] + 0.01 * rng.normal(),
                ]
            })
            .collect();
        points.push(p);
        labels.push(g);
    }
    let s = Surface::new(points, k.positions().to_vec(), k.faces().to_vec()).unwrap();
    (s, labels)
}

/// The two-sample statistics straight from their definitions at vertex `v`.
fn direct(s: &Surface, labels: &[usize], v: usize) -> (f64, f64) {
    let (mut ma, mut mb) = ([0.0; 3], [0.0; 3]);
    let (na, nb) = (
        labels.iter().filter(|&&l| l == 0).count() as f64,
        labels.iter().filter(|&&l| l == 1).count() as f64,
    );
    for (p, &l) in s.points.iter().zip(labels) {
        for k in 0..3 {
            if l == 0 {
                ma[k] += p[v][k] / na;
            } else {
                mb[k] += p[v][k] / nb;
            }
        }
    }
    let mut w = nalgebra::Matrix3::<f64>::zeros();
    for (p, &l) in s.points.iter().zip(labels) {
        let m = if l == 0 { ma } else { mb };
        let d = nalgebra::Vector3::new(p[v][0] - m[0], p[v][1] - m[1], p[v][2] - m[2]);
        w += d * d.transpose();
    }
    let n = na + nb;
    let sp = w / (n - 2.0);
    let d = nalgebra::Vector3::new(mb[0] - ma[0], mb[1] - ma[1], mb[2] - ma[2]);
    let t2 = (na * nb / n) * (d.transpose() * sp.try_inverse().unwrap() * d)[0];
    let nu = nalgebra::Vector3::from(s.normals[v]);
    let sw: f64 = s
        .points
        .iter()
        .zip(labels)
        .map(|(p, &l)| {
            let m = if l == 0 { ma } else { mb };
            let x = nalgebra::Vector3::new(p[v][0] - m[0], p[v][1] - m[1], p[v][2] - m[2]);
            x.dot(&nu).powi(2)
        })
        .sum();
    let t = d.dot(&nu) / (sw / (n - 2.0) * (1.0 / na + 1.0 / nb)).sqrt();
    (t2, t)
}

#[test]
fn the_statistics_equal_their_definitions() {
    let (s, labels) = planted(2, 4, 6, 0.05, 3);
    let r = two_sample_tests(
        &s,
        &labels,
        &VertexTestOptions {
            permutations: 0,
            ..Default::default()
        },
    )
    .unwrap();
    for v in 0..s.mean.len() {
        let (t2, t) = direct(&s, &labels, v);
        assert!(
            (r.hotelling.statistic[v] - t2).abs() < 1e-10 * t2.max(1.0),
            "{v}: {} {t2}",
            r.hotelling.statistic[v]
        );
        assert!(
            (r.normal.statistic[v] - t).abs() < 1e-10 * t.abs().max(1.0),
            "{v}: {} {t}",
            r.normal.statistic[v]
        );
    }
    assert!(r.degenerate.is_empty());
    assert!(r.hotelling.p.iter().all(|&p| p == 1.0));
}

#[test]
fn a_planted_bump_is_found_where_it_is_and_nowhere_else() {
    let (s, labels) = planted(3, 8, 8, 0.1, 1);
    let r = two_sample_tests(
        &s,
        &labels,
        &VertexTestOptions {
            permutations: 999,
            seed: 2,
            ..Default::default()
        },
    )
    .unwrap();
    let k = crate::sphere::icosphere(3).unwrap();
    let (mut inside, mut hit_in, mut hit_out) = (0, 0, 0);
    for (v, x) in k.positions().iter().enumerate() {
        let ang = x[2].clamp(-1.0, 1.0).acos();
        // The bump is at least half its height (0.05, 5 noise sd) within 0.25 rad.
        if ang < 0.25 {
            inside += 1;
            hit_in += usize::from(r.normal.p_fwe[v] <= 0.05);
            assert!(r.effect[v] > 0.01, "{v} {}", r.effect[v]);
            assert!(r.normal.statistic[v] > 0.0);
        } else if ang > 0.6 {
            hit_out +=
                usize::from(r.hotelling.p_fwe[v] <= 0.05) + usize::from(r.normal.p_fwe[v] <= 0.05);
        }
    }
    assert!(hit_in as f64 >= 0.9 * inside as f64, "{hit_in} of {inside}");
    assert!(hit_out <= 2, "{hit_out} false positives");
    let pole = (0..k.num_vertices())
        .max_by(|&a, &b| k.positions()[a][2].total_cmp(&k.positions()[b][2]))
        .unwrap();
    assert!(r.normal.tfce[pole] > 0.0 && r.normal.p_tfce[pole] <= 0.05);
    assert!(r.hotelling.flagged_tfce > 0);
}

#[test]
fn results_are_bitwise_equal_on_any_number_of_threads() {
    let (s, labels) = planted(2, 5, 6, 0.03, 4);
    let o = VertexTestOptions {
        permutations: 200,
        seed: 9,
        ..Default::default()
    };
    let run = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| two_sample_tests(&s, &labels, &o).unwrap())
    };
    let one = run(1);
    let three = run(3);
    assert_eq!(one, three);
    let other = two_sample_tests(&s, &labels, &VertexTestOptions { seed: 10, ..o }).unwrap();
    assert_ne!(one.hotelling.null_max, other.hotelling.null_max);
}

#[test]
fn bad_input_is_an_error() {
    let (s, _) = planted(1, 3, 3, 0.0, 1);
    let o = VertexTestOptions::default();
    assert!(matches!(
        two_sample_tests(&s, &[0, 0, 0, 0, 0, 0], &o),
        Err(StatsError::TooFewGroups { groups: 1, n: 6 })
    ));
    assert!(matches!(
        two_sample_tests(&s, &[0, 1], &o),
        Err(StatsError::LabelCount { len: 2, n: 6 })
    ));
    assert!(matches!(
        two_sample_tests(&s, &[0, 1, 2, 0, 1, 0], &o),
        Err(StatsError::TooFewGroups { .. })
    ));
    let bad = VertexTestOptions { alpha: 1.5, ..o };
    assert!(matches!(
        two_sample_tests(&s, &[0, 0, 0, 1, 1, 1], &bad),
        Err(StatsError::Option(_))
    ));
    let short = Surface::new(vec![vec![[0.0; 3]; 2]], vec![[0.0; 3]; 3], vec![]);
    assert!(matches!(
        short,
        Err(StatsError::CloudSize { member: 0, .. })
    ));
    let face = Surface::new(vec![], vec![[0.0; 3]; 3], vec![[0, 1, 7]]);
    assert!(matches!(
        face,
        Err(StatsError::Face {
            face: 0,
            index: 7,
            ..
        })
    ));
}

/// The time of 10,000 permutations over K level 5 with 22 members (docs/results.md):
/// `cargo test --release --lib vertex::tests::ten_thousand_permutations -- --ignored
/// --nocapture`.
#[test]
#[ignore = "a timing, run by hand"]
fn ten_thousand_permutations_over_k_level_5() {
    let (s, labels) = planted(5, 11, 11, 0.02, 1);
    for tfce in [None, Some(TfceOptions::default())] {
        let o = VertexTestOptions {
            permutations: 10_000,
            tfce,
            ..Default::default()
        };
        let t = std::time::Instant::now();
        let r = two_sample_tests(&s, &labels, &o).unwrap();
        println!(
            "10,000 permutations, 22 members, {} vertices, TFCE {}: {:.2} s on {} threads",
            r.vertices,
            tfce.is_some(),
            t.elapsed().as_secs_f64(),
            rayon::current_num_threads()
        );
    }
}

/// K level `level` with the cap `z > 0.2` turned rigidly by `angle` about the x axis through
/// `(0, 0, 0.2)`: a hinge, piecewise rigid.
fn hinged(level: u32, angle: f64) -> Vec<[f64; 3]> {
    let k = crate::sphere::icosphere(level).unwrap();
    let (c, s) = (angle.cos(), angle.sin());
    k.positions()
        .iter()
        .map(|&[x, y, z]| {
            if z > 0.2 {
                let (y0, z0) = (y, z - 0.2);
                [x, c * y0 - s * z0, s * y0 + c * z0 + 0.2]
            } else {
                [x, y, z]
            }
        })
        .collect()
}

#[test]
fn local_frames_take_out_a_rigid_hinge_away_from_the_joint() {
    // Members: the sphere and itself hinged by 0.2 to 0.8 rad. In local frames of radius 0.1 √A
    // (≈ 0.35 on the unit sphere) every vertex whose neighbourhood lies on one side of the
    // joint (|z − 0.2| > 0.45) is back on the mean to rounding, though the cap moved by up to
    // 0.64 in the global frame; at the joint the hinge remains a difference.
    let k = crate::sphere::icosphere(4).unwrap();
    let (sphere, faces) = (k.positions().to_vec(), k.faces().to_vec());
    let members: Vec<Vec<[f64; 3]>> = [0.0, 0.2, 0.4, 0.6, 0.8]
        .iter()
        .map(|&a| hinged(4, a))
        .collect();
    let s = Surface::new(members.clone(), sphere.clone(), faces).unwrap();
    let l = s.localized(0.1).unwrap();
    let (mut far, mut joint, mut moved) = (0.0f64, 0.0f64, 0.0f64);
    for (i, m) in l.points.iter().enumerate() {
        for (v, x) in m.iter().enumerate() {
            let d = crate::mesh::geometry::norm(crate::mesh::geometry::sub(*x, sphere[v]));
            let g =
                crate::mesh::geometry::norm(crate::mesh::geometry::sub(members[i][v], sphere[v]));
            if (sphere[v][2] - 0.2).abs() > 0.45 {
                far = far.max(d);
                moved = moved.max(g);
            } else if (sphere[v][2] - 0.2).abs() < 0.02 {
                joint = joint.max(d);
            }
        }
    }
    assert!(far < 1e-12, "away from the joint: {far}");
    assert!(moved > 0.5, "the cap moved in the global frame: {moved}");
    assert!(joint > 1e-3, "the joint's own bend remains: {joint}");
}

#[test]
fn local_frames_are_invariant_to_each_members_rigid_motion_and_checked() {
    let (s, labels) = planted(2, 4, 4, 0.2, 3);
    let l = s.localized(0.3).unwrap();
    // Each member moved rigidly on its own: the same local points.
    let moved: Vec<Vec<[f64; 3]>> = s
        .points
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let (c, sn) = ((0.3 * i as f64).cos(), (0.3 * i as f64).sin());
            p.iter()
                .map(|&[x, y, z]| [c * x - sn * y + 1.5, sn * x + c * y - 2.0, z + i as f64])
                .collect()
        })
        .collect();
    let lm = Surface::new(moved, s.mean.clone(), s.faces.clone())
        .unwrap()
        .localized(0.3)
        .unwrap();
    let mut dev = 0.0f64;
    for (a, b) in l.points.iter().zip(&lm.points) {
        for (x, y) in a.iter().zip(b) {
            dev = dev.max(crate::mesh::geometry::norm(crate::mesh::geometry::sub(
                *x, *y,
            )));
        }
    }
    assert!(dev < 1e-12, "{dev}");
    // The option runs the same frames inside the tests, and the record says so.
    let opts = VertexTestOptions {
        permutations: 0,
        tfce: None,
        local_radius: Some(0.3),
        ..VertexTestOptions::default()
    };
    let a = two_sample_tests(&s, &labels, &opts).unwrap();
    let b = tests_of(&l, &labels, &opts).unwrap();
    assert_eq!(a, b);
    assert_eq!(a.local_radius, Some(0.3));
    // A radius outside (0, 1] is refused, by name.
    for bad in [0.0, -0.1, 1.5, f64::NAN] {
        let o = VertexTestOptions {
            local_radius: Some(bad),
            ..opts
        };
        let e = two_sample_tests(&s, &labels, &o).unwrap_err().to_string();
        assert!(e.contains("local_radius"), "{e}");
    }
}
