//! Pictures of the shape-space subcommands (`geodesic` strip and textured frames, `pca`
//! modes.png and variance.png, `mean --png`), checked by image sizes, per-panel coverage and
//! the UVs of the textured frames against K's sphere points; errors of `--texture` on shapes
//! that are not remeshed over K.

use std::ffi::OsString;
use std::path::{Path, PathBuf};

use crate::common::{path_args, run};

use sphereshape::io::{read_npy_points, write_mesh, write_npy_positions};
use sphereshape::mesh::Mesh;
use sphereshape::sphere::icosphere;
use sphereshape::texture::POLE_EPS;
use sphereshape::texture::{read_textured_obj, uv_to_sphere, Image};

const BG: [u8; 3] = [255, 255, 255];

/// K of `level` deformed into a bumpy ellipsoid with axes `ax` and bump amplitude `bump`: a
/// shape over K (K's vertex order and faces).
fn k_shape(level: u32, ax: [f64; 3], bump: f64) -> Mesh {
    let k = icosphere(level).unwrap();
    let pos = k
        .positions()
        .iter()
        .map(|p| {
            let r = 1.0 + bump * (3.0 * p[0]).sin() * (2.0 * p[1]).cos();
            [ax[0] * r * p[0], ax[1] * r * p[1], ax[2] * r * p[2]]
        })
        .collect();
    k.with_positions(pos).unwrap()
}

fn save(dir: &Path, name: &str, m: &Mesh) -> PathBuf {
    let p = dir.join(name);
    write_mesh(&p, m).unwrap();
    p
}

