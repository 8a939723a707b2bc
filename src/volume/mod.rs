//! Label maps to surfaces: a segmentation (NIfTI-1/2, NRRD, MetaImage) to the closed genus-0
//! surface of one label, in world coordinates.
//!
//! [`label_surface`] (or `surface_from_file`) runs, in order:
//! 1. selection: the voxels equal to [`SurfaceOptions::label`] (default: every non-zero
//!    voxel), or at least [`SurfaceOptions::threshold`] (probability maps, templates);
//! 2. optional morphological closing by a (2r+1)³ box ([`SurfaceOptions::closing`] = r voxels,
//!    default 0: off), which closes small tunnels of a nearly spherical label;
//! 3. the largest component and the filling of interior cavities, both under the 14-adjacency
//!    of the extraction's triangulation (`grid.rs`), so that one closed connected surface
//!    follows;
//! 4. marching tetrahedra (`tetra.rs`): a closed, consistently oriented 2-manifold by
//!    construction; its genus is checked, and a label with tunnels is refused with
//!    [`VolumeError::Genus`], which locates each tunnel that a closing of radius ≤ 3 would
//!    close;
//! 5. Taubin λ|μ smoothing (`smooth.rs`, default 20 pairs, λ = 0.5, μ = −0.53);
//! 6. decimation to [`SurfaceOptions::max_vertices`] (default 20,000) by the quadric
//!    collapses of [`crate::decimate`];
//! 7. a uniform scaling about the centroid that gives back the volume of the unsmoothed surface
//!    (what smoothing and decimation shrank), so the enclosed volume is the extraction's.
//!
//! Coordinates are RAS millimetres by default ([`Space::Ras`]; `image` says how each format's
//! geometry is read, consistently with nibabel, pynrrd and SimpleITK), or LPS (x and y negated,
//! ITK's and SimpleITK's world). Faces are oriented outward in either.

mod formats;
pub(crate) mod grid;
pub(crate) mod image;
mod metaimage;
mod nifti;
mod nrrd;
pub(crate) mod smooth;
pub(crate) mod tetra;

use std::path::Path;
use std::time::Instant;

use serde::{Deserialize, Serialize};

pub(crate) use formats::read_label_map;
pub use formats::{is_label_map_path, parse_label_map};
pub use image::LabelMap;

use crate::decimate::{DecimateError, DecimateOptions};
use crate::io::IoError;
use crate::mesh::{Mesh, MeshError};
use crate::options::OptionError;

crate::named_enum! {
    /// World coordinate convention of the surface written.
    pub enum Space: "space", default Ras {
        /// x to the Right, y Anterior, z Superior: NIfTI, nibabel, FreeSurfer, 3D Slicer.
        Ras = "ras",
        /// x to the Left, y Posterior, z Superior: DICOM, ITK, SimpleITK.
        Lps = "lps",
    }
}

/// Options of [`label_surface`]; every field has a default (`#[serde(default)]`).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct SurfaceOptions {
    /// Keep the voxels equal to this label (default: `None`, every non-zero voxel).
    pub label: Option<f64>,
    /// Keep the voxels whose value is at least this, instead of a label (default `None`).
    pub threshold: Option<f64>,
    /// Standard deviation of the Gaussian blur of the selection before the level set, as a
    /// multiple of the largest voxel size (default 1; 0: none, the level set of the voxels
    /// themselves). The blur is what turns the voxel staircase into a smooth surface; the
    /// level set's shrinkage at curvature radius ρ, about σ²/(2ρ), is given back by the final
    /// volume restoration.
    pub blur: f64,
    /// Radius r in voxels of the closing by a (2r+1)³ box before the component selection
    /// (default 0: none).
    pub closing: usize,
    /// Taubin λ|μ pairs (default 20; 0: the raw level set, a voxel staircase).
    pub smoothing_iterations: usize,
    /// Taubin's shrinking weight λ, 0 < λ < 1 (default 0.5).
    pub lambda: f64,
    /// Taubin's inflating weight μ < −λ (default −0.53).
    pub mu: f64,
    /// Decimate to at most this many vertices (default 20,000; 0: keep every vertex).
    pub max_vertices: usize,
    /// Coordinates of the output (default RAS).
    pub space: Space,
}

