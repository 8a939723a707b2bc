//! Geometry of points on the unit sphere: great-circle distances and angles (atan2 forms, which
//! keep full relative accuracy for tiny and near-π values, unlike arccos), exact orientation,
//! signed spherical areas and tangent frames.

use crate::mesh::geometry::{cross, dot, norm, normalize, scale, sub};

/// Great-circle distance `atan2(|a × b|, a · b)` between unit vectors `a` and `b`, in radians.
#[inline]
pub(crate) fn arc(a: [f64; 3], b: [f64; 3]) -> f64 {
    norm(cross(a, b)).atan2(dot(a, b))
}

/// Spherical angle at `a` between the great arcs to `b` and to `c`, in [0, π]:
/// `atan2(|t_b × t_c|, t_b · t_c)` with the tangent vectors `t_x = x − (a · x) a`.
#[cfg(test)]
fn angle_at(a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> f64 {
    let tb = sub(b, scale(a, dot(a, b)));
    let tc = sub(c, scale(a, dot(a, c)));
    norm(cross(tb, tc)).atan2(dot(tb, tc))
}

/// Exact sign of `det[a, b, c]` (Shewchuk's adaptive orient3d against the origin, through the
/// `robust` crate): `1` when a, b, c turn counter-clockwise seen from outside the sphere, `-1`
/// when clockwise, `0` when the three points lie on a great circle (the triangle is degenerate).
#[inline]
pub fn orientation(a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> i8 {
    let p = |v: [f64; 3]| robust::Coord3D {
        x: v[0],
        y: v[1],
        z: v[2],
    };
    let o = robust::Coord3D {
        x: 0.0,
        y: 0.0,
        z: 0.0,
    };
    // orient3d(a, b, c, d) > 0 when d lies below the plane through a, b, c, "below" being the
    // side from which a, b, c appear clockwise; the origin is below an outward CCW triangle.
    let v = robust::orient3d(p(a), p(b), p(c), o);
    if v > 0.0 {
        1
    } else if v < 0.0 {
        -1
    } else {
        0
    }
}

/// Signed area of the spherical triangle (a, b, c) (Van Oosterom & Strackee 1983):
/// `2 atan2(det[a, b, c], 1 + a·b + b·c + c·a)`; positive for counter-clockwise triangles.
/// Summed over a closed triangulation it gives 4π × the degree of the map.
#[inline]
pub fn signed_area(a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> f64 {
    let det = dot(a, cross(b, c));
    2.0 * det.atan2(1.0 + dot(a, b) + dot(b, c) + dot(c, a))
}

/// The check every bijective map passes: the first face of `faces` over the unit vectors `pts`
/// that is not strictly positively oriented (exact predicate) as `Err(face)`, else the cover
/// degree Σ signed areas / 4π (Van Oosterom–Strackee, summed in face order) as `Ok(degree)`.
pub(crate) fn check_cover(pts: &[[f64; 3]], faces: &[[u32; 3]]) -> Result<f64, usize> {
    let mut omega = 0.0;
    for (f, c) in faces.iter().enumerate() {
        let [a, b, d] = c.map(|v| pts[v as usize]);
        if orientation(a, b, d) <= 0 {
            return Err(f);
        }
        omega += signed_area(a, b, d);
    }
    Ok(omega / (4.0 * std::f64::consts::PI))
}

/// An orthonormal basis `(t1, t2)` of the tangent plane at the unit vector `p`, with
/// `t1 × t2 = p` (so counter-clockwise in the (t1, t2) plane is counter-clockwise seen from
/// outside). Deterministic: t1 is built from the coordinate axis least aligned with p.
#[inline]
pub fn tangent_frame(p: [f64; 3]) -> ([f64; 3], [f64; 3]) {
    let ax = if p[0].abs() <= p[1].abs() && p[0].abs() <= p[2].abs() {
        [1.0, 0.0, 0.0]
    } else if p[1].abs() <= p[2].abs() {
        [0.0, 1.0, 0.0]
    } else {
        [0.0, 0.0, 1.0]
    };
    let t1 = normalize(sub(ax, scale(p, dot(ax, p)))).unwrap_or([1.0, 0.0, 0.0]);
    let t2 = cross(p, t1);
    (t1, t2)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn arcs_angles_orientation_and_areas() {
        let (x, y, z) = ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]);
        assert!((arc(x, y) - PI / 2.0).abs() < 1e-15);
        // Tiny arcs keep full relative accuracy.
        let e = 1e-9f64;
        let q = normalize([1.0, e, 0.0]).unwrap();
        assert!((arc(x, q) - e.atan()).abs() < 1e-24);
        assert!((angle_at(x, y, z) - PI / 2.0).abs() < 1e-15);
        assert_eq!(orientation(x, y, z), 1);
        assert_eq!(orientation(x, z, y), -1);
        assert_eq!(orientation(x, y, [-1.0, 0.0, 0.0]), 0);
        // The octant triangle covers 1/8 of the sphere.
        assert!((signed_area(x, y, z) - PI / 2.0).abs() < 1e-15);
        assert!((signed_area(x, z, y) + PI / 2.0).abs() < 1e-15);
        let p = normalize([0.3, -0.4, 0.5]).unwrap();
        let (t1, t2) = tangent_frame(p);
        assert!(dot(t1, p).abs() < 1e-15 && dot(t2, p).abs() < 1e-15 && dot(t1, t2).abs() < 1e-15);
        let c = cross(t1, t2);
        assert!(norm(sub(c, p)) < 1e-15);
    }
}
