//! Panels, render options and the z-buffer renderer of several meshes into one image.

pub use crate::view::PanelStats;
use rayon::prelude::*;
use serde::Serialize;

use super::camera::{normalization_in, Camera, View};
use super::raster::{rasterize, Fragment};
use super::upright::{principal_orientation, Frame, Orientation};
use super::RenderError;
use crate::mesh::geometry::{dot, normalize, scale, sub, vertex_normals};
use crate::mesh::Mesh;
use crate::texture::{Image, Texture};

/// Per-corner texture coordinates: `(uvs #T by 2, uv_faces #F by 3)`, the UV indices of each
/// face's corners, parallel to the mesh's faces (OBJ `f v/vt`).
pub(crate) type UvLayer = (Vec<[f64; 2]>, Vec<[u32; 3]>);

/// One mesh to draw in its own panel, optionally textured.
#[derive(Debug, Clone, PartialEq)]
pub struct Panel {
    /// The mesh (any triangle mesh; open or inconsistently oriented ones are drawn two-sided).
    pub mesh: Mesh,
    /// Per-corner texture coordinates: `(uvs #T by 2, uv_faces #F by 3)` parallel to the
    /// mesh's faces. Needed for `texture`.
    pub uv: Option<UvLayer>,
    /// Texture sampled at the interpolated UVs (requires `uv`).
    pub texture: Option<Texture>,
    /// Wireframe for this panel only: `None` follows [`RenderOptions::wireframe`].
    pub wireframe: Option<bool>,
    /// A label drawn at the top of the panel (e.g. "input", "parametrization").
    pub label: Option<String>,
}

impl Panel {
    /// The panel with a label drawn at its top.
    pub(crate) fn labelled(mut self, label: impl Into<String>) -> Self {
        self.label = Some(label.into());
        self
    }

    /// An untextured panel.
    pub fn new(mesh: Mesh) -> Self {
        Panel {
            mesh,
            uv: None,
            texture: None,
            wireframe: None,
            label: None,
        }
    }

    /// A textured panel from a [`crate::texture::TexturedMesh`].
    pub fn textured(tm: crate::texture::TexturedMesh, texture: Texture) -> Self {
        let (mesh, uvs, uv_faces) = tm.into_parts();
        Panel {
            mesh,
            uv: Some((uvs, uv_faces)),
            texture: Some(texture),
            wireframe: None,
            label: None,
        }
    }
}

crate::named_enum! {
    /// Direction of the light.
    pub enum Light: "light" {
        /// A key light from the upper left of the viewer, fixed relative to the camera:
        /// direction `normalize(−0.45 right + 0.55 up + 0.70 toward)`.
        Key = "key",
        /// A headlight along the viewing direction.
        Headlight = "headlight",
    }
}

/// How to render. Defaults: 800 × 600, one row of panels, [`View::default`] (the panels' own
/// upright frame), no wireframe,
/// 2 × 2 supersampling, white background, key light, ambient 0.25 + diffuse 0.75, each mesh
/// scaled on its own, bounding sphere filling 90 % of the panel's smaller side.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RenderOptions {
    /// Image width in pixels (all panels).
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Panels per row; `None` puts all panels in one row (a strip). Rows are filled left to
    /// right, top to bottom; the panel size is `width / columns × height / rows` (rounded so
    /// that the panels tile the image).
    pub columns: Option<u32>,
    /// Camera direction.
    pub view: View,
    /// The frame of a view whose up is [`super::Up::Auto`], given by the caller (a study's
    /// mean's, so that every picture of the study shares it); `None` computes it from all the
    /// panels' meshes together ([`principal_orientation`]). Ignored when the view's up is a
    /// world axis.
    pub frame: Option<Frame>,
    /// Draw the visible edges.
    pub wireframe: bool,
    /// Wireframe line width in output pixels.
    pub wire_width: f64,
    /// Supersampling factor s: s × s samples per pixel, averaged (box filter).
    pub supersample: u32,
    /// Background colour.
    pub background: [u8; 3],
    /// Surface colour of untextured meshes.
    pub base_color: [u8; 3],
    /// Wireframe colour.
    pub wire_color: [u8; 3],
    /// Light direction.
    pub light: Light,
    /// Ambient term: colour × (ambient + diffuse · max(0, n · l)).
    pub ambient: f64,
    /// Diffuse (Lambert) weight.
    pub diffuse: f64,
    /// One scale for all panels (the largest bounding-sphere radius) instead of one per mesh,
    /// so that sizes are comparable; each mesh stays centred on its own bounding-box centre.
    pub same_scale: bool,
    /// Fraction of the panel's smaller side covered by the bounding sphere's diameter.
    pub fill: f64,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            width: 800,
            height: 600,
            columns: None,
            view: View::default(),
            frame: None,
            wireframe: false,
            wire_width: 1.0,
            supersample: 2,
            background: [255, 255, 255],
            base_color: [190, 200, 220],
            wire_color: [25, 25, 35],
            light: Light::Key,
            ambient: 0.25,
            diffuse: 0.75,
            same_scale: false,
            fill: 0.9,
        }
    }
}

