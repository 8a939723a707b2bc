//! The NIfTI-1 and NIfTI-2 reader (`.nii`, `.nii.gz`): the fixed header, the affine as
//! nibabel's `get_best_affine` (module documentation of the label map).

use super::image::*;
use crate::io::typed::{decode, DType};
use crate::io::IoError;
use std::path::Path;

/// Parses NIfTI-1 or NIfTI-2 content (single file, `n+1` / `n+2`, already gunzipped).
pub(crate) fn parse_nifti(path: &Path, b: &[u8]) -> Result<LabelMap, IoError> {
    let bad = |m: String| IoError::format(path, m);
    let (v2, big) = header_kind(b).map_err(bad)?;
    let h = NiftiHeader::read(b, v2, big);
    h.check_magic().map_err(bad)?;
    let dims = h.dims().map_err(bad)?;
    let dtype = h.dtype().map_err(bad)?;
    let n = voxel_count(path, dims)?;
    let vox_offset = h.vox_offset;
    let off = if vox_offset >= 0.0 && vox_offset < b.len() as f64 + 1.0 {
        vox_offset as usize
    } else {
        return Err(bad(format!(
            "vox_offset {vox_offset} lies outside the file"
        )));
    };
    let off = off.max(if v2 { 540 } else { 348 });
    let mut values = values_of(path, b.get(off..).unwrap_or(&[]), dtype, n, big)?;
    let (slope, inter) = (h.slope, h.inter);
    if slope.is_finite() && slope != 0.0 && inter.is_finite() && !(slope == 1.0 && inter == 0.0) {
        for v in &mut values {
            *v = *v * slope + inter;
        }
    }
    let affine = nifti_affine(dims, &h.pixdim, h.qcode, h.scode, &h.quat, &h.qoff, &h.srow);
    Ok(LabelMap {
        dims,
        values,
        affine,
        format: if v2 { "nifti2" } else { "nifti1" },
    })
}

/// The message for content of `len` bytes shorter than the `need` bytes of a `what` header.
fn truncated(len: usize, what: &str, need: &str) -> String {
    format!("file is truncated: {len} bytes, a {what} header has {need}")
}

/// The version (`true`: NIfTI-2) and byte order (`true`: big-endian) from `sizeof_hdr`; the
/// content must hold the whole header.
fn header_kind(b: &[u8]) -> Result<(bool, bool), String> {
    if b.len() < 4 {
        return Err(truncated(b.len(), "NIfTI", "at least 348"));
    }
    let le = i32::from_le_bytes([b[0], b[1], b[2], b[3]]);
    let be = i32::from_be_bytes([b[0], b[1], b[2], b[3]]);
    let (v2, big) = match (le, be) {
        (348, _) => (false, false),
        (_, 348) => (false, true),
        (540, _) => (true, false),
        (_, 540) => (true, true),
        _ => {
            return Err(
                "not a NIfTI file: the header size is neither 348 (NIfTI-1) nor 540 (NIfTI-2)"
                    .into(),
            )
        }
    };
    if b.len() < 348 {
        return Err(truncated(b.len(), "NIfTI", "at least 348"));
    }
    if v2 && b.len() < 540 {
        return Err(truncated(b.len(), "NIfTI-2", "540"));
    }
    Ok((v2, big))
}

/// The NIfTI header fields a label map needs, as numbers (a field that does not decode is 0).
struct NiftiHeader<'a> {
    v2: bool,
    magic: &'a [u8],
    datatype: f64,
    dim: Vec<f64>,
    pixdim: Vec<f64>,
    vox_offset: f64,
    slope: f64,
    inter: f64,
    qcode: f64,
    scode: f64,
    quat: Vec<f64>,
    qoff: Vec<f64>,
    srow: Vec<f64>,
}

impl<'a> NiftiHeader<'a> {
    /// Reads the fields at their NIfTI-1 or NIfTI-2 (`v2`) offsets.
    fn read(b: &'a [u8], v2: bool, big: bool) -> Self {
        let f = |o: usize, t: DType| decode(&b[o..], t, 1, big).map_or(0.0, |v| v[0]);
        let fs = |o: usize, t: DType, n: usize| -> Vec<f64> {
            decode(&b[o..], t, n, big).unwrap_or_else(|| vec![0.0; n])
        };
        if v2 {
            NiftiHeader {
                v2,
                magic: &b[4..7],
                datatype: f(12, DType::I16),
                dim: fs(16, DType::I64, 8),
                pixdim: fs(104, DType::F64, 8),
                vox_offset: f(168, DType::I64),
                slope: f(176, DType::F64),
                inter: f(184, DType::F64),
                qcode: f(344, DType::I32),
                scode: f(348, DType::I32),
                quat: fs(352, DType::F64, 3),
                qoff: fs(376, DType::F64, 3),
                srow: fs(400, DType::F64, 12),
            }
        } else {
            NiftiHeader {
                v2,
                magic: &b[344..347],
                datatype: f(70, DType::I16),
                dim: fs(40, DType::I16, 8),
                pixdim: fs(76, DType::F32, 8),
                vox_offset: f(108, DType::F32),
                slope: f(112, DType::F32),
                inter: f(116, DType::F32),
                qcode: f(252, DType::I16),
                scode: f(254, DType::I16),
                quat: fs(256, DType::F32, 3),
                qoff: fs(268, DType::F32, 3),
                srow: fs(280, DType::F32, 12),
            }
        }
    }

