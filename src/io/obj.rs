//! Wavefront OBJ: hand-written reader, writer with bit-exact coordinates.
//!
//! The reader is hand-written rather than built on `tobj` because `tobj` 4 (checked in its
//! source) re-indexes vertices in order of first use and splits them per `o`/`g`/`usemtl` group,
//! drops unreferenced vertices, silently skips unknown lines (so random text loads as an empty
//! model), with `triangulate` turns 1- and 2-vertex faces into degenerate triangles, divides
//! by `w`, and reports errors without a line number. Here vertex `i` is the i-th `v` line and
//! every error names its line.
//!
//! Accepted: `v x y z [w | r g b ...]` (values after z ignored); `f` with `i`, `i/t`, `i//n`
//! or `i/t/n` corners, negative (relative) indices, forward references; polygons with more than
//! 3 corners are fan-triangulated. Ignored statements: `vt vn vp o g s usemtl mtllib l p`,
//! free-form geometry statements and `#` comments. Any other statement is an error (so that
//! random text fails at line 1 instead of loading as nothing). Not supported: `\` line
//! continuation.

use std::io::Write;
use std::path::Path;

use super::without_values;
use super::{atomic, decode_nonempty_text, fan_triangulate, numbered_lines, quote};
use super::{IoError, LoadedMesh};
use crate::mesh::Mesh;

/// Statements that carry no surface geometry; skipped without checking their arguments.
#[rustfmt::skip]
const IGNORED: &[&str] = &[
    "vt", "vn", "vp", "o", "g", "s", "usemtl", "mtllib", "l", "p", "cstype", "deg", "bmat",
    "step", "curv", "curv2", "surf", "parm", "trim", "hole", "scrv", "sp", "end", "con", "mg",
    "bevel", "c_interp", "d_interp", "lod", "shadow_obj", "trace_obj", "maplib", "usemap",
    "ctech", "stech", "call", "csh",
];

/// Parses OBJ content held in memory; `path` is only used in error messages.
pub fn parse_obj(path: &Path, bytes: &[u8]) -> Result<LoadedMesh, IoError> {
    let text = decode_nonempty_text(path, bytes)?;

    // Capacity guessed from the byte count alone (a triangle OBJ has ~2 faces per vertex and
    // ~25-35 bytes per line): avoids most regrowth without trusting anything in the file.
    let mut positions: Vec<[f64; 3]> = Vec::with_capacity(bytes.len() / 90);
    let mut faces: Vec<[u32; 3]> = Vec::with_capacity(bytes.len() / 45);
    let mut polygons_triangulated = 0usize;
    let mut polygon: Vec<u32> = Vec::with_capacity(8);
    // Positive indices beyond the vertices seen so far (forward references) are legal only if
    // the vertex appears later. Only the largest one is kept (memory independent of how many
    // there are); if it is out of range at the end, a second pass finds the first bad line.
    let mut max_forward: u64 = 0;

    for (line_no, line) in numbered_lines(text) {
        let mut words = line.split_ascii_whitespace();
        let Some(keyword) = words.next() else {
            continue;
        };
        if keyword.starts_with('#') {
            continue;
        }
        match keyword {
            "v" => {
                let mut xyz = [0.0f64; 3];
                for (axis, c) in xyz.iter_mut().enumerate() {
                    let Some(word) = words.next() else {
                        return Err(IoError::parse(
                            path,
                            line_no,
                            format!("vertex has {axis} coordinates, expected 3"),
                        ));
                    };
                    *c = parse_coordinate(path, line_no, word)?;
                }
                if let Some(bad) = xyz.iter().find(|c| !c.is_finite()) {
                    return Err(IoError::parse(
                        path,
                        line_no,
                        format!(
                            "vertex {} has a non-finite coordinate {bad}",
                            positions.len()
                        ),
                    ));
                }
                positions.push(xyz);
            }
            "f" => {
                polygon.clear();
                for word in words {
                    let index = parse_corner(path, line_no, word, positions.len())?;
                    if index as usize >= positions.len() {
                        max_forward = max_forward.max(u64::from(index) + 1);
                    }
                    polygon.push(index);
                }
                if polygon.len() < 3 {
                    return Err(IoError::parse(
                        path,
                        line_no,
                        format!("face has {} vertices, at least 3 needed", polygon.len()),
                    ));
                }
                if polygon.len() > 3 {
                    polygons_triangulated += 1;
                }
                fan_triangulate(&polygon, &mut faces);
            }
            k if IGNORED.contains(&k) => {}
            other => {
                return Err(IoError::parse(
                    path,
                    line_no,
                    format!("unknown OBJ statement {}", quote(other)),
                ))
            }
        }
    }

    if max_forward > positions.len() as u64 {
        let (line, index) =
            first_reference_beyond(text, positions.len() as u64).unwrap_or((0, max_forward));
        return Err(IoError::parse(
            path,
            line,
            format!(
                "face refers to vertex {index}, but the file has {} vertices",
                positions.len()
            ),
        ));
    }

    without_values(path, positions, faces, polygons_triangulated)
}

