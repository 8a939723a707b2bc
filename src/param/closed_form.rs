//! The per-vertex Taylor expansion (value, gradient, Hessian in the tangent coordinates of one
//! vertex) of the `exp`-flattened objective, in closed form: the Newton step's inner loop.
//!
//! **Formula.** The moving vertex is `x(u, w) = normalize(p + u t1 + w t2)` with `(t1, t2)` an
//! orthonormal frame of the unit point p, so at (0, 0): `x_u = t1`, `x_w = t2`, `x_uu = x_ww = −p`,
//! `x_uw = 0`. Every quantity of a face around x that depends on x is then a function of three
//! scalars linear in x, whose second-order jets are exact and cost two dot products each:
//! - `c_q = x·q` for the two fixed corners q: `(p·q, [t1·q, t2·q], [−p·q, 0, −p·q])`;
//! - the triple product `T = x·(P × Q) = det[x, P, Q]`, jet `(T, [t1·n, t2·n], [−T, 0, −T])`,
//!   `n = P × Q`, its value from `x·((P − x) × (Q − x))` (no cancellation for tiny triangles).
//!
//! From them: an arc `θ = atan2(s, c)` with `s = |x × q|` has `θ' = −1/s`, `θ'' = −c/s³` in c;
//! `s = √(1 − c²)` has `s' = −c/s`, `s'' = −1/s³`; the angle A at a corner between the arcs to
//! the two others (spherical law of cosines) has `cos A = (c_opp − c_1 c_2)/(s_1 s_2)` and
//! `sin A = |T|/(s_1 s_2)` (the cosine's numerator is evaluated as the dot product of the two
//! tangent vectors, as the dual-number path does, which keeps full relative accuracy on tiny
//! triangles). The flattened edge matrix `(l1, l2 cos A, l2 sin A)` of
//! [`sphere_edges`](super::flatten::sphere_edges), the invariants `(f, d)` of `K = Md Ms⁻¹` and
//! the energy are then composed as jets ([`HyperDual2`] arithmetic on scalars).
//!
//! **Why.** The dual-number path ([`super::optimize::vertex_taylor_dual`]) carries every
//! intermediate 3-vector of the flattening (cross products, norms, the tangent vectors) as
//! second-order dual numbers; here only about a dozen scalars per face are jets. The two agree
//! to 5.6e-15 of their scale (unit test against the dual path: every energy, with and without
//! the guard and the remesh terms, arcs from about 0.01 to more than 1 rad).
//!
//! **Cost.** Per face: 3 arcs (one inlined [`atan2`] each; the arc between the fixed corners is plain
//! `f64`), 4 cross and about 12 dot products in `f64`, and about 15 jet products or quotients
//! (12 flops each), about half the time of the dual numbers (docs/results.md, "The closed-form
//! step and face terms, an inlined arctangent").

use super::objective::Objective;
use crate::mesh::geometry::{cross, dot, norm, sub};
use crate::optim::atan::atan2;
use crate::optim::dual::{HyperDual, HyperDual2, Scalar};

/// Jet of `x·q` at the origin of the lift of `p` in the frame `(t1, t2)`.
#[inline(always)]
fn lin(p: [f64; 3], t1: [f64; 3], t2: [f64; 3], q: [f64; 3]) -> HyperDual2 {
    let v = dot(p, q);
    HyperDual2 {
        v,
        g: [dot(t1, q), dot(t2, q)],
        h: [-v, 0.0, -v],
    }
}

/// Jet of the arc `atan2(s, c)` between unit vectors with cosine jet `c` and sine value `s`.
#[inline(always)]
fn arc<D: Scalar>(c: D, s: f64) -> D {
    let cv = c.re();
    c.chain(atan2(s, cv), -1.0 / s, -cv / (s * s * s))
}

/// Jet of the sine `√(1 − c²)` with value `s` (computed as `|x × q|`).
#[inline(always)]
fn sine<D: Scalar>(c: D, s: f64) -> D {
    let cv = c.re();
    c.chain(s, -cv / s, -1.0 / (s * s * s))
}

/// `a − b·s` for 3-vectors.
#[inline(always)]
fn minus_scaled(a: [f64; 3], b: [f64; 3], s: f64) -> [f64; 3] {
    [a[0] - b[0] * s, a[1] - b[1] * s, a[2] - b[2] * s]
}

