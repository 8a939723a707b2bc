//! Spherical parametrization: whole runs (decimation included) on fixtures, and the cost of one
//! full relaxation sweep at the finest level (the unit of work of the coarse-to-fine schedule),
//! as the difference between `refine` with one sweep and with none. Per-level convergence curves
//! are in the `levels` of the stats JSON of `sphereshape param`.
//!
//! `cargo bench --bench param`.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use sphereshape::io::read_mesh;
use sphereshape::param::{parametrize, refine, FinalSolver, ParamOptions};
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
                let r = parametrize(
                    black_box(&mesh),
                    &ParamOptions::default(),
                    &sphereshape::progress::Silent,
                )
                .expect("genus 0");
                black_box(r.metrics.flips)
            })
        });
    }
    g.finish();

    // One full sweep at the finest level, through the public entry point: `refine` from a
    // converged map with one sweep, against the same call with none (input checks, frames and
    // the final measures); the difference of the two is one sweep over every vertex.
    let Ok(m) = read_mesh(&data.join("fixtures/spot_keenan.obj")) else {
        return;
    };
    let mesh = m.mesh;
    let r = parametrize(
        &mesh,
        &ParamOptions::default(),
        &sphereshape::progress::Silent,
    )
    .expect("genus 0");
    let mut g = c.benchmark_group("param_sweep");
    g.throughput(Throughput::Elements(mesh.num_vertices() as u64));
    for sweeps in [0usize, 1] {
        // The sweeps alone: the projected Newton rounds would run after zero sweeps too.
        let opts = ParamOptions {
            final_solver: FinalSolver::Newton,
            final_sweeps: sweeps,
            tol: 0.0,
            polish_rounds: 0,
            ..ParamOptions::default()
        };
        g.bench_function(
            format!("fixtures/spot_keenan_refine_{sweeps}_sweeps"),
            |b| b.iter(|| black_box(refine(&mesh, &r.sphere, &opts).expect("bijective").time_s)),
        );
    }
    g.finish();
}

criterion_group!(param, benches);
criterion_main!(param);
