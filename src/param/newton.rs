//! Projected Newton on many vertices at once: the exact Hessian of the objective with respect to
//! the tangent coordinates of a vertex set, assembled from per-face 6 × 6 Hessians each projected
//! onto the positive semi-definite cone (Teran, Sifakis, Irving & Fedkiw, "Robust quasistatic
//! finite elements and flesh simulation", SCA 2005, section 5), solved by a sparse Cholesky
//! factorization (faer, approximate minimum degree ordering), with a flip-refusing backtracking
//! line search along the Newton direction.
//!
//! Why: per-vertex Newton sweeps converge slowly where vertices are coupled strongly, as around
//! triangles held at the sliver guard's knee (a stiff penalty, λ = 1000 per triangle): one
//! vertex cannot move without making a held triangle worse, and only a joint move of the whole
//! region lowers the objective. The sweeps' active set then stays at a few per cent of the
//! vertices while the objective creeps down by about 1e-5 per sweep. The joint Newton step on that
//! region takes those coupled moves at once.
//!
//! Invariants: a step is accepted only if every face around the moved vertices is strictly
//! positive by the exact predicate and obeys the sweeps' arc bound (so the map stays bijective,
//! as with every other step of the optimizer) and the objective decreases (Armijo). Assembly runs
//! in parallel but is combined in face order, and the factorization and solve are sequential, so
//! the result does not depend on the thread count.

use super::closed_form::face_invariants6;
use super::flatten::Flatten;
use super::lbfgs::{feasible, total_objective_fixed};
use super::objective::{Objective, Params};
use crate::mesh::connectivity::Connectivity;
use crate::optim::cholesky::Cholesky;
use crate::optim::dual::{HyperDual, Scalar};
use crate::optim::lbfgs::{armijo, backtrack};
use crate::optim::tangent::lift;
use crate::sphere::spherical::tangent_frame;
use faer::sparse::{SparseColMat, Triplet};
use nalgebra::{Matrix6, SymmetricEigen};
use rayon::prelude::*;

/// Longest tangent displacement of any vertex in one trial (the sweeps' bound).
const MAX_STEP: f64 = 0.25;
/// Step halvings before an iteration gives up.
const MAX_HALVINGS: usize = 30;
/// Diagonal regularization relative to the largest diagonal entry: the projected Hessian is only
/// semi-definite (a face's flat directions), and the shift makes it definite without changing
/// the step in the directions that carry curvature.
const SHIFT: f64 = 1e-10;

/// Lower edge of the band below the guard's knee `t_τ` in which the guard's curvature is added
/// to a face's Hessian as if the guard were active (0.8 `t_τ`): without it the full Newton step
/// pushes triangles just below the knee far across it and the line search halves the step
/// again and again; with it the full step is accepted in most iterations, and a wider band
/// gains less per iteration (docs/results.md, "Measurements behind the defaults").
const GUARD_BAND: f64 = 0.8;

/// Relative shift of the per-face positive semi-definiteness test (see [`face_terms`]): far
/// below the joint system's own [`SHIFT`], so a face that passes adds no negative curvature the
/// system's shift does not cover.
const PSD_TEST_SHIFT: f64 = 1e-12;

/// Marks a vertex outside the solved set.
const FIXED: u32 = u32::MAX;

/// Per-face objective derivatives in the local variables of its corners.
struct FaceTerms {
    g: [f64; 6],
    h: [[f64; 6]; 6],
}

/// Objective of face `f` as a 6-variable hyper-dual number: corner k's tangent coordinates are
/// variables 2k, 2k + 1 when it is free (`frame[k]` given), constants otherwise. Runs as code
/// compiled for AVX2 + FMA where the processor has them, with the same bits (see
/// [`newton_step`](super::optimize::newton_step)).
fn face_terms(obj: &Objective, f: u32, frame: [Option<([f64; 3], [f64; 3])>; 3]) -> FaceTerms {
    #[cfg(target_arch = "x86_64")]
    if super::optimize::avx2_fma() {
        // SAFETY: the processor supports AVX2 and FMA (checked just above).
        return unsafe { face_terms_avx2(obj, f, frame) };
    }
    face_terms_body(obj, f, frame)
}

