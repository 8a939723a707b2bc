//! The canonical pose of a surface: where it sits and how it is turned, taken from the surface
//! itself, so that every result computed in that pose is the same, bit for bit, whatever frame
//! its file used.
//!
//! **The rule** ([`canonical_pose`]). From the area-weighted moments of the surface, exact
//! per triangle (`mesh::moments`): the centroid c moves to the origin; the principal axes e₁,
//! e₂, e₃ of the covariance (by decreasing extent) become x, y, z, each of e₁, e₂ signed so that the
//! surface's third moment along it is positive (its fifth when the third is within
//! `SIGN_FLOOR` of 0), and e₃ = e₁ × e₂, so the pose is a proper rotation (a shape is never
//! mirrored). A point x goes to Q (x − c), Q the matrix of rows e₁, e₂, e₃.
//!
//! **Why the positions are rounded.** The same surface turned by R gives moments turned by R in
//! exact arithmetic, but in floating point its posed coordinates differ from the unturned ones
//! in the last bits, and the downstream stages (the decimation's order, the optimizers' line
//! searches) amplify last-bit differences into visibly different maps. So the posed
//! coordinates are rounded to multiples of a power of two q = 2^(⌊log₂ r⌋ − 24), r the surface's
//! RMS distance from its centroid: the resolution of a 32-bit float at the shape's scale
//! (finer than the files most meshes come in), much coarser than the rounding differences
//! (about 1e-15 r, more where two extents are close). Turned copies then pose to the same bits
//! unless a coordinate falls within those differences of a rounding boundary (about 1 in 10⁷
//! coordinates when the extents differ by 10 %).
//!
//! **When the pose is ill-defined**, it is said ([`Pose::notes`]): two extents within
//! `EXTENT_FLOOR` of each other (the axes in their plane are arbitrary, as for a sphere), or an
//! axis along which both odd moments vanish (a mirror-symmetric shape). The pose is then still a
//! valid rigid motion, but a turned copy may pose differently (each result is valid, not the
//! same bits).

use super::moments::{moments, odd_moments, principal_axes, standardized};
use super::Mesh;
use super::MeshError;
use crate::mesh::geometry::{cross, dot, norm};
use serde::{Deserialize, Serialize};

/// The exponent offset of the rounding quantum below the shape's scale: 2⁻²⁴ ≈ 6e-8, a 32-bit
/// float's relative resolution.
const QUANTUM_BITS: i32 = 24;

/// An odd moment smaller than this fraction of its axis's extent cubed (fifth: to the fifth)
/// does not decide a sign: it is within a few orders of magnitude of the rounding error of the
/// moments themselves.
const SIGN_FLOOR: f64 = 1e-9;

/// Two extents closer than this fraction of the larger do not define their axes stably
/// enough for rounding to q (the axes' error is about 1e-16 / gap).
const EXTENT_FLOOR: f64 = 1e-6;

/// The rigid motion that puts a surface in its canonical pose, and the rounding applied after
/// it: posed = round(Q (x − c) / q) q.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Pose {
    /// Q: rows e₁, e₂, e₃, the principal axes in the file's frame (a proper rotation).
    pub rotation: [[f64; 3]; 3],
    /// c: the area-weighted centroid in the file's frame.
    pub centroid: [f64; 3],
    /// q: the rounding quantum of the posed coordinates (a power of two).
    pub quantum: f64,
    /// Standard deviations of the surface along e₁, e₂, e₃ (input units).
    pub extents: [f64; 3],
    /// Why a turned copy might pose differently (empty when the pose is well defined).
    pub notes: Vec<String>,
}

impl Pose {
    /// A direction of the file's frame in the posed frame: Q v (no shift, no rounding).
    pub(crate) fn rotate(&self, v: [f64; 3]) -> [f64; 3] {
        [0, 1, 2].map(|i| dot(self.rotation[i], v))
    }

