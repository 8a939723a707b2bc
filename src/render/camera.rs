//! Orthographic camera from azimuth and elevation, and the per-mesh normalization to a panel.

use crate::mesh::geometry::{add, bounding_box, cross, dot, norm, normalize, scale, sub};
use crate::mesh::Mesh;

crate::named_enum! {
    /// Which world axis points up on screen.
    pub enum Up: "up" {
        /// +y up (most OBJ models: bunny, spot, armadillo); azimuth turns about y from +z to +x.
        Y = "y",
        /// +z up (the sphere's pole axis); azimuth turns about z from +x to +y.
        Z = "z",
    }
}

/// Viewing direction: the camera looks at the panel centre from direction
/// `d = (cos e sin a, sin e, cos e cos a)` (up = y) or `(cos e cos a, cos e sin a, sin e)`
/// (up = z), with a = azimuth and e = elevation in degrees (e clamped to [−89.9, 89.9] so that
/// the screen's up direction stays defined). Default 30°, 20°, up = y.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct View {
    /// Azimuth in degrees.
    pub azimuth_deg: f64,
    /// Elevation in degrees above the horizontal plane.
    pub elevation_deg: f64,
    /// World up axis.
    pub up: Up,
}

impl Default for View {
    fn default() -> Self {
        View {
            azimuth_deg: 30.0,
            elevation_deg: 20.0,
            up: Up::Y,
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
    /// The frame of a [`View`].
    pub fn new(view: &View) -> Self {
        let a = view.azimuth_deg.to_radians();
        let e = view.elevation_deg.clamp(-89.9, 89.9).to_radians();
        let (toward, world_up) = match view.up {
            Up::Y => (
                [e.cos() * a.sin(), e.sin(), e.cos() * a.cos()],
                [0.0, 1.0, 0.0],
            ),
            Up::Z => (
                [e.cos() * a.cos(), e.cos() * a.sin(), e.sin()],
                [0.0, 0.0, 1.0],
            ),
        };
        let right = normalize(cross(world_up, toward)).unwrap_or([1.0, 0.0, 0.0]);
        let up = cross(toward, right);
        Camera { right, up, toward }
    }

    /// Camera coordinates `(x right, y up, depth towards the viewer)` of a world point.
    #[inline]
    pub(crate) fn to_camera(self, p: [f64; 3]) -> [f64; 3] {
        [dot(p, self.right), dot(p, self.up), dot(p, self.toward)]
    }
}

/// Where a mesh sits: the centre of its axis-aligned bounding box and the radius of the
/// smallest ball about that centre containing every vertex ("bounding-sphere radius"; not the
/// minimal enclosing ball, but within a factor √3 of it and cheap).
pub fn normalization(mesh: &Mesh) -> ([f64; 3], f64) {
    let (lo, hi) = bounding_box(mesh);
    let c = scale(add(lo, hi), 0.5);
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
        for up in [Up::Y, Up::Z] {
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
    }
}