/// [`face_terms`] compiled for AVX2 + FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn face_terms_avx2(obj: &Objective, f: u32, frame: [Option<([f64; 3], [f64; 3])>; 3]) -> FaceTerms {
    face_terms_body(obj, f, frame)
}

/// The Jacobian invariants `(f, d)` of face `f` as 6-variable hyper-dual numbers in its
/// corners' tangent coordinates: in closed form for the `exp` flattening
/// ([`face_invariants6`]), by dual numbers through the flattening for `chord`
/// ([`face_invariants_dual`]).
#[inline(always)]
fn face_invariants(
    obj: &Objective,
    f: u32,
    frame: [Option<([f64; 3], [f64; 3])>; 3],
) -> (HyperDual<6>, HyperDual<6>) {
    if obj.params.flatten == Flatten::Exp {
        face_invariants6(obj, f, frame)
    } else {
        face_invariants_dual(obj, f, frame)
    }
}

/// [`face_invariants`] by dual numbers through the whole flattening, for every flattening: the
/// reference the closed form is tested against.
#[inline(always)]
pub(super) fn face_invariants_dual(
    obj: &Objective,
    f: u32,
    frame: [Option<([f64; 3], [f64; 3])>; 3],
) -> (HyperDual<6>, HyperDual<6>) {
    let c = obj.conn.face(f);
    let p: [[HyperDual<6>; 3]; 3] = std::array::from_fn(|k| {
        let q = obj.sphere[c[k] as usize];
        match frame[k] {
            Some((t1, t2)) => lift(
                q,
                t1,
                t2,
                HyperDual::<6>::var(0.0, 2 * k),
                HyperDual::<6>::var(0.0, 2 * k + 1),
            ),
            None => q.map(HyperDual::<6>::cst),
        }
    });
    super::flatten::invariants(p, &obj.params.frames[f as usize], obj.params.flatten)
}

/// [`face_terms`] without the dispatch.
#[inline(always)]
fn face_terms_body(obj: &Objective, f: u32, frame: [Option<([f64; 3], [f64; 3])>; 3]) -> FaceTerms {
    let (ff, d) = face_invariants(obj, f, frame);
    let mut e = obj.face_from_invariants(f, obj.conn.face(f), ff, d);
    if let Some(g) = obj.params.guard {
        // The guard's curvature is zero below its knee, so the Newton model would push a triangle
        // just below it far across; within a band below the knee its Gauss–Newton term
        // 2λ/#F ∇(t/t_τ) ∇(t/t_τ)ᵀ is added as if it were active (a PSD majorizer's curvature).
        let t = ff / (d * 2.0);
        if t.v > GUARD_BAND * g.t_max && t.v <= g.t_max {
            let w = 2.0 * g.weight * obj.params.inv_faces / (g.t_max * g.t_max);
            for i in 0..6 {
                for j in 0..6 {
                    e.h[i][j] += w * t.g[i] * t.g[j];
                }
            }
        }
    }
    // Projection onto the PSD cone: eigenvalues below zero replaced by zero.
    let m = Matrix6::from_fn(|i, j| 0.5 * (e.h[i][j] + e.h[j][i]));
    // Already positive semi-definite up to rounding (a Cholesky factor of m + ε I exists, ε =
    // 1e-12 of the largest diagonal entry): nothing to project. A face whose three corners all
    // move has the rigid rotations as a null space, so an unshifted test can fail on a face that
    // is semi-definite up to rounding and send it to the eigen-decomposition (horse-05: the
    // eigen-decompositions' samples 10.3 → 8.9 %; most faces that reach it are indefinite).
    let top = (0..6).fold(0.0_f64, |a, i| a.max(m[(i, i)].abs()));
    if (m + Matrix6::identity() * (PSD_TEST_SHIFT * top))
        .cholesky()
        .is_some()
    {
        return FaceTerms {
            g: e.g,
            h: std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)])),
        };
    }
    let eig = SymmetricEigen::new(m);
    let lam = eig.eigenvalues.map(|l| l.max(0.0));
    let q = eig.eigenvectors;
    let proj = q * Matrix6::from_diagonal(&lam) * q.transpose();
    FaceTerms {
        g: e.g,
        h: std::array::from_fn(|i| std::array::from_fn(|j| proj[(i, j)])),
    }
}

