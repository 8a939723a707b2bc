//! A label map's format by its extension, and the reader it goes to.

use super::image::LabelMap;
use crate::io::IoError;
use std::path::Path;

/// Extensions accepted by `read_label_map`.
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
pub(crate) fn read_label_map(path: &Path) -> Result<LabelMap, IoError> {
    let s = path.to_string_lossy().to_ascii_lowercase();
    let read = || {
        crate::io::reject_directory(path)?;
        crate::io::read_bytes(path)
    };
    if s.ends_with(".nii") || s.ends_with(".nii.gz") {
        let bytes = crate::io::maybe_gunzip(path, read()?)?;
        super::nifti::parse_nifti(path, &bytes)
    } else if s.ends_with(".nrrd") || s.ends_with(".nhdr") {
        super::nrrd::parse_nrrd(path, &read()?, &|p| crate::io::read_bytes(p))
    } else if s.ends_with(".mha") || s.ends_with(".mhd") {
        super::metaimage::parse_metaimage(path, &read()?, &|p| crate::io::read_bytes(p))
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