impl Default for SurfaceOptions {
    fn default() -> Self {
        SurfaceOptions {
            label: None,
            threshold: None,
            blur: 1.0,
            closing: 0,
            smoothing_iterations: 20,
            lambda: 0.5,
            mu: -0.53,
            max_vertices: 20_000,
            space: Space::Ras,
        }
    }
}

impl SurfaceOptions {
    /// Checks the options; the error names the option.
    pub(crate) fn validate(&self) -> Result<(), OptionError> {
        use crate::options::require;
        if let (Some(_), Some(t)) = (self.label, self.threshold) {
            return Err(OptionError::new(
                "threshold",
                t,
                "give a label or a threshold, not both",
            ));
        }
        if let Some(l) = self.label {
            require(l.is_finite(), "label", l, "must be a finite number")?;
        }
        if let Some(t) = self.threshold {
            require(t.is_finite(), "threshold", t, "must be a finite number")?;
        }
        require(
            self.lambda > 0.0 && self.lambda < 1.0,
            "lambda",
            self.lambda,
            "must be in (0, 1)",
        )?;
        require(
            self.mu < -self.lambda && self.mu > -1.0,
            "mu",
            self.mu,
            "must be in (-1, -lambda)",
        )?;
        require(
            self.max_vertices == 0 || self.max_vertices >= 4,
            "max_vertices",
            self.max_vertices,
            "must be 0 (no decimation) or at least 4",
        )?;
        require(
            self.blur >= 0.0 && self.blur <= 8.0,
            "blur",
            self.blur,
            "must be in [0, 8] voxels",
        )?;
        require(
            self.closing <= 32,
            "closing",
            self.closing,
            "must be at most 32 voxels",
        )?;
        Ok(())
    }

    fn selection(&self) -> String {
        match (self.label, self.threshold) {
            (Some(l), _) => format!("label {l}"),
            (None, Some(t)) => format!("values >= {t}"),
            _ => "non-zero voxels".into(),
        }
    }
}

/// A tunnel of a label: a cluster of voxels that a closing adds and whose addition lowers the
/// genus.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Handle {
    /// Centre of the cluster, world mm (in the options' space).
    pub centre: [f64; 3],
    /// Voxels of the cluster.
    pub voxels: usize,
    /// The smallest closing radius (voxels) that adds the cluster.
    pub closing: usize,
    /// How much adding the cluster lowers the genus.
    pub genus_drop: i64,
}

fn handles_text(h: &[Handle]) -> String {
    if h.is_empty() {
        return "no tunnel is closed by a closing of radius <= 3".into();
    }
    let list: Vec<String> = h
        .iter()
        .take(5)
        .map(|h| {
            format!(
                "({:.1}, {:.1}, {:.1}) mm closed at --close {}",
                h.centre[0], h.centre[1], h.centre[2], h.closing
            )
        })
        .collect();
    format!("tunnels near {}", list.join("; "))
}

