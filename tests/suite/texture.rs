//! Texture transfer: the UV convention, seam and pole splitting on the icosphere, textured
//! OBJ + MTL + PNG round trip, procedural sampling, errors, and the `texture` subcommand.

use sphereshape::io::write_mesh;
use sphereshape::mesh::geometry::{dot, norm, normalize, sub};
use sphereshape::mesh::Mesh;
use sphereshape::shapes::bumpy_blob;
use sphereshape::sphere::icosphere;
use sphereshape::sphere::tangent_frame;
use sphereshape::texture::OCTANT_COLORS;
use sphereshape::texture::{check_parametrization, face_uvs};
use sphereshape::texture::{
    read_textured_obj, sphere_to_uv, textured_mesh, uv_to_sphere, write_textured, Procedural,
    TextureError,
};

/// Deterministic points on the sphere (xorshift, seeded).
fn points(n: usize, mut seed: u64) -> Vec<[f64; 3]> {
    let mut next = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    (0..n)
        .filter_map(|_| normalize([next(), next(), next()]))
        .collect()
}

#[test]
fn uv_sphere_round_trip_including_poles_and_antimeridian() {
    let mut pts = points(2000, 0x9e3779b97f4a7c15);
    for e in [1e-14, 1e-12, 1e-9, 1e-6, 1e-3] {
        for lon in [0.0f64, 1.0, -2.5, 3.1] {
            for z in [1.0, -1.0] {
                pts.push([e * lon.cos(), e * lon.sin(), z * (1.0 - e * e).sqrt()]);
            }
        }
    }
    pts.extend([
        [0.0, 0.0, 1.0],
        [0.0, 0.0, -1.0],
        [-1.0, 0.0, 0.0],
        [-1.0, -0.0, 0.0],
    ]);
    for t in [-0.3f64, 0.7] {
        let c = (1.0 - t * t).sqrt();
        pts.extend([[-c, 0.0, t], [-c, -0.0, t], [-c, 1e-17, t], [-c, -1e-17, t]]);
    }
    for p in &pts {
        let uv = sphere_to_uv(*p);
        assert!(
            (0.0..=1.0).contains(&uv[0]) && (0.0..=1.0).contains(&uv[1]),
            "{p:?} {uv:?}"
        );
        let q = uv_to_sphere(uv);
        assert!(norm(sub(*p, q)) < 1e-12, "{p:?} -> {uv:?} -> {q:?}");
    }
    // uv -> sphere -> uv away from the poles (where u is undefined) and the seam.
    for i in 1..50 {
        for j in 1..50 {
            let uv = [i as f64 / 50.0, j as f64 / 50.0];
            let back = sphere_to_uv(uv_to_sphere(uv));
            assert!((back[0] - uv[0]).abs() < 1e-12 && (back[1] - uv[1]).abs() < 1e-12);
        }
    }
}

/// Every corner's UV maps back to its sphere point, every face has u-extent < 1/2.
fn assert_consistent(mesh: &Mesh, sphere: &[[f64; 3]]) -> sphereshape::texture::SeamStats {
    let (tm, st) = textured_mesh(mesh, sphere).unwrap();
    assert!(st.max_u_extent < 0.5, "{st:?}");
    assert_eq!(tm.max_u_extent(), st.max_u_extent);
    assert_eq!(st.uv_vertices, tm.uvs().len());
    let mut seen = vec![false; mesh.num_vertices()];
    for (f, face) in mesh.faces().iter().enumerate() {
        let uv = tm.corner_uvs(f);
        let collapsed = face_uvs(face.map(|k| sphere[k as usize])).collapsed;
        for k in 0..3 {
            let v = face[k] as usize;
            seen[v] = true;
            let q = uv_to_sphere(uv[k]);
            if !collapsed {
                assert!(norm(sub(q, sphere[v])) < 1e-12, "face {f} corner {k}");
            } else {
                // A collapsed corner keeps its latitude.
                assert!((q[2] - sphere[v][2]).abs() < 1e-12);
            }
        }
    }
    assert!(seen.iter().all(|&s| s));
    st
}

