//! Script functions for the Metropolis updater: creation (and resuming from a
//! checkpoint), sweeps, single-node updates, run loops with traces, statistics.

use super::convert::{err, lift, to_array, vec3, Params, SResult};
use super::handles::{EnergySpec, McHandle, McState, MeshHandle, TraceRow, UserSpec};
use super::replay::Advance;
use super::user::InterpretedEnergy;
use super::{lower, take_stop, Ctx, Stopped};
use crate::geometry::Membrane;
use crate::io::checkpoint::{Checkpoint, UpdaterOrigin};
use crate::mc::{
    BondRule, FlipMode, KindStats, McParams, MoveShape, Outcome, SpeciesMoves, Updater, UserRef,
};
use crate::mesh::{Mesh, Vec3};
use crate::spatial::{self, CellList};
use rhai::{Dynamic, Engine, FnPtr, Map, NativeCallContext, Position, INT};
use std::cell::RefCell;
use std::path::Path;
use std::rc::Rc;
use std::time::Instant;

const MC_KEYS: &[&str] = &[
    "kT",
    "seed",
    "l_min",
    "l_max",
    "step",
    "move_shape",
    "flip_mode",
    "bond_rule",
    "min_valence",
    "max_valence",
    "hard_core",
    "strict_self_avoidance",
    "frame_tension",
    "box_step",
    "kawasaki",
    "swaps",
    "species_flips",
    "delta_mu",
];

/// The species moves of `metropolis`'s options (attempts per node per sweep).
fn parse_species_moves(map: &Map) -> SResult<SpeciesMoves> {
    let p = Params::new("metropolis", map.clone(), MC_KEYS)?;
    let s = SpeciesMoves {
        kawasaki: p.non_negative("kawasaki", Some(0.0))?,
        swaps: p.non_negative("swaps", Some(0.0))?,
        flips: p.non_negative("species_flips", Some(0.0))?,
        delta_mu: p.f64_or("delta_mu", 0.0)?,
    };
    lift(s.validate().map_err(|e| format!("metropolis: {e}")))?;
    Ok(s)
}

fn parse_params(ctx: &Ctx, map: Map) -> SResult<McParams> {
    let p = Params::new("metropolis", map, MC_KEYS)?;
    let l_min = p.positive("l_min", None)?;
    let l_max = p.positive("l_max", None)?;
    let mut params = McParams {
        kt: p.non_negative("kT", Some(1.0))?,
        l_min,
        l_max,
        step: p.positive("step", Some(l_min / 8.0))?,
        move_shape: match p.opt_str("move_shape")?.as_deref() {
            None | Some("cube") => MoveShape::Cube,
            Some("ball") => MoveShape::Ball,
            Some(o) => {
                return err(format!(
                    "metropolis: unknown move_shape \"{o}\"; valid: \"cube\", \"ball\""
                ))
            }
        },
        bond_rule: match p.opt_str("bond_rule")? {
            None => BondRule::Toward,
            Some(s) => lift(BondRule::parse(&s))?,
        },
        flip_mode: match p.opt_str("flip_mode")? {
            None => FlipMode::UniformEdge,
            Some(s) => lift(FlipMode::parse(&s))?,
        },
        min_valence: p.opt_uint("min_valence")?.unwrap_or(4) as usize,
        max_valence: p.opt_uint("max_valence")?.map(|v| v as usize),
        hard_core: p.bool_or("hard_core", true)?,
        strict_self_avoidance: p.bool_or("strict_self_avoidance", false)?,
        frame_tension: p.opt_f64("frame_tension")?,
        box_step: p.positive("box_step", Some(0.01))?,
        seed: p.opt_uint("seed")?.unwrap_or(1),
    };
    if let Some(s) = ctx.opts.seed {
        params.seed = s;
    }
    lift(params.validate().map_err(|e| format!("metropolis: {e}")))?;
    Ok(params)
}

/// Meshes up to this many nodes are checked for overlaps pair by pair at
/// setup (a few milliseconds); larger ones through a cell list.
const BRUTE_FORCE_NODES: usize = 2000;

