//! VTK XML PolyData (`.vtp`) with point data: reader on `quick-xml`, hand-written writer.
//!
//! The format ("VTK File Formats", Kitware) is a `VTKFile type="PolyData"` with one `Piece`:
//! `Points` (a 3-component `DataArray`), `Polys` (`connectivity` and `offsets` arrays) and
//! `PointData` arrays. Read: `DataArray`s in `format="ascii"`, `"binary"` (inline base64, each
//! block preceded by a `header_type` UInt32 or UInt64 byte count, header and data encoded
//! separately as VTK writes them, or together) and `"appended"` (raw or base64
//! `AppendedData`), uncompressed or with `compressor="vtkZLibDataCompressor"`; little or big
//! endian; several pieces are refused. Polygons are fan-triangulated, `Strips` converted,
//! `Verts` and `Lines` skipped. Multi-component point data are split into `name_0`, `name_1`,
//! ... . No Rust crate reads VTP robustly (see [`super::vtk`]); quick-xml does the XML.
//!
//! Written: `byte_order="LittleEndian" header_type="UInt64"`, inline `binary` Float64 points,
//! Int64 connectivity and offsets, and one Float64 point-data array per value, so that numbers
//! round-trip bit for bit.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;

use base64::Engine;

use super::polydata::{add_cell, insert_numbered};
use super::typed::{decode, inflate, DType, Packing};
use super::xml::{escape, parse, Node};
use super::{atomic, build_mesh, check_not_empty, quote, IoError, LoadedMesh};
use crate::mesh::Mesh;

struct Ctx<'a> {
    path: &'a Path,
    big: bool,
    header64: bool,
    zlib: bool,
    appended: Option<(bool, &'a [u8])>,
}

fn b64(s: &[u8]) -> Option<Vec<u8>> {
    let clean: Vec<u8> = s
        .iter()
        .copied()
        .filter(|b| !b.is_ascii_whitespace())
        .collect();
    base64::engine::general_purpose::STANDARD.decode(clean).ok()
}