    /// The posed, rounded point of a file point `x`: Q (x − c), rounded to multiples of q.
    pub(crate) fn apply(&self, x: [f64; 3]) -> [f64; 3] {
        let q = self.quantum;
        self.rotate([0, 1, 2].map(|k| x[k] - self.centroid[k]))
            .map(|y| (y / q).round() * q)
    }

    /// The file point of a posed point `y`: c + Qᵀ y (to within the rounding of `Pose::apply`).
    pub fn unapply(&self, y: [f64; 3]) -> [f64; 3] {
        let r = &self.rotation;
        [0, 1, 2].map(|k| self.centroid[k] + r[0][k] * y[0] + r[1][k] * y[1] + r[2][k] * y[2])
    }
}

/// The canonical pose of `mesh` (see the module doc). `None` when no triangle has positive
/// area.
pub fn canonical_pose(mesh: &Mesh) -> Option<Pose> {
    let m = moments(mesh)?;
    let (mut axes, extents) = principal_axes(m.cov);
    let rms = extents.iter().map(|s| s * s).sum::<f64>().sqrt();
    if !(rms > 0.0 && rms.is_finite()) {
        return None;
    }
    let mut notes = Vec::new();
    for (k, name) in [(0usize, "1 and 2"), (1, "2 and 3")] {
        if extents[k] - extents[k + 1] < EXTENT_FLOOR * extents[k] {
            notes.push(format!(
                "principal extents {name} are equal to within {EXTENT_FLOOR:e} ({:.6e} and {:.6e}): their axes are arbitrary in their plane",
                extents[k],
                extents[k + 1]
            ));
        }
    }
    for k in 0..2 {
        let (m3, m5) = odd_moments(mesh, m.centroid, axes[k]);
        let (g3, g5) = standardized(m3, m5, extents[k]);
        let sign = if g3.abs() >= SIGN_FLOOR {
            g3
        } else {
            if g5.abs() < SIGN_FLOOR {
                notes.push(format!(
                    "the surface is symmetric along principal axis {} (third and fifth moments {g3:.1e}, {g5:.1e}): its sign is arbitrary",
                    k + 1
                ));
            }
            g5
        };
        if sign < 0.0 {
            axes[k] = axes[k].map(|x| -x);
        }
    }
    let n = norm(axes[0]) * norm(axes[1]);
    axes[2] = cross(axes[0], axes[1]).map(|x| x / n);
    let quantum = 2f64.powi(rms.log2().floor() as i32 - QUANTUM_BITS);
    Some(Pose {
        rotation: axes,
        centroid: m.centroid,
        quantum,
        extents,
        notes,
    })
}

