//! Legacy VTK (`.vtk`) POLYDATA with point data: hand-written reader and writer.
//!
//! The format ("VTK File Formats", Kitware, VTK User's Guide) is a five-part text header and
//! sections in `ASCII` or `BINARY` (big endian). Read: `DATASET POLYDATA` with `POINTS n type`,
//! `POLYGONS` (and `TRIANGLE_STRIPS`, converted to triangles; `VERTICES` and `LINES` skipped)
//! in both cell layouts: the classic `POLYGONS n size` with a count before each cell, and the
//! `OFFSETS` / `CONNECTIVITY` arrays of version 5; `POINT_DATA n` with `SCALARS`,
//! `NORMALS`/`VECTORS` (split into `name_x`, `name_y`, `name_z`) and `FIELD` arrays;
//! `CELL_DATA`, `METADATA` and `LOOKUP_TABLE` sections are parsed and dropped. Polygons are
//! fan-triangulated. No crate reads this format without panicking on corrupt input (`vtkio`
//! 0.6 was checked: unmaintained since 2021, it unwraps counts); the grammar is small.
//!
//! Written: version 4.2 (read by every VTK since 2002, Slicer, ParaView), `BINARY`,
//! `POINTS n double`, `POLYGONS nf 4·nf` with `int` indices, and the per-vertex values as a
//! `FIELD FieldData` of `double` arrays, so coordinates and values round-trip bit for bit.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;

use super::polydata::{add_cell, insert_numbered, insert_xyz};
use super::typed::{decode, DType};
use super::{atomic, build_mesh, check_not_empty, quote, IoError, LoadedMesh};
use crate::mesh::Mesh;

struct Cursor<'a> {
    path: &'a Path,
    b: &'a [u8],
    pos: usize,
    binary: bool,
}

impl<'a> Cursor<'a> {
    fn err(&self, m: impl Into<String>) -> IoError {
        let line = 1 + self.b[..self.pos.min(self.b.len())]
            .iter()
            .filter(|&&c| c == b'\n')
            .count();
        IoError::parse(self.path, line, m)
    }

    fn skip_ws(&mut self) {
        while self.pos < self.b.len() && self.b[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
    }

    /// The next whitespace-separated word, or None at the end.
    fn word(&mut self) -> Option<&'a str> {
        self.skip_ws();
        let start = self.pos;
        while self.pos < self.b.len() && !self.b[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
        (self.pos > start)
            .then(|| std::str::from_utf8(&self.b[start..self.pos]).ok())
            .flatten()
    }

    fn need_word(&mut self, what: &str) -> Result<&'a str, IoError> {
        self.word()
            .ok_or_else(|| self.err(format!("file is truncated: expected {what}")))
    }

    fn usize(&mut self, what: &str) -> Result<usize, IoError> {
        let w = self.need_word(what)?;
        w.parse()
            .map_err(|_| self.err(format!("{what}: {} is not a count", quote(w))))
    }

    /// Rest of the current line (the title, or after a keyword).
    fn line(&mut self) -> &'a str {
        let start = self.pos;
        while self.pos < self.b.len() && self.b[self.pos] != b'\n' {
            self.pos += 1;
        }
        let s = std::str::from_utf8(&self.b[start..self.pos]).unwrap_or("");
        if self.pos < self.b.len() {
            self.pos += 1;
        }
        s.trim_end_matches('\r')
    }

    /// `n` values of `dtype`: ascii words, or (binary) big-endian bytes after the end of the
    /// keyword's line.
    fn values(&mut self, n: usize, dtype: DType, what: &str) -> Result<Vec<f64>, IoError> {
        if self.binary {
            // The data start after the newline ending the keyword line.
            while self.pos < self.b.len() && self.b[self.pos] != b'\n' {
                self.pos += 1;
            }
            self.pos += 1;
            let need = n.saturating_mul(dtype.size());
            let rest = self.b.get(self.pos..).unwrap_or(&[]);
            let v = decode(rest, dtype, n, true).ok_or_else(|| {
                self.err(format!(
                    "file is truncated: {what} needs {need} bytes, {} follow",
                    rest.len()
                ))
            })?;
            self.pos += need;
            Ok(v)
        } else {
            // At least two bytes per ascii value: a count beyond that is corrupt.
            if n > (self.b.len() - self.pos.min(self.b.len())) / 2 + 1 {
                return Err(self.err(format!("file is truncated: {what} declares {n} values")));
            }
            let mut out = Vec::with_capacity(n);
            for _ in 0..n {
                let w = self.need_word(what)?;
                let v: f64 = w
                    .parse()
                    .map_err(|_| self.err(format!("{what}: {} is not a number", quote(w))))?;
                out.push(v);
            }
            Ok(out)
        }
    }
}

