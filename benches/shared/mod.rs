//! What the benches share: a mesh of `../shared/data` with its default parametrization,
//! computed once at start-up.

use sphereshape::io::read_mesh;
use sphereshape::mesh::Mesh;
use sphereshape::param::{parametrize, ParamOptions};
use std::path::Path;

/// The mesh at `../shared/data/{rel}` and its sphere mesh (the same faces at the default
/// parametrization's sphere points); `None`, after a `SKIPPED` line naming `bench`, when the
/// data is not there.
pub fn parametrized(rel: &str, bench: &str) -> Option<(Mesh, Mesh)> {
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data");
    let Ok(m) = read_mesh(&data.join(rel)) else {
        eprintln!("SKIPPED {bench}: ../shared/data/{rel} not found");
        return None;
    };
    let p = parametrize(
        &m.mesh,
        &ParamOptions::default(),
        &sphereshape::progress::Silent,
    )
    .expect("genus 0");
    let sphere = m.mesh.with_positions(p.sphere).expect("same size");
    Some((m.mesh, sphere))
}
