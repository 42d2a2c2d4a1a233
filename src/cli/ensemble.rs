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
use crate::ensemble::ranks::{share, Note, Peers, Plan, Solo};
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

/// Run an ensemble; returns the exit code. Started by an MPI launcher (a
/// build with the `mpi` feature), this process is one rank of it.
pub fn ensemble(args: EnsembleArgs) -> i32 {
    #[cfg(feature = "mpi")]
    if let Some(mut peers) = crate::ensemble::mpi::MpiPeers::launched() {
        return ensemble_on(args, &mut peers);
    }
    ensemble_on(args, &mut Solo)
}

/// Run an ensemble as one of `peers`: rank 0 checks the command, plans,
/// reports and writes the manifest and summary; every rank runs its share
/// (see `ensemble::ranks` for the protocol).
pub fn ensemble_on(args: EnsembleArgs, peers: &mut dyn Peers) -> i32 {
    if peers.rank() != 0 {
        return follow(&args, peers);
    }
    let prepared = prepare(&args);
    // Every rank learns the plan, or that there is none, so none waits.
    let note = Note::Plan(match &prepared {
        Ok(Some(p)) => Ok(Some(p.plan.clone())),
        Ok(None) => Ok(None),
        Err(e) => Err(e.clone()),
    });
    for r in 1..peers.size() {
        peers.send(r, &note);
    }
    let code = match prepared {
        Ok(Some(p)) => lead(&args, p, peers).unwrap_or_else(|e| {
            eprintln!("error: {e}");
            2
        }),
        Ok(None) => 0,
        Err(e) => {
            eprintln!("error: {e}");
            return 2;
        }
    };
    for r in 1..peers.size() {
        peers.send(r, &Note::Exit(code));
    }
    code
}

/// The record of member `m` in its directory, or a pending one.
fn record_of(out: &Path, m: &Member, argv: &[String]) -> Result<MemberRecord, String> {
    Ok(MemberRecord::load(&out.join(&m.dir))?.unwrap_or_else(|| {
        let mut r = MemberRecord::new(m, argv.to_vec());
        r.status = Status::Pending;
        r
    }))
}

/// What rank 0 prepared: the plan and what it needs to report and finish.
struct Prepared {
    plan: Plan,
    members: Vec<Member>,
    argvs: Vec<Vec<String>>,
    manifest: Manifest,
    skipped: usize,
}

/// Check the command and `--out`, write the manifest, and list what to run;
/// `None` after `--list`.
fn prepare(args: &EnsembleArgs) -> Result<Option<Prepared>, String> {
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
        return Ok(None);
    }
    // Checked here, so that every rank can parse it.
    args.max_time.as_deref().map(parse_duration).transpose()?;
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
        .map(|(m, a)| record_of(&out, m, a))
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
    let setup = Setup {
        script_name: args.script.display().to_string(),
        source,
        out,
        checkpoint_every: args.checkpoint_every,
    };
    Ok(Some(Prepared {
        plan: Plan { setup, jobs },
        members,
        argvs,
        manifest,
        skipped,
    }))
}

/// Stop requests of this process: signals raise flags (a second SIGINT /
/// SIGTERM exits at once), and the time limit.
struct Stops {
    sig_int: Arc<AtomicBool>,
    sig_term: Arc<AtomicBool>,
    sig_usr1: Arc<AtomicBool>,
    t0: Instant,
    max_time: Option<Duration>,
}

impl Stops {
    fn install(max_time: Option<Duration>) -> Stops {
        let s = Stops {
            sig_int: Arc::new(AtomicBool::new(false)),
            sig_term: Arc::new(AtomicBool::new(false)),
            sig_usr1: Arc::new(AtomicBool::new(false)),
            t0: Instant::now(),
            max_time,
        };
        #[cfg(unix)]
        {
            use signal_hook::consts::{SIGINT, SIGTERM, SIGUSR1};
            use signal_hook::flag;
            let _ = flag::register_conditional_shutdown(SIGINT, 130, s.sig_int.clone());
            let _ = flag::register_conditional_shutdown(SIGTERM, 143, s.sig_term.clone());
            let _ = flag::register(SIGINT, s.sig_int.clone());
            let _ = flag::register(SIGTERM, s.sig_term.clone());
            let _ = flag::register(SIGUSR1, s.sig_usr1.clone());
        }
        s
    }

    /// The request, if one was made.
    fn reason(&self) -> Option<&'static str> {
        if self.sig_int.load(Ordering::SeqCst) {
            Some("SIGINT")
        } else if self.sig_term.load(Ordering::SeqCst) {
            Some("SIGTERM")
        } else if self.sig_usr1.load(Ordering::SeqCst) {
            Some("SIGUSR1")
        } else if self.max_time.is_some_and(|m| self.t0.elapsed() >= m) {
            Some("--max-time")
        } else {
            None
        }
    }
}