fn dtype(c: &Cursor<'_>, name: &str) -> Result<DType, IoError> {
    Ok(match name.to_ascii_lowercase().as_str() {
        "unsigned_char" => DType::U8,
        "char" => DType::I8,
        "unsigned_short" => DType::U16,
        "short" => DType::I16,
        "unsigned_int" => DType::U32,
        "int" => DType::I32,
        "unsigned_long" | "vtktypeuint64" => DType::U64,
        "long" | "vtktypeint64" | "vtkidtype" => DType::I64,
        "float" => DType::F32,
        "double" => DType::F64,
        _ => return Err(c.err(format!("unsupported data type {}", quote(name)))),
    })
}

/// Parses legacy VTK content held in memory; `path` is only used in error messages.
pub(crate) fn parse_vtk(path: &Path, bytes: &[u8]) -> Result<LoadedMesh, IoError> {
    check_not_empty(path, bytes)?;
    let mut c = Cursor {
        path,
        b: bytes,
        pos: 0,
        binary: false,
    };
    read_header(&mut c)?;
    let mut r = VtkReader {
        c,
        positions: None,
        faces: Vec::new(),
        polygons_triangulated: 0,
        props: BTreeMap::new(),
        in_point_data: false,
        section_n: 0,
    };
    while let Some(kw) = r.c.word() {
        r.keyword(kw)?;
    }
    let Some(positions) = r.positions else {
        return Err(IoError::format(path, "no POINTS section"));
    };
    Ok(LoadedMesh {
        mesh: build_mesh(path, positions, r.faces)?,
        vertex_properties: r.props,
        polygons_triangulated: r.polygons_triangulated,
        duplicate_vertices_merged: 0,
    })
}

/// Reads the version line, the title, `ASCII` or `BINARY` (setting the cursor's mode) and
/// `DATASET POLYDATA`.
fn read_header(c: &mut Cursor<'_>) -> Result<(), IoError> {
    let first = c.line();
    if !first.starts_with("# vtk DataFile Version") {
        return Err(IoError::format(
            c.path,
            "not a legacy VTK file: it must start with '# vtk DataFile Version'",
        ));
    }
    c.line(); // title
    match c
        .need_word("ASCII or BINARY")?
        .to_ascii_uppercase()
        .as_str()
    {
        "ASCII" => {}
        "BINARY" => c.binary = true,
        o => return Err(c.err(format!("expected ASCII or BINARY, got {}", quote(o)))),
    }
    if !c.need_word("DATASET")?.eq_ignore_ascii_case("DATASET") {
        return Err(c.err("expected DATASET POLYDATA"));
    }
    let kind = c.need_word("dataset type")?;
    if !kind.eq_ignore_ascii_case("POLYDATA") {
        return Err(c.err(format!(
            "dataset {} is not supported: only POLYDATA surfaces",
            quote(kind)
        )));
    }
    Ok(())
}

/// The sections after the header, read one keyword at a time.
struct VtkReader<'a> {
    c: Cursor<'a>,
    positions: Option<Vec<[f64; 3]>>,
    faces: Vec<[u32; 3]>,
    polygons_triangulated: usize,
    props: BTreeMap<String, Vec<f64>>,
    /// Which data section we are in: point data are kept, cell data dropped.
    in_point_data: bool,
    /// The tuple count of the current data section.
    section_n: usize,
}

