//! Object File Format (OFF): hand-written line-based reader and writer (no crate needed).
//!
//! Accepted header keywords: `OFF` and the variants `COFF`, `NOFF`, `CNOFF`, `STOFF`, ...
//! (`[ST][C][N]OFF`). Because the reader takes the first 3 numbers of each vertex line and the
//! first `1 + n` numbers of each face line, the extra per-vertex colours, normals or texture
//! coordinates of those variants and trailing face colours are skipped without being parsed.
//! The counts `#V #F [#E]` may follow the keyword on the same line. `#` starts a comment
//! anywhere; blank lines are skipped. Rejected with a clear error: `4OFF`/`nOFF` (not 3-D) and
//! `OFF BINARY`. A vertex written across several lines is not supported.

use std::io::Write;
use std::path::Path;

use super::{atomic, decode_nonempty_text, fan_triangulate, numbered_lines, quote};
use super::{vertex_index, without_values};
use super::{IoError, LoadedMesh};
use crate::mesh::Mesh;

/// Parses OFF content held in memory; `path` is only used in error messages.
pub fn parse_off(path: &Path, bytes: &[u8]) -> Result<LoadedMesh, IoError> {
    let text = decode_nonempty_text(path, bytes)?;
    // Non-empty lines with comments removed.
    let mut lines = numbered_lines(text).filter_map(|(n, l)| {
        let content = l.split('#').next().unwrap_or_default();
        let words: Vec<&str> = content.split_ascii_whitespace().collect();
        (!words.is_empty()).then_some((n, words))
    });
    // Line number reported for "file ends ...": the last line, not the empty one after it.
    let last_line = text.lines().count().max(1);
    let [nv, nf] = read_header(path, &mut lines, last_line)?;
    let mut items = OffItems {
        path,
        lines,
        last_line,
        // Counts come from the file: never pre-allocate more than the text could hold.
        cap: bytes.len() / 4,
    };
    let positions = items.vertices(nv)?;
    let (faces, polygons_triangulated) = items.faces(nf, nv)?;
    without_values(path, positions, faces, polygons_triangulated)
}

/// Reads the keyword line (see the module doc) and the counts `#V #F [#E]`, on the keyword's
/// line or the next; returns `[#V, #F]`.
fn read_header<'a>(
    path: &Path,
    lines: &mut impl Iterator<Item = (usize, Vec<&'a str>)>,
    last_line: usize,
) -> Result<[usize; 2], IoError> {
    let Some((header_line, header)) = lines.next() else {
        return Err(IoError::format(path, "file contains only comments"));
    };
    let keyword = header[0];
    let body = keyword
        .strip_suffix("OFF")
        .map(|p| p.strip_prefix("ST").unwrap_or(p));
    match body {
        Some("" | "C" | "N" | "CN") => {}
        Some(p) if p.contains('4') || p.contains('n') => {
            return Err(IoError::parse(
                path,
                header_line,
                format!("{keyword} (non-3-D vertices) is not supported"),
            ))
        }
        _ => {
            return Err(IoError::parse(
                path,
                header_line,
                format!(
                    "expected an OFF header (OFF, COFF, NOFF, ...), found {}",
                    quote(keyword)
                ),
            ))
        }
    }
    if header.get(1) == Some(&"BINARY") {
        return Err(IoError::parse(
            path,
            header_line,
            "binary OFF is not supported",
        ));
    }
    let (counts_line, counts) = if header.len() > 1 {
        (header_line, header[1..].to_vec())
    } else {
        lines.next().ok_or_else(|| {
            IoError::parse(
                path,
                last_line,
                "file ends before the counts line '#V #F #E'",
            )
        })?
    };
    if counts.len() < 2 || counts.len() > 3 {
        return Err(IoError::parse(
            path,
            counts_line,
            format!(
                "expected counts '#V #F [#E]', found {} numbers",
                counts.len()
            ),
        ));
    }
    let mut parsed = [0usize; 2];
    for (slot, word) in parsed.iter_mut().zip(&counts) {
        *slot = parse_word(path, counts_line, "count", word)?;
    }
    Ok(parsed)
}

/// The vertex and face lines after the header.
struct OffItems<'p, I> {
    path: &'p Path,
    lines: I,
    last_line: usize,
    /// The most items to pre-allocate for.
    cap: usize,
}

