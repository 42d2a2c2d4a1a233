//! Checkpoints and faults with a real child process: periodic checkpoints,
//! resume bit-identical to the uninterrupted run, SIGINT writes a final
//! checkpoint and exits cleanly, and `kill -9` leaves the newest checkpoint intact.

mod common;

use common::{
    resume_round_trip, run_command, run_quiet as run, scratch_dir, write_script, Scratch,
};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn tmp(name: &str) -> Scratch {
    scratch_dir("resume", name)
}

const SCRIPT: &str = r#"
const SWEEPS = 300;
let mesh = icosphere(3, icosphere_radius(3, 1.2));
let A0 = mesh.area;
let V0 = mesh.volume;
mesh.scale(1.0, 1.0, 0.8);
let e = helfrich(#{ kappa: 10.0 }) + area_constraint(#{ k: 1000.0, target: A0 }) + volume_constraint(#{ k: 1000.0, target: 0.6 * V0 });
let mc = metropolis(mesh, e, #{ l_min: 1.0, l_max: 1.7, seed: 9 });
mc.run(SWEEPS, 50);
save_egg(mesh, "final.json");
save_trace(mc, "trace.csv");
"#;

fn script(dir: &Path) -> PathBuf {
    script_with(dir, SCRIPT)
}

fn script_with(dir: &Path, src: &str) -> PathBuf {
    write_script(dir, "run.rhai", src)
}

/// A floppy, deflated vesicle with strict self-avoidance, where the strict
/// check rejects updates; the final counts of those rejections are saved.
const STRICT_SCRIPT: &str = r#"
const SWEEPS = 300;
let mesh = icosphere(4, icosphere_radius(4, 1.0));
let V0 = mesh.volume;
let e = helfrich(#{ kappa: 0.5 }) + volume_constraint(#{ k: 10.0, target: 0.5 * V0 });
let mc = metropolis(mesh, e, #{ l_min: 1.0, l_max: 1.7, step: 0.2, seed: 3, strict_self_avoidance: true });
mc.run(SWEEPS, 50);
save_egg(mesh, "final.json");
save_trace(mc, "trace.csv");
let s = mc.stats;
save_csv("strict.csv", ["moves", "flips"], [[s.moves.self_intersection, s.flips.self_intersection]]);
"#;

#[test]
fn resume_from_a_periodic_checkpoint_is_bit_identical() {
    let d = tmp("periodic");
    let s = script(&d);
    let rt = resume_round_trip(&s, &d, &["final.json", "trace.csv"]);
    for n in [100, 200, 300] {
        assert!(
            rt.a.join(format!("ck_{n}.json")).exists(),
            "checkpoint at sweep {n}"
        );
    }
}

/// Resume with strict self-avoidance on: the checkpoint carries the
/// setting, and the run continues bit-identically (the strict check's
/// bond-length bound is rebuilt from the mesh, which changes no decision).
#[test]
fn resume_with_strict_self_avoidance_is_bit_identical() {
    let d = tmp("strict");
    let s = script_with(&d, STRICT_SCRIPT);
    let rt = resume_round_trip(&s, &d, &["final.json", "trace.csv", "strict.csv"]);
    let counts = std::fs::read_to_string(rt.a.join("strict.csv")).unwrap();
    let total: u64 = counts
        .lines()
        .nth(1)
        .unwrap()
        .split(',')
        .map(|x| x.trim().parse::<f64>().unwrap() as u64)
        .sum();
    assert!(total > 0, "strict mode rejected nothing: {counts}");
}

#[test]
fn corrupt_or_truncated_checkpoint_is_a_clear_error() {
    let d = tmp("corrupt");
    let s = script(&d);
    let a = d.join("a");
    let r = run(&s, &a, &["--set", "SWEEPS=50", "--checkpoint-every", "50"]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let text = std::fs::read_to_string(a.join("checkpoint.json")).unwrap();
    let bad = d.join("truncated.json");
    std::fs::write(&bad, &text[..text.len() / 2]).unwrap();
    let r = run(&s, &d.join("b"), &["--resume", bad.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(1), "{err}");
    assert!(
        err.contains("truncated checkpoint") && err.contains("truncated.json"),
        "{err}"
    );
    let r = run(
        &s,
        &d.join("c"),
        &["--resume", d.join("missing.json").to_str().unwrap()],
    );
    assert_eq!(r.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&r.stderr).contains("does not exist"));
}

fn wait_for(path: &Path, limit: Duration) {
    let t0 = Instant::now();
    while !path.exists() {
        assert!(t0.elapsed() < limit, "{} did not appear", path.display());
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn sigint_writes_a_final_checkpoint_that_resumes_exactly() {
    let d = tmp("sigint");
    let s = script(&d);
    // Reference: the uninterrupted run.
    let full = d.join("full");
    let r = run(&s, &full, &["--set", "SWEEPS=3000"]);
    assert!(r.status.success());
    // Interrupted run: wait for its first periodic checkpoint, then Ctrl-C.
    let part = d.join("part");
    let child = run_command(&s, &part)
        .args(["--set", "SWEEPS=3000"])
        .args(["--checkpoint-every", "200"])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    wait_for(&part.join("checkpoint.json"), Duration::from_secs(60));
    unsafe_kill(child.id(), 2);
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    if out.status.success() {
        // The run finished before the signal arrived (a very fast machine): nothing to test.
        return;
    }
    assert_eq!(out.status.code(), Some(130), "{err}");
    assert!(err.contains("resume with: flippy run"), "{err}");
    let r = run(
        &s,
        &part,
        &[
            "--set",
            "SWEEPS=3000",
            "--resume",
            part.join("checkpoint.json").to_str().unwrap(),
        ],
    );
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert_eq!(
        std::fs::read(full.join("final.json")).unwrap(),
        std::fs::read(part.join("final.json")).unwrap()
    );
}

#[test]
fn kill_9_leaves_the_newest_checkpoint_intact() {
    let d = tmp("kill9");
    let s = script(&d);
    let out = d.join("o");
    let child = run_command(&s, &out)
        .args(["--set", "SWEEPS=100000"])
        .args(["--checkpoint-every", "10"])
        .spawn()
        .unwrap();
    wait_for(&out.join("checkpoint.json"), Duration::from_secs(60));
    std::thread::sleep(Duration::from_millis(300));
    unsafe_kill(child.id(), 9);
    let mut child = child;
    let _ = child.wait();
    let text = std::fs::read_to_string(out.join("checkpoint.json")).unwrap();
    let ck =
        flippy::io::checkpoint::Checkpoint::parse(&text).expect("newest checkpoint is complete");
    assert!(ck.updater.sweeps >= 10 && ck.updater.sweeps.is_multiple_of(10));
    let leftovers: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains(".tmp."))
        .collect();
    // A temporary file may survive a kill -9 mid-write, but never under the real name.
    assert!(leftovers.len() <= 1);
    let r = run(
        &s,
        &d.join("r"),
        &[
            "--set",
            "SWEEPS=120",
            "--resume",
            out.join("checkpoint.json").to_str().unwrap(),
        ],
    );
    assert!(
        r.status.success() || ck.updater.sweeps > 120,
        "{}",
        String::from_utf8_lossy(&r.stderr)
    );
}

fn unsafe_kill(pid: u32, sig: i32) {
    let ok = Command::new("kill")
        .arg(format!("-{sig}"))
        .arg(pid.to_string())
        .status()
        .unwrap();
    assert!(ok.success());
}

/// A tensionless periodic patch (frame_tension: 0, one box move per sweep):
/// the checkpoint carries the current box, and the resumed run's final mesh,
/// box and trace equal the uninterrupted run's bytes.
#[test]
fn resume_with_box_moves_is_bit_identical() {
    const BOX_SCRIPT: &str = r#"
const SWEEPS = 300;
let mesh = periodic_patch(8, 8, 1.3);
let mc = metropolis(mesh, helfrich(#{ kappa: 10.0 }), #{ l_min: 1.0, l_max: 1.7, step: 0.2, seed: 5, frame_tension: 0.0, box_step: 0.005 });
mc.run(SWEEPS, 50);
save_egg(mesh, "final.json");
save_trace(mc, "trace.csv");
let b = mc.box;
save_csv("box.csv", ["lx", "ly", "accepted"], [[b[0], b[1], mc.stats.boxes.accepted]]);
"#;
    let d = tmp("box");
    let s = script_with(&d, BOX_SCRIPT);
    let a = d.join("a");
    let r = run(
        &s,
        &a,
        &[
            "--checkpoint-every",
            "100",
            "--checkpoint",
            "ck_{sweep}.json",
        ],
    );
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let row = std::fs::read_to_string(a.join("box.csv")).unwrap();
    let v: Vec<f64> = row
        .lines()
        .nth(1)
        .unwrap()
        .split(',')
        .map(|x| x.trim().parse().unwrap())
        .collect();
    assert!(v[2] > 10.0, "box moves accepted: {row}");
    assert!(
        (v[0] - 8.0 * 1.3).abs() > 1e-6,
        "the box never moved: {row}"
    );
    let b = d.join("b");
    let ck = a.join("ck_100.json");
    let r = run(&s, &b, &["--resume", ck.to_str().unwrap()]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    for f in ["final.json", "trace.csv", "box.csv"] {
        assert_eq!(
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
            "{f} differs after resume"
        );
    }
}
