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
use crate::decimate::{decimate_with_progress, DecimateOptions, ProgressiveMesh};
use crate::mesh::connectivity::{Collapse, Connectivity};
use crate::mesh::Mesh;
use crate::optim::rng::SplitMix64;
use crate::progress::Progress;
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

/// The state of the coarse-to-fine replay between vertex splits: the current level's
/// connectivity, map, surface frames (at the level's scale, area 4π) and the records so far.
struct Replay<'a> {
    opts: &'a ParamOptions,
    guard: Option<Guard>,
    remesh: Option<Prepared>,
    /// Input positions (#V by 3).
    x: &'a [[f64; 3]],
    progress: &'a dyn Progress,
    conn: Connectivity,
    sphere: Vec<[f64; 3]>,
    frames: Vec<SurfaceFrame>,
    live_faces: Vec<u32>,
    /// Scale of the current level's positions (its area times s² is 4π at its start).
    level_scale: f64,
    /// Total area of the current level's frames.
    level_area: f64,
    /// Price of the remesh terms' sliver share for the insertions, linearized at the last
    /// relaxed map (first at the base tetrahedron).
    price: f64,
    levels: Vec<LevelStats>,
    phases: PhaseTimes,
    /// Start of the current level.
    t_level: Instant,
}

impl<'a> Replay<'a> {
    /// The base tetrahedron of `pm` embedded on the sphere (rotated by `opts.seed`), its frames
    /// at area 4π.
    fn start(
        mesh: &'a Mesh,
        opts: &'a ParamOptions,
        pm: &ProgressiveMesh,
        progress: &'a dyn Progress,
        phases: PhaseTimes,
    ) -> Result<Self, ParamError> {
        let conn = pm.base_connectivity()?;
        let mut sphere = vec![[0.0; 3]; mesh.num_vertices()];
        embed::embed_base(&conn, &mut sphere, seeded_rotation(opts.seed))?;
        let mut frames = vec![SurfaceFrame::default(); mesh.num_faces()];
        let live_faces: Vec<u32> = conn.live_face_list().iter().map(|(f, _)| *f).collect();
        let x = mesh.positions();
        let (level_scale, level_area) = rescale_level(&conn, x, &mut frames, &live_faces);
        Ok(Replay {
            opts,
            guard: opts.guard(),
            remesh: opts.remesh.map(|t| Prepared::new(mesh, t)),
            x,
            progress,
            conn,
            sphere,
            frames,
            live_faces,
            level_scale,
            level_area,
            price: 0.0,
            levels: Vec::new(),
            phases,
            t_level: Instant::now(),
        })
    }

    /// The remesh terms' price at the current map (0 without remesh terms).
    fn price_now(&self) -> f64 {
        self.remesh.as_ref().map_or(0.0, |r| {
            r.price_at(
                &self.conn,
                &self.sphere,
                &self.frames,
                &self.live_faces,
                self.opts.flatten,
            )
        })
    }

