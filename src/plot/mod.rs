//! Charts as PNG files: line charts (`mod@line`), histograms / grouped bar charts (`bars`) and
//! scatter charts (`scatter`),
//! drawn with `plotters` into an in-memory RGB buffer, encoded with `png` and written with
//! [`write_atomic`], so a reader never sees a half-written picture.
//!
//! Text uses DejaVu Sans embedded in the binary (the `dejavu` crate), registered once as the
//! `sans-serif` family of plotters' `ab_glyph` text backend: no system font, fontconfig or
//! font-kit is needed, and a chart renders the same on every machine.
//!
//! Every input is validated before drawing: empty data, non-finite numbers (named with their
//! series and index), non-positive values on a log axis and inconsistent input are [`PlotError`]s,
//! never panics.

mod axes;
pub(crate) mod bars;
pub(crate) mod heatmap;
pub(crate) mod line;
pub(crate) mod scatter;

pub use bars::{bin_counts, BarChart, BarLayout, BarSeries, Bins};
pub(crate) use heatmap::HeatMap;
pub use line::{LegendPosition, LineChart, LineSeries};
pub use scatter::{LabelBox, Marker, ScatterChart, ScatterLayout, ScatterSeries};

use crate::io::atomic::write_atomic;
use crate::io::IoError;
use plotters::prelude::*;
use plotters::style::{register_font, FontStyle};
use std::path::Path;
use std::sync::OnceLock;
use thiserror::Error;

/// Smallest accepted image side, pixels: below it axes, labels and legend cannot fit.
pub(crate) const MIN_SIDE: u32 = 160;
/// Largest accepted image side, pixels (bounds the RGB buffer to 16384² × 3 bytes).
pub(crate) const MAX_SIDE: u32 = 16384;

/// Errors of the plotting module.
#[derive(Debug, Error)]
pub enum PlotError {
    /// Nothing to draw: no series, a series without points, or no bins (which one is said).
    #[error("nothing to plot: {0}")]
    Empty(String),
    /// A coordinate or value is NaN or infinite.
    #[error("series `{series}`, point {index}: non-finite value {value}")]
    NonFinite {
        /// Name of the series.
        series: String,
        /// Index of the point (or bin) in the series.
        index: usize,
        /// The offending value.
        value: f64,
    },
    /// A value is zero or negative on a logarithmic axis.
    #[error("series `{series}`, point {index}: value {value} is not positive on a log axis")]
    NonPositive {
        /// Name of the series.
        series: String,
        /// Index of the point (or bin) in the series.
        index: usize,
        /// The offending value.
        value: f64,
    },
    /// Inconsistent input, said in the message: bin edges not finite and strictly increasing,
    /// a series whose length does not match the bins, a marker index past the last point.
    #[error("invalid input: {0}")]
    Invalid(String),
    /// The requested image size is outside `MIN_SIDE`..=`MAX_SIDE`.
    #[error("image size {width}x{height} outside {MIN_SIDE}..={MAX_SIDE} pixels per side")]
    Size {
        /// Requested width.
        width: u32,
        /// Requested height.
        height: u32,
    },
    /// The embedded font could not be registered or plotters failed while drawing.
    #[error("drawing: {0}")]
    Draw(String),
    /// PNG encoding failed.
    #[error("encoding PNG: {0}")]
    Encode(String),
    /// Writing the file failed.
    #[error(transparent)]
    Io(#[from] IoError),
}

/// An RGB colour, 8 bits per channel.
pub(crate) type Rgb = [u8; 3];

/// Default series colours (the Tableau 10 palette, chosen to stay distinct side by side), used in
/// order and cycled when there are more series; see [`palette`].
pub(crate) const PALETTE: [Rgb; 10] = [
    [31, 119, 180],
    [255, 127, 14],
    [44, 160, 44],
    [214, 39, 40],
    [148, 103, 189],
    [140, 86, 75],
    [227, 119, 194],
    [127, 127, 127],
    [188, 189, 34],
    [23, 190, 207],
];

/// Colour of series number `i` when none is given: `PALETTE`, cycled.
pub fn palette(i: usize) -> Rgb {
    PALETTE[i % PALETTE.len()]
}

/// One panel of a figure made of several charts side by side (see `render_row`).
#[derive(Debug, Clone, Copy)]
pub(crate) enum Panel<'a> {
    /// A line chart.
    Line(&'a LineChart),
    /// A histogram / bar chart.
    Bars(&'a BarChart),
    /// A scatter chart.
    Scatter(&'a ScatterChart),
}

/// The drawing area every chart draws into.
pub(crate) type Area<'b> = DrawingArea<BitMapBackend<'b>, plotters::coord::Shift>;

/// Registers the embedded DejaVu Sans once per process as the `sans-serif` family (regular and
/// bold). The outcome is cached: a failure is reported by every later call as well.
pub(crate) fn ensure_font() -> Result<(), PlotError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular()).is_ok()
            && register_font("sans-serif", FontStyle::Bold, dejavu::sans::bold()).is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(PlotError::Draw(
            "embedded DejaVu Sans font was rejected".into(),
        ))
    }
}