/// The first `(line, 1-based index)` of a face corner with a positive vertex index above
/// `count` (the file was parsed once already, so every corner is well-formed).
fn first_reference_beyond(text: &str, count: u64) -> Option<(usize, u64)> {
    numbered_lines(text).find_map(|(line_no, line)| {
        let mut words = line.split_ascii_whitespace();
        if words.next() != Some("f") {
            return None;
        }
        words
            .filter_map(|w| w.split('/').next()?.parse::<i64>().ok())
            .find(|&i| i > 0 && i as u64 > count)
            .map(|i| (line_no, i as u64))
    })
}

fn parse_coordinate(path: &Path, line: usize, word: &str) -> Result<f64, IoError> {
    word.parse::<f64>().map_err(|_| {
        IoError::parse(
            path,
            line,
            format!("cannot parse coordinate {}", quote(word)),
        )
    })
}

/// Resolves one face corner `i[/t[/n]]` to a 0-based vertex index. Texture and normal indices
/// must be integers if present but are otherwise ignored. `defined` is the number of `v` lines
/// before this one, the base of negative indices.
fn parse_corner(path: &Path, line: usize, word: &str, defined: usize) -> Result<u32, IoError> {
    let bad = |msg: String| IoError::parse(path, line, msg);
    let mut parts = word.split('/');
    let vertex = parts.next().unwrap_or_default();
    for (n, part) in parts.enumerate() {
        if n >= 2 || (!part.is_empty() && part.parse::<i64>().is_err()) {
            return Err(bad(format!("cannot parse face corner {}", quote(word))));
        }
    }
    let Ok(index) = vertex.parse::<i64>() else {
        return Err(bad(format!("cannot parse face corner {}", quote(word))));
    };
    let resolved = match index {
        0 => {
            return Err(bad(
                "vertex index 0 is invalid (OBJ indices start at 1)".to_string()
            ))
        }
        i if i > 0 => i - 1,
        i => {
            let r = defined as i64 + i;
            if r < 0 {
                return Err(bad(format!(
                    "relative vertex index {i}, but only {defined} vertices are defined before this line"
                )));
            }
            r
        }
    };
    u32::try_from(resolved)
        .ok()
        .filter(|&r| r < u32::MAX)
        .ok_or_else(|| bad(format!("vertex index {index} exceeds the u32 range")))
}

/// Writes an OBJ file atomically: a `# sphereshape` header with the counts, one `v` line per
/// vertex with the shortest decimal that parses back to the identical f64 (Rust's `{:?}`), and
/// 1-based `f` lines in face order.
pub(crate) fn write_obj(path: &Path, mesh: &Mesh) -> Result<(), IoError> {
    atomic::write_atomic(path, |w| {
        writeln!(
            w,
            "# sphereshape\n# {} vertices, {} faces",
            mesh.num_vertices(),
            mesh.num_faces()
        )?;
        for [x, y, z] in mesh.positions() {
            writeln!(w, "v {x:?} {y:?} {z:?}")?;
        }
        for [a, b, c] in mesh.faces() {
            writeln!(
                w,
                "f {} {} {}",
                u64::from(*a) + 1,
                u64::from(*b) + 1,
                u64::from(*c) + 1
            )?;
        }
        Ok(())
    })
}
