//! Typed binary arrays shared by the GIfTI, VTK and label-map readers: element types, byte
//! order, decoding to f64 with a bound on what is allocated, and zlib/gzip inflation with a cap.
//!
//! Every decoder checks the byte count against the declared element count before allocating,
//! so a header that claims more elements than the file holds fails at once. Inflation stops at
//! a cap given by the caller (the size the header implies), so a small compressed payload cannot
//! expand without bound.

use std::io::Read;

/// Element type of a stored array (the union of the NIfTI, GIfTI, VTK, NRRD and MetaImage
/// numeric types that a surface or a label map uses).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum DType {
    U8,
    I8,
    U16,
    I16,
    U32,
    I32,
    U64,
    I64,
    F32,
    F64,
}

impl DType {
    /// Bytes per element.
    pub(crate) fn size(self) -> usize {
        match self {
            DType::U8 | DType::I8 => 1,
            DType::U16 | DType::I16 => 2,
            DType::U32 | DType::I32 | DType::F32 => 4,
            DType::U64 | DType::I64 | DType::F64 => 8,
        }
    }
}

/// Decodes `count` elements of `dtype` from `bytes` (exactly `count · size` bytes are used,
/// the rest ignored) into f64 values. Integers above 2^53 lose precision; the callers use
/// integers for indices and labels, which are far below. `None` if `bytes` is too short.
pub(crate) fn decode(
    bytes: &[u8],
    dtype: DType,
    count: usize,
    big_endian: bool,
) -> Option<Vec<f64>> {
    let size = dtype.size();
    let need = count.checked_mul(size)?;
    if bytes.len() < need {
        return None;
    }
    let mut out = Vec::with_capacity(count);
    for chunk in bytes[..need].chunks_exact(size) {
        out.push(decode_one(chunk, dtype, big_endian));
    }
    Some(out)
}

fn decode_one(c: &[u8], dtype: DType, big: bool) -> f64 {
    macro_rules! num {
        ($t:ty, $n:expr) => {{
            let mut a = [0u8; $n];
            a.copy_from_slice(c);
            if big {
                <$t>::from_be_bytes(a)
            } else {
                <$t>::from_le_bytes(a)
            }
        }};
    }
    match dtype {
        DType::U8 => f64::from(c[0]),
        DType::I8 => f64::from(c[0] as i8),
        DType::U16 => f64::from(num!(u16, 2)),
        DType::I16 => f64::from(num!(i16, 2)),
        DType::U32 => f64::from(num!(u32, 4)),
        DType::I32 => f64::from(num!(i32, 4)),
        DType::U64 => num!(u64, 8) as f64,
        DType::I64 => num!(i64, 8) as f64,
        DType::F32 => f64::from(num!(f32, 4)),
        DType::F64 => num!(f64, 8),
    }
}

/// Which compressed stream [`inflate`] expects.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Packing {
    /// RFC 1950 (zlib), as GIfTI's `GZipBase64Binary`, VTK's `vtkZLibDataCompressor` and
    /// MetaImage's `CompressedData` store.
    Zlib,
    /// RFC 1952 (gzip), as `.nii.gz` and NRRD's `encoding: gzip`.
    Gzip,
}

/// Inflates `data`, reading at most `cap` bytes of output; `Err` with a one-line reason when
/// the stream is corrupt or would exceed `cap` (the size the header promises).
pub(crate) fn inflate(data: &[u8], packing: Packing, cap: usize) -> Result<Vec<u8>, String> {
    let mut out = Vec::new();
    let limit = cap as u64 + 1;
    let res = match packing {
        // The `bufread` decoders read the slice in place: the `read` ones would add a 32 KiB
        // buffer to the decoder's own state (a 32 KiB window and its Huffman tables).
        Packing::Zlib => flate2::bufread::ZlibDecoder::new(data)
            .take(limit)
            .read_to_end(&mut out),
        Packing::Gzip => flate2::bufread::MultiGzDecoder::new(data)
            .take(limit)
            .read_to_end(&mut out),
    };
    res.map_err(|e| format!("corrupt compressed data ({e})"))?;
    if out.len() > cap {
        return Err(format!(
            "compressed data expand to more than the {cap} bytes the header declares"
        ));
    }
    Ok(out)
}

/// Compresses `data` as a zlib (RFC 1950) stream at the default level.
pub(crate) fn deflate_zlib(data: &[u8]) -> Vec<u8> {
    use std::io::Write;
    let mut enc = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
    // Writing into a Vec cannot fail.
    let _ = enc.write_all(data);
    enc.finish().unwrap_or_default()
}

/// Whether every value is exactly an f32 (then the float32 storage most viewers expect loses
/// nothing).
pub(crate) fn fits_f32(values: impl IntoIterator<Item = f64>) -> bool {
    values
        .into_iter()
        .all(|v| v.is_nan() || f64::from(v as f32) == v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decodes_both_byte_orders_and_refuses_short_input() {
        let v: f64 = -1.25;
        let le = v.to_le_bytes();
        let be = v.to_be_bytes();
        assert_eq!(decode(&le, DType::F64, 1, false), Some(vec![v]));
        assert_eq!(decode(&be, DType::F64, 1, true), Some(vec![v]));
        assert_eq!(decode(&le[..7], DType::F64, 1, false), None);
        assert_eq!(decode(&[0xff], DType::I8, 1, false), Some(vec![-1.0]));
    }

    #[test]
    fn inflate_round_trips_and_stops_at_the_cap() {
        let data = vec![7u8; 10_000];
        let z = deflate_zlib(&data);
        assert_eq!(inflate(&z, Packing::Zlib, 10_000).unwrap(), data);
        assert!(inflate(&z, Packing::Zlib, 9_999).is_err());
        assert!(inflate(&z[..z.len() / 2], Packing::Zlib, 10_000).is_err());
    }

    #[test]
    fn f32_fit_is_exact() {
        assert!(fits_f32([0.5, 1.0 / 1024.0, f64::from(0.1f32)]));
        assert!(!fits_f32([0.1]));
    }
}
