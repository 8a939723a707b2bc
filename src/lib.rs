//! # sphereshape
//!
//! Shape analysis of closed genus-zero surfaces through their spherical parametrizations:
//! decimate a triangle mesh to a tetrahedron, embed it on the unit sphere with minimal symmetric
//! distortion, remesh every surface over one common icosphere K, align parametrizations by their
//! normal fields, and compare shapes in Kendall's shape space.
//!
//! Stages (one module each; stage boundaries are plain arrays and small serializable structs):
//! - [`mesh`]: the one mesh type, its validating constructor, diagnosis ([`mesh::check`]) and
//!   mutable connectivity with half-edge collapses and vertex splits;
//! - [`io`]: OBJ, PLY, OFF, STL and `.npy` readers and writers (atomic writes);
//! - [`decimate`]: progressive mesh by quadric-ordered half-edge collapses;
//! - [`sphere`]: the icosphere K and geometry on the unit sphere;
//! - [`param`]: bijective spherical parametrization minimizing a distortion energy;
//! - [`kendall`]: Kendall shape space of point clouds in correspondence;
//! - [`texture`]: texture coordinates from sphere points (seams, poles), procedural textures,
//!   textured OBJ + MTL + PNG;
//! - [`render`]: CPU rasterizer of meshes side by side into one RGB image (PNG).

#![deny(missing_docs)]

pub mod decimate;
pub mod io;
pub mod kendall;
pub mod mesh;
pub mod param;
pub mod render;
pub mod sphere;
pub mod texture;
