//! Species moves: Kawasaki swaps of two unlike neighbours, non-local swaps of
//! any two unlike nodes, and semi-grand species flips at a chemical-potential
//! difference Δμ, each Metropolis-accepted, made after the flip sweep at the
//! rates the script chose ([`SpeciesMoves`]).
//!
//! Proposals are symmetric: a Kawasaki pair {i, j} is proposed with
//! probability (1/v_i + 1/v_j)/N in either direction (a swap changes no
//! valence), a non-local pair with 2/N², a flip s → t of node i with
//! 1/(N (n_s − 1)) both ways. A swap changes only the species of i and j, so
//! its ΔE reads the two nodes (their bending with the new κ and c0, their
//! angle deficits times the new κ_G) and their rings (the unlike bonds).

use super::{Outcome, Updater, UserEnergyForm, UserRef};
use crate::energy::{deficit, node_bending, BendingScheme, Species};
use crate::geometry::Membrane;
use rand::Rng;

/// Species moves per sweep, each as attempts per node (0: none).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct SpeciesMoves {
    /// Kawasaki swaps of a random node with a random neighbour.
    #[serde(default)]
    pub kawasaki: f64,
    /// Non-local swaps of two random nodes.
    #[serde(default)]
    pub swaps: f64,
    /// Semi-grand flips of one node's species (composition not fixed).
    #[serde(default)]
    pub flips: f64,
    /// Chemical potential of species 1 relative to species 0 in the
    /// semi-grand flips: they sample exp(−(E − Δμ N₁)/kT) (two species only).
    #[serde(default)]
    pub delta_mu: f64,
}

impl SpeciesMoves {
    /// Whether a sweep makes no species move.
    pub fn is_none(&self) -> bool {
        self.kawasaki == 0.0 && self.swaps == 0.0 && self.flips == 0.0
    }

    /// Check the rates (finite, ≥ 0) and Δμ (finite).
    pub fn validate(&self) -> Result<(), String> {
        for (name, x) in [
            ("kawasaki", self.kawasaki),
            ("swaps", self.swaps),
            ("species_flips", self.flips),
        ] {
            if !(x.is_finite() && x >= 0.0) {
                return Err(format!(
                    "{name} must be a finite number ≥ 0 (attempts per node per sweep), got {x}"
                ));
            }
        }
        if !self.delta_mu.is_finite() {
            return Err(format!(
                "delta_mu must be a finite number, got {}",
                self.delta_mu
            ));
        }
        Ok(())
    }
}

/// Attempts per sweep for `rate` attempts per node on `n` nodes.
fn attempts(rate: f64, n: usize) -> usize {
    (rate * n as f64).round() as usize
}

impl Updater {
    /// Set the species moves each sweep makes; refused without a species
    /// term, and semi-grand flips at Δμ with more than two species.
    pub fn set_species_moves(&mut self, s: SpeciesMoves) -> Result<(), String> {
        s.validate()?;
        if !s.is_none() {
            let Some(sp) = &self.energy.species else {
                return Err(
                    "kawasaki / swaps / species_flips need a species energy term \
                     (species(#{ … }))"
                        .into(),
                );
            };
            if s.flips > 0.0 && s.delta_mu != 0.0 && sp.count != 2 {
                return Err(format!(
                    "delta_mu is the chemical potential of species 1 against species 0; \
                     with {} species use delta_mu = 0",
                    sp.count
                ));
            }
        }
        self.species_moves = s;
        Ok(())
    }

    /// The species moves of a sweep.
    pub fn species_moves(&self) -> SpeciesMoves {
        self.species_moves
    }

    /// ΔE of the native terms if the listed nodes took the listed species
    /// (without the bonds): bending with the new κ and c0, Gaussian with the
    /// new κ_G.
    fn species_node_delta(&self, m: &Membrane, changes: &[(usize, u8)]) -> f64 {
        let e = &self.energy;
        let Some(sp) = &e.species else { return 0.0 };
        let mut d = 0.0;
        let bending = e.kappa.is_some() && (e.species_weights().is_some() || sp.c0_varies());
        for &(n, to) in changes {
            let from = m.species(n);
            if bending {
                let k = e.kappa.unwrap_or(0.0);
                let (c_old, c_new) = (m.c0(n), sp.c0_of(to).unwrap_or(m.c0(n)));
                let b = |c: f64| match e.scheme {
                    BendingScheme::Meyer => m.node(n).helfrich(c),
                    s => node_bending(m.mesh(), s, n, c, None),
                };
                let b_old = if e.scheme == BendingScheme::Meyer {
                    m.node_helfrich(n)
                } else {
                    b(c_old)
                };
                let b_new = if c_new == c_old { b_old } else { b(c_new) };
                d += (k + sp.weight(to, k)) * b_new - (k + sp.weight(from, k)) * b_old;
            }
            if sp.gaussian_varies() {
                d += (sp.kappa_g_of(to) - sp.kappa_g_of(from)) * deficit(m.mesh(), n);
            }
        }
        d
    }

