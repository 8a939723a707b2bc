//! cargo-fuzz target `metaimage` (see tests/fuzz/targets.rs).
#![no_main]

#[path = "../../tests/fuzz/targets.rs"]
mod targets;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = targets::run("metaimage", data);
});
