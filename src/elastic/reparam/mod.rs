//! The SRNF distance modulo reparametrization: B's sphere map composed with a flip-free warp γ
//! of the sphere (and a rotation of B in space) chosen to minimize the SRNF distance to A.
//!
//! **Formula** (Jermyn, Kurtek, Klassen & Srivastava, "Elastic shape matching of parameterized
//! surfaces using square root normal fields", ECCV 2012; Kurtek, Klassen, Ding & Srivastava,
//! "A novel Riemannian framework for shape analysis of 3D objects", CVPR 2010):
//! `d([A], [B]) = min_{O, γ} ‖q_A − O (q_B ∘ γ) √J_γ‖`, the fields at unit area. The SRNF of B
//! reparametrized by γ is `(q_B ∘ γ) √J_γ`, which is exactly the SRNF of the surface B ∘ γ; on
//! the icosphere K that is the field of B remeshed through the composed map, `x_v = B(γ(k_v))`
//! for K's points `k_v` (B's surface interpolated piecewise linearly in B's spherical
//! triangles, by the central-projection barycentric coordinates of [`crate::remesh`]), over
//! K's faces. The objective of a warp step with coefficients `c` is
//!
//! `E(c) = 2 − 2 tr(Oᵀ M)/(‖q_A‖ ‖q_x‖) + λ Σ_j l_j(l_j + 1) c_j²`,
//!
//! `M = Σ_f q_{A,f} q_{x,f}ᵀ`, `O` its orthogonal Procrustes fit, so that the first two terms
//! are the squared SRNF distance of A and B ∘ γ at unit area; the last is the Dirichlet (H¹)
//! norm of the step's displacement ([`crate::register::harmonics`]). The step is
//! `γ_new(k_v) = normalize(u_v + Σ_j c_j e_j(u_v))`, `u_v = γ_old(k_v)`, `e_j` the unit tangent
//! fields of spherical-harmonic degree ≤ L (gradients and rotated gradients; their span holds
//! the rotations of the sphere at degree 1), composed step after step as in
//! [`crate::register::warp`].
//!
//! **Exact gradient.** By the envelope theorem (O maximizes `tr(Oᵀ M)`), with `σ = ‖q_A‖ ‖q_x‖`
//! and `c = tr(Oᵀ M)/σ`: `∂E/∂q_{x,f} = −2 (Oᵀ q_{A,f}/σ − c q_{x,f}/‖q_x‖²)`; through
//! `q = n/√|n|`, `∂q/∂n = (I − ½ n̂ n̂ᵀ)/√|n|`; through `n_f = ½ (x_j − x_i) × (x_k − x_i)` to the
//! vertices; through `x = Σ_i λ_i P_i`, `λ_i = w_i/s`, `w_i = r_i · p` (`r_0 = b × c`,
//! `r_1 = c × a`, `r_2 = a × b` for the spherical triangle `(a, b, c)` of B containing `p`,
//! `s = Σ w_i`) to `∂x/∂p = Σ_i P_i (r_i − λ_i Σ_k r_k)ᵀ / s`; through the normalization
//! `∂p/∂ũ = (I − p pᵀ)/|ũ|`; and `∂ũ/∂c_j = e_j(u_v)`. The interpolation is continuous across
//! B's edges and smooth inside B's triangles, so the gradient is exact almost everywhere.
//! `validation/elastic_reference.py` recomputes value and gradient with numpy (1e-10).
//!
//! **Search.** Coarse to fine ([`ReparamOptions::schedule`]): each step is solved on the
//! first `10·4^l + 2` points of K (K of level `l`, whose points are a prefix of the finer
//! levels') with A's remesh restricted there, by L-BFGS whose Armijo line search refuses any
//! trial that turns a face of K's level-`l` triangulation over (exact orientation test); the
//! accepted step is then applied to all of K's points and halved until no face of the finest K
//! is flipped either. So γ is flip-free on K by exact predicates, and B's sphere map composed
//! with it stays a bijection.
//!
//! **B's new sphere map.** Sampling B at `γ(k_v)` is remeshing B through the sphere map
//! `γ⁻¹ ∘ φ_B`; its points at B's vertices are `γ⁻¹(φ_B(x))`, computed piecewise linearly on
//! the warped triangulation `γ(K)` and reported with the count of B's triangles that it turns
//! over ([`Reparametrization::sphere_flips`]).
//!
//! Layout: the options and records in `options.rs`, one step's objective in `objective.rs`, the
//! search's pieces in `search.rs`.

