//! `flippy bench ensemble`: throughput of independent demo-scene members
//! (the paper's scene, native energy) run by 1 and by 2 worker threads, each
//! member built on the thread that runs it, as `flippy ensemble` does. A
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

/// Print members/s with 1 and 2 workers and their ratio; the last line is JSON.
pub fn ensemble_command(n_triang: usize, sweeps: u64, seed: u64) -> i32 {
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
