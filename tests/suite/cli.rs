//! End-to-end runs of the `sphereshape` binary: the conventions every subcommand shares (exit
//! codes, one-line errors, output checks before any work, the stats JSON next to the output,
//! progress lines), and each subcommand's outputs.

use crate::common::{
    assert_keys, read_json, run, run_fails, run_ok, run_warns, status, ONE_ABLATION,
};
use std::path::{Path, PathBuf};
use std::time::Instant;

fn tmpdir(name: &str) -> PathBuf {
    crate::common::tmpdir("cli", name)
}

/// `dir/blob.obj` (a level-2 bumpy blob) and its parametrization `dir/blob_sphere.obj`, written
/// by the binary's own `param`.
fn blob_and_sphere(dir: &Path) -> (PathBuf, PathBuf) {
    let input = blob(dir);
    let sphere = dir.join("blob_sphere.obj");
    let st = status(args!["param", &input, "-o", &sphere]);
    assert!(st.success());
    (input, sphere)
}

/// `dir/blob.obj`: a level-2 bumpy blob.
fn blob(dir: &Path) -> PathBuf {
    let p = dir.join("blob.obj");
    sphereshape::io::write_mesh(&p, &sphereshape::shapes::bumpy_blob(2)).unwrap();
    p
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

/// The ellipsoid with semi-axes 2, 1, 0.6 over the level-`level` icosphere: symmetric under the
/// rotations by 180° about its axes, so an alignment to itself is genuinely ambiguous.
fn ellipsoid(level: u32) -> sphereshape::mesh::Mesh {
    let k = sphereshape::sphere::icosphere(level).unwrap();
    let p = k
        .positions()
        .iter()
        .map(|p| [2.0 * p[0], p[1], 0.6 * p[2]])
        .collect();
    k.with_positions(p).unwrap()
}

/// Asserts that every progress line of `stderr` with a count (`sphereshape: PHASE: T s, N/M
/// steps`, written when stderr is not a terminal) ends its phase at its total, N = M; returns
/// how many such lines there were.
fn assert_phases_complete(stderr: &str) -> usize {
    let mut n = 0;
    for line in stderr.lines().filter(|l| l.ends_with(" steps")) {
        let count = line.rsplit(", ").next().unwrap().trim_end_matches(" steps");
        let (done, total) = count.split_once('/').unwrap_or_else(|| panic!("{line}"));
        assert_eq!(done, total, "a phase ended short of its total: {line}");
        n += 1;
    }
    n
}

/// The subcommands listed by `sphereshape --help` (clap's own list).
fn subcommands() -> Vec<String> {
    let o = run_ok(args!["--help"]);
    let text = String::from_utf8(o.stdout).unwrap();
    let mut names = Vec::new();
    let mut inside = false;
    for line in text.lines() {
        if line.starts_with("Commands:") {
            inside = true;
            continue;
        }
        if inside {
            if !line.starts_with("  ") {
                break;
            }
            let name = line.split_whitespace().next().unwrap().to_string();
            if name != "help" {
                names.push(name);
            }
        }
    }
    names
}

#[test]
fn every_subcommand_has_help_and_the_exit_code_rule() {
    let subs = subcommands();
    // 14 today; the list comes from clap, so a new subcommand is covered without editing here.
    assert!(subs.len() >= 14, "{subs:?}");
    for sub in &subs {
        let o = run(args![sub, "--help"]);
        assert!(o.status.success(), "{sub}");
        let text = String::from_utf8_lossy(&o.stdout);
        assert!(text.contains("Usage"), "{sub}");
    }
    let top = String::from_utf8(run(args!["--help"]).stdout).unwrap();
    crate::common::assert_mentions(&top, &["Exit codes", "genus-0"]);
    // Usage errors are exit 2.
    let o = run(args!["param", "--no-such-flag"]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn check_exit_codes_and_one_line_errors() {
    let d = tmpdir("check");
    let good = d.join("k.obj");
    let st = status(args!["icosphere", "--level", "2", "-o", &good]);
    assert!(st.success());
    // The default stats JSON replaces the output's extension.
    assert_eq!(read_json(&d.join("k.json"))["vertices"], 162);
    let out = run(args!["check", &good]);
    assert_eq!(out.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&out.stdout).contains("OK"));

    // `--json -` prints the report, `--json PATH` writes it.
    let json = run(args!["check", &good, "--json", "-"]);
    let v: serde_json::Value = serde_json::from_slice(&json.stdout).unwrap();
    assert_eq!(v["valid"], true);
    assert_eq!(v["vertices"], 162);
    assert_eq!(v["euler_characteristic"], 2);
    let report = d.join("report.json");
    assert!(status(args!["check", &good, "--json", &report]).success());
    assert_eq!(read_json(&report)["euler_characteristic"], 2);

    let open = write(
        &d,
        "open.obj",
        b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 2 3 4\n",
    );
    let out = run(args!["check", &open]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stdout).contains("boundary edges"));

    // Unreadable inputs: exit 2, exactly one line on stderr, no panic.
    let cases: Vec<(&str, Vec<u8>)> = vec![
        ("empty.obj", vec![]),
        ("garbage.obj", b"this is not a mesh\n\x01\x02\x03".to_vec()),
        ("nan.obj", b"v 0 0 0\nv 1 0 nan\nv 0 1 0\nf 1 2 3\n".to_vec()),
        ("range.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n".to_vec()),
        ("trunc.ply", b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n\x00\x00".to_vec()),
        ("trunc.stl", vec![0u8; 90]),
        ("mesh.xyz", b"1 2 3\n".to_vec()),
    ];
    for (name, bytes) in cases {
        let p = write(&d, name, &bytes);
        let out = run(args!["check", &p]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{name}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{name}: {err}");
        assert!(err.starts_with("sphereshape: error:"), "{name}: {err}");
        assert!(!err.contains("panicked"), "{name}: {err}");
    }
    let missing = run(args!["check", d.join("nope.obj")]);
    assert_eq!(missing.status.code(), Some(2));
    // A directory given as a mesh says so.
    run_fails(args!["check", &d], 2, "is a directory");
}

#[test]
fn a_torus_is_exit_1_everywhere_and_unreadable_input_exit_2() {
    let d = tmpdir("exit");
    let torus = d.join("torus.obj");
    sphereshape::io::write_mesh(&torus, &sphereshape::shapes::torus(12, 8)).unwrap();
    let garbage = write(&d, "garbage.obj", b"not a mesh\n");
    let (blob, sphere) = blob_and_sphere(&d);
    let runs: Vec<(&str, Vec<std::ffi::OsString>)> = vec![
        ("check", args![&torus]),
        ("decimate", args![&torus, "-o", d.join("t1.obj")]),
        ("param", args![&torus, "-o", d.join("t2.obj")]),
        // remesh without a sphere parametrizes the surface itself.
        (
            "remesh",
            args![
                &torus,
                "--level",
                "2",
                "-o",
                d.join("t4.obj"),
                "--sphere-out",
                d.join("t5.obj")
            ],
        ),
        (
            "ablate",
            [
                args![&torus],
                ONE_ABLATION.map(Into::into).to_vec(),
                args!["-o", d.join("t3")],
            ]
            .concat(),
        ),
    ];
    for (sub, args) in &runs {
        let o = run([args![sub], args.clone()].concat());
        let err = String::from_utf8_lossy(&o.stderr);
        // ablate records the failure as a row and exits 2 when every combination failed.
        let want = if *sub == "ablate" { 2 } else { 1 };
        assert_eq!(o.status.code(), Some(want), "{sub}: {err}");
        if *sub != "check" && *sub != "ablate" {
            assert!(err.contains("genus 1"), "{sub}: {err}");
        }
    }
    for t in ["t1.obj", "t2.obj", "t4.obj", "t5.obj", "t4.json"] {
        assert!(!d.join(t).exists(), "{t} written");
    }
    for sub in ["decimate", "param", "remesh"] {
        let level: Vec<std::ffi::OsString> = if sub == "remesh" {
            args!["--level", "2"]
        } else {
            Vec::new()
        };
        let o = run([args![sub, &garbage, "-o", d.join("g.obj")], level].concat());
        assert_eq!(o.status.code(), Some(2), "{sub}");
    }
    // remesh with a sphere that is not a parametrization of the mesh: exit 2 (bad input).
    let o = run(args![
        "remesh",
        &blob,
        &blob,
        "--level",
        "2",
        "-o",
        d.join("r.obj")
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(sphere.is_file());
}

#[test]
fn outputs_and_options_are_checked_before_any_work() {
    let d = tmpdir("early");
    let big = d.join("big.obj");
    // Large enough that a full parametrization takes seconds: every failure below is immediate.
    sphereshape::io::write_mesh(&big, &sphereshape::shapes::bumpy_blob(6)).unwrap();
    let cases: Vec<(Vec<std::ffi::OsString>, &str)> = vec![
        (
            args!["param", &big, "-o", d.join("nodir/x.obj")],
            "does not exist",
        ),
        (
            args!["param", &big, "-o", d.join("x.xyz")],
            "unsupported extension 'xyz'",
        ),
        (args!["param", &big, "-o", d.join("x")], "no file extension"),
        (
            args![
                "param",
                &big,
                "-o",
                d.join("x.obj"),
                "--json",
                d.join("nodir/s.json")
            ],
            "does not exist",
        ),
        (
            args![
                "param",
                &big,
                "-o",
                d.join("x.obj"),
                "--over-relaxation",
                "2.5"
            ],
            "over_relaxation",
        ),
        (
            args![
                "param",
                &big,
                "-o",
                d.join("x.obj"),
                "--max-anisotropy",
                "0.5"
            ],
            "max_anisotropy",
        ),
        (
            args!["decimate", &big, "-o", d.join("nodir/x.obj")],
            "does not exist",
        ),
        (
            args!["remesh", &big, &big, "--level", "3", "-o", d.join("r.xyz")],
            "unsupported extension",
        ),
        (
            args!["distance", &big, &big, "-o", d.join("d.txt")],
            "unsupported extension",
        ),
        (
            args!["render", &big, "-o", d.join("nodir/p.png")],
            "does not exist",
        ),
        (
            args![
                "study",
                &big,
                &big,
                "--local-radius",
                "1.5",
                "-o",
                d.join("st")
            ],
            "local_radius",
        ),
    ];
    for (args, needle) in cases {
        let t = Instant::now();
        let o = run(&args);
        let secs = t.elapsed().as_secs_f64();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
        // Reading the 40k-vertex input is all that may happen before the check fails.
        assert!(
            secs < 1.5,
            "{args:?} took {secs:.2} s: the check came after the work"
        );
    }
    assert!(!d.join("x.obj").exists());
}

#[test]
fn decimate_writes_level_stats_and_record() {
    let d = tmpdir("decimate");
    let input = d.join("k.obj");
    assert!(status(args!["icosphere", "--level", "3", "-o", &input]).success());
    let out = d.join("lod.ply");
    let rec = d.join("rec.json");
    let npy = d.join("rec.npy");
    let st = status(args![
        "decimate",
        &input,
        "--vertices",
        "100",
        "-o",
        &out,
        "--record",
        &rec,
        "--record-npy",
        &npy
    ]);
    assert!(st.success());
    let stats = read_json(&d.join("lod.json"));
    assert_eq!(stats["vertices"], 100);
    assert_eq!(stats["faces"], 196);
    assert_eq!(stats["decimated_to"], 4);
    assert_eq!(stats["collapses"], 642 - 4);
    assert_eq!(stats["vertex_ids"].as_array().unwrap().len(), 100);
    let lod = sphereshape::io::read_mesh(&out).unwrap().mesh;
    assert_eq!(lod.num_vertices(), 100);
    lod.require_genus_zero().unwrap();
    let record: sphereshape::decimate::Record =
        serde_json::from_slice(&std::fs::read(&rec).unwrap()).unwrap();
    let k = sphereshape::io::read_mesh(&input).unwrap().mesh;
    let pm = sphereshape::decimate::ProgressiveMesh::from_record(k, record).unwrap();
    assert_eq!(pm.base_vertices(), 4);
    let (shape, table) = sphereshape::io::read_npy_f64_matrix(&npy).unwrap();
    assert_eq!(shape, vec![638, 4]);
    assert_eq!(table[0] as u32, pm.collapses[0].removed);
}

/// The top-level keys docs/cli.md's table "Stats keys" lists for `command`: the backticked
/// words of its row's third cell outside parentheses (the rule python/tests/test_stats_keys.py
/// checks every other subcommand's row by; `demo` is checked here, where it runs anyway).
pub(crate) fn documented_stats_keys(command: &str) -> Vec<String> {
    let doc = std::fs::read_to_string(crate::common::root().join("docs/cli.md")).unwrap();
    let section = doc
        .split("\n## Stats keys\n")
        .nth(1)
        .and_then(|s| s.split("\n## ").next())
        .expect("docs/cli.md has a section \"Stats keys\"");
    let row = section
        .lines()
        .find(|l| l.starts_with(&format!("| `{command}` |")))
        .unwrap_or_else(|| panic!("docs/cli.md: no stats keys row for {command}"));
    let cell = row.split(" | ").nth(2).expect("three cells");
    let (mut keys, mut depth, mut key, mut quoted) = (Vec::new(), 0, String::new(), false);
    for ch in cell.chars() {
        match (ch, quoted) {
            ('`', false) => quoted = true,
            ('`', true) => {
                quoted = false;
                if depth == 0 {
                    keys.push(std::mem::take(&mut key));
                }
                key.clear();
            }
            (c, true) => key.push(c),
            ('(', false) => depth += 1,
            (')', false) => depth -= 1,
            _ => {}
        }
    }
    keys
}

/// The sorted top-level keys of a stats file (serde_json's map is sorted).
fn top_keys(path: &Path) -> Vec<String> {
    read_json(path)
        .as_object()
        .unwrap()
        .keys()
        .cloned()
        .collect()
}

#[test]
fn elastic_stats_keys_are_the_documented_ones() {
    // docs/cli.md's rows `geodesic`, `geodesic --metric h2`, `mean --metric h2` and `distance`
    // (also under --metric srnf and h2) against the files written, as key sets; the order is
    // python/tests/test_stats_keys.py's. Two level-2 shapes of one connectivity, 3 frames.
    let d = tmpdir("elastic-keys");
    let a = blob(&d);
    let b = d.join("peanut.obj");
    sphereshape::io::write_mesh(&b, &sphereshape::shapes::peanut(2)).unwrap();
    // `absent`: the keys the row lists "with" a flag these runs do not give.
    let check = |row: &str, file: &Path, absent: &[&str]| {
        let mut listed = documented_stats_keys(row);
        listed.retain(|k| !absent.contains(&k.as_str()));
        if !cfg!(target_os = "linux") {
            listed.retain(|k| k != "peak_memory_bytes");
        }
        listed.sort();
        assert_eq!(
            top_keys(file),
            listed,
            "{} vs docs/cli.md's {row}",
            file.display()
        );
    };
    let small = args!["--frames", "3", "--no-reparam"];
    run_ok(args![
        "geodesic",
        &a,
        &b,
        "--frames",
        "3",
        "-o",
        d.join("k")
    ]);
    let no_texture = ["k_level", "texture"];
    check("geodesic", &d.join("k/stats.json"), &no_texture);
    run_ok(
        [
            args!["geodesic", &a, &b, "--metric", "h2", "-o", d.join("h")],
            small.clone(),
        ]
        .concat(),
    );
    check("geodesic --metric h2", &d.join("h/stats.json"), &no_texture);
    let h = read_json(&d.join("h/stats.json"));
    assert_eq!(h["metric"], "h2");
    let (dist, energy) = (
        h["distance"].as_f64().unwrap(),
        h["energy"].as_f64().unwrap(),
    );
    assert_eq!(dist, energy.sqrt());
    run_ok(
        [
            args!["mean", &a, &b, "--metric", "h2", "-o", d.join("m.obj")],
            small.clone(),
        ]
        .concat(),
    );
    check("mean --metric h2", &d.join("m.json"), &["png"]);
    for metric in ["srnf", "h2"] {
        let csv = d.join(format!("{metric}.csv"));
        run_ok(args![
            "distance",
            &a,
            &b,
            "--metric",
            metric,
            "--no-reparam",
            "-o",
            &csv
        ]);
        check("distance", &csv.with_extension("json"), &[]);
    }
    // An options file: the library's names, an unknown one refused with exit 2 naming it.
    let opts = d.join("o.json");
    std::fs::write(
        &opts,
        r#"{"frames": 3, "reparametrize": false, "coefficients": "bend"}"#,
    )
    .unwrap();
    run_ok(args![
        "geodesic",
        &a,
        &b,
        "--metric",
        "h2",
        "--options",
        &opts,
        "-o",
        d.join("o")
    ]);
    let o = read_json(&d.join("o/stats.json"));
    assert_eq!(o["coefficients"]["c1"], 10.0);
    assert_eq!(o["frames"].as_array().unwrap().len(), 3);
    std::fs::write(&opts, r#"{"frame": 3}"#).unwrap();
    let out = run(args![
        "geodesic",
        &a,
        &b,
        "--metric",
        "h2",
        "--options",
        &opts,
        "-o",
        d.join("x")
    ]);
    assert_eq!(out.status.code(), Some(2));
    crate::common::assert_mentions(&String::from_utf8_lossy(&out.stderr), &["frame", "o.json"]);
}

#[test]
fn demo_runs_and_writes_the_teaching_picture() {
    let d = tmpdir("demo");
    let o = run_ok(args!["demo", "--level", "3", "-o", &d]);
    let summary = read_json(&d.join("demo.json"));
    // serde_json's map is sorted: the key sets are compared (the Python test checks the order).
    let keys: Vec<String> = summary.as_object().unwrap().keys().cloned().collect();
    let mut listed = documented_stats_keys("demo");
    listed.sort();
    assert_eq!(keys, listed, "demo.json vs docs/cli.md");
    let shapes = summary["shapes"].as_array().unwrap();
    assert_eq!(shapes.len(), 3);
    assert_eq!(shapes[0]["replay_exact"], true);
    assert_eq!(shapes[0]["param_flips"], 0);
    // The blob at level 3 (642 vertices), parametrized as the chain does (the pure log² energy,
    // `param`'s default): every base rotation (param --seed 0 to 7) converges to
    // a log² energy of 0.065070 to 0.065072, so 0.066 (1.4 % above, 50 times that spread)
    // fails a map that stopped short of the minimum; with the remesh-aware terms (`--remesh-terms on`)
    // the blob's map has 0.066627 to 0.066656, so 0.0655 fails a demo that used them.
    let e = shapes[0]["param_log2_energy"].as_f64().unwrap();
    assert!(e > 0.0650 && e < 0.0655, "{e}");
    assert_eq!(shapes[2]["valid"], false);
    // The later stages ran on the valid shapes: the remesh over K level 4 is within 0.0054 of
    // the blob's size (Hausdorff, relative; the bent peanut's 0.0049), bound 0.0075; the known
    // rotation is recovered to 3e-7° and 4e-6° (the descent stops at steps below 1e-9 rad), so
    // 1e-3° fails an early stop or a wrong candidate long before the documented 0.05°.
    let h = shapes[0]["remesh_hausdorff_rel"].as_f64().unwrap();
    assert!(h < 0.0075, "{h}");
    for s in &shapes[..2] {
        assert!(
            s["align_recovery_error_deg"].as_f64().unwrap() < 1e-3,
            "{s}"
        );
    }
    // The picture: two rows of five labelled panels.
    let file = std::io::BufReader::new(std::fs::File::open(d.join("demo.png")).unwrap());
    let reader = png::Decoder::new(file).read_info().unwrap();
    assert_eq!((reader.info().width, reader.info().height), (1500, 600));
    let stdout = String::from_utf8_lossy(&o.stdout);
    crate::common::assert_mentions(&stdout, &["next:", "docs/"]);
}

#[test]
fn param_writes_sphere_points_stats_phases_and_progress_lines() {
    let d = tmpdir("param");
    let input = blob(&d);
    let out = d.join("blob_sphere.obj");
    let stats_path = d.join("stats.json");
    let o = run_ok(args!["param", &input, "-o", &out, "--json", &stats_path]);
    // stderr is not a terminal here: one line per phase with its time.
    let err = String::from_utf8_lossy(&o.stderr);
    for phase in ["decimation:", "vertex splits:", "final sweeps:"] {
        assert!(err.contains(phase), "{phase} missing from {err}");
    }
    // Every counted phase ends at its total (the final sweeps too when they converge early).
    assert!(assert_phases_complete(&err) >= 3, "{err}");
    let a = sphereshape::io::read_mesh(&input).unwrap().mesh;
    let b = sphereshape::io::read_mesh(&out).unwrap().mesh;
    assert_eq!(a.faces(), b.faces());
    for p in b.positions() {
        assert!((sphereshape::mesh::geometry::norm(*p) - 1.0).abs() < 1e-14);
    }
    let s = read_json(&stats_path);
    assert_keys(
        &s,
        &[
            "energy_name",
            "flatten",
            "energy",
            "levels",
            "time_s",
            "flips",
            "cover_degree",
            "l2_efficiency",
            "energies",
            "mean_angle_distortion",
            "mean_abs_log_area_ratio",
            "max_anisotropy",
            "phases",
            "time_notes",
        ],
    );
    assert_eq!(s["flips"], 0);
    assert_eq!(s["energy_name"], "log2");
    assert_eq!(s["flatten"], "exp");
    // The process's own peak memory (Linux): at least the mesh it read, far below a gigabyte for
    // this fixture (a few thousand vertices).
    if cfg!(target_os = "linux") {
        let peak = s["peak_memory_bytes"].as_u64().expect("peak_memory_bytes");
        let bytes_in = std::fs::metadata(&input).unwrap().len();
        assert!(
            peak > bytes_in && peak < 1 << 30,
            "peak {peak} for {bytes_in} bytes of input"
        );
    }
    // The phases add up to the total up to bookkeeping.
    let phases: f64 = s["phases"]
        .as_object()
        .unwrap()
        .values()
        .map(|v| v.as_f64().unwrap())
        .sum();
    let total = s["time_s"].as_f64().unwrap();
    assert!(
        phases <= total && phases > 0.8 * total,
        "{phases} vs {total}"
    );
    // --quiet: no progress lines.
    let q = run(args!["param", &input, "-o", d.join("quiet.obj"), "--quiet"]);
    assert!(
        q.status.success() && q.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&q.stderr)
    );
    run_fails(
        args!["param", &input, "-o", &out, "--energy", "nope"],
        2,
        "log2",
    );
    // --init refines an existing map (here the log2 map under stretch) and records it.
    let refined = d.join("refined.obj");
    let st = status(args![
        "param", &input, "-o", &refined, "--init", &out, "--energy", "stretch"
    ]);
    assert!(st.success());
    let r = read_json(&d.join("refined.json"));
    assert_eq!(r["flips"], 0);
    assert_eq!(r["init"], out.display().to_string());
    assert_eq!(r["levels"].as_array().unwrap().len(), 1);
    assert!(r["energies"]["stretch"].as_f64() < s["energies"]["stretch"].as_f64());
    // A map of another mesh is refused in one line, nothing written.
    let other = d.join("other.obj");
    sphereshape::io::write_mesh(&other, &sphereshape::shapes::bumpy_blob(1)).unwrap();
    let never = d.join("never.obj");
    let bad = run(args!["param", &input, "-o", &never, "--init", &other]);
    assert_eq!(bad.status.code(), Some(2));
    let err = String::from_utf8_lossy(&bad.stderr);
    let last = err.trim().lines().last().unwrap_or("");
    assert!(
        last.contains("--init") && last.contains("162 vertices against 42"),
        "{err}"
    );
    assert_eq!(
        err.lines().filter(|l| l.contains("error")).count(),
        1,
        "{err}"
    );
    assert!(!never.exists());
}

#[test]
fn shape_space_subcommands_on_a_pose_family() {
    let data = shared_data_or_return!("shape_space_subcommands_on_a_pose_family");
    let d = tmpdir("shape");
    let fam = data.join("family/spot_arap");
    let mut inputs: Vec<PathBuf> = std::fs::read_dir(&fam)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .collect();
    inputs.sort();
    assert_eq!(inputs.len(), 6);
    let csv = d.join("d.csv");
    assert!(crate::common::status(
        [
            args!["distance"],
            crate::common::path_args(&inputs),
            args!["-o", &csv]
        ]
        .concat()
    )
    .success());
    // A header row with the input names, then one labelled row per input.
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header[0], "name");
    let names: Vec<String> = inputs.iter().map(|p| p.display().to_string()).collect();
    assert_eq!(
        &header[1..],
        names.iter().map(String::as_str).collect::<Vec<_>>()
    );
    let mut m: Vec<Vec<f64>> = Vec::new();
    for (i, l) in lines.enumerate() {
        let cells: Vec<&str> = l.split(',').collect();
        assert_eq!(cells[0], names[i]);
        m.push(cells[1..].iter().map(|x| x.parse().unwrap()).collect());
    }
    assert_eq!(m.len(), 6);
    for (i, row) in m.iter().enumerate() {
        assert_eq!(row[i], 0.0);
        for (j, x) in row.iter().enumerate() {
            assert_eq!(*x, m[j][i]);
        }
    }
    let json = read_json(&d.join("d.json"));
    assert_keys(&json, &["inputs", "matrix", "group", "kind"]);
    assert_eq!(json["group"], "o3");
    let rounded: Vec<Vec<f64>> = m
        .iter()
        .map(|r| r.iter().map(|x| (x * 1e4).round() / 1e4).collect())
        .collect();
    insta::assert_json_snapshot!("distance_spot_arap", rounded);

    let mean = d.join("mean.obj");
    assert!(crate::common::status(
        [
            args!["mean"],
            crate::common::path_args(&inputs),
            args!["-o", &mean, "--npy", d.join("mean.npy")]
        ]
        .concat()
    )
    .success());
    let mj = read_json(&d.join("mean.json"));
    assert!(mj["gradient_norm"].as_f64().unwrap() <= 1e-12);
    assert_eq!(mj["distances"].as_array().unwrap().len(), 6);
    assert!(mj.get("iterations").is_some() && mj.get("time_s").is_some());
    let mu = sphereshape::io::read_npy_points(&d.join("mean.npy")).unwrap();
    let norm2: f64 = mu
        .iter()
        .map(|p| p[0] * p[0] + p[1] * p[1] + p[2] * p[2])
        .sum();
    assert!((norm2 - 1.0).abs() < 1e-12);

    assert!(crate::common::status(
        [
            args!["pca"],
            crate::common::path_args(&inputs),
            args!["--modes", "2", "-o", d.join("pca")]
        ]
        .concat()
    )
    .success());
    assert!(d.join("pca/mode1_+2sd.obj").is_file() && d.join("pca/variance.csv").is_file());
    assert!(d.join("pca/stats.json").is_file());
    assert!(status(args![
        "geodesic",
        &inputs[0],
        &inputs[1],
        "--frames",
        "3",
        "-o",
        d.join("geo")
    ])
    .success());
    let g = read_json(&d.join("geo/stats.json"));
    assert!((g["rho"].as_f64().unwrap() - m[0][1]).abs() < 1e-12);
    assert_eq!(g["metric"], "kendall");
    assert_eq!(g["distance"], g["rho"]);
    assert!(g.get("energy").is_none());

    // The H² geodesic both ways: converged, below the straight line's energy, no face
    // collapsing, and the path from B to A is the path from A to B reversed (after the
    // alignment, B's frame is A's turned by the Procrustes rotation, so compare energies,
    // per-step energies and the midpoints' shapes up to that rotation via their distance).
    let h2 = |a: &Path, b: &Path, out: &str| {
        assert!(status(args![
            "geodesic",
            a,
            b,
            "--metric",
            "h2",
            "--frames",
            "5",
            "-o",
            d.join(out)
        ])
        .success());
        read_json(&d.join(out).join("stats.json"))
    };
    let ab = h2(&inputs[0], &inputs[5], "h2ab");
    let ba = h2(&inputs[5], &inputs[0], "h2ba");
    for j in [&ab, &ba] {
        assert_eq!(j["metric"], "h2");
        assert!(j.get("rho").is_none());
        let h = j;
        assert_eq!(h["converged"], true);
        assert!(h["energy"].as_f64().unwrap() < h["linear_energy"].as_f64().unwrap());
        assert!(h["min_face_area"].as_f64().unwrap() > 0.01);
        assert_eq!(h["step_energies"].as_array().unwrap().len(), 4);
        assert!(
            (j["distance"].as_f64().unwrap().powi(2) - h["energy"].as_f64().unwrap()).abs() < 1e-12
        );
    }
    let (eab, eba) = (
        ab["energy"].as_f64().unwrap(),
        ba["energy"].as_f64().unwrap(),
    );
    assert!((eab - eba).abs() < 1e-6 * eab, "{eab} vs {eba}");
    let mid_ab = sphereshape::io::read_npy_points(&d.join("h2ab/frame_002.npy")).unwrap();
    let mid_ba = sphereshape::io::read_npy_points(&d.join("h2ba/frame_002.npy")).unwrap();
    let rho = sphereshape::kendall::distance(
        &mid_ab,
        &mid_ba,
        sphereshape::procrustes::Group::SO3,
        sphereshape::kendall::Kind::Riemannian,
    )
    .unwrap();
    assert!(rho < 1e-3, "the two midpoints differ by ρ = {rho}");

    // SRNF distances: symmetric, zero diagonal, and the H² mean of three shapes.
    let srnf = d.join("srnf.csv");
    assert!(crate::common::status(
        [
            args!["distance", "--metric", "srnf"],
            crate::common::path_args(&inputs),
            args!["-o", &srnf]
        ]
        .concat()
    )
    .success());
    let sj = read_json(&d.join("srnf.json"));
    assert_eq!(sj["metric"], "srnf");
    assert!(sj["kind"].is_null());
    let sm: Vec<Vec<f64>> = serde_json::from_value(sj["matrix"].clone()).unwrap();
    for (i, row) in sm.iter().enumerate() {
        assert_eq!(row[i], 0.0);
        for (j, x) in row.iter().enumerate() {
            assert_eq!(x.to_bits(), sm[j][i].to_bits());
            assert!((0.0..=2.0).contains(x));
        }
    }
    let o = run(args![
        "distance",
        &inputs[0],
        &inputs[1],
        "--metric",
        "srnf",
        "--kind",
        "full",
        "-o",
        d.join("y.csv")
    ]);
    assert_eq!(o.status.code(), Some(2));
    crate::common::assert_mentions(&String::from_utf8_lossy(&o.stderr), &["--kind", "--metric"]);
    assert!(status(args![
        "mean",
        &inputs[0],
        &inputs[1],
        &inputs[5],
        "--metric",
        "h2",
        "--frames",
        "3",
        "-o",
        d.join("h2mean.obj")
    ])
    .success());
    let hm = read_json(&d.join("h2mean.json"));
    assert_eq!(hm["metric"], "h2");
    assert_eq!(hm["step_energies"].as_array().unwrap().len(), 2);
    assert_eq!(hm["distances"].as_array().unwrap().len(), 3);
    assert_eq!(hm["converged"], true);

    // Different connectivity: a clear error that names the remedy.
    let other = data.join("fixtures/spot_low.obj");
    let o = run(args!["distance", &inputs[0], &other, "-o", d.join("x.csv")]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    crate::common::assert_mentions(&err, &["--chain", "spot_low"]);
}

/// `remesh MESH` without a sphere makes the map for the remesh itself: bit for bit the map of
/// `param --remesh-terms on` and the remesh through it, with that map's stats under
/// `parametrization`; the map-only flags are refused beside a given sphere.
#[test]
fn remesh_without_a_sphere_makes_the_remesh_aware_map() {
    let d = tmpdir("remesh-own-map");
    let (input, _) = blob_and_sphere(&d);
    let (out, map) = (d.join("own_k3.obj"), d.join("own_sphere.obj"));
    run_ok(args![
        "remesh",
        &input,
        "--level",
        "3",
        "-o",
        &out,
        "--sphere-out",
        &map
    ]);
    let on = d.join("on_sphere.obj");
    run_ok(args!["param", &input, "--remesh-terms", "on", "-o", &on]);
    let read = |p: &std::path::Path| sphereshape::io::read_mesh(p).unwrap().mesh;
    assert_eq!(read(&map).positions(), read(&on).positions());
    let via = d.join("via_k3.obj");
    run_ok(args!["remesh", &input, &on, "--level", "3", "-o", &via]);
    assert_eq!(read(&out).positions(), read(&via).positions());
    let s = read_json(&d.join("own_k3.json"));
    let t = read_json(&d.join("via_k3.json"));
    for k in ["hausdorff_rel", "below_5deg_percent", "k_vertices"] {
        assert_eq!(s[k], t[k], "{k}");
    }
    let p = &s["parametrization"];
    assert_eq!(p["flips"], 0);
    assert!(p["options"]["remesh"]["sliver_weight"].as_f64().unwrap() > 0.0);
    assert!(s["sphere"].as_str().unwrap().ends_with("own_sphere.obj"));
    assert!(t.get("parametrization").is_none());
    // `--remesh-terms none` gives `param`'s default map.
    let none = d.join("none_sphere.obj");
    run_ok(args![
        "remesh",
        &input,
        "--level",
        "3",
        "-o",
        d.join("none_k3.obj"),
        "--remesh-terms",
        "none",
        "--sphere-out",
        &none
    ]);
    let def = d.join("default_sphere.obj");
    run_ok(args!["param", &input, "-o", &def]);
    assert_eq!(read(&none).positions(), read(&def).positions());
    // With a sphere, the map-only flags are bad usage: exit 2, nothing written.
    let never = d.join("never_k3.obj");
    let o = run(args![
        "remesh",
        &input,
        &on,
        "--level",
        "3",
        "-o",
        &never,
        "--remesh-terms",
        "on"
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("without SPHERE"));
    assert!(!never.exists());
}

#[test]
fn remesh_writes_ordered_points_normals_and_quality_stats() {
    let d = tmpdir("remesh");
    let (input, sphere) = blob_and_sphere(&d);
    let out = d.join("blob_k3.obj");
    let npy = d.join("blob_k3.npy");
    let normals = d.join("blob_k3_normals.npy");
    let o = run_ok(args![
        "remesh",
        &input,
        &sphere,
        "--level",
        "3",
        "-o",
        &out,
        "--npy",
        &npy,
        "--normals",
        &normals
    ]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("Hausdorff"));
    // A good remesh gets no warning.
    assert!(!String::from_utf8_lossy(&o.stderr).contains("warning"));
    let r = sphereshape::io::read_mesh(&out).unwrap().mesh;
    let k = sphereshape::sphere::icosphere(3).unwrap();
    assert_eq!(r.faces(), k.faces());
    let pts = sphereshape::io::read_npy_points(&npy).unwrap();
    assert_eq!(pts.as_slice(), r.positions());
    let nrm = sphereshape::io::read_npy_points(&normals).unwrap();
    assert_eq!(nrm.len(), k.num_vertices());
    for n in &nrm {
        assert!((sphereshape::mesh::geometry::norm(*n) - 1.0).abs() < 1e-12);
    }
    let s = read_json(&d.join("blob_k3.json"));
    assert_keys(
        &s,
        &[
            "hausdorff_rel",
            "rms_rel",
            "time_s",
            "quality",
            "locate",
            "below_5deg_percent",
            "warnings",
        ],
    );
    // The blob's level-3 remesh is 0.3 % of the diagonal from the surface; 2 % is the warning
    // threshold.
    assert!(s["hausdorff_rel"].as_f64().unwrap() < 0.02);
    assert_eq!(s["k_vertices"], 642);
    assert_eq!(s["warnings"].as_array().unwrap().len(), 0);

    // A sphere that is not the input's parametrization (another vertex count): one-line error,
    // exit 2, nothing written.
    let k2 = d.join("k2.obj");
    sphereshape::io::write_mesh(&k2, &sphereshape::sphere::icosphere(1).unwrap()).unwrap();
    let other = d.join("never.obj");
    let o = run(args!["remesh", &input, &k2, "--level", "3", "-o", &other]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("vertices") && err.lines().count() == 1,
        "{err}"
    );
    assert!(!other.exists());
}

#[test]
fn a_poor_remesh_warns_with_a_remedy() {
    // A coarse K over a large surface: level 0 (12 points) cannot follow the bumpy blob, so the
    // Hausdorff distance is far above the 2 % threshold.
    let d = tmpdir("remesh-warn");
    let (input, sphere) = blob_and_sphere(&d);
    run_warns(
        args![
            "remesh",
            &input,
            &sphere,
            "--level",
            "0",
            "-o",
            d.join("k0.obj")
        ],
        "finer K (`--level 6`",
    );
    let s = read_json(&d.join("k0.json"));
    assert!(s["hausdorff_rel"].as_f64().unwrap() >= 0.02);
    assert!(!s["warnings"].as_array().unwrap().is_empty());
}

#[test]
fn ablate_writes_tables_convergence_csv_and_png_plots() {
    let d = tmpdir("ablate");
    let blob = blob(&d);
    // A second mesh with the same stem in another folder: its plot gets a distinct name.
    std::fs::create_dir_all(d.join("other")).unwrap();
    let blob2 = d.join("other").join("blob.obj");
    sphereshape::io::write_mesh(&blob2, &sphereshape::shapes::bumpy_blob(1)).unwrap();
    let out = d.join("out");
    let o = run_ok(args![
        "ablate",
        &blob,
        &blob2,
        "--energies",
        "log2,stretch",
        "--flatten",
        "exp",
        "--guards",
        "50,none",
        "-o",
        &out
    ]);
    crate::common::assert_files(
        &out,
        &[
            "results.csv",
            "results.json",
            "results.md",
            "convergence.csv",
            "stats.json",
        ],
    );
    assert_eq!(read_json(&out.join("stats.json"))["runs"], 8);
    for (f, size) in [
        ("convergence_blob_1.png", (1200, 800)),
        ("convergence_blob_2.png", (1200, 800)),
        ("summary.png", (1000, 700)),
    ] {
        let file = std::io::BufReader::new(std::fs::File::open(out.join(f)).unwrap());
        let reader = png::Decoder::new(file).read_info().unwrap();
        let info = reader.info();
        assert_eq!((info.width, info.height), size, "{f}");
    }
    // Four runs per mesh: a line per combination in two colours (log2, stretch), the
    // unguarded runs dashed in the same colours.
    let file =
        std::io::BufReader::new(std::fs::File::open(out.join("convergence_blob_1.png")).unwrap());
    let mut reader = png::Decoder::new(file).read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    reader.next_frame(&mut buf).unwrap();
    for c in [sphereshape::plot::palette(0), sphereshape::plot::palette(1)] {
        let n = buf.chunks_exact(3).filter(|p| **p == c).count();
        assert!(n > 100, "colour {c:?}: {n} pixels");
    }
    let n = buf
        .chunks_exact(3)
        .filter(|p| **p == sphereshape::plot::palette(2))
        .count();
    assert_eq!(n, 0, "only two colours for two energies");
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("summary.png"), "{stdout}");
}

#[test]
fn align_writes_the_rotated_sphere_and_contract_stats() {
    let d = tmpdir("align");
    let (input, sphere) = blob_and_sphere(&d);
    // B: the same surface with its sphere rotated by 90° about z (s ↦ Rᵀs, R = Rz(90°)).
    let s = sphereshape::io::read_mesh(&sphere).unwrap().mesh;
    let rot: Vec<[f64; 3]> = s.positions().iter().map(|p| [p[1], -p[0], p[2]]).collect();
    let b_sphere = d.join("blob_sphere_rot.obj");
    sphereshape::io::write_mesh(&b_sphere, &s.with_positions(rot).unwrap()).unwrap();
    let out = d.join("aligned.obj");
    let o = run_ok(args![
        "align",
        &input,
        &sphere,
        &input,
        &b_sphere,
        "--level",
        "3",
        "--ground-truth",
        "-o",
        &out
    ]);
    let st = read_json(&d.join("aligned.json"));
    assert_keys(
        &st,
        &[
            "rotation",
            "orthogonal",
            "h",
            "h_identity",
            "candidates",
            "iterations",
            "time_s",
            "ground_truth",
            "ambiguous",
            "competitors",
            "warnings",
        ],
    );
    let r = &st["rotation"];
    // R̂ ≈ Rz(90°): rows (0, −1, 0), (1, 0, 0), (0, 0, 1).
    assert!((r[0][1].as_f64().unwrap() + 1.0).abs() < 1e-6, "{r}");
    assert!((r[1][0].as_f64().unwrap() - 1.0).abs() < 1e-6, "{r}");
    assert!(st["h"].as_f64().unwrap() < 1e-9 * st["h_identity"].as_f64().unwrap());
    assert_eq!(
        st["candidates"].as_array().unwrap().len(),
        sphereshape::align::AlignOptions::default().top
    );
    // The blob has no rotational symmetry: an unambiguous result, no warning.
    assert_eq!(st["ambiguous"], false);
    assert!(!String::from_utf8_lossy(&o.stderr).contains("warning"));
    // The aligned sphere is the original one.
    let aligned = sphereshape::io::read_mesh(&out).unwrap().mesh;
    for (p, q) in aligned.positions().iter().zip(s.positions()) {
        assert!(sphereshape::mesh::geometry::norm(sphereshape::mesh::geometry::sub(*p, *q)) < 1e-7);
    }
    // Bad option: one-line error, exit 2.
    run_fails(
        args![
            "align",
            &input,
            &sphere,
            &input,
            &b_sphere,
            "--level",
            "3",
            "--top",
            "0",
            "-o",
            d.join("never.obj")
        ],
        2,
        "top",
    );
    assert!(!d.join("never.obj").exists());
}

#[test]
fn an_ambiguous_alignment_says_so() {
    // An ellipsoid aligned to itself: the rotations by 180° about its axes match the normal
    // fields exactly as well as the identity.
    let d = tmpdir("align-ambiguous");
    let e = d.join("ellipsoid.obj");
    sphereshape::io::write_mesh(&e, &ellipsoid(3)).unwrap();
    let s = d.join("ellipsoid_sphere.obj");
    assert!(status(args!["param", &e, "-o", &s]).success());
    run_warns(
        args![
            "align",
            &e,
            &s,
            &e,
            &s,
            "--level",
            "3",
            "-o",
            d.join("aligned.obj")
        ],
        "ambiguous",
    );
    let st = read_json(&d.join("aligned.json"));
    assert_eq!(st["ambiguous"], true);
    let c = st["competitors"].as_array().unwrap();
    assert!(!c.is_empty());
    for x in c {
        assert!(x["angle_to_winner_deg"].as_f64().unwrap() > 30.0, "{x}");
    }
}

#[test]
fn ablate_remesh_level_scores_every_result_over_k() {
    let d = tmpdir("ablate-remesh");
    let blob = blob(&d);
    let out = d.join("out");
    run_ok(args![
        "ablate",
        &blob,
        "--energies",
        "log2,conformal",
        "--flatten",
        "exp",
        "--guards",
        "50",
        "--remesh-level",
        "3",
        "-o",
        &out
    ]);
    let csv = std::fs::read_to_string(out.join("results.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (h, a45) = (
        col("remesh_hausdorff_rel"),
        col("remesh_above_45deg_percent"),
    );
    let rows: Vec<Vec<&str>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    assert_eq!(rows.len(), 2);
    for r in &rows {
        let hr: f64 = r[h].parse().unwrap();
        assert!(hr > 0.0 && hr < 0.1, "{hr}");
    }
    // The conformal map keeps K's angles better than the log2 map (it ignores area).
    let pct = |r: &Vec<&str>| r[a45].parse::<f64>().unwrap();
    assert!(pct(&rows[1]) > pct(&rows[0]), "{csv}");
    assert!(out.join("remesh_min_angle_blob.png").is_file());
}

#[test]
fn ablate_remesh_terms_grid_writes_the_pareto_front_with_the_default_marked() {
    let d = tmpdir("ablate-pareto");
    let blob = blob(&d);
    let out = d.join("out");
    run_ok(
        [
            args!["ablate", &blob],
            ONE_ABLATION.map(Into::into).to_vec(),
            args![
                "--remesh-terms",
                "on,none,sliver=0:feature=0",
                "--remesh-level",
                "3",
                "-o",
                &out
            ],
        ]
        .concat(),
    );
    let csv = std::fs::read_to_string(out.join("results.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (t, s5) = (col("remesh_terms"), col("remesh_below_5deg_percent"));
    let rows: Vec<Vec<&str>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    let terms: Vec<&str> = rows.iter().map(|r| r[t]).collect();
    assert_eq!(terms, vec!["on", "none", "feature=0:sliver=0"]);
    for r in &rows {
        let p: f64 = r[s5].parse().unwrap();
        assert!((0.0..=100.0).contains(&p), "{p}");
    }
    // One Pareto section with a table row per front member, the default marked.
    let md = std::fs::read_to_string(out.join("results.md")).unwrap();
    assert_eq!(md.matches("### Pareto front:").count(), 1, "{md}");
    assert!(md.contains("| log2 exp 50 none (default) |"), "{md}");
    let file = std::io::BufReader::new(std::fs::File::open(out.join("pareto_blob.png")).unwrap());
    let reader = png::Decoder::new(file).read_info().unwrap();
    assert_eq!((reader.info().width, reader.info().height), (1600, 650));
    // A bad specification is refused before any work.
    run_fails(
        args![
            "ablate",
            &blob,
            "--remesh-terms",
            "knee=0.5",
            "-o",
            d.join("never")
        ],
        2,
        "sliver_knee",
    );
}

#[test]
fn shape_subcommands_take_raw_meshes_through_the_chain() {
    let d = tmpdir("chain");
    // Two surfaces with different connectivity: only the chain can put them in correspondence.
    let a = d.join("blob.obj");
    let b = d.join("peanut.obj");
    sphereshape::io::write_mesh(&a, &sphereshape::shapes::bumpy_blob(2)).unwrap();
    sphereshape::io::write_mesh(&b, &sphereshape::shapes::peanut(3)).unwrap();
    run_fails(
        args!["distance", &a, &b, "-o", d.join("plain.csv")],
        2,
        "--chain",
    );
    let out = d.join("d.csv");
    run_ok(args![
        "distance",
        &a,
        &b,
        "--chain",
        "3",
        "--chain-dir",
        d.join("chain"),
        "-o",
        &out
    ]);
    let m: Vec<Vec<f64>> = std::fs::read_to_string(&out)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').skip(1).map(|x| x.parse().unwrap()).collect())
        .collect();
    assert_eq!(m[0][0], 0.0);
    assert_eq!(m[0][1], m[1][0]);
    // The blob and the peanut are ρ = 0.2120 apart. Both are nearly symmetric, and the rotations
    // that compete with the chosen alignment give ρ 0.2110 to 0.2123 (the ambiguity warning
    // lists them): any of them is a right answer, a wrong correspondence is not. The bounds are
    // that span widened by three times its width on each side.
    assert!(m[0][1] > 0.2071 && m[0][1] < 0.2162, "{m:?}");
    // Per-input outputs of the chain: remeshes over K level 3 (642 points).
    let r = sphereshape::io::read_mesh(&d.join("chain/peanut_k3.obj"))
        .unwrap()
        .mesh;
    assert_eq!(r.num_vertices(), 642);
    assert!(d.join("chain/blob_aligned_sphere.obj").is_file());
}

#[test]
fn threads_option_gives_identical_outputs() {
    let d = tmpdir("threads");
    let input = blob(&d);
    let mut outs = Vec::new();
    for t in ["1", "2", "3"] {
        let out = d.join(format!("s{t}.obj"));
        assert!(status(args!["param", &input, "-o", &out, "--threads", t, "-q"]).success());
        outs.push(std::fs::read(&out).unwrap());
    }
    assert!(outs[0] == outs[1] && outs[1] == outs[2]);
    let o = run(args![
        "param",
        &input,
        "-o",
        d.join("x.obj"),
        "--threads",
        "0"
    ]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn a_missing_or_unreadable_input_is_named_once_with_exit_2_by_every_command() {
    let d = tmpdir("named-once");
    let (blob, sphere) = blob_and_sphere(&d);
    let cloud = d.join("blob.npy");
    assert!(status(args![
        "remesh",
        &blob,
        &sphere,
        "--level",
        "2",
        "-o",
        d.join("k2.obj"),
        "--npy",
        &cloud
    ])
    .success());
    let garbage = write(&d, "garbage.obj", b"this is not a mesh\n");
    let garbage_npy = write(&d, "garbage.npy", b"\x93NUMPY garbage");
    let two_runs = [
        "--energies",
        "log2",
        "--flatten",
        "exp,chord",
        "--guards",
        "50",
    ];
    // (command, its arguments with BAD in the place of the failing input)
    let commands: Vec<(&str, Vec<&str>)> = vec![
        ("check", vec!["BAD"]),
        ("decimate", vec!["BAD", "-o", "OUT/d.obj"]),
        ("param", vec!["BAD", "-o", "OUT/s.obj"]),
        (
            "remesh",
            vec!["BAD", "SPHERE", "--level", "2", "-o", "OUT/r.obj"],
        ),
        (
            "remesh",
            vec!["BLOB", "BAD", "--level", "2", "-o", "OUT/r.obj"],
        ),
        (
            "align",
            vec![
                "BLOB",
                "SPHERE",
                "BAD",
                "SPHERE",
                "--level",
                "2",
                "-o",
                "OUT/a.obj",
            ],
        ),
        (
            "register",
            vec![
                "BLOB",
                "SPHERE",
                "BLOB",
                "BAD",
                "--level",
                "2",
                "-o",
                "OUT/g.obj",
            ],
        ),
        ("texture", vec!["BAD", "SPHERE", "-o", "OUT/t.obj"]),
        ("render", vec!["BLOB", "BAD", "-o", "OUT/r.png"]),
        ("surface", vec!["BAD", "-o", "OUT/s.obj"]),
        ("distance", vec!["BLOB", "BAD", "-o", "OUT/d.csv"]),
        (
            "distance",
            vec!["BLOB", "BAD", "--chain", "2", "-o", "OUT/d.csv"],
        ),
        ("mean", vec!["BLOB", "BAD", "-o", "OUT/m.obj"]),
        ("pca", vec!["BLOB", "BAD", "--modes", "1", "-o", "OUT/pca"]),
        (
            "geodesic",
            vec!["BLOB", "BAD", "--frames", "3", "-o", "OUT/geo"],
        ),
        (
            "ablate",
            [vec!["BAD"], two_runs.to_vec(), vec!["-o", "OUT/abl"]].concat(),
        ),
    ];
    let mut failures = Vec::new();
    for (case, bad) in [
        ("missing", d.join("missing.obj")),
        ("garbage", garbage.clone()),
    ] {
        for (sub, template) in &commands {
            let out = d.join(format!("out-{case}-{sub}-{}", template.len()));
            std::fs::create_dir_all(&out).unwrap();
            let argv: Vec<std::ffi::OsString> = std::iter::once((*sub).into())
                .chain(template.iter().map(|a| match *a {
                    "BAD" => bad.clone().into_os_string(),
                    "BLOB" => blob.clone().into_os_string(),
                    "SPHERE" => sphere.clone().into_os_string(),
                    a => a.replace("OUT", &out.display().to_string()).into(),
                }))
                .collect();
            let o = run(&argv);
            let err = String::from_utf8_lossy(&o.stderr).into_owned();
            let times = err.matches(&bad.display().to_string()).count();
            if o.status.code() != Some(2) || times != 1 || err.contains("panicked") {
                failures.push(format!(
                    "{case} {sub} {argv:?}: exit {:?}, path {times} times:\n{err}",
                    o.status.code()
                ));
            }
        }
    }
    // Clouds: a missing and a malformed `.npy`.
    for bad in [d.join("missing.npy"), garbage_npy] {
        let o = run(args!["mean", &cloud, &bad, "-o", d.join("m.npy")]);
        let err = String::from_utf8_lossy(&o.stderr).into_owned();
        let times = err.matches(&bad.display().to_string()).count();
        if o.status.code() != Some(2) || times != 1 {
            failures.push(format!(
                "mean {}: exit {:?}, path {times} times:\n{err}",
                bad.display(),
                o.status.code()
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn a_study_names_each_failed_member_once_and_counts_its_stages_to_the_end() {
    let d = tmpdir("study-failed-once");
    let a = blob(&d);
    let b = d.join("peanut.obj");
    sphereshape::io::write_mesh(&b, &sphereshape::shapes::peanut(2)).unwrap();
    let garbage = write(&d, "garbage.obj", b"this is not a mesh\n");
    let missing = d.join("missing.obj");
    let o = run_ok(args![
        "study",
        &a,
        &b,
        &garbage,
        &missing,
        "--level",
        "2",
        "--no-register",
        "--pca-modes",
        "1",
        "-o",
        d.join("st")
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    for bad in [&garbage, &missing] {
        assert_eq!(err.matches(&bad.display().to_string()).count(), 1, "{err}");
    }
    // The stages' counters (param, align, remesh) end at their totals.
    assert!(assert_phases_complete(&err) >= 3, "{err}");
}

/// `param --values`: the map's per-vertex distortion as GIfTI data (read back with the
/// library's reader: the three named arrays, #V each, equal to `param::vertex_distortion` of
/// the written map) and as VTK XML point data; the stats name the file; a values file of
/// another format, or the same file as the output, is refused with exit 2 before any work.
#[test]
fn param_values_writes_the_per_vertex_distortion() {
    let d = tmpdir("param_values");
    let input = blob(&d);
    let out = d.join("s.obj");
    let gii = d.join("s_distortion.func.gii");
    run_ok(args!["param", &input, "-o", &out, "--values", &gii]);
    let stats = read_json(&d.join("s.json"));
    assert_eq!(stats["values"], gii.display().to_string());
    let arrays = sphereshape::io::read_gifti_data(&gii).unwrap();
    let mesh = sphereshape::io::read_mesh(&input).unwrap().mesh;
    let sphere = sphereshape::io::read_mesh(&out).unwrap().mesh;
    let expect = sphereshape::param::vertex_distortion(&mesh, sphere.positions())
        .unwrap()
        .by_name();
    assert_eq!(
        arrays.keys().collect::<Vec<_>>(),
        expect.keys().collect::<Vec<_>>()
    );
    for (k, v) in &expect {
        assert_eq!(v.len(), mesh.num_vertices());
        let got = &arrays[k];
        let err = got
            .iter()
            .zip(v)
            .map(|(a, b)| (a - b).abs() / b.abs().max(1e-3))
            .fold(0.0, f64::max);
        // GIfTI data are float32 unless lossless.
        assert!(err < 1e-6, "{k}: {err}");
    }
    let vtp = d.join("s_distortion.vtp");
    run_ok(args!["param", &input, "-o", &out, "--values", &vtp]);
    let loaded = sphereshape::io::read_mesh(&vtp).unwrap();
    assert_eq!(loaded.mesh.positions(), mesh.positions());
    assert_eq!(
        loaded.vertex_properties["log2_energy"],
        expect["log2_energy"]
    );
    let out2 = d.join("t.obj");
    run_fails(
        args!["param", &input, "-o", &out2, "--values", d.join("v.obj")],
        2,
        "v.obj",
    );
    run_fails(
        args!["param", &input, "-o", &out2, "--values", &out2],
        2,
        "--values",
    );
    assert!(!out2.exists());
}
