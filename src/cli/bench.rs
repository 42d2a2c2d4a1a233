//! `flippy bench`: the paper's demo scene run without writing files, reporting
//! attempts per second and the final physical state as one JSON line; and
//! `flippy bench sizes`, the same scene from 642 to 40962 nodes at equal work,
//! to see whether an attempt's cost depends on the membrane's size.

use crate::energy::Energy;
use crate::geometry::Membrane;
use crate::mc::{Updater, UserEnergy};
use std::time::Instant;

/// The scene the benchmark runs (defined in [`crate::analysis::demo`]).
pub use crate::analysis::demo::{demo_scene, DemoScene};

/// Result of a benchmark run.
#[derive(Debug, Clone, serde::Serialize)]
pub struct BenchResult {
    /// Nodes.
    pub nodes: usize,
    /// Sweeps run.
    pub sweeps: u64,
    /// Wall time of the sweeps.
    pub seconds: f64,
    /// (moves + flips attempted) per second = 2 × nodes × sweeps / seconds.
    pub attempts_per_second: f64,
    /// Move acceptance.
    pub move_acceptance: f64,
    /// Flip acceptance.
    pub flip_acceptance: f64,
    /// Final area.
    pub area: f64,
    /// Final volume.
    pub volume: f64,
    /// Final unit bending energy.
    pub unit_bending_energy: f64,
    /// CPU time (user + system) of the sweeps' thread, where measured: on a
    /// loaded machine wall time counts other processes' time slices, CPU time
    /// does not.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cpu_seconds: Option<f64>,
    /// Attempts per CPU second, where CPU time was measured.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub attempts_per_cpu_second: Option<f64>,
}

/// CPU time (user + system) the calling thread has used so far, in seconds.
#[cfg(target_os = "linux")]
pub fn thread_cpu_seconds() -> Option<f64> {
    let mut ru = std::mem::MaybeUninit::<libc::rusage>::uninit();
    // SAFETY: getrusage only writes the struct it is given, fully, on success.
    let rc = unsafe { libc::getrusage(libc::RUSAGE_THREAD, ru.as_mut_ptr()) };
    if rc != 0 {
        return None;
    }
    // SAFETY: rc == 0, so the struct was written.
    let ru = unsafe { ru.assume_init() };
    let t = |v: libc::timeval| v.tv_sec as f64 + v.tv_usec as f64 * 1e-6;
    Some(t(ru.ru_utime) + t(ru.ru_stime))
}

/// CPU time of the calling thread: not measured on this platform.
#[cfg(not(target_os = "linux"))]
pub fn thread_cpu_seconds() -> Option<f64> {
    None
}

/// Run the demo scene for `sweeps` sweeps, with an optional user energy that
/// replaces the native terms (`strict`: with strict self-avoidance).
pub fn run_demo(
    n_triang: usize,
    sweeps: u64,
    seed: u64,
    user: Option<Box<dyn UserEnergy + Send>>,
    strict: bool,
    visit_block: Option<usize>,
) -> Result<BenchResult, String> {
    let DemoScene {
        mut membrane,
        energy,
        mut params,
        ..
    } = demo_scene(n_triang, seed)?;
    params.strict_self_avoidance = strict;
    let native = if user.is_some() {
        Energy::default()
    } else {
        energy
    };
    let mut mc = Updater::new(&membrane, native, params)?;
    mc.user = user;
    if let Some(b) = visit_block {
        mc.set_visit_block(b);
    }
    let c0 = thread_cpu_seconds();
    let t0 = Instant::now();
    for _ in 0..sweeps {
        mc.sweep(&mut membrane)?;
    }
    let wall = t0.elapsed().as_secs_f64();
    let cpu = thread_cpu_seconds().zip(c0).map(|(b, a)| b - a);
    Ok(BenchResult::of(&membrane, &mc, sweeps, wall).with_cpu(cpu))
}

