//! NumPy `.npy` arrays on `npyz`: positions, faces and general f64 arrays.
//!
//! Writers produce little-endian C-order arrays that `numpy.load` reads directly. Readers
//! accept C and Fortran order (Fortran data are reordered to C order) and either endianness.
//!
//! Before `npyz` sees a file, every `shape` tuple in its header is checked here: `npyz` 0.9
//! multiplies the dimensions (element count and strides) without overflow check, which panics
//! in debug builds on a corrupt header such as `(2**32, 2**32, 2**32)` (verified). The
//! declared data size is then compared with the file size, so that a truncated file is reported
//! as such instead of as a short read. A header nesting brackets deeper than a plain or simple
//! structured array needs is refused before `npyz` parses it (its parse time grows
//! exponentially with the nesting).

use std::path::Path;

use npyz::{DType, NpyFile, Order, TypeChar, TypeStr, WriterBuilder};

use super::{atomic, quote, IoError};

/// Integer type of a face array written by [`write_npy_faces`]; (de)serialises as `"i64"` or
/// `"u32"` so that configuration files can name it.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum FaceDtype {
    /// `<i8` (NumPy's default integer, what `np.load` users expect). The default.
    #[default]
    I64,
    /// `<u4`, half the size; the crate's native index type.
    U32,
}

fn dtype(descr: &str) -> std::io::Result<DType> {
    descr
        .parse::<TypeStr>()
        .map(DType::new_scalar)
        .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidInput, e.to_string()))
}

/// Writes `data` (C order, `shape.iter().product()` values) atomically as type `descr`.
fn write_array<T, I>(path: &Path, shape: &[usize], descr: &str, data: I) -> Result<(), IoError>
where
    T: npyz::Serialize,
    I: IntoIterator<Item = T>,
{
    let shape: Vec<u64> = shape.iter().map(|&d| d as u64).collect();
    atomic::write_atomic(path, |w| {
        let mut writer = npyz::WriteOptions::<T>::new()
            .dtype(dtype(descr)?)
            .shape(&shape)
            .writer(w)
            .begin_nd()?;
        writer.extend(data)?;
        writer.finish()
    })
}

/// Writes positions (#V by 3) as a `<f8` C-order array of shape (#V, 3), atomically.
pub fn write_npy_positions(path: &Path, positions: &[[f64; 3]]) -> Result<(), IoError> {
    write_array(
        path,
        &[positions.len(), 3],
        "<f8",
        positions.iter().flatten().copied(),
    )
}

/// Writes faces (#F by 3, 0-based) as a C-order array of shape (#F, 3) with the given integer
/// type ([`FaceDtype::I64`] is `<i8`, [`FaceDtype::U32`] is `<u4`), atomically.
pub fn write_npy_faces(path: &Path, faces: &[[u32; 3]], dtype: FaceDtype) -> Result<(), IoError> {
    let shape = [faces.len(), 3];
    let values = faces.iter().flatten().copied();
    match dtype {
        FaceDtype::I64 => write_array(path, &shape, "<i8", values.map(i64::from)),
        FaceDtype::U32 => write_array(path, &shape, "<u4", values),
    }
}

/// Writes a `rows` by `cols` matrix given in C (row-major) order as `<f8`, atomically.
/// `data.len()` must equal `rows * cols`, else [`IoError::InvalidInput`] and nothing is written.
pub fn write_npy_f64_matrix(
    path: &Path,
    rows: usize,
    cols: usize,
    data: &[f64],
) -> Result<(), IoError> {
    if rows.checked_mul(cols) != Some(data.len()) {
        return Err(IoError::invalid_input(
            path,
            format!(
                "a {rows} by {cols} matrix needs {} values, got {}",
                rows.saturating_mul(cols),
                data.len()
            ),
        ));
    }
    write_array(path, &[rows, cols], "<f8", data.iter().copied())
}

/// Reads an (n, 3) array of `f8` or `f4` (widened exactly) as points, #n by 3.
pub fn read_npy_points(path: &Path) -> Result<Vec<[f64; 3]>, IoError> {
    super::read_with(path, parse_npy_points)
}

/// [`read_npy_points`] on `.npy` content held in memory; `path` is only used in error messages.
pub fn parse_npy_points(path: &Path, bytes: &[u8]) -> Result<Vec<[f64; 3]>, IoError> {
    let (shape, data) = parse_f64_array(path, bytes)?;
    require_n_by_3(path, &shape)?;
    Ok(data.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect())
}

/// Reads an (n, 3) integer array (`i8`, `i4`, `u4` or `u8` in NumPy's byte-size notation) as
/// faces, #n by 3. A negative index or one that does not fit u32 is an error naming its row.
pub fn read_npy_faces(path: &Path) -> Result<Vec<[u32; 3]>, IoError> {
    super::read_with(path, parse_npy_faces)
}