impl VtkReader<'_> {
    /// The number of points read so far (0 before `POINTS`).
    fn nv(&self) -> usize {
        self.positions.as_ref().map_or(0, Vec::len)
    }

    /// Reads the section that keyword `kw` starts.
    fn keyword(&mut self, kw: &str) -> Result<(), IoError> {
        match kw.to_ascii_uppercase().as_str() {
            "POINTS" => self.points()?,
            k @ ("POLYGONS" | "TRIANGLE_STRIPS" | "VERTICES" | "LINES") => self.cells(k)?,
            "POINT_DATA" => {
                self.section_n = self.c.usize("POINT_DATA count")?;
                if self.section_n != self.nv() {
                    return Err(self.c.err(format!(
                        "POINT_DATA {} does not match the {} points",
                        self.section_n,
                        self.nv()
                    )));
                }
                self.in_point_data = true;
            }
            "CELL_DATA" => {
                self.section_n = self.c.usize("CELL_DATA count")?;
                self.in_point_data = false;
            }
            "SCALARS" => self.scalars()?,
            "NORMALS" | "VECTORS" => self.vectors()?,
            "FIELD" => self.field()?,
            "METADATA" => skip_metadata(&mut self.c)?,
            "LOOKUP_TABLE" => self.lookup_table()?,
            o => {
                return Err(self
                    .c
                    .err(format!("unknown or unsupported keyword {}", quote(o))));
            }
        }
        Ok(())
    }

    /// `POINTS n type` and its 3·n coordinates.
    fn points(&mut self) -> Result<(), IoError> {
        let c = &mut self.c;
        let n = c.usize("POINTS count")?;
        let t = c.need_word("POINTS type")?;
        let t = dtype(c, t)?;
        let n3 = n
            .checked_mul(3)
            .ok_or_else(|| c.err("POINTS count overflows"))?;
        let v = c.values(n3, t, "POINTS")?;
        self.positions = Some(v.chunks_exact(3).map(|p| [p[0], p[1], p[2]]).collect());
        Ok(())
    }

    /// A cell section `k n size` in either layout; polygons and strips become triangles,
    /// vertices and lines are skipped.
    fn cells(&mut self, k: &str) -> Result<(), IoError> {
        let ncells = self.c.usize("cell count")?;
        let size = self.c.usize("cell list size")?;
        let (offsets, conn) = CellSection { k, ncells, size }.lists(&mut self.c)?;
        if k != "POLYGONS" && k != "TRIANGLE_STRIPS" {
            return Ok(());
        }
        let n = self.nv();
        let mut cell_corners: Vec<u32> = Vec::new();
        for (cell, w) in offsets.windows(2).enumerate() {
            let (a, b) = (w[0], w[1]);
            if !(a >= 0.0 && b >= a && b <= conn.len() as f64) {
                return Err(self
                    .c
                    .err(format!("{k}: cell {cell} has bad offsets {a}..{b}")));
            }
            let strip = k == "TRIANGLE_STRIPS";
            let conn = &conn[a as usize..b as usize];
            let split = add_cell(
                self.c.path,
                cell,
                conn,
                n,
                strip,
                &mut cell_corners,
                &mut self.faces,
            )?;
            self.polygons_triangulated += usize::from(split);
        }
        Ok(())
    }

    /// The `ncomp` values of each tuple of the current data section.
    fn section_array(&mut self, ncomp: usize, t: DType, what: &str) -> Result<Vec<f64>, IoError> {
        let n = self
            .section_n
            .checked_mul(ncomp)
            .ok_or_else(|| self.c.err("count overflows"))?;
        self.c.values(n, t, what)
    }

    /// `SCALARS name type [ncomp]`, an optional `LOOKUP_TABLE name`, and the values.
    fn scalars(&mut self) -> Result<(), IoError> {
        let c = &mut self.c;
        let name = c.need_word("SCALARS name")?.to_string();
        let t = c.need_word("SCALARS type")?;
        let t = dtype(c, t)?;
        // Optional component count on the same line.
        let rest = c.line().trim();
        let ncomp: usize = if rest.is_empty() {
            1
        } else {
            rest.parse()
                .map_err(|_| c.err("SCALARS: bad component count"))?
        };
        if !(1..=4).contains(&ncomp) {
            return Err(c.err("SCALARS: 1 to 4 components"));
        }
        let save = c.pos;
        if c.word()
            .is_some_and(|w| w.eq_ignore_ascii_case("LOOKUP_TABLE"))
        {
            c.need_word("table name")?;
        } else {
            c.pos = save;
        }
        let v = self.section_array(ncomp, t, "SCALARS")?;
        if self.in_point_data {
            insert_numbered(&mut self.props, &name, &v, ncomp);
        }
        Ok(())
    }

    /// `NORMALS` or `VECTORS name type` and 3 values a tuple.
    fn vectors(&mut self) -> Result<(), IoError> {
        let c = &mut self.c;
        let name = c.need_word("array name")?.to_string();
        let t = c.need_word("array type")?;
        let t = dtype(c, t)?;
        let v = self.section_array(3, t, "vectors")?;
        if self.in_point_data {
            insert_xyz(&mut self.props, &name, &v);
        }
        Ok(())
    }

    /// `FIELD name n` and its `n` arrays `name ncomp ntuples type`; point-data arrays of one
    /// tuple a point and 1 to 9 components are kept.
    fn field(&mut self) -> Result<(), IoError> {
        let c = &mut self.c;
        c.need_word("field name")?;
        let narrays = c.usize("FIELD array count")?;
        for _ in 0..narrays {
            let mut name = c.need_word("array name")?;
            // VTK 9 may write METADATA blocks after an array.
            while name.eq_ignore_ascii_case("METADATA") {
                skip_metadata(c)?;
                name = c.need_word("array name")?;
            }
            let name = name.replace("%20", " ");
            let ncomp = c.usize("components")?;
            let ntuples = c.usize("tuples")?;
            let t = c.need_word("array type")?;
            let t = dtype(c, t)?;
            let n = ncomp
                .checked_mul(ntuples)
                .ok_or_else(|| c.err("count overflows"))?;
            let v = c.values(n, t, "FIELD array")?;
            if self.in_point_data && ntuples == self.section_n && (1..=9).contains(&ncomp) {
                insert_numbered(&mut self.props, &name, &v, ncomp);
            }
        }
        Ok(())
    }

    /// `LOOKUP_TABLE name n` and its n RGBA entries, dropped.
    fn lookup_table(&mut self) -> Result<(), IoError> {
        let c = &mut self.c;
        c.need_word("table name")?;
        let n = c.usize("table size")?;
        let n4 = n.checked_mul(4).ok_or_else(|| c.err("count overflows"))?;
        if c.binary {
            c.values(n4, DType::U8, "LOOKUP_TABLE")?;
        } else {
            c.values(n4, DType::F64, "LOOKUP_TABLE")?;
        }
        Ok(())
    }
}