/// A pair of non-bonded nodes closer than `l_min`, with their distance: the
/// closest pair on small meshes, the first one found on large ones.
///
/// With hard beads such a start is a trap, not a state: every move of either
/// node is rejected while they overlap, so the run would silently freeze them.
fn first_overlap(mesh: &Mesh, l_min: f64) -> Option<(usize, usize, f64)> {
    let n = mesh.n_nodes();
    let pair = |i: usize, j: usize| (!mesh.bonded(i, j)).then(|| (i, j, mesh.delta(i, j).norm()));
    if n <= BRUTE_FORCE_NODES {
        // The engine's own brute-force check screens; only a bad start pays
        // for finding which pair it is.
        if spatial::min_nonbonded_distance(mesh) >= l_min {
            return None;
        }
        return (0..n)
            .flat_map(|i| (i + 1..n).filter_map(move |j| pair(i, j)))
            .filter(|&(_, _, d)| d < l_min)
            .min_by(|a, b| a.2.total_cmp(&b.2));
    }
    let cells = CellList::new(mesh, l_min);
    let l2 = l_min * l_min;
    (0..n).find_map(|i| {
        let p = mesh.position(i);
        let hit = cells.any_within(mesh, &p, l2, |j| {
            j as usize <= i || mesh.bonded(i, j as usize)
        });
        if !hit {
            return None;
        }
        (i + 1..n)
            .filter_map(|j| pair(i, j))
            .find(|&(_, _, d)| d < l_min)
    })
}

/// Make an updater state (trying to lower a user energy to native code).
fn new_state(
    ctx_rhai: &NativeCallContext,
    ctx: &Ctx,
    mesh: &MeshHandle,
    energy: &EnergySpec,
    params: McParams,
) -> SResult<McState> {
    let m = mesh.read()?;
    super::api_mesh::positions_in_range("metropolis", m.mesh().positions())?;
    if params.hard_core {
        if let Some((i, j, d)) = first_overlap(m.mesh(), params.l_min) {
            return err(format!(
                "metropolis: nodes {i} and {j} are not bonded but only {d:.6} apart, closer than l_min = {}: \
                 the hard beads overlap at the start and could never separate; move them apart, scale the mesh up, \
                 lower l_min, or pass hard_core: false",
                params.l_min
            ));
        }
    }
    if params.strict_self_avoidance {
        // The check keeps a clean surface clean; it cannot undo a start that
        // already passes through itself.
        let found = lift(
            crate::analysis::intersect::self_intersections(m.mesh())
                .map_err(|e| format!("metropolis: strict_self_avoidance: {e}")),
        )?;
        if let Some(&[a, b]) = found.pairs.first() {
            let tris = m.mesh().triangles();
            return err(format!(
                "metropolis: strict_self_avoidance: the starting mesh already intersects itself ({} triangle pairs, e.g. faces {:?} and {:?}); start from a surface without intersections",
                found.count(),
                tris[a],
                tris[b]
            ));
        }
    }
    let mut updater = lift(Updater::new(&m, energy.native.clone(), params.clone()))?;
    let mut lowered = false;
    if let Some(spec) = &energy.user {
        match lower::lower_or_reject(ctx_rhai, spec) {
            Ok(native) => {
                updater.user = Some(native);
                lowered = true;
            }
            Err(lower::LowerFailure::Invalid(why)) => {
                return err(format!(
                    "metropolis: energy function `{}`: {why}",
                    spec.fnptr.fn_name()
                ))
            }
            Err(lower::LowerFailure::Unsupported(why)) => ctx.notice(format!(
                "notice: energy function `{}` runs in the Rhai interpreter (slower): {why}",
                spec.fnptr.fn_name()
            )),
        }
    }
    let outside = updater.bonds_outside_window(&m);
    if outside > 0 && !ctx.opts.quiet {
        ctx.notice(format!(
            "setup: {outside} of {} bonds start outside [l_min, l_max] = [{}, {}]; moves may only bring them closer",
            m.mesh().n_edges(),
            params.l_min,
            params.l_max
        ));
    }
    if let Some(w) = params.warning() {
        ctx.notice(w);
    }
    Ok(McState {
        updater,
        mesh: mesh.0.clone(),
        user: energy.user.clone(),
        lowered,
        trace: Vec::new(),
        last_counts: [0; 4],
    })
}

/// Register a new updater with the run (its record in checkpoints); in a
/// resumed run, check it against the checkpoint's and install the
/// checkpointed state if it is already due.
fn register_state(ctx: &Ctx, st: McState) -> SResult<McHandle> {
    let origin = {
        let m = st.mesh.borrow();
        UpdaterOrigin {
            params: st.updater.params().clone(),
            energy: st.updater.energy.clone(),
            user_energy: st.user.as_ref().map(|u| u.fnptr.fn_name().to_string()),
            nodes: m.n_nodes(),
            boundary: m.mesh().boundary(),
        }
    };
    let sweeps = st.updater.sweeps();
    let h = McHandle(Rc::new(RefCell::new(st)));
    ctx.updaters.borrow_mut().push(Rc::downgrade(&h.0));
    let due = lift(ctx.run.borrow_mut().created(&h, origin, sweeps))?;
    if let Some(ck) = due {
        install(ctx, &h, &ck)?;
    }
    Ok(h)
}

