//! Textured Wavefront OBJ: writer of OBJ + MTL + PNG triples and a reader for `v`/`vt`/`f v/vt`
//! files with `mtllib` and `map_Kd` resolution.
//!
//! Kept apart from [`crate::io::obj`], whose reader deliberately ignores texture data and
//! whose output must stay a plain mesh: here the UV indices of the corners matter.
//!
//! Files written by [`write_textured`] for `OUT.obj`: `OUT_texture.png` (the texture), `OUT.mtl` (one
//! material `sphereshape_texture` with `map_Kd OUT_texture.png`, relative), then `OUT.obj` (`mtllib
//! OUT.mtl`, `v` lines with round-trip-exact numbers like [`crate::io::obj::write_obj`], `vt`
//! lines, optional `vn` lines, `usemtl`, and `f v/vt` or `f v/vt/vn` corners). Each file is
//! written atomically, in this order, so an OBJ never refers to a missing file.

#[cfg(feature = "pictures")]
use std::io::Write;
use std::path::{Path, PathBuf};

#[cfg(feature = "pictures")]
use super::image::Image;
use super::seam::TexturedMesh;
use super::TextureError;
#[cfg(feature = "pictures")]
use crate::io::atomic::write_atomic;
use crate::io::{
    build_mesh, decode_nonempty_text, decode_text, fan_triangulate, numbered_lines, quote, IoError,
};
#[cfg(feature = "pictures")]
use crate::mesh::geometry::vertex_normals;
use crate::mesh::Mesh;

/// Name of the one material written by [`write_textured`].
#[cfg(feature = "pictures")]
pub(crate) const MATERIAL: &str = "sphereshape_texture";

/// The three files written by [`write_textured`].
#[cfg(feature = "pictures")]
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TexturedPaths {
    /// The OBJ, as given.
    pub obj: PathBuf,
    /// The MTL next to it (OBJ path with extension `mtl`).
    pub mtl: PathBuf,
    /// The texture image next to it: `OUT_texture.png` for `OUT.obj` (a name that says it is
    /// the texture, not a picture of the result).
    pub png: PathBuf,
}

#[cfg(feature = "pictures")]
impl TexturedPaths {
    /// The MTL and PNG paths of an OBJ path (same stem, same directory).
    pub(crate) fn for_obj(obj: &Path) -> Self {
        TexturedPaths {
            obj: obj.to_path_buf(),
            mtl: obj.with_extension("mtl"),
            png: {
                let stem = obj
                    .file_stem()
                    .map_or_else(|| "texture".into(), |s| s.to_string_lossy().into_owned());
                obj.with_file_name(format!("{stem}_texture.png"))
            },
        }
    }
}

#[cfg(feature = "pictures")]
/// Writes `OUT_texture.png`, `OUT.mtl` and `OUT.obj` (see the module doc) for `obj` = `OUT.obj`;
/// with `normals`, area-weighted vertex normals are written as `vn` (one per vertex).
pub fn write_textured(
    obj: &Path,
    tm: &TexturedMesh,
    texture: &Image,
    normals: bool,
) -> Result<TexturedPaths, TextureError> {
    let paths = TexturedPaths::for_obj(obj);
    if paths.mtl == paths.obj || paths.png == paths.obj {
        return Err(TextureError::Io(IoError::InvalidInput {
            path: obj.to_path_buf(),
            message: "the textured OBJ needs an extension other than .mtl/.png (use .obj)"
                .to_string(),
        }));
    }
    let name = |p: &Path| {
        p.file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default()
    };
    texture.write_png(&paths.png)?;
    let png_name = name(&paths.png);
    write_atomic(&paths.mtl, |w| {
        writeln!(w, "# sphereshape texture material")?;
        writeln!(w, "newmtl {MATERIAL}")?;
        writeln!(w, "Ka 1 1 1\nKd 1 1 1\nKs 0 0 0\nd 1\nillum 1")?;
        writeln!(w, "map_Kd {png_name}")
    })?;
    let mtl_name = name(&paths.mtl);
    let mesh = tm.mesh();
    let vn = if normals {
        vertex_normals(mesh)
    } else {
        Vec::new()
    };
    write_atomic(&paths.obj, |w| {
        writeln!(
            w,
            "# sphereshape textured mesh\n# {} vertices, {} uv vertices, {} faces",
            mesh.num_vertices(),
            tm.uvs().len(),
            mesh.num_faces()
        )?;
        writeln!(w, "mtllib {mtl_name}")?;
        for [x, y, z] in mesh.positions() {
            writeln!(w, "v {x:?} {y:?} {z:?}")?;
        }
        for [u, v] in tm.uvs() {
            writeln!(w, "vt {u:?} {v:?}")?;
        }
        for [x, y, z] in &vn {
            writeln!(w, "vn {x:?} {y:?} {z:?}")?;
        }
        writeln!(w, "usemtl {MATERIAL}")?;
        for (f, t) in mesh.faces().iter().zip(tm.uv_faces()) {
            write!(w, "f")?;
            for k in 0..3 {
                let (a, b) = (u64::from(f[k]) + 1, u64::from(t[k]) + 1);
                if normals {
                    write!(w, " {a}/{b}/{a}")?;
                } else {
                    write!(w, " {a}/{b}")?;
                }
            }
            writeln!(w)?;
        }
        Ok(())
    })?;
    Ok(paths)
}

