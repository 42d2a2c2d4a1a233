//! `flippy bench biconcave --threads N`: the demo scene run by the serial
//! sweep and by the parallel move sweep (`--domains D` domains on N worker
//! threads), alternating, reporting each one's attempts per wall second, the
//! ratio, and the parallel sweep's share of recomputed previews.
//!
//! Wall time, not CPU time: the point of the parallel sweep is to finish
//! sooner using more CPU. On a loaded machine that makes the figures depend
//! on the load, so the load average is printed with them.

use super::bench::demo_scene;
use crate::mc::Updater;
use std::time::Instant;

/// One run of the demo scene: (attempts per wall second of the whole
/// sweeps, of the move sweeps alone, move acceptance, recomputed share).
fn run_once(
    n_triang: usize,
    sweeps: u64,
    seed: u64,
    domains: usize,
    threads: usize,
) -> Result<(f64, f64, f64, f64), String> {
    let scene = demo_scene(n_triang, seed)?;
    let mut m = scene.membrane;
    let mut mc = Updater::new(&m, scene.energy, scene.params)?;
    if domains > 1 {
        mc.set_domains(&m, domains)?;
        mc.set_threads(threads)?;
    }
    let mut moves = 0.0;
    let t0 = Instant::now();
    for _ in 0..sweeps {
        let t = Instant::now();
        mc.move_sweep(&mut m)?;
        moves += t.elapsed().as_secs_f64();
        mc.flip_sweep(&mut m)?;
        mc.count_sweep();
    }
    let wall = t0.elapsed().as_secs_f64();
    let n = m.n_nodes() as f64 * sweeps as f64;
    let share = mc
        .parallel_counts()
        .map_or(0.0, |(all, re)| re as f64 / all.max(1) as f64);
    Ok((
        2.0 * n / wall,
        n / moves,
        mc.stats().moves.acceptance(),
        share,
    ))
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let k = v.len();
    if k % 2 == 1 {
        v[k / 2]
    } else {
        0.5 * (v[k / 2 - 1] + v[k / 2])
    }
}

/// The 1-minute load average (Linux), for the record.
fn load_average() -> Option<String> {
    let s = std::fs::read_to_string("/proc/loadavg").ok()?;
    Some(s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
}

/// Serial and parallel runs alternated `rounds` times; prints medians and
/// one JSON line.
pub fn parallel_command(
    n_triang: usize,
    sweeps: u64,
    seed: u64,
    domains: usize,
    threads: usize,
    rounds: usize,
) -> i32 {
    if domains < 2 {
        eprintln!("error: --domains {domains}: the parallel sweep needs at least 2 domains");
        return 2;
    }
    let load0 = load_average();
    let mut rows: [Vec<(f64, f64, f64, f64)>; 2] = Default::default();
    for round in 0..rounds.max(1) {
        for (k, (d, t)) in [(0, 1), (domains, threads)].into_iter().enumerate() {
            match run_once(n_triang, sweeps, seed + round as u64, d, t) {
                Ok(r) => {
                    eprintln!(
                        "round {round} {:>8}: {:.3} M attempts/s, moves alone {:.3} M/s, move acceptance {:.3}",
                        if k == 0 { "serial" } else { "parallel" },
                        r.0 / 1e6,
                        r.1 / 1e6,
                        r.2
                    );
                    rows[k].push(r);
                }
                Err(e) => {
                    eprintln!("error: {e}");
                    return 1;
                }
            }
        }
    }
    let med =
        |k: usize, f: fn(&(f64, f64, f64, f64)) -> f64| median(rows[k].iter().map(f).collect());
    let (s_all, p_all) = (med(0, |r| r.0), med(1, |r| r.0));
    let (s_mv, p_mv) = (med(0, |r| r.1), med(1, |r| r.1));
    let share = med(1, |r| r.3);
    let load1 = load_average();
    let nodes = 10 * (n_triang + 1) * (n_triang + 1) + 2;
    eprintln!(
        "{nodes} nodes, {sweeps} sweeps, median of {} rounds (wall time; load average before {} after {}):",
        rows[0].len(),
        load0.as_deref().unwrap_or("?"),
        load1.as_deref().unwrap_or("?")
    );
    eprintln!(
        "  whole sweeps: serial {:.3} M/s, parallel ({domains} domains, {threads} threads) {:.3} M/s: {:.2}×",
        s_all / 1e6,
        p_all / 1e6,
        p_all / s_all
    );
    eprintln!(
        "  move sweeps:  serial {:.3} M/s, parallel {:.3} M/s: {:.2}× ({:.1} % of previews recomputed; flips are serial)",
        s_mv / 1e6,
        p_mv / 1e6,
        p_mv / s_mv,
        100.0 * share
    );
    let json = serde_json::json!({
        "nodes": nodes,
        "sweeps": sweeps,
        "rounds": rows[0].len(),
        "domains": domains,
        "threads": threads,
        "serial_attempts_per_second": s_all,
        "parallel_attempts_per_second": p_all,
        "ratio": p_all / s_all,
        "serial_move_attempts_per_second": s_mv,
        "parallel_move_attempts_per_second": p_mv,
        "move_ratio": p_mv / s_mv,
        "recomputed_share": share,
        "load_average": [load0, load1],
    });
    println!("{json}");
    0
}