impl Ctx<'_> {
    fn bad(&self, m: impl Into<String>) -> IoError {
        IoError::format(self.path, m)
    }

    fn header_size(&self) -> usize {
        if self.header64 {
            8
        } else {
            4
        }
    }

    fn read_uint(&self, b: &[u8]) -> usize {
        let v = decode(
            b,
            if self.header64 {
                DType::U64
            } else {
                DType::U32
            },
            1,
            self.big,
        )
        .map_or(0.0, |v| v[0]);
        if v > usize::MAX as f64 {
            usize::MAX
        } else {
            v as usize
        }
    }

    /// The payload of one binary block given its raw bytes (header + data), uncompressed;
    /// `max` bounds the uncompressed size (the declared element count).
    fn block(&self, raw: &[u8], max: usize) -> Result<Vec<u8>, IoError> {
        let hs = self.header_size();
        if !self.zlib {
            let n = self.read_uint(
                raw.get(..hs)
                    .ok_or_else(|| self.bad("file is truncated: a data block has no header"))?,
            );
            let data = &raw[hs..];
            if n > data.len() {
                return Err(self.bad(format!(
                    "file is truncated: a data block declares {n} bytes, {} follow",
                    data.len()
                )));
            }
            return Ok(data[..n].to_vec());
        }
        let (nblocks, compressed) = self.zlib_header(raw)?;
        let _ = nblocks;
        let mut out = Vec::new();
        let mut at = hs * (3 + compressed.len());
        for &(usize_size, csize) in &compressed {
            let chunk = raw
                .get(at..at.saturating_add(csize))
                .ok_or_else(|| self.bad("file is truncated: a compressed block is cut"))?;
            let part = inflate(
                chunk,
                Packing::Zlib,
                usize_size.min(max.saturating_sub(out.len())),
            )
            .map_err(|e| self.bad(e))?;
            out.extend_from_slice(&part);
            at += csize;
        }
        Ok(out)
    }

    /// Compressed header `[nblocks, blocksize, lastsize, csize_0..]`: (nblocks, [(usize, csize)]).
    fn zlib_header(&self, raw: &[u8]) -> Result<(usize, Vec<(usize, usize)>), IoError> {
        let hs = self.header_size();
        let word = |k: usize| raw.get(k * hs..(k + 1) * hs).map(|b| self.read_uint(b));
        let short = || self.bad("file is truncated: a compressed block header is cut");
        let nb = word(0).ok_or_else(short)?;
        let bs = word(1).ok_or_else(short)?;
        let last = word(2).ok_or_else(short)?;
        if nb > raw.len() / hs {
            return Err(short());
        }
        let mut v = Vec::with_capacity(nb);
        for k in 0..nb {
            let c = word(3 + k).ok_or_else(short)?;
            let u = if k + 1 == nb && last != 0 { last } else { bs };
            v.push((u, c));
        }
        Ok((nb, v))
    }

    /// Inline base64: header and data encoded separately (VTK) or as one stream.
    fn inline_binary(&self, text: &[u8], max: usize) -> Result<Vec<u8>, IoError> {
        let clean: Vec<u8> = text
            .iter()
            .copied()
            .filter(|b| !b.is_ascii_whitespace())
            .collect();
        let hs = self.header_size();
        if let Some(joint) = b64(&clean) {
            if let Ok(v) = self.block(&joint, max) {
                return Ok(v);
            }
        }
        // Separate: the header alone (for compressed data its length depends on nblocks).
        let hchars = |nbytes: usize| nbytes.div_ceil(3) * 4;
        let first = b64(clean.get(..hchars(hs)).unwrap_or(&[]))
            .ok_or_else(|| self.bad("bad base64 data"))?;
        let header_bytes = if self.zlib {
            let nb = self.read_uint(&first);
            if nb > clean.len() {
                return Err(self.bad("file is truncated: bad compressed block count"));
            }
            hs * (3 + nb)
        } else {
            hs
        };
        let hlen = hchars(header_bytes);
        let mut raw = b64(clean
            .get(..hlen)
            .ok_or_else(|| self.bad("file is truncated: data block header cut"))?)
        .ok_or_else(|| self.bad("bad base64 data"))?;
        raw.truncate(header_bytes);
        raw.extend(b64(&clean[hlen..]).ok_or_else(|| self.bad("bad base64 data"))?);
        self.block(&raw, max)
    }

    fn array(
        &self,
        da: &Node,
        ncomp_expected: Option<usize>,
        count: usize,
    ) -> Result<Vec<f64>, IoError> {
        let name = da.attr("Name").unwrap_or("");
        let t = da.attr("type").unwrap_or("");
        let dtype = match t {
            "Int8" => DType::I8,
            "UInt8" => DType::U8,
            "Int16" => DType::I16,
            "UInt16" => DType::U16,
            "Int32" => DType::I32,
            "UInt32" => DType::U32,
            "Int64" => DType::I64,
            "UInt64" => DType::U64,
            "Float32" => DType::F32,
            "Float64" => DType::F64,
            _ => {
                return Err(self.bad(format!(
                    "DataArray {}: unsupported type {}",
                    quote(name),
                    quote(t)
                )))
            }
        };
        let ncomp: usize = da
            .attr("NumberOfComponents")
            .unwrap_or("1")
            .trim()
            .parse()
            .map_err(|_| self.bad("bad NumberOfComponents"))?;
        if let Some(e) = ncomp_expected {
            if ncomp != e {
                return Err(self.bad(format!(
                    "DataArray {}: {ncomp} components, expected {e}",
                    quote(name)
                )));
            }
        }
        let n = count
            .checked_mul(ncomp)
            .ok_or_else(|| self.bad("counts overflow"))?;
        let nbytes = n
            .checked_mul(dtype.size())
            .ok_or_else(|| self.bad("counts overflow"))?;
        let bytes = match da.attr("format").unwrap_or("ascii") {
            "ascii" => {
                let mut out = Vec::with_capacity(n.min(da.text.len() / 2 + 1));
                for w in da.text.split_ascii_whitespace() {
                    out.push(w.parse::<f64>().map_err(|_| {
                        self.bad(format!(
                            "DataArray {}: {} is not a number",
                            quote(name),
                            quote(w)
                        ))
                    })?);
                }
                if out.len() != n {
                    return Err(self.bad(format!(
                        "DataArray {}: {} values, expected {n}",
                        quote(name),
                        out.len()
                    )));
                }
                return Ok(out);
            }
            "binary" => self.inline_binary(da.text.as_bytes(), nbytes)?,
            "appended" => {
                let (raw_enc, data) = self
                    .appended
                    .ok_or_else(|| self.bad("appended DataArray without AppendedData"))?;
                let off: usize = da
                    .attr("offset")
                    .unwrap_or("")
                    .trim()
                    .parse()
                    .map_err(|_| self.bad("appended DataArray without a valid offset"))?;
                let rest = data
                    .get(off..)
                    .ok_or_else(|| self.bad("file is truncated: offset beyond AppendedData"))?;
                if raw_enc {
                    self.block(rest, nbytes)?
                } else {
                    // base64 appended data: each block is its own base64 run up to the next offset.
                    self.inline_binary(rest, nbytes)?
                }
            }
            f => {
                return Err(self.bad(format!(
                    "DataArray {}: unknown format {}",
                    quote(name),
                    quote(f)
                )))
            }
        };
        if bytes.len() < nbytes {
            return Err(self.bad(format!(
                "file is truncated: DataArray {} holds {} bytes, expected {nbytes}",
                quote(name),
                bytes.len()
            )));
        }
        decode(&bytes, dtype, n, self.big).ok_or_else(|| self.bad("data too short"))
    }
}

