//! Names on disk and text writes shared by the pipeline's outputs (the ablation's and the
//! study's files).

use super::PipelineError;
use crate::io::atomic::write_atomic;
use std::io::Write;
use std::path::Path;

/// File-name-safe short name of each mesh path (its stem, non-alphanumerics as `_`), made
/// unique by a numeric suffix when two inputs share a stem.
pub(crate) fn short_names(paths: &[&str]) -> Vec<String> {
    let stems: Vec<String> = paths
        .iter()
        .map(|p| {
            let stem = Path::new(p)
                .file_stem()
                .map_or_else(|| "mesh".into(), |s| s.to_string_lossy().into_owned());
            stem.chars()
                .map(|c| {
                    if c.is_ascii_alphanumeric() || c == '-' {
                        c
                    } else {
                        '_'
                    }
                })
                .collect()
        })
        .collect();
    stems
        .iter()
        .enumerate()
        .map(|(i, s)| {
            if stems.iter().filter(|t| *t == s).count() > 1 {
                format!("{s}_{}", i + 1)
            } else {
                s.clone()
            }
        })
        .collect()
}

/// A group name as a file stem: letters, digits, `-`, `_` and `.` kept, anything else `_`.
pub(crate) fn file_stem(name: &str) -> String {
    let s: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "-_.".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect();
    if s.is_empty() || s.starts_with('.') {
        format!("group{s}")
    } else {
        s
    }
}

/// Writes `text` to `path` atomically.
pub(crate) fn write_text(path: &Path, text: &str) -> Result<(), PipelineError> {
    write_atomic(path, |w| w.write_all(text.as_bytes()))?;
    Ok(())
}
