//! The label map in memory and what its format readers share (counts checked against the
//! bytes, values decoded, text headers split); the readers of its formats: NIfTI-1 and NIfTI-2 (`.nii`,
//! `.nii.gz`), NRRD (`.nrrd`, `.nhdr` with its data file) and MetaImage (`.mha`, `.mhd` with
//! its data file).
//!
//! World coordinates are RAS millimetres (x to the Right, y Anterior, z Superior), the
//! convention of NIfTI, nibabel, FreeSurfer and 3D Slicer:
//! - NIfTI: nibabel's `get_best_affine` (the sform if `sform_code > 0`, else the qform from
//!   its quaternion and `pixdim[0]` as qfac if `qform_code > 0`, else the pixdim scaling with x
//!   flipped about the volume's centre, nibabel's `shape_zoom_affine`); `scl_slope` and
//!   `scl_inter` applied when the slope is non-zero and finite.
//! - NRRD: `space origin` + Σ index_i · `space directions`_i (pynrrd's `space directions` and
//!   `space origin`), in the file's `space`: LPS (`left-posterior-superior`, as SimpleITK and
//!   ITK report every image) has x and y negated into RAS; RAS is kept; `spacings` without a
//!   space give an axis-aligned grid at the origin.
//! - MetaImage: `Offset` + Σ index_i · `ElementSpacing`_i · axis_i, axis_i the i-th triple of
//!   `TransformMatrix` (ITK's MetaImageIO reading; ITK's world is LPS), negated in x and y.
//!
//! No well-kept crate covers these: the `nifti` crate describes itself as a NIfTI-1.1 reader
//! and pulls ndarray with it; no NRRD or MetaImage crate is maintained. The headers are fixed layouts (NIfTI) or `key: value`
//! lines (NRRD, MetaImage); the gzip and zlib streams go through flate2 with a cap on what
//! they expand to. Every count is checked against the bytes present before anything is
//! allocated.

//!
//! Layout: the NIfTI reader in `nifti.rs`, NRRD in `nrrd.rs`, MetaImage in `metaimage.rs`, the
//! choice by extension in `formats.rs`.

use std::path::{Path, PathBuf};

use crate::io::typed::{decode, DType};
use crate::io::IoError;

/// A 3-D label map (or any scalar volume): voxel values in x-fastest (Fortran) order and the
/// voxel-index-to-world affine.
#[derive(Debug, Clone, PartialEq)]
pub struct LabelMap {
    /// Voxels along the three index axes (i, j, k).
    pub dims: [usize; 3],
    /// Voxel values, `dims[0]·dims[1]·dims[2]` of them, index `i + dims[0]·(j + dims[1]·k)`,
    /// after the format's scaling (NIfTI `scl_slope`, `scl_inter`).
    pub values: Vec<f64>,
    /// Voxel index (i, j, k, 1) to world RAS millimetres: rows x, y, z of a 3 × 4 matrix.
    pub affine: [[f64; 4]; 3],
    /// The format read: `nifti1`, `nifti2`, `nrrd` or `metaimage`.
    pub format: &'static str,
}

impl LabelMap {
    /// World RAS coordinates of a (fractional) voxel index.
    pub(crate) fn world(&self, ijk: [f64; 3]) -> [f64; 3] {
        let a = &self.affine;
        std::array::from_fn(|r| a[r][0] * ijk[0] + a[r][1] * ijk[1] + a[r][2] * ijk[2] + a[r][3])
    }

    /// Voxel sizes in mm: the lengths of the affine's columns.
    pub(crate) fn spacing(&self) -> [f64; 3] {
        std::array::from_fn(|c| {
            (0..3)
                .map(|r| self.affine[r][c] * self.affine[r][c])
                .sum::<f64>()
                .sqrt()
        })
    }
}

pub(crate) fn voxel_count(path: &Path, dims: [usize; 3]) -> Result<usize, IoError> {
    let n = dims
        .iter()
        .try_fold(1usize, |a, &d| a.checked_mul(d))
        .ok_or_else(|| IoError::format(path, format!("dimensions {dims:?} overflow")))?;
    if n == 0 {
        return Err(IoError::format(
            path,
            format!("dimensions {dims:?}: empty volume"),
        ));
    }
    Ok(n)
}

