//! The parallel move sweep of one membrane (`domains` ≥ 2): the expensive
//! part of node moves (geometry preview, bond window, hard core, local ΔE)
//! computed on several threads, every decision taken serially in a fixed
//! order with the current global sums.
//!
//! **Schedule.** The mobile nodes, listed along the updater's visit layout
//! (the Morton curve of the positions at creation, fixed for its lifetime),
//! are cut into `domains` contiguous pieces — compact patches of membrane.
//! Each sweep shuffles every domain's nodes; batch `r` takes the nodes
//! `r c … r c + c − 1` of every domain in turn, `c = ⌈BATCH / domains⌉`. The
//! schedule is drawn from the RNG and the fixed layout only, never from the
//! current state, and every mobile node gets exactly one attempt per sweep:
//! it is a visit order like the serial sweep's.
//!
//! **Speculation, then exact validation.** The calling thread draws the
//! batch's displacements in batch order; the workers preview every move on
//! the membrane as the batch found it ([`preview_slot`], a pure function of
//! the membrane into the slot). Then the batch is decided node by node, in
//! order, by the calling thread: if an earlier accepted move of the batch
//! wrote anything the preview read (its closed neighbourhoods meet the
//! node's: graph distance ≤ 2, which also covers the ADE term's second ring),
//! the preview is recomputed on the current membrane. ΔE takes the current
//! global sums
//! ([`Energy::delta_global`], the running ADE sum M), then the Metropolis
//! test with the updater's RNG, then the hard core on the current
//! positions (serial, like the serial sweep's, only for moves that passed),
//! then the commit. So each decision is exactly
//! the serial single-node Metropolis step on the current state: the sweep is
//! a sequential sweep in a state-independent order, whatever the geometry
//! (bonds outside the window, self-contact) — docs/performance.md, "Parallel
//! sweep". The test `speculation_changes_no_bit` checks this as bits against
//! the same schedule run without speculation.
//!
//! Results depend on the seed and `domains`, never on the number of threads:
//! every random number is drawn by the calling thread in a fixed order, and a
//! worker only writes its own slots.

use super::{McParams, Stats};
use super::{MoveShape, Outcome, Updater, UserRef};
use crate::energy::Energy;
use crate::geometry::mean_curvature::{self, FixedM};
use crate::geometry::{Membrane, MovePreview, Totals};
use crate::mesh::{Boundary, Vec3};
use crate::spatial::CellList;
use rand::Rng;
use rand_xoshiro::Xoshiro256PlusPlus;
use rayon::prelude::*;

/// Previews per batch the schedule aims at (a fixed part of the chain's
/// definition, like the layout: the trajectory depends on it, so it is a
/// constant, never a function of the hardware). 64 previews are tens of
/// microseconds of work, well above a worker hand-off.
pub const BATCH: usize = 64;

/// Worker pool and scratch of the parallel move sweep.
pub(super) struct Parallel {
    /// Domains (≥ 2): part of what the trajectory depends on.
    pub(super) domains: usize,
    threads: usize,
    pool: Option<rayon::ThreadPool>,
    /// The sweep's visits, domain after domain (each domain shuffled).
    visits: Vec<u32>,
    /// Start of each domain in `visits` (and the end).
    starts: Vec<usize>,
    scratch: Vec<u32>,
    slots: Vec<Slot>,
    /// Per node, the batch number in which an accepted move last wrote it.
    written: Vec<u64>,
    batch_no: u64,
    /// Test hook: skip the validation (a deliberately broken sampler).
    pub(super) trust_stale: bool,
    /// Test hook: compute every preview at its decision (no speculation).
    pub(super) no_speculation: bool,
    /// Test hook: decide with the totals of the batch's start (a
    /// deliberately broken sampler: domains that move at once add ΔE).
    pub(super) stale_totals: bool,
    /// Test hook (with `no_speculation`): draw each displacement just before
    /// its decision, as the serial sweep does.
    pub(super) late_draw: bool,
    /// Previews recomputed because an earlier move of the batch touched
    /// them, and all previews (since the updater was made).
    pub(super) recomputed: u64,
    pub(super) previews: u64,
}

