//! Checkpoints and faults with real child processes: periodic checkpoints,
//! resume bit-identical to the uninterrupted run (outputs, trace, printed
//! lines), SIGINT / SIGTERM write a final checkpoint and exit 130 / 143 with
//! a resume command that is right as printed, `kill -9` leaves the newest
//! checkpoint intact, `mc.sweep(n)` loops and annealing schedules resume to
//! the same total, a run can be extended, and a checkpoint of another run
//! is refused with the differences listed.

use crate::common;

use common::{
    resume_round_trip, run_command, run_quiet as run, scratch_dir, write_script, Scratch,
};
use flippy::io::checkpoint::RunCheckpoint;
use flippy::script::{RunOptions, ScriptHost};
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

/// A run that stops at sweep `HOLD` and waits there (forever, or sweeping
/// forever with `SPIN`) unless `GO` is "pass" or names an egg file that can
/// be loaded: a child run without it cannot finish before the test's
/// signal, and a resumed run, once the test has created `GO`, goes on to
/// `SWEEPS`.
const HOLD_SCRIPT: &str = r#"
const SWEEPS = 300;
const HOLD = 100;
const GO = "";
const SPIN = false;
let mesh = icosphere(3, icosphere_radius(3, 1.2));
let A0 = mesh.area;
let V0 = mesh.volume;
mesh.scale(1.0, 1.0, 0.8);
let e = helfrich(#{ kappa: 10.0 }) + area_constraint(#{ k: 1000.0, target: A0 }) + volume_constraint(#{ k: 1000.0, target: 0.6 * V0 });
let mc = metropolis(mesh, e, #{ l_min: 1.0, l_max: 1.7, seed: 9 });
let report = |mc| print(`sweep ${mc.sweeps} E ${mc.energy}`);
mc.run(HOLD, 50, report);
let released = GO == "pass";
if !released { try { load_egg(GO); released = true; } catch {} }
if !released {
    print("holding");
    loop { if SPIN { mc.sweep(); } }
}
mc.run(SWEEPS, 50, report);
print(`done at ${mc.sweeps}`);
save_egg(mesh, "final.json");
save_trace(mc, "trace.csv");
"#;

/// Poll until `ready()` (a file or a line the child wrote), at most a minute.
fn wait_until(what: &str, ready: impl Fn() -> bool) {
    let t0 = Instant::now();
    while !ready() {
        assert!(
            t0.elapsed() < Duration::from_secs(120),
            "{what} did not appear"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn wait_for(path: &Path) {
    wait_until(&path.display().to_string(), || path.exists());
}

/// The lines of `stdout` after the line that starts with `marker`.
fn lines_after(stdout: &[u8], marker: &str) -> String {
    let text = String::from_utf8_lossy(stdout);
    let k = text
        .lines()
        .position(|l| l.starts_with(marker))
        .unwrap_or_else(|| panic!("no line `{marker}` in\n{text}"));
    text.lines().skip(k + 1).map(|l| format!("{l}\n")).collect()
}

fn assert_same_files(a: &Path, b: &Path, files: &[&str]) {
    for f in files {
        let x = std::fs::read(a.join(f)).unwrap_or_else(|e| panic!("{}: {e}", a.join(f).display()));
        let y = std::fs::read(b.join(f)).unwrap_or_else(|e| panic!("{}: {e}", b.join(f).display()));
        assert!(
            x == y,
            "{f} differs between {} and {}",
            a.display(),
            b.display()
        );
    }
}

/// Start `script` with `args` (stdout to `dir/child.out`), wait until it
/// prints "holding", send `sig`; return its exit code and stderr.
fn stop_held_child(script: &Path, out: &Path, args: &[&str], sig: i32) -> (Option<i32>, String) {
    std::fs::create_dir_all(out).unwrap();
    let log = out.with_extension("stdout");
    let child = run_command(script, out)
        .args(args)
        .stdout(std::fs::File::create(&log).unwrap())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    wait_until("the child's `holding` line", || {
        std::fs::read_to_string(&log).is_ok_and(|t| t.contains("holding"))
    });
    unsafe_kill(child.id(), sig);
    let done = child.wait_with_output().unwrap();
    (
        done.status.code(),
        String::from_utf8_lossy(&done.stderr).into_owned(),
    )
}

/// The command after "resume with: " in a stopped run's report, run as printed.
fn run_printed_command(err: &str) -> std::process::Output {
    let line = err
        .lines()
        .find_map(|l| l.strip_prefix("resume with: "))
        .unwrap_or_else(|| panic!("no resume command in\n{err}"));
    let words: Vec<&str> = line.split(' ').collect();
    assert_eq!(words[0], "flippy", "{line}");
    common::flippy().args(&words[1..]).output().unwrap()
}

/// SIGINT (130) or SIGTERM (143) at a run that cannot finish first: the
/// final checkpoint is written, the printed resume command (only the
/// checkpoint and --out: the options come from the checkpoint) continues
/// it, and the outputs equal the uninterrupted run's byte for byte.
fn signal_stops_and_resumes_exactly(name: &str, sig: i32, code: i32, report: &str) {
    let d = tmp(name);
    let s = script_with(&d, HOLD_SCRIPT);
    let opts = [
        "--set",
        "SWEEPS=400",
        "--checkpoint-every",
        "50",
        "--checkpoint",
        "ck_{sweep}.json",
    ];
    let full = d.join("reference");
    let reference = run(&s, &full, &[&opts[..], &["--set", "GO=pass"]].concat());
    assert!(
        reference.status.success(),
        "{}",
        String::from_utf8_lossy(&reference.stderr)
    );
    // The child cannot pass the hold until GO exists.
    let go_later = d.join("later.json");
    let go_set = format!("GO={}", go_later.display());
    let part = d.join("part");
    let (status, err) = stop_held_child(&s, &part, &[&opts[..], &["--set", &go_set]].concat(), sig);
    assert_eq!(status, Some(code), "{err}");
    assert!(err.contains(report), "{err}");
    let ck = part.join("ck_100.json");
    assert!(
        err.contains(&format!(
            "stopped at sweep 100; checkpoint written to {}\nresume with: flippy run {} --resume {} --out {}",
            ck.display(),
            s.display(),
            ck.display(),
            part.display()
        )),
        "{err}"
    );
    std::fs::copy(full.join("final.json"), &go_later).unwrap();
    let resumed = run_printed_command(&err);
    assert!(
        resumed.status.success(),
        "{}",
        String::from_utf8_lossy(&resumed.stderr)
    );
    // The checkpoint options were reapplied: checkpoints continue to 400.
    for n in [150, 400] {
        assert!(part.join(format!("ck_{n}.json")).exists(), "ck_{n}.json");
    }
    assert_same_files(&full, &part, &["final.json", "trace.csv"]);
    // The last checkpoints hold the same state (their run records differ in GO).
    let state = |d: &Path| {
        let ck = RunCheckpoint::load(&d.join("ck_400.json")).unwrap();
        serde_json::to_string(&ck.updaters).unwrap()
    };
    assert!(state(&full) == state(&part), "ck_400.json states differ");
    assert_eq!(
        String::from_utf8_lossy(&resumed.stdout),
        lines_after(&reference.stdout, "sweep 100 "),
        "the resumed run prints what the uninterrupted one printed after sweep 100"
    );
}

#[test]
fn sigint_writes_a_final_checkpoint_that_resumes_exactly() {
    signal_stops_and_resumes_exactly("sigint", 2, 130, "interrupted (Ctrl-C)");
}

#[test]
fn sigterm_writes_a_final_checkpoint_that_resumes_exactly() {
    signal_stops_and_resumes_exactly("sigterm", 15, 143, "terminated (SIGTERM)");
}

/// A script error whose text is the interrupt's is an ordinary error: exit
/// 1, no final checkpoint, no resume command.
#[test]
fn a_script_error_reading_like_an_interrupt_is_an_error() {
    let d = tmp("fake-interrupt");
    let s = script_with(
        &d,
        "let m = icosphere(1, icosphere_radius(1, 1.1));\n\
         let mc = metropolis(m, helfrich(#{ kappa: 1.0 }), #{ l_min: 1.0, l_max: 1.6 });\n\
         mc.sweep(3);\n\
         throw \"interrupted (Ctrl-C) after sweep 3\";\n",
    );
    let o = d.join("o");
    let r = run(&s, &o, &[]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(1), "{err}");
    assert!(
        !err.contains("resume with") && !err.contains("checkpoint written"),
        "{err}"
    );
    assert!(!o.join("checkpoint.json").exists());
}

#[test]
fn kill_9_leaves_the_newest_checkpoint_intact() {
    let d = tmp("kill9");
    let s = script_with(&d, HOLD_SCRIPT);
    let out = d.join("part");
    let go = d.join("go.json");
    let go_set = format!("GO={}", go.display());
    // Past the hold it sweeps (and checkpoints) forever until killed.
    let child = run_command(&s, &out)
        .args([
            "--set",
            &go_set,
            "--set",
            "SPIN=true",
            "--checkpoint-every",
            "10",
        ])
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    wait_for(&out.join("checkpoint.json"));
    std::thread::sleep(Duration::from_millis(300));
    unsafe_kill(child.id(), 9);
    let mut child = child;
    let _ = child.wait();
    let text = std::fs::read_to_string(out.join("checkpoint.json")).unwrap();
    let ck = RunCheckpoint::parse(&text).expect("newest checkpoint is complete");
    let k = ck.sweep();
    assert!(k >= 10 && k.is_multiple_of(10), "{k}");
    let leftovers: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains(".tmp."))
        .collect();
    // A temporary file may survive a kill -9 mid-write, but never under the real name.
    assert!(leftovers.len() <= 1);
    // Resume past the kill (an extension of SWEEPS when the child got past
    // 300) and compare with an uninterrupted run to the same total.
    let total = format!("SWEEPS={}", (k + 100).max(300));
    let full = d.join("full");
    let r = run(&s, &full, &["--set", "GO=pass", "--set", &total]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    std::fs::copy(full.join("final.json"), &go).unwrap();
    let r = run(
        &s,
        &d.join("r"),
        &[
            "--set",
            &total,
            "--resume",
            out.join("checkpoint.json").to_str().unwrap(),
        ],
    );
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert_same_files(&full, &d.join("r"), &["final.json"]);
}

/// `for … { mc.sweep(500); }` interrupted and resumed ends at the same
/// total (3000, not the interrupted sweep + 3000), with the same outputs:
/// from the signal's checkpoint at a call boundary, and from a periodic
/// checkpoint in the middle of a call.
#[test]
fn a_loop_of_sweep_calls_resumes_to_the_same_total() {
    const LOOP: &str = r#"
const SWEEPS = 3000;
const HOLD = 1500;
const GO = "";
let mesh = icosphere(2, icosphere_radius(2, 1.2));
let V0 = mesh.volume;
let e = helfrich(#{ kappa: 10.0 }) + volume_constraint(#{ k: 100.0, target: 0.8 * V0 });
let mc = metropolis(mesh, e, #{ l_min: 1.0, l_max: 1.7, seed: 4 });
for i in 0..(SWEEPS / 500) {
    mc.sweep(500);
    print(`chunk ${i}: sweep ${mc.sweeps} E ${mc.energy}`);
    if mc.sweeps == HOLD {
        let released = GO == "pass";
        if !released { try { load_egg(GO); released = true; } catch {} }
        if !released { print("holding"); loop { } }
    }
}
print(`total ${mc.sweeps}`);
save_egg(mesh, "final.json");
"#;
    let d = tmp("loop");
    let s = script_with(&d, LOOP);
    let go = d.join("go.json");
    let go_set = format!("GO={}", go.display());
    let full = d.join("full");
    let reference = run(&s, &full, &["--set", "GO=pass"]);
    assert!(
        reference.status.success(),
        "{}",
        String::from_utf8_lossy(&reference.stderr)
    );
    let part = d.join("part");
    let (status, err) = stop_held_child(
        &s,
        &part,
        &[
            "--set",
            &go_set,
            "--checkpoint-every",
            "700",
            "--checkpoint",
            "ck_{sweep}.json",
        ],
        2,
    );
    assert_eq!(status, Some(130), "{err}");
    std::fs::copy(full.join("final.json"), &go).unwrap();
    // The stop came in the hold, after "chunk 2" was printed: the checkpoint
    // is at the last sweep (1500), and what the script did after that sweep
    // is done again, so both resumed runs print from "chunk 2" on.
    for (ck, after) in [("ck_1500.json", "chunk 1:"), ("ck_1400.json", "chunk 1:")] {
        let out = d.join(format!("from_{ck}"));
        let r = run(&s, &out, &["--resume", part.join(ck).to_str().unwrap()]);
        assert!(
            r.status.success(),
            "{ck}: {}",
            String::from_utf8_lossy(&r.stderr)
        );
        let printed = String::from_utf8_lossy(&r.stdout);
        assert!(printed.ends_with("total 3000\n"), "{ck}: {printed}");
        assert_eq!(printed, lines_after(&reference.stdout, after), "{ck}");
        assert_same_files(&full, &out, &["final.json"]);
    }
}

/// An annealing schedule (kT lowered between sweep calls) resumed from
/// periodic checkpoints inside a call and at a call's end (where the next
/// statement changes kT) continues exactly; the checkpoint records the
/// schedule's changes so far.
#[test]
fn an_annealing_schedule_resumes_exactly() {
    const ANNEAL: &str = r#"
let mesh = icosphere(2, icosphere_radius(2, 1.2));
let e = helfrich(#{ kappa: 5.0 });
let mc = metropolis(mesh, e, #{ l_min: 1.0, l_max: 1.7, seed: 2, kT: 2.0 });
for k in 0..6 {
    mc.kT = 2.0 - 0.3 * k;
    mc.sweep(100);
    print(`kT ${mc.kT}: sweep ${mc.sweeps} E ${mc.energy}`);
}
mc.step = 0.05;
mc.run(700, 50);
save_egg(mesh, "final.json");
save_trace(mc, "trace.csv");
"#;
    let d = tmp("anneal");
    let s = script_with(&d, ANNEAL);
    let full = d.join("full");
    let reference = run(
        &s,
        &full,
        &[
            "--checkpoint-every",
            "50",
            "--checkpoint",
            "ck_{sweep}.json",
        ],
    );
    assert!(
        reference.status.success(),
        "{}",
        String::from_utf8_lossy(&reference.stderr)
    );
    let ck = RunCheckpoint::load(&full.join("ck_300.json")).unwrap();
    let changes: Vec<(u64, String, f64)> = ck.updaters[0]
        .changes
        .iter()
        .map(|c| (c.sweep, c.name.clone(), c.value))
        .collect();
    assert_eq!(
        changes,
        [
            (0, "kT".to_string(), 2.0),
            (100, "kT".into(), 2.0 - 0.3),
            (200, "kT".into(), 2.0 - 0.3 * 2.0)
        ]
    );
    let text = String::from_utf8_lossy(&reference.stdout).into_owned();
    // Lines printed from the one reporting `sweep 300` on (both checkpoints
    // are before it), and none after the one inside the final `mc.run`.
    let k = text
        .lines()
        .position(|l| l.contains(": sweep 300 "))
        .unwrap();
    let from_300: String = text.lines().skip(k).map(|l| format!("{l}\n")).collect();
    for (n, want) in [
        (250, from_300.as_str()),
        (300, from_300.as_str()),
        (650, ""),
    ] {
        let out = d.join(format!("from_{n}"));
        let r = run(
            &s,
            &out,
            &[
                "--resume",
                full.join(format!("ck_{n}.json")).to_str().unwrap(),
            ],
        );
        assert!(
            r.status.success(),
            "{n}: {}",
            String::from_utf8_lossy(&r.stderr)
        );
        assert_same_files(&full, &out, &["final.json", "trace.csv", "ck_700.json"]);
        assert_eq!(
            String::from_utf8_lossy(&r.stdout),
            want,
            "printed after resuming from {n}"
        );
    }
}

/// `--set SWEEPS=…` on resume extends a finished run; any other change of
/// the run's options is refused with every difference listed, and so is a
/// checkpoint from another script or scene.
#[test]
fn extending_a_run_and_refusing_other_runs() {
    let d = tmp("extend");
    let s = script(&d);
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
    let longer = d.join("longer");
    let r = run(&s, &longer, &["--set", "SWEEPS=500"]);
    assert!(r.status.success());
    // Extend the finished 300-sweep run to 500.
    let b = d.join("b");
    let ck = a.join("ck_300.json");
    let r = common::flippy()
        .args(["run", s.to_str().unwrap(), "--out", b.to_str().unwrap()])
        .args(["--set", "SWEEPS=500", "--resume", ck.to_str().unwrap()])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(r.status.success(), "{err}");
    assert!(err.contains("extending the run: SWEEPS 300 → 500"), "{err}");
    assert_same_files(&longer, &b, &["final.json", "trace.csv"]);
    assert!(
        b.join("ck_500.json").exists(),
        "the checkpoint options were reapplied"
    );

    // Shrinking the total, another seed, other checkpoint options: all listed.
    let r = run(
        &s,
        &d.join("c"),
        &[
            "--set",
            "SWEEPS=200",
            "--seed",
            "5",
            "--checkpoint-every",
            "7",
            "--checkpoint",
            "x.json",
            "--resume",
            ck.to_str().unwrap(),
        ],
    );
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{err}");
    for want in [
        "--set SWEEPS=200: the checkpointed run had SWEEPS=300",
        "--seed 5: the checkpointed run had no --seed",
        "--checkpoint-every 7: the checkpointed run had --checkpoint-every 100",
        "--checkpoint x.json: the checkpointed run had --checkpoint ck_{sweep}.json",
    ] {
        assert!(err.contains(want), "`{want}` missing in\n{err}");
    }

    // Another script (252 nodes, l_max 1.6, seed 9 — the issue's case).
    let other = write_script(
        &d,
        "other.rhai",
        &SCRIPT
            .replace(
                "icosphere(3, icosphere_radius(3, 1.2))",
                "icosphere(4, icosphere_radius(4, 1.2))",
            )
            .replace("l_max: 1.7", "l_max: 1.6"),
    );
    let r = run(&other, &d.join("o"), &["--resume", ck.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{err}");
    assert!(
        err.contains("script: the checkpoint was written by another script"),
        "{err}"
    );
    assert!(!d.join("o/final.json").exists());
    // The same check on the scene, where the script identity is not known
    // (a library host): every differing parameter is named.
    let host = ScriptHost::new(RunOptions {
        out_dir: d.join("lib"),
        quiet: true,
        resume: Some(ck.clone()),
        ..RunOptions::default()
    });
    let src = std::fs::read_to_string(&other).unwrap();
    let e = host
        .run_source("other.rhai", &src, &mut rhai::Scope::new())
        .unwrap_err();
    for want in [
        "nodes: 162 in the checkpoint, 252 now",
        "params.l_max: 1.7 in the checkpoint, 1.6 now",
    ] {
        assert!(e.contains(want), "`{want}` missing in\n{e}");
    }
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

/// A script that makes a new updater per stage (as `scripts/annealing.rhai`
/// does) keeps every periodic checkpoint: `{sweep}` is the run's total
/// sweep count, so stage 2's checkpoints do not overwrite stage 1's (each
/// updater's own count restarts at 0), the highest-numbered file is the
/// newest, and each resumes to the uninterrupted run's outputs.
#[test]
fn stages_with_their_own_updaters_keep_every_checkpoint() {
    const STAGES: &str = r#"
let mesh = icosphere(2, icosphere_radius(2, 1.2));
let V0 = mesh.volume;
let mc = ();
for stage in 1..=3 {
    let e = helfrich(#{ kappa: 5.0 }) + volume_constraint(#{ k: 100.0, target: V0 * (1.0 - 0.05 * stage) });
    mc = metropolis(mesh, e, #{ l_min: 1.0, l_max: 1.7, seed: 20 + stage });
    mc.sweep(100);
    print(`stage ${stage}: E ${mc.energy}`);
}
save_egg(mesh, "final.json");
save_trace(mc, "trace.csv");
"#;
    let d = tmp("stages");
    let s = script_with(&d, STAGES);
    let full = d.join("full");
    let reference = run(
        &s,
        &full,
        &[
            "--checkpoint-every",
            "50",
            "--checkpoint",
            "ck_{sweep}.json",
        ],
    );
    assert!(
        reference.status.success(),
        "{}",
        String::from_utf8_lossy(&reference.stderr)
    );
    let mut names: Vec<String> = std::fs::read_dir(&full)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with("ck_"))
        .collect();
    names.sort_by_key(|n| n[3..n.len() - 5].parse::<u64>().unwrap());
    assert_eq!(
        names,
        [
            "ck_50.json",
            "ck_100.json",
            "ck_150.json",
            "ck_200.json",
            "ck_250.json",
            "ck_300.json"
        ],
        "one checkpoint per 50 sweeps of the run"
    );
    // Each file is the run at that point: its updater count grows with the number.
    for (k, n) in names.iter().enumerate() {
        let ck = RunCheckpoint::load(&full.join(n)).unwrap();
        assert_eq!(
            ck.updaters.len(),
            k / 2 + 1,
            "{n} holds the run in stage {}",
            k / 2 + 1
        );
    }
    for n in [50, 150, 250] {
        let out = d.join(format!("from_{n}"));
        let r = run(
            &s,
            &out,
            &[
                "--resume",
                full.join(format!("ck_{n}.json")).to_str().unwrap(),
            ],
        );
        assert!(
            r.status.success(),
            "{n}: {}",
            String::from_utf8_lossy(&r.stderr)
        );
        assert_same_files(&full, &out, &["final.json", "trace.csv", "ck_300.json"]);
    }
}
