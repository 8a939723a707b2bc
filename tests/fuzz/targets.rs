//! The fuzz targets: one function per reader, taking the raw bytes of a file.
//!
//! Shared by the `cargo test` harness (`tests/fuzz/main.rs`, bolero) and the `cargo fuzz`
//! crate (`fuzz/`, libFuzzer), which includes this file by path. Each target panics only when
//! the reader breaks its contract: every input must give `Ok` or a typed error whose `Display`
//! is a single line naming the file (the contract of `sphereshape::io::IoError`); an `Ok` value
//! must be self-consistent. A panic inside a reader is caught by the fuzzer as a crash too.
#![allow(dead_code)]

use std::path::Path;

// The hand-made files come through the harness's `common` in `cargo test`, and by path in the
// `cargo fuzz` crate (which builds with `--cfg fuzzing` and has no `common`).
#[cfg(not(fuzzing))]
use crate::common::{nifti_u8, npy_bytes};
#[cfg(fuzzing)]
#[path = "../suite/file_bytes.rs"]
mod file_bytes;
#[cfg(fuzzing)]
use file_bytes::{nifti_u8, npy_bytes};
use std::sync::OnceLock;

use sphereshape::decimate::{decimate, DecimateOptions, ProgressiveMesh, Record};
use sphereshape::io::{
    parse_mesh, parse_npy_f64_matrix, parse_npy_faces, parse_npy_points, parse_obj, parse_off,
    parse_ply, parse_stl, write_npy_faces, write_npy_positions, FaceDtype, IoError, LoadedMesh,
};
use sphereshape::mesh::Mesh;
use sphereshape::param::{refine, FinalSolver, ParamError, ParamOptions};
use sphereshape::volume::parse_label_map;

/// Every target, by the name of its corpus folder `fixtures/fuzz/<name>/`.
pub const TARGETS: &[&str] = &[
    "obj",
    "ply_ascii",
    "ply_binary",
    "off",
    "stl_ascii",
    "stl_binary",
    "npy_points",
    "npy_faces",
    "npy_matrix",
    "record",
    "init_map",
    "gifti",
    "vtk",
    "vtp",
    "nifti",
    "nrrd",
    "metaimage",
];

/// The targets whose formats carry compressed data (gzip or zlib streams, raw or in base64):
/// what they hold is bounded by what their streams inflate to, not by the input's size alone.
pub const COMPRESSED: &[&str] = &["gifti", "vtp", "nifti", "nrrd", "metaimage"];

/// Runs target `name` on `data`; `Ok(())` for `Ok` results, `Err(message)` for typed errors.
/// Panics on a contract violation.
pub fn run(name: &str, data: &[u8]) -> Result<(), String> {
    match name {
        "obj" => mesh_reader("fuzz.obj", data, parse_obj),
        "ply_ascii" | "ply_binary" => mesh_reader("fuzz.ply", data, parse_ply),
        "off" => mesh_reader("fuzz.off", data, parse_off),
        "stl_ascii" | "stl_binary" => mesh_reader("fuzz.stl", data, parse_stl),
        "npy_points" => npy_points(data),
        "npy_faces" => npy_faces(data),
        "npy_matrix" => npy_matrix(data),
        "record" => record(data),
        "init_map" => init_map(data),
        "gifti" => mesh_reader("fuzz.gii", data, parse_mesh),
        "vtk" => mesh_reader("fuzz.vtk", data, parse_mesh),
        "vtp" => mesh_reader("fuzz.vtp", data, parse_mesh),
        "nifti" => label_map("fuzz.nii", data),
        "nrrd" => label_map("fuzz.nrrd", data),
        "metaimage" => label_map("fuzz.mha", data),
        other => panic!("unknown fuzz target {other}"),
    }
}

/// The documented error contract: one line, starting with the path given to the reader.
fn check_io_error(path: &Path, e: &IoError) -> String {
    let text = e.to_string();
    let prefix = path.display().to_string();
    assert!(
        !text.contains(['\n', '\r']),
        "error message spans several lines: {text:?}"
    );
    assert!(
        text.starts_with(&prefix),
        "error message does not start with the path: {text:?}"
    );
    assert_eq!(e.path(), path, "IoError::path differs from the file");
    text
}

