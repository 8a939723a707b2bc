//! Relaxation of one level of the coarse-to-fine schedule: Newton sweeps over the colour
//! classes, then, at the finest level, the optional L-BFGS stage and the final guard pass.

use super::newton::projected_newton;
use super::objective::{Guard, Objective, Params};
use super::optimize::sweep;
use super::options::{
    FinalSolver, ParamOptions, LBFGS_GUARD_FREEZE, LBFGS_MEMORY, LBFGS_PATIENCE, NEWTON_ITERATIONS,
    NEWTON_PLATEAU, NEWTON_SHARE,
};
use super::polish::polish_guard;
use super::remesh_terms::Prepared;
use super::{flatten, lbfgs};
use crate::mesh::colouring::colour_classes;
use crate::mesh::connectivity::Connectivity;
use crate::progress::Progress;
use flatten::SurfaceFrame;
use std::time::Instant;

/// What one level's relaxation did.
pub(crate) struct Relaxed {
    /// Pure energy (guard and remesh terms excluded) at the end.
    pub energy: f64,
    /// Objective (energy + remesh terms + guard) before the first sweep and after each sweep / L-BFGS
    /// iteration.
    pub history: Vec<f64>,
    /// Seconds in Newton sweeps.
    pub sweeps_s: f64,
    /// Seconds in the L-BFGS stage.
    pub lbfgs_s: f64,
    /// Seconds in the projected Newton rounds.
    pub newton_s: f64,
    /// Seconds in the final guard pass.
    pub polish_s: f64,
}

/// Objective total over the live faces (in parallel, summed in a fixed order: the same value for
/// every thread count).
pub(crate) fn total_objective(obj: &Objective, faces: &[u32]) -> f64 {
    lbfgs::total_objective_fixed(obj, faces)
}

/// Relaxes every live vertex of one level (objective: the energy, the remesh terms `remesh` if on,
/// and the guard): Newton sweeps over the colour classes until a sweep
/// gains less than [`ParamOptions::tol`] (relative) or `max_sweeps` ran, then, at the finest
/// level (`polish`), the optional L-BFGS stage and the final guard pass. At the finest level the
/// sweeps are reported to `progress` as the phase "final sweeps" (one step per sweep, the
/// objective as the note), so a long final level shows movement.
#[allow(clippy::too_many_arguments)]
pub(crate) fn relax_level(
    opts: &ParamOptions,
    guard: Option<Guard>,
    remesh: Option<&Prepared>,
    conn: &Connectivity,
    sphere: &mut [[f64; 3]],
    frames: &[SurfaceFrame],
    live: &[u32],
    area: f64,
    max_sweeps: usize,
    polish: bool,
    progress: &dyn Progress,
) -> Relaxed {
    let params = Params {
        frames,
        energy: opts.energy,
        flatten: opts.flatten,
        w6: opts.stretch6_weight,
        inv_area: 1.0 / area,
        guard,
        inv_faces: 1.0 / live.len() as f64,
        // The sliver share's price is linearized at the level's starting map (majorize–minimize,
        // see remesh_terms).
        remesh: remesh.map(|r| r.active(r.price_at(conn, sphere, frames, live, opts.flatten))),
    };
    let order: Vec<u32> = (0..conn.num_vertex_slots() as u32)
        .filter(|&v| conn.is_vertex_alive(v))
        .collect();
    let classes = colour_classes(conn, &order);
    let mut history = vec![total_objective(
        &Objective {
            params: &params,
            conn,
            sphere,
        },
        live,
    )];
    let mut active = vec![false; conn.num_vertex_slots()];
    for &v in &order {
        active[v as usize] = true;
    }
    let use_lbfgs = polish && opts.final_solver == FinalSolver::Lbfgs;
    let use_newton = polish && opts.final_solver == FinalSolver::ProjectedNewton;
    let max_sweeps = if use_lbfgs {
        max_sweeps.min(opts.lbfgs_warmup_sweeps)
    } else {
        max_sweeps
    };
    let t_sweeps = Instant::now();
    let stage = Sweeps {
        classes: &classes,
        vertices: order.len(),
        max_sweeps,
        polish,
        use_newton,
        progress,
    };
    sweep_stage(
        opts,
        &params,
        conn,
        sphere,
        &mut active,
        &mut history,
        stage,
    );
    let sweeps_s = t_sweeps.elapsed().as_secs_f64();
    let t_lbfgs = Instant::now();
    if use_lbfgs {
        let h = lbfgs_stage(opts, &params, conn, sphere, live, &order, &classes);
        history.extend_from_slice(&h[1..]);
    }
    let lbfgs_s = t_lbfgs.elapsed().as_secs_f64();
    let t_newton = Instant::now();
    if use_newton {
        newton_rounds(
            opts,
            &params,
            conn,
            sphere,
            &classes,
            &order,
            &mut active,
            &mut history,
            progress,
        );
    }
    let newton_s = t_newton.elapsed().as_secs_f64();
    let t_polish = Instant::now();
    if let (true, Some(tau)) = (polish, opts.max_anisotropy) {
        polish_guard(
            &params,
            conn,
            sphere,
            live,
            tau,
            opts.polish_rounds,
            opts.over_relaxation,
        );
    }
    Relaxed {
        energy: pure_energy(&params, conn, sphere, live),
        history,
        sweeps_s,
        lbfgs_s,
        newton_s,
        polish_s: t_polish.elapsed().as_secs_f64(),
    }
}

