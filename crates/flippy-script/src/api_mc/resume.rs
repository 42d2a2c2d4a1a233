//! Checkpoints and resumed runs of an updater: installing a checkpointed
//! state when a resumed run reaches it (and fast-forwarding the sweeps
//! before), resuming from a file (`metropolis(…, #{resume: …})`), the energy
//! differences a mismatched checkpoint reports, and writing checkpoints.

use super::create::{new_state, register_state};
use crate::convert::{err, lift, SResult};
use crate::handles::{EnergySpec, McHandle, McState, MeshHandle};
use crate::replay::Advance;
use crate::Ctx;
use flippy_core::mc::Updater;
use flippy_io::checkpoint::Checkpoint;
use rhai::NativeCallContext;
use std::path::Path;

/// Put a checkpointed updater state in place of a replayed updater's: the
/// membrane, RNG, statistics, trace and native energy (moved particles,
/// shifted traps) all come from the checkpoint; `kT` and `step` are the
/// replay's, which made the same assignments the checkpointed run did up to
/// this point (and a schedule may have made more since its checkpoint).
pub(super) fn install(ctx: &Ctx, mc: &McHandle, ck: &Checkpoint) -> SResult<()> {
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
        flippy_io::checkpoint::json_differences(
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
    let membrane = lift(ck.membrane().map_err(|e| in_file(e.to_string())))?;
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
    // Worker threads are not state: keep the replayed updater's.
    if updater.domains() > 1 {
        lift(updater.set_threads(st.updater.threads()))?;
    }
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
pub(super) fn advance(ctx: &Ctx, mc: &McHandle, n: u64) -> SResult<u64> {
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
pub(super) fn skipped(ctx: &Ctx, mc: &McHandle) -> bool {
    ctx.run.borrow().skips(mc)
}

/// The sweep count a script sees (virtual while fast-forwarding).
pub(super) fn sweeps_of(ctx: &Ctx, mc: &McHandle) -> SResult<u64> {
    match ctx.run.borrow().virtual_sweeps(mc) {
        Some(n) => Ok(n),
        None => Ok(mc.read()?.updater.sweeps()),
    }
}

/// Log `mc.kT = …` / `mc.step = …` (a resumed run checks it against the
/// checkpointed run's assignments).
pub(super) fn log_change(ctx: &Ctx, mc: &McHandle, name: &str, value: f64) -> SResult<()> {
    let sweep = mc.read()?.updater.sweeps();
    lift(ctx.run.borrow_mut().changed(mc, name, value, sweep))
}

/// Each energy term and parameter that differs between a checkpoint's
/// energy and the script's, as `term.parameter: value in the checkpoint,
/// value now` (mobile particles' centres are state, not a difference).
pub(crate) fn energy_differences(
    saved: &flippy_core::energy::Energy,
    now: &flippy_core::energy::Energy,
) -> Vec<String> {
    let json = |e: &flippy_core::energy::Energy| {
        let mut e = e.clone();
        for q in e.particles.iter_mut().filter(|q| q.mobile()) {
            q.center = [0.0; 3];
        }
        serde_json::to_value(e).unwrap_or_default()
    };
    let mut out = Vec::new();
    flippy_io::checkpoint::json_differences("", &json(saved), &json(now), &mut out);
    out
}

/// Replace `mesh`'s membrane with the checkpoint's and restore the updater.
pub(super) fn resume_into(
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
    let membrane = lift(ck.membrane().map_err(|e| in_file(e.to_string())))?;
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
    capture_state(st)?.save(path).map_err(|e| e.to_string())
}

/// Write a checkpoint of the whole run, taken at updater `mc` (periodic
/// checkpoints, and the CLI's on a stop).
pub fn write_run_checkpoint(ctx: &Ctx, mc: &McHandle, path: &Path) -> Result<(), String> {
    ctx.run
        .borrow()
        .checkpoint(mc, capture_state)?
        .save(path)
        .map_err(|e| e.to_string())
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
