//! Crash-safe file replacement: write a temporary file beside the target, fsync
//! it, then rename it into place.
//!
//! A rename within one directory is atomic on POSIX file systems, so a reader (or
//! a resumed run after a crash or Ctrl-C) sees either the old file or the complete
//! new one, never a half-written checkpoint.

use std::fs::{self, File};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Distinguishes temporary files of different threads of one process.
static COUNTER: AtomicU64 = AtomicU64::new(0);

thread_local! {
    /// Set while a resumed run replays the part before its checkpoint
    /// (src/script/replay.rs): that part's outputs were written by the run
    /// that made the checkpoint, from a state the replay does not have.
    static HELD: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Hold (skip) every write of this thread through this module while `held`
/// is true: each then succeeds without touching the file system.
pub fn hold_outputs(held: bool) {
    HELD.with(|h| h.set(held));
}

/// Whether this thread's writes are held (see [`hold_outputs`]).
pub fn outputs_held() -> bool {
    HELD.with(|h| h.get())
}

/// Atomically replaces (or creates) `path` with `bytes`, creating parent
/// directories as needed.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> io::Result<()> {
    write_atomic_with(path, |w| w.write_all(bytes))
}

/// Like [`write_atomic`], but streams the content: `fill` writes into a buffered
/// writer on the temporary file. If `fill` fails, the target is left untouched.
pub fn write_atomic_with<F>(path: &Path, fill: F) -> io::Result<()>
where
    F: FnOnce(&mut dyn Write) -> io::Result<()>,
{
    if outputs_held() {
        return Ok(());
    }
    let tmp = temp_path(path)?;
    let dir = tmp.parent().map(Path::to_path_buf).unwrap_or_default();
    if !dir.as_os_str().is_empty() {
        fs::create_dir_all(&dir)?;
    }
    let result = (|| {
        let mut w = BufWriter::new(File::create(&tmp)?);
        fill(&mut w)?;
        let file = w.into_inner().map_err(io::IntoInnerError::into_error)?;
        // Data must be on disk before the rename makes it visible under the real name.
        file.sync_all()?;
        drop(file);
        fs::rename(&tmp, path)
    })();
    if result.is_err() {
        // Best effort: the error being reported matters more than a leftover temp file.
        let _ = fs::remove_file(&tmp);
        return result;
    }
    sync_dir(&dir);
    Ok(())
}

/// `.<file>.tmp.<pid>.<n>` in the target's directory (same file system, so the
/// rename cannot turn into a copy).
fn temp_path(path: &Path) -> io::Result<PathBuf> {
    let name = path.file_name().ok_or_else(|| {
        io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("{} does not name a file", path.display()),
        )
    })?;
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let mut tmp_name = std::ffi::OsString::from(".");
    tmp_name.push(name);
    tmp_name.push(format!(".tmp.{}.{n}", std::process::id()));
    Ok(path.with_file_name(tmp_name))
}

/// Makes the rename itself durable. Best effort: not every platform lets a
/// directory be opened and synced, and the data is already safe either way.
fn sync_dir(dir: &Path) {
    #[cfg(unix)]
    {
        let dir = if dir.as_os_str().is_empty() {
            Path::new(".")
        } else {
            dir
        };
        if let Ok(d) = File::open(dir) {
            let _ = d.sync_all();
        }
    }
    #[cfg(not(unix))]
    let _ = dir;
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("flippy_atomic_{}_{name}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        dir
    }

    fn leftovers(dir: &Path) -> Vec<String> {
        fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.contains(".tmp."))
            .collect()
    }

    #[test]
    fn creates_parents_and_replaces() {
        let dir = scratch("replace");
        let path = dir.join("a/b/out.json");
        write_atomic(&path, b"first").unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"first");
        write_atomic(&path, b"second, longer").unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"second, longer");
        assert!(leftovers(path.parent().unwrap()).is_empty());
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn failed_fill_keeps_old_file_and_cleans_up() {
        let dir = scratch("fail");
        let path = dir.join("keep.txt");
        write_atomic(&path, b"old").unwrap();
        let err = write_atomic_with(&path, |w| {
            w.write_all(b"partial")?;
            Err(io::Error::other("simulated crash"))
        })
        .unwrap_err();
        assert_eq!(err.to_string(), "simulated crash");
        assert_eq!(fs::read(&path).unwrap(), b"old");
        assert!(leftovers(&dir).is_empty());
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn streams_large_content() {
        let dir = scratch("stream");
        let path = dir.join("big.txt");
        write_atomic_with(&path, |w| {
            for i in 0..100_000 {
                writeln!(w, "{i}")?;
            }
            Ok(())
        })
        .unwrap();
        let text = fs::read_to_string(&path).unwrap();
        assert_eq!(text.lines().count(), 100_000);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn rejects_paths_without_file_name_and_directories() {
        assert!(write_atomic(Path::new("/"), b"x").is_err());
        let dir = scratch("isdir");
        fs::create_dir_all(dir.join("sub")).unwrap();
        assert!(write_atomic(&dir.join("sub"), b"x").is_err());
        assert!(leftovers(&dir).is_empty());
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn temp_name_is_hidden_and_beside_target() {
        let tmp = temp_path(Path::new("out/run.json")).unwrap();
        assert_eq!(tmp.parent(), Some(Path::new("out")));
        let name = tmp.file_name().unwrap().to_string_lossy().into_owned();
        assert!(name.starts_with(".run.json.tmp."), "{name}");
    }

    #[test]
    fn concurrent_writers_do_not_clash() {
        let dir = scratch("threads");
        let path = dir.join("shared.txt");
        std::thread::scope(|s| {
            for t in 0..8 {
                let path = &path;
                s.spawn(move || {
                    for _ in 0..20 {
                        write_atomic(path, format!("writer {t}").as_bytes()).unwrap();
                    }
                });
            }
        });
        assert!(fs::read_to_string(&path).unwrap().starts_with("writer "));
        assert!(leftovers(&dir).is_empty());
        fs::remove_dir_all(&dir).unwrap();
    }
}
