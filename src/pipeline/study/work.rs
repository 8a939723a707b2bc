//! What the per-member stages share: the state of one member through them, the options,
//! cache, K and progress, the batches of parallel work, the cache's entries of points and
//! summary, and the stages' timing.

use super::options::StudyOptions;
use crate::mesh::Mesh;
use crate::pipeline::cache::{points_from_bytes, points_to_bytes, Cache, Key};
use crate::pipeline::PipelineError;
use crate::progress::Progress;
use crate::remesh::ParametrizedSurface;
use crate::sphere::rotation::{Mat3, IDENTITY};
use rayon::prelude::*;
use serde::de::DeserializeOwned;
use serde::Serialize;
use std::time::Instant;

/// The state of one member through the stages (internal).
pub(super) struct Work {
    /// The mesh (after the param stage).
    pub(super) mesh: Option<Mesh>,
    /// Its parametrization's cache key.
    pub(super) param_key: Option<Key>,
    /// Its sphere points, `None` once the member failed.
    pub(super) sphere: Option<Vec<[f64; 3]>>,
    /// R̂ of its alignment (identity for the reference and after registration).
    pub(super) rotation: Mat3,
    /// Its remesh over K.
    pub(super) cloud: Option<Vec<[f64; 3]>>,
}

impl Work {
    /// The state of a member whose parametrization failed.
    pub(super) fn failed() -> Self {
        Work {
            mesh: None,
            param_key: None,
            sphere: None,
            rotation: IDENTITY,
            cloud: None,
        }
    }

    /// The parametrization key, or the empty key.
    pub(super) fn key(&self) -> Key {
        self.param_key.clone().unwrap_or(Key(String::new()))
    }

    /// The member's mesh with sphere points `sphere` (K when the mesh is missing).
    pub(super) fn surface(
        &self,
        k: &Mesh,
        sphere: Vec<[f64; 3]>,
    ) -> Result<ParametrizedSurface, PipelineError> {
        let mesh = self.mesh.clone().unwrap_or_else(|| k.clone());
        Ok(ParametrizedSurface::from_points(mesh, sphere)?)
    }

    /// The member's mesh with its (unaligned) sphere points.
    pub(super) fn parametrized(&self, k: &Mesh) -> Result<ParametrizedSurface, PipelineError> {
        self.surface(k, self.sphere.clone().unwrap_or_default())
    }
}

/// What every stage shares: the options, the cache, K and the progress sink.
pub(super) struct Stages<'a> {
    pub(super) opts: &'a StudyOptions,
    pub(super) cache: &'a Cache,
    pub(super) k: &'a Mesh,
    pub(super) progress: &'a dyn Progress,
}

/// Runs `f` over `items` `jobs` at a time (0: all at once), reporting each finished batch.
pub(super) fn in_batches<T: Send, R: Send>(
    items: Vec<T>,
    jobs: usize,
    progress: &dyn Progress,
    f: impl Fn(T) -> R + Sync + Send,
) -> Vec<R> {
    let batch = if jobs == 0 {
        rayon::current_num_threads().max(1)
    } else {
        jobs
    };
    let mut out = Vec::with_capacity(items.len());
    let mut it = items.into_iter().peekable();
    while it.peek().is_some() {
        let chunk: Vec<T> = it.by_ref().take(batch).collect();
        out.extend(chunk.into_par_iter().map(&f).collect::<Vec<R>>());
        progress.advance(out.len() as u64);
    }
    out
}

/// Points and summary of a cache entry (`stage/key.bin` and `.json`) with `n` points, marked
/// cached; `None` when missing, unreadable or of another size.
pub(super) fn cache_get<S: DeserializeOwned>(
    cache: &Cache,
    stage: &str,
    k: &Key,
    n: usize,
    mark: impl Fn(&mut S),
) -> Option<(Vec<[f64; 3]>, S)> {
    let p = points_from_bytes(&cache.get(stage, k, "bin")?)?;
    let mut s = serde_json::from_slice::<S>(&cache.get(stage, k, "json")?).ok()?;
    if p.len() != n {
        return None;
    }
    mark(&mut s);
    Some((p, s))
}

/// Stores points and summary as a cache entry (`stage/key.bin` and `.json`).
pub(super) fn cache_put<S: Serialize>(
    cache: &Cache,
    stage: &str,
    k: &Key,
    points: &[[f64; 3]],
    summary: &S,
) -> Result<(), PipelineError> {
    cache.put(stage, k, "bin", &points_to_bytes(points))?;
    cache.put(
        stage,
        k,
        "json",
        serde_json::to_string(summary)
            .unwrap_or_default()
            .as_bytes(),
    )?;
    Ok(())
}

/// Runs `f`, recording its seconds under `stage` in `times`.
pub(super) fn timed<R>(times: &mut Vec<(String, f64)>, stage: &str, f: impl FnOnce() -> R) -> R {
    let t = Instant::now();
    let r = f();
    times.push((stage.to_string(), t.elapsed().as_secs_f64()));
    r
}
