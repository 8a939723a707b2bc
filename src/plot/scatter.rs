//! Scatter charts: several named series of (x, y) points drawn as markers, optional log scale on
//! either axis, optional short text labels next to points (e.g. the row numbers of a table), axis
//! labels, title, legend. Used for trade-off plots such as the Pareto fronts of `ablate` and a
//! study's MDS map.
//!
//! **Point labels do not collide** ([`ScatterChart::layout`]): each label is placed greedily
//! (the most crowded points first) at the first of 8 positions around its point (upper right,
//! right, lower right, above, below, upper left, left, lower left, at the marker's radius + 3
//! px), then on rings 2, 3 and 4 times as far with a grey leader line to the point, that
//! overlaps no label placed before (with 3 px to spare side by side, 1 px above each other), no marker, no legend and stays inside the plot; when every
//! candidate collides, the one with the least overlapping area. The boxes are the text's own
//! extent as the font measures it.

use super::axes::{draw_mesh, frame};
use super::line::{draw_legend, LegendPosition};
use super::{check_points, draw_err, padded, palette, point_bounds, render_row, write_row_png};
use super::{Area, Panel};
use super::{PlotError, Rgb};
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::prelude::*;
use std::path::Path;

/// Where one point label was drawn, in pixels of the chart's image (x right, y down).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LabelBox {
    /// Series index.
    pub series: usize,
    /// Point index in the series.
    pub point: usize,
    /// The text.
    pub text: String,
    /// The text's box: left, top, width, height.
    pub rect: [i32; 4],
    /// The point's pixel.
    pub anchor: (i32, i32),
    /// Whether the label sits away from its point, joined by a leader line.
    pub leader: bool,
}

/// The placed labels of a chart and the boxes they avoid ([`ScatterChart::layout`]).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct ScatterLayout {
    /// Every label drawn.
    pub labels: Vec<LabelBox>,
    /// Every marker's box (left, top, width, height).
    pub markers: Vec<[i32; 4]>,
    /// The legend's estimated box, if shown.
    pub legend: Option<[i32; 4]>,
    /// The plotting area (left, top, width, height).
    pub plot: [i32; 4],
}

/// Overlapping area of two boxes (left, top, width, height), pixels².
pub(crate) fn overlap(a: [i32; 4], b: [i32; 4]) -> i64 {
    let w = (a[0] + a[2]).min(b[0] + b[2]) - a[0].max(b[0]);
    let h = (a[1] + a[3]).min(b[1] + b[3]) - a[1].max(b[1]);
    if w > 0 && h > 0 {
        i64::from(w) * i64::from(h)
    } else {
        0
    }
}

impl ScatterLayout {
    /// Pairs of labels whose boxes overlap.
    pub fn label_overlaps(&self) -> usize {
        let l = &self.labels;
        (0..l.len())
            .flat_map(|i| (i + 1..l.len()).map(move |j| (i, j)))
            .filter(|&(i, j)| overlap(l[i].rect, l[j].rect) > 0)
            .count()
    }

    /// (label, marker) pairs that overlap, the label's own marker included.
    pub fn marker_overlaps(&self) -> usize {
        self.labels
            .iter()
            .map(|l| {
                self.markers
                    .iter()
                    .filter(|&&m| overlap(l.rect, m) > 0)
                    .count()
            })
            .sum()
    }
}

/// A label to place: its point's pixel, the marker's radius and the text's (width, height).
type LabelItem = ((i32, i32), i32, (i32, i32));

