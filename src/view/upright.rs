//! The upright view of a family of shapes, from the shapes themselves (not from their files'
//! frame): the principal axes of the surface's area distribution, with signs from its third
//! moments, so that a picture is the same when every input is turned by one rotation.
//!
//! **The rule** ([`principal_orientation`]). Over the surface S (every triangle, area-weighted,
//! moments integrated exactly over each triangle), with centroid c, the covariance
//! Σ = ∫ (x − c)(x − c)ᵀ dA / A has eigenvectors e₁, e₂, e₃ with standard deviations
//! σ₁ ≥ σ₂ ≥ σ₃, and along each axis the skewness γᵢ = ∫ ((x − c)·eᵢ)³ dA / (A σᵢ³).
//! - The viewer looks along ±e₃, the axis of least extent: the picture shows the plane of the
//!   two largest extents (a person from the front, a horse from the side).
//! - Up is the one of e₁, e₂ with the larger |γ| (the more lopsided: a body over thin legs),
//!   signed so that γ < 0 along up (the long thin tail, the legs, points down, the bulk is
//!   up): on people the height, on quadrupeds the second axis (the skewness per shape is in
//!   docs/results.md).
//! - The front is the sign of e₃ with γ₃ ≤ 0 (the bulk towards the viewer, the longer tail
//!   away: heels and buttocks stick out behind a person, who is then seen from the front); the
//!   side axis is up × front.
//!
//! **Ambiguous cases are said, never hidden** ([`Orientation::notes`]): when |γ₁| and |γ₂|
//! differ by less than `SKEW_MARGIN`, up falls back to e₁ (the longest axis); when an axis's
//! |γ| is below `SKEW_MARGIN` its sign is taken from the sign of its fifth moment, and said;
//! when two standard deviations are within `EXTENT_MARGIN` of each other the two axes are
//! ill-defined (any rotation in their plane fits almost as well) and a small change of the
//! shapes may turn the view: said. Only the unambiguous cases are invariant under rotation
//! beyond rounding.

use crate::mesh::geometry::{cross, dot, normalize};
use crate::mesh::moments::{moments, odd_moments, principal_axes, standardized, Moments};
use crate::mesh::Mesh;
use nalgebra::Matrix3;
use serde::{Deserialize, Serialize};

/// Two skewnesses closer than this (absolute) do not decide which axis is up, and a skewness
/// smaller than this does not decide a sign. 0.1 is a small fraction of the skewness along a
/// body's height and several times that of a mirror-symmetric axis (docs/results.md): a
/// margin larger than the noise between poses.
pub(crate) const SKEW_MARGIN: f64 = 0.1;

/// Two standard deviations within this fraction of the larger one are called equal (their
/// axes ill-defined). 5 %: a 1–5 % margin is exactly where a view may flip between similar
/// shapes, so it is reported.
pub(crate) const EXTENT_MARGIN: f64 = 0.05;

/// The world frame a view's azimuth and elevation are measured in: `up` (screen up at
/// elevation 0) and `front` (the viewing direction, from the scene towards the viewer, at
/// azimuth 0 and elevation 0), unit and orthogonal. The side axis is `up × front`; the viewer
/// sits at `cos e (cos a front + sin a side) + sin e up`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Frame {
    /// Up, unit.
    pub up: [f64; 3],
    /// Front (towards the viewer at azimuth 0, elevation 0), unit, orthogonal to `up`.
    pub front: [f64; 3],
}

impl Frame {
    /// The side axis `up × front` (screen right at azimuth 0, elevation 0).
    pub(crate) fn side(&self) -> [f64; 3] {
        cross(self.up, self.front)
    }

    /// The frame of world axis `axis` (0 x, 1 y, 2 z) up, negated when `negative`, with the
    /// cyclic convention y up: front z (side x); z up: front x (side y); x up: front y (side z).
    /// A negative up keeps the front and turns the side.
    pub(crate) fn axis(axis: usize, negative: bool) -> Frame {
        let mut up = [0.0; 3];
        up[axis % 3] = if negative { -1.0 } else { 1.0 };
        let mut front = [0.0; 3];
        front[(axis + 1) % 3] = 1.0;
        Frame { up, front }
    }
}

