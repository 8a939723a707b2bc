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
    let mut dtype = None;
    let mut dims: Option<[usize; 3]> = None;
    let mut encoding = "raw".to_string();
    let mut big = false;
    let mut space_lps: Option<bool> = None;
    let mut directions: Option<Vec<f64>> = None;
    let mut spacings: Option<Vec<f64>> = None;
    let mut origin = vec![0.0; 3];
    let mut data_name: Option<String> = None;
    let mut byte_skip = 0usize;
    let mut line_skip = 0usize;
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
        let v = v.trim();
        match k.trim().to_ascii_lowercase().as_str() {
            "type" => {
                dtype = Some(match v.to_ascii_lowercase().as_str() {
                    "signed char" | "int8" | "int8_t" | "char" => DType::I8,
                    "uchar" | "unsigned char" | "uint8" | "uint8_t" => DType::U8,
                    "short" | "short int" | "signed short" | "signed short int" | "int16"
                    | "int16_t" => DType::I16,
                    "ushort" | "unsigned short" | "unsigned short int" | "uint16" | "uint16_t" => {
                        DType::U16
                    }
                    "int" | "signed int" | "int32" | "int32_t" => DType::I32,
                    "uint" | "unsigned int" | "uint32" | "uint32_t" => DType::U32,
                    "longlong"
                    | "long long"
                    | "long long int"
                    | "signed long long"
                    | "signed long long int"
                    | "int64"
                    | "int64_t" => DType::I64,
                    "ulonglong"
                    | "unsigned long long"
                    | "unsigned long long int"
                    | "uint64"
                    | "uint64_t" => DType::U64,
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
            "dimension" if v != "3" => {
                return Err(IoError::parse(
                    path,
                    no,
                    format!("dimension {v}: a label map is 3-D"),
                ));
            }
            "sizes" => {
                let s = parse_floats(path, no, v, 3, "sizes")?;
                if s.iter()
                    .any(|&x| !(x >= 1.0 && x.fract() == 0.0 && x < 1e9))
                {
                    return Err(IoError::parse(path, no, "sizes must be positive integers"));
                }
                dims = Some([s[0] as usize, s[1] as usize, s[2] as usize]);
            }
            "encoding" => encoding = v.to_ascii_lowercase(),
            "endian" => big = v.eq_ignore_ascii_case("big"),
            "space" => {
                space_lps = Some(match v.to_ascii_lowercase().as_str() {
                    "left-posterior-superior" | "lps" => true,
                    "right-anterior-superior" | "ras" => false,
                    _ => {
                        return Err(IoError::parse(
                            path,
                            no,
                            format!(
                                "space {} is not supported (LPS or RAS)",
                                crate::io::quote(v)
                            ),
                        ))
                    }
                })
            }
            "space dimension" if v != "3" => {
                return Err(IoError::parse(path, no, "space dimension must be 3"));
            }
            "space directions" => {
                directions = Some(parse_floats(path, no, v, 9, "space directions")?)
            }
            "spacings" => spacings = Some(parse_floats(path, no, v, 3, "spacings")?),
            "space origin" => origin = parse_floats(path, no, v, 3, "space origin")?,
            "data file" | "datafile" => data_name = Some(v.to_string()),
            "byte skip" | "byteskip" => {
                byte_skip = v.parse().map_err(|_| {
                    IoError::parse(
                        path,
                        no,
                        "byte skip: expected a count (-1 is not supported)",
                    )
                })?
            }
            "line skip" | "lineskip" => {
                line_skip = v
                    .parse()
                    .map_err(|_| IoError::parse(path, no, "line skip: expected a count"))?
            }
            _ => {}
        }
    }
    let dtype = dtype.ok_or_else(|| IoError::format(path, "no 'type' field"))?;
    let dims = dims.ok_or_else(|| IoError::format(path, "no 'sizes' field"))?;
    let n = voxel_count(path, dims)?;
    let owned;
    let mut data: &[u8] = match &data_name {
        Some(name) => {
            owned = data_file(&data_path(path, name))?;
            &owned
        }
        None => attached,
    };
    for _ in 0..line_skip {
        let e = data
            .iter()
            .position(|&c| c == b'\n')
            .map_or(data.len(), |e| e + 1);
        data = &data[e..];
    }
    let nbytes = n.saturating_mul(dtype.size());
    let inflated;
    let values = match encoding.as_str() {
        "raw" => values_of(path, data.get(byte_skip..).unwrap_or(&[]), dtype, n, big)?,
        "gzip" | "gz" => {
            inflated = inflate(data, Packing::Gzip, nbytes.saturating_add(byte_skip))
                .map_err(|e| IoError::format(path, e))?;
            values_of(
                path,
                inflated.get(byte_skip..).unwrap_or(&[]),
                dtype,
                n,
                big,
            )?
        }
        "ascii" | "text" | "txt" => {
            let text = std::str::from_utf8(data)
                .map_err(|_| IoError::format(path, "ascii data are not text"))?;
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
            v
        }
        e => {
            return Err(IoError::format(
                path,
                format!(
                    "encoding {} is not supported (raw, gzip, ascii)",
                    crate::io::quote(e)
                ),
            ))
        }
    };
    let axes: [[f64; 3]; 3] = match (&directions, &spacings) {
        (Some(d), _) => [[d[0], d[1], d[2]], [d[3], d[4], d[5]], [d[6], d[7], d[8]]],
        (None, Some(s)) => [[s[0], 0.0, 0.0], [0.0, s[1], 0.0], [0.0, 0.0, s[2]]],
        (None, None) => [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
    };
    let flip = if space_lps.unwrap_or(false) {
        [-1.0, -1.0, 1.0]
    } else {
        [1.0; 3]
    };
    let affine = std::array::from_fn(|r| {
        [
            axes[0][r] * flip[r],
            axes[1][r] * flip[r],
            axes[2][r] * flip[r],
            origin[r] * flip[r],
        ]
    });
    Ok(LabelMap {
        dims,
        values,
        affine,
        format: "nrrd",
    })
}
