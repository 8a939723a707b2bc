//! The renderer, checked by pixel statistics (never byte-exact PNGs): coverage and centring of
//! a sphere, lighting, wireframe, panels, scale, textures, z-buffer order, and the CLI.

use std::f64::consts::PI;
use std::path::PathBuf;

use sphereshape::mesh::Mesh;
use sphereshape::render::{render, Light, Panel, RenderError, RenderOptions, Up, View};
use sphereshape::sphere::icosphere;
use sphereshape::texture::OCTANT_COLORS;
use sphereshape::texture::{textured_mesh, Image, Procedural, Texture};

const BG: [u8; 3] = [255, 255, 255];

fn opts(w: u32, h: u32) -> RenderOptions {
    RenderOptions {
        width: w,
        height: h,
        background: BG,
        ..RenderOptions::default()
    }
}

/// (count, mean x, mean y) of non-background pixels within columns x0..x1.
fn covered(img: &Image, x0: u32, x1: u32) -> (usize, f64, f64) {
    let (mut n, mut sx, mut sy) = (0usize, 0.0, 0.0);
    for y in 0..img.height {
        for x in x0..x1 {
            if img.get(x, y).unwrap() != BG {
                n += 1;
                sx += f64::from(x) + 0.5;
                sy += f64::from(y) + 0.5;
            }
        }
    }
    (n, sx / n as f64, sy / n as f64)
}

fn luminance(c: [u8; 3]) -> f64 {
    0.299 * f64::from(c[0]) + 0.587 * f64::from(c[1]) + 0.114 * f64::from(c[2])
}

#[test]
fn unit_sphere_covers_its_disc_at_the_panel_centre() {
    let k = icosphere(5).unwrap();
    let o = opts(400, 300);
    let r = render(&[Panel::new(k)], &o).unwrap();
    // Bounding sphere radius 1 → 0.9 × 300 / 2 = 135 px; disc area π r² / (W H). The
    // inscribed polyhedron (edges ≈ 0.03 rad) loses < 0.2 %; tolerance 1 %.
    let expected = PI * 135.0f64.powi(2) / (400.0 * 300.0);
    assert!(
        (r.covered_fraction / expected - 1.0).abs() < 0.01,
        "{} vs {expected}",
        r.covered_fraction
    );
    assert_eq!(r.panels[0].covered_fraction, r.covered_fraction);
    let (n, cx, cy) = covered(&r.image, 0, 400);
    assert!((n as f64 / 120000.0 / expected - 1.0).abs() < 0.01);
    assert!(
        (cx - 200.0).abs() < 0.5 && (cy - 150.0).abs() < 0.5,
        "{cx} {cy}"
    );
}

#[test]
fn key_light_brightens_the_upper_left_and_wireframe_adds_dark_pixels() {
    let k = icosphere(4).unwrap();
    let o = opts(200, 200);
    let img = render(&[Panel::new(k.clone())], &o).unwrap().image;
    let half_mean = |img: &Image, left: bool| {
        let (mut s, mut n) = (0.0, 0);
        for y in 0..200 {
            for x in 0..200 {
                let c = img.get(x, y).unwrap();
                if c != BG && ((x < 100) == left) {
                    s += luminance(c);
                    n += 1;
                }
            }
        }
        s / f64::from(n)
    };
    let (l, r) = (half_mean(&img, true), half_mean(&img, false));
    assert!(l > r + 20.0, "left {l} right {r}");
    // A headlight on a sphere is left-right symmetric.
    let head = RenderOptions {
        light: Light::Headlight,
        ..o.clone()
    };
    let img_h = render(&[Panel::new(k.clone())], &head).unwrap().image;
    let (l, r) = (half_mean(&img_h, true), half_mean(&img_h, false));
    assert!((l - r).abs() < 1.0, "left {l} right {r}");

    let dark = |img: &Image| {
        img.rgb
            .chunks(3)
            .filter(|c| luminance([c[0], c[1], c[2]]) < 90.0)
            .count()
    };
    let wire = RenderOptions {
        wireframe: true,
        ..o
    };
    let img_w = render(&[Panel::new(k)], &wire).unwrap().image;
    assert!(
        dark(&img_w) > dark(&img) + 2000,
        "{} vs {}",
        dark(&img_w),
        dark(&img)
    );
}