impl BenchResult {
    /// Figures of a finished run: attempts = 2 × nodes × sweeps.
    pub fn of(membrane: &Membrane, mc: &Updater, sweeps: u64, seconds: f64) -> BenchResult {
        let nodes = membrane.n_nodes();
        let s = mc.stats();
        BenchResult {
            nodes,
            sweeps,
            seconds,
            attempts_per_second: (2 * nodes as u64 * sweeps) as f64 / seconds,
            move_acceptance: s.moves.acceptance(),
            flip_acceptance: s.flips.acceptance(),
            area: membrane.area(),
            volume: membrane.volume(),
            unit_bending_energy: membrane.unit_bending_energy(),
            cpu_seconds: None,
            attempts_per_cpu_second: None,
        }
    }

    /// The same figures with the sweeps' CPU time (if measured).
    pub fn with_cpu(mut self, cpu_seconds: Option<f64>) -> BenchResult {
        self.cpu_seconds = cpu_seconds;
        self.attempts_per_cpu_second = cpu_seconds
            .filter(|&c| c > 0.0)
            .map(|c| (2 * self.nodes as u64 * self.sweeps) as f64 / c);
        self
    }
}

/// The paper's energy written as a Rhai function (C++ flippy signature).
pub const PAPER_ENERGY_RHAI: &str = r#"
fn surface_energy(node, mesh, p) {
    let V = mesh.volume;
    let A = mesh.area;
    let dV = V - p.V_t;
    let dA = A - p.A_t;
    p.kappa * mesh.unit_bending_energy + p.K_V * dV * dV / p.V_t + p.K_A * dA * dA / p.A_t
}
"#;

/// Run the demo with the paper's energy as a script function, lowered to
/// native code (`interpreted = false`) or called through the interpreter.
pub fn run_demo_script(
    n_triang: usize,
    sweeps: u64,
    seed: u64,
    interpreted: bool,
) -> Result<BenchResult, String> {
    use crate::script::handles::UserSpec;
    use crate::script::{lower, user::InterpretedEnergy, RunOptions, ScriptHost};
    use rhai::{Dynamic, FnPtr, NativeCallContext, INT};
    use std::cell::RefCell;
    use std::rc::Rc;
    let mut host = ScriptHost::new(RunOptions {
        quiet: true,
        ..RunOptions::default()
    });
    let out: Rc<RefCell<Option<Result<BenchResult, String>>>> = Rc::new(RefCell::new(None));
    let o = out.clone();
    host.engine.register_fn(
        "__bench_demo",
        move |ctx: NativeCallContext, f: FnPtr, n: INT, s: INT, seed: INT, interp: bool| {
            let scene = demo_scene(n as usize, seed as u64);
            let r = scene.and_then(
                |DemoScene {
                     mut membrane,
                     energy,
                     params,
                     ..
                 }| {
                    let mut p = rhai::Map::new();
                    p.insert("kappa".into(), energy.kappa.unwrap_or(0.0).into());
                    p.insert("K_A".into(), energy.area.map(|c| c.k).unwrap_or(0.0).into());
                    p.insert(
                        "A_t".into(),
                        energy.area.map(|c| c.target).unwrap_or(1.0).into(),
                    );
                    p.insert(
                        "K_V".into(),
                        energy.volume.map(|c| c.k).unwrap_or(0.0).into(),
                    );
                    p.insert(
                        "V_t".into(),
                        energy.volume.map(|c| c.target).unwrap_or(1.0).into(),
                    );
                    let spec = UserSpec {
                        fnptr: f,
                        params: Dynamic::from_map(p),
                        form: crate::mc::UserEnergyForm::Updated,
                    };
                    let mut mc = Updater::new(&membrane, Energy::default(), params)?;
                    let t0;
                    if interp {
                        let mut ie = InterpretedEnergy::new(&ctx, &spec);
                        let mut u: crate::mc::UserRef = Some(&mut ie);
                        t0 = Instant::now();
                        for _ in 0..s {
                            mc.sweep_with(&mut membrane, &mut u)?;
                        }
                    } else {
                        mc.user = Some(lower::lower_user_energy(&ctx, &spec)?);
                        t0 = Instant::now();
                        for _ in 0..s {
                            mc.sweep(&mut membrane)?;
                        }
                    }
                    Ok(BenchResult::of(
                        &membrane,
                        &mc,
                        s as u64,
                        t0.elapsed().as_secs_f64(),
                    ))
                },
            );
            *o.borrow_mut() = Some(r);
        },
    );
    let src = format!(
        "{PAPER_ENERGY_RHAI}\n__bench_demo(Fn(\"surface_energy\"), {n_triang}, {sweeps}, {seed}, {interpreted});"
    );
    let mut scope = rhai::Scope::new();
    host.run_source("<bench>", &src, &mut scope)?;
    let r = out.borrow_mut().take();
    r.unwrap_or_else(|| Err("benchmark did not run".into()))
}

