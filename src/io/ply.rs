//! Stanford PLY: reader on `ply-rs-bw`, hand-written binary writer.
//!
//! Reading accepts `ascii`, `binary_little_endian` and `binary_big_endian`. The `vertex`
//! element needs scalar `x`, `y`, `z` of any numeric type; every other scalar vertex property
//! is returned in [`LoadedMesh::vertex_properties`] converted to f64 (list-valued vertex
//! properties are skipped). The `face` element needs an integer list `vertex_indices` (or
//! `vertex_index`); polygons are fan-triangulated. Other elements are parsed and ignored.
//! As in `ply-rs-bw`, values after the declared ones on an ascii element line are ignored.
//!
//! `ply-rs-bw` does the header grammar and payload decoding; its errors are converted to one
//! line. Before decoding, element counts are checked against the bytes that follow the header,
//! so a corrupt count fails at once instead of looping or allocating for billions of elements.
//!
//! Writing is hand-written (a dozen header lines and `to_le_bytes`): binary little endian,
//! `double x, y, z` plus optional extra `double` properties, faces as
//! `list uchar int vertex_indices`.

use std::collections::BTreeMap;
use std::io::{Cursor, Write};
use std::path::Path;

use ply_rs_bw::parser::{Parser, Reader};
use ply_rs_bw::ply::{
    ElementDef, Encoding, Header, PropertyAccess, PropertyAccessResult, PropertyType, ScalarType,
};

use super::{atomic, build_mesh, check_not_empty, quote, IoError, LoadedMesh};
use crate::mesh::Mesh;

/// One decoded element of any kind. The parser calls the setters in header order, so
/// `scalars[k]` is the k-th scalar property of the element; the face list is kept only under
/// the names we use.
#[derive(Debug, Default)]
struct Row {
    scalars: Vec<f64>,
    indices: Option<Vec<i64>>,
}

fn is_index_list(name: &str) -> bool {
    name == "vertex_indices" || name == "vertex_index"
}

impl Row {
    fn scalar(&mut self, v: f64) -> PropertyAccessResult {
        self.scalars.push(v);
        PropertyAccessResult::Set
    }

    fn list<T: Copy + Into<i64>>(&mut self, name: &str, v: &[T]) -> PropertyAccessResult {
        if is_index_list(name) && self.indices.is_none() {
            self.indices = Some(v.iter().map(|&x| x.into()).collect());
        }
        PropertyAccessResult::Ignored
    }
}

impl PropertyAccess for Row {
    fn new() -> Self {
        Row::default()
    }
    fn set_char(&mut self, _: &str, v: i8) -> PropertyAccessResult {
        self.scalar(f64::from(v))
    }
    fn set_uchar(&mut self, _: &str, v: u8) -> PropertyAccessResult {
        self.scalar(f64::from(v))
    }
    fn set_short(&mut self, _: &str, v: i16) -> PropertyAccessResult {
        self.scalar(f64::from(v))
    }
    fn set_ushort(&mut self, _: &str, v: u16) -> PropertyAccessResult {
        self.scalar(f64::from(v))
    }
    fn set_int(&mut self, _: &str, v: i32) -> PropertyAccessResult {
        self.scalar(f64::from(v))
    }
    fn set_uint(&mut self, _: &str, v: u32) -> PropertyAccessResult {
        self.scalar(f64::from(v))
    }
    fn set_float(&mut self, _: &str, v: f32) -> PropertyAccessResult {
        self.scalar(f64::from(v))
    }
    fn set_double(&mut self, _: &str, v: f64) -> PropertyAccessResult {
        self.scalar(v)
    }
    fn set_list_char(&mut self, name: &str, v: Vec<i8>) -> PropertyAccessResult {
        self.list(name, &v)
    }
    fn set_list_uchar(&mut self, name: &str, v: Vec<u8>) -> PropertyAccessResult {
        self.list(name, &v)
    }
    fn set_list_short(&mut self, name: &str, v: Vec<i16>) -> PropertyAccessResult {
        self.list(name, &v)
    }
    fn set_list_ushort(&mut self, name: &str, v: Vec<u16>) -> PropertyAccessResult {
        self.list(name, &v)
    }
    fn set_list_int(&mut self, name: &str, v: Vec<i32>) -> PropertyAccessResult {
        self.list(name, &v)
    }
    fn set_list_uint(&mut self, name: &str, v: Vec<u32>) -> PropertyAccessResult {
        self.list(name, &v)
    }
    fn set_list_float(&mut self, _: &str, _: Vec<f32>) -> PropertyAccessResult {
        PropertyAccessResult::Ignored
    }
    fn set_list_double(&mut self, _: &str, _: Vec<f64>) -> PropertyAccessResult {
        PropertyAccessResult::Ignored
    }
}