/// Greedy placement of `items` (point pixel, marker radius, text size) inside `plot` avoiding
/// `markers`, `legend` and each other (see the module doc). Returns one box per text.
fn place_labels(
    items: &[LabelItem],
    markers: &[[i32; 4]],
    legend: Option<[i32; 4]>,
    plot: [i32; 4],
) -> Vec<([i32; 4], bool)> {
    // Most crowded first: the number of other points within 60 px, then the index.
    let crowd = |i: usize| {
        let (p, _, _) = items[i];
        items
            .iter()
            .filter(|(q, _, _)| (q.0 - p.0).pow(2) + (q.1 - p.1).pow(2) < 3600)
            .count()
    };
    let mut order: Vec<usize> = (0..items.len()).collect();
    order.sort_by_key(|&i| (std::cmp::Reverse(crowd(i)), i));
    let mut placed: Vec<Option<([i32; 4], bool)>> = vec![None; items.len()];
    let mut boxes: Vec<[i32; 4]> = Vec::new();
    for &i in &order {
        let ((px, py), size, (w, h)) = items[i];
        let mut best: Option<(i64, [i32; 4], bool)> = None;
        'rings: for ring in 1..=4 {
            let r = (size + 3) * ring + 6 * (ring - 1);
            let d = (r as f64 * std::f64::consts::FRAC_1_SQRT_2).round() as i32;
            let cands = [
                (px + d, py - d - h),
                (px + r, py - h / 2),
                (px + d, py + d),
                (px - w / 2, py - r - h),
                (px - w / 2, py + r),
                (px - d - w, py - d - h),
                (px - r - w, py - h / 2),
                (px - d - w, py + d),
            ];
            for (x, y) in cands {
                let b = [x, y, w, h];
                // Labels keep 3 px apart side by side and 1 px above each other, so that two
                // never read as one.
                let padded = [x - 3, y - 1, w + 6, h + 2];
                let mut cost: i64 = boxes.iter().map(|&o| 4 * overlap(padded, o)).sum();
                cost += markers.iter().map(|&m| overlap(b, m)).sum::<i64>();
                cost += legend.map_or(0, |l| 4 * overlap(b, l));
                // Outside the plot: the area not inside it.
                cost += i64::from(w) * i64::from(h) - overlap(b, plot);
                // A farther ring is worse than a small overlap only when it does not clear.
                if best.is_none_or(|(c, _, _)| cost < c) {
                    best = Some((cost, b, ring > 1));
                }
                if cost == 0 {
                    break 'rings;
                }
            }
        }
        if let Some((_, b, leader)) = best {
            boxes.push(b);
            placed[i] = Some((b, leader));
        }
    }
    placed
        .into_iter()
        .map(|p| p.unwrap_or(([0; 4], false)))
        .collect()
}

/// The label of a key point of a log axis: `1`, `2` or `5` times a power of ten written
/// compactly (`0.5`, `20`, `5e5`), any other key point unlabelled.
fn log_tick(v: f64) -> String {
    if !(v.is_finite() && v > 0.0) {
        return String::new();
    }
    let e = v.log10().floor();
    let m = v / 10f64.powf(e);
    // m in [1, 10), up to rounding of the decade's power: snap to the nearest integer.
    let r = m.round();
    if (m - r).abs() > 1e-6 * r || ![1.0, 2.0, 5.0, 10.0].contains(&r) {
        return String::new();
    }
    let (r, e) = if r == 10.0 { (1.0, e + 1.0) } else { (r, e) };
    if (-2.0..4.0).contains(&e) {
        // Plain decimals: shortest form of r · 10^e.
        format!("{}", r * 10f64.powi(e as i32))
    } else {
        format!("{r}e{e}")
    }
}

/// The shape drawn at each point of a [`ScatterSeries`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Marker {
    /// Filled disc (the default).
    #[default]
    Disc,
    /// Open circle with a 2 px outline (draw it over a disc to mark a point, e.g. a default).
    Ring,
    /// Filled square.
    Square,
    /// Diagonal cross with 2 px strokes.
    Cross,
}

/// One named set of points of a [`ScatterChart`].
#[derive(Debug, Clone)]
pub struct ScatterSeries {
    /// Legend entry; also names the series in errors.
    pub name: String,
    /// The points.
    pub points: Vec<(f64, f64)>,
    /// Marker colour; `None` takes [`super::palette`] of the series' position in the chart.
    pub color: Option<Rgb>,
    /// Marker shape. Default [`Marker::Disc`].
    pub marker: Marker,
    /// Marker radius (half-size), pixels. Default 5.
    pub size: u32,
    /// Text drawn next to each point (where it collides with nothing, see the module doc):
    /// empty (no labels, the default) or one entry per point (an empty string skips that point); any other length is
    /// [`PlotError::Invalid`].
    pub labels: Vec<String>,
}

impl ScatterSeries {
    /// A series of discs of radius 5 in the default colour, without labels.
    pub fn new(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        ScatterSeries {
            name: name.into(),
            points,
            color: None,
            marker: Marker::default(),
            size: 5,
            labels: Vec::new(),
        }
    }
}

