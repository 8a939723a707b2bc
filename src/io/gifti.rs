//! GIfTI (`.gii`: `.surf.gii` surfaces, `.func.gii` / `.shape.gii` per-vertex data): reader on
//! `quick-xml`, hand-written writer.
//!
//! GIfTI ("GIFTI Surface Data Format", Harwell et al., version 1.0, 2011) is XML: a list of
//! `DataArray`s, each with an intent (`NIFTI_INTENT_POINTSET` for #V by 3 positions,
//! `NIFTI_INTENT_TRIANGLE` for #F by 3 indices, anything else per-vertex data), a NIfTI data
//! type, dimensions, an order (row or column major) and an encoding: `ASCII`, `Base64Binary`
//! or `GZipBase64Binary` (base64 of a zlib stream, as nibabel and FreeSurfer write it; a gzip
//! stream is accepted too). `ExternalFileBinary` is refused with a message. No reader crate of
//! the format exists; quick-xml does the XML, the array decoding is ours (`typed`).
//!
//! The writer is hand-written (a few XML lines per array): little-endian `GZipBase64Binary`,
//! row major. Coordinates and values are stored as `NIFTI_TYPE_FLOAT32` when every value is
//! exactly a float32 (a surface read from FreeSurfer, nibabel or Workbench keeps its type and
//! its bits), else as `NIFTI_TYPE_FLOAT64`, so that computed results keep full precision.
//! Faces are `NIFTI_TYPE_INT32`. The pointset carries an identity coordinate system
//! (`NIFTI_XFORM_UNKNOWN`), as nibabel writes; coordinates are as given (FreeSurfer's and
//! Workbench's surfaces are in RAS millimetres).

use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;

use base64::Engine;

use super::typed::{decode, deflate_zlib, fits_f32, inflate, DType, Packing};
use super::xml::{escape, parse, Node};
use super::{atomic, build_mesh, check_not_empty, IoError, LoadedMesh};
use crate::mesh::Mesh;

/// One `DataArray` of a GIfTI file, decoded.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct GiftiArray {
    /// The `Intent` attribute, e.g. `NIFTI_INTENT_POINTSET`, `NIFTI_INTENT_SHAPE`.
    pub intent: String,
    /// The `Name` entry of the array's metadata, if any.
    pub name: Option<String>,
    /// Dimensions (`Dim0`, `Dim1`, ...), at most 6.
    pub dims: Vec<usize>,
    /// Values in row-major order (column-major arrays are transposed), converted to f64.
    pub data: Vec<f64>,
}

/// Reads every data array of a GIfTI file (see the module doc for what is accepted).
pub(crate) fn read_gifti(path: &Path) -> Result<Vec<GiftiArray>, IoError> {
    let bytes = super::read_bytes(path)?;
    let bytes = super::maybe_gunzip(path, &bytes)?;
    parse_gifti(path, &bytes)
}

/// Parses GIfTI content held in memory; `path` is only used in error messages.
pub(crate) fn parse_gifti(path: &Path, bytes: &[u8]) -> Result<Vec<GiftiArray>, IoError> {
    check_not_empty(path, bytes)?;
    let root = parse(path, bytes)?;
    if root.name != "GIFTI" {
        return Err(IoError::format(
            path,
            format!(
                "not a GIfTI file: the root element is <{}>, not <GIFTI>",
                root.name
            ),
        ));
    }
    root.children_named("DataArray")
        .enumerate()
        .map(|(i, da)| parse_array(path, i, da))
        .collect()
}

fn dtype_of(name: &str) -> Option<DType> {
    Some(match name {
        "NIFTI_TYPE_UINT8" => DType::U8,
        "NIFTI_TYPE_INT8" => DType::I8,
        "NIFTI_TYPE_UINT16" => DType::U16,
        "NIFTI_TYPE_INT16" => DType::I16,
        "NIFTI_TYPE_UINT32" => DType::U32,
        "NIFTI_TYPE_INT32" => DType::I32,
        "NIFTI_TYPE_UINT64" => DType::U64,
        "NIFTI_TYPE_INT64" => DType::I64,
        "NIFTI_TYPE_FLOAT32" => DType::F32,
        "NIFTI_TYPE_FLOAT64" => DType::F64,
        _ => return None,
    })
}

