//! Histograms and grouped bar charts: one value per bin (or category) for each of several named
//! series, drawn side by side within each bin ([`BarLayout::Grouped`]) or on top of each other,
//! translucent with solid outlines ([`BarLayout::Overlaid`]).
//!
//! Bins are either numeric, given by their edges (e.g. min-angle histograms in degrees: the x
//! axis is the value axis), or named categories (e.g. one per ablation combination).

use super::axes::{draw_mesh, frame};
use super::line::{draw_legend, LegendPosition};
use super::{draw_err, finite, padded, palette, render_row, write_row_png, Area, Panel};
use super::{PlotError, Rgb};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::FontTransform;
use std::path::Path;

/// One named set of bar heights, one per bin, of a [`BarChart`].
#[derive(Debug, Clone)]
pub struct BarSeries {
    /// Legend entry; also names the series in errors.
    pub name: String,
    /// Bar heights, one per bin or category (counts, fractions, energies, ...).
    pub values: Vec<f64>,
    /// Bar colour; `None` takes [`super::palette`] of the series' position in the chart.
    pub color: Option<Rgb>,
}

/// How the series of one bin are arranged.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum BarLayout {
    /// Side by side: each bin is split into one narrower bar per series (the default; exact
    /// heights stay readable for any number of series).
    #[default]
    Grouped,
    /// Full-width bars on top of each other, filled translucent with a solid outline, so
    /// that the shapes of two or three distributions can be compared directly.
    Overlaid,
}

/// The bins of a [`BarChart`].
#[derive(Debug, Clone)]
pub enum Bins {
    /// Numeric bins by their edges (strictly increasing, finite; one more edge than values).
    Edges(Vec<f64>),
    /// Named categories, one per value, at x = 0, 1, 2, ... with their names as tick labels.
    Categories(Vec<String>),
}

impl Bins {
    fn len(&self) -> usize {
        match self {
            Bins::Edges(e) => e.len().saturating_sub(1),
            Bins::Categories(c) => c.len(),
        }
    }

    /// The x interval of bin `i`.
    fn span(&self, i: usize) -> (f64, f64) {
        match self {
            Bins::Edges(e) => (e[i], e[i + 1]),
            Bins::Categories(_) => (i as f64 - 0.5, i as f64 + 0.5),
        }
    }
}

/// A histogram or grouped bar chart; build it with [`BarChart::histogram`] or
/// [`BarChart::categories`], adjust the public fields, then [`BarChart::write_png`].
#[derive(Debug, Clone)]
pub struct BarChart {
    /// Title above the plot. Default empty (no title).
    pub title: String,
    /// Label of the x axis. Default empty.
    pub x_label: String,
    /// Label of the y axis. Default empty.
    pub y_label: String,
    /// The bins shared by all series.
    pub bins: Bins,
    /// Series, one bar per bin each.
    pub series: Vec<BarSeries>,
    /// Arrangement of the series within a bin. Default [`BarLayout::Grouped`].
    pub layout: BarLayout,
    /// Legend placement. Default [`LegendPosition::UpperRight`].
    pub legend: LegendPosition,
}

fn to_series(series: &[(&str, &[f64])]) -> Vec<BarSeries> {
    series
        .iter()
        .map(|&(name, values)| BarSeries {
            name: name.to_string(),
            values: values.to_vec(),
            color: None,
        })
        .collect()
}

impl BarChart {
    /// A histogram over numeric bins: `edges` (n + 1 strictly increasing values, e.g. degrees)
    /// and series `(name, values)` with n values each (counts or fractions, see
    /// [`bin_counts`]). Default layout [`BarLayout::Grouped`]; inputs are checked when drawing
    /// (or by `BarChart::validate`).
    pub fn histogram(title: impl Into<String>, edges: &[f64], series: &[(&str, &[f64])]) -> Self {
        Self::with_bins(title, Bins::Edges(edges.to_vec()), series)
    }

