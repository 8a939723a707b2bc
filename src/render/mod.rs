//! A small CPU renderer: meshes side by side (a strip or a grid of panels) into one RGB
//! [`Image`], for pictures of surfaces, parametrizations, geodesic frames and PCA modes.
//!
//! Each mesh is centred on the centre of its bounding box in the camera's axes (so a picture
//! turns with the scene) and scaled so that its bounding sphere
//! (about that centre) fills [`RenderOptions::fill`] of its panel's smaller side, or with one
//! scale for all panels ([`RenderOptions::same_scale`]). The camera is orthographic, from an
//! azimuth and elevation ([`camera::View`]) in the shapes' own upright frame
//! (`upright`: principal axes with signs from the third moments) or a world axis's. Triangles are rasterized with exact fixed-point
//! edge functions and the top-left rule (`raster`), depth-tested in a z-buffer, shaded with
//! Lambert + ambient from interpolated vertex normals, optionally textured and wireframed, and
//! averaged over s × s samples per pixel (`scene`); panels may carry a label (`label`).

pub(crate) mod label;
pub(crate) mod raster;
pub(crate) mod scene;
use crate::view::{camera, upright};

pub use crate::texture::Image;
pub use camera::{Camera, Up, View};
pub(crate) use scene::MIN_WIRE_EDGE_PX;
pub use scene::{grid_layout, render, Light, Panel, PanelStats, RenderOptions, Rendered};
pub use upright::{principal_orientation, Frame, Orientation};

/// Errors of the renderer.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// Nothing to render.
    #[error("no mesh to render")]
    NoPanels,
    /// An option is out of range (size, supersampling, ...).
    #[error("invalid render option: {0}")]
    InvalidOption(String),
    /// A panel's texture data are inconsistent with its mesh.
    #[error("panel {panel}: {message}")]
    InvalidPanel {
        /// 0-based panel index.
        panel: usize,
        /// What is wrong.
        message: String,
    },
}