/// A wireframe is drawn only where the median edge is at least this long on screen (output
/// pixels): with the default line width of 1 px, shorter edges would paint every pixel of the
/// surface in the line colour and hide the shape (bunny_hr's 60k triangles in a 300-pixel
/// panel: median edge 1.1 px).
pub(crate) const MIN_WIRE_EDGE_PX: f64 = 3.0;

/// Label text height as a fraction of the panel's smaller side, within [12, 28] pixels.
const LABEL_SIZE_FRACTION: f32 = 0.06;

/// A rendered image with per-panel statistics.
#[derive(Debug, Clone, PartialEq)]
pub struct Rendered {
    /// The picture.
    pub image: Image,
    /// One entry per panel, in input order.
    pub panels: Vec<PanelStats>,
    /// Fraction of all samples of the image covered by some mesh.
    pub covered_fraction: f64,
    /// The frame the view was taken in.
    pub frame: Frame,
    /// With [`super::Up::Auto`] and no [`RenderOptions::frame`]: the rule's figures
    /// (axes, extents, skewness, ambiguities).
    pub orientation: Option<Orientation>,
}

/// Panel rectangles `(x, y, width, height)` of `n` panels in a grid of `columns` columns
/// (all in one row when `None`) tiling a `width × height` image.
pub fn grid_layout(n: usize, columns: Option<u32>, width: u32, height: u32) -> Vec<[u32; 4]> {
    if n == 0 {
        return Vec::new();
    }
    let cols = columns.map_or(n, |c| (c as usize).clamp(1, n));
    let rows = n.div_ceil(cols);
    let edge =
        |i: usize, parts: usize, total: u32| (i as u64 * u64::from(total) / parts as u64) as u32;
    (0..n)
        .map(|i| {
            let (c, r) = (i % cols, i / cols);
            let (x0, x1) = (edge(c, cols, width), edge(c + 1, cols, width));
            let (y0, y1) = (edge(r, rows, height), edge(r + 1, rows, height));
            [x0, y0, x1 - x0, y1 - y0]
        })
        .collect()
}

/// Renders the panels side by side (see [`RenderOptions`]): orthographic projection,
/// z-buffer, per-vertex normals interpolated and Lambert + ambient shaded (two-sided), optional
/// texture (sampled at affinely interpolated UVs, exact under orthographic projection) and
/// wireframe (a sample within half the line width of its own triangle's edge, so hidden edges
/// stay hidden), s × s supersampling.
pub fn render(panels: &[Panel], opts: &RenderOptions) -> Result<Rendered, RenderError> {
    if panels.is_empty() {
        return Err(RenderError::NoPanels);
    }
    let s = opts.supersample;
    if !(1..=8).contains(&s) {
        return Err(RenderError::InvalidOption(format!(
            "supersample {s} (allowed 1..=8)"
        )));
    }
    let valid = opts.fill > 0.0
        && opts.fill.is_finite()
        && opts.wire_width >= 0.0
        && opts.wire_width.is_finite()
        && opts.ambient.is_finite()
        && opts.diffuse.is_finite();
    if !valid {
        return Err(RenderError::InvalidOption(
            "fill must be > 0; wire width, ambient and diffuse finite".to_string(),
        ));
    }
    let mut image = Image::new(opts.width, opts.height, opts.background)
        .map_err(|e| RenderError::InvalidOption(e.to_string()))?;
    let rects = grid_layout(panels.len(), opts.columns, opts.width, opts.height);
    for (i, p) in panels.iter().enumerate() {
        check_panel(i, p)?;
        if rects[i][2] == 0 || rects[i][3] == 0 {
            return Err(RenderError::InvalidOption(format!(
                "{} panels do not fit in {}x{} pixels",
                panels.len(),
                opts.width,
                opts.height
            )));
        }
    }
    let (frame, orientation) = match (opts.view.up.axis_frame(), opts.frame) {
        (Some(f), _) | (None, Some(f)) => (f, None),
        (None, None) => {
            let meshes: Vec<&Mesh> = panels.iter().map(|p| &p.mesh).collect();
            match principal_orientation(&meshes) {
                Some(o) => (o.frame, Some(o)),
                // No area at all: nothing is drawn, any frame does.
                None => (Frame::axis(1, false), None),
            }
        }
    };
    let camera = Camera::in_frame(&opts.view, &frame);
    let norms: Vec<([f64; 3], f64)> = panels
        .iter()
        .map(|p| normalization_in(&p.mesh, &camera))
        .collect();
    let common = norms.iter().map(|n| n.1).fold(0.0, f64::max);
    let results: Vec<(Image, PanelStats, u64)> = panels
        .par_iter()
        .zip(rects.par_iter())
        .zip(norms.par_iter())
        .map(|((panel, rect), &(centre, r))| {
            let radius = if opts.same_scale { common } else { r };
            render_panel(panel, *rect, centre, radius, &camera, opts)
        })
        .collect();
    let mut covered = 0u64;
    let mut stats = Vec::with_capacity(panels.len());
    for (img, st, c) in results {
        image.blit(&img, st.x, st.y);
        covered += c;
        stats.push(st);
    }
    let total = u64::from(opts.width) * u64::from(opts.height) * u64::from(s * s);
    Ok(Rendered {
        image,
        panels: stats,
        covered_fraction: covered as f64 / total as f64,
        frame,
        orientation,
    })
}

