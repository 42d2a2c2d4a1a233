//! `flippy ensemble` as a user runs it (real child processes): members are
//! independent of --jobs and equal to their printed `flippy run` commands, a
//! failing member is recorded while the others finish, --extend runs only the
//! new members, a changed script is refused, and a SIGINT then the same
//! command again gives the bytes of an uninterrupted ensemble.

use crate::common;

use common::{flippy, scratch_dir, write_script, Scratch};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Output, Stdio};
use std::time::{Duration, Instant};

fn tmp(name: &str) -> Scratch {
    scratch_dir("ensemble", name)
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

/// `flippy ensemble script.rhai ARGS` run in `dir`.
pub(crate) fn ensemble(dir: &Path, args: &[&str]) -> Output {
    flippy()
        .current_dir(dir)
        .args(["ensemble", "script.rhai"])
        .args(args)
        .stdin(Stdio::null())
        .output()
        .unwrap()
}

/// A child's stdout and stderr, for assertion messages.
pub(crate) fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

fn manifest(out: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap()
}

/// Every file under `dir` (relative path → bytes) except the ensemble's own
/// bookkeeping (member status, logs), which holds wall times.
fn outputs(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let name = p.file_name().unwrap().to_string_lossy().to_string();
                if ["member.json", "log.txt", "manifest.json"].contains(&name.as_str()) {
                    continue;
                }
                out.insert(
                    p.strip_prefix(dir).unwrap().to_path_buf(),
                    std::fs::read(&p).unwrap(),
                );
            }
        }
    }
    out
}

fn assert_same(a: &BTreeMap<PathBuf, Vec<u8>>, b: &BTreeMap<PathBuf, Vec<u8>>) {
    assert_eq!(
        a.keys().collect::<Vec<_>>(),
        b.keys().collect::<Vec<_>>(),
        "the same files"
    );
    for (k, v) in a {
        assert!(b[k] == *v, "{} differs", k.display());
    }
}

#[test]
fn members_do_not_depend_on_jobs_and_equal_their_flippy_run_commands() {
    let d = tmp("jobs");
    write_script(&d, "script.rhai", SCRIPT);
    let args = [
        "--grid",
        "KAPPA=10,20",
        "--seeds",
        "2",
        "--checkpoint-every",
        "100",
    ];
    let one = ensemble(&d, &[&args[..], &["--jobs", "1", "--out", "one"]].concat());
    assert!(one.status.success(), "{}", text(&one));
    let two = ensemble(&d, &[&args[..], &["--jobs", "2", "--out", "two"]].concat());
    assert!(two.status.success(), "{}", text(&two));
    let (a, b) = (outputs(&d.join("one")), outputs(&d.join("two")));
    assert_same(&a, &b);
    // 4 members × (trace, egg, report, checkpoint) + summary.csv + script copy.
    assert_eq!(a.len(), 4 * 4 + 2, "{:?}", a.keys().collect::<Vec<_>>());

    // Each member alone, by the command the manifest prints.
    let m = manifest(&d.join("one"));
    let members = m["members"].as_array().unwrap();
    assert_eq!(members.len(), 4);
    let mut seeds: Vec<u64> = members
        .iter()
        .map(|x| x["seed"].as_u64().unwrap())
        .collect();
    seeds.dedup();
    assert_eq!(seeds.len(), 4, "distinct seeds");
    for mem in members {
        assert_eq!(mem["status"], "done");
        let argv: Vec<String> = mem["argv"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| s.as_str().unwrap().to_string())
            .collect();
        assert_eq!(argv[..2], ["flippy", "run"]);
        let dir = mem["dir"].as_str().unwrap();
        // The same command, written elsewhere.
        let mut argv = argv[1..].to_vec();
        let k = argv.iter().position(|a| a == "--out").unwrap();
        argv[k + 1] = format!("alone/{dir}");
        let o = flippy()
            .current_dir(&d)
            .args(&argv)
            .arg("--quiet")
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", text(&o));
        let alone = outputs(&d.join("alone").join(dir));
        let member = outputs(&d.join("one").join(dir));
        assert_same(&member, &alone);
        // Its printed lines are in its log, not on the ensemble's terminal.
        let log = std::fs::read_to_string(d.join("one").join(dir).join("log.txt")).unwrap();
        assert!(log.contains("sweep 300 E "), "{log}");
        assert!(!text(&one).contains("sweep 300 E "));
    }
    let summary = std::fs::read_to_string(d.join("one/summary.csv")).unwrap();
    let head = summary.lines().next().unwrap();
    assert_eq!(
        head,
        "member,KAPPA,replicate,seed,status,e_mean,e_err,e_n,energy,v"
    );
    assert_eq!(summary.lines().count(), 5);
}