/// An OBJ file read by [`read_textured_obj`].
#[derive(Debug, Clone, PartialEq)]
pub struct TexturedObj {
    /// Positions (file order) and faces (polygons fan-triangulated).
    pub mesh: Mesh,
    /// The same mesh with per-corner UVs, when every face corner has a `vt` index; `None` when
    /// no face has one.
    pub textured: Option<TexturedMesh>,
    /// The first `mtllib`, resolved relative to the OBJ's directory.
    pub mtllib: Option<PathBuf>,
    /// The `map_Kd` image of the first material named by `usemtl` (or, without `usemtl`, of
    /// the first material with a `map_Kd`), resolved relative to the MTL's directory. The image
    /// is not read here; it need not exist.
    pub texture: Option<PathBuf>,
}

/// Statements skipped without checking their arguments.
const IGNORED: &[&str] = &["vn", "vp", "o", "g", "s", "l", "p"];

/// Reads an OBJ with optional texture coordinates: `v x y z [...]`, `vt u [v [w]]` (v defaults
/// to 0), `f` corners `i`, `i/t`, `i//n`, `i/t/n` (negative indices relative, forward
/// references allowed, polygons fan-triangulated; either every corner of the file has a `t` or
/// none), `mtllib`, `usemtl`, `#` comments, and `vn vp o g s l p` ignored. Any other statement
/// is an error with its line number, as is a mix of corners with and without `t`. The MTL file
/// named by `mtllib` must exist and is scanned for `newmtl` / `map_Kd` (the last word of a
/// `map_Kd` line is the file, options before it are ignored).
pub fn read_textured_obj(path: &Path) -> Result<TexturedObj, TextureError> {
    let bytes = std::fs::read(path).map_err(|e| IoError::Io {
        path: path.to_path_buf(),
        error: e,
    })?;
    let text = decode_nonempty_text(path, &bytes)?;
    let mut obj = ObjState::default();
    for (line_no, line) in numbered_lines(text) {
        let trimmed = line.trim();
        let mut words = trimmed.split_ascii_whitespace();
        let Some(keyword) = words.next() else {
            continue;
        };
        if keyword.starts_with('#') {
            continue;
        }
        let err = |m: String| TextureError::Io(IoError::parse(path, line_no, m));
        match keyword {
            "v" => obj.vertex(words, &err)?,
            "vt" => obj.texture_vertex(words, &err)?,
            "f" => obj.face(words, line_no, &err)?,
            "mtllib" => {
                let name = trimmed["mtllib".len()..].trim();
                if name.is_empty() {
                    return Err(err("mtllib without a file name".to_string()));
                }
                obj.mtllib.get_or_insert_with(|| name.to_string());
            }
            "usemtl" => {
                let name = trimmed["usemtl".len()..].trim();
                obj.usemtl.get_or_insert_with(|| name.to_string());
            }
            k if IGNORED.contains(&k) => {}
            other => return Err(err(format!("unknown OBJ statement {}", quote(other)))),
        }
    }
    obj.check_refs(path)?;
    let mesh = build_mesh(path, obj.positions, obj.faces)?;
    let textured = if obj.uv_faces.is_empty() {
        None
    } else {
        Some(TexturedMesh::new(mesh.clone(), obj.uvs, obj.uv_faces)?)
    };
    let dir = path.parent().unwrap_or(Path::new(""));
    let mtllib = obj.mtllib.map(|m| dir.join(m));
    let texture = match &mtllib {
        Some(m) => map_kd(m, obj.usemtl.as_deref())?,
        None => None,
    };
    Ok(TexturedObj {
        mesh,
        textured,
        mtllib,
        texture,
    })
}