/// A scatter chart; build it with [`ScatterChart::new`], push [`ScatterSeries`], then
/// [`ScatterChart::write_png`] (or [`ScatterChart::render_png`] for the bytes).
#[derive(Debug, Clone)]
pub struct ScatterChart {
    /// Title above the plot. Default empty (no title).
    pub title: String,
    /// Label of the x axis. Default empty.
    pub x_label: String,
    /// Label of the y axis. Default empty.
    pub y_label: String,
    /// Logarithmic x axis; every x must then be > 0. Default false.
    pub log_x: bool,
    /// Logarithmic y axis; every y must then be > 0. Default false.
    pub log_y: bool,
    /// Series, drawn in order (later ones on top).
    pub series: Vec<ScatterSeries>,
    /// Legend placement. Default [`LegendPosition::UpperRight`].
    pub legend: LegendPosition,
}

/// Draws every label at its placed box (`boxes`, with whether it needs a leader line from its
/// marker's rim), in the order of `keys` (series, point, text) and `items` (anchor, marker
/// radius, text size); returns their boxes.
#[allow(clippy::type_complexity)]
fn draw_labels(
    area: &Area<'_>,
    boxes: Vec<([i32; 4], bool)>,
    keys: Vec<(usize, usize, String)>,
    items: &[((i32, i32), i32, (i32, i32))],
    style: &TextStyle<'_>,
) -> Result<Vec<LabelBox>, PlotError> {
    let mut labels = Vec::with_capacity(boxes.len());
    for ((b, leader), ((si, pi, text), item)) in boxes.into_iter().zip(keys.into_iter().zip(items))
    {
        let anchor = item.0;
        if leader {
            // From the marker's rim to the nearest point of the box.
            let nx = anchor.0.clamp(b[0], b[0] + b[2]);
            let ny = anchor.1.clamp(b[1], b[1] + b[3]);
            let (dx, dy) = (f64::from(nx - anchor.0), f64::from(ny - anchor.1));
            let len = dx.hypot(dy).max(1.0);
            let r = f64::from(item.1 + 1);
            let start = (
                anchor.0 + (dx / len * r).round() as i32,
                anchor.1 + (dy / len * r).round() as i32,
            );
            area.draw(&PathElement::new(
                vec![start, (nx, ny)],
                RGBColor(120, 120, 120),
            ))
            .map_err(draw_err)?;
        }
        area.draw(&Text::new(text.clone(), (b[0], b[1]), style.clone()))
            .map_err(draw_err)?;
        labels.push(LabelBox {
            series: si,
            point: pi,
            text,
            rect: b,
            anchor,
            leader,
        });
    }
    Ok(labels)
}

/// The box (left, top, width, height) of the pixel ranges `xs`, `ys` relative to `base`.
fn pixel_box(xs: std::ops::Range<i32>, ys: std::ops::Range<i32>, base: (i32, i32)) -> [i32; 4] {
    [
        xs.start - base.0,
        ys.start - base.1,
        xs.end - xs.start,
        ys.end - ys.start,
    ]
}

impl ScatterChart {
    /// An empty chart with a title and default settings.
    pub fn new(title: impl Into<String>) -> Self {
        ScatterChart {
            title: title.into(),
            x_label: String::new(),
            y_label: String::new(),
            log_x: false,
            log_y: false,
            series: Vec::new(),
            legend: LegendPosition::default(),
        }
    }

    /// Colour series `i` is drawn with.
    pub fn color_of(&self, i: usize) -> Rgb {
        self.series[i].color.unwrap_or_else(|| palette(i))
    }

    /// Checks the data without drawing: at least one series, every series non-empty, every
    /// coordinate finite (and positive on a log axis), labels empty or one per point, marker
    /// sizes 1–50 px.
    pub(crate) fn validate(&self) -> Result<(), PlotError> {
        if self.series.is_empty() {
            return Err(PlotError::Empty("scatter chart without series".into()));
        }
        for s in &self.series {
            check_points(&s.name, &s.points, [self.log_x, self.log_y])?;
            if !s.labels.is_empty() && s.labels.len() != s.points.len() {
                return Err(PlotError::Invalid(format!(
                    "series `{}`: {} labels for {} points",
                    s.name,
                    s.labels.len(),
                    s.points.len()
                )));
            }
            if !(1..=50).contains(&s.size) {
                return Err(PlotError::Invalid(format!(
                    "series `{}`: marker size {} outside 1..=50 px",
                    s.name, s.size
                )));
            }
        }
        Ok(())
    }

