//! Distortion and bijectivity measures of a spherical map, computed the same way for every
//! energy so that each result can be scored under all of them.

use super::energy::{anisotropy, Energy};
use super::flatten::{invariants, Flatten, SurfaceFrame};
use super::ParamError;
use crate::sphere::spherical::{orientation, signed_area};
use serde::Serialize;
use std::collections::BTreeMap;
use std::f64::consts::PI;

/// Measures of a map (surface scaled to area 4π; means are area-weighted over surface faces).
#[derive(Debug, Clone, Serialize)]
pub struct MapMetrics {
    /// Faces with det[p0, p1, p2] ≤ 0 (exact predicate). Must be 0.
    pub flips: usize,
    /// Σ signed spherical areas / 4π (Van Oosterom–Strackee). Must be 1.
    pub cover_degree: f64,
    /// Every energy evaluated on the map (pure energies, no guard), by name.
    pub energies: BTreeMap<String, f64>,
    /// Praun–Hoppe L2 efficiency `4π / Σ_T A_T (Γ² + γ²)/2`, Γ, γ of the sphere → surface map
    /// (= 2 / stretch energy).
    pub l2_efficiency: f64,
    /// Σ A_T (σ1/σ2 + σ2/σ1)/2 / Σ A_T (1 for a conformal map).
    pub mean_angle_distortion: f64,
    /// Σ A_T |ln(σ1σ2)| / Σ A_T (0 for an area-preserving map).
    pub mean_abs_log_area_ratio: f64,
    /// max_T σ1/σ2 (Γ/γ).
    pub max_anisotropy: f64,
}

/// [`measure`] of the map `sphere` (#V unit points) of `mesh` as the parametrizer measures its
/// own result: the surface scaled to area 4π, exponential-map flattening, stretch6 weight 1/3.
pub(crate) fn measure_map(mesh: &crate::mesh::Mesh, sphere: &[[f64; 3]]) -> MapMetrics {
    let s = (4.0 * PI / crate::mesh::geometry::surface_area(mesh)).sqrt();
    let x = mesh.positions();
    let frames: Vec<SurfaceFrame> = mesh
        .faces()
        .iter()
        .map(|f| SurfaceFrame::new(f.map(|v| x[v as usize].map(|t| t * s))))
        .collect();
    measure(mesh.faces(), &frames, sphere, Flatten::Exp, 1.0 / 3.0)
}

/// Measures the map `sphere` (per vertex) of the faces `faces` with surface frames `frames`
/// (indexed like `faces`), flattened with `flatten`; `w6` is the stretch6 weight.
pub(crate) fn measure(
    faces: &[[u32; 3]],
    frames: &[SurfaceFrame],
    sphere: &[[f64; 3]],
    flatten: Flatten,
    w6: f64,
) -> MapMetrics {
    let mut flips = 0;
    let mut omega = 0.0;
    let mut sums = [0.0; 5];
    let (mut area, mut angle, mut logarea, mut maxan) = (0.0, 0.0, 0.0, 0.0f64);
    for (f, fr) in faces.iter().zip(frames) {
        let p = f.map(|v| sphere[v as usize]);
        if orientation(p[0], p[1], p[2]) <= 0 {
            flips += 1;
        }
        omega += signed_area(p[0], p[1], p[2]);
        let (ff, d): (f64, f64) = invariants(p, fr, flatten);
        let a = fr.area;
        area += a;
        for (k, e) in Energy::ALL.iter().enumerate() {
            sums[k] += a * e.eval(ff, d, w6);
        }
        angle += a * ff / (2.0 * d);
        logarea += a * d.ln().abs();
        maxan = maxan.max(anisotropy(ff, d));
    }
    let energies: BTreeMap<String, f64> = Energy::ALL
        .iter()
        .enumerate()
        .map(|(k, e)| (e.name().to_string(), sums[k] / area))
        .collect();
    let stretch = energies["stretch"];
    MapMetrics {
        flips,
        cover_degree: omega / (4.0 * PI),
        l2_efficiency: 2.0 / stretch,
        energies,
        mean_angle_distortion: angle / area,
        mean_abs_log_area_ratio: logarea / area,
        max_anisotropy: maxan,
    }
}

