//! Bond flips: the validity checks of a flip (topology, valences, bond
//! window, hard core, fold-over, elastic regions), the Hastings factor of
//! random-neighbour proposals, the ΔE of a flip on each path and its commit
//! or revert, and single flips called on their own.

use super::{FlipMode, Outcome, Updater, UserRef};
use crate::geometry::{mean_curvature, Membrane};
use crate::mesh::FlipTopology;
use rand::Rng;

impl Updater {
    /// Strict self-avoidance of flip `t` (before it is applied).
    #[cold]
    fn strict_flip_clear(&mut self, m: &Membrane, t: FlipTopology) -> bool {
        let cells = self.cells.as_ref().expect("strict mode keeps a cell list");
        self.strict.flip_clear(m.mesh(), cells, t)
    }

    /// Check the validity of flipping edge i–j; returns the flip quadrilateral.
    fn flip_check(&self, m: &Membrane, i: usize, j: usize) -> Result<FlipTopology, Outcome> {
        let mesh = m.mesh();
        if mesh.is_frame(i) || mesh.is_frame(j) {
            return Err(Outcome::Topology);
        }
        let t = mesh.flip_topology(i, j).ok_or(Outcome::Topology)?;
        // The preview reads these four nodes' data; start the loads now.
        m.prefetch_flip(&t);
        let (k, l) = (t.k, t.l);
        // All topological rejections give the same outcome, so the cheapest
        // come first: valences of i and j (their rings are loaded), and the
        // ring search of `bonded` last.
        let p = &self.params;
        if mesh.valence(i) <= p.min_valence || mesh.valence(j) <= p.min_valence {
            return Err(Outcome::Topology);
        }
        // Edges touching the frame are never flipped, so a new edge k–l on a
        // frame node could never be flipped back: forbid it (reversibility).
        if k == l || mesh.is_frame(k) || mesh.is_frame(l) {
            return Err(Outcome::Topology);
        }
        if let Some(maxv) = p.max_valence {
            if mesh.valence(k) >= maxv || mesh.valence(l) >= maxv {
                return Err(Outcome::Topology);
            }
        }
        if mesh.bonded(k, l) {
            return Err(Outcome::Topology);
        }
        // `Mesh::delta`, written out so that it inlines into this hot path.
        let (pos, xi) = (mesh.positions(), mesh.position(i));
        let dj = mesh.min_image(pos[j] - xi);
        let dk = mesh.min_image(pos[k] - xi);
        let dl = mesh.min_image(pos[l] - xi);
        let kl2 = (dl - dk).norm_squared();
        if kl2 < p.l_min * p.l_min || kl2 > p.l_max * p.l_max {
            return Err(Outcome::BondLength);
        }
        // i and j stop being bonded: they must respect the hard core.
        if p.hard_core && dj.norm_squared() < p.l_min * p.l_min {
            return Err(Outcome::HardCore);
        }
        // Fold-over: the new triangles (i, l, k) and (j, k, l) must face the
        // same side as each other and as the old pair. The old pair (i, j, k),
        // (i, l, j) must pass the same test, because the reverse flip checks it:
        // otherwise a flip out of a sharp fold could never be undone.
        let n_new1 = dl.cross(&dk);
        let n_new2 = (dk - dj).cross(&(dl - dj));
        let n_old1 = dj.cross(&dk);
        let n_old2 = dl.cross(&dj);
        let n_old = n_old1 + n_old2;
        if n_new1.dot(&n_new2) <= 0.0
            || n_old1.dot(&n_old2) <= 0.0
            || n_new1.dot(&n_old) <= 0.0
            || n_new2.dot(&n_old) <= 0.0
        {
            return Err(Outcome::Topology);
        }
        if !self.energy.flip_allowed(&t) {
            // An elastic region keeps its bonds.
            return Err(Outcome::Topology);
        }
        Ok(t)
    }

    /// [`Updater::try_flip_inner`], then the ADE bookkeeping of its outcome.
    pub(super) fn try_flip(
        &mut self,
        m: &mut Membrane,
        i: usize,
        j: usize,
        mode: FlipMode,
        u: &mut UserRef,
    ) -> Result<(Outcome, Option<FlipTopology>), String> {
        let r = self.try_flip_inner(m, i, j, mode, u)?;
        self.ade_settle(m, r.0);
        Ok(r)
    }