/// Reads a PLY file (see the module doc for what is accepted).
pub fn read_ply(path: &Path) -> Result<LoadedMesh, IoError> {
    let bytes = super::read_bytes(path)?;
    parse_ply(path, &bytes)
}

fn scalar_size(t: &ScalarType) -> u64 {
    match t {
        ScalarType::Char | ScalarType::UChar => 1,
        ScalarType::Short | ScalarType::UShort => 2,
        ScalarType::Int | ScalarType::UInt | ScalarType::Float => 4,
        ScalarType::Double => 8,
    }
}

fn is_integer(t: &ScalarType) -> bool {
    !matches!(t, ScalarType::Float | ScalarType::Double)
}

/// Smallest possible encoded size of one element: lists count as just their length field.
fn min_binary_size(def: &ElementDef) -> u64 {
    def.properties
        .values()
        .map(|p| match &p.data_type {
            PropertyType::Scalar(t) => scalar_size(t),
            PropertyType::List(count, _) => scalar_size(count),
        })
        .sum()
}

/// Every element needs at least one line (ascii) or its fixed-size fields, at least one byte
/// (binary), so counts needing more than what follows the header are corrupt. Checked before
/// decoding so that a bad count fails at once instead of looping over billions of elements.
fn check_counts(path: &Path, header: &Header, rest: &[u8]) -> Result<(), IoError> {
    let total: u64 = header
        .elements
        .values()
        .map(|d| d.count as u64)
        .fold(0, u64::saturating_add);
    let (needed, capacity, unit) = match header.encoding {
        Encoding::Ascii => {
            let lines = rest.iter().filter(|&&b| b == b'\n').count() as u64 + 1;
            (total, lines, "lines")
        }
        _ => {
            let bytes: u64 = header
                .elements
                .values()
                .map(|d| (d.count as u64).saturating_mul(min_binary_size(d).max(1)))
                .fold(0, u64::saturating_add);
            (bytes, rest.len() as u64, "bytes")
        }
    };
    if needed > capacity {
        return Err(IoError::format(
            path,
            format!(
                "file is truncated: the header declares {total} elements, which need at least \
                 {needed} {unit}, but only {capacity} follow the header"
            ),
        ));
    }
    Ok(())
}

