//! Flattening a spherical triangle and its surface triangle to the plane, giving the Jacobian
//! invariants `(f, d)` that the energies consume.
//!
//! Both flattenings produce upper-triangular 2×2 edge matrices `[[m00, m01], [0, m11]]` whose
//! columns are the edges from a start vertex k to k+1 and k+2: the sphere side `Md`, the surface
//! side `Ms` (precomputed per face and per start vertex as `Ms⁻¹`, since the surface never
//! changes). `K = Md Ms⁻¹` is then upper triangular too.
//! Lengths and angles cannot see orientation: a flipped sphere triangle flattens to an unflipped
//! planar one. Flips are excluded by the exact orientation test, never by the energy.

use super::Scalar;
use crate::mesh::geometry::{cross as cross64, dot as dot64, norm as norm64, sub as sub64};
use std::ops::{Add, Mul, Sub};

crate::named_enum! {
    /// How a spherical triangle is flattened to measure its distortion.
    pub enum Flatten: "flatten", default Exp {
        /// The exponential map of Mio, Bowers et al. ("Parametrization, alignment and shape of
        /// spherical surfaces", section 2): at the vertex where the two longest geodesic sides
        /// meet (opposite the shortest arc; ties to the lowest index), the planar triangle with
        /// those two arc lengths and the spherical angle between them.
        Exp = "exp",
        /// Praun & Hoppe's: the planar triangle through the three sphere points (start vertex 0).
        Chord = "chord",
    }
}

/// Per-face constants of the surface side: `Ms⁻¹ = [[i00, i01], [0, i11]]` for each start
/// vertex k = 0, 1, 2 (stored as `[i00, i01, i11]`), and the face area (after scaling the
/// surface), so that the energy loop only multiplies.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct SurfaceFrame {
    /// `Ms⁻¹` entries per start vertex.
    pub inv: [[f64; 3]; 3],
    /// Surface area of the face.
    pub area: f64,
}

impl SurfaceFrame {
    /// Frame of the surface triangle (x0, x1, x2), already scaled. A degenerate triangle gets
    /// infinite inverse entries, so its energy is infinite rather than silently zero.
    pub(crate) fn new(x: [[f64; 3]; 3]) -> Self {
        let mut inv = [[0.0; 3]; 3];
        for (k, slot) in inv.iter_mut().enumerate() {
            let (a, b, c) = upper(x[k], x[(k + 1) % 3], x[(k + 2) % 3]);
            // inverse of [[a, b], [0, c]] = [[1/a, −b/(ac)], [0, 1/c]]
            *slot = [1.0 / a, -b / (a * c), 1.0 / c];
        }
        let area = 0.5 * norm64(cross64(sub64(x[1], x[0]), sub64(x[2], x[0])));
        SurfaceFrame { inv, area }
    }
}

