//! Isometric distortion of a correspondence: how far the map from B's surface onto A's surface
//! that a registration defines is from an isometry, the decision between rigid basins.
//!
//! Formula: B's vertex v goes to the point of A whose sphere point is t_v (B's registered sphere
//! point, or a warp's target), located in A's map; each face f of B goes to the chord triangle
//! of its corners' images. With both surfaces scaled to unit area, G_B and G_A the 2 × 2 Gram
//! matrices of the face's edge vectors on B and of their images, the squared singular values of
//! the affine map are the eigenvalues λ₁, λ₂ of G_B⁻¹ G_A, and
//!
//! E_f = ln² σ₁ + ln² σ₂ = ¼ (ln² λ₁ + ln² λ₂),  D = Σ_f a_f min(E_f, E_MAX) / Σ_f a_f,
//!
//! the symmetric log² energy of the parametrizer (Mio, Bowers et al., "Parametrization,
//! alignment and shape of spherical surfaces") applied to the correspondence instead of the
//! sphere map, area-weighted over B (a_f its faces' areas), each face capped at [`E_MAX`] so that
//! a few degenerate image triangles (a warp's targets fold a few dozen of B's triangles before
//! the untangling) cannot outweigh the rest.
//!
//! Why: the signatures the warp matches (heat kernel signatures, the first 100 eigenfunctions)
//! are scalar fields, blind to a twist of a limb about its own axis. A registration in the basin
//! of an intrinsic near-symmetry (a body turned front to back, which puts the left arm on the
//! right arm) must twist every limb by half a turn between its root and its tip to keep the
//! signatures matched, a shear that no isometry has; the true correspondence of two poses is
//! close to an isometry everywhere. Alone it does not decide every pair (a right basin fitted
//! poorly can be more distorted than a wrong one): the registration multiplies it by the final
//! data term (docs/registration.md gives the figures).
//!
//! Cost: one point location per vertex of B in A's map and ~60 flops per face; sums in fixed
//! chunks, so the value does not depend on the thread count.

use crate::mesh::Mesh;
use crate::remesh::locate::SphereLocator;
use rayon::prelude::*;

/// Cap on one face's energy: ln² σ₁ + ln² σ₂ = 25 is a singular value of e^±3.5 (33×), far
/// beyond any isometric pose change (the right basins' faces have a median of 0.07–0.18).
pub(crate) const E_MAX: f64 = 25.0;
/// Faces per chunk of the fixed-order sums.
const CHUNK: usize = 512;