/// One speculated move.
#[derive(Default)]
struct Slot {
    node: usize,
    d: Vec3,
    /// A rejection decided before the Metropolis test.
    early: Option<Outcome>,
    /// External ΔE.
    de_ext: f64,
    /// Fixed-point ΔM (ADE only).
    dq: FixedM,
    preview: MovePreview,
}

impl Parallel {
    /// The parallel state for `domains` (≥ 2) domains on one thread.
    pub(super) fn new(domains: usize) -> Result<Parallel, String> {
        if domains < 2 {
            return Err(format!(
                "domains = {domains}: the parallel sweep needs at least 2 domains (0 or 1: the serial sweep)"
            ));
        }
        Ok(Parallel {
            domains,
            threads: 1,
            pool: None,
            visits: Vec::new(),
            starts: Vec::new(),
            scratch: Vec::new(),
            slots: Vec::new(),
            written: Vec::new(),
            batch_no: 0,
            trust_stale: false,
            no_speculation: false,
            stale_totals: false,
            late_draw: false,
            recomputed: 0,
            previews: 0,
        })
    }

    /// Use `threads` worker threads (1: the calling thread alone).
    pub(super) fn set_threads(&mut self, threads: usize) -> Result<(), String> {
        if threads == 0 {
            return Err("threads = 0: the number of worker threads must be at least 1".into());
        }
        if threads != self.threads {
            self.pool = if threads == 1 {
                None
            } else {
                Some(
                    rayon::ThreadPoolBuilder::new()
                        .num_threads(threads)
                        .thread_name(|k| format!("flippy-sweep-{k}"))
                        .build()
                        .map_err(|e| format!("cannot start {threads} worker threads: {e}"))?,
                )
            };
            self.threads = threads;
        }
        Ok(())
    }

    /// Worker threads.
    pub(super) fn threads(&self) -> usize {
        self.threads
    }
}

/// What the parallel sweep cannot run, as a message naming `domains`.
pub(super) fn check_scene(
    m: &Membrane,
    energy: &Energy,
    params: &McParams,
    domains: usize,
    user: bool,
) -> Result<(), String> {
    let no = |what: &str| {
        Err(format!(
            "domains = {domains}: the parallel sweep cannot run {what}; drop `domains` (the serial sweep runs it)"
        ))
    };
    if user {
        return no(
            "a script energy (a Rhai function, lowered or interpreted, is evaluated on one thread)",
        );
    }
    if energy.local_scheme().is_some() {
        return no("a bending scheme other than Meyer's");
    }
    if !energy.particles.is_empty() {
        return no("particles");
    }
    if energy.elastic.is_some() || energy.line.is_some() || energy.gaussian.is_some() {
        return no("elastic, line-tension or Gaussian-curvature terms");
    }
    if params.strict_self_avoidance {
        return no("strict self-avoidance");
    }
    if m.mesh().boundary() != Boundary::Closed {
        return no("an open or periodic membrane (only closed ones)");
    }
    if energy.ade.is_some() && !mean_curvature::supports(m.mesh()) {
        return no("the ADE term on this mesh");
    }
    Ok(())
}

/// The serial sweep's visit order within one domain: `v` (a piece of the
/// layout) cut into blocks of `block` nodes, the blocks in a shuffled order,
/// each block shuffled — so a domain's consecutive visits stay in one
/// compact patch (in cache), as in the serial sweep.
fn shuffle_blocks(
    v: &mut [u32],
    scratch: &mut Vec<u32>,
    block: usize,
    rng: &mut Xoshiro256PlusPlus,
) {
    let n = v.len();
    let nb = n.div_ceil(block.max(1));
    if nb <= 1 {
        super::sweep::shuffle(v, rng);
        return;
    }
    let mut which: Vec<u32> = (0..nb as u32).collect();
    super::sweep::shuffle(&mut which, rng);
    scratch.clear();
    for &k in &which {
        let s = k as usize * block;
        let at = scratch.len();
        scratch.extend_from_slice(&v[s..(s + block).min(n)]);
        super::sweep::shuffle(&mut scratch[at..], rng);
    }
    v.copy_from_slice(scratch);
}

