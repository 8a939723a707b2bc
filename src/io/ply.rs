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
//! so a corrupt count fails at once instead of looping or allocating for billions of elements;
//! during decoding, a list count larger than the bytes after the header is refused before
//! `ply-rs-bw` reserves room for it. Only the `vertex` scalars and the `face` index lists are
//! kept; other elements are decoded into a zero-sized row and dropped. So what the reader holds
//! stays within a small multiple of the file's size (at most 21 bytes per input byte measured,
//! for a face listing one-byte indices, each of which becomes a 12-byte triangle).
//!
//! Writing is hand-written (a dozen header lines and `to_le_bytes`): binary little endian,
//! `double x, y, z` plus optional extra `double` properties, faces as
//! `list uchar int vertex_indices`.

use std::cell::Cell;
use std::collections::BTreeMap;
use std::io::{Cursor, Write};
use std::path::Path;

use ply_rs_bw::parser::{Parser, Reader};
use ply_rs_bw::ply::{
    BeginList, ElementDef, Encoding, Header, PropertyAccess, PropertyAccessResult, PropertyType,
    ScalarType,
};

use super::{atomic, build_mesh, check_not_empty, fan_triangulate, quote, vertex_index};
use super::{IoError, LoadedMesh};
use crate::mesh::Mesh;

/// A decoded `vertex` element: its scalar values in header order (the parser calls the setters
/// in header order, so `self.0[k]` is the k-th scalar property); lists are skipped.
#[derive(Debug, Default)]
struct VertexRow(Vec<f64>);

/// A decoded `face` element: the first index list under the names we use; scalars are skipped.
#[derive(Debug, Default)]
struct FaceRow(Option<Vec<i64>>);

/// Any other element: decoded (to keep the reader in step) and dropped. Zero-sized, so a
/// vector of them allocates nothing, whatever count the header declares.
#[derive(Debug, Default)]
struct Skip;

fn is_index_list(name: &str) -> bool {
    name == "vertex_indices" || name == "vertex_index"
}

/// What each row type keeps of a scalar value and of an integer list.
trait Keep {
    fn scalar(&mut self, _v: f64) -> PropertyAccessResult {
        PropertyAccessResult::Ignored
    }
    fn list<T: Copy + Into<i64>>(&mut self, _name: &str, _v: &[T]) -> PropertyAccessResult {
        PropertyAccessResult::Ignored
    }
}

impl Keep for VertexRow {
    fn scalar(&mut self, v: f64) -> PropertyAccessResult {
        self.0.push(v);
        PropertyAccessResult::Set
    }
}

impl Keep for FaceRow {
    fn list<T: Copy + Into<i64>>(&mut self, name: &str, v: &[T]) -> PropertyAccessResult {
        if is_index_list(name) && self.0.is_none() {
            self.0 = Some(v.iter().map(|&x| x.into()).collect());
        }
        PropertyAccessResult::Ignored
    }
}

impl Keep for Skip {}

thread_local! {
    /// Longest list the payload being decoded on this thread can hold: every list value takes
    /// at least one byte (binary) or one character (ascii), so a list cannot have more values
    /// than there are bytes after the header. Set by [`parse_ply`] around the payload.
    static LIST_LIMIT: Cell<usize> = const { Cell::new(usize::MAX) };
    /// The first list count refused by [`list_guard`] during the current payload.
    static LIST_REFUSED: Cell<Option<usize>> = const { Cell::new(None) };
}

/// `ply-rs-bw` reserves room for a list's declared count (up to 65,536 values) before it
/// reads the values, so a corrupt count of a few bytes would cost up to half a megabyte; the
/// `begin_list_*` hooks see the count first and refuse one larger than [`LIST_LIMIT`] (the
/// parser then stops with an error, which [`parse_ply`] rewords).
fn list_guard<'a, T>(len: usize) -> BeginList<'a, T> {
    if len > LIST_LIMIT.get() {
        if LIST_REFUSED.get().is_none() {
            LIST_REFUSED.set(Some(len));
        }
        BeginList::UnsupportedType
    } else {
        BeginList::UseSetter
    }
}

/// Sets [`LIST_LIMIT`] for the payload of one file and resets both cells when dropped (also on
/// an early return).
struct ListLimit;

impl ListLimit {
    fn set(limit: usize) -> Self {
        LIST_LIMIT.set(limit);
        LIST_REFUSED.set(None);
        ListLimit
    }
}

impl Drop for ListLimit {
    fn drop(&mut self) {
        LIST_LIMIT.set(usize::MAX);
        LIST_REFUSED.set(None);
    }
}