    /// Give node `n` species `to`, with its species' c0.
    fn set_node_species(sp: &Species, m: &mut Membrane, n: usize, to: u8) {
        m.set_species(n, to);
        if let Some(c) = sp.c0_of(to) {
            if m.c0(n) != c {
                m.set_c0(n, c);
            }
        }
    }

    /// The nodes whose per-node user energy a species change of `nodes`
    /// can change: the nodes and their rings.
    fn set_touched_by_species(&mut self, m: &Membrane, nodes: &[usize]) {
        self.touched.clear();
        for &n in nodes {
            self.touched.push(n);
            self.touched
                .extend(m.mesh().ring(n).iter().map(|&j| j as usize));
        }
        self.touched.sort_unstable();
        self.touched.dedup();
    }

    /// The user energy of the nodes a species change touches (`Updated`
    /// form: f of the changed nodes themselves).
    fn species_user_energy(
        &self,
        m: &Membrane,
        nodes: &[usize],
        u: &mut UserRef,
    ) -> Result<f64, String> {
        let u = u.as_deref_mut().expect("user energy present");
        let mut s = 0.0;
        match u.form() {
            UserEnergyForm::Updated => {
                for &n in nodes {
                    s += u.node_energy(n, m)?;
                }
            }
            UserEnergyForm::PerNode => {
                for &n in &self.touched {
                    s += u.node_energy(n, m)?;
                }
            }
        }
        Ok(s)
    }

    /// Attempt the species changes `changes` (node, new species; at most
    /// two) with the extra energy `de0` (bonds, −Δμ ΔN₁). No allocation:
    /// this is the inner loop of the species sweeps.
    fn try_species_change(
        &mut self,
        m: &mut Membrane,
        changes: &[(usize, u8)],
        de0: f64,
        u: &mut UserRef,
    ) -> Result<Outcome, String> {
        debug_assert!(changes.len() <= 2);
        if !self.light(u) {
            m.refresh();
        }
        let gen = m.generation();
        let mut de = de0 + self.species_node_delta(m, changes);
        let mut nodes = [0usize; 2];
        let mut old = [(0u8, 0.0f64); 2];
        for (k, &(n, _)) in changes.iter().enumerate() {
            nodes[k] = n;
            old[k] = (m.species(n), m.c0(n));
        }
        let nodes = &nodes[..changes.len()];
        let apply = |s: &Self, m: &mut Membrane| {
            let sp = s.energy.species.as_ref().expect("species term present");
            for &(n, to) in changes {
                Self::set_node_species(sp, m, n, to);
            }
        };
        if u.is_some() {
            self.set_touched_by_species(m, nodes);
            let before = self.species_user_energy(m, nodes, u)?;
            let totals = *m.totals();
            apply(self, m);
            let after = self.species_user_energy(m, nodes, u);
            let ok = match after {
                Ok(a) => {
                    de += a - before;
                    self.metropolis(de, 1.0)
                }
                Err(_) => false,
            };
            if !ok {
                for (&n, &(s, c)) in nodes.iter().zip(&old) {
                    m.set_species(n, s);
                    if m.c0(n) != c {
                        m.set_c0(n, c);
                    }
                }
                m.restore_totals(totals);
            }
            self.species_edited(m, gen);
            after?;
            return Ok(if ok {
                Outcome::Accepted
            } else {
                Outcome::Metropolis
            });
        }
        if !self.metropolis(de, 1.0) {
            return Ok(Outcome::Metropolis);
        }
        apply(self, m);
        self.species_edited(m, gen);
        Ok(Outcome::Accepted)
    }

    /// After a species edit: the geometry did not change (a new c0 moves
    /// the membrane's generation), so the cell list, edge list and running M
    /// stay valid.
    fn species_edited(&mut self, m: &Membrane, gen: u64) {
        if self.synced == gen {
            self.synced = m.generation();
        }
        self.ade.carry(gen, m.generation());
    }

