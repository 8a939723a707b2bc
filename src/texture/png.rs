//! The PNG codec of [`Image`] (the `pictures` feature): reading any colour type and bit depth,
//! writing 8-bit RGB, atomically.

use std::io::Write;
use std::path::Path;

use super::image::{check_size, Image};
use super::TextureError;
use crate::io::atomic::write_atomic;
use crate::io::IoError;

impl Image {
    /// The pixel buffer has `3·W·H` bytes and the size is in range.
    fn check(&self) -> Result<(), TextureError> {
        check_size(self.width, self.height)?;
        if self.rgb.len() != 3 * self.width as usize * self.height as usize {
            return Err(TextureError::InvalidImage {
                width: u64::from(self.width),
                height: u64::from(self.height),
                message: format!("pixel buffer has {} bytes, expected 3·W·H", self.rgb.len()),
            });
        }
        Ok(())
    }

    /// Reads a PNG of any colour type and bit depth (palette and grey expanded, 16-bit reduced
    /// to 8, alpha dropped: composited over nothing, i.e. ignored).
    pub fn read_png(path: &Path) -> Result<Self, TextureError> {
        let bytes = std::fs::read(path).map_err(|e| IoError::Io {
            path: path.to_path_buf(),
            error: e,
        })?;
        Self::decode_png(path, &bytes)
    }

    /// Decodes PNG bytes held in memory; `path` is only used in error messages.
    pub(crate) fn decode_png(path: &Path, bytes: &[u8]) -> Result<Self, TextureError> {
        let png_err = |e: png::DecodingError| TextureError::Png {
            path: path.to_path_buf(),
            message: crate::io::one_line(&e.to_string()),
        };
        let mut decoder = png::Decoder::new(std::io::Cursor::new(bytes));
        decoder.set_transformations(png::Transformations::normalize_to_color8());
        let mut reader = decoder.read_info().map_err(png_err)?;
        let (width, height) = reader.info().size();
        check_size(width, height).map_err(|e| TextureError::Png {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        let size = reader
            .output_buffer_size()
            .ok_or_else(|| TextureError::Png {
                path: path.to_path_buf(),
                message: "image too large".to_string(),
            })?;
        let mut buf = vec![0u8; size];
        let info = reader.next_frame(&mut buf).map_err(png_err)?;
        let channels = match info.color_type {
            png::ColorType::Grayscale => 1,
            png::ColorType::GrayscaleAlpha => 2,
            png::ColorType::Rgb => 3,
            png::ColorType::Rgba => 4,
            png::ColorType::Indexed => {
                return Err(TextureError::Png {
                    path: path.to_path_buf(),
                    message: "palette not expanded".to_string(),
                })
            }
        };
        let n = width as usize * height as usize;
        let line = info.line_size;
        let mut rgb = Vec::with_capacity(3 * n);
        for row in 0..height as usize {
            let Some(src) = buf.get(row * line..row * line + width as usize * channels) else {
                return Err(TextureError::Png {
                    path: path.to_path_buf(),
                    message: "truncated image data".to_string(),
                });
            };
            for px in src.chunks_exact(channels) {
                if channels < 3 {
                    rgb.extend_from_slice(&[px[0], px[0], px[0]]);
                } else {
                    rgb.extend_from_slice(&px[..3]);
                }
            }
        }
        Ok(Image { width, height, rgb })
    }

    /// Encodes the image as an 8-bit RGB PNG into `w`.
    pub(crate) fn encode_png<W: Write>(&self, w: W) -> Result<(), TextureError> {
        self.check()?;
        let enc_err =
            |e: png::EncodingError| std::io::Error::other(crate::io::one_line(&e.to_string()));
        let run = || -> std::io::Result<()> {
            let mut enc = png::Encoder::new(w, self.width, self.height);
            enc.set_color(png::ColorType::Rgb);
            enc.set_depth(png::BitDepth::Eight);
            let mut writer = enc.write_header().map_err(enc_err)?;
            writer.write_image_data(&self.rgb).map_err(enc_err)?;
            writer.finish().map_err(enc_err)
        };
        run().map_err(|e| TextureError::Png {
            path: "<memory>".into(),
            message: e.to_string(),
        })
    }

    /// Writes the image as an 8-bit RGB PNG, atomically ([`write_atomic`]).
    pub fn write_png(&self, path: &Path) -> Result<(), TextureError> {
        self.check()?;
        write_atomic(path, |w| {
            self.encode_png(w)
                .map_err(|e| std::io::Error::other(e.to_string()))
        })?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn png_round_trip_and_rejections() {
        // Every pixel distinct, so a swapped row, column or channel shows.
        let mut img = Image::new(5, 3, [0, 0, 0]).unwrap();
        for (i, p) in img.rgb.iter_mut().enumerate() {
            *p = (17 * i) as u8;
        }
        let mut bytes = Vec::new();
        img.encode_png(&mut bytes).unwrap();
        let back = Image::decode_png(Path::new("mem.png"), &bytes).unwrap();
        assert_eq!(back, img);
        assert!(Image::decode_png(Path::new("x.png"), b"not a png").is_err());
        let bad = Image {
            width: 2,
            height: 2,
            rgb: vec![0; 5],
        };
        assert!(bad.encode_png(Vec::new()).is_err());
    }
}