#[test]
fn a_failing_member_is_recorded_and_the_others_finish() {
    let d = tmp("fail");
    write_script(&d, "script.rhai", SCRIPT);
    let o = ensemble(&d, &["--grid", "FAIL=0,1,2", "--jobs", "2", "--out", "o"]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let m = manifest(&d.join("o"));
    let st: Vec<(&str, &str)> = m["members"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| {
            (
                x["status"].as_str().unwrap(),
                x["message"].as_str().unwrap_or(""),
            )
        })
        .collect();
    assert_eq!(st[0], ("done", ""));
    assert_eq!(st[1].0, "failed");
    assert!(st[1].1.contains("member asked to fail"), "{}", st[1].1);
    assert!(
        st[1].1.contains("script.rhai:8"),
        "names the line: {}",
        st[1].1
    );
    assert_eq!(st[2].0, "failed");
    assert!(st[2].1.contains("`broken` is NaN"), "{}", st[2].1);
    assert!(text(&o).contains("failed FAIL=1_r0"), "{}", text(&o));
    let summary = std::fs::read_to_string(d.join("o/summary.csv")).unwrap();
    assert!(summary.contains(",done,"), "{summary}");
    assert_eq!(summary.matches(",failed,").count(), 2, "{summary}");
    // A rerun skips everything (failed members too, unless --retry-failed).
    let again = ensemble(&d, &["--grid", "FAIL=0,1,2", "--out", "o"]);
    assert_eq!(again.status.code(), Some(1));
    assert!(text(&again).contains("0 to run"), "{}", text(&again));
    let retry = ensemble(
        &d,
        &["--grid", "FAIL=0,1,2", "--out", "o", "--retry-failed"],
    );
    assert!(text(&retry).contains("2 to run"), "{}", text(&retry));
    // A job-array task's exit code is its own member's: member 0 is done.
    let task = ensemble(&d, &["--grid", "FAIL=0,1,2", "--out", "o", "--member", "0"]);
    assert_eq!(task.status.code(), Some(0), "{}", text(&task));
    let task = ensemble(&d, &["--grid", "FAIL=0,1,2", "--out", "o", "--member", "1"]);
    assert_eq!(task.status.code(), Some(1), "{}", text(&task));
}

#[test]
fn extend_runs_only_the_new_members_and_a_changed_script_is_refused() {
    let d = tmp("extend");
    let script = write_script(&d, "script.rhai", SCRIPT);
    let o = ensemble(&d, &["--seeds", "1", "--out", "o"]);
    assert!(o.status.success(), "{}", text(&o));
    let r0 = std::fs::read(d.join("o/r0/member.json")).unwrap();
    let plain = ensemble(&d, &["--seeds", "2", "--out", "o"]);
    assert_eq!(plain.status.code(), Some(2));
    assert!(text(&plain).contains("pass --extend"), "{}", text(&plain));
    let fewer = ensemble(&d, &["--seeds", "2", "--out", "o", "--grid", "KAPPA=10"]);
    assert_eq!(fewer.status.code(), Some(2));
    assert!(text(&fewer).contains("grid names"), "{}", text(&fewer));
    let ext = ensemble(&d, &["--seeds", "2", "--out", "o", "--extend"]);
    assert!(ext.status.success(), "{}", text(&ext));
    assert!(
        text(&ext).contains("1 to run (0 resumed), 1 finished before"),
        "{}",
        text(&ext)
    );
    // r0 was not run again (its status file, with its wall time, is as it was).
    assert_eq!(std::fs::read(d.join("o/r0/member.json")).unwrap(), r0);
    assert_eq!(manifest(&d.join("o"))["members"][1]["status"], "done");
    // A shrunk seed list is refused even with --extend.
    let shrink = ensemble(&d, &["--seeds", "1", "--out", "o", "--extend"]);
    assert_eq!(shrink.status.code(), Some(2));
    assert!(text(&shrink).contains("r1"), "{}", text(&shrink));
    // A changed constant is named.
    std::fs::write(&script, SCRIPT.replace("KAPPA = 10.0", "KAPPA = 12.0")).unwrap();
    let changed = ensemble(&d, &["--seeds", "2", "--out", "o"]);
    assert_eq!(changed.status.code(), Some(2));
    assert!(
        text(&changed).contains("const KAPPA: 10.0 → 12.0"),
        "{}",
        text(&changed)
    );
    // --member K runs member K alone (a job-array task).
    std::fs::write(&script, SCRIPT).unwrap();
    let one = ensemble(
        &d,
        &["--seeds", "3", "--out", "o", "--extend", "--member", "2"],
    );
    assert!(one.status.success(), "{}", text(&one));
    assert!(text(&one).contains("1 to run"), "{}", text(&one));
    assert_eq!(manifest(&d.join("o"))["members"][2]["status"], "done");
}

fn signal(pid: u32, sig: &str) {
    let ok = std::process::Command::new("kill")
        .args([sig, &pid.to_string()])
        .status()
        .unwrap();
    assert!(ok.success());
}

/// Members long enough (≈ 2 s each) to be stopped mid-run.
const LONG: [&str; 10] = [
    "--grid",
    "KAPPA=10,20",
    "--seeds",
    "2",
    "--set",
    "SWEEPS=5000",
    "--checkpoint-every",
    "500",
    "--jobs",
    "2",
];

#[test]
fn sigint_then_the_same_command_gives_the_uninterrupted_bytes() {
    let d = tmp("sigint");
    write_script(&d, "script.rhai", SCRIPT);
    let full = ensemble(&d, &[&LONG[..], &["--out", "full"]].concat());
    assert!(full.status.success(), "{}", text(&full));

    let child = flippy()
        .current_dir(&d)
        .args(["ensemble", "script.rhai"])
        .args(LONG)
        .args(["--out", "cut"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Wait until a member is past its first checkpoint, then Ctrl-C.
    let t0 = Instant::now();
    let first = d.join("cut/KAPPA=10.0_r0/checkpoint.json");
    while !first.exists() && t0.elapsed() < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_millis(20));
    }
    signal(child.id(), "-INT");
    let cut = child.wait_with_output().unwrap();
    assert_eq!(cut.status.code(), Some(130), "{}", text(&cut));
    let m = manifest(&d.join("cut"));
    let stopped: Vec<&serde_json::Value> = m["members"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|x| x["status"] == "interrupted")
        .collect();
    assert!(!stopped.is_empty(), "{}", text(&cut));
    assert!(
        stopped
            .iter()
            .any(|x| x["message"].as_str().unwrap().contains("stopped at sweep")),
        "{stopped:?}"
    );

    let rerun = ensemble(&d, &[&LONG[..], &["--out", "cut"]].concat());
    assert!(rerun.status.success(), "{}", text(&rerun));
    assert!(text(&rerun).contains("resumed"), "{}", text(&rerun));
    assert_same(&outputs(&d.join("full")), &outputs(&d.join("cut")));
}

#[test]
fn max_time_stops_every_member_with_its_checkpoint() {
    let d = tmp("maxtime");
    write_script(&d, "script.rhai", SCRIPT);
    // Members that cannot finish within the limit on any machine.
    let endless: Vec<&str> = LONG
        .iter()
        .map(|&a| {
            if a == "SWEEPS=5000" {
                "SWEEPS=100000000"
            } else {
                a
            }
        })
        .collect();
    let o = ensemble(
        &d,
        &[&endless[..], &["--out", "o", "--max-time", "0.5s"]].concat(),
    );
    assert_eq!(o.status.code(), Some(75), "{}", text(&o));
    assert!(text(&o).contains("--max-time: stopping"), "{}", text(&o));
    let m = manifest(&d.join("o"));
    for x in m["members"].as_array().unwrap() {
        assert!(
            ["interrupted", "pending"].contains(&x["status"].as_str().unwrap()),
            "{x}"
        );
    }
}
