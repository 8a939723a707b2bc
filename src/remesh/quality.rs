//! Triangle quality of a mesh: histogram of the minimum angle of each triangle and the aspect
//! ratio R / (2r) (circumradius over twice the inradius: 1 for an equilateral triangle, growing
//! without bound as the triangle degenerates).

use crate::mesh::geometry::{cross, dot, norm, sub};
use crate::mesh::Mesh;

/// Width of the min-angle histogram bins, in degrees: 12 bins over [0°, 60°] (the minimum angle
/// of a triangle is at most 60°).
pub(crate) const MIN_ANGLE_BIN_DEG: f64 = 5.0;

/// Min-angle threshold of a sliver in [`TriangleQuality::below_5deg_percent`], degrees.
pub(crate) const SLIVER_DEG: f64 = 5.0;

/// Min-angle threshold of [`TriangleQuality::below_10deg_percent`], degrees.
pub(crate) const THIN_DEG: f64 = 10.0;

/// Quality summary of a triangle mesh.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct TriangleQuality {
    /// Number of triangles.
    pub triangles: usize,
    /// Edges of the min-angle histogram bins, degrees (13 values, 0 to 60 by 5).
    pub min_angle_bins_deg: Vec<f64>,
    /// Number of triangles whose smallest angle falls in each bin (12 counts).
    pub min_angle_hist: Vec<usize>,
    /// Mean over triangles of the smallest angle, degrees.
    pub mean_min_angle_deg: f64,
    /// Smallest angle over all triangles, degrees.
    pub worst_min_angle_deg: f64,
    /// Percent of the triangles whose smallest angle is below `SLIVER_DEG` (5°): slivers.
    /// Equals the first histogram bin as a percentage.
    pub below_5deg_percent: f64,
    /// Percent of the triangles whose smallest angle is below `THIN_DEG` (10°). Equals the
    /// first two histogram bins as a percentage.
    pub below_10deg_percent: f64,
    /// Mean aspect ratio R / (2r) over non-degenerate triangles.
    pub mean_aspect_ratio: f64,
    /// Largest aspect ratio over non-degenerate triangles.
    pub worst_aspect_ratio: f64,
    /// Triangles with zero area (no aspect ratio), excluded from the aspect statistics.
    pub degenerate: usize,
}