#[test]
fn icosphere_seams_are_split_and_no_triangle_spans_half_the_image() {
    let k = icosphere(3).unwrap();
    let st = assert_consistent(&k, k.positions());
    assert_eq!((st.vertices, st.faces), (642, 1280));
    // Level 3 has a vertex at each pole (midpoints of the icosahedron's polar edges), valence
    // 6: 12 pole-vertex triangles; faces along the antimeridian are shifted.
    assert_eq!(st.pole_vertex_triangles, 12);
    assert_eq!(st.pole_interior_triangles, 0);
    assert!(st.seam_split_triangles >= 8, "{st:?}");
    assert!(
        st.uv_vertices > st.vertices && st.uv_vertices < st.vertices + 100,
        "{st:?}"
    );
    // Without seam handling, the naive per-vertex UVs would span nearly the whole image.
    let naive = k
        .faces()
        .iter()
        .map(|f| {
            let u = f.map(|i| sphere_to_uv(k.positions()[i as usize])[0]);
            u.iter().cloned().fold(f64::MIN, f64::max) - u.iter().cloned().fold(f64::MAX, f64::min)
        })
        .fold(0.0, f64::max);
    assert!(naive > 0.9);
}

#[test]
fn pole_inside_a_triangle_is_collapsed_and_counted() {
    // Rotate the icosphere so that the centroid of face 0 goes to the north pole (and, by
    // central symmetry, the opposite face's centroid to the south pole).
    let k = icosphere(2).unwrap();
    let f = k.faces()[0];
    let p = k.positions();
    let c = normalize((0..3).fold([0.0; 3], |a, i| {
        let q = p[f[i] as usize];
        [a[0] + q[0], a[1] + q[1], a[2] + q[2]]
    }))
    .unwrap();
    let (t1, t2) = tangent_frame(c);
    let rotated: Vec<[f64; 3]> = p
        .iter()
        .map(|&q| [dot(t1, q), dot(t2, q), dot(c, q)])
        .collect();
    let mesh = k.with_positions(rotated.clone()).unwrap();
    let st = assert_consistent(&mesh, &rotated);
    assert_eq!(st.pole_interior_triangles, 2, "{st:?}");
    assert_eq!(st.pole_vertex_triangles, 0);
    assert_eq!(st.collapsed_triangles, 2);
}

#[test]
fn textured_obj_round_trip() {
    let d = crate::common::tmpdir("texture", "roundtrip");
    let k = icosphere(3).unwrap();
    let blob = bumpy_blob(3);
    let (tm, _) = textured_mesh(&blob, k.positions()).unwrap();
    let img = Procedural::Octants.image(64, 32).unwrap();
    for normals in [false, true] {
        let out = d.join(format!("blob_{normals}.obj"));
        let paths = write_textured(&out, &tm, &img, normals).unwrap();
        assert!(paths.mtl.is_file() && paths.png.is_file());
        let back = read_textured_obj(&out).unwrap();
        assert_eq!(back.mesh, blob, "positions bit-exact, same faces");
        let t = back.textured.unwrap();
        assert_eq!(t.uvs(), tm.uvs());
        assert_eq!(t.uv_faces(), tm.uv_faces());
        assert_eq!(back.texture.as_deref(), Some(paths.png.as_path()));
        let png = sphereshape::texture::Image::read_png(&paths.png).unwrap();
        assert_eq!(png, img);
    }
    // A plain OBJ reads as an untextured mesh; a mix of corners with and without vt fails
    // with the line number.
    let plain = d.join("plain.obj");
    write_mesh(&plain, &k).unwrap();
    let r = read_textured_obj(&plain).unwrap();
    assert!(r.textured.is_none() && r.texture.is_none() && r.mesh == k);
    let error_of = |name: &str, text: &str| {
        let p = d.join(name);
        std::fs::write(&p, text).unwrap();
        read_textured_obj(&p).unwrap_err().to_string()
    };
    let e = error_of(
        "mixed.obj",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/1\nf 1 2 3\n",
    );
    assert!(e.contains("mixed.obj:6:"), "{e}");
    let e = error_of(
        "missing.obj",
        "mtllib nope.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/2\n",
    );
    crate::common::assert_mentions(&e, &["index 2", "texture vertices"]);
}

#[test]
fn octant_texture_image_matches_the_analytic_colours() {
    let img = Procedural::Octants.image(256, 128).unwrap();
    for (i, expected) in OCTANT_COLORS.iter().enumerate() {
        let s = |b: usize| if i & b != 0 { 1.0 } else { -1.0 };
        let p = normalize([s(1), s(2), s(4)]).unwrap();
        let [u, v] = sphere_to_uv(p);
        let c = img.sample_bilinear(u, v);
        assert_eq!(c, expected.map(f64::from), "octant {i}");
        assert_eq!(Procedural::Octants.color(p), *expected);
    }
}

