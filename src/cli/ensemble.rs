//! `flippy ensemble`: run a script over a grid of `--set` values and seed
//! replicates on all cores, with one progress bar, a manifest, a summary,
//! clean stops (Ctrl-C, SIGTERM, SIGUSR1, --max-time) and reruns that skip
//! finished members and resume stopped ones.
//!
//! Exit codes: 0 all members done; 1 a member failed (the others finished);
//! 2 bad input or a refused rerun; 75 stopped by --max-time or SIGUSR1 with
//! members left (rerun the same command); 130 / 143 stopped by SIGINT / SIGTERM.

use crate::ensemble::manifest::{
    save_summary, shell_join, Manifest, MemberRecord, Status, CHECKPOINT_FILE,
};
use crate::ensemble::runner::{resume_point, run_pool, Event, Job, Setup};
use crate::ensemble::spec::{self, fnv1a64, Grid, Member};
use crate::ensemble::GIT_COMMIT;
use crate::script::overrides::declared_consts;
use indicatif::{ProgressBar, ProgressStyle};
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// What `flippy ensemble` was asked to do.
#[derive(Debug, Clone)]
pub struct EnsembleArgs {
    /// The script.
    pub script: PathBuf,
    /// `--grid NAME=…` specs.
    pub grids: Vec<String>,
    /// `--set NAME=VALUE` for every member.
    pub sets: Vec<(String, String)>,
    /// Replicates per grid point.
    pub seeds: u64,
    /// Base seed.
    pub seed: u64,
    /// Output directory.
    pub out: PathBuf,
    /// Members run at once (None: all cores).
    pub jobs: Option<usize>,
    /// Each member's checkpoint interval in sweeps.
    pub checkpoint_every: u64,
    /// Stop cleanly after this long.
    pub max_time: Option<String>,
    /// Accept a grid or seed list that is a superset of the previous one.
    pub extend: bool,
    /// Run only this member (index in the enumeration).
    pub member: Option<usize>,
    /// Rerun failed members.
    pub retry_failed: bool,
    /// Print the members and their commands, run nothing.
    pub list: bool,
    /// No progress output.
    pub quiet: bool,
    /// The command line, for the manifest.
    pub command_line: Vec<String>,
}

/// Parse `90`, `90s`, `15m`, `2h`, `1h30m`, `1d` into a duration.
pub fn parse_duration(s: &str) -> Result<Duration, String> {
    let bad = || format!("--max-time {s}: expected a duration such as 90s, 45m, 2h or 1h30m");
    let t = s.trim();
    if let Ok(x) = t.parse::<f64>() {
        return if x >= 0.0 && x.is_finite() {
            Ok(Duration::from_secs_f64(x))
        } else {
            Err(bad())
        };
    }
    let mut total = 0.0;
    let mut num = String::new();
    for c in t.chars() {
        if c.is_ascii_digit() || c == '.' {
            num.push(c);
        } else {
            let unit = match c {
                's' => 1.0,
                'm' => 60.0,
                'h' => 3600.0,
                'd' => 86400.0,
                _ => return Err(bad()),
            };
            let x: f64 = num.parse().map_err(|_| bad())?;
            total += x * unit;
            num.clear();
        }
    }
    if !num.is_empty() || t.is_empty() {
        return Err(bad());
    }
    Ok(Duration::from_secs_f64(total))
}

/// The `flippy run` command that reproduces member `m` alone.
fn member_argv(script: &Path, out: &Path, m: &Member, checkpoint_every: u64) -> Vec<String> {
    let mut a = vec![
        "flippy".to_string(),
        "run".into(),
        script.display().to_string(),
    ];
    for (k, v) in &m.sets {
        a.push("--set".into());
        a.push(format!("{k}={v}"));
    }
    a.extend([
        "--seed".into(),
        m.seed.to_string(),
        "--out".into(),
        out.join(&m.dir).display().to_string(),
        "--checkpoint-every".into(),
        checkpoint_every.to_string(),
    ]);
    a
}

/// Lines that differ between two versions of a script, for the refusal
/// message: changed constants by name, then the first changed lines.
fn describe_change(old: &str, new: &str) -> String {
    let mut out = Vec::new();
    let oc = declared_consts(old);
    let nc = declared_consts(new);
    for (_, (name, v)) in &nc {
        match oc.iter().find(|(_, (n, _))| n == name) {
            Some((_, (_, ov))) if ov != v => out.push(format!("const {name}: {ov} → {v}")),
            None => out.push(format!("const {name} added")),
            _ => {}
        }
    }
    for (_, (name, _)) in &oc {
        if !nc.iter().any(|(_, (n, _))| n == name) {
            out.push(format!("const {name} removed"));
        }
    }
    let (ol, nl): (Vec<&str>, Vec<&str>) = (old.lines().collect(), new.lines().collect());
    let mut shown = 0;
    for k in 0..ol.len().max(nl.len()) {
        let (a, b) = (ol.get(k).copied(), nl.get(k).copied());
        if a != b && shown < 3 {
            out.push(format!(
                "line {}: `{}` → `{}`",
                k + 1,
                a.unwrap_or("").trim(),
                b.unwrap_or("").trim()
            ));
            shown += 1;
        }
    }
    if ol.len() != nl.len() {
        out.push(format!("{} lines → {} lines", ol.len(), nl.len()));
    }
    out.join("; ")
}