/// [`read_npy_faces`] on `.npy` content held in memory; `path` is only used in error messages.
pub fn parse_npy_faces(path: &Path, bytes: &[u8]) -> Result<Vec<[u32; 3]>, IoError> {
    let (npy, shape) = open(path, bytes)?;
    require_n_by_3(path, &shape)?;
    let ts = scalar_type(path, &npy)?;
    let order = npy.order();
    let read_err = |e: std::io::Error| IoError::format(path, format!("cannot read data: {e}"));
    let values: Vec<i128> = match (ts.type_char(), ts.size_field()) {
        (TypeChar::Int, 8) => widen(npy.into_vec::<i64>().map_err(read_err)?),
        (TypeChar::Int, 4) => widen(npy.into_vec::<i32>().map_err(read_err)?),
        (TypeChar::Uint, 4) => widen(npy.into_vec::<u32>().map_err(read_err)?),
        (TypeChar::Uint, 8) => widen(npy.into_vec::<u64>().map_err(read_err)?),
        _ => {
            return Err(IoError::format(
                path,
                format!("dtype {ts} is not a face index type (expected i8, i4, u4 or u8)"),
            ))
        }
    };
    let values = to_c_order(&shape, order, values);
    values
        .chunks_exact(3)
        .enumerate()
        .map(|(row, c)| {
            let mut face = [0u32; 3];
            for (slot, &v) in face.iter_mut().zip(c) {
                *slot = u32::try_from(v)
                    .ok()
                    .filter(|&v| v < u32::MAX)
                    .ok_or_else(|| {
                        IoError::element(
                            path,
                            "row",
                            row,
                            format!("vertex index {v} is negative or does not fit u32"),
                        )
                    })?;
            }
            Ok(face)
        })
        .collect()
}

/// Reads an `f8` or `f4` array of any number of dimensions: returns its shape and its values in
/// C (row-major) order as f64, whatever the file's order.
pub fn read_npy_f64_matrix(path: &Path) -> Result<(Vec<usize>, Vec<f64>), IoError> {
    super::read_with(path, parse_npy_f64_matrix)
}

/// [`read_npy_f64_matrix`] on `.npy` content held in memory; `path` is only used in error
/// messages.
pub fn parse_npy_f64_matrix(path: &Path, bytes: &[u8]) -> Result<(Vec<usize>, Vec<f64>), IoError> {
    parse_f64_array(path, bytes)
}

fn widen<T: Into<i128>>(v: Vec<T>) -> Vec<i128> {
    v.into_iter().map(Into::into).collect()
}

fn require_n_by_3(path: &Path, shape: &[usize]) -> Result<(), IoError> {
    if shape.len() == 2 && shape[1] == 3 {
        Ok(())
    } else {
        Err(IoError::format(
            path,
            format!("expected an array of shape (n, 3), found {shape:?}"),
        ))
    }
}

fn parse_f64_array(path: &Path, bytes: &[u8]) -> Result<(Vec<usize>, Vec<f64>), IoError> {
    let (npy, shape) = open(path, bytes)?;
    let ts = scalar_type(path, &npy)?;
    let order = npy.order();
    let read_err = |e: std::io::Error| IoError::format(path, format!("cannot read data: {e}"));
    let data: Vec<f64> = match (ts.type_char(), ts.size_field()) {
        (TypeChar::Float, 8) => npy.into_vec::<f64>().map_err(read_err)?,
        (TypeChar::Float, 4) => npy
            .into_vec::<f32>()
            .map_err(read_err)?
            .into_iter()
            .map(f64::from)
            .collect(),
        _ => {
            return Err(IoError::format(
                path,
                format!("dtype {ts} is not a float type (expected f8 or f4)"),
            ))
        }
    };
    let data = to_c_order(&shape, order, data);
    Ok((shape, data))
}

fn scalar_type(path: &Path, npy: &NpyFile<&[u8]>) -> Result<TypeStr, IoError> {
    match npy.dtype() {
        DType::Plain(ts) => Ok(ts),
        other => Err(IoError::format(
            path,
            format!(
                "structured dtype {} is not supported",
                quote(&other.descr())
            ),
        )),
    }
}

/// Validates the header (see the module doc) and checks that the declared data are present.
fn open<'a>(path: &Path, bytes: &'a [u8]) -> Result<(NpyFile<&'a [u8]>, Vec<usize>), IoError> {
    super::check_not_empty(path, bytes)?;
    let data_start = prescan_header(path, bytes)?;
    let npy =
        NpyFile::new(bytes).map_err(|e| IoError::format(path, format!("bad npy header: {e}")))?;
    let shape: Vec<usize> = npy
        .shape()
        .iter()
        .map(|&d| usize::try_from(d))
        .collect::<Result<_, _>>()
        .map_err(|_| IoError::format(path, "array dimension does not fit usize"))?;
    let item = npy
        .dtype()
        .num_bytes()
        .ok_or_else(|| IoError::format(path, "dtype of unknown size"))?;
    let needed = shape
        .iter()
        .try_fold(item, |acc, &d| acc.checked_mul(d))
        .ok_or_else(|| IoError::format(path, format!("array of shape {shape:?} is too large")))?;
    let available = bytes.len().saturating_sub(data_start);
    if needed > available {
        return Err(IoError::format(
            path,
            format!(
                "truncated npy file: shape {shape:?} needs {needed} data bytes, \
                 the file has {available}"
            ),
        ));
    }
    Ok((npy, shape))
}

