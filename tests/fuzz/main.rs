//! Fuzzing of every reader inside `cargo test` (bolero's random engine, stable Rust).
//!
//! Per target (see `targets.rs`): first the committed corpus `fixtures/fuzz/<target>/` is
//! replayed (seed files `ok-*` must be accepted; `crash-*`, `alloc-*` and `slow-*` files are
//! inputs that once made a reader panic, hold far more memory than the bound or take far longer
//! than [`MAX_INPUT_TIME`], kept as regressions), then
//! [`ITERATIONS`] random inputs are
//! generated as mutations of the corpus (`mutate.rs`). Every input must give `Ok` or a typed
//! error without a panic within [`MAX_INPUT_TIME`], and the reader may hold at most
//! [`ALLOC_FACTOR`] times the input's size plus [`ALLOC_SLACK`] at once (measured by the
//! tracking allocator of `alloc.rs`).
//!
//! Deeper runs: `BOLERO_RANDOM_ITERATIONS=1000000 cargo test --release --test fuzz`, or the
//! coverage-guided `cargo fuzz` setup of `fuzz/` (see validation/README.md). A failing input
//! is written to `target/fuzz-failures/<target>/`; commit it as `crash-<what>` (a panic),
//! `alloc-<what>` (over the memory bound) or `slow-<what>` (over the time bound) in the corpus
//! once the reader is fixed.

mod alloc;
#[path = "../suite/common.rs"]
mod common;
mod mutate;
mod targets;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

/// Random inputs per target and run (bolero's `BOLERO_RANDOM_ITERATIONS` overrides it):
/// 0.3 to 2 s per target in release on 2 cores, 3 to 10 s in a debug build.
const ITERATIONS: usize = 50_000;

/// Bound on the bytes a reader holds at once, per input byte. What a reader must hold can
/// exceed its input: a triangle takes 12 bytes and a PLY face with a list of one-byte indices
/// yields one triangle per input byte, which with the list's two decoded copies (ply-rs-bw's
/// and the widened one) costs 21 bytes per input byte, the costliest input found
/// (`costliest_inputs_per_byte_stay_within_the_bound` prints each reader's); 32 leaves a
/// margin of 1.5. A header claiming more elements than the file holds would cost thousands.
const ALLOC_FACTOR: usize = 32;

/// Input-independent allocation allowed on top: the fixed buffers of the parsers, the error
/// message, and for `record` and `init_map` the structures of their fixed target mesh (42
/// vertices).
const ALLOC_SLACK: usize = 64 << 10;

fn corpus(target: &str) -> Vec<(PathBuf, Vec<u8>)> {
    let dir = common::root().join("fixtures/fuzz").join(target);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file())
        .collect();
    files.sort();
    assert!(!files.is_empty(), "{}: empty corpus", dir.display());
    files
        .into_iter()
        .map(|p| {
            let bytes = std::fs::read(&p).unwrap();
            (p, bytes)
        })
        .collect()
}

fn failure_path(target: &str, data: &[u8]) -> String {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    data.hash(&mut h);
    common::root()
        .join("target/fuzz-failures")
        .join(target)
        .join(format!("{:016x}", h.finish()))
        .display()
        .to_string()
}

/// Longest time one input may take. Inputs are at most 64 KiB and take microseconds to a few
/// milliseconds (the init_map target refines accepted maps); a reader whose time grows
/// exponentially with some feature of its input takes seconds on a few hundred bytes (an npy
/// header nesting 12 brackets took 10 s). Ten times more in a debug build.
const MAX_INPUT_TIME: std::time::Duration = if cfg!(debug_assertions) {
    std::time::Duration::from_secs(10)
} else {
    std::time::Duration::from_secs(1)
};

/// Largest expansion of a deflate stream (RFC 1951: 258 bytes from a 2-bit code, about 1032 to
/// 1): what the compressed targets' inputs can at most inflate to, per byte.
const DEFLATE_MAX_RATIO: usize = 1032;