/// Parses PLY content held in memory; `path` is only used in error messages.
pub fn parse_ply(path: &Path, bytes: &[u8]) -> Result<LoadedMesh, IoError> {
    check_not_empty(path, bytes)?;
    if !bytes.starts_with(b"ply") {
        return Err(IoError::format(
            path,
            "not a PLY file: it must start with 'ply'",
        ));
    }
    let parser = Parser::<Row>::new();
    let mut reader = Reader::new(Cursor::new(bytes));
    let header = parser.read_header(&mut reader).map_err(|e| {
        let full = super::one_line(&e.to_string());
        let msg = strip_line_prefix(&full);
        let message = match quoted_content(msg) {
            Some(content) => format!("bad PLY header line {}", quote(content)),
            None => format!("bad PLY header: {msg}"),
        };
        match e.line() {
            Some(line) => IoError::parse(path, line, message),
            None => IoError::format(path, message),
        }
    })?;

    let vertex_def = header
        .elements
        .get("vertex")
        .ok_or_else(|| IoError::format(path, "PLY header has no 'vertex' element"))?;
    // Positions of the scalar properties within a vertex row, in header order.
    let scalar_names: Vec<&str> = vertex_def
        .properties
        .values()
        .filter(|p| matches!(p.data_type, PropertyType::Scalar(_)))
        .map(|p| p.name.as_str())
        .collect();
    let mut xyz_slot = [0usize; 3];
    for (slot, axis) in xyz_slot.iter_mut().zip(["x", "y", "z"]) {
        *slot = scalar_names
            .iter()
            .position(|&n| n == axis)
            .ok_or_else(|| {
                IoError::format(
                    path,
                    format!("vertex element has no scalar property '{axis}'"),
                )
            })?;
    }
    if let Some(face_def) = header.elements.get("face") {
        match face_def
            .properties
            .values()
            .find(|p| is_index_list(&p.name))
        {
            Some(p) => match &p.data_type {
                PropertyType::List(c, t) if is_integer(c) && is_integer(t) => {}
                other => {
                    return Err(IoError::format(
                        path,
                        format!(
                            "face property '{}' must be a list of integers, found {other:?}",
                            p.name
                        ),
                    ))
                }
            },
            None => {
                return Err(IoError::format(
                    path,
                    "face element has no 'vertex_indices' list",
                ))
            }
        }
    }

    let pos = usize::try_from(reader.get_ref().position()).unwrap_or(usize::MAX);
    check_counts(path, &header, bytes.get(pos..).unwrap_or_default())?;

    let mut vertex_rows: Vec<Row> = Vec::new();
    let mut face_rows: Vec<Row> = Vec::new();
    for def in header.elements.values() {
        let rows = parser
            .read_payload_for_element(&mut reader, def, &header)
            .map_err(|e| {
                let message = payload_error_message(&e, def);
                match (e.line(), header.encoding) {
                    (Some(line), Encoding::Ascii) => IoError::parse(path, line, message),
                    _ => IoError::format(path, message),
                }
            })?;
        match def.name.as_str() {
            "vertex" => vertex_rows = rows,
            "face" => face_rows = rows,
            _ => {}
        }
    }

    let n = vertex_rows.len();
    let mut positions = Vec::with_capacity(n);
    // (slot in the row, name) of every extra scalar, and its column of values.
    let extras: Vec<(usize, &str)> = scalar_names
        .iter()
        .copied()
        .enumerate()
        .filter(|(_, name)| !matches!(*name, "x" | "y" | "z"))
        .collect();
    let mut columns: Vec<Vec<f64>> = vec![Vec::with_capacity(n); extras.len()];
    for (i, row) in vertex_rows.iter().enumerate() {
        if row.scalars.len() != scalar_names.len() {
            return Err(IoError::element(
                path,
                "vertex",
                i,
                format!(
                    "has {} scalar values, the header declares {}",
                    row.scalars.len(),
                    scalar_names.len()
                ),
            ));
        }
        positions.push(xyz_slot.map(|s| row.scalars[s]));
        for (column, &(slot, _)) in columns.iter_mut().zip(&extras) {
            column.push(row.scalars[slot]);
        }
    }
    let properties: BTreeMap<String, Vec<f64>> = extras
        .iter()
        .map(|&(_, name)| name.to_string())
        .zip(columns)
        .collect();

    let mut faces = Vec::with_capacity(face_rows.len());
    let mut polygons_triangulated = 0;
    for (i, row) in face_rows.iter().enumerate() {
        let list = row.indices.as_deref().unwrap_or_default();
        if list.len() < 3 {
            return Err(IoError::element(
                path,
                "face",
                i,
                format!("has {} vertices, at least 3 needed", list.len()),
            ));
        }
        let corner = |k: usize| -> Result<u32, IoError> {
            let v = list[k];
            u32::try_from(v)
                .ok()
                .filter(|&v| (v as usize) < n)
                .ok_or_else(|| {
                    IoError::element(
                        path,
                        "face",
                        i,
                        format!("refers to vertex {v}, but the file has {n} vertices"),
                    )
                })
        };
        let first = corner(0)?;
        let mut prev = corner(1)?;
        for k in 2..list.len() {
            let next = corner(k)?;
            faces.push([first, prev, next]);
            prev = next;
        }
        if list.len() > 3 {
            polygons_triangulated += 1;
        }
    }

    let mesh = build_mesh(path, positions, faces)?;
    Ok(LoadedMesh {
        mesh,
        vertex_properties: properties,
        polygons_triangulated,
        duplicate_vertices_merged: 0,
    })
}