    /// The magic must be `n+1` / `n+2` (a single file with its data).
    fn check_magic(&self) -> Result<(), String> {
        let (magic, want) = (self.magic, if self.v2 { b"n+2" } else { b"n+1" });
        if magic == want {
            return Ok(());
        }
        Err(if magic == b"ni1" || magic == b"ni2" {
            "a NIfTI header without data (.hdr/.img pair): convert it to one .nii file, e.g. \
             with nibabel"
                .into()
        } else {
            format!(
                "bad NIfTI magic {:?}, expected {:?}",
                String::from_utf8_lossy(magic),
                String::from_utf8_lossy(want)
            )
        })
    }

    /// The three sizes from `dim`; every further dimension must be 1 (one 3-D volume).
    fn dims(&self) -> Result<[usize; 3], String> {
        let (dim, ndim) = (&self.dim, self.dim[0]);
        if !(1.0..=7.0).contains(&ndim) {
            return Err(format!("dim[0] = {ndim}, expected 1 to 7"));
        }
        let mut dims = [1usize; 3];
        for k in 0..7 {
            let d = if (k as f64) < ndim { dim[k + 1] } else { 1.0 };
            if !(1.0..1e12).contains(&d) {
                return Err(format!("dim[{}] = {d} is not a positive size", k + 1));
            }
            if k < 3 {
                dims[k] = d as usize;
            } else if d != 1.0 {
                return Err(format!(
                    "a {ndim}-D volume with dim[{}] = {d}: a label map has one 3-D volume",
                    k + 1
                ));
            }
        }
        Ok(dims)
    }

    /// The sample type named by `datatype` (scalar types only).
    fn dtype(&self) -> Result<DType, String> {
        Ok(match self.datatype as i64 {
            2 => DType::U8,
            4 => DType::I16,
            8 => DType::I32,
            16 => DType::F32,
            64 => DType::F64,
            256 => DType::I8,
            512 => DType::U16,
            768 => DType::U32,
            1024 => DType::I64,
            1280 => DType::U64,
            t => return Err(format!("NIfTI datatype {t} is not a scalar label type")),
        })
    }
}

/// nibabel's `get_best_affine` (see the module doc).
pub(crate) fn nifti_affine(
    dims: [usize; 3],
    pixdim: &[f64],
    qcode: f64,
    scode: f64,
    quat: &[f64],
    qoff: &[f64],
    srow: &[f64],
) -> [[f64; 4]; 3] {
    if scode > 0.0 {
        return [
            [srow[0], srow[1], srow[2], srow[3]],
            [srow[4], srow[5], srow[6], srow[7]],
            [srow[8], srow[9], srow[10], srow[11]],
        ];
    }
    let zooms = [pixdim[1], pixdim[2], pixdim[3]];
    if qcode > 0.0 {
        let (bq, cq, dq) = (quat[0], quat[1], quat[2]);
        // nibabel's quat2mat with w = sqrt(1 - b² - c² - d²), clamped at 0.
        let a = (1.0 - (bq * bq + cq * cq + dq * dq)).max(0.0).sqrt();
        let r = [
            [
                a * a + bq * bq - cq * cq - dq * dq,
                2.0 * (bq * cq - a * dq),
                2.0 * (bq * dq + a * cq),
            ],
            [
                2.0 * (bq * cq + a * dq),
                a * a + cq * cq - bq * bq - dq * dq,
                2.0 * (cq * dq - a * bq),
            ],
            [
                2.0 * (bq * dq - a * cq),
                2.0 * (cq * dq + a * bq),
                a * a + dq * dq - cq * cq - bq * bq,
            ],
        ];
        let qfac = if pixdim[0] < 0.0 { -1.0 } else { 1.0 };
        let z = [zooms[0], zooms[1], zooms[2] * qfac];
        return std::array::from_fn(|row| {
            [
                r[row][0] * z[0],
                r[row][1] * z[1],
                r[row][2] * z[2],
                qoff[row],
            ]
        });
    }
    // shape_zoom_affine with x_flip: origin at the centre voxel.
    let z = [-zooms[0], zooms[1], zooms[2]];
    std::array::from_fn(|row| {
        let mut r = [0.0; 4];
        r[row] = z[row];
        r[3] = -z[row] * (dims[row] as f64 - 1.0) / 2.0;
        r
    })
}
