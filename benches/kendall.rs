//! Benchmarks of the Kendall shape-space core at the sizes of the targets (n = 40,962 points, the
//! vertex count of a level-6 icosphere): distance, geodesic of 10 frames, Karcher and Procrustes
//! means of 11 shapes, tangent PCA of 11 shapes, pairwise matrix of 21 shapes.
//! `validation/kendall_bench.py` times the numpy reference on the same operations.

use criterion::{criterion_group, criterion_main, Criterion};
use sphereshape::kendall::{
    distance, geodesic, karcher_mean, pairwise_distances, preshape, procrustes_mean, tangent_pca,
    Group, Kind, MeanOptions,
};
use sphereshape::optim::SplitMix64 as Rng;
use std::hint::black_box;
use std::time::Duration;

#[path = "../tests/suite/clouds.rs"]
mod clouds;
use clouds::{add_quadratic_field, fibonacci_sphere};

const N: usize = 40_962;

/// A bumpy ellipsoid at Fibonacci-sphere points, deformed by a random quadratic field (shapes
/// about 0.1–0.2 rad apart, like the reference script's), then rotated and translated.
fn shape(rng: &mut Rng) -> Vec<[f64; 3]> {
    let coef: Vec<f64> = (0..27).map(|_| rng.normal() * 0.1).collect();
    let r = sphereshape::sphere::rotation::quaternion_to_matrix([
        rng.normal(),
        rng.normal(),
        rng.normal(),
        rng.normal(),
    ]);
    fibonacci_sphere(N)
        .into_iter()
        .map(|s| {
            let bump = 1.0 + 0.2 * (3.0 * s[0]).sin() * (2.0 * s[1]).cos();
            let b = [s[0] * bump, 0.7 * s[1] * bump, 0.5 * s[2] * bump];
            let d = add_quadratic_field(b, &coef);
            let mut out = [0.0; 3];
            for (j, o) in out.iter_mut().enumerate() {
                *o = r[j][0] * d[0] + r[j][1] * d[1] + r[j][2] * d[2] + 0.5;
            }
            out
        })
        .collect()
}

fn benches(c: &mut Criterion) {
    let mut rng = Rng(2026);
    let raw: Vec<Vec<[f64; 3]>> = (0..21).map(|_| shape(&mut rng)).collect();
    let pre: Vec<Vec<[f64; 3]>> = raw.iter().map(|x| preshape(x).unwrap()).collect();
    let eleven = &pre[..11];
    let opts = MeanOptions::default();

    let m = karcher_mean(eleven, Group::O3, &opts).unwrap();
    eprintln!(
        "Karcher mean of 11 at n = {N}: {} iterations, {} rejected, tangent-mean norm {:.2e}, \
         max ρ {:.3}",
        m.iterations, m.rejected_steps, m.gradient_norm, m.max_distance
    );
    let d = pairwise_distances(&pre, Group::O3, Kind::Riemannian).unwrap();
    let dmax = d.iter().flatten().copied().fold(0.0, f64::max);
    eprintln!("pairwise distances of 21: max ρ {dmax:.3}");

    let mut g = c.benchmark_group("kendall");
    g.bench_function("distance_O3_preshapes_n40962", |b| {
        b.iter(|| {
            distance(
                black_box(&pre[0]),
                black_box(&pre[1]),
                Group::O3,
                Kind::Riemannian,
            )
        })
    });
    g.bench_function("distance_SO3_preshapes_n40962", |b| {
        b.iter(|| {
            distance(
                black_box(&pre[0]),
                black_box(&pre[1]),
                Group::SO3,
                Kind::Riemannian,
            )
        })
    });
    g.bench_function("distance_O3_raw_n40962", |b| {
        b.iter(|| {
            distance(
                black_box(&raw[0]),
                black_box(&raw[1]),
                Group::O3,
                Kind::Riemannian,
            )
        })
    });
    g.bench_function("geodesic_10_frames_n40962", |b| {
        b.iter(|| {
            geodesic(black_box(&pre[0]), black_box(&pre[1]), Group::O3)
                .unwrap()
                .frames(10)
        })
    });
    // The same with the ten output buffers reused: what is left is the arithmetic, without the
    // first-touch page faults of ten fresh 1 MB frames (glibc returns freed 1 MB blocks to the
    // OS, so every iteration of the bench above faults them in again).
    let mut buffers = vec![vec![[0.0f64; 3]; N]; 10];
    g.bench_function("geodesic_10_frames_reused_buffers_n40962", |b| {
        b.iter(|| {
            let geo = geodesic(black_box(&pre[0]), black_box(&pre[1]), Group::O3).unwrap();
            for (k, out) in buffers.iter_mut().enumerate() {
                geo.point_into(k as f64 / 9.0, out).unwrap();
            }
        })
    });
    g.sample_size(10).measurement_time(Duration::from_secs(4));
    g.bench_function("karcher_mean_11_n40962", |b| {
        b.iter(|| karcher_mean(black_box(eleven), Group::O3, &opts))
    });
    g.bench_function("procrustes_mean_11_n40962", |b| {
        b.iter(|| procrustes_mean(black_box(eleven), Group::O3, &opts))
    });
    g.bench_function("tangent_pca_11_n40962", |b| {
        b.iter(|| tangent_pca(black_box(eleven), &m.mean, Group::O3))
    });
    g.bench_function("pairwise_21_n40962", |b| {
        b.iter(|| pairwise_distances(black_box(&pre), Group::O3, Kind::Riemannian))
    });
    g.finish();
}

criterion_group!(kendall, benches);
criterion_main!(kendall);
