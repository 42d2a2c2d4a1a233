//! Replica exchange (parallel tempering) over a ladder of rungs, each a
//! temperature kT and a Hamiltonian (native terms, an optional user term
//! and optionally a spontaneous curvature c0 for every node).
//!
//! Walkers (a membrane and its own updater, hence its own RNG stream) sit one
//! per rung; between exchanges each walker sweeps with its rung's kT and
//! energy. An exchange attempts neighbour pairs, even pairs (0–1, 2–3, …) and
//! odd pairs (1–2, 3–4, …) on alternate rounds, and swaps the walkers of rungs
//! i and j with probability
//!
//!   min(1, exp(−[β_i E_i(x_j) + β_j E_j(x_i) − β_i E_i(x_i) − β_j E_j(x_j)]))
//!
//! which for one Hamiltonian reduces to min(1, exp[(β_i − β_j)(E_i − E_j)]).
//! E is the full weight the updater samples, [`Updater::total_energy`]: native
//! terms plus the user term. Ladders with box moves (whose weight would be
//! E + τA_p) are refused, as are rungs that differ in what is allowed
//! (walls, particles; the bond window and the other updater parameters are
//! one set for the whole ladder) or kT = 0 (β infinite). The uniform numbers
//! of the swap decisions come from the ladder's own stream, so they do not
//! depend on how many random numbers the sweeps drew.
//!
//! Between exchanges the walkers sweep in parallel on `threads` threads
//! ([`Ladder::threads`]). Each walker has its own RNG and its own membrane,
//! and a rung's user energy is used by one walker at a time, so the results
//! do not depend on the number of threads. User energies that cannot leave
//! their thread (the Rhai interpreter) are lent per call through
//! [`RungUsers`] instead, and those ladders sweep serially.

use crate::energy::{Energy, External};
use crate::geometry::Membrane;
use crate::mc::{McParams, Updater, UserEnergy, UserRef};
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// One rung: a temperature and a Hamiltonian.
pub struct Rung {
    /// Temperature (> 0).
    pub kt: f64,
    /// Native energy terms.
    pub energy: Energy,
    /// Spontaneous curvature of every node at this rung, when c0 is a rung
    /// parameter (a c0 ladder); `None`: the configuration's own c0.
    pub c0: Option<f64>,
    /// An optional user term of this rung (e.g. a potential with a
    /// rung-dependent parameter).
    pub user: Option<Box<dyn UserEnergy + Send>>,
}

/// A rung's user energy for user terms the ladder cannot own (they must stay
/// on the caller's thread): the caller lends rung `r`'s term for one call.
pub trait RungUsers {
    /// Call `f` with rung `rung`'s user energy (or `None`).
    fn with_user(
        &mut self,
        rung: usize,
        f: &mut dyn FnMut(&mut UserRef) -> Result<(), String>,
    ) -> Result<(), String>;
}

/// One walker's share of a sweep: its rung, the walker, the rung's kT and
/// energy, and the rung's user term.
type Work<'a> = (
    usize,
    &'a mut Walker,
    (f64, &'a Energy),
    &'a mut Option<Box<dyn UserEnergy + Send>>,
);

/// The ladder's own (sendable) user terms.
type OwnUsers = Vec<Option<Box<dyn UserEnergy + Send>>>;

impl RungUsers for OwnUsers {
    fn with_user(
        &mut self,
        rung: usize,
        f: &mut dyn FnMut(&mut UserRef) -> Result<(), String>,
    ) -> Result<(), String> {
        let mut u = lend(&mut self[rung]);
        f(&mut u)
    }
}

/// One walker: a configuration and the updater that moves it.
pub struct Walker {
    /// The configuration.
    pub membrane: Membrane,
    /// Its updater (its RNG stream is the walker's own). The updater's
    /// `user` is never set: the rung's user term is lent to each call.
    pub updater: Updater,
    /// The rung whose energy the updater holds (installed when it changes).
    installed: Option<usize>,
}

impl Walker {
    /// A walker from a configuration and its updater.
    pub fn new(membrane: Membrane, updater: Updater) -> Walker {
        Walker {
            membrane,
            updater,
            installed: None,
        }
    }
}

/// One recorded swap attempt, with everything its decision used.
#[derive(Debug, Clone, PartialEq)]
pub struct SwapRecord {
    /// Exchange round (from 0).
    pub round: u64,
    /// The lower rung i (the pair is i, i + 1).
    pub rung: usize,
    /// E_i(x_i), E_j(x_j), E_i(x_j), E_j(x_i) before the swap.
    pub energies: [f64; 4],
    /// β_i and β_j.
    pub betas: [f64; 2],
    /// The uniform number drawn.
    pub u: f64,
    /// Whether the walkers swapped.
    pub accepted: bool,
}

