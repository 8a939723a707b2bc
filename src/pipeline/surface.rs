//! One surface remeshed over the icosphere K through a map made for remeshing: the
//! parametrization with the remesh-aware terms ([`ParamOptions::for_remeshing`]), then the remesh
//! over K of that map.
//!
//! Why a map of its own: where K's uniformly spread points land on the surface depends on the
//! map, and the pure symmetric log² energy (`param`'s default) does not weigh it, so its remeshes
//! have more slivers and a larger Hausdorff distance than the Praun–Hoppe map's. The remesh-aware
//! terms ([`crate::param::RemeshTerms`]: a curvature-weighted stretch and a price on the predicted
//! share of slivers) fix that, but their curvature weights change with the pose, so two poses'
//! maps correspond less well than the pure energy's, and registration started from them lands in
//! a wrong basin on some pose pairs (docs/parametrization-quality.md, "Costs downstream"). One map
//! cannot serve both: `param` (and the chain, the study, the alignment and the registration,
//! which put shapes in correspondence) keep the pure energy, and a single surface's remesh makes
//! the remesh-aware map itself. A map that must be used as it is (a registered one) is remeshed
//! with [`crate::remesh::remesh`].

use super::PipelineError;
use crate::mesh::Mesh;
use crate::options::OptionError;
use crate::param::{parametrize, ParamOptions, Parametrization};
use crate::progress::{Progress, Silent};
use crate::remesh::{remesh, NormalSource, ParametrizedSurface, Remesh, RemeshReport};
use crate::sphere::icosphere::{icosphere, require_level};
use serde::{Deserialize, Serialize};

/// Options of [`remesh_surface`].
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SurfaceRemeshOptions {
    /// Level L of the icosphere K (10·4^L + 2 points, at most
    /// `MAX_LEVEL`). Default 6 (40,962 points), the level
    /// of the remesh comparison with the Praun–Hoppe map.
    pub level: u32,
    /// The parametrization. Default [`ParamOptions::for_remeshing`]: `param`'s defaults with the
    /// remesh-aware terms at their defaults; a partial object is read over those (so
    /// `{"param": {"seed": 1}}` keeps the remesh-aware terms; `"remesh": null` drops them).
    #[serde(deserialize_with = "param_over_remeshing_defaults")]
    pub param: ParamOptions,
    /// Normals carried to K. Default interpolated vertex normals.
    pub normals: NormalSource,
    /// Whether to compute the quality report (distances to the input and triangle quality;
    /// seconds on 100k triangles). Default true.
    pub quality: bool,
}

/// Reads [`SurfaceRemeshOptions::param`]: the fields given, over [`ParamOptions::for_remeshing`]
/// (not over [`ParamOptions::default`], which a nested object would otherwise start from), with
/// [`ParamOptions`]' own checks of names and types.
fn param_over_remeshing_defaults<'de, D: serde::Deserializer<'de>>(
    d: D,
) -> Result<ParamOptions, D::Error> {
    crate::options::over_base(d, ParamOptions::for_remeshing(), "the remeshing defaults")
}

impl Default for SurfaceRemeshOptions {
    fn default() -> Self {
        SurfaceRemeshOptions {
            level: 6,
            param: ParamOptions::for_remeshing(),
            normals: NormalSource::Vertex,
            quality: true,
        }
    }
}

impl SurfaceRemeshOptions {
    /// Rejects a K level above the maximum and out-of-range parametrization options.
    pub fn validate(&self) -> Result<(), OptionError> {
        require_level("level", self.level)?;
        self.param.validate()
    }
}

/// The statistics of [`remesh_surface`]: the remesh's keys ([`RemeshReport`], the same as those
/// of a remesh through a given map) and the parametrization's report under `parametrization`.
#[derive(Debug, Clone, Serialize)]
pub struct SurfaceRemeshReport {
    /// The remesh over K.
    #[serde(flatten)]
    pub remesh: RemeshReport,
    /// The map made for it.
    pub parametrization: crate::param::ParamReport,
}

/// A surface remeshed over K through the map made for it.
#[derive(Debug, Clone)]
pub struct SurfaceRemesh {
    /// The map made for the remesh (#V by 3 unit points, bijective, with its statistics).
    pub parametrization: Parametrization,
    /// The remesh: φ(v) for every vertex v of K (#K by 3) with K's faces, and normals.
    pub remesh: Remesh,
    /// Its statistics.
    pub report: SurfaceRemeshReport,
}

/// Remeshes a closed genus-0 surface (#V by 3 positions, #F by 3 faces) over the icosphere K of
/// `opts.level` through a map made for remeshing (see the module docs): the parametrization of
/// [`crate::param::parametrize`] with `opts.param`, then [`crate::remesh::remesh`] of it.
pub fn remesh_surface(
    mesh: &Mesh,
    opts: &SurfaceRemeshOptions,
) -> Result<SurfaceRemesh, PipelineError> {
    remesh_surface_with_progress(mesh, opts, &Silent)
}

/// [`remesh_surface`] reporting the parametrization's phases to `progress`.
pub(crate) fn remesh_surface_with_progress(
    mesh: &Mesh,
    opts: &SurfaceRemeshOptions,
    progress: &dyn Progress,
) -> Result<SurfaceRemesh, PipelineError> {
    opts.validate()?;
    let k = icosphere(opts.level)?;
    let p = parametrize(mesh, &opts.param, progress)?;
    let surface = ParametrizedSurface::from_parametrization(mesh.clone(), &p)?;
    let r = remesh(&surface, &k, opts.normals)?;
    let report = SurfaceRemeshReport {
        remesh: r.report(mesh, opts.level, opts.normals, opts.quality),
        parametrization: p.report(mesh.num_faces(), &opts.param),
    };
    Ok(SurfaceRemesh {
        parametrization: p,
        remesh: r,
        report,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_partial_param_object_keeps_the_remesh_aware_terms() {
        let o: SurfaceRemeshOptions = serde_json::from_str(r#"{"param": {"seed": 1}}"#).unwrap();
        assert_eq!(o.param.seed, 1);
        assert_eq!(o.param.remesh, ParamOptions::for_remeshing().remesh);
        assert!(o.param.remesh.is_some());
        let o: SurfaceRemeshOptions =
            serde_json::from_str(r#"{"param": {"remesh": null}}"#).unwrap();
        assert_eq!(o.param.remesh, None);
        let o: SurfaceRemeshOptions =
            serde_json::from_str(r#"{"param": {"remesh": {"sliver_weight": 0.6}}}"#).unwrap();
        let t = o.param.remesh.unwrap();
        assert_eq!(t.sliver_weight, 0.6);
        assert_eq!(
            t.feature_weight,
            crate::param::RemeshTerms::default().feature_weight
        );
        let e =
            serde_json::from_str::<SurfaceRemeshOptions>(r#"{"param": {"sed": 1}}"#).unwrap_err();
        assert!(e.to_string().contains("sed"), "{e}");
        assert!(
            serde_json::from_str::<SurfaceRemeshOptions>(r#"{"level": 9}"#)
                .unwrap()
                .validate()
                .is_err()
        );
    }
}