/// Condenses a ply-rs payload error (multi-line, with nested "String: ... Error: ..." parts) to
/// one short line.
fn payload_error_message(e: &ply_rs_bw::parser::ParseError, def: &ElementDef) -> String {
    if e.kind() == std::io::ErrorKind::UnexpectedEof {
        return format!(
            "file is truncated inside element '{}' ({} declared)",
            def.name, def.count
        );
    }
    let full = super::one_line(&e.to_string());
    let msg = strip_line_prefix(&full);
    if let Some(content) = quoted_content(msg) {
        let mut out = format!(
            "cannot parse element '{}' from {}",
            def.name,
            quote(content)
        );
        if let Some((_, cause)) = msg.rsplit_once("Error: ") {
            if !cause.contains("expected one of") {
                out.push_str(": ");
                out.push_str(cause.trim_end_matches([',', ' ']));
            }
        }
        return out;
    }
    format!("element '{}': {msg}", def.name)
}

/// The offending text ply-rs quotes as `String: '...'`.
fn quoted_content(msg: &str) -> Option<&str> {
    let (_, after) = msg.split_once("String: '")?;
    Some(after.split_once('\'').map_or(after, |(c, _)| c).trim())
}

/// ply-rs prefixes located errors with `Line N: `; the line goes into our own format instead.
fn strip_line_prefix(msg: &str) -> &str {
    match msg.strip_prefix("Line ") {
        Some(rest) => rest.split_once(": ").map_or(msg, |(_, m)| m),
        None => msg,
    }
}

/// Writes a binary little-endian PLY atomically: `double x, y, z`, faces as
/// `list uchar int vertex_indices`. Coordinates round-trip bit for bit.
pub fn write_ply(path: &Path, mesh: &Mesh) -> Result<(), IoError> {
    write_ply_with_properties(path, mesh, &BTreeMap::new())
}

/// Like [`write_ply`], with extra per-vertex `double` properties written after `x, y, z` in
/// key order (each value vector #V long; NaN and infinities are stored as they are).
///
/// Names must be non-empty printable ASCII without spaces and must not be `x`, `y` or `z`.
/// Faces need vertex indices below 2^31 (PLY `int`). Violations are [`IoError::InvalidInput`]
/// and nothing is written.
pub fn write_ply_with_properties(
    path: &Path,
    mesh: &Mesh,
    properties: &BTreeMap<String, Vec<f64>>,
) -> Result<(), IoError> {
    let nv = mesh.num_vertices();
    for (name, values) in properties {
        if name.is_empty() || !name.bytes().all(|b| b.is_ascii_graphic()) {
            return Err(IoError::invalid_input(
                path,
                format!(
                    "PLY property name {} must be non-empty printable ASCII without spaces",
                    quote(name)
                ),
            ));
        }
        if matches!(name.as_str(), "x" | "y" | "z") {
            return Err(IoError::invalid_input(
                path,
                format!("property name '{name}' clashes with the coordinates"),
            ));
        }
        if values.len() != nv {
            return Err(IoError::invalid_input(
                path,
                format!(
                    "property '{name}' has {} values, the mesh has {nv} vertices",
                    values.len()
                ),
            ));
        }
    }
    if nv > i32::MAX as usize {
        return Err(IoError::invalid_input(
            path,
            format!("{nv} vertices do not fit PLY int indices"),
        ));
    }

    atomic::write_atomic(path, |w| {
        write!(
            w,
            "ply\nformat binary_little_endian 1.0\ncomment sphereshape\nelement vertex {nv}\n\
             property double x\nproperty double y\nproperty double z\n"
        )?;
        for name in properties.keys() {
            writeln!(w, "property double {name}")?;
        }
        write!(
            w,
            "element face {}\nproperty list uchar int vertex_indices\nend_header\n",
            mesh.num_faces()
        )?;
        let columns: Vec<&Vec<f64>> = properties.values().collect();
        for (i, p) in mesh.positions().iter().enumerate() {
            for c in p {
                w.write_all(&c.to_le_bytes())?;
            }
            for col in &columns {
                w.write_all(&col[i].to_le_bytes())?;
            }
        }
        for f in mesh.faces() {
            let mut rec = [0u8; 13];
            rec[0] = 3;
            for (k, &v) in f.iter().enumerate() {
                // v < nv <= i32::MAX (checked above), so the cast is exact.
                rec[1 + 4 * k..5 + 4 * k].copy_from_slice(&(v as i32).to_le_bytes());
            }
            w.write_all(&rec)?;
        }
        Ok(())
    })
}