    /// Attempt to exchange the species of nodes `i` and `j` (Metropolis;
    /// same species: rejected as `Topology`, nothing to exchange).
    pub fn try_swap(
        &mut self,
        m: &mut Membrane,
        i: usize,
        j: usize,
        u: &mut UserRef,
    ) -> Result<Outcome, String> {
        let (si, sj) = (m.species(i), m.species(j));
        if si == sj {
            return Ok(Outcome::Topology);
        }
        let sp = self.energy.species.as_ref().expect("species term present");
        let bonds = sp.swap_bond_delta(m, i, j);
        self.try_species_change(m, &[(i, sj), (j, si)], bonds, u)
    }

    /// Attempt to change node `i`'s species to `to` (semi-grand: the energy
    /// includes −Δμ per node of species 1 gained).
    pub fn try_species_flip(
        &mut self,
        m: &mut Membrane,
        i: usize,
        to: u8,
        u: &mut UserRef,
    ) -> Result<Outcome, String> {
        let from = m.species(i);
        if from == to {
            return Ok(Outcome::Topology);
        }
        let sp = self.energy.species.as_ref().expect("species term present");
        let mu = self.species_moves.delta_mu;
        let dn1 = (to == 1) as i32 as f64 - (from == 1) as i32 as f64;
        let de0 = sp.change_bond_delta(m, i, to) - mu * dn1;
        self.try_species_change(m, &[(i, to)], de0, u)
    }

    /// ΔE of the native terms if nodes `i` and `j` exchanged species (for
    /// tests: it must equal the from-scratch energy difference).
    pub fn swap_delta(&self, m: &mut Membrane, i: usize, j: usize) -> f64 {
        let (si, sj) = (m.species(i), m.species(j));
        let Some(sp) = &self.energy.species else {
            return 0.0;
        };
        m.refresh();
        sp.swap_bond_delta(m, i, j) + self.species_node_delta(m, &[(i, sj), (j, si)])
    }

    /// Exchange the species of `i` and `j` (Metropolis) with the stored
    /// user energy; counted in the species statistics.
    pub fn swap_nodes(&mut self, m: &mut Membrane, i: usize, j: usize) -> Result<Outcome, String> {
        self.check_node(m, i)?;
        self.check_node(m, j)?;
        if self.energy.species.is_none() {
            return Err("swap: the energy has no species term".into());
        }
        self.sync(m);
        let o = self.with_own_user(|s, u| s.try_swap(m, i, j, u))?;
        self.stats.species.record(o);
        Ok(o)
    }

    /// The species moves of one sweep (Kawasaki, non-local swaps, flips, in
    /// that order, at their rates), then the global sums re-summed.
    pub fn species_sweep_with(&mut self, m: &mut Membrane, u: &mut UserRef) -> Result<(), String> {
        let Some(count) = self.energy.species.as_ref().map(|s| s.count) else {
            return Ok(());
        };
        self.sync(m);
        let n = m.n_nodes();
        let sm = self.species_moves;
        for _ in 0..attempts(sm.kawasaki, n) {
            let i = self.rng.gen_range(0..n);
            let j = self.random_neighbour(m, i);
            let o = self.try_swap(m, i, j, u)?;
            self.stats.species.record(o);
        }
        for _ in 0..attempts(sm.swaps, n) {
            let i = self.rng.gen_range(0..n);
            let j = self.rng.gen_range(0..n);
            let o = self.try_swap(m, i, j, u)?;
            self.stats.species.record(o);
        }
        for _ in 0..attempts(sm.flips, n) {
            let i = self.rng.gen_range(0..n);
            let s = m.species(i);
            let to = if count == 2 {
                1 - s
            } else {
                let r = self.rng.gen_range(0..count as u8 - 1);
                if r >= s {
                    r + 1
                } else {
                    r
                }
            };
            let o = self.try_species_flip(m, i, to, u)?;
            self.stats.species.record(o);
        }
        self.end_sweep(m, u);
        Ok(())
    }

    /// [`Updater::species_sweep_with`] with the stored user energy.
    pub fn species_sweep(&mut self, m: &mut Membrane) -> Result<(), String> {
        self.with_own_user(|s, u| s.species_sweep_with(m, u))
    }
}