fn check_panel(i: usize, p: &Panel) -> Result<(), RenderError> {
    let bad = |m: String| {
        Err(RenderError::InvalidPanel {
            panel: i,
            message: m,
        })
    };
    match (&p.uv, &p.texture) {
        (None, Some(_)) => return bad("a texture needs per-corner UVs".to_string()),
        (Some((uvs, uv_faces)), _) => {
            if uv_faces.len() != p.mesh.num_faces() {
                return bad(format!(
                    "{} UV faces for {} faces",
                    uv_faces.len(),
                    p.mesh.num_faces()
                ));
            }
            if let Some(f) = uv_faces
                .iter()
                .position(|t| t.iter().any(|&k| k as usize >= uvs.len()))
            {
                return bad(format!("UV face {f} refers past the {} UVs", uvs.len()));
            }
        }
        _ => {}
    }
    Ok(())
}

/// Renders one panel into its own image; returns it, its stats and the covered sample count.
fn render_panel(
    panel: &Panel,
    rect: [u32; 4],
    centre: [f64; 3],
    radius: f64,
    cam: &Camera,
    opts: &RenderOptions,
) -> (Image, PanelStats, u64) {
    let s = opts.supersample;
    let (pw, ph) = (rect[2], rect[3]);
    let (sw, sh) = (pw * s, ph * s);
    let half = 0.5 * f64::from(pw.min(ph)) * opts.fill;
    // A single point (radius 0) is drawn at any scale; it covers nothing anyway.
    let ppu = if radius > 0.0 { half / radius } else { 1.0 };
    let k = ppu * f64::from(s);
    let (cx, cy) = (0.5 * f64::from(sw), 0.5 * f64::from(sh));
    let mesh = &panel.mesh;
    let screen: Vec<[f64; 3]> = mesh
        .positions()
        .iter()
        .map(|&p| {
            let q = cam.to_camera(sub(p, centre));
            [cx + k * q[0], cy - k * q[1], q[2]]
        })
        .collect();
    let normals = vertex_normals(mesh);
    let median_edge_px = median_edge(mesh, &screen) / f64::from(s);
    let asked_wire = panel.wireframe.unwrap_or(opts.wireframe);
    let wireframe_omitted = asked_wire && median_edge_px < MIN_WIRE_EDGE_PX;
    let light = match opts.light {
        Light::Headlight => cam.toward,
        Light::Key => normalize(
            [0, 1, 2].map(|i| -0.45 * cam.right[i] + 0.55 * cam.up[i] + 0.70 * cam.toward[i]),
        )
        .unwrap_or(cam.toward),
    };
    let n = (sw as usize) * (sh as usize);
    let mut depth = vec![f64::NEG_INFINITY; n];
    let bg = opts.background.map(f64::from);
    let mut color = vec![bg; n];
    let wire_half = 0.5 * opts.wire_width * f64::from(s);
    let wireframe = asked_wire && !wireframe_omitted;
    let base = opts.base_color.map(f64::from);
    let wire = opts.wire_color.map(f64::from);
    let textured = panel.uv.is_some() && panel.texture.is_some();
    for (f, face) in mesh.faces().iter().enumerate() {
        let v = face.map(|i| screen[i as usize]);
        let corner_uv = panel
            .uv
            .as_ref()
            .map(|(uvs, uv_faces)| uv_faces[f].map(|t| uvs[t as usize]));
        rasterize(v.map(|p| [p[0], p[1]]), sw, sh, |fr: Fragment| {
            let z = fr.bary[0] * v[0][2] + fr.bary[1] * v[1][2] + fr.bary[2] * v[2][2];
            let idx = fr.y as usize * sw as usize + fr.x as usize;
            if z <= depth[idx] {
                return;
            }
            depth[idx] = z;
            if wireframe && fr.edge_dist.iter().any(|&d| d < wire_half) {
                color[idx] = wire;
                return;
            }
            let mut nn = [0.0; 3];
            for c in 0..3 {
                nn = [0, 1, 2].map(|i| nn[i] + fr.bary[c] * normals[face[c] as usize][i]);
            }
            let nn = normalize(nn).unwrap_or(cam.toward);
            // Two-sided: a back face seen through a hole is lit like a front face.
            let nn = if dot(nn, cam.toward) < 0.0 {
                scale(nn, -1.0)
            } else {
                nn
            };
            let shade = opts.ambient + opts.diffuse * dot(nn, light).max(0.0);
            let albedo = match (textured, &panel.texture, &corner_uv) {
                (true, Some(tex), Some(t)) => {
                    let u = fr.bary[0] * t[0][0] + fr.bary[1] * t[1][0] + fr.bary[2] * t[2][0];
                    let w = fr.bary[0] * t[0][1] + fr.bary[1] * t[1][1] + fr.bary[2] * t[2][1];
                    tex.sample(u, w)
                }
                _ => base,
            };
            color[idx] = albedo.map(|a| (a * shade).clamp(0.0, 255.0));
        });
    }
    let covered = depth.iter().filter(|d| d.is_finite()).count() as u64;
    let mut img = downsample(&color, pw, ph, s);
    if let Some(text) = &panel.label {
        let size = (LABEL_SIZE_FRACTION * pw.min(ph) as f32).clamp(12.0, 28.0);
        let w = super::label::text_width(text, size);
        let x = ((pw as f32 - w) * 0.5).max(2.0);
        super::label::draw_text(&mut img, text, x, 4.0, size, [40, 40, 40], [0, 0, pw, ph]);
    }
    let stats = PanelStats {
        x: rect[0],
        y: rect[1],
        width: pw,
        height: ph,
        vertices: mesh.num_vertices(),
        faces: mesh.num_faces(),
        textured,
        covered_fraction: covered as f64 / n as f64,
        centre,
        radius,
        pixels_per_unit: ppu,
        median_edge_px,
        wireframe_omitted,
    };
    (img, stats, covered)
}