/// The objective of face `f` (corners `c`, the moving vertex at corner `j`, at `x` with frame
/// `(t1, t2)`) as a jet in the moving vertex's tangent coordinates. Same start vertex and tie
/// rule as [`sphere_edges`](super::flatten::sphere_edges).
#[inline(always)]
fn face_jet(
    obj: &Objective,
    f: u32,
    c: [u32; 3],
    j: usize,
    x: [f64; 3],
    (t1, t2): ([f64; 3], [f64; 3]),
) -> HyperDual2 {
    let (j1, j2) = ((j + 1) % 3, (j + 2) % 3);
    let a = obj.sphere[c[j1] as usize];
    let b = obj.sphere[c[j2] as usize];
    let ca = lin(x, t1, t2, a);
    let cb = lin(x, t1, t2, b);
    let sa = norm(cross(x, a));
    let sb = norm(cross(x, b));
    let cab = dot(a, b);
    let n = cross(a, b);
    let sab = norm(n);
    let ab = atan2(sab, cab);
    // Arc x–a is opposite corner j2, arc x–b opposite j1, arc a–b opposite j.
    let th_a = arc(ca, sa);
    let th_b = arc(cb, sb);
    let mut l = [0.0; 3];
    l[j] = ab;
    l[j1] = th_b.v;
    l[j2] = th_a.v;
    let mut k = 0;
    for i in 1..3 {
        if l[i] < l[k] {
            k = i;
        }
    }
    // |det[x, a, b]| and its jet (its gradient from n = a × b).
    let tv = dot(x, cross(sub(a, x), sub(b, x)));
    let sign = if tv < 0.0 { -1.0 } else { 1.0 };
    let t = HyperDual2 {
        v: sign * tv,
        g: [sign * dot(t1, n), sign * dot(t2, n)],
        h: [-sign * tv, 0.0, -sign * tv],
    };
    let (m00, m01, m11) = if k == j {
        // Start at x: sides x–a (l1) and x–b (l2), the angle at x.
        let mut num = ca * cb * -1.0 + cab;
        num.v = dot(minus_scaled(a, x, ca.v), minus_scaled(b, x, cb.v));
        let inv = (sine(ca, sa) * sine(cb, sb)).recip();
        (th_a, th_b * (num * inv), th_b * (t * inv))
    } else if k == j1 {
        // Start at a, toward b then x: sides a–b (l1, fixed) and a–x (l2), the angle at a.
        let mut num = cb - ca * cab;
        num.v = dot(minus_scaled(x, a, ca.v), minus_scaled(b, a, cab));
        let inv = (sine(ca, sa) * sab).recip();
        (HyperDual2::cst(ab), th_a * (num * inv), th_a * (t * inv))
    } else {
        // Start at b, toward x then a: sides b–x (l1) and b–a (l2, fixed), the angle at b.
        let mut num = ca - cb * cab;
        num.v = dot(minus_scaled(x, b, cb.v), minus_scaled(a, b, cab));
        let inv = (sine(cb, sb) * sab).recip();
        (th_b, num * (inv * ab), t * (inv * ab))
    };
    let [i00, i01, i11] = obj.params.frames[f as usize].inv[k];
    let k00 = m00 * i00;
    let k01 = m00 * i01 + m01 * i11;
    let k11 = m11 * i11;
    let ff = k00 * k00 + k01 * k01 + k11 * k11;
    let d = k00 * k11;
    obj.face_from_invariants(f, c, ff, d)
}

/// Value, gradient `[∂u, ∂w]` and Hessian `[∂uu, ∂uw, ∂ww]` of the objective of vertex `v` (the
/// `exp` flattening) with respect to the coordinates (u, w) of `normalize(p + u t1 + w t2)` at
/// (0, 0), `(t1, t2)` the frame given; equal to the dual-number expansion up to rounding.
#[inline(always)]
pub(super) fn vertex_jet(obj: &Objective, v: u32, frame: ([f64; 3], [f64; 3])) -> HyperDual2 {
    let x = obj.sphere[v as usize];
    let mut total = HyperDual2::cst(0.0);
    for &f in obj.conn.vertex_faces(v) {
        let c = obj.conn.face(f);
        total += face_jet(obj, f, c, obj.conn.corner_of(f, v), x, frame);
    }
    total
}