/// `flippy bench biconcave`: print figures, then one JSON line (`strict`:
/// the native energy with strict self-avoidance on).
pub fn bench_command(
    n_triang: usize,
    sweeps: u64,
    seed: u64,
    energy: &str,
    strict: bool,
    visit_block: Option<usize>,
) -> i32 {
    if visit_block.is_some() && energy != "native" {
        eprintln!("error: --visit-block is measured with --energy native only");
        return 2;
    }
    if strict && energy != "native" {
        eprintln!("error: --strict is measured with --energy native only");
        return 2;
    }
    let modes: Vec<&str> = if energy == "all" {
        vec!["native", "script", "script-interpreted"]
    } else {
        vec![energy]
    };
    let mut results = Vec::new();
    for mode in &modes {
        // The interpreter is ~10× slower: run fewer sweeps and scale.
        let s = if *mode == "script-interpreted" && energy == "all" {
            (sweeps / 10).max(1)
        } else {
            sweeps
        };
        let r = match *mode {
            "native" => run_demo(n_triang, s, seed, None, strict, visit_block),
            "script" => run_demo_script(n_triang, s, seed, false),
            _ => run_demo_script(n_triang, s, seed, true),
        };
        match r {
            Ok(r) => {
                eprintln!(
                    "{mode:>20}: {} nodes, {} sweeps in {:.3} s{}: {:.3} M attempts/s, acceptance move {:.3} flip {:.3}",
                    r.nodes,
                    r.sweeps,
                    r.seconds,
                    r.attempts_per_cpu_second.map_or(String::new(), |a| format!(
                        " ({:.3} M attempts per CPU second)",
                        a / 1e6
                    )),
                    r.attempts_per_second / 1e6,
                    r.move_acceptance,
                    r.flip_acceptance
                );
                results.push((mode.to_string(), r));
            }
            Err(e) => {
                eprintln!("error: {mode}: {e}");
                return 1;
            }
        }
    }
    if results.len() == 1 {
        println!(
            "{}",
            serde_json::to_string(&results[0].1).unwrap_or_default()
        );
    } else {
        let native = results[0].1.attempts_per_second;
        let mut obj = serde_json::Map::new();
        for (mode, r) in &results {
            eprintln!("{mode:>20}: {:.2}× native", r.attempts_per_second / native);
            obj.insert(mode.clone(), serde_json::to_value(r).unwrap_or_default());
            obj.insert(
                format!("{mode}_ratio_to_native"),
                (r.attempts_per_second / native).into(),
            );
        }
        println!("{}", serde_json::Value::Object(obj));
    }
    0
}

/// Mesh levels of `flippy bench sizes`: 642, 2562, 10242 and 40962 nodes.
pub const SIZE_LEVELS: [usize; 4] = [7, 15, 31, 63];

/// Nodes of the icosphere at level `n_triang`: 10 (n_triang + 1)² + 2.
pub fn icosphere_nodes(n_triang: usize) -> usize {
    10 * (n_triang + 1) * (n_triang + 1) + 2
}