#[test]
fn two_panels_side_by_side_and_same_scale() {
    let k = icosphere(3).unwrap();
    let small = k
        .with_positions(
            k.positions()
                .iter()
                .map(|p| p.map(|c| 0.5 * c + 3.0))
                .collect(),
        )
        .unwrap();
    let o = opts(400, 200);
    let r = render(&[Panel::new(k.clone()), Panel::new(small.clone())], &o).unwrap();
    assert_eq!(
        (r.panels[0].x, r.panels[1].x, r.panels[1].width),
        (0, 200, 200)
    );
    let (n0, x0, y0) = covered(&r.image, 0, 200);
    let (n1, x1, y1) = covered(&r.image, 200, 400);
    // Each fitted to its panel: same coverage, each centred in its own panel.
    assert!(
        n0 > 10000 && (n0 as f64 / n1 as f64 - 1.0).abs() < 0.01,
        "{n0} {n1}"
    );
    assert!(
        (x0 - 100.0).abs() < 0.5
            && (x1 - 300.0).abs() < 0.5
            && (y0 - 100.0).abs() < 0.5
            && (y1 - 100.0).abs() < 0.5
    );
    let same = RenderOptions {
        same_scale: true,
        ..o
    };
    let r = render(&[Panel::new(k), Panel::new(small)], &same).unwrap();
    let ratio = r.panels[1].covered_fraction / r.panels[0].covered_fraction;
    assert!((ratio - 0.25).abs() < 0.01, "{ratio}");
    // A grid of 2 columns × 2 rows.
    let g = sphereshape::render::grid_layout(3, Some(2), 401, 300);
    assert_eq!(
        g,
        vec![[0, 0, 200, 150], [200, 0, 201, 150], [0, 150, 200, 150]]
    );
}

#[test]
fn textured_octant_sphere_shows_the_visible_octants() {
    let k = icosphere(4).unwrap();
    let (tm, _) = textured_mesh(&k, k.positions()).unwrap();
    // Flat colours (no shading), seen from (1, 1, 1): 7 octants visible, (−, −, −) hidden.
    let flat = RenderOptions {
        ambient: 1.0,
        diffuse: 0.0,
        view: View {
            azimuth_deg: 45.0,
            elevation_deg: 35.26,
            up: Up::Z,
        },
        ..opts(240, 240)
    };
    for texture in [
        Texture::Procedural(Procedural::Octants),
        Texture::Image(Procedural::Octants.image(512, 256).unwrap()),
    ] {
        let img = render(&[Panel::textured(tm.clone(), texture)], &flat)
            .unwrap()
            .image;
        let count = |c: [u8; 3]| img.rgb.chunks(3).filter(|p| p == &c).count();
        for (i, c) in OCTANT_COLORS.iter().enumerate() {
            if i == 0 {
                assert_eq!(count(*c), 0, "octant − − − is behind");
            } else {
                assert!(count(*c) > 300, "octant {i}: {}", count(*c));
            }
        }
        // The octant facing the viewer covers the centre.
        assert_eq!(img.get(120, 120), Some(OCTANT_COLORS[7]));
    }
}

#[test]
fn near_triangle_occludes_far_one_in_either_draw_order() {
    // Seen from +z: the small triangle at z = +0.5 is in front of the large one at z = −0.5.
    // 2 × 1 texture: left texel red, right texel blue; constant UVs pick one per triangle.
    let tex = Image {
        width: 2,
        height: 1,
        rgb: vec![255, 0, 0, 0, 0, 255],
    };
    let near = [[-0.3, -0.3, 0.5], [0.3, -0.3, 0.5], [0.0, 0.3, 0.5]];
    let far = [[-1.0, -1.0, -0.5], [1.0, -1.0, -0.5], [0.0, 1.0, -0.5]];
    let flat = RenderOptions {
        ambient: 1.0,
        diffuse: 0.0,
        view: View {
            azimuth_deg: 0.0,
            elevation_deg: 0.0,
            up: Up::Y,
        },
        ..opts(100, 100)
    };
    for near_first in [true, false] {
        let (a, b) = if near_first { (near, far) } else { (far, near) };
        let positions: Vec<[f64; 3]> = a.iter().chain(b.iter()).copied().collect();
        let mesh = Mesh::new(positions, vec![[0, 1, 2], [3, 4, 5]]).unwrap();
        let (ua, ub) = if near_first { (0, 1) } else { (1, 0) };
        let panel = Panel {
            mesh,
            uv: Some((vec![[0.25, 0.5], [0.75, 0.5]], vec![[ua; 3], [ub; 3]])),
            texture: Some(Texture::Image(tex.clone())),
            wireframe: None,
            label: None,
        };
        let img = render(&[panel], &flat).unwrap().image;
        assert_eq!(
            img.get(50, 50),
            Some([255, 0, 0]),
            "near first: {near_first}"
        );
        // Outside the small triangle but inside the large one: blue.
        assert_eq!(
            img.get(50, 72),
            Some([0, 0, 255]),
            "near first: {near_first}"
        );
    }
}

