//! Options of the parametrization stage ([`ParamOptions`]) and the constants of its solvers.

use super::objective::Guard;
use super::{Energy, Flatten, RemeshTerms};
use crate::options::{require, OptionError};
use serde::{Deserialize, Serialize};

crate::named_enum! {
    /// Solver of the finest level (after its insertions).
    pub enum FinalSolver: "final_solver", default ProjectedNewton {
        /// Per-vertex Newton sweeps only ([`ParamOptions::final_sweeps`] of them).
        Newton = "newton",
        /// [`ParamOptions::lbfgs_warmup_sweeps`] Newton sweeps, then a global preconditioned
        /// L-BFGS stage (at most [`ParamOptions::lbfgs_iterations`] iterations; Nocedal 1980,
        /// Liu & Nocedal 1989).
        Lbfgs = "lbfgs",
        /// Newton sweeps until their active set is at most a quarter of the vertices and keeps
        /// at least 90 % of its size from one sweep to the next, or a sweep gains less than
        /// [`ParamOptions::tol`]; then up to [`ParamOptions::newton_rounds`] rounds of a joint
        /// projected Newton solve (3 iterations with a sparse Cholesky factorization) on the
        /// vertices the sweeps still move and their 1-rings, each followed by one sweep
        /// (docs/pipeline.md, "Parametrization").
        ProjectedNewton = "projected_newton",
    }
}

/// The finest level's sweeps hand over to the projected Newton rounds
/// ([`FinalSolver::ProjectedNewton`]) once their active set (the vertices whose last step gained
/// more than a tol-share, and their neighbours) is at most this share of the vertices and has
/// stopped shrinking (see [`NEWTON_PLATEAU`]). The sweeps settle the vertices just inserted within
/// a few sweeps and shrink the active set fast, while a joint solve costs in proportion to (and
/// somewhat more than) its set; once the set stops shrinking the sweeps only creep. Measured: on
/// bunny_hr loop-subdivided twice (477k vertices) the set falls from 461k to 41k in 8 sweeps and
/// stays at 31k–36k for the next 36, each sweep gaining 1e-4–3e-4 of the objective; on bunny_hr it
/// stays at 14–18 % from the 8th sweep on.
pub(crate) const NEWTON_SHARE: f64 = 0.25;

/// The active set has stopped shrinking when it keeps at least this fraction of its size from
/// one sweep to the next (see [`NEWTON_SHARE`]).
pub(crate) const NEWTON_PLATEAU: f64 = 0.9;

/// Projected Newton iterations per round: the joint step's gain falls by about half per
/// iteration on a fixed vertex set, while the set the sweeps still move shrinks from round to
/// round, so a few iterations per round and a fresh set are worth more than a long solve.
pub(crate) const NEWTON_ITERATIONS: usize = 3;

/// Curvature pairs kept by the L-BFGS stage (the "m" of Liu & Nocedal 1989): 3–20 is the usual
/// range; 8 pairs of 3·#V doubles cost 1.4 MB at 30k vertices and the two-loop recursion
/// stays a small part of an iteration.
pub(crate) const LBFGS_MEMORY: usize = 8;

/// The L-BFGS stage stops after this many consecutive iterations that each lower the objective
/// by less than [`ParamOptions::tol`] (relative): single iterations can stall on one vertex held
/// at a barrier while the rest still has room to move.
pub(crate) const LBFGS_PATIENCE: usize = 3;

/// Vertices with an incident triangle whose `t = f/(2d)` exceeds this fraction of the guard's
/// `t_τ` are held out of the L-BFGS variables and take one Newton step after each L-BFGS
/// iteration instead. The guard is only C¹ at its knee (its curvature jumps from 0 to
/// 2λ/(#F t_τ²)), so a global step sized for the smooth energy pushes triangles across the knee
/// and the line search halves down to almost nothing; holding more vertices out reached lower
/// energies (docs/results.md, "Measurements behind the defaults").
pub(crate) const LBFGS_GUARD_FREEZE: f64 = 0.4;

