//! Texture transfer from the unit sphere to a surface: equirectangular UVs of the sphere points
//! of a parametrization, seam and pole handling by vertex splitting, procedural textures, RGB
//! images with PNG I/O, and textured OBJ + MTL + PNG files.
//!
//! A parametrization gives vertex i of a mesh a point s_i on the unit sphere (the output of
//! `sphereshape param`, or the icosphere vertices for a remesh over K). [`seam::textured_mesh`]
//! turns the s_i into per-corner texture coordinates ([`uv::sphere_to_uv`]) such that no
//! triangle wraps around the image; `obj::write_textured` writes the result (with the `pictures`
//! feature).
//!
//! One algorithm per file: `uv` (the equirectangular convention), `seam` (vertex splitting),
//! `procedural` (checkerboard, latitude/longitude grid, octants), `image` (RGB image,
//! bilinear sampling), `png` (its PNG codec, with the `pictures` feature), `obj` (textured OBJ
//! writer, with `pictures`, and reader).

pub(crate) mod image;
pub(crate) mod obj;
#[cfg(feature = "pictures")]
pub(crate) mod png;
pub(crate) mod procedural;
pub(crate) mod seam;
pub(crate) mod uv;

use std::path::PathBuf;

use crate::io::IoError;
use crate::mesh::MeshError;

pub use image::Image;
#[cfg(feature = "pictures")]
pub use obj::write_textured;
pub use obj::{read_textured_obj, TexturedObj};
pub use procedural::{Procedural, Texture, OCTANT_COLORS};
#[cfg_attr(not(feature = "cli"), allow(unused_imports))]
pub(crate) use seam::check_unit;
pub use seam::{
    check_parametrization, face_uvs, textured_mesh, FaceUv, SeamStats, TexturedMesh, POLE_EPS,
};
pub use uv::{sphere_to_uv, uv_to_sphere};

/// Largest accepted deviation | |s| − 1 | of a sphere point from the unit sphere.
pub(crate) const UNIT_TOLERANCE: f64 = 1e-9;

/// Every error of the texture stage; `Display` is one line naming the offending index or path.
#[derive(Debug, thiserror::Error)]
pub enum TextureError {
    /// The sphere mesh does not have one point per surface vertex.
    #[error("sphere has {sphere} vertices but the mesh has {mesh}: it must be the mesh's parametrization (same vertex order)")]
    VertexCountMismatch {
        /// Vertices of the surface mesh.
        mesh: usize,
        /// Vertices of the sphere mesh.
        sphere: usize,
    },
    /// The sphere mesh does not have the surface's faces.
    #[error("sphere has {sphere} faces but the mesh has {mesh}: it must be the mesh's parametrization (same faces)")]
    FaceCountMismatch {
        /// Faces of the surface mesh.
        mesh: usize,
        /// Faces of the sphere mesh.
        sphere: usize,
    },
    /// Face `face` differs between the surface and the sphere mesh.
    #[error(
        "face {face} is {mesh:?} in the mesh but {sphere:?} in the sphere (0-based vertex indices)"
    )]
    FaceMismatch {
        /// 0-based face index.
        face: usize,
        /// The face in the surface mesh.
        mesh: [u32; 3],
        /// The face in the sphere mesh.
        sphere: [u32; 3],
    },
    /// A sphere point is not on the unit sphere within `UNIT_TOLERANCE`.
    #[error("sphere point {vertex} has norm {norm} (not within {UNIT_TOLERANCE:e} of 1)")]
    NotOnSphere {
        /// 0-based index of the first offending vertex.
        vertex: usize,
        /// Its Euclidean norm.
        norm: f64,
    },
    /// Per-corner UV data are inconsistent with the mesh.
    #[error("invalid UV data: {0}")]
    InvalidUv(String),
    /// An image has a zero or oversized dimension, or its pixel buffer has the wrong length.
    #[error("invalid image {width}x{height}: {message}")]
    InvalidImage {
        /// Requested or stored width.
        width: u64,
        /// Requested or stored height.
        height: u64,
        /// What is wrong.
        message: String,
    },
    /// A PNG file cannot be decoded or encoded.
    #[error("{}: PNG: {message}", path.display())]
    Png {
        /// File concerned.
        path: PathBuf,
        /// Decoder or encoder message, one line.
        message: String,
    },
    /// A texture name is neither a procedural texture nor a `.png` path.
    #[error("unknown texture `{0}` (checkerboard, latlong, octants, or a .png file)")]
    UnknownTexture(String),
    /// A file error (open, read, write, parse of an OBJ or MTL).
    #[error(transparent)]
    Io(#[from] IoError),
    /// The positions or faces read do not form a valid mesh.
    #[error(transparent)]
    Mesh(#[from] MeshError),
}