impl<'p, 'a, I: Iterator<Item = (usize, Vec<&'a str>)>> OffItems<'p, I> {
    /// The line of item `i` of `n` (vertices or faces), or the error that the file ends before.
    fn next_item(
        &mut self,
        i: usize,
        n: usize,
        items: &str,
    ) -> Result<(usize, Vec<&'a str>), IoError> {
        self.lines.next().ok_or_else(|| {
            IoError::parse(
                self.path,
                self.last_line,
                format!("file ends after {i} of {n} {items}"),
            )
        })
    }

    /// Reads `nv` vertex lines: the first three numbers of each, finite.
    fn vertices(&mut self, nv: usize) -> Result<Vec<[f64; 3]>, IoError> {
        let path = self.path;
        let mut positions = Vec::with_capacity(nv.min(self.cap));
        for i in 0..nv {
            let (line, words) = self.next_item(i, nv, "vertices")?;
            if words.len() < 3 {
                return Err(IoError::parse(
                    path,
                    line,
                    format!("vertex {i} has {} coordinates, expected 3", words.len()),
                ));
            }
            let mut p = [0.0f64; 3];
            for (c, word) in p.iter_mut().zip(&words) {
                *c = parse_word(path, line, "coordinate", word)?;
                if !c.is_finite() {
                    return Err(IoError::parse(
                        path,
                        line,
                        format!("vertex {i} has a non-finite coordinate {c}"),
                    ));
                }
            }
            positions.push(p);
        }
        Ok(positions)
    }

    /// Reads `nf` face lines `k i1 .. ik` (indices below `nv`), fan-triangulated; returns the
    /// triangles and how many polygons were split.
    fn faces(&mut self, nf: usize, nv: usize) -> Result<(Vec<[u32; 3]>, usize), IoError> {
        let path = self.path;
        let mut faces = Vec::with_capacity(nf.min(self.cap));
        let mut polygons_triangulated = 0;
        let mut polygon: Vec<u32> = Vec::with_capacity(8);
        for i in 0..nf {
            let (line, words) = self.next_item(i, nf, "faces")?;
            let k: usize = parse_word(path, line, "vertex count", words[0])?;
            if k < 3 {
                return Err(IoError::parse(
                    path,
                    line,
                    format!("face has {k} vertices, at least 3 needed"),
                ));
            }
            if words.len() - 1 < k {
                return Err(IoError::parse(
                    path,
                    line,
                    format!("face announces {k} vertices but lists {}", words.len() - 1),
                ));
            }
            polygon.clear();
            for word in &words[1..=k] {
                let v: u64 = parse_word(path, line, "vertex index", word)?;
                let v = vertex_index(v, nv).ok_or_else(|| {
                    IoError::parse(
                        path,
                        line,
                        format!("face refers to vertex {v}, but the file has {nv} vertices"),
                    )
                })?;
                polygon.push(v);
            }
            if k > 3 {
                polygons_triangulated += 1;
            }
            fan_triangulate(&polygon, &mut faces);
        }
        Ok((faces, polygons_triangulated))
    }
}

/// Parses one number of the file, `what` naming it in the error ("cannot parse `what` `word`").
fn parse_word<T: std::str::FromStr>(
    path: &Path,
    line: usize,
    what: &str,
    word: &str,
) -> Result<T, IoError> {
    word.parse()
        .map_err(|_| IoError::parse(path, line, format!("cannot parse {what} {}", quote(word))))
}

/// Writes an OFF file atomically: `OFF`, a `# sphereshape` comment, `#V #F 0`, vertices with
/// the shortest decimal that parses back to the identical f64, then `3 a b c` faces (0-based).
pub(crate) fn write_off(path: &Path, mesh: &Mesh) -> Result<(), IoError> {
    atomic::write_atomic(path, |w| {
        writeln!(
            w,
            "OFF\n# sphereshape\n{} {} 0",
            mesh.num_vertices(),
            mesh.num_faces()
        )?;
        for [x, y, z] in mesh.positions() {
            writeln!(w, "{x:?} {y:?} {z:?}")?;
        }
        for [a, b, c] in mesh.faces() {
            writeln!(w, "3 {a} {b} {c}")?;
        }
        Ok(())
    })
}