fn run_ok(args: Vec<OsString>) -> String {
    let o = run(&args);
    assert!(
        o.status.success(),
        "{:?} failed: {}",
        args,
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Exit code 2 with exactly one line on stderr containing `needle`, and no panic (progress
/// lines off: `--quiet`).
fn assert_one_line_error(mut args: Vec<OsString>, needle: &str) {
    args.push("--quiet".into());
    let o = run(&args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "stderr: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "not one line: {err}");
    assert!(err.contains(needle), "`{needle}` not in: {err}");
    assert!(!err.contains("panicked"), "{err}");
}

/// Non-background pixels of the rectangle (x, y, w, h).
fn covered(img: &Image, r: [u32; 4]) -> usize {
    let mut n = 0;
    for y in r[1]..r[1] + r[3] {
        for x in r[0]..r[0] + r[2] {
            if img.get(x, y).unwrap() != BG {
                n += 1;
            }
        }
    }
    n
}

/// Mean colour of the non-background pixels of a rectangle.
fn mean_color(img: &Image, r: [u32; 4]) -> [f64; 3] {
    let (mut acc, mut n) = ([0.0; 3], 0.0);
    for y in r[1]..r[1] + r[3] {
        for x in r[0]..r[0] + r[2] {
            let c = img.get(x, y).unwrap();
            if c != BG {
                acc = [0, 1, 2].map(|i| acc[i] + f64::from(c[i]));
                n += 1.0;
            }
        }
    }
    acc.map(|a| a / n)
}

fn json(p: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(p).unwrap()).unwrap()
}

/// Every panel of a `cols × rows` grid of a `w × h` picture covers more than 1 % of its pixels.
fn assert_every_panel_covered(img: &Image, cols: u32, rows: u32) {
    let rects =
        sphereshape::render::grid_layout((cols * rows) as usize, Some(cols), img.width, img.height);
    for (i, r) in rects.iter().enumerate() {
        let c = covered(img, *r);
        assert!(
            c as f64 > 0.01 * f64::from(r[2] * r[3]),
            "panel {i} covers only {c} pixels"
        );
    }
}

#[test]
fn geodesic_strip_has_one_covered_panel_per_frame_at_one_scale() {
    let d = crate::common::tmpdir("pictures", "strip");
    let a = save(&d, "a.obj", &k_shape(3, [1.0, 0.6, 0.4], 0.1));
    let b = save(&d, "b.obj", &k_shape(3, [0.5, 1.0, 0.7], -0.15));
    let out = d.join("geo");
    run_ok(args![
        "geodesic", &a, &b, "--frames", "4", "--view", "-20,35", "-o", &out
    ]);
    let img = Image::read_png(&out.join("strip.png")).unwrap();
    // Default: 320 × 320 per panel, one row.
    assert_eq!((img.width, img.height), (4 * 320, 320));
    assert_every_panel_covered(&img, 4, 1);
    let g = json(&out.join("stats.json"));
    let panels = g["strip"]["panels"].as_array().unwrap();
    assert_eq!(panels.len(), 4);
    let radius: Vec<f64> = panels
        .iter()
        .map(|p| p["radius"].as_f64().unwrap())
        .collect();
    assert!(radius.iter().all(|r| *r == radius[0]), "{radius:?}");
    assert_eq!(g["strip"]["textured"], false);
    // The frames differ, so do their panels.
    let rects = sphereshape::render::grid_layout(4, Some(4), img.width, img.height);
    assert_ne!(covered(&img, rects[0]), covered(&img, rects[3]));

    // --size is the whole picture, as in `render`.
    let out2 = d.join("geo2");
    run_ok(args![
        "geodesic", &a, &b, "--frames", "5", "--size", "500x120", "-o", &out2
    ]);
    let img = Image::read_png(&out2.join("strip.png")).unwrap();
    assert_eq!((img.width, img.height), (500, 120));
    assert_every_panel_covered(&img, 5, 1);
}

#[test]
fn geodesic_texture_writes_obj_mtl_png_per_frame_with_uvs_of_k() {
    let d = crate::common::tmpdir("pictures", "texture");
    let level = 3;
    let a = save(&d, "a.obj", &k_shape(level, [1.0, 0.6, 0.4], 0.1));
    let b = save(&d, "b.obj", &k_shape(level, [0.5, 1.0, 0.7], -0.15));
    let out = d.join("geo");
    run_ok(args![
        "geodesic",
        &a,
        &b,
        "--frames",
        "3",
        "--texture",
        "checkerboard",
        "--resolution",
        "64x32",
        "-o",
        &out
    ]);
    let k = icosphere(level).unwrap();
    for i in 0..3 {
        let obj = out.join(format!("frame_{i:03}.obj"));
        let png = out.join(format!("frame_{i:03}_texture.png"));
        assert!(out.join(format!("frame_{i:03}.mtl")).is_file());
        let tex = Image::read_png(&png).unwrap();
        assert_eq!((tex.width, tex.height), (64, 32));
        let t = read_textured_obj(&obj).unwrap();
        assert_eq!(t.texture.as_deref(), Some(png.as_path()));
        let tm = t.textured.expect("frame has vt");
        assert_eq!(tm.mesh().faces(), k.faces());
        // Frame positions are the pre-shape of the npy, scaled.
        let pre = read_npy_points(&out.join(format!("frame_{i:03}.npy"))).unwrap();
        let s = tm.mesh().positions()[0][0] / pre[0][0];
        for (p, q) in tm.mesh().positions().iter().zip(&pre) {
            for c in 0..3 {
                assert!((p[c] - s * q[c]).abs() <= 1e-12 * s.abs(), "{p:?} {q:?}");
            }
        }
        // Every corner's UV maps back to K's point of its vertex (u up to whole turns; at a
        // pole vertex u is a convention, only v counts).
        let mut checked = 0;
        for (f, face) in k.faces().iter().enumerate() {
            for (c, &v) in face.iter().enumerate() {
                let kp = k.positions()[v as usize];
                let uv = tm.corner_uvs(f)[c];
                let back = uv_to_sphere(uv);
                if kp[0].hypot(kp[1]) <= POLE_EPS {
                    assert!((back[2] - kp[2]).abs() < 1e-12);
                } else {
                    let e = (0..3).map(|j| (back[j] - kp[j]).abs()).fold(0.0, f64::max);
                    assert!(
                        e < 1e-12,
                        "face {f} corner {c}: {uv:?} -> {back:?}, K {kp:?}"
                    );
                    checked += 1;
                }
            }
        }
        assert!(checked > 3 * k.num_faces() - 20);
    }
    let g = json(&out.join("stats.json"));
    assert_eq!(g["strip"]["textured"], true);
    assert_eq!(g["k_level"], level);
    let img = Image::read_png(&out.join("strip.png")).unwrap();
    assert_every_panel_covered(&img, 3, 1);
    // Textured: the checkerboard's two colours show up, not one shaded grey-blue.
    let rects = sphereshape::render::grid_layout(3, Some(3), img.width, img.height);
    let mut hues = std::collections::BTreeSet::new();
    for y in rects[0][1]..rects[0][1] + rects[0][3] {
        for x in rects[0][0]..rects[0][0] + rects[0][2] {
            let c = img.get(x, y).unwrap();
            if c != BG {
                hues.insert(c[0] > c[2]);
            }
        }
    }
    assert_eq!(hues.len(), 2, "expected warm and cold squares");
}

#[test]
fn texture_on_shapes_not_over_k_is_a_one_line_error() {
    let d = crate::common::tmpdir("pictures", "not_k");
    // An octahedron pair: 6 vertices, no icosphere level has 6.
    let oct = |s: f64| {
        Mesh::new(
            vec![
                [s, 0.0, 0.0],
                [-1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [0.0, -0.5, 0.0],
                [0.0, 0.0, 1.0],
                [0.0, 0.0, -2.0 * s],
            ],
            crate::common::OCTAHEDRON_FACES.to_vec(),
        )
        .unwrap()
    };
    // `geodesic A B --texture T -o d/OUT` fails with a one-line error mentioning `needle`.
    let texture_error = |a: &Path, b: &Path, texture: &str, out: &str, needle: &str| {
        assert_one_line_error(
            args!["geodesic", a, b, "--texture", texture, "-o", d.join(out)],
            needle,
        );
    };
    let a = save(&d, "a.obj", &oct(1.0));
    let b = save(&d, "b.obj", &oct(1.7));
    texture_error(&a, &b, "latlong", "x", "6 points");
    assert!(!d.join("x/frame_000.obj").exists());
    // Without --texture the same shapes get their strip.
    run_ok(args!["geodesic", &a, &b, "-o", d.join("y")]);
    assert!(d.join("y/strip.png").is_file());

    // K's vertex count but other faces (each face's corners rotated).
    let k = k_shape(1, [1.0, 0.7, 0.5], 0.0);
    let rot: Vec<[u32; 3]> = k.faces().iter().map(|f| [f[1], f[2], f[0]]).collect();
    let k2 = Mesh::new(k.positions().to_vec(), rot).unwrap();
    let a = save(&d, "ka.obj", &k2);
    let b = save(
        &d,
        "kb.obj",
        &k2.with_positions(k_shape(1, [0.6, 1.0, 0.5], 0.1).positions().to_vec())
            .unwrap(),
    );
    texture_error(&a, &b, "checkerboard", "z", "not its faces");

    // .npy clouds over K without faces: told to give --template.
    let (pa, pb) = (d.join("a.npy"), d.join("b.npy"));
    write_npy_positions(&pa, k.positions()).unwrap();
    write_npy_positions(&pb, k_shape(1, [0.6, 1.0, 0.5], 0.1).positions()).unwrap();
    texture_error(&pa, &pb, "checkerboard", "w", "--template");
    // ... and given one, it works.
    let kt = save(&d, "k1.obj", &icosphere(1).unwrap());
    run_ok(args![
        "geodesic",
        &pa,
        &pb,
        "--template",
        &kt,
        "--frames",
        "2",
        "--texture",
        "octants",
        "--resolution",
        "32x16",
        "-o",
        d.join("v")
    ]);
    assert!(d.join("v/frame_001_texture.png").is_file());
    // An unknown texture is an error too, before any output.
    texture_error(&pa, &pb, "nope", "u", "unknown texture");
}

#[test]
fn pca_writes_modes_png_with_one_row_per_mode_and_variance_png() {
    let d = crate::common::tmpdir("pictures", "pca");
    let inputs: Vec<PathBuf> = (0..5)
        .map(|i| {
            let t = i as f64 / 4.0;
            let m = k_shape(2, [1.0 + 0.3 * t, 0.7 - 0.2 * t * t, 0.5], 0.2 * (t - 0.5));
            save(&d, &format!("s{i}.obj"), &m)
        })
        .collect();
    let out = d.join("pca");
    run_ok(
        [
            args!["pca"],
            path_args(&inputs),
            args![
                "--modes",
                "2",
                "--steps=-2,2",
                "--size",
                "600x400",
                "-o",
                &out
            ],
        ]
        .concat(),
    );
    let img = Image::read_png(&out.join("modes.png")).unwrap();
    assert_eq!((img.width, img.height), (600, 400));
    assert_every_panel_covered(&img, 3, 2);
    let j = json(&out.join("stats.json"));
    assert_eq!(j["picture_steps"], serde_json::json!([-2.0, 0.0, 2.0]));
    assert_eq!(j["picture_size"], serde_json::json!([600, 400]));
    // The middle column is the mean in every row; the ends differ from it.
    let rects = sphereshape::render::grid_layout(6, Some(3), 600, 400);
    assert_eq!(covered(&img, rects[1]), covered(&img, rects[4]));
    assert_ne!(covered(&img, rects[0]), covered(&img, rects[1]));
    let v = Image::read_png(&out.join("variance.png")).unwrap();
    assert_eq!((v.width, v.height), (800, 500));

    // Default size: 320 per panel; 3 modes -> 3 rows of 5 columns (-2, -1, 0, 1, 2).
    let out = d.join("pca3");
    run_ok(
        [
            args!["pca"],
            path_args(&inputs),
            args!["--modes", "3", "--steps=-2,-1,1,2", "-o", &out],
        ]
        .concat(),
    );
    let img = Image::read_png(&out.join("modes.png")).unwrap();
    assert_eq!((img.width, img.height), (5 * 320, 3 * 320));
    assert_every_panel_covered(&img, 5, 3);
}

#[test]
fn mean_png_shows_the_aligned_inputs_then_the_mean_in_its_own_colour() {
    let d = crate::common::tmpdir("pictures", "mean");
    let inputs: Vec<PathBuf> = (0..3)
        .map(|i| {
            let t = f64::from(i);
            save(
                &d,
                &format!("s{i}.obj"),
                &k_shape(2, [1.0 + 0.2 * t, 0.7, 0.5 - 0.1 * t], 0.05 * t),
            )
        })
        .collect();
    let png = d.join("mean.png");
    run_ok(
        [
            args!["mean"],
            path_args(&inputs),
            args!["-o", d.join("mean.obj"), "--png", &png],
        ]
        .concat(),
    );
    let img = Image::read_png(&png).unwrap();
    assert_eq!((img.width, img.height), (4 * 320, 320));
    assert_every_panel_covered(&img, 4, 1);
    let rects = sphereshape::render::grid_layout(4, Some(4), img.width, img.height);
    let first = mean_color(&img, rects[0]);
    let last = mean_color(&img, rects[3]);
    assert!(first[2] > first[0], "inputs are blue-grey: {first:?}");
    assert!(last[0] > last[2], "the mean is warm: {last:?}");
    // The mean is drawn at the inputs' scale: its coverage lies within theirs.
    let c: Vec<usize> = rects.iter().map(|r| covered(&img, *r)).collect();
    let (lo, hi) = (c[..3].iter().min().unwrap(), c[..3].iter().max().unwrap());
    assert!(
        c[3] as f64 >= 0.8 * *lo as f64 && c[3] as f64 <= 1.2 * *hi as f64,
        "{c:?}"
    );
    assert_eq!(json(&d.join("mean.json"))["png"], png.display().to_string());

    // .npy in, .npy out: no --template needed.
    let npys: Vec<PathBuf> = inputs
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let q = d.join(format!("s{i}.npy"));
            let m = sphereshape::io::read_mesh(p).unwrap().mesh;
            write_npy_positions(&q, m.positions()).unwrap();
            q
        })
        .collect();
    run_ok(
        [
            args!["mean"],
            path_args(&npys),
            args!["-o", d.join("m.npy")],
        ]
        .concat(),
    );
    let mu = read_npy_points(&d.join("m.npy")).unwrap();
    let n2: f64 = mu.iter().flatten().map(|x| x * x).sum();
    assert!((n2 - 1.0).abs() < 1e-12);
    assert_one_line_error(
        [
            args!["mean"],
            path_args(&npys),
            args!["-o", d.join("m2.npy"), "--png", d.join("m2.png")],
        ]
        .concat(),
        "--template",
    );
}

#[test]
fn texture_on_raw_pose_family_meshes_is_a_clear_error() {
    let data = shared_data_or_return!("texture_on_raw_pose_family_meshes_is_a_clear_error");
    let d = crate::common::tmpdir("pictures", "horse");
    let fam = data.join("family/sumner_horse_closed");
    assert_one_line_error(
        args![
            "geodesic",
            fam.join("horse_ref.obj"),
            fam.join("horse-01.obj"),
            "--texture",
            "checkerboard",
            "-o",
            d.join("x")
        ],
        "8431 points",
    );
}

// ---------------------------------------------------------------------------------------------
// Upright views: the frame comes from the shapes, not from their files.

/// A rotation from a seeded axis and angle (Rodrigues).
fn seeded_rotation(seed: u64) -> [[f64; 3]; 3] {
    // A small linear congruential generator: the test needs one fixed, arbitrary rotation.
    let mut s = seed;
    let mut next = || {
        s = s
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let (z, t, angle) = (
        2.0 * next() - 1.0,
        2.0 * std::f64::consts::PI * next(),
        0.5 + 2.5 * next(),
    );
    let r = (1.0 - z * z).sqrt();
    let a = [r * t.cos(), r * t.sin(), z];
    let (sn, c) = angle.sin_cos();
    let k = 1.0 - c;
    [
        [
            c + a[0] * a[0] * k,
            a[0] * a[1] * k - a[2] * sn,
            a[0] * a[2] * k + a[1] * sn,
        ],
        [
            a[1] * a[0] * k + a[2] * sn,
            c + a[1] * a[1] * k,
            a[1] * a[2] * k - a[0] * sn,
        ],
        [
            a[2] * a[0] * k - a[1] * sn,
            a[2] * a[1] * k + a[0] * sn,
            c + a[2] * a[2] * k,
        ],
    ]
}

fn rotated(m: &Mesh, r: [[f64; 3]; 3]) -> Mesh {
    let pos = m
        .positions()
        .iter()
        .map(|p| [0, 1, 2].map(|i| r[i][0] * p[0] + r[i][1] * p[1] + r[i][2] * p[2]))
        .collect();
    m.with_positions(pos).unwrap()
}

/// Pixels of `a` and `b` (same size) whose largest channel difference exceeds 32 (an edge
/// pixel's antialiasing may change by one sample of four, 64 levels at most), as a fraction,
/// and the mean absolute difference over all channels.
fn image_difference(a: &Image, b: &Image) -> (f64, f64) {
    assert_eq!((a.width, a.height), (b.width, b.height));
    let mut big = 0usize;
    let mut sum = 0u64;
    for (p, q) in a.rgb.chunks(3).zip(b.rgb.chunks(3)) {
        let d = (0..3).map(|c| p[c].abs_diff(q[c])).max().unwrap();
        if d > 32 {
            big += 1;
        }
        sum += (0..3).map(|c| u64::from(p[c].abs_diff(q[c]))).sum::<u64>();
    }
    let n = a.rgb.len() / 3;
    (big as f64 / n as f64, sum as f64 / a.rgb.len() as f64)
}

/// The silhouette's bounding box (width, height) in pixels of the panel `rect` of `img`: every
/// pixel that is not the white background.
fn silhouette(img: &Image, rect: [u32; 4]) -> (u32, u32) {
    let (mut x0, mut y0, mut x1, mut y1) = (u32::MAX, u32::MAX, 0, 0);
    for y in rect[1]..rect[1] + rect[3] {
        for x in rect[0]..rect[0] + rect[2] {
            if img.get(x, y).unwrap() != BG {
                (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x), y1.max(y));
            }
        }
    }
    if x0 > x1 {
        return (0, 0);
    }
    (x1 - x0 + 1, y1 - y0 + 1)
}

/// The twelve tosca5k humans, by name.
fn tosca_humans(data: &Path) -> Vec<(String, Mesh)> {
    let names = [
        "david0",
        "david1",
        "david10",
        "david6",
        "michael0",
        "michael1",
        "michael2",
        "michael3",
        "victoria0",
        "victoria1",
        "victoria2",
        "victoria4",
    ];
    names
        .iter()
        .map(|n| {
            let p = data.join(format!("tosca5k/{n}.off"));
            (n.to_string(), sphereshape::io::read_mesh(&p).unwrap().mesh)
        })
        .collect()
}

fn render_family(meshes: &[Mesh]) -> sphereshape::render::Rendered {
    use sphereshape::render::{render, Panel, RenderOptions};
    let panels: Vec<Panel> = meshes.iter().cloned().map(Panel::new).collect();
    let opts = RenderOptions {
        width: 6 * 200,
        height: 2 * 260,
        columns: Some(6),
        ..RenderOptions::default()
    };
    render(&panels, &opts).unwrap()
}

#[test]
fn tosca_humans_stand_upright_in_their_family_frame_whatever_the_files_frame() {
    let Some(data) = crate::common::shared_data("tosca_humans_upright") else {
        return;
    };
    let humans = tosca_humans(&data);
    let meshes: Vec<Mesh> = humans.iter().map(|h| h.1.clone()).collect();
    let r = render_family(&meshes);
    let o = r.orientation.as_ref().unwrap();
    // The files are z up; the rule finds it from the shapes (up the person's height, the first
    // axis, decided by a margin: |γ₁| 0.41 against |γ₂| 0.12).
    assert!(r.frame.up[2] > 0.99, "{o:?}");
    assert_eq!(o.up_axis, 1);
    assert!(!o.ambiguous, "{o:?}");
    let rects = sphereshape::render::grid_layout(12, Some(6), 1200, 520);
    for ((name, _), rect) in humans.iter().zip(&rects) {
        let (w, h) = silhouette(&r.image, *rect);
        // victoria2 lies on her side in her own file (relative to the others): in a study,
        // aligned onto the mean, she stands too (docs/results.md).
        if name == "victoria2" {
            assert!(w > h, "{name}: {w} x {h}");
        } else {
            assert!(h > w, "{name}: {w} wide, {h} tall");
        }
    }
    // Every input turned by one rotation: the same picture, within antialiasing.
    let turn = seeded_rotation(38);
    let turned: Vec<Mesh> = meshes.iter().map(|m| rotated(m, turn)).collect();
    let t = render_family(&turned);
    let (big, mean) = image_difference(&r.image, &t.image);
    assert!(big < 1e-3 && mean < 0.05, "{big} {mean}");
}

/// An asymmetric bumpy ellipsoid over K: longest along y, wider on its upper half, a longer
/// tail towards −z, so that every choice of the upright rule is decided by a margin.
fn lopsided(level: u32, squash: f64) -> Mesh {
    let k = icosphere(level).unwrap();
    let pos = k
        .positions()
        .iter()
        .map(|p| {
            let w = if p[1] > 0.0 { 1.0 + 0.6 * p[1] } else { 1.0 };
            let r = 1.0 + 0.05 * (3.0 * p[0]).sin() * (2.0 * p[1]).cos();
            [
                r * w * p[0],
                r * 3.0 * p[1],
                r * squash * (0.5 * w * p[2] - 0.25 * p[2] * p[2]),
            ]
        })
        .collect();
    k.with_positions(pos).unwrap()
}

#[test]
fn pictures_do_not_change_when_every_input_is_turned_by_one_rotation() {
    let family: Vec<Mesh> = [1.0, 0.8, 1.2].iter().map(|&s| lopsided(4, s)).collect();
    let r = render_family(&family);
    let o = r.orientation.clone().unwrap();
    assert!(!o.ambiguous, "{o:?}");
    assert!(r.frame.up[1] > 0.999, "{o:?}");
    for seed in [1, 2, 3] {
        let turn = seeded_rotation(seed);
        let turned: Vec<Mesh> = family.iter().map(|m| rotated(m, turn)).collect();
        let t = render_family(&turned);
        let (big, mean) = image_difference(&r.image, &t.image);
        assert!(big < 1e-3 && mean < 0.05, "seed {seed}: {big} {mean}");
    }
    // A world axis overrides the rule: y up in the files' frame draws the shapes as the
    // files hold them, so a turned input draws differently.
    use sphereshape::render::{render, Panel, RenderOptions, Up, View};
    let opts = RenderOptions {
        view: View {
            up: Up::Y,
            ..View::default()
        },
        ..RenderOptions::default()
    };
    let a = render(&[Panel::new(family[0].clone())], &opts).unwrap();
    let b = render(
        &[Panel::new(rotated(&family[0], seeded_rotation(1)))],
        &opts,
    )
    .unwrap();
    assert!(a.orientation.is_none() && a.frame.up == [0.0, 1.0, 0.0]);
    assert!(image_difference(&a.image, &b.image).0 > 0.01);
}

#[test]
fn a_study_of_inputs_each_turned_and_moved_is_the_same_study() {
    use sphereshape::pipeline::{study, StudyOptions};
    use sphereshape::progress::Silent;
    use sphereshape::view::{Up, View};
    let d = crate::common::tmpdir("pictures", "study_turned");
    // Each member its own rigid motion: the turn of seed 7 + its index, and a shift.
    let turn = |member: usize| seeded_rotation(7 + member as u64);
    let shift = [12.5, -3.0, 40.0];
    let mut runs = Vec::new();
    for (tag, r, up) in [
        ("plain", None, Up::Auto),
        ("turned", Some(()), Up::Auto),
        ("turned_y", Some(()), Up::Y),
    ] {
        let mut folders = Vec::new();
        for (gi, (group, squashes)) in [("tall", [1.0, 0.9]), ("flat", [0.6, 0.5])]
            .into_iter()
            .enumerate()
        {
            let g = d.join(tag).join(group);
            std::fs::create_dir_all(&g).unwrap();
            for (i, &s) in squashes.iter().enumerate() {
                let m = lopsided(3, s);
                let m = r.map_or(m.clone(), |()| {
                    let t = rotated(&m, turn(2 * gi + i));
                    let moved = t
                        .positions()
                        .iter()
                        .map(|p| [0, 1, 2].map(|k| p[k] + shift[k]))
                        .collect();
                    t.with_positions(moved).unwrap()
                });
                write_mesh(&g.join(format!("{group}{i}.obj")), &m).unwrap();
            }
            folders.push(g);
        }
        let opts = StudyOptions {
            level: 3,
            register: None,
            vertex_tests: None,
            model_quality: None,
            view: View {
                up,
                ..View::default()
            },
            ..StudyOptions::default()
        };
        let out = d.join(tag).join("out");
        let s = study(&folders, &out, &opts, &Silent).unwrap();
        runs.push((out, s));
    }
    let (a, b) = (&runs[0], &runs[1]);
    // Every member is put in its canonical pose before anything: the turned and moved study is
    // the same study, to the bit: distances, mean, view, and every picture's bytes.
    assert_eq!(a.1.distances, b.1.distances);
    assert_eq!(a.1.view, b.1.view);
    let read = |p: &Path| std::fs::read(p).unwrap();
    assert_eq!(read(&a.0.join("mean.npy")), read(&b.0.join("mean.npy")));
    let mut pngs = 0;
    for entry in std::fs::read_dir(&a.0).unwrap() {
        let p = entry.unwrap().path();
        if p.extension().is_some_and(|e| e == "png") {
            let q = b.0.join(p.file_name().unwrap());
            assert!(read(&p) == read(&q), "{} differs", p.display());
            pngs += 1;
        }
    }
    assert!(pngs >= 5, "{pngs} pictures");
    // The recorded poses are the turn: Q_turned R = Q_plain, and the centroids moved with it.
    let j = crate::common::read_json(&b.0.join("summary.json"));
    crate::common::assert_keys(&j["view"], &["view", "frame", "orientation"]);
    for (member, (ra, rb)) in a.1.shapes.iter().zip(&b.1.shapes).enumerate() {
        let turn = turn(member);
        let (pa, pb) = (ra.pose.as_ref().unwrap(), rb.pose.as_ref().unwrap());
        for i in 0..3 {
            for (k, &want) in pa.rotation[i].iter().enumerate() {
                let qr: f64 = (0..3).map(|m| pb.rotation[i][m] * turn[m][k]).sum();
                assert!((qr - want).abs() < 1e-9, "{}", ra.name);
            }
            let c: f64 = (0..3).map(|m| turn[i][m] * pa.centroid[m]).sum::<f64>() + shift[i];
            assert!((c - pb.centroid[i]).abs() < 1e-9, "{}", ra.name);
        }
    }
    // A world axis is the reference file's: up y draws the files' y up, so the study's up is
    // the reference's pose applied to the file's y axis.
    let (c, reference) = (&runs[2].1, runs[2].1.reference.clone().unwrap());
    let pose = c
        .shapes
        .iter()
        .find(|m| m.name == reference)
        .and_then(|m| m.pose.as_ref())
        .unwrap();
    let up = c.view.frame.up;
    for (i, &u) in up.iter().enumerate() {
        assert!((u - pose.rotation[i][1]).abs() < 1e-12, "{up:?}");
    }
    assert!(c.view.orientation.is_none());
}

/// Every `--up` value the docs show parses, every file the upright docs name exists, and the
/// JSON keys `render` writes are the ones docs/cli.md lists.
#[test]
fn the_documented_views_exist() {
    use sphereshape::view::Up;
    let root = crate::common::root();
    let mut seen = 0;
    for entry in std::fs::read_dir(root.join("docs")).unwrap() {
        let p = entry.unwrap().path();
        if p.extension().is_none_or(|e| e != "md") {
            continue;
        }
        let text = std::fs::read_to_string(&p).unwrap();
        for (i, _) in text.match_indices("--up ") {
            let token: String = text[i + 5..]
                .chars()
                .take_while(|c| c.is_ascii_alphanumeric() || "-|\\".contains(*c))
                .collect();
            for v in token.split('|').map(|v| v.trim_end_matches('\\')) {
                if v.is_empty() {
                    continue;
                }
                assert!(v.parse::<Up>().is_ok(), "{}: --up {v}", p.display());
                seen += 1;
            }
        }
    }
    assert!(seen >= 10, "{seen}");
    let cli = std::fs::read_to_string(root.join("docs/cli.md")).unwrap();
    for path in [
        "validation/viewer_framing.py",
        "src/pipeline/study/viewer/viewer.js",
    ] {
        assert!(root.join(path).is_file(), "{path}");
    }
    // The hooks the framing check uses.
    let js = std::fs::read_to_string(root.join("src/pipeline/study/viewer/viewer.js")).unwrap();
    for hook in [
        "window.viewerReady",
        "window.viewerShow",
        "window.viewerFraming",
        "dblclick",
    ] {
        assert!(js.contains(hook), "{hook}");
    }
    assert!(cli.contains("sphereshape::view::principal_orientation"));
    let _ = sphereshape::view::principal_orientation;
    assert!(crate::cli::documented_stats_keys("study").contains(&"view".to_string()));
    // render's keys.
    let d = crate::common::tmpdir("pictures", "render_keys");
    let m = save(&d, "a.obj", &lopsided(2, 1.0));
    let png = d.join("a.png");
    run_ok(path_args(&[
        Path::new("render"),
        m.as_path(),
        Path::new("-o"),
        png.as_path(),
        Path::new("--size"),
        Path::new("200x200"),
    ]));
    let j = crate::common::read_json(&d.join("a.json"));
    let keys: Vec<String> = j.as_object().unwrap().keys().cloned().collect();
    let mut listed = crate::cli::documented_stats_keys("render");
    listed.sort();
    assert_eq!(keys, listed, "a.json vs docs/cli.md");
    assert_eq!(j["view"]["up"], "auto");
    assert_eq!(j["orientation"]["up_axis"], 1);
}