pub(crate) fn values_of(
    path: &Path,
    raw: &[u8],
    dtype: DType,
    n: usize,
    big: bool,
) -> Result<Vec<f64>, IoError> {
    let need = n.saturating_mul(dtype.size());
    decode(raw, dtype, n, big).ok_or_else(|| {
        IoError::format(
            path,
            format!(
                "file is truncated: {n} voxels need {need} bytes of data, {} are present",
                raw.len()
            ),
        )
    })
}

// ---------------------------------------------------------------- NIfTI

// ---------------------------------------------------------------- NRRD and MetaImage headers

/// Reads a data file named by a detached header (`.nhdr`, `.mhd`), relative to its folder.
pub(crate) type DataFile<'a> = &'a dyn Fn(&Path) -> Result<Vec<u8>, IoError>;

/// Splits a text header from attached data: the header ends at the first empty line (NRRD) or
/// after the `ElementDataFile` line (MetaImage, `metaimage = true`).
pub(crate) fn split_header(b: &[u8], metaimage: bool) -> (Vec<(usize, &str)>, &[u8]) {
    let mut lines = Vec::new();
    let mut pos = 0;
    let mut no = 0;
    while pos < b.len() {
        let end = b[pos..]
            .iter()
            .position(|&c| c == b'\n')
            .map_or(b.len(), |e| pos + e);
        no += 1;
        let line = std::str::from_utf8(&b[pos..end]).unwrap_or("\u{fffd}");
        let line = line.strip_suffix('\r').unwrap_or(line);
        pos = (end + 1).min(b.len());
        if !metaimage && line.is_empty() {
            break;
        }
        lines.push((no, line));
        if metaimage
            && line
                .trim_start()
                .to_ascii_lowercase()
                .starts_with("elementdatafile")
        {
            break;
        }
        if lines.len() > 10_000 {
            break;
        }
    }
    (lines, &b[pos..])
}

pub(crate) fn parse_floats(
    path: &Path,
    line: usize,
    s: &str,
    n: usize,
    what: &str,
) -> Result<Vec<f64>, IoError> {
    let v: Vec<f64> = s
        .split(|c: char| c.is_whitespace() || c == ',' || c == '(' || c == ')')
        .filter(|w| !w.is_empty())
        .map(|w| w.parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| {
            IoError::parse(
                path,
                line,
                format!("{what}: expected numbers, got {}", crate::io::quote(s)),
            )
        })?;
    if v.len() != n || v.iter().any(|x| !x.is_finite()) {
        return Err(IoError::parse(
            path,
            line,
            format!(
                "{what}: expected {n} finite numbers, got {}",
                crate::io::quote(s)
            ),
        ));
    }
    Ok(v)
}

/// Parses a `sizes` / `DimSize` value: three positive integers (`what` names the field in the
/// messages).
pub(crate) fn parse_sizes(
    path: &Path,
    line: usize,
    s: &str,
    what: &str,
) -> Result<[usize; 3], IoError> {
    let v = parse_floats(path, line, s, 3, what)?;
    if v.iter()
        .any(|&x| !(x >= 1.0 && x.fract() == 0.0 && x < 1e9))
    {
        return Err(IoError::parse(
            path,
            line,
            format!("{what} must be positive integers"),
        ));
    }
    Ok([v[0] as usize, v[1] as usize, v[2] as usize])
}

/// The data bytes of a text header: the attached bytes, or the file `name` beside the header.
pub(crate) fn header_data<'a>(
    path: &Path,
    attached: &'a [u8],
    name: Option<&str>,
    data_file: DataFile<'_>,
) -> Result<std::borrow::Cow<'a, [u8]>, IoError> {
    Ok(match name {
        Some(name) => std::borrow::Cow::Owned(data_file(&data_path(path, name))?),
        None => std::borrow::Cow::Borrowed(attached),
    })
}

/// Decodes `n` voxels of `dtype` from `data` after its first `skip` bytes (none left when
/// `skip` passes the end).
pub(crate) fn values_after(
    path: &Path,
    data: &[u8],
    skip: usize,
    dtype: DType,
    n: usize,
    big: bool,
) -> Result<Vec<f64>, IoError> {
    values_of(path, data.get(skip..).unwrap_or(&[]), dtype, n, big)
}

pub(crate) fn data_path(header: &Path, name: &str) -> PathBuf {
    let p = Path::new(name);
    if p.is_absolute() {
        p.to_path_buf()
    } else {
        header.parent().unwrap_or(Path::new(".")).join(p)
    }
}
