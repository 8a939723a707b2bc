//! Line charts: several named series of (x, y) points, optional log-scale y axis, axis labels,
//! title, legend, optional point markers (e.g. where a level of a coarse-to-fine schedule
//! starts).

use super::axes::{draw_mesh, frame};
use super::{check_points, draw_err, padded, palette, point_bounds, render_row, write_row_png};
use super::{Area, Panel};
use super::{PlotError, Rgb};
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::prelude::*;
use std::path::Path;

/// One named polyline of a [`LineChart`].
#[derive(Debug, Clone)]
pub struct LineSeries {
    /// Legend entry; also names the series in errors.
    pub name: String,
    /// Points in drawing order (x need not be increasing).
    pub points: Vec<(f64, f64)>,
    /// Line colour; `None` takes [`super::palette`] of the series' position in the chart.
    pub color: Option<Rgb>,
    /// Dashed instead of solid line. Default false.
    pub dashed: bool,
    /// Indices into `points` drawn as filled circles in the series colour. Default none; an
    /// index past the last point is [`PlotError::Invalid`].
    pub markers: Vec<usize>,
}

impl LineSeries {
    /// A solid series in the default colour, without markers.
    pub fn new(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        LineSeries {
            name: name.into(),
            points,
            color: None,
            dashed: false,
            markers: Vec::new(),
        }
    }
}

/// Where the legend goes inside the plotting area.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LegendPosition {
    /// Top right corner (the default: convergence curves fall towards the bottom right, the
    /// first iterations sit top left).
    #[default]
    UpperRight,
    /// Top left corner.
    UpperLeft,
    /// Bottom right corner.
    LowerRight,
    /// Bottom left corner.
    LowerLeft,
    /// No legend.
    Hidden,
}

/// Draws the series legend of `chart` at `position` (nothing for [`LegendPosition::Hidden`]):
/// 13 px labels on a white box at 85 % opacity with a black border, shared by every chart kind.
pub(crate) fn draw_legend<'a, DB, CT>(
    chart: &mut ChartContext<'a, DB, CT>,
    position: LegendPosition,
) -> Result<(), PlotError>
where
    DB: DrawingBackend + 'a,
    CT: plotters::coord::CoordTranslate,
{
    let position = match position {
        LegendPosition::UpperRight => SeriesLabelPosition::UpperRight,
        LegendPosition::UpperLeft => SeriesLabelPosition::UpperLeft,
        LegendPosition::LowerRight => SeriesLabelPosition::LowerRight,
        LegendPosition::LowerLeft => SeriesLabelPosition::LowerLeft,
        LegendPosition::Hidden => return Ok(()),
    };
    chart
        .configure_series_labels()
        .position(position)
        .label_font(("sans-serif", 13))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(draw_err)
}

/// A line chart; build it with [`LineChart::new`], push [`LineSeries`], then
/// [`LineChart::write_png`] (or [`LineChart::render_png`] for the bytes).
#[derive(Debug, Clone)]
pub struct LineChart {
    /// Title above the plot. Default empty (no title).
    pub title: String,
    /// Label of the x axis. Default empty.
    pub x_label: String,
    /// Label of the y axis. Default empty.
    pub y_label: String,
    /// Logarithmic y axis; every y must then be > 0. Default false.
    pub log_y: bool,
    /// Series, drawn in order (later ones on top).
    pub series: Vec<LineSeries>,
    /// Legend placement. Default [`LegendPosition::UpperRight`].
    pub legend: LegendPosition,
    /// Line width in pixels. Default 2.
    pub line_width: u32,
}

impl LineChart {
    /// An empty chart with a title and default settings.
    pub fn new(title: impl Into<String>) -> Self {
        LineChart {
            title: title.into(),
            x_label: String::new(),
            y_label: String::new(),
            log_y: false,
            series: Vec::new(),
            legend: LegendPosition::default(),
            line_width: 2,
        }
    }

    /// Colour series `i` is drawn with.
    pub fn color_of(&self, i: usize) -> Rgb {
        self.series[i].color.unwrap_or_else(|| palette(i))
    }

    /// Checks the data without drawing: at least one series, every series non-empty, every
    /// coordinate finite, every y positive on a log axis, marker indices in range.
    pub(crate) fn validate(&self) -> Result<(), PlotError> {
        if self.series.is_empty() {
            return Err(PlotError::Empty("line chart without series".into()));
        }
        for s in &self.series {
            check_points(&s.name, &s.points, [false, self.log_y])?;
            if let Some(&m) = s.markers.iter().find(|&&m| m >= s.points.len()) {
                return Err(PlotError::Invalid(format!(
                    "series `{}`: marker index {m} but only {} points",
                    s.name,
                    s.points.len()
                )));
            }
        }
        Ok(())
    }

    /// Renders a `width` × `height` PNG and returns its bytes.
    pub fn render_png(&self, width: u32, height: u32) -> Result<Vec<u8>, PlotError> {
        render_row(&[Panel::Line(self)], width, height)
    }

