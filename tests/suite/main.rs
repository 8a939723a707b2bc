//! The integration tests, as one test binary: one compilation and one link against the
//! library instead of one per file. Each file is a module named as the file; run one with
//! `cargo test --release --test suite MODULE::` (e.g. `cargo test --release --test suite param::`).
//! The fuzzing (tests/fuzz) stays its own binary, because it installs a counting allocator.

#[macro_use]
mod common;
mod align;
mod check_inputs;
mod cli;
mod clouds;
mod decimation;
mod elastic;
mod io_formats;
mod kendall;
mod options;
mod param;
mod pictures;
mod plot;
mod progress;
mod properties;
mod reference_check;
mod register;
mod remesh;
mod render;
mod snapshots;
mod stats;
mod study;
mod surface;
mod texture;
mod wording;
