//! Scatter charts: several named series of (x, y) points drawn as markers, optional log scale on
//! either axis, optional short text labels next to points (e.g. the row numbers of a table), axis
//! labels, title, legend. Used for trade-off plots such as the Pareto fronts of `ablate`.

use super::axes::{draw_mesh, frame};
use super::line::{draw_legend, LegendPosition};
use super::{check_points, draw_err, padded, palette, point_bounds, render_row, write_row_png};
use super::{Area, Panel};
use super::{PlotError, Rgb};
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::prelude::*;
use std::path::Path;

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
    /// Text drawn to the upper right of each point: empty (no labels, the default) or one
    /// entry per point (an empty string skips that point); any other length is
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
    pub fn validate(&self) -> Result<(), PlotError> {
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

    /// Draws into `area`; the data must have passed [`ScatterChart::validate`].
    pub(crate) fn draw(&self, area: &Area<'_>) -> Result<(), PlotError> {
        let ((x0, x1), (y0, y1)) = self.bounds();
        match (self.log_x, self.log_y) {
            (false, false) => self.draw_with(area, x0..x1, y0..y1),
            (true, false) => self.draw_with(area, (x0..x1).log_scale(), y0..y1),
            (false, true) => self.draw_with(area, x0..x1, (y0..y1).log_scale()),
            (true, true) => self.draw_with(area, (x0..x1).log_scale(), (y0..y1).log_scale()),
        }
    }

    fn draw_with<X, Y>(&self, area: &Area<'_>, xr: X, yr: Y) -> Result<(), PlotError>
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
            if !s.labels.is_empty() {
                let style = ("sans-serif", 13).into_font().color(&BLACK);
                chart
                    .draw_series(
                        s.points
                            .iter()
                            .zip(&s.labels)
                            .filter(|(_, l)| !l.is_empty())
                            .map(|(&p, l)| {
                                EmptyElement::at(p)
                                    + Text::new(l.clone(), (size + 2, -(size + 14)), style.clone())
                            }),
                    )
                    .map_err(draw_err)?;
            }
        }
        draw_legend(&mut chart, self.legend)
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
