//! H² geodesics by path straightening: the path of `T` shapes between two shapes that minimizes
//! the discrete path energy ([`super::h2::path_energy`]) over its `T − 2` interior shapes.
//!
//! **Method** (as in Hartman, Sukurdeep, Klassen, Charon & Bauer, IJCV 2023, §4, on the CPU in
//! f64). The endpoints are put in a common frame first: each is centred (vertex mean) and scaled
//! to unit area, and B is turned onto A by the orthogonal Procrustes fit of the centred vertex
//! positions (in `group`); the rotation is not re-optimized along the path (the H² energy is
//! rotation-invariant, so a rotation left in B would be paid for by the path; the Procrustes
//! fit is the rigid part of the correspondence, and re-fitting it against the path energy is
//! not done). The path starts as the straight line between the aligned endpoints and is
//! refined coarse to fine in time: `3, 5, 9, …` shapes (the interior shapes of a finer stage are
//! the linear interpolation of the coarser path), each stage minimized by L-BFGS
//! (`crate::optim::lbfgs`, 10 pairs) with the space-time preconditioner of
//! `super::precondition` as its initial inverse Hessian and a backtracking Armijo line search
//! that refuses a step collapsing a face (the energy is `+∞` there).
//!
//! **Stopping.** A stage stops when the energy fell by less than `tolerance` (1e-7) relative
//! over the last `window` (10) iterations, when the line search finds no decrease from an
//! empty memory, or after `max_iterations` (5,000); the result says which.

use super::coefficients::Coefficients;
use super::h2::path_energy;
use super::precondition::Preconditioner;
use super::{check_shape, ElasticError};
use crate::mesh::geometry::{cross, norm, sub};
use crate::optim::lbfgs::{armijo, Memory};
use crate::optim::vector::field_dot;
use crate::procrustes::{orthogonal_fit, Group};
use crate::progress::{Progress, Silent};
use serde::{Deserialize, Serialize};

type V3 = [f64; 3];

/// Options of [`h2_geodesic`] (every field has a default; a JSON object may give any subset, an
/// unknown name is an error).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GeodesicOptions {
    /// The metric's coefficients (default: the `stretch` preset; in JSON also a preset's name
    /// or six numbers, see [`Coefficients`]).
    pub coefficients: Coefficients,
    /// Shapes on the path, endpoints included (default 9, at least 2).
    pub frames: usize,
    /// Group of the endpoints' rigid alignment (default O(3), as Kendall's).
    pub group: Group,
    /// Relative energy decrease over `window` iterations below which a stage stops (1e-7).
    pub tolerance: f64,
    /// Iterations the decrease is measured over (10).
    pub window: usize,
    /// Iterations per stage at most (5,000).
    pub max_iterations: usize,
    /// For shapes over the icosphere K: first reparametrize B onto A by the SRNF search
    /// ([`super::reparam::srnf_reparametrize`], its default schedule, this `group`), so that
    /// the path ends at B ∘ γ, the same surface sampled where A's points correspond (default
    /// true; shapes not over K are used as given). The srnf and h2 distance matrices read it
    /// too.
    pub reparametrize: bool,
}

impl Default for GeodesicOptions {
    fn default() -> Self {
        GeodesicOptions {
            coefficients: Coefficients::default(),
            frames: 9,
            group: Group::default(),
            tolerance: 1e-7,
            window: 10,
            max_iterations: 5000,
            reparametrize: true,
        }
    }
}

impl GeodesicOptions {
    /// Checks every option's range.
    pub fn validate(&self) -> Result<(), ElasticError> {
        self.coefficients.validate()?;
        crate::options::require(self.frames >= 2, "frames", self.frames, "at least 2")?;
        crate::options::require(
            self.tolerance > 0.0 && self.tolerance.is_finite(),
            "tolerance",
            self.tolerance,
            "finite and > 0",
        )?;
        crate::options::require(self.window >= 1, "window", self.window, "at least 1")?;
        crate::options::require(
            self.max_iterations >= 1,
            "max_iterations",
            self.max_iterations,
            "at least 1",
        )?;
        Ok(())
    }
}

/// Why a stage stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// The energy fell by less than the tolerance over the window.
    Converged,
    /// No step decreased the energy, from an empty L-BFGS memory (a stationary point to
    /// working precision).
    Stationary,
    /// The iteration limit.
    MaxIterations,
    /// Nothing to optimize (`T = 2`).
    NoInterior,
}