    /// Where the point labels land in a `width` × `height` picture, and the boxes they avoid
    /// (drawn into a scratch buffer exactly as [`ScatterChart::render_png`] draws).
    pub fn layout(&self, width: u32, height: u32) -> Result<ScatterLayout, PlotError> {
        self.validate()?;
        super::check_size(width, height)?;
        super::ensure_font()?;
        let mut buf = vec![255u8; width as usize * height as usize * 3];
        let root = BitMapBackend::with_buffer(&mut buf, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(draw_err)?;
        let l = self.draw(&root)?;
        Ok(l)
    }

    /// Renders a `width` × `height` PNG and returns its bytes.
    pub fn render_png(&self, width: u32, height: u32) -> Result<Vec<u8>, PlotError> {
        render_row(&[Panel::Scatter(self)], width, height)
    }

    /// Renders a `width` × `height` PNG and writes it atomically to `path`.
    pub fn write_png(&self, path: &Path, width: u32, height: u32) -> Result<(), PlotError> {
        write_row_png(path, &[Panel::Scatter(self)], width, height)
    }

    /// Padded data bounds over all series (validated data only).
    fn bounds(&self) -> ((f64, f64), (f64, f64)) {
        let (xb, yb) = point_bounds(self.series.iter().flat_map(|s| &s.points));
        let (x0, mut x1) = padded(xb.0, xb.1, self.log_x);
        // Point labels are drawn to the right of their points: room for the rightmost ones
        // (about a sixth of the width on a linear axis).
        if !self.log_x && self.series.iter().any(|s| !s.labels.is_empty()) {
            x1 += 0.2 * (x1 - x0);
        }
        ((x0, x1), padded(yb.0, yb.1, self.log_y))
    }

    /// Draws into `area`; the data must have passed [`ScatterChart::validate`]. Returns where
    /// the labels landed.
    pub(crate) fn draw(&self, area: &Area<'_>) -> Result<ScatterLayout, PlotError> {
        let ((x0, x1), (y0, y1)) = self.bounds();
        match (self.log_x, self.log_y) {
            (false, false) => self.draw_with(area, x0..x1, y0..y1),
            (true, false) => self.draw_with(area, (x0..x1).log_scale(), y0..y1),
            (false, true) => self.draw_with(area, x0..x1, (y0..y1).log_scale()),
            (true, true) => self.draw_with(area, (x0..x1).log_scale(), (y0..y1).log_scale()),
        }
    }

    /// Every marker's box in the area's pixels (`to_px`: data to pixels).
    fn marker_boxes(&self, to_px: &dyn Fn((f64, f64)) -> (i32, i32)) -> Vec<[i32; 4]> {
        let mut markers = Vec::new();
        for s in &self.series {
            let r = s.size as i32;
            for &p in &s.points {
                let (x, y) = to_px(p);
                markers.push([x - r, y - r, 2 * r + 1, 2 * r + 1]);
            }
        }
        markers
    }

    /// The labels to place: each non-empty label's anchor, marker radius and text size in
    /// `style`, and its (series, point, text).
    #[allow(clippy::type_complexity)]
    fn label_items(
        &self,
        area: &Area<'_>,
        to_px: &dyn Fn((f64, f64)) -> (i32, i32),
        style: &TextStyle<'_>,
    ) -> Result<(Vec<LabelItem>, Vec<(usize, usize, String)>), PlotError> {
        let mut items = Vec::new();
        let mut keys = Vec::new();
        for (si, s) in self.series.iter().enumerate() {
            for (pi, (&p, l)) in s.points.iter().zip(&s.labels).enumerate() {
                if l.is_empty() {
                    continue;
                }
                let (w, h) = area.estimate_text_size(l, style).map_err(draw_err)?;
                items.push((to_px(p), s.size as i32, (w as i32, h as i32)));
                keys.push((si, pi, l.clone()));
            }
        }
        Ok((items, keys))
    }

    fn draw_with<X, Y>(&self, area: &Area<'_>, xr: X, yr: Y) -> Result<ScatterLayout, PlotError>
    where
        X: AsRangedCoord<Value = f64>,
        X::CoordDescType: ValueFormatter<f64>,
        Y: AsRangedCoord<Value = f64>,
        Y::CoordDescType: ValueFormatter<f64>,
    {
        let mut chart = frame(area, &self.title, 20, 45, xr, yr)?;
        let mut mesh = chart.configure_mesh();
        // As for log axes of line charts: no crowded light lines; and labels at 1, 2 and 5 times
        // a power of ten only (plotters puts a key point at every integer multiple of the
        // decade, whose labels overlap once the axis spans more than a decade).
        let ticks = |v: &f64| log_tick(*v);
        if self.log_x {
            mesh.x_max_light_lines(0).x_label_formatter(&ticks);
        }
        if self.log_y {
            mesh.y_max_light_lines(0).y_label_formatter(&ticks);
        }
        draw_mesh(&mut mesh, &self.x_label, &self.y_label, 14)?;
        for (i, s) in self.series.iter().enumerate() {
            let [r, g, b] = self.color_of(i);
            let colour = RGBColor(r, g, b);
            let size = s.size as i32;
            let legend = self.legend != LegendPosition::Hidden;
            let name = s.name.as_str();
            let pts = s.points.iter().copied();
            // One arm per marker: each element type is concrete, so plotters draws it directly.
            // The legend shows the marker at most 7 px in radius.
            let l = size.min(7);
            match s.marker {
                Marker::Disc => {
                    let a = chart
                        .draw_series(pts.map(|p| Circle::new(p, size, colour.filled())))
                        .map_err(draw_err)?;
                    if legend {
                        a.label(name)
                            .legend(move |(x, y)| Circle::new((x + 10, y), l, colour.filled()));
                    }
                }
                Marker::Ring => {
                    let a = chart
                        .draw_series(pts.map(|p| Circle::new(p, size, colour.stroke_width(2))))
                        .map_err(draw_err)?;
                    if legend {
                        a.label(name).legend(move |(x, y)| {
                            Circle::new((x + 10, y), l, colour.stroke_width(2))
                        });
                    }
                }
                Marker::Square => {
                    let a = chart
                        .draw_series(pts.map(|p| {
                            EmptyElement::at(p)
                                + Rectangle::new([(-size, -size), (size, size)], colour.filled())
                        }))
                        .map_err(draw_err)?;
                    if legend {
                        a.label(name).legend(move |(x, y)| {
                            Rectangle::new(
                                [(x + 10 - l, y - l), (x + 10 + l, y + l)],
                                colour.filled(),
                            )
                        });
                    }
                }
                Marker::Cross => {
                    let cross = move |c: (i32, i32), h: i32| {
                        [
                            PathElement::new(
                                vec![(c.0 - h, c.1 - h), (c.0 + h, c.1 + h)],
                                colour.stroke_width(2),
                            ),
                            PathElement::new(
                                vec![(c.0 - h, c.1 + h), (c.0 + h, c.1 - h)],
                                colour.stroke_width(2),
                            ),
                        ]
                    };
                    let a = chart
                        .draw_series(pts.map(|p| {
                            let [u, v] = cross((0, 0), size);
                            EmptyElement::at(p) + u + v
                        }))
                        .map_err(draw_err)?;
                    if legend {
                        a.label(name).legend(move |(x, y)| {
                            let [u, v] = cross((x + 10, y), l);
                            EmptyElement::at((0, 0)) + u + v
                        });
                    }
                }
            }
        }
        // Labels last, over every series, placed where they collide with nothing.
        let base = area.get_base_pixel();
        let to_px = |p: (f64, f64)| {
            let (x, y) = chart.backend_coord(&p);
            (x - base.0, y - base.1)
        };
        let markers = self.marker_boxes(&to_px);
        let (xs, ys) = chart.plotting_area().get_pixel_range();
        let plot = pixel_box(xs, ys, base);
        let style = ("sans-serif", 13).into_font().color(&BLACK);
        let legend = self.legend_box(area, plot)?;
        let (items, keys) = self.label_items(area, &to_px, &style)?;
        let boxes = place_labels(&items, &markers, legend, plot);
        let labels = draw_labels(area, boxes, keys, &items, &style)?;
        draw_legend(&mut chart, self.legend)?;
        Ok(ScatterLayout {
            labels,
            markers,
            legend,
            plot,
        })
    }

    /// The legend's box as plotters places it (estimated: 5 px from the plot's corner, one
    /// row of the text's height + 8 px per series, the marker area 30 px, 5 px padding), with 4
    /// px to spare; `None` when hidden.
    fn legend_box(&self, area: &Area<'_>, plot: [i32; 4]) -> Result<Option<[i32; 4]>, PlotError> {
        if self.legend == LegendPosition::Hidden {
            return Ok(None);
        }
        let font = ("sans-serif", 13).into_font().color(&BLACK);
        let mut w = 0;
        let mut h = 0;
        for s in &self.series {
            let (tw, th) = area.estimate_text_size(&s.name, &font).map_err(draw_err)?;
            w = w.max(tw as i32);
            h += th as i32 + 8;
        }
        let (bw, bh) = (w + 30 + 10 + 8, h + 10 + 8);
        let (l, r) = (plot[0] + 1, plot[0] + plot[2] - 1 - bw);
        let (t, b) = (plot[1] + 1, plot[1] + plot[3] - 1 - bh);
        let (x, y) = match self.legend {
            LegendPosition::UpperLeft => (l, t),
            LegendPosition::LowerRight => (r, b),
            LegendPosition::LowerLeft => (l, b),
            _ => (r, t),
        };
        Ok(Some([x, y, bw, bh]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chart(points: Vec<(f64, f64)>) -> ScatterChart {
        let mut c = ScatterChart::new("t");
        c.series.push(ScatterSeries::new("a", points));
        c
    }

    #[test]
    fn bad_points_are_named() {
        let c = chart(vec![(0.0, 1.0), (f64::NAN, 1.0)]);
        assert!(matches!(
            c.validate(),
            Err(PlotError::NonFinite { index: 1, .. })
        ));
        let mut c = chart(vec![(1.0, 1.0), (0.0, 2.0)]);
        assert!(c.validate().is_ok());
        c.log_x = true;
        assert!(matches!(
            c.validate(),
            Err(PlotError::NonPositive { index: 1, .. })
        ));
    }

    #[test]
    fn label_count_and_marker_size_are_checked() {
        let mut c = chart(vec![(0.0, 1.0), (1.0, 2.0)]);
        c.series[0].labels = vec!["1".into()];
        assert!(matches!(c.validate(), Err(PlotError::Invalid(_))));
        c.series[0].labels = vec!["1".into(), String::new()];
        assert!(c.validate().is_ok());
        c.series[0].size = 0;
        assert!(matches!(c.validate(), Err(PlotError::Invalid(_))));
        assert!(matches!(
            ScatterChart::new("x").validate(),
            Err(PlotError::Empty(_))
        ));
        assert!(matches!(chart(vec![]).validate(), Err(PlotError::Empty(_))));
    }

    #[test]
    fn every_marker_renders_on_every_axis_kind() {
        for (lx, ly) in [(false, false), (true, false), (false, true), (true, true)] {
            let mut c = ScatterChart::new("markers");
            c.log_x = lx;
            c.log_y = ly;
            for (k, m) in [Marker::Disc, Marker::Ring, Marker::Square, Marker::Cross]
                .into_iter()
                .enumerate()
            {
                let mut s = ScatterSeries::new(format!("{m:?}"), vec![(1.0 + k as f64, 2.0)]);
                s.marker = m;
                s.labels = vec![format!("{k}")];
                c.series.push(s);
            }
            let png = c.render_png(400, 300).unwrap();
            assert_eq!(&png[1..4], b"PNG");
        }
    }

    #[test]
    fn log_axis_labels_only_one_two_five() {
        assert_eq!(log_tick(1.0), "1");
        assert_eq!(log_tick(0.5), "0.5");
        assert_eq!(log_tick(20.0), "20");
        assert_eq!(log_tick(3.0), "");
        assert_eq!(log_tick(200_000.0), "2e5");
        assert_eq!(log_tick(1e6), "1e6");
        assert_eq!(log_tick(0.999_999_999_9 * 1e3), "1000");
        assert_eq!(log_tick(0.0), "");
    }
}
