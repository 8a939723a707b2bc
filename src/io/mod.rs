//! Mesh and array file I/O: OBJ, PLY, OFF, STL, GIfTI (`.gii`), legacy VTK (`.vtk`) and VTK XML
//! PolyData (`.vtp`) meshes, per-vertex values in PLY, VTK, VTP and GIfTI (`.func.gii`,
//! `.shape.gii`), NumPy `.npy` arrays.
//!
//! Readers return a [`LoadedMesh`]: the validated [`Mesh`] plus what the conversion did
//! (polygons fan-triangulated, STL corners merged) and, for PLY, the extra per-vertex
//! properties. Vertex order always equals the file's vertex order and faces keep their order
//! and orientation, so per-vertex data computed later lines up with the source file.
//!
//! Every malformed input yields an [`IoError`] whose `Display` is one line naming the file and,
//! where it helps, the 1-based line or the 0-based element index. No reader panics on any
//! input; hand-written parsers are used where the crates could not guarantee that (see each
//! module). Every writer goes through [`atomic::write_atomic`], so a target file is either the
//! old one or the complete new one, never half-written.

pub(crate) mod atomic;
pub(crate) mod gifti;
pub(crate) mod npy;
pub(crate) mod obj;
pub(crate) mod off;
pub(crate) mod ply;
mod polydata;
pub(crate) mod stl;
pub(crate) mod typed;
pub(crate) mod vtk;
pub(crate) mod vtp;
pub(crate) mod xml;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::mesh::{Mesh, MeshError};

pub use atomic::write_atomic;
pub use gifti::read_gifti_data;
pub(crate) use gifti::{write_gifti_data, write_gifti_surface};
pub use npy::{
    parse_npy_f64_matrix, parse_npy_faces, parse_npy_points, read_npy_f64_matrix, read_npy_faces,
    read_npy_points, write_npy_f64_matrix, write_npy_faces, write_npy_positions, FaceDtype,
};
pub use obj::parse_obj;
pub use off::parse_off;
pub use ply::{parse_ply, write_ply_with_properties};
pub use stl::parse_stl;

/// Every error of the I/O stage. `Display` is a single line starting with the path.
///
/// The wrapped OS or mesh error is part of that line and deliberately not returned by
/// `source()`, so that `{}` alone is complete and an anyhow `{:#}` chain does not print the
/// cause twice; match on the variant to get at it.
#[derive(Debug, thiserror::Error)]
pub enum IoError {
    /// The operating system refused an open, read, write or rename.
    #[error("{}: {error}", path.display())]
    Io {
        /// File concerned (for a failed rename: the target).
        path: PathBuf,
        /// Underlying error.
        error: std::io::Error,
    },
    /// A text file is malformed at a given line.
    #[error("{}:{line}: {message}", path.display())]
    Parse {
        /// File concerned.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong, one line.
        message: String,
    },
    /// A record of a file (a PLY face, an STL triangle, an npy row) is malformed; used where
    /// line numbers do not exist or do not help (binary files).
    #[error("{}: {element} {index}: {message}", path.display())]
    Element {
        /// File concerned.
        path: PathBuf,
        /// Kind of record, e.g. `face`, `triangle`, `row`.
        element: String,
        /// 0-based index of the record among those of its kind, as stored in the file.
        index: usize,
        /// What is wrong, one line.
        message: String,
    },
    /// The file as a whole is malformed (bad header, truncated, empty, no faces, ...).
    #[error("{}: {message}", path.display())]
    Format {
        /// File concerned.
        path: PathBuf,
        /// What is wrong, one line.
        message: String,
    },
    /// The extension does not name a supported format for this operation.
    #[error("{}: {} (supported: {supported})", path.display(), if extension.is_empty() { "no file extension".to_string() } else { format!("unsupported extension '{extension}'") })]
    UnsupportedExtension {
        /// File concerned.
        path: PathBuf,
        /// The extension as found (empty if none).
        extension: String,
        /// Comma-separated list of supported extensions.
        supported: &'static str,
    },
    /// The data parsed fine but do not form a valid [`Mesh`] (non-finite coordinate, ...).
    #[error("{}: {error}", path.display())]
    Mesh {
        /// File concerned.
        path: PathBuf,
        /// Error of [`Mesh::new`].
        error: MeshError,
    },
    /// A writer was handed data it cannot store (wrong length, bad property name, ...); nothing
    /// was written.
    #[error("{}: cannot write: {message}", path.display())]
    InvalidInput {
        /// Target file.
        path: PathBuf,
        /// What is wrong, one line.
        message: String,
    },
}

