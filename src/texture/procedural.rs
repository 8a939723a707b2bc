//! Procedural textures defined as functions of the unit-sphere point, and the [`Texture`] a
//! renderer samples (a procedural one analytically, an image bilinearly).
//!
//! Because the colours are functions of the sphere point, an image of any resolution is just
//! the function sampled at the texel centres ([`Procedural::image`]), and a renderer can sample
//! the exact function at each pixel instead of a discretized image.

use std::path::Path;

use super::image::Image;
use super::uv::{sphere_to_uv, uv_to_sphere};
use super::TextureError;

/// Light background of the latitude/longitude grid.
pub(crate) const GRID_BACKGROUND: [u8; 3] = [245, 245, 240];
/// Colour of ordinary grid lines.
pub(crate) const GRID_LINE: [u8; 3] = [90, 90, 90];
/// Colour of the equator (latitude 0).
pub(crate) const GRID_EQUATOR: [u8; 3] = [220, 40, 40];
/// Colour of the prime meridian (longitude 0, the +x half-plane, u = 1/2).
pub(crate) const GRID_PRIME_MERIDIAN: [u8; 3] = [30, 80, 220];
/// The two checkerboard colours (the square containing u = 0⁺, v = 0⁺ has the first).
pub(crate) const CHECKER_COLORS: [[u8; 3]; 2] = [[40, 60, 150], [240, 200, 80]];
/// Octant colours indexed by `(x ≥ 0) + 2 (y ≥ 0) + 4 (z ≥ 0)`.
pub const OCTANT_COLORS: [[u8; 3]; 8] = [
    [128, 0, 128],   // − − −  purple
    [0, 128, 128],   // + − −  teal
    [128, 128, 0],   // − + −  olive
    [0, 0, 200],     // + + −  blue
    [255, 140, 0],   // − − +  orange
    [0, 200, 0],     // + − +  green
    [255, 105, 180], // − + +  pink
    [220, 0, 0],     // + + +  red
];

/// A texture given as a function of the unit-sphere point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Procedural {
    /// `squares` × `squares`/2 equal squares in (u, v), alternating `CHECKER_COLORS`.
    Checkerboard {
        /// Squares along u (the full 360° of longitude); must be even and ≥ 2 (default 16).
        squares: u32,
    },
    /// Parallels and meridians every `spacing_deg` degrees (default 15), `half_width_deg` wide
    /// on each side in latitude resp. longitude degrees (default 0.5), on a light background;
    /// equator `GRID_EQUATOR`, prime meridian `GRID_PRIME_MERIDIAN`, others `GRID_LINE`.
    Latlong {
        /// Spacing of the lines in degrees.
        spacing_deg: f64,
        /// Half-width of a line in degrees.
        half_width_deg: f64,
    },
    /// The 8 [`OCTANT_COLORS`] by the signs of x, y, z (0 counts as positive).
    Octants,
}

impl Procedural {
    /// The default checkerboard (16 × 8 squares).
    pub(crate) const CHECKERBOARD: Procedural = Procedural::Checkerboard { squares: 16 };
    /// The default grid (every 15°, lines 1° wide).
    pub(crate) const LATLONG: Procedural = Procedural::Latlong {
        spacing_deg: 15.0,
        half_width_deg: 0.5,
    };

    /// The default texture of a name: `checkerboard`, `latlong` or `octants`.
    pub(crate) fn from_name(name: &str) -> Option<Self> {
        match name {
            "checkerboard" => Some(Self::CHECKERBOARD),
            "latlong" => Some(Self::LATLONG),
            "octants" => Some(Procedural::Octants),
            _ => None,
        }
    }

    /// The name accepted by `Procedural::from_name`.
    pub fn name(&self) -> &'static str {
        match self {
            Procedural::Checkerboard { .. } => "checkerboard",
            Procedural::Latlong { .. } => "latlong",
            Procedural::Octants => "octants",
        }
    }

    /// Colour at the sphere point `p` (only its direction matters).
    pub fn color(&self, p: [f64; 3]) -> [u8; 3] {
        match *self {
            Procedural::Octants => {
                let i = usize::from(p[0] >= 0.0)
                    + 2 * usize::from(p[1] >= 0.0)
                    + 4 * usize::from(p[2] >= 0.0);
                OCTANT_COLORS[i]
            }
            Procedural::Checkerboard { squares } => {
                let n = f64::from(squares.max(2));
                let [u, v] = sphere_to_uv(p);
                let i = (u * n).floor().clamp(0.0, n - 1.0) as u64;
                let j = (v * n / 2.0).floor().clamp(0.0, n / 2.0 - 1.0) as u64;
                CHECKER_COLORS[((i + j) % 2) as usize]
            }
            Procedural::Latlong {
                spacing_deg,
                half_width_deg,
            } => {
                let [u, v] = sphere_to_uv(p);
                let lon = u * 360.0 - 180.0;
                let lat = v * 180.0 - 90.0;
                // Distance in degrees to the nearest multiple of the spacing.
                let off = |a: f64| {
                    let r = a.rem_euclid(spacing_deg);
                    r.min(spacing_deg - r)
                };
                if lat.abs() <= half_width_deg {
                    GRID_EQUATOR
                } else if lon.abs() <= half_width_deg {
                    GRID_PRIME_MERIDIAN
                } else if off(lat) <= half_width_deg || off(lon) <= half_width_deg {
                    GRID_LINE
                } else {
                    GRID_BACKGROUND
                }
            }
        }
    }

    /// Colour at texture coordinates (u, v) (see [`uv_to_sphere`]).
    pub(crate) fn color_uv(&self, u: f64, v: f64) -> [u8; 3] {
        self.color(uv_to_sphere([u, v]))
    }

    /// The equirectangular `width × height` image: texel (i, j) (j from the top) is the colour
    /// at u = (i + ½)/W, v = 1 − (j + ½)/H.
    pub fn image(&self, width: u32, height: u32) -> Result<Image, TextureError> {
        let mut img = Image::new(width, height, [0; 3])?;
        for j in 0..height {
            let v = 1.0 - (f64::from(j) + 0.5) / f64::from(height);
            for i in 0..width {
                let u = (f64::from(i) + 0.5) / f64::from(width);
                img.set(i, j, self.color_uv(u, v));
            }
        }
        Ok(img)
    }
}