/// The statements of a textured OBJ read so far.
#[derive(Default)]
struct ObjState {
    positions: Vec<[f64; 3]>,
    uvs: Vec<[f64; 2]>,
    faces: Vec<[u32; 3]>,
    uv_faces: Vec<[u32; 3]>,
    /// (line, 0-based index, is_uv) of every positive index, checked once all lines are read.
    max_ref: Vec<(usize, u64, bool)>,
    /// Whether the first face corner had a texture index, and its line.
    has_uv: Option<(bool, usize)>,
    mtllib: Option<String>,
    usemtl: Option<String>,
    corner_v: Vec<u32>,
    corner_t: Vec<u32>,
}

/// Makes the error of one line from its message.
type LineError<'a> = &'a dyn Fn(String) -> TextureError;

impl ObjState {
    /// `v x y z [...]`: the first three numbers.
    fn vertex<'w>(
        &mut self,
        mut words: impl Iterator<Item = &'w str>,
        err: LineError<'_>,
    ) -> Result<(), TextureError> {
        let mut p = [0.0f64; 3];
        for (axis, c) in p.iter_mut().enumerate() {
            let w = words
                .next()
                .ok_or_else(|| err(format!("vertex has {axis} coordinates, expected 3")))?;
            *c = parse_number(w)
                .ok_or_else(|| err(format!("cannot parse coordinate {}", quote(w))))?;
        }
        self.positions.push(p);
        Ok(())
    }

    /// `vt u [v [w]]`: v defaults to 0.
    fn texture_vertex<'w>(
        &mut self,
        mut words: impl Iterator<Item = &'w str>,
        err: LineError<'_>,
    ) -> Result<(), TextureError> {
        let w = words
            .next()
            .ok_or_else(|| err("texture vertex without coordinates".to_string()))?;
        let u = parse_number(w)
            .ok_or_else(|| err(format!("cannot parse texture coordinate {}", quote(w))))?;
        let v = match words.next() {
            Some(w) => parse_number(w)
                .ok_or_else(|| err(format!("cannot parse texture coordinate {}", quote(w))))?,
            None => 0.0,
        };
        self.uvs.push([u, v]);
        Ok(())
    }

    /// `f` with corners `i`, `i/t`, `i//n`, `i/t/n` on line `line_no`, fan-triangulated.
    fn face<'w>(
        &mut self,
        words: impl Iterator<Item = &'w str>,
        line_no: usize,
        err: LineError<'_>,
    ) -> Result<(), TextureError> {
        self.corner_v.clear();
        self.corner_t.clear();
        for w in words {
            self.corner(w, line_no, err)?;
        }
        if self.corner_v.len() < 3 {
            return Err(err(format!(
                "face has {} vertices, at least 3 needed",
                self.corner_v.len()
            )));
        }
        fan_triangulate(&self.corner_v, &mut self.faces);
        if !self.corner_t.is_empty() {
            fan_triangulate(&self.corner_t, &mut self.uv_faces);
        }
        Ok(())
    }

    /// One face corner `w`: its vertex and, when the file's corners have them, texture index.
    fn corner(&mut self, w: &str, line_no: usize, err: LineError<'_>) -> Result<(), TextureError> {
        let mut parts = w.split('/');
        let vi = parts.next().unwrap_or_default();
        let ti = parts.next().unwrap_or_default();
        let ni = parts.next().unwrap_or_default();
        if parts.next().is_some() || (!ni.is_empty() && ni.parse::<i64>().is_err()) {
            return Err(err(format!("cannot parse face corner {}", quote(w))));
        }
        let v = resolve(vi, self.positions.len())
            .map_err(|m| err(format!("face corner {}: {m}", quote(w))))?;
        self.corner_v.push(v);
        let with_t = !ti.is_empty();
        match self.has_uv {
            None => self.has_uv = Some((with_t, line_no)),
            Some((h, first)) if h != with_t => {
                return Err(err(format!(
                    "face corner {} {} a texture index but line {first} {}: all corners must agree",
                    quote(w),
                    if with_t { "has" } else { "lacks" },
                    if h { "has one" } else { "has none" }
                )))
            }
            _ => {}
        }
        if with_t {
            let t = resolve(ti, self.uvs.len())
                .map_err(|m| err(format!("face corner {}: {m}", quote(w))))?;
            self.corner_t.push(t);
            self.max_ref.push((line_no, u64::from(t), true));
        }
        self.max_ref.push((line_no, u64::from(v), false));
        Ok(())
    }

    /// Every index the faces use must name a vertex (or texture vertex) of the whole file.
    fn check_refs(&self, path: &Path) -> Result<(), TextureError> {
        for &(line, index, is_uv) in &self.max_ref {
            let (count, what) = if is_uv {
                (self.uvs.len(), "texture vertices")
            } else {
                (self.positions.len(), "vertices")
            };
            if index >= count as u64 {
                return Err(TextureError::Io(IoError::parse(
                    path,
                    line,
                    format!(
                        "face refers to index {}, but the file has {count} {what}",
                        index + 1
                    ),
                )));
            }
        }
        Ok(())
    }
}

