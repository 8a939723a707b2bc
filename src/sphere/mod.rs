//! Geometry on the unit sphere: the common spherical triangulation K (icosphere), points and
//! triangles on the sphere, and the admissible moves of a vertex of a spherical triangulation.

pub(crate) mod cubemap;
pub(crate) mod icosphere;
pub mod rotation;
pub(crate) mod spherical;
pub(crate) mod star;

pub use icosphere::icosphere;
#[cfg_attr(not(feature = "cli"), allow(unused_imports))]
pub(crate) use icosphere::MAX_LEVEL;

pub use spherical::{orientation, signed_area, tangent_frame};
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