/// The ladder's bookkeeping: everything besides the walkers that a
/// checkpoint must carry to continue bit for bit.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LadderState {
    /// `at[r]` = the walker at rung r.
    pub at: Vec<usize>,
    /// The swap decisions' stream.
    pub rng: Xoshiro256PlusPlus,
    /// Exchange rounds done.
    pub round: u64,
    /// Attempts per pair (i, i + 1).
    pub pair_attempts: Vec<u64>,
    /// Accepted swaps per pair.
    pub pair_accepted: Vec<u64>,
    /// Each walker's rung after every round.
    pub history: Vec<Vec<u32>>,
    /// Per walker: the last end it touched (0 bottom, 1 top) and the round
    /// it last left the bottom.
    pub trip: Vec<(Option<u8>, u64)>,
    /// Completed round trips bottom → top → bottom (in rounds), in the
    /// order they completed.
    pub round_trips: Vec<u64>,
}

/// A ladder of rungs with one walker each.
pub struct Ladder {
    rungs: Vec<Rung>,
    users: OwnUsers,
    walkers: Vec<Walker>,
    book: LadderState,
    /// Sweep with flips (false: node moves only, as one-node tests need).
    pub flips: bool,
    /// Threads the walkers sweep on between exchanges (1: on the caller's).
    pub threads: usize,
    /// Every swap attempt, in order (kept when `record` is set).
    pub swaps: Vec<SwapRecord>,
    /// Keep every swap attempt in `swaps`.
    pub record: bool,
}

impl Ladder {
    /// A ladder from rungs and one starting membrane per rung (walker r
    /// starts at rung r), every walker's updater built with `params` and its
    /// seed + r; swap decisions seeded from `seed`.
    pub fn new(
        rungs: Vec<Rung>,
        starts: Vec<Membrane>,
        params: &McParams,
        seed: u64,
    ) -> Result<Ladder, String> {
        let seeds = (0..rungs.len() as u64)
            .map(|k| params.seed.wrapping_add(k))
            .collect();
        Ladder::with_seeds(rungs, starts, params, seeds, seed)
    }

    /// [`Ladder::new`] with each walker's updater seed given.
    pub fn with_seeds(
        rungs: Vec<Rung>,
        starts: Vec<Membrane>,
        params: &McParams,
        walker_seeds: Vec<u64>,
        seed: u64,
    ) -> Result<Ladder, String> {
        if rungs.len() < 2 {
            return Err("replica exchange: the ladder needs at least two rungs".into());
        }
        if starts.len() != rungs.len() || walker_seeds.len() != rungs.len() {
            return Err(format!(
                "replica exchange: {} rungs but {} starting configurations and {} seeds",
                rungs.len(),
                starts.len(),
                walker_seeds.len()
            ));
        }
        if params.frame_tension.is_some() {
            return Err("replica exchange: box moves (frame_tension) are not supported; the weight would be E + τA_p".into());
        }
        for (k, r) in rungs.iter().enumerate() {
            if !(r.kt > 0.0 && r.kt.is_finite()) {
                return Err(format!(
                    "replica exchange: rung {k} has kT = {}; every rung needs kT > 0 (β = 1/kT)",
                    r.kt
                ));
            }
            if let Some(why) = changes_allowed_states(&rungs[0].energy, &r.energy) {
                return Err(format!(
                    "replica exchange: rung {k} differs from rung 0 in {why}, which changes which states are allowed; only energy parameters may vary along a ladder"
                ));
            }
            if r.energy.particles.iter().any(|p| p.mobile()) {
                return Err("replica exchange: mobile particles are not supported (their centres would be a second configuration to exchange)".into());
            }
            if let Some(c0) = r.c0 {
                if !c0.is_finite() {
                    return Err(format!("replica exchange: rung {k} has c0 = {c0}"));
                }
            }
        }
        let mut walkers = Vec::new();
        for (k, mut m) in starts.into_iter().enumerate() {
            if let Some(c0) = rungs[k].c0 {
                set_c0(&mut m, c0);
            }
            let p = McParams {
                kt: rungs[k].kt,
                seed: walker_seeds[k],
                ..params.clone()
            };
            let u = Updater::new(&m, rungs[k].energy.clone(), p)?;
            walkers.push(Walker::new(m, u));
        }
        let n = rungs.len();
        let mut rungs = rungs;
        let users = rungs.iter_mut().map(|r| r.user.take()).collect();
        Ok(Ladder {
            book: LadderState {
                at: (0..n).collect(),
                rng: Xoshiro256PlusPlus::seed_from_u64(seed),
                round: 0,
                pair_attempts: vec![0; n - 1],
                pair_accepted: vec![0; n - 1],
                history: vec![Vec::new(); n],
                trip: (0..n)
                    .map(|w| (if w == 0 { Some(0) } else { None }, 0))
                    .collect(),
                round_trips: Vec::new(),
            },
            flips: true,
            threads: 1,
            swaps: Vec::new(),
            record: false,
            walkers,
            users,
            rungs,
        })
    }