impl IoError {
    /// The file the error is about.
    pub fn path(&self) -> &Path {
        match self {
            IoError::Io { path, .. }
            | IoError::Parse { path, .. }
            | IoError::Element { path, .. }
            | IoError::Format { path, .. }
            | IoError::UnsupportedExtension { path, .. }
            | IoError::Mesh { path, .. }
            | IoError::InvalidInput { path, .. } => path,
        }
    }

    pub(crate) fn io(path: &Path, error: std::io::Error) -> Self {
        IoError::Io {
            path: path.to_path_buf(),
            error,
        }
    }

    pub(crate) fn parse(path: &Path, line: usize, message: impl Into<String>) -> Self {
        IoError::Parse {
            path: path.to_path_buf(),
            line,
            message: one_line(&message.into()),
        }
    }

    pub(crate) fn element(
        path: &Path,
        element: &str,
        index: usize,
        message: impl Into<String>,
    ) -> Self {
        IoError::Element {
            path: path.to_path_buf(),
            element: element.to_string(),
            index,
            message: one_line(&message.into()),
        }
    }

    pub(crate) fn format(path: &Path, message: impl Into<String>) -> Self {
        IoError::Format {
            path: path.to_path_buf(),
            message: one_line(&message.into()),
        }
    }

    pub(crate) fn invalid_input(path: &Path, message: impl Into<String>) -> Self {
        IoError::InvalidInput {
            path: path.to_path_buf(),
            message: one_line(&message.into()),
        }
    }
}

/// A mesh read from a file, with what the reader had to do to produce it.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadedMesh {
    /// The mesh: positions #V by 3 in file order, faces #F by 3 in file order (polygons
    /// replaced in place by their fan triangles).
    pub mesh: Mesh,
    /// Extra per-vertex values, each with #V values converted to f64: PLY properties
    /// (everything scalar but `x`, `y`, `z`, e.g. `quality`, `red`, `nx`), VTK and VTP point
    /// data (multi-component arrays split into `name_0`, `name_1`, ..., VTK normals and vectors
    /// into `name_x`, `name_y`, `name_z`), the per-vertex arrays of a GIfTI surface file. Empty
    /// for OBJ, OFF and STL.
    pub vertex_properties: BTreeMap<String, Vec<f64>>,
    /// Number of input polygons with more than 3 corners that were fan-triangulated
    /// (a k-gon `v0 v1 ... v(k-1)` becomes `(v0, vi, vi+1)` for i = 1..k-2).
    pub polygons_triangulated: usize,
    /// STL only: corners minus unique vertices (3 #triangles − #V) after merging corners with
    /// equal coordinates; 0 for indexed formats, which are never merged.
    pub duplicate_vertices_merged: usize,
}

/// Extensions accepted by [`read_mesh`] (`gii` covers `.surf.gii`; `.gii.gz` is read too).
pub const READ_EXTENSIONS: &str = "obj, ply, off, stl, gii, vtk, vtp";
/// Extensions accepted by [`write_mesh`].
pub const WRITE_EXTENSIONS: &str = "obj, ply, off, gii, vtk, vtp";
/// Extensions accepted by [`write_mesh_with_values`]: the formats that hold per-vertex values
/// in the mesh file itself.
pub(crate) const VALUE_EXTENSIONS: &str = "ply, vtk, vtp";

/// Reads a mesh, choosing the format by extension (case-insensitive): obj, ply, off, stl,
/// gii (a GIfTI surface, `.surf.gii`, also gzipped as `.gii.gz`), vtk (legacy POLYDATA), vtp.
///
/// The whole file is read into memory first, then given to [`parse_mesh`]. See the format
/// modules for what each accepts.
pub fn read_mesh(path: &Path) -> Result<LoadedMesh, IoError> {
    reject_directory(path)?;
    // The extension is checked before the file is read, so an unsupported one is said first.
    parse_format(path)?;
    parse_mesh(path, &read_bytes(path)?)
}