/// `mesh` moved into its canonical pose ([`canonical_pose`]), and the pose; `None` when no
/// triangle has positive area.
pub(crate) fn in_canonical_pose(mesh: &Mesh) -> Option<Result<(Mesh, Pose), MeshError>> {
    let pose = canonical_pose(mesh)?;
    let posed = mesh.positions().iter().map(|&x| pose.apply(x)).collect();
    Some(mesh.with_positions(posed).map(|m| (m, pose)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sphere::icosphere;

    /// A lopsided ellipsoid (distinct extents and skewed along every axis), turned by `r` and
    /// moved by `t`.
    fn shape(r: [[f64; 3]; 3], t: [f64; 3]) -> Mesh {
        let k = icosphere(4).unwrap();
        let pts = k
            .positions()
            .iter()
            .map(|p| {
                let w = if p[1] > 0.0 { 1.0 + 0.6 * p[1] } else { 1.0 };
                let q = [
                    w * p[0] + 0.1 * p[0] * p[0],
                    3.0 * p[1],
                    0.5 * w * p[2] + 0.2 * p[2] * p[2],
                ];
                [0, 1, 2].map(|i| dot(r[i], q) + t[i])
            })
            .collect();
        k.with_positions(pts).unwrap()
    }

    /// The rotation of angle `a` about the unit axis `u` (Rodrigues).
    fn rotation(u: [f64; 3], a: f64) -> [[f64; 3]; 3] {
        let n = norm(u);
        let u = u.map(|x| x / n);
        let (s, c) = a.sin_cos();
        let mut r = [[0.0; 3]; 3];
        for (i, row) in r.iter_mut().enumerate() {
            for (j, x) in row.iter_mut().enumerate() {
                let cross_ij = match (i, j) {
                    (0, 1) => -u[2],
                    (0, 2) => u[1],
                    (1, 0) => u[2],
                    (1, 2) => -u[0],
                    (2, 0) => -u[1],
                    (2, 1) => u[0],
                    _ => 0.0,
                };
                *x = (if i == j { c } else { 0.0 }) + (1.0 - c) * u[i] * u[j] + s * cross_ij;
            }
        }
        r
    }

    #[test]
    fn turned_and_moved_copies_pose_to_the_same_bits() {
        let id = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        let (a, pa) = in_canonical_pose(&shape(id, [0.0; 3])).unwrap().unwrap();
        assert!(pa.notes.is_empty(), "{:?}", pa.notes);
        for (seed, t) in [(1.0, [3.0, -2.0, 0.5]), (2.0, [-40.0, 7.0, 1e3])] {
            let r = rotation([seed, 0.3, -0.7 * seed], 0.4 + seed);
            let (b, pb) = in_canonical_pose(&shape(r, t)).unwrap().unwrap();
            assert_eq!(a.positions(), b.positions(), "seed {seed}");
            assert_eq!(pa.quantum, pb.quantum);
            // The pose found is the turn: Q_b R = Q_a, to rounding.
            for (i, (qa, qb)) in pa.rotation.iter().zip(&pb.rotation).enumerate() {
                for (j, &want) in qa.iter().enumerate() {
                    let qr: f64 = (0..3).map(|k| qb[k] * r[k][j]).sum();
                    assert!((qr - want).abs() < 1e-12, "{i} {j}: {qr}");
                }
            }
        }
    }

    #[test]
    fn the_pose_is_a_proper_rotation_that_moves_points_by_at_most_half_a_quantum() {
        let r = rotation([0.2, 1.0, 0.4], 2.0);
        let m = shape(r, [1.0, 2.0, 3.0]);
        let (posed, p) = in_canonical_pose(&m).unwrap().unwrap();
        let q = p.rotation;
        let det = dot(q[0], cross(q[1], q[2]));
        assert!((det - 1.0).abs() < 1e-14, "{det}");
        assert_eq!(p.quantum.log2().fract(), 0.0);
        assert!(p.extents[0] > p.extents[1] && p.extents[1] > p.extents[2]);
        // Third moments along the first two posed axes are positive.
        let o = [0.0; 3];
        for k in 0..2 {
            let mut axis = [0.0; 3];
            axis[k] = 1.0;
            assert!(odd_moments(&posed, o, axis).0 > 0.0, "axis {k}");
        }
        // The centroid moved to the origin, to the rounding.
        let c = moments(&posed).unwrap().centroid;
        assert!(norm(c) < p.quantum, "{c:?}");
        // Every point is within half a quantum of the exact motion, and unapply inverts it.
        let mut worst: f64 = 0.0;
        for (&x, &y) in m.positions().iter().zip(posed.positions()) {
            let d = [0, 1, 2].map(|k| x[k] - p.centroid[k]);
            for i in 0..3 {
                worst = worst.max((dot(q[i], d) - y[i]).abs());
            }
            let back = p.unapply(y);
            assert!(norm([0, 1, 2].map(|k| back[k] - x[k])) < p.quantum);
        }
        assert!(
            worst <= 0.5 * p.quantum * (1.0 + 1e-9),
            "{worst} {}",
            p.quantum
        );
        assert!(worst > 0.0);
    }

    #[test]
    fn a_sphere_s_pose_says_its_axes_are_arbitrary() {
        let k = icosphere(3).unwrap();
        let p = canonical_pose(&k).unwrap();
        assert!(
            p.notes.iter().any(|n| n.contains("arbitrary")),
            "{:?}",
            p.notes
        );
    }
}