/// Rank 0's view of the whole ensemble: the progress bar and the records of
/// members that ended (on any rank).
struct Progress {
    bar: ProgressBar,
    lines: bool,
    quiet: bool,
    dirs: Vec<String>,
    running: usize,
    failed: usize,
    done: usize,
    records: Vec<MemberRecord>,
}

impl Progress {
    fn new(dirs: Vec<String>, quiet: bool) -> Progress {
        let bar = if quiet {
            ProgressBar::hidden()
        } else {
            ProgressBar::new(dirs.len() as u64)
        };
        bar.set_style(
            ProgressStyle::with_template("{bar:30} {pos}/{len} members  {msg}  ETA {eta}")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        // A hidden bar (stderr not a terminal) prints nothing, not even println.
        let lines = !quiet && bar.is_hidden();
        Progress {
            bar,
            lines,
            quiet,
            dirs,
            running: 0,
            failed: 0,
            done: 0,
            records: Vec::new(),
        }
    }

    fn say(&self, msg: String) {
        if self.lines {
            eprintln!("{msg}");
        } else if !self.quiet {
            self.bar.println(msg);
        }
    }

    /// Job `k` of the plan started or ended (`Event` indices are the plan's).
    fn event(&mut self, ev: Event) {
        match ev {
            Event::Started(_) => self.running += 1,
            Event::Finished(k, rec) => {
                self.running = self.running.saturating_sub(1);
                let dir = &self.dirs[k];
                match rec.status {
                    Status::Done => {
                        self.done += 1;
                        self.bar.inc(1);
                        if self.lines {
                            eprintln!(
                                "[ensemble] done {dir} ({:.1} s) [{}/{}]",
                                rec.wall_seconds,
                                self.done + self.failed,
                                self.dirs.len()
                            );
                        }
                    }
                    Status::Failed => {
                        self.failed += 1;
                        self.bar.inc(1);
                        let first = rec.message.as_deref().unwrap_or("").lines().next();
                        self.bar
                            .println(format!("[ensemble] FAILED {dir}: {}", first.unwrap_or("")));
                    }
                    _ => {
                        if self.lines {
                            eprintln!(
                                "[ensemble] stopped {dir}: {}",
                                rec.message.as_deref().unwrap_or("")
                            );
                        }
                    }
                }
                self.records.push(rec);
            }
        }
        self.bar
            .set_message(format!("running {}  failed {}", self.running, self.failed));
    }
}

/// One process's part of a run: its share of the plan, the notes it
/// exchanges, and the stop it raises for its members.
struct Session<'a> {
    peers: &'a mut dyn Peers,
    stops: Stops,
    stop: Arc<AtomicBool>,
    reason: Option<String>,
    /// Rank 0 only.
    progress: Option<Progress>,
    /// Rank 0: how many other ranks have ended their share.
    ended: usize,
    /// Rank ≠ 0: the exit code rank 0 sent.
    exit: Option<i32>,
}

impl Session<'_> {
    /// Stop every member (of every rank) at its next sweep.
    fn request_stop(&mut self, why: String) {
        if self.stop.load(Ordering::SeqCst) {
            return;
        }
        self.stop.store(true, Ordering::SeqCst);
        if let Some(p) = &self.progress {
            p.say(format!(
                "[ensemble] {why}: stopping every member at its next sweep (checkpoints in their directories)"
            ));
            for r in 1..self.peers.size() {
                self.peers.send(r, &Note::Stop(why.clone()));
            }
        } else {
            self.peers.send(0, &Note::Stop(why.clone()));
        }
        self.reason = Some(why);
    }

    /// A start or finish of job `k` of the plan on this process.
    fn local(&mut self, ev: Event) {
        match &mut self.progress {
            Some(p) => p.event(ev),
            None => self.peers.send(
                0,
                &match ev {
                    Event::Started(k) => Note::Started(k),
                    Event::Finished(k, rec) => Note::Finished(k, rec),
                },
            ),
        }
    }

    /// Take the notes that have arrived, and this process's own stop
    /// requests; true if anything arrived.
    fn pump(&mut self) -> bool {
        let mut any = false;
        while let Some((_, note)) = self.peers.poll() {
            any = true;
            match note {
                Note::Started(k) => {
                    if let Some(p) = &mut self.progress {
                        p.event(Event::Started(k));
                    }
                }
                Note::Finished(k, rec) => {
                    if let Some(p) = &mut self.progress {
                        p.event(Event::Finished(k, rec));
                    }
                }
                Note::Stop(why) if self.progress.is_some() => self.request_stop(why),
                Note::Stop(why) => {
                    // From rank 0, which has told every rank.
                    if !self.stop.swap(true, Ordering::SeqCst) {
                        self.reason = Some(why);
                    }
                }
                Note::Ended => self.ended += 1,
                Note::Exit(code) => self.exit = Some(code),
                Note::Plan(_) | Note::Sync => {}
            }
        }
        if let Some(r) = self.stops.reason() {
            self.request_stop(r.to_string());
        }
        any
    }

    /// Run this process's share of `plan` on `workers` threads.
    fn run(&mut self, plan: &Plan, workers: usize) {
        let mine = share(plan.jobs.len(), self.peers.rank(), self.peers.size());
        let jobs: Vec<Job> = mine.iter().map(|&k| plan.jobs[k].clone()).collect();
        let stop = self.stop.clone();
        run_pool(&plan.setup, &jobs, workers, &stop, |ev| {
            match ev {
                Some(Event::Started(j)) => self.local(Event::Started(mine[j])),
                Some(Event::Finished(j, rec)) => self.local(Event::Finished(mine[j], rec)),
                None => {}
            }
            self.pump();
        });
    }

    /// Rank 0: wait until every other rank's share has ended; other ranks:
    /// say this one's has, and wait for the exit code.
    fn wait(&mut self) {
        if self.progress.is_some() {
            while self.ended + 1 < self.peers.size() {
                if !self.pump() {
                    std::thread::sleep(Duration::from_millis(50));
                }
            }
        } else {
            self.peers.send(0, &Note::Ended);
            while self.exit.is_none() {
                if !self.pump() {
                    std::thread::sleep(Duration::from_millis(50));
                }
            }
        }
    }
}