/// Parses a mesh file's content held in memory, in the format `path`'s extension names (as
/// [`read_mesh`]; `path` is otherwise only used in error messages). A gzipped GIfTI
/// (`.gii.gz`, or `.gii` content starting with the gzip magic) is inflated first.
pub fn parse_mesh(path: &Path, bytes: &[u8]) -> Result<LoadedMesh, IoError> {
    match parse_format(path)? {
        "gii" => {
            let bytes = maybe_gunzip(path, bytes)?;
            gifti::gifti_to_mesh(path, &gifti::parse_gifti(path, &bytes)?)
        }
        "obj" => obj::parse_obj(path, bytes),
        "ply" => ply::parse_ply(path, bytes),
        "off" => off::parse_off(path, bytes),
        "stl" => stl::parse_stl(path, bytes),
        "vtk" => vtk::parse_vtk(path, bytes),
        _ => vtp::parse_vtp(path, bytes),
    }
}

/// The reader format of `path` by its extension (`.gii.gz` is `gii`), or the error naming the
/// supported ones.
fn parse_format(path: &Path) -> Result<&'static str, IoError> {
    let ext = extension(path);
    let gii_gz = ext == "gz"
        && path
            .to_string_lossy()
            .to_ascii_lowercase()
            .ends_with(".gii.gz");
    if gii_gz {
        return Ok("gii");
    }
    ["obj", "ply", "off", "stl", "gii", "vtk", "vtp"]
        .into_iter()
        .find(|&f| f == ext)
        .ok_or_else(|| IoError::UnsupportedExtension {
            path: path.to_path_buf(),
            extension: ext,
            supported: READ_EXTENSIONS,
        })
}

/// Writes a mesh atomically, choosing the format by extension (case-insensitive): obj, ply
/// (binary little endian, double coordinates), off, gii (GIfTI surface: float32 when lossless,
/// else float64), vtk (legacy binary POLYDATA), vtp. Coordinates round-trip bit for bit.
pub fn write_mesh(path: &Path, mesh: &Mesh) -> Result<(), IoError> {
    match extension(path).as_str() {
        "obj" => obj::write_obj(path, mesh),
        "ply" => ply::write_ply(path, mesh),
        "off" => off::write_off(path, mesh),
        "gii" => gifti::write_gifti_surface(path, mesh),
        "vtk" => vtk::write_vtk(path, mesh, &BTreeMap::new()),
        "vtp" => vtp::write_vtp(path, mesh, &BTreeMap::new()),
        other => Err(IoError::UnsupportedExtension {
            path: path.to_path_buf(),
            extension: other.to_string(),
            supported: WRITE_EXTENSIONS,
        }),
    }
}

/// Writes a mesh with per-vertex values (each #V long, in key order) atomically, choosing the
/// format by extension: ply (double properties), vtk (a `FIELD` of double point-data arrays),
/// vtp (Float64 `PointData` arrays). A GIfTI surface holds no values: write them beside it
/// with [`write_gifti_data`]. Bad names or lengths are [`IoError::InvalidInput`], nothing
/// written.
pub(crate) fn write_mesh_with_values(
    path: &Path,
    mesh: &Mesh,
    values: &BTreeMap<String, Vec<f64>>,
) -> Result<(), IoError> {
    match extension(path).as_str() {
        "ply" => ply::write_ply_with_properties(path, mesh, values),
        "vtk" => vtk::write_vtk(path, mesh, values),
        "vtp" => vtp::write_vtp(path, mesh, values),
        other => Err(IoError::UnsupportedExtension {
            path: path.to_path_buf(),
            extension: other.to_string(),
            supported: VALUE_EXTENSIONS,
        }),
    }
}

/// Extensions [`write_vertex_values`] accepts.
#[cfg_attr(not(feature = "cli"), allow(dead_code))]
pub(crate) const VERTEX_VALUE_EXTENSIONS: &str = "gii, ply, vtk, vtp";

/// Writes per-vertex values (each #V long, in key order) of `mesh` atomically, by extension:
/// gii (a GIfTI data file, `.func.gii` or `.shape.gii`: one array per value, for the mesh's
/// `.surf.gii`), or ply, vtk, vtp (the mesh with the values as point data, as
/// `write_mesh_with_values`). Bad names or lengths are [`IoError::InvalidInput`], nothing
/// written.
#[cfg_attr(not(feature = "cli"), allow(dead_code))]
pub(crate) fn write_vertex_values(
    path: &Path,
    mesh: &Mesh,
    values: &BTreeMap<String, Vec<f64>>,
) -> Result<(), IoError> {
    if extension(path) == "gii" {
        gifti::write_gifti_data(path, mesh.num_vertices(), values)
    } else {
        write_mesh_with_values(path, mesh, values)
    }
}