/// Put a checkpointed updater state in place of a replayed updater's: the
/// membrane, RNG, statistics, trace and native energy (moved particles,
/// shifted traps) all come from the checkpoint; `kT` and `step` are the
/// replay's, which made the same assignments the checkpointed run did up to
/// this point (and a schedule may have made more since its checkpoint).
fn install(ctx: &Ctx, mc: &McHandle, ck: &Checkpoint) -> SResult<()> {
    let file = ctx
        .opts
        .resume
        .as_ref()
        .map_or("--resume".to_string(), |p| p.display().to_string());
    let in_file = |e: String| format!("{file}: {e}");
    let mut st = mc.write()?;
    // Mobile particles have moved since the script placed them: their
    // centres are state and come from the checkpoint; nothing else may differ.
    if !ck.energy.same_up_to_particle_centers(&st.updater.energy) {
        let mut diffs = Vec::new();
        crate::io::checkpoint::json_differences(
            "energy",
            &serde_json::to_value(&ck.energy).unwrap_or_default(),
            &serde_json::to_value(&st.updater.energy).unwrap_or_default(),
            &mut diffs,
        );
        return err(in_file(format!(
            "the checkpoint was written with a different energy than this script builds: {}",
            diffs.join("; ")
        )));
    }
    let membrane = lift(ck.membrane().map_err(in_file))?;
    let mut state = ck.updater.clone();
    state.params.kt = st.updater.params().kt;
    state.params.step = st.updater.params().step;
    let user = st.updater.user.take();
    {
        let mut m = st
            .mesh
            .try_borrow_mut()
            .or_else(|_| err("--resume: the mesh is in use"))?;
        *m = membrane;
    }
    let m = st.mesh.clone();
    let m = m.borrow();
    let mut updater =
        lift(Updater::new(&m, ck.energy.clone(), state.params.clone()).map_err(in_file))?;
    updater.user = user;
    lift(updater.restore(&m, state).map_err(in_file))?;
    st.updater = updater;
    st.trace = serde_json::from_value(ck.extra.get("trace").cloned().unwrap_or_default())
        .unwrap_or_default();
    st.last_counts =
        serde_json::from_value(ck.extra.get("last_counts").cloned().unwrap_or_default())
            .unwrap_or_default();
    if !ctx.opts.quiet && !ctx.run.borrow().replaying() {
        if let Some(p) = &ctx.opts.resume {
            eprintln!(
                "resumed from {} at sweep {}",
                p.display(),
                st.updater.sweeps()
            );
        }
    }
    Ok(())
}

/// How many of `n` sweeps `mc` runs for real (in a resumed run, the ones
/// before the checkpoint are fast-forwarded), installing the checkpointed
/// state when the call reaches it.
fn advance(ctx: &Ctx, mc: &McHandle, n: u64) -> SResult<u64> {
    let step = lift(ctx.run.borrow_mut().advance(mc, n))?;
    match step {
        Advance::Run(k) => Ok(k),
        Advance::InstallThenRun(ck, k) => {
            install(ctx, mc, &ck)?;
            Ok(k)
        }
    }
}

/// Whether single-node calls on `mc` are skipped (fast-forwarding).
fn skipped(ctx: &Ctx, mc: &McHandle) -> bool {
    ctx.run.borrow().skips(mc)
}

/// The sweep count a script sees (virtual while fast-forwarding).
fn sweeps_of(ctx: &Ctx, mc: &McHandle) -> SResult<u64> {
    match ctx.run.borrow().virtual_sweeps(mc) {
        Some(n) => Ok(n),
        None => Ok(mc.read()?.updater.sweeps()),
    }
}

/// Log `mc.kT = …` / `mc.step = …` (a resumed run checks it against the
/// checkpointed run's assignments).
fn log_change(ctx: &Ctx, mc: &McHandle, name: &str, value: f64) -> SResult<()> {
    let sweep = mc.read()?.updater.sweeps();
    lift(ctx.run.borrow_mut().changed(mc, name, value, sweep))
}