/// Why a rerun in an existing --out is refused, if it is.
fn check_rerun(
    prev: &Manifest,
    now: &Manifest,
    old_source: Option<&str>,
    new_source: &str,
    extend: bool,
    out: &Path,
) -> Result<(), String> {
    let at = out.display();
    if prev.script_hash != now.script_hash {
        let what = old_source
            .map(|o| describe_change(o, new_source))
            .unwrap_or_else(|| "(no copy of the earlier script to compare)".into());
        return Err(format!(
            "the script {} changed since the ensemble in {at} was started: {what}. Use a new --out, or restore the script",
            now.script
        ));
    }
    let mut diffs = Vec::new();
    if prev.base_seed != now.base_seed {
        diffs.push(format!("--seed {} → {}", prev.base_seed, now.base_seed));
    }
    if prev.fixed != now.fixed {
        diffs.push(format!("--set {:?} → {:?}", prev.fixed, now.fixed));
    }
    if prev.checkpoint_every != now.checkpoint_every {
        diffs.push(format!(
            "--checkpoint-every {} → {}",
            prev.checkpoint_every, now.checkpoint_every
        ));
    }
    let names = |m: &Manifest| m.grids.iter().map(|g| g.0.clone()).collect::<BTreeSet<_>>();
    if names(prev) != names(now) {
        diffs.push(format!("grid names {:?} → {:?}", names(prev), names(now)));
    }
    if !diffs.is_empty() {
        return Err(format!(
            "this command differs from the one that started the ensemble in {at}: {}",
            diffs.join(", ")
        ));
    }
    let p: BTreeSet<&str> = prev.members.iter().map(|m| m.dir.as_str()).collect();
    let n: BTreeSet<&str> = now.members.iter().map(|m| m.dir.as_str()).collect();
    let missing: Vec<&&str> = p.difference(&n).collect();
    if !missing.is_empty() {
        return Err(format!(
            "the ensemble in {at} has members this command does not ({}); a grid or seed list may only grow (with --extend)",
            missing.iter().map(|s| s.to_string()).collect::<Vec<_>>().join(", ")
        ));
    }
    let added: Vec<&&str> = n.difference(&p).collect();
    if !added.is_empty() && !extend {
        return Err(format!(
            "this command adds {} members to the ensemble in {at} ({}); pass --extend to run them",
            added.len(),
            added
                .iter()
                .map(|s| s.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    Ok(())
}

/// Run an ensemble; returns the exit code.
pub fn ensemble(args: EnsembleArgs) -> i32 {
    match ensemble_inner(args) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e}");
            2
        }
    }
}

fn ensemble_inner(args: EnsembleArgs) -> Result<i32, String> {
    let source = std::fs::read_to_string(&args.script)
        .map_err(|e| format!("cannot read script {}: {e}", args.script.display()))?;
    let grids: Vec<Grid> = args
        .grids
        .iter()
        .map(|g| spec::parse_grid(g))
        .collect::<Result<_, _>>()?;
    let members = spec::members(&source, &args.sets, &grids, args.seeds, args.seed)?;
    if let Some(k) = args.member {
        if k >= members.len() {
            return Err(format!(
                "--member {k}: the ensemble has {} members (0 to {})",
                members.len(),
                members.len() - 1
            ));
        }
    }
    let out = args.out.clone();
    let argvs: Vec<Vec<String>> = members
        .iter()
        .map(|m| member_argv(&args.script, &out, m, args.checkpoint_every))
        .collect();
    if args.list {
        for (m, a) in members.iter().zip(&argvs) {
            println!("{}\t{}\t{}\t{}", m.index, m.dir, m.seed, shell_join(a));
        }
        return Ok(0);
    }
    let max_time = args.max_time.as_deref().map(parse_duration).transpose()?;
    let fixed = members
        .first()
        .map(|m| {
            m.sets
                .iter()
                .filter(|(k, _)| !grids.iter().any(|g| g.name == **k))
                .map(|(k, v)| (k.clone(), v.clone()))
                .collect()
        })
        .unwrap_or_default();
    let record_of = |m: &Member, a: &Vec<String>| -> Result<MemberRecord, String> {
        let dir = out.join(&m.dir);
        Ok(MemberRecord::load(&dir)?.unwrap_or_else(|| {
            let mut r = MemberRecord::new(m, a.clone());
            r.status = Status::Pending;
            r
        }))
    };
    let mut manifest = Manifest {
        command: shell_join(&args.command_line),
        version: env!("CARGO_PKG_VERSION").to_string(),
        git_commit: GIT_COMMIT.to_string(),
        script: args.script.display().to_string(),
        script_hash: format!("{:016x}", fnv1a64(source.as_bytes())),
        base_seed: args.seed,
        fixed,
        grids: grids
            .iter()
            .map(|g| {
                let vals: Vec<String> = g
                    .values
                    .iter()
                    .map(|v| {
                        crate::script::overrides::canonical_value(&source, &g.name, v)
                            .unwrap_or_else(|_| v.clone())
                    })
                    .collect();
                (g.name.clone(), vals)
            })
            .collect(),
        seeds: args.seeds,
        checkpoint_every: args.checkpoint_every,
        members: Vec::new(),
    };
    // The identity check runs on the member list; records are filled below.
    manifest.members = members
        .iter()
        .zip(&argvs)
        .map(|(m, a)| MemberRecord::new(m, a.clone()))
        .collect();
    let script_copy = out.join("script.rhai");
    if let Some(prev) = Manifest::load(&out)? {
        let old = std::fs::read_to_string(&script_copy).ok();
        check_rerun(&prev, &manifest, old.as_deref(), &source, args.extend, &out)?;
    }
    std::fs::create_dir_all(&out)
        .map_err(|e| format!("cannot create output directory {}: {e}", out.display()))?;
    crate::io::atomic::write_atomic(&script_copy, source.as_bytes())
        .map_err(|e| format!("cannot write {}: {e}", script_copy.display()))?;
    manifest.members = members
        .iter()
        .zip(&argvs)
        .map(|(m, a)| record_of(m, a))
        .collect::<Result<_, _>>()?;
    manifest.save(&out)?;

    // What to run: not done (and not failed, unless retried).
    let mut jobs = Vec::new();
    let mut skipped = 0;
    for (k, (m, rec)) in members.iter().zip(&manifest.members).enumerate() {
        if args.member.is_some_and(|j| j != k) {
            continue;
        }
        let status = (rec.status != Status::Pending).then_some(rec.status);
        match status {
            Some(Status::Done) => {
                skipped += 1;
                continue;
            }
            Some(Status::Failed) if !args.retry_failed => {
                skipped += 1;
                continue;
            }
            _ => {}
        }
        let dir = out.join(&m.dir);
        let resume = resume_point(&dir, status);
        if resume.is_none() && status == Some(Status::Failed) {
            let _ = std::fs::remove_file(dir.join(CHECKPOINT_FILE));
        }
        jobs.push(Job {
            member: m.clone(),
            argv: argvs[k].clone(),
            resume,
            prior_wall: if status == Some(Status::Failed) {
                0.0
            } else {
                rec.wall_seconds
            },
        });
    }
    let workers = args
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .max(1);
    let resuming = jobs.iter().filter(|j| j.resume.is_some()).count();
    if !args.quiet {
        eprintln!(
            "ensemble: {} members, {} to run ({} resumed), {} finished before; {} at once; output in {}",
            members.len(),
            jobs.len(),
            resuming,
            skipped,
            workers.min(jobs.len().max(1)),
            out.display()
        );
    }

    // Stop requests: signals raise flags; the monitor turns them into the
    // members' shared stop flag. A second SIGINT / SIGTERM exits at once.
    let stop = Arc::new(AtomicBool::new(false));
    let sig_int = Arc::new(AtomicBool::new(false));
    let sig_term = Arc::new(AtomicBool::new(false));
    let sig_usr1 = Arc::new(AtomicBool::new(false));
    #[cfg(unix)]
    {
        use signal_hook::consts::{SIGINT, SIGTERM, SIGUSR1};
        use signal_hook::flag;
        let _ = flag::register_conditional_shutdown(SIGINT, 130, sig_int.clone());
        let _ = flag::register_conditional_shutdown(SIGTERM, 143, sig_term.clone());
        let _ = flag::register(SIGINT, sig_int.clone());
        let _ = flag::register(SIGTERM, sig_term.clone());
        let _ = flag::register(SIGUSR1, sig_usr1.clone());
    }
    let setup = Setup {
        script_name: args.script.display().to_string(),
        source: source.clone(),
        out: out.clone(),
        checkpoint_every: args.checkpoint_every,
    };
    let bar = if args.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(jobs.len() as u64)
    };
    bar.set_style(
        ProgressStyle::with_template("{bar:30} {pos}/{len} members  {msg}  ETA {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let lines = !args.quiet && bar.is_hidden();
    // A hidden bar (stderr not a terminal) prints nothing, not even println.
    let say = |msg: String| {
        if lines {
            eprintln!("{msg}");
        } else if !args.quiet {
            bar.println(msg);
        }
    };
    let t0 = Instant::now();
    let (mut running, mut failed, mut done) = (0usize, 0usize, 0usize);
    let mut stop_reason: Option<&str> = None;
    run_pool(&setup, &jobs, workers, &stop, |ev| {
        match ev {
            Some(Event::Started(_)) => running += 1,
            Some(Event::Finished(k, rec)) => {
                running -= 1;
                let dir = &jobs[k].member.dir;
                match rec.status {
                    Status::Done => {
                        done += 1;
                        bar.inc(1);
                        if lines {
                            eprintln!(
                                "[ensemble] done {dir} ({:.1} s) [{}/{}]",
                                rec.wall_seconds,
                                done + failed,
                                jobs.len()
                            );
                        }
                    }
                    Status::Failed => {
                        failed += 1;
                        bar.inc(1);
                        let first = rec.message.as_deref().unwrap_or("").lines().next();
                        bar.println(format!("[ensemble] FAILED {dir}: {}", first.unwrap_or("")));
                    }
                    _ => {
                        if lines {
                            eprintln!(
                                "[ensemble] stopped {dir}: {}",
                                rec.message.as_deref().unwrap_or("")
                            );
                        }
                    }
                }
            }
            None => {}
        }
        if !stop.load(Ordering::SeqCst) {
            let reason = if sig_int.load(Ordering::SeqCst) {
                Some("SIGINT")
            } else if sig_term.load(Ordering::SeqCst) {
                Some("SIGTERM")
            } else if sig_usr1.load(Ordering::SeqCst) {
                Some("SIGUSR1")
            } else if max_time.is_some_and(|m| t0.elapsed() >= m) {
                Some("--max-time")
            } else {
                None
            };
            if let Some(r) = reason {
                stop_reason = Some(r);
                stop.store(true, Ordering::SeqCst);
                say(format!(
                    "[ensemble] {r}: stopping every member at its next sweep (checkpoints in their directories)"
                ));
            }
        }
        bar.set_message(format!("running {running}  failed {failed}"));
    });
    bar.finish_and_clear();

    // The manifest and summary from every member's status file (other
    // processes, e.g. job-array tasks with --member, may have written some).
    manifest.members = members
        .iter()
        .zip(&argvs)
        .map(|(m, a)| record_of(m, a))
        .collect::<Result<_, _>>()?;
    manifest.save(&out)?;
    save_summary(&manifest, &out)?;
    let count = |s: Status| manifest.members.iter().filter(|m| m.status == s).count();
    let (n_done, n_failed) = (count(Status::Done), count(Status::Failed));
    let left = manifest.members.len() - n_done - n_failed;
    println!(
        "ensemble: {} members: {n_done} done, {n_failed} failed, {left} not finished; {} and {}",
        manifest.members.len(),
        out.join("manifest.json").display(),
        out.join("summary.csv").display()
    );
    for m in manifest
        .members
        .iter()
        .filter(|m| m.status == Status::Failed)
    {
        let first = m.message.as_deref().unwrap_or("").lines().next();
        println!("  failed {}: {}", m.dir, first.unwrap_or(""));
    }
    // With --member K (a job-array task) the exit code is member K's alone.
    let (relevant_left, relevant_failed) = match args.member {
        Some(k) => (
            manifest.members[k].status != Status::Done,
            manifest.members[k].status == Status::Failed,
        ),
        None => (left > 0, n_failed > 0),
    };
    Ok(match stop_reason {
        Some("SIGINT") => 130,
        Some("SIGTERM") => 143,
        _ if relevant_failed => 1,
        Some(_) if relevant_left => 75,
        _ => 0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn durations() {
        assert_eq!(parse_duration("90").unwrap(), Duration::from_secs(90));
        assert_eq!(parse_duration("1h30m").unwrap(), Duration::from_secs(5400));
        assert_eq!(parse_duration("2d").unwrap(), Duration::from_secs(172800));
        assert!(parse_duration("5 parsecs").is_err());
        assert!(parse_duration("h").is_err());
    }

    #[test]
    fn a_changed_constant_is_named() {
        let d = describe_change(
            "const K = 1.0;\nlet x = 1;\n",
            "const K = 2.0;\nlet x = 1;\n",
        );
        assert!(d.contains("const K: 1.0 → 2.0"), "{d}");
        assert!(d.contains("line 1"), "{d}");
    }
}
