//! STL (ascii and binary) reader on `stl_io`, producing an indexed mesh by merging corners.
//!
//! `stl_io::read_stl` probes for ascii by a first line starting with `"solid "` and otherwise
//! reads binary; it already merges corners whose f32 coordinates are bitwise equal. We instead
//! iterate `stl_io::create_stl_reader` ourselves, because that gives the triangle index for
//! error messages and lets us fix two detection failures first:
//! * a binary file whose 80-byte header starts with `solid` (common among exporters) is
//!   recognised by its exact size `84 + 50 n` and its first bytes are masked before `stl_io`
//!   sees it, so it is not parsed as ascii;
//! * an ascii file starting with a bare `solid` line gets the space `stl_io` requires.
//!
//! A file starting with `solid` whose first KiB is not all ASCII text is also taken as binary.
//! A binary file shorter than its triangle count announces is reported as truncated before
//! parsing; bytes after the last triangle are ignored. Ascii coordinates are parsed as f32 by
//! `stl_io` (STL stores f32), then widened exactly to f64; `stl_io` stops at the first
//! `endsolid`.
//!
//! Corners are merged when their coordinates are equal as numbers (bitwise equal, with `-0.0`
//! identified with `0.0`), keeping the first occurrence's order. Then
//! [`LoadedMesh::duplicate_vertices_merged`] = 3 #triangles − #V, e.g. 36 − 8 = 28 for a cube.

use std::borrow::Cow;
use std::collections::{BTreeMap, HashMap};
use std::io::Cursor;
use std::path::Path;

use super::{build_mesh, check_not_empty, IoError, LoadedMesh};

/// Parses STL content held in memory; `path` is only used in error messages.
pub fn parse_stl(path: &Path, bytes: &[u8]) -> Result<LoadedMesh, IoError> {
    check_not_empty(path, bytes)?;
    let declared = bytes
        .get(80..84)
        .map(|b| u64::from(u32::from_le_bytes([b[0], b[1], b[2], b[3]])));
    let binary_size = declared.map(|n| 84 + 50 * n);
    let exact_binary = binary_size == Some(bytes.len() as u64);
    let starts_solid = bytes.starts_with(b"solid");
    // Ascii STL is plain text; binary triangle data almost always contains NUL or non-ASCII
    // bytes early on, which tells a truncated binary file with a `solid` header from ascii.
    let looks_text = bytes.iter().take(1024).all(|&b| b.is_ascii() && b != 0);

    let data: Cow<[u8]> = if starts_solid && looks_text && !exact_binary {
        if bytes.get(5).is_some_and(|&b| b == b'\n' || b == b'\r') {
            let mut v = Vec::with_capacity(bytes.len() + 1);
            v.extend_from_slice(b"solid ");
            v.extend_from_slice(&bytes[5..]);
            Cow::Owned(v)
        } else {
            Cow::Borrowed(bytes)
        }
    } else {
        let (Some(n), Some(size)) = (declared, binary_size) else {
            return Err(IoError::format(
                path,
                format!(
                    "not an STL file: {} bytes, too short for a binary STL (84-byte header) \
                     and not starting with 'solid'",
                    bytes.len()
                ),
            ));
        };
        if (bytes.len() as u64) < size {
            return Err(IoError::format(
                path,
                format!(
                    "truncated binary STL: the header announces {n} triangles ({size} bytes), \
                     but the file has {} bytes",
                    bytes.len()
                ),
            ));
        }
        if starts_solid {
            let mut v = bytes.to_vec();
            v[..5].copy_from_slice(b"SOLID");
            Cow::Owned(v)
        } else {
            Cow::Borrowed(bytes)
        }
    };

    let mut cursor = Cursor::new(data.as_ref());
    let triangles = stl_io::create_stl_reader(&mut cursor)
        .map_err(|e| IoError::format(path, format!("cannot read STL: {e}")))?;

    let mut positions: Vec<[f64; 3]> = Vec::new();
    let mut faces: Vec<[u32; 3]> = Vec::new();
    let mut index_of: HashMap<[u32; 3], u32> = HashMap::new();
    for (t, triangle) in triangles.enumerate() {
        let triangle = triangle
            .map_err(|e| IoError::element(path, "triangle", t, format!("malformed STL: {e}")))?;
        let mut face = [0u32; 3];
        for (slot, vertex) in face.iter_mut().zip(triangle.vertices.iter()) {
            // Adding 0.0 turns -0.0 into +0.0 and leaves every other value unchanged.
            let key = vertex.0.map(|c| (c + 0.0).to_bits());
            let next = u32::try_from(positions.len()).map_err(|_| {
                IoError::format(path, "more than 2^32 distinct vertices".to_string())
            })?;
            *slot = *index_of.entry(key).or_insert_with(|| {
                positions.push(vertex.0.map(f64::from));
                next
            });
        }
        faces.push(face);
    }
    let merged = 3 * faces.len() - positions.len();
    let mesh = build_mesh(path, positions, faces)?;
    Ok(LoadedMesh {
        mesh,
        vertex_properties: BTreeMap::new(),
        polygons_triangulated: 0,
        duplicate_vertices_merged: merged,
    })
}
