//! Tests of the mesh I/O stage on the fixtures in `fixtures/io` (made by
//! `fixtures/io/make_fixtures.py`): every format reads the unit cube, writers round-trip bit
//! for bit, writes are atomic, and every malformed file gives a one-line error, never a panic.

use crate::common::npy_bytes;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use sphereshape::io::{
    self, parse_obj, parse_off, parse_ply, parse_stl, read_mesh, read_npy_f64_matrix,
    read_npy_faces, read_npy_points, write_atomic, write_mesh, write_npy_f64_matrix,
    write_npy_faces, write_npy_positions, write_ply_with_properties, FaceDtype, IoError,
    LoadedMesh,
};
use sphereshape::mesh::Mesh;

// ---------------------------------------------------------------------------------------------
// helpers

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures/io")
        .join(name)
}

/// A fresh, empty directory under the system temp dir (no `tempfile` crate in this project).
struct TempDir(PathBuf);

impl TempDir {
    fn new() -> Self {
        static COUNTER: AtomicUsize = AtomicUsize::new(0);
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let dir =
            std::env::temp_dir().join(format!("sphereshape-io-test-{}-{n}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("create temp dir");
        TempDir(dir)
    }

    fn path(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }

    fn entries(&self) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(&self.0)
            .expect("read temp dir")
            .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Small deterministic generator (xorshift64*), so tests need no `rand`.
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }
    /// Finite f64 from random bits, with subnormals, zeros of both signs and huge values.
    fn finite_f64(&mut self) -> f64 {
        loop {
            let x = match self.below(8) {
                0 => f64::from_bits(self.next_u64() & 0x800f_ffff_ffff_ffff), // subnormal / ±0
                1 => [0.0, -0.0, f64::MIN_POSITIVE, f64::MAX, f64::MIN, 1.0 / 3.0][self.below(6)],
                _ => f64::from_bits(self.next_u64()),
            };
            if x.is_finite() {
                return x;
            }
        }
    }
}

fn read(name: &str) -> LoadedMesh {
    match read_mesh(&fixture(name)) {
        Ok(m) => m,
        Err(e) => panic!("{name}: {e}"),
    }
}

fn read_err(name: &str) -> String {
    match read_mesh(&fixture(name)) {
        Ok(m) => panic!("{name} should fail, read {} faces", m.mesh.num_faces()),
        Err(e) => e.to_string(),
    }
}

fn assert_contains(message: &str, fragments: &[&str]) {
    for f in fragments {
        assert!(message.contains(f), "message {message:?} lacks {f:?}");
    }
    assert!(
        !message.contains('\n'),
        "message is not one line: {message:?}"
    );
}

fn area(mesh: &Mesh) -> f64 {
    let p = mesh.positions();
    mesh.faces()
        .iter()
        .map(|f| {
            let [a, b, c] = f.map(|i| p[i as usize]);
            let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
            let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
            let n = [
                u[1] * v[2] - u[2] * v[1],
                u[2] * v[0] - u[0] * v[2],
                u[0] * v[1] - u[1] * v[0],
            ];
            0.5 * (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt()
        })
        .sum()
}

type Tri = [[u64; 3]; 3];

/// Triangles as coordinate triples, each rotated to start at its smallest corner (keeps the
/// orientation), sorted: equal for two meshes with the same oriented triangles, whatever the
/// vertex numbering.
fn oriented_triangles(mesh: &Mesh) -> Vec<Tri> {
    let p = mesh.positions();
    let mut tris: Vec<Tri> = mesh
        .faces()
        .iter()
        .map(|f| {
            let t: Tri = f.map(|i| p[i as usize].map(f64::to_bits));
            let k = (0..3).min_by_key(|&k| t[k]).unwrap_or(0);
            [t[k], t[(k + 1) % 3], t[(k + 2) % 3]]
        })
        .collect();
    tris.sort();
    tris
}

const CUBE_V: [[f64; 3]; 8] = [
    [0.0, 0.0, 0.0],
    [1.0, 0.0, 0.0],
    [1.0, 1.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 0.0, 1.0],
    [1.0, 0.0, 1.0],
    [1.0, 1.0, 1.0],
    [0.0, 1.0, 1.0],
];

fn reference_cube() -> Mesh {
    read("cube.obj").mesh
}

fn random_mesh(rng: &mut Rng, nv: usize, nf: usize) -> Mesh {
    let positions = (0..nv)
        .map(|_| [rng.finite_f64(), rng.finite_f64(), rng.finite_f64()])
        .collect();
    let faces = (0..nf)
        .map(|_| [0; 3].map(|_: u32| rng.below(nv) as u32))
        .collect();
    Mesh::new(positions, faces).expect("valid random mesh")
}

fn assert_bitwise_equal(a: &Mesh, b: &Mesh) {
    assert_eq!(a.num_vertices(), b.num_vertices());
    for (i, (p, q)) in a.positions().iter().zip(b.positions()).enumerate() {
        assert_eq!(
            p.map(f64::to_bits),
            q.map(f64::to_bits),
            "vertex {i}: {p:?} vs {q:?}"
        );
    }
    assert_eq!(a.faces(), b.faces());
}

// ---------------------------------------------------------------------------------------------
// good fixtures

#[test]
fn reference_cube_is_as_generated() {
    let cube = reference_cube();
    assert_eq!(cube.positions(), &CUBE_V);
    assert_eq!(cube.num_faces(), 12);
    assert_eq!(cube.faces()[0], [0, 3, 2]);
    assert!((area(&cube) - 6.0).abs() < 1e-12);
}

#[test]
fn every_good_fixture_reads_to_the_same_cube() {
    let reference = oriented_triangles(&reference_cube());
    let cases: &[(&str, usize, usize)] = &[
        // name, polygons triangulated, duplicates merged
        ("cube.obj", 0, 0),
        ("cube_quads.obj", 6, 0),
        ("cube_slashes.obj", 0, 0),
        ("cube_negative_indices.obj", 0, 0),
        ("cube_ascii.ply", 0, 0),
        ("cube_binary_le_float.ply", 0, 0),
        ("cube_binary_be_double.ply", 6, 0),
        ("cube.off", 6, 0),
        ("cube_ascii.stl", 0, 28),
        ("cube_binary.stl", 0, 28),
    ];
    for &(name, triangulated, merged) in cases {
        let loaded = read(name);
        let m = &loaded.mesh;
        assert_eq!(m.num_vertices(), 8, "{name}");
        assert_eq!(m.num_faces(), 12, "{name}");
        assert!((area(m) - 6.0).abs() < 1e-12, "{name}: area {}", area(m));
        assert_eq!(oriented_triangles(m), reference, "{name}: triangles differ");
        assert_eq!(loaded.polygons_triangulated, triangulated, "{name}");
        assert_eq!(loaded.duplicate_vertices_merged, merged, "{name}");
        if !name.ends_with(".stl") {
            // Indexed formats keep the file's vertex order.
            assert_eq!(m.positions(), &CUBE_V, "{name}: vertex order");
        }
        if name != "cube_binary_be_double.ply" {
            assert!(loaded.vertex_properties.is_empty(), "{name}");
        }
    }
}

#[test]
fn extension_is_case_insensitive() {
    let dir = TempDir::new();
    let p = dir.path("CUBE.OBJ");
    std::fs::copy(fixture("cube.obj"), &p).expect("copy");
    assert_eq!(read_mesh(&p).expect("read").mesh.num_faces(), 12);
}

#[test]
fn quads_are_fan_triangulated_in_place() {
    let m = read("cube_quads.obj").mesh;
    // First quad 1 4 3 2 (1-based) -> (0,3,2), (0,2,1), in the quad's position.
    assert_eq!(&m.faces()[..2], &[[0, 3, 2], [0, 2, 1]]);
    assert_eq!(m.faces(), reference_cube().faces());
}

#[test]
fn pentagon_fan_and_relative_indices() {
    let text = "v 0 0 0\nv 1 0 0\nv 2 1 0\nv 1 2 0\nv 0 1 0\nf 1 2 3 4 5\nf -1 -2 -3\n";
    let loaded = parse_obj(Path::new("penta.obj"), text.as_bytes()).expect("parse");
    assert_eq!(
        loaded.mesh.faces(),
        &[[0, 1, 2], [0, 2, 3], [0, 3, 4], [4, 3, 2]]
    );
    assert_eq!(loaded.polygons_triangulated, 1);
}

#[test]
fn obj_ignores_w_and_colours_and_allows_forward_references() {
    let text = "f 1 2 3\nv 0 0 0 1.0\nv 1 0 0 0.5 0.5 0.5\nv 0 1 0 2\n";
    let m = parse_obj(Path::new("fwd.obj"), text.as_bytes())
        .expect("parse")
        .mesh;
    assert_eq!(
        m.positions(),
        &[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]
    );
}

#[test]
fn ply_extra_vertex_properties() {
    let loaded = read("cube_binary_be_double.ply");
    let props = &loaded.vertex_properties;
    assert_eq!(
        props.keys().collect::<Vec<_>>(),
        vec!["quality", "red"],
        "only non-xyz scalars"
    );
    let quality: Vec<f64> = (0..8).map(|i| 0.5 * i as f64).collect();
    let red: Vec<f64> = (0..8).map(|i| 10.0 * i as f64).collect();
    assert_eq!(props["quality"], quality);
    assert_eq!(props["red"], red);
}

#[test]
fn ply_ascii_with_extra_properties_and_other_elements() {
    let text = "ply\nformat ascii 1.0\nelement vertex 3\nproperty uchar red\nproperty double x\n\
                property double y\nproperty double z\nproperty float nx\n\
                property list uchar int ignored_list\n\
                element material 1\nproperty float red\n\
                element face 1\nproperty list uchar uint vertex_index\nend_header\n\
                7 0 0 0 0.25 1 5\n8 1 0 0 0.5 0\n9 0 1 0 0.75 2 1 2\n0.5\n3 0 1 2\n";
    let loaded = parse_ply(Path::new("t.ply"), text.as_bytes()).expect("parse");
    assert_eq!(loaded.mesh.faces(), &[[0, 1, 2]]);
    assert_eq!(loaded.mesh.positions()[2], [0.0, 1.0, 0.0]);
    assert_eq!(loaded.vertex_properties["red"], vec![7.0, 8.0, 9.0]);
    assert_eq!(loaded.vertex_properties["nx"], vec![0.25, 0.5, 0.75]);
    assert_eq!(loaded.vertex_properties.len(), 2);
}

#[test]
fn off_variants_and_counts_on_header_line() {
    let coff = "COFF 3 1 0\n0 0 0 255 0 0 255\n1 0 0 0 255 0 255\n0 1 0 0 0 255 255\n3 0 1 2\n";
    let m = parse_off(Path::new("c.off"), coff.as_bytes()).expect("COFF");
    assert_eq!(m.mesh.faces(), &[[0, 1, 2]]);
    assert_eq!(m.mesh.positions()[1], [1.0, 0.0, 0.0]);
    let noff = "NOFF\n3 1\n0 0 0 0 0 1\n1 0 0 0 0 1\n0 1 0 0 0 1 # comment\n3 0 1 2\n";
    assert!(parse_off(Path::new("n.off"), noff.as_bytes()).is_ok());
    let four = "4OFF\n3 1 0\n";
    let e = parse_off(Path::new("4.off"), four.as_bytes()).expect_err("4OFF");
    assert_contains(&e.to_string(), &["4.off:1:", "not supported"]);
}

#[test]
fn stl_binary_with_solid_header_and_ascii_with_bare_solid() {
    let mut bytes = std::fs::read(fixture("cube_binary.stl")).expect("read");
    bytes[..12].copy_from_slice(b"solid binary");
    let m = parse_stl(Path::new("s.stl"), &bytes).expect("binary with solid header");
    assert_eq!(m.mesh.num_vertices(), 8);

    let text = std::fs::read_to_string(fixture("cube_ascii.stl")).expect("read");
    let bare = text.replacen("solid cube\n", "solid\n", 1);
    let m = parse_stl(Path::new("b.stl"), bare.as_bytes()).expect("bare solid");
    assert_eq!(m.mesh.num_faces(), 12);
}

#[test]
fn stl_merges_negative_zero_with_zero() {
    let text = std::fs::read_to_string(fixture("cube_ascii.stl")).expect("read");
    // One corner of the origin written as -0: still the same vertex.
    let changed = text.replacen("vertex 0 0 0", "vertex -0 0 -0", 1);
    let m = parse_stl(Path::new("z.stl"), changed.as_bytes()).expect("parse");
    assert_eq!(m.mesh.num_vertices(), 8);
}

// ---------------------------------------------------------------------------------------------
// round trips

#[test]
fn f64_debug_format_round_trips_bitwise() {
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    for _ in 0..200_000 {
        let x = rng.finite_f64();
        let s = format!("{x:?}");
        let y: f64 = s.parse().expect("parse back");
        assert_eq!(x.to_bits(), y.to_bits(), "{x:e} printed as {s}");
    }
    for x in [
        0.0,
        -0.0,
        f64::MIN_POSITIVE / 3.0,
        5e-324,
        -5e-324,
        f64::MAX,
        0.1,
        1e300,
    ] {
        let y: f64 = format!("{x:?}").parse().expect("parse back");
        assert_eq!(x.to_bits(), y.to_bits());
    }
}

#[test]
fn mesh_round_trips_are_bitwise_exact() {
    let dir = TempDir::new();
    let mut rng = Rng(42);
    let mesh = random_mesh(&mut rng, 500, 900);
    for ext in ["obj", "ply", "off", "OBJ"] {
        let p = dir.path(&format!("random.{ext}"));
        write_mesh(&p, &mesh).expect("write");
        let back = read_mesh(&p).unwrap_or_else(|e| panic!("{ext}: {e}"));
        assert_bitwise_equal(&mesh, &back.mesh);
        assert_eq!(back.polygons_triangulated, 0);
    }
    // Negative zero and subnormals explicitly.
    let special = Mesh::new(
        vec![
            [-0.0, 5e-324, -2.2250738585072014e-308],
            [1e-310, f64::MAX, -0.0],
            [0.1, 0.2, 0.3],
        ],
        vec![[0, 1, 2]],
    )
    .expect("mesh");
    for ext in ["obj", "ply", "off"] {
        let p = dir.path(&format!("special.{ext}"));
        write_mesh(&p, &special).expect("write");
        assert_bitwise_equal(&special, &read_mesh(&p).expect("read").mesh);
    }
    assert_eq!(dir.entries().len(), 7, "only the targets, no temp files");
}

#[test]
fn obj_output_is_one_based_with_header() {
    let dir = TempDir::new();
    let p = dir.path("cube.obj");
    write_mesh(&p, &reference_cube()).expect("write");
    let text = std::fs::read_to_string(&p).expect("read");
    assert!(
        text.starts_with("# sphereshape\n# 8 vertices, 12 faces\n"),
        "{text}"
    );
    assert!(text.contains("\nv 1.0 1.0 0.0\n"));
    assert!(text.contains("\nf 1 4 3\n"));
}

#[test]
fn ply_with_properties_round_trips() {
    let dir = TempDir::new();
    let p = dir.path("props.ply");
    let cube = reference_cube();
    let mut props = BTreeMap::new();
    props.insert(
        "curvature".to_string(),
        (0..8).map(|i| i as f64 / 7.0).collect(),
    );
    props.insert(
        "nan_marker".to_string(),
        vec![f64::NAN, 1.0, -0.0, 3.0, 4.0, 5.0, 6.0, 7.0],
    );
    write_ply_with_properties(&p, &cube, &props).expect("write");
    let back = read_mesh(&p).expect("read");
    assert_bitwise_equal(&cube, &back.mesh);
    assert_eq!(back.vertex_properties.len(), 2);
    for (k, v) in &props {
        let got = &back.vertex_properties[k];
        assert_eq!(
            got.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
            v.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
            "{k}"
        );
    }
    let header = std::fs::read(&p).expect("read");
    let header = String::from_utf8_lossy(&header[..300]);
    assert!(header.contains("format binary_little_endian 1.0\n"));
    assert!(header.contains("property double x\n"));
    assert!(header.contains("property list uchar int vertex_indices\n"));
}

#[test]
fn ply_property_validation() {
    let dir = TempDir::new();
    let p = dir.path("bad.ply");
    let cube = reference_cube();
    let cases: [(&str, usize, &str); 3] = [
        ("short", 7, "has 7 values, the mesh has 8 vertices"),
        ("x", 8, "clashes"),
        ("two words", 8, "printable ASCII"),
    ];
    for (name, len, fragment) in cases {
        let mut props = BTreeMap::new();
        props.insert(name.to_string(), vec![0.0; len]);
        let e = write_ply_with_properties(&p, &cube, &props).expect_err(name);
        assert!(matches!(e, IoError::InvalidInput { .. }));
        assert_contains(&e.to_string(), &["bad.ply", fragment]);
    }
    assert!(dir.entries().is_empty());
}

#[test]
fn npy_positions_and_faces_round_trip() {
    let dir = TempDir::new();
    let mut rng = Rng(7);
    let mesh = random_mesh(&mut rng, 300, 400);
    let vp = dir.path("V.npy");
    write_npy_positions(&vp, mesh.positions()).expect("write V");
    let back = read_npy_points(&vp).expect("read V");
    assert_eq!(
        back.iter().map(|p| p.map(f64::to_bits)).collect::<Vec<_>>(),
        mesh.positions()
            .iter()
            .map(|p| p.map(f64::to_bits))
            .collect::<Vec<_>>()
    );
    for (dtype, descr) in [(FaceDtype::I64, "'<i8'"), (FaceDtype::U32, "'<u4'")] {
        let fp = dir.path(&format!("F_{dtype:?}.npy"));
        write_npy_faces(&fp, mesh.faces(), dtype).expect("write F");
        assert_eq!(read_npy_faces(&fp).expect("read F"), mesh.faces());
        let raw = std::fs::read(&fp).expect("raw");
        let header = String::from_utf8_lossy(&raw[..128]);
        assert!(header.contains(descr), "{header}");
        assert!(header.contains("'fortran_order': False"), "{header}");
        assert!(header.contains("'shape': (400, 3"), "{header}");
    }
    assert_eq!(FaceDtype::default(), FaceDtype::I64);
}

#[test]
fn npy_matrix_round_trip_and_validation() {
    let dir = TempDir::new();
    let p = dir.path("M.npy");
    let data: Vec<f64> = (0..12).map(|i| i as f64 * 0.1 - 0.3).collect();
    write_npy_f64_matrix(&p, 4, 3, &data).expect("write");
    let (shape, back) = read_npy_f64_matrix(&p).expect("read");
    assert_eq!(shape, vec![4, 3]);
    assert_eq!(back, data);
    let e = write_npy_f64_matrix(&dir.path("bad.npy"), 5, 3, &data).expect_err("wrong size");
    assert_contains(&e.to_string(), &["needs 15 values, got 12"]);
    let e = read_npy_points(&p).map(|_| ()).and_then(|_| {
        write_npy_f64_matrix(&p, 3, 4, &data)?;
        read_npy_points(&p).map(|_| ())
    });
    assert_contains(
        &e.expect_err("3x4").to_string(),
        &["shape (n, 3)", "[3, 4]"],
    );
}

#[test]
fn npy_reads_f32_big_endian_fortran_and_int_types() {
    let dir = TempDir::new();
    // 2 points, Fortran order: all x, then all y, then all z.
    let xs = [1.0f32, 4.0, 2.0, 5.0, 3.0, 6.0];
    let data: Vec<u8> = xs.iter().flat_map(|x| x.to_le_bytes()).collect();
    let p = dir.path("f32F.npy");
    std::fs::write(&p, npy_bytes("<f4", true, "(2, 3)", &data)).expect("write");
    assert_eq!(
        read_npy_points(&p).expect("read"),
        vec![[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]
    );

    let data: Vec<u8> = [0.5f64, 1.5, 2.5]
        .iter()
        .flat_map(|x| x.to_be_bytes())
        .collect();
    std::fs::write(&p, npy_bytes(">f8", false, "(1, 3)", &data)).expect("write");
    assert_eq!(read_npy_points(&p).expect("read"), vec![[0.5, 1.5, 2.5]]);

    let ints = [0i64, 1, 2, 2, 1, 3];
    let cases: Vec<(&str, Vec<u8>)> = vec![
        ("<i8", ints.iter().flat_map(|&v| v.to_le_bytes()).collect()),
        (
            "<i4",
            ints.iter()
                .flat_map(|&v| (v as i32).to_le_bytes())
                .collect(),
        ),
        (
            "<u4",
            ints.iter()
                .flat_map(|&v| (v as u32).to_le_bytes())
                .collect(),
        ),
        (
            "<u8",
            ints.iter()
                .flat_map(|&v| (v as u64).to_le_bytes())
                .collect(),
        ),
        (
            ">i4",
            ints.iter()
                .flat_map(|&v| (v as i32).to_be_bytes())
                .collect(),
        ),
    ];
    for (descr, data) in cases {
        std::fs::write(&p, npy_bytes(descr, false, "(2, 3)", &data)).expect("write");
        assert_eq!(
            read_npy_faces(&p).expect(descr),
            vec![[0, 1, 2], [2, 1, 3]],
            "{descr}"
        );
    }
}

#[test]
fn npy_bad_inputs() {
    let dir = TempDir::new();
    let p = dir.path("bad.npy");
    let neg: Vec<u8> = [0i64, 1, 2, 3, -1, 4]
        .iter()
        .flat_map(|v| v.to_le_bytes())
        .collect();
    std::fs::write(&p, npy_bytes("<i8", false, "(2, 3)", &neg)).expect("write");
    assert_contains(
        &read_npy_faces(&p).expect_err("negative").to_string(),
        &["bad.npy: row 1: vertex index -1"],
    );
    let big: Vec<u8> = [0u64, 1, 1 << 40]
        .iter()
        .flat_map(|v| v.to_le_bytes())
        .collect();
    std::fs::write(&p, npy_bytes("<u8", false, "(1, 3)", &big)).expect("write");
    assert_contains(
        &read_npy_faces(&p).expect_err("big").to_string(),
        &["row 0:"],
    );

    let cases: Vec<(Vec<u8>, &str)> = vec![
        (Vec::new(), "file is empty"),
        (b"not numpy at all".to_vec(), "bad magic"),
        (
            npy_bytes("<f8", false, "(4, 3)", &[0u8; 40]),
            "truncated npy file",
        ),
        (
            npy_bytes("<f8", false, "(4294967296, 4294967296, 4294967296)", &[]),
            "impossibly large",
        ),
        (
            npy_bytes("<f8", false, "(0, 4294967296, 4294967296)", &[]),
            "impossibly large",
        ),
        (
            npy_bytes("<f8", false, "(2, 2)", &[0u8; 32]),
            "shape (n, 3)",
        ),
        (
            npy_bytes("<i8", false, "(1, 3)", &[0u8; 24]),
            "not a float type",
        ),
        (
            npy_bytes("|b1", false, "(1, 3)", &[0u8; 3]),
            "not a float type",
        ),
    ];
    for (bytes, fragment) in cases {
        std::fs::write(&p, &bytes).expect("write");
        assert_contains(
            &read_npy_points(&p).expect_err(fragment).to_string(),
            &[fragment],
        );
    }
    std::fs::write(&p, npy_bytes("<f8", false, "(1, 3)", &[0u8; 24])).expect("write");
    assert_contains(
        &read_npy_faces(&p).expect_err("float faces").to_string(),
        &["not a face index type"],
    );
}

// ---------------------------------------------------------------------------------------------
// atomic writes

#[test]
fn atomic_write_leaves_no_temp_and_keeps_target_on_failure() {
    let dir = TempDir::new();
    let target = dir.path("out.obj");
    std::fs::write(&target, "old content").expect("seed");

    let e = write_atomic(&target, |w| {
        use std::io::Write;
        w.write_all(b"half of the new cont")?;
        Err(std::io::Error::other("simulated failure"))
    })
    .expect_err("must fail");
    assert_contains(&e.to_string(), &["out.obj", "simulated failure"]);
    assert_eq!(
        std::fs::read_to_string(&target).expect("read"),
        "old content"
    );
    assert_eq!(dir.entries(), vec!["out.obj"], "temp file removed");

    // A writer that rejects its input never touches the target either.
    let props = BTreeMap::from([("q".to_string(), vec![1.0])]);
    assert!(write_ply_with_properties(&dir.path("out.ply"), &reference_cube(), &props).is_err());
    assert_eq!(dir.entries(), vec!["out.obj"]);

    write_mesh(&target, &reference_cube()).expect("replace");
    assert_eq!(read_mesh(&target).expect("read").mesh, reference_cube());
    assert_eq!(dir.entries(), vec!["out.obj"]);
}

#[test]
fn write_errors_name_the_path() {
    let dir = TempDir::new();
    let missing = dir.path("no/such/dir/cube.ply");
    let e = write_mesh(&missing, &reference_cube()).expect_err("no dir");
    assert!(matches!(e, IoError::Io { .. }));
    assert!(e.to_string().contains("no/such/dir/cube.ply"), "{e}");
    let e = write_mesh(&dir.path("cube.stl"), &reference_cube()).expect_err("stl write");
    assert_contains(
        &e.to_string(),
        &["unsupported extension 'stl'", "obj, ply, off"],
    );
    assert!(dir.entries().is_empty());
}

// ---------------------------------------------------------------------------------------------
// bad files

#[test]
fn bad_fixtures_give_clear_errors() {
    let cases: &[(&str, &[&str])] = &[
        ("empty.obj", &["empty.obj: file is empty"]),
        ("garbage.obj", &["garbage.obj:1: unknown OBJ statement"]),
        (
            "nan.obj",
            &["nan.obj:4: vertex 2 has a non-finite coordinate NaN"],
        ),
        (
            "out_of_range.obj",
            &["out_of_range.obj:12: face refers to vertex 9, but the file has 8 vertices"],
        ),
        (
            "zero_index.obj",
            &["zero_index.obj:12: vertex index 0 is invalid"],
        ),
        (
            "truncated_binary.ply",
            &["truncated_binary.ply:", "truncated"],
        ),
        (
            "truncated.stl",
            &["truncated.stl: truncated binary STL", "12 triangles"],
        ),
        (
            "no_faces.off",
            &["no_faces.off: file has 8 vertices but no faces"],
        ),
        (
            "bad_header.off",
            &["bad_header.off:1: expected an OFF header", "OFX"],
        ),
    ];
    for (name, fragments) in cases {
        assert_contains(&read_err(name), fragments);
    }
}

#[test]
fn missing_file_and_unknown_extension() {
    let e = read_mesh(&fixture("does_not_exist.obj")).expect_err("missing");
    assert!(
        matches!(&e, IoError::Io { error, .. } if error.kind() == std::io::ErrorKind::NotFound)
    );
    // The cause is in the message only, so error chains (anyhow `{:#}`) do not repeat it.
    assert!(std::error::Error::source(&e).is_none());
    assert!(e.to_string().contains("does_not_exist.obj"));
    let e = read_mesh(&fixture("make_fixtures.py")).expect_err("py");
    assert_contains(
        &e.to_string(),
        &["unsupported extension 'py'", "obj, ply, off, stl"],
    );
    let e = read_mesh(Path::new("noext")).expect_err("no extension");
    assert_contains(&e.to_string(), &["no file extension", "obj, ply, off, stl"]);
    // A directory is reported as such, not as a missing extension.
    let e = read_mesh(&fixture("")).expect_err("directory");
    assert_contains(&e.to_string(), &["is a directory"]);
}

#[test]
fn obj_error_messages() {
    let cases: &[(&str, &str)] = &[
        ("v 0 0\n", "t.obj:1: vertex has 2 coordinates, expected 3"),
        ("v 0 0 x\n", "t.obj:1: cannot parse coordinate \"x\""),
        ("v 0 0 0\nv 1 0 0\nf 1 2\n", "t.obj:3: face has 2 vertices"),
        ("v 0 0 0\n\nf 1 -2 1\n", "t.obj:3: relative vertex index -2"),
        (
            "v 0 0 0\nf 1 1/x 1\n",
            "t.obj:2: cannot parse face corner \"1/x\"",
        ),
        ("v 0 0 0\nf 1 1/2/3/4 1\n", "cannot parse face corner"),
        (
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 99999999999\n",
            "exceeds the u32 range",
        ),
        (
            "v 0 0 0\nv 1 0 0\nv 0 1 0\n",
            "t.obj: file has 3 vertices but no faces",
        ),
        ("# only a comment\n", "t.obj: file has no vertices"),
        (
            "v 0 0 1e999\n",
            "t.obj:1: vertex 0 has a non-finite coordinate inf",
        ),
        ("v 0 0 0\n\u{0}\u{ff}", "t.obj:2: unknown OBJ statement"),
    ];
    for (text, fragment) in cases {
        let e = parse_obj(Path::new("t.obj"), text.as_bytes()).expect_err(text);
        assert_contains(&e.to_string(), &[fragment]);
    }
    let e = parse_obj(Path::new("t.obj"), b"v 0 0 0\n\xff\xfe\n").expect_err("utf8");
    assert_contains(&e.to_string(), &["t.obj:2: invalid UTF-8"]);
}

#[test]
fn ply_error_messages() {
    let head = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
                property float z\nelement face 1\nproperty list uchar int vertex_indices\n\
                end_header\n0 0 0\n1 0 0\n0 1 0\n";
    let cases: Vec<(String, &str)> = vec![
        (
            format!("{head}3 0 1 3\n"),
            "t.ply: face 0: refers to vertex 3, but the file has 3",
        ),
        (format!("{head}3 0 1 -1\n"), "refers to vertex -1"),
        (format!("{head}2 0 1\n"), "t.ply: face 0: has 2 vertices"),
        (
            format!("{head}3 0 x 2\n"),
            "t.ply:13: cannot parse element 'face' from \"3 0 x 2\"",
        ),
        (
            head.replace("property float z\n", ""),
            "no scalar property 'z'",
        ),
        (
            head.replace("vertex_indices", "corners"),
            "no 'vertex_indices' list",
        ),
        (
            head.replace("list uchar int", "list uchar float"),
            "must be a list of integers",
        ),
        (
            head.replace("element vertex", "element point"),
            "no 'vertex' element",
        ),
        (
            head.replace("ascii", "binary_little_endian")
                .replace("face 1", "face 100"),
            "truncated",
        ),
        (
            head.replace("element face 1", "element face 1000000000000"),
            "truncated",
        ),
        (
            head.replace("element face 1", "element face 18446744073709551615")
                .replace("element vertex 3", "element vertex 18446744073709551615"),
            "truncated",
        ),
        (
            "ply\nformat ascii 1.0\nelement vertex 1\n".to_string(),
            "bad PLY header",
        ),
        ("solid cube\n".to_string(), "must start with 'ply'"),
        (head.replace("1.0", "9.x"), "bad PLY header"),
        (
            head.replace("property float y", "property floot y"),
            "t.ply:5: bad PLY header line \"property floot y\"",
        ),
        (
            head.replace("0 1 0\n", "0 nan 0\n"),
            "t.ply:12: cannot parse element 'vertex'",
        ),
    ];
    for (text, fragment) in cases {
        let e = parse_ply(Path::new("t.ply"), text.as_bytes()).expect_err(&text);
        assert_contains(&e.to_string(), &[fragment]);
    }
    // Binary NaN coordinates reach Mesh::new, whose error names the vertex.
    let mut bin = std::fs::read(fixture("cube_binary_be_double.ply")).expect("read");
    let data = bin
        .windows(11)
        .position(|w| w == b"end_header\n")
        .expect("header")
        + 11;
    bin[data + 8..data + 16].copy_from_slice(&f64::NAN.to_be_bytes());
    let e = parse_ply(Path::new("t.ply"), &bin).expect_err("nan");
    assert_contains(
        &e.to_string(),
        &["t.ply: vertex 0 has a non-finite coordinate NaN"],
    );
}

#[test]
fn off_and_stl_error_messages() {
    let off_cases: &[(&str, &str)] = &[
        (
            "OFF\n3 1 0\n0 0 0\n1 0 0\n",
            "t.off:4: file ends after 2 of 3 vertices",
        ),
        (
            "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1\n3 0 1 2\n",
            "t.off:5: vertex 2 has 2 coordinates",
        ),
        (
            "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n",
            "t.off:6: face refers to vertex 3",
        ),
        (
            "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n4 0 1 2\n",
            "announces 4 vertices but lists 3",
        ),
        (
            "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n2 0 1\n",
            "face has 2 vertices",
        ),
        ("OFF\n3 x 0\n", "t.off:2: cannot parse count \"x\""),
        ("OFF\n3\n", "t.off:2: expected counts"),
        ("OFF\n# nothing else\n", "file ends before the counts line"),
        ("OFF BINARY\n", "binary OFF is not supported"),
        (
            "OFF\n1 1 0\ninf 0 0\n",
            "t.off:3: vertex 0 has a non-finite coordinate inf",
        ),
        (
            "OFF\n99999999999 1 0\n0 0 0\n",
            "file ends after 1 of 99999999999 vertices",
        ),
        (
            "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n18446744073709551615 0 1 2\n",
            "announces 18446744073709551615 vertices but lists 3",
        ),
        (
            "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 4294967296\n",
            "refers to vertex",
        ),
    ];
    for (text, fragment) in off_cases {
        let e = parse_off(Path::new("t.off"), text.as_bytes()).expect_err(text);
        assert_contains(&e.to_string(), &[fragment]);
    }

    let ascii = std::fs::read_to_string(fixture("cube_ascii.stl")).expect("read");
    let stl_cases: Vec<(Vec<u8>, &str)> = vec![
        (b"tiny".to_vec(), "not an STL file"),
        (
            ascii.replacen("endloop", "endlop", 3).into_bytes(),
            "t.stl: triangle 0:",
        ),
        (
            ascii.replace("endsolid cube\n", "").into_bytes(),
            "t.stl: triangle 12: malformed STL: EOF",
        ),
        (
            ascii
                .replacen("vertex 1 1 0", "vertex 1 nan 0", 1)
                .into_bytes(),
            "t.stl: triangle 0",
        ),
    ];
    for (bytes, fragment) in stl_cases {
        let e = parse_stl(Path::new("t.stl"), &bytes).expect_err(fragment);
        assert_contains(&e.to_string(), &[fragment]);
    }
    // NaN in a binary STL reaches Mesh::new, whose error names the vertex.
    let mut bin = std::fs::read(fixture("cube_binary.stl")).expect("read");
    bin[84 + 12..84 + 16].copy_from_slice(&f32::NAN.to_le_bytes());
    let e = parse_stl(Path::new("t.stl"), &bin).expect_err("nan");
    assert_contains(
        &e.to_string(),
        &["t.stl: vertex 0 has a non-finite coordinate NaN"],
    );
}

/// Truncations and random byte flips of every fixture, and random bytes, must give Ok or Err,
/// never a panic (a panic fails this test).
#[test]
fn malformed_inputs_never_panic() {
    type Parser = fn(&Path, &[u8]) -> Result<LoadedMesh, IoError>;
    let parsers: [(&str, Parser); 4] = [
        ("obj", parse_obj),
        ("ply", parse_ply),
        ("off", parse_off),
        ("stl", parse_stl),
    ];
    let mut rng = Rng(2024);
    let mut runs = 0usize;
    let dir = std::fs::read_dir(fixture("")).expect("fixtures dir");
    for entry in dir {
        let path = entry.expect("entry").path();
        let Some(ext) = path.extension().and_then(|e| e.to_str()) else {
            continue;
        };
        let Some(&(_, parse)) = parsers.iter().find(|(e, _)| *e == ext) else {
            continue;
        };
        let bytes = std::fs::read(&path).expect("read fixture");
        for cut in 0..bytes.len() {
            let _ = parse(&path, &bytes[..cut]);
            runs += 1;
        }
        for _ in 0..300 {
            let mut b = bytes.clone();
            for _ in 0..1 + rng.below(4) {
                if !b.is_empty() {
                    let i = rng.below(b.len());
                    b[i] = rng.next_u64() as u8;
                }
            }
            for (_, any) in &parsers {
                let _ = any(&path, &b);
            }
            runs += 1;
        }
    }
    for _ in 0..500 {
        let len = rng.below(400);
        let b: Vec<u8> = (0..len).map(|_| rng.next_u64() as u8).collect();
        for (_, any) in &parsers {
            let _ = any(Path::new("random"), &b);
        }
    }
    assert!(runs > 1000, "fuzzed {runs} inputs");
}

#[test]
fn npy_malformed_inputs_never_panic() {
    let dir = TempDir::new();
    let p = dir.path("fuzz.npy");
    let mut rng = Rng(99);
    let good = npy_bytes("<f8", false, "(2, 3)", &[0u8; 48]);
    for cut in 0..good.len() {
        std::fs::write(&p, &good[..cut]).expect("write");
        let _ = read_npy_points(&p);
    }
    for _ in 0..400 {
        let mut b = good.clone();
        let i = rng.below(b.len());
        b[i] = rng.next_u64() as u8;
        std::fs::write(&p, &b).expect("write");
        let _ = read_npy_points(&p);
        let _ = read_npy_faces(&p);
        let _ = read_npy_f64_matrix(&p);
    }
}

// ---------------------------------------------------------------------------------------------
// size and speed

#[test]
fn large_meshes_read_quickly() {
    let dir = TempDir::new();
    let mut rng = Rng(5);
    let mesh = random_mesh(&mut rng, 30_000, 60_000);
    for ext in ["obj", "ply", "off"] {
        let p = dir.path(&format!("large.{ext}"));
        write_mesh(&p, &mesh).expect("write");
        let size = std::fs::metadata(&p).expect("meta").len();
        let start = std::time::Instant::now();
        let back = read_mesh(&p).expect("read");
        let elapsed = start.elapsed();
        assert_bitwise_equal(&mesh, &back.mesh);
        eprintln!("{ext}: read {size} bytes, 60k faces in {elapsed:?}");
        // Generous bound for test builds on a busy machine; release builds take milliseconds.
        assert!(elapsed.as_secs_f64() < 2.0, "{ext}: {elapsed:?}");
    }
}

#[test]
fn shared_bunny_if_present() {
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data");
    if !data.is_dir() {
        if std::env::var("SPHERESHAPE_REQUIRE_DATA").as_deref() == Ok("1") {
            panic!(
                "SPHERESHAPE_REQUIRE_DATA=1 but {} is missing",
                data.display()
            );
        }
        eprintln!("SKIPPED: ../shared/data not found");
        return;
    }
    let start = std::time::Instant::now();
    let loaded = read_mesh(&data.join("paper/bunny_hr.obj")).expect("bunny");
    eprintln!("bunny_hr.obj read in {:?}", start.elapsed());
    assert_eq!(loaded.mesh.num_vertices(), 29834);
    assert_eq!(loaded.polygons_triangulated, 0);
    assert!(loaded.mesh.num_faces() > 50_000);
}

#[test]
fn public_api_is_reachable_through_io() {
    // The re-exports at the module root are the format modules' functions.
    let dir = TempDir::new();
    let p = dir.path("F.npy");
    write_npy_faces(&p, &[[0, 1, 2]], FaceDtype::U32).expect("write");
    assert_eq!(io::read_npy_faces(&p).expect("read"), vec![[0, 1, 2]]);
    assert_eq!(io::READ_EXTENSIONS, "obj, ply, off, stl, gii, vtk, vtp");
    assert_eq!(io::WRITE_EXTENSIONS, "obj, ply, off, gii, vtk, vtp");
}
