//! Running members: one script engine per member, created on the thread that
//! runs it (Rhai handles and user energies are not `Send`), its prints and
//! notices in the member's log, its stop request from the ensemble's flag.
//! A pool of worker threads takes members in order; the calling thread gets
//! every start and finish as an [`Event`] and may raise the stop flag.

use super::manifest::{MemberRecord, Status, CHECKPOINT_FILE, LOG_FILE};
use super::spec::Member;
use crate::io::checkpoint::{script_hash, RunIdentity};
use crate::script::{
    api_mc_export::write_run_checkpoint, overrides, set_thread_stop_flag, RunOptions, ScriptHost,
};
use rhai::Scope;
use std::cell::RefCell;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::rc::Rc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{mpsc, Arc};
use std::time::{Duration, Instant};

/// What every member shares.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Setup {
    /// The script's name in error messages (its path as given).
    pub script_name: String,
    /// The script's text before overrides.
    pub source: String,
    /// The ensemble's output directory.
    pub out: PathBuf,
    /// Checkpoint interval of each member, sweeps (0 = only on a stop).
    pub checkpoint_every: u64,
}

/// One member to run.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Job {
    /// The member.
    pub member: Member,
    /// Its reproducing `flippy run` command.
    pub argv: Vec<String>,
    /// The checkpoint to resume from (an interrupted member), if any.
    pub resume: Option<PathBuf>,
    /// Wall time of earlier pieces of this member.
    pub prior_wall: f64,
}

/// A member's start or finish, sent to the thread that runs the pool.
#[derive(Debug, Clone)]
pub enum Event {
    /// Job `k` of the list started.
    Started(usize),
    /// Job `k` ended with this record (also saved in its `member.json`).
    Finished(usize, MemberRecord),
}

/// Where a stopped member continues from: the one place an ensemble decides
/// to resume. The member's checkpoint is a run checkpoint, as `flippy run`
/// writes: resuming replays the script with its sweeps fast-forwarded to it
/// (see `script::replay`), so loops and schedules continue exactly.
pub fn resume_point(member_dir: &Path, status: Option<Status>) -> Option<PathBuf> {
    let ck = member_dir.join(CHECKPOINT_FILE);
    match status {
        Some(Status::Interrupted) | Some(Status::Running) if ck.exists() => Some(ck),
        _ => None,
    }
}

/// The `flippy run` options that reproduce a member.
pub fn run_options(setup: &Setup, job: &Job) -> RunOptions {
    RunOptions {
        out_dir: setup.out.join(&job.member.dir),
        seed: Some(job.member.seed),
        checkpoint_every: setup.checkpoint_every,
        checkpoint_path: PathBuf::from(CHECKPOINT_FILE),
        resume: job.resume.clone(),
        quiet: true,
        progress_bar: false,
        max_operations: 0,
        // Confined as its printed `flippy run` command is: writes under its
        // own directory, reads beside the script and there.
        fs: crate::script::sandbox::FsPolicy::confined(
            vec![crate::cli::fs_args::script_dir(Path::new(
                &setup.script_name,
            ))],
            Vec::new(),
        ),
    }
}