    /// A bar chart over named categories: series `(name, values)` with one value per category.
    pub fn categories(
        title: impl Into<String>,
        categories: &[&str],
        series: &[(&str, &[f64])],
    ) -> Self {
        let c = categories.iter().map(|s| s.to_string()).collect();
        Self::with_bins(title, Bins::Categories(c), series)
    }

    fn with_bins(title: impl Into<String>, bins: Bins, series: &[(&str, &[f64])]) -> Self {
        BarChart {
            title: title.into(),
            x_label: String::new(),
            y_label: String::new(),
            bins,
            series: to_series(series),
            layout: BarLayout::default(),
            legend: LegendPosition::default(),
        }
    }

    /// Colour series `i` is drawn with.
    pub fn color_of(&self, i: usize) -> Rgb {
        self.series[i].color.unwrap_or_else(|| palette(i))
    }

    /// Checks the data without drawing: at least one bin and one series, edges finite and
    /// strictly increasing, one value per bin in every series, every value finite.
    pub(crate) fn validate(&self) -> Result<(), PlotError> {
        if let Bins::Edges(e) = &self.bins {
            for (i, &x) in e.iter().enumerate() {
                finite("bin edges", i, x)?;
            }
            if let Some(i) = e.windows(2).position(|w| w[0] >= w[1]) {
                return Err(PlotError::Invalid(format!(
                    "bin edges must increase strictly: edge {i} = {} >= edge {} = {}",
                    e[i],
                    i + 1,
                    e[i + 1]
                )));
            }
        }
        let n = self.bins.len();
        if n == 0 {
            return Err(PlotError::Empty("bar chart without bins".into()));
        }
        if self.series.is_empty() {
            return Err(PlotError::Empty("bar chart without series".into()));
        }
        for s in &self.series {
            if s.values.len() != n {
                return Err(PlotError::Invalid(format!(
                    "series `{}` has {} values for {n} bins",
                    s.name,
                    s.values.len()
                )));
            }
            for (i, &v) in s.values.iter().enumerate() {
                finite(&s.name, i, v)?;
            }
        }
        Ok(())
    }

    /// Renders a `width` × `height` PNG and returns its bytes.
    pub fn render_png(&self, width: u32, height: u32) -> Result<Vec<u8>, PlotError> {
        render_row(&[Panel::Bars(self)], width, height)
    }

    /// Renders a `width` × `height` PNG and writes it atomically to `path`.
    pub fn write_png(&self, path: &Path, width: u32, height: u32) -> Result<(), PlotError> {
        write_row_png(path, &[Panel::Bars(self)], width, height)
    }

