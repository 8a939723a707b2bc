//! The options of a study ([`StudyOptions`]): K's level, the reference, the groups, the
//! shape-space group, the members processed at once, the per-member stages' options, the
//! permutation tests and what the finish pictures; with their check before any work.

use crate::align::AlignOptions;
use crate::options::{require, OptionError};
use crate::param::ParamOptions;
use crate::procrustes::Group;
use crate::register::group::GroupOptions;
use crate::stats::{PermanovaOptions, QualityOptions, VertexTestOptions};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Options of a study.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StudyOptions {
    /// Level L of the icosphere K the members are remeshed over. Default 5 (10,242 points, where
    /// the alignment was evaluated; Hausdorff 0.06–3.3 % of the diagonal on the shared meshes).
    pub level: u32,
    /// The member every other is aligned to, by name (file stem) or path. Default `None`: the
    /// medoid of a first rigid pass (every member aligned to the first one that parametrizes,
    /// remeshed over K of level `MEDOID_LEVEL`, the member with the least sum of Kendall
    /// distances to the others; ties to the earlier input), so that the reference is a typical
    /// member and never depends on the order of the files.
    pub reference: Option<String>,
    /// The group of every member, by name (file stem): `name → group`. Default `None`: each
    /// folder given as an input is a group (named after the folder), and a file given by itself
    /// belongs to the group of the folder it is in. Names missing from the table are an error;
    /// names of the table that are not inputs are ignored (one table can serve studies of
    /// subsets).
    pub groups: Option<BTreeMap<String, String>>,
    /// The permutation tests of the group difference (PERMANOVA on the distance matrix and each
    /// principal mode's scores): default 9,999 permutations, seed 0.
    pub permanova: PermanovaOptions,
    /// Group quotiented out in shape space (default O(3), as Mio, Bowers et al.).
    pub group: Group,
    /// Members processed at once (each stage's members in parallel); 0 = one per worker thread.
    /// Default 0. Results do not depend on it.
    pub jobs: usize,
    /// Parametrization options (default [`ParamOptions::default`]: the pure log² energy, whose
    /// maps of different poses correspond).
    pub param: ParamOptions,
    /// Alignment options (default [`AlignOptions::default`]); the normal fields are matched on
    /// K of level `min(level, align.level)`.
    pub align: AlignOptions,
    /// Principal modes pictured (default 3).
    pub pca_modes: usize,
    /// Frames of the geodesic between the two farthest members (default 5).
    pub geodesic_frames: usize,
    /// Compute the remesh quality (Hausdorff distance, slivers) of every member (default true:
    /// 0.1–0.3 s per member at level 5).
    pub quality: bool,
    /// Groupwise registration of the aligned members before they are remeshed
    /// ([`crate::register::group`]: every member registered to the family's evolving Karcher
    /// mean over K; its K level is set to `level`). Default `Some(GroupOptions::default())`: a
    /// family in dense correspondence; `None` keeps the rigid alignment only.
    /// The registered maps are cached under the keys of every good member and the options, so
    /// a change of one member registers the family again.
    pub register: Option<GroupOptions>,
    /// The metric of the distance matrix (PERMANOVA, nearest neighbours, outliers, MDS):
    /// `kendall` (default), `srnf` (square-root normal fields over K's faces) or `h2` (the H²
    /// geodesic distance with the default coefficients, one path-straightening solve per pair;
    /// long for many members). The means, PCA modes and geodesic pictures stay Kendall's, and
    /// the report says so. With the members' distances computed elsewhere (the Dask path),
    /// only `kendall`.
    pub metric: crate::elastic::Metric,
    /// How a label-map member (`.nii`, `.nii.gz`, `.nrrd`, `.nhdr`, `.mha`, `.mhd`) becomes its
    /// surface (default [`crate::volume::SurfaceOptions::default`]: every non-zero voxel); mesh
    /// members ignore it.
    pub surface: crate::volume::SurfaceOptions,
    /// The per-vertex tests of every pair of groups (default `Some`: 9,999 permutations, seed
    /// 0, TFCE with `H = 2`, `E = 1`, Procrustes with scale; `crate::stats::vertex`); `None`
    /// skips them. Their permutations also serve the covariate tests.
    pub vertex_tests: Option<VertexTestOptions>,
    /// Covariates of the members (from `--covariates FILE.csv`,
    /// `read_covariates_csv`); default `None`. With them the study fits the linear
    /// model of the tested term per vertex and per mode (the other terms as nuisance,
    /// Freedman–Lane permutations) and PERMANOVA of every term.
    pub covariates: Option<super::Covariates>,
    /// The term tested with covariates: `group` (default `None` = `group`) or a covariate's
    /// column name.
    pub test: Option<String>,
    /// The model's compactness, generalization and specificity (default `Some`: 1,000 samples
    /// per point of the specificity, seed 0); `None` skips them.
    pub model_quality: Option<QualityOptions>,
    /// With `metric` srnf or h2: every pair compared modulo reparametrization (the second
    /// shape's map composed with the flip-free warp minimizing the SRNF distance,
    /// `crate::elastic::reparam`). Default true.
    pub reparametrize: bool,
    /// The view of every picture and of the 3D viewer's first frame (default: azimuth 30°,
    /// elevation 20° in the mean's upright frame, [`crate::view::Up::Auto`]; a world axis as up
    /// overrides the frame, `--up` and `--view` on the command line).
    pub view: crate::view::View,
}

impl Default for StudyOptions {
    fn default() -> Self {
        StudyOptions {
            level: 5,
            reference: None,
            groups: None,
            permanova: PermanovaOptions::default(),
            group: Group::O3,
            jobs: 0,
            param: ParamOptions::default(),
            align: AlignOptions::default(),
            pca_modes: 3,
            geodesic_frames: 5,
            quality: true,
            register: Some(GroupOptions::default()),
            metric: crate::elastic::Metric::Kendall,
            surface: crate::volume::SurfaceOptions::default(),
            vertex_tests: Some(VertexTestOptions::default()),
            covariates: None,
            test: None,
            model_quality: Some(QualityOptions::default()),
            reparametrize: true,
            view: crate::view::View::default(),
        }
    }
}

/// K's level of the first rigid pass that picks the medoid reference (642 points: enough to
/// rank members by their Kendall distances, a few milliseconds per member to remesh).
pub(crate) const MEDOID_LEVEL: u32 = 3;

impl StudyOptions {
    /// Rejects out-of-range options (before any work): `level` above
    /// `MAX_LEVEL`, fewer than 2 geodesic frames, and the
    /// parametrization's and alignment's own checks.
    pub fn validate(&self) -> Result<(), OptionError> {
        crate::sphere::icosphere::require_level("level", self.level)?;
        require(
            self.geodesic_frames >= 2,
            "geodesic_frames",
            self.geodesic_frames,
            "must be at least 2",
        )?;
        self.param.validate()?;
        self.align.validate()?;
        self.surface.validate()?;
        // Every permutation count and seed is valid (0 permutations: no p-value).
        if let Some(r) = &self.register {
            r.validate()?;
        }
        require(
            self.view.azimuth_deg.is_finite() && self.view.elevation_deg.is_finite(),
            "view",
            format!("{},{}", self.view.azimuth_deg, self.view.elevation_deg),
            "azimuth and elevation must be finite",
        )?;
        if let Some(v) = &self.vertex_tests {
            v.validate()?;
        }
        Ok(())
    }
}
