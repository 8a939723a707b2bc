//! Spherical parametrization: whole runs (decimation included) on fixtures, and the throughput of
//! one full relaxation sweep at the finest level (vertex updates per second), the unit of work
//! of the coarse-to-fine schedule. Per-level convergence curves are in the `levels` of
//! `sphereshape param --stats`.
//!
//! `cargo bench --bench param`.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use sphereshape::io::read_mesh;
use sphereshape::mesh::connectivity::Connectivity;
use sphereshape::mesh::geometry::surface_area;
use sphereshape::param::flatten::SurfaceFrame;
use sphereshape::param::objective::{Guard, Params};
use sphereshape::param::optimize::{colour_classes, sweep};
use sphereshape::param::{parametrize, ParamOptions};
use std::hint::black_box;
use std::path::Path;

fn benches(c: &mut Criterion) {
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data");
    let mut g = c.benchmark_group("param_whole_run");
    g.sample_size(10);
    for name in ["fixtures/spot_low", "fixtures/spot_keenan"] {
        let Ok(m) = read_mesh(&data.join(format!("{name}.obj"))) else {
            eprintln!("SKIPPED {name}: ../shared/data not found");
            continue;
        };
        let mesh = m.mesh;
        g.throughput(Throughput::Elements(mesh.num_vertices() as u64));
        g.bench_function(name, |b| {
            b.iter(|| {
                let r = parametrize(black_box(&mesh), &ParamOptions::default(), &mut |_, _| {})
                    .expect("genus 0");
                black_box(r.metrics.flips)
            })
        });
    }
    g.finish();

    let Ok(m) = read_mesh(&data.join("fixtures/spot_keenan.obj")) else {
        return;
    };
    let mesh = m.mesh;
    let opts = ParamOptions::default();
    let r = parametrize(&mesh, &opts, &mut |_, _| {}).expect("genus 0");
    let conn = Connectivity::new(&mesh);
    let s = (4.0 * std::f64::consts::PI / surface_area(&mesh)).sqrt();
    let frames: Vec<SurfaceFrame> = mesh
        .faces()
        .iter()
        .map(|f| SurfaceFrame::new(f.map(|v| mesh.positions()[v as usize].map(|x| x * s))))
        .collect();
    let params = Params {
        frames: &frames,
        energy: opts.energy,
        flatten: opts.flatten,
        w6: opts.stretch6_weight,
        inv_area: 1.0 / (4.0 * std::f64::consts::PI),
        guard: opts.max_anisotropy.map(|t| Guard {
            t_max: 0.5 * (t + 1.0 / t),
            weight: opts.guard_weight,
        }),
        inv_faces: 1.0 / mesh.num_faces() as f64,
    };
    let order: Vec<u32> = (0..mesh.num_vertices() as u32).collect();
    let classes = colour_classes(&conn, &order);
    let mut g = c.benchmark_group("param_sweep");
    g.throughput(Throughput::Elements(mesh.num_vertices() as u64));
    g.bench_function("fixtures/spot_keenan_full_sweep", |b| {
        b.iter(|| {
            let mut sphere = r.sphere.clone();
            let mut active = vec![true; mesh.num_vertices()];
            black_box(sweep(
                &params,
                &conn,
                &mut sphere,
                &classes,
                &mut active,
                0.0,
                opts.over_relaxation,
            ))
        })
    });
    g.finish();
}

criterion_group!(param, benches);
criterion_main!(param);