fn parse_array(path: &Path, index: usize, da: &Node) -> Result<GiftiArray, IoError> {
    let bad = |m: String| IoError::element(path, "DataArray", index, m);
    let need = |k: &str| da.attr(k).ok_or_else(|| bad(format!("no {k} attribute")));
    let intent = need("Intent")?.to_string();
    let dtype_name = need("DataType")?;
    let dtype =
        dtype_of(dtype_name).ok_or_else(|| bad(format!("unsupported DataType {dtype_name}")))?;
    let ndim: usize = need("Dimensionality")?
        .trim()
        .parse()
        .ok()
        .filter(|d| (1..=6).contains(d))
        .ok_or_else(|| bad("Dimensionality must be 1 to 6".into()))?;
    let mut dims = Vec::with_capacity(ndim);
    for k in 0..ndim {
        let d: usize = need(&format!("Dim{k}"))?
            .trim()
            .parse()
            .map_err(|_| bad(format!("Dim{k} is not a non-negative integer")))?;
        dims.push(d);
    }
    let count = dims
        .iter()
        .try_fold(1usize, |a, &d| a.checked_mul(d))
        .ok_or_else(|| bad("dimensions overflow".into()))?;
    let column_major = match da.attr("ArrayIndexingOrder").unwrap_or("RowMajorOrder") {
        "RowMajorOrder" => false,
        "ColumnMajorOrder" => true,
        o => return Err(bad(format!("unknown ArrayIndexingOrder {o}"))),
    };
    let big = match da.attr("Endian").unwrap_or("LittleEndian") {
        "LittleEndian" => false,
        "BigEndian" => true,
        o => return Err(bad(format!("unknown Endian {o}"))),
    };
    let text = da.child("Data").map(|d| d.text.as_str()).unwrap_or("");
    let data =
        match need("Encoding")? {
            "ASCII" => {
                let mut out = Vec::with_capacity(count.min(text.len() / 2 + 1));
                for w in text.split_ascii_whitespace() {
                    let v: f64 = w.parse().map_err(|_| {
                        bad(format!("ASCII value {} is not a number", super::quote(w)))
                    })?;
                    out.push(v);
                }
                if out.len() != count {
                    return Err(bad(format!(
                        "{} ASCII values, the dimensions declare {count}",
                        out.len()
                    )));
                }
                out
            }
            enc @ ("Base64Binary" | "GZipBase64Binary") => {
                let clean: Vec<u8> = text.bytes().filter(|b| !b.is_ascii_whitespace()).collect();
                let raw = base64::engine::general_purpose::STANDARD
                    .decode(&clean)
                    .map_err(|e| bad(format!("bad base64 data ({e})")))?;
                let nbytes = count
                    .checked_mul(dtype.size())
                    .ok_or_else(|| bad("dimensions overflow".into()))?;
                let raw = if enc == "GZipBase64Binary" {
                    let packing = if raw.starts_with(&[0x1f, 0x8b]) {
                        Packing::Gzip
                    } else {
                        Packing::Zlib
                    };
                    inflate(&raw, packing, nbytes).map_err(bad)?
                } else {
                    raw
                };
                if raw.len() != nbytes {
                    return Err(bad(format!(
                        "file is truncated: {} bytes of data, the dimensions declare {nbytes}",
                        raw.len()
                    )));
                }
                decode(&raw, dtype, count, big).ok_or_else(|| bad("data too short".into()))?
            }
            "ExternalFileBinary" => return Err(bad(
                "ExternalFileBinary is not supported: convert the file with nibabel or wb_command \
                 to GZipBase64Binary"
                    .into(),
            )),
            o => return Err(bad(format!("unknown Encoding {o}"))),
        };
    let data = if column_major && dims.len() == 2 {
        let (r, c) = (dims[0], dims[1]);
        let mut t = vec![0.0; count];
        for i in 0..r {
            for j in 0..c {
                t[i * c + j] = data[j * r + i];
            }
        }
        t
    } else {
        data
    };
    let name = da.child("MetaData").and_then(|md| {
        md.children_named("MD").find_map(|e| {
            let k = e.child("Name").map(|n| n.text.trim())?;
            (k == "Name").then(|| e.child("Value").map(|v| v.text.trim().to_string()))?
        })
    });
    Ok(GiftiArray {
        intent,
        name,
        dims,
        data,
    })
}