/// Bytes the gzip and zlib streams inside `data` inflate to, found independently of the
/// readers: a stream may start at any offset of the raw bytes or of any base64 run (GIfTI's
/// `GZipBase64Binary`, VTK XML's inline and appended blocks), each inflated until it ends or
/// breaks. Overlapping candidates are all counted, so this bounds what the input holds from
/// above.
fn inflated_bytes(data: &[u8]) -> usize {
    let mut total = streams_in(data);
    let is_b64 = |c: &u8| c.is_ascii_alphanumeric() || matches!(c, b'+' | b'/' | b'=');
    let mut i = 0;
    while i < data.len() {
        let run = data[i..].iter().take_while(|c| is_b64(c)).count();
        if run >= 8 {
            use base64::Engine;
            let text = &data[i..i + run];
            // Undecodable tails (a run cut by a mutation) still hide streams: decode the
            // longest prefix of whole quads.
            let whole = &text[..text.len() / 4 * 4];
            if let Ok(bytes) = base64::engine::general_purpose::STANDARD.decode(whole) {
                total += streams_in(&bytes);
            }
        }
        i += run.max(1);
    }
    total
}

/// Inflated bytes of every gzip (1f 8b) or zlib (a valid CMF/FLG pair) stream start in `b`.
fn streams_in(b: &[u8]) -> usize {
    use std::io::Read;
    let cap = (DEFLATE_MAX_RATIO * b.len()) as u64;
    let mut total = 0;
    for i in 0..b.len().saturating_sub(1) {
        let (c, f) = (b[i], b[i + 1]);
        let gzip = c == 0x1f && f == 0x8b;
        let zlib = c & 0x0f == 8 && (u16::from(c) << 8 | u16::from(f)) % 31 == 0 && f & 0x20 == 0;
        if !(gzip || zlib) {
            continue;
        }
        let mut reader: Box<dyn Read> = if gzip {
            Box::new(flate2::read::MultiGzDecoder::new(&b[i..]).take(cap))
        } else {
            Box::new(flate2::read::ZlibDecoder::new(&b[i..]).take(cap))
        };
        let mut chunk = [0u8; 1 << 14];
        while let Ok(n) = reader.read(&mut chunk) {
            if n == 0 {
                break;
            }
            total += n;
        }
    }
    total
}

/// Bytes a DEFLATE decoder holds however short its stream: miniz_oxide's 32 KiB window, its
/// Huffman tables and flate2's gzip and zlib wrappers, measured once by the same allocator
/// (one decoder of each kind on a stream that breaks after its header). A compressed target's
/// reader may hold this on top of its bounds: the decoder's state does not grow with the
/// input, but it alone exceeds [`ALLOC_SLACK`]'s share.
fn inflate_state() -> usize {
    static STATE: std::sync::OnceLock<usize> = std::sync::OnceLock::new();
    *STATE.get_or_init(|| {
        use std::io::Read;
        let (_, peak) = alloc::measure(&[], usize::MAX, "", || {
            let mut out = Vec::new();
            let gz: &[u8] = &[0x1f, 0x8b, 8, 0, 0, 0, 0, 0, 0, 0xff, 0x05];
            let _ = flate2::bufread::MultiGzDecoder::new(gz).read_to_end(&mut out);
            let zlib: &[u8] = &[0x78, 0x9c, 0x05];
            let _ = flate2::bufread::ZlibDecoder::new(zlib).read_to_end(&mut out);
        });
        peak
    })
}

/// Runs one input under the allocation and time bounds; returns the outcome and the peak bytes
/// held. A panic or a breach saves the input under `target/fuzz-failures/` first. A reader of
/// a compressed format may also hold one decoder's state ([`inflate_state`]) and
/// [`ALLOC_FACTOR`] bytes per byte its streams inflate to
/// ([`inflated_bytes`], counted only when the plain bound is exceeded).
fn run_one(target: &str, data: &[u8]) -> (Result<(), String>, usize) {
    let compressed = targets::COMPRESSED.contains(&target);
    let plain =
        ALLOC_FACTOR * data.len() + ALLOC_SLACK + if compressed { inflate_state() } else { 0 };
    let limit = if compressed {
        plain + ALLOC_FACTOR * DEFLATE_MAX_RATIO * data.len()
    } else {
        plain
    };
    let save_to = failure_path(target, data);
    let start = std::time::Instant::now();
    let result = std::panic::catch_unwind(|| {
        alloc::measure(data, limit, &save_to, || targets::run(target, data))
    });
    let elapsed = start.elapsed();
    if elapsed > MAX_INPUT_TIME {
        let _ = std::fs::create_dir_all(Path::new(&save_to).parent().unwrap());
        let _ = std::fs::write(&save_to, data);
        panic!("{target}: one input took {elapsed:?}; input saved to {save_to}");
    }
    match result {
        Ok((outcome, peak)) => {
            let limit = if peak > plain && compressed {
                plain + ALLOC_FACTOR * inflated_bytes(data)
            } else {
                plain
            };
            if peak > limit {
                let _ = std::fs::create_dir_all(Path::new(&save_to).parent().unwrap());
                let _ = std::fs::write(&save_to, data);
            }
            assert!(
                peak <= limit,
                "{target}: the reader held {peak} bytes for a {}-byte input (limit {limit}); \
                 input saved to {save_to}",
                data.len()
            );
            (outcome, peak)
        }
        Err(panic) => {
            let _ = std::fs::create_dir_all(Path::new(&save_to).parent().unwrap());
            let _ = std::fs::write(&save_to, data);
            eprintln!("{target}: panic; input saved to {save_to}");
            std::panic::resume_unwind(panic)
        }
    }
}

