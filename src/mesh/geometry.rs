//! Small f64 vector helpers and whole-mesh measures (area, enclosed volume, bounding box).
//!
//! Points are plain `[f64; 3]` so that stage boundaries stay plain data; the helpers are
//! `#[inline]` and allocation-free because the decimation and parametrization hot loops call them.

use super::Mesh;

/// `a - b`.
#[inline]
pub fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// `a + b`.
#[inline]
pub fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// `s * a`.
#[inline]
pub(crate) fn scale(a: [f64; 3], s: f64) -> [f64; 3] {
    [a[0] * s, a[1] * s, a[2] * s]
}

/// Dot product `a · b`.
#[inline]
pub fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Cross product `a × b`.
#[inline]
pub fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Euclidean norm `|a|`.
#[inline]
pub fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

/// `a / |a|`, or `None` for the zero vector.
#[inline]
pub fn normalize(a: [f64; 3]) -> Option<[f64; 3]> {
    let n = norm(a);
    if n > 0.0 && n.is_finite() {
        Some(scale(a, 1.0 / n))
    } else {
        None
    }
}

/// Twice the area vector of triangle (a, b, c): `(b - a) × (c - a)`, pointing to the side from
/// which a, b, c turn counter-clockwise.
#[inline]
pub fn triangle_cross(a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> [f64; 3] {
    cross(sub(b, a), sub(c, a))
}

/// Area of triangle (a, b, c): `|(b - a) × (c - a)| / 2`.
#[inline]
pub(crate) fn triangle_area(a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> f64 {
    0.5 * norm(triangle_cross(a, b, c))
}

/// Scale-free shape quality `4√3 A / (ℓ0² + ℓ1² + ℓ2²)` of triangle (a, b, c): 1 for an
/// equilateral triangle, 0 for a degenerate one (collinear or repeated points).
#[inline]
pub(crate) fn triangle_quality(a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> f64 {
    let l2 = dot(sub(b, a), sub(b, a)) + dot(sub(c, b), sub(c, b)) + dot(sub(a, c), sub(a, c));
    if l2 > 0.0 {
        4.0 * 3f64.sqrt() * triangle_area(a, b, c) / l2
    } else {
        0.0
    }
}

/// The three corner positions of face `f`.
#[inline]
pub(crate) fn face_points(mesh: &Mesh, f: usize) -> [[f64; 3]; 3] {
    let p = mesh.positions();
    let [a, b, c] = mesh.faces()[f];
    [p[a as usize], p[b as usize], p[c as usize]]
}

/// Total surface area Σ_f A_f.
pub(crate) fn surface_area(mesh: &Mesh) -> f64 {
    (0..mesh.num_faces())
        .map(|f| {
            let [a, b, c] = face_points(mesh, f);
            triangle_area(a, b, c)
        })
        .sum()
}

/// Signed enclosed volume by the divergence theorem, Σ_f a · (b × c) / 6; positive for a closed
/// outward-oriented surface. Points are taken relative to the bounding-box centre so that a mesh far
/// from the origin does not lose digits to cancellation.
pub(crate) fn signed_volume(mesh: &Mesh) -> f64 {
    let (lo, hi) = bounding_box(mesh);
    let c = scale(add(lo, hi), 0.5);
    (0..mesh.num_faces())
        .map(|f| {
            let [a, b, cc] = face_points(mesh, f);
            dot(sub(a, c), cross(sub(b, c), sub(cc, c))) / 6.0
        })
        .sum()
}

/// Axis-aligned bounding box `(min, max)` of all vertices (unreferenced ones included).
pub(crate) fn bounding_box(mesh: &Mesh) -> ([f64; 3], [f64; 3]) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in mesh.positions() {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    (lo, hi)
}

/// Length of the bounding-box diagonal, the length scale used for relative tolerances.
pub fn bbox_diagonal(mesh: &Mesh) -> f64 {
    let (lo, hi) = bounding_box(mesh);
    norm(sub(hi, lo))
}

/// Area-weighted unit vertex normals (#V by 3): Σ over incident faces of the face's cross product
/// (twice its area times its unit normal), normalized. A vertex with no incident face, or whose
/// contributions cancel, gets `[0, 0, 0]`.
pub fn vertex_normals(mesh: &Mesh) -> Vec<[f64; 3]> {
    let p = mesh.positions();
    let mut n = vec![[0.0; 3]; mesh.num_vertices()];
    for f in mesh.faces() {
        let c = triangle_cross(p[f[0] as usize], p[f[1] as usize], p[f[2] as usize]);
        for &v in f {
            n[v as usize] = add(n[v as usize], c);
        }
    }
    n.into_iter()
        .map(|v| normalize(v).unwrap_or([0.0; 3]))
        .collect()
}
