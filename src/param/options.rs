//! Options of the parametrization stage ([`ParamOptions`]) and the constants of its solvers.

use super::objective::Guard;
use super::{Energy, Flatten, RemeshTerms};
use crate::options::{require, OptionError};
use serde::{Deserialize, Serialize};

crate::named_enum! {
    /// Solver of the finest level (after its insertions).
    #[derive(Default)]
    pub enum FinalSolver: "final_solver" {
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
        #[default]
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
/// stays below 5 % of an iteration (measured on `paper/bunny_hr`).
pub(crate) const LBFGS_MEMORY: usize = 8;

/// The L-BFGS stage stops after this many consecutive iterations that each lower the objective
/// by less than [`ParamOptions::tol`] (relative): single iterations can stall on one vertex held
/// at a barrier while the rest still has room to move.
pub(crate) const LBFGS_PATIENCE: usize = 3;

/// Vertices with an incident triangle whose `t = f/(2d)` exceeds this fraction of the guard's
/// `t_τ` are held out of the L-BFGS variables and take one Newton step after each L-BFGS
/// iteration instead. The guard is only C¹ at its knee (its curvature jumps from 0 to
/// 2λ/(#F t_τ²)), so a global step sized for the smooth energy pushes triangles across the knee
/// and the line search halves down to almost nothing (bunny_hr with every vertex free: steps of
/// 1/32, relative decrease 3e-5 per iteration, stopped after 7 iterations at log2 0.3026). On
/// bunny_hr a fraction of 0.7 (477 vertices held) reached log2 0.29998 and 0.4 (563 held)
/// 0.2988–0.2982.
pub(crate) const LBFGS_GUARD_FREEZE: f64 = 0.4;

/// Options of [`parametrize`](super::parametrize) and [`refine`](super::refine), with their
/// defaults (every one measured or argued below).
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
    /// Guard weight λ (per triangle, relative to the mean energy, which is O(1)). Default 1000:
    /// measured on `paper/bunny_hr`, λ = 10 / 100 / 1000 leave max Γ/γ at 74 / 53 / 50.4 for a
    /// log2 energy of 0.288 / 0.298 / 0.299; the penalty only acts above the threshold, so a
    /// steep one costs little elsewhere.
    pub guard_weight: f64,
    /// Over-relaxation ω of the per-vertex Newton step: the line search starts at step ω and
    /// halves from there (nonlinear SOR). Default 1.6: on `paper/bunny_hr` the final log2 energy
    /// for ω = 1 / 1.3 / 1.6 / 1.8 was 0.300 / 0.293 / 0.2875 / 0.288 (guard λ = 10, same
    /// schedule), because plain Gauss–Seidel damps the smooth error modes slowly.
    pub over_relaxation: f64,
    /// Relax all vertices each time the vertex count grows by this factor. Default 1.5.
    pub growth: f64,
    /// Maximum full sweeps at an intermediate level. Default 8.
    pub level_sweeps: usize,
    /// Maximum full sweeps at the finest level. Default 100, a cap that rarely binds: the level
    /// normally stops on [`ParamOptions::tol`] (the ten meshes of the README's table after 16–74
    /// sweeps, bunny_hr after 69). The tolerance stops horse_ref after 36 although its objective
    /// keeps creeping down with more (1.2625 after 60 sweeps, 1.2584 after 100, 1.2436 after 500
    /// with `tol` 1e-8): a tighter `tol` buys that slowly.
    pub final_sweeps: usize,
    /// Solver of the finest level. Default [`FinalSolver::ProjectedNewton`]: with the pure log²
    /// energy (`remesh: None`) it lowers the final energy of bunny_hr from 0.2998 to 0.2974, of
    /// horse_ref from 1.2601 to 1.2215 (lower than 500 sweeps at `tol` 1e-8 reach, 1.2436) and of
    /// bunny_hr loop-subdivided twice (477k vertices) from 0.2931 to 0.2901, while the finest
    /// level runs 17 entries (sweeps and rounds) instead of 69 / 36 / 29 sweeps
    /// (docs/results.md, "Speed at scale"). [`FinalSolver::Newton`] is the previous default; the
    /// L-BFGS stage lowers the energy a little (bunny_hr log2 0.2998 → 0.2988, scorpion_low 2.384 →
    /// 2.365) but each of its iterations costs a full gradient plus a full line search over all
    /// faces, where a late Newton sweep only visits its active set, so the finest level took 2–3×
    /// longer.
    pub final_solver: FinalSolver,
    /// Newton sweeps at the finest level before the L-BFGS stage (with
    /// [`FinalSolver::Lbfgs`]). Default 10: the first sweeps settle the vertices just inserted
    /// (Newton's local steps are what a fresh insertion next to a barrier needs), after which the
    /// per-sweep decrease has dropped to its slow tail (bunny_hr: 0.3025 after 10 sweeps, 0.2995
    /// after 60).
    pub lbfgs_warmup_sweeps: usize,
    /// Rounds of the projected Newton stage of the finest level (with
    /// [`FinalSolver::ProjectedNewton`]); it also stops when a round gains less than
    /// [`ParamOptions::tol`] (relative). Default 8: each round still gains 4e-4–2e-3 of the
    /// objective on the meshes measured (bunny_hr: 0.3031 → 0.2971 over 8 rounds), and the
    /// rounds' sets shrink, so later rounds are cheap; a round costs about 3 sweeps of its set
    /// plus a sparse factorization.
    pub newton_rounds: usize,
    /// Iteration cap of the L-BFGS stage; it also stops after 3 (`LBFGS_PATIENCE`) iterations in a
    /// row each gaining less than [`ParamOptions::tol`] (relative). Default 200.
    pub lbfgs_iterations: usize,
    /// A level's sweeps stop when one sweep lowers the objective by less than this fraction.
    /// Default 1e-4.
    pub tol: f64,
    /// Newton passes over the restored vertex and its neighbours after each split. Default 2.
    pub local_passes: usize,
    /// Rounds of the final guard pass (see the final guard pass; only with a guard): after the finest level's sweeps, the
    /// vertices of the triangles still above the threshold τ (and their neighbours) take Newton
    /// steps under a guard
    /// `POLISH_STIFFNESS` (100) times stiffer whose knee is at `POLISH_MARGIN` (0.995)·τ, until no
    /// triangle is above τ or the rounds run out. The soft guard alone balances its penalty
    /// against the energy's pull and leaves a few triangles slightly above τ (bunny_hr: 50.7);
    /// the pass touches only those few stars. Default 10 (bunny_hr needs 2–3); 0 disables it.
    pub polish_rounds: usize,
    /// Seed of the base tetrahedron's rotation: 0 = canonical position; other values a
    /// deterministic pseudo-random rotation (same seed, same output).
    pub seed: u64,
    /// Remesh-aware terms added to the energy at every level ([`RemeshTerms`]); `None` gives the
    /// pure energy (with the guard), as before these terms existed. Default
    /// `Some(RemeshTerms::default())`: on `paper/bunny_hr`, `paper/spot_hr`,
    /// `family/sumner_horse_closed/horse_ref` and `hard/hammer` remeshed over K level 6 the
    /// share of remesh triangles with a min angle below 5° goes from 5.45 / 10.8 / 25.3 / 45.6 %
    /// to 0 / 0 / 9.8 / 27.0 % and the Hausdorff distance from 0.310 / 0.308 / 0.732 / 0.273 %
    /// to 0.245 / 0.192 / 0.351 / 0.171 % of the diagonal, for a log2 energy of 0.339 / 0.394 /
    /// 1.425 / 1.623 instead of 0.300 / 0.355 / 1.260 / 1.469: below the Praun–Hoppe map's on
    /// all three counts on all four meshes (docs/parametrization-quality.md). These figures are
    /// those of the sweeps-only finest level (`final_solver: Newton`); with the projected Newton
    /// rounds the shares below 5° are 0 / 0 / 9.2 / 30.6 % (hammer's now above the Praun–Hoppe
    /// map's 29.75 %), the distances 0.245 / 0.166 / 0.389 / 0.200 % and the energies 0.337 /
    /// 0.392 / 1.376 / 1.563.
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
            remesh: Some(RemeshTerms::default()),
        }
    }
}

impl ParamOptions {
    /// Rejects out-of-range options: `growth > 1`, weights ≥ 0, over-relaxation in (0, 2),
    /// `max_anisotropy > 1` when given, `tol` finite and ≥ 0, at least one final sweep, the
    /// remesh terms' ranges ([`RemeshTerms::validate`]).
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
