//! Refinement of an existing bijective spherical map by the finest-level solver.

use super::level::relax_level;
use super::remesh_terms::Prepared;
use super::{
    check_input, input_frames, metrics, LevelStats, ParamError, ParamOptions, Parametrization,
    PhaseTimes,
};
use crate::mesh::connectivity::Connectivity;
use crate::mesh::Mesh;
use crate::progress::{Progress, Silent};
use std::time::Instant;

/// Refines an existing bijective spherical map `init` of `mesh` (#V by 3 unit points, same vertex
/// order, e.g. the output of another energy or another tool) by the finest-level solver of
/// [`parametrize`](super::parametrize) under `opts`: its Newton sweeps (up to [`ParamOptions::final_sweeps`]), the
/// optional L-BFGS stage and the final guard pass. Every step is flip-free, so the result is
/// bijective like the input. The input must have every spherical triangle positively oriented
/// (exact predicate) and cover degree 1 (|Σ signed areas / 4π − 1| ≤ 1e-6); its points must
/// have norm 1 within 1e-9 (they are renormalized).
///
/// Tolerances: 1e-9 on the norm accepts maps written by other tools with 10 significant digits
/// (ours round-trip exactly); the cover degree of a closed map is an integer (with every triangle
/// positive, the number of times the sphere is covered), and the rounding of the signed-area sum
/// stays below 1e-10 at a million triangles, so 1e-6 separates 1 from every other value with a
/// wide margin.
pub fn refine(
    mesh: &Mesh,
    init: &[[f64; 3]],
    opts: &ParamOptions,
) -> Result<Parametrization, ParamError> {
    refine_with_progress(mesh, init, opts, &Silent)
}

/// [`refine`] reporting its phases ("final sweeps") to `progress`.
pub(crate) fn refine_with_progress(
    mesh: &Mesh,
    init: &[[f64; 3]],
    opts: &ParamOptions,
    progress: &dyn Progress,
) -> Result<Parametrization, ParamError> {
    let t0 = Instant::now();
    check_input(mesh, opts)?;
    let nv = mesh.num_vertices();
    if init.len() != nv {
        return Err(ParamError::InitSize {
            got: init.len(),
            expected: nv,
        });
    }
    let mut sphere = Vec::with_capacity(nv);
    for (v, p) in init.iter().enumerate() {
        let norm = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
        // Written so that NaN fails too.
        if norm.is_nan() || (norm - 1.0).abs() > 1e-9 {
            return Err(ParamError::InitNotUnit {
                vertex: v as u32,
                norm,
            });
        }
        sphere.push(p.map(|t| t / norm));
    }
    let degree = crate::sphere::spherical::check_cover(&sphere, mesh.faces())
        .map_err(|f| ParamError::InitFlipped { face: f as u32 })?;
    if degree.is_nan() || (degree - 1.0).abs() > 1e-6 {
        return Err(ParamError::InitCover(degree));
    }
    let check_s = t0.elapsed().as_secs_f64();
    let conn = Connectivity::new(mesh);
    let frames = input_frames(mesh);
    let area: f64 = frames.iter().map(|s| s.area).sum();
    let live: Vec<u32> = (0..mesh.num_faces() as u32).collect();
    let remesh = opts.remesh.map(|t| Prepared::new(mesh, t));
    let relaxed = relax_level(
        opts,
        opts.guard(),
        remesh.as_ref(),
        &conn,
        &mut sphere,
        &frames,
        &live,
        area,
        opts.final_sweeps,
        true,
        progress,
    );
    let t_metrics = Instant::now();
    let metrics = metrics::measure(
        mesh.faces(),
        &frames,
        &sphere,
        opts.flatten,
        opts.stretch6_weight,
    );
    let time_s = t0.elapsed().as_secs_f64();
    let phases = PhaseTimes {
        check_s,
        final_sweeps_s: relaxed.sweeps_s,
        lbfgs_s: relaxed.lbfgs_s,
        newton_s: relaxed.newton_s,
        polish_s: relaxed.polish_s,
        metrics_s: t_metrics.elapsed().as_secs_f64(),
        ..PhaseTimes::default()
    };
    Ok(Parametrization {
        sphere,
        levels: vec![LevelStats {
            vertices: nv,
            energy: relaxed.energy,
            sweeps: relaxed.history.len() - 1,
            history: relaxed.history,
            time_s,
        }],
        metrics,
        phases,
        decimation_time_s: 0.0,
        time_s,
    })
}