/// Per-vertex distortion of a spherical map, each #V long: at every vertex, the area-weighted
/// mean over its faces of the face's value (surface scaled to area 4π, exponential-map
/// flattening, as [`MapMetrics`]); σ1 ≥ σ2 are the singular values of the surface → sphere
/// Jacobian of a face.
#[derive(Debug, Clone, Serialize)]
pub struct VertexDistortion {
    /// ln²σ1 + ln²σ2: the symmetric log² energy density (0 for an isometry).
    pub log2_energy: Vec<f64>,
    /// (σ1/σ2 + σ2/σ1)/2 (1 for a conformal map).
    pub angle_distortion: Vec<f64>,
    /// ln(σ1σ2), the log of the face's sphere area over its surface area: > 0 where the map
    /// enlarges, < 0 where it shrinks, 0 for an area-preserving map.
    pub log_area_ratio: Vec<f64>,
}

impl VertexDistortion {
    /// The three maps by name (`log2_energy`, `angle_distortion`, `log_area_ratio`), as the
    /// mesh writers with values take them.
    pub fn by_name(&self) -> BTreeMap<String, Vec<f64>> {
        [
            ("log2_energy", &self.log2_energy),
            ("angle_distortion", &self.angle_distortion),
            ("log_area_ratio", &self.log_area_ratio),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v.clone()))
        .collect()
    }
}

/// The per-vertex distortion ([`VertexDistortion`]) of the map `sphere` (#V by 3, unit points
/// in the vertex order of `mesh`) of `mesh`: where a map stretches, shears or shrinks, to paint
/// on the surface (e.g. `param --values`). Any map may be measured (FreeSurfer's sphere, another
/// tool's); a flipped face counts with its measured values. Errors: a map of the wrong size, or
/// a point off the unit sphere by more than 1e-6.
pub fn vertex_distortion(
    mesh: &crate::mesh::Mesh,
    sphere: &[[f64; 3]],
) -> Result<VertexDistortion, ParamError> {
    let n = mesh.num_vertices();
    if sphere.len() != n {
        return Err(ParamError::MapSize {
            got: sphere.len(),
            expected: n,
        });
    }
    // 1e-6: maps read from float32 files (GIfTI, FreeSurfer's) are unit to about 1e-7.
    let norm = crate::mesh::geometry::norm;
    // `e < 1e-6` is false for NaN, so a NaN point is refused too.
    let on_sphere = |p: &[f64; 3]| (norm(*p) - 1.0).abs() < 1e-6;
    if let Some((v, p)) = sphere.iter().enumerate().find(|(_, p)| !on_sphere(p)) {
        return Err(ParamError::MapNotUnit {
            vertex: v as u32,
            norm: norm(*p),
        });
    }
    let s = (4.0 * PI / crate::mesh::geometry::surface_area(mesh)).sqrt();
    let x = mesh.positions();
    let (mut w, mut sums) = (vec![0.0; n], vec![[0.0; 3]; n]);
    for f in mesh.faces() {
        let fr = SurfaceFrame::new(f.map(|v| x[v as usize].map(|t| t * s)));
        let p = f.map(|v| sphere[v as usize]);
        let (ff, d): (f64, f64) = invariants(p, &fr, Flatten::Exp);
        let values = [Energy::Log2.eval(ff, d, 0.0), ff / (2.0 * d), d.ln()];
        for &v in f {
            w[v as usize] += fr.area;
            for k in 0..3 {
                sums[v as usize][k] += fr.area * values[k];
            }
        }
    }
    let column = |k: usize| -> Vec<f64> { (0..n).map(|v| sums[v][k] / w[v]).collect() };
    Ok(VertexDistortion {
        log2_energy: column(0),
        angle_distortion: column(1),
        log_area_ratio: column(2),
    })
}
