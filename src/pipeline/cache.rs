//! The on-disk cache of a study: one entry per (input content, stage options) key, written
//! atomically, so rerunning a study reuses every stage whose inputs did not change, changing one
//! input recomputes what depends on it only, and an interrupted study resumes where it stopped.
//!
//! A key is the SHA-256 of the stage's name, the crate version and a schema number (a cached
//! result of another version of the code is never reused), and the stage's inputs: the content
//! hash of the input file, the keys of the stages it depends on, and the stage options as JSON
//! (serde's output is deterministic: struct fields in declaration order, floats in their
//! shortest round-trip form). Entries are plain files under `DIR/cache/<stage>/<key>.<ext>`.

use crate::io::atomic::write_atomic;
use crate::io::IoError;
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};

/// Bumped whenever the layout or meaning of a cached entry changes.
const SCHEMA: u32 = 1;

/// A cache key: 64 lowercase hex digits.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize)]
pub struct Key(pub String);

/// The SHA-256 of a file's bytes, as hex.
pub fn file_hash(path: &Path) -> Result<String, IoError> {
    let bytes = std::fs::read(path).map_err(|e| IoError::Io {
        path: path.to_path_buf(),
        error: e,
    })?;
    Ok(hex(&Sha256::digest(&bytes)))
}

fn hex(b: &[u8]) -> String {
    b.iter().map(|x| format!("{x:02x}")).collect()
}

/// The key of `stage` over `parts` (content hashes, other keys, options JSON), in order.
pub fn key(stage: &str, parts: &[&str]) -> Key {
    let mut h = Sha256::new();
    h.update(format!(
        "sphereshape {} cache schema {SCHEMA} stage {stage}",
        env!("CARGO_PKG_VERSION")
    ));
    for p in parts {
        // Length-prefixed so that no two part lists hash alike.
        h.update((p.len() as u64).to_le_bytes());
        h.update(p.as_bytes());
    }
    Key(hex(&h.finalize()))
}

/// A study's cache folder.
#[derive(Debug, Clone)]
pub struct Cache {
    root: PathBuf,
}

impl Cache {
    /// The cache under `root` (created on the first write).
    pub fn new(root: impl Into<PathBuf>) -> Self {
        Cache { root: root.into() }
    }

    /// The path of an entry.
    pub fn path(&self, stage: &str, key: &Key, ext: &str) -> PathBuf {
        self.root.join(stage).join(format!("{}.{ext}", key.0))
    }

    /// The entry's bytes, if present.
    pub fn get(&self, stage: &str, key: &Key, ext: &str) -> Option<Vec<u8>> {
        std::fs::read(self.path(stage, key, ext)).ok()
    }

    /// Stores an entry atomically (a reader or an interrupted run never sees half of it).
    pub fn put(&self, stage: &str, key: &Key, ext: &str, bytes: &[u8]) -> Result<(), IoError> {
        let p = self.path(stage, key, ext);
        if let Some(d) = p.parent() {
            std::fs::create_dir_all(d).map_err(|e| IoError::Io {
                path: d.to_path_buf(),
                error: e,
            })?;
        }
        write_atomic(&p, |w| std::io::Write::write_all(w, bytes))
    }
}

/// `#points by 3` points as little-endian f64 bytes (the cache's own compact format: exact).
pub fn points_to_bytes(p: &[[f64; 3]]) -> Vec<u8> {
    p.iter().flatten().flat_map(|x| x.to_le_bytes()).collect()
}

/// The inverse of [`points_to_bytes`]; `None` for a length that is not a whole number of
/// points (a damaged entry, recomputed by the caller).
pub fn points_from_bytes(b: &[u8]) -> Option<Vec<[f64; 3]>> {
    if !b.len().is_multiple_of(24) {
        return None;
    }
    Some(
        b.chunks_exact(24)
            .map(|c| {
                let f =
                    |i: usize| f64::from_le_bytes(c[8 * i..8 * i + 8].try_into().unwrap_or([0; 8]));
                [f(0), f(1), f(2)]
            })
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_depend_on_every_part_and_its_boundaries() {
        let a = key("param", &["ab", "c"]);
        assert_eq!(a, key("param", &["ab", "c"]));
        assert_ne!(a, key("param", &["a", "bc"]));
        assert_ne!(a, key("align", &["ab", "c"]));
        assert_eq!(a.0.len(), 64);
    }

    #[test]
    fn floats_round_trip_through_json_exactly() {
        // The cached rotations are JSON and a rotation's JSON is part of the remesh key: a
        // parse that is one ulp off would miss the cache and change the results.
        let mut x = 0.123_456_789_012_345_67_f64;
        for _ in 0..10_000 {
            x = (x * 7.3 + 0.1).fract() * 2.0 - 1.0;
            let back: f64 = serde_json::from_str(&serde_json::to_string(&x).unwrap()).unwrap();
            assert_eq!(back.to_bits(), x.to_bits(), "{x:?}");
        }
    }

    #[test]
    fn points_round_trip_exactly() {
        let p = vec![[0.1, -2.5e-300, f64::MAX], [1.0, 2.0, 3.0]];
        assert_eq!(points_from_bytes(&points_to_bytes(&p)).unwrap(), p);
        assert!(points_from_bytes(&[0u8; 25]).is_none());
    }
}
