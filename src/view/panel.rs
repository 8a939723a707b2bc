//! The record of one rendered panel, with or without the `pictures` feature (a geodesic's
//! statistics carry its strip's panels).

use serde::Serialize;

/// Where a panel landed and what it covers.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PanelStats {
    /// Left edge in pixels.
    pub x: u32,
    /// Top edge in pixels.
    pub y: u32,
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Vertices of the mesh.
    pub vertices: usize,
    /// Faces of the mesh.
    pub faces: usize,
    /// Whether a texture was sampled.
    pub textured: bool,
    /// Fraction of the panel's samples covered by the mesh.
    pub covered_fraction: f64,
    /// Centre of the mesh's bounding box in the camera's axes, in world coordinates.
    pub centre: [f64; 3],
    /// Bounding-sphere radius used for the scale (world).
    pub radius: f64,
    /// Output pixels per world unit.
    pub pixels_per_unit: f64,
    /// Median length of the mesh's edges on screen, output pixels.
    pub median_edge_px: f64,
    /// Whether the wireframe was asked for this panel but left out because the edges are
    /// shorter on screen than the renderer's minimum wire edge (`render::MIN_WIRE_EDGE_PX`) (lines would cover the whole surface).
    pub wireframe_omitted: bool,
}
