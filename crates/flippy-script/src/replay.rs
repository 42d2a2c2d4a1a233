//! The record of a run that a run checkpoint carries, and the replay that
//! brings a resumed run back to its checkpoint.
//!
//! Every updater a script makes is logged in creation order with how it was
//! made ([`UpdaterOrigin`]), its sweep count and the `kT` / `step`
//! assignments the script made. A resumed run executes the script again from
//! the top with the checkpoint as its *plan*: the k-th updater it makes must
//! be made exactly as the checkpoint's k-th was (else the resume is refused,
//! listing the differences), and its sweep calls that end at or before the
//! sweep count it had at the checkpoint return at once, touching neither the
//! membrane nor the RNG (fast-forward). When its count reaches the
//! checkpoint's, the checkpointed state is installed. The run is back at the
//! checkpoint when the updater the checkpoint was taken at reaches its sweep;
//! until then ("replaying") the script's prints are dropped and its file
//! writes are skipped: that part already ran, and its outputs were written
//! then — from the state of the time, which the replay does not have.
//!
//! Why a replay rather than saving the interpreter: Rhai's scope, loop
//! counters and call stack cannot be serialised, but a deterministic script
//! whose control flow depends only on constants and sweep counts reaches the
//! same point again, and then continues exactly as the uninterrupted run.

use super::api_exchange::{RexHandle, RexState};
use super::handles::{McHandle, McState};
use flippy_io::checkpoint::{
    Checkpoint, LadderRecord, ParamChange, RunCheckpoint, RunIdentity, UpdaterOrigin,
    UpdaterRecord, RUN_CHECKPOINT_FORMAT, RUN_CHECKPOINT_VERSION,
};
use std::cell::RefCell;
use std::rc::{Rc, Weak};

/// Where one logged updater is in a resumed run.
enum Phase {
    /// Running for real (never part of a checkpoint, or its state installed).
    Live,
    /// Fast-forwarding to `target` sweeps; then `state` is installed (or,
    /// for an updater the checkpointed run had already dropped, it is done).
    Replaying {
        target: u64,
        state: Option<Box<Checkpoint>>,
    },
    /// Dropped in the checkpointed run at its current count: sweeping it
    /// further means the script no longer does what that run did.
    Finished,
}

struct Entry {
    origin: UpdaterOrigin,
    handle: Weak<RefCell<McState>>,
    /// Sweeps completed (virtual while replaying).
    sweeps: u64,
    changes: Vec<ParamChange>,
    /// How many of `changes` came from the checkpoint and are still to be
    /// matched by the replay (the script must make them again, in order).
    recorded: usize,
    cursor: usize,
    phase: Phase,
}

/// One logged replica-exchange ladder: like an [`Entry`], counted in
/// exchange rounds, its state the script layer's JSON.
struct LadderEntry {
    origin: serde_json::Value,
    handle: Weak<RefCell<RexState>>,
    /// Rounds completed (virtual while replaying).
    rounds: u64,
    /// Sweeps of all its walkers per round (for the run's sweep total).
    sweeps_per_round: u64,
    phase: LadderPhase,
}

/// Where one logged ladder is in a resumed run (see [`Phase`]).
enum LadderPhase {
    Live,
    Replaying {
        target: u64,
        state: Option<serde_json::Value>,
    },
    Finished,
}

/// What a fast-forwarded ladder call should do.
pub enum LadderAdvance {
    /// Run this many rounds for real.
    Run(u64),
    /// Install this state, then run this many rounds.
    InstallThenRun(serde_json::Value, u64),
}

/// What a fast-forwarded call should do.
pub enum Advance {
    /// Run this many sweeps for real (all of them when not replaying).
    Run(u64),
    /// Run this many after installing `state` on the updater first.
    InstallThenRun(Box<Checkpoint>, u64),
}

/// The run's record of its updaters, and the plan of a resumed run.
#[derive(Default)]
pub struct RunLog {
    /// What the run was asked to do (set by the command line).
    pub identity: RunIdentity,
    entries: Vec<Entry>,
    /// The checkpoint being resumed (its updaters are consumed as the
    /// script makes them again).
    plan: Option<RunCheckpoint>,
    /// The checkpoint's updater it was taken at.
    writer: usize,
    replaying: bool,
    /// Index of the updater that completed the latest sweep.
    last_swept: Option<usize>,
    /// Replica-exchange ladders, in creation order.
    ladders: Vec<LadderEntry>,
    /// The checkpoint's ladder it was taken at (then `writer` is no updater).
    writer_ladder: Option<usize>,
    /// The ladder that completed the latest round, if that was the run's
    /// latest step (a sweep of an updater clears it).
    last_ladder: Option<usize>,
}

