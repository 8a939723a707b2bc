//! Benchmarks of the per-vertex group tests at the size of their target: 22 members over K
//! level 5 (10,242 vertices), two groups of 11. The members are an ellipsoid deformed by a
//! random smooth field each (three waves), with a small smooth bump on half of them, so the maps
//! the permutations enhance have the smooth, clustered structure of real shape data.
//! Figures for the real horses are in docs/results.md ("Per-vertex group tests").

use criterion::{criterion_group, criterion_main, Criterion};
use sphereshape::kendall::Group;
use sphereshape::optim::SplitMix64 as Rng;
use sphereshape::stats::{tfce, two_sample_tests, vertex_tests, TfceOptions, VertexTestOptions};
use std::hint::black_box;
use std::time::Duration;

/// A member over K's vertices `k`: the ellipsoid with axes 1, 0.7, 0.5, scaled radially by a
/// random smooth field (3 random waves of amplitude 0.02, the member's own shape variation),
/// and for the second group a bump of height 0.03 around +x.
fn member(k: &[[f64; 3]], rng: &mut Rng, bumped: bool) -> Vec<[f64; 3]> {
    let waves: Vec<([f64; 3], f64)> = (0..3)
        .map(|_| {
            (
                [rng.normal(), rng.normal(), rng.normal()],
                rng.range(0.0, 6.3),
            )
        })
        .collect();
    k.iter()
        .map(|s| {
            let bump = if bumped {
                0.03 * (-((s[0] - 1.0).powi(2) + s[1] * s[1] + s[2] * s[2]) / 0.05).exp()
            } else {
                0.0
            };
            let field: f64 = waves
                .iter()
                .map(|(d, phase)| 0.02 * (d[0] * s[0] + d[1] * s[1] + d[2] * s[2] + phase).sin())
                .sum();
            let r = 1.0 + bump + field;
            [s[0] * r, 0.7 * s[1] * r, 0.5 * s[2] * r]
        })
        .collect()
}

fn benches(c: &mut Criterion) {
    let k = sphereshape::sphere::icosphere(5).unwrap();
    let mut rng = Rng(2026);
    let clouds: Vec<Vec<[f64; 3]>> = (0..22)
        .map(|i| member(k.positions(), &mut rng, i >= 11))
        .collect();
    let labels: Vec<usize> = (0..22).map(|i| usize::from(i >= 11)).collect();
    let prepare = VertexTestOptions {
        permutations: 0,
        tfce: None,
        ..VertexTestOptions::default()
    };
    let (_, surface) = vertex_tests(&clouds, k.faces(), &labels, Group::SO3, &prepare).unwrap();
    let mut map = two_sample_tests(&surface, &labels, &prepare).unwrap();
    let t = std::mem::take(&mut map.normal.statistic);

    let mut g = c.benchmark_group("stats");
    // The entry point on one map: the mesh's graph and vertex areas are built on each call
    // (most of the time); the permutations below build them once.
    g.bench_function("tfce_one_map_k5", |b| {
        b.iter(|| {
            tfce(
                black_box(&t),
                &surface.mean,
                k.faces(),
                &TfceOptions::default(),
            )
        })
    });
    g.sample_size(10).measurement_time(Duration::from_secs(10));
    for (name, with) in [("with_tfce", true), ("without_tfce", false)] {
        let opts = VertexTestOptions {
            permutations: 1000,
            tfce: with.then(TfceOptions::default),
            ..VertexTestOptions::default()
        };
        g.bench_function(
            format!("two_sample_tests_1000_permutations_{name}_k5"),
            |b| b.iter(|| two_sample_tests(black_box(&surface), &labels, &opts)),
        );
    }
    g.finish();
}

criterion_group!(stats, benches);
criterion_main!(stats);