fn check_mesh(m: &Mesh) {
    let nv = m.num_vertices();
    assert!(nv > 0 && m.num_faces() > 0);
    for p in m.positions() {
        assert!(p.iter().all(|c| c.is_finite()), "non-finite position {p:?}");
    }
    for f in m.faces() {
        assert!(
            f.iter().all(|&v| (v as usize) < nv),
            "face {f:?} out of range"
        );
    }
}

fn mesh_reader(
    file: &str,
    data: &[u8],
    parse: fn(&Path, &[u8]) -> Result<LoadedMesh, IoError>,
) -> Result<(), String> {
    let path = Path::new(file);
    match parse(path, data) {
        Ok(loaded) => {
            check_mesh(&loaded.mesh);
            for (name, column) in &loaded.vertex_properties {
                assert_eq!(column.len(), loaded.mesh.num_vertices(), "property {name}");
            }
            Ok(())
        }
        Err(e) => Err(check_io_error(path, &e)),
    }
}

/// What a fuzzed header's detached data file reads as: nothing is read from disk while fuzzing.
const NOT_READ: &str = "detached data files are not read while fuzzing";

fn label_map(file: &str, data: &[u8]) -> Result<(), String> {
    let path = Path::new(file);
    let refuse = |p: &Path| -> Result<Vec<u8>, IoError> {
        Err(IoError::Format {
            path: p.to_path_buf(),
            message: NOT_READ.to_string(),
        })
    };
    match parse_label_map(path, data, &refuse) {
        Ok(m) => {
            let n = m.dims.iter().try_fold(1usize, |a, &d| a.checked_mul(d));
            assert_eq!(n, Some(m.values.len()), "dims {:?}", m.dims);
            assert!(
                m.affine.iter().flatten().all(|x| x.is_finite()),
                "{:?}",
                m.affine
            );
            Ok(())
        }
        // The refusal of a detached data file names that file: the reader passed it on.
        Err(e) if e.to_string().ends_with(NOT_READ) => Err(e.to_string()),
        Err(e) => Err(check_io_error(path, &e)),
    }
}

fn npy_points(data: &[u8]) -> Result<(), String> {
    let path = Path::new("fuzz_points.npy");
    match parse_npy_points(path, data) {
        Ok(_) => Ok(()),
        Err(e) => Err(check_io_error(path, &e)),
    }
}

fn npy_faces(data: &[u8]) -> Result<(), String> {
    let path = Path::new("fuzz_faces.npy");
    match parse_npy_faces(path, data) {
        Ok(faces) => {
            assert!(faces.iter().flatten().all(|&v| v < u32::MAX));
            Ok(())
        }
        Err(e) => Err(check_io_error(path, &e)),
    }
}

fn npy_matrix(data: &[u8]) -> Result<(), String> {
    let path = Path::new("fuzz_matrix.npy");
    match parse_npy_f64_matrix(path, data) {
        Ok((shape, values)) => {
            let n = shape.iter().try_fold(1usize, |a, &d| a.checked_mul(d));
            assert_eq!(n, Some(values.len()), "shape {shape:?}");
            Ok(())
        }
        Err(e) => Err(check_io_error(path, &e)),
    }
}

/// The meshes collapse records are replayed on: the level-0 and level-1 icospheres (12 and 42
/// vertices). A record is matched to the one whose vertex count it declares, to the level-0 one
/// otherwise (which then reports the count mismatch).
pub fn record_meshes() -> &'static [Mesh; 2] {
    static MESHES: OnceLock<[Mesh; 2]> = OnceLock::new();
    MESHES.get_or_init(|| {
        [
            sphereshape::sphere::icosphere(0).unwrap(),
            sphereshape::sphere::icosphere(1).unwrap(),
        ]
    })
}

