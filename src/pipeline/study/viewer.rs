//! The interactive 3D viewer of a study's `report.html`: plain data in (K's faces, K's
//! unit-sphere points, a list of shapes over K), one HTML fragment out (a `<section
//! id="viewer">` with a canvas, a list of the shapes grouped by section, a slider over the
//! frames of a family), which turns the shapes with the mouse or a finger and zooms with the
//! wheel or a pinch. It only produces text, with or without the `pictures` feature.
//!
//! **Texture.** Every shape is a cloud over the same icosphere K, so one texture defined on K's
//! unit-sphere points lands on corresponding parts of every shape. The viewer colours each
//! pixel with the checkerboard of the PNGs ([`Procedural::CHECKERBOARD`], [`CHECKER_COLORS`],
//! the equirectangular convention of [`crate::texture::uv`]) evaluated at the interpolated K
//! point, and shades it as `crate::render` does (albedo × (ambient + diffuse · max(0, n·l)),
//! two-sided, the key light fixed to the camera, white background) in the study's view (the
//! mean's upright frame, `super::upright`: the camera's `toward`, `up` and `right` are in the
//! data), so the viewer matches the pictures. The first frame fits the shape's projected
//! bounding box to [`FILL`] of the canvas; a double click returns to it.
//!
//! **Data format**, embedded once as JSON in `<script type="application/json"
//! id="viewer-data">` (every `<` written `\u003c`, so no label can end the element):
//! - `faces`: K's faces, `{bits, b64}`: little-endian `u16` (`bits` 16, when K has fewer than
//!   65,536 points) or `u32` indices, 3 per face, base64;
//! - `k`: K's points as a frame (below), `count` the number of points;
//! - `shapes`: the entries in order, each `{label, section, frame_labels, frames}`; a frame is
//!   `{min, max, q}`: the frame's bounding box and, base64, one little-endian `u16` code c per
//!   coordinate (x₀ y₀ z₀ x₁ …), x = min + (max − min) c / 65535 per axis. A coordinate is
//!   recovered within half a step, (max − min) / 131,070 of its axis's extent (and exactly at
//!   the box's faces);
//! - `checker`, `light`, `ambient`, `diffuse`: the texture and shading above; `view`: the
//!   study's azimuth and elevation and the camera's `toward`, `up` and `right` (world, unit);
//!   `fill`: the share of the canvas the first frame's projected box covers ([`FILL`]).
//!
//! Normals are computed in the page (three.js `computeVertexNormals`). **Size**: a frame at K
//! level 5 (10,242 points) is 61,452 bytes of codes, 81,936 in base64, about 82.1 kB with its
//! box; K's faces (20,480) are 163,840 bytes and K's points one more frame, once; three.js adds
//! 691,648 bytes and the viewer's code 10 kB. Measured: the study of 11 horses and 10 cats at
//! level 5 (a mean, 21 members, 3 modes × 5 frames, a geodesic of 5 frames: 42 frames) embeds
//! 3.70 MB of shapes in a 5.1 MB `report.html` (with 0.7 MB of pictures); 3 means and 2
//! geodesics (49 frames) would add 0.6 MB.
//!
//! **Why three.js is vendored.** The report must open offline wherever it is copied, so nothing
//! is fetched at view time: the build of three.js pinned by `validation/vendor_three.sh`
//! (0.170.0, `build/three.module.min.js`, the last release where it is one self-contained ES
//! module; licence in `viewer/THREE_LICENSE`) is compiled into the binary with `include_str!`,
//! written into the page as the text of a `<script type="text/plain" id="viewer-three">` and
//! imported from a `blob:` URL, which works from a `file://` page.
//!
//! **Testing hooks.** After the first render the page sets `window.viewerReady = true`;
//! `window.viewerShow(index, frame)` shows an entry; a hash `#viewer=3&frame=4` is honoured at
//! load (the viewer sits near the top of the report, so it is in view); the canvas keeps its drawing buffer for screenshots. If
//! the viewer cannot start (no WebGL), the section says so.

use crate::texture::procedural::{Procedural, CHECKER_COLORS};
use base64::engine::general_purpose::STANDARD as B64;
use base64::Engine as _;
use serde_json::json;
use std::fmt::Write as _;

use super::finish::Statistics;
use super::members::Members;
use super::options::StudyOptions;
use super::upright::StudyView;
use super::vertex::Coloring;
use crate::pipeline::PipelineError;