/// Run one member on this thread to its end, its failure, or a stop.
pub fn run_member(setup: &Setup, job: &Job, stop: &Arc<AtomicBool>) -> MemberRecord {
    let dir = setup.out.join(&job.member.dir);
    let mut rec = MemberRecord::new(&job.member, job.argv.clone());
    rec.wall_seconds = job.prior_wall;
    let t0 = Instant::now();
    let finish = |mut rec: MemberRecord, status: Status, message: Option<String>| {
        rec.status = status;
        rec.message = message;
        rec.wall_seconds = job.prior_wall + t0.elapsed().as_secs_f64();
        if let Err(e) = rec.save(&dir) {
            rec.status = Status::Failed;
            rec.message = Some(e);
        }
        rec
    };
    if let Err(e) = std::fs::create_dir_all(&dir) {
        return finish(
            rec,
            Status::Failed,
            Some(format!("cannot create {}: {e}", dir.display())),
        );
    }
    if let Err(e) = rec.save(&dir) {
        return finish(rec, Status::Failed, Some(e));
    }
    let log_path = dir.join(LOG_FILE);
    let log = std::fs::OpenOptions::new()
        .create(true)
        .write(true)
        .append(job.resume.is_some())
        .truncate(job.resume.is_none())
        .open(&log_path);
    let mut log = match log {
        Ok(f) => f,
        Err(e) => {
            return finish(
                rec,
                Status::Failed,
                Some(format!("cannot open {}: {e}", log_path.display())),
            )
        }
    };
    if let Some(ck) = &job.resume {
        let _ = writeln!(log, "--- resumed from {} ---", ck.display());
    }
    let sets: Vec<(String, String)> = job
        .member
        .sets
        .iter()
        .map(|(k, v)| (k.clone(), v.clone()))
        .collect();
    let source = match overrides::apply_overrides(&setup.source, &sets) {
        Ok(s) => s,
        Err(e) => return finish(rec, Status::Failed, Some(e)),
    };
    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        set_thread_stop_flag(Some(stop.clone()), log.try_clone().ok());
        let log = Rc::new(RefCell::new(log));
        let mut host = ScriptHost::new(run_options(setup, job));
        // The identity its printed `flippy run` command records, so that
        // the member's checkpoint is that command's checkpoint.
        host.ctx.run.borrow_mut().identity = RunIdentity {
            script: setup.script_name.clone(),
            script_hash: script_hash(&setup.source),
            sets: sets.clone(),
            seed: Some(job.member.seed),
            checkpoint_every: setup.checkpoint_every,
            checkpoint: CHECKPOINT_FILE.to_string(),
        };
        let l = log.clone();
        let c = host.ctx.clone();
        host.engine.on_print(move |s| {
            // A resumed member's prints before its checkpoint are in the log
            // already (written by the run that made the checkpoint).
            if !c.run.borrow().replaying() {
                let _ = writeln!(l.borrow_mut(), "{s}");
            }
        });
        let l = log.clone();
        host.engine.on_debug(move |s, src, pos| {
            let _ = writeln!(l.borrow_mut(), "{} @ {pos:?} | {s}", src.unwrap_or(""));
        });
        // The scope outlives the run: it holds the updaters a stopped
        // member's checkpoint is written from.
        let mut scope = Scope::new();
        let r = host.run_script(&setup.script_name, &source, &mut scope);
        let r = match r {
            Ok(()) => (Status::Done, None),
            Err(f) if f.stopped.is_some() => {
                // As `flippy run` does on a stop: the run checkpoint, taken
                // at the updater that was sweeping.
                let current = host.ctx.run.borrow().current();
                let note = match current {
                    Some(mc) => {
                        let n = mc.read().map(|st| st.updater.sweeps()).unwrap_or(0);
                        let path = host.ctx.checkpoint_path(n);
                        match write_run_checkpoint(&host.ctx, &mc, &path) {
                            Ok(()) => {
                                format!("stopped at sweep {n}; checkpoint {}", path.display())
                            }
                            Err(e) => format!("stopped; the checkpoint failed: {e}"),
                        }
                    }
                    None => "stopped before its first updater".to_string(),
                };
                let _ = writeln!(log.borrow_mut(), "--- {note} ---");
                (Status::Interrupted, Some(note))
            }
            Err(f) => {
                let msg = f.message;
                let _ = writeln!(log.borrow_mut(), "{msg}");
                (Status::Failed, Some(msg))
            }
        };
        let _ = log.borrow_mut().flush();
        r
    }));
    set_thread_stop_flag(None, None);
    let (status, message) = outcome.unwrap_or_else(|p| {
        let what = p
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_else(|| "unknown".into());
        (Status::Failed, Some(format!("panic: {what}")))
    });
    finish(rec, status, message)
}

/// Run `jobs` on `workers` threads, in order; `monitor` is called on this
/// thread with each event, and with `None` at least every 100 ms (to watch
/// signals and time limits). Once `stop` is raised, no further member starts
/// and running ones stop at their next sweep, writing their checkpoints.
pub fn run_pool(
    setup: &Setup,
    jobs: &[Job],
    workers: usize,
    stop: &Arc<AtomicBool>,
    mut monitor: impl FnMut(Option<Event>),
) {
    let next = AtomicUsize::new(0);
    let (tx, rx) = mpsc::channel::<Event>();
    std::thread::scope(|s| {
        for _ in 0..workers.max(1).min(jobs.len().max(1)) {
            let tx = tx.clone();
            let next = &next;
            s.spawn(move || loop {
                if stop.load(Ordering::SeqCst) {
                    break;
                }
                let k = next.fetch_add(1, Ordering::SeqCst);
                let Some(job) = jobs.get(k) else { break };
                let _ = tx.send(Event::Started(k));
                let rec = run_member(setup, job, stop);
                let _ = tx.send(Event::Finished(k, rec));
            });
        }
        drop(tx);
        loop {
            match rx.recv_timeout(Duration::from_millis(100)) {
                Ok(e) => monitor(Some(e)),
                Err(mpsc::RecvTimeoutError::Timeout) => monitor(None),
                Err(mpsc::RecvTimeoutError::Disconnected) => break,
            }
        }
    });
}
