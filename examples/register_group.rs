//! Measures groupwise registration on a pose family against the true correspondence:
//! `cargo run --release --example register_group -- MESH SPHERE MESH SPHERE ...` (the first pair
//! is the reference; every mesh must share its connectivity, used here for scoring only).
//! Prints the Kendall distance ρ of the groupwise Karcher mean (K level 5) and of the rigid
//! chain's mean to the mean of the true correspondence (every pose sampled at the reference's
//! locations of K), and the time. With `--out DIR` first, also writes the three means over K
//! (`true_mean.obj`, `rigid_mean.obj`, `registered_mean.obj`, each optimally rotated onto the
//! true one, at unit size) and every member's registered map (`member_NN_registered_sphere.obj`)
//! for pictures.

use sphereshape::align::{align_to, AlignOptions, AlignTarget};
use sphereshape::kendall::{aligned_preshape, distance, karcher_mean, Group, Kind, MeanOptions};
use sphereshape::register::group::{register_group, GroupOptions};
use sphereshape::remesh::{interpolate, remesh, NormalSource, ParametrizedSurface};
use sphereshape::sphere::icosphere;
use sphereshape::sphere::rotation::mat_vec;

fn main() {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let out = if args.first().map(String::as_str) == Some("--out") {
        let d = std::path::PathBuf::from(args[1].clone());
        args.drain(..2);
        std::fs::create_dir_all(&d).unwrap();
        Some(d)
    } else {
        None
    };
    let members: Vec<ParametrizedSurface> = args
        .chunks(2)
        .map(|p| {
            let m = sphereshape::io::read_mesh(std::path::Path::new(&p[0]))
                .unwrap()
                .mesh;
            let s = sphereshape::io::read_mesh(std::path::Path::new(&p[1]))
                .unwrap()
                .mesh;
            ParametrizedSurface::new(m, &s).unwrap()
        })
        .collect();
    let k = icosphere(5).unwrap();
    let mo = MeanOptions::default();
    // True correspondence through the reference's map.
    let (locs, _) = members[0].locator.locate_all(k.positions());
    let truth: Vec<Vec<[f64; 3]>> = members
        .iter()
        .map(|m| {
            locs.iter()
                .map(|l| interpolate(l, m.surface.faces(), m.surface.positions()))
                .collect()
        })
        .collect();
    let true_mean = karcher_mean(&truth, Group::O3, &mo).unwrap();
    // Rigid chain: align to the reference, remesh over K.
    let t0 = std::time::Instant::now();
    let ra = remesh(&members[0], &k, NormalSource::Vertex).unwrap();
    let chain: Vec<Vec<[f64; 3]>> = members
        .iter()
        .map(|b| {
            let target = AlignTarget {
                k: k.positions().to_vec(),
                normals: ra.normals.clone(),
                positions: Some(ra.mesh.positions().to_vec()),
            };
            let al = align_to(&target, b, &AlignOptions::default()).unwrap();
            let s: Vec<[f64; 3]> = b
                .locator
                .points()
                .iter()
                .map(|p| mat_vec(&al.rotation, *p))
                .collect();
            let sm = b.surface.with_positions(s).unwrap();
            let ps = ParametrizedSurface::new(b.surface.clone(), &sm).unwrap();
            remesh(&ps, &k, NormalSource::Vertex)
                .unwrap()
                .mesh
                .positions()
                .to_vec()
        })
        .collect();
    let chain_mean = karcher_mean(&chain, Group::O3, &mo).unwrap();
    let chain_s = t0.elapsed().as_secs_f64();
    let t1 = std::time::Instant::now();
    let g = register_group(
        &members,
        &GroupOptions::default(),
        &sphereshape::progress::Silent,
    )
    .unwrap();
    let group_s = t1.elapsed().as_secs_f64();
    let d_chain_reg =
        distance(&g.chain_mean, &true_mean.mean, Group::O3, Kind::Riemannian).unwrap();
    let d_chain = distance(
        &chain_mean.mean,
        &true_mean.mean,
        Group::O3,
        Kind::Riemannian,
    )
    .unwrap();
    let d_group = distance(&g.mean, &true_mean.mean, Group::O3, Kind::Riemannian).unwrap();
    println!(
        "members {}: rho(rigid chain mean, true mean) = {:.5} ({:.1} s); rho(registered chain mean, true mean) = {:.5}; rho(groupwise mean, true mean) = {:.5} ({:.1} s, {} rounds, flips {}); ratio groupwise/rigid {:.3}",
        members.len(), d_chain, chain_s, d_chain_reg, d_group, group_s, g.rounds.len(), g.flips, d_group / d_chain
    );
    println!("rounds: {}", serde_json::to_string(&g.rounds).unwrap());
    if let Some(d) = out {
        let write = |name: &str, pts: &[[f64; 3]]| {
            let m = k.with_positions(pts.to_vec()).unwrap();
            sphereshape::io::write_mesh(&d.join(name), &m).unwrap();
        };
        write("true_mean.obj", &true_mean.mean);
        for (name, mean) in [
            ("rigid_mean.obj", &chain_mean.mean),
            ("registered_mean.obj", &g.mean),
        ] {
            let (onto, _) = aligned_preshape(&true_mean.mean, mean, Group::O3).unwrap();
            write(name, &onto);
        }
        for (i, (m, s)) in members.iter().zip(&g.spheres).enumerate() {
            let sm = m.surface.with_positions(s.clone()).unwrap();
            sphereshape::io::write_mesh(
                &d.join(format!("member_{i:02}_registered_sphere.obj")),
                &sm,
            )
            .unwrap();
        }
    }
}