/// Turns any plotters error into [`PlotError::Draw`].
pub(crate) fn draw_err<E: std::fmt::Display>(e: E) -> PlotError {
    PlotError::Draw(e.to_string())
}

/// Checks that `value` is finite, naming the series and index otherwise.
pub(crate) fn finite(series: &str, index: usize, value: f64) -> Result<f64, PlotError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(PlotError::NonFinite {
            series: series.to_string(),
            index,
            value,
        })
    }
}

/// Checks the points of series `name`: at least one, every coordinate finite and, on a log
/// axis (`log` = [x, y]), positive. Coordinates are checked point by point, x before y.
pub(crate) fn check_points(
    name: &str,
    points: &[(f64, f64)],
    log: [bool; 2],
) -> Result<(), PlotError> {
    if points.is_empty() {
        return Err(PlotError::Empty(format!("series `{name}` has no points")));
    }
    for (i, &(x, y)) in points.iter().enumerate() {
        finite(name, i, x)?;
        finite(name, i, y)?;
        for (log, v) in log.into_iter().zip([x, y]) {
            if log && v <= 0.0 {
                return Err(PlotError::NonPositive {
                    series: name.to_string(),
                    index: i,
                    value: v,
                });
            }
        }
    }
    Ok(())
}

/// Smallest and largest x and y over `points`, as `((x_min, x_max), (y_min, y_max))`
/// (infinite bounds for no points).
pub(crate) fn point_bounds<'a>(
    points: impl Iterator<Item = &'a (f64, f64)>,
) -> ((f64, f64), (f64, f64)) {
    let mut xb = (f64::INFINITY, f64::NEG_INFINITY);
    let mut yb = xb;
    for &(x, y) in points {
        xb = (xb.0.min(x), xb.1.max(x));
        yb = (yb.0.min(y), yb.1.max(y));
    }
    (xb, yb)
}

pub(crate) fn check_size(width: u32, height: u32) -> Result<(), PlotError> {
    let ok = |s| (MIN_SIDE..=MAX_SIDE).contains(&s);
    if ok(width) && ok(height) {
        Ok(())
    } else {
        Err(PlotError::Size { width, height })
    }
}

/// A range `[lo, hi]` widened so that plotters never sees an empty one (a single value or a
/// constant series), with a 5 % margin on a linear axis and a factor on a log axis.
pub(crate) fn padded(lo: f64, hi: f64, log: bool) -> (f64, f64) {
    if log {
        let (lo, hi) = if hi / lo < 1.0 + 1e-9 {
            (lo / 2.0, hi * 2.0)
        } else {
            (lo, hi)
        };
        let f = (hi / lo).powf(0.05);
        (lo / f, hi * f)
    } else {
        let (lo, hi) = if hi - lo <= 1e-12 * hi.abs().max(lo.abs()).max(1e-300) {
            (lo - 0.5 * lo.abs().max(1.0), hi + 0.5 * hi.abs().max(1.0))
        } else {
            (lo, hi)
        };
        let m = 0.05 * (hi - lo);
        (lo - m, hi + m)
    }
}

