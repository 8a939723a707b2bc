//! What the study records of each member (plain data, serialized into `summary.json` and the
//! cache): its status ([`MemberStatus`]), and the summaries of its parametrization, alignment
//! and remesh.

use crate::sphere::rotation::Mat3;
use serde::{Deserialize, Serialize};

/// Whether a member went through every per-member stage. Serialized as `"ok"` / `"failed"`
/// (the `status` of a member in `summary.json`); compares equal to those strings.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MemberStatus {
    /// Every stage succeeded: the member is in shape space.
    Ok,
    /// A stage failed; [`MemberRecord::error`] says which and why.
    Failed,
}

impl MemberStatus {
    /// `"ok"` or `"failed"`, as in `summary.json`.
    pub fn as_str(&self) -> &'static str {
        match self {
            MemberStatus::Ok => "ok",
            MemberStatus::Failed => "failed",
        }
    }
}

impl std::fmt::Display for MemberStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl PartialEq<str> for MemberStatus {
    fn eq(&self, other: &str) -> bool {
        self.as_str() == other
    }
}

impl PartialEq<&str> for MemberStatus {
    fn eq(&self, other: &&str) -> bool {
        self.as_str() == *other
    }
}

/// The parametrization of a member, as recorded in the summary.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ParamSummary {
    /// Vertices of the mesh.
    pub vertices: usize,
    /// Faces of the mesh.
    pub faces: usize,
    /// The minimized energy of the map.
    pub energy: f64,
    /// Flipped triangles (0).
    pub flips: usize,
    /// Cover degree (1).
    pub cover_degree: f64,
    /// Max Γ/γ of the map.
    pub max_anisotropy: f64,
    /// Seconds of the parametrization when it was computed.
    pub time_s: f64,
    /// Whether it came from the cache.
    pub cached: bool,
}

/// The alignment of a member to the reference, as recorded in the summary.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct AlignSummary {
    /// R̂ (rows): the member's aligned sphere points are R̂ s.
    pub rotation: Mat3,
    /// Angle of R̂, degrees.
    pub rotation_angle_deg: f64,
    /// H(R̂) / #K.
    pub h_per_point: f64,
    /// Whether the choice was ambiguous ([`crate::align::AlignResult::ambiguous`]).
    pub ambiguous: bool,
    /// The warning in words, if ambiguous.
    pub warning: Option<String>,
    /// Seconds of the alignment when it was computed.
    pub time_s: f64,
    /// Whether it came from the cache.
    pub cached: bool,
}

/// The groupwise registration of a member, as recorded in the summary: the quality of its
/// registered map against its aligned one.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RegisterSummary {
    /// Symmetric log² energy of the member's aligned map (exponential-map flattening).
    pub log2_before: f64,
    /// The same of its registered map (the warp's distortion is added to the map's).
    pub log2_after: f64,
    /// Max anisotropy Γ/γ of the registered map.
    pub max_anisotropy_after: f64,
    /// Flipped faces of the registered map (exact test; 0).
    pub flips: usize,
    /// Cover degree of the registered map (1).
    pub cover_degree: f64,
    /// Mean arc between the aligned and the registered sphere points, degrees: how far the
    /// registration moved the member's correspondence.
    pub mean_move_deg: f64,
    /// Confidence of the member's registration to the first member, where its basin was
    /// decided ([`crate::register::group::MemberCheck`]; `None` for the first member, or from a
    /// cache without it).
    #[serde(default)]
    pub confidence: Option<f64>,
    /// Correspondence distortion of that registration (`crate::register::distortion`).
    #[serde(default)]
    pub distortion: Option<f64>,
    /// Its warnings (a doubtful correspondence is named in the report).
    #[serde(default)]
    pub warnings: Vec<String>,
    /// Whether the registered maps came from the cache.
    pub cached: bool,
}

/// The remesh of a member over K, as recorded in the summary.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RemeshSummary {
    /// The remesh's point cloud (`#K by 3` `.npy`), relative to the study folder.
    pub points: String,
    /// Hausdorff distance to the input / bounding-box diagonal (with the quality option).
    pub hausdorff_rel: Option<f64>,
    /// Percent of remesh triangles with a min angle below 5° (with the quality option).
    pub below_5deg_percent: Option<f64>,
    /// Warnings about a poor remesh.
    pub warnings: Vec<String>,
    /// Whether it came from the cache.
    pub cached: bool,
}

/// One input of the study.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct MemberRecord {
    /// Its name (file stem, made unique).
    pub name: String,
    /// Its path as given.
    pub path: String,
    /// Its group ([`crate::pipeline::StudyOptions::groups`]: the input folder's name by
    /// default).
    pub group: String,
    /// `ok` or `failed`.
    pub status: MemberStatus,
    /// The library's message when failed (on one line; commas and all else kept).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// The canonical pose it was moved into before anything was computed
    /// ([`crate::mesh::pose`]): a posed point y is the file's point c + Qᵀ y.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pose: Option<crate::mesh::pose::Pose>,
    /// Its parametrization.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub param: Option<ParamSummary>,
    /// Its alignment (absent for the reference and for failed members).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub align: Option<AlignSummary>,
    /// Its groupwise registration (when the study registers).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub register: Option<RegisterSummary>,
    /// Its remesh.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub remesh: Option<RemeshSummary>,
    /// Seconds spent on this member in this run (0 when everything came from the cache).
    pub time_s: f64,
}

impl MemberRecord {
    /// A member of `group` not yet through any stage: status ok, nothing recorded.
    pub(crate) fn new(name: String, path: String, group: String) -> Self {
        MemberRecord {
            name,
            path,
            group,
            status: MemberStatus::Ok,
            error: None,
            pose: None,
            param: None,
            align: None,
            register: None,
            remesh: None,
            time_s: 0.0,
        }
    }

    /// Marks the member failed with `message` (line breaks collapsed to spaces, so it stays
    /// one line in the report; commas and every other character kept).
    pub(crate) fn fail(&mut self, message: &str) {
        self.status = MemberStatus::Failed;
        self.error = Some(crate::io::one_line(message));
    }

    /// Whether the member is still good.
    pub fn is_ok(&self) -> bool {
        self.status == MemberStatus::Ok
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_status_serializes_as_the_strings_of_the_summary() {
        assert_eq!(serde_json::to_string(&MemberStatus::Ok).unwrap(), "\"ok\"");
        assert_eq!(
            serde_json::to_string(&MemberStatus::Failed).unwrap(),
            "\"failed\""
        );
        let back: MemberStatus = serde_json::from_str("\"failed\"").unwrap();
        assert_eq!(back, MemberStatus::Failed);
        assert!(MemberStatus::Ok == "ok" && MemberStatus::Failed != "ok");
    }

    #[test]
    fn a_failure_keeps_the_commas_and_drops_the_line_breaks() {
        let mut r = MemberRecord::new("cube".into(), "cube.obj".into(), "solids".into());
        assert!(r.is_ok());
        r.fail("open: 2 boundary edges: (1, 9),\n(1, 19)");
        assert_eq!(r.status, MemberStatus::Failed);
        assert_eq!(
            r.error.as_deref(),
            Some("open: 2 boundary edges: (1, 9), (1, 19)")
        );
    }
}
