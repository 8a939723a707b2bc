//! Stage 2: spherical parametrization minimizing a distortion energy (default: the seed paper's
//! symmetric `log²` energy with exponential-map flattening), coarse to fine as in Praun & Hoppe
//! (2003).
//!
//! The mesh is decimated to a tetrahedron ([`crate::decimate`]), the tetrahedron is embedded on
//! the unit sphere, and the vertex splits are replayed coarse to fine: each restored vertex is
//! inserted strictly inside the kernel of its star ([`insert`]), then it and its 1-ring are
//! relaxed; every time the vertex count has grown by [`ParamOptions::growth`], all vertices are
//! relaxed ([`optimize`]) until the energy stalls. Every step keeps every spherical triangle
//! positively oriented (exact predicate), so the map stays bijective throughout. Consecutive
//! splits whose neighbourhoods do not interact are inserted in parallel ([`batch`]), with the
//! same result as one after another; [`refine`] runs the finest-level solver from a given map.

pub mod batch;
pub mod embed;
pub mod energy;
pub mod flatten;
pub mod hyperdual;
pub mod insert;
pub mod lbfgs;
pub mod metrics;
pub mod objective;
pub mod optimize;

pub use energy::Energy;
pub use flatten::Flatten;
pub use hyperdual::{HyperDual2, Scalar};
pub use metrics::MapMetrics;

use crate::decimate::{decimate, DecimateError, DecimateOptions};
use crate::mesh::connectivity::Connectivity;
use crate::mesh::geometry::surface_area;
use crate::mesh::{Mesh, MeshError};
use flatten::SurfaceFrame;
use objective::{Guard, Objective, Params};
use optimize::{colour_classes, newton_step, sweep};
use serde::Serialize;
use std::f64::consts::PI;
use std::time::Instant;
use thiserror::Error;

/// Errors of the parametrization stage.
#[derive(Debug, Error)]
pub enum ParamError {
    /// The input is not a valid genus-0 surface.
    #[error(transparent)]
    Input(#[from] MeshError),
    /// Decimation failed.
    #[error(transparent)]
    Decimate(#[from] DecimateError),
    /// Faces are oriented inward (negative volume); the sphere orientation would be mirrored.
    #[error("faces are oriented inward (signed volume {0:e} < 0): flip every face first")]
    InwardOrientation(f64),
    /// The base mesh is not a tetrahedron (count of live vertices).
    #[error("base mesh has {0} vertices, expected a tetrahedron")]
    BaseNotTetrahedron(usize),
    /// No flip-free position was found for a restored vertex.
    #[error("could not insert vertex {vertex} next to {survivor} without a flip")]
    Insertion {
        /// Restored vertex.
        vertex: u32,
        /// Its survivor.
        survivor: u32,
    },
    /// An option is out of range.
    #[error("invalid option: {0}")]
    Option(String),
    /// The initial map of [`refine`] has the wrong number of points.
    #[error("initial map has {got} points, the mesh has {expected} vertices")]
    InitSize {
        /// Points in the initial map.
        got: usize,
        /// Vertices of the mesh.
        expected: usize,
    },
    /// A point of the initial map of [`refine`] is not on the unit sphere.
    #[error("initial map point {vertex} has norm {norm} (must be 1 within 1e-9)")]
    InitNotUnit {
        /// Offending vertex.
        vertex: u32,
        /// Its norm.
        norm: f64,
    },
    /// A spherical triangle of the initial map of [`refine`] is not positively oriented.
    #[error("initial map face {face} is flipped or degenerate on the sphere")]
    InitFlipped {
        /// Offending face.
        face: u32,
    },
    /// The initial map of [`refine`] covers the sphere more than once.
    #[error("initial map has cover degree {0} (must be 1)")]
    InitCover(f64),
}

/// Solver of the finest level (after its insertions).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FinalSolver {
    /// Per-vertex Newton sweeps only ([`ParamOptions::final_sweeps`] of them).
    Newton,
    /// [`ParamOptions::lbfgs_warmup_sweeps`] Newton sweeps, then the global preconditioned
    /// L-BFGS stage ([`lbfgs::lbfgs`], at most [`ParamOptions::lbfgs_iterations`] iterations).
    Lbfgs,
}

impl FinalSolver {
    /// Name used on the command line and in the stats JSON.
    pub fn name(self) -> &'static str {
        match self {
            FinalSolver::Newton => "newton",
            FinalSolver::Lbfgs => "lbfgs",
        }
    }