fn record(data: &[u8]) -> Result<(), String> {
    // The CLI reads a record as JSON with serde_json: a syntax error is a typed error.
    let rec: Record = serde_json::from_slice(data).map_err(|e| e.to_string())?;
    let meshes = record_meshes();
    let mesh = if rec.input_vertices == meshes[1].num_vertices() {
        &meshes[1]
    } else {
        &meshes[0]
    };
    match ProgressiveMesh::from_record(mesh.clone(), rec) {
        Ok(pm) => {
            // An accepted record replays exactly and every level of it can be extracted.
            pm.verify_replay().expect("accepted record replays");
            let base = pm.base_vertices();
            for v in [base, (base + mesh.num_vertices()) / 2, mesh.num_vertices()] {
                let level = pm.level(v).expect("level of an accepted record");
                assert_eq!(level.mesh.num_vertices(), v);
            }
            Ok(())
        }
        Err(e) => {
            let text = e.to_string();
            assert!(!text.contains('\n'), "multi-line error {text:?}");
            Err(text)
        }
    }
}

/// The mesh `--init` maps are checked against: the level-1 bumpy blob (42 vertices), small so
/// that an accepted map's refinement stays in the milliseconds.
pub fn init_mesh() -> &'static Mesh {
    static MESH: OnceLock<Mesh> = OnceLock::new();
    MESH.get_or_init(|| sphereshape::shapes::bumpy_blob(1))
}

/// Options of the refinement of accepted maps: the defaults with a few sweeps (the target tests
/// the input checks, not the solver).
/// A short refinement: the target checks how a map is read and vetted, and the allocation bound
/// is the reader's, so the solver stays the 3 sweeps it always was (the projected Newton rounds'
/// sparse factorization is solver memory, not the reader's).
fn init_options() -> ParamOptions {
    ParamOptions {
        final_sweeps: 3,
        final_solver: FinalSolver::Newton,
        ..ParamOptions::default()
    }
}

fn init_map(data: &[u8]) -> Result<(), String> {
    // What `sphereshape param MESH --init MAP.obj` does: read the map, compare connectivity,
    // then refine (which checks the points: count, unit norm, orientation, cover degree).
    let path = Path::new("fuzz_init.obj");
    let map = parse_obj(path, data).map_err(|e| check_io_error(path, &e))?;
    let mesh = init_mesh();
    if let Some(diff) = mesh.connectivity_diff(&map.mesh) {
        return Err(diff.to_string());
    }
    match refine(mesh, map.mesh.positions(), &init_options()) {
        Ok(r) => {
            assert_eq!(r.metrics.flips, 0, "refinement of a bijective map flipped");
            assert!((r.metrics.cover_degree - 1.0).abs() < 1e-6);
            Ok(())
        }
        Err(
            e @ (ParamError::InitSize { .. }
            | ParamError::InitNotUnit { .. }
            | ParamError::InitFlipped { .. }
            | ParamError::InitCover(_)),
        ) => Err(e.to_string()),
        Err(e) => panic!("refine failed on a map that passed its checks: {e}"),
    }
}