    /// Renders a `width` × `height` PNG and writes it atomically to `path`.
    pub fn write_png(&self, path: &Path, width: u32, height: u32) -> Result<(), PlotError> {
        write_row_png(path, &[Panel::Line(self)], width, height)
    }

    /// Data bounds over all series (validated data only).
    fn bounds(&self) -> ((f64, f64), (f64, f64)) {
        let (xb, yb) = point_bounds(self.series.iter().flat_map(|s| &s.points));
        (padded(xb.0, xb.1, false), padded(yb.0, yb.1, self.log_y))
    }

    /// Draws into `area`; the data must have passed [`LineChart::validate`].
    pub(crate) fn draw(&self, area: &Area<'_>) -> Result<(), PlotError> {
        let ((x0, x1), (y0, y1)) = self.bounds();
        if self.log_y {
            self.draw_with(area, x0..x1, (y0..y1).log_scale())
        } else {
            self.draw_with(area, x0..x1, y0..y1)
        }
    }

    fn draw_with<Y>(
        &self,
        area: &Area<'_>,
        xr: std::ops::Range<f64>,
        yr: Y,
    ) -> Result<(), PlotError>
    where
        Y: AsRangedCoord<Value = f64>,
        Y::CoordDescType: ValueFormatter<f64>,
    {
        let mut chart = frame(area, &self.title, 22, 45, xr, yr)?;
        let mut mesh = chart.configure_mesh();
        if self.log_y {
            // plotters puts light lines between log decades by linear subdivision of each
            // label interval, which crowds them into a grey band; the decade labels suffice.
            mesh.y_max_light_lines(0);
        }
        draw_mesh(&mut mesh, &self.x_label, &self.y_label, 14)?;
        let w = self.line_width.max(1);
        for (i, s) in self.series.iter().enumerate() {
            let [r, g, b] = self.color_of(i);
            let style = RGBColor(r, g, b).stroke_width(w);
            let pts = s.points.iter().copied();
            let anno = if s.dashed {
                chart
                    .draw_series(DashedLineSeries::new(pts, 8, 5, style))
                    .map_err(draw_err)?
            } else {
                chart
                    .draw_series(plotters::series::LineSeries::new(pts, style))
                    .map_err(draw_err)?
            };
            if self.legend != LegendPosition::Hidden {
                let dashed = s.dashed;
                anno.label(s.name.as_str()).legend(move |(x, y)| {
                    // Two dashes for a dashed series, one solid stroke otherwise.
                    let (a, b) = if dashed { (9, 13) } else { (22, 0) };
                    EmptyElement::at((x, y))
                        + PathElement::new(vec![(0, 0), (a, 0)], style)
                        + PathElement::new(vec![(b, 0), (22, 0)], style)
                });
            }
            chart
                .draw_series(
                    s.markers
                        .iter()
                        .map(|&m| Circle::new(s.points[m], w + 2, style.filled())),
                )
                .map_err(draw_err)?;
        }
        draw_legend(&mut chart, self.legend)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plot::assert_non_finite_at;

    fn chart(points: Vec<(f64, f64)>) -> LineChart {
        let mut c = LineChart::new("t");
        c.series.push(LineSeries::new("a", points));
        c
    }

    #[test]
    fn nan_is_named_with_series_and_index() {
        let c = chart(vec![(0.0, 1.0), (1.0, f64::NAN)]);
        assert_non_finite_at(c.render_png(400, 300), "a", 1);
    }

    #[test]
    fn infinite_x_is_refused() {
        let c = chart(vec![(f64::INFINITY, 1.0)]);
        assert!(matches!(
            c.validate(),
            Err(PlotError::NonFinite { index: 0, .. })
        ));
    }

    #[test]
    fn zero_on_a_log_axis_is_refused_but_fine_on_a_linear_one() {
        let mut c = chart(vec![(0.0, 1.0), (1.0, 0.0)]);
        assert!(c.validate().is_ok());
        c.log_y = true;
        assert!(matches!(
            c.validate(),
            Err(PlotError::NonPositive { index: 1, .. })
        ));
    }

    #[test]
    fn empty_chart_and_empty_series_are_refused() {
        assert!(matches!(
            LineChart::new("x").validate(),
            Err(PlotError::Empty(_))
        ));
        assert!(matches!(chart(vec![]).validate(), Err(PlotError::Empty(_))));
    }

    #[test]
    fn marker_out_of_range_is_refused() {
        let mut c = chart(vec![(0.0, 1.0)]);
        c.series[0].markers = vec![1];
        assert!(matches!(c.validate(), Err(PlotError::Invalid(_))));
    }

    #[test]
    fn a_single_point_renders() {
        let mut c = chart(vec![(3.0, 3.0)]);
        c.log_y = true;
        c.series[0].markers = vec![0];
        let png = c.render_png(300, 200).unwrap();
        assert_eq!(&png[1..4], b"PNG");
    }
}