/// A cell section's keyword `k`, cell count and list size.
struct CellSection<'k> {
    k: &'k str,
    ncells: usize,
    size: usize,
}

/// Cell offsets (#cells + 1, from 0) and the concatenated corners.
type CellLists = (Vec<f64>, Vec<f64>);

impl CellSection<'_> {
    /// The offsets and corners of the section: the `OFFSETS type` / `CONNECTIVITY type` arrays
    /// of version 5, else the classic `k i0 .. ik-1` per cell.
    fn lists(&self, c: &mut Cursor<'_>) -> Result<CellLists, IoError> {
        let save = c.pos;
        if !c.word().is_some_and(|w| w.eq_ignore_ascii_case("OFFSETS")) {
            c.pos = save;
            return self.classic(c);
        }
        let t = c.need_word("OFFSETS type")?;
        let t = dtype(c, t)?;
        let offsets = c.values(self.ncells, t, "OFFSETS")?;
        if !c
            .need_word("CONNECTIVITY")?
            .eq_ignore_ascii_case("CONNECTIVITY")
        {
            return Err(c.err("expected CONNECTIVITY after OFFSETS"));
        }
        let t = c.need_word("CONNECTIVITY type")?;
        let t = dtype(c, t)?;
        let conn = c.values(self.size, t, "CONNECTIVITY")?;
        Ok((offsets, conn))
    }

    /// The classic layout: `size` numbers (int32 in binary files), a corner count before each
    /// cell's corners.
    fn classic(&self, c: &mut Cursor<'_>) -> Result<CellLists, IoError> {
        let (k, ncells, size) = (self.k, self.ncells, self.size);
        let flat = c.values(size, DType::I32, k)?;
        // Every cell spends one number on its corner count, so a count beyond the list's size
        // is corrupt (and would otherwise size the offsets before anything is checked).
        if ncells > flat.len() {
            return Err(c.err(format!(
                "{k}: {ncells} cells cannot fit in a list of {size} numbers"
            )));
        }
        let mut offsets = Vec::with_capacity(ncells + 1);
        let mut conn = Vec::with_capacity(size);
        let mut i = 0usize;
        offsets.push(0.0);
        for cell in 0..ncells {
            let cnt = *flat
                .get(i)
                .ok_or_else(|| c.err(format!("{k}: cell {cell} beyond the list size {size}")))?;
            // `flat.get(i)` succeeded, so `len - i - 1` does not underflow; comparing against
            // it (not `i + 1 + m`) keeps a huge count from wrapping around.
            let m = cnt as usize;
            if cnt.is_nan() || cnt < 0.0 || cnt.fract() != 0.0 || m > flat.len() - i - 1 {
                return Err(c.err(format!("{k}: cell {cell} has a bad corner count {cnt}")));
            }
            conn.extend_from_slice(&flat[i + 1..i + 1 + m]);
            i += 1 + m;
            offsets.push(conn.len() as f64);
        }
        Ok((offsets, conn))
    }
}