/// The joint gradient (`2n`: tangent coordinates of the free vertices, `slot[v]` their index,
/// `FIXED` for the others) and the upper triangle of the joint Hessian as triplets, summed
/// over the faces `faces` from their projected terms `terms` (consumed: freed here).
fn assemble(
    conn: &Connectivity,
    faces: &[u32],
    terms: Vec<FaceTerms>,
    slot: &[u32],
    n: usize,
) -> (Vec<f64>, Vec<Triplet<usize, usize, f64>>) {
    let mut grad = vec![0.0; 2 * n];
    let mut trip: Vec<Triplet<usize, usize, f64>> = Vec::with_capacity(faces.len() * 21);
    for (&f, t) in faces.iter().zip(&terms) {
        // Row of local variable 2k + d (corner k, coordinate d) in the joint system, if free.
        let c = conn.face(f);
        let row: [Option<usize>; 6] = std::array::from_fn(|i| {
            let s = slot[c[i / 2] as usize];
            (s != FIXED).then(|| 2 * s as usize + i % 2)
        });
        for (i, ri) in row.iter().enumerate() {
            let Some(ra) = *ri else { continue };
            grad[ra] += t.g[i];
            for (j, rj) in row.iter().enumerate() {
                if let Some(rb) = *rj {
                    if ra <= rb {
                        trip.push(Triplet::new(ra, rb, t.h[i][j]));
                    }
                }
            }
        }
    }
    (grad, trip)
}

/// The Newton direction `−H⁻¹ g` for the gradient `grad` (`2n`) and the upper triangle of the
/// projected Hessian `trip` (triplets, repeated entries summed), shifted by `SHIFT` times its
/// largest diagonal entry so the sparse Cholesky factorization (faer, AMD ordering) exists.
/// `None` when the diagonal is not positive and finite or the factorization fails.
fn newton_direction(mut trip: Vec<Triplet<usize, usize, f64>>, grad: &[f64]) -> Option<Vec<f64>> {
    let n = grad.len() / 2;
    let mut diag = vec![0.0; 2 * n];
    for t in &trip {
        if t.row == t.col {
            diag[t.row] += t.val;
        }
    }
    let top = diag.iter().fold(0.0_f64, |a, &b| a.max(b));
    if !(top > 0.0 && top.is_finite()) {
        return None;
    }
    for i in 0..2 * n {
        trip.push(Triplet::new(i, i, SHIFT * top));
    }
    let h = SparseColMat::<usize, f64>::try_new_from_triplets(2 * n, 2 * n, &trip).ok()?;
    drop(trip);
    let chol = Cholesky::of_upper(h)?;
    let mut step: Vec<f64> = grad.iter().map(|g| -g).collect();
    chol.solve_in_place(&mut step, &mut chol.scratch());
    Some(step)
}

