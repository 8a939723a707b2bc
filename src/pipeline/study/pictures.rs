//! Every picture of a study, and nothing else of it: the members textured through K
//! (`thumbnails.png`), the distance heat map (`distances.png`), the MDS map (`mds.png`), the
//! mean (`mean.png`), the group means beside it (`group_means.png`), the principal modes and
//! their variance (`pca_modes.png`, `pca_variance.png`), the geodesic between the two group
//! means farthest apart (`group_geodesic.png`) and the one between the two farthest members
//! (`geodesic.png`), and for every pair of groups the mean coloured by the per-vertex tests
//! (`vertex_tests/A_vs_B.png`: −log₁₀ of the family-wise p of Hotelling's T², and the effect,
//! the signed normal displacement b − a in the input's units, each with its colour bar) and
//! the model's quality curves (`model_quality.png`). Every picture shares one view, in the
//! mean's upright frame (`super::upright`).
//! All calls into [`crate::plot`], [`crate::render`] and [`crate::texture`] of the study are
//! here; each function returns the pictures it wrote (relative to the study folder), so the
//! report lists exactly those.

use super::finish::Statistics;
use super::members::Members;
use super::options::StudyOptions;
use crate::mesh::Mesh;
use crate::options::OptionError;
use crate::pipeline::PipelineError;
use crate::plot::{BarChart, HeatMap, LegendPosition, ScatterChart, ScatterSeries};
use crate::render::{render, Panel, RenderOptions, View};
use crate::texture::{textured_mesh, Texture, TexturedMesh};
use std::path::Path;

/// What every picture shares: the study folder, the options, the members, the statistics and
/// the checkerboard through K.
struct Painter<'a> {
    out: &'a Path,
    opts: &'a StudyOptions,
    members: &'a Members,
    stats: &'a Statistics,
    /// The view of every picture, in the mean's frame.
    view: &'a super::upright::StudyView,
    /// The checkerboard texture.
    tex: Texture,
    /// K's texture coordinates and their faces.
    uvs: Vec<[f64; 2]>,
    uv_faces: Vec<[u32; 3]>,
}

/// A texture error as the study reports it (an option error on `texture`).
fn texture_err(value: &str, e: impl std::fmt::Display) -> PipelineError {
    PipelineError::Option(OptionError::new("texture", value, e.to_string()))
}

