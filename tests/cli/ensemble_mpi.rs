//! `flippy ensemble` under `mpirun` (feature `mpi`; real child processes on
//! 1, 2 and 4 local ranks, `--oversubscribe`): the members' files, their
//! manifest entries (but for wall times) and `summary.csv` are byte-identical
//! to a thread run's whatever the number of ranks; a failing member is
//! reported while the others, on every rank, finish; a stop (SIGUSR1 to
//! rank 0 alone, --max-time) stops the members of every rank with their
//! checkpoints, and the same command on another number of ranks resumes them
//! to the uninterrupted bytes.
//!
//! Needs Open MPI's `mpirun` on the PATH (Debian: openmpi-bin).
#![cfg(feature = "mpi")]

use crate::common;

use common::{scratch_dir, write_script, Scratch};
// The same ensemble on threads (no MPI launcher: one process) is the
// thread tests' own runner.
use crate::ensemble::{ensemble as thread_ensemble, text};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

fn tmp(name: &str) -> Scratch {
    scratch_dir("ensemble_mpi", name)
}

/// A fresh directory `name` under `d` holding the script.
fn workdir(d: &Path, name: &str) -> PathBuf {
    let w = d.join(name);
    std::fs::create_dir_all(&w).unwrap();
    write_script(&w, "script.rhai", SCRIPT);
    w
}

/// A 92-node vesicle: a few hundred sweeps take a fraction of a second.
/// FAIL = 1 throws; FAIL = 2 reports a NaN.
const SCRIPT: &str = r#"
const SWEEPS = 300;
const KAPPA = 10.0;
const FAIL = 0;
let mesh = icosphere(2, icosphere_radius(2, 1.2));
let A0 = mesh.area;
let V0 = mesh.volume;
if FAIL == 1 { throw "member asked to fail"; }
let energy = helfrich(#{ kappa: KAPPA }) + area_constraint(#{ k: 1000.0, target: A0 })
           + volume_constraint(#{ k: 1000.0, target: 0.8 * V0 });
let mc = metropolis(mesh, energy, #{ kT: 1.0, l_min: 1.0, l_max: 1.7, step: 0.125, seed: 5 });
mc.run(SWEEPS, 10, |mc| { print(`sweep ${mc.sweeps} E ${mc.energy}`); });
save_trace(mc, "trace.csv");
save_egg(mesh, "final.json");
if FAIL == 2 { report(#{ broken: 0.0 / 0.0 }); }
report(#{ energy: mc.energy, v: mesh.reduced_volume, e: mc.trace_column("energy") });
"#;

/// `mpirun -np N flippy ensemble script.rhai ARGS` in `dir`, as root in a
/// container allows (no shared-memory single-copy mechanism there).
fn mpirun(np: usize, dir: &Path) -> Command {
    let mut c = Command::new("mpirun");
    c.current_dir(dir)
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .args(["--oversubscribe", "-np", &np.to_string()])
        .args(["--mca", "btl_vader_single_copy_mechanism", "none"])
        .arg(env!("CARGO_BIN_EXE_flippy"))
        .args(["ensemble", "script.rhai"])
        .stdin(Stdio::null());
    c
}

fn mpi_ensemble(np: usize, dir: &Path, args: &[&str]) -> Output {
    mpirun(np, dir)
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("cannot start mpirun (install Open MPI: openmpi-bin): {e}"))
}

fn json(path: &Path) -> serde_json::Value {
    let t = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&t).unwrap()
}

/// A manifest or member record without its wall times (and the manifest's
/// `flippy ensemble` command line, which names --jobs).
fn timeless(mut v: serde_json::Value) -> serde_json::Value {
    let o = v.as_object_mut().expect("a JSON object");
    o.remove("wall_seconds");
    if let Some(serde_json::Value::Array(ms)) = o.get_mut("members") {
        for m in ms {
            m.as_object_mut().unwrap().remove("wall_seconds");
        }
        o.remove("command");
    }
    v
}

/// Every file under `dir` (relative path → bytes); `member.json` and
/// `manifest.json` without their wall times; logs only if `logs`
/// (a resumed member's log marks where it resumed).
fn outputs(dir: &Path, logs: bool) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
                continue;
            }
            let name = p.file_name().unwrap().to_string_lossy().to_string();
            let bytes = match name.as_str() {
                "member.json" | "manifest.json" => {
                    serde_json::to_vec_pretty(&timeless(json(&p))).unwrap()
                }
                "log.txt" if !logs => continue,
                _ => std::fs::read(&p).unwrap(),
            };
            out.insert(p.strip_prefix(dir).unwrap().to_path_buf(), bytes);
        }
    }
    out
}

