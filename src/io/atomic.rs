//! Atomic file replacement shared by every writer of the crate.
//!
//! Data go to a temporary file `.NAME.tmp-PID-N` in the target's directory (same file system,
//! so the final `rename` is atomic), which is flushed, synced and renamed over the target. A
//! reader, or a run killed half-way, thus sees either the old file or the complete new one.

use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use super::IoError;

/// Distinguishes temporary files of concurrent writes to the same target within one process.
static COUNTER: AtomicU64 = AtomicU64::new(0);

/// Removes the temporary file unless the write completed (also on early return and panic).
struct TempGuard {
    path: PathBuf,
    armed: bool,
}

impl Drop for TempGuard {
    fn drop(&mut self) {
        if self.armed {
            // Best effort: the original error matters more than a failed clean-up.
            let _ = std::fs::remove_file(&self.path);
        }
    }
}

/// Writes `path` atomically: `write` fills a buffered temporary file in the same directory,
/// which then replaces `path` by `rename` (a symlink at `path` is replaced, not followed).
///
/// If `write`, the flush, the sync or the rename fails, the temporary file is removed and the
/// old `path` (if any) is left untouched. The file is synced before the rename so that a crash
/// cannot leave an empty file under the final name. Errors are [`IoError::Io`] naming `path`.
pub fn write_atomic<F>(path: &Path, write: F) -> Result<(), IoError>
where
    F: FnOnce(&mut BufWriter<File>) -> std::io::Result<()>,
{
    let err = |e| IoError::io(path, e);
    let name = path.file_name().ok_or_else(|| {
        err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "path has no file name",
        ))
    })?;
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let mut tmp_name = std::ffi::OsString::from(".");
    tmp_name.push(name);
    tmp_name.push(format!(".tmp-{}-{n}", std::process::id()));
    let tmp_path = dir.join(tmp_name);

    let file = OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&tmp_path)
        .map_err(err)?;
    let mut guard = TempGuard {
        path: tmp_path,
        armed: true,
    };
    let mut writer = BufWriter::new(file);
    write(&mut writer).map_err(err)?;
    writer.flush().map_err(err)?;
    let file = writer.into_inner().map_err(|e| err(e.into_error()))?;
    file.sync_all().map_err(err)?;
    drop(file);
    std::fs::rename(&guard.path, path).map_err(err)?;
    guard.armed = false;
    Ok(())
}
