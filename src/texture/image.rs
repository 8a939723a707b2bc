//! A plain 8-bit RGB image with bilinear texture sampling (its PNG codec: `texture::png`, with the
//! `pictures` feature).

use super::TextureError;

/// Largest accepted width or height, so that a corrupt header cannot request gigabytes.
pub(crate) const MAX_DIMENSION: u32 = 1 << 15;

/// An 8-bit RGB image: `rgb` holds `width × height × 3` bytes, row-major from the top row,
/// 3 bytes (R, G, B) per pixel. Plain data, so later stages can compose images freely; every
/// function that reads `rgb` checks its length first.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Image {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Pixels, row-major from the top, 3 bytes each.
    pub rgb: Vec<u8>,
}

impl Image {
    /// A `width × height` image filled with `color`; error for a zero dimension or one above
    /// `MAX_DIMENSION`.
    pub(crate) fn new(width: u32, height: u32, color: [u8; 3]) -> Result<Self, TextureError> {
        check_size(width, height)?;
        let n = width as usize * height as usize;
        let mut rgb = Vec::with_capacity(3 * n);
        for _ in 0..n {
            rgb.extend_from_slice(&color);
        }
        Ok(Image { width, height, rgb })
    }

    /// Pixel (x, y), x from the left, y from the top; `None` outside the image.
    #[inline]
    pub fn get(&self, x: u32, y: u32) -> Option<[u8; 3]> {
        if x >= self.width || y >= self.height {
            return None;
        }
        let i = 3 * (y as usize * self.width as usize + x as usize);
        self.rgb.get(i..i + 3).map(|p| [p[0], p[1], p[2]])
    }

    /// Sets pixel (x, y); ignored outside the image.
    #[inline]
    pub(crate) fn set(&mut self, x: u32, y: u32, c: [u8; 3]) {
        if x < self.width && y < self.height {
            let i = 3 * (y as usize * self.width as usize + x as usize);
            if let Some(p) = self.rgb.get_mut(i..i + 3) {
                p.copy_from_slice(&c);
            }
        }
    }

    /// Copies `src` into this image with its top-left corner at (x0, y0), clipped.
    #[cfg_attr(not(feature = "cli"), allow(dead_code))]
    pub(crate) fn blit(&mut self, src: &Image, x0: u32, y0: u32) {
        for y in 0..src.height {
            for x in 0..src.width {
                if let Some(c) = src.get(x, y) {
                    self.set(x0 + x, y0 + y, c);
                }
            }
        }
    }

    /// Bilinear sample at texture coordinates (u, v) in the OBJ convention (v = 0 at the bottom
    /// row, v = 1 at the top), texel centres at ((i + ½)/W, 1 − (j + ½)/H). u wraps around
    /// (period 1, the equirectangular seam is continuous), v is clamped to the edge rows.
    /// Returns channel values in [0, 255] as f64.
    pub fn sample_bilinear(&self, u: f64, v: f64) -> [f64; 3] {
        let (w, h) = (self.width as usize, self.height as usize);
        if w == 0 || h == 0 || self.rgb.len() != 3 * w * h || !u.is_finite() || !v.is_finite() {
            return [0.0; 3];
        }
        let x = u.rem_euclid(1.0) * w as f64 - 0.5;
        let y = ((1.0 - v) * h as f64 - 0.5).clamp(0.0, (h - 1) as f64);
        let x0f = x.floor();
        let fx = x - x0f;
        let x0 = (x0f as i64).rem_euclid(w as i64) as usize;
        let x1 = (x0 + 1) % w;
        let y0 = y.floor() as usize;
        let y1 = (y0 + 1).min(h - 1);
        let fy = y - y0 as f64;
        let px = |xx: usize, yy: usize, k: usize| f64::from(self.rgb[3 * (yy * w + xx) + k]);
        let mut out = [0.0; 3];
        for (k, o) in out.iter_mut().enumerate() {
            let top = px(x0, y0, k) * (1.0 - fx) + px(x1, y0, k) * fx;
            let bottom = px(x0, y1, k) * (1.0 - fx) + px(x1, y1, k) * fx;
            *o = top * (1.0 - fy) + bottom * fy;
        }
        out
    }
}

pub(super) fn check_size(width: u32, height: u32) -> Result<(), TextureError> {
    if width == 0 || height == 0 || width > MAX_DIMENSION || height > MAX_DIMENSION {
        return Err(TextureError::InvalidImage {
            width: u64::from(width),
            height: u64::from(height),
            message: format!("each dimension must be in 1..={MAX_DIMENSION}"),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bilinear_sampling_wraps_in_u_and_clamps_in_v() {
        let mut img = Image::new(4, 2, [0, 0, 0]).unwrap();
        img.set(0, 0, [255, 0, 0]);
        img.set(3, 0, [0, 0, 255]);
        img.set(1, 1, [10, 20, 30]);
        // Texel centre of (0, 0): u = 1/8, v = 3/4.
        assert_eq!(img.sample_bilinear(0.125, 0.75), [255.0, 0.0, 0.0]);
        // Half-way between texel 3 and texel 0 of the top row, across the seam u = 0 ≡ 1.
        let s = img.sample_bilinear(1.0, 0.75);
        assert_eq!(s, [127.5, 0.0, 127.5]);
        assert_eq!(img.sample_bilinear(0.0, 0.75), s);
        // v is clamped above the top texel centre.
        assert_eq!(img.sample_bilinear(0.125, 1.0), [255.0, 0.0, 0.0]);
        assert!(Image::new(0, 3, [0; 3]).is_err());
    }
}
