//! Script functions for the Metropolis updater: creation (and resuming from a
//! checkpoint), sweeps, single-node updates, run loops with traces, statistics.
//!
//! This file registers the functions and runs the loops; `create` builds an
//! updater and `resume` handles checkpoints and resumed runs.

mod create;
mod resume;

pub use resume::{capture_state, write_checkpoint, write_run_checkpoint};

use super::convert::{err, lift, to_array, vec3, SResult};
use super::handles::{EnergySpec, McHandle, MeshHandle, TraceRow, UserSpec};
use super::user::InterpretedEnergy;
use super::{take_stop, Ctx, Stopped};
use create::{new_state, parse_parallel, parse_params, register_state, set_parallel};
use flippy_core::geometry::Membrane;
use flippy_core::mc::{KindStats, Outcome, Updater, UserRef};
use flippy_core::mesh::Vec3;
use resume::{advance, log_change, resume_into, skipped, sweeps_of};
use rhai::{Dynamic, Engine, FnPtr, Map, NativeCallContext, Position, INT};
use std::path::Path;
use std::rc::Rc;
use std::time::Instant;

/// Run `f` on the updater and its membrane with the user energy lent out:
/// the interpreter adapter when the user term was not lowered.
fn with_mc<R>(
    ctx: &NativeCallContext,
    mc: &McHandle,
    f: impl FnOnce(&mut Updater, &mut Membrane, &mut UserRef) -> Result<R, String>,
) -> SResult<R> {
    let mut guard = mc.write()?;
    let st = &mut *guard;
    let shared = st.mesh.clone();
    let mut m = match shared.try_borrow_mut() {
        Ok(m) => m,
        Err(_) => return err("the mesh is in use (an energy function cannot run the updater)"),
    };
    let r = super::in_updater(|| match (&st.user, st.lowered) {
        (Some(spec), false) => {
            let spec: UserSpec = spec.clone();
            let mut ie = InterpretedEnergy::new(ctx, &spec);
            let mut u: UserRef = Some(&mut ie);
            f(&mut st.updater, &mut m, &mut u)
        }
        _ => st.updater.with_own_user(|upd, u| f(upd, &mut m, u)),
    });
    lift(r)
}

fn total_energy(ctx: &NativeCallContext, mc: &McHandle) -> SResult<f64> {
    with_mc(ctx, mc, |upd, m, u| upd.total_energy(m, u))
}

fn kind_map(k: &KindStats) -> Map {
    let mut m = Map::new();
    m.insert("attempts".into(), (k.attempts as INT).into());
    m.insert("accepted".into(), (k.accepted as INT).into());
    m.insert("acceptance".into(), k.acceptance().into());
    m.insert("bond_length".into(), (k.bond_length as INT).into());
    m.insert("hard_core".into(), (k.hard_core as INT).into());
    m.insert("topology".into(), (k.topology as INT).into());
    m.insert("wall".into(), (k.wall as INT).into());
    m.insert("metropolis".into(), (k.metropolis as INT).into());
    m.insert(
        "self_intersection".into(),
        (k.self_intersection as INT).into(),
    );
    m
}

/// Append a standard trace row for the current state.
pub fn record_row(ctx: &NativeCallContext, mc: &McHandle) -> SResult<TraceRow> {
    let energy = total_energy(ctx, mc)?;
    let mut st = mc.write()?;
    let s = st.updater.stats().clone();
    let [ma, mt, fa, ft] = st.last_counts;
    let rate = |a: u64, t: u64| if t == 0 { 0.0 } else { a as f64 / t as f64 };
    let row = {
        let handle = MeshHandle(st.mesh.clone());
        let m = handle.read()?;
        TraceRow {
            sweep: st.updater.sweeps(),
            energy,
            area: m.area(),
            volume: m.volume(),
            reduced_volume: m.reduced_volume(),
            unit_bending_energy: m.unit_bending_energy(),
            move_acceptance: rate(s.moves.accepted - ma, s.moves.attempts - mt),
            flip_acceptance: rate(s.flips.accepted - fa, s.flips.attempts - ft),
        }
    };
    st.last_counts = [
        s.moves.accepted,
        s.moves.attempts,
        s.flips.accepted,
        s.flips.attempts,
    ];
    st.trace.push(row.clone());
    Ok(row)
}