/// Writes the seed corpus of every target into `dir/<target>/` from the I/O fixtures in
/// `io_fixtures` and small generated meshes. Files named `ok-*` must be accepted by their
/// target (checked by the corpus replay), the others exercise its errors.
pub fn write_seed_corpus(io_fixtures: &Path, dir: &Path) {
    use std::fs;
    let put = |target: &str, name: &str, bytes: &[u8]| {
        let d = dir.join(target);
        fs::create_dir_all(&d).unwrap();
        fs::write(d.join(name), bytes).unwrap();
    };
    let tmp = std::env::temp_dir().join(format!("sphereshape-seed-{}", std::process::id()));
    fs::create_dir_all(&tmp).unwrap();
    // Writes `mesh` with the library's writer and returns the bytes.
    let written = |name: &str, mesh: &Mesh| -> Vec<u8> {
        let p = tmp.join(name);
        sphereshape::io::write_mesh(&p, mesh).unwrap();
        fs::read(&p).unwrap()
    };

    for entry in fs::read_dir(io_fixtures).unwrap() {
        let p = entry.unwrap().path();
        let name = p.file_name().unwrap().to_string_lossy().to_string();
        let bytes = fs::read(&p).unwrap();
        let ext = p.extension().map(|e| e.to_string_lossy().to_string());
        let target = match (ext.as_deref(), name.as_str()) {
            (Some("obj"), _) => "obj",
            (Some("off"), _) => "off",
            (Some("ply"), n) if n.contains("ascii") => "ply_ascii",
            (Some("ply"), _) => "ply_binary",
            (Some("stl"), n) if n.contains("ascii") || n == "truncated.stl" => "stl_ascii",
            (Some("stl"), _) => "stl_binary",
            _ => continue,
        };
        let ok = run(target, &bytes).is_ok();
        put(
            target,
            &format!("{}fixture-{name}", if ok { "ok-" } else { "" }),
            &bytes,
        );
    }

    let small = [
        ("icosphere0", sphereshape::sphere::icosphere(0).unwrap()),
        ("blob0", sphereshape::shapes::bumpy_blob(0)),
        ("peanut1", sphereshape::shapes::peanut(1)),
        ("blob2", sphereshape::shapes::bumpy_blob(2)),
    ];
    for (name, mesh) in &small {
        put("obj", &format!("ok-{name}.obj"), &written("m.obj", mesh));
        put("off", &format!("ok-{name}.off"), &written("m.off", mesh));
        put(
            "ply_binary",
            &format!("ok-{name}.ply"),
            &written("m.ply", mesh),
        );
        put(
            "ply_ascii",
            &format!("ok-{name}.ply"),
            &ascii_ply(mesh).into_bytes(),
        );
        put(
            "stl_ascii",
            &format!("ok-{name}.stl"),
            &ascii_stl(mesh).into_bytes(),
        );
        put("stl_binary", &format!("ok-{name}.stl"), &binary_stl(mesh));
        let p = tmp.join("p.npy");
        write_npy_positions(&p, mesh.positions()).unwrap();
        put(
            "npy_points",
            &format!("ok-{name}.npy"),
            &fs::read(&p).unwrap(),
        );
        put(
            "npy_matrix",
            &format!("ok-{name}.npy"),
            &fs::read(&p).unwrap(),
        );
        for (dtype, tag) in [(FaceDtype::I64, "i8"), (FaceDtype::U32, "u4")] {
            write_npy_faces(&p, mesh.faces(), dtype).unwrap();
            put(
                "npy_faces",
                &format!("ok-{name}-{tag}.npy"),
                &fs::read(&p).unwrap(),
            );
        }
    }
    // A float32, Fortran-order, 3-D matrix and a 1-D one (written by hand: the writers only
    // produce C-order f8).
    put(
        "npy_matrix",
        "ok-f4-fortran-2x3x2.npy",
        &npy_bytes("<f4", true, "(2, 3, 2)", &[0u8; 48]),
    );
    put(
        "npy_matrix",
        "ok-f8-1d.npy",
        &npy_bytes("<f8", false, "(3,)", &[0u8; 24]),
    );
    put(
        "npy_faces",
        "ok-i4-fortran.npy",
        &npy_bytes(
            "<i4",
            true,
            "(2, 3)",
            &[0i32, 0, 1, 2, 2, 3]
                .iter()
                .flat_map(|v| v.to_le_bytes())
                .collect::<Vec<u8>>(),
        ),
    );
    put(
        "npy_points",
        "ok-f8-big-endian.npy",
        &npy_bytes(">f8", false, "(1, 3)", &[0u8; 24]),
    );

    // The mesh formats with values (GIfTI, legacy VTK, XML PolyData) by the library's writers,
    // and hand-written ASCII variants.
    for (name, mesh) in &small {
        put(
            "gifti",
            &format!("ok-{name}.surf.gii"),
            &written("m.gii", mesh),
        );
        put(
            "vtk",
            &format!("ok-{name}-binary.vtk"),
            &written("m.vtk", mesh),
        );
        put("vtp", &format!("ok-{name}.vtp"), &written("m.vtp", mesh));
    }
    put("vtk", "ok-tetra-ascii.vtk", ASCII_VTK.as_bytes());
    put("gifti", "ok-tetra-ascii.surf.gii", ASCII_GIFTI.as_bytes());
    put("vtp", "ok-tetra-ascii.vtp", ASCII_VTP.as_bytes());
    // Label maps: a 5 × 4 × 3 block with a 3 × 2 × 1 core of label 2, raw and compressed.
    let voxels: Vec<u8> = (0..60)
        .map(|v: usize| {
            let (i, j, k) = (v % 5, (v / 5) % 4, v / 20);
            2 * u8::from((1..4).contains(&i) && (1..3).contains(&j) && k == 1)
        })
        .collect();
    let nii = nifti_u8([5, 4, 3], [0.0; 3], &voxels);
    put("nifti", "ok-block.nii", &nii);
    put("nifti", "ok-block.nii.gz", &gzip(&nii));
    let nrrd = "NRRD0004\ntype: uint8\ndimension: 3\nspace: left-posterior-superior\nsizes: 5 4 3\nspace directions: (0,0.5,0) (-0.5,0,0) (0,0,2)\nspace origin: (10,20,30)\nencoding: raw\n\n";
    put(
        "nrrd",
        "ok-block-raw.nrrd",
        &[nrrd.as_bytes(), &voxels].concat(),
    );
    let gz = nrrd.replace("encoding: raw", "encoding: gzip");
    put(
        "nrrd",
        "ok-block-gzip.nrrd",
        &[gz.as_bytes(), &gzip(&voxels)].concat(),
    );
    let ascii = nrrd.replace("encoding: raw", "encoding: ascii");
    let text: Vec<String> = voxels.iter().map(|v| v.to_string()).collect();
    put(
        "nrrd",
        "ok-block-ascii.nrrd",
        format!("{ascii}{}\n", text.join(" ")).as_bytes(),
    );
    let mha = "ObjectType = Image\nNDims = 3\nBinaryData = True\nBinaryDataByteOrderMSB = False\nTransformMatrix = 0 1 0 -1 0 0 0 0 1\nOffset = 1 2 3\nElementSpacing = 0.5 0.5 2\nDimSize = 5 4 3\nElementType = MET_UCHAR\nElementDataFile = LOCAL\n";
    put(
        "metaimage",
        "ok-block.mha",
        &[mha.as_bytes(), &voxels].concat(),
    );
    let z = mha.replace("ElementType", "CompressedData = True\nElementType");
    put(
        "metaimage",
        "ok-block-zlib.mha",
        &[z.as_bytes(), &zlib(&voxels)].concat(),
    );

    for (level, mesh) in record_meshes().iter().enumerate() {
        let (pm, _) = decimate(mesh, &DecimateOptions::default()).unwrap();
        let json = serde_json::to_vec(&pm.record()).unwrap();
        put("record", &format!("ok-icosphere{level}.json"), &json);
    }

    let mesh = init_mesh();
    let map = sphereshape::param::parametrize(
        mesh,
        &ParamOptions::default(),
        &sphereshape::progress::Silent,
    )
    .unwrap();
    let sphere = mesh.with_positions(map.sphere.clone()).unwrap();
    put("init_map", "ok-blob1-map.obj", &written("s.obj", &sphere));
    // The level-1 icosphere has the blob's connectivity and is a bijective map of it too.
    let k = sphereshape::sphere::icosphere(1).unwrap();
    put("init_map", "ok-icosphere1.obj", &written("k.obj", &k));
    let _ = fs::remove_dir_all(&tmp);
}