/// Errors of the label-map stage.
#[derive(Debug, thiserror::Error)]
pub enum VolumeError {
    /// The file could not be read or is malformed.
    #[error(transparent)]
    Io(#[from] IoError),
    /// An option is out of range.
    #[error(transparent)]
    Option(#[from] OptionError),
    /// No voxel is selected.
    #[error("no voxel is selected ({selection}); values present: {present}")]
    Empty {
        /// What was asked (`label 3`, `values >= 0.5`).
        selection: String,
        /// A few of the distinct values in the map.
        present: String,
    },
    /// The selected region has tunnels: its surface is not a sphere topologically.
    #[error("the surface of {selection} has genus {genus}, not 0 ({}); {}", handles_text(.handles), crate::advice::LABEL_TUNNELS.text)]
    Genus {
        /// What was selected.
        selection: String,
        /// Genus of the extracted surface.
        genus: i64,
        /// Located tunnels, largest first.
        handles: Vec<Handle>,
    },
    /// The extracted surface failed the mesh checks (cannot happen for a level set; kept so a
    /// defect surfaces as an error, not a panic).
    #[error(transparent)]
    Mesh(#[from] MeshError),
    /// The decimation failed.
    #[error(transparent)]
    Decimate(#[from] DecimateError),
}

impl VolumeError {
    /// Whether the label was read but its surface is not genus 0 (exit code 1).
    #[cfg_attr(not(feature = "cli"), allow(dead_code))]
    pub(crate) fn is_invalid_surface(&self) -> bool {
        matches!(self, VolumeError::Genus { .. })
    }
}

/// What [`label_surface`] did, with the surface's measures.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct SurfaceReport {
    /// Format read (`nifti1`, `nifti2`, `nrrd`, `metaimage`).
    pub format: String,
    /// Voxels along i, j, k.
    pub dims: [usize; 3],
    /// Voxel sizes, mm.
    pub spacing: [f64; 3],
    /// What was selected.
    pub selection: String,
    /// Voxels selected.
    pub voxels_selected: usize,
    /// Voxels the closing added (0 without closing).
    pub voxels_closed: usize,
    /// Components of the selection (14-adjacency).
    pub components: usize,
    /// Voxels of the components dropped.
    pub voxels_dropped: usize,
    /// Interior cavities filled.
    pub cavities: usize,
    /// Voxels filled.
    pub voxels_filled: usize,
    /// Voxels of the final region.
    pub voxels: usize,
    /// Their volume: voxels × |det| of the affine, mm³.
    pub voxel_volume: f64,
    /// Vertices and faces of the level set before smoothing and decimation.
    pub raw_vertices: usize,
    /// Faces of the level set.
    pub raw_faces: usize,
    /// Vertices of the surface returned.
    pub vertices: usize,
    /// Faces of the surface returned.
    pub faces: usize,
    /// Enclosed volume of the surface returned, mm³.
    pub volume: f64,
    /// Its area, mm².
    pub area: f64,
    /// Its centroid (of the enclosed solid), world mm.
    pub centroid: [f64; 3],
    /// Coordinates (`ras` or `lps`).
    pub space: Space,
    /// Wall time, s (reading the file included when it was read by `surface_from_file`).
    pub time_s: f64,
    /// Wall time of each step, s.
    pub phase_s: SurfacePhases,
}

/// Wall time of each step of [`label_surface`], s.
#[derive(Debug, Clone, Default, Serialize, PartialEq)]
pub struct SurfacePhases {
    /// Reading and decoding the file (0 when the map was given).
    pub read: f64,
    /// Selection, bounding box and padding.
    pub select: f64,
    /// Morphological closing.
    pub close: f64,
    /// Largest component and cavity filling, before and after the blur.
    pub components: f64,
    /// Gaussian blur and its threshold.
    pub blur: f64,
    /// Marching tetrahedra and the genus check.
    pub extract: f64,
    /// Level-set vertex placement and Taubin smoothing.
    pub smooth: f64,
    /// Decimation to the vertex budget.
    pub decimate: f64,
    /// Volume restoration, mesh checks and measures.
    pub finish: f64,
}

/// The surface of a label and its report.
#[derive(Debug, Clone)]
pub struct LabelSurface {
    /// Closed genus-0 surface, outward oriented, world mm.
    pub mesh: Mesh,
    /// What was done and measured.
    pub report: SurfaceReport,
}

/// Reads a label map (`read_label_map`) and runs [`label_surface`].
pub(crate) fn surface_from_file(
    path: &Path,
    opts: &SurfaceOptions,
) -> Result<LabelSurface, VolumeError> {
    opts.validate()?;
    let t0 = Instant::now();
    let map = read_label_map(path)?;
    let read = t0.elapsed().as_secs_f64();
    let mut s = label_surface(&map, opts)?;
    s.report.phase_s.read = read;
    s.report.time_s += read;
    Ok(s)
}

fn present_values(values: &[f64]) -> String {
    let mut seen: Vec<f64> = Vec::new();
    for &v in values {
        if !seen.contains(&v) {
            seen.push(v);
            if seen.len() > 8 {
                break;
            }
        }
    }
    seen.sort_by(f64::total_cmp);
    let mut s: Vec<String> = seen.iter().take(8).map(|v| v.to_string()).collect();
    if seen.len() > 8 {
        s.push("...".into());
    }
    s.join(", ")
}

/// The closed genus-0 surface of the selected voxels of `map` (see the module doc for the
/// steps, their defaults and the coordinates).
pub fn label_surface(map: &LabelMap, opts: &SurfaceOptions) -> Result<LabelSurface, VolumeError> {
    opts.validate()?;
    let t0 = Instant::now();
    let mut phases = SurfacePhases::default();
    let mut clock = Instant::now();
    let mut lap = move || {
        let now = Instant::now();
        let dt = (now - clock).as_secs_f64();
        clock = now;
        dt
    };
    let selection = opts.selection();
    let select = voxel_test(opts.label, opts.threshold);
    let (sigma, blur_pad) = blur_sigma(map, opts.blur);
    let pad = opts.closing + 1 + blur_pad;
    let mut g = grid::Grid::from_values(map.dims, &map.values, pad, select);
    let voxels_selected = g.count();
    if voxels_selected == 0 {
        return Err(VolumeError::Empty {
            selection,
            present: present_values(&map.values),
        });
    }
    phases.select = lap();
    g.close(opts.closing);
    let voxels_closed = g.count() - voxels_selected;
    phases.close = lap();
    let (components, voxels_dropped) = g.keep_largest();
    let (cavities, voxels_filled) = g.fill_cavities();
    let voxels = g.count();
    phases.components = lap();
    // The blurred indicator's 1/2 level set: thresholded, cleaned again (the blur may cut a
    // thin neck or close a narrow gap), and its crossings placed by linear interpolation.
    let field = (opts.blur > 0.0).then(|| g.blurred(sigma));
    let voxel_volume = voxels as f64;
    if let Some(f) = &field {
        for (on, &v) in g.on.iter_mut().zip(f) {
            *on = v >= 0.5;
        }
        phases.blur = lap();
        g.keep_largest();
        g.fill_cavities();
        phases.components += lap();
        if g.count() == 0 {
            return Err(VolumeError::Empty {
                selection: format!("{selection} after a blur of {} voxel", opts.blur),
                present: present_values(&map.values),
            });
        }
    }
    let ex = tetra::extract(&g);
    let nv = ex.vertices2.len() as i64;
    let chi = nv - ex.faces.len() as i64 / 2;
    let genus = (2 - chi) / 2;
    phases.extract = lap();
    let origin = std::array::from_fn::<f64, 3, _>(|a| g.lo[a] as f64 - pad as f64);
    let to_world = |p2: [i64; 3]| {
        let ijk: [f64; 3] = std::array::from_fn(|a| p2[a] as f64 / 2.0 + origin[a]);
        let w = map.world(ijk);
        match opts.space {
            Space::Ras => w,
            Space::Lps => [-w[0], -w[1], w[2]],
        }
    };
    if genus != 0 {
        let handles = locate_handles(&g, &to_world);
        return Err(VolumeError::Genus {
            selection,
            genus,
            handles,
        });
    }
    let det = determinant(&map.affine);
    let positions: Vec<[f64; 3]> = match &field {
        None => ex.vertices2.iter().map(|&p| to_world(p)).collect(),
        Some(f) => level_set_points(map, &g, &ex.edges, f, origin, opts.space),
    };
    let mut faces = ex.faces;
    if det < 0.0 {
        for f in &mut faces {
            f.swap(1, 2);
        }
    }
    let (raw_vertices, raw_faces) = (positions.len(), faces.len());
    // The volume to keep: the voxels' (the unblurred selection after cleaning).
    let target_volume = voxel_volume * det.abs();
    let mesh = smooth_and_decimate(positions, faces, opts, target_volume, &mut phases, &mut lap)?;
    let (volume, centroid) = smooth::volume_and_centroid(mesh.positions(), mesh.faces());
    let report = SurfaceReport {
        format: map.format.to_string(),
        dims: map.dims,
        spacing: map.spacing(),
        selection,
        voxels_selected,
        voxels_closed,
        components,
        voxels_dropped,
        cavities,
        voxels_filled,
        voxels,
        voxel_volume: voxel_volume * det.abs(),
        raw_vertices,
        raw_faces,
        vertices: mesh.num_vertices(),
        faces: mesh.num_faces(),
        volume,
        area: crate::mesh::geometry::surface_area(&mesh),
        centroid,
        space: opts.space,
        time_s: t0.elapsed().as_secs_f64(),
        phase_s: SurfacePhases {
            finish: lap(),
            ..phases
        },
    };
    Ok(LabelSurface { mesh, report })
}

/// Whether a voxel value is selected: equal to `label`, else at least `threshold`, else any
/// non-zero value.
fn voxel_test(label: Option<f64>, threshold: Option<f64>) -> impl Fn(f64) -> bool + Copy {
    move |v: f64| match (label, threshold) {
        (Some(l), _) => v == l,
        (None, Some(t)) => v >= t,
        _ => v != 0.0 && !v.is_nan(),
    }
}

/// The blur's standard deviations in voxels per axis (`blur` voxels of the coarsest spacing,
/// anisotropic voxels blurred alike in millimetres) and the padding its kernel needs.
fn blur_sigma(map: &LabelMap, blur: f64) -> ([f64; 3], usize) {
    let spacing = map.spacing();
    let smax = spacing.iter().copied().fold(0.0, f64::max);
    let sigma = spacing.map(|s| if s > 0.0 { blur * smax / s } else { 0.0 });
    let pad = sigma
        .iter()
        .map(|s| (3.0 * s).ceil() as usize)
        .max()
        .unwrap_or(0);
    (sigma, pad)
}

/// The determinant of the affine's 3 × 3 part (negative: the voxel axes are left-handed in
/// the world, and the faces are turned to keep the normals outward).
fn determinant(a: &[[f64; 4]; 3]) -> f64 {
    a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1])
        - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
        + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0])
}

