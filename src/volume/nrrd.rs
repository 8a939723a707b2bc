//! The NRRD reader (`.nrrd`, `.nhdr` with its data file): `key: value` header lines, the
//! world affine from `space directions` and `space origin` (module documentation of the label
//! map).

use super::image::*;
use crate::io::typed::{inflate, DType, Packing};
use crate::io::IoError;
use std::path::Path;

/// Parses NRRD content: `.nrrd` with attached data or `.nhdr` with a `data file`.
pub(crate) fn parse_nrrd(
    path: &Path,
    b: &[u8],
    data_file: DataFile<'_>,
) -> Result<LabelMap, IoError> {
    if !b.starts_with(b"NRRD000") {
        return Err(IoError::format(
            path,
            "not a NRRD file: it must start with 'NRRD000'",
        ));
    }
    let (lines, attached) = split_header(b, false);
    let mut h = NrrdHeader::default();
    for &(no, line) in lines.iter().skip(1) {
        if line.starts_with('#') || line.contains(":=") {
            continue;
        }
        let Some((k, v)) = line.split_once(':') else {
            return Err(IoError::parse(
                path,
                no,
                format!("expected 'field: value', got {}", crate::io::quote(line)),
            ));
        };
        h.field(path, no, &k.trim().to_ascii_lowercase(), v.trim())?;
    }
    let dtype = h
        .dtype
        .ok_or_else(|| IoError::format(path, "no 'type' field"))?;
    let dims = h
        .dims
        .ok_or_else(|| IoError::format(path, "no 'sizes' field"))?;
    let n = voxel_count(path, dims)?;
    let data = header_data(path, attached, h.data_name.as_deref(), data_file)?;
    let mut data: &[u8] = &data;
    for _ in 0..h.line_skip {
        let e = data
            .iter()
            .position(|&c| c == b'\n')
            .map_or(data.len(), |e| e + 1);
        data = &data[e..];
    }
    let values = h.values(path, data, dtype, n)?;
    Ok(LabelMap {
        dims,
        values,
        affine: h.affine(),
        format: "nrrd",
    })
}

/// The NRRD header fields a label map needs, as read so far.
struct NrrdHeader {
    dtype: Option<DType>,
    dims: Option<[usize; 3]>,
    encoding: String,
    big: bool,
    space_lps: Option<bool>,
    directions: Option<Vec<f64>>,
    spacings: Option<Vec<f64>>,
    origin: Vec<f64>,
    data_name: Option<String>,
    byte_skip: usize,
    line_skip: usize,
}

impl Default for NrrdHeader {
    fn default() -> Self {
        NrrdHeader {
            dtype: None,
            dims: None,
            encoding: "raw".to_string(),
            big: false,
            space_lps: None,
            directions: None,
            spacings: None,
            origin: vec![0.0; 3],
            data_name: None,
            byte_skip: 0,
            line_skip: 0,
        }
    }
}

impl NrrdHeader {
    /// Takes one `key: value` line (`k` lowercased, `v` trimmed) of header line `no`.
    fn field(&mut self, path: &Path, no: usize, k: &str, v: &str) -> Result<(), IoError> {
        match k {
            "type" => self.dtype = Some(nrrd_type(path, no, v)?),
            "dimension" if v != "3" => {
                return Err(IoError::parse(
                    path,
                    no,
                    format!("dimension {v}: a label map is 3-D"),
                ));
            }
            "sizes" => self.dims = Some(parse_sizes(path, no, v, "sizes")?),
            "encoding" => self.encoding = v.to_ascii_lowercase(),
            "endian" => self.big = v.eq_ignore_ascii_case("big"),
            "space" => self.space_lps = Some(nrrd_space_lps(path, no, v)?),
            "space dimension" if v != "3" => {
                return Err(IoError::parse(path, no, "space dimension must be 3"));
            }
            "space directions" => {
                self.directions = Some(parse_floats(path, no, v, 9, "space directions")?)
            }
            "spacings" => self.spacings = Some(parse_floats(path, no, v, 3, "spacings")?),
            "space origin" => self.origin = parse_floats(path, no, v, 3, "space origin")?,
            "data file" | "datafile" => self.data_name = Some(v.to_string()),
            "byte skip" | "byteskip" => {
                self.byte_skip = v.parse().map_err(|_| {
                    IoError::parse(
                        path,
                        no,
                        "byte skip: expected a count (-1 is not supported)",
                    )
                })?
            }
            "line skip" | "lineskip" => {
                self.line_skip = v
                    .parse()
                    .map_err(|_| IoError::parse(path, no, "line skip: expected a count"))?
            }
            _ => {}
        }
        Ok(())
    }