fn mismatch(k: usize, what: String) -> String {
    format!(
        "--resume: updater {} (the {} `metropolis(...)`) does not replay as in the checkpointed run: {what}; \
         the script's control flow before the checkpoint must depend only on its constants and sweep counts",
        k + 1,
        ordinal(k + 1)
    )
}

fn ordinal(n: usize) -> String {
    let suffix = match (n % 10, n % 100) {
        (1, x) if x != 11 => "st",
        (2, x) if x != 12 => "nd",
        (3, x) if x != 13 => "rd",
        _ => "th",
    };
    format!("{n}{suffix}")
}

impl RunLog {
    /// Resume `plan`: the script's updaters will be checked against it and
    /// fast-forwarded to it.
    pub fn start_replay(&mut self, plan: RunCheckpoint) {
        self.writer_ladder = plan.writer_ladder;
        // A checkpoint taken in a ladder's round: no updater is its writer.
        self.writer = if plan.writer_ladder.is_some() {
            usize::MAX
        } else {
            plan.writer
        };
        self.replaying = true;
        self.plan = Some(plan);
        flippy_io::atomic::hold_outputs(true);
    }

    /// Whether a resumed run has not yet reached its checkpoint (prints and
    /// file writes are then dropped).
    pub fn replaying(&self) -> bool {
        self.replaying
    }

    /// Whether this run was resumed from a checkpoint.
    pub fn resumed(&self) -> bool {
        self.plan.is_some()
    }

    fn index_of(&self, mc: &McHandle) -> Option<usize> {
        let p = Rc::as_ptr(&mc.0);
        self.entries.iter().position(|e| e.handle.as_ptr() == p)
    }

    /// Log a new updater; in a resumed run, check it against the
    /// checkpoint's updater of the same rank. Returns the state to install
    /// now, when the checkpoint's updater was at the sweep this one starts at.
    pub fn created(
        &mut self,
        mc: &McHandle,
        origin: UpdaterOrigin,
        sweeps: u64,
    ) -> Result<Option<Box<Checkpoint>>, String> {
        let k = self.entries.len();
        let mut entry = Entry {
            origin,
            handle: Rc::downgrade(&mc.0),
            sweeps,
            changes: Vec::new(),
            recorded: 0,
            cursor: 0,
            phase: Phase::Live,
        };
        let planned = self
            .plan
            .as_mut()
            .and_then(|p| p.updaters.get_mut(k))
            .map(|r| UpdaterRecord {
                origin: r.origin.clone(),
                sweeps: r.sweeps,
                changes: std::mem::take(&mut r.changes),
                state: r.state.take(),
            });
        if let Some(rec) = planned {
            let diffs = rec.origin.differences(&entry.origin);
            if !diffs.is_empty() {
                return Err(format!(
                    "--resume: the script's {} updater is not the checkpoint's:\n  {}",
                    ordinal(k + 1),
                    diffs.join("\n  ")
                ));
            }
            if rec.sweeps < sweeps {
                return Err(mismatch(
                    k,
                    format!(
                        "it starts at sweep {sweeps}, after the checkpoint's {}",
                        rec.sweeps
                    ),
                ));
            }
            entry.recorded = rec.changes.len();
            entry.changes = rec.changes;
            entry.phase = Phase::Replaying {
                target: rec.sweeps,
                state: rec.state.map(Box::new),
            };
        }
        self.entries.push(entry);
        Ok(self.reached(k))
    }

    /// After a fast-forward: an updater at its checkpoint count takes its
    /// state (returned, to be installed), or is done.
    fn reached(&mut self, k: usize) -> Option<Box<Checkpoint>> {
        let e = &mut self.entries[k];
        let Phase::Replaying { target, .. } = &e.phase else {
            return None;
        };
        if e.sweeps != *target {
            return None;
        }
        let Phase::Replaying { state, .. } = std::mem::replace(&mut e.phase, Phase::Live) else {
            unreachable!()
        };
        if state.is_none() {
            e.phase = Phase::Finished;
        }
        if k == self.writer && self.replaying {
            self.replaying = false;
            flippy_io::atomic::hold_outputs(false);
        }
        state
    }