    /// Number of rungs.
    pub fn len(&self) -> usize {
        self.rungs.len()
    }

    /// Never empty (at least two rungs).
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The rungs (their user terms are held apart, see [`Ladder::energy_of`]).
    pub fn rungs(&self) -> &[Rung] {
        &self.rungs
    }

    /// The walker at rung r.
    pub fn walker_at(&self, r: usize) -> usize {
        self.book.at[r]
    }

    /// The configuration at rung r.
    pub fn membrane_at(&self, r: usize) -> &Membrane {
        &self.walkers[self.book.at[r]].membrane
    }

    /// The walkers, by walker number.
    pub fn walkers(&self) -> &[Walker] {
        &self.walkers
    }

    /// The bookkeeping (rung assignment, swap stream, counters, histories).
    pub fn state(&self) -> &LadderState {
        &self.book
    }

    /// Exchange rounds done.
    pub fn round(&self) -> u64 {
        self.book.round
    }

    /// Attempts per pair (i, i + 1).
    pub fn pair_attempts(&self) -> &[u64] {
        &self.book.pair_attempts
    }

    /// Accepted swaps per pair (i, i + 1).
    pub fn pair_accepted(&self) -> &[u64] {
        &self.book.pair_accepted
    }

    /// Each walker's rung after every round.
    pub fn history(&self) -> &[Vec<u32>] {
        &self.book.history
    }

    /// Completed round trips (in rounds), in the order they completed.
    pub fn round_trips(&self) -> &[u64] {
        &self.book.round_trips
    }

    /// Forget the round trips completed so far (e.g. after equilibration).
    pub fn clear_round_trips(&mut self) {
        self.book.round_trips.clear();
    }

    /// Put checkpointed bookkeeping and walkers in place (a resumed run).
    pub fn restore(&mut self, book: LadderState, walkers: Vec<Walker>) -> Result<(), String> {
        let n = self.rungs.len();
        let mut seen = vec![false; n];
        let ok = book.at.len() == n
            && walkers.len() == n
            && book.pair_attempts.len() == n - 1
            && book.pair_accepted.len() == n - 1
            && book.history.len() == n
            && book.trip.len() == n
            && book
                .at
                .iter()
                .all(|&w| w < n && !std::mem::replace(&mut seen[w], true));
        if !ok {
            return Err(format!(
                "replica exchange: the checkpointed ladder does not have the {n} rungs of this one"
            ));
        }
        self.book = book;
        self.walkers = walkers;
        Ok(())
    }

    /// E_r(x_w): rung r's energy on walker w's configuration.
    pub fn energy_of(&mut self, r: usize, w: usize) -> Result<f64, String> {
        let mut users = std::mem::take(&mut self.users);
        let e = self.energy_of_with(r, w, &mut users);
        self.users = users;
        e
    }

    /// [`Ladder::energy_of`] with the user terms lent by `users`.
    pub fn energy_of_with(
        &mut self,
        r: usize,
        w: usize,
        users: &mut dyn RungUsers,
    ) -> Result<f64, String> {
        let rung = &self.rungs[r];
        let walker = &mut self.walkers[w];
        let mut e = 0.0;
        users.with_user(r, &mut |u| {
            e = energy_on(rung, walker, u)?;
            Ok(())
        })?;
        Ok(e)
    }

    /// The energy of every rung on the configuration at it, `E_r(x_{at[r]})`.
    pub fn rung_energies(&mut self) -> Result<Vec<f64>, String> {
        (0..self.len())
            .map(|r| self.energy_of(r, self.book.at[r]))
            .collect()
    }

    /// [`Ladder::rung_energies`] with the user terms lent by `users`.
    pub fn rung_energies_with(&mut self, users: &mut dyn RungUsers) -> Result<Vec<f64>, String> {
        (0..self.len())
            .map(|r| self.energy_of_with(r, self.book.at[r], users))
            .collect()
    }