impl Painter<'_> {
    /// `points` (over K, at the mean size) textured with the checkerboard, labelled.
    fn textured(&self, points: &[[f64; 3]], label: String) -> Result<Panel, PipelineError> {
        let mesh = Mesh::new(points.to_vec(), self.members.k.faces().to_vec())?;
        let tm = TexturedMesh::new(mesh, self.uvs.clone(), self.uv_faces.clone())
            .map_err(|e| texture_err("K", e))?;
        Ok(Panel::textured(tm, self.tex.clone()).labelled(label))
    }

    /// A pre-shape at the mean size.
    fn scaled(&self, shape: &[[f64; 3]]) -> Vec<[f64; 3]> {
        let size = self.stats.size;
        shape.iter().map(|q| q.map(|x| x * size)).collect()
    }

    /// Renders `panels` to `out/file` with `opts` (the study's view in the mean's frame, and
    /// fill), returning `file`.
    fn render_png(
        &self,
        file: &str,
        panels: &[Panel],
        opts: RenderOptions,
    ) -> Result<String, PipelineError> {
        let opts = RenderOptions {
            fill: 0.8,
            view: self.view.view,
            frame: Some(self.view.frame),
            ..opts
        };
        render(panels, &opts)?
            .image
            .write_png(&self.out.join(file))?;
        Ok(file.to_string())
    }

    /// Every member textured through K (one checkerboard: squares on corresponding parts),
    /// optimally aligned onto the mean (in the study's group) at the mean size, in a grid.
    fn thumbnails(&self) -> Result<String, PipelineError> {
        let n = self.stats.names.len();
        let cols = (n as f64).sqrt().ceil() as u32;
        let rows = (n as u32).div_ceil(cols);
        let panels: Vec<Panel> = self
            .members
            .clouds
            .iter()
            .zip(&self.stats.names)
            .map(|(c, nm)| {
                let (q, _) =
                    crate::kendall::aligned_preshape(&self.stats.mean.mean, c, self.opts.group)?;
                self.textured(&self.scaled(&q), nm.clone())
            })
            .collect::<Result<_, _>>()?;
        let opts = RenderOptions {
            width: 240 * cols,
            height: 240 * rows,
            columns: Some(cols),
            ..RenderOptions::default()
        };
        self.render_png("thumbnails.png", &panels, opts)
    }

    /// The distance heat map.
    fn distances(&self, distances: &[Vec<f64>]) -> Result<String, PipelineError> {
        let n = self.stats.names.len();
        let mut hm = HeatMap::new(
            format!("Kendall distance ρ ({}), {} shapes", self.opts.group, n),
            self.stats.names.clone(),
            distances.to_vec(),
        );
        hm.value_label = "ρ (rad)".into();
        hm.write_png(
            &self.out.join("distances.png"),
            (300 + 28 * n as u32).clamp(400, 1600),
        )?;
        Ok("distances.png".to_string())
    }

    /// The 2-D MDS map, one labelled point per member, one colour per group (with a legend when
    /// there are several).
    fn mds(&self) -> Result<String, PipelineError> {
        let g = &self.stats.groups;
        let mut sc = ScatterChart::new(if g.names.len() > 1 {
            format!("Classical MDS of the distances, {} groups", g.names.len())
        } else {
            "Classical MDS of the distances".to_string()
        });
        sc.x_label = "MDS 1".into();
        sc.y_label = "MDS 2".into();
        for (k, name) in g.names.iter().enumerate() {
            let idx = crate::stats::members_of(&g.labels, k);
            let mut series = ScatterSeries::new(
                format!("{name} ({})", idx.len()),
                idx.iter()
                    .map(|&i| {
                        let p = &self.stats.mds.points[i];
                        (p[0], p.get(1).copied().unwrap_or(0.0))
                    })
                    .collect(),
            );
            series.labels = idx.iter().map(|&i| self.stats.names[i].clone()).collect();
            sc.series.push(series);
        }
        sc.legend = if g.names.len() > 1 {
            LegendPosition::UpperRight
        } else {
            LegendPosition::Hidden
        };
        sc.write_png(&self.out.join("mds.png"), 900, 700)?;
        Ok("mds.png".to_string())
    }

    /// The overall Karcher mean and every group's, textured through K, on one scale.
    fn group_means(&self) -> Result<String, PipelineError> {
        let g = &self.stats.groups;
        let mut panels =
            vec![self.textured(&self.scaled(&self.stats.mean.mean), "all members".into())?];
        for (m, name) in g.means.iter().zip(&g.names) {
            panels.push(self.textured(&self.scaled(&m.mean), format!("mean of {name}"))?);
        }
        let opts = RenderOptions {
            width: 300 * panels.len() as u32,
            height: 320,
            same_scale: true,
            ..RenderOptions::default()
        };
        self.render_png("group_means.png", &panels, opts)
    }

    /// The Karcher mean, untextured.
    fn mean(&self) -> Result<String, PipelineError> {
        let panel = Panel::new(self.stats.mean_mesh.clone()).labelled("Karcher mean");
        let opts = RenderOptions {
            width: 400,
            height: 400,
            ..RenderOptions::default()
        };
        self.render_png("mean.png", &[panel], opts)
    }

    /// The first `modes` principal modes at −2σ, the mean and +2σ, one row per mode.
    fn pca_modes(&self, modes: usize) -> Result<String, PipelineError> {
        let mut panels = Vec::new();
        for j in 0..modes {
            for t in [-2.0, 0.0, 2.0] {
                let shape = if t == 0.0 {
                    self.stats.mean.mean.clone()
                } else {
                    self.stats.pca.mode_shape(j, t)?
                };
                let label = if t == 0.0 {
                    format!("mode {} mean", j + 1)
                } else {
                    format!("mode {} {t:+}σ", j + 1)
                };
                panels.push(self.textured(&self.scaled(&shape), label)?);
            }
        }
        let opts = RenderOptions {
            width: 3 * 260,
            height: 260 * modes as u32,
            columns: Some(3),
            same_scale: true,
            ..RenderOptions::default()
        };
        self.render_png("pca_modes.png", &panels, opts)
    }

    /// The variance explained per mode and cumulated, in percent.
    fn pca_variance(&self) -> Result<String, PipelineError> {
        let explained = &self.stats.pca.explained;
        let cats: Vec<String> = (1..=explained.len()).map(|j| j.to_string()).collect();
        let cats_ref: Vec<&str> = cats.iter().map(String::as_str).collect();
        let each: Vec<f64> = explained.iter().map(|e| 100.0 * e).collect();
        let cum: Vec<f64> = self.stats.cumulative.iter().map(|e| 100.0 * e).collect();
        let mut bc = BarChart::categories(
            "variance explained per mode",
            &cats_ref,
            &[("per mode", &each), ("cumulative", &cum)],
        );
        bc.x_label = "mode".into();
        bc.y_label = "% of the total variance".into();
        bc.legend = LegendPosition::UpperLeft;
        bc.write_png(&self.out.join("pca_variance.png"), 800, 450)?;
        Ok("pca_variance.png".to_string())
    }

    /// The geodesic from `a` to `b` (`#K by 3` each) in `geodesic_frames` frames to `out/file`.
    fn geodesic_of(
        &self,
        a: &[[f64; 3]],
        b: &[[f64; 3]],
        file: &str,
    ) -> Result<String, PipelineError> {
        let g = crate::kendall::geodesic(a, b, self.opts.group)?;
        let frames = g.frames(self.opts.geodesic_frames);
        let last = (frames.len() - 1).max(1) as f64;
        let panels: Vec<Panel> = frames
            .iter()
            .enumerate()
            .map(|(i, f)| self.textured(&self.scaled(f), format!("t = {:.2}", i as f64 / last)))
            .collect::<Result<_, _>>()?;
        let opts = RenderOptions {
            width: 240 * panels.len() as u32,
            height: 260,
            same_scale: true,
            ..RenderOptions::default()
        };
        self.render_png(file, &panels, opts)
    }
}