fn assert_same(what: &str, a: &BTreeMap<PathBuf, Vec<u8>>, b: &BTreeMap<PathBuf, Vec<u8>>) {
    assert_eq!(
        a.keys().collect::<Vec<_>>(),
        b.keys().collect::<Vec<_>>(),
        "{what}: the same files"
    );
    for (k, v) in a {
        assert!(
            b[k] == *v,
            "{what}: {} differs:\n{}\n---\n{}",
            k.display(),
            String::from_utf8_lossy(v),
            String::from_utf8_lossy(&b[k])
        );
    }
}

/// Six members: on 4 ranks, two ranks run two and two run one.
const GRID: [&str; 6] = [
    "--grid",
    "KAPPA=10,20",
    "--seeds",
    "3",
    "--checkpoint-every",
    "100",
];

#[test]
fn one_two_and_four_ranks_give_the_thread_runs_bytes() {
    let d = tmp("ranks");
    let threads = workdir(&d, "threads");
    let o = thread_ensemble(
        &threads,
        &[&GRID[..], &["--jobs", "2", "--out", "o"]].concat(),
    );
    assert!(o.status.success(), "{}", text(&o));
    let reference = outputs(&threads.join("o"), true);
    // 6 members × (trace, egg, report, checkpoint, member.json, log) +
    // manifest, summary, script copy.
    assert_eq!(reference.len(), 6 * 6 + 3, "{:?}", reference.keys());
    for (np, jobs) in [(1, "2"), (2, "2"), (4, "1")] {
        let dir = workdir(&d, &format!("np{np}"));
        let o = mpi_ensemble(
            np,
            &dir,
            &[&GRID[..], &["--jobs", jobs, "--out", "o"]].concat(),
        );
        assert!(o.status.success(), "{np} ranks: {}", text(&o));
        let t = text(&o);
        if np > 1 {
            assert!(t.contains(&format!("on {np} MPI ranks")), "{t}");
        }
        // One final line, from rank 0 only.
        assert_eq!(t.matches("ensemble: 6 members: 6 done").count(), 1, "{t}");
        assert_same(
            &format!("{np} ranks"),
            &reference,
            &outputs(&dir.join("o"), true),
        );
    }
}

#[test]
fn a_failing_member_is_reported_and_the_members_of_every_rank_finish() {
    let d = tmp("fail");
    let args = [
        "--grid",
        "FAIL=0,1,2",
        "--seeds",
        "2",
        "--jobs",
        "1",
        "--out",
        "o",
    ];
    let threads = workdir(&d, "threads");
    let t = thread_ensemble(&threads, &args);
    assert_eq!(t.status.code(), Some(1), "{}", text(&t));
    let mpi = workdir(&d, "mpi");
    // Members 0..5 on ranks 0 1 2 3 0 1: the failures (FAIL=1, 2) sit on
    // ranks 2, 3, 0 and 1, the successes on ranks 0 and 1.
    let o = mpi_ensemble(4, &mpi, &args);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let m = json(&mpi.join("o/manifest.json"));
    let st: Vec<(&str, &str, &str)> = m["members"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| {
            (
                x["dir"].as_str().unwrap(),
                x["status"].as_str().unwrap(),
                x["message"].as_str().unwrap_or(""),
            )
        })
        .collect();
    for (dir, status, message) in &st {
        match &dir[..6] {
            "FAIL=0" => assert_eq!((*status, *message), ("done", ""), "{dir}"),
            "FAIL=1" => {
                assert_eq!(*status, "failed", "{dir}");
                assert!(message.contains("member asked to fail"), "{message}");
                assert!(message.contains("script.rhai:8"), "{message}");
            }
            _ => {
                assert_eq!(*status, "failed", "{dir}");
                assert!(message.contains("`broken` is NaN"), "{message}");
            }
        }
    }
    assert!(text(&o).contains("failed FAIL=1_r1"), "{}", text(&o));
    assert_same(
        "a failing member",
        &outputs(&threads.join("o"), true),
        &outputs(&mpi.join("o"), true),
    );
}