/// three.js 0.170.0, `build/three.module.min.js` from npm (see `validation/vendor_three.sh`).
const THREE_JS: &str = include_str!("viewer/three.module.min.js");
/// The viewer's own code (an ES module).
const VIEWER_JS: &str = include_str!("viewer/viewer.js");

/// The pictures' key light in camera coordinates (right, up, toward), before normalizing.
const KEY_LIGHT: [f64; 3] = [-0.45, 0.55, 0.70];
/// The pictures' shading: ambient and diffuse weights (`crate::render::RenderOptions`).
const AMBIENT_DIFFUSE: [f64; 2] = [0.25, 0.75];
/// The viewer's first frame: the shape's projected bounding box, in the study's view, covers
/// this fraction of the canvas along the side it fills first (its width or its height), so a
/// tall shape fills 90 % of the height, a long one 90 % of the width.
const FILL: f64 = 0.9;

/// One entry of the viewer's list: a static shape (one frame) or a family of frames with a
/// slider (a principal mode from −2σ to +2σ, a geodesic over t).
#[derive(Debug, Clone, PartialEq)]
pub(super) struct ViewerShape {
    /// The entry's name in the list.
    pub label: String,
    /// The list's group it belongs to, e.g. "means", "members", "modes", "geodesics"; groups
    /// appear in the order of their first entry.
    pub section: String,
    /// The frames, each `#K by 3` (over K's points, in K's order).
    pub frames: Vec<Vec<[f64; 3]>>,
    /// One label per frame, shown beside the slider (e.g. "−2σ" … "+2σ", "t = 0.25"); may be
    /// empty for a single frame.
    pub frame_labels: Vec<String>,
}

/// Escapes text for HTML.
fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The 16-bit codes of `points` over their bounding box: `(min, max, codes)`, codes x₀ y₀ z₀ x₁
/// …, c = round(65535 (x − min) / (max − min)) (0 on a flat axis).
fn quantize(points: &[[f64; 3]]) -> ([f64; 3], [f64; 3], Vec<u16>) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in points {
        for c in 0..3 {
            lo[c] = lo[c].min(p[c]);
            hi[c] = hi[c].max(p[c]);
        }
    }
    if points.is_empty() {
        (lo, hi) = ([0.0; 3], [0.0; 3]);
    }
    let codes = points
        .iter()
        .flat_map(|p| {
            (0..3).map(move |c| {
                let ext = hi[c] - lo[c];
                if ext > 0.0 {
                    (65535.0 * (p[c] - lo[c]) / ext).round().clamp(0.0, 65535.0) as u16
                } else {
                    0
                }
            })
        })
        .collect();
    (lo, hi, codes)
}

/// A frame as embedded: `{min, max, q}` (see the module doc).
fn frame_json(points: &[[f64; 3]]) -> serde_json::Value {
    let (lo, hi, codes) = quantize(points);
    let bytes: Vec<u8> = codes.iter().flat_map(|c| c.to_le_bytes()).collect();
    json!({ "min": lo, "max": hi, "q": B64.encode(bytes) })
}

/// The viewer's data as JSON text safe inside a `<script>` element (every `<` escaped).
fn data_json(
    faces: &[[u32; 3]],
    k_points: &[[f64; 3]],
    shapes: &[ViewerShape],
    colorings: &[Coloring],
    view: &StudyView,
) -> String {
    let small = k_points.len() <= 1 << 16;
    let face_bytes: Vec<u8> = faces
        .iter()
        .flatten()
        .flat_map(|&i| {
            if small {
                (i as u16).to_le_bytes().to_vec()
            } else {
                i.to_le_bytes().to_vec()
            }
        })
        .collect();
    let mut k = frame_json(k_points);
    k["count"] = json!(k_points.len());
    let squares = match Procedural::CHECKERBOARD {
        Procedural::Checkerboard { squares } => squares,
        _ => 16,
    };
    let shapes: Vec<serde_json::Value> = shapes
        .iter()
        .map(|s| {
            let labels: Vec<&str> = (0..s.frames.len())
                .map(|i| s.frame_labels.get(i).map_or("", String::as_str))
                .collect();
            json!({
                "label": s.label,
                "section": s.section,
                "frame_labels": labels,
                "frames": s.frames.iter().map(|f| frame_json(f)).collect::<Vec<_>>(),
            })
        })
        .collect();
    let camera = crate::view::Camera::in_frame(&view.view, &view.frame);
    let data = json!({
        "faces": { "bits": if small { 16 } else { 32 }, "b64": B64.encode(face_bytes) },
        "k": k,
        "shapes": shapes,
        "checker": { "squares": squares, "colors": CHECKER_COLORS },
        "view": {
            "azimuth_deg": view.view.azimuth_deg,
            "elevation_deg": view.view.elevation_deg,
            "toward": camera.toward,
            "up": camera.up,
            "right": camera.right,
        },
        "light": KEY_LIGHT,
        "ambient": AMBIENT_DIFFUSE[0],
        "diffuse": AMBIENT_DIFFUSE[1],
        "fill": FILL,
        "colorings": colorings
            .iter()
            .map(|c| json!({
                "label": c.label,
                "legend": c.legend,
                "rgb": B64.encode(c.colors.iter().flatten().copied().collect::<Vec<u8>>()),
            }))
            .collect::<Vec<_>>(),
    });
    data.to_string().replace('<', "\\u003c")
}