/// One resolution (in time, and over K's levels) of the coarse-to-fine solve.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Stage {
    /// Shapes on the path at this stage.
    pub frames: usize,
    /// Vertices per shape at this stage (fewer than the input's on K's coarser levels).
    pub vertices: usize,
    /// L-BFGS iterations.
    pub iterations: usize,
    /// Energy and gradient evaluations.
    pub evaluations: usize,
    /// Path energy at the start and at the end of the stage.
    pub energy_start: f64,
    /// Path energy at the end of the stage.
    pub energy: f64,
    /// Why it stopped.
    pub stop: StopReason,
}

/// An H² geodesic: the path, its energy and how it was found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct H2Geodesic {
    /// The `T` shapes (`#V by 3` each), `frames[0]` = A centred at unit area, `frames[T − 1]` =
    /// B centred at unit area and rotated onto A.
    #[serde(skip)]
    pub frames: Vec<Vec<V3>>,
    /// The path energy `E` (the squared length of a constant-speed path).
    pub energy: f64,
    /// The geodesic distance `√E`.
    pub distance: f64,
    /// Energy of the straight line between the aligned endpoints (where the solve started).
    pub linear_energy: f64,
    /// Per-step terms `(T − 1) G(q_{i+1} − q_i)` of the final path (`T − 1`; equal for a
    /// constant-speed geodesic).
    pub step_energies: Vec<f64>,
    /// The stages, coarse to fine.
    pub stages: Vec<Stage>,
    /// The energy after every iteration, all stages one after the other.
    pub history: Vec<f64>,
    /// Whether the last stage converged (or was stationary).
    pub converged: bool,
    /// The rotation (or reflection) applied to B's centred positions.
    pub rotation: [[f64; 3]; 3],
    /// The group of that alignment.
    pub group: Group,
    /// The coefficients.
    pub coefficients: Coefficients,
    /// The smallest face area along the path (unit-area endpoints), relative to the mean face
    /// area `1/#F`: a face collapsing would show here as a number near 0.
    pub min_face_area: f64,
    /// B's SRNF reparametrization onto A (with [`GeodesicOptions::reparametrize`] on shapes
    /// over K): the path ends at B ∘ γ.
    pub reparametrization: Option<super::reparam::ReparamSummary>,
}

/// A shape centred (vertex mean) and scaled to unit area.
pub(crate) fn unit_area(q: &[V3], faces: &[[u32; 3]]) -> Vec<V3> {
    let n = q.len() as f64;
    let mut c = [0.0; 3];
    for p in q {
        for d in 0..3 {
            c[d] += p[d];
        }
    }
    let c = c.map(|t| t / n);
    let s = 1.0 / area(q, faces).sqrt();
    q.iter()
        .map(|p| [s * (p[0] - c[0]), s * (p[1] - c[1]), s * (p[2] - c[2])])
        .collect()
}

/// Total area of `q` on `faces`.
pub(crate) fn area(q: &[V3], faces: &[[u32; 3]]) -> f64 {
    faces.iter().map(|f| face_area(q, f)).sum()
}

fn face_area(q: &[V3], f: &[u32; 3]) -> f64 {
    let [i, j, k] = f.map(|v| v as usize);
    0.5 * norm(cross(sub(q[j], q[i]), sub(q[k], q[i])))
}

/// A and B centred at unit area, and the rotation that turned B onto A.
pub(crate) type Endpoints = (Vec<V3>, Vec<V3>, [[f64; 3]; 3]);

/// The endpoints in the common frame: A and B at unit area, B turned onto A.
pub(crate) fn aligned_endpoints(
    a: &[V3],
    b: &[V3],
    faces: &[[u32; 3]],
    group: Group,
) -> Result<Endpoints, ElasticError> {
    super::check_shapes(&[a, b], faces)?;
    let (pa, pb) = (unit_area(a, faces), unit_area(b, faces));
    let mut m = [[0.0; 3]; 3];
    for (x, y) in pa.iter().zip(&pb) {
        for r in 0..3 {
            for c in 0..3 {
                m[r][c] += x[r] * y[c];
            }
        }
    }
    let r = orthogonal_fit(&m, group)?.rotation;
    let qb = pb
        .iter()
        .map(|y| [0, 1, 2].map(|i| r[i][0] * y[0] + r[i][1] * y[1] + r[i][2] * y[2]))
        .collect();
    Ok((pa, qb, r))
}

