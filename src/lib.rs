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
//! - [`io`]: OBJ, PLY, OFF, STL, GIfTI, VTK and VTP meshes with per-vertex values, and `.npy`
//!   readers and writers (atomic writes);
//! - [`decimate`]: progressive mesh by quadric-ordered half-edge collapses;
//! - [`sphere`]: the icosphere K and geometry on the unit sphere;
//! - [`param`]: bijective spherical parametrization minimizing a distortion energy;
//! - [`remesh`]: remeshing over a common icosphere K (point location, interpolation, normal
//!   fields, distances and triangle quality);
//! - [`align`]: rotation of one parametrization onto another by their normal fields (coarse
//!   search + geodesic descent on SO(3));
//! - [`register`]: dense correspondence, a bijective non-rigid warp of one parametrization
//!   onto another (heat kernel signatures, spherical-harmonic vector fields), pairwise and
//!   groupwise;
//! - [`kendall`]: Kendall shape space of point clouds in correspondence;
//! - [`elastic`]: elastic shape metrics on a shared triangulation: square-root normal fields
//!   and the H² metrics, with path energies, geodesics by path straightening and means;
//! - [`stats`]: group statistics on a distance matrix (PERMANOVA, leave-one-out nearest
//!   neighbour, robust outliers), whatever metric the distances come from;
//! - [`texture`]: texture coordinates from sphere points (seams, poles), procedural textures,
//!   textured OBJ + MTL + PNG;
//! - [`volume`]: label maps (NIfTI-1/2, NRRD, MetaImage) to the closed genus-0 surface of a
//!   label in world coordinates (selection, closing, largest component, cavities, marching
//!   tetrahedra, Taubin smoothing, decimation);
//! - [`pipeline`]: the stages chained for many surfaces (the chain param → align → remesh,
//!   shapes in correspondence, the ablation grid, the study of a collection with its cache and
//!   report).
//!
//! Leaf modules shared by several stages:
//! - [`optim`]: shared numerics of the optimizing stages (dual numbers, L-BFGS memory and
//!   line search, small symmetric eigen-solvers, the seeded SplitMix64 generator);
//! - [`procrustes`]: orthogonal Procrustes in O(3) / SO(3) (alignment and Kendall);
//! - [`advice`]: the remedies the library's messages suggest, with the flags they name;
//! - [`options`]: the one error shape of a bad option and the named option values;
//! - [`progress`]: the progress-reporting trait of every long entry point;
//! - [`report`]: the shared parts of every operation's statistics (the files, the peak memory),
//!   which the command line and Python emit alike;
//! - [`shapes`]: built-in generated surfaces (demo, tests, examples);
//! - [`view`]: views and the shapes' own upright frame (principal axes, signs from the third
//!   moments), shared by the pictures and the report's 3D viewer.
//!
//! Pictures (the `pictures` feature, on by default):
//! - [`plot`]: line, scatter, bar charts, histograms and heat maps as PNG;
//! - [`render`]: CPU rasterizer of meshes side by side into one RGB image (PNG).
//!
//! Cargo features: `pictures` (the two modules above, PNG texture images and the reports'
//! pictures: plotters, png, ab_glyph, dejavu) and `cli` (the `sphereshape` binary: clap,
//! indicatif, anyhow), both default. With `default-features = false` the library builds
//! without any of the six.

#![deny(missing_docs)]
#![warn(unreachable_pub)]

pub mod advice;
pub mod options;
pub mod procrustes;
pub mod progress;
pub mod report;

pub mod align;
pub mod decimate;
pub mod elastic;
pub mod io;
pub mod kendall;
pub mod mesh;
pub mod optim;
pub mod param;
pub mod pipeline;
#[cfg(feature = "pictures")]
pub mod plot;
pub mod register;
pub mod remesh;
#[cfg(feature = "pictures")]
pub mod render;
pub mod shapes;
pub mod sphere;
pub mod stats;
pub mod texture;
pub mod view;
pub mod volume;

#[cfg(feature = "cli")]
mod cli;
/// The `sphereshape` command line (the binary's whole code; not a library interface).
#[cfg(feature = "cli")]
#[doc(hidden)]
pub use cli::run as run_cli;
