//! Stage *register*: the aligned members registered groupwise (optional), through the cache.

use super::records::{MemberRecord, RegisterSummary};
use super::work::*;
use crate::pipeline::cache::{key, points_from_bytes, points_to_bytes, Key};
use crate::pipeline::PipelineError;
use crate::register::group::{register_group, GroupOptions, MemberCheck};
use crate::remesh::ParametrizedSurface;
use crate::sphere::rotation::{mat_vec, IDENTITY};
use rayon::prelude::*;

/// Stage *register*: the aligned good members registered groupwise with `g` (its level set to
/// the study's), through the cache (`cache/register`); their registered maps (already in the
/// reference's frame) replace the aligned ones. Returns the registration's key.
pub(super) fn register_stage(
    s: &Stages,
    work: &mut [Work],
    records: &mut [MemberRecord],
    g: &GroupOptions,
) -> Result<String, PipelineError> {
    let g = GroupOptions {
        level: s.opts.level,
        ..g.clone()
    };
    let good: Vec<usize> = (0..work.len())
        .filter(|&i| work[i].sphere.is_some())
        .collect();
    let mut parts = vec![serde_json::to_string(&g).unwrap_or_default()];
    for &i in &good {
        parts.push(work[i].key().0);
        parts.push(serde_json::to_string(&work[i].rotation).unwrap_or_default());
    }
    let refs: Vec<&str> = parts.iter().map(String::as_str).collect();
    let gk = key("register", &refs);
    let member_key = |j: usize| Key(format!("{}-{j}", gk.0));
    let cached: Option<Vec<Vec<[f64; 3]>>> = good
        .iter()
        .enumerate()
        .map(|(j, &i)| {
            let n = work[i].sphere.as_ref().map_or(0, Vec::len);
            s.cache
                .get("register", &member_key(j), "bin")
                .and_then(|b| points_from_bytes(&b))
                .filter(|p| p.len() == n)
        })
        .collect();
    // The members' registration checks beside their maps (absent from caches written before
    // them: the checks are then unknown, the maps still valid).
    let cached_checks: Vec<MemberCheck> = (0..good.len())
        .map(|j| {
            s.cache
                .get("register", &member_key(j), "json")
                .and_then(|b| serde_json::from_slice(&b).ok())
                .unwrap_or_default()
        })
        .collect();
    let from_cache = cached.is_some();
    let (spheres, checks) = match cached {
        Some(c) if good.len() >= 2 => (c, cached_checks),
        _ if good.len() < 2 => (Vec::new(), Vec::new()),
        _ => {
            let surfaces: Vec<ParametrizedSurface> = good
                .iter()
                .map(|&i| {
                    let w = &work[i];
                    let aligned = w
                        .sphere
                        .as_ref()
                        .map(|sp| sp.iter().map(|p| mat_vec(&w.rotation, *p)).collect())
                        .unwrap_or_default();
                    w.surface(s.k, aligned)
                })
                .collect::<Result<_, _>>()?;
            let r = register_group(&surfaces, &g, s.progress)?;
            for (j, (sphere, check)) in r.spheres.iter().zip(&r.members).enumerate() {
                s.cache
                    .put("register", &member_key(j), "bin", &points_to_bytes(sphere))?;
                let json = serde_json::to_vec(check).unwrap_or_default();
                s.cache.put("register", &member_key(j), "json", &json)?;
            }
            (r.spheres, r.members)
        }
    };
    let summaries: Vec<Option<RegisterSummary>> = good
        .par_iter()
        .zip(&spheres)
        .zip(&checks)
        .map(|((&i, sphere), check)| {
            let w = &work[i];
            let mesh = w.mesh.as_ref()?;
            let aligned: Vec<[f64; 3]> = w
                .sphere
                .as_ref()?
                .iter()
                .map(|p| mat_vec(&w.rotation, *p))
                .collect();
            let before = crate::param::metrics::measure_map(mesh, &aligned);
            let after = crate::param::metrics::measure_map(mesh, sphere);
            let moved: f64 = aligned
                .iter()
                .zip(sphere)
                .map(|(a, b)| crate::sphere::spherical::arc(*a, *b))
                .sum::<f64>()
                / aligned.len().max(1) as f64;
            let log2 = |m: &crate::param::metrics::MapMetrics| {
                m.energies.get("log2").copied().unwrap_or(f64::NAN)
            };
            Some(RegisterSummary {
                log2_before: log2(&before),
                log2_after: log2(&after),
                max_anisotropy_after: after.max_anisotropy,
                flips: after.flips,
                cover_degree: after.cover_degree,
                mean_move_deg: moved.to_degrees(),
                confidence: check.confidence,
                distortion: check.distortion,
                warnings: check.warnings.clone(),
                cached: from_cache,
            })
        })
        .collect();
    for ((&i, sphere), summary) in good.iter().zip(spheres).zip(summaries) {
        work[i].sphere = Some(sphere);
        work[i].rotation = IDENTITY;
        records[i].register = summary;
    }
    Ok(gk.0)
}
