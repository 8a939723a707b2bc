//! The equirectangular convention between unit-sphere points and texture coordinates.
//!
//! With longitude λ = atan2(y, x) ∈ [−π, π] and latitude φ = atan2(z, √(x² + y²)) ∈ [−π/2, π/2]
//! (atan2 for both, so that points near the poles keep full accuracy, unlike asin(z)):
//!
//! u = (λ + π) / 2π,  v = (φ + π/2) / π.
//!
//! So u = 0 and u = 1 are the antimeridian (−x direction, the seam), u = 1/2 the prime
//! meridian (+x), v = 0 the south pole (−z), v = 1 the north pole (+z). As in OBJ `vt`, v grows
//! upwards in the image: texel row 0 (top of a PNG) is the north pole.

use std::f64::consts::{FRAC_PI_2, PI};

/// Texture coordinates `[u, v]` ∈ [0, 1]² of a point on the unit sphere (see the module doc).
///
/// The point need not be exactly unit: only its direction matters. At a pole (x = y = 0) u is
/// atan2(0, 0)-based, i.e. 1/2; callers that care (seam splitting) treat poles themselves.
#[inline]
pub fn sphere_to_uv(p: [f64; 3]) -> [f64; 2] {
    let [x, y, z] = p;
    let lon = y.atan2(x);
    let lat = z.atan2(x.hypot(y));
    [(lon + PI) / (2.0 * PI), (lat + FRAC_PI_2) / PI]
}

/// The unit-sphere point of texture coordinates `[u, v]`, the inverse of [`sphere_to_uv`]:
/// λ = 2πu − π, φ = πv − π/2, p = (cos φ cos λ, cos φ sin λ, sin φ).
///
/// Any u is accepted (period 1, so u ± 1 gives the same point); v is clamped to [0, 1].
#[inline]
pub fn uv_to_sphere(uv: [f64; 2]) -> [f64; 3] {
    let lon = 2.0 * PI * uv[0] - PI;
    let lat = PI * uv[1].clamp(0.0, 1.0) - FRAC_PI_2;
    let (sl, cl) = lon.sin_cos();
    let (sp, cp) = lat.sin_cos();
    [cp * cl, cp * sl, sp]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::geometry::{norm, sub};

    #[test]
    fn known_points() {
        let close =
            |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).abs() < 1e-15 && (a[1] - b[1]).abs() < 1e-15;
        assert!(close(sphere_to_uv([1.0, 0.0, 0.0]), [0.5, 0.5]));
        assert!(close(sphere_to_uv([0.0, 1.0, 0.0]), [0.75, 0.5]));
        assert!(close(sphere_to_uv([0.0, -1.0, 0.0]), [0.25, 0.5]));
        assert!(close(sphere_to_uv([-1.0, 0.0, 0.0]), [1.0, 0.5]));
        assert!(close(sphere_to_uv([-1.0, -0.0, 0.0]), [0.0, 0.5]));
        assert!((sphere_to_uv([0.0, 0.0, 1.0])[1] - 1.0).abs() < 1e-15);
        assert!(sphere_to_uv([0.0, 0.0, -1.0])[1].abs() < 1e-15);
        assert!(norm(sub(uv_to_sphere([0.5, 0.5]), [1.0, 0.0, 0.0])) < 1e-15);
        // u is periodic.
        assert!(norm(sub(uv_to_sphere([1.3, 0.2]), uv_to_sphere([0.3, 0.2]))) < 1e-14);
    }

    #[test]
    fn round_trip_keeps_accuracy_near_the_pole() {
        // 1e-10 rad from the north pole z = cos(1e-10) rounds to 1, so asin(z) would put the point
        // on the pole (error 1e-10); atan2 keeps the offset to rounding level.
        let e = 1e-10f64;
        let p = [e.sin(), 0.0, e.cos()];
        let q = uv_to_sphere(sphere_to_uv(p));
        assert!(norm(sub(p, q)) < 1e-15, "{q:?}");
    }
}