/// The distortion D of the correspondence of `b` onto the surface `a_surface` parametrized by
/// `a_locator` (A's faces and sphere points), B's vertices at the sphere points `images` (#V_B
/// by 3, unit vectors in A's sphere frame). Both surfaces are scaled to unit area first, so D is
/// 0 for an isometry up to scale.
pub(crate) fn correspondence_distortion(
    a_surface: &Mesh,
    a_locator: &SphereLocator,
    b: &Mesh,
    images: &[[f64; 3]],
) -> f64 {
    let xa = a_surface.positions();
    let fa = a_locator.faces();
    let on_a: Vec<[f64; 3]> = images
        .par_iter()
        .map(|&p| {
            let l = a_locator.locate(p);
            let t = fa[l.face as usize];
            let mut q = [0.0; 3];
            for (c, &v) in t.iter().enumerate() {
                for (qd, xd) in q.iter_mut().zip(xa[v as usize]) {
                    *qd += l.bary[c] * xd;
                }
            }
            q
        })
        .collect();
    let xb = b.positions();
    let faces = b.faces();
    let sa = 1.0 / crate::mesh::geometry::surface_area(a_surface).sqrt();
    let sb = 1.0 / crate::mesh::geometry::surface_area(b).sqrt();
    let parts: Vec<(f64, f64)> = faces
        .par_chunks(CHUNK)
        .map(|ch| {
            let (mut num, mut den) = (0.0, 0.0);
            for f in ch {
                let [i, j, k] = f.map(|v| v as usize);
                let gram = |x: &[[f64; 3]], s: f64| {
                    let e1 = sub(x[j], x[i]).map(|t| t * s);
                    let e2 = sub(x[k], x[i]).map(|t| t * s);
                    (dot(e1, e1), dot(e1, e2), cross_norm(e1, e2))
                };
                let (b11, b12, bn) = gram(xb, sb);
                let (a11, a12, an) = gram(&on_a, sa);
                let area = 0.5 * bn;
                if area <= 0.0 {
                    continue;
                }
                // The affine map in the triangles' own orthonormal frames (first axis along
                // the first edge) is upper triangular, J = [[a, b], [0, d]]; its singular
                // values are (q ± p) / 2 with q = |(a + d, b)|, p = |(a − d, b)|, so
                // ln σ₁ + ln σ₂ = ln(a d) (the area ratio) and ln σ₁ − ln σ₂ = 2 atanh(p / q),
                // and ln² σ₁ + ln² σ₂ = ½ ((ln σ₁σ₂)² + (ln σ₁/σ₂)²). Near an isometry p is a
                // difference of near-equal entries, exact to rounding: no square root of a
                // cancelling discriminant, which would leave √ε of distortion on an isometry.
                let e = if an <= 0.0 || a11 <= 0.0 || b11 <= 0.0 {
                    E_MAX
                } else {
                    let (lb, la) = (b11.sqrt(), a11.sqrt());
                    let a = la / lb;
                    let d = (an / la) / (bn / lb);
                    let bb = (a12 / la - la * b12 / b11) * lb / bn;
                    let q = (a + d).hypot(bb);
                    let p = (a - d).hypot(bb);
                    if p >= q {
                        E_MAX
                    } else {
                        let sum = (an / bn).ln();
                        let diff = 2.0 * (p / q).atanh();
                        (0.5 * (sum * sum + diff * diff)).min(E_MAX)
                    }
                };
                num += area * e;
                den += area;
            }
            (num, den)
        })
        .collect();
    let (num, den) = parts
        .iter()
        .fold((0.0, 0.0), |(n, d), &(a, b)| (n + a, d + b));
    if den > 0.0 {
        num / den
    } else {
        E_MAX
    }
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross_norm(a: [f64; 3], b: [f64; 3]) -> f64 {
    let c = [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ];
    dot(c, c).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sphere::icosphere::icosphere;

    fn scaled(m: &Mesh, s: [f64; 3]) -> Mesh {
        m.with_positions(
            m.positions()
                .iter()
                .map(|p| [p[0] * s[0], p[1] * s[1], p[2] * s[2]])
                .collect(),
        )
        .unwrap()
    }

    /// Σ a_f (ln² σ₁ + ln² σ₂) / Σ a_f with σ from an SVD (nalgebra) of the 2 × 2 matrix of the
    /// face's affine map in orthonormal frames of the two triangles: the formula computed
    /// another way.
    fn by_svd(a: &Mesh, b: &Mesh) -> f64 {
        let sa = 1.0 / crate::mesh::geometry::surface_area(a).sqrt();
        let sb = 1.0 / crate::mesh::geometry::surface_area(b).sqrt();
        let frame = |x: &[[f64; 3]], f: [u32; 3], s: f64| {
            let p = f.map(|v| nalgebra::Vector3::from(x[v as usize]) * s);
            let (e1, e2) = (p[1] - p[0], p[2] - p[0]);
            let u = e1.normalize();
            let w = (e2 - u * u.dot(&e2)).normalize();
            (
                nalgebra::Matrix2::new(u.dot(&e1), u.dot(&e2), w.dot(&e1), w.dot(&e2)),
                0.5 * e1.cross(&e2).norm(),
            )
        };
        let (mut num, mut den) = (0.0, 0.0);
        for f in b.faces() {
            let (pb, area) = frame(b.positions(), *f, sb);
            let (pa, _) = frame(a.positions(), *f, sa);
            let sv = (pa * pb.try_inverse().unwrap()).singular_values();
            num += area * (sv[0].ln().powi(2) + sv[1].ln().powi(2));
            den += area;
        }
        num / den
    }

    #[test]
    fn an_isometry_up_to_scale_has_no_distortion_and_a_stretch_matches_the_svd() {
        // A = the unit icosphere (its own map), B = A scaled by 3: D = 0 (unit-area scaling).
        let k = icosphere(3).unwrap();
        let loc = SphereLocator::new(&k).unwrap();
        let b = scaled(&k, [3.0, 3.0, 3.0]);
        let d = correspondence_distortion(&k, &loc, &b, k.positions());
        assert!(d < 1e-20, "{d}");
        // B an ellipsoid: the closed form equals the SVD's value, and a rigid motion of B
        // (a half-turn) changes nothing.
        let b2 = scaled(&k, [2.0, 1.0, 0.6]);
        let d2 = correspondence_distortion(&k, &loc, &b2, k.positions());
        let reference = by_svd(&k, &b2);
        assert!(
            (d2 - reference).abs() < 1e-12 * reference,
            "{d2} {reference}"
        );
        assert!(d2 > 0.05, "{d2}");
        let turned = b2
            .with_positions(
                b2.positions()
                    .iter()
                    .map(|p| [-p[0], -p[1], p[2]])
                    .collect(),
            )
            .unwrap();
        let d3 = correspondence_distortion(&k, &loc, &turned, k.positions());
        assert!((d3 - d2).abs() < 1e-12 * d2, "{d2} {d3}");
    }

    #[test]
    fn the_value_does_not_depend_on_the_thread_count() {
        let k = icosphere(4).unwrap();
        let loc = SphereLocator::new(&k).unwrap();
        let b = scaled(&k, [1.5, 1.0, 0.7]);
        let run = |n| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .unwrap()
                .install(|| correspondence_distortion(&k, &loc, &b, k.positions()))
        };
        assert_eq!(run(1).to_bits(), run(3).to_bits());
    }
}