fn one_sweep(ctx_rhai: &NativeCallContext, ctx: &Ctx, mc: &McHandle) -> SResult<()> {
    with_mc(ctx_rhai, mc, |upd, m, u| upd.sweep_with(m, u))?;
    after_sweep(ctx, mc)
}

/// `n` sweeps (the ones a resumed run has already done fast-forwarded).
fn sweeps(ctx_rhai: &NativeCallContext, ctx: &Ctx, mc: &McHandle, n: u64) -> SResult<()> {
    for _ in 0..advance(ctx, mc, n)? {
        one_sweep(ctx_rhai, ctx, mc)?;
    }
    Ok(())
}

/// Trajectory frames, periodic checkpoints and interrupts, between sweeps.
fn after_sweep(ctx: &Ctx, mc: &McHandle) -> SResult<()> {
    // Frames before the checkpoint: a checkpoint at sweep n implies frame n is written.
    super::api_vtu::after_sweep(ctx, mc)?;
    let n = mc.read()?.updater.sweeps();
    ctx.run.borrow_mut().swept(mc, n);
    if ctx.opts.checkpoint_every > 0 && n.is_multiple_of(ctx.opts.checkpoint_every) {
        let total = ctx.run.borrow().total_sweeps();
        lift(write_run_checkpoint(ctx, mc, &ctx.checkpoint_path(total)))?;
    }
    if let Some(signal) = take_stop() {
        return Err(Stopped {
            signal,
            after_sweep: Some(n),
        }
        .into_error(Position::NONE));
    }
    Ok(())
}

fn outcome_bool(o: Outcome) -> bool {
    o == Outcome::Accepted
}