mod objective;
mod options;
mod search;

use super::ElasticError;
use crate::mesh::geometry::dot;
use crate::mesh::Mesh;
use crate::procrustes::Group;
use crate::register::harmonics::field_count;
use crate::register::warp::Warp;
use crate::remesh::ParametrizedSurface;
use crate::sphere::icosphere::icosphere;
use objective::{face_field, StepObjective};
use search::*;

pub use options::*;

type V3 = [f64; 3];

/// The SRNF distance of `a` and `b` modulo reparametrization, for shapes over the icosphere
/// K (`#K by 3` each, with K's `faces`, e.g. the remeshes of a chain): B's remesh is taken as
/// its surface with K as its sphere map, composed with the warp γ found by
/// [`srnf_reparametrize_surface`]. Errors: shapes not over K, shapes of no area.
pub fn srnf_reparametrize(
    a: &[V3],
    b: &[V3],
    faces: &[[u32; 3]],
    opts: &ReparamOptions,
) -> Result<Reparametrization, ElasticError> {
    super::check_shape(b, faces, 1)?;
    if a.len() != b.len() {
        return Err(ElasticError::SizeMismatch {
            shape: 1,
            expected: a.len(),
            got: b.len(),
        });
    }
    let (_, k) = k_of(a.len())?;
    if k.faces() != faces {
        return Err(ElasticError::NotOverK { vertices: a.len() });
    }
    let surface =
        Mesh::new(b.to_vec(), faces.to_vec()).map_err(|e| ElasticError::Sphere(e.to_string()))?;
    let ps =
        ParametrizedSurface::new(surface, &k).map_err(|e| ElasticError::Sphere(e.to_string()))?;
    srnf_reparametrize_surface(a, &ps, opts)
}

