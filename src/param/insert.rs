//! Flip-free insertion of a vertex split on the sphere.
//!
//! The collapse removed `n` into `s`; the split gives back `n` with the 1-ring
//! `s, r, w…, l` (counter-clockwise), and around `s` it lies counter-clockwise after `r` and before
//! `l`. Placing `n` at `normalize(p_s + ε t)`, with `t` the tangent direction bisecting the
//! counter-clockwise sector from the direction of `r` to that of `l` at `p_s`, makes every new
//! triangle a small perturbation of a positively oriented one, so for small enough ε all are
//! positive: ε is halved from a quarter of the shortest arc at `s` until the exact predicate says
//! so. When `s` lies (to rounding) on the great circle of one of its ring edges, the bisector can
//! be on the wrong side of it for every ε; other directions through the sector are then tried.

use super::objective::Objective;
use super::optimize::INSERT_ARC_SLACK;
use super::ParamError;
use crate::mesh::connectivity::Collapse;
use crate::mesh::geometry::{dot, scale, sub};
use crate::sphere::spherical::{arc, tangent_frame};
use crate::sphere::star::star_positive;
use std::f64::consts::TAU;

/// Moves an admissible but shallow position `q` of vertex `v` towards the Chebyshev centre of
/// its kernel: repeatedly step away from the great circle of the ring edge it is closest to
/// (signed distance `q · (a × b)/|a × b|`), keeping only steps that are admissible and increase
/// that smallest distance. An ε-perturbation of the survivor leaves the new vertex a hair from
/// two great circles, and the thin triangles it makes are slow for the optimizer to open;
/// starting from deep inside the kernel avoids that.
fn deepen(obj: &Objective, v: u32, mut q: [f64; 3]) -> [f64; 3] {
    let (conn, sphere) = (obj.conn, obj.sphere);
    let closest = |q: [f64; 3]| -> (f64, [f64; 3]) {
        let mut best = (f64::INFINITY, [0.0; 3]);
        for &f in conn.vertex_faces(v) {
            let c = conn.face(f);
            let k = c.iter().position(|&w| w == v).unwrap_or(0);
            let (a, b) = (
                sphere[c[(k + 1) % 3] as usize],
                sphere[c[(k + 2) % 3] as usize],
            );
            let n = crate::mesh::geometry::cross(a, b);
            let l = norm3(n);
            if l > 0.0 {
                let nn = n.map(|x| x / l);
                let d = dot(q, nn);
                if d < best.0 {
                    best = (d, nn);
                }
            }
        }
        best
    };
    let (mut depth, mut normal) = closest(q);
    let mut step = depth.max(1e-300);
    for _ in 0..40 {
        let t = sub(normal, scale(q, dot(q, normal)));
        let cand0 = [0, 1, 2].map(|i| q[i] + step * t[i]);
        let cand = cand0.map(|x| x / norm3(cand0));
        let (d, nrm) = closest(cand);
        if d > depth
            && star_positive(conn, sphere, v, q, cand, INSERT_ARC_SLACK)
            && obj.vertex::<f64>(v, cand).is_finite()
        {
            q = cand;
            depth = d;
            normal = nrm;
            step *= 2.0;
        } else {
            step *= 0.5;
        }
    }
    q
}

fn norm3(a: [f64; 3]) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

/// Directions tried for the ε-perturbation, as fractions of the survivor's sector from r to l:
/// the bisector, then the odd multiples of 1/32 from the middle outwards, alternating sides (the
/// extremes 1/32 and 31/32 stay strictly inside the sector, where (n, s, r) and (n, l, s) are
/// positive for small ε; 1/32 of a sector is fine enough to hit a half-plane's worth of
/// admissible directions).
const SECTOR_FRACTIONS: [f64; 17] = [
    0.5, 0.46875, 0.53125, 0.40625, 0.59375, 0.34375, 0.65625, 0.28125, 0.71875, 0.21875, 0.78125,
    0.15625, 0.84375, 0.09375, 0.90625, 0.03125, 0.96875,
];

/// Halvings of ε before giving up (2^-60 of the local edge length is far below f64 resolution).
const MAX_HALVINGS: usize = 60;

