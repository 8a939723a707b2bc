//! How a shape is looked at, with or without the `pictures` feature: the view (azimuth,
//! elevation, up) and its camera (`camera`), and the shapes' own upright frame (`upright`:
//! principal axes with signs from the third moments), which the renderer, a study's pictures
//! and its 3D viewer share.

pub(crate) mod camera;
mod panel;
pub(crate) mod upright;

#[cfg_attr(not(feature = "cli"), allow(unused_imports))]
pub(crate) use camera::normalization_in;
pub use camera::{normalization, Camera, Up, View};
pub use panel::PanelStats;
pub use upright::{principal_orientation, Frame, Orientation};