/// Gunzips the content of a `.gz` file (the whole file, gzip members concatenated), bounded by
/// [`GUNZIP_CAP`]; other content is borrowed as it is (not copied).
pub(crate) fn maybe_gunzip<'a>(
    path: &Path,
    bytes: &'a [u8],
) -> Result<std::borrow::Cow<'a, [u8]>, IoError> {
    if !bytes.starts_with(&[0x1f, 0x8b]) {
        return Ok(std::borrow::Cow::Borrowed(bytes));
    }
    typed::inflate(bytes, typed::Packing::Gzip, GUNZIP_CAP)
        .map(std::borrow::Cow::Owned)
        .map_err(|e| IoError::format(path, format!("gzip: {e}")))
}

/// Most bytes a gzipped file may expand to (4 GiB: a 1 mm whole-body label map is ~1 GiB).
pub(crate) const GUNZIP_CAP: usize = 1 << 32;

/// A directory where a file is expected is reported as such (not as a missing extension).
pub(crate) fn reject_directory(path: &Path) -> Result<(), IoError> {
    if path.is_dir() {
        return Err(IoError::format(path, "is a directory, not a file"));
    }
    Ok(())
}

/// Checks, before any work, that `path` can be written as an output: its extension is one of
/// `supported` (comma-separated, case-insensitive; empty accepts any), it is not a directory, and
/// its folder exists and accepts a new file (probed by creating and removing a temporary file,
/// as [`atomic::write_atomic`] will). Errors name the path and say what is wrong.
pub(crate) fn check_output(path: &Path, supported: &'static str) -> Result<(), IoError> {
    if path.is_dir() {
        return Err(IoError::format(
            path,
            "is a directory; give a file name for this output",
        ));
    }
    if !supported.is_empty() {
        let ext = extension(path);
        if !supported.split(',').any(|e| e.trim() == ext) {
            return Err(IoError::UnsupportedExtension {
                path: path.to_path_buf(),
                extension: ext,
                supported,
            });
        }
    }
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if !dir.is_dir() {
        return Err(IoError::format(
            path,
            format!(
                "cannot be written: the folder {} does not exist",
                dir.display()
            ),
        ));
    }
    let probe = dir.join(format!(".sphereshape-probe-{}", std::process::id()));
    match std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&probe)
    {
        Ok(_) => {
            let _ = std::fs::remove_file(&probe);
            Ok(())
        }
        // A probe left by a killed run of the same process id is still proof of writability.
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => Ok(()),
        Err(e) => Err(IoError::format(
            path,
            format!(
                "cannot be written: the folder {} refuses new files ({e})",
                dir.display()
            ),
        )),
    }
}

/// Creates the output folder `dir` (and its parents) before any work, and checks that it
/// accepts new files.
pub fn prepare_output_dir(dir: &Path) -> Result<(), IoError> {
    if dir.exists() && !dir.is_dir() {
        return Err(IoError::format(dir, "exists and is not a folder"));
    }
    std::fs::create_dir_all(dir).map_err(|e| IoError::io(dir, e))?;
    check_output(&dir.join("probe"), "")
}

fn extension(path: &Path) -> String {
    path.extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default()
}

/// Reads a whole file, mapping the OS error to [`IoError::Io`].
pub(crate) fn read_bytes(path: &Path) -> Result<Vec<u8>, IoError> {
    reject_directory(path)?;
    std::fs::read(path).map_err(|e| IoError::io(path, e))
}

/// Reads the whole file at `path` (see [`read_bytes`]) and hands its content to `parse`, the
/// in-memory reader of its format.
pub(crate) fn read_with<T>(
    path: &Path,
    parse: impl FnOnce(&Path, &[u8]) -> Result<T, IoError>,
) -> Result<T, IoError> {
    parse(path, &read_bytes(path)?)
}