    /// Admits `rec` to the batch, applies it to the connectivity and refreshes the frames of
    /// its faces.
    fn split<'r>(
        &mut self,
        batcher: &mut batch::Batcher<'r>,
        rec: &'r Collapse,
    ) -> Result<(), ParamError> {
        let active = self.remesh.as_ref().map(|r| r.active(self.price));
        // Insertions are deferred into a batch of splits that do not interact ([`batch`]).
        batcher.admit(
            &batch_shared(self.opts, self.guard, &self.frames, active),
            &self.conn,
            &mut self.sphere,
            rec,
        )?;
        self.conn.split(rec)?;
        self.live_faces.extend_from_slice(&rec.faces_removed);
        let (x, s) = (self.x, self.level_scale);
        self.level_area += refresh_frames(&self.conn, x, s, &mut self.frames, &rec.faces_removed);
        refresh_frames(&self.conn, x, s, &mut self.frames, &rec.faces_changed);
        batcher.push(batch::Member {
            rec,
            inv_area: 1.0 / self.level_area,
            inv_faces: 1.0 / self.live_faces.len() as f64,
        });
        Ok(())
    }

    /// Inserts the pending batch.
    fn flush(&mut self, batcher: &mut batch::Batcher) -> Result<(), ParamError> {
        let active = self.remesh.as_ref().map(|r| r.active(self.price));
        batcher.flush(
            &batch_shared(self.opts, self.guard, &self.frames, active),
            &self.conn,
            &mut self.sphere,
        )
    }

    /// Rescales the current level to area 4π.
    fn rescale(&mut self) {
        let (s, a) = rescale_level(&self.conn, self.x, &mut self.frames, &self.live_faces);
        self.level_scale = s;
        self.level_area = a;
    }

    /// Relaxes the current level by at most `sweeps` sweeps (with the finest level's solvers
    /// and guard pass when `finest`).
    fn relax(&mut self, sweeps: usize, finest: bool) -> Relaxed {
        relax_level(
            self.opts,
            self.guard,
            self.remesh.as_ref(),
            &self.conn,
            &mut self.sphere,
            &self.frames,
            &self.live_faces,
            self.level_area,
            sweeps,
            finest,
            self.progress,
        )
    }

    /// Records the level of `live` vertices relaxed as `relaxed` and starts the next one.
    fn record(&mut self, live: usize, relaxed: Relaxed) {
        self.levels
            .push(LevelStats::of(live, relaxed, self.t_level));
        self.t_level = Instant::now();
    }

    /// Replays `collapses` (finest first) coarse to fine, relaxing every time the vertex count
    /// has grown by [`ParamOptions::growth`] and at the finest level; `t_insert` is the start of
    /// the insertion phase.
    fn replay(&mut self, collapses: &[Collapse], t_insert: Instant) -> Result<(), ParamError> {
        let (opts, progress) = (self.opts, self.progress);
        let nv = self.sphere.len();
        let mut next_level = 4.0 * opts.growth;
        let total = collapses.len();
        let mut insertion_s = t_insert.elapsed().as_secs_f64();
        progress.begin("vertex splits", Some(total as u64));
        let mut splits_open = true;
        self.price = self.price_now();
        let mut batcher = batch::Batcher::new(&self.sphere);
        for (done, rec) in collapses.iter().rev().enumerate() {
            let t_split = Instant::now();
            self.split(&mut batcher, rec)?;
            let live = self.conn.live_vertices();
            if live as f64 >= next_level || live == nv {
                self.flush(&mut batcher)?;
                insertion_s += t_split.elapsed().as_secs_f64();
                next_level = live as f64 * opts.growth;
                self.rescale();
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
                let relaxed = self.relax(sweeps, finest);
                if self.remesh.is_some() {
                    self.price = self.price_now();
                }
                if finest {
                    self.phases.record_finest(&relaxed);
                } else {
                    self.phases.level_sweeps_s += t_relax.elapsed().as_secs_f64();
                }
                self.record(live, relaxed);
                batcher.resync(&self.sphere);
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
        self.phases.insertion_s = insertion_s;
        if total == 0 {
            // The input is the tetrahedron itself.
            let relaxed = self.relax(opts.final_sweeps, true);
            self.phases.record_finest(&relaxed);
            self.record(nv, relaxed);
        }
        Ok(())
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
///
/// Reports its phases to `progress`: "decimation" (collapses), "vertex splits" (restored
/// vertices, the current level as the note), "final sweeps" (sweeps of the finest level, the
/// objective as the note), "projected Newton rounds" (with
/// [`FinalSolver::ProjectedNewton`](super::FinalSolver::ProjectedNewton), one step per round).
pub fn parametrize(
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
    let t_insert = Instant::now();
    let mut run = Replay::start(mesh, opts, &pm, progress, phases)?;
    run.replay(&pm.collapses, t_insert)?;
    let (sphere, levels, mut phases) = (run.sphere, run.levels, run.phases);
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
