//! The on-disk cache of a study: one entry per (input content, stage options) key, written
//! atomically, so rerunning a study reuses every stage whose inputs did not change, changing one
//! input recomputes what depends on it only, and an interrupted study resumes where it stopped.
//!
//! A key is the SHA-256 of the stage's name, the crate version and a schema number (a cached
//! result of another version of the code is never reused), and the stage's inputs: the content
//! hash of the input file, the keys of the stages it depends on, and the stage options as JSON
//! (serde's output is deterministic: struct fields in declaration order, floats in their
//! shortest round-trip form). Entries are plain files under `DIR/cache/<stage>/<key>.<ext>`.
//!
//! **Integrity.** Every entry starts with the 8 bytes `sscache2` and the SHA-256 of the rest
//! (32 bytes), checked on every read: an entry that was truncated, damaged on disk or edited
//! by hand (a single flipped bit anywhere, a low mantissa byte of a cached map included) is
//! never used. `Cache::get` treats it as missing, so the caller recomputes and rewrites it,
//! and records a warning ([`Cache::warnings`]) that the study prints and keeps in its summary.

use crate::io::atomic::write_atomic;
use crate::io::IoError;
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};

/// Bumped whenever the layout or meaning of a cached entry changes (2: entries carry their
/// digest).
const SCHEMA: u32 = 2;

/// The first bytes of every entry.
const MAGIC: &[u8; 8] = b"sscache2";

/// Magic and digest before the payload.
const HEADER: usize = 8 + 32;

/// A cache key: 64 lowercase hex digits.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize)]
pub struct Key(pub String);

/// The SHA-256 of a file's bytes, as hex.
pub(crate) fn file_hash(path: &Path) -> Result<String, IoError> {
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
pub(crate) fn key(stage: &str, parts: &[&str]) -> Key {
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
    /// Damaged entries met by [`Cache::get`], in words.
    damaged: std::sync::Arc<std::sync::Mutex<Vec<String>>>,
}

/// The payload of an entry's bytes when its magic and digest check out.
fn verified(bytes: &[u8]) -> Option<&[u8]> {
    if bytes.len() < HEADER || &bytes[..8] != MAGIC {
        return None;
    }
    let payload = &bytes[HEADER..];
    (Sha256::digest(payload).as_slice() == &bytes[8..HEADER]).then_some(payload)
}

impl Cache {
    /// The cache under `root` (created on the first write).
    pub fn new(root: impl Into<PathBuf>) -> Self {
        Cache {
            root: root.into(),
            damaged: Default::default(),
        }
    }

    /// The damaged entries met so far (each recomputed), sorted, one sentence each.
    pub(crate) fn warnings(&self) -> Vec<String> {
        let mut w = self.damaged.lock().map(|v| v.clone()).unwrap_or_default();
        w.sort();
        w
    }

    /// The path of an entry.
    pub(crate) fn path(&self, stage: &str, key: &Key, ext: &str) -> PathBuf {
        self.root.join(stage).join(format!("{}.{ext}", key.0))
    }

    /// The entry's bytes, if present and intact (module docs: a damaged entry is `None`, with a
    /// warning in [`Cache::warnings`]).
    pub(crate) fn get(&self, stage: &str, key: &Key, ext: &str) -> Option<Vec<u8>> {
        let path = self.path(stage, key, ext);
        let bytes = std::fs::read(&path).ok()?;
        match verified(&bytes) {
            Some(payload) => Some(payload.to_vec()),
            None => {
                if let Ok(mut w) = self.damaged.lock() {
                    w.push(format!(
                        "the cache entry {} is damaged (its content does not match its digest): not used, recomputed",
                        path.display()
                    ));
                }
                None
            }
        }
    }

    /// Stores an entry atomically (a reader or an interrupted run never sees half of it), with
    /// its magic and digest.
    pub(crate) fn put(
        &self,
        stage: &str,
        key: &Key,
        ext: &str,
        payload: &[u8],
    ) -> Result<(), IoError> {
        let mut bytes = Vec::with_capacity(HEADER + payload.len());
        bytes.extend_from_slice(MAGIC);
        bytes.extend_from_slice(&Sha256::digest(payload));
        bytes.extend_from_slice(payload);
        let p = self.path(stage, key, ext);
        if let Some(d) = p.parent() {
            std::fs::create_dir_all(d).map_err(|e| IoError::Io {
                path: d.to_path_buf(),
                error: e,
            })?;
        }
        write_atomic(&p, |w| std::io::Write::write_all(w, &bytes))
    }
}

/// `#points by 3` points as little-endian f64 bytes (the cache's own compact format: exact).
pub(crate) fn points_to_bytes(p: &[[f64; 3]]) -> Vec<u8> {
    p.iter().flatten().flat_map(|x| x.to_le_bytes()).collect()
}

/// The inverse of [`points_to_bytes`]; `None` for a length that is not a whole number of
/// points (a damaged entry, recomputed by the caller).
pub(crate) fn points_from_bytes(b: &[u8]) -> Option<Vec<[f64; 3]>> {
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

    #[test]
    fn every_flipped_bit_of_an_entry_is_caught_and_reported() {
        let dir = std::env::temp_dir().join(format!("cache-digest-{}", std::process::id()));
        let c = Cache::new(&dir);
        let k = key("param", &["x"]);
        let p = vec![[0.1, 0.2, 0.3], [1.0, -1.0, 0.5]];
        c.put("param", &k, "bin", &points_to_bytes(&p)).unwrap();
        assert_eq!(
            points_from_bytes(&c.get("param", &k, "bin").unwrap()).unwrap(),
            p
        );
        let path = c.path("param", &k, "bin");
        let good = std::fs::read(&path).unwrap();
        // Every bit of the header and the payload, the lowest mantissa bits included.
        for byte in 0..good.len() {
            for bit in 0..8 {
                let mut bad = good.clone();
                bad[byte] ^= 1 << bit;
                std::fs::write(&path, &bad).unwrap();
                assert!(c.get("param", &k, "bin").is_none(), "byte {byte} bit {bit}");
            }
        }
        // Truncated, and empty.
        std::fs::write(&path, &good[..good.len() - 1]).unwrap();
        assert!(c.get("param", &k, "bin").is_none());
        std::fs::write(&path, b"").unwrap();
        assert!(c.get("param", &k, "bin").is_none());
        let w = c.warnings();
        assert_eq!(w.len(), 8 * good.len() + 2);
        assert!(w[0].contains("damaged") && w[0].contains(&k.0), "{}", w[0]);
        std::fs::remove_dir_all(&dir).ok();
    }
}