/// The energy alone (no guard, no remesh terms) of `params` over the faces `live`: what a
/// level reports.
fn pure_energy(params: &Params, conn: &Connectivity, sphere: &[[f64; 3]], live: &[u32]) -> f64 {
    let pure = Params {
        guard: None,
        remesh: None,
        ..*params
    };
    total_objective(
        &Objective {
            params: &pure,
            conn,
            sphere,
        },
        live,
    )
}

/// The sweep stage of one level: its colour classes, the number of live vertices, the most
/// sweeps, whether it is the finest level (`polish`: reported as "final sweeps") and whether
/// the projected Newton rounds follow.
struct Sweeps<'a> {
    classes: &'a [Vec<u32>],
    vertices: usize,
    max_sweeps: usize,
    polish: bool,
    use_newton: bool,
    progress: &'a dyn Progress,
}

/// Newton sweeps over the colour classes until a sweep gains less than `opts.tol` (relative),
/// no vertex moves, the Newton rounds take over (an active set small and no longer shrinking,
/// [`NEWTON_SHARE`], [`NEWTON_PLATEAU`]) or `stage.max_sweeps` ran; appends each sweep's
/// objective to `history`.
fn sweep_stage(
    opts: &ParamOptions,
    params: &Params,
    conn: &Connectivity,
    sphere: &mut [[f64; 3]],
    active: &mut Vec<bool>,
    history: &mut Vec<f64>,
    stage: Sweeps,
) {
    let Sweeps {
        classes,
        vertices,
        max_sweeps,
        polish,
        use_newton,
        progress,
    } = stage;
    let mut last_moving = vertices;
    if polish {
        progress.begin("final sweeps", Some(max_sweeps as u64));
    }
    for s in 0..max_sweeps {
        // A vertex whose step gains less than a tol-share of the objective is converged.
        let threshold = opts.tol * history[history.len() - 1] / vertices as f64;
        let dec = sweep(
            params,
            conn,
            sphere,
            classes,
            active,
            threshold,
            opts.over_relaxation,
        );
        // Vertices of a colour class share no face, so the objective falls by exactly the
        // sum of their decreases (up to rounding): no need to re-evaluate it.
        let e = history[history.len() - 1] - dec;
        history.push(e);
        if polish {
            progress.advance(s as u64 + 1);
            progress.note(&format!("objective {e:.6}"));
        }
        let moving = active.iter().filter(|&&a| a).count();
        if dec <= opts.tol * e || moving == 0 {
            break;
        }
        // With the Newton rounds to follow, the sweeps hand over once their active set is small
        // and has stopped shrinking (see NEWTON_SHARE).
        if use_newton
            && moving as f64 <= NEWTON_SHARE * vertices as f64
            && moving as f64 >= NEWTON_PLATEAU * last_moving as f64
        {
            break;
        }
        last_moving = moving;
    }
    if polish {
        // Converged or handed over to the Newton rounds: the remaining sweeps are not needed.
        progress.advance(max_sweeps as u64);
        progress.end();
    }
}

