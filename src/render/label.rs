//! Text labels drawn into pictures (panel titles): glyphs of the embedded DejaVu Sans font
//! rasterized by ab_glyph with anti-aliasing, blended over the image.
//!
//! Written here rather than through the charts' plotters backend because the renderer owns its
//! RGB buffer ([`Image`]) and only needs one line of text per panel.

use crate::texture::Image;
use ab_glyph::{point, Font, FontRef, PxScale, ScaleFont};
use std::sync::OnceLock;

fn font() -> Option<&'static FontRef<'static>> {
    static FONT: OnceLock<Option<FontRef<'static>>> = OnceLock::new();
    FONT.get_or_init(|| FontRef::try_from_slice(dejavu::sans::regular()).ok())
        .as_ref()
}

/// Width in pixels of `text` at `size` pixels.
pub(crate) fn text_width(text: &str, size: f32) -> f32 {
    let Some(f) = font() else {
        return 0.0;
    };
    let sf = f.as_scaled(PxScale::from(size));
    let mut w = 0.0;
    let mut prev = None;
    for c in text.chars() {
        let id = f.glyph_id(c);
        if let Some(p) = prev {
            w += sf.kern(p, id);
        }
        w += sf.h_advance(id);
        prev = Some(id);
    }
    w
}

/// Draws `text` with its top-left corner at (`x`, `y`) pixels, `size` pixels tall, in `color`,
/// clipped to the image and to the rectangle `clip` (x, y, width, height). Returns the width
/// drawn. A missing glyph is drawn as the font's replacement box; nothing panics.
pub(crate) fn draw_text(
    img: &mut Image,
    text: &str,
    x: f32,
    y: f32,
    size: f32,
    color: [u8; 3],
    clip: [u32; 4],
) -> f32 {
    let Some(f) = font() else {
        return 0.0;
    };
    let scale = PxScale::from(size);
    let sf = f.as_scaled(scale);
    let baseline = y + sf.ascent();
    let mut pen = x;
    let mut prev = None;
    let (x0, y0) = (clip[0] as i64, clip[1] as i64);
    let (x1, y1) = (
        (clip[0] + clip[2]).min(img.width) as i64,
        (clip[1] + clip[3]).min(img.height) as i64,
    );
    for c in text.chars() {
        let id = f.glyph_id(c);
        if let Some(p) = prev {
            pen += sf.kern(p, id);
        }
        let glyph = id.with_scale_and_position(scale, point(pen, baseline));
        pen += sf.h_advance(id);
        prev = Some(id);
        let Some(outline) = f.outline_glyph(glyph) else {
            continue;
        };
        let b = outline.px_bounds();
        outline.draw(|gx, gy, coverage| {
            let px = b.min.x as i64 + i64::from(gx);
            let py = b.min.y as i64 + i64::from(gy);
            if px < x0 || py < y0 || px >= x1 || py >= y1 {
                return;
            }
            let a = coverage.clamp(0.0, 1.0);
            let (px, py) = (px as u32, py as u32);
            let Some(old) = img.get(px, py) else {
                return;
            };
            let mix = |o: u8, n: u8| (f32::from(o) * (1.0 - a) + f32::from(n) * a).round() as u8;
            img.set(
                px,
                py,
                [
                    mix(old[0], color[0]),
                    mix(old[1], color[1]),
                    mix(old[2], color[2]),
                ],
            );
        });
    }
    pen - x
}