    /// Parses [`FinalSolver::name`].
    pub fn from_name(s: &str) -> Option<Self> {
        match s {
            "newton" => Some(FinalSolver::Newton),
            "lbfgs" => Some(FinalSolver::Lbfgs),
            _ => None,
        }
    }
}

/// Curvature pairs kept by the L-BFGS stage (the "m" of Liu & Nocedal 1989): 3–20 is the usual
/// range; 8 pairs of 3·#V doubles cost 1.4 MB at 30k vertices and the two-loop recursion
/// stays below 5 % of an iteration (measured on `paper/bunny_hr`).
pub const LBFGS_MEMORY: usize = 8;

/// The L-BFGS stage stops after this many consecutive iterations that each lower the objective
/// by less than [`ParamOptions::tol`] (relative): single iterations can stall on one vertex held
/// at a barrier while the rest still has room to move.
pub const LBFGS_PATIENCE: usize = 3;

/// Vertices with an incident triangle whose `t = f/(2d)` exceeds this fraction of the guard's
/// `t_τ` are held out of the L-BFGS variables and take one Newton step after each L-BFGS
/// iteration instead. The guard is only C¹ at its knee (its curvature jumps from 0 to
/// 2λ/(#F t_τ²)), so a global step sized for the smooth energy pushes triangles across the knee
/// and the line search halves down to almost nothing (bunny_hr with every vertex free: steps of
/// 1/32, relative decrease 3e-5 per iteration, stopped after 7 iterations at log2 0.3026). On
/// bunny_hr a fraction of 0.7 (477 vertices held) reached log2 0.29998 and 0.4 (563 held)
/// 0.2988–0.2982.
pub const LBFGS_GUARD_FREEZE: f64 = 0.4;

/// Options of [`parametrize`], with their defaults.
#[derive(Debug, Clone, Serialize)]
pub struct ParamOptions {
    /// Energy minimized. Default [`Energy::Log2`].
    pub energy: Energy,
    /// Flattening of spherical triangles. Default [`Flatten::Exp`].
    pub flatten: Flatten,
    /// Weight w of the stretch6 compression term. Default 1/3 (see [`Energy::Stretch6`]).
    pub stretch6_weight: f64,
    /// Sliver guard threshold τ on Γ/γ: a soft penalty `λ (t/t_τ − 1)²` per triangle above it
    /// (see [`objective::Guard`]). Default `Some(50)`; `None` gives the pure energy.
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
    /// Solver of the finest level. Default [`FinalSolver::Newton`]: the L-BFGS stage lowers the
    /// energy a little (bunny_hr log2 0.2998 → 0.2988, scorpion_low 2.384 → 2.365) but each of
    /// its iterations costs a full gradient plus a full line search over all faces, where a late
    /// Newton sweep only visits its active set, so the finest level took 2–3× longer (README).
    pub final_solver: FinalSolver,
    /// Newton sweeps at the finest level before the L-BFGS stage (with
    /// [`FinalSolver::Lbfgs`]). Default 10: the first sweeps settle the vertices just inserted
    /// (Newton's local steps are what a fresh insertion next to a barrier needs), after which the
    /// per-sweep decrease has dropped to its slow tail (bunny_hr: 0.3025 after 10 sweeps, 0.2995
    /// after 60).
    pub lbfgs_warmup_sweeps: usize,
    /// Iteration cap of the L-BFGS stage; it also stops after [`LBFGS_PATIENCE`] iterations in a
    /// row each gaining less than [`ParamOptions::tol`] (relative). Default 200.
    pub lbfgs_iterations: usize,
    /// A level's sweeps stop when one sweep lowers the objective by less than this fraction.
    /// Default 1e-4.
    pub tol: f64,
    /// Newton passes over the restored vertex and its neighbours after each split. Default 2.
    pub local_passes: usize,
    /// Rounds of the final guard pass (see [`polish_guard`]; only with a guard): after the finest level's sweeps, the
    /// vertices of the triangles still above the threshold τ (and their neighbours) take Newton
    /// steps under a guard
    /// [`POLISH_STIFFNESS`] times stiffer whose knee is at [`POLISH_MARGIN`]·τ, until no
    /// triangle is above τ or the rounds run out. The soft guard alone balances its penalty
    /// against the energy's pull and leaves a few triangles slightly above τ (bunny_hr: 50.7);
    /// the pass touches only those few stars. Default 10 (bunny_hr needs 2–3); 0 disables it.
    pub polish_rounds: usize,
    /// Seed of the base tetrahedron's rotation: 0 = canonical position; other values a
    /// deterministic pseudo-random rotation (same seed, same output).
    pub seed: u64,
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
            final_solver: FinalSolver::Newton,
            lbfgs_warmup_sweeps: 10,
            lbfgs_iterations: 200,
            tol: 1e-4,
            local_passes: 2,
            polish_rounds: 10,
            seed: 0,
        }
    }
}

