//! Orthographic camera from azimuth and elevation, and the per-mesh normalization to a panel.

use crate::mesh::geometry::{add, bounding_box, cross, dot, norm, normalize, scale, sub};
use crate::mesh::Mesh;

pub(crate) use super::upright::Frame;

crate::named_enum! {
    /// Which direction points up on screen: the shapes' own upright frame
    /// (`super::upright`, the default) or a world axis.
    pub enum Up: "up", default Auto {
        /// The shapes' principal frame ([`super::upright::principal_orientation`]): up and
        /// front from the shapes, not from their files' axes.
        Auto = "auto",
        /// +x up; azimuth turns about x from +y to +z.
        X = "x",
        /// +y up (most OBJ models: bunny, spot, armadillo); azimuth turns about y from +z to +x.
        Y = "y",
        /// +z up (the sphere's pole axis, the tosca meshes); azimuth turns about z from +x to +y.
        Z = "z",
        /// −x up (front +y).
        NegX = "-x",
        /// −y up (front +z).
        NegY = "-y",
        /// −z up (front +x).
        NegZ = "-z",
    }
}

impl Up {
    /// The world frame of an axis (see [`Frame::axis`]); `None` for [`Up::Auto`].
    pub(crate) fn axis_frame(self) -> Option<Frame> {
        let (axis, neg) = match self {
            Up::Auto => return None,
            Up::X => (0, false),
            Up::Y => (1, false),
            Up::Z => (2, false),
            Up::NegX => (0, true),
            Up::NegY => (1, true),
            Up::NegZ => (2, true),
        };
        Some(Frame::axis(axis, neg))
    }
}

/// Viewing direction in a [`Frame`] (up u, front f, side s = u × f): the camera looks at the
/// panel centre from `d = cos e (cos a f + sin a s) + sin e u`, with a = azimuth and e =
/// elevation in degrees (e clamped to [−89.9, 89.9] so that the screen's up direction stays
/// defined). The frame is the shapes' own ([`Up::Auto`], the default) or a world axis's (y up:
/// f = +z, s = +x, so `d = (cos e sin a, sin e, cos e cos a)`; z up: f = +x, s = +y). Default
/// 30°, 20°, up auto.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct View {
    /// Azimuth in degrees.
    pub azimuth_deg: f64,
    /// Elevation in degrees above the horizontal plane.
    pub elevation_deg: f64,
    /// Up: the shapes' frame or a world axis.
    pub up: Up,
}

impl Default for View {
    fn default() -> Self {
        View {
            azimuth_deg: 30.0,
            elevation_deg: 20.0,
            up: Up::Auto,
        }
    }
}

/// Orthonormal camera frame: screen `right`, screen `up`, and `toward` (unit, from the scene
/// to the viewer; larger `p · toward` is nearer). `right × up = toward`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// Screen x direction in world coordinates.
    pub right: [f64; 3],
    /// Screen y direction (upwards) in world coordinates.
    pub up: [f64; 3],
    /// Direction from the scene towards the viewer.
    pub toward: [f64; 3],
}

impl Camera {
    /// The camera of a [`View`] whose up is a world axis; with [`Up::Auto`] the frame y up
    /// (use `Camera::in_frame` with the shapes' frame instead).
    pub fn new(view: &View) -> Self {
        Camera::in_frame(view, &view.up.axis_frame().unwrap_or(Frame::axis(1, false)))
    }

    /// The camera of a view's azimuth and elevation in `frame` (its up ignored).
    pub(crate) fn in_frame(view: &View, frame: &Frame) -> Self {
        let a = view.azimuth_deg.to_radians();
        let e = view.elevation_deg.clamp(-89.9, 89.9).to_radians();
        let (u, f, s) = (frame.up, frame.front, frame.side());
        let toward =
            [0, 1, 2].map(|i| e.cos() * (a.cos() * f[i] + a.sin() * s[i]) + e.sin() * u[i]);
        let right = normalize(cross(u, toward)).unwrap_or(s);
        let up = cross(toward, right);
        Camera { right, up, toward }
    }