/// Returns the offset of the data. Rejects a bad magic, a truncated header, and any `shape`
/// tuple that is not a plain list of decimal integers with a product fitting u64.
fn prescan_header(path: &Path, bytes: &[u8]) -> Result<usize, IoError> {
    if !bytes.starts_with(b"\x93NUMPY") || bytes.len() < 10 {
        return Err(IoError::format(path, "not an npy file (bad magic bytes)"));
    }
    let (len, start): (usize, usize) = match bytes[6] {
        1 => (usize::from(u16::from_le_bytes([bytes[8], bytes[9]])), 10),
        2 | 3 => match bytes.get(8..12) {
            Some(b) => (u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize, 12),
            None => return Err(IoError::format(path, "truncated npy header")),
        },
        v => {
            return Err(IoError::format(
                path,
                format!("unsupported npy version {v}"),
            ))
        }
    };
    let header = bytes
        .get(start..start.saturating_add(len))
        .ok_or_else(|| IoError::format(path, "truncated npy header"))?;
    let text = String::from_utf8_lossy(header);
    let depth = bracket_depth(&text);
    if depth > MAX_HEADER_DEPTH {
        return Err(IoError::format(
            path,
            format!(
                "the npy header nests brackets {depth} deep (at most {MAX_HEADER_DEPTH}; a plain \
                 array's header needs 2)"
            ),
        ));
    }
    let bad_shape = || IoError::format(path, "cannot parse the shape in the npy header");
    let mut rest: &str = &text;
    while let Some(at) = rest.find("shape") {
        rest = &rest[at + 5..];
        let after_key = rest.trim_start_matches(['\'', '"']).trim_start();
        let Some(value) = after_key.strip_prefix(':') else {
            continue;
        };
        let value = value.trim_start();
        let close = match value.chars().next() {
            Some('(') => ')',
            Some('[') => ']',
            _ => return Err(bad_shape()),
        };
        let end = value.find(close).ok_or_else(bad_shape)?;
        let mut product: u64 = 1;
        for dim in value[1..end]
            .split(',')
            .map(str::trim)
            .filter(|d| !d.is_empty())
        {
            let dim = dim.strip_suffix('L').unwrap_or(dim);
            if !dim.bytes().all(|b| b.is_ascii_digit()) {
                return Err(bad_shape());
            }
            let d: u64 = dim.parse().map_err(|_| bad_shape())?;
            // Zero dimensions are skipped: npyz also forms partial products (strides) that a
            // zero elsewhere in the shape does not bound.
            product = product.checked_mul(d.max(1)).ok_or_else(|| {
                IoError::format(path, "the npy header declares an impossibly large shape")
            })?;
        }
    }
    Ok(start + len)
}

/// Deepest bracket nesting accepted in a header. `npyz` 0.9 parses the header with a Python
/// literal grammar whose time grows about 3.3 times per nesting level of `{` (measured: 8
/// levels 0.1 s, 12 levels 10 s, so a 200-byte file could hang the reader). A plain array's
/// header nests 2 deep (the dict and its shape tuple), a structured dtype's list of field tuples
/// 3 to 4; 4 costs at most 7 ms.
const MAX_HEADER_DEPTH: usize = 4;

/// Maximum nesting of `(`, `[` and `{`, counted everywhere (also inside quotes: the grammar
/// may try to read a broken string as brackets, and field names never need them).
fn bracket_depth(text: &str) -> usize {
    let (mut depth, mut max) = (0usize, 0usize);
    for c in text.chars() {
        match c {
            '(' | '[' | '{' => {
                depth += 1;
                max = max.max(depth);
            }
            ')' | ']' | '}' => depth = depth.saturating_sub(1),
            _ => {}
        }
    }
    max
}

/// Reorders Fortran-order data (first index fastest) to C order (last index fastest).
fn to_c_order<T: Copy>(shape: &[usize], order: Order, data: Vec<T>) -> Vec<T> {
    if order == Order::C || shape.len() < 2 || data.is_empty() {
        return data;
    }
    let mut stride = vec![1usize; shape.len()];
    for k in 1..shape.len() {
        stride[k] = stride[k - 1] * shape[k - 1];
    }
    let mut index = vec![0usize; shape.len()];
    let mut out = Vec::with_capacity(data.len());
    for _ in 0..data.len() {
        let offset: usize = index.iter().zip(&stride).map(|(i, s)| i * s).sum();
        out.push(data[offset]);
        for k in (0..shape.len()).rev() {
            index[k] += 1;
            if index[k] < shape[k] {
                break;
            }
            index[k] = 0;
        }
    }
    out
}