    /// Decodes the `n` voxels of `data` by the header's `encoding` (raw, gzip or ascii).
    fn values(
        &self,
        path: &Path,
        data: &[u8],
        dtype: DType,
        n: usize,
    ) -> Result<Vec<f64>, IoError> {
        let (skip, big) = (self.byte_skip, self.big);
        let nbytes = n.saturating_mul(dtype.size());
        Ok(match self.encoding.as_str() {
            "raw" => values_after(path, data, skip, dtype, n, big)?,
            "gzip" | "gz" => {
                let inflated = inflate(data, Packing::Gzip, nbytes.saturating_add(skip))
                    .map_err(|e| IoError::format(path, e))?;
                values_after(path, &inflated, skip, dtype, n, big)?
            }
            "ascii" | "text" | "txt" => ascii_values(path, data, n)?,
            e => {
                return Err(IoError::format(
                    path,
                    format!(
                        "encoding {} is not supported (raw, gzip, ascii)",
                        crate::io::quote(e)
                    ),
                ))
            }
        })
    }

    /// The world affine: the axes from `space directions` (else `spacings`, else unit), the
    /// origin from `space origin`, turned from LPS to RAS when the space is LPS.
    fn affine(&self) -> [[f64; 4]; 3] {
        let axes: [[f64; 3]; 3] = match (&self.directions, &self.spacings) {
            (Some(d), _) => [[d[0], d[1], d[2]], [d[3], d[4], d[5]], [d[6], d[7], d[8]]],
            (None, Some(s)) => [[s[0], 0.0, 0.0], [0.0, s[1], 0.0], [0.0, 0.0, s[2]]],
            (None, None) => [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        };
        let flip = if self.space_lps.unwrap_or(false) {
            [-1.0, -1.0, 1.0]
        } else {
            [1.0; 3]
        };
        let origin = &self.origin;
        std::array::from_fn(|r| {
            [
                axes[0][r] * flip[r],
                axes[1][r] * flip[r],
                axes[2][r] * flip[r],
                origin[r] * flip[r],
            ]
        })
    }
}

/// The sample type named by a NRRD `type` field.
fn nrrd_type(path: &Path, no: usize, v: &str) -> Result<DType, IoError> {
    Ok(match v.to_ascii_lowercase().as_str() {
        "signed char" | "int8" | "int8_t" | "char" => DType::I8,
        "uchar" | "unsigned char" | "uint8" | "uint8_t" => DType::U8,
        "short" | "short int" | "signed short" | "signed short int" | "int16" | "int16_t" => {
            DType::I16
        }
        "ushort" | "unsigned short" | "unsigned short int" | "uint16" | "uint16_t" => DType::U16,
        "int" | "signed int" | "int32" | "int32_t" => DType::I32,
        "uint" | "unsigned int" | "uint32" | "uint32_t" => DType::U32,
        "longlong"
        | "long long"
        | "long long int"
        | "signed long long"
        | "signed long long int"
        | "int64"
        | "int64_t" => DType::I64,
        "ulonglong" | "unsigned long long" | "unsigned long long int" | "uint64" | "uint64_t" => {
            DType::U64
        }
        "float" => DType::F32,
        "double" => DType::F64,
        _ => {
            return Err(IoError::parse(
                path,
                no,
                format!("type {} is not supported", crate::io::quote(v)),
            ))
        }
    })
}

/// Whether a NRRD `space` field names LPS (`true`) or RAS (`false`).
fn nrrd_space_lps(path: &Path, no: usize, v: &str) -> Result<bool, IoError> {
    match v.to_ascii_lowercase().as_str() {
        "left-posterior-superior" | "lps" => Ok(true),
        "right-anterior-superior" | "ras" => Ok(false),
        _ => Err(IoError::parse(
            path,
            no,
            format!(
                "space {} is not supported (LPS or RAS)",
                crate::io::quote(v)
            ),
        )),
    }
}

/// Reads `n` whitespace-separated numbers of ascii-encoded data.
fn ascii_values(path: &Path, data: &[u8], n: usize) -> Result<Vec<f64>, IoError> {
    let text =
        std::str::from_utf8(data).map_err(|_| IoError::format(path, "ascii data are not text"))?;
    let v: Vec<f64> = text
        .split_ascii_whitespace()
        .take(n + 1)
        .map(str::parse)
        .collect::<Result<_, _>>()
        .map_err(|_| IoError::format(path, "ascii data: not a number"))?;
    if v.len() != n {
        return Err(IoError::format(
            path,
            format!("ascii data: {} values, {n} voxels", v.len()),
        ));
    }
    Ok(v)
}
