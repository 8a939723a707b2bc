//! The search: L-BFGS on one step with a line search that refuses flips, K's samples and
//! their faces, B sampled at the warped points, the warp's distortion and B's new sphere map.

use super::objective::{face_field, StepEval, StepObjective};
use super::options::*;
use super::ElasticError;
use crate::mesh::geometry::{dot, sub};
use crate::mesh::Mesh;
use crate::register::warp::{step_apply, Scratch, Step};
use crate::remesh::ParametrizedSurface;
use crate::sphere::icosphere::{icosphere, icosphere_vertex_count};
use crate::sphere::spherical::{orientation, signed_area};
use rayon::prelude::*;

type V3 = [f64; 3];

/// Halvings of the line search (2^-30 ≈ 1e-9 of the first trial).
pub(crate) const MAX_HALVINGS: usize = 30;
/// Halvings of an accepted step that flips a face of the finest K (a smooth step that is
/// flip-free on the coarse samples almost never does).
pub(crate) const MAX_FINE_HALVINGS: usize = 20;
/// Curvature pairs of the L-BFGS (the problems have 16–480 unknowns).
pub(crate) const MEMORY: usize = 8;
/// Largest displacement of a point of K in the first trial of a step, radians: keeps the
/// first trial inside the basin of the registered correspondence.
pub(crate) const FIRST_STEP: f64 = 0.02;
/// The same for a free-form step: a tenth of K's level-5 edge (0.038 rad), so that the first
/// trial of a per-point step does not fold the triangulation.
pub(crate) const FIRST_FREE_STEP: f64 = 0.004;

/// L-BFGS on one step from c = 0; returns the coefficients, the last evaluation and the stats.
pub(crate) fn minimize_step(
    prob: &StepObjective,
    opts: &ReparamOptions,
    level: u32,
    degree: usize,
) -> (Vec<f64>, StepEval, ReparamStepStats) {
    use crate::optim::lbfgs::{armijo, backtrack, Memory};
    use crate::optim::vector::field_dot;
    let mut c = vec![0.0; prob.nb];
    let mut cur = prob.eval(&c, true);
    let mut st = ReparamStepStats {
        level,
        degree,
        iterations: 0,
        evaluations: 1,
        flip_rejections: 0,
        turned_at_start: prob.turned_at_start(),
        fine_halvings: 0,
        start: cur.data,
        end: cur.data,
    };
    if !cur.value.is_finite() {
        return (c, cur, st);
    }
    let mut mem: Memory<f64> = Memory::new(MEMORY);
    let mut stalls = 0;
    for _ in 0..opts.max_iterations {
        let h0 = |m: &Memory<f64>, q: &[f64]| -> Vec<f64> {
            let gamma = match m.last() {
                Some((s, y)) => field_dot(s, y) / field_dot(y, y),
                None => 1.0,
            };
            q.iter().map(|x| x * gamma).collect()
        };
        let fresh = mem.is_empty();
        let (d, slope) = mem.descent(&cur.grad, h0, |r| r.iter().map(|x| -x).collect());
        if slope.is_nan() || slope >= 0.0 {
            break;
        }
        let mut t0 = 1.0;
        if fresh {
            let disp = (0..prob.base.len())
                .map(|v| {
                    let x = prob.displacement(v, &d);
                    dot(x, x).sqrt()
                })
                .fold(0.0f64, f64::max);
            if disp > 0.0 {
                t0 = if prob.free {
                    FIRST_FREE_STEP
                } else {
                    FIRST_STEP
                } / disp;
            }
        }
        let acc = backtrack(t0, MAX_HALVINGS, |t| {
            let trial: Vec<f64> = c.iter().zip(&d).map(|(a, b)| a + t * b).collect();
            let ev = prob.eval(&trial, true);
            st.evaluations += 1;
            if ev.flips > 0 {
                st.flip_rejections += 1;
                return None;
            }
            armijo(cur.value, ev.value, t, slope).then_some((trial, ev))
        });
        let Some((_, (trial, ev))) = acc else {
            if mem.is_empty() {
                break;
            }
            mem.clear();
            continue;
        };
        let rel = (cur.value - ev.value) / cur.value.abs().max(1e-300);
        mem.offer_step(&trial, &c, &ev.grad, &cur.grad);
        c = trial;
        cur = ev;
        st.iterations += 1;
        if rel < opts.tolerance {
            stalls += 1;
            if stalls >= 3 {
                break;
            }
        } else {
            stalls = 0;
        }
    }
    st.end = cur.data;
    (c, cur, st)
}

/// The SRNF field of `x` on `faces` (see [`super::srnf_field`]).
pub(crate) fn field(x: &[V3], faces: &[[u32; 3]]) -> Vec<V3> {
    faces.iter().map(|&f| face_field(x, f).0).collect()
}

/// The level L of K when `n` is K's vertex count, else an error.
pub(crate) fn k_of(n: usize) -> Result<(u32, Mesh), ElasticError> {
    let l = (0..=crate::sphere::icosphere::MAX_LEVEL)
        .find(|&l| icosphere_vertex_count(l) == n)
        .ok_or(ElasticError::NotOverK { vertices: n })?;
    Ok((
        l,
        icosphere(l).map_err(|_| ElasticError::NotOverK { vertices: n })?,
    ))
}

