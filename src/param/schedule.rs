//! The coarse-to-fine schedule of Praun & Hoppe ("Spherical parametrization and remeshing",
//! SIGGRAPH 2003, section 3.2): decimate to a tetrahedron, embed it on the sphere, replay the
//! vertex splits, relax every time the vertex count has grown by [`ParamOptions::growth`].

use super::batch;
use super::embed;
use super::flatten::SurfaceFrame;
use super::level::{relax_level, Relaxed};
use super::objective::Guard;
use super::remesh_terms::{Active, Prepared};
use super::{
    check_input, input_frames, metrics, LevelStats, ParamError, ParamOptions, Parametrization,
    PhaseTimes,
};
use crate::decimate::{decimate_with_progress, DecimateOptions};
use crate::mesh::connectivity::Connectivity;
use crate::mesh::Mesh;
use crate::optim::rng::SplitMix64;
use crate::progress::{Progress, Silent};
use std::f64::consts::PI;
use std::time::Instant;

/// A deterministic rotation from a seed (0 gives the identity): a unit quaternion from four
/// uniforms in [−1, 1) of a [`SplitMix64`] stream.
fn seeded_rotation(seed: u64) -> [[f64; 3]; 3] {
    if seed == 0 {
        return [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    }
    let mut rng = SplitMix64::new(seed);
    let q = [0; 4].map(|_| rng.symmetric());
    crate::sphere::rotation::quaternion_to_matrix(q)
}

/// Surface frames of the live faces of `conn` with positions scaled by `s`; returns their total
/// area.
fn refresh_frames(
    conn: &Connectivity,
    x: &[[f64; 3]],
    s: f64,
    frames: &mut [SurfaceFrame],
    faces: &[u32],
) -> f64 {
    let mut area = 0.0;
    for &f in faces {
        let c = conn.face(f);
        let p = c.map(|v| x[v as usize].map(|t| t * s));
        frames[f as usize] = SurfaceFrame::new(p);
        area += frames[f as usize].area;
    }
    area
}

/// Rescales the level of the live faces `live` to area 4π, so that its own isometry has zero
/// energy: their frames refreshed at the scale s; returns s and the frames' total area.
fn rescale_level(
    conn: &Connectivity,
    x: &[[f64; 3]],
    frames: &mut [SurfaceFrame],
    live: &[u32],
) -> (f64, f64) {
    let a: f64 = live
        .iter()
        .map(|&f| {
            let c = conn.face(f).map(|v| x[v as usize]);
            crate::mesh::geometry::triangle_area(c[0], c[1], c[2])
        })
        .sum();
    let s = (4.0 * PI / a).sqrt();
    (s, refresh_frames(conn, x, s, frames, live))
}

impl PhaseTimes {
    /// The finest level's phases from its relaxation.
    fn record_finest(&mut self, r: &Relaxed) {
        self.final_sweeps_s = r.sweeps_s;
        self.lbfgs_s = r.lbfgs_s;
        self.newton_s = r.newton_s;
        self.polish_s = r.polish_s;
    }
}

impl LevelStats {
    /// The record of a level of `vertices` relaxed as `r`, begun at `start`.
    fn of(vertices: usize, r: Relaxed, start: Instant) -> Self {
        LevelStats {
            vertices,
            energy: r.energy,
            sweeps: r.history.len() - 1,
            history: r.history,
            time_s: start.elapsed().as_secs_f64(),
        }
    }
}

/// The constants of an insertion batch under `opts`.
fn batch_shared<'a>(
    opts: &ParamOptions,
    guard: Option<Guard>,
    frames: &'a [SurfaceFrame],
    remesh: Option<Active<'a>>,
) -> batch::Shared<'a> {
    batch::Shared {
        frames,
        energy: opts.energy,
        flatten: opts.flatten,
        w6: opts.stretch6_weight,
        guard,
        local_passes: opts.local_passes,
        omega: opts.over_relaxation,
        remesh,
    }
}

/// Parametrizes a closed, connected, outward-oriented genus-0 `mesh` (#V by 3 positions, #F
/// faces) over the unit sphere: the returned [`Parametrization::sphere`] (#V by 3, unit norm,
/// the input's vertex order) is a bijective map (every spherical triangle positively oriented
/// by the exact predicate, cover degree 1) minimizing `opts.energy` (default: the symmetric log²
/// energy with exponential-map flattening and the Γ/γ ≤ 50 sliver guard). See the module
/// documentation of [`crate::param`] for the method.
///
/// Errors: [`ParamError::Input`] when the mesh is not a closed genus-0 manifold (the message
/// names the problem, e.g. "genus 1"), [`ParamError::InwardOrientation`],
/// [`ParamError::Option`] for an out-of-range option.
pub fn parametrize(mesh: &Mesh, opts: &ParamOptions) -> Result<Parametrization, ParamError> {
    parametrize_with_progress(mesh, opts, &Silent)
}

