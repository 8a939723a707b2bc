//! Helpers shared by the integration tests: locating `../shared/data` and the Python reference
//! outputs, skipping *loudly* when they are absent.
#![allow(dead_code)]

use std::path::PathBuf;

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
