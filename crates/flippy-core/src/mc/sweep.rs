//! Sweeps: the visit order of node-ordered sweeps (blocks along the layout,
//! shuffled; see [`super::layout`]), move sweeps, flip sweeps in each flip
//! mode, full sweeps and the re-sum of the global quantities at the end of
//! each.

use super::{FlipMode, Updater, UserRef};
use crate::geometry::Membrane;
use rand::Rng;
use rand_xoshiro::Xoshiro256PlusPlus;

impl Updater {
    /// Re-sum the global quantities at the end of a sweep, the way the
    /// sweep's updates kept them.
    fn resum(&self, m: &mut Membrane, u: &UserRef) {
        if self.light(u) {
            m.resum_light();
        } else {
            m.resum();
        }
    }

    /// One move sweep: one attempt per mobile node, in a freshly shuffled order.
    pub fn move_sweep(&mut self, m: &mut Membrane) -> Result<(), String> {
        self.with_own_user(|s, u| s.move_sweep_with(m, u))
    }

    /// [`Updater::move_sweep`] with a borrowed user energy.
    pub fn move_sweep_with(&mut self, m: &mut Membrane, u: &mut UserRef) -> Result<(), String> {
        if self.parallel.is_some() {
            return self.parallel_move_sweep(m, u);
        }
        self.sync(m);
        self.shuffle_order(|i| !m.mesh().is_frame(i as usize));
        self.visit_order(m, |s, m, i| {
            let d = s.displacement();
            s.try_move(m, i, d, u).map(drop)
        })?;
        self.end_sweep(m, u);
        Ok(())
    }

    /// The nodes that pass `keep`, in a freshly drawn order, as `self.order`:
    /// the visits of a sweep. The kept nodes are taken along the layout and
    /// cut into blocks of `visit_block`; the blocks come in a shuffled order,
    /// each block's nodes shuffled. With one block this is one Fisher–Yates
    /// shuffle of the kept nodes.
    pub(super) fn shuffle_order(&mut self, keep: impl Fn(u32) -> bool) {
        let b = self.visit_block;
        if self.layout.len() <= b {
            // One block: the whole-membrane shuffle, in id order as before
            // blocks existed (so small membranes keep their trajectories).
            self.order.clear();
            self.order
                .extend((0..self.layout.len() as u32).filter(|&i| keep(i)));
            shuffle(&mut self.order, &mut self.rng);
            return;
        }
        self.blocks.clear();
        self.blocks
            .extend(self.layout.iter().copied().filter(|&i| keep(i)));
        let n = self.blocks.len();
        let nb = n.div_ceil(b);
        // Block k is blocks[k b .. (k+1) b]; draw the block order, then
        // write each block, shuffled, into the visit order.
        let mut which: Vec<u32> = (0..nb as u32).collect();
        shuffle(&mut which, &mut self.rng);
        self.order.clear();
        for &k in &which {
            let s = k as usize * b;
            let e = (s + b).min(n);
            let at = self.order.len();
            self.order.extend_from_slice(&self.blocks[s..e]);
            shuffle(&mut self.order[at..], &mut self.rng);
        }
    }

    /// Run `visit` on each node of `self.order` in turn.
    #[inline]
    fn visit_order(
        &mut self,
        m: &mut Membrane,
        mut visit: impl FnMut(&mut Self, &mut Membrane, usize) -> Result<(), String>,
    ) -> Result<(), String> {
        for k in 0..self.order.len() {
            let i = self.order[k] as usize;
            // The next node's ring and position load while this one is updated.
            if let Some(&next) = self.order.get(k + 1) {
                m.prefetch_node(next as usize);
            }
            visit(self, m, i)?;
        }
        Ok(())
    }

    /// The end of a sweep: the global quantities re-summed, the membrane's
    /// state marked as the one the caches describe.
    pub(super) fn end_sweep(&mut self, m: &mut Membrane, u: &UserRef) {
        self.resum(m, u);
        self.synced = m.generation();
    }

    /// One flip sweep in the configured mode: as many attempts as edges
    /// (uniform edge, random neighbour), or one per node (C++ protocol).
    pub fn flip_sweep(&mut self, m: &mut Membrane) -> Result<(), String> {
        self.with_own_user(|s, u| s.flip_sweep_with(m, u))
    }

    /// [`Updater::flip_sweep`] with a borrowed user energy.
    pub fn flip_sweep_with(&mut self, m: &mut Membrane, u: &mut UserRef) -> Result<(), String> {
        self.sync(m);
        match self.params.flip_mode {
            FlipMode::UniformEdge => {
                self.fresh_edges(m);
                let ne = self.edges.len();
                for _ in 0..ne {
                    let e = self.rng.gen_range(0..ne);
                    let [i, j] = self.edges[e];
                    let (o, t) =
                        self.try_flip(m, i as usize, j as usize, FlipMode::UniformEdge, u)?;
                    self.stats.flips.record(o);
                    if let Some(t) = t {
                        // The flipped edge takes the old one's slot: the list stays a
                        // list of all edges without a rebuild.
                        self.edges[e] = [t.k as u32, t.l as u32];
                    }
                }
            }
            FlipMode::RandomNeighbour => {
                let n = m.n_nodes();
                // Only the number of bonds, which flips keep.
                for _ in 0..m.mesh().n_edges() {
                    let i = self.rng.gen_range(0..n);
                    let j = self.random_neighbour(m, i);
                    let (o, _) = self.try_flip(m, i, j, FlipMode::RandomNeighbour, u)?;
                    self.stats.flips.record(o);
                }
            }
            FlipMode::CppUncorrected => {
                self.shuffle_order(|_| true);
                self.visit_order(m, |s, m, i| {
                    let j = s.random_neighbour(m, i);
                    let (o, _) = s.try_flip(m, i, j, FlipMode::CppUncorrected, u)?;
                    s.stats.flips.record(o);
                    Ok(())
                })?;
            }
        }
        if self.params.flip_mode != FlipMode::UniformEdge {
            // Node-based modes do not keep the edge list in step. It is rebuilt
            // in canonical order only when a uniform-edge sweep needs it (a
            // rebuild every sweep cost ~3 % of the C++ protocol's time), so the
            // state at a sweep boundary stays reproducible.
            self.edges_stale = true;
        }
        self.end_sweep(m, u);
        Ok(())
    }

    /// One full sweep: a move sweep followed by a flip sweep. Each re-sums the
    /// global quantities from the node caches at its end, so round-off of the
    /// incremental sums never accumulates.
    pub fn sweep(&mut self, m: &mut Membrane) -> Result<(), String> {
        self.with_own_user(|s, u| s.sweep_with(m, u))
    }

    /// [`Updater::sweep`] with a borrowed user energy.
    pub fn sweep_with(&mut self, m: &mut Membrane, u: &mut UserRef) -> Result<(), String> {
        self.move_sweep_with(m, u)?;
        self.flip_sweep_with(m, u)?;
        if !self.species_moves.is_none() {
            self.species_sweep_with(m, u)?;
        }
        self.particle_sweep(m);
        if self.params.frame_tension.is_some() {
            self.box_move_with(m, u)?;
        }
        self.sweeps += 1;
        Ok(())
    }
}

/// Fisher–Yates shuffle driven by our RNG (so the order is part of the
/// reproducible stream).
pub(super) fn shuffle(v: &mut [u32], rng: &mut Xoshiro256PlusPlus) {
    for k in (1..v.len()).rev() {
        let j = rng.gen_range(0..=k);
        v.swap(k, j);
    }
}