/// The read-only inputs of a preview.
#[derive(Clone, Copy)]
struct Inputs<'a> {
    m: &'a Membrane,
    params: &'a McParams,
    energy: &'a Energy,
}

/// Preview one slot's move on the membrane as it is (any thread): what the
/// serial sweep's `try_move_inner` computes before its Metropolis test.
fn preview_slot(s: &mut Slot, x: Inputs) {
    let (m, params, energy) = (x.m, x.params, x.energy);
    let i = s.node;
    let old = m.mesh().position(i);
    let p = old + s.d;
    s.early = None;
    s.de_ext = 0.0;
    s.dq = 0;
    if bond_violated(params, m, i, &old, &p) {
        s.early = Some(Outcome::BondLength);
        return;
    }
    if energy.has_external() {
        let u_new = energy.node_potential(i, &p);
        if u_new == f64::INFINITY {
            s.early = Some(Outcome::Wall);
            return;
        }
        s.de_ext = u_new - energy.node_potential(i, &old);
    }
    if energy.ade_with_area().is_some() {
        s.dq = mean_curvature::move_delta_fixed(m.mesh(), i, &m.mesh().wrap(p));
    }
    m.preview_move(i, &p, &mut s.preview);
}

/// The serial sweep's bond-window test (`Updater::bond_violated`).
#[inline]
fn bond_violated(params: &McParams, m: &Membrane, i: usize, old: &Vec3, p: &Vec3) -> bool {
    let mesh = m.mesh();
    let (lo2, hi2) = (params.l_min.powi(2), params.l_max.powi(2));
    for &j in mesh.ring(i) {
        let xj = mesh.position(j as usize);
        let new2 = mesh.min_image(xj - p).norm_squared();
        if new2 < lo2 || new2 > hi2 {
            let old2 = mesh.min_image(xj - old).norm_squared();
            if params.bond_rule.rejects(old2, new2, lo2, hi2) {
                return true;
            }
        }
    }
    false
}

/// The serial sweep's hard-core test (`Updater::hard_core_violated`).
#[inline]
fn hard_core(
    params: &McParams,
    cells: Option<&CellList>,
    m: &Membrane,
    i: usize,
    p: &Vec3,
) -> bool {
    match cells {
        Some(c) if params.hard_core => {
            let ring = m.mesh().ring(i);
            c.any_within(m.mesh(), p, params.l_min.powi(2), |j| {
                j as usize == i || ring.contains(&j)
            })
        }
        _ => false,
    }
}

/// The serial sweep's Metropolis test (`Updater::metropolis`, Hastings 1).
#[inline]
fn metropolis(rng: &mut Xoshiro256PlusPlus, kt: f64, de: f64) -> bool {
    if de.is_nan() {
        return false;
    }
    if kt == 0.0 {
        return de <= 0.0;
    }
    if de <= 0.0 {
        return true;
    }
    let w = (-de / kt).exp();
    w >= 1.0 || rng.gen::<f64>() < w
}

/// The serial sweep's displacement (`Updater::displacement`).
#[inline]
fn displacement(rng: &mut Xoshiro256PlusPlus, params: &McParams) -> Vec3 {
    let s = params.step;
    loop {
        let d = Vec3::new(
            rng.gen_range(-s..s),
            rng.gen_range(-s..s),
            rng.gen_range(-s..s),
        );
        if params.move_shape == MoveShape::Cube || d.norm_squared() <= s * s {
            return d;
        }
    }
}

/// The updater's state a parallel sweep changes (split borrows of
/// [`Updater`], without its user energy, which is not `Send`).
struct Sweep<'a> {
    params: &'a McParams,
    energy: &'a Energy,
    rng: &'a mut Xoshiro256PlusPlus,
    cells: &'a mut Option<CellList>,
    stats: &'a mut Stats,
    /// The running ADE sum M (fixed point), if the energy has ADE.
    ade_q: Option<&'a mut FixedM>,
}