/// The surface of decoded GIfTI arrays: the `NIFTI_INTENT_POINTSET` array (#V by 3) and the
/// `NIFTI_INTENT_TRIANGLE` array (#F by 3, 0-based). The other arrays of the file, when #V long
/// and one-dimensional (or #V by 1), are returned in [`LoadedMesh::vertex_properties`] under
/// their `Name` (or `array<k>`).
pub(crate) fn gifti_to_mesh(path: &Path, arrays: &[GiftiArray]) -> Result<LoadedMesh, IoError> {
    let find = |intent: &str| arrays.iter().position(|a| a.intent == intent);
    let Some(ip) = find("NIFTI_INTENT_POINTSET") else {
        return Err(IoError::format(
            path,
            "no NIFTI_INTENT_POINTSET array: not a surface (a .func.gii or .shape.gii holds \
             per-vertex values only)",
        ));
    };
    let Some(it) = find("NIFTI_INTENT_TRIANGLE") else {
        return Err(IoError::format(path, "no NIFTI_INTENT_TRIANGLE array"));
    };
    let (p, t) = (&arrays[ip], &arrays[it]);
    if p.dims.len() != 2 || p.dims[1] != 3 {
        return Err(IoError::element(
            path,
            "DataArray",
            ip,
            format!("pointset dimensions {:?}, expected [#V, 3]", p.dims),
        ));
    }
    if t.dims.len() != 2 || t.dims[1] != 3 {
        return Err(IoError::element(
            path,
            "DataArray",
            it,
            format!("triangle dimensions {:?}, expected [#F, 3]", t.dims),
        ));
    }
    let positions: Vec<[f64; 3]> = p.data.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
    let nv = positions.len();
    let mut faces = Vec::with_capacity(t.dims[0]);
    for (f, c) in t.data.chunks_exact(3).enumerate() {
        let mut tri = [0u32; 3];
        for k in 0..3 {
            let v = c[k];
            if !(v >= 0.0 && v.fract() == 0.0 && v < nv as f64) {
                return Err(IoError::element(
                    path,
                    "face",
                    f,
                    format!("vertex index {v} outside 0..{nv}"),
                ));
            }
            tri[k] = v as u32;
        }
        faces.push(tri);
    }
    let mut vertex_properties = BTreeMap::new();
    for (k, a) in arrays.iter().enumerate() {
        if k == ip || k == it {
            continue;
        }
        let per_vertex = a.dims[0] == nv && a.dims.iter().skip(1).all(|&d| d == 1);
        if per_vertex {
            let name = a.name.clone().unwrap_or_else(|| format!("array{k}"));
            vertex_properties.insert(name, a.data.clone());
        }
    }
    Ok(LoadedMesh {
        mesh: build_mesh(path, positions, faces)?,
        vertex_properties,
        polygons_triangulated: 0,
        duplicate_vertices_merged: 0,
    })
}

/// Reads the per-vertex arrays of a GIfTI data file (`.func.gii`, `.shape.gii`, or the extra
/// arrays of a surface file): every one-dimensional (or N by 1) array, keyed by its `Name`
/// metadata (or `array<k>`, its 0-based position), with its N values.
pub fn read_gifti_data(path: &Path) -> Result<BTreeMap<String, Vec<f64>>, IoError> {
    let arrays = read_gifti(path)?;
    let mut out = BTreeMap::new();
    for (k, a) in arrays.into_iter().enumerate() {
        if a.intent == "NIFTI_INTENT_POINTSET" || a.intent == "NIFTI_INTENT_TRIANGLE" {
            continue;
        }
        if a.dims.iter().skip(1).all(|&d| d == 1) {
            out.insert(a.name.unwrap_or_else(|| format!("array{k}")), a.data);
        }
    }
    Ok(out)
}