/// A colour ramp as a 256 by 2 texture (texel `i` the colour of `i/255`).
fn ramp_texture(ramp: fn(f64) -> [u8; 3]) -> Result<Texture, PipelineError> {
    let mut img = crate::render::Image::new(256, 2, [0; 3]).map_err(|e| texture_err("ramp", e))?;
    for x in 0..256 {
        let c = ramp(f64::from(x) / 255.0);
        img.set(x, 0, c);
        img.set(x, 1, c);
    }
    Ok(Texture::Image(img))
}

/// A colour bar of `ramp` from `lo` to `hi` at `(x, y)` (`w` by 16 pixels) with its end values,
/// an optional marked value and a caption under it.
#[allow(clippy::too_many_arguments)]
fn colour_bar(
    img: &mut crate::render::Image,
    ramp: fn(f64) -> [u8; 3],
    (x, y, w): (u32, u32, u32),
    lo: f64,
    hi: f64,
    mark: Option<(f64, &str)>,
    caption: &str,
) {
    use crate::render::label::draw_text;
    for i in 0..w {
        let c = ramp(f64::from(i) / f64::from(w.max(2) - 1));
        for j in 0..16 {
            img.set(x + i, y + j, c);
        }
    }
    let clip = [0, 0, img.width, img.height];
    let black = [0, 0, 0];
    draw_text(
        img,
        &format!("{lo:.3}"),
        x as f32,
        (y + 18) as f32,
        14.0,
        black,
        clip,
    );
    let hs = format!("{hi:.3}");
    let hw = crate::render::label::text_width(&hs, 14.0);
    draw_text(
        img,
        &hs,
        (x + w) as f32 - hw,
        (y + 18) as f32,
        14.0,
        black,
        clip,
    );
    if let Some((m, text)) = mark {
        if hi > lo && m > lo && m < hi {
            let px = x + ((m - lo) / (hi - lo) * f64::from(w)) as u32;
            for j in 0..20 {
                img.set(px, y + j, black);
            }
            draw_text(
                img,
                text,
                px as f32 + 3.0,
                (y + 18) as f32,
                14.0,
                black,
                clip,
            );
        }
    }
    draw_text(img, caption, x as f32, (y + 36) as f32, 15.0, black, clip);
}