#[test]
fn errors_name_counts_and_indices() {
    let k2 = icosphere(2).unwrap();
    let k3 = icosphere(3).unwrap();
    let e = textured_mesh(&k3, k2.positions()).unwrap_err();
    assert!(
        matches!(
            e,
            TextureError::VertexCountMismatch {
                mesh: 642,
                sphere: 162
            }
        ),
        "{e}"
    );
    let mut pts = k2.positions().to_vec();
    pts[17] = [1.0, 1e-4, 0.0]; // norm 1 + 5e-9
    pts[40] = [2.0, 0.0, 0.0];
    let e = textured_mesh(&k2, &pts).unwrap_err();
    assert!(
        matches!(e, TextureError::NotOnSphere { vertex: 17, .. }),
        "{e}"
    );
    assert!(e.to_string().contains("sphere point 17"));
    let mut faces = k2.faces().to_vec();
    faces[5] = [faces[5][1], faces[5][2], faces[5][0]];
    let other = Mesh::new(k2.positions().to_vec(), faces).unwrap();
    let e = check_parametrization(&k2, &other).unwrap_err();
    assert!(
        matches!(e, TextureError::FaceMismatch { face: 5, .. }),
        "{e}"
    );
}

#[test]
fn cli_textures_a_parametrized_blob() {
    let d = crate::common::tmpdir("texture", "cli");
    let blob = d.join("blob.obj");
    write_mesh(&blob, &bumpy_blob(2)).unwrap();
    let sphere = d.join("blob_sphere.obj");
    crate::common::run_ok(args!["param", &blob, "-o", &sphere]);
    let out = d.join("blob_tex.obj");
    crate::common::run_ok(args![
        "texture",
        &blob,
        &sphere,
        "-o",
        &out,
        "--texture",
        "latlong",
        "--resolution",
        "128x64"
    ]);
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(d.join("blob_tex.json")).unwrap()).unwrap();
    assert_eq!(json["vertices"], 162);
    assert_eq!(json["faces"], 320);
    assert!(json["uv_vertices"].as_u64().unwrap() > 162);
    assert!(json["max_u_extent"].as_f64().unwrap() < 0.5);
    for key in [
        "seam_split_triangles",
        "pole_vertex_triangles",
        "pole_interior_triangles",
        "time_s",
    ] {
        assert!(json[key].is_number(), "{key}");
    }
    assert_eq!(
        (
            json["texture_width"].as_u64(),
            json["texture_height"].as_u64()
        ),
        (Some(128), Some(64))
    );
    let back = read_textured_obj(&out).unwrap();
    assert_eq!(back.mesh, sphereshape::io::read_mesh(&blob).unwrap().mesh);
    let sph = sphereshape::io::read_mesh(&sphere).unwrap().mesh;
    let tm = back.textured.unwrap();
    // UVs agree with the sphere points (up to the ±1 shifts and pole/collapse handling).
    let mut agree = 0;
    for (f, face) in tm.mesh().faces().iter().enumerate() {
        for (k, uv) in tm.corner_uvs(f).iter().enumerate() {
            agree += usize::from(
                norm(sub(uv_to_sphere(*uv), sph.positions()[face[k] as usize])) < 1e-12,
            );
        }
    }
    assert!(agree >= 3 * 320 - 6, "{agree}");
    let png = sphereshape::texture::Image::read_png(&d.join("blob_tex_texture.png")).unwrap();
    assert_eq!((png.width, png.height), (128, 64));

    // A mesh that is not a parametrization of the other: one-line errors, exit 2.
    let k3 = d.join("k3.obj");
    write_mesh(&k3, &icosphere(3).unwrap()).unwrap();
    let run = |args: &[&std::path::Path], extra: &[&str]| {
        let mut c = crate::common::bin();
        c.arg("texture")
            .args(args)
            .arg("-o")
            .arg(d.join("bad.obj"))
            .args(extra);
        c.output().unwrap()
    };
    let r = run(&[&blob, &k3], &[]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{err}");
    assert!(
        err.contains("642") && err.contains("162") && err.lines().count() == 1,
        "{err}"
    );
    let r = run(&[&blob, &blob], &[]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        r.status.code() == Some(2) && err.contains("sphere point 0"),
        "{err}"
    );
    let r = run(&[&blob, &sphere], &["--texture", "plaid"]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        r.status.code() == Some(2) && err.contains("unknown texture"),
        "{err}"
    );
    assert!(!d.join("bad.obj").exists() && !d.join("bad_texture.png").exists());
}