/// [`parametrize`] reporting its phases to `progress`: "decimation" (collapses), "vertex
/// splits" (restored vertices, the current level as the note), "final sweeps" (sweeps of the
/// finest level, the objective as the note), "projected Newton rounds" (with
/// [`FinalSolver::ProjectedNewton`](super::FinalSolver::ProjectedNewton), one step per round).
pub fn parametrize_with_progress(
    mesh: &Mesh,
    opts: &ParamOptions,
    progress: &dyn Progress,
) -> Result<Parametrization, ParamError> {
    let t0 = Instant::now();
    check_input(mesh, opts)?;
    let mut phases = PhaseTimes {
        check_s: t0.elapsed().as_secs_f64(),
        ..PhaseTimes::default()
    };
    let (pm, dstats) = decimate_with_progress(mesh, &DecimateOptions::default(), progress)?;
    phases.decimation_s = dstats.time_s;
    let nv = mesh.num_vertices();
    let x = mesh.positions();

    let t_insert = Instant::now();
    let mut conn = pm.base_connectivity()?;
    let mut sphere = vec![[0.0; 3]; nv];
    embed::embed_base(&conn, &mut sphere, seeded_rotation(opts.seed))?;
    let mut frames = vec![SurfaceFrame::default(); mesh.num_faces()];
    let guard = opts.guard();
    let remesh = opts.remesh.map(|t| Prepared::new(mesh, t));

    let mut levels = Vec::new();
    let mut live_faces: Vec<u32> = conn.live_face_list().iter().map(|(f, _)| *f).collect();
    let rescale = |conn: &Connectivity, frames: &mut [SurfaceFrame], live: &[u32]| {
        rescale_level(conn, x, frames, live)
    };
    // One level's relaxation: (live faces, their area, the sweeps, whether it is the finest).
    let relax = |conn: &Connectivity,
                 sphere: &mut [[f64; 3]],
                 frames: &[SurfaceFrame],
                 (live, area, sweeps, finest): (&[u32], f64, usize, bool)| {
        relax_level(
            opts,
            guard,
            remesh.as_ref(),
            conn,
            sphere,
            frames,
            live,
            area,
            sweeps,
            finest,
            progress,
        )
    };
    let (mut level_scale, mut level_area) = rescale(&conn, &mut frames, &live_faces);
    let mut next_level = 4.0 * opts.growth;
    let mut t_level = Instant::now();
    let total = pm.collapses.len();
    let mut insertion_s = t_insert.elapsed().as_secs_f64();
    progress.begin("vertex splits", Some(total as u64));
    let mut splits_open = true;

    // Price of the remesh terms' sliver share for the insertions, linearized at the last relaxed
    // map (first at the base tetrahedron).
    let mut price = remesh.as_ref().map_or(0.0, |r| {
        r.price_at(&conn, &sphere, &frames, &live_faces, opts.flatten)
    });
    let mut batcher = batch::Batcher::new(&sphere);
    for (done, rec) in pm.collapses.iter().rev().enumerate() {
        let t_split = Instant::now();
        let active = remesh.as_ref().map(|r| r.active(price));
        // Insertions are deferred into a batch of splits that do not interact ([`batch`]).
        batcher.admit(
            &batch_shared(opts, guard, &frames, active),
            &conn,
            &mut sphere,
            rec,
        )?;
        conn.split(rec)?;
        live_faces.extend_from_slice(&rec.faces_removed);
        level_area += refresh_frames(&conn, x, level_scale, &mut frames, &rec.faces_removed);
        refresh_frames(&conn, x, level_scale, &mut frames, &rec.faces_changed);
        batcher.push(batch::Member {
            rec,
            inv_area: 1.0 / level_area,
            inv_faces: 1.0 / live_faces.len() as f64,
        });

        let live = conn.live_vertices();
        if live as f64 >= next_level || live == nv {
            batcher.flush(
                &batch_shared(opts, guard, &frames, active),
                &conn,
                &mut sphere,
            )?;
            insertion_s += t_split.elapsed().as_secs_f64();
            next_level = live as f64 * opts.growth;
            let (s, a) = rescale(&conn, &mut frames, &live_faces);
            level_scale = s;
            level_area = a;
            let finest = live == nv;
            let sweeps = if finest {
                opts.final_sweeps
            } else {
                opts.level_sweeps
            };
            if finest {
                progress.advance(total as u64);
                progress.end();
                splits_open = false;
            } else {
                progress.note(&format!("level of {live} vertices"));
            }
            let t_relax = Instant::now();
            let level = (live_faces.as_slice(), level_area, sweeps, finest);
            let relaxed = relax(&conn, &mut sphere, &frames, level);
            if let Some(r) = &remesh {
                price = r.price_at(&conn, &sphere, &frames, &live_faces, opts.flatten);
            }
            if finest {
                phases.record_finest(&relaxed);
            } else {
                phases.level_sweeps_s += t_relax.elapsed().as_secs_f64();
            }
            levels.push(LevelStats::of(live, relaxed, t_level));
            t_level = Instant::now();
            batcher.resync(&sphere);
        } else {
            insertion_s += t_split.elapsed().as_secs_f64();
        }
        if splits_open && (done % 256 == 0 || done + 1 == total) {
            progress.advance(done as u64 + 1);
        }
    }
    if splits_open {
        progress.end();
    }
    phases.insertion_s = insertion_s;
    if total == 0 {
        // The input is the tetrahedron itself.
        let level = (live_faces.as_slice(), level_area, opts.final_sweeps, true);
        let relaxed = relax(&conn, &mut sphere, &frames, level);
        phases.record_finest(&relaxed);
        levels.push(LevelStats::of(nv, relaxed, t_level));
    }
    // Final measures on the input scaled to area 4π (level scale of the full mesh).
    let t_metrics = Instant::now();
    let frames = input_frames(mesh);
    let metrics = metrics::measure(
        mesh.faces(),
        &frames,
        &sphere,
        opts.flatten,
        opts.stretch6_weight,
    );
    phases.metrics_s = t_metrics.elapsed().as_secs_f64();
    Ok(Parametrization {
        sphere,
        levels,
        metrics,
        phases,
        decimation_time_s: dstats.time_s,
        time_s: t0.elapsed().as_secs_f64(),
    })
}