impl Painter<'_> {
    /// The mean over K with one value per vertex as colour (`ramp` over `[lo, hi]`).
    fn coloured(
        &self,
        mean: &[[f64; 3]],
        values: &[f64],
        (lo, hi): (f64, f64),
        ramp: fn(f64) -> [u8; 3],
        label: String,
    ) -> Result<Panel, PipelineError> {
        let span = if hi > lo { hi - lo } else { 1.0 };
        let uvs: Vec<[f64; 2]> = values
            .iter()
            .map(|&v| {
                let t = if v.is_finite() {
                    ((v - lo) / span).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                [(0.5 + 255.0 * t) / 256.0, 0.5]
            })
            .collect();
        let mesh = Mesh::new(mean.to_vec(), self.members.k.faces().to_vec())?;
        let faces = self.members.k.faces().to_vec();
        let tm = TexturedMesh::new(mesh, uvs, faces).map_err(|e| texture_err("K", e))?;
        Ok(Panel::textured(tm, ramp_texture(ramp)?).labelled(label))
    }

    /// Every pair of groups' maps: −log₁₀ p_FWE of T² and the effect, with colour bars, from
    /// two views (front and back), to `vertex_tests/A_vs_B.png`.
    fn vertex_maps(&self) -> Result<Vec<String>, PipelineError> {
        let v = &self.stats.vertex;
        let mut files = Vec::new();
        for c in &v.contrasts {
            let t = &c.tests;
            let top = ((1 + t.permutations) as f64).log10();
            let nlp: Vec<f64> = t.hotelling.p_fwe.iter().map(|p| -p.log10()).collect();
            let emax = t
                .effect
                .iter()
                .fold(0.0f64, |a, x| a.max(x.abs()))
                .max(f64::MIN_POSITIVE);
            let mean = &v.surface.mean;
            let mut panels = Vec::new();
            for back in [false, true] {
                let side = if back { "back" } else { "front" };
                panels.push((
                    self.coloured(
                        mean,
                        &nlp,
                        (0.0, top),
                        super::vertex::p_colour,
                        format!("−log10 p_FWE (T²), {side}"),
                    )?,
                    back,
                ));
            }
            for back in [false, true] {
                let side = if back { "back" } else { "front" };
                panels.push((
                    self.coloured(
                        mean,
                        &t.effect,
                        (-emax, emax),
                        super::vertex::effect_colour,
                        format!("effect {} − {}, {side}", c.groups[1], c.groups[0]),
                    )?,
                    back,
                ));
            }
            let (w, h) = (380u32, 380u32);
            let mut img = crate::render::Image::new(4 * w, h + 70, [255; 3])
                .map_err(|e| texture_err("picture", e))?;
            for (i, (panel, back)) in panels.into_iter().enumerate() {
                let front = self.view.view;
                let view = if back {
                    View {
                        azimuth_deg: front.azimuth_deg + 180.0,
                        ..front
                    }
                } else {
                    front
                };
                let o = RenderOptions {
                    width: w,
                    height: h,
                    fill: 0.8,
                    view,
                    frame: Some(self.view.frame),
                    ..RenderOptions::default()
                };
                let r = render(&[panel], &o)?;
                img.blit(&r.image, i as u32 * w, 0);
            }
            colour_bar(
                &mut img,
                super::vertex::p_colour,
                (20, h + 6, 2 * w - 40),
                0.0,
                top,
                Some((-(0.05f64).log10(), "p = 0.05")),
                &format!(
                    "−log10 p_FWE of Hotelling's T² ({} permutations)",
                    t.permutations
                ),
            );
            colour_bar(
                &mut img,
                super::vertex::effect_colour,
                (2 * w + 20, h + 6, 2 * w - 40),
                -emax,
                emax,
                None,
                &format!(
                    "effect: normal displacement {} − {} (input units)",
                    c.groups[1], c.groups[0]
                ),
            );
            let stem = c.files[0].trim_end_matches(".csv");
            let file = format!("{stem}.png");
            img.write_png(&self.out.join(&file))
                .map_err(|e| texture_err("png", e))?;
            files.push(file);
        }
        Ok(files)
    }

    /// Compactness, generalization and specificity by number of modes (`model_quality.png`).
    fn model_quality(&self) -> Result<Option<String>, PipelineError> {
        let Some(q) = &self.stats.vertex.quality else {
            return Ok(None);
        };
        if q.compactness.is_empty() {
            return Ok(None);
        }
        let pts = |y: &[f64]| -> Vec<(f64, f64)> {
            y.iter()
                .enumerate()
                .map(|(i, &v)| ((i + 1) as f64, v))
                .collect()
        };
        let mut lc = crate::plot::LineChart::new("model quality by number of modes");
        lc.x_label = "modes".into();
        lc.y_label = "RMS per-vertex distance (input units)".into();
        lc.series.push(crate::plot::LineSeries::new(
            "generalization (leave one out)",
            pts(&q.generalization),
        ));
        lc.series.push(crate::plot::LineSeries::new(
            "specificity (random samples)",
            pts(&q.specificity),
        ));
        let mut cc = crate::plot::LineChart::new("compactness");
        cc.x_label = "modes".into();
        cc.y_label = "share of the variance".into();
        cc.series.push(crate::plot::LineSeries::new(
            "cumulated variance",
            pts(&q.compactness),
        ));
        let a = lc.render_png(700, 420)?;
        let b = cc.render_png(500, 420)?;
        let (ia, ib) = (
            crate::render::Image::decode_png(Path::new("quality"), &a)
                .map_err(|e| texture_err("png", e))?,
            crate::render::Image::decode_png(Path::new("compactness"), &b)
                .map_err(|e| texture_err("png", e))?,
        );
        let mut img =
            crate::render::Image::new(1200, 420, [255; 3]).map_err(|e| texture_err("png", e))?;
        img.blit(&ia, 0, 0);
        img.blit(&ib, 700, 0);
        img.write_png(&self.out.join("model_quality.png"))
            .map_err(|e| texture_err("png", e))?;
        Ok(Some("model_quality.png".into()))
    }
}