/// The extraction's vertices on the blurred field's 1/2 level set, in world coordinates: on
/// each grid edge `(a, b)` (inside, outside) at the linear interpolation of `field`, the grid
/// of `g` offset by `origin` voxels.
fn level_set_points(
    map: &LabelMap,
    g: &grid::Grid,
    edges: &[(usize, usize)],
    field: &[f64],
    origin: [f64; 3],
    space: Space,
) -> Vec<[f64; 3]> {
    let n = g.n;
    let coords = |p: usize| [p % n[0], (p / n[0]) % n[1], p / (n[0] * n[1])].map(|c| 2 * c as i64);
    edges
        .iter()
        .map(|&(a, b)| {
            let (fa, fb) = (field[a], field[b]);
            // Inside a has f ≥ 1/2 after thresholding, unless the cleaning changed it:
            // then the midpoint. Clamped off the ends so no triangle degenerates.
            let t = if fa >= 0.5 && fb < 0.5 {
                ((fa - 0.5) / (fa - fb)).clamp(0.02, 0.98)
            } else {
                0.5
            };
            let (pa, pb) = (coords(a), coords(b));
            let ijk: [f64; 3] = std::array::from_fn(|k| {
                (pa[k] as f64 + t * (pb[k] - pa[k]) as f64) / 2.0 + origin[k]
            });
            let w = map.world(ijk);
            match space {
                Space::Ras => w,
                Space::Lps => [-w[0], -w[1], w[2]],
            }
        })
        .collect()
}