/// Float storage: float32 when lossless (see the module doc), else float64.
fn float_payload(values: &[f64]) -> (&'static str, Vec<u8>) {
    if fits_f32(values.iter().copied()) {
        let mut b = Vec::with_capacity(values.len() * 4);
        for &v in values {
            b.extend_from_slice(&(v as f32).to_le_bytes());
        }
        ("NIFTI_TYPE_FLOAT32", b)
    } else {
        let mut b = Vec::with_capacity(values.len() * 8);
        for &v in values {
            b.extend_from_slice(&v.to_le_bytes());
        }
        ("NIFTI_TYPE_FLOAT64", b)
    }
}

struct OutArray<'a> {
    intent: &'static str,
    dtype: &'static str,
    dims: Vec<usize>,
    name: Option<&'a str>,
    payload: Vec<u8>,
    coordsys: bool,
}

fn write_arrays(path: &Path, arrays: &[OutArray<'_>]) -> Result<(), IoError> {
    atomic::write_atomic(path, |w| {
        write!(
            w,
            "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n\
             <!DOCTYPE GIFTI SYSTEM \"http://www.nitrc.org/frs/download.php/115/gifti.dtd\">\n\
             <GIFTI Version=\"1.0\" NumberOfDataArrays=\"{}\">\n\
             <MetaData>\n<MD><Name><![CDATA[generator]]></Name><Value><![CDATA[sphereshape]]></Value></MD>\n</MetaData>\n\
             <LabelTable/>\n",
            arrays.len()
        )?;
        for a in arrays {
            write!(
                w,
                "<DataArray Intent=\"{}\" DataType=\"{}\" ArrayIndexingOrder=\"RowMajorOrder\" Dimensionality=\"{}\"",
                a.intent,
                a.dtype,
                a.dims.len()
            )?;
            for (k, d) in a.dims.iter().enumerate() {
                write!(w, " Dim{k}=\"{d}\"")?;
            }
            writeln!(w, " Encoding=\"GZipBase64Binary\" Endian=\"LittleEndian\" ExternalFileName=\"\" ExternalFileOffset=\"\">")?;
            match a.name {
                Some(n) => writeln!(
                    w,
                    "<MetaData>\n<MD><Name>Name</Name><Value>{}</Value></MD>\n</MetaData>",
                    escape(n)
                )?,
                None => writeln!(w, "<MetaData/>")?,
            }
            if a.coordsys {
                writeln!(
                    w,
                    "<CoordinateSystemTransformMatrix>\n<DataSpace><![CDATA[NIFTI_XFORM_UNKNOWN]]></DataSpace>\n\
                     <TransformedSpace><![CDATA[NIFTI_XFORM_UNKNOWN]]></TransformedSpace>\n\
                     <MatrixData>1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1</MatrixData>\n</CoordinateSystemTransformMatrix>"
                )?;
            }
            let b64 = base64::engine::general_purpose::STANDARD.encode(deflate_zlib(&a.payload));
            writeln!(w, "<Data>{b64}</Data>\n</DataArray>")?;
        }
        writeln!(w, "</GIFTI>")
    })
}

fn check_values(
    path: &Path,
    nv: usize,
    values: &BTreeMap<String, Vec<f64>>,
) -> Result<(), IoError> {
    for (name, v) in values {
        if v.len() != nv {
            return Err(IoError::invalid_input(
                path,
                format!(
                    "values '{name}' have {} entries, expected {nv} (one per vertex)",
                    v.len()
                ),
            ));
        }
    }
    Ok(())
}

/// Writes a GIfTI surface (`.surf.gii`) atomically: the positions (#V by 3) and the faces
/// (#F by 3, `NIFTI_TYPE_INT32`), see the module doc for the storage.
pub(crate) fn write_gifti_surface(path: &Path, mesh: &Mesh) -> Result<(), IoError> {
    let flat: Vec<f64> = mesh.positions().iter().flatten().copied().collect();
    let (dtype, payload) = float_payload(&flat);
    let mut fb = Vec::with_capacity(mesh.num_faces() * 12);
    for f in mesh.faces() {
        for &v in f {
            let v = i32::try_from(v).map_err(|_| {
                IoError::invalid_input(path, "vertex indices do not fit NIFTI_TYPE_INT32")
            })?;
            fb.extend_from_slice(&v.to_le_bytes());
        }
    }
    write_arrays(
        path,
        &[
            OutArray {
                intent: "NIFTI_INTENT_POINTSET",
                dtype,
                dims: vec![mesh.num_vertices(), 3],
                name: None,
                payload,
                coordsys: true,
            },
            OutArray {
                intent: "NIFTI_INTENT_TRIANGLE",
                dtype: "NIFTI_TYPE_INT32",
                dims: vec![mesh.num_faces(), 3],
                name: None,
                payload: fb,
                coordsys: false,
            },
        ],
    )
}

/// Writes per-vertex values as a GIfTI data file (`.func.gii` or `.shape.gii`) atomically: one
/// `NIFTI_INTENT_SHAPE` array per entry, in key order, named by its key, each `nv` long
/// (checked: [`IoError::InvalidInput`], nothing written).
pub(crate) fn write_gifti_data(
    path: &Path,
    nv: usize,
    values: &BTreeMap<String, Vec<f64>>,
) -> Result<(), IoError> {
    check_values(path, nv, values)?;
    if values.is_empty() {
        return Err(IoError::invalid_input(
            path,
            "no per-vertex values to write",
        ));
    }
    let arrays: Vec<OutArray<'_>> = values
        .iter()
        .map(|(name, v)| {
            let (dtype, payload) = float_payload(v);
            OutArray {
                intent: "NIFTI_INTENT_SHAPE",
                dtype,
                dims: vec![nv],
                name: Some(name.as_str()),
                payload,
                coordsys: false,
            }
        })
        .collect();
    write_arrays(path, &arrays)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn column_major_ascii_is_transposed_and_names_are_read() {
        let xml = r#"<?xml version="1.0"?><GIFTI Version="1.0" NumberOfDataArrays="1">
<DataArray Intent="NIFTI_INTENT_NONE" DataType="NIFTI_TYPE_FLOAT32" ArrayIndexingOrder="ColumnMajorOrder"
 Dimensionality="2" Dim0="2" Dim1="3" Encoding="ASCII" Endian="LittleEndian">
<MetaData><MD><Name>Name</Name><Value><![CDATA[thick&ness]]></Value></MD></MetaData>
<Data>1 4 2 5 3 6</Data></DataArray></GIFTI>"#;
        let a = parse_gifti(Path::new("t.gii"), xml.as_bytes()).unwrap();
        assert_eq!(a[0].data, vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
        assert_eq!(a[0].name.as_deref(), Some("thick&ness"));
    }

    #[test]
    fn wrong_counts_and_external_files_are_refused() {
        let xml = r#"<GIFTI><DataArray Intent="NIFTI_INTENT_NONE" DataType="NIFTI_TYPE_FLOAT32"
 Dimensionality="1" Dim0="3" Encoding="ASCII"><Data>1 2</Data></DataArray></GIFTI>"#;
        let e = parse_gifti(Path::new("t.gii"), xml.as_bytes())
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("2 ASCII values, the dimensions declare 3"),
            "{e}"
        );
        let xml = xml.replace("ASCII", "ExternalFileBinary");
        let e = parse_gifti(Path::new("t.gii"), xml.as_bytes())
            .unwrap_err()
            .to_string();
        assert!(e.contains("ExternalFileBinary"), "{e}");
    }
}