/// The H² geodesic between the shapes `a` and `b` (`#V by 3` each, in correspondence on
/// `faces`, `#F by 3`), with the default options: see the module documentation.
pub fn h2_geodesic(
    a: &[V3],
    b: &[V3],
    faces: &[[u32; 3]],
    options: &GeodesicOptions,
) -> Result<H2Geodesic, ElasticError> {
    h2_geodesic_with_progress(a, b, faces, options, &Silent)
}

/// [`h2_geodesic`], reporting one phase per stage with its iterations.
pub(crate) fn h2_geodesic_with_progress(
    a: &[V3],
    b: &[V3],
    faces: &[[u32; 3]],
    options: &GeodesicOptions,
    progress: &dyn Progress,
) -> Result<H2Geodesic, ElasticError> {
    options.validate()?;
    if options.reparametrize && super::multilevel::k_level_of(a.len(), faces).is_some() {
        check_shape(a, faces, 0)?;
        let ro = super::reparam::ReparamOptions {
            group: options.group,
            ..Default::default()
        };
        let rp = super::reparam::srnf_reparametrize(a, b, faces, &ro)?;
        let plain = GeodesicOptions {
            reparametrize: false,
            ..*options
        };
        let mut g = h2_geodesic_with_progress(a, &rp.resampled, faces, &plain, progress)?;
        g.reparametrization = Some(rp.summary());
        return Ok(g);
    }
    let (pa, pb, rotation) = aligned_endpoints(a, b, faces, options.group)?;
    let Some(level) = super::multilevel::k_level_of(pa.len(), faces)
        .filter(|&l| l > super::multilevel::COARSEST && options.frames > 2)
    else {
        return solve_path(linear_path(&pa, &pb, 2), faces, options, progress, rotation);
    };
    // Over K: straighten on the coarsest level, then carry the displacement up level by level.
    use super::multilevel::{prolong, restrict, COARSEST};
    let k_faces = |l: u32| -> Result<Vec<[u32; 3]>, ElasticError> {
        Ok(crate::sphere::icosphere(l)
            .map_err(|_| ElasticError::NoFaces)?
            .faces()
            .to_vec())
    };
    let coarse_faces = k_faces(COARSEST)?;
    let (ca, cb) = (restrict(&pa, COARSEST), restrict(&pb, COARSEST));
    let mut g = solve_path(
        linear_path(&ca, &cb, 2),
        &coarse_faces,
        options,
        progress,
        rotation,
    )?;
    let mut stages = std::mem::take(&mut g.stages);
    let mut history = std::mem::take(&mut g.history);
    for l in COARSEST + 1..=level {
        let (fa, fb) = (restrict(&pa, l), restrict(&pb, l));
        let coarse_linear =
            linear_path(&g.frames[0], &g.frames[g.frames.len() - 1], g.frames.len());
        let fine_linear = linear_path(&fa, &fb, g.frames.len());
        let start: Vec<Vec<V3>> = g
            .frames
            .iter()
            .zip(&coarse_linear)
            .zip(&fine_linear)
            .map(|((q, lin), fl)| {
                let d: Vec<V3> = q
                    .iter()
                    .zip(lin)
                    .map(|(x, y)| [x[0] - y[0], x[1] - y[1], x[2] - y[2]])
                    .collect();
                prolong(&d, l - 1)
                    .iter()
                    .zip(fl)
                    .map(|(dv, y)| [y[0] + dv[0], y[1] + dv[1], y[2] + dv[2]])
                    .collect()
            })
            .collect();
        let fl = if l == level {
            faces.to_vec()
        } else {
            k_faces(l)?
        };
        let at_frames = GeodesicOptions {
            frames: start.len(),
            ..*options
        };
        g = solve_path(start, &fl, &at_frames, progress, rotation)?;
        stages.append(&mut g.stages);
        history.append(&mut g.history);
    }
    g.stages = stages;
    g.history = history;
    g.linear_energy = path_energy(
        &linear_path(&pa, &pb, options.frames).concat(),
        pa.len(),
        faces,
        &options.coefficients,
        None,
        None,
    );
    g.converged = g
        .stages
        .last()
        .is_some_and(|s| s.stop != StopReason::MaxIterations);
    Ok(g)
}

/// `frames` shapes evenly spaced on the straight line from `a` to `b`.
pub(crate) fn linear_path(a: &[V3], b: &[V3], frames: usize) -> Vec<Vec<V3>> {
    (0..frames)
        .map(|i| {
            let t = i as f64 / (frames - 1).max(1) as f64;
            a.iter()
                .zip(b)
                .map(|(x, y)| [0, 1, 2].map(|d| (1.0 - t) * x[d] + t * y[d]))
                .collect()
        })
        .collect()
}