/// The extracted surface smoothed (Taubin λ|μ), decimated to the vertex budget and scaled
/// back to `target_volume`, checked closed genus 0; the phases' seconds from `lap`.
fn smooth_and_decimate(
    mut positions: Vec<[f64; 3]>,
    faces: Vec<[u32; 3]>,
    opts: &SurfaceOptions,
    target_volume: f64,
    phases: &mut SurfacePhases,
    lap: &mut impl FnMut() -> f64,
) -> Result<Mesh, VolumeError> {
    smooth::taubin(
        &mut positions,
        &faces,
        opts.smoothing_iterations,
        opts.lambda,
        opts.mu,
    );
    let mesh = Mesh::new(positions, faces)?;
    phases.smooth = lap();
    let mesh = decimate_to(mesh, opts.max_vertices)?;
    phases.decimate = lap();
    let (mut positions, faces) = mesh.into_parts();
    smooth::restore_volume(&mut positions, &faces, target_volume);
    let mesh = Mesh::new(positions, faces)?;
    mesh.require_genus_zero()?;
    Ok(mesh)
}

/// `mesh` decimated to `max_vertices` when it has more (0: no limit).
fn decimate_to(mesh: Mesh, max_vertices: usize) -> Result<Mesh, VolumeError> {
    if max_vertices == 0 || mesh.num_vertices() <= max_vertices {
        return Ok(mesh);
    }
    let dopts = DecimateOptions {
        target_vertices: max_vertices,
        ..DecimateOptions::default()
    };
    let (pm, _) = crate::decimate::decimate(&mesh, &dopts)?;
    Ok(pm.level(max_vertices)?.mesh)
}