/// Options of [`parametrize`](super::parametrize) and [`refine`](super::refine), with their
/// defaults. What each default was measured against: docs/results.md, "Why the
/// parametrization defaults are what they are".
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ParamOptions {
    /// Energy minimized. Default [`Energy::Log2`].
    pub energy: Energy,
    /// Flattening of spherical triangles. Default [`Flatten::Exp`].
    pub flatten: Flatten,
    /// Weight w of the stretch6 compression term. Default 1/3 (see [`Energy::Stretch6`]).
    pub stretch6_weight: f64,
    /// Sliver guard threshold τ on Γ/γ: a soft penalty `λ (t/t_τ − 1)²` per triangle above it
    /// (uniformly weighted over the triangles). Default `Some(50)`; `None` gives the pure energy.
    pub max_anisotropy: Option<f64>,
    /// Guard weight λ, per triangle, relative to the mean energy (which is O(1)). Default 1000:
    /// the penalty acts only above τ, so a steep one costs little energy elsewhere.
    pub guard_weight: f64,
    /// Over-relaxation ω of the per-vertex Newton step (the line search starts at ω and halves;
    /// nonlinear SOR). Default 1.6: plain Gauss–Seidel (ω = 1) damps smooth error modes slowly.
    pub over_relaxation: f64,
    /// Relax all vertices each time the vertex count grows by this factor. Default 1.5.
    pub growth: f64,
    /// Maximum full sweeps at an intermediate level. Default 8.
    pub level_sweeps: usize,
    /// Maximum full sweeps at the finest level. Default 100, a cap that rarely binds: the level
    /// normally stops on [`ParamOptions::tol`].
    pub final_sweeps: usize,
    /// Solver of the finest level. Default [`FinalSolver::ProjectedNewton`]: a lower final
    /// energy than the sweeps alone in fewer entries.
    pub final_solver: FinalSolver,
    /// Newton sweeps at the finest level before the L-BFGS stage (with [`FinalSolver::Lbfgs`]).
    /// Default 10: they settle the vertices just inserted, after which sweeps only creep.
    pub lbfgs_warmup_sweeps: usize,
    /// Rounds of the projected Newton stage ([`FinalSolver::ProjectedNewton`]); it also stops
    /// when a round gains less than [`ParamOptions::tol`]. Default 8 (later rounds are cheap).
    pub newton_rounds: usize,
    /// Iteration cap of the L-BFGS stage, which also stops after `LBFGS_PATIENCE` iterations
    /// in a row each gaining less than [`ParamOptions::tol`] (relative). Default 200.
    pub lbfgs_iterations: usize,
    /// A level's sweeps stop when one sweep lowers the objective by less than this fraction.
    /// Default 1e-4.
    pub tol: f64,
    /// Newton passes over the restored vertex and its neighbours after each split. Default 2.
    pub local_passes: usize,
    /// Rounds of the final guard pass (with a guard): the stars of triangles still above τ take
    /// Newton steps under a stiffer guard until none is above τ. Default 10; 0 disables it.
    pub polish_rounds: usize,
    /// Seed of the base tetrahedron's rotation: 0 = canonical position; other values a
    /// deterministic pseudo-random rotation (same seed, same output). Default 0.
    pub seed: u64,
    /// Remesh-aware terms added to the energy at every level ([`RemeshTerms`]). Default `None`:
    /// the pure energy (with the guard), which depends on the metric only, so the maps of two
    /// poses of one shape correspond (registration, alignment, chains and studies rely on it).
    /// `Some(RemeshTerms::default())` ([`ParamOptions::for_remeshing`], what
    /// `crate::pipeline::remesh_surface` and `remesh` without a map use) remeshes a single
    /// surface over K with fewer slivers and a smaller Hausdorff distance than the Praun–Hoppe
    /// map's (docs/parametrization-quality.md).
    pub remesh: Option<RemeshTerms>,
}

impl Default for ParamOptions {
    fn default() -> Self {
        ParamOptions {
            energy: Energy::Log2,
            flatten: Flatten::Exp,
            stretch6_weight: 1.0 / 3.0,
            max_anisotropy: Some(50.0),
            guard_weight: 1000.0,
            growth: 1.5,
            level_sweeps: 8,
            over_relaxation: 1.6,
            final_sweeps: 100,
            final_solver: FinalSolver::ProjectedNewton,
            lbfgs_warmup_sweeps: 10,
            lbfgs_iterations: 200,
            newton_rounds: 8,
            tol: 1e-4,
            local_passes: 2,
            polish_rounds: 10,
            seed: 0,
            remesh: None,
        }
    }
}

impl ParamOptions {
    /// The options of a map made for remeshing one surface over K: the defaults with the
    /// remesh-aware terms at theirs (`remesh: Some(RemeshTerms::default())`). Its remeshes over K
    /// level 6 beat the Praun–Hoppe map's in Hausdorff distance and slivers at a lower log²
    /// energy (docs/parametrization-quality.md); its maps of two poses correspond less well than
    /// the defaults', so it is not the map of the correspondence stages.
    pub fn for_remeshing() -> Self {
        ParamOptions {
            remesh: Some(RemeshTerms::default()),
            ..ParamOptions::default()
        }
    }

    /// Rejects out-of-range options: `growth > 1`, weights ≥ 0, over-relaxation in (0, 2),
    /// `max_anisotropy > 1` when given, `tol` finite and ≥ 0, the remesh terms' ranges
    /// ([`RemeshTerms::validate`]). Zero sweeps or rounds are allowed (that stage is skipped).
    pub fn validate(&self) -> Result<(), OptionError> {
        require(self.growth > 1.0, "growth", self.growth, "must be > 1")?;
        require(
            self.stretch6_weight >= 0.0,
            "stretch6_weight",
            self.stretch6_weight,
            "must be ≥ 0",
        )?;
        require(
            self.guard_weight >= 0.0,
            "guard_weight",
            self.guard_weight,
            "must be ≥ 0",
        )?;
        require(
            self.over_relaxation > 0.0 && self.over_relaxation < 2.0,
            "over_relaxation",
            self.over_relaxation,
            "must be in (0, 2)",
        )?;
        if let Some(t) = self.max_anisotropy {
            require(t > 1.0, "max_anisotropy", t, "must be > 1 (or none)")?;
        }
        require(
            self.tol.is_finite() && self.tol >= 0.0,
            "tol",
            self.tol,
            "must be finite and ≥ 0",
        )?;
        if let Some(r) = &self.remesh {
            r.validate()?;
        }
        Ok(())
    }

    /// The sliver guard of these options (see [`ParamOptions::max_anisotropy`]).
    pub(crate) fn guard(&self) -> Option<Guard> {
        self.max_anisotropy.map(|tau| Guard {
            t_max: 0.5 * (tau + 1.0 / tau),
            weight: self.guard_weight,
        })
    }
}