    /// A call that would run `n` sweeps of `mc`: how many to run for real,
    /// and the state to install first when it reaches the checkpoint.
    pub fn advance(&mut self, mc: &McHandle, n: u64) -> Result<Advance, String> {
        let Some(k) = self.index_of(mc) else {
            return Ok(Advance::Run(n));
        };
        let e = &mut self.entries[k];
        match &e.phase {
            Phase::Live => Ok(Advance::Run(n)),
            Phase::Finished => {
                if n == 0 {
                    return Ok(Advance::Run(0));
                }
                Err(mismatch(
                    k,
                    format!(
                        "the script sweeps it past sweep {}, where the checkpointed run had dropped it",
                        e.sweeps
                    ),
                ))
            }
            Phase::Replaying { target, .. } => {
                let target = *target;
                let end = e.sweeps + n;
                if end < target {
                    e.sweeps = end;
                    return Ok(Advance::Run(0));
                }
                // The checkpoint's other updaters reach their counts before
                // the one it was taken at reaches its own.
                if end > target && k != self.writer && self.replaying {
                    return Err(mismatch(
                        k,
                        format!(
                            "it sweeps past sweep {target}, its count at the checkpoint, before the run is back at the checkpoint"
                        ),
                    ));
                }
                e.sweeps = target;
                let rest = end - target;
                match self.reached(k) {
                    Some(st) => Ok(Advance::InstallThenRun(st, rest)),
                    None if rest == 0 => Ok(Advance::Run(0)),
                    None => self.advance(mc, rest),
                }
            }
        }
    }

    /// Whether single-node calls on `mc` are skipped (it is fast-forwarding).
    pub fn skips(&self, mc: &McHandle) -> bool {
        self.index_of(mc)
            .is_some_and(|k| matches!(self.entries[k].phase, Phase::Replaying { .. }))
    }

    /// The sweep count `mc` had at the checkpoint this run resumes, while
    /// it is still fast-forwarding to it (outputs up to that sweep were
    /// written by the run that made the checkpoint).
    pub fn resume_target(&self, mc: &McHandle) -> Option<u64> {
        let k = self.index_of(mc)?;
        match &self.entries[k].phase {
            Phase::Replaying { target, .. } => Some(*target),
            _ => None,
        }
    }

    /// The sweep count to report for `mc` while it fast-forwards.
    pub fn virtual_sweeps(&self, mc: &McHandle) -> Option<u64> {
        let k = self.index_of(mc)?;
        matches!(self.entries[k].phase, Phase::Replaying { .. }).then(|| self.entries[k].sweeps)
    }

    /// `mc.kT = value` or `mc.step = value` at sweep `sweep`: in a resumed
    /// run the script must make the checkpointed run's assignments again.
    pub fn changed(
        &mut self,
        mc: &McHandle,
        name: &str,
        value: f64,
        sweep: u64,
    ) -> Result<(), String> {
        let Some(k) = self.index_of(mc) else {
            return Ok(());
        };
        let e = &mut self.entries[k];
        let sweep = match e.phase {
            Phase::Replaying { .. } => e.sweeps,
            _ => sweep,
        };
        let now = ParamChange {
            sweep,
            name: name.to_string(),
            value,
        };
        if e.cursor < e.recorded {
            let was = &e.changes[e.cursor];
            if was.name != now.name
                || was.value.to_bits() != now.value.to_bits()
                || was.sweep != now.sweep
            {
                return Err(mismatch(
                    k,
                    format!(
                        "its change number {} is `mc.{} = {}` at sweep {}, where the checkpointed run made `mc.{} = {}` at sweep {}",
                        e.cursor + 1,
                        now.name,
                        now.value,
                        now.sweep,
                        was.name,
                        was.value,
                        was.sweep
                    ),
                ));
            }
            e.cursor += 1;
        } else {
            e.changes.push(now);
        }
        Ok(())
    }