    /// Draws into `area`; the data must have passed [`BarChart::validate`].
    pub(crate) fn draw(&self, area: &Area<'_>) -> Result<(), PlotError> {
        let n = self.bins.len();
        let (x0, x1) = (self.bins.span(0).0, self.bins.span(n - 1).1);
        let vals = self.series.iter().flat_map(|s| &s.values);
        let lo = vals.clone().fold(0.0f64, |a, &v| a.min(v));
        let hi = vals.fold(0.0f64, |a, &v| a.max(v));
        let (mut y0, mut y1) = padded(lo, hi, false);
        // Bars grow from 0: no margin below a non-negative axis.
        if lo >= 0.0 {
            y0 = 0.0;
        }
        if hi <= 0.0 {
            y1 = 0.0_f64.max(y1);
        }

        // Room above the highest bar for the legend box.
        if self.legend != LegendPosition::Hidden && hi > 0.0 {
            y1 = y1.max(1.2 * hi);
        }
        // Category names that do not fit under their bar are written vertically, with a label
        // area tall enough for the longest one (DejaVu Sans at 13 px: at most ~8 px a character,
        // ~7 on average).
        let (x_area, rotate, n_labels) = match &self.bins {
            Bins::Categories(c) => {
                let longest = c.iter().map(|s| s.chars().count()).max().unwrap_or(0) as u32;
                let slot = area.dim_in_pixel().0 / (n as u32 + 1);
                if longest * 8 > slot {
                    let cap = area.dim_in_pixel().1 * 2 / 5;
                    ((longest * 7 + 20).min(cap), true, n)
                } else {
                    (45, false, n)
                }
            }
            Bins::Edges(_) => (45, false, n + 1),
        };
        let mut chart = frame(area, &self.title, 22, x_area, x0..x1, y0..y1)?;
        let categories: Option<&Vec<String>> = match &self.bins {
            // Rotated names are drawn below, by hand: plotters centres a rotated tick label on
            // the tick along the text direction, so half of it would land inside the plot.
            Bins::Categories(c) if !rotate => Some(c),
            _ => None,
        };
        let fmt_x = |x: &f64| match categories {
            Some(c) => {
                let k = x.round();
                if (x - k).abs() < 1e-6 && k >= 0.0 && (k as usize) < c.len() {
                    c[k as usize].clone()
                } else {
                    String::new()
                }
            }
            None if rotate => String::new(),
            None => format!("{}", (x * 1e6).round() / 1e6),
        };
        let mut mesh = chart.configure_mesh();
        mesh.disable_x_mesh()
            .x_labels(n_labels.min(40))
            .x_label_formatter(&fmt_x);
        draw_mesh(&mut mesh, &self.x_label, &self.y_label, 13)?;
        if let (true, Bins::Categories(c)) = (rotate, &self.bins) {
            let base = area.get_base_pixel();
            // Text starts just below the axis and runs downwards, centred on the category.
            let style = ("sans-serif", 13)
                .into_font()
                .transform(FontTransform::Rotate90)
                .into_text_style(area)
                .pos(Pos::new(HPos::Left, VPos::Center));
            for (i, name) in c.iter().enumerate() {
                let (px, py) = chart.backend_coord(&(i as f64, y0));
                let at = (px - base.0, py - base.1 + 6);
                area.draw(&Text::new(name.as_str(), at, &style))
                    .map_err(draw_err)?;
            }
        }

        let k = self.series.len() as f64;
        for (j, s) in self.series.iter().enumerate() {
            let [r, g, b] = self.color_of(j);
            let colour = RGBColor(r, g, b);
            let rects = s.values.iter().enumerate().map(move |(i, &v)| {
                let (a, b) = self.bins.span(i);
                let w = b - a;
                let (l, r) = match self.layout {
                    BarLayout::Grouped => {
                        let sub = 0.8 * w / k;
                        let l = a + 0.1 * w + j as f64 * sub;
                        (l, l + sub)
                    }
                    BarLayout::Overlaid => (a + 0.05 * w, b - 0.05 * w),
                };
                (l, r, v)
            });
            let fill = match self.layout {
                BarLayout::Grouped => colour.filled(),
                BarLayout::Overlaid => colour.mix(0.3).filled(),
            };
            let anno = chart
                .draw_series(
                    rects
                        .clone()
                        .map(|(l, r, v)| Rectangle::new([(l, 0.0), (r, v)], fill)),
                )
                .map_err(draw_err)?;
            if self.legend != LegendPosition::Hidden {
                anno.label(s.name.as_str()).legend(move |(x, y)| {
                    Rectangle::new([(x, y - 6), (x + 16, y + 6)], colour.filled())
                });
            }
            if self.layout == BarLayout::Overlaid {
                // The outline keeps every distribution visible where translucent fills overlap.
                chart
                    .draw_series(rects.map(|(l, r, v)| {
                        Rectangle::new([(l, 0.0), (r, v)], colour.stroke_width(2))
                    }))
                    .map_err(draw_err)?;
            }
        }
        draw_legend(&mut chart, self.legend)
    }
}