/// `PropertyAccess::begin_list_*` methods `name: type` that pass the list length through
/// [`list_guard`].
macro_rules! guarded_lists {
    ($($name:ident: $t:ty),*) => {$(
        fn $name(&mut self, _: &str, len: usize) -> BeginList<'_, $t> {
            list_guard(len)
        }
    )*};
}

/// `PropertyAccess::set_*` methods `name: type` for scalars, widened exactly to f64.
macro_rules! scalar_setters {
    ($($name:ident: $t:ty),*) => {$(
        fn $name(&mut self, _: &str, v: $t) -> PropertyAccessResult {
            self.scalar(f64::from(v))
        }
    )*};
}

/// `PropertyAccess::set_list_*` methods `name: type` for integer lists, handed to the row.
macro_rules! list_setters {
    ($($name:ident: $t:ty),*) => {$(
        fn $name(&mut self, name: &str, v: Vec<$t>) -> PropertyAccessResult {
            self.list(name, &v)
        }
    )*};
}

/// The `PropertyAccess` of a row type: every scalar widened to f64 and every integer list to
/// i64 go through [`Keep`]; float lists are skipped; list counts pass [`list_guard`] first.
macro_rules! property_access {
    ($($row:ty),*) => {$(
        impl PropertyAccess for $row {
            fn new() -> Self {
                <$row>::default()
            }
            guarded_lists!(
                begin_list_char: i8, begin_list_uchar: u8, begin_list_short: i16,
                begin_list_ushort: u16, begin_list_int: i32, begin_list_uint: u32,
                begin_list_float: f32, begin_list_double: f64
            );
            scalar_setters!(
                set_char: i8, set_uchar: u8, set_short: i16, set_ushort: u16, set_int: i32,
                set_uint: u32, set_float: f32
            );
            fn set_double(&mut self, _: &str, v: f64) -> PropertyAccessResult {
                self.scalar(v)
            }
            list_setters!(
                set_list_char: i8, set_list_uchar: u8, set_list_short: i16,
                set_list_ushort: u16, set_list_int: i32, set_list_uint: u32
            );
            fn set_list_float(&mut self, _: &str, _: Vec<f32>) -> PropertyAccessResult {
                PropertyAccessResult::Ignored
            }
            fn set_list_double(&mut self, _: &str, _: Vec<f64>) -> PropertyAccessResult {
                PropertyAccessResult::Ignored
            }
        }
    )*};
}

property_access!(VertexRow, FaceRow, Skip);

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
    let parser = Parser::<Skip>::new();
    let mut reader = Reader::new(Cursor::new(bytes));
    let header = read_header(path, &parser, &mut reader)?;
    let (scalar_names, xyz_slot) = vertex_layout(path, &header)?;
    check_face_def(path, &header)?;
    let pos = usize::try_from(reader.get_ref().position()).unwrap_or(usize::MAX);
    let rest = bytes.get(pos..).unwrap_or_default();
    check_counts(path, &header, rest)?;
    let (vertex_rows, face_rows) = read_rows(path, &parser, &mut reader, &header, rest.len())?;
    let (positions, properties) = vertex_columns(path, &vertex_rows, &scalar_names, xyz_slot)?;
    let (faces, polygons_triangulated) = face_triangles(path, &face_rows, vertex_rows.len())?;
    let mesh = build_mesh(path, positions, faces)?;
    Ok(LoadedMesh {
        mesh,
        vertex_properties: properties,
        polygons_triangulated,
        duplicate_vertices_merged: 0,
    })
}

/// The header as `ply-rs-bw` reads it, its errors reworded to one line.
fn read_header(
    path: &Path,
    parser: &Parser<Skip>,
    reader: &mut Reader<Cursor<&[u8]>>,
) -> Result<Header, IoError> {
    parser.read_header(reader).map_err(|e| {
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
    })
}

/// The names of the `vertex` element's scalar properties in header order (their positions
/// within a vertex row) and the positions of `x`, `y`, `z` among them.
fn vertex_layout<'h>(
    path: &Path,
    header: &'h Header,
) -> Result<(Vec<&'h str>, [usize; 3]), IoError> {
    let vertex_def = header
        .elements
        .get("vertex")
        .ok_or_else(|| IoError::format(path, "PLY header has no 'vertex' element"))?;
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
    Ok((scalar_names, xyz_slot))
}

/// A `face` element, when there is one, must have an integer index list.
fn check_face_def(path: &Path, header: &Header) -> Result<(), IoError> {
    let Some(face_def) = header.elements.get("face") else {
        return Ok(());
    };
    match face_def
        .properties
        .values()
        .find(|p| is_index_list(&p.name))
    {
        Some(p) => match &p.data_type {
            PropertyType::List(c, t) if is_integer(c) && is_integer(t) => Ok(()),
            other => Err(IoError::format(
                path,
                format!(
                    "face property '{}' must be a list of integers, found {other:?}",
                    p.name
                ),
            )),
        },
        None => Err(IoError::format(
            path,
            "face element has no 'vertex_indices' list",
        )),
    }
}

