//! A label map's format by its extension, and the reader it goes to.

use super::image::LabelMap;
use crate::io::IoError;
use std::path::Path;

/// Extensions accepted by `read_label_map`.
pub(crate) const LABEL_MAP_EXTENSIONS: &str = "nii, nii.gz, nrrd, nhdr, mha, mhd";

/// Whether `path` names a label map by its extension (case-insensitive, see
/// `LABEL_MAP_EXTENSIONS`).
pub fn is_label_map_path(path: &Path) -> bool {
    format_of(path).is_ok()
}

/// Reads a label map, choosing the format by extension (see the module doc); a detached data
/// file (`.nhdr`, `.mhd`) is read from beside its header.
pub(crate) fn read_label_map(path: &Path) -> Result<LabelMap, IoError> {
    crate::io::reject_directory(path)?;
    format_of(path)?;
    let bytes = crate::io::read_bytes(path)?;
    parse_label_map(path, &bytes, &|p| crate::io::read_bytes(p))
}

/// Parses a label map's file content held in memory, in the format `path`'s extension names
/// (`LABEL_MAP_EXTENSIONS`; `path` is otherwise only used in error messages and to resolve
/// a detached data file). A detached header's data file (`.nhdr`, `.mhd`) is read through
/// `data_file`, given the data file's path; a gzipped NIfTI is inflated first.
pub fn parse_label_map(
    path: &Path,
    bytes: &[u8],
    data_file: &dyn Fn(&Path) -> Result<Vec<u8>, IoError>,
) -> Result<LabelMap, IoError> {
    let map = match format_of(path)? {
        Format::Nifti => {
            let bytes = crate::io::maybe_gunzip(path, bytes)?;
            super::nifti::parse_nifti(path, &bytes)?
        }
        Format::Nrrd => super::nrrd::parse_nrrd(path, bytes, data_file)?,
        Format::MetaImage => super::metaimage::parse_metaimage(path, bytes, data_file)?,
    };
    // A header number that overflows (`1e999`, or an infinite or NaN float in a binary header)
    // would put every vertex at infinity.
    for (r, row) in map.affine.iter().enumerate() {
        if let Some(c) = row.iter().position(|x| !x.is_finite()) {
            return Err(IoError::format(
                path,
                format!(
                    "the voxel-to-world transform is not finite (row {r}, column {c}: {}); \
                     check the header's spacing, origin and direction",
                    row[c]
                ),
            ));
        }
    }
    Ok(map)
}

/// The three label-map formats.
enum Format {
    Nifti,
    Nrrd,
    MetaImage,
}

/// The format of `path` by its extension, or the error naming the supported ones.
fn format_of(path: &Path) -> Result<Format, IoError> {
    let s = path.to_string_lossy().to_ascii_lowercase();
    if s.ends_with(".nii") || s.ends_with(".nii.gz") {
        Ok(Format::Nifti)
    } else if s.ends_with(".nrrd") || s.ends_with(".nhdr") {
        Ok(Format::Nrrd)
    } else if s.ends_with(".mha") || s.ends_with(".mhd") {
        Ok(Format::MetaImage)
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
