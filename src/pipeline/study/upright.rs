//! The one view of every picture of a study and of its 3D viewer's first frame: the options'
//! view ([`StudyOptions::view`]); with up `auto` (the default) in the upright frame of the
//! Karcher mean at the mean size over K ([`crate::view::principal_orientation`]). Every
//! member, mode and geodesic frame is pictured aligned onto the mean, so one frame serves them
//! all and they compare side by side; the frame depends on the shapes only, and every member
//! is in its canonical pose ([`crate::mesh::pose`]), so a study of inputs all turned by one
//! rotation draws the same pictures, to the pixel. A world axis (`--up y`) is the reference
//! file's axis, carried into the study's frame by the reference's pose.

use super::finish::Statistics;
use super::members::Members;
use super::options::StudyOptions;
use crate::mesh::Mesh;
use crate::pipeline::PipelineError;
use crate::view::{principal_orientation, Frame, Orientation, View};
use serde::Serialize;

/// The view a study pictured with (`summary.json` `view`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StudyView {
    /// Azimuth, elevation and up as given ([`StudyOptions::view`]).
    pub view: View,
    /// The frame the azimuth and elevation were measured in: the mean's with up `auto`,
    /// else the world axis's.
    pub frame: Frame,
    /// With up `auto`: the rule's figures on the mean (axes, extents, skewness, which axis
    /// is up, ambiguities).
    pub orientation: Option<Orientation>,
}

/// The study's view (see the module doc).
pub(super) fn study_view(
    opts: &StudyOptions,
    members: &Members,
    stats: &Statistics,
) -> Result<StudyView, PipelineError> {
    let view = opts.view;
    if let Some(frame) = view.up.axis_frame() {
        // A world axis is the reference file's: the study works in the reference's canonical
        // pose, whose rotation Q takes the file's axes to the study's.
        let pose = members
            .reference
            .and_then(|r| members.records[r].pose.as_ref());
        let turn = |v: [f64; 3]| pose.map_or(v, |p| p.rotate(v));
        return Ok(StudyView {
            view,
            frame: Frame {
                up: turn(frame.up),
                front: turn(frame.front),
            },
            orientation: None,
        });
    }
    let size = stats.size;
    let mean: Vec<[f64; 3]> = stats
        .mean
        .mean
        .iter()
        .map(|q| q.map(|x| x * size))
        .collect();
    let mesh = Mesh::new(mean, members.k.faces().to_vec())?;
    let orientation = principal_orientation(&[&mesh]);
    Ok(StudyView {
        view,
        frame: orientation
            .as_ref()
            .map_or(Frame::axis(1, false), |o| o.frame),
        orientation,
    })
}