#[test]
fn invalid_inputs_are_errors() {
    assert!(matches!(
        render(&[], &opts(10, 10)),
        Err(RenderError::NoPanels)
    ));
    let k = icosphere(1).unwrap();
    let p = Panel {
        texture: Some(Texture::Procedural(Procedural::Octants)),
        ..Panel::new(k.clone())
    };
    assert!(matches!(
        render(&[p], &opts(10, 10)),
        Err(RenderError::InvalidPanel { panel: 0, .. })
    ));
    let bad = Panel {
        uv: Some((vec![[0.0, 0.0]], vec![[0, 0, 1]; 80])),
        ..Panel::new(k.clone())
    };
    assert!(render(&[bad], &opts(10, 10)).is_err());
    let o = RenderOptions {
        supersample: 0,
        ..opts(10, 10)
    };
    assert!(render(&[Panel::new(k.clone())], &o).is_err());
    assert!(render(&[Panel::new(k.clone()), Panel::new(k)], &opts(1, 10)).is_err());
}

#[test]
fn cli_renders_plain_and_textured_meshes_side_by_side() {
    let d = crate::common::tmpdir("render", "cli");
    let k = d.join("k.obj");
    sphereshape::io::write_mesh(&k, &icosphere(3).unwrap()).unwrap();
    let tex = d.join("k_tex.obj");
    crate::common::run_ok(args![
        "texture",
        &k,
        &k,
        "-o",
        &tex,
        "--texture",
        "octants",
        "--resolution",
        "256x128"
    ]);
    let cube = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fixtures/io/cube.obj");
    let out = d.join("r.png");
    crate::common::run_ok(args![
        "render",
        &tex,
        &cube,
        &k,
        "-o",
        &out,
        "--wireframe",
        "--view",
        "-30,10",
        // The octants are named in the file's axes: y up, not the spheres' (ambiguous) own frame.
        "--up",
        "y",
        "--size",
        "300x100"
    ]);
    let img = Image::read_png(&out).unwrap();
    assert_eq!((img.width, img.height), (300, 100));
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(d.join("r.json")).unwrap()).unwrap();
    let panels = json["panels"].as_array().unwrap();
    assert_eq!(panels.len(), 3);
    assert_eq!(panels[0]["textured"], true);
    assert_eq!(panels[1]["textured"], false);
    assert_eq!(panels[1]["faces"], 12);
    for p in panels {
        assert!(p["covered_fraction"].as_f64().unwrap() > 0.3);
    }
    // The textured panel shows octant colours (shaded, so compare hue by the dominant channel):
    // some clearly red pixels where the +x+y+z octant faces the viewer.
    let reddish = (0..100)
        .flat_map(|x| (0..100).map(move |y| (x, y)))
        .filter(|&(x, y)| {
            let c = img.get(x, y).unwrap();
            c[0] > 120 && c[1] < 40 && c[2] < 40
        })
        .count();
    assert!(reddish > 30, "{reddish}");
    // --texture on a mesh that is neither textured nor on the unit sphere: one-line error.
    let r = crate::common::run(args![
        "render",
        &cube,
        "-o",
        d.join("bad.png"),
        "--texture",
        "octants"
    ]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        r.status.code() == Some(2)
            && err.contains("not on the unit sphere")
            && err.lines().count() == 1,
        "{err}"
    );
    assert!(!d.join("bad.png").exists());
}