/// B at the points `pts` (walks from `hint`), and the faces located.
pub(crate) fn sample(b: &ParametrizedSurface, pts: &[V3], hint: &[u32]) -> (Vec<V3>, Vec<u32>) {
    pts.par_iter()
        .enumerate()
        .map(|(v, &p)| {
            let mut rng = (v as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
            let loc = b.locator.walk_from(hint[v], p, &mut rng).0;
            (b.position(&loc), loc.face)
        })
        .unzip()
}

/// Faces of `faces` not strictly positive at `pts` (exact test).
pub(crate) fn count_flips(pts: &[V3], faces: &[[u32; 3]]) -> usize {
    faces
        .par_iter()
        .filter(|f| orientation(pts[f[0] as usize], pts[f[1] as usize], pts[f[2] as usize]) <= 0)
        .count()
}

/// Log-area distortion of the warp taking `from` to `to` on `faces`.
pub(crate) fn distortion(from: &[V3], to: &[V3], faces: &[[u32; 3]]) -> WarpDistortion {
    let mut sum = 0.0;
    let mut max = 0.0f64;
    for f in faces {
        let [i, j, k] = f.map(|v| v as usize);
        let a0 = signed_area(from[i], from[j], from[k]);
        let a1 = signed_area(to[i], to[j], to[k]);
        let r = if a1 > 0.0 {
            (a1 / a0).ln().abs()
        } else {
            f64::INFINITY
        };
        sum += r;
        max = max.max(r);
    }
    let disp = from
        .iter()
        .zip(to)
        .map(|(a, b)| crate::sphere::spherical::arc(*a, *b))
        .fold(0.0f64, f64::max);
    WarpDistortion {
        mean_abs_log_area: sum / faces.len() as f64,
        max_abs_log_area: max,
        max_displacement: disp,
        flips: count_flips(to, faces),
    }
}

/// B's new sphere map γ⁻¹ ∘ φ_B at B's vertices, piecewise linear on γ(K), and the count of
/// B's triangles it turns over.
pub(crate) fn new_sphere_map(b: &ParametrizedSurface, k: &Mesh, warped: &[V3]) -> (Vec<V3>, usize) {
    let Ok(wk) = Mesh::new(warped.to_vec(), k.faces().to_vec()) else {
        return (b.sphere_points().to_vec(), usize::MAX);
    };
    let Ok(loc) = crate::remesh::locate::SphereLocator::new(&wk) else {
        return (b.sphere_points().to_vec(), usize::MAX);
    };
    let (locs, _) = loc.locate_all(b.sphere_points());
    let kp = k.positions();
    let sphere: Vec<V3> = locs
        .iter()
        .map(|l| {
            let p = crate::remesh::interpolate(l, k.faces(), kp);
            let n = dot(p, p).sqrt();
            p.map(|t| t / n)
        })
        .collect();
    let flips = count_flips(&sphere, b.surface.faces());
    (sphere, flips)
}

/// A free-form step's displacement on level `l` (the accepted points `points` against the
/// warp so far `cur` there) prolongated level by level to the finest K (`levels.1`, each new
/// point the mean of its edge's ends) and applied, halved while a face of K's `faces` flips;
/// the warp moved (none after [`MAX_FINE_HALVINGS`] halvings) and the halvings.
pub(crate) fn prolong_free_step(
    cur: &[V3],
    points: &[V3],
    (l, level): (u32, u32),
    faces: &[[u32; 3]],
) -> (Option<Vec<V3>>, usize) {
    let mut disp: Vec<V3> = points.iter().zip(cur).map(|(p, u)| sub(*p, *u)).collect();
    for m in l..level {
        disp = super::super::multilevel::prolong(&disp, m);
    }
    let mut scale = 1.0;
    let mut halvings = 0;
    loop {
        let moved: Vec<V3> = cur
            .par_iter()
            .zip(&disp)
            .map(|(u, d)| {
                let w = [
                    u[0] + scale * d[0],
                    u[1] + scale * d[1],
                    u[2] + scale * d[2],
                ];
                let n = dot(w, w).sqrt();
                w.map(|t| t / n)
            })
            .collect();
        if count_flips(&moved, faces) == 0 {
            return (Some(moved), halvings);
        }
        if halvings >= MAX_FINE_HALVINGS {
            return (None, halvings);
        }
        halvings += 1;
        scale *= 0.5;
    }
}

/// A harmonic step of `degree` with coefficients `c` applied to all of K (`cur`, the warp so
/// far), `c` halved while a face of `faces` flips; the warp moved and the step (none after
/// [`MAX_FINE_HALVINGS`] halvings), and the halvings.
pub(crate) fn apply_on_k(
    cur: &[V3],
    c: &mut [f64],
    degree: usize,
    faces: &[[u32; 3]],
) -> (Option<(Vec<V3>, Step)>, usize) {
    let mut halvings = 0;
    loop {
        let step = Step {
            degree,
            coeffs: c.to_vec(),
        };
        let moved: Vec<V3> = cur
            .par_iter()
            .map_init(Scratch::default, |s, &p| step_apply(&step, p, s))
            .collect();
        let flips = count_flips(&moved, faces);
        if flips == 0 {
            return (Some((moved, step)), halvings);
        }
        if halvings >= MAX_FINE_HALVINGS {
            return (None, halvings);
        }
        halvings += 1;
        c.iter_mut().for_each(|x| *x *= 0.5);
    }
}
