//! `flippy bench`: the paper's demo scene run without writing files, reporting
//! attempts per second and the final physical state as one JSON line.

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
}

/// Run the demo scene for `sweeps` sweeps, with an optional user energy that
/// replaces the native terms (`strict`: with strict self-avoidance).
pub fn run_demo(
    n_triang: usize,
    sweeps: u64,
    seed: u64,
    user: Option<Box<dyn UserEnergy>>,
    strict: bool,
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
    let t0 = Instant::now();
    for _ in 0..sweeps {
        mc.sweep(&mut membrane)?;
    }
    Ok(BenchResult::of(
        &membrane,
        &mc,
        sweeps,
        t0.elapsed().as_secs_f64(),
    ))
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
        }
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
pub fn bench_command(n_triang: usize, sweeps: u64, seed: u64, energy: &str, strict: bool) -> i32 {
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
            "native" => run_demo(n_triang, s, seed, None, strict),
            "script" => run_demo_script(n_triang, s, seed, false),
            _ => run_demo_script(n_triang, s, seed, true),
        };
        match r {
            Ok(r) => {
                eprintln!(
                    "{mode:>20}: {} nodes, {} sweeps in {:.3} s: {:.3} M attempts/s, acceptance move {:.3} flip {:.3}",
                    r.nodes,
                    r.sweeps,
                    r.seconds,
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