/// Sweeps at level `n_triang` that make as many attempts as `sweeps_642`
/// sweeps of the 642-node membrane (at least one).
pub fn equal_work_sweeps(sweeps_642: u64, n_triang: usize) -> u64 {
    let n = icosphere_nodes(n_triang) as f64;
    ((sweeps_642 as f64 * 642.0 / n).round() as u64).max(1)
}

/// `flippy bench sizes`: the native demo scene at every [`SIZE_LEVELS`]
/// level with equal work (`sweeps_642` sweeps at 642 nodes, scaled by
/// 642 / nodes elsewhere); prints attempts/s and each size's rate as a
/// fraction of the 642-node rate (per CPU second of the sweeps' thread where
/// the platform measures it, else per wall second), then one JSON line.
pub fn sizes_command(sweeps_642: u64, seed: u64, visit_block: Option<usize>) -> i32 {
    let mut rows = Vec::new();
    let mut base = None;
    for &n_triang in &SIZE_LEVELS {
        let sweeps = equal_work_sweeps(sweeps_642, n_triang);
        let r = match run_demo(n_triang, sweeps, seed, None, false, visit_block) {
            Ok(r) => r,
            Err(e) => {
                eprintln!("error: n_triang {n_triang}: {e}");
                return 1;
            }
        };
        // Per CPU second where measured: on a loaded machine the wall-clock
        // rate mostly measures the other processes.
        let rate = r.attempts_per_cpu_second.unwrap_or(r.attempts_per_second);
        let base = *base.get_or_insert(rate);
        let ratio = rate / base;
        eprintln!(
            "{:>6} nodes, {:>5} sweeps in {:.3} s ({} CPU): {:.3} M attempts per {} second, {:.2}× the 642-node rate",
            r.nodes,
            r.sweeps,
            r.seconds,
            r.cpu_seconds.map_or("unmeasured".into(), |c| format!("{c:.3} s")),
            rate / 1e6,
            if r.attempts_per_cpu_second.is_some() { "CPU" } else { "wall" },
            ratio
        );
        let mut v = serde_json::to_value(&r).unwrap_or_default();
        if let Some(o) = v.as_object_mut() {
            o.insert("ratio_to_642".into(), ratio.into());
        }
        rows.push(v);
    }
    println!("{}", serde_json::Value::Array(rows));
    0
}

/// The `--threads` option: the number of OS threads for the parallel sweep
/// (`flippy bench biconcave --threads N`, N ≥ 2, runs
/// [`super::bench_parallel`]); other benchmarks run on one thread.
pub fn check_threads(which: &str, threads: usize) -> Result<(), String> {
    match threads {
        1 => Ok(()),
        0 => Err("--threads 0: the number of threads must be at least 1".into()),
        _ if which == "biconcave" => Ok(()),
        t => Err(format!(
            "--threads {t}: only `flippy bench biconcave` runs the parallel sweep; `{which}` runs on one thread (use --threads 1)"
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_are_the_issue_levels_at_equal_work() {
        let nodes: Vec<usize> = SIZE_LEVELS.iter().map(|&n| icosphere_nodes(n)).collect();
        assert_eq!(nodes, [642, 2562, 10242, 40962]);
        let attempts = |n: usize| equal_work_sweeps(2000, n) * icosphere_nodes(n) as u64;
        for &n in &SIZE_LEVELS {
            let rel = attempts(n) as f64 / attempts(7) as f64;
            assert!((rel - 1.0).abs() < 0.02, "level {n}: {rel}");
        }
        assert_eq!(equal_work_sweeps(1, 63), 1);
    }

    #[test]
    fn threads_other_than_one_need_the_biconcave_bench() {
        assert!(check_threads("sizes", 1).is_ok());
        assert!(check_threads("biconcave", 2).is_ok());
        let e = check_threads("sizes", 2).unwrap_err();
        assert!(e.contains("--threads 2") && e.contains("biconcave"), "{e}");
        assert!(check_threads("biconcave", 0).is_err());
    }
}