/// Parses VTP content held in memory; `path` is only used in error messages.
pub(crate) fn parse_vtp(path: &Path, bytes: &[u8]) -> Result<LoadedMesh, IoError> {
    check_not_empty(path, bytes)?;
    // Raw appended data are not XML: cut them out before parsing.
    let (xml_bytes, appended) = split_appended(bytes);
    let root = parse(path, &xml_bytes)?;
    // The base64 appended text must outlive the context: it borrows from `root`.
    let ctx = context(path, &root, appended)?;
    let poly = root
        .child("PolyData")
        .ok_or_else(|| ctx.bad("no <PolyData> element"))?;
    let pieces: Vec<&Node> = poly.children_named("Piece").collect();
    if pieces.len() != 1 {
        return Err(ctx.bad(format!(
            "{} pieces; one is supported (merge them in ParaView first)",
            pieces.len()
        )));
    }
    let piece = pieces[0];
    let nv = count(&ctx, piece, "NumberOfPoints")?;
    let points = piece
        .child("Points")
        .and_then(|p| p.child("DataArray"))
        .ok_or_else(|| ctx.bad("no <Points> array"))?;
    let p = ctx.array(points, Some(3), nv)?;
    let positions: Vec<[f64; 3]> = p.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
    let mut faces = Vec::new();
    let mut polygons_triangulated = 0;
    for (tag, ncount, strips) in [
        ("Polys", "NumberOfPolys", false),
        ("Strips", "NumberOfStrips", true),
    ] {
        let n = count(&ctx, piece, ncount)?;
        if let Some(cells) = piece.child(tag) {
            let cells = CellArrays { tag, cells, n };
            polygons_triangulated += cells.read(&ctx, nv, bytes.len(), strips, &mut faces)?;
        }
    }
    Ok(LoadedMesh {
        mesh: build_mesh(path, positions, faces)?,
        vertex_properties: point_data(&ctx, piece, nv)?,
        polygons_triangulated,
        duplicate_vertices_merged: 0,
    })
}