impl Updater {
    /// Domains of the parallel move sweep (0: the serial sweep).
    pub fn domains(&self) -> usize {
        self.parallel.as_ref().map_or(0, |p| p.domains)
    }

    /// Use the parallel move sweep with `domains` domains (≥ 2), or the
    /// serial one (0 or 1). Part of what the trajectory depends on (with
    /// the seed); checkpoints carry it. Keeps the number of worker threads.
    pub fn set_domains(&mut self, m: &Membrane, domains: usize) -> Result<(), String> {
        if domains <= 1 {
            self.parallel = None;
            return Ok(());
        }
        check_scene(m, &self.energy, &self.params, domains, self.user.is_some())?;
        let threads = self.threads();
        let mut p = Parallel::new(domains)?;
        p.set_threads(threads)?;
        self.parallel = Some(Box::new(p));
        Ok(())
    }

    /// Worker threads of the parallel move sweep (1 for a serial updater).
    pub fn threads(&self) -> usize {
        self.parallel.as_ref().map_or(1, |p| p.threads())
    }

    /// Run the parallel move sweep on `threads` worker threads. The
    /// trajectory does not depend on it; a serial updater accepts only 1.
    pub fn set_threads(&mut self, threads: usize) -> Result<(), String> {
        match &mut self.parallel {
            Some(p) => p.set_threads(threads),
            None if threads == 1 => Ok(()),
            None => Err(format!(
                "threads = {threads} needs the parallel sweep: set the updater's `domains` (≥ 2)"
            )),
        }
    }

    /// Of the parallel sweep's previews so far: (all, recomputed because an
    /// earlier move of their batch touched their neighbourhood). None for a
    /// serial updater.
    pub fn parallel_counts(&self) -> Option<(u64, u64)> {
        self.parallel.as_ref().map(|p| (p.previews, p.recomputed))
    }

    /// The parallel move sweep; see the module documentation.
    pub(super) fn parallel_move_sweep(
        &mut self,
        m: &mut Membrane,
        u: &mut UserRef,
    ) -> Result<(), String> {
        let mut par = self
            .parallel
            .take()
            .expect("a parallel updater keeps its parallel state");
        let r = self.parallel_move_sweep_in(m, u, &mut par);
        self.parallel = Some(par);
        r
    }

    fn parallel_move_sweep_in(
        &mut self,
        m: &mut Membrane,
        u: &mut UserRef,
        par: &mut Parallel,
    ) -> Result<(), String> {
        check_scene(m, &self.energy, &self.params, par.domains, u.is_some())?;
        self.sync(m);
        m.refresh();
        // The running ADE sum, current for this membrane.
        let ade = self.energy.ade_with_area().is_some();
        // The schedule: the mobile nodes along the layout, cut into domains,
        // each shuffled (drawn here, before any move: state-independent).
        par.visits.clear();
        par.visits.extend(
            self.layout
                .iter()
                .copied()
                .filter(|&i| !m.mesh().is_frame(i as usize)),
        );
        let n = par.visits.len();
        let d = par.domains.min(n.max(1));
        par.starts.clear();
        par.starts.extend((0..=d).map(|k| k * n / d));
        for k in 0..d {
            let (a, b) = (par.starts[k], par.starts[k + 1]);
            shuffle_blocks(
                &mut par.visits[a..b],
                &mut par.scratch,
                self.visit_block,
                &mut self.rng,
            );
        }
        if par.written.len() != m.n_nodes() {
            par.written = vec![0; m.n_nodes()];
            par.batch_no = 0;
        }
        let c = BATCH.div_ceil(d);
        let longest = (0..d)
            .map(|k| par.starts[k + 1] - par.starts[k])
            .max()
            .unwrap_or(0);
        let pool = par.pool.take();
        let mut sw = Sweep {
            params: &self.params,
            energy: &self.energy,
            rng: &mut self.rng,
            cells: &mut self.cells,
            stats: &mut self.stats,
            ade_q: if ade { Some(self.ade.current(m)) } else { None },
        };
        let mut run = || {
            let mut r = 0;
            while r < longest {
                let mut batch = std::mem::take(&mut par.slots);
                let mut k = 0;
                for dom in 0..d {
                    let (a, b) = (par.starts[dom], par.starts[dom + 1]);
                    for t in (a + r).min(b)..(a + r + c).min(b) {
                        if batch.len() == k {
                            batch.push(Slot::default());
                        }
                        batch[k].node = par.visits[t] as usize;
                        k += 1;
                    }
                }
                sweep_batch(&mut sw, m, par, &mut batch[..k]);
                par.slots = batch;
                r += c;
            }
        };
        match &pool {
            Some(p) => p.install(run),
            None => run(),
        }
        par.pool = pool;
        if ade {
            self.ade.mark_current(m);
        }
        self.end_sweep(m, u);
        Ok(())
    }
}