    /// Sweeps of the whole run so far: every updater's count added up
    /// (virtual counts while replaying, so a resumed run agrees with the
    /// uninterrupted one). It grows with every sweep of any updater, so
    /// checkpoints named by it never overwrite an earlier point of the run,
    /// also when a script makes a new updater per stage.
    pub fn total_sweeps(&self) -> u64 {
        self.entries.iter().map(|e| e.sweeps).sum::<u64>()
            + self
                .ladders
                .iter()
                .map(|l| l.rounds * l.sweeps_per_round)
                .sum::<u64>()
    }

    /// A sweep of `mc` completed for real.
    pub fn swept(&mut self, mc: &McHandle, sweeps: u64) {
        if let Some(k) = self.index_of(mc) {
            self.entries[k].sweeps = sweeps;
            self.last_swept = Some(k);
            self.last_ladder = None;
        }
    }

    /// The updater a checkpoint of the run is taken at: the one that swept
    /// last, else the newest one still alive.
    pub fn current(&self) -> Option<McHandle> {
        let swept = self
            .last_swept
            .and_then(|k| self.entries[k].handle.upgrade());
        swept
            .or_else(|| self.entries.iter().rev().find_map(|e| e.handle.upgrade()))
            .map(McHandle)
    }

    /// A checkpoint of the whole run, taken at `writer`; `capture` takes
    /// the state of an updater still alive.
    pub fn checkpoint(
        &self,
        writer: &McHandle,
        capture: impl Fn(&McState) -> Result<Checkpoint, String>,
    ) -> Result<RunCheckpoint, String> {
        let w = self
            .index_of(writer)
            .ok_or("this updater is not part of the run's record")?;
        let mut updaters = Vec::with_capacity(self.entries.len());
        for e in &self.entries {
            let (sweeps, state) = match (&e.phase, e.handle.upgrade()) {
                (Phase::Replaying { target, state }, _) => (*target, state.as_deref().cloned()),
                (_, Some(h)) => {
                    let st = h
                        .try_borrow()
                        .map_err(|_| "cannot checkpoint an updater while it runs".to_string())?;
                    (st.updater.sweeps(), Some(capture(&st)?))
                }
                (_, None) => (e.sweeps, None),
            };
            updaters.push(UpdaterRecord {
                origin: e.origin.clone(),
                sweeps,
                changes: e.changes.clone(),
                state,
            });
        }
        let mut ladders = Vec::with_capacity(self.ladders.len());
        for l in &self.ladders {
            let (rounds, state) = match (&l.phase, l.handle.upgrade()) {
                (LadderPhase::Replaying { target, state }, _) => (*target, state.clone()),
                (_, Some(h)) => {
                    let st = h.try_borrow().map_err(|_| {
                        "cannot checkpoint a replica-exchange ladder while it runs".to_string()
                    })?;
                    (st.rounds(), Some(st.capture()?))
                }
                (_, None) => (l.rounds, None),
            };
            ladders.push(LadderRecord {
                origin: l.origin.clone(),
                rounds,
                state,
            });
        }
        Ok(RunCheckpoint {
            format: RUN_CHECKPOINT_FORMAT.into(),
            version: RUN_CHECKPOINT_VERSION,
            run: self.identity.clone(),
            writer: w,
            updaters,
            ladders,
            writer_ladder: self.last_ladder,
        })
    }
}

impl RunLog {
    fn ladder_index(&self, h: &RexHandle) -> Option<usize> {
        let p = Rc::as_ptr(&h.0);
        self.ladders.iter().position(|e| e.handle.as_ptr() == p)
    }

    /// Log a new ladder; in a resumed run, check it against the
    /// checkpoint's ladder of the same rank (the state to install now is
    /// returned when that one had done no rounds).
    pub fn ladder_created(
        &mut self,
        h: &RexHandle,
        origin: serde_json::Value,
        sweeps_per_round: u64,
    ) -> Result<Option<serde_json::Value>, String> {
        let k = self.ladders.len();
        let mut entry = LadderEntry {
            origin,
            handle: Rc::downgrade(&h.0),
            rounds: 0,
            sweeps_per_round,
            phase: LadderPhase::Live,
        };
        let planned = self
            .plan
            .as_mut()
            .and_then(|p| p.ladders.get_mut(k))
            .map(|r| (r.origin.clone(), r.rounds, r.state.take()));
        if self.plan.is_some() && planned.is_none() && self.replaying {
            return Err(format!(
                "--resume: the script makes replica-exchange ladder {} before the run is back at its checkpoint, which had {}",
                k + 1,
                self.plan.as_ref().map_or(0, |p| p.ladders.len())
            ));
        }
        if let Some((was, target, state)) = planned {
            let mut diffs = Vec::new();
            flippy_io::checkpoint::json_differences("", &was, &entry.origin, &mut diffs);
            if !diffs.is_empty() {
                return Err(format!(
                    "--resume: the script's {} replica-exchange ladder is not the checkpoint's:\n  {}",
                    ordinal(k + 1),
                    diffs.join("\n  ")
                ));
            }
            entry.phase = LadderPhase::Replaying { target, state };
        }
        self.ladders.push(entry);
        Ok(self.ladder_reached(k))
    }

