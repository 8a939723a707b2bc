//! The bijective final step of a registration: the warp applied to B's rotated vertices, the
//! few faces it flips untangled ([`super::untangle`]), else the homotopy projection along the
//! warp path ([`super::project`]), and the check every output passes (every face strictly
//! positive by the exact orientation test, cover degree 1).

use super::objective::covers_once;
use super::optimize::WarpRun;
use super::warp::{Step, Warp};
use super::Registration;
use super::{project, untangle, FinalStep, RegisterError, RegisterOptions, RegisterTimes};
use crate::mesh::connectivity::Connectivity;
use crate::param::metrics::{measure_map, MapMetrics};
use crate::progress::{phase, Progress};
use crate::remesh::ParametrizedSurface;
use crate::sphere::rotation::{mat_vec, rotation_angle, Mat3};
use crate::sphere::spherical::check_cover;
use std::time::Instant;

/// Applies the warp to B's rotated vertices, makes the map bijective (untangling, else the
/// homotopy projection), checks and measures it.
pub(crate) fn bijective_map(
    b: &ParametrizedSurface,
    rotation: &Mat3,
    run: &WarpRun,
    opts: &RegisterOptions,
    progress: &dyn Progress,
    times: &mut RegisterTimes,
) -> Result<Registration, RegisterError> {
    let t = Instant::now();
    let start: Vec<[f64; 3]> = b
        .locator
        .points()
        .iter()
        .map(|p| mat_vec(rotation, *p))
        .collect();
    let conn = Connectivity::new(&b.surface);
    let targets = run.warp.apply_all(&start);
    let weights = untangle::data_weights(&conn, &targets);
    let mut sphere = targets.clone();
    let untangled = phase(progress, "untangling", None, || {
        untangle::untangle(&conn, &mut sphere, &targets, &weights, &opts.untangle)
    });
    // A map with no flipped face can still wrap the sphere twice (B's triangles far larger
    // than the warp's scale of variation): that is a failure of the untangling too.
    let wraps = untangled.flips == 0 && !covers_once(&sphere, b.surface.faces());
    let projection = if untangled.flips > 0 || wraps {
        // The fallback: the homotopy along the warp path from the rigid map, whose every move is
        // flip-free (so the cover degree stays 1).
        sphere = start.clone();
        let n = opts.projection_steps;
        let path = |k: usize| -> Vec<[f64; 3]> {
            let s = k as f64 / n as f64;
            Warp {
                steps: run
                    .warp
                    .steps
                    .iter()
                    .map(|st| Step {
                        degree: st.degree,
                        coeffs: st.coeffs.iter().map(|c| c * s).collect(),
                    })
                    .collect(),
            }
            .apply_all(&start)
        };
        Some(phase(progress, "projection", None, || {
            project::project(&conn, &mut sphere, &path, n, opts.projection_passes)
        }))
    } else {
        None
    };
    times.untangle_s = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let degree =
        check_cover(&sphere, b.surface.faces()).map_err(|face| RegisterError::Flipped { face })?;
    if (degree - 1.0).abs() > 1e-6 {
        return Err(RegisterError::CoverDegree { degree });
    }
    let (before, after) = phase(progress, "check", None, || {
        rayon::join(
            || measure_map(&b.surface, &start),
            || measure_map(&b.surface, &sphere),
        )
    });
    let gaps: Vec<f64> = sphere
        .iter()
        .zip(&targets)
        .map(|(a, b)| crate::sphere::spherical::arc(*a, *b))
        .collect();
    times.check_s = t.elapsed().as_secs_f64();
    let log2 = |m: &MapMetrics| m.energies.get("log2").copied().unwrap_or(f64::NAN);
    Ok(Registration {
        rotation: *rotation,
        rotation_angle_deg: rotation_angle(rotation).to_degrees(),
        rigid_winner: true,
        candidates: Vec::new(),
        ambiguous: false,
        distortion: f64::NAN,
        basin_margin: None,
        confidence: f64::NAN,
        warnings: Vec::new(),
        warp: run.warp.clone(),
        iterations: run.steps.iter().map(|s| s.iterations).sum(),
        steps: run.steps.clone(),
        objective_before: run.before,
        objective_after: run.after,
        final_step: FinalStep {
            target_flips: untangled.target_flips,
            untangle: untangled,
            projection,
            spectral_dropped: false,
            mean_gap: gaps.iter().sum::<f64>() / gaps.len().max(1) as f64,
            max_gap: gaps.iter().copied().fold(0.0, f64::max),
        },
        flips: after.flips,
        cover_degree: after.cover_degree,
        log2_before: log2(&before),
        log2_after: log2(&after),
        max_anisotropy_before: before.max_anisotropy,
        max_anisotropy_after: after.max_anisotropy,
        times: RegisterTimes::default(),
        time_s: 0.0,
        options: opts.clone(),
        sphere,
        targets,
    })
}