    /// `sweeps` sweeps of every walker at its rung, on [`Ladder::threads`]
    /// threads (the walkers are independent, so the result is the same for
    /// any number).
    pub fn sweep(&mut self, sweeps: u64) -> Result<(), String> {
        let flips = self.flips;
        let mut rung_of = vec![0; self.len()];
        for (r, &w) in self.book.at.iter().enumerate() {
            rung_of[w] = r;
        }
        // A rung is lent as its kT and energy (a `&Rung` is not `Send`: its
        // `user` field's type is not `Sync`, though it is always empty here).
        let mut work: Vec<Work> = Vec::with_capacity(self.len());
        let mut walkers: Vec<(usize, &mut Walker)> = self
            .walkers
            .iter_mut()
            .enumerate()
            .map(|(w, x)| (rung_of[w], x))
            .collect();
        walkers.sort_by_key(|(r, _)| *r);
        for ((r, w), (rung, user)) in walkers
            .into_iter()
            .zip(self.rungs.iter().zip(self.users.iter_mut()))
        {
            work.push((r, w, (rung.kt, &rung.energy), user));
        }
        let threads = self.threads.clamp(1, work.len());
        let run = |chunk: &mut [Work]| {
            for (r, w, rung, user) in chunk.iter_mut() {
                let mut u = lend(user);
                sweep_walker(w, *r, *rung, &mut u, sweeps, flips)?;
            }
            Ok::<(), String>(())
        };
        if threads == 1 {
            return run(&mut work);
        }
        let size = work.len().div_ceil(threads);
        let results: Vec<Result<(), String>> = std::thread::scope(|s| {
            let handles: Vec<_> = work
                .chunks_mut(size)
                .map(|chunk| s.spawn(move || run(chunk)))
                .collect();
            handles
                .into_iter()
                .map(|h| {
                    h.join()
                        .unwrap_or_else(|_| Err("replica exchange: a sweep thread panicked".into()))
                })
                .collect()
        });
        // The first failure in rung order, whichever thread finished first.
        results.into_iter().collect()
    }

    /// [`Ladder::sweep`] serially, with the user terms lent by `users`.
    pub fn sweep_with(&mut self, sweeps: u64, users: &mut dyn RungUsers) -> Result<(), String> {
        let flips = self.flips;
        for r in 0..self.len() {
            let w = &mut self.walkers[self.book.at[r]];
            let rung = &self.rungs[r];
            let rung = (rung.kt, &rung.energy);
            users.with_user(r, &mut |u| sweep_walker(w, r, rung, u, sweeps, flips))?;
        }
        Ok(())
    }

    /// One exchange round: even pairs on even rounds, odd pairs on odd ones.
    pub fn exchange(&mut self) -> Result<(), String> {
        let mut users = std::mem::take(&mut self.users);
        let r = self.exchange_with(&mut users);
        self.users = users;
        r
    }

    /// [`Ladder::exchange`] with the user terms lent by `users`.
    pub fn exchange_with(&mut self, users: &mut dyn RungUsers) -> Result<(), String> {
        let n = self.len();
        let first = (self.book.round % 2) as usize;
        let mut i = first;
        while i + 1 < n {
            let j = i + 1;
            let (wi, wj) = (self.book.at[i], self.book.at[j]);
            let (bi, bj) = (1.0 / self.rungs[i].kt, 1.0 / self.rungs[j].kt);
            let eii = self.energy_of_with(i, wi, users)?;
            let ejj = self.energy_of_with(j, wj, users)?;
            let eij = self.energy_of_with(i, wj, users)?;
            let eji = self.energy_of_with(j, wi, users)?;
            let delta = bi * eij + bj * eji - bi * eii - bj * ejj;
            if delta.is_nan() {
                return Err(format!(
                    "replica exchange: round {}: the swap of rungs {i} and {j} has Δ = NaN (E_i(x_i) = {eii}, E_j(x_j) = {ejj}, E_i(x_j) = {eij}, E_j(x_i) = {eji})",
                    self.book.round
                ));
            }
            // Drawn for every attempt, so the stream does not depend on Δ.
            let u: f64 = self.book.rng.gen();
            let accepted = delta <= 0.0 || u < (-delta).exp();
            self.book.pair_attempts[i] += 1;
            if accepted {
                self.book.pair_accepted[i] += 1;
                self.book.at.swap(i, j);
                for r in [i, j] {
                    if let Some(c0) = self.rungs[r].c0 {
                        set_c0(&mut self.walkers[self.book.at[r]].membrane, c0);
                    }
                }
            }
            if self.record {
                self.swaps.push(SwapRecord {
                    round: self.book.round,
                    rung: i,
                    energies: [eii, ejj, eij, eji],
                    betas: [bi, bj],
                    u,
                    accepted,
                });
            }
            i += 2;
        }
        self.bookkeep();
        Ok(())
    }