/// What a renderer samples at interpolated texture coordinates.
#[derive(Debug, Clone, PartialEq)]
pub enum Texture {
    /// An image, sampled bilinearly ([`Image::sample_bilinear`]).
    Image(Image),
    /// A procedural texture, evaluated exactly at the sphere point of (u, v).
    Procedural(Procedural),
}

impl Texture {
    /// Parses a texture argument: a procedural name (`Procedural::from_name`) or a path to a
    /// `.png` file, which is read.
    pub fn from_arg(arg: &str) -> Result<Self, TextureError> {
        if let Some(p) = Procedural::from_name(arg) {
            return Ok(Texture::Procedural(p));
        }
        let path = Path::new(arg);
        let is_png = path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("png"));
        if !is_png {
            return Err(TextureError::UnknownTexture(arg.to_string()));
        }
        #[cfg(feature = "pictures")]
        {
            Ok(Texture::Image(Image::read_png(path)?))
        }
        #[cfg(not(feature = "pictures"))]
        {
            Err(TextureError::Png {
                path: path.to_path_buf(),
                message: "reading a PNG texture needs the library's `pictures` feature".into(),
            })
        }
    }

    /// Colour at texture coordinates (u, v), channels in [0, 255].
    #[inline]
    #[cfg_attr(not(feature = "cli"), allow(dead_code))]
    pub(crate) fn sample(&self, u: f64, v: f64) -> [f64; 3] {
        match self {
            Texture::Image(img) => img.sample_bilinear(u, v),
            Texture::Procedural(p) => p.color_uv(u, v).map(f64::from),
        }
    }

    /// The texture as an image: itself, or the procedural one sampled at `resolution`.
    #[cfg_attr(not(feature = "cli"), allow(dead_code))]
    pub(crate) fn to_image(&self, resolution: (u32, u32)) -> Result<Image, TextureError> {
        match self {
            Texture::Image(img) => Ok(img.clone()),
            Texture::Procedural(p) => p.image(resolution.0, resolution.1),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn octants_of_known_points() {
        let o = Procedural::Octants;
        assert_eq!(o.color([1.0, 1.0, 1.0]), OCTANT_COLORS[7]);
        assert_eq!(o.color([-1.0, -1.0, -1.0]), OCTANT_COLORS[0]);
        assert_eq!(o.color([0.3, -0.2, 0.9]), OCTANT_COLORS[5]);
        assert_eq!(o.color([-0.3, 0.2, -0.9]), OCTANT_COLORS[2]);
        let distinct: std::collections::BTreeSet<_> = OCTANT_COLORS.iter().collect();
        assert_eq!(distinct.len(), 8);
    }

    #[test]
    fn checkerboard_alternates_and_grid_lines_sit_where_documented() {
        let c = Procedural::CHECKERBOARD;
        // 16 × 8 squares: neighbours along u and v differ, diagonal neighbours agree.
        let a = c.color_uv(0.5 / 16.0, 0.5 / 8.0);
        assert_eq!(a, CHECKER_COLORS[0]);
        assert_eq!(c.color_uv(1.5 / 16.0, 0.5 / 8.0), CHECKER_COLORS[1]);
        assert_eq!(c.color_uv(0.5 / 16.0, 1.5 / 8.0), CHECKER_COLORS[1]);
        assert_eq!(c.color_uv(1.5 / 16.0, 1.5 / 8.0), CHECKER_COLORS[0]);
        let g = Procedural::LATLONG;
        assert_eq!(g.color([0.0, 1.0, 0.0]), GRID_EQUATOR);
        let lat = 40f64.to_radians();
        assert_eq!(g.color([lat.cos(), 0.0, lat.sin()]), GRID_PRIME_MERIDIAN);
        let (la, lo) = (45f64.to_radians(), 100f64.to_radians());
        assert_eq!(
            g.color([la.cos() * lo.cos(), la.cos() * lo.sin(), la.sin()]),
            GRID_LINE
        );
        let (la, lo) = (52f64.to_radians(), 97f64.to_radians());
        assert_eq!(
            g.color([la.cos() * lo.cos(), la.cos() * lo.sin(), la.sin()]),
            GRID_BACKGROUND
        );
        let img = g.image(64, 32).unwrap();
        assert_eq!(
            (img.width, img.height, img.rgb.len()),
            (64, 32, 64 * 32 * 3)
        );
        assert!(matches!(
            Texture::from_arg("nope"),
            Err(TextureError::UnknownTexture(_))
        ));
    }
}