/// The viewer's HTML fragment over K (`faces`, and `k_points`, K's unit-sphere points, which
/// carry the texture) for `shapes` (each frame one point per K point, in K's order): a
/// `<section id="viewer">` with the canvas `#viewer-canvas`, the list `#viewer-select` (one
/// option per shape, grouped by section), the slider `#viewer-slider` (shown for an entry of
/// more than one frame, with its frame's label), the data, three.js and the viewer's script,
/// all inline (see the module doc); the first frame in the study's `view`, framed by
/// [`FILL`]. With no shape, an empty string.
pub(super) fn viewer_section(
    faces: &[[u32; 3]],
    k_points: &[[f64; 3]],
    shapes: &[ViewerShape],
    colorings: &[Coloring],
    view: &StudyView,
) -> String {
    if shapes.is_empty() {
        return String::new();
    }
    let mut h = String::new();
    let _ = write!(
        h,
        "<section id=\"viewer\"><h2>Shapes in 3D</h2>\n<style>#viewer .viewer-row{{display:flex;gap:1em;align-items:flex-start;flex-wrap:wrap}}#viewer-canvas{{width:640px;max-width:100%;height:480px;border:1px solid #eee;touch-action:none;cursor:grab}}#viewer-select{{min-width:16em;font-size:13px}}#viewer-frame{{margin:.6em 0}}#viewer-slider{{width:16em;vertical-align:middle}}#viewer p{{font-size:13px;color:#555;max-width:22em}}</style>\n<div class=\"viewer-row\"><canvas id=\"viewer-canvas\" width=\"640\" height=\"480\"></canvas><div class=\"viewer-side\"><select id=\"viewer-select\" size=\"{}\" aria-label=\"shape\">",
        (shapes.len() + 4).min(18)
    );
    let mut sections: Vec<&str> = Vec::new();
    for s in shapes {
        if !sections.contains(&s.section.as_str()) {
            sections.push(&s.section);
        }
    }
    for sec in sections {
        let _ = write!(h, "<optgroup label=\"{}\">", esc(sec));
        for (i, s) in shapes.iter().enumerate().filter(|(_, s)| s.section == sec) {
            let sel = if i == 0 { " selected" } else { "" };
            let _ = write!(h, "<option value=\"{i}\"{sel}>{}</option>", esc(&s.label));
        }
        let _ = write!(h, "</optgroup>");
    }
    let _ = writeln!(
        h,
        "</select>{}<div id=\"viewer-frame\" hidden><input type=\"range\" id=\"viewer-slider\" min=\"0\" max=\"0\" step=\"1\" value=\"0\" aria-label=\"frame\"> <output id=\"viewer-frame-label\" for=\"viewer-slider\"></output></div><p>Drag to turn, wheel or pinch to zoom, double-click to reset. One checkerboard through K: a square lands on corresponding parts of every shape.</p><p id=\"viewer-status\">Loading the 3D viewer…</p></div></div>",
        color_menu(colorings)
    );
    let _ = writeln!(
        h,
        "<script type=\"text/plain\" id=\"viewer-three\">{THREE_JS}</script>"
    );
    let _ = writeln!(
        h,
        "<script type=\"application/json\" id=\"viewer-data\">{}</script>",
        data_json(faces, k_points, shapes, colorings, view)
    );
    let _ = writeln!(
        h,
        "<script type=\"module\">\n{VIEWER_JS}</script></section>"
    );
    h
}

