//! Stage *remesh*: every good member remeshed over K through its (registered) map, through
//! the cache.

use super::records::{MemberRecord, RemeshSummary};
use super::work::*;
use crate::io::write_npy_positions;
use crate::pipeline::cache::key;
use crate::pipeline::PipelineError;
use crate::remesh::{quality_report, remesh, NormalSource};
use crate::sphere::rotation::mat_t_vec;
use std::path::Path;
use std::time::Instant;

/// One member remeshed over K through its aligned (or registered) parametrization and the
/// cache (`cache/remesh`), with its quality report when asked.
pub(super) fn remesh_member(
    s: &Stages,
    w: &Work,
    register_key: Option<&str>,
) -> Result<(Vec<[f64; 3]>, RemeshSummary), PipelineError> {
    let pk = w.key();
    let rot = serde_json::to_string(&w.rotation).unwrap_or_default();
    let level = s.opts.level.to_string();
    let q = s.opts.quality.to_string();
    let rk = match register_key {
        None => key("remesh", &[&pk.0, &rot, &level, &q]),
        Some(g) => key("remesh", &[&pk.0, &rot, &level, &q, g]),
    };
    let mark = |r: &mut RemeshSummary| r.cached = true;
    if let Some(hit) = cache_get(s.cache, "remesh", &rk, s.k.num_vertices(), mark) {
        return Ok(hit);
    }
    let ps = w.parametrized(s.k)?;
    // The aligned parametrization R̂ s sampled at v is the original sampled at R̂ᵀv.
    let k_turned = s.k.with_positions(
        s.k.positions()
            .iter()
            .map(|v| mat_t_vec(&w.rotation, *v))
            .collect(),
    )?;
    let r = remesh(&ps, &k_turned, NormalSource::Vertex)?;
    let (hausdorff_rel, below_5deg_percent, warnings) = if s.opts.quality {
        let qr = quality_report(&ps.surface, &r.mesh);
        (
            Some(qr.hausdorff_rel),
            Some(qr.remesh_below_5deg_percent()),
            qr.warnings(),
        )
    } else {
        (None, None, Vec::new())
    };
    let summary = RemeshSummary {
        points: String::new(),
        hausdorff_rel,
        below_5deg_percent,
        warnings,
        cached: false,
    };
    cache_put(s.cache, "remesh", &rk, r.mesh.positions(), &summary)?;
    Ok((r.mesh.positions().to_vec(), summary))
}

/// Stage *remesh*: every good member over K (phase "remesh"), its cloud written to
/// `out/members/NAME_kL.npy`; a failure drops the member.
pub(super) fn remesh_stage(
    s: &Stages,
    out: &Path,
    work: &mut [Work],
    records: &mut [MemberRecord],
    register_key: Option<&str>,
) -> Result<(), PipelineError> {
    let todo: Vec<(usize, &Work)> = work
        .iter()
        .enumerate()
        .filter(|(_, w)| w.sphere.is_some())
        .collect();
    s.progress.begin("remesh", Some(todo.len() as u64));
    let remeshed = in_batches(todo, s.opts.jobs, s.progress, |(i, w)| {
        let t0 = Instant::now();
        let res = remesh_member(s, w, register_key);
        (i, res, t0.elapsed().as_secs_f64())
    });
    s.progress.end();
    for (i, res, dt) in remeshed {
        match res {
            Ok((p, mut r)) => {
                let file = format!("members/{}_k{}.npy", records[i].name, s.opts.level);
                write_npy_positions(&out.join(&file), &p)?;
                r.points = file;
                if !r.cached {
                    records[i].time_s += dt;
                }
                records[i].remesh = Some(r);
                work[i].cloud = Some(p);
            }
            Err(e) => records[i].fail(&format!("remesh: {e}")),
        }
    }
    Ok(())
}