fn fuzz(target: &str) {
    let files = corpus(target);
    let mut seeds_ok = 0;
    for (path, bytes) in &files {
        let name = path.file_name().unwrap().to_string_lossy();
        let (outcome, _) = run_one(target, bytes);
        if name.starts_with("ok-") {
            assert!(outcome.is_ok(), "{}: {outcome:?}", path.display());
            seeds_ok += 1;
        }
    }
    assert!(seeds_ok > 0, "{target}: no ok-* seed in the corpus");

    let seeds: Vec<Vec<u8>> = files.into_iter().map(|(_, b)| b).collect();
    let runs = AtomicUsize::new(0);
    let accepted = AtomicUsize::new(0);
    // Largest peak of any input, and largest peak/len (in hundredths) over inputs of at least
    // 2 KiB, where the fixed overhead no longer dominates; that input is kept for inspection.
    let (max_peak, max_ratio) = (AtomicUsize::new(0), AtomicUsize::new(0));
    bolero::check!()
        .with_generator(mutate::Plan::generator())
        .with_iterations(ITERATIONS)
        // Shrinking replays variants of a failing plan; an input whose time explodes would
        // keep it going for long, and the first failing input is saved before it starts.
        .with_shrink_time(std::time::Duration::from_secs(30))
        .for_each(|plan| {
            let data = plan.apply(&seeds);
            let (outcome, peak) = run_one(target, &data);
            runs.fetch_add(1, Ordering::Relaxed);
            if outcome.is_ok() {
                accepted.fetch_add(1, Ordering::Relaxed);
            }
            max_peak.fetch_max(peak, Ordering::Relaxed);
            if data.len() >= 2048 {
                let ratio = 100 * peak / data.len();
                if max_ratio.fetch_max(ratio, Ordering::Relaxed) < ratio {
                    let p = common::root().join("target/fuzz-largest").join(target);
                    let _ = std::fs::create_dir_all(p.parent().unwrap());
                    let _ = std::fs::write(p, &data);
                }
            }
        });
    let runs = runs.into_inner();
    if targets::COMPRESSED.contains(&target) {
        eprintln!(
            "fuzz {target}: one decoder's state: {} bytes",
            inflate_state()
        );
    }
    eprintln!(
        "fuzz {target}: {} corpus files, {runs} random inputs, {} accepted; peak held: max \
         {} bytes, max {:.2} bytes per input byte (inputs >= 2 KiB)",
        seeds.len(),
        accepted.into_inner(),
        max_peak.into_inner(),
        max_ratio.into_inner() as f64 / 100.0
    );
    let expected = std::env::var("BOLERO_RANDOM_ITERATIONS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(ITERATIONS);
    assert!(
        runs >= expected,
        "{target}: {runs} random inputs, {expected} asked"
    );
}

macro_rules! fuzz_tests {
    ($($name:ident => $target:literal),* $(,)?) => {
        $(
            #[test]
            fn $name() {
                fuzz($target);
            }
        )*

        #[test]
        fn every_target_has_a_test() {
            let tested = [$($target),*];
            assert_eq!(tested.as_slice(), targets::TARGETS);
        }
    };
}

fuzz_tests! {
    obj => "obj",
    ply_ascii => "ply_ascii",
    ply_binary => "ply_binary",
    off => "off",
    stl_ascii => "stl_ascii",
    stl_binary => "stl_binary",
    npy_points => "npy_points",
    npy_faces => "npy_faces",
    npy_matrix => "npy_matrix",
    record => "record",
    init_map => "init_map",
    gifti => "gifti",
    vtk => "vtk",
    vtp => "vtp",
    nifti => "nifti",
    nrrd => "nrrd",
    metaimage => "metaimage",
}

/// Replays every input saved under `target/fuzz-failures/<target>/` and prints what each
/// gives (the reader's outcome, or the panic's message), without the allocation and time
/// bounds: `cargo test --release --test fuzz -- --ignored replay_failures --nocapture`.
#[test]
#[ignore]
fn replay_failures() {
    let dir = common::root().join("target/fuzz-failures");
    for target in targets::TARGETS {
        let Ok(entries) = std::fs::read_dir(dir.join(target)) else {
            continue;
        };
        let mut files: Vec<PathBuf> = entries.map(|e| e.unwrap().path()).collect();
        files.sort();
        for path in files {
            let data = std::fs::read(&path).unwrap();
            eprintln!("{target} {}:", path.display());
            let outcome = std::panic::catch_unwind(|| targets::run(target, &data));
            let said = match outcome {
                Ok(Ok(())) => "accepted".to_string(),
                Ok(Err(e)) => format!("refused: {e}"),
                Err(p) => format!(
                    "PANIC: {}",
                    p.downcast_ref::<String>()
                        .map(String::as_str)
                        .or_else(|| p.downcast_ref::<&str>().copied())
                        .unwrap_or("(no message)")
                ),
            };
            println!("{target} {}: {said}", path.display());
        }
    }
}

/// Rewrites the corpus seeds (`ok-*` and `fixture-*`) of `fixtures/fuzz/` from `fixtures/io` and
/// the generated meshes; the `crash-*`, `alloc-*` and `slow-*` regressions are left alone.
/// `cargo test --release --test fuzz -- --ignored write_seed_corpus`
#[test]
#[ignore]
fn write_seed_corpus() {
    targets::write_seed_corpus(
        &common::root().join("fixtures/io"),
        &common::root().join("fixtures/fuzz"),
    );
}

/// A PLY header: `format` line, then `body` (element and property lines), then `end_header`.
fn ply_header(format: &str, body: &str) -> Vec<u8> {
    format!("ply\nformat {format} 1.0\n{body}end_header\n").into_bytes()
}

/// A vertex element of one float point (header lines).
const ONE_VERTEX: &str = "element vertex 1\nproperty float x\nproperty float y\nproperty float z\n";

/// Inputs built to cost the most memory per byte in each reader (long polygon lines, forward
/// references, many tiny elements, repeated corners, lists as long as the file allows); each
/// must stay within the bound, which these ratios justify (printed).
/// `a` followed by `b`.
fn cat(mut a: Vec<u8>, b: &[u8]) -> Vec<u8> {
    a.extend_from_slice(b);
    a
}

#[test]
fn costliest_inputs_per_byte_stay_within_the_bound() {
    let n = 30_000;
    let tiny = format!("element tiny {n}\nproperty uchar v\n");
    let nothing = format!("element nothing {n}\n");
    let face_list = "element face 1\nproperty list int int vertex_indices\n";
    let uchar_list = "element face 1\nproperty list uint uchar vertex_indices\n";
    let ascii_points = format!(
        "element vertex {}\nproperty uchar x\nproperty uchar y\nproperty uchar z\n",
        n / 6
    );
    let facet = "facet normal 0 0 0\nouter loop\nvertex 1 2 3\nvertex 2 3 4\nvertex 5 6 7\n\
                 endloop\nendfacet\n";
    let mut long_uchar_list = cat(
        ply_header("binary_little_endian", &format!("{ONE_VERTEX}{uchar_list}")),
        &[0u8; 12],
    );
    long_uchar_list.extend_from_slice(&(n as u32).to_le_bytes());
    long_uchar_list.extend(std::iter::repeat_n(0u8, n));
    let cases: Vec<(&str, &str, Vec<u8>)> = vec![
        (
            "obj",
            "forward references",
            format!("f {}\n", "9 ".repeat(n)).into_bytes(),
        ),
        (
            "obj",
            "one long polygon",
            format!("v 0 0 0\nv 1 0 0\nv 0 1 0\nf {}\n", "1 ".repeat(n)).into_bytes(),
        ),
        (
            "obj",
            "short vertices",
            "v 0 0 0\n".repeat(n / 4).into_bytes(),
        ),
        (
            "off",
            "short faces",
            format!(
                "OFF\n3 {} 0\n0 0 0\n1 0 0\n0 1 0\n{}",
                n / 8,
                "3 0 1 2\n".repeat(n / 8)
            )
            .into_bytes(),
        ),
        (
            "ply_ascii",
            "empty elements",
            cat(
                ply_header("ascii", &format!("{ONE_VERTEX}{nothing}")),
                format!("0 0 0\n{}", "\n".repeat(n)).as_bytes(),
            ),
        ),
        (
            "ply_ascii",
            "three-byte vertices",
            cat(
                ply_header("ascii", &ascii_points),
                "0 0 0\n".repeat(n / 6).as_bytes(),
            ),
        ),
        (
            "ply_ascii",
            "long face list",
            cat(
                ply_header("ascii", &format!("{ONE_VERTEX}{face_list}")),
                format!("0 0 0\n{n} {}", "0 ".repeat(n)).as_bytes(),
            ),
        ),
        (
            "stl_ascii",
            "short vertex lines",
            format!("solid s\n{}endsolid s\n", facet.repeat(n / 100)).into_bytes(),
        ),
        (
            "ply_binary",
            "byte-sized elements",
            cat(
                cat(
                    ply_header("binary_little_endian", &format!("{ONE_VERTEX}{tiny}")),
                    &[0u8; 12],
                ),
                &vec![0u8; n],
            ),
        ),
        ("ply_binary", "long uchar list", long_uchar_list),
    ];
    let mut over = Vec::new();
    for (target, what, data) in &cases {
        let (outcome, peak) = alloc::measure(data, usize::MAX, "", || targets::run(target, data));
        let ratio = peak as f64 / data.len() as f64;
        eprintln!(
            "{target} {what}: {} bytes, peak {peak} ({ratio:.2} per byte), {}",
            data.len(),
            if outcome.is_ok() {
                "accepted"
            } else {
                "refused"
            }
        );
        if peak > ALLOC_FACTOR * data.len() + ALLOC_SLACK {
            over.push(format!("{target} {what}: {ratio:.2} per byte"));
        }
    }
    assert!(over.is_empty(), "{over:?}");
}

/// Headers that announce billions of elements (PLY ascii and binary, binary STL, `.npy`) are
/// refused before anything is allocated for them.
#[test]
fn headers_announcing_billions_of_elements_are_refused_before_allocation() {
    let big = 4_000_000_000u64;
    let mut stl = vec![0u8; 80];
    stl.extend_from_slice(&u32::MAX.to_le_bytes());
    stl.extend_from_slice(&[0u8; 50]);
    let cases: Vec<(&str, Vec<u8>)> = vec![
        (
            "ply_ascii",
            cat(
                ply_header("ascii", &format!("element vertex {big}\nproperty float x\nproperty float y\nproperty float z\n")),
                b"0 0 0\n",
            ),
        ),
        (
            "ply_binary",
            cat(
                ply_header("binary_little_endian", &format!("element vertex {big}\nproperty float x\nproperty float y\nproperty float z\n")),
                &[0u8; 12],
            ),
        ),
        ("stl_binary", stl),
        (
            "npy_points",
            common::npy_bytes("<f8", false, &format!("({big}, 3)"), &[0u8; 24]),
        ),
        (
            "npy_faces",
            common::npy_bytes("<i8", false, &format!("({big}, 3)"), &[0u8; 24]),
        ),
        (
            "npy_matrix",
            common::npy_bytes("<f4", true, &format!("({big}, {big}, {big})"), &[0u8; 24]),
        ),
    ];
    for (target, data) in &cases {
        let (outcome, peak) = run_one(target, data);
        assert!(outcome.is_err(), "{target}: accepted");
        // Parsing the header and writing the message only (no buffer for the elements).
        assert!(
            peak < 32 << 10,
            "{target}: {peak} bytes held for a refused header"
        );
        eprintln!(
            "{target}: refused holding {peak} bytes: {}",
            outcome.unwrap_err()
        );
    }
}