/// A tetrahedron as legacy ASCII VTK POLYDATA with a point-data scalar.
const ASCII_VTK: &str = "# vtk DataFile Version 3.0\ntetra\nASCII\nDATASET POLYDATA\nPOINTS 4 float\n0 0 0 1 0 0 0 1 0 0 0 1\nPOLYGONS 4 16\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\nPOINT_DATA 4\nSCALARS d double 1\nLOOKUP_TABLE default\n0.5 1 2 3\n";

/// A tetrahedron as a GIfTI surface with ASCII-encoded arrays.
const ASCII_GIFTI: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<GIFTI Version="1.0" NumberOfDataArrays="2">
<DataArray Intent="NIFTI_INTENT_POINTSET" DataType="NIFTI_TYPE_FLOAT32" ArrayIndexingOrder="RowMajorOrder" Dimensionality="2" Dim0="4" Dim1="3" Encoding="ASCII" Endian="LittleEndian" ExternalFileName="" ExternalFileOffset="">
<Data>0 0 0 1 0 0 0 1 0 0 0 1</Data>
</DataArray>
<DataArray Intent="NIFTI_INTENT_TRIANGLE" DataType="NIFTI_TYPE_INT32" ArrayIndexingOrder="RowMajorOrder" Dimensionality="2" Dim0="4" Dim1="3" Encoding="ASCII" Endian="LittleEndian" ExternalFileName="" ExternalFileOffset="">
<Data>0 2 1 0 1 3 0 3 2 1 2 3</Data>
</DataArray>
</GIFTI>
"#;