/// What [`principal_orientation`] found: the frame, and the figures that decided it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Orientation {
    /// The frame: up and front.
    pub frame: Frame,
    /// The principal axes e₁, e₂, e₃ (by decreasing extent), each signed as the rule used it
    /// (up's axis along up, e₃ along the front).
    pub axes: [[f64; 3]; 3],
    /// Standard deviations σ₁ ≥ σ₂ ≥ σ₃ of the surface along the axes (input units).
    pub extents: [f64; 3],
    /// Skewness γᵢ along each signed axis.
    pub skewness: [f64; 3],
    /// Which principal axis is up: 1 or 2.
    pub up_axis: usize,
    /// Whether some choice fell within a margin (the notes say which).
    pub ambiguous: bool,
    /// The ambiguities, in words.
    pub notes: Vec<String>,
}

/// The upright frame of a family of meshes (see the module doc): the moments of all of them
/// pooled, each mesh about its own centroid and weighted by 1 (so that a family of frames
/// along a path, or members of different sizes, count alike). `None` when no mesh has a
/// triangle of positive area.
pub fn principal_orientation(meshes: &[&Mesh]) -> Option<Orientation> {
    let ms: Vec<(&Mesh, Moments)> = meshes
        .iter()
        .filter_map(|m| moments(m).map(|mm| (*m, mm)))
        .collect();
    if ms.is_empty() {
        return None;
    }
    let n = ms.len() as f64;
    let cov = ms
        .iter()
        .fold(Matrix3::zeros(), |acc, (_, m)| acc + m.cov / n);
    let (mut axes, extents) = principal_axes(cov);
    let mut notes = Vec::new();
    // Pooled odd moments along each axis, normalized into skewness; the fifth decides a sign
    // the third leaves open.
    let odd = |axis: [f64; 3]| -> (f64, f64) {
        let (a, b) = ms.iter().fold((0.0, 0.0), |acc, (mesh, m)| {
            let (m3, m5) = odd_moments(mesh, m.centroid, axis);
            (acc.0 + m3 / n, acc.1 + m5 / n)
        });
        (a, b)
    };
    let mut skew = [0.0; 3];
    let mut fifth = [0.0; 3];
    for k in 0..3 {
        let (m3, m5) = odd(axes[k]);
        (skew[k], fifth[k]) = standardized(m3, m5, extents[k]);
    }
    for (k, name) in [(0usize, "1 and 2"), (1, "2 and 3")] {
        if extents[k] > 0.0 && extents[k] - extents[k + 1] < EXTENT_MARGIN * extents[k] {
            notes.push(format!(
                "principal extents {name} within {:.0} % ({:.4} and {:.4}): their axes are ill-defined, a small change of the shapes may turn the view; {}",
                100.0 * EXTENT_MARGIN,
                extents[k],
                extents[k + 1],
                crate::advice::VIEW_AMBIGUOUS.text
            ));
        }
    }
    let up_axis = if (skew[0].abs() - skew[1].abs()).abs() < SKEW_MARGIN {
        notes.push(format!(
            "the skewness along the two longest axes is within {SKEW_MARGIN} (|γ₁| {:.3}, |γ₂| {:.3}): up is the longest axis by default",
            skew[0].abs(),
            skew[1].abs()
        ));
        0
    } else if skew[1].abs() > skew[0].abs() {
        1
    } else {
        0
    };
    // Signs: up and front with γ ≤ 0; the fifth moment where |γ| is within the margin.
    for k in [up_axis, 2] {
        let decided = skew[k].abs() >= SKEW_MARGIN;
        let s = if decided { skew[k] } else { fifth[k] };
        if !decided {
            notes.push(format!(
                "the skewness along axis {} is {:.3}, within {SKEW_MARGIN} of 0: its sign is taken from the fifth moment",
                k + 1,
                skew[k]
            ));
        }
        if s > 0.0 {
            axes[k] = axes[k].map(|x| -x);
            skew[k] = -skew[k];
            fifth[k] = -fifth[k];
        }
    }
    let up = normalize(axes[up_axis])?;
    let front = normalize(axes[2])?;
    // The remaining axis along up × front, so that the three are right-handed as used.
    let other = 1 - up_axis;
    let side = cross(up, front);
    if dot(axes[other], side) < 0.0 {
        axes[other] = axes[other].map(|x| -x);
        skew[other] = -skew[other];
    }
    Some(Orientation {
        frame: Frame { up, front },
        axes,
        extents,
        skewness: skew,
        up_axis: up_axis + 1,
        ambiguous: !notes.is_empty(),
        notes,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::geometry::sub;
    use crate::sphere::icosphere;

    /// An ellipsoid with semi-axes (1, 3, 0.5), wider on its +y half (the bulk up, γ < 0
    /// along +y) and with a longer tail towards +z (γ < 0 along −z, the front), turned by `r`.
    fn shape(r: [[f64; 3]; 3]) -> Mesh {
        let k = icosphere(3).unwrap();
        let pts: Vec<[f64; 3]> = k
            .positions()
            .iter()
            .map(|p| {
                let w = if p[1] > 0.0 { 1.0 + 0.6 * p[1] } else { 1.0 };
                let q = [w * p[0], 3.0 * p[1], 0.5 * w * p[2] + 0.2 * p[2] * p[2]];
                [0, 1, 2].map(|i| r[i][0] * q[0] + r[i][1] * q[1] + r[i][2] * q[2])
            })
            .collect();
        Mesh::new(pts, k.faces().to_vec()).unwrap()
    }

    fn rot(axis: [f64; 3], angle: f64) -> [[f64; 3]; 3] {
        let a = normalize(axis).unwrap();
        let (s, c) = angle.sin_cos();
        let t = 1.0 - c;
        [
            [
                c + a[0] * a[0] * t,
                a[0] * a[1] * t - a[2] * s,
                a[0] * a[2] * t + a[1] * s,
            ],
            [
                a[1] * a[0] * t + a[2] * s,
                c + a[1] * a[1] * t,
                a[1] * a[2] * t - a[0] * s,
            ],
            [
                a[2] * a[0] * t - a[1] * s,
                a[2] * a[1] * t + a[0] * s,
                c + a[2] * a[2] * t,
            ],
        ]
    }

    fn apply(r: [[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
        [0, 1, 2].map(|i| dot(r[i], v))
    }

    #[test]
    fn the_frame_turns_with_the_shape() {
        let o = principal_orientation(&[&shape(rot([1.0, 0.0, 0.0], 0.0))]).unwrap();
        // Up along the long axis y, the bulk (the wide half) up; the thin axis z is the front,
        // the bulk towards the viewer.
        assert!(o.frame.up[1] > 0.999, "{o:?}");
        assert!(o.frame.front[2] < -0.999, "{o:?}");
        assert!(o.skewness[0] < 0.0 && o.skewness[2] < 0.0, "{o:?}");
        for (axis, angle) in [([1.0, 2.0, 3.0], 1.1), ([-0.3, 0.2, 1.0], 2.9)] {
            let r = rot(axis, angle);
            let t = principal_orientation(&[&shape(r)]).unwrap();
            for (a, b) in [(t.frame.up, o.frame.up), (t.frame.front, o.frame.front)] {
                let want = apply(r, b);
                assert!(
                    crate::mesh::geometry::norm(sub(a, want)) < 1e-9,
                    "{a:?} {want:?}"
                );
            }
            assert_eq!(t.ambiguous, o.ambiguous);
        }
    }

    #[test]
    fn an_exact_third_moment() {
        // One right triangle (0,0,0), (1,0,0), (0,1,0): ∫ x³ dA = 1/20, area 1/2 → 1/10.
        let m = Mesh::new(
            vec![[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
            vec![[0, 1, 2]],
        )
        .unwrap();
        let (m3, m5) = odd_moments(&m, [0.0; 3], [1.0, 0.0, 0.0]);
        assert!((m3 - 0.1).abs() < 1e-15, "{m3}");
        // ∫ x⁵ dA = 2 · 5! / 7! = 1/21 (over the unit right triangle), area 1/2 → 2/42.
        assert!((m5 - 1.0 / 21.0).abs() < 1e-15, "{m5}");
    }

    #[test]
    fn a_sphere_is_reported_ambiguous() {
        let k = icosphere(3).unwrap();
        let o = principal_orientation(&[&k]).unwrap();
        assert!(o.ambiguous && o.notes.len() >= 2, "{o:?}");
    }

    #[test]
    fn axis_frames_are_right_handed_and_keep_the_old_views() {
        let y = Frame::axis(1, false);
        assert_eq!((y.front, y.side()), ([0.0, 0.0, 1.0], [1.0, 0.0, 0.0]));
        let z = Frame::axis(2, false);
        assert_eq!((z.front, z.side()), ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0]));
        let nx = Frame::axis(0, true);
        assert_eq!((nx.up, nx.front), ([-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]));
    }
}
