//! Remeshing over the icosphere K: building the locator, locating + interpolating all K
//! vertices (target: `paper/bunny_hr` at level 6, 40,962 points, ≤ 0.2 s), and the
//! quality report (sampled distances), on a parametrization computed once at start-up.
//!
//! `cargo bench --bench remesh`.

mod shared;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use sphereshape::remesh::{quality_report, remesh, NormalSource, ParametrizedSurface};
use sphereshape::sphere::icosphere;
use std::hint::black_box;

fn benches(c: &mut Criterion) {
    let Some((surf, sphere)) = shared::parametrized("paper/bunny_hr.obj", "remesh bench") else {
        return;
    };
    let k = icosphere(6).expect("level 6");
    let mut g = c.benchmark_group("remesh_bunny_hr_level6");
    g.sample_size(20);
    g.throughput(Throughput::Elements(k.num_vertices() as u64));
    g.bench_function("index_locate_interpolate", |b| {
        b.iter(|| {
            let ps = ParametrizedSurface::new(black_box(surf.clone()), &sphere).expect("valid");
            let r = remesh(&ps, &k, NormalSource::Vertex).expect("valid");
            black_box(r.counters.fallbacks)
        })
    });
    let ps = ParametrizedSurface::new(surf.clone(), &sphere).expect("valid");
    g.bench_function("locate_interpolate_only", |b| {
        b.iter(|| {
            let r = remesh(black_box(&ps), &k, NormalSource::Vertex).expect("valid");
            black_box(r.counters.steps)
        })
    });
    let r = remesh(&ps, &k, NormalSource::Vertex).expect("valid");
    g.sample_size(10);
    g.bench_function("quality_report", |b| {
        b.iter(|| black_box(quality_report(&surf, &r.mesh).hausdorff_rel))
    });
    g.finish();
}

criterion_group!(remesh_benches, benches);
criterion_main!(remesh_benches);