/// `METADATA` then `INFORMATION n` with its entries, or a blank line: skipped up to the first
/// empty line (as VTK's own reader does).
fn skip_metadata(c: &mut Cursor<'_>) -> Result<(), IoError> {
    c.line();
    loop {
        if c.pos >= c.b.len() {
            return Ok(());
        }
        if c.line().trim().is_empty() {
            return Ok(());
        }
    }
}

/// Writes a legacy VTK POLYDATA file atomically (see the module doc): binary, double points,
/// `int` polygons, and `values` (each #V long, names printable ASCII; spaces are written as
/// `%20` as VTK does) as `double` point-data arrays of a `FIELD`.
pub(crate) fn write_vtk(
    path: &Path,
    mesh: &Mesh,
    values: &BTreeMap<String, Vec<f64>>,
) -> Result<(), IoError> {
    let nv = mesh.num_vertices();
    check_names(path, nv, values)?;
    if nv > i32::MAX as usize {
        return Err(IoError::invalid_input(
            path,
            "too many vertices for int indices",
        ));
    }
    atomic::write_atomic(path, |w| {
        write!(
            w,
            "# vtk DataFile Version 4.2\nsphereshape\nBINARY\nDATASET POLYDATA\nPOINTS {nv} double\n"
        )?;
        for p in mesh.positions() {
            for c in p {
                w.write_all(&c.to_be_bytes())?;
            }
        }
        write!(
            w,
            "\nPOLYGONS {} {}\n",
            mesh.num_faces(),
            4 * mesh.num_faces()
        )?;
        for f in mesh.faces() {
            w.write_all(&3i32.to_be_bytes())?;
            for &v in f {
                w.write_all(&(v as i32).to_be_bytes())?;
            }
        }
        w.write_all(b"\n")?;
        if !values.is_empty() {
            write!(w, "POINT_DATA {nv}\nFIELD FieldData {}\n", values.len())?;
            for (name, v) in values {
                writeln!(w, "{} 1 {nv} double", name.replace(' ', "%20"))?;
                for x in v {
                    w.write_all(&x.to_be_bytes())?;
                }
                w.write_all(b"\n")?;
            }
        }
        Ok(())
    })
}

/// Per-vertex values to write: #V long each, names non-empty printable ASCII (spaces allowed)
/// without `<`, `>`, `&`, `"` (safe in XML attributes and legacy VTK headers).
pub(crate) fn check_names(
    path: &Path,
    nv: usize,
    values: &BTreeMap<String, Vec<f64>>,
) -> Result<(), IoError> {
    for (name, v) in values {
        if name.trim().is_empty()
            || !name.bytes().all(|b| b == b' ' || b.is_ascii_graphic())
            || name.contains(['<', '>', '&', '"', '%'])
        {
            return Err(IoError::invalid_input(
                path,
                format!(
                    "value name {} must be printable ASCII without <>&\"%",
                    quote(name)
                ),
            ));
        }
        if v.len() != nv {
            return Err(IoError::invalid_input(
                path,
                format!(
                    "values '{name}' have {} entries, the mesh has {nv} vertices",
                    v.len()
                ),
            ));
        }
    }
    Ok(())
}