/// The Jacobian invariants `(f, d)` of face `f` as 6-variable jets in the tangent coordinates of its corners
/// (corner k's are variables 2k, 2k + 1 when `frame[k]` is given, constants otherwise), by the
/// same closed form as [`vertex_jet`] with every corner free to move: the pair cosines
/// `c_ij = p_i·p_j` (Hessian `−c_ij` on each moving corner's diagonal, `t_a,i·t_b,j` across)
/// and `T = det[p0, p1, p2]` (Hessian `−T` on the diagonals, the determinant with two corners
/// replaced by tangents across) are exact jets; arcs, sines, angle and invariants compose them.
/// The projected Newton rounds' face terms ([`super::newton`]) compose the objective from them.
#[inline(always)]
pub(crate) fn face_invariants6(
    obj: &Objective,
    f: u32,
    frame: [Option<([f64; 3], [f64; 3])>; 3],
) -> (HyperDual<6>, HyperDual<6>) {
    type J = HyperDual<6>;
    let c = obj.conn.face(f);
    let p = c.map(|w| obj.sphere[w as usize]);
    let tan = |k: usize, a: usize| {
        let (t1, t2) = frame[k].expect("a moving corner");
        if a == 0 {
            t1
        } else {
            t2
        }
    };
    // Cosine jet and sine value of the pair (i, j).
    let pair = |i: usize, j: usize| -> (J, f64) {
        let v = dot(p[i], p[j]);
        let mut out = J::cst(v);
        for (me, other) in [(i, j), (j, i)] {
            if frame[me].is_some() {
                for a in 0..2 {
                    out.g[2 * me + a] = dot(tan(me, a), p[other]);
                    out.h[2 * me + a][2 * me + a] = -v;
                }
            }
        }
        if frame[i].is_some() && frame[j].is_some() {
            for a in 0..2 {
                for b in 0..2 {
                    let x = dot(tan(i, a), tan(j, b));
                    out.h[2 * i + a][2 * j + b] = x;
                    out.h[2 * j + b][2 * i + a] = x;
                }
            }
        }
        (out, norm(cross(p[i], p[j])))
    };
    // Pairs in the order of the arcs opposite corners 0, 1, 2.
    let (c12, s12) = pair(1, 2);
    let (c20, s20) = pair(2, 0);
    let (c01, s01) = pair(0, 1);
    let cs = [(c12, s12), (c20, s20), (c01, s01)];
    let arcs = cs.map(|(cj, s)| arc(cj, s));
    let mut k = 0;
    for i in 1..3 {
        if arcs[i].v < arcs[k].v {
            k = i;
        }
    }
    let (k1, k2) = ((k + 1) % 3, (k + 2) % 3);
    // |det[p0, p1, p2]| as a jet: the value in the cancellation-free form.
    let det = |q: [[f64; 3]; 3]| dot(q[0], cross(q[1], q[2]));
    let tv = dot(p[0], cross(sub(p[1], p[0]), sub(p[2], p[0])));
    let sign = if tv < 0.0 { -1.0 } else { 1.0 };
    let mut t = J::cst(sign * tv);
    for m in 0..3 {
        if frame[m].is_none() {
            continue;
        }
        for a in 0..2 {
            let mut q = p;
            q[m] = tan(m, a);
            t.g[2 * m + a] = sign * det(q);
            t.h[2 * m + a][2 * m + a] = -sign * tv;
            for n in (m + 1)..3 {
                if frame[n].is_none() {
                    continue;
                }
                for b in 0..2 {
                    let mut q2 = q;
                    q2[n] = tan(n, b);
                    let x = sign * det(q2);
                    t.h[2 * m + a][2 * n + b] = x;
                    t.h[2 * n + b][2 * m + a] = x;
                }
            }
        }
    }
    // From the start corner k: sides to k1 (opposite k2) and to k2 (opposite k1), the angle at k
    // between them (its cosine's numerator c_{k1 k2} − c_{k k1} c_{k k2} valued by the tangents).
    let (ck1, sk1) = cs[k2];
    let (ck2, sk2) = cs[k1];
    let (cop, _) = cs[k];
    let mut num = cop - ck1 * ck2;
    num.v = dot(
        minus_scaled(p[k1], p[k], ck1.v),
        minus_scaled(p[k2], p[k], ck2.v),
    );
    let inv = (sine(ck1, sk1) * sine(ck2, sk2)).recip();
    let (m00, l2) = (arcs[k2], arcs[k1]);
    let m01 = l2 * (num * inv);
    let m11 = l2 * (t * inv);
    let [i00, i01, i11] = obj.params.frames[f as usize].inv[k];
    let k00 = m00 * i00;
    let k01 = m00 * i01 + m01 * i11;
    let k11 = m11 * i11;
    let ff = k00 * k00 + k01 * k01 + k11 * k11;
    (ff, k00 * k11)
}