    fn ladder_reached(&mut self, k: usize) -> Option<serde_json::Value> {
        let e = &mut self.ladders[k];
        let LadderPhase::Replaying { target, .. } = &e.phase else {
            return None;
        };
        if e.rounds != *target {
            return None;
        }
        let LadderPhase::Replaying { state, .. } =
            std::mem::replace(&mut e.phase, LadderPhase::Live)
        else {
            unreachable!()
        };
        if state.is_none() {
            e.phase = LadderPhase::Finished;
        }
        if Some(k) == self.writer_ladder && self.replaying {
            self.replaying = false;
            flippy_io::atomic::hold_outputs(false);
        }
        state
    }

    /// A call that would run `n` exchange rounds of ladder `h`: how many to
    /// run for real, and the state to install first (see [`RunLog::advance`]).
    pub fn ladder_advance(&mut self, h: &RexHandle, n: u64) -> Result<LadderAdvance, String> {
        let Some(k) = self.ladder_index(h) else {
            return Ok(LadderAdvance::Run(n));
        };
        let e = &mut self.ladders[k];
        let bad = |what: String| {
            format!(
                "--resume: replica-exchange ladder {} does not replay as in the checkpointed run: {what}; \
                 the script's control flow before the checkpoint must depend only on its constants and sweep counts",
                k + 1
            )
        };
        match &e.phase {
            LadderPhase::Live => Ok(LadderAdvance::Run(n)),
            LadderPhase::Finished if n == 0 => Ok(LadderAdvance::Run(0)),
            LadderPhase::Finished => Err(bad(format!(
                "the script runs it past round {}, where the checkpointed run had dropped it",
                e.rounds
            ))),
            LadderPhase::Replaying { target, .. } => {
                let target = *target;
                let end = e.rounds + n;
                if end < target {
                    e.rounds = end;
                    return Ok(LadderAdvance::Run(0));
                }
                if end > target && Some(k) != self.writer_ladder && self.replaying {
                    return Err(bad(format!(
                        "it runs past round {target}, its count at the checkpoint, before the run is back at the checkpoint"
                    )));
                }
                e.rounds = target;
                let rest = end - target;
                match self.ladder_reached(k) {
                    Some(st) => Ok(LadderAdvance::InstallThenRun(st, rest)),
                    None if rest == 0 => Ok(LadderAdvance::Run(0)),
                    None => self.ladder_advance(h, rest),
                }
            }
        }
    }

    /// The round count to report for ladder `h` while it fast-forwards.
    pub fn ladder_virtual_rounds(&self, h: &RexHandle) -> Option<u64> {
        let k = self.ladder_index(h)?;
        matches!(self.ladders[k].phase, LadderPhase::Replaying { .. })
            .then(|| self.ladders[k].rounds)
    }

    /// When the run's latest step was an exchange round of a ladder: that
    /// ladder's round count (a checkpoint now is taken at it).
    pub fn ladder_step(&self) -> Option<u64> {
        self.last_ladder.map(|k| self.ladders[k].rounds)
    }

    /// A round of ladder `h` completed for real.
    pub fn ladder_swept(&mut self, h: &RexHandle, rounds: u64) {
        if let Some(k) = self.ladder_index(h) {
            self.ladders[k].rounds = rounds;
            self.last_ladder = Some(k);
        }
    }
}

impl Drop for RunLog {
    fn drop(&mut self) {
        // A run that ends (or fails) while replaying must not leave this
        // thread's writes held for whatever runs next on it.
        if self.replaying {
            flippy_io::atomic::hold_outputs(false);
        }
    }
}