    /// Camera coordinates `(x right, y up, depth towards the viewer)` of a world point.
    #[inline]
    #[cfg_attr(not(feature = "cli"), allow(dead_code))]
    pub(crate) fn to_camera(self, p: [f64; 3]) -> [f64; 3] {
        [dot(p, self.right), dot(p, self.up), dot(p, self.toward)]
    }
}

/// Where a mesh sits: the centre of its axis-aligned bounding box and the radius of the
/// smallest ball about that centre containing every vertex ("bounding-sphere radius"; not the
/// minimal enclosing ball, but within a factor √3 of it and cheap).
pub fn normalization(mesh: &Mesh) -> ([f64; 3], f64) {
    let (lo, hi) = bounding_box(mesh);
    radius_about(mesh, scale(add(lo, hi), 0.5))
}

/// [`normalization`] with the bounding box taken in the camera's axes (right, up, toward)
/// instead of the world's: the centre and radius then turn with the scene, so a picture does
/// not change when the shapes and the camera's frame are turned together.
#[cfg_attr(not(feature = "cli"), allow(dead_code))]
pub(crate) fn normalization_in(mesh: &Mesh, cam: &Camera) -> ([f64; 3], f64) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for &p in mesh.positions() {
        let q = cam.to_camera(p);
        for k in 0..3 {
            lo[k] = lo[k].min(q[k]);
            hi[k] = hi[k].max(q[k]);
        }
    }
    if mesh.positions().is_empty() {
        return ([0.0; 3], 0.0);
    }
    let m = [0, 1, 2].map(|k| 0.5 * (lo[k] + hi[k]));
    let c = [0, 1, 2].map(|i| m[0] * cam.right[i] + m[1] * cam.up[i] + m[2] * cam.toward[i]);
    radius_about(mesh, c)
}

/// `(c, r)`: r the largest distance of a vertex from c.
fn radius_about(mesh: &Mesh, c: [f64; 3]) -> ([f64; 3], f64) {
    let r = mesh
        .positions()
        .iter()
        .map(|&p| norm(sub(p, c)))
        .fold(0.0, f64::max);
    (c, r)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_are_orthonormal_and_right_handed() {
        for up in [Up::Y, Up::Z, Up::X, Up::NegX, Up::NegY, Up::NegZ] {
            for (a, e) in [(0.0, 0.0), (30.0, 20.0), (-120.0, 85.0), (10.0, 90.0)] {
                let c = Camera::new(&View {
                    azimuth_deg: a,
                    elevation_deg: e,
                    up,
                });
                assert!((norm(c.right) - 1.0).abs() < 1e-12 && (norm(c.up) - 1.0).abs() < 1e-12);
                assert!(dot(c.right, c.up).abs() < 1e-12 && dot(c.right, c.toward).abs() < 1e-12);
                assert!(norm(sub(cross(c.right, c.up), c.toward)) < 1e-12);
            }
        }
        // Default view of a y-up model from the front (+z) at a = 0, e = 0: x right, y up.
        let c = Camera::new(&View {
            azimuth_deg: 0.0,
            elevation_deg: 0.0,
            up: Up::Y,
        });
        assert!(
            norm(sub(c.right, [1.0, 0.0, 0.0])) < 1e-15 && norm(sub(c.up, [0.0, 1.0, 0.0])) < 1e-15
        );
        // The axis frames give the formulas of the View doc.
        let (a, e) = (30f64.to_radians(), 20f64.to_radians());
        let v = |up| View {
            azimuth_deg: 30.0,
            elevation_deg: 20.0,
            up,
        };
        let y = Camera::new(&v(Up::Y)).toward;
        let want = [e.cos() * a.sin(), e.sin(), e.cos() * a.cos()];
        assert!(norm(sub(y, want)) < 1e-15);
        let z = Camera::new(&v(Up::Z)).toward;
        let want = [e.cos() * a.cos(), e.cos() * a.sin(), e.sin()];
        assert!(norm(sub(z, want)) < 1e-15);
    }
}