/// Angles of triangle (a, b, c) at a, b, c, radians, each by atan2(|u × v|, u · v) (accurate for
/// angles near 0 and π, unlike arccos of the normalized dot product).
pub(crate) fn triangle_angles(a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> [f64; 3] {
    let ang = |o: [f64; 3], p: [f64; 3], q: [f64; 3]| {
        let u = sub(p, o);
        let v = sub(q, o);
        norm(cross(u, v)).atan2(dot(u, v))
    };
    [ang(a, b, c), ang(b, c, a), ang(c, a, b)]
}

/// Aspect ratio R / (2r) of a triangle with side lengths from its corners: with s the
/// semi-perimeter and A the area, R = abc / (4A) and r = A / s, so R / (2r) = abc·s / (8A²).
/// `None` for a zero-area triangle.
pub(crate) fn aspect_ratio(a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> Option<f64> {
    let la = norm(sub(b, c));
    let lb = norm(sub(c, a));
    let lc = norm(sub(a, b));
    let area = 0.5 * norm(cross(sub(b, a), sub(c, a)));
    if area <= 0.0 {
        return None;
    }
    let s = 0.5 * (la + lb + lc);
    Some(la * lb * lc * s / (8.0 * area * area))
}

/// Computes the [`TriangleQuality`] of every face of `mesh`.
pub(crate) fn triangle_quality(mesh: &Mesh) -> TriangleQuality {
    let p = mesh.positions();
    let nb = (60.0 / MIN_ANGLE_BIN_DEG).round() as usize;
    let mut hist = vec![0usize; nb];
    let (mut sum_min, mut worst_min) = (0.0, f64::INFINITY);
    let (mut sum_ar, mut worst_ar, mut n_ar, mut degenerate) = (0.0, 0.0f64, 0usize, 0usize);
    let (mut below5, mut below10) = (0usize, 0usize);
    for f in mesh.faces() {
        let (a, b, c) = (p[f[0] as usize], p[f[1] as usize], p[f[2] as usize]);
        let m = triangle_angles(a, b, c)
            .iter()
            .cloned()
            .fold(f64::INFINITY, f64::min)
            .to_degrees();
        sum_min += m;
        worst_min = worst_min.min(m);
        below5 += usize::from(m < SLIVER_DEG);
        below10 += usize::from(m < THIN_DEG);
        hist[((m / MIN_ANGLE_BIN_DEG) as usize).min(nb - 1)] += 1;
        match aspect_ratio(a, b, c) {
            Some(r) if r.is_finite() => {
                sum_ar += r;
                worst_ar = worst_ar.max(r);
                n_ar += 1;
            }
            _ => degenerate += 1,
        }
    }
    let nf = mesh.num_faces().max(1) as f64;
    TriangleQuality {
        triangles: mesh.num_faces(),
        min_angle_bins_deg: (0..=nb).map(|i| i as f64 * MIN_ANGLE_BIN_DEG).collect(),
        min_angle_hist: hist,
        mean_min_angle_deg: sum_min / nf,
        worst_min_angle_deg: worst_min,
        below_5deg_percent: 100.0 * below5 as f64 / nf,
        below_10deg_percent: 100.0 * below10 as f64 / nf,
        mean_aspect_ratio: if n_ar > 0 {
            sum_ar / n_ar as f64
        } else {
            f64::NAN
        },
        worst_aspect_ratio: worst_ar,
        degenerate,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equilateral_and_right_triangles() {
        let s3 = 3f64.sqrt();
        let (a, b, c) = ([0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [1.0, s3, 0.0]);
        assert!((aspect_ratio(a, b, c).unwrap() - 1.0).abs() < 1e-14);
        for t in triangle_angles(a, b, c) {
            assert!((t.to_degrees() - 60.0).abs() < 1e-12);
        }
        // Right isosceles: R = hypotenuse / 2 = √2/2, r = (2 − √2)/2 → R/(2r) = (1+√2)/2.
        let r = aspect_ratio([0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]).unwrap();
        assert!((r - (1.0 + 2f64.sqrt()) / 2.0).abs() < 1e-14);
        assert!(aspect_ratio([0.0; 3], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]).is_none());
    }

    #[test]
    fn sliver_shares_count_min_angles_below_5_and_10_degrees() {
        // Four triangles with min angles ≈ 2°, 7°, 30°, 60° (apex angle θ of an isosceles
        // triangle with unit legs is its smallest angle for θ < 60°).
        let apex = |deg: f64, base: usize| {
            let t = deg.to_radians();
            let o = base as f64 * 10.0;
            vec![
                [o, 0.0, 0.0],
                [o + 1.0, 0.0, 0.0],
                [o + t.cos(), t.sin(), 0.0],
            ]
        };
        let mut pos = Vec::new();
        let mut faces = Vec::new();
        for (i, deg) in [2.0, 7.0, 30.0, 60.0].into_iter().enumerate() {
            pos.extend(apex(deg, i));
            let b = 3 * i as u32;
            faces.push([b, b + 1, b + 2]);
        }
        let m = Mesh::new(pos, faces).unwrap();
        let q = triangle_quality(&m);
        assert_eq!(q.below_5deg_percent, 25.0);
        assert_eq!(q.below_10deg_percent, 50.0);
        let nf = q.triangles as f64;
        assert_eq!(
            q.below_5deg_percent,
            100.0 * q.min_angle_hist[0] as f64 / nf
        );
        assert_eq!(
            q.below_10deg_percent,
            100.0 * (q.min_angle_hist[0] + q.min_angle_hist[1]) as f64 / nf
        );
    }

    #[test]
    fn histogram_counts_every_triangle() {
        let m = crate::sphere::icosphere::icosphere(3).unwrap();
        let q = triangle_quality(&m);
        assert_eq!(q.min_angle_hist.iter().sum::<usize>(), m.num_faces());
        assert_eq!(q.min_angle_bins_deg.len(), q.min_angle_hist.len() + 1);
        // Icosphere triangles are close to equilateral.
        assert!(q.worst_min_angle_deg > 45.0, "{}", q.worst_min_angle_deg);
        assert_eq!((q.below_5deg_percent, q.below_10deg_percent), (0.0, 0.0));
        assert!(q.mean_aspect_ratio < 1.1);
    }
}