/// A rank other than 0: receive the plan, run its share, exit as rank 0 says.
fn follow(args: &EnsembleArgs, peers: &mut dyn Peers) -> i32 {
    let plan = loop {
        match peers.poll() {
            Some((_, Note::Plan(p))) => break p,
            Some(_) => {}
            None => std::thread::sleep(Duration::from_millis(20)),
        }
    };
    // Rank 0 reports a refused command; --list ran nothing.
    let plan = match plan {
        Ok(Some(p)) => p,
        Ok(None) => return 0,
        Err(_) => return 2,
    };
    let max_time = args
        .max_time
        .as_deref()
        .and_then(|s| parse_duration(s).ok());
    let workers = args.jobs.unwrap_or_else(|| peers.default_workers()).max(1);
    let mut s = Session {
        peers,
        stops: Stops::install(max_time),
        stop: Arc::new(AtomicBool::new(false)),
        reason: None,
        progress: None,
        ended: 0,
        exit: None,
    };
    s.run(&plan, workers);
    s.wait();
    s.exit.unwrap_or(2)
}

/// Rank 0 (or a thread run): run its share, gather every rank's, and write
/// the manifest and summary.
fn lead(args: &EnsembleArgs, p: Prepared, peers: &mut dyn Peers) -> Result<i32, String> {
    let Prepared {
        plan,
        members,
        argvs,
        mut manifest,
        skipped,
    } = p;
    let out = plan.setup.out.clone();
    let jobs = &plan.jobs;
    let workers = args.jobs.unwrap_or_else(|| peers.default_workers()).max(1);
    let resuming = jobs.iter().filter(|j| j.resume.is_some()).count();
    if !args.quiet {
        let at_once = match peers.size() {
            1 => format!("{} at once", workers.min(jobs.len().max(1))),
            n => format!("on {n} MPI ranks, {workers} at once on rank 0"),
        };
        eprintln!(
            "ensemble: {} members, {} to run ({} resumed), {} finished before; {at_once}; output in {}",
            members.len(),
            jobs.len(),
            resuming,
            skipped,
            out.display()
        );
    }
    let max_time = args.max_time.as_deref().map(parse_duration).transpose()?;
    let dirs = jobs.iter().map(|j| j.member.dir.clone()).collect();
    let mut s = Session {
        peers,
        stops: Stops::install(max_time),
        stop: Arc::new(AtomicBool::new(false)),
        reason: None,
        progress: Some(Progress::new(dirs, args.quiet)),
        ended: 0,
        exit: None,
    };
    s.run(&plan, workers);
    s.wait();
    let progress = s.progress.take().expect("rank 0 keeps the progress");
    progress.bar.finish_and_clear();
    let stop_reason = s.reason.take();

    // The manifest and summary: the records the ranks sent for the members
    // they ran, and every other member's status file (written earlier, or by
    // other processes, e.g. job-array tasks with --member).
    manifest.members = members
        .iter()
        .zip(&argvs)
        .map(
            |(m, a)| match progress.records.iter().rev().find(|r| r.dir == m.dir) {
                Some(r) => Ok(r.clone()),
                None => record_of(&out, m, a),
            },
        )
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
    Ok(match stop_reason.as_deref() {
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