/// A tetrahedron as VTK XML PolyData with ASCII arrays and a point-data array.
const ASCII_VTP: &str = r#"<?xml version="1.0"?>
<VTKFile type="PolyData" version="0.1" byte_order="LittleEndian">
<PolyData>
<Piece NumberOfPoints="4" NumberOfPolys="4">
<PointData><DataArray type="Float64" Name="d" format="ascii">0.5 1 2 3</DataArray></PointData>
<Points><DataArray type="Float32" NumberOfComponents="3" format="ascii">0 0 0 1 0 0 0 1 0 0 0 1</DataArray></Points>
<Polys>
<DataArray type="Int32" Name="connectivity" format="ascii">0 2 1 0 1 3 0 3 2 1 2 3</DataArray>
<DataArray type="Int32" Name="offsets" format="ascii">3 6 9 12</DataArray>
</Polys>
</Piece>
</PolyData>
</VTKFile>
"#;

fn gzip(data: &[u8]) -> Vec<u8> {
    use std::io::Write;
    let mut e = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
    e.write_all(data).unwrap();
    e.finish().unwrap()
}

fn zlib(data: &[u8]) -> Vec<u8> {
    use std::io::Write;
    let mut e = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
    e.write_all(data).unwrap();
    e.finish().unwrap()
}

fn ascii_ply(mesh: &Mesh) -> String {
    let mut s = format!(
        "ply\nformat ascii 1.0\nelement vertex {}\nproperty float x\nproperty float y\n\
         property float z\nelement face {}\nproperty list uchar int vertex_indices\nend_header\n",
        mesh.num_vertices(),
        mesh.num_faces()
    );
    for p in mesh.positions() {
        s.push_str(&format!(
            "{} {} {}\n",
            p[0] as f32, p[1] as f32, p[2] as f32
        ));
    }
    for f in mesh.faces() {
        s.push_str(&format!("3 {} {} {}\n", f[0], f[1], f[2]));
    }
    s
}

fn ascii_stl(mesh: &Mesh) -> String {
    let mut s = String::from("solid fuzz\n");
    for f in mesh.faces() {
        s.push_str("facet normal 0 0 0\nouter loop\n");
        for &v in f {
            let p = mesh.positions()[v as usize];
            s.push_str(&format!(
                "vertex {} {} {}\n",
                p[0] as f32, p[1] as f32, p[2] as f32
            ));
        }
        s.push_str("endloop\nendfacet\n");
    }
    s.push_str("endsolid fuzz\n");
    s
}

fn binary_stl(mesh: &Mesh) -> Vec<u8> {
    let mut out = vec![0u8; 80];
    out[..10].copy_from_slice(b"sphereshap");
    out.extend_from_slice(&(mesh.num_faces() as u32).to_le_bytes());
    for f in mesh.faces() {
        out.extend_from_slice(&[0u8; 12]);
        for &v in f {
            for c in mesh.positions()[v as usize] {
                out.extend_from_slice(&(c as f32).to_le_bytes());
            }
        }
        out.extend_from_slice(&[0u8; 2]);
    }
    out
}