/// Register the updater API.
pub fn register(engine: &mut Engine, ctx: &Rc<Ctx>) {
    engine.register_type_with_name::<McHandle>("Updater");

    let c = ctx.clone();
    engine.register_fn(
        "metropolis",
        move |rctx: NativeCallContext,
              mesh: MeshHandle,
              energy: EnergySpec,
              params: Map|
              -> SResult<McHandle> {
            if let Some(e) = c.resume_error.borrow().clone() {
                return err(e);
            }
            let moves = create::parse_species_moves(&params)?;
            let parallel = parse_parallel(&params)?;
            let params = parse_params(&c, params)?;
            // Per-species c0 becomes the nodes' c0 before the updater reads it.
            if let Some(s) = &energy.native.species {
                s.apply_c0(&mut *mesh.write()?);
            }
            let mut st = new_state(&rctx, &c, &mesh, &energy, params)?;
            set_parallel(&mut st, &energy, parallel)?;
            lift(
                st.updater
                    .set_species_moves(moves)
                    .map_err(|e| format!("metropolis: {e}")),
            )?;
            register_state(&c, st)
        },
    );
    let c = ctx.clone();
    engine.register_fn(
        "resume",
        move |rctx: NativeCallContext,
              mesh: MeshHandle,
              energy: EnergySpec,
              path: &str|
              -> SResult<McHandle> {
            let p = Path::new(path).to_path_buf();
            let p = if p.exists() { p } else { c.out_path(path) };
            c.opts
                .fs
                .check(
                    &c.opts.out_dir,
                    "resume",
                    path,
                    &p,
                    super::sandbox::Access::Read,
                )
                .or_else(err)?;
            resume_into(&rctx, &c, &mesh, &energy, &p)
        },
    );
    let c = ctx.clone();
    engine.register_fn(
        "checkpoint",
        move |mc: &mut McHandle, path: &str| -> SResult<()> {
            lift(write_checkpoint(
                &*mc.read()?,
                &c.write_path("checkpoint", path)?,
            ))
        },
    );

    let c = ctx.clone();
    engine.register_fn(
        "move_sweep",
        move |ctx: NativeCallContext, mc: &mut McHandle| -> SResult<()> {
            if skipped(&c, mc) {
                return Ok(());
            }
            with_mc(&ctx, mc, |upd, m, u| upd.move_sweep_with(m, u))
        },
    );
    let c = ctx.clone();
    engine.register_fn(
        "flip_sweep",
        move |ctx: NativeCallContext, mc: &mut McHandle| -> SResult<()> {
            if advance(&c, mc, 1)? == 0 {
                return Ok(());
            }
            with_mc(&ctx, mc, |upd, m, u| {
                upd.flip_sweep_with(m, u)?;
                // A move sweep followed by a flip sweep counts as one sweep.
                upd.count_sweep();
                Ok(())
            })?;
            after_sweep(&c, mc)
        },
    );
    let c = ctx.clone();
    engine.register_fn(
        "sweep",
        move |ctx: NativeCallContext, mc: &mut McHandle| -> SResult<()> { sweeps(&ctx, &c, mc, 1) },
    );
    let c = ctx.clone();
    engine.register_fn(
        "sweep",
        move |ctx: NativeCallContext, mc: &mut McHandle, n: INT| -> SResult<()> {
            sweeps(&ctx, &c, mc, n.max(0) as u64)
        },
    );
    let c = ctx.clone();
    engine.register_fn(
        "move_node",
        move |ctx: NativeCallContext, mc: &mut McHandle, i: INT| -> SResult<bool> {
            if skipped(&c, mc) {
                return Ok(false);
            }
            if i < 0 {
                return err(format!("node {i} does not exist"));
            }
            with_mc(&ctx, mc, |upd, m, u| upd.move_node_with(m, i as usize, u)).map(outcome_bool)
        },
    );
    let c = ctx.clone();
    engine.register_fn(
        "flip_node",
        move |ctx: NativeCallContext, mc: &mut McHandle, i: INT| -> SResult<bool> {
            if skipped(&c, mc) {
                return Ok(false);
            }
            if i < 0 {
                return err(format!("node {i} does not exist"));
            }
            with_mc(&ctx, mc, |upd, m, u| upd.flip_node_with(m, i as usize, u)).map(outcome_bool)
        },
    );
    let c = ctx.clone();
    engine.register_fn(
        "box_move",
        move |ctx: NativeCallContext, mc: &mut McHandle| -> SResult<bool> {
            if skipped(&c, mc) {
                return Ok(false);
            }
            with_mc(&ctx, mc, |upd, m, u| upd.box_move_with(m, u)).map(outcome_bool)
        },
    );
    engine.register_get("box", |mc: &mut McHandle| -> SResult<rhai::Array> {
        let b = mc.read()?.mesh.borrow().mesh().boundary();
        match b {
            flippy_core::mesh::Boundary::Periodic { lx, ly } => Ok(to_array(&[lx, ly])),
            _ => err("mc.box: only a periodic patch has a box"),
        }
    });
    engine.register_get("box_acceptance", |mc: &mut McHandle| -> SResult<_> {
        Ok(mc.read()?.updater.stats().boxes.acceptance())
    });
    let c = ctx.clone();
    engine.register_fn(
        "flip_edge",
        move |ctx: NativeCallContext, mc: &mut McHandle, i: INT, j: INT| -> SResult<bool> {
            if skipped(&c, mc) {
                return Ok(false);
            }
            if i < 0 || j < 0 {
                return err("node ids must be ≥ 0");
            }
            with_mc(&ctx, mc, |upd, m, u| {
                upd.flip_edge_with(m, i as usize, j as usize, u)
            })
            .map(outcome_bool)
        },
    );
    let c = ctx.clone();
    engine.register_fn(
        "run",
        move |ctx: NativeCallContext,
              mc: &mut McHandle,
              total: INT,
              every: INT,
              cb: FnPtr|
              -> SResult<()> { run_loop(&ctx, &c, mc, total, every, Some(cb)) },
    );
    let c = ctx.clone();
    engine.register_fn(
        "run",
        move |ctx: NativeCallContext, mc: &mut McHandle, total: INT, every: INT| -> SResult<()> {
            run_loop(&ctx, &c, mc, total, every, None)
        },
    );
    engine.register_fn(
        "record",
        |ctx: NativeCallContext, mc: &mut McHandle| -> SResult<()> {
            record_row(&ctx, mc).map(|_| ())
        },
    );

    engine.register_get("energy", |ctx: NativeCallContext, mc: &mut McHandle| {
        total_energy(&ctx, mc)
    });
    let c = ctx.clone();
    engine.register_get("sweeps", move |mc: &mut McHandle| -> SResult<_> {
        Ok(sweeps_of(&c, mc)? as INT)
    });
    engine.register_get("mesh", |mc: &mut McHandle| -> SResult<_> {
        Ok(MeshHandle(mc.read()?.mesh.clone()))
    });
    engine.register_get("seed", |mc: &mut McHandle| -> SResult<_> {
        Ok(mc.read()?.updater.params().seed as INT)
    });
    engine.register_get("l_min", |mc: &mut McHandle| -> SResult<_> {
        Ok(mc.read()?.updater.params().l_min)
    });
    engine.register_get("l_max", |mc: &mut McHandle| -> SResult<_> {
        Ok(mc.read()?.updater.params().l_max)
    });
    engine.register_get("flip_mode", |mc: &mut McHandle| -> SResult<_> {
        Ok(mc.read()?.updater.params().flip_mode.name().to_string())
    });
    engine.register_get("domains", |mc: &mut McHandle| -> SResult<_> {
        Ok(mc.read()?.updater.domains() as INT)
    });
    engine.register_get("threads", |mc: &mut McHandle| -> SResult<_> {
        Ok(mc.read()?.updater.threads() as INT)
    });
    engine.register_set("threads", |mc: &mut McHandle, v: INT| -> SResult<()> {
        if v < 1 {
            return err(format!(
                "mc.threads = {v}: the number of worker threads must be ≥ 1"
            ));
        }
        lift(mc.write()?.updater.set_threads(v as usize))
    });
    engine.register_get("lowered", |mc: &mut McHandle| -> SResult<_> {
        Ok(mc.read()?.lowered)
    });
    engine.register_get("kT", |mc: &mut McHandle| -> SResult<_> {
        Ok(mc.read()?.updater.params().kt)
    });
    let c = ctx.clone();
    engine.register_set("kT", move |mc: &mut McHandle, v: f64| -> SResult<()> {
        lift(mc.write()?.updater.set_kt(v))?;
        log_change(&c, mc, "kT", v)
    });
    let c = ctx.clone();
    engine.register_set("kT", move |mc: &mut McHandle, v: INT| -> SResult<()> {
        lift(mc.write()?.updater.set_kt(v as f64))?;
        log_change(&c, mc, "kT", v as f64)
    });
    engine.register_get("step", |mc: &mut McHandle| -> SResult<_> {
        Ok(mc.read()?.updater.params().step)
    });
    let c = ctx.clone();
    engine.register_set("step", move |mc: &mut McHandle, v: f64| -> SResult<()> {
        lift(mc.write()?.updater.set_step(v))?;
        log_change(&c, mc, "step", v)
    });
    // `mc.step = 1` must work like `mc.kT = 1`: without this an integer
    // literal finds no setter and the error talks about Rhai types.
    let c = ctx.clone();
    engine.register_set("step", move |mc: &mut McHandle, v: INT| -> SResult<()> {
        lift(mc.write()?.updater.set_step(v as f64))?;
        log_change(&c, mc, "step", v as f64)
    });
    engine.register_get("move_acceptance", |mc: &mut McHandle| -> SResult<_> {
        Ok(mc.read()?.updater.stats().moves.acceptance())
    });
    engine.register_get("flip_acceptance", |mc: &mut McHandle| -> SResult<_> {
        Ok(mc.read()?.updater.stats().flips.acceptance())
    });
    engine.register_get("stats", |mc: &mut McHandle| -> SResult<Map> {
        let st = mc.read()?;
        let s = st.updater.stats();
        let mut m = Map::new();
        m.insert("moves".into(), Dynamic::from_map(kind_map(&s.moves)));
        m.insert("flips".into(), Dynamic::from_map(kind_map(&s.flips)));
        m.insert(
            "particles".into(),
            Dynamic::from_map(kind_map(&s.particles)),
        );
        m.insert("boxes".into(), Dynamic::from_map(kind_map(&s.boxes)));
        if !s.species.is_empty() {
            m.insert("species".into(), Dynamic::from_map(kind_map(&s.species)));
        }
        Ok(m)
    });
    engine.register_fn("reset_stats", |mc: &mut McHandle| -> SResult<()> {
        let mut st = mc.write()?;
        st.updater.reset_stats();
        st.last_counts = [0; 4];
        Ok(())
    });
    engine.register_get("trace", |mc: &mut McHandle| -> SResult<rhai::Array> {
        Ok(mc
            .read()?
            .trace
            .iter()
            .map(|r| {
                let mut m = Map::new();
                m.insert("sweep".into(), (r.sweep as INT).into());
                m.insert("energy".into(), r.energy.into());
                m.insert("area".into(), r.area.into());
                m.insert("volume".into(), r.volume.into());
                m.insert("reduced_volume".into(), r.reduced_volume.into());
                m.insert("unit_bending_energy".into(), r.unit_bending_energy.into());
                m.insert("move_acceptance".into(), r.move_acceptance.into());
                m.insert("flip_acceptance".into(), r.flip_acceptance.into());
                Dynamic::from_map(m)
            })
            .collect())
    });
    engine.register_fn("trap_force", |mc: &mut McHandle| -> SResult<rhai::Array> {
        let st = mc.read()?;
        let m = MeshHandle(st.mesh.clone());
        let f = st.updater.energy.trap_force(&*m.read()?);
        Ok(to_array(&[f.x, f.y, f.z]))
    });
    engine.register_fn(
        "shift_traps",
        |mc: &mut McHandle, d: Dynamic| -> SResult<()> {
            let d = Vec3::from(vec3(&d, "shift_traps: the shift")?);
            if mc.write()?.updater.energy.shift_traps(&d) == 0 {
                return err("shift_traps: the updater's energy has no trap");
            }
            Ok(())
        },
    );
    engine.register_fn("to_string", |mc: &mut McHandle| -> SResult<String> {
        let st = mc.read()?;
        let p = st.updater.params();
        Ok(format!(
            "Updater: {} sweeps, kT {}, step {}, l_min {}, l_max {}, flips \"{}\", move acceptance {:.3}, flip acceptance {:.3}",
            st.updater.sweeps(),
            p.kt,
            p.step,
            p.l_min,
            p.l_max,
            p.flip_mode.name(),
            st.updater.stats().moves.acceptance(),
            st.updater.stats().flips.acceptance()
        ))
    });
}