/// The `map_Kd` of material `wanted` (or of the first material having one), relative to the
/// MTL's directory.
fn map_kd(mtl: &Path, wanted: Option<&str>) -> Result<Option<PathBuf>, TextureError> {
    let bytes = std::fs::read(mtl).map_err(|e| IoError::Io {
        path: mtl.to_path_buf(),
        error: e,
    })?;
    let text = decode_text(mtl, &bytes)?;
    let mut current: Option<String> = None;
    let mut first: Option<String> = None;
    for (_, line) in numbered_lines(text) {
        let t = line.trim();
        if let Some(rest) = t.strip_prefix("newmtl") {
            current = Some(rest.trim().to_string());
        } else if let Some(rest) = t.strip_prefix("map_Kd") {
            let Some(file) = rest.split_ascii_whitespace().last() else {
                continue;
            };
            if wanted.is_some() && current.as_deref() == wanted {
                let dir = mtl.parent().unwrap_or(Path::new(""));
                return Ok(Some(dir.join(file)));
            }
            first.get_or_insert_with(|| file.to_string());
        }
    }
    if wanted.is_some() {
        // The used material has no map_Kd: no texture rather than another material's.
        return Ok(None);
    }
    let dir = mtl.parent().unwrap_or(Path::new(""));
    Ok(first.map(|f| dir.join(f)))
}

fn parse_number(w: &str) -> Option<f64> {
    w.parse::<f64>().ok().filter(|x| x.is_finite())
}

/// 1-based (or negative, relative to `defined`) OBJ index → 0-based.
fn resolve(word: &str, defined: usize) -> Result<u32, String> {
    let i: i64 = word
        .parse()
        .map_err(|_| format!("cannot parse index {}", quote(word)))?;
    let r = match i {
        0 => return Err("index 0 is invalid (OBJ indices start at 1)".to_string()),
        i if i > 0 => i - 1,
        i => {
            let r = defined as i64 + i;
            if r < 0 {
                return Err(format!(
                    "relative index {i}, but only {defined} are defined before this line"
                ));
            }
            r
        }
    };
    u32::try_from(r)
        .ok()
        .filter(|&r| r < u32::MAX)
        .ok_or_else(|| format!("index {i} exceeds the u32 range"))
}
