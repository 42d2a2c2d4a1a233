//! Creating an updater from a script (`metropolis(mesh, energy, #{…})`):
//! its parameter map, the setup checks (nodes that start closer than l_min),
//! lowering the user energy, and the handle the script holds.

use super::resume::install;
use crate::convert::{err, lift, Params, SResult};
use crate::handles::{EnergySpec, McHandle, McState, MeshHandle};
use crate::{lower, Ctx};
use flippy_core::mc::{BondRule, FlipMode, McParams, MoveShape, SpeciesMoves, Updater};
use flippy_core::mesh::Mesh;
use flippy_core::spatial::{self, CellList};
use flippy_io::checkpoint::UpdaterOrigin;
use rhai::{Map, NativeCallContext};
use std::cell::RefCell;
use std::rc::Rc;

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
    "domains",
    "threads",
];

/// The species moves of `metropolis`'s options (attempts per node per sweep).
pub(super) fn parse_species_moves(map: &Map) -> SResult<SpeciesMoves> {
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

/// The updater options `domains` (the parallel move sweep's domains, 0 or
/// 1: serial; part of what the chain depends on) and `threads` (worker
/// threads, default 1; results do not depend on it).
pub(super) fn parse_parallel(map: &Map) -> SResult<(usize, usize)> {
    let p = Params::new("metropolis", map.clone(), MC_KEYS)?;
    let domains = p.opt_uint("domains")?.unwrap_or(0) as usize;
    let threads = p.opt_uint("threads")?.unwrap_or(1) as usize;
    if threads == 0 {
        return err("metropolis: `threads` must be ≥ 1, got 0".to_string());
    }
    if threads > 1 && domains <= 1 {
        return err(format!(
            "metropolis: `threads: {threads}` needs the parallel move sweep: set `domains` (≥ 2) too"
        ));
    }
    Ok((domains, threads))
}

/// Turn on the parallel move sweep of a new updater (`domains` ≥ 2).
pub(super) fn set_parallel(
    st: &mut McState,
    energy: &EnergySpec,
    (domains, threads): (usize, usize),
) -> SResult<()> {
    if domains <= 1 {
        return Ok(());
    }
    if let Some(u) = &energy.user {
        return err(format!(
            "metropolis: `domains: {domains}`: the parallel move sweep cannot run the script energy `{}` (a Rhai function runs on one thread); drop `domains`, or use native energy terms",
            u.fnptr.fn_name()
        ));
    }
    let m = st.mesh.borrow();
    lift(
        st.updater
            .set_domains(&m, domains)
            .map_err(|e| format!("metropolis: {e}")),
    )?;
    lift(
        st.updater
            .set_threads(threads)
            .map_err(|e| format!("metropolis: {e}")),
    )?;
    Ok(())
}

pub(super) fn parse_params(ctx: &Ctx, map: Map) -> SResult<McParams> {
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
pub(super) fn new_state(
    ctx_rhai: &NativeCallContext,
    ctx: &Ctx,
    mesh: &MeshHandle,
    energy: &EnergySpec,
    params: McParams,
) -> SResult<McState> {
    let m = mesh.read()?;
    crate::api_mesh::positions_in_range("metropolis", m.mesh().positions())?;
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
            flippy_analysis::intersect::self_intersections(m.mesh())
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
pub(super) fn register_state(ctx: &Ctx, st: McState) -> SResult<McHandle> {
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