/// The colour menu `#viewer-color` (the checkerboard, then every colouring) and the legend
/// `#viewer-color-legend`; empty without colourings.
fn color_menu(colorings: &[Coloring]) -> String {
    if colorings.is_empty() {
        return String::new();
    }
    let mut h = String::from("<p><label>Colour <select id=\"viewer-color\" aria-label=\"colour\"><option value=\"-1\" selected>checkerboard through K</option>");
    for (i, c) in colorings.iter().enumerate() {
        let _ = write!(h, "<option value=\"{i}\">{}</option>", esc(&c.label));
    }
    h.push_str("</select></label></p><p id=\"viewer-color-legend\"></p>");
    h
}

/// σ labels of the frames at `ts` standard deviations: "−2σ", "−1σ", "mean", "+1σ", "+2σ".
fn sigma_label(t: f64) -> String {
    if t == 0.0 {
        "mean".to_string()
    } else if t < 0.0 {
        format!("−{}σ", -t)
    } else {
        format!("+{t}σ")
    }
}

/// The viewer's entries of a study, at the mean size, as pictured: the Karcher mean
/// ("means"); every good member optimally aligned onto the mean ("members"); the first
/// `opts.pca_modes` principal modes at −2σ, −1σ, the mean, +1σ, +2σ ("modes"); the geodesic
/// between the two farthest members in `opts.geodesic_frames` frames ("geodesics").
pub(super) fn viewer_shapes(
    opts: &StudyOptions,
    members: &Members,
    stats: &Statistics,
) -> Result<Vec<ViewerShape>, PipelineError> {
    let size = stats.size;
    let scaled =
        |s: &[[f64; 3]]| -> Vec<[f64; 3]> { s.iter().map(|q| q.map(|x| x * size)).collect() };
    let one = |label: String, section: &str, shape: Vec<[f64; 3]>| ViewerShape {
        label,
        section: section.to_string(),
        frames: vec![shape],
        frame_labels: Vec::new(),
    };
    let mut shapes = vec![one("mean".into(), "means", scaled(&stats.mean.mean))];
    let g = &stats.groups;
    if g.names.len() > 1 {
        for (m, name) in g.means.iter().zip(&g.names) {
            shapes.push(one(format!("mean of {name}"), "means", scaled(&m.mean)));
        }
    }
    for (c, name) in members.clouds.iter().zip(&stats.names) {
        let (q, _) = crate::kendall::aligned_preshape(&stats.mean.mean, c, opts.group)?;
        shapes.push(one(name.clone(), "members", scaled(&q)));
    }
    let ts = [-2.0, -1.0, 0.0, 1.0, 2.0];
    for j in 0..opts.pca_modes.min(stats.pca.modes.len()) {
        let frames = stats.pca.mode_shapes(j, &ts)?;
        shapes.push(ViewerShape {
            label: format!("mode {}", j + 1),
            section: "modes".into(),
            frames: frames.iter().map(|f| scaled(f)).collect(),
            frame_labels: ts.iter().map(|&t| sigma_label(t)).collect(),
        });
    }
    let path =
        |label: String, a: &[[f64; 3]], b: &[[f64; 3]]| -> Result<ViewerShape, PipelineError> {
            let frames = crate::kendall::geodesic(a, b, opts.group)?.frames(opts.geodesic_frames);
            let last = (frames.len() - 1).max(1) as f64;
            Ok(ViewerShape {
                label,
                section: "geodesics".into(),
                frame_labels: (0..frames.len())
                    .map(|i| format!("t = {:.2}", i as f64 / last))
                    .collect(),
                frames: frames.iter().map(|f| scaled(f)).collect(),
            })
        };
    if let Some((a, b, _)) = g.far {
        shapes.push(path(
            format!("mean of {} → mean of {}", g.names[a], g.names[b]),
            &g.means[a].mean,
            &g.means[b].mean,
        )?);
    }
    if let Some((a, b, _)) = stats.far {
        let g = crate::kendall::geodesic(&members.clouds[a], &members.clouds[b], opts.group)?;
        let frames = g.frames(opts.geodesic_frames);
        let last = (frames.len() - 1).max(1) as f64;
        shapes.push(ViewerShape {
            label: format!("{} → {}", stats.names[a], stats.names[b]),
            section: "geodesics".into(),
            frame_labels: (0..frames.len())
                .map(|i| format!("t = {:.2}", i as f64 / last))
                .collect(),
            frames: frames.iter().map(|f| scaled(f)).collect(),
        });
    }
    Ok(shapes)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sphere::icosphere;

    /// The default view in the frame y up, front z.
    fn view() -> StudyView {
        StudyView {
            view: crate::view::View::default(),
            frame: crate::view::Frame::axis(1, false),
            orientation: None,
        }
    }

    const XHTML_NAMESPACE: &str = "\"http://www.w3.org/1999/xhtml\"";

    /// Decodes base64 little-endian `u16`s.
    fn u16s(b64: &str) -> Vec<u16> {
        B64.decode(b64)
            .unwrap()
            .chunks(2)
            .map(|c| u16::from_le_bytes([c[0], c[1]]))
            .collect()
    }

    /// The JSON data of a fragment.
    fn data_of(html: &str) -> serde_json::Value {
        let start = "<script type=\"application/json\" id=\"viewer-data\">";
        let a = html.find(start).unwrap() + start.len();
        let b = a + html[a..].find("</script>").unwrap();
        serde_json::from_str(&html[a..b]).unwrap()
    }

    fn sample() -> (crate::mesh::Mesh, Vec<ViewerShape>) {
        let k = icosphere(2).unwrap();
        let bumpy: Vec<[f64; 3]> = k
            .positions()
            .iter()
            .map(|p| [3.0 * p[0] + 1.0, p[1] * (1.0 + 0.3 * p[2]), -0.5 * p[2]])
            .collect();
        let shapes = vec![
            ViewerShape {
                label: "mean".into(),
                section: "means".into(),
                frames: vec![k.positions().to_vec()],
                frame_labels: vec![],
            },
            ViewerShape {
                label: "a</script><b>&\"x\"".into(),
                section: "members".into(),
                frames: vec![bumpy.clone()],
                frame_labels: vec![],
            },
            ViewerShape {
                label: "mode 1".into(),
                section: "modes".into(),
                frames: vec![k.positions().to_vec(), bumpy],
                frame_labels: vec!["−2σ".into(), "+2σ</script>".into()],
            },
        ];
        (k, shapes)
    }

    #[test]
    fn the_fragment_is_self_contained_and_lists_every_entry() {
        let (k, shapes) = sample();
        let h = viewer_section(k.faces(), k.positions(), &shapes, &[], &view());
        assert!(h.starts_with("<section id=\"viewer\">") && h.ends_with("</section>\n"));
        // The one URL is a name, not an address: three.js creates its canvas in the XHTML
        // namespace.
        let h_urls = h.replace(XHTML_NAMESPACE, "");
        assert_eq!(THREE_JS.matches("http://").count(), 1);
        for bad in ["http://", "https://", "src=\"", "src='", "<link", "url("] {
            assert!(!h_urls.contains(bad), "{bad}");
        }
        // three.js and the data are inline, and nothing in them ends a script early.
        for text in [THREE_JS, VIEWER_JS] {
            assert!(
                !text.contains("<script") && !text.contains("</script") && !text.contains("<!--")
            );
        }
        assert_eq!(h.matches("<script").count(), 3);
        assert_eq!(h.matches("</script>").count(), 3);
        assert_eq!(h.matches("<option ").count(), 3);
        assert_eq!(h.matches("<optgroup ").count(), 3);
        for id in [
            "viewer-canvas",
            "viewer-select",
            "viewer-slider",
            "viewer-three",
        ] {
            assert!(h.contains(&format!("id=\"{id}\"")), "{id}");
        }
        assert_eq!(data_of(&h)["shapes"].as_array().unwrap().len(), 3);
        assert!(viewer_section(k.faces(), k.positions(), &[], &[], &view()).is_empty());
    }

    #[test]
    fn labels_are_escaped_in_the_list_and_in_the_data() {
        let (k, shapes) = sample();
        let h = viewer_section(k.faces(), k.positions(), &shapes, &[], &view());
        assert!(
            h.contains("<option value=\"1\">a&lt;/script&gt;&lt;b&gt;&amp;&quot;x&quot;</option>")
        );
        assert!(!h.contains("<b>"));
        let d = data_of(&h);
        assert_eq!(d["shapes"][1]["label"], "a</script><b>&\"x\"");
        assert_eq!(d["shapes"][2]["frame_labels"][1], "+2σ</script>");
        assert_eq!(d["shapes"][0]["frame_labels"][0], "");
    }

    #[test]
    fn positions_and_faces_decode_back_within_the_stated_bound() {
        let (k, shapes) = sample();
        let d = data_of(&viewer_section(
            k.faces(),
            k.positions(),
            &shapes,
            &[],
            &view(),
        ));
        let faces = u16s(d["faces"]["b64"].as_str().unwrap());
        assert_eq!(d["faces"]["bits"], 16);
        let want: Vec<u16> = k.faces().iter().flatten().map(|&i| i as u16).collect();
        assert_eq!(faces, want);
        assert_eq!(d["k"]["count"], k.positions().len());
        let mut frames: Vec<(&serde_json::Value, &[[f64; 3]])> = vec![(&d["k"], k.positions())];
        for (i, s) in shapes.iter().enumerate() {
            for (j, f) in s.frames.iter().enumerate() {
                frames.push((&d["shapes"][i]["frames"][j], f));
            }
        }
        assert_eq!(frames.len(), 5);
        for (fj, pts) in frames {
            let lo: Vec<f64> = (0..3).map(|c| fj["min"][c].as_f64().unwrap()).collect();
            let hi: Vec<f64> = (0..3).map(|c| fj["max"][c].as_f64().unwrap()).collect();
            let q = u16s(fj["q"].as_str().unwrap());
            assert_eq!(q.len(), 3 * pts.len());
            for (i, p) in pts.iter().enumerate() {
                for c in 0..3 {
                    let x = lo[c] + (hi[c] - lo[c]) * f64::from(q[3 * i + c]) / 65535.0;
                    let bound = (hi[c] - lo[c]) / 131_070.0 * (1.0 + 1e-9) + 1e-15;
                    assert!((x - p[c]).abs() <= bound, "{x} vs {}", p[c]);
                }
            }
        }
    }

    #[test]
    fn a_large_k_has_32_bit_faces_and_a_flat_axis_codes_to_zero() {
        let pts = vec![[0.0, 1.0, 2.0]; 70_000];
        let shapes = [ViewerShape {
            label: "flat".into(),
            section: "means".into(),
            frames: vec![pts.clone()],
            frame_labels: vec![],
        }];
        let d = data_of(&viewer_section(
            &[[0, 1, 69_999]],
            &pts,
            &shapes,
            &[],
            &view(),
        ));
        assert_eq!(d["faces"]["bits"], 32);
        let b = B64.decode(d["faces"]["b64"].as_str().unwrap()).unwrap();
        assert_eq!(b.len(), 12);
        assert_eq!(u32::from_le_bytes([b[8], b[9], b[10], b[11]]), 69_999);
        assert!(u16s(d["k"]["q"].as_str().unwrap()).iter().all(|&c| c == 0));
        assert_eq!(d["k"]["min"][2], 2.0);
    }

    /// The constants are those of the pictures (the renderer exists with `pictures` only).
    #[cfg(feature = "pictures")]
    #[test]
    fn the_shading_is_the_pictures_one() {
        let d = crate::render::RenderOptions::default();
        assert_eq!(d.view, super::super::options::StudyOptions::default().view);
        assert_eq!(d.view.up, crate::render::Up::Auto);
        assert_eq!([d.ambient, d.diffuse], AMBIENT_DIFFUSE);
        assert_eq!(d.light, crate::render::Light::Key);
    }

    #[test]
    fn a_level_5_frame_weighs_what_the_module_doc_says() {
        let k = icosphere(5).unwrap();
        assert_eq!((k.positions().len(), k.faces().len()), (10_242, 20_480));
        let f = frame_json(k.positions()).to_string();
        assert!((81_936..82_200).contains(&f.len()), "{}", f.len());
        let one = [ViewerShape {
            label: "mean".into(),
            section: "means".into(),
            frames: vec![k.positions().to_vec()],
            frame_labels: vec![],
        }];
        let base = viewer_section(k.faces(), k.positions(), &one, &[], &view()).len();
        let mut two = one.to_vec();
        two.push(one[0].clone());
        let per_shape = viewer_section(k.faces(), k.positions(), &two, &[], &view()).len() - base;
        assert!((81_936..82_400).contains(&per_shape), "{per_shape}");
        assert!(base < 1_200_000, "{base}");
    }
}