/// Members long enough (≈ 2 s each on an idle core) to be stopped mid-run.
const LONG: [&str; 8] = [
    "--grid",
    "KAPPA=10,20",
    "--seeds",
    "2",
    "--set",
    "SWEEPS=5000",
    "--checkpoint-every",
    "500",
];

fn signal(pid: u32, sig: &str) {
    let ok = Command::new("kill")
        .args([sig, &pid.to_string()])
        .status()
        .unwrap();
    assert!(ok.success());
}

/// The process id of rank `rank` among the children of `mpirun` (Open MPI
/// starts the local ranks itself and tells each its rank in the environment).
fn rank_pid(mpirun: &Child, rank: usize) -> Option<u32> {
    let want = format!("OMPI_COMM_WORLD_RANK={rank}");
    for e in std::fs::read_dir("/proc").ok()? {
        let Ok(pid) = e.ok()?.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        let Ok(stat) = std::fs::read_to_string(format!("/proc/{pid}/stat")) else {
            continue;
        };
        // pid (comm) state ppid …; comm may hold spaces, so split after ')'.
        let ppid = stat
            .rsplit_once(')')
            .and_then(|(_, rest)| rest.split_whitespace().nth(1))
            .and_then(|p| p.parse::<u32>().ok());
        if ppid != Some(mpirun.id()) {
            continue;
        }
        let env = std::fs::read(format!("/proc/{pid}/environ")).unwrap_or_default();
        if env.split(|&b| b == 0).any(|v| v == want.as_bytes()) {
            return Some(pid);
        }
    }
    None
}

#[test]
fn a_stop_on_rank_0_stops_four_ranks_and_two_resume_to_the_uninterrupted_bytes() {
    let d = tmp("stop");
    let args = [&LONG[..], &["--jobs", "1", "--out", "o"]].concat();
    let full = workdir(&d, "full");
    let o = thread_ensemble(&full, &[&LONG[..], &["--jobs", "2", "--out", "o"]].concat());
    assert!(o.status.success(), "{}", text(&o));

    let cut = workdir(&d, "cut");
    let child = mpirun(4, &cut)
        .args(&args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Once a member on rank 0 and one on rank 3 are past a checkpoint,
    // SIGUSR1 (a batch scheduler's warning signal) to rank 0 alone: it
    // passes the stop to every rank.
    let t0 = Instant::now();
    let first = cut.join("o/KAPPA=10.0_r0/checkpoint.json");
    let last = cut.join("o/KAPPA=20.0_r1/checkpoint.json");
    while !(first.exists() && last.exists()) && t0.elapsed() < Duration::from_secs(120) {
        std::thread::sleep(Duration::from_millis(20));
    }
    let rank0 = rank_pid(&child, 0).expect("rank 0 among mpirun's children");
    signal(rank0, "-USR1");
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(75), "{}", text(&o));
    let m = json(&cut.join("o/manifest.json"));
    let statuses: Vec<&str> = m["members"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x["status"].as_str().unwrap())
        .collect();
    assert!(
        statuses.iter().all(|s| *s == "interrupted"),
        "every rank's member stopped with its checkpoint: {statuses:?}\n{}",
        text(&o)
    );

    let rerun = mpi_ensemble(2, &cut, &args);
    assert!(rerun.status.success(), "{}", text(&rerun));
    assert!(
        text(&rerun).contains("4 to run (4 resumed)"),
        "{}",
        text(&rerun)
    );
    assert_same(
        "stopped on 4 ranks, resumed on 2",
        &outputs(&full.join("o"), false),
        &outputs(&cut.join("o"), false),
    );
}

#[test]
fn max_time_stops_the_members_of_every_rank() {
    let d = tmp("maxtime");
    write_script(&d, "script.rhai", SCRIPT);
    let o = mpi_ensemble(
        2,
        &d,
        &[
            "--grid",
            "KAPPA=10,20",
            "--set",
            "SWEEPS=100000000",
            "--jobs",
            "1",
            "--out",
            "o",
            "--max-time",
            "1s",
        ],
    );
    assert_eq!(o.status.code(), Some(75), "{}", text(&o));
    let m = json(&d.join("o/manifest.json"));
    for x in m["members"].as_array().unwrap() {
        assert_eq!(x["status"], "interrupted", "{x}");
        assert!(x["message"].as_str().unwrap().contains("stopped at sweep"));
    }
}
