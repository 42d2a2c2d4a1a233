//! Set-up shared by the integration tests: a fresh scratch directory per
//! test, `flippy run` of a script file, the checkpoint round trip
//! (periodic checkpoints, a resume from the first, the same output files),
//! and the blocked mean of a correlated series the sampling tests compare.
//!
//! Each test file declares `mod common;` and uses the part it needs, so the
//! rest is dead code in that file's crate.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The `flippy` binary under test.
pub fn flippy() -> Command {
    Command::new(env!("CARGO_BIN_EXE_flippy"))
}

/// A scratch directory that is removed when the test ends, except after a
/// failure (a panicking thread), so that what the failed run wrote can be
/// read; its path is then printed.
#[derive(Debug)]
pub struct Scratch(PathBuf);

impl Scratch {
    /// The directory's path.
    pub fn path(&self) -> &Path {
        &self.0
    }
}

impl std::ops::Deref for Scratch {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<Path> for Scratch {
    fn as_ref(&self) -> &Path {
        &self.0
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if std::thread::panicking() {
            eprintln!("scratch directory kept: {}", self.0.display());
        } else {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

/// An empty directory `flippy-{suite}-{pid}-{name}` under the system's
/// temporary directory (emptied if a previous run left it), removed again
/// when the returned guard is dropped.
pub fn scratch_dir(suite: &str, name: &str) -> Scratch {
    let d = std::env::temp_dir().join(format!("flippy-{suite}-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    Scratch(d)
}

/// Write `text` to `dir/name` and return the path.
pub fn write_script(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// The command `flippy run SCRIPT --quiet --out OUT`, to add to and start.
pub fn run_command(script: &Path, out: &Path) -> Command {
    let mut c = flippy();
    c.args([
        "run",
        script.to_str().unwrap(),
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    c
}

/// `flippy run SCRIPT --quiet --out OUT EXTRA...`, run to its end.
pub fn run_quiet(script: &Path, out: &Path, extra: &[&str]) -> Output {
    run_command(script, out).args(extra).output().unwrap()
}

/// The two runs of [`resume_round_trip`].
pub struct RoundTrip {
    /// The uninterrupted run, into `dir/a`.
    pub first: Output,
    /// The run resumed from `dir/a/ck_100.json`, into `dir/b`.
    pub resumed: Output,
    /// Output directory of the uninterrupted run.
    pub a: PathBuf,
    /// The checkpoint resumed from.
    pub checkpoint: PathBuf,
}

/// Run `script` with a checkpoint every 100 sweeps (`ck_{sweep}.json`) into
/// `dir/a`, resume it from the one at sweep 100 into `dir/b`, and assert that
/// both succeed and write byte-identical `files`.
pub fn resume_round_trip(script: &Path, dir: &Path, files: &[&str]) -> RoundTrip {
    let a = dir.join("a");
    let first = run_quiet(
        script,
        &a,
        &[
            "--checkpoint-every",
            "100",
            "--checkpoint",
            "ck_{sweep}.json",
        ],
    );
    assert!(
        first.status.success(),
        "{}",
        String::from_utf8_lossy(&first.stderr)
    );
    let b = dir.join("b");
    let checkpoint = a.join("ck_100.json");
    let resumed = run_quiet(script, &b, &["--resume", checkpoint.to_str().unwrap()]);
    assert!(
        resumed.status.success(),
        "{}",
        String::from_utf8_lossy(&resumed.stderr)
    );
    for f in files {
        assert_eq!(
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
            "{f} differs after resume"
        );
    }
    RoundTrip {
        first,
        resumed,
        a,
        checkpoint,
    }
}

/// Mean and its standard error from a correlated series by blocking
/// (Flyvbjerg & Petersen 1989): halve the series repeatedly and take the
/// largest naive error over the levels that still have ≥ 64 blocks (the
/// plateau value, slightly conservative).
pub fn blocked_mean(x: &[f64]) -> (f64, f64) {
    let mean = x.iter().sum::<f64>() / x.len() as f64;
    let mut v: Vec<f64> = x.to_vec();
    let mut best = 0.0f64;
    while v.len() >= 64 {
        let n = v.len() as f64;
        let m = v.iter().sum::<f64>() / n;
        let var = v.iter().map(|a| (a - m) * (a - m)).sum::<f64>() / (n - 1.0);
        best = best.max((var / n).sqrt());
        v = v.chunks_exact(2).map(|c| 0.5 * (c[0] + c[1])).collect();
    }
    (mean, best)
}