/// Renders panels side by side (equal widths) into one `width` × `height` RGB image and returns
/// it PNG-encoded. All panels are validated before anything is drawn.
pub(crate) fn render_row(
    panels: &[Panel<'_>],
    width: u32,
    height: u32,
) -> Result<Vec<u8>, PlotError> {
    if panels.is_empty() {
        return Err(PlotError::Empty("no panels".into()));
    }
    check_size(width, height)?;
    for p in panels {
        match p {
            Panel::Line(c) => c.validate()?,
            Panel::Bars(c) => c.validate()?,
            Panel::Scatter(c) => c.validate()?,
        }
    }
    ensure_font()?;
    let mut buf = vec![255u8; width as usize * height as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(draw_err)?;
        let areas = root.split_evenly((1, panels.len()));
        for (p, area) in panels.iter().zip(&areas) {
            match p {
                Panel::Line(c) => c.draw(area)?,
                Panel::Bars(c) => c.draw(area)?,
                Panel::Scatter(c) => {
                    c.draw(area)?;
                }
            }
        }
        root.present().map_err(draw_err)?;
    }
    encode_png(&buf, width, height)
}

/// Renders panels side by side (see [`render_row`]) and writes the PNG atomically to `path`.
pub(crate) fn write_row_png(
    path: &Path,
    panels: &[Panel<'_>],
    width: u32,
    height: u32,
) -> Result<(), PlotError> {
    write_png_bytes(path, &render_row(panels, width, height)?)
}

/// Encodes an 8-bit RGB buffer drawn by a chart and writes it atomically to `path`.
pub(crate) fn write_png_buffer(
    path: &Path,
    rgb: &[u8],
    width: u32,
    height: u32,
) -> Result<(), PlotError> {
    write_png_bytes(path, &encode_png(rgb, width, height)?)
}

/// Writes encoded PNG bytes atomically to `path`.
fn write_png_bytes(path: &Path, png: &[u8]) -> Result<(), PlotError> {
    write_atomic(path, |w| std::io::Write::write_all(w, png))?;
    Ok(())
}

/// Encodes an 8-bit RGB buffer as PNG bytes.
fn encode_png(rgb: &[u8], width: u32, height: u32) -> Result<Vec<u8>, PlotError> {
    let enc_err = |e: png::EncodingError| PlotError::Encode(e.to_string());
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, width, height);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut writer = enc.write_header().map_err(enc_err)?;
        writer.write_image_data(rgb).map_err(enc_err)?;
        writer.finish().map_err(enc_err)?;
    }
    Ok(out)
}

/// Asserts that a render failed with [`PlotError::NonFinite`] at point `index` of `series`.
#[cfg(test)]
pub(crate) fn assert_non_finite_at(r: Result<Vec<u8>, PlotError>, series: &str, index: usize) {
    match r {
        Err(PlotError::NonFinite {
            series: s,
            index: i,
            ..
        }) => assert_eq!((s.as_str(), i), (series, index)),
        other => panic!("{other:?}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn padded_ranges_are_never_empty() {
        for (lo, hi, log) in [
            (1.0, 1.0, false),
            (0.0, 0.0, false),
            (-3.0, -3.0, false),
            (2.0, 2.0, true),
            (1e-12, 1e-12, true),
        ] {
            let (a, b) = padded(lo, hi, log);
            assert!(a < lo && b > hi, "{lo} {hi} {log}: {a} {b}");
            if log {
                assert!(a > 0.0);
            }
        }
        let (a, b) = padded(0.0, 10.0, false);
        assert!((a + 0.5).abs() < 1e-12 && (b - 10.5).abs() < 1e-12);
    }

    #[test]
    fn sizes_outside_the_limits_are_refused() {
        assert!(matches!(
            check_size(MIN_SIDE - 1, 400),
            Err(PlotError::Size { .. })
        ));
        assert!(matches!(
            check_size(400, MAX_SIDE + 1),
            Err(PlotError::Size { .. })
        ));
        assert!(check_size(MIN_SIDE, MAX_SIDE).is_ok());
    }

    #[test]
    fn no_panels_is_an_error() {
        assert!(matches!(
            render_row(&[], 400, 300),
            Err(PlotError::Empty(_))
        ));
    }

    #[test]
    fn the_embedded_font_registers() {
        ensure_font().unwrap();
        // A second call takes the cached path.
        ensure_font().unwrap();
    }
}
