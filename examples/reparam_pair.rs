//! The SRNF distance of two shapes over the icosphere K modulo reparametrization, with the
//! record of every step: `cargo run --release --example reparam_pair -- A.obj B.obj
//! [OPTIONS_JSON]` (remeshes over K, e.g. the `NAME_kL.obj` of `--chain-dir`; OPTIONS_JSON the
//! fields of `elastic::ReparamOptions`, default its defaults). With `--surface MESH SPHERE` after
//! B, B is that surface with its sphere map (e.g. a chain member's mesh and its registered
//! sphere) instead of its remesh. Prints the distances before and after, the time, the
//! distortion and one line per step.

use sphereshape::elastic::{srnf_reparametrize, srnf_reparametrize_surface, ReparamOptions};
use sphereshape::io::read_mesh;
use sphereshape::remesh::ParametrizedSurface;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() < 2 {
        eprintln!("usage: reparam_pair A.obj B.obj [--surface MESH SPHERE] [OPTIONS_JSON]");
        std::process::exit(2);
    }
    let a = read_mesh(std::path::Path::new(&args[0])).unwrap().mesh;
    let b = read_mesh(std::path::Path::new(&args[1])).unwrap().mesh;
    let mut rest = &args[2..];
    let mut surface = None;
    if rest.first().map(String::as_str) == Some("--surface") {
        let m = read_mesh(std::path::Path::new(&rest[1])).unwrap().mesh;
        let s = read_mesh(std::path::Path::new(&rest[2])).unwrap().mesh;
        surface = Some(ParametrizedSurface::new(m, &s).unwrap());
        rest = &rest[3..];
    }
    let opts: ReparamOptions = match rest.first() {
        Some(j) => serde_json::from_str(j).unwrap(),
        None => ReparamOptions::default(),
    };
    let r = match &surface {
        Some(ps) => srnf_reparametrize_surface(a.positions(), ps, &opts).unwrap(),
        None => srnf_reparametrize(a.positions(), b.positions(), a.faces(), &opts).unwrap(),
    };
    println!(
        "distance {:.5} -> {:.5} in {:.2} s; distortion mean |ln area| {:.4}, max {:.3}, max move {:.4} rad, flips {}; B's new map flips {}",
        r.distance_before,
        r.distance,
        r.time_s,
        r.distortion.mean_abs_log_area,
        r.distortion.max_abs_log_area,
        r.distortion.max_displacement,
        r.distortion.flips,
        r.sphere_flips
    );
    for s in &r.steps {
        println!(
            "  level {} degree {:>2}: {:>4} iterations, {:>4} evaluations, {:>3} flip rejections ({} turned at the start), {} fine halvings, d² {:.5} -> {:.5}",
            s.level,
            s.degree,
            s.iterations,
            s.evaluations,
            s.flip_rejections,
            s.turned_at_start,
            s.fine_halvings,
            s.start,
            s.end
        );
    }
}