/// Checks the `<VTKFile>` root (type, compressor) and makes the decoding context of its
/// arrays: byte order, header type, compression and the appended data.
fn context<'a>(
    path: &'a Path,
    root: &'a Node,
    appended: Option<&'a [u8]>,
) -> Result<Ctx<'a>, IoError> {
    if root.name != "VTKFile" || root.attr("type") != Some("PolyData") {
        return Err(IoError::format(
            path,
            "not a VTK PolyData file: expected <VTKFile type=\"PolyData\">",
        ));
    }
    let compressor = root.attr("compressor").unwrap_or("");
    if !compressor.is_empty() && compressor != "vtkZLibDataCompressor" {
        return Err(IoError::format(
            path,
            format!(
                "compressor {} is not supported (only vtkZLibDataCompressor)",
                quote(compressor)
            ),
        ));
    }
    let app_node = root.child("AppendedData");
    let appended = match (app_node, appended) {
        (Some(n), Some(raw)) if n.attr("encoding").unwrap_or("raw") == "raw" => Some((true, raw)),
        (Some(n), _) => {
            let t = n.text.trim_start();
            let t = t.strip_prefix('_').unwrap_or(t);
            Some((false, t.as_bytes()))
        }
        _ => None,
    };
    Ok(Ctx {
        path,
        big: root.attr("byte_order") == Some("BigEndian"),
        header64: root.attr("header_type") == Some("UInt64"),
        zlib: !compressor.is_empty(),
        appended,
    })
}

/// The count attribute `k` of the piece (0 when absent).
fn count(ctx: &Ctx<'_>, piece: &Node, k: &str) -> Result<usize, IoError> {
    piece
        .attr(k)
        .unwrap_or("0")
        .trim()
        .parse()
        .map_err(|_| ctx.bad(format!("bad {k}")))
}

/// One cell element (`<Polys>` or `<Strips>`) of a piece with its declared cell count.
struct CellArrays<'n> {
    tag: &'n str,
    cells: &'n Node,
    n: usize,
}

impl CellArrays<'_> {
    /// Reads the `offsets` and `connectivity` arrays (at most `len` corners, the file's size)
    /// and appends the cells' triangles to `faces`; returns how many polygons were split.
    fn read(
        &self,
        ctx: &Ctx<'_>,
        nv: usize,
        len: usize,
        strips: bool,
        faces: &mut Vec<[u32; 3]>,
    ) -> Result<usize, IoError> {
        let tag = self.tag;
        let find = |name: &str| {
            self.cells
                .children_named("DataArray")
                .find(|d| d.attr("Name") == Some(name))
        };
        let (Some(offs), Some(conn)) = (find("offsets"), find("connectivity")) else {
            return Err(ctx.bad(format!("<{tag}> needs connectivity and offsets arrays")));
        };
        let offsets = ctx.array(offs, Some(1), self.n)?;
        let total = offsets.last().copied().unwrap_or(0.0);
        if !(total >= 0.0 && total <= len as f64) {
            return Err(ctx.bad(format!("<{tag}>: bad offsets")));
        }
        let conn = ctx.array(conn, Some(1), total as usize)?;
        let mut split = 0;
        let mut corners = Vec::new();
        let mut start = 0.0;
        for (cell, &end) in offsets.iter().enumerate() {
            if !(end >= start && end <= conn.len() as f64) {
                return Err(IoError::element(
                    ctx.path,
                    "polygon",
                    cell,
                    "offsets decrease or overrun",
                ));
            }
            let cell_conn = &conn[start as usize..end as usize];
            start = end;
            if add_cell(ctx.path, cell, cell_conn, nv, strips, &mut corners, faces)? {
                split += 1;
            }
        }
        Ok(split)
    }
}

/// The piece's `<PointData>` arrays of 1 to 9 components (others skipped), named by `Name`
/// (else `array{k}`), multi-component ones split into `name_0`, `name_1`, ... .
fn point_data(
    ctx: &Ctx<'_>,
    piece: &Node,
    nv: usize,
) -> Result<BTreeMap<String, Vec<f64>>, IoError> {
    let mut props = BTreeMap::new();
    let Some(pd) = piece.child("PointData") else {
        return Ok(props);
    };
    for (k, da) in pd.children_named("DataArray").enumerate() {
        let name = da
            .attr("Name")
            .map_or_else(|| format!("array{k}"), str::to_string);
        let ncomp: usize = da
            .attr("NumberOfComponents")
            .unwrap_or("1")
            .trim()
            .parse()
            .unwrap_or(0);
        if !(1..=9).contains(&ncomp) {
            continue;
        }
        let v = ctx.array(da, Some(ncomp), nv)?;
        insert_numbered(&mut props, &name, &v, ncomp);
    }
    Ok(props)
}