/// `[[|e1|, e1·e2/|e1|], [0, |e1×e2|/|e1|]]` for e1 = b − a, e2 = c − a.
fn upper(a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> (f64, f64, f64) {
    let e1 = sub64(b, a);
    let e2 = sub64(c, a);
    let l1 = norm64(e1);
    (l1, dot64(e1, e2) / l1, norm64(cross64(e1, e2)) / l1)
}

#[inline(always)]
fn sub<D: Scalar>(a: [D; 3], b: [D; 3]) -> [D; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
/// `a · b`, for dual numbers against dual numbers (`A = B`) or against constants (`B = f64`).
#[inline(always)]
fn dot<A, B>(a: [A; 3], b: [B; 3]) -> A
where
    A: Copy + Mul<B, Output = A> + Add<Output = A>,
    B: Copy,
{
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
/// `a × b`, with the operand types of [`dot`].
#[inline(always)]
fn cross<A, B>(a: [A; 3], b: [B; 3]) -> [A; 3]
where
    A: Copy + Mul<B, Output = A> + Sub<Output = A>,
    B: Copy,
{
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
#[inline(always)]
fn norm<D: Scalar>(a: [D; 3]) -> D {
    dot(a, a).sqrt()
}
#[inline(always)]
fn scale<D: Scalar>(a: [D; 3], s: D) -> [D; 3] {
    [a[0] * s, a[1] * s, a[2] * s]
}

/// Sphere-side edge matrix `(k, m00, m01, m11)` of the spherical triangle `p` (unit vectors).
#[inline(always)]
pub(crate) fn sphere_edges<D: Scalar>(p: [[D; 3]; 3], flatten: Flatten) -> (usize, D, D, D) {
    match flatten {
        Flatten::Exp => {
            // Arc opposite vertex i: atan2(|a×b|, a·b), accurate for tiny and large arcs.
            #[inline(always)]
            fn arc<D: Scalar>(a: [D; 3], b: [D; 3]) -> D {
                norm(cross(a, b)).atan2(dot(a, b))
            }
            let l = [arc(p[1], p[2]), arc(p[2], p[0]), arc(p[0], p[1])];
            let mut k = 0;
            for i in 1..3 {
                if l[i].re() < l[k].re() {
                    k = i;
                }
            }
            let (k1, k2) = ((k + 1) % 3, (k + 2) % 3);
            // Sides from k: to k1 is opposite k2, to k2 is opposite k1.
            let (l1, l2) = (l[k2], l[k1]);
            let a = p[k];
            let tb = sub(p[k1], scale(a, dot(a, p[k1])));
            let tc = sub(p[k2], scale(a, dot(a, p[k2])));
            let inv = (norm(tb) * norm(tc)).recip();
            let cos = dot(tb, tc) * inv;
            let sin = norm(cross(tb, tc)) * inv;
            (k, l1, l2 * cos, l2 * sin)
        }
        Flatten::Chord => {
            let e1 = sub(p[1], p[0]);
            let e2 = sub(p[2], p[0]);
            let l1 = norm(e1);
            (0, l1, dot(e1, e2) / l1, norm(cross(e1, e2)) / l1)
        }
    }
}

#[inline(always)]
fn arc64(a: [f64; 3], b: [f64; 3]) -> f64 {
    crate::optim::atan::atan2(norm64(cross64(a, b)), dot64(a, b))
}

/// [`sphere_edges`] for a triangle in which only vertex `j` varies: `pv` is its position (a dual
/// number), `p` holds the two fixed vertices as plain `f64` (`p[j]` is ignored). Same formulas,
/// same start vertex, same tie rule; every product of a varying and a fixed quantity is a
/// scalar-by-dual product instead of a dual-by-dual one, and the arc between the fixed vertices is
/// plain `f64`. This is the optimizer's inner loop (several times less arithmetic than promoting the
/// fixed vertices to dual numbers; see the README for the measured speed-up). Only the `exp`
/// flattening is specialized; `chord` promotes.
#[inline(always)]
pub(crate) fn sphere_edges_one<V: Scalar>(
    j: usize,
    pv: [V; 3],
    p: [[f64; 3]; 3],
    flatten: Flatten,
) -> (usize, V, V, V) {
    if flatten == Flatten::Chord {
        let mut q = p.map(|x| x.map(V::cst));
        q[j] = pv;
        return sphere_edges(q, flatten);
    }
    let (j1, j2) = ((j + 1) % 3, (j + 2) % 3);
    // The arc between the fixed vertices does not vary; the two at j do.
    let arc_v = |q: [f64; 3]| norm(cross(pv, q)).atan2(dot(pv, q));
    let mut l = [V::cst(0.0); 3];
    l[j] = V::cst(arc64(p[j1], p[j2]));
    l[j1] = arc_v(p[j2]);
    l[j2] = arc_v(p[j1]);
    let mut k = 0;
    for i in 1..3 {
        if l[i].re() < l[k].re() {
            k = i;
        }
    }
    let (k1, k2) = ((k + 1) % 3, (k + 2) % 3);
    let (l1, l2) = (l[k2], l[k1]);
    // Tangent vectors at the start vertex toward k1 and k2, then cos and sin of their angle.
    let (cos, sin) = if k == j {
        let tangent = |q: [f64; 3]| {
            let s = dot(pv, q);
            [0, 1, 2].map(|i| -(pv[i] * s - q[i]))
        };
        let (tb, tc) = (tangent(p[k1]), tangent(p[k2]));
        let inv = (norm(tb) * norm(tc)).recip();
        (dot(tb, tc) * inv, norm(cross(tb, tc)) * inv)
    } else {
        let a = p[k];
        let fixed = |q: [f64; 3]| sub64(q, crate::mesh::geometry::scale(a, dot64(a, q)));
        // The varying one of the two tangents, pv − a (a·pv), is linear in pv.
        let s = dot(pv, a);
        let tv = [0, 1, 2].map(|i| pv[i] - s * a[i]);
        if j == k1 {
            let tc = fixed(p[k2]);
            let inv = (norm(tv) * norm64(tc)).recip();
            (dot(tv, tc) * inv, norm(cross(tv, tc)) * inv)
        } else {
            let tb = fixed(p[k1]);
            let inv = (norm(tv) * norm64(tb)).recip();
            // cross(tb, tv) = −cross(tv, tb): same norm.
            (dot(tv, tb) * inv, norm(cross(tv, tb)) * inv)
        }
    };
    (k, l1, l2 * cos, l2 * sin)
}

/// [`invariants`] for a triangle in which only vertex `j` varies (see [`sphere_edges_one`]).
#[inline(always)]
pub(crate) fn invariants_one<V: Scalar>(
    j: usize,
    pv: [V; 3],
    p: [[f64; 3]; 3],
    s: &SurfaceFrame,
    flatten: Flatten,
) -> (V, V) {
    let (k, m00, m01, m11) = sphere_edges_one(j, pv, p, flatten);
    let [i00, i01, i11] = s.inv[k];
    let k00 = m00 * i00;
    let k01 = m00 * i01 + m01 * i11;
    let k11 = m11 * i11;
    (k00 * k00 + k01 * k01 + k11 * k11, k00 * k11)
}

/// Jacobian invariants `(f, d) = (‖K‖_F², det K)` of `K = Md Ms⁻¹` for the spherical triangle
/// `p` and the surface frame `s`.
#[inline(always)]
pub(crate) fn invariants<D: Scalar>(p: [[D; 3]; 3], s: &SurfaceFrame, flatten: Flatten) -> (D, D) {
    let (k, m00, m01, m11) = sphere_edges(p, flatten);
    let [i00, i01, i11] = s.inv[k];
    let k00 = m00 * i00;
    let k01 = m00 * i01 + m01 * i11;
    let k11 = m11 * i11;
    (k00 * k00 + k01 * k01 + k11 * k11, k00 * k11)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::geometry::normalize;

    #[test]
    fn isometric_flattenings_give_identity_invariants() {
        // A planar surface triangle equal to the chord triangle: K = I for chord.
        let p = [
            normalize([1.0, 0.1, 0.0]).unwrap(),
            normalize([0.1, 1.0, 0.2]).unwrap(),
            normalize([0.0, 0.2, 1.0]).unwrap(),
        ];
        let s = SurfaceFrame::new(p);
        let (f, d) = invariants(p, &s, Flatten::Chord);
        assert!((f - 2.0).abs() < 1e-12 && (d - 1.0).abs() < 1e-12);
        // Exp flattening of a tiny triangle ≈ chord.
        let q = [
            [1.0, 0.0, 0.0],
            normalize([1.0, 1e-4, 0.0]).unwrap(),
            normalize([1.0, 0.3e-4, 1e-4]).unwrap(),
        ];
        let s = SurfaceFrame::new(q);
        let (f, d) = invariants(q, &s, Flatten::Exp);
        assert!((f - 2.0).abs() < 1e-7 && (d - 1.0).abs() < 1e-7, "{f} {d}");
    }

    #[test]
    fn one_varying_vertex_matches_the_promoted_evaluation() {
        use crate::optim::dual::HyperDual2;
        // Seeded LCG points: small, medium and large triangles, every varying position j.
        let mut state = 0x2545_f491_4f6c_dd1d_u64;
        let mut rnd = || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let mut checked = 0;
        for trial in 0..300 {
            let size = [1e-3, 0.1, 1.0][trial % 3];
            let c = normalize([rnd(), rnd(), rnd()]).unwrap();
            let p: [[f64; 3]; 3] = std::array::from_fn(|_| {
                normalize([
                    c[0] + size * rnd(),
                    c[1] + size * rnd(),
                    c[2] + size * rnd(),
                ])
                .unwrap()
            });
            let x: [[f64; 3]; 3] = std::array::from_fn(|_| [rnd(), rnd(), rnd()]);
            let s = SurfaceFrame::new(x);
            for flatten in [Flatten::Exp, Flatten::Chord] {
                for j in 0..3 {
                    let (t1, t2) = crate::sphere::spherical::tangent_frame(p[j]);
                    let u = HyperDual2::var(0.0, 0);
                    let w = HyperDual2::var(0.0, 1);
                    let inv = (u * u + w * w + 1.0).sqrt().recip();
                    let pv = [0, 1, 2].map(|i| (u * t1[i] + w * t2[i] + p[j][i]) * inv);
                    let mut full = p.map(|q| q.map(HyperDual2::cst));
                    full[j] = pv;
                    let (fa, da) = invariants(full, &s, flatten);
                    let (fb, db) = invariants_one(j, pv, p, &s, flatten);
                    let (f64a, d64a) = invariants(p, &s, flatten);
                    let (f64b, d64b) = invariants_one(j, p[j], p, &s, flatten);
                    let close = |a: f64, b: f64, scale: f64| (a - b).abs() <= 1e-12 * scale;
                    assert!(close(f64a, f64b, f64a.abs()) && close(d64a, d64b, d64a.abs()));
                    for (a, b) in [(fa, fb), (da, db)] {
                        let scale =
                            a.v.abs() + a.g.iter().chain(&a.h).map(|t| t.abs()).fold(0.0, f64::max);
                        assert!(close(a.v, b.v, scale), "{trial} {j} {a:?} {b:?}");
                        for i in 0..2 {
                            assert!(close(a.g[i], b.g[i], scale), "{trial} {j} {a:?} {b:?}");
                        }
                        for i in 0..3 {
                            assert!(close(a.h[i], b.h[i], scale), "{trial} {j} {a:?} {b:?}");
                        }
                    }
                    checked += 1;
                }
            }
        }
        assert_eq!(checked, 1800);
    }
}
