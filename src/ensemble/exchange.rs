//! Replica exchange (parallel tempering) over a ladder of rungs, each a
//! temperature kT and a Hamiltonian (native terms and an optional user term).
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
//! (bond window, walls, particles) or kT = 0 (β infinite). The uniform numbers
//! of the swap decisions come from the ladder's own stream, so they do not
//! depend on how many random numbers the sweeps drew.

use crate::energy::{Energy, External};
use crate::geometry::Membrane;
use crate::mc::Updater;
use crate::mc::{McParams, UserEnergy, UserRef};
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// One rung: a temperature and a Hamiltonian.
pub struct Rung {
    /// Temperature (> 0).
    pub kt: f64,
    /// Native energy terms.
    pub energy: Energy,
    /// An optional user term of this rung (e.g. a potential with a
    /// rung-dependent parameter).
    pub user: Option<Box<dyn UserEnergy>>,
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

/// A ladder of rungs with one walker each.
pub struct Ladder {
    rungs: Vec<Rung>,
    walkers: Vec<(Membrane, Updater)>,
    /// at[r] = the walker at rung r.
    at: Vec<usize>,
    rng: Xoshiro256PlusPlus,
    round: u64,
    /// Sweep with flips (false: node moves only, as one-node tests need).
    pub flips: bool,
    /// Attempts and acceptances per pair (i, i + 1).
    pub pair_attempts: Vec<u64>,
    /// Accepted swaps per pair.
    pub pair_accepted: Vec<u64>,
    /// Every swap attempt, in order (kept when `record` is set).
    pub swaps: Vec<SwapRecord>,
    /// Keep every swap attempt in `swaps`.
    pub record: bool,
    /// Each walker's rung after every round.
    pub history: Vec<Vec<usize>>,
    /// Per walker: the last end it touched (0 bottom, 1 top) and the round
    /// it last left the bottom; completed round trips bottom → top → bottom
    /// in rounds.
    trip: Vec<(Option<u8>, u64)>,
    /// Completed round trips (in rounds) of all walkers.
    pub round_trips: Vec<u64>,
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
        if rungs.len() < 2 {
            return Err("replica exchange: the ladder needs at least two rungs".into());
        }
        if starts.len() != rungs.len() {
            return Err(format!(
                "replica exchange: {} rungs but {} starting configurations",
                rungs.len(),
                starts.len()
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
        }
        let mut walkers = Vec::new();
        for (k, m) in starts.into_iter().enumerate() {
            let p = McParams {
                kt: rungs[k].kt,
                seed: params.seed.wrapping_add(k as u64),
                ..params.clone()
            };
            let u = Updater::new(&m, rungs[k].energy.clone(), p)?;
            walkers.push((m, u));
        }
        let n = rungs.len();
        Ok(Ladder {
            at: (0..n).collect(),
            rng: Xoshiro256PlusPlus::seed_from_u64(seed),
            round: 0,
            flips: true,
            pair_attempts: vec![0; n - 1],
            pair_accepted: vec![0; n - 1],
            swaps: Vec::new(),
            record: false,
            history: vec![Vec::new(); n],
            trip: (0..n)
                .map(|w| (if w == 0 { Some(0) } else { None }, 0))
                .collect(),
            round_trips: Vec::new(),
            walkers,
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

    /// The rungs.
    pub fn rungs(&self) -> &[Rung] {
        &self.rungs
    }

    /// The walker at rung r.
    pub fn walker_at(&self, r: usize) -> usize {
        self.at[r]
    }

    /// The configuration at rung r.
    pub fn membrane_at(&self, r: usize) -> &Membrane {
        &self.walkers[self.at[r]].0
    }

    /// E_r(x_w): rung r's energy on walker w's configuration.
    pub fn energy_of(&mut self, r: usize, w: usize) -> Result<f64, String> {
        let rung = &mut self.rungs[r];
        let (m, upd) = &mut self.walkers[w];
        let saved = std::mem::replace(&mut upd.energy, rung.energy.clone());
        let mut u: UserRef = lend(&mut rung.user);
        let e = upd.total_energy(m, &mut u);
        upd.energy = saved;
        e
    }

    /// `sweeps` sweeps of every walker at its rung (sequentially: user
    /// energies are not `Send`).
    pub fn sweep(&mut self, sweeps: u64) -> Result<(), String> {
        for r in 0..self.rungs.len() {
            let w = self.at[r];
            let rung = &mut self.rungs[r];
            let (m, upd) = &mut self.walkers[w];
            if upd.params().kt != rung.kt {
                upd.set_kt(rung.kt)?;
            }
            upd.energy = rung.energy.clone();
            let mut u: UserRef = lend(&mut rung.user);
            for _ in 0..sweeps {
                if self.flips {
                    upd.sweep_with(m, &mut u)?;
                } else {
                    upd.move_sweep_with(m, &mut u)?;
                    upd.count_sweep();
                }
            }
        }
        Ok(())
    }

    /// One exchange round: even pairs on even rounds, odd pairs on odd ones.
    pub fn exchange(&mut self) -> Result<(), String> {
        let n = self.rungs.len();
        let first = (self.round % 2) as usize;
        let mut i = first;
        while i + 1 < n {
            let j = i + 1;
            let (wi, wj) = (self.at[i], self.at[j]);
            let (bi, bj) = (1.0 / self.rungs[i].kt, 1.0 / self.rungs[j].kt);
            let eii = self.energy_of(i, wi)?;
            let ejj = self.energy_of(j, wj)?;
            let eij = self.energy_of(i, wj)?;
            let eji = self.energy_of(j, wi)?;
            let delta = bi * eij + bj * eji - bi * eii - bj * ejj;
            let u: f64 = self.rng.gen();
            let accepted = delta <= 0.0 || u < (-delta).exp();
            self.pair_attempts[i] += 1;
            if accepted {
                self.pair_accepted[i] += 1;
                self.at.swap(i, j);
            }
            if self.record {
                self.swaps.push(SwapRecord {
                    round: self.round,
                    rung: i,
                    energies: [eii, ejj, eij, eji],
                    betas: [bi, bj],
                    u,
                    accepted,
                });
            }
            i += 2;
        }
        // Rung histories and round trips (bottom → top → bottom).
        let mut rung_of = vec![0; n];
        for (r, &w) in self.at.iter().enumerate() {
            rung_of[w] = r;
        }
        for (w, &r) in rung_of.iter().enumerate() {
            self.history[w].push(r);
            let (last, left) = &mut self.trip[w];
            if r == n - 1 && *last == Some(0) {
                *last = Some(1);
            } else if r == 0 {
                if *last == Some(1) {
                    self.round_trips.push(self.round + 1 - *left);
                }
                if *last != Some(0) {
                    *left = self.round + 1;
                }
                *last = Some(0);
            }
        }
        self.round += 1;
        Ok(())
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
                for r in 0..self.rungs.len() {
                    let w = self.at[r];
                    let e = self.energy_of(r, w)?;
                    observe(r, &self.walkers[w].0, e);
                }
            }
            self.exchange()?;
        }
        Ok(())
    }

    /// Acceptance of each pair (i, i + 1).
    pub fn pair_acceptance(&self) -> Vec<f64> {
        self.pair_accepted
            .iter()
            .zip(&self.pair_attempts)
            .map(|(&a, &t)| if t == 0 { 0.0 } else { a as f64 / t as f64 })
            .collect()
    }
}

/// Lend a rung's user term to one updater call.
fn lend(u: &mut Option<Box<dyn UserEnergy>>) -> UserRef<'_> {
    match u {
        Some(b) => Some(&mut **b),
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
