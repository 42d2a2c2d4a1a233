//! The processes of one ensemble and the notes they pass: a thread run is one
//! process ([`Solo`]); under `mpirun` (feature `mpi`, [`super::mpi`]) every
//! rank is one, and rank 0 plans, shows the progress and writes the manifest
//! and summary while each rank runs its share of the members.
//!
//! The protocol (driven by `cli::ensemble`) needs only ordered, reliable
//! messages between rank 0 and each other rank, so a transport implements
//! [`Peers`] with a send and a non-blocking receive:
//!
//! 1. rank 0 checks the command and the `--out` directory and sends every
//!    rank the [`Plan`] (or the error that ends every rank);
//! 2. member `k` of the plan's job list runs on rank `k mod size` — an
//!    assignment that depends on nothing but the list, and never enters a
//!    member's identity, seed or outputs;
//! 3. ranks report each start and finish (with the member's record) to rank
//!    0; a stop request seen by any rank (its signal, its `--max-time`) goes
//!    to rank 0, which passes it to every rank;
//! 4. each rank says when its share has ended; once all have, rank 0 writes
//!    `manifest.json` and `summary.csv` and sends every rank the exit code.
//!
//! Every wait is a poll with a short sleep, so a rank whose share is done
//! does not spin on a core another rank's members need.

use super::manifest::MemberRecord;
use super::runner::{Job, Setup};
use serde::{Deserialize, Serialize};

/// What rank 0 decided to run, sent to every rank.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Plan {
    /// What every member shares.
    pub setup: Setup,
    /// Every member to run, in order; job `k` runs on rank `k mod size`.
    pub jobs: Vec<Job>,
}

/// A message between ranks.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub enum Note {
    /// Rank 0 → every rank: the plan; `Ok(None)` when nothing is to run
    /// (`--list`), `Err` when the command was refused (rank 0 prints why).
    Plan(Result<Option<Plan>, String>),
    /// Rank → 0: job `k` of the plan started.
    Started(usize),
    /// Rank → 0: job `k` ended with this record (also in its `member.json`).
    Finished(usize, MemberRecord),
    /// Rank → 0: this rank saw a stop request (named); 0 → every rank: stop.
    Stop(String),
    /// Rank → 0: this rank's share has ended.
    Ended,
    /// Rank 0 → every rank: the manifest and summary are written; exit so.
    Exit(i32),
    /// A step of [`barrier`] (`flippy bench ensemble` on ranks).
    Sync,
}

/// The processes of an ensemble, as seen from one of them.
pub trait Peers {
    /// This process's rank, 0 ≤ rank < size.
    fn rank(&self) -> usize;
    /// The number of processes.
    fn size(&self) -> usize;
    /// Send `note` to rank `to` (in order with earlier notes to it).
    fn send(&mut self, to: usize, note: &Note);
    /// The next note that has arrived, with its sender, if any (never waits).
    fn poll(&mut self) -> Option<(usize, Note)>;
    /// Members this process runs at once when `--jobs` is not given.
    fn default_workers(&self) -> usize;
}

/// A thread run: one process, nobody to talk to.
pub struct Solo;

impl Peers for Solo {
    fn rank(&self) -> usize {
        0
    }
    fn size(&self) -> usize {
        1
    }
    fn send(&mut self, _to: usize, _note: &Note) {}
    fn poll(&mut self) -> Option<(usize, Note)> {
        None
    }
    fn default_workers(&self) -> usize {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    }
}

/// Wait until every rank has reached this call: each sends rank 0 a
/// [`Note::Sync`], rank 0 answers every rank once all have. Waits sleep
/// (1 ms), so no rank spins on a core another needs; other notes are
/// dropped, so call it only outside an ensemble's run.
pub fn barrier(peers: &mut dyn Peers) {
    let nap = || std::thread::sleep(std::time::Duration::from_millis(1));
    if peers.rank() == 0 {
        let mut arrived = 1;
        while arrived < peers.size() {
            match peers.poll() {
                Some((_, Note::Sync)) => arrived += 1,
                Some(_) => {}
                None => nap(),
            }
        }
        for r in 1..peers.size() {
            peers.send(r, &Note::Sync);
        }
    } else {
        peers.send(0, &Note::Sync);
        loop {
            match peers.poll() {
                Some((_, Note::Sync)) => return,
                Some(_) => {}
                None => nap(),
            }
        }
    }
}

/// The jobs of `plan` that `rank` of `size` runs: every `size`-th from `rank`.
pub fn share(n_jobs: usize, rank: usize, size: usize) -> Vec<usize> {
    (rank..n_jobs).step_by(size.max(1)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shares_cover_every_job_once() {
        for size in 1..6 {
            for n in 0..13 {
                let mut all: Vec<usize> = (0..size).flat_map(|r| share(n, r, size)).collect();
                all.sort();
                assert_eq!(all, (0..n).collect::<Vec<_>>(), "n {n} size {size}");
            }
        }
        assert_eq!(share(7, 1, 3), vec![1, 4]);
    }
}