/// Tunnels of `g`: for closing radii 1 to 3, the clusters (14-adjacency) of voxels the closing
/// adds, largest first (16 at most per radius), each kept when adding it alone raises the
/// Euler characteristic (counted locally, [`tetra::euler_counts`]). Stops at the first radius
/// that finds one.
fn locate_handles(g: &grid::Grid, to_world: &dyn Fn([i64; 3]) -> [f64; 3]) -> Vec<Handle> {
    let mut found = Vec::new();
    for r in 1..=3usize {
        // Pad enough for the closing.
        let mut big = grid::Grid {
            n: g.n.map(|d| d + 2 * r),
            pad: g.pad + r,
            lo: g.lo,
            on: vec![false; (g.n[0] + 2 * r) * (g.n[1] + 2 * r) * (g.n[2] + 2 * r)],
        };
        for k in 0..g.n[2] {
            for j in 0..g.n[1] {
                for i in 0..g.n[0] {
                    let v = g.on[g.index(i, j, k)];
                    let idx = big.index(i + r, j + r, k + r);
                    big.on[idx] = v;
                }
            }
        }
        let orig = big.clone();
        let mut closed = big.clone();
        closed.close(r);
        big.on = closed
            .on
            .iter()
            .zip(&orig.on)
            .map(|(&c, &o)| c && !o)
            .collect();
        let (comp, sizes) = big.components_of(true);
        let mut order: Vec<usize> = (0..sizes.len()).collect();
        order.sort_by(|&a, &b| sizes[b].cmp(&sizes[a]));
        for &c in order.iter().take(16) {
            let members: Vec<usize> = comp
                .iter()
                .enumerate()
                .filter(|(_, &x)| x == c as u32)
                .map(|(p, _)| p)
                .collect();
            let coords = |p: usize| {
                [
                    p % big.n[0],
                    (p / big.n[0]) % big.n[1],
                    p / (big.n[0] * big.n[1]),
                ]
            };
            let mut lo = [usize::MAX; 3];
            let mut hi = [0usize; 3];
            let mut sum = [0.0; 3];
            for &p in &members {
                let q = coords(p);
                for a in 0..3 {
                    lo[a] = lo[a].min(q[a]);
                    hi[a] = hi[a].max(q[a]);
                    sum[a] += q[a] as f64;
                }
            }
            let lo2 = lo.map(|x| x.saturating_sub(2));
            let hi2 = hi.map(|x| x + 3);
            let (e0, t0) = tetra::euler_counts(&orig, lo2, hi2);
            let mut with = orig.clone();
            for &p in &members {
                with.on[p] = true;
            }
            let (e1, t1) = tetra::euler_counts(&with, lo2, hi2);
            let dchi = (e1 - t1 / 2) - (e0 - t0 / 2);
            if dchi > 0 {
                let m = members.len() as f64;
                // Back to the original grid's doubled coordinates.
                let c2 = sum.map(|s| ((s / m - r as f64) * 2.0).round() as i64);
                found.push(Handle {
                    centre: to_world(c2),
                    voxels: members.len(),
                    closing: r,
                    genus_drop: dchi / 2,
                });
            }
        }
        if !found.is_empty() {
            break;
        }
    }
    found
}

/// The files of a [`label_surface`] run from the command line.
#[derive(Debug, Clone, Default, Serialize)]
#[cfg_attr(not(feature = "cli"), allow(dead_code))]
pub(crate) struct SurfaceFiles {
    /// The label map read.
    pub input: Option<String>,
    /// The surface written.
    pub output: Option<String>,
}

/// The stats of `sphereshape surface` (and of Python's `label_surface`): the files, the
/// [`SurfaceReport`] and the peak memory.
#[cfg_attr(not(feature = "cli"), allow(dead_code))]
pub(crate) type SurfaceStats = crate::report::Stats<SurfaceFiles, SurfaceReport>;

#[cfg(test)]
mod tests;