/// A path of `frames` shapes at times `k/(frames − 1)`, linearly interpolated from `path`.
pub(crate) fn resample(path: &[Vec<V3>], frames: usize) -> Vec<Vec<V3>> {
    let tc = path.len() - 1;
    (0..frames)
        .map(|k| {
            let t = k as f64 / (frames - 1) as f64 * tc as f64;
            let i = (t.floor() as usize).min(tc - 1);
            let s = t - i as f64;
            if s == 0.0 {
                return path[i].clone();
            }
            if s == 1.0 {
                return path[i + 1].clone();
            }
            path[i]
                .iter()
                .zip(&path[i + 1])
                .map(|(x, y)| [0, 1, 2].map(|d| (1.0 - s) * x[d] + s * y[d]))
                .collect()
        })
        .collect()
}

/// The frame counts of the coarse-to-fine stages ending at `frames`: 3, 5, 9, … while below,
/// then `frames` (starting from the given path's count when it has more than 2).
fn schedule(start: usize, frames: usize) -> Vec<usize> {
    let mut s = Vec::new();
    let mut t = start.max(3);
    while t < frames {
        s.push(t);
        t = 2 * t - 1;
    }
    s.push(frames);
    s
}

/// Minimizes the path energy of `start` (its endpoints fixed) coarse to fine in time up to
/// `options.frames` shapes; `rotation` is reported as the endpoints' alignment.
pub(crate) fn solve_path(
    start: Vec<Vec<V3>>,
    faces: &[[u32; 3]],
    options: &GeodesicOptions,
    progress: &dyn Progress,
    rotation: [[f64; 3]; 3],
) -> Result<H2Geodesic, ElasticError> {
    let c = options.coefficients;
    let n = start[0].len();
    let flat = |p: &[Vec<V3>]| p.concat();
    let linear = linear_path(&start[0], &start[start.len() - 1], options.frames);
    let linear_energy = path_energy(&flat(&linear), n, faces, &c, None, None);
    let mut path = start;
    let mut stages = Vec::new();
    let mut history = Vec::new();
    let first = if path.len() > 2 { path.len() } else { 3 };
    for t in schedule(first.min(options.frames), options.frames) {
        path = resample(&path, t);
        let e0 = path_energy(&flat(&path), n, faces, &c, None, None);
        if t == 2 {
            stages.push(Stage {
                frames: t,
                vertices: n,
                iterations: 0,
                evaluations: 1,
                energy_start: e0,
                energy: e0,
                stop: StopReason::NoInterior,
            });
            continue;
        }
        progress.begin(
            &format!("H² path, {t} shapes"),
            Some(options.max_iterations as u64),
        );
        let stage = minimize(&mut path, faces, options, progress, &mut history);
        progress.end();
        stages.push(stage?);
    }
    let mut steps = Vec::new();
    let energy = path_energy(&flat(&path), n, faces, &c, None, Some(&mut steps));
    let mean_face = 1.0 / faces.len() as f64;
    let min_face_area = path
        .iter()
        .flat_map(|q| faces.iter().map(move |f| face_area(q, f)))
        .fold(f64::INFINITY, f64::min)
        / mean_face;
    let converged = stages
        .last()
        .map(|s| s.stop != StopReason::MaxIterations)
        .unwrap_or(true);
    Ok(H2Geodesic {
        frames: path,
        energy,
        distance: energy.max(0.0).sqrt(),
        linear_energy,
        step_energies: steps,
        stages,
        history,
        converged,
        rotation,
        group: options.group,
        coefficients: c,
        min_face_area,
        reparametrization: None,
    })
}

/// The backtracking (Armijo) search along `d` (the interior frames' direction) from the path
/// `full` (`t` frames of `n` points) with energy and slope `(e, slope)`: up to 30 halvings from
/// a unit step; the accepted path, its energy and its gradient, or `None`. Counts the energy
/// evaluations in `evaluations`.
fn line_search(
    full: &[V3],
    d: &[V3],
    (n, t): (usize, usize),
    faces: &[[u32; 3]],
    c: &Coefficients,
    (e, slope): (f64, f64),
    evaluations: &mut usize,
) -> Option<(Vec<V3>, f64, Vec<V3>)> {
    let mut step = 1.0;
    for _ in 0..30 {
        let mut trial = full.to_vec();
        for (x, dv) in trial[n..(t - 1) * n].iter_mut().zip(d) {
            for k in 0..3 {
                x[k] += step * dv[k];
            }
        }
        let mut tg = vec![[0.0; 3]; full.len()];
        let te = path_energy(&trial, n, faces, c, Some(&mut tg), None);
        *evaluations += 1;
        if armijo(e, te, step, slope) {
            return Some((trial, te, tg));
        }
        step *= 0.5;
    }
    None
}

