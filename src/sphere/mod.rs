//! Geometry on the unit sphere: the common spherical triangulation K (icosphere), points and
//! triangles on the sphere, and the admissible moves of a vertex of a spherical triangulation.

pub mod cubemap;
pub mod icosphere;
pub mod rotation;
pub mod spherical;
pub mod star;

pub use icosphere::icosphere;

use thiserror::Error;

/// Errors of the sphere-geometry stage.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SphereError {
    /// Icosphere level above the supported maximum.
    #[error("icosphere level {level} is above the maximum {max} (10·4^{max} + 2 vertices)")]
    LevelTooHigh {
        /// Requested level.
        level: u32,
        /// Largest supported level.
        max: u32,
    },
}