/// `mc.run(total, every, callback)`: sweep until `total` sweeps are done
/// (counting any done before, so a resumed run continues where it stopped),
/// recording a trace row and calling `callback(mc)` every `every` sweeps.
fn run_loop(
    ctx_rhai: &NativeCallContext,
    ctx: &Ctx,
    mc: &mut McHandle,
    total: INT,
    every: INT,
    cb: Option<FnPtr>,
) -> SResult<()> {
    if total < 0 || every < 0 {
        return err(format!(
            "run: total ({total}) and every ({every}) must be ≥ 0"
        ));
    }
    let total = total as u64;
    let every = every as u64;
    // A resumed run fast-forwards to its checkpoint (the rows and callbacks
    // up to there were done by the run that wrote it).
    let done = sweeps_of(ctx, mc)?;
    if done < total && advance(ctx, mc, total - done)? == 0 {
        return Ok(());
    }
    if done >= total {
        return Ok(());
    }
    let start = mc.read()?.updater.sweeps();
    if start == 0 && every > 0 && mc.read()?.trace.is_empty() {
        record_row(ctx_rhai, mc)?;
        if let Some(cb) = &cb {
            let _ = cb.call_within_context::<Dynamic>(ctx_rhai, (mc.clone(),))?;
        }
    }
    let t0 = Instant::now();
    let bar = super::progress::Progress::new(ctx, start, total);
    while mc.read()?.updater.sweeps() < total {
        with_mc(ctx_rhai, mc, |upd, m, u| upd.sweep_with(m, u))?;
        let n = mc.read()?.updater.sweeps();
        if every > 0 && n.is_multiple_of(every) {
            let row = record_row(ctx_rhai, mc)?;
            bar.update(n, &row, t0.elapsed().as_secs_f64(), n - start);
            if let Some(cb) = &cb {
                let _ = cb.call_within_context::<Dynamic>(ctx_rhai, (mc.clone(),))?;
            }
        }
        // After the trace row and callback, so a checkpoint holds this sweep's row.
        after_sweep(ctx, mc)?;
    }
    bar.finish();
    Ok(())
}