/// The SRNF distance of `a` (`#K by 3` over the icosphere K, K's faces) and the parametrized
/// surface `b` (any mesh with a bijective sphere map, e.g. a chain member's surface and its
/// registered sphere points) modulo reparametrization: `min_{O, γ} ‖q_A − O q(B ∘ γ)‖` over
/// flip-free warps γ of the sphere, coarse to fine (see the module documentation). With γ the
/// identity, B ∘ γ is B's remesh over K.
pub fn srnf_reparametrize_surface(
    a: &[V3],
    b: &ParametrizedSurface,
    opts: &ReparamOptions,
) -> Result<Reparametrization, ElasticError> {
    let t0 = std::time::Instant::now();
    opts.check()?;
    let (level, k) = k_of(a.len())?;
    super::check_shape(a, k.faces(), 0)?;
    let kp = k.positions();
    // The warp so far at every point of K, and the walks' hints.
    let mut cur: Vec<V3> = kp.to_vec();
    let mut hint: Vec<u32> = vec![u32::MAX; kp.len()];
    let mut steps = Vec::new();
    let mut stats = Vec::new();
    let mut levels: Vec<(u32, Mesh, Vec<V3>)> = Vec::new();
    for spec in &opts.schedule {
        let l = spec.level.min(level);
        if !levels.iter().any(|x| x.0 == l) {
            let kl = icosphere(l).map_err(|_| ElasticError::NotOverK { vertices: a.len() })?;
            let qa = field(&a[..kl.num_vertices()], kl.faces());
            levels.push((l, kl, qa));
        }
        let (_, kl, qa) = levels.iter().find(|x| x.0 == l).expect("pushed above");
        let nl = kl.num_vertices();
        let prob = StepObjective::new(
            b,
            kl.faces(),
            qa,
            &cur[..nl],
            spec.degree,
            opts.lambda,
            opts.group,
            hint[..nl].to_vec(),
        );
        let (mut c, ev, st) = minimize_step(&prob, opts, l, spec.degree);
        let free = prob.free;
        if !ev.value.is_finite() && st.iterations == 0 {
            // The start itself is undefined: a face of B ∘ γ of no area on this level (the
            // smallest one is named).
            let face = kl
                .faces()
                .iter()
                .map(|&f| face_field(&ev.positions, f).1)
                .map(|n| dot(n, n))
                .enumerate()
                .min_by(|x, y| x.1.total_cmp(&y.1))
                .map_or(0, |(i, _)| i);
            return Err(ElasticError::ZeroArea { shape: 1, face });
        }
        let mut st = st;
        hint[..nl].copy_from_slice(&ev.located);
        drop(prob);
        if free {
            // The accepted points are the warp on level l; the finer points follow by the
            // displacement prolongated level by level (each new point the mean of its edge's
            // ends), halved while the finest K flips.
            if !(ev.flips == 0 && ev.value.is_finite()) {
                stats.push(st);
                continue;
            }
            let (moved, halvings) = prolong_free_step(&cur, &ev.points, (l, level), k.faces());
            if let Some(moved) = moved {
                cur = moved;
            }
            st.fine_halvings = halvings;
            stats.push(st);
            continue;
        }
        let (next, halvings) = apply_on_k(&cur, &mut c, spec.degree, k.faces());
        st.fine_halvings = halvings;
        if let Some((moved, step)) = next {
            cur = moved;
            steps.push(step);
        }
        stats.push(st);
    }
    // Final: B at γ(K), the distances before and after on the full level.
    let (resampled, located) = sample(b, &cur, &hint);
    let identity = sample(b, kp, &vec![u32::MAX; kp.len()]).0;
    let d0 = super::srnf_distance(a, &identity, k.faces(), opts.group)?;
    let d1 = super::srnf_distance(a, &resampled, k.faces(), opts.group)?;
    let _ = located;
    let distortion = distortion(kp, &cur, k.faces());
    let (sphere, sphere_flips) = new_sphere_map(b, &k, &cur);
    Ok(Reparametrization {
        distance_before: d0.distance,
        distance: d1.distance,
        rotation: d1.rotation,
        warp: Warp { steps },
        targets: cur,
        resampled,
        sphere,
        sphere_flips,
        distortion,
        steps: stats,
        time_s: t0.elapsed().as_secs_f64(),
    })
}

/// The objective of one warp step and its gradient, for checking against an independent
/// implementation: A's shape `a` on K's `faces` of one level (`#N by 3`), B's parametrized
/// surface `b`, the base points `base` (`#N by 3`, unit: the warp so far at K's points), the
/// step's `degree`, penalty weight `lambda`, `group` and coefficients `c` (2L(L+2)). Returns
/// `(E(c), ∂E/∂c)`; `E = +∞` and an empty gradient when a face of the warped points turns over.
#[allow(clippy::too_many_arguments)]
pub fn srnf_step_objective(
    a: &[V3],
    faces: &[[u32; 3]],
    b: &ParametrizedSurface,
    base: &[V3],
    degree: usize,
    lambda: f64,
    group: Group,
    c: &[f64],
) -> Result<(f64, Vec<f64>), ElasticError> {
    super::check_shape(a, faces, 0)?;
    if base.len() != a.len() {
        return Err(ElasticError::SizeMismatch {
            shape: 1,
            expected: a.len(),
            got: base.len(),
        });
    }
    let nb = if degree == 0 {
        3 * base.len()
    } else {
        field_count(degree)
    };
    crate::options::require(
        c.len() == nb,
        "coefficients",
        c.len(),
        "2L(L+2) numbers for the degree L (3 #N for a free-form step, degree 0)",
    )?;
    let qa = field(a, faces);
    let prob = StepObjective::new(b, faces, &qa, base, degree, lambda, group, Vec::new());
    let ev = prob.eval(c, true);
    Ok((ev.value, ev.grad))
}

#[cfg(test)]
mod tests;
