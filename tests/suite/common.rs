//! Helpers shared by the integration tests: locating `../shared/data` and the Python reference
//! outputs, skipping *loudly* when they are absent.
#![allow(dead_code)]

use std::path::PathBuf;

#[path = "file_bytes.rs"]
mod file_bytes;
pub use file_bytes::{nifti_u8, npy_bytes};

/// The repository root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `../shared/data`, or `None` after printing a SKIPPED line. With `SPHERESHAPE_REQUIRE_DATA=1`
/// (set by `.ci/run`) a missing folder fails the test instead, so CI can never pass silently.
pub fn shared_data(test: &str) -> Option<PathBuf> {
    let p = root().join("../shared/data");
    if p.join("MANIFEST.md").is_file() {
        return Some(p);
    }
    if std::env::var("SPHERESHAPE_REQUIRE_DATA").as_deref() == Ok("1") {
        panic!(
            "{test}: ../shared/data is required (SPHERESHAPE_REQUIRE_DATA=1) but not found at {}",
            p.display()
        );
    }
    eprintln!(
        "SKIPPED {test}: ../shared/data not found at {}",
        p.display()
    );
    None
}

/// A file written by the Python reference scripts under `validation/out/`, or `None` after a
/// SKIPPED line; with `SPHERESHAPE_REQUIRE_REFERENCE=1` a missing file fails the test.
pub fn reference_file(test: &str, name: &str) -> Option<PathBuf> {
    let p = root().join("validation/out").join(name);
    if p.is_file() {
        return Some(p);
    }
    if std::env::var("SPHERESHAPE_REQUIRE_REFERENCE").as_deref() == Ok("1") {
        panic!("{test}: reference output {} is required (SPHERESHAPE_REQUIRE_REFERENCE=1) but missing; run the validation scripts first", p.display());
    }
    eprintln!(
        "SKIPPED {test}: {} not found (run validation/check_reference.py)",
        p.display()
    );
    None
}

/// Every `.obj` below `dir`, sorted by path.
pub fn all_obj(dir: &std::path::Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        if let Ok(rd) = std::fs::read_dir(&d) {
            for e in rd.flatten() {
                let p = e.path();
                if p.is_dir() {
                    stack.push(p);
                } else if p.extension().is_some_and(|x| x == "obj") {
                    out.push(p);
                }
            }
        }
    }
    out.sort();
    out
}

/// Rounds to `digits` significant digits, for snapshots that must not depend on the last bits.
pub fn round_sig(x: f64, digits: i32) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    let e = x.abs().log10().floor() as i32;
    let f = 10f64.powi(digits - 1 - e);
    (x * f).round() / f
}

/// The `sphereshape` binary built for these tests.
pub fn bin() -> std::process::Command {
    std::process::Command::new(env!("CARGO_BIN_EXE_sphereshape"))
}