    /// Attempt to flip edge i–j with Hastings factor `hastings` (1 when the
    /// proposal is symmetric). Inlined into its one caller, so a scene
    /// without ADE pays no extra call frame for the wrapper.
    #[inline(always)]
    fn try_flip_inner(
        &mut self,
        m: &mut Membrane,
        i: usize,
        j: usize,
        mode: FlipMode,
        u: &mut UserRef,
    ) -> Result<(Outcome, Option<FlipTopology>), String> {
        let t = match self.flip_check(m, i, j) {
            Ok(t) => t,
            Err(o) => return Ok((o, None)),
        };
        let hastings = if mode == FlipMode::RandomNeighbour {
            let mesh = m.mesh();
            let (vi, vj, vk, vl) = (
                mesh.valence(i) as f64,
                mesh.valence(j) as f64,
                mesh.valence(t.k) as f64,
                mesh.valence(t.l) as f64,
            );
            (1.0 / (vk + 1.0) + 1.0 / (vl + 1.0)) / (1.0 / vi + 1.0 / vj)
        } else {
            1.0
        };
        // Position-only terms of the flip (line tension), the same in every path.
        let mut de_local = self.energy.flip_position_delta_m(m, &t);
        if self.energy.ade.is_some() {
            de_local += self.ade_delta(m, |mesh| mean_curvature::flip_delta_fixed(mesh, &t));
        }
        if self.light(u) {
            let d = m.light_flip_delta(t);
            if !self.metropolis(
                self.energy.delta_global(m.totals(), &d) + de_local,
                hastings,
            ) {
                return Ok((Outcome::Metropolis, None));
            }
            if self.params.strict_self_avoidance && !self.strict_flip_clear(m, t) {
                return Ok((Outcome::SelfIntersection, None));
            }
            m.light_commit_flip(t, &d);
            return Ok((Outcome::Accepted, Some(t)));
        }
        m.refresh();
        if u.is_none() && self.energy.local_scheme().is_none() {
            // Native energy: compute the flip's effect without applying it, so
            // a rejected flip (most of them) costs no ring edits.
            m.preview_flip(t, &mut self.flip_preview);
            let de = self
                .energy
                .delta_global(m.totals(), &self.flip_preview.delta)
                + self.energy.adhesion_flip_delta(m, &self.flip_preview)
                + self.energy.species_flip_delta(m, &self.flip_preview)
                + de_local;
            if !self.metropolis(de, hastings) {
                return Ok((Outcome::Metropolis, None));
            }
            if self.params.strict_self_avoidance && !self.strict_flip_clear(m, t) {
                return Ok((Outcome::SelfIntersection, None));
            }
            m.commit_flip(&self.flip_preview);
            return Ok((Outcome::Accepted, Some(t)));
        }
        // A user energy or an alternative bending scheme reads the changed
        // rings, so the flip is applied for real.
        self.touched.clear();
        self.touched.extend([t.i, t.j, t.k, t.l]);
        let before = self.local_energy(m, i, u)?;
        let adhesion_before = self.energy.adhesion_of_nodes(m, &self.touched)
            + self.energy.species_bending_of_nodes(m, &self.touched);
        // Decided on the unflipped mesh, reported after the Metropolis test
        // as on the other paths.
        let clear = !self.params.strict_self_avoidance || self.strict_flip_clear(m, t);
        let mut undo = std::mem::take(&mut self.undo);
        let old_totals = *m.totals();
        m.apply_flip(t, &mut undo);
        let mut de = self.energy.delta_global(&old_totals, &undo.delta)
            + (self.energy.adhesion_of_nodes(m, &self.touched)
                + self.energy.species_bending_of_nodes(m, &self.touched)
                - adhesion_before)
            + de_local;
        match self.local_energy(m, i, u) {
            Ok(a) => de += a - before,
            Err(e) => {
                m.revert(&undo);
                self.undo = undo;
                return Err(e);
            }
        }
        let out = if !self.metropolis(de, hastings) {
            Outcome::Metropolis
        } else if !clear {
            Outcome::SelfIntersection
        } else {
            Outcome::Accepted
        };
        if out != Outcome::Accepted {
            m.revert(&undo);
        }
        self.undo = undo;
        Ok(if out == Outcome::Accepted {
            (out, Some(t))
        } else {
            (out, None)
        })
    }

    /// Attempt to flip the bond between `i` and `j` (plain Metropolis; the
    /// caller is responsible for a symmetric proposal).
    pub fn flip_edge(&mut self, m: &mut Membrane, i: usize, j: usize) -> Result<Outcome, String> {
        self.with_own_user(|s, u| s.flip_edge_with(m, i, j, u))
    }

    /// [`Updater::flip_edge`] with a borrowed user energy.
    pub fn flip_edge_with(
        &mut self,
        m: &mut Membrane,
        i: usize,
        j: usize,
        u: &mut UserRef,
    ) -> Result<Outcome, String> {
        self.check_node(m, i)?;
        self.check_node(m, j)?;
        self.sync(m);
        if !m.mesh().bonded(i, j) {
            return Err(format!("nodes {i} and {j} are not bonded"));
        }
        let (o, _) = self.try_flip(m, i, j, FlipMode::UniformEdge, u)?;
        Ok(self.single_flip_done(m, o))
    }

    /// Book-keeping after a flip attempted on its own (not in a sweep).
    fn single_flip_done(&mut self, m: &Membrane, o: Outcome) -> Outcome {
        self.stats.flips.record(o);
        // A flip moves no node, so the cell list stays valid; only the edge
        // list is out of date, and it is rebuilt lazily before its next use.
        self.edges_stale |= o == Outcome::Accepted;
        self.synced = m.generation();
        o
    }

    /// Attempt to flip a random bond of node `i` (the C++ flippy's
    /// `flip_MC_updater(node)`; uncorrected proposal).
    pub fn flip_node(&mut self, m: &mut Membrane, i: usize) -> Result<Outcome, String> {
        self.with_own_user(|s, u| s.flip_node_with(m, i, u))
    }

    /// [`Updater::flip_node`] with a borrowed user energy.
    pub fn flip_node_with(
        &mut self,
        m: &mut Membrane,
        i: usize,
        u: &mut UserRef,
    ) -> Result<Outcome, String> {
        self.check_node(m, i)?;
        self.sync(m);
        let j = self.random_neighbour(m, i);
        let (o, _) = self.try_flip(m, i, j, FlipMode::CppUncorrected, u)?;
        Ok(self.single_flip_done(m, o))
    }

    /// A uniformly drawn bond partner of node `i`.
    #[inline]
    pub(super) fn random_neighbour(&mut self, m: &Membrane, i: usize) -> usize {
        let v = m.mesh().valence(i);
        m.mesh().ring(i)[self.rng.gen_range(0..v)] as usize
    }
}
