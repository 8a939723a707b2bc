//! Alignment of two parametrizations at K level 5 (10,242 points): the whole `align_to` with the
//! default options (normal grid, coarse search, descent from the top candidates, selection;
//! target ≤ 1 s), and one
//! exact evaluation of H with its gradient, the unit of work of the descent. Case: `paper/spot_hr`
//! against itself with its sphere rotated by a fixed rotation.
//!
//! `cargo bench --bench align`.

mod shared;

use criterion::{criterion_group, criterion_main, Criterion};
use sphereshape::align::Evaluator;
use sphereshape::align::{align_to, AlignOptions, AlignTarget};
use sphereshape::procrustes::Group;
use sphereshape::remesh::{NormalSource, ParametrizedSurface};
use sphereshape::sphere::icosphere;
use sphereshape::sphere::rotation::{exp_so3, mat_t_vec};
use std::hint::black_box;

fn benches(c: &mut Criterion) {
    let Some((surf, sphere)) = shared::parametrized("paper/spot_hr.obj", "align bench") else {
        return;
    };
    let r_true = exp_so3([0.9, -1.4, 0.6]);
    let rotated = sphere
        .with_positions(
            sphere
                .positions()
                .iter()
                .map(|q| mat_t_vec(&r_true, *q))
                .collect(),
        )
        .expect("same size");
    let pa = ParametrizedSurface::new(surf.clone(), &sphere).expect("valid");
    let pb = ParametrizedSurface::new(surf, &rotated).expect("valid");
    let k = icosphere(5).expect("level 5");
    let target = AlignTarget::new(&pa, 5, NormalSource::Vertex).expect("valid");
    let na = target.normals.clone();
    let mut g = c.benchmark_group("align_spot_hr_level5");
    g.sample_size(10);
    g.bench_function("coarse_and_refine", |b| {
        b.iter(|| {
            let r = align_to(black_box(&target), &pb, &AlignOptions::default()).expect("aligns");
            black_box(r.h)
        })
    });
    let mut ev = Evaluator::new(&na, k.positions(), &pb, NormalSource::Vertex, Group::O3);
    g.sample_size(30);
    g.bench_function("exact_eval_with_gradient", |b| {
        b.iter(|| black_box(ev.eval(&r_true, true).expect("finite").h))
    });
    g.finish();
}

criterion_group!(align_benches, benches);
criterion_main!(align_benches);