/// The `pw` by `ph` image of the supersampled colours `color` (`pw·s` by `ph·s`, rows first):
/// each pixel the mean of its `s` by `s` samples, rounded.
fn downsample(color: &[[f64; 3]], pw: u32, ph: u32, s: u32) -> Image {
    let sw = pw * s;
    let mut img = Image {
        width: pw,
        height: ph,
        rgb: vec![0; 3 * pw as usize * ph as usize],
    };
    let inv = 1.0 / f64::from(s * s);
    for y in 0..ph {
        for x in 0..pw {
            let mut acc = [0.0; 3];
            for dy in 0..s {
                let row = (y * s + dy) as usize * sw as usize;
                for dx in 0..s {
                    let c = color[row + (x * s + dx) as usize];
                    acc = [acc[0] + c[0], acc[1] + c[1], acc[2] + c[2]];
                }
            }
            img.set(x, y, acc.map(|a| (a * inv).round().clamp(0.0, 255.0) as u8));
        }
    }
    img
}

/// Median over faces of the screen length (in samples) of each face's first edge: a cheap,
/// robust measure of how large the mesh's triangles appear.
fn median_edge(mesh: &Mesh, screen: &[[f64; 3]]) -> f64 {
    let mut lens: Vec<f64> = mesh
        .faces()
        .iter()
        .map(|f| {
            let (a, b) = (screen[f[0] as usize], screen[f[1] as usize]);
            ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
        })
        .collect();
    if lens.is_empty() {
        return 0.0;
    }
    let mid = lens.len() / 2;
    *lens.select_nth_unstable_by(mid, f64::total_cmp).1
}