/// One batch: displacements drawn in order, previews in parallel (on the
/// pool the caller runs in, if any), then the serial, validated decisions.
fn sweep_batch(sw: &mut Sweep, m: &mut Membrane, par: &mut Parallel, slots: &mut [Slot]) {
    if !par.late_draw {
        for s in slots.iter_mut() {
            s.d = displacement(sw.rng, sw.params);
        }
    }
    if !par.no_speculation {
        let x = Inputs {
            m,
            params: sw.params,
            energy: sw.energy,
        };
        if par.threads > 1 {
            slots.par_iter_mut().for_each(|s| preview_slot(s, x));
        } else {
            slots.iter_mut().for_each(|s| preview_slot(s, x));
        }
    }
    par.previews += slots.len() as u64;
    par.batch_no += 1;
    let stamp = par.batch_no;
    let start = *m.totals();
    for s in slots.iter_mut() {
        let i = s.node;
        let fresh = par.no_speculation || {
            let mesh = m.mesh();
            let touched = par.written[i] == stamp
                || mesh
                    .ring(i)
                    .iter()
                    .any(|&j| par.written[j as usize] == stamp);
            touched && !par.trust_stale
        };
        if par.late_draw {
            s.d = displacement(sw.rng, sw.params);
        }
        if fresh {
            if !par.no_speculation {
                par.recomputed += 1;
            }
            let x = Inputs {
                m,
                params: sw.params,
                energy: sw.energy,
            };
            preview_slot(s, x);
        }
        let totals = if par.stale_totals { start } else { *m.totals() };
        let out = decide(sw, m, s, &totals);
        if out == Outcome::Accepted {
            m.commit_move(&s.preview);
            if let Some(c) = sw.cells.as_mut() {
                c.update(m.mesh(), i);
            }
            if let Some(q) = sw.ade_q.as_deref_mut() {
                *q += s.dq;
            }
            par.written[i] = stamp;
            for &j in m.mesh().ring(i) {
                par.written[j as usize] = stamp;
            }
        }
        sw.stats.moves.record(out);
    }
}

/// The decision on one valid preview, on the current totals and running
/// M, then the hard core on the current positions: the serial sweep's
/// order of tests.
#[inline]
fn decide(sw: &mut Sweep, m: &Membrane, s: &Slot, totals: &Totals) -> Outcome {
    if let Some(o) = s.early {
        return o;
    }
    let mut de = sw.energy.delta_global(totals, &s.preview.delta) + s.de_ext;
    if let (Some((a, a0)), Some(q)) = (sw.energy.ade_with_area(), sw.ade_q.as_deref()) {
        de += a.delta(
            a0,
            mean_curvature::fixed_to_m(*q),
            mean_curvature::fixed_to_m(s.dq),
        );
    }
    if !metropolis(sw.rng, sw.params.kt, de) {
        return Outcome::Metropolis;
    }
    // The hard core last, on the current positions, as in the serial
    // sweep (only for moves that passed the Metropolis test).
    let p = m.mesh().position(s.node) + s.d;
    let collides = hard_core(sw.params, sw.cells.as_ref(), m, s.node, &p);
    if collides {
        Outcome::HardCore
    } else {
        Outcome::Accepted
    }
}

#[cfg(test)]
#[path = "parallel_tests.rs"]
mod tests;