/// Splits raw appended data (after `<AppendedData encoding="raw">` and its `_` marker, up to the
/// last `</AppendedData>`) from the XML; base64 appended data stay in the XML.
fn split_appended(bytes: &[u8]) -> (std::borrow::Cow<'_, [u8]>, Option<&[u8]>) {
    let find = |hay: &[u8], needle: &[u8], from: usize| {
        hay.get(from..)?
            .windows(needle.len())
            .position(|w| w == needle)
            .map(|p| p + from)
    };
    let Some(start) = find(bytes, b"<AppendedData", 0) else {
        return (bytes.into(), None);
    };
    let Some(tag_end) = find(bytes, b">", start) else {
        return (bytes.into(), None);
    };
    let tag = String::from_utf8_lossy(&bytes[start..tag_end]);
    if tag.contains("base64") {
        return (bytes.into(), None);
    }
    let Some(us) = find(bytes, b"_", tag_end) else {
        return (bytes.into(), None);
    };
    let end = bytes
        .windows(16)
        .rposition(|w| w == b"</AppendedData>\n" || w.starts_with(b"</AppendedData>"))
        .filter(|&e| e > us)
        .unwrap_or(bytes.len());
    let mut xml = bytes[..=tag_end].to_vec();
    xml.extend_from_slice(bytes.get(end..).unwrap_or(&[]));
    (xml.into(), Some(&bytes[us + 1..end]))
}

/// Base64 of one uncompressed block: the UInt64 byte count and the data, encoded separately
/// as VTK does.
fn block(data: &[u8]) -> String {
    let e = &base64::engine::general_purpose::STANDARD;
    let mut s = e.encode((data.len() as u64).to_le_bytes());
    s.push_str(&e.encode(data));
    s
}

/// Writes a VTP file atomically (see the module doc); `values` as for [`super::vtk::write_vtk`].
pub(crate) fn write_vtp(
    path: &Path,
    mesh: &Mesh,
    values: &BTreeMap<String, Vec<f64>>,
) -> Result<(), IoError> {
    let nv = mesh.num_vertices();
    super::vtk::check_names(path, nv, values)?;
    let f64s =
        |v: &mut dyn Iterator<Item = f64>| -> Vec<u8> { v.flat_map(f64::to_le_bytes).collect() };
    let points = f64s(&mut mesh.positions().iter().flatten().copied());
    let conn: Vec<u8> = mesh
        .faces()
        .iter()
        .flatten()
        .flat_map(|&v| i64::from(v).to_le_bytes())
        .collect();
    let offs: Vec<u8> = (1..=mesh.num_faces() as i64)
        .flat_map(|k| (3 * k).to_le_bytes())
        .collect();
    atomic::write_atomic(path, |w| {
        writeln!(w, "<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n<PolyData>")?;
        writeln!(w, "<Piece NumberOfPoints=\"{nv}\" NumberOfVerts=\"0\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"{}\">", mesh.num_faces())?;
        if !values.is_empty() {
            writeln!(w, "<PointData>")?;
            for (name, v) in values {
                writeln!(w, "<DataArray type=\"Float64\" Name=\"{}\" NumberOfComponents=\"1\" format=\"binary\">{}</DataArray>", escape(name), block(&f64s(&mut v.iter().copied())))?;
            }
            writeln!(w, "</PointData>")?;
        }
        writeln!(w, "<Points>\n<DataArray type=\"Float64\" Name=\"Points\" NumberOfComponents=\"3\" format=\"binary\">{}</DataArray>\n</Points>", block(&points))?;
        writeln!(w, "<Polys>\n<DataArray type=\"Int64\" Name=\"connectivity\" format=\"binary\">{}</DataArray>", block(&conn))?;
        writeln!(
            w,
            "<DataArray type=\"Int64\" Name=\"offsets\" format=\"binary\">{}</DataArray>\n</Polys>",
            block(&offs)
        )?;
        writeln!(w, "</Piece>\n</PolyData>\n</VTKFile>")
    })
}