/// Decodes every element's rows in header order, keeping the `vertex` and `face` rows; lists
/// are limited to the `rest_len` bytes after the header.
fn read_rows(
    path: &Path,
    parser: &Parser<Skip>,
    reader: &mut Reader<Cursor<&[u8]>>,
    header: &Header,
    rest_len: usize,
) -> Result<(Vec<VertexRow>, Vec<FaceRow>), IoError> {
    let mut vertex_rows: Vec<VertexRow> = Vec::new();
    let mut face_rows: Vec<FaceRow> = Vec::new();
    let _limit = ListLimit::set(rest_len);
    let payload_error = |e: ply_rs_bw::parser::ParseError, def: &ElementDef| {
        let message = match LIST_REFUSED.get() {
            Some(len) => format!(
                "element '{}' has a list of {len} values, more than the {} bytes after the \
                 header can hold",
                def.name, rest_len
            ),
            None => payload_error_message(&e, def),
        };
        match (e.line(), header.encoding) {
            (Some(line), Encoding::Ascii) => IoError::parse(path, line, message),
            _ => IoError::format(path, message),
        }
    };
    for def in header.elements.values() {
        match def.name.as_str() {
            "vertex" => {
                vertex_rows = Parser::<VertexRow>::new()
                    .read_payload_for_element(reader, def, header)
                    .map_err(|e| payload_error(e, def))?;
            }
            "face" => {
                face_rows = Parser::<FaceRow>::new()
                    .read_payload_for_element(reader, def, header)
                    .map_err(|e| payload_error(e, def))?;
            }
            _ => {
                parser
                    .read_payload_for_element(reader, def, header)
                    .map_err(|e| payload_error(e, def))?;
            }
        }
    }
    Ok((vertex_rows, face_rows))
}

/// Per-vertex values by name.
type Values = BTreeMap<String, Vec<f64>>;

/// The positions and the extra scalar columns (by property name) of the vertex rows; every row
/// must hold all the scalars the header declares.
fn vertex_columns(
    path: &Path,
    vertex_rows: &[VertexRow],
    scalar_names: &[&str],
    xyz_slot: [usize; 3],
) -> Result<(Vec<[f64; 3]>, Values), IoError> {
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
        if row.0.len() != scalar_names.len() {
            return Err(IoError::element(
                path,
                "vertex",
                i,
                format!(
                    "has {} scalar values, the header declares {}",
                    row.0.len(),
                    scalar_names.len()
                ),
            ));
        }
        positions.push(xyz_slot.map(|s| row.0[s]));
        for (column, &(slot, _)) in columns.iter_mut().zip(&extras) {
            column.push(row.0[slot]);
        }
    }
    let properties: Values = extras
        .iter()
        .map(|&(_, name)| name.to_string())
        .zip(columns)
        .collect();
    Ok((positions, properties))
}

/// The face rows' index lists (at least 3 indices below `n`), fan-triangulated; returns the
/// triangles and how many polygons were split.
fn face_triangles(
    path: &Path,
    face_rows: &[FaceRow],
    n: usize,
) -> Result<(Vec<[u32; 3]>, usize), IoError> {
    let mut faces = Vec::with_capacity(face_rows.len());
    let mut polygons_triangulated = 0;
    let mut corners: Vec<u32> = Vec::new();
    for (i, row) in face_rows.iter().enumerate() {
        let list = row.0.as_deref().unwrap_or_default();
        if list.len() < 3 {
            return Err(IoError::element(
                path,
                "face",
                i,
                format!("has {} vertices, at least 3 needed", list.len()),
            ));
        }
        corners.clear();
        for &v in list {
            let c = vertex_index(v, n).ok_or_else(|| {
                IoError::element(
                    path,
                    "face",
                    i,
                    format!("refers to vertex {v}, but the file has {n} vertices"),
                )
            })?;
            corners.push(c);
        }
        fan_triangulate(&corners, &mut faces);
        if list.len() > 3 {
            polygons_triangulated += 1;
        }
    }
    Ok((faces, polygons_triangulated))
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
pub(crate) fn write_ply(path: &Path, mesh: &Mesh) -> Result<(), IoError> {
    write_ply_with_properties(path, mesh, &BTreeMap::new())
}

/// Like `write_ply`, with extra per-vertex `double` properties written after `x, y, z` in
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
