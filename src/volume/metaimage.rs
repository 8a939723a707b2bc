//! The MetaImage reader (`.mha`, `.mhd` with its data file): `key = value` header lines, the
//! world affine from `Offset`, `ElementSpacing` and `TransformMatrix` (module documentation of
//! the label map).

use super::image::*;
use crate::io::typed::{inflate, DType, Packing};
use crate::io::IoError;
use std::collections::HashMap;
use std::path::Path;

/// The header's fields by lowercased key: the line number and the trimmed value.
type Fields = HashMap<String, (usize, String)>;

/// Parses MetaImage content: `.mha` with attached data or `.mhd` with an `ElementDataFile`.
pub(crate) fn parse_metaimage(
    path: &Path,
    b: &[u8],
    data_file: DataFile<'_>,
) -> Result<LabelMap, IoError> {
    let (lines, attached) = split_header(b, true);
    let get = header_fields(path, &lines)?;
    let field = |k: &str| get.get(k).map(|(n, v)| (*n, v.as_str()));
    let (no, nd) = field("ndims").unwrap_or((1, ""));
    if nd != "3" {
        return Err(IoError::parse(
            path,
            no,
            format!("NDims = {nd}: a label map is 3-D"),
        ));
    }
    if let Some((no, c)) = field("elementnumberofchannels") {
        if c != "1" {
            return Err(IoError::parse(
                path,
                no,
                "ElementNumberOfChannels must be 1",
            ));
        }
    }
    let (no, ds) = field("dimsize").ok_or_else(|| IoError::format(path, "no DimSize"))?;
    let dims = parse_sizes(path, no, ds, "DimSize")?;
    let (no, et) = field("elementtype").ok_or_else(|| IoError::format(path, "no ElementType"))?;
    let dtype = element_type(path, no, et)?;
    let affine = affine(path, &get)?;
    let n = voxel_count(path, dims)?;
    let (_, df) = field("elementdatafile").unwrap_or((0, "LOCAL"));
    let name = (!df.eq_ignore_ascii_case("LOCAL")).then_some(df);
    let data = header_data(path, attached, name, data_file)?;
    let values = values(path, &get, &data, dtype, n)?;
    Ok(LabelMap {
        dims,
        values,
        affine,
        format: "metaimage",
    })
}

/// Collects the `Key = Value` lines; NDims and ElementDataFile must be among them.
fn header_fields(path: &Path, lines: &[(usize, &str)]) -> Result<Fields, IoError> {
    let mut get = HashMap::new();
    for &(no, line) in lines {
        if line.trim().is_empty() {
            continue;
        }
        let Some((k, v)) = line.split_once('=') else {
            if get.is_empty() {
                return Err(IoError::format(path, "not a MetaImage file: it must start with 'Key = Value' lines (ObjectType, NDims, ...)"));
            }
            return Err(IoError::parse(
                path,
                no,
                format!("expected 'Key = Value', got {}", crate::io::quote(line)),
            ));
        };
        get.insert(k.trim().to_ascii_lowercase(), (no, v.trim().to_string()));
    }
    if !get.contains_key("ndims") || !get.contains_key("elementdatafile") {
        return Err(IoError::format(
            path,
            "not a MetaImage file: NDims and ElementDataFile are required",
        ));
    }
    Ok(get)
}

/// The sample type named by `ElementType` (header line `no`).
fn element_type(path: &Path, no: usize, et: &str) -> Result<DType, IoError> {
    Ok(match et {
        "MET_CHAR" => DType::I8,
        "MET_UCHAR" => DType::U8,
        "MET_SHORT" => DType::I16,
        "MET_USHORT" => DType::U16,
        "MET_INT" | "MET_LONG" => DType::I32,
        "MET_UINT" | "MET_ULONG" => DType::U32,
        "MET_LONG_LONG" => DType::I64,
        "MET_ULONG_LONG" => DType::U64,
        "MET_FLOAT" => DType::F32,
        "MET_DOUBLE" => DType::F64,
        _ => {
            return Err(IoError::parse(
                path,
                no,
                format!("ElementType {} is not supported", crate::io::quote(et)),
            ))
        }
    })
}

/// The world affine from `ElementSpacing`, `Offset` and `TransformMatrix` (or their aliases),
/// turned from ITK's LPS world to RAS.
fn affine(path: &Path, get: &Fields) -> Result<[[f64; 4]; 3], IoError> {
    let field = |k: &str| get.get(k).map(|(n, v)| (*n, v.as_str()));
    let spacing = match field("elementspacing").or(field("elementsize")) {
        Some((no, v)) => parse_floats(path, no, v, 3, "ElementSpacing")?,
        None => vec![1.0; 3],
    };
    let offset = match field("offset").or(field("position")).or(field("origin")) {
        Some((no, v)) => parse_floats(path, no, v, 3, "Offset")?,
        None => vec![0.0; 3],
    };
    let tm = match field("transformmatrix")
        .or(field("rotation"))
        .or(field("orientation"))
    {
        Some((no, v)) => parse_floats(path, no, v, 9, "TransformMatrix")?,
        None => vec![1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
    };
    // ITK: axis i is the i-th triple of TransformMatrix; its world is LPS.
    Ok(std::array::from_fn(|r| {
        let f = if r < 2 { -1.0 } else { 1.0 };
        [
            f * tm[r] * spacing[0],
            f * tm[3 + r] * spacing[1],
            f * tm[6 + r] * spacing[2],
            f * offset[r],
        ]
    }))
}

/// Decodes the `n` voxels of `data`: zlib-inflated when `CompressedData`, else after
/// `HeaderSize` bytes (-1: the last bytes of the data), in the byte order the header names.
fn values(
    path: &Path,
    get: &Fields,
    data: &[u8],
    dtype: DType,
    n: usize,
) -> Result<Vec<f64>, IoError> {
    let field = |k: &str| get.get(k).map(|(n, v)| (*n, v.as_str()));
    let truthy = |k: &str| field(k).is_some_and(|(_, v)| v.eq_ignore_ascii_case("true"));
    let big = truthy("binarydatabyteordermsb") || truthy("elementbyteordermsb");
    let nbytes = n.saturating_mul(dtype.size());
    let header_size: i64 = match field("headersize") {
        Some((no, v)) => v
            .parse()
            .map_err(|_| IoError::parse(path, no, "HeaderSize: expected an integer"))?,
        None => 0,
    };
    if truthy("compresseddata") {
        let raw = inflate(data, Packing::Zlib, nbytes).map_err(|e| IoError::format(path, e))?;
        values_of(path, &raw, dtype, n, big)
    } else {
        let skip = if header_size < 0 {
            data.len().saturating_sub(nbytes)
        } else {
            header_size as usize
        };
        values_after(path, data, skip, dtype, n, big)
    }
}