/// Each energy term and parameter that differs between a checkpoint's
/// energy and the script's, as `term.parameter: value in the checkpoint,
/// value now` (mobile particles' centres are state, not a difference).
pub(crate) fn energy_differences(
    saved: &crate::energy::Energy,
    now: &crate::energy::Energy,
) -> Vec<String> {
    let json = |e: &crate::energy::Energy| {
        let mut e = e.clone();
        for q in e.particles.iter_mut().filter(|q| q.mobile()) {
            q.center = [0.0; 3];
        }
        serde_json::to_value(e).unwrap_or_default()
    };
    let mut out = Vec::new();
    crate::io::checkpoint::json_differences("", &json(saved), &json(now), &mut out);
    out
}

/// Replace `mesh`'s membrane with the checkpoint's and restore the updater.
fn resume_into(
    ctx_rhai: &NativeCallContext,
    ctx: &Ctx,
    mesh: &MeshHandle,
    energy: &EnergySpec,
    path: &Path,
) -> SResult<McHandle> {
    let ck = lift(Checkpoint::load(path))?;
    // Mobile particles have moved since the script placed them: their
    // centres are state and come from the checkpoint.
    if !ck.energy.same_up_to_particle_centers(&energy.native) {
        return err(format!(
            "{}: the checkpoint was written with a different energy than this script builds: {}",
            path.display(),
            energy_differences(&ck.energy, &energy.native).join("; ")
        ));
    }
    let saved_user = ck
        .extra
        .get("user_energy")
        .and_then(|v| v.as_str())
        .map(|s| s.to_string());
    let this_user = energy.user.as_ref().map(|u| u.fnptr.fn_name().to_string());
    if saved_user != this_user {
        return err(format!(
            "{}: the checkpoint used user energy {:?} but the script passes {:?}",
            path.display(),
            saved_user,
            this_user
        ));
    }
    // Name the file in every error: a bad checkpoint is the user's first suspect.
    let in_file = |e: String| format!("{}: {e}", path.display());
    lift(ck.updater.params.validate().map_err(in_file))?;
    let membrane = lift(ck.membrane().map_err(in_file))?;
    *mesh.write()? = membrane;
    let resumed_energy = EnergySpec {
        native: ck.energy.clone(),
        user: energy.user.clone(),
    };
    let mut st = new_state(
        ctx_rhai,
        ctx,
        mesh,
        &resumed_energy,
        ck.updater.params.clone(),
    )?;
    lift(
        st.updater
            .restore(&*mesh.read()?, ck.updater.clone())
            .map_err(in_file),
    )?;
    st.trace = serde_json::from_value(ck.extra.get("trace").cloned().unwrap_or_default())
        .unwrap_or_default();
    st.last_counts =
        serde_json::from_value(ck.extra.get("last_counts").cloned().unwrap_or_default())
            .unwrap_or_default();
    if !ctx.opts.quiet && !ctx.run.borrow().replaying() {
        eprintln!(
            "resumed from {} at sweep {}",
            path.display(),
            st.updater.sweeps()
        );
    }
    register_state(ctx, st)
}

/// Write a checkpoint of an updater (`checkpoint(mc, path)` in a script).
pub fn write_checkpoint(st: &McState, path: &Path) -> Result<(), String> {
    capture_state(st)?.save(path)
}

/// Write a checkpoint of the whole run, taken at updater `mc` (periodic
/// checkpoints, and the CLI's on a stop).
pub fn write_run_checkpoint(ctx: &Ctx, mc: &McHandle, path: &Path) -> Result<(), String> {
    ctx.run.borrow().checkpoint(mc, capture_state)?.save(path)
}

/// The complete state of one updater and its membrane.
pub fn capture_state(st: &McState) -> Result<Checkpoint, String> {
    let mut m = st
        .mesh
        .try_borrow_mut()
        .map_err(|_| "cannot write a checkpoint while the mesh is being updated".to_string())?;
    // The egg holds node geometry; the refresh leaves area and volume as they are.
    m.refresh();
    let extra = serde_json::json!({
        "trace": st.trace,
        "last_counts": st.last_counts,
        "user_energy": st.user.as_ref().map(|u| u.fnptr.fn_name().to_string()),
    });
    Ok(Checkpoint::capture(
        &m,
        &st.updater.energy,
        st.updater.state(),
        extra,
    ))
}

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
            let moves = parse_species_moves(&params)?;
            let params = parse_params(&c, params)?;
            // Per-species c0 becomes the nodes' c0 before the updater reads it.
            if let Some(s) = &energy.native.species {
                s.apply_c0(&mut *mesh.write()?);
            }
            let mut st = new_state(&rctx, &c, &mesh, &energy, params)?;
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
            crate::mesh::Boundary::Periodic { lx, ly } => Ok(to_array(&[lx, ly])),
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