/// Draws every picture of a study into `out` from its good `members`, their `distances` and
/// `stats`, in order: thumbnails, distances, MDS, mean, (with groups) the group means, (with
/// modes) PCA modes and variance, (with groups) the geodesic between the group means, (with a
/// farthest pair) the geodesic between the farthest members. Returns the files written, relative to `out`.
pub(super) fn draw_all(
    out: &Path,
    opts: &StudyOptions,
    members: &Members,
    stats: &Statistics,
    distances: &[Vec<f64>],
    view: &super::upright::StudyView,
) -> Result<Vec<String>, PipelineError> {
    let k = &members.k;
    let tex = Texture::from_arg("checkerboard").map_err(|e| texture_err("checkerboard", e))?;
    let (k_tex, _) = textured_mesh(k, k.positions()).map_err(|e| texture_err("K", e))?;
    let (_, uvs, uv_faces) = k_tex.into_parts();
    let p = Painter {
        out,
        opts,
        members,
        stats,
        view,
        tex,
        uvs,
        uv_faces,
    };
    let mut pictures = vec![
        p.thumbnails()?,
        p.distances(distances)?,
        p.mds()?,
        p.mean()?,
    ];
    let g = &stats.groups;
    if g.names.len() > 1 {
        pictures.push(p.group_means()?);
    }
    let modes = opts.pca_modes.min(stats.pca.modes.len());
    if modes > 0 {
        pictures.push(p.pca_modes(modes)?);
        pictures.push(p.pca_variance()?);
    }
    if let Some((a, b, _)) = g.far {
        pictures.push(p.geodesic_of(&g.means[a].mean, &g.means[b].mean, "group_geodesic.png")?);
    }
    if let Some((a, b, _)) = stats.far {
        let c = &members.clouds;
        pictures.push(p.geodesic_of(&c[a], &c[b], "geodesic.png")?);
    }
    pictures.extend(p.vertex_maps()?);
    pictures.extend(p.model_quality()?);
    Ok(pictures)
}