/// Runs up to `iterations` projected Newton iterations on the vertices `verts` (the others
/// fixed) over the objective of `params`; stops early when the line search fails (no admissible
/// step lowers the objective). Returns the total decrease of the objective.
pub(crate) fn projected_newton(
    params: &Params,
    conn: &Connectivity,
    sphere: &mut [[f64; 3]],
    verts: &[u32],
    iterations: usize,
) -> f64 {
    let n = verts.len();
    if n == 0 {
        return 0.0;
    }
    let mut slot = vec![FIXED; conn.num_vertex_slots()];
    for (i, &v) in verts.iter().enumerate() {
        slot[v as usize] = i as u32;
    }
    let mut seen = vec![false; conn.num_face_slots()];
    let mut faces: Vec<u32> = Vec::new();
    for &v in verts {
        for &f in conn.vertex_faces(v) {
            if !seen[f as usize] {
                seen[f as usize] = true;
                faces.push(f);
            }
        }
    }
    faces.sort_unstable();
    let mut trial = sphere.to_vec();
    let mut total = 0.0;
    // Objective over the faces at the current positions: evaluated once, then carried over from
    // each accepted trial (the same faces at the same positions, so the same value).
    let mut carried = None;
    for _ in 0..iterations {
        let frames: Vec<([f64; 3], [f64; 3])> = verts
            .iter()
            .map(|&v| tangent_frame(sphere[v as usize]))
            .collect();
        let obj = Objective {
            params,
            conn,
            sphere,
        };
        let terms: Vec<FaceTerms> = faces
            .par_iter()
            .with_min_len(256)
            .map(|&f| {
                let c = conn.face(f);
                let fr = c.map(|w| {
                    let s = slot[w as usize];
                    (s != FIXED).then(|| frames[s as usize])
                });
                face_terms(&obj, f, fr)
            })
            .collect();
        // The per-face terms are in the triplets afterwards and freed before the factorization,
        // the stage's memory peak.
        let (grad, trip) = assemble(conn, &faces, terms, &slot, n);
        if grad.iter().any(|g| !g.is_finite()) {
            break;
        }
        let Some(step) = newton_direction(trip, &grad) else {
            break;
        };
        let slope: f64 = grad.iter().zip(&step).map(|(g, d)| g * d).sum();
        // Written so that NaN fails too.
        if slope.is_nan() || slope >= 0.0 {
            break;
        }
        let longest = step
            .chunks_exact(2)
            .map(|d| (d[0] * d[0] + d[1] * d[1]).sqrt())
            .fold(0.0, f64::max);
        let alpha = if longest > MAX_STEP {
            MAX_STEP / longest
        } else {
            1.0
        };
        let e0 = *carried.get_or_insert_with(|| total_objective_fixed(&obj, &faces));
        let accepted = backtrack(alpha, MAX_HALVINGS, |alpha| {
            for (i, &v) in verts.iter().enumerate() {
                let (t1, t2) = frames[i];
                let p = sphere[v as usize];
                let (du, dw) = (alpha * step[2 * i], alpha * step[2 * i + 1]);
                let q0 = [0, 1, 2].map(|k| p[k] + du * t1[k] + dw * t2[k]);
                let nq = (q0[0] * q0[0] + q0[1] * q0[1] + q0[2] * q0[2]).sqrt();
                trial[v as usize] = q0.map(|x| x / nq);
            }
            let e1 = feasible(conn, sphere, &trial, &faces).then(|| {
                total_objective_fixed(
                    &Objective {
                        params,
                        conn,
                        sphere: &trial,
                    },
                    &faces,
                )
            })?;
            armijo(e0, e1, alpha, slope).then_some(e1)
        });
        let Some((_, e1)) = accepted else {
            for &v in verts {
                trial[v as usize] = sphere[v as usize];
            }
            break;
        };
        for &v in verts {
            sphere[v as usize] = trial[v as usize];
        }
        total += e0 - e1;
        carried = Some(e1);
    }
    total
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::geometry::normalize;
    use crate::param::energy::Energy;
    use crate::param::flatten::{invariants, Flatten, SurfaceFrame};

    /// Log² energy of the face `p` (unit points) moved by tangent coordinates `z` (corner k by
    /// z[2k], z[2k+1] in its frame), as a 6-variable hyper-dual number with values `z`.
    fn face_energy(p: [[f64; 3]; 3], s: &SurfaceFrame, z: [f64; 6]) -> HyperDual<6> {
        let q: [[HyperDual<6>; 3]; 3] = std::array::from_fn(|k| {
            let (t1, t2) = tangent_frame(p[k]);
            lift(
                p[k],
                t1,
                t2,
                HyperDual::<6>::var(z[2 * k], 2 * k),
                HyperDual::<6>::var(z[2 * k + 1], 2 * k + 1),
            )
        });
        let (f, d) = invariants(q, s, Flatten::Exp);
        Energy::Log2.eval(f, d, 1.0 / 3.0)
    }

    #[test]
    fn six_variable_derivatives_match_central_differences() {
        // Seeded LCG triangles of three sizes, each corner's tangent coordinates as variables (the
        // cross-corner blocks are what the joint solve adds to the per-vertex Newton step); the
        // gradient against central differences of the
        // value, the Hessian against central differences of the gradient, with a step of 1e-4 of
        // the triangle's size (the derivatives scale with powers of 1/size, so the relative
        // truncation error O((h/size)²) is about 1e-8, and rounding stays below 1e-10).
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        let mut rnd = || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        // The largest deviation measured is 1.4e-8 of the scale (the largest |value, gradient,
        // Hessian entry| of the face): the bound is 1e-7.
        const TOL: f64 = 1e-7;
        let mut checked = 0;
        for trial in 0..60 {
            let size = [0.02, 0.1, 0.5][trial % 3];
            let h = 1e-4 * size;
            // A well-shaped spherical triangle of circumradius `size` around a random centre
            // (corners 120° ± 20° apart), so that no derivative is dominated by a thin side.
            let c = normalize([rnd(), rnd(), rnd()]).unwrap();
            let (e1, e2) = tangent_frame(c);
            let p: [[f64; 3]; 3] = std::array::from_fn(|k| {
                let t = std::f64::consts::TAU * k as f64 / 3.0 + 0.7 * rnd();
                normalize([0, 1, 2].map(|i| c[i] + size * (t.cos() * e1[i] + t.sin() * e2[i])))
                    .unwrap()
            });
            // The surface triangle: the chord triangle distorted about its first corner by a
            // random affine map within 30 % of the identity.
            let a: [[f64; 3]; 3] = std::array::from_fn(|i| {
                std::array::from_fn(|j| f64::from(u8::from(i == j)) + 0.3 * rnd())
            });
            let x: [[f64; 3]; 3] = std::array::from_fn(|k| {
                let r = [0, 1, 2].map(|i| p[k][i] - p[0][i]);
                [0, 1, 2].map(|i| p[0][i] + a[i][0] * r[0] + a[i][1] * r[1] + a[i][2] * r[2])
            });
            let s = SurfaceFrame::new(x);
            // The exp flattening starts at the corner opposite the shortest arc, so the energy
            // is only piecewise smooth where two arcs tie: keep the shortest arc clearly shortest
            // (by 5 %) so that the differences never straddle a switch.
            let arc = |a: [f64; 3], b: [f64; 3]| crate::sphere::spherical::arc(a, b);
            let mut l = [arc(p[1], p[2]), arc(p[2], p[0]), arc(p[0], p[1])];
            l.sort_by(f64::total_cmp);
            if l[1] < 1.05 * l[0] {
                continue;
            }
            let e = face_energy(p, &s, [0.0; 6]);
            let scale =
                e.g.iter()
                    .chain(e.h.iter().flatten())
                    .fold(e.v.abs(), |a, b| a.max(b.abs()));
            for i in 0..6 {
                let mut zp = [0.0; 6];
                let mut zm = [0.0; 6];
                zp[i] = h;
                zm[i] = -h;
                let (ep, em) = (face_energy(p, &s, zp), face_energy(p, &s, zm));
                let g_fd = (ep.v - em.v) / (2.0 * h);
                assert!(
                    (g_fd - e.g[i]).abs() <= TOL * scale,
                    "{trial} g{i}: {g_fd} vs {}",
                    e.g[i]
                );
                for j in 0..6 {
                    let h_fd = (ep.g[j] - em.g[j]) / (2.0 * h);
                    assert!(
                        (h_fd - e.h[i][j]).abs() <= TOL * scale,
                        "{trial} h{i}{j}: {h_fd} vs {}",
                        e.h[i][j]
                    );
                    assert!((e.h[i][j] - e.h[j][i]).abs() <= 1e-12 * scale, "symmetric");
                }
                checked += 1;
            }
        }
        // 45 of the 60 triangles have a clearly shortest arc.
        assert_eq!(checked, 6 * 45);
    }
}
