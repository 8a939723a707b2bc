//! Heat maps of square matrices with labelled rows and columns (e.g. a distance matrix), with a
//! colour bar. Colours from a perceptually ordered sequential map (the 9-step "viridis"
//! control points, linearly interpolated), dark for small values, so a block structure of
//! close shapes stands out.

use super::{draw_err, ensure_font, finite, write_png_buffer, PlotError, Rgb};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;

/// Control points of the viridis colour map at 0, 1/8, …, 1.
const VIRIDIS: [Rgb; 9] = [
    [68, 1, 84],
    [71, 44, 122],
    [59, 81, 139],
    [44, 113, 142],
    [33, 144, 141],
    [39, 173, 129],
    [92, 200, 99],
    [170, 220, 50],
    [253, 231, 37],
];

/// The colour of `t` in [0, 1] (clamped) on the viridis map.
pub(crate) fn viridis(t: f64) -> Rgb {
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = t * (VIRIDIS.len() - 1) as f64;
    let i = (x.floor() as usize).min(VIRIDIS.len() - 2);
    let f = x - i as f64;
    let (a, b) = (VIRIDIS[i], VIRIDIS[i + 1]);
    [0, 1, 2].map(|k| (f64::from(a[k]) + f * (f64::from(b[k]) - f64::from(a[k]))).round() as u8)
}

/// Room above the cells for the title and the column numbers, pixels.
const TOP: i32 = 48;

/// A labelled `k × k` matrix drawn as coloured cells.
#[derive(Debug, Clone)]
pub(crate) struct HeatMap {
    /// Title above the map.
    pub title: String,
    /// One label per row (and column), in order.
    pub labels: Vec<String>,
    /// The values, row-major, `labels.len()` squared.
    pub values: Vec<Vec<f64>>,
    /// Name of the value under the colour bar (e.g. "Kendall ρ").
    pub value_label: String,
    /// Write each value in its cell (readable up to about 12 × 12). Default: when k ≤ 12.
    pub annotate: bool,
}

impl HeatMap {
    /// A heat map of `values` with `labels`.
    pub(crate) fn new(
        title: impl Into<String>,
        labels: Vec<String>,
        values: Vec<Vec<f64>>,
    ) -> Self {
        let annotate = labels.len() <= 12;
        HeatMap {
            title: title.into(),
            labels,
            values,
            value_label: String::new(),
            annotate,
        }
    }

    /// Checks the data: a non-empty square matrix matching the labels, every value finite.
    pub(crate) fn validate(&self) -> Result<(), PlotError> {
        let k = self.labels.len();
        if k == 0 {
            return Err(PlotError::Empty("heat map without rows".into()));
        }
        if self.values.len() != k || self.values.iter().any(|r| r.len() != k) {
            return Err(PlotError::Invalid(format!(
                "heat map: {k} labels but a {}-row matrix with rows of {:?} values",
                self.values.len(),
                self.values.iter().map(Vec::len).collect::<Vec<_>>()
            )));
        }
        for (i, r) in self.values.iter().enumerate() {
            for (j, &v) in r.iter().enumerate() {
                finite(&format!("row {i}"), j, v)?;
            }
        }
        Ok(())
    }

    /// Writes a PNG about `size` pixels wide (plus room for the colour bar), atomically.
    pub(crate) fn write_png(&self, path: &Path, size: u32) -> Result<(), PlotError> {
        self.validate()?;
        ensure_font()?;
        let (cell, margin) = self.layout(size);
        let k = self.labels.len() as u32;
        let width = (margin + cell * k as i32) as u32 + 150;
        let height = (TOP + cell * k as i32) as u32 + 40;
        super::check_size(width.max(super::MIN_SIDE), height.max(super::MIN_SIDE))?;
        let (width, height) = (width.max(super::MIN_SIDE), height.max(super::MIN_SIDE));
        let mut buf = vec![255u8; width as usize * height as usize * 3];
        {
            let root = BitMapBackend::with_buffer(&mut buf, (width, height)).into_drawing_area();
            root.fill(&WHITE).map_err(draw_err)?;
            self.draw(&root, size)?;
            root.present().map_err(draw_err)?;
        }
        write_png_buffer(path, &buf, width, height)
    }

    /// Label font size, cell side and left margin for a map about `size` pixels wide.
    fn layout(&self, size: u32) -> (i32, i32) {
        let k = self.labels.len();
        let longest = self
            .labels
            .iter()
            .map(|l| l.chars().count())
            .max()
            .unwrap_or(1);
        let font = self.font(size);
        let margin = (longest as i32 * font * 6 / 10 + 12).min(size as i32 / 3);
        let cell = ((size as i32 - margin - TOP - 10) / k as i32).max(2);
        (cell, margin)
    }