    /// Rung histories and round trips (bottom → top → bottom) after a round.
    fn bookkeep(&mut self) {
        let n = self.len();
        let b = &mut self.book;
        let mut rung_of = vec![0; n];
        for (r, &w) in b.at.iter().enumerate() {
            rung_of[w] = r;
        }
        for (w, &r) in rung_of.iter().enumerate() {
            b.history[w].push(r as u32);
            let (last, left) = &mut b.trip[w];
            if r == n - 1 && *last == Some(0) {
                *last = Some(1);
            } else if r == 0 {
                if *last == Some(1) {
                    b.round_trips.push(b.round + 1 - *left);
                }
                if *last != Some(0) {
                    *left = b.round + 1;
                }
                *last = Some(0);
            }
        }
        b.round += 1;
    }

    /// `rounds` times: `every` sweeps, `observe(rung, membrane, E)` of each
    /// rung after each sweep, then an exchange.
    pub fn run(
        &mut self,
        rounds: u64,
        every: u64,
        mut observe: impl FnMut(usize, &Membrane, f64),
    ) -> Result<(), String> {
        for _ in 0..rounds {
            for _ in 0..every {
                self.sweep(1)?;
                let e = self.rung_energies()?;
                for (r, e) in e.into_iter().enumerate() {
                    observe(r, self.membrane_at(r), e);
                }
            }
            self.exchange()?;
        }
        Ok(())
    }

    /// Acceptance of each pair (i, i + 1).
    pub fn pair_acceptance(&self) -> Vec<f64> {
        self.book
            .pair_accepted
            .iter()
            .zip(&self.book.pair_attempts)
            .map(|(&a, &t)| if t == 0 { 0.0 } else { a as f64 / t as f64 })
            .collect()
    }
}

/// `sweeps` sweeps of walker `w` at rung `r`.
fn sweep_walker(
    w: &mut Walker,
    r: usize,
    (kt, energy): (f64, &Energy),
    u: &mut UserRef,
    sweeps: u64,
    flips: bool,
) -> Result<(), String> {
    if w.updater.params().kt != kt {
        w.updater.set_kt(kt)?;
    }
    if w.installed != Some(r) {
        w.updater.energy = energy.clone();
        w.installed = Some(r);
    }
    for _ in 0..sweeps {
        if flips {
            w.updater.sweep_with(&mut w.membrane, u)?;
        } else {
            w.updater.move_sweep_with(&mut w.membrane, u)?;
            w.updater.count_sweep();
        }
    }
    Ok(())
}

/// Rung `rung`'s full weight on walker `w`'s configuration: the native terms
/// and the user term, evaluated as the updater evaluates its total energy
/// (for a c0 rung, on a copy of the configuration carrying the rung's c0).
fn energy_on(rung: &Rung, w: &mut Walker, u: &mut UserRef) -> Result<f64, String> {
    w.membrane.refresh();
    let copy;
    let m = match rung.c0 {
        Some(c0) if w.membrane.c0_all().iter().any(|&x| x != c0) => {
            let mut c = w.membrane.clone();
            set_c0(&mut c, c0);
            copy = c;
            &copy
        }
        _ => &w.membrane,
    };
    let saved = std::mem::replace(&mut w.updater.energy, rung.energy.clone());
    let e = w.updater.total_energy(m, u);
    w.updater.energy = saved;
    e
}

/// Give every node spontaneous curvature `c0`.
fn set_c0(m: &mut Membrane, c0: f64) {
    for i in 0..m.n_nodes() {
        if m.c0(i) != c0 {
            m.set_c0(i, c0);
        }
    }
}

/// Lend a rung's user term to one updater call.
fn lend(u: &mut Option<Box<dyn UserEnergy + Send>>) -> UserRef<'_> {
    match u {
        Some(b) => Some(&mut **b as &mut dyn UserEnergy),
        None => None,
    }
}

/// What in `b` changes the allowed states relative to `a`, if anything:
/// hard walls, particles (radii, cores).
fn changes_allowed_states(a: &Energy, b: &Energy) -> Option<&'static str> {
    let walls = |e: &Energy| {
        e.external
            .iter()
            .filter_map(|x| match x {
                External::Wall { z0, k } if *k == 0.0 => Some(*z0),
                _ => None,
            })
            .collect::<Vec<_>>()
    };
    if walls(a) != walls(b) {
        return Some("its hard walls");
    }
    if a.particles.len() != b.particles.len()
        || a.particles
            .iter()
            .zip(&b.particles)
            .any(|(p, q)| format!("{p:?}") != format!("{q:?}"))
    {
        return Some("its particles");
    }
    None
}
