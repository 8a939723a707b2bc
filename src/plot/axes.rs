//! The frame shared by the line, scatter and bar charts: caption, margin and label areas of the
//! chart, and the look of its grid, tick labels and axis descriptions.

use super::{draw_err, Area, PlotError};
use plotters::chart::MeshStyle;
use plotters::coord::ranged1d::{AsRangedCoord, Ranged, ValueFormatter};
use plotters::prelude::*;

/// A chart drawn into an [`Area`], with its two axes.
pub(crate) type Chart<'a, 'b, X, Y> = ChartContext<'a, BitMapBackend<'b>, Cartesian2d<X, Y>>;

/// Builds the chart of `xr` × `yr` on `area`: `title` above it in sans-serif at `caption_px`
/// pixels, a 12 px margin, an x label area `x_area` px tall and a 70 px wide y label area.
pub(crate) fn frame<'a, 'b, X: AsRangedCoord, Y: AsRangedCoord>(
    area: &'a Area<'b>,
    title: &str,
    caption_px: i32,
    x_area: u32,
    xr: X,
    yr: Y,
) -> Result<Chart<'a, 'b, X::CoordDescType, Y::CoordDescType>, PlotError> {
    ChartBuilder::on(area)
        .caption(title, ("sans-serif", caption_px))
        .margin(12)
        .x_label_area_size(x_area)
        .y_label_area_size(70)
        .build_cartesian_2d(xr, yr)
        .map_err(draw_err)
}

/// Draws the grid and axes configured in `mesh` in the common style: axis descriptions
/// `x_desc` / `y_desc` in 16 px, x tick labels in `x_label_px` and y tick labels in 14 px
/// sans-serif, light grid lines RGB(235, 235, 235), bold ones RGB(205, 205, 205). Settings
/// made on `mesh` before (log axes, label formatters, hidden lines) are kept.
pub(crate) fn draw_mesh<X, Y>(
    mesh: &mut MeshStyle<'_, '_, X, Y, BitMapBackend<'_>>,
    x_desc: &str,
    y_desc: &str,
    x_label_px: i32,
) -> Result<(), PlotError>
where
    X: Ranged + ValueFormatter<<X as Ranged>::ValueType>,
    Y: Ranged + ValueFormatter<<Y as Ranged>::ValueType>,
{
    mesh.x_desc(x_desc)
        .y_desc(y_desc)
        .x_label_style(("sans-serif", x_label_px))
        .y_label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 16))
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(205, 205, 205))
        .draw()
        .map_err(draw_err)
}