    fn font(&self, size: u32) -> i32 {
        (((size as usize) / (2 * self.labels.len() + 4)).clamp(9, 16)) as i32
    }

    fn draw(
        &self,
        root: &DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>,
        size: u32,
    ) -> Result<(), PlotError> {
        let k = self.labels.len();
        let (lo, hi) = self
            .values
            .iter()
            .flatten()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
        let span = if hi > lo { hi - lo } else { 1.0 };
        let font = self.font(size);
        let (cell, margin) = self.layout(size);
        let (x0, y0) = (margin, TOP);
        let title_style = ("sans-serif", 20).into_font().color(&BLACK);
        root.draw(&Text::new(self.title.clone(), (x0, 10), title_style))
            .map_err(draw_err)?;
        for (i, row) in self.values.iter().enumerate() {
            for (j, &v) in row.iter().enumerate() {
                let [r, g, b] = viridis((v - lo) / span);
                let (cx, cy) = (x0 + j as i32 * cell, y0 + i as i32 * cell);
                root.draw(&Rectangle::new(
                    [(cx, cy), (cx + cell, cy + cell)],
                    RGBColor(r, g, b).filled(),
                ))
                .map_err(draw_err)?;
                if self.annotate && cell >= 24 {
                    let light = (v - lo) / span < 0.6;
                    let color = if light { WHITE } else { BLACK };
                    let style = ("sans-serif", (cell / 3).clamp(8, 14))
                        .into_font()
                        .color(&color)
                        .pos(Pos::new(HPos::Center, VPos::Center));
                    root.draw(&Text::new(
                        format!("{v:.3}"),
                        (cx + cell / 2, cy + cell / 2),
                        style,
                    ))
                    .map_err(draw_err)?;
                }
            }
        }
        let label_style = ("sans-serif", font).into_font().color(&BLACK);
        for (i, l) in self.labels.iter().enumerate() {
            let y = y0 + i as i32 * cell + cell / 2;
            root.draw(&Text::new(
                l.clone(),
                (x0 - 6, y),
                label_style.pos(Pos::new(HPos::Right, VPos::Center)),
            ))
            .map_err(draw_err)?;
        }
        // Column labels: the row index (names are on the left), to stay readable at any k.
        for j in 0..k {
            if cell >= font {
                root.draw(&Text::new(
                    format!("{}", j + 1),
                    (x0 + j as i32 * cell + cell / 2, y0 - 4),
                    label_style.pos(Pos::new(HPos::Center, VPos::Bottom)),
                ))
                .map_err(draw_err)?;
            }
        }
        // Colour bar.
        let (bx, bw, bh) = (x0 + k as i32 * cell + 30, 20, k as i32 * cell);
        for s in 0..bh {
            let t = 1.0 - f64::from(s) / f64::from(bh.max(1));
            let [r, g, b] = viridis(t);
            root.draw(&Rectangle::new(
                [(bx, y0 + s), (bx + bw, y0 + s + 1)],
                RGBColor(r, g, b).filled(),
            ))
            .map_err(draw_err)?;
        }
        let small = ("sans-serif", 13).into_font().color(&BLACK);
        for (t, y) in [(hi, y0), (0.5 * (lo + hi), y0 + bh / 2), (lo, y0 + bh)] {
            root.draw(&Text::new(
                format!("{t:.3}"),
                (bx + bw + 6, y),
                small.pos(Pos::new(HPos::Left, VPos::Center)),
            ))
            .map_err(draw_err)?;
        }
        if !self.value_label.is_empty() {
            root.draw(&Text::new(
                self.value_label.clone(),
                (bx, y0 + bh + 8),
                small.pos(Pos::new(HPos::Left, VPos::Top)),
            ))
            .map_err(draw_err)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn viridis_ends_and_clamps() {
        assert_eq!(viridis(0.0), VIRIDIS[0]);
        assert_eq!(viridis(1.0), VIRIDIS[8]);
        assert_eq!(viridis(-3.0), VIRIDIS[0]);
        assert_eq!(viridis(f64::NAN), VIRIDIS[0]);
        assert_eq!(viridis(0.5), VIRIDIS[4]);
    }

    #[test]
    fn bad_matrices_are_errors() {
        let h = HeatMap::new("t", vec!["a".into(), "b".into()], vec![vec![0.0, 1.0]]);
        assert!(matches!(h.validate(), Err(PlotError::Invalid(_))));
        let h = HeatMap::new("t", vec!["a".into()], vec![vec![f64::NAN]]);
        assert!(matches!(h.validate(), Err(PlotError::NonFinite { .. })));
    }
}