/// The finest level's L-BFGS stage ([`FinalSolver::Lbfgs`]) over the live vertices `order`
/// (colour classes `classes`): the vertices of faces near the guard's bound (above
/// `LBFGS_GUARD_FREEZE` of it) are frozen and relaxed by sweeps only; returns the stage's
/// objective history (its first entry the start).
fn lbfgs_stage(
    opts: &ParamOptions,
    params: &Params,
    conn: &Connectivity,
    sphere: &mut [[f64; 3]],
    live: &[u32],
    order: &[u32],
    classes: &[Vec<u32>],
) -> Vec<f64> {
    let mut stiff = vec![false; conn.num_vertex_slots()];
    if let Some(g) = params.guard {
        for &f in live {
            let c = conn.face(f);
            let p = c.map(|v| sphere[v as usize]);
            let (ff, d) = flatten::invariants(p, &params.frames[f as usize], opts.flatten);
            if ff / (2.0 * d) > LBFGS_GUARD_FREEZE * g.t_max {
                for v in c {
                    stiff[v as usize] = true;
                }
            }
        }
    }
    let free: Vec<u32> = order
        .iter()
        .copied()
        .filter(|&v| !stiff[v as usize])
        .collect();
    let frozen: Vec<Vec<u32>> = classes
        .iter()
        .map(|c| {
            c.iter()
                .copied()
                .filter(|&v| stiff[v as usize])
                .collect::<Vec<u32>>()
        })
        .filter(|c| !c.is_empty())
        .collect();
    lbfgs::lbfgs(
        params,
        conn,
        sphere,
        &free,
        live,
        &frozen,
        &lbfgs::LbfgsOptions {
            max_iters: opts.lbfgs_iterations,
            memory: LBFGS_MEMORY,
            tol: opts.tol,
            patience: LBFGS_PATIENCE,
            omega: opts.over_relaxation,
        },
    )
}

/// The projected Newton rounds of the finest level ([`FinalSolver::ProjectedNewton`]): each
/// round solves jointly for the vertices the last sweep left active and their 1-rings
/// ([`projected_newton`], [`NEWTON_ITERATIONS`] iterations), then runs one sweep over the
/// active set (which the joint step widened to the vertices it moved), appending the objective
/// to `history` and reporting the phase "projected Newton rounds" to `progress` (one step per
/// round, the objective as the note). Stops after [`ParamOptions::newton_rounds`] rounds, when a round gains less
/// than [`ParamOptions::tol`] (relative) or when no vertex is active.
#[allow(clippy::too_many_arguments)]
fn newton_rounds(
    opts: &ParamOptions,
    params: &Params,
    conn: &Connectivity,
    sphere: &mut [[f64; 3]],
    classes: &[Vec<u32>],
    order: &[u32],
    active: &mut Vec<bool>,
    history: &mut Vec<f64>,
    progress: &dyn Progress,
) {
    let mut region = vec![false; active.len()];
    progress.begin("projected Newton rounds", Some(opts.newton_rounds as u64));
    for round in 0..opts.newton_rounds {
        region.fill(false);
        for &v in order {
            if active[v as usize] {
                for &f in conn.vertex_faces(v) {
                    for w in conn.face(f) {
                        region[w as usize] = true;
                    }
                }
            }
        }
        let verts: Vec<u32> = order
            .iter()
            .copied()
            .filter(|&v| region[v as usize])
            .collect();
        if verts.is_empty() {
            break;
        }
        let before = history[history.len() - 1];
        let joint = projected_newton(params, conn, sphere, &verts, NEWTON_ITERATIONS);
        for &v in &verts {
            active[v as usize] = true;
        }
        let after_joint = before - joint;
        let threshold = opts.tol * after_joint / order.len() as f64;
        let dec = sweep(
            params,
            conn,
            sphere,
            classes,
            active,
            threshold,
            opts.over_relaxation,
        );
        let e = after_joint - dec;
        history.push(e);
        progress.advance(round as u64 + 1);
        progress.note(&format!(
            "objective {e:.6}, {} vertices solved jointly",
            verts.len()
        ));
        if before - e <= opts.tol * e {
            break;
        }
    }
    // Converged (or nothing left to solve): the remaining rounds are not needed.
    progress.advance(opts.newton_rounds as u64);
    progress.end();
}