/// Statistics of one level of the coarse-to-fine schedule.
#[derive(Debug, Clone, Serialize)]
pub struct LevelStats {
    /// Vertices at this level.
    pub vertices: usize,
    /// Chosen energy of the level map after its sweeps and, at the finest level, the final guard
    /// pass (pure energy, without the guard).
    pub energy: f64,
    /// Objective (energy + guard) after each sweep (and, with [`FinalSolver::Lbfgs`] at the
    /// finest level, after each L-BFGS iteration), the first entry before any sweep.
    pub history: Vec<f64>,
    /// Wall time spent since the previous level (insertions + sweeps), seconds.
    pub time_s: f64,
}

/// Result of [`parametrize`].
#[derive(Debug, Clone)]
pub struct Parametrization {
    /// Sphere point of every input vertex (#V by 3, unit norm), same order as the input.
    pub sphere: Vec<[f64; 3]>,
    /// Per-level statistics, coarse to fine.
    pub levels: Vec<LevelStats>,
    /// Measures of the final map.
    pub metrics: MapMetrics,
    /// Wall time of the decimation, seconds.
    pub decimation_time_s: f64,
    /// Total wall time (decimation included), seconds.
    pub time_s: f64,
}

/// A deterministic rotation from a seed (0 gives the identity): a unit quaternion from a
/// splitmix64 stream.
fn seeded_rotation(seed: u64) -> [[f64; 3]; 3] {
    if seed == 0 {
        return [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    }
    let mut s = seed;
    let mut next = || {
        s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = s;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    crate::sphere::rotation::quaternion_to_matrix([next(), next(), next(), next()])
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

/// Stiffness of the final guard pass: its guard weight is this multiple of
/// [`ParamOptions::guard_weight`]. 100 makes the penalty of a triangle 2 % past the knee
/// (≈ 100·λ·0.02²/#F) outweigh the energy gradient that held it there under the soft guard, while
/// the pass only moves the few vertices of offending triangles, so the energy barely changes.
pub const POLISH_STIFFNESS: f64 = 100.0;

/// Knee of the final guard pass as a fraction of τ (0.995): a knee exactly at τ leaves the
/// triangles balanced a hair above τ again (bunny_hr, λ × 1000: 50.0008, and the pass did not
/// settle); 0.5 % inside lands them below τ. Measured on bunny_hr (× 100, rings moved too): knee
/// 0.98 / 0.99 / 0.995 τ give log2 0.3009 / 0.3001 / 0.2998 (0.2995 before the pass), each with
/// max Γ/γ ≤ 50: the deeper knee squeezes the 309 offending triangles further than needed.
pub const POLISH_MARGIN: f64 = 0.995;

/// Final guard pass: for up to `rounds` rounds, every vertex of a live face whose Γ/γ exceeds
/// `tau`, and every neighbour of such a vertex, takes one Newton step ([`newton_step`], over-relaxation `omega`) on the objective of
/// `params` with its guard replaced by one [`POLISH_STIFFNESS`] times stiffer with knee
/// [`POLISH_MARGIN`]·τ. Vertices are visited one at a time in increasing index (deterministic,
/// independent of the thread count); each step is flip-free as every step of the optimizer is.
/// Returns the number of faces still above τ.
pub fn polish_guard(
    params: &Params,
    conn: &Connectivity,
    sphere: &mut [[f64; 3]],
    live: &[u32],
    tau: f64,
    rounds: usize,
    omega: f64,
) -> usize {
    let t_tau = 0.5 * (tau + 1.0 / tau);
    let knee = POLISH_MARGIN * tau;
    let Some(g) = params.guard else {
        return 0;
    };
    let stiff = Params {
        guard: Some(Guard {
            t_max: 0.5 * (knee + 1.0 / knee),
            weight: g.weight * POLISH_STIFFNESS,
        }),
        ..*params
    };
    let offending = |sphere: &[[f64; 3]]| -> Vec<u32> {
        live.iter()
            .copied()
            .filter(|&f| {
                let p = conn.face(f).map(|v| sphere[v as usize]);
                let (ff, d) = flatten::invariants(p, &params.frames[f as usize], params.flatten);
                ff / (2.0 * d) > t_tau
            })
            .collect()
    };
    let mut bad = offending(sphere);
    for _ in 0..rounds {
        if bad.is_empty() {
            break;
        }
        let mut verts: Vec<u32> = bad.iter().flat_map(|&f| conn.face(f)).collect();
        // Their neighbours move too, so that the energy around a squeezed sliver relaxes with it.
        let mut ring = Vec::new();
        for v in verts.clone() {
            conn.one_ring_into(v, &mut ring);
            verts.extend_from_slice(&ring);
        }
        verts.sort_unstable();
        verts.dedup();
        for v in verts {
            let step = newton_step(
                &Objective {
                    params: &stiff,
                    conn,
                    sphere,
                },
                v,
                omega,
            );
            sphere[v as usize] = step.position;
        }
        bad = offending(sphere);
    }
    bad.len()
}

/// Objective total over the live faces.
fn total_objective(obj: &Objective, faces: &[u32]) -> f64 {
    faces
        .iter()
        .map(|&f| {
            let p = obj.conn.face(f).map(|v| obj.sphere[v as usize]);
            obj.face::<f64>(f, p)
        })
        .sum()
}

/// Relaxes every live vertex of one level: Newton sweeps over the colour classes until a sweep
/// gains less than [`ParamOptions::tol`] (relative) or `max_sweeps` ran, then, at the finest
/// level (`polish`), the optional L-BFGS stage and the final guard pass. Returns the pure energy
/// (guard excluded) and the objective history.
#[allow(clippy::too_many_arguments)]
fn relax_level(
    opts: &ParamOptions,
    guard: Option<Guard>,
    conn: &Connectivity,
    sphere: &mut [[f64; 3]],
    frames: &[SurfaceFrame],
    live: &[u32],
    area: f64,
    max_sweeps: usize,
    polish: bool,
) -> (f64, Vec<f64>) {
    let params = Params {
        frames,
        energy: opts.energy,
        flatten: opts.flatten,
        w6: opts.stretch6_weight,
        inv_area: 1.0 / area,
        guard,
        inv_faces: 1.0 / live.len() as f64,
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
    let max_sweeps = if use_lbfgs {
        max_sweeps.min(opts.lbfgs_warmup_sweeps)
    } else {
        max_sweeps
    };
    for _ in 0..max_sweeps {
        // A vertex whose step gains less than a tol-share of the objective is converged.
        let threshold = opts.tol * history[history.len() - 1] / order.len() as f64;
        let dec = sweep(
            &params,
            conn,
            sphere,
            &classes,
            &mut active,
            threshold,
            opts.over_relaxation,
        );
        // Vertices of a colour class share no face, so the objective falls by exactly the
        // sum of their decreases (up to rounding): no need to re-evaluate it.
        let e = history[history.len() - 1] - dec;
        history.push(e);
        if dec <= opts.tol * e || !active.iter().any(|&a| a) {
            break;
        }
    }
    if use_lbfgs {
        let mut stiff = vec![false; conn.num_vertex_slots()];
        if let Some(g) = guard {
            for &f in live {
                let c = conn.face(f);
                let p = c.map(|v| sphere[v as usize]);
                let (ff, d) = flatten::invariants(p, &frames[f as usize], opts.flatten);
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
        let h = lbfgs::lbfgs(
            &params,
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
        );
        history.extend_from_slice(&h[1..]);
    }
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
    let pure = Params {
        guard: None,
        ..params
    };
    let energy = total_objective(
        &Objective {
            params: &pure,
            conn,
            sphere,
        },
        live,
    );
    (energy, history)
}

/// Refines an existing bijective spherical map `init` of `mesh` (#V by 3 unit points, same vertex
/// order, e.g. the output of another energy or another tool) by the finest-level solver of
/// [`parametrize`] under `opts`: its Newton sweeps (up to [`ParamOptions::final_sweeps`]), the
/// optional L-BFGS stage and the final guard pass. Every step is flip-free, so the result is
/// bijective like the input. The input must have every spherical triangle positively oriented
/// (exact predicate) and cover degree 1 (|Σ signed areas / 4π − 1| ≤ 1e-6); its points must
/// have norm 1 within 1e-9 (they are renormalized). `progress(done, total)` is called with (0, 1)
/// before the solver and (1, 1) after it.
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
    progress: &mut dyn FnMut(usize, usize),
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
    let mut omega = 0.0;
    for (f, c) in mesh.faces().iter().enumerate() {
        let [a, b, d] = c.map(|v| sphere[v as usize]);
        if crate::sphere::spherical::orientation(a, b, d) <= 0 {
            return Err(ParamError::InitFlipped { face: f as u32 });
        }
        omega += crate::sphere::spherical::signed_area(a, b, d);
    }
    let degree = omega / (4.0 * PI);
    if degree.is_nan() || (degree - 1.0).abs() > 1e-6 {
        return Err(ParamError::InitCover(degree));
    }
    let conn = Connectivity::new(mesh);
    let frames = input_frames(mesh);
    let area: f64 = frames.iter().map(|s| s.area).sum();
    let live: Vec<u32> = (0..mesh.num_faces() as u32).collect();
    let guard = guard_of(opts);
    progress(0, 1);
    let (energy, history) = relax_level(
        opts,
        guard,
        &conn,
        &mut sphere,
        &frames,
        &live,
        area,
        opts.final_sweeps,
        true,
    );
    progress(1, 1);
    let metrics = metrics::measure(
        mesh.faces(),
        &frames,
        &sphere,
        opts.flatten,
        opts.stretch6_weight,
    );
    let time_s = t0.elapsed().as_secs_f64();
    Ok(Parametrization {
        sphere,
        levels: vec![LevelStats {
            vertices: nv,
            energy,
            history,
            time_s,
        }],
        metrics,
        decimation_time_s: 0.0,
        time_s,
    })
}

/// The constants of an insertion batch under `opts`.
fn batch_shared<'a>(
    opts: &ParamOptions,
    guard: Option<Guard>,
    frames: &'a [SurfaceFrame],
) -> batch::Shared<'a> {
    batch::Shared {
        frames,
        energy: opts.energy,
        flatten: opts.flatten,
        w6: opts.stretch6_weight,
        guard,
        local_passes: opts.local_passes,
        omega: opts.over_relaxation,
    }
}

/// The sliver guard of `opts` (see [`ParamOptions::max_anisotropy`]).
fn guard_of(opts: &ParamOptions) -> Option<Guard> {
    opts.max_anisotropy.map(|tau| Guard {
        t_max: 0.5 * (tau + 1.0 / tau),
        weight: opts.guard_weight,
    })
}

/// Surface frames of every face of `mesh` scaled to total area 4π (the finest level's scale).
fn input_frames(mesh: &Mesh) -> Vec<SurfaceFrame> {
    let x = mesh.positions();
    let scale = (4.0 * PI / surface_area(mesh)).sqrt();
    mesh.faces()
        .iter()
        .map(|f| SurfaceFrame::new(f.map(|v| x[v as usize].map(|t| t * scale))))
        .collect()
}

/// Checks the options and that `mesh` is a closed, outward-oriented genus-0 surface.
fn check_input(mesh: &Mesh, opts: &ParamOptions) -> Result<(), ParamError> {
    check_options(opts)?;
    let report = mesh.require_genus_zero()?;
    if report.volume < 0.0 {
        return Err(ParamError::InwardOrientation(report.volume));
    }
    Ok(())
}

/// Rejects out-of-range options (see [`ParamOptions`]).
fn check_options(opts: &ParamOptions) -> Result<(), ParamError> {
    let in_range = opts.growth > 1.0
        && opts.stretch6_weight >= 0.0
        && opts.guard_weight >= 0.0
        && opts.over_relaxation > 0.0
        && opts.over_relaxation < 2.0;
    if !in_range {
        return Err(ParamError::Option(
            "growth must be > 1, weights ≥ 0 and over-relaxation in (0, 2)".into(),
        ));
    }
    if let Some(t) = opts.max_anisotropy {
        if t.is_nan() || t <= 1.0 {
            return Err(ParamError::Option(format!(
                "max anisotropy {t} must be > 1"
            )));
        }
    }
    Ok(())
}

/// Parametrizes a closed genus-0, outward-oriented `mesh` over the unit sphere (see the module
/// docs). `progress(done, total)` reports restored vertices.
pub fn parametrize(
    mesh: &Mesh,
    opts: &ParamOptions,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Parametrization, ParamError> {
    let t0 = Instant::now();
    check_input(mesh, opts)?;
    let (pm, dstats) = decimate(mesh, &DecimateOptions::default(), &mut |_| {})?;
    let nv = mesh.num_vertices();
    let x = mesh.positions();

    let mut conn = pm.base_connectivity()?;
    let mut sphere = vec![[0.0; 3]; nv];
    embed::embed_base(&conn, &mut sphere, seeded_rotation(opts.seed))?;
    let mut frames = vec![SurfaceFrame::default(); mesh.num_faces()];
    let guard = guard_of(opts);

    let mut levels = Vec::new();
    let mut live_faces: Vec<u32> = conn.live_face_list().iter().map(|(f, _)| *f).collect();
    // Each level is rescaled to area 4π so that its own isometry has zero energy.
    let rescale = |conn: &Connectivity, frames: &mut [SurfaceFrame], live: &[u32]| -> (f64, f64) {
        let a = refresh_frames(conn, x, 1.0, frames, live);
        let s = (4.0 * PI / a).sqrt();
        (s, refresh_frames(conn, x, s, frames, live))
    };
    let (mut level_scale, mut level_area) = rescale(&conn, &mut frames, &live_faces);
    let mut next_level = 4.0 * opts.growth;
    let mut t_level = Instant::now();
    let total = pm.collapses.len();

    let mut batcher = batch::Batcher::new(&sphere);
    for (done, rec) in pm.collapses.iter().rev().enumerate() {
        // Insertions are deferred into a batch of splits that do not interact ([`batch`]).
        batcher.admit(&batch_shared(opts, guard, &frames), &conn, &mut sphere, rec)?;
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
            batcher.flush(&batch_shared(opts, guard, &frames), &conn, &mut sphere)?;
            next_level = live as f64 * opts.growth;
            let (s, a) = rescale(&conn, &mut frames, &live_faces);
            level_scale = s;
            level_area = a;
            let sweeps = if live == nv {
                opts.final_sweeps
            } else {
                opts.level_sweeps
            };
            let (energy, history) = relax_level(
                opts,
                guard,
                &conn,
                &mut sphere,
                &frames,
                &live_faces,
                level_area,
                sweeps,
                live == nv,
            );
            levels.push(LevelStats {
                vertices: live,
                energy,
                history,
                time_s: t_level.elapsed().as_secs_f64(),
            });
            t_level = Instant::now();
            batcher.resync(&sphere);
        }
        if done % 256 == 0 || done + 1 == total {
            progress(done + 1, total);
        }
    }
    if total == 0 {
        // The input is the tetrahedron itself.
        let (energy, history) = relax_level(
            opts,
            guard,
            &conn,
            &mut sphere,
            &frames,
            &live_faces,
            level_area,
            opts.final_sweeps,
            true,
        );
        levels.push(LevelStats {
            vertices: nv,
            energy,
            history,
            time_s: t_level.elapsed().as_secs_f64(),
        });
    }
    // Final measures on the input scaled to area 4π (level scale of the full mesh).
    let metrics = metrics::measure(
        mesh.faces(),
        &input_frames(mesh),
        &sphere,
        opts.flatten,
        opts.stretch6_weight,
    );
    Ok(Parametrization {
        sphere,
        levels,
        metrics,
        decimation_time_s: dstats.time_s,
        time_s: t0.elapsed().as_secs_f64(),
    })
}