/// Builds the mesh, turning the two "nothing there" cases into plain messages before
/// [`Mesh::new`] checks finiteness and indices.
pub(crate) fn build_mesh(
    path: &Path,
    positions: Vec<[f64; 3]>,
    faces: Vec<[u32; 3]>,
) -> Result<Mesh, IoError> {
    if positions.is_empty() {
        return Err(IoError::format(path, "file has no vertices"));
    }
    if faces.is_empty() {
        return Err(IoError::format(
            path,
            format!("file has {} vertices but no faces", positions.len()),
        ));
    }
    Mesh::new(positions, faces).map_err(|error| IoError::Mesh {
        path: path.to_path_buf(),
        error,
    })
}

/// The vertex index `v` as a `u32` when it names one of `nv` vertices.
pub(crate) fn vertex_index<T: TryInto<u32>>(v: T, nv: usize) -> Option<u32> {
    v.try_into().ok().filter(|&v| (v as usize) < nv)
}

/// The [`LoadedMesh`] of a format without vertex values: the checked mesh of `positions` and
/// `faces`, and how many polygons were split into triangles.
pub(crate) fn without_values(
    path: &Path,
    positions: Vec<[f64; 3]>,
    faces: Vec<[u32; 3]>,
    polygons_triangulated: usize,
) -> Result<LoadedMesh, IoError> {
    Ok(LoadedMesh {
        mesh: build_mesh(path, positions, faces)?,
        vertex_properties: BTreeMap::new(),
        polygons_triangulated,
        duplicate_vertices_merged: 0,
    })
}

/// Fan-triangulates the polygon `corners` (at least 3) into `out`: `[c0, ci, ci+1]` for each
/// `i` from 1 to #corners - 2.
pub(crate) fn fan_triangulate(corners: &[u32], out: &mut Vec<[u32; 3]>) {
    for pair in corners[1..].windows(2) {
        out.push([corners[0], pair[0], pair[1]]);
    }
}

/// Collapses line breaks and tabs of foreign messages (ply-rs uses `\n\t`) so that every
/// error stays on one line.
pub(crate) fn one_line(s: &str) -> String {
    if !s.contains(['\n', '\r', '\t']) {
        return s.to_string();
    }
    s.split(['\n', '\r', '\t'])
        .map(str::trim)
        .filter(|p| !p.is_empty())
        .collect::<Vec<_>>()
        .join(" ")
}

/// A CSV field (RFC 4180): the text as is, or, when it holds a comma, a double quote or a line
/// break, in double quotes with every double quote doubled. So a message with commas stays
/// one field of a valid CSV.
pub(crate) fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// Shortens a piece of file content quoted in a message, so that one garbage line cannot make
/// a message huge.
pub(crate) fn quote(s: &str) -> String {
    const MAX: usize = 40;
    let mut out: String = s.chars().take(MAX).collect();
    if s.chars().count() > MAX {
        out.push_str("...");
    }
    format!("{out:?}")
}

/// Splits text into lines with their 1-based numbers, accepting `\n` and `\r\n` endings and a
/// leading UTF-8 byte order mark.
pub(crate) fn numbered_lines(text: &str) -> impl Iterator<Item = (usize, &str)> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    text.split('\n')
        .enumerate()
        .map(|(i, l)| (i + 1, l.strip_suffix('\r').unwrap_or(l)))
}

/// Decodes a text file; a non-UTF-8 byte is reported with its line number.
pub(crate) fn decode_text<'a>(path: &Path, bytes: &'a [u8]) -> Result<&'a str, IoError> {
    match std::str::from_utf8(bytes) {
        Ok(s) => Ok(s),
        Err(e) => {
            let offset = e.valid_up_to();
            let line = 1 + bytes[..offset].iter().filter(|&&b| b == b'\n').count();
            Err(IoError::parse(
                path,
                line,
                "invalid UTF-8 (binary data in a text format?)",
            ))
        }
    }
}

/// The content of a text format: [`check_not_empty`], then [`decode_text`].
pub(crate) fn decode_nonempty_text<'a>(path: &Path, bytes: &'a [u8]) -> Result<&'a str, IoError> {
    check_not_empty(path, bytes)?;
    decode_text(path, bytes)
}

/// Empty or whitespace-only content gets this one message in every reader.
pub(crate) fn check_not_empty(path: &Path, bytes: &[u8]) -> Result<(), IoError> {
    if bytes.iter().all(u8::is_ascii_whitespace) {
        Err(IoError::format(path, "file is empty"))
    } else {
        Ok(())
    }
}
