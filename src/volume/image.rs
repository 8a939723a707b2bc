//! The label map in memory and the readers of its formats: NIfTI-1 and NIfTI-2 (`.nii`,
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

use std::path::{Path, PathBuf};

use crate::io::typed::{decode, inflate, DType, Packing};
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
    pub fn world(&self, ijk: [f64; 3]) -> [f64; 3] {
        let a = &self.affine;
        std::array::from_fn(|r| a[r][0] * ijk[0] + a[r][1] * ijk[1] + a[r][2] * ijk[2] + a[r][3])
    }

    /// Voxel sizes in mm: the lengths of the affine's columns.
    pub fn spacing(&self) -> [f64; 3] {
        std::array::from_fn(|c| {
            (0..3)
                .map(|r| self.affine[r][c] * self.affine[r][c])
                .sum::<f64>()
                .sqrt()
        })
    }
}

/// Extensions accepted by [`read_label_map`].
pub const LABEL_MAP_EXTENSIONS: &str = "nii, nii.gz, nrrd, nhdr, mha, mhd";

/// Whether `path` names a label map by its extension (case-insensitive, see
/// [`LABEL_MAP_EXTENSIONS`]).
pub fn is_label_map_path(path: &Path) -> bool {
    let s = path.to_string_lossy().to_ascii_lowercase();
    [".nii", ".nii.gz", ".nrrd", ".nhdr", ".mha", ".mhd"]
        .iter()
        .any(|e| s.ends_with(e))
}

/// Reads a label map, choosing the format by extension (see the module doc).
pub fn read_label_map(path: &Path) -> Result<LabelMap, IoError> {
    let s = path.to_string_lossy().to_ascii_lowercase();
    let read = || {
        crate::io::reject_directory(path)?;
        crate::io::read_bytes(path)
    };
    if s.ends_with(".nii") || s.ends_with(".nii.gz") {
        let bytes = crate::io::maybe_gunzip(path, read()?)?;
        parse_nifti(path, &bytes)
    } else if s.ends_with(".nrrd") || s.ends_with(".nhdr") {
        parse_nrrd(path, &read()?, &|p| crate::io::read_bytes(p))
    } else if s.ends_with(".mha") || s.ends_with(".mhd") {
        parse_metaimage(path, &read()?, &|p| crate::io::read_bytes(p))
    } else {
        Err(IoError::UnsupportedExtension {
            path: path.to_path_buf(),
            extension: path
                .extension()
                .map(|e| e.to_string_lossy().into_owned())
                .unwrap_or_default(),
            supported: LABEL_MAP_EXTENSIONS,
        })
    }
}