/// One stage: L-BFGS over the interior shapes of `path`.
fn minimize(
    path: &mut [Vec<V3>],
    faces: &[[u32; 3]],
    options: &GeodesicOptions,
    progress: &dyn Progress,
    history: &mut Vec<f64>,
) -> Result<Stage, ElasticError> {
    let c = options.coefficients;
    let t = path.len();
    let n = path[0].len();
    let inner = t - 2;
    let mid = &path[t / 2];
    let pre = Preconditioner::new(mid, faces, &c, t)?;
    let mut full: Vec<V3> = path.concat();
    let mut grad = vec![[0.0; 3]; full.len()];
    let mut evaluations = 1;
    let mut e = path_energy(&full, n, faces, &c, Some(&mut grad), None);
    if !e.is_finite() {
        return Err(ElasticError::Collapsed { frame: None });
    }
    let energy_start = e;
    let interior = |g: &[V3]| g[n..(t - 1) * n].to_vec();
    let mut g = interior(&grad);
    let mut mem: Memory<V3> = Memory::new(10);
    let mut recent: Vec<f64> = vec![e];
    let mut stop = StopReason::MaxIterations;
    let mut iterations = 0;
    let mut gamma = 1.0;
    while iterations < options.max_iterations {
        // H0 = γ P⁻¹ with γ = ⟨s, y⟩/⟨y, P⁻¹ y⟩ of the newest pair (the Barzilai–Borwein scaling
        // in P's inner product, cf. Nocedal & Wright (7.20)): the preconditioner gives the
        // shape of the Hessian, the pairs its scale. The other estimate, ⟨s, P s⟩/⟨s, y⟩ (a
        // sparse product instead of a solve), was measured slower: its steps are too long
        // and the line search halves them (docs/results.md, "Measurements behind the
        // defaults").
        let (d, slope) = mem.descent(
            &g,
            |_, q| {
                let mut r = pre.apply(q);
                for v in r.iter_mut() {
                    *v = v.map(|x| gamma * x);
                }
                r
            },
            |r| r.into_iter().map(|v| v.map(|x| -x)).collect(),
        );
        if slope.is_nan() || slope >= 0.0 {
            stop = StopReason::Stationary;
            break;
        }
        let accepted = line_search(&full, &d, (n, t), faces, &c, (e, slope), &mut evaluations);
        let Some((trial, te, tg)) = accepted else {
            if mem.is_empty() {
                stop = StopReason::Stationary;
                break;
            }
            mem.clear();
            continue;
        };
        let gn = interior(&tg);
        let s: Vec<V3> = trial[n..(t - 1) * n]
            .iter()
            .zip(&full[n..(t - 1) * n])
            .map(|(a, b)| [a[0] - b[0], a[1] - b[1], a[2] - b[2]])
            .collect();
        let y: Vec<V3> = gn
            .iter()
            .zip(&g)
            .map(|(a, b)| [a[0] - b[0], a[1] - b[1], a[2] - b[2]])
            .collect();
        let sy = field_dot(&s, &y);
        if sy > 1e-12 * field_dot(&s, &s).sqrt() * field_dot(&y, &y).sqrt() {
            let ypy = field_dot(&y, &pre.apply(&y));
            if ypy > 0.0 && ypy.is_finite() {
                gamma = sy / ypy;
            }
            mem.push(s, y);
        }
        full = trial;
        g = gn;
        e = te;
        iterations += 1;
        history.push(e);
        recent.push(e);
        progress.advance(iterations as u64);
        if iterations % 10 == 0 {
            progress.note(&format!("iteration {iterations}: energy {e:.9}"));
        }
        if recent.len() > options.window {
            let old = recent[recent.len() - 1 - options.window];
            if old - e < options.tolerance * e.abs() {
                stop = StopReason::Converged;
                break;
            }
        }
    }
    progress.advance(options.max_iterations as u64);
    for (i, q) in path.iter_mut().enumerate().take(inner + 1).skip(1) {
        q.copy_from_slice(&full[i * n..(i + 1) * n]);
    }
    Ok(Stage {
        frames: t,
        vertices: n,
        iterations,
        evaluations,
        energy_start,
        energy: e,
        stop,
    })
}