/// Sphere position for the vertex restored by split `rec` (already applied to `obj.conn`),
/// strictly inside the kernel of its star and with a finite objective: a position so close to
/// `s` that the flattened triangles degenerate in floating point would be positive but
/// unmovable (its energy and derivatives are infinite).
pub(super) fn place_split(obj: &Objective, rec: &Collapse) -> Result<[f64; 3], ParamError> {
    let (conn, sphere) = (obj.conn, obj.sphere);
    let ps = sphere[rec.survivor as usize];
    let (t1, t2) = tangent_frame(ps);
    let dir = |q: [f64; 3]| {
        let t = sub(q, scale(ps, dot(ps, q)));
        dot(t, t2).atan2(dot(t, t1))
    };
    let a_r = dir(sphere[rec.right as usize]);
    let a_l = dir(sphere[rec.left as usize]);
    let sector = (a_l - a_r).rem_euclid(TAU);
    // Tangent direction at angle `frac` of the way through the sector (0.5 = its bisector).
    let direction = |frac: f64| {
        let a = a_r + frac * sector;
        [0, 1, 2].map(|i| a.cos() * t1[i] + a.sin() * t2[i])
    };
    let mut eps = f64::INFINITY;
    for &f in conn.vertex_faces(rec.survivor) {
        for w in conn.face(f) {
            if w != rec.survivor && w != rec.removed {
                eps = eps.min(arc(ps, sphere[w as usize]));
            }
        }
    }
    eps *= 0.25;
    // First candidates: points between s and the centroid of the new vertex's ring, which sit
    // well inside the kernel when the star is roughly convex and avoid the thin triangles an
    // ε-perturbation of s creates; the admissible one of lowest objective wins.
    let mut c = [0.0; 3];
    for &f in conn.vertex_faces(rec.removed) {
        for w in conn.face(f) {
            if w != rec.removed {
                c = [0, 1, 2].map(|i| c[i] + sphere[w as usize][i]);
            }
        }
    }
    let mut best: Option<([f64; 3], f64)> = None;
    for frac in [1.0, 0.5, 0.25, 0.125] {
        let q0 = [0, 1, 2].map(|i| (1.0 - frac) * ps[i] + frac * c[i] / (norm3(c).max(1e-300)));
        let n = norm3(q0);
        if n < 1e-12 {
            continue;
        }
        let q = q0.map(|x| x / n);
        if star_positive(conn, sphere, rec.removed, ps, q, INSERT_ARC_SLACK) {
            let e: f64 = obj.vertex(rec.removed, q);
            if e.is_finite() && best.is_none_or(|(_, b)| e < b) {
                best = Some((q, e));
            }
        }
    }
    if let Some((q, _)) = best {
        return Ok(q);
    }
    // The bisector makes the new triangles (n, s, r) and (n, l, s) as fat as possible, so it is
    // tried first. It fails when s sits (to rounding) on the great circle of one of its own ring
    // edges w–w′: det[s, w, w′] > 0 is then a few ulps, and every direction towards the wrong
    // side of that circle flips (n, w, w′) however small ε is. An energy with no barrier at a
    // spherical degeneracy leaves vertices there (the `chord` flattening: the planar triangle
    // through three points of one great circle is not degenerate, so its energy is finite across
    // a spherical flip and only the exact predicate stops the descent). The triangles (n, w, w′)
    // only constrain the direction to a half-plane, and the sector is the other constraint, so
    // other directions through the sector are tried next, nearest the bisector first.
    for frac in SECTOR_FRACTIONS {
        let t = direction(frac);
        let mut e = eps;
        for _ in 0..MAX_HALVINGS {
            let q0 = [0, 1, 2].map(|i| ps[i] + e * t[i]);
            let n = (q0[0] * q0[0] + q0[1] * q0[1] + q0[2] * q0[2]).sqrt();
            let q = q0.map(|x| x / n);
            // The predicate substitutes q for the removed vertex; its old slot value is never
            // read.
            if star_positive(conn, sphere, rec.removed, ps, q, INSERT_ARC_SLACK)
                && obj.vertex::<f64>(rec.removed, q).is_finite()
            {
                return Ok(deepen(obj, rec.removed, q));
            }
            e *= 0.5;
        }
    }
    Err(ParamError::Insertion {
        vertex: rec.removed,
        survivor: rec.survivor,
    })
}