/// A fresh, empty temporary folder for one test: `sphereshape-<suite>-<pid>-<name>` (left in
/// place after the run for inspection; cleared when it already exists).
pub fn tmpdir(suite: &str, name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sphereshape-{suite}-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Reads a JSON file written by the binary.
pub fn read_json(path: &std::path::Path) -> serde_json::Value {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_slice(&bytes).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// An argument list of strings and paths for [`bin`]: `args!["param", &input, "-o", dir.join("x.obj")]`
/// is a `Vec<OsString>`.
#[macro_export]
macro_rules! args {
    ($($a:expr),* $(,)?) => {
        vec![$(::std::ffi::OsString::from($a)),*]
    };
}

/// Runs the binary with `args` and returns its output (status, stdout, stderr).
pub fn run<S: AsRef<std::ffi::OsStr>>(args: impl IntoIterator<Item = S>) -> std::process::Output {
    bin().args(args).output().unwrap()
}

/// Runs the binary with `args` and returns its exit status (output shown as the test's own).
pub fn status<S: AsRef<std::ffi::OsStr>>(
    args: impl IntoIterator<Item = S>,
) -> std::process::ExitStatus {
    bin().args(args).status().unwrap()
}

/// `paths` as arguments, to splice a list of inputs into an [`args!`] list:
/// `[args!["mean"], path_args(&inputs), args!["-o", &out]].concat()`.
pub fn path_args<P: AsRef<std::ffi::OsStr>>(paths: &[P]) -> Vec<std::ffi::OsString> {
    paths.iter().map(|p| p.as_ref().to_os_string()).collect()
}

/// The faces of the octahedron over the vertices ±x, ±y, ±z (in that order: +x, −x, +y, −y, +z,
/// −z), outward-oriented.
pub const OCTAHEDRON_FACES: [[u32; 3]; 8] = [
    [0, 2, 4],
    [2, 1, 4],
    [1, 3, 4],
    [3, 0, 4],
    [2, 0, 5],
    [1, 2, 5],
    [3, 1, 5],
    [0, 3, 5],
];

/// Asserts that every one of `files` (relative to `dir`) is a file.
pub fn assert_files(dir: &std::path::Path, files: &[&str]) {
    for f in files {
        assert!(
            dir.join(f).is_file(),
            "{} is not a file",
            dir.join(f).display()
        );
    }
}

/// `surf` at its default parametrization's sphere points (the same faces).
pub fn default_sphere(surf: &sphereshape::mesh::Mesh) -> sphereshape::mesh::Mesh {
    let p = sphereshape::param::parametrize(
        surf,
        &sphereshape::param::ParamOptions::default(),
        &sphereshape::progress::Silent,
    )
    .unwrap();
    surf.with_positions(p.sphere).unwrap()
}

/// The octahedron with vertices ±x, ±y, ±z (in that order) and [`OCTAHEDRON_FACES`]: one face
/// per octant, of normal `(sx, sy, sz)/2` for the octant of signs `(sx, sy, sz)`.
pub fn octahedron() -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
    let p = vec![
        [1.0, 0.0, 0.0],
        [-1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, -1.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.0, 0.0, -1.0],
    ];
    (p, OCTAHEDRON_FACES.to_vec())
}

/// `../shared/data` for the test `$test`, or `return` from it after [`shared_data`]'s SKIPPED
/// line: `let data = shared_data_or_return!("my_test");`.
#[macro_export]
macro_rules! shared_data_or_return {
    ($test:expr) => {
        match $crate::common::shared_data($test) {
            Some(data) => data,
            None => return,
        }
    };
}

/// Small registration options for generated shapes (seconds in the test profile): alignment
/// and sampling at icosphere level 3, 30 Laplace–Beltrami eigenpairs, the rest default.
pub fn small_register_options() -> sphereshape::register::RegisterOptions {
    sphereshape::register::RegisterOptions {
        align: sphereshape::align::AlignOptions {
            level: 3,
            ..Default::default()
        },
        sample_level: 3,
        eigenpairs: 30,
        ..Default::default()
    }
}

/// What the binary wrote on stderr, as text.
pub fn stderr(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Runs the binary with `args`, asserts that it succeeded (showing its stderr when not) and
/// returns its output.
pub fn run_ok<S: AsRef<std::ffi::OsStr>>(
    args: impl IntoIterator<Item = S>,
) -> std::process::Output {
    let o = run(args);
    assert!(o.status.success(), "{}", stderr(&o));
    o
}

/// Runs the binary with `args`, asserts that it exited with `code` and that its stderr mentions
/// `mention`, and returns its output.
pub fn run_fails<S: AsRef<std::ffi::OsStr>>(
    args: impl IntoIterator<Item = S>,
    code: i32,
    mention: &str,
) -> std::process::Output {
    let o = run(args);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(code), "{err}");
    assert!(err.contains(mention), "`{mention}` not in: {err}");
    o
}

/// Asserts that the JSON object `v` has every key of `keys`.
pub fn assert_keys(v: &serde_json::Value, keys: &[&str]) {
    for key in keys {
        assert!(v.get(key).is_some(), "missing key {key} in {v}");
    }
}

/// The `ablate` options of a single combination: the log2 energy, exp flattening, guard 50.
pub const ONE_ABLATION: [&str; 6] = ["--energies", "log2", "--flatten", "exp", "--guards", "50"];

/// Asserts that `text` mentions every one of `words`.
pub fn assert_mentions(text: &str, words: &[&str]) {
    for w in words {
        assert!(text.contains(w), "`{w}` not in: {text}");
    }
}

/// Runs the binary with `args`, asserts that it succeeded with a warning about `about` on stderr,
/// and returns its output.
pub fn run_warns<S: AsRef<std::ffi::OsStr>>(
    args: impl IntoIterator<Item = S>,
    about: &str,
) -> std::process::Output {
    let o = run_ok(args);
    assert_mentions(&stderr(&o), &["warning", about]);
    o
}