/// Counts `samples` per bin of `edges` (bin i is `[e_i, e_{i+1})`, the last one also holds its
/// right edge); samples outside `[e_0, e_n]` are not counted. With `fractions`, counts are
/// divided by the number of samples (all of them, so fractions sum to less than 1 when some fall
/// outside). A non-finite sample or edge is [`PlotError::NonFinite`] (series `samples` /
/// `bin edges`), edges that do not increase strictly are [`PlotError::Invalid`], no edges or no
/// samples [`PlotError::Empty`].
pub fn bin_counts(samples: &[f64], edges: &[f64], fractions: bool) -> Result<Vec<f64>, PlotError> {
    if edges.len() < 2 {
        return Err(PlotError::Empty("fewer than two bin edges".into()));
    }
    if samples.is_empty() {
        return Err(PlotError::Empty("no samples to bin".into()));
    }
    // Reuse the chart's edge checks.
    let probe = BarChart::histogram("", edges, &[("", &vec![0.0; edges.len() - 1])]);
    probe.validate()?;
    let n = edges.len() - 1;
    let mut counts = vec![0.0; n];
    for (i, &v) in samples.iter().enumerate() {
        finite("samples", i, v)?;
        if v < edges[0] || v > edges[n] {
            continue;
        }
        // First edge greater than v, minus one; v == e_n goes to the last bin.
        let b = edges
            .partition_point(|&e| e <= v)
            .saturating_sub(1)
            .min(n - 1);
        counts[b] += 1.0;
    }
    if fractions {
        let total = samples.len() as f64;
        counts.iter_mut().for_each(|c| *c /= total);
    }
    Ok(counts)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plot::assert_non_finite_at;

    #[test]
    fn counts_follow_half_open_bins_and_keep_the_last_edge() {
        let edges = [0.0, 10.0, 20.0, 30.0];
        let c = bin_counts(&[0.0, 9.99, 10.0, 25.0, 30.0, -1.0, 31.0], &edges, false).unwrap();
        assert_eq!(c, vec![2.0, 1.0, 2.0]);
        let f = bin_counts(&[0.0, 15.0, 15.0, 99.0], &edges, true).unwrap();
        assert_eq!(f, vec![0.25, 0.5, 0.0]);
    }

    #[test]
    fn bad_samples_and_edges_are_errors() {
        assert!(matches!(
            bin_counts(&[1.0, f64::NAN], &[0.0, 2.0], false),
            Err(PlotError::NonFinite { index: 1, .. })
        ));
        assert!(matches!(
            bin_counts(&[1.0], &[0.0, 2.0, 2.0], false),
            Err(PlotError::Invalid(_))
        ));
        assert!(matches!(
            bin_counts(&[1.0], &[0.0], false),
            Err(PlotError::Empty(_))
        ));
        assert!(matches!(
            bin_counts(&[], &[0.0, 1.0], false),
            Err(PlotError::Empty(_))
        ));
    }

    #[test]
    fn mismatched_lengths_are_refused() {
        let c = BarChart::histogram("h", &[0.0, 1.0, 2.0], &[("a", &[1.0])]);
        assert!(matches!(c.validate(), Err(PlotError::Invalid(_))));
        let c = BarChart::categories("c", &["x", "y"], &[("a", &[1.0, 2.0, 3.0])]);
        assert!(matches!(c.validate(), Err(PlotError::Invalid(_))));
    }

    #[test]
    fn nan_value_is_named() {
        let c = BarChart::categories(
            "c",
            &["x", "y"],
            &[("ok", &[1.0, 2.0]), ("bad", &[1.0, f64::NAN])],
        );
        assert_non_finite_at(c.render_png(400, 300), "bad", 1);
    }

    #[test]
    fn empty_inputs_are_refused() {
        let c = BarChart::histogram("h", &[], &[("a", &[])]);
        assert!(matches!(c.validate(), Err(PlotError::Empty(_))));
        let c = BarChart::categories("c", &["x"], &[]);
        assert!(matches!(c.validate(), Err(PlotError::Empty(_))));
    }

    #[test]
    fn all_zero_and_negative_values_render() {
        let c = BarChart::categories("c", &["x", "y"], &[("a", &[0.0, 0.0])]);
        assert!(c.render_png(300, 200).is_ok());
        let c = BarChart::categories("c", &["x", "y"], &[("a", &[-1.0, 2.0])]);
        assert!(c.render_png(300, 200).is_ok());
    }
}
