//! `flippy bench ensemble`: throughput of independent demo-scene members
//! (the paper's scene, native energy) run by 1 and by 2 worker threads, each
//! member built on the thread that runs it, as `flippy ensemble` does; under
//! `mpirun -np N` (feature `mpi`), by 1 thread of rank 0 and by N ranks of one
//! thread each, as `flippy ensemble --jobs 1` on N ranks runs them. A
//! benchmark, not a test: the ratio is only meaningful on an idle machine.

use super::bench::run_demo;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// Members/s and attempts/s of `members` runs on `workers` threads.
fn throughput(
    n_triang: usize,
    sweeps: u64,
    seed: u64,
    members: usize,
    workers: usize,
) -> Result<(f64, f64), String> {
    let next = AtomicUsize::new(0);
    let t0 = Instant::now();
    let attempts: Result<Vec<f64>, String> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..workers)
            .map(|_| {
                s.spawn(|| -> Result<f64, String> {
                    let mut a = 0.0;
                    loop {
                        let k = next.fetch_add(1, Ordering::SeqCst);
                        if k >= members {
                            return Ok(a);
                        }
                        let r = run_demo(n_triang, sweeps, seed + k as u64, None, false, None)?;
                        a += 2.0 * r.nodes as f64 * sweeps as f64;
                    }
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().map_err(|_| "a worker panicked".to_string())?)
            .collect()
    });
    let secs = t0.elapsed().as_secs_f64();
    let total: f64 = attempts?.iter().sum();
    Ok((members as f64 / secs, total / secs))
}

/// Print members/s with 1 and 2 workers and their ratio (under an MPI
/// launcher with more than one rank: 1 worker and the ranks); the last line
/// is JSON.
pub fn ensemble_command(n_triang: usize, sweeps: u64, seed: u64) -> i32 {
    #[cfg(feature = "mpi")]
    if let Some(mut peers) = crate::ensemble::mpi::MpiPeers::launched() {
        use crate::ensemble::ranks::Peers;
        if peers.size() > 1 {
            return ranks_command(&mut peers, n_triang, sweeps, seed);
        }
    }
    let members = 4;
    let mut rows = Vec::new();
    for workers in [1, 2] {
        match throughput(n_triang, sweeps, seed, members, workers) {
            Ok((m, a)) => {
                println!(
                    "{workers} worker(s): {members} members of {sweeps} sweeps: {m:.3} members/s, {:.3} M attempts/s",
                    a / 1e6
                );
                rows.push((workers, m, a));
            }
            Err(e) => {
                eprintln!("error: {e}");
                return 1;
            }
        }
    }
    let ratio = rows[1].2 / rows[0].2;
    println!("ratio 2 workers / 1 worker: {ratio:.3}");
    println!(
        "{}",
        serde_json::json!({
            "members": members,
            "sweeps": sweeps,
            "n_triang": n_triang,
            "attempts_per_second_1": rows[0].2,
            "attempts_per_second_2": rows[1].2,
            "ratio": ratio,
        })
    );
    0
}

/// The same members on 1 thread of rank 0 (the other ranks wait, asleep),
/// then spread over every rank (`k mod size`, one thread each), timed by rank
/// 0 from one barrier to the next.
#[cfg(feature = "mpi")]
fn ranks_command(
    peers: &mut dyn crate::ensemble::ranks::Peers,
    n_triang: usize,
    sweeps: u64,
    seed: u64,
) -> i32 {
    use crate::ensemble::ranks::{barrier, share};
    let members = 4;
    let (rank, size) = (peers.rank(), peers.size());
    let one = if rank == 0 {
        throughput(n_triang, sweeps, seed, members, 1)
    } else {
        Ok((0.0, 0.0))
    };
    barrier(peers);
    let t0 = Instant::now();
    let mut done: Result<f64, String> = Ok(0.0);
    for k in share(members, rank, size) {
        done = done.and_then(|a| {
            let r = run_demo(n_triang, sweeps, seed + k as u64, None, false, None)?;
            Ok(a + 2.0 * r.nodes as f64 * sweeps as f64)
        });
    }
    if let Err(e) = &done {
        eprintln!("error on rank {rank}: {e}");
    }
    barrier(peers);
    let secs = t0.elapsed().as_secs_f64();
    if rank != 0 {
        return i32::from(done.is_err());
    }
    let (Ok((m1, a1)), Ok(mine)) = (one, done) else {
        eprintln!("error: a benchmark run failed");
        return 1;
    };
    // Every member has the same scene, hence the same number of attempts.
    let per_member = mine / share(members, 0, size).len().max(1) as f64;
    let (m2, a2) = (members as f64 / secs, members as f64 * per_member / secs);
    println!(
        "1 worker(s): {members} members of {sweeps} sweeps: {m1:.3} members/s, {:.3} M attempts/s",
        a1 / 1e6
    );
    println!(
        "{size} MPI ranks (1 worker each): {members} members of {sweeps} sweeps: {m2:.3} members/s, {:.3} M attempts/s",
        a2 / 1e6
    );
    let ratio = a2 / a1;
    println!("ratio {size} ranks / 1 worker: {ratio:.3}");
    println!(
        "{}",
        serde_json::json!({
            "members": members,
            "sweeps": sweeps,
            "n_triang": n_triang,
            "ranks": size,
            "attempts_per_second_1": a1,
            "attempts_per_second_ranks": a2,
            "ratio": ratio,
        })
    );
    0
}
