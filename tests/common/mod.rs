//! Set-up shared by the integration tests: a fresh scratch directory per
//! test, `flippy run` of a script file, the checkpoint round trip
//! (periodic checkpoints, a resume from the first, the same output files),
//! the blocked mean of a correlated series the sampling tests compare, runs
//! of full sweeps, and the random trial moves and flips of the tests that
//! check local energy changes against the totals.
//!
//! Each test file declares `mod common;` and uses the part it needs, so the
//! rest is dead code in that file's crate.
#![allow(dead_code)]

use flippy::energy::Energy;
use flippy::geometry::Membrane;
use flippy::io::checkpoint::Checkpoint;
use flippy::mc::{McParams, Updater};
use flippy::mesh::{FlipTopology, Vec3};
use rand::Rng;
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

/// `n` full sweeps of `m` by `mc`.
pub fn run_sweeps(mc: &mut Updater, m: &mut Membrane, n: usize) {
    for _ in 0..n {
        mc.sweep(m).unwrap();
    }
}

/// An updater of `m` with `energy` and `params`, after `n` full sweeps.
pub fn swept(m: &mut Membrane, energy: Energy, params: McParams, n: usize) -> Updater {
    let mut mc = Updater::new(m, energy, params).unwrap();
    run_sweeps(&mut mc, m, n);
    mc
}

/// The checkpoint of `m` after `n` sweeps with `energy` and `params`, with
/// the extra fields of a run that has recorded nothing yet.
pub fn checkpoint_after(
    m: &mut Membrane,
    energy: &Energy,
    params: McParams,
    n: usize,
) -> Checkpoint {
    let mc = swept(m, energy.clone(), params, n);
    let extra =
        serde_json::json!({ "trace": [], "last_counts": [0, 0, 0, 0], "user_energy": null });
    Checkpoint::capture(m, energy, mc.state(), extra)
}

/// `old` displaced by a uniform vector in the cube [−h, h)³ (x, y, z drawn
/// in that order).
pub fn displaced(rng: &mut impl Rng, old: Vec3, h: f64) -> Vec3 {
    old + Vec3::new(
        rng.gen_range(-h..h),
        rng.gen_range(-h..h),
        rng.gen_range(-h..h),
    )
}

/// The flip of a uniformly drawn bond of node `i`, unless it is impossible
/// (the opposite nodes already bonded) or would leave an end with fewer than
/// four bonds.
pub fn random_flip(m: &Membrane, rng: &mut impl Rng, i: usize) -> Option<FlipTopology> {
    let ring = m.mesh().ring(i);
    let j = ring[rng.gen_range(0..ring.len())] as usize;
    let t = m.mesh().flip_topology(i, j)?;
    if m.mesh().bonded(t.k, t.l) || m.mesh().valence(i) <= 4 || m.mesh().valence(j) <= 4 {
        return None;
    }
    Some(t)
}