fn voxel_count(path: &Path, dims: [usize; 3]) -> Result<usize, IoError> {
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

fn values_of(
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

/// Parses NIfTI-1 or NIfTI-2 content (single file, `n+1` / `n+2`, already gunzipped).
pub(crate) fn parse_nifti(path: &Path, b: &[u8]) -> Result<LabelMap, IoError> {
    let bad = |m: String| IoError::format(path, m);
    if b.len() < 4 {
        return Err(bad(format!(
            "file is truncated: {} bytes, a NIfTI header has at least 348",
            b.len()
        )));
    }
    let le = i32::from_le_bytes([b[0], b[1], b[2], b[3]]);
    let be = i32::from_be_bytes([b[0], b[1], b[2], b[3]]);
    let (v2, big) = match (le, be) {
        (348, _) => (false, false),
        (_, 348) => (false, true),
        (540, _) => (true, false),
        (_, 540) => (true, true),
        _ => {
            return Err(bad(
                "not a NIfTI file: the header size is neither 348 (NIfTI-1) nor 540 (NIfTI-2)"
                    .into(),
            ))
        }
    };
    if b.len() < 348 {
        return Err(bad(format!(
            "file is truncated: {} bytes, a NIfTI header has at least 348",
            b.len()
        )));
    }
    if v2 && b.len() < 540 {
        return Err(bad(format!(
            "file is truncated: {} bytes, a NIfTI-2 header has 540",
            b.len()
        )));
    }
    let f = |o: usize, t: DType| decode(&b[o..], t, 1, big).map_or(0.0, |v| v[0]);
    let fs = |o: usize, t: DType, n: usize| -> Vec<f64> {
        decode(&b[o..], t, n, big).unwrap_or_else(|| vec![0.0; n])
    };
    let (magic, datatype, dim, pixdim, vox_offset, slope, inter, qcode, scode, quat, qoff, srow) =
        if v2 {
            (
                &b[4..7],
                f(12, DType::I16),
                fs(16, DType::I64, 8),
                fs(104, DType::F64, 8),
                f(168, DType::I64),
                f(176, DType::F64),
                f(184, DType::F64),
                f(344, DType::I32),
                f(348, DType::I32),
                fs(352, DType::F64, 3),
                fs(376, DType::F64, 3),
                fs(400, DType::F64, 12),
            )
        } else {
            (
                &b[344..347],
                f(70, DType::I16),
                fs(40, DType::I16, 8),
                fs(76, DType::F32, 8),
                f(108, DType::F32),
                f(112, DType::F32),
                f(116, DType::F32),
                f(252, DType::I16),
                f(254, DType::I16),
                fs(256, DType::F32, 3),
                fs(268, DType::F32, 3),
                fs(280, DType::F32, 12),
            )
        };
    let want = if v2 { b"n+2" } else { b"n+1" };
    if magic != want {
        return Err(bad(if magic == b"ni1" || magic == b"ni2" {
            "a NIfTI header without data (.hdr/.img pair): convert it to one .nii file, e.g. \
             with nibabel"
                .into()
        } else {
            format!(
                "bad NIfTI magic {:?}, expected {:?}",
                String::from_utf8_lossy(magic),
                String::from_utf8_lossy(want)
            )
        }));
    }
    let ndim = dim[0];
    if !(1.0..=7.0).contains(&ndim) {
        return Err(bad(format!("dim[0] = {ndim}, expected 1 to 7")));
    }
    let mut dims = [1usize; 3];
    for k in 0..7 {
        let d = if (k as f64) < ndim { dim[k + 1] } else { 1.0 };
        if !(1.0..1e12).contains(&d) {
            return Err(bad(format!("dim[{}] = {d} is not a positive size", k + 1)));
        }
        if k < 3 {
            dims[k] = d as usize;
        } else if d != 1.0 {
            return Err(bad(format!(
                "a {ndim}-D volume with dim[{}] = {d}: a label map has one 3-D volume",
                k + 1
            )));
        }
    }
    let dtype = match datatype as i64 {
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
        t => {
            return Err(bad(format!(
                "NIfTI datatype {t} is not a scalar label type"
            )))
        }
    };
    let n = voxel_count(path, dims)?;
    let off = if vox_offset >= 0.0 && vox_offset < b.len() as f64 + 1.0 {
        vox_offset as usize
    } else {
        return Err(bad(format!(
            "vox_offset {vox_offset} lies outside the file"
        )));
    };
    let off = off.max(if v2 { 540 } else { 348 });
    let mut values = values_of(path, b.get(off..).unwrap_or(&[]), dtype, n, big)?;
    if slope.is_finite() && slope != 0.0 && inter.is_finite() && !(slope == 1.0 && inter == 0.0) {
        for v in &mut values {
            *v = *v * slope + inter;
        }
    }
    let affine = nifti_affine(dims, &pixdim, qcode, scode, &quat, &qoff, &srow);
    Ok(LabelMap {
        dims,
        values,
        affine,
        format: if v2 { "nifti2" } else { "nifti1" },
    })
}

/// nibabel's `get_best_affine` (see the module doc).
fn nifti_affine(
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

// ---------------------------------------------------------------- NRRD and MetaImage

/// Reads a data file named by a detached header (`.nhdr`, `.mhd`), relative to its folder.
type DataFile<'a> = &'a dyn Fn(&Path) -> Result<Vec<u8>, IoError>;

/// Splits a text header from attached data: the header ends at the first empty line (NRRD) or
/// after the `ElementDataFile` line (MetaImage, `metaimage = true`).
fn split_header(b: &[u8], metaimage: bool) -> (Vec<(usize, &str)>, &[u8]) {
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

fn parse_floats(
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

fn data_path(header: &Path, name: &str) -> PathBuf {
    let p = Path::new(name);
    if p.is_absolute() {
        p.to_path_buf()
    } else {
        header.parent().unwrap_or(Path::new(".")).join(p)
    }
}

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

/// Parses MetaImage content: `.mha` with attached data or `.mhd` with an `ElementDataFile`.
pub(crate) fn parse_metaimage(
    path: &Path,
    b: &[u8],
    data_file: DataFile<'_>,
) -> Result<LabelMap, IoError> {
    let (lines, attached) = split_header(b, true);
    let mut get = std::collections::HashMap::new();
    for &(no, line) in &lines {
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
    let s = parse_floats(path, no, ds, 3, "DimSize")?;
    if s.iter()
        .any(|&x| !(x >= 1.0 && x.fract() == 0.0 && x < 1e9))
    {
        return Err(IoError::parse(
            path,
            no,
            "DimSize must be positive integers",
        ));
    }
    let dims = [s[0] as usize, s[1] as usize, s[2] as usize];
    let (no, et) = field("elementtype").ok_or_else(|| IoError::format(path, "no ElementType"))?;
    let dtype = match et {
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
    };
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
    let truthy = |k: &str| field(k).is_some_and(|(_, v)| v.eq_ignore_ascii_case("true"));
    let big = truthy("binarydatabyteordermsb") || truthy("elementbyteordermsb");
    let compressed = truthy("compresseddata");
    let n = voxel_count(path, dims)?;
    let (_, df) = field("elementdatafile").unwrap_or((0, "LOCAL"));
    let owned;
    let data: &[u8] = if df.eq_ignore_ascii_case("LOCAL") {
        attached
    } else {
        owned = data_file(&data_path(path, df))?;
        &owned
    };
    let nbytes = n.saturating_mul(dtype.size());
    let header_size: i64 = match field("headersize") {
        Some((no, v)) => v
            .parse()
            .map_err(|_| IoError::parse(path, no, "HeaderSize: expected an integer"))?,
        None => 0,
    };
    let values = if compressed {
        let raw = inflate(data, Packing::Zlib, nbytes).map_err(|e| IoError::format(path, e))?;
        values_of(path, &raw, dtype, n, big)?
    } else {
        let skip = if header_size < 0 {
            data.len().saturating_sub(nbytes)
        } else {
            header_size as usize
        };
        values_of(path, data.get(skip..).unwrap_or(&[]), dtype, n, big)?
    };
    // ITK: axis i is the i-th triple of TransformMatrix; its world is LPS.
    let affine = std::array::from_fn(|r| {
        let f = if r < 2 { -1.0 } else { 1.0 };
        [
            f * tm[r] * spacing[0],
            f * tm[3 + r] * spacing[1],
            f * tm[6 + r] * spacing[2],
            f * offset[r],
        ]
    });
    Ok(LabelMap {
        dims,
        values,
        affine,
        format: "metaimage",
    })
}
