//! Stage *align*: the reference chosen (named, first, or the medoid of the coarse clouds) and
//! every good member aligned to it, through the cache.

use super::records::{AlignSummary, MemberRecord};
use super::work::*;
use crate::align::{align_to, AlignTarget};
use crate::mesh::Mesh;
use crate::pipeline::cache::{key, Key};
use crate::pipeline::PipelineError;
use crate::remesh::{remesh, NormalSource};
use crate::sphere::icosphere;
use crate::sphere::rotation::mat_t_vec;
use rayon::prelude::*;
use std::time::Instant;

/// The reference: the named member if it parametrized, else (without a name) the first good
/// member.
pub(super) fn choose_reference(records: &[MemberRecord], reference: Option<&str>) -> Option<usize> {
    match reference {
        Some(r) => records
            .iter()
            .position(|m| (m.name == r || m.path == r) && m.is_ok()),
        None => records.iter().position(MemberRecord::is_ok),
    }
}

/// One member aligned to `target` through the cache (`cache/align`, key `ak`).
pub(super) fn align_member(
    s: &Stages,
    target: &AlignTarget,
    w: &Work,
    ak: &Key,
) -> Result<AlignSummary, PipelineError> {
    if let Some(b) = s.cache.get("align", ak, "json") {
        if let Ok(mut a) = serde_json::from_slice::<AlignSummary>(&b) {
            a.cached = true;
            return Ok(a);
        }
    }
    let a = align_to(target, &w.parametrized(s.k)?, &s.opts.align)?;
    let summary = AlignSummary {
        rotation: a.rotation,
        rotation_angle_deg: a.rotation_angle_deg,
        h_per_point: a.h_per_point,
        ambiguous: a.ambiguous,
        warning: a.warning(),
        time_s: a.time_s,
        cached: false,
    };
    s.cache.put(
        "align",
        ak,
        "json",
        serde_json::to_string(&summary)
            .unwrap_or_default()
            .as_bytes(),
    )?;
    Ok(summary)
}

/// Stage *align*: every good member but the reference `r` aligned to it (phase "align"); a
/// failure drops the member.
pub(super) fn align_stage(
    s: &Stages,
    work: &mut [Work],
    records: &mut [MemberRecord],
    r: usize,
) -> Result<(), PipelineError> {
    let level = s.opts.level.min(s.opts.align.level);
    let target = AlignTarget::new(&work[r].parametrized(s.k)?, level, s.opts.align.normals)?;
    let ref_key = work[r].key();
    let align_json = serde_json::to_string(&s.opts.align).unwrap_or_default();
    let level = level.to_string();
    let todo: Vec<(usize, &Work)> = work
        .iter()
        .enumerate()
        .filter(|(i, w)| *i != r && w.sphere.is_some())
        .collect();
    s.progress.begin("align", Some(todo.len() as u64));
    let aligned = in_batches(todo, s.opts.jobs, s.progress, |(i, w)| {
        let t0 = Instant::now();
        let ak = key("align", &[&w.key().0, &ref_key.0, &align_json, &level]);
        let res = align_member(s, &target, w, &ak);
        let dt = match &res {
            Ok(a) if a.cached => 0.0,
            _ => t0.elapsed().as_secs_f64(),
        };
        (i, res, dt)
    });
    s.progress.end();
    for (i, res, dt) in aligned {
        match res {
            Ok(a) => {
                work[i].rotation = a.rotation;
                records[i].time_s += dt;
                records[i].align = Some(a);
            }
            Err(e) => {
                records[i].fail(&format!("alignment: {e}"));
                work[i].sphere = None;
            }
        }
    }
    Ok(())
}

/// The member's rigidly aligned map remeshed over `k` (for the medoid pass).
pub(super) fn coarse_cloud(s: &Stages, w: &Work, k: &Mesh) -> Result<Vec<[f64; 3]>, PipelineError> {
    let ps = w.parametrized(s.k)?;
    let k_turned = k.with_positions(
        k.positions()
            .iter()
            .map(|v| mat_t_vec(&w.rotation, *v))
            .collect(),
    )?;
    Ok(remesh(&ps, &k_turned, NormalSource::Vertex)?
        .mesh
        .positions()
        .to_vec())
}

/// Stage *reference* (without a named one): every good member aligned to `first`, remeshed over
/// K of level [`super::options::MEDOID_LEVEL`], and the member with the least sum of Kendall
/// distances to the others (ties to the earlier input). Returns it and the rule in words.
pub(super) fn medoid_reference(
    s: &Stages,
    work: &mut [Work],
    records: &mut [MemberRecord],
    first: usize,
) -> Result<(usize, String), PipelineError> {
    align_stage(s, work, records, first)?;
    let level = s.opts.level.min(super::options::MEDOID_LEVEL);
    let k = icosphere(level)?;
    let good: Vec<usize> = (0..work.len())
        .filter(|&i| work[i].sphere.is_some())
        .collect();
    let clouds: Vec<Vec<[f64; 3]>> = good
        .par_iter()
        .map(|&i| coarse_cloud(s, &work[i], &k))
        .collect::<Result<_, _>>()?;
    if clouds.len() < 3 {
        return Ok((
            first,
            "the first member that parametrizes (fewer than 3 members)".into(),
        ));
    }
    let d = crate::kendall::pairwise_distances(
        &clouds,
        s.opts.group,
        crate::kendall::Kind::Riemannian,
    )?;
    let sums: Vec<f64> = d.iter().map(|row| row.iter().sum()).collect();
    let mut best = 0;
    for (j, &x) in sums.iter().enumerate() {
        if x < sums[best] {
            best = j;
        }
    }
    let medoid = good[best];
    let rule = format!(
        "the medoid of a first rigid pass (every member aligned to {} and remeshed over K level {level}; least sum of Kendall distances, {:.4})",
        records[first].name, sums[best]
    );
    Ok((medoid, rule))
}
