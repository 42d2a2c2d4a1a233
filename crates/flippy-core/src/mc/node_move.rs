//! Node moves: the random displacement, the validity checks (bond-length
//! window, hard beads, walls, strict self-avoidance) and the three ways a
//! move's ΔE is computed — area and volume only, a native preview, or the
//! move applied for a user term — then commit or revert.

use super::{MoveShape, Outcome, Updater, UserRef};
use crate::geometry::{mean_curvature, Membrane};
use crate::mesh::Vec3;
use rand::Rng;

impl Updater {
    /// Random displacement in a cube of half-width δ (or a ball of radius δ).
    #[inline]
    pub(super) fn displacement(&mut self) -> Vec3 {
        let s = self.params.step;
        loop {
            let d = Vec3::new(
                self.rng.gen_range(-s..s),
                self.rng.gen_range(-s..s),
                self.rng.gen_range(-s..s),
            );
            if self.params.move_shape == MoveShape::Cube || d.norm_squared() <= s * s {
                return d;
            }
        }
    }

    /// Attempt to move node `i` by a random displacement.
    pub fn move_node(&mut self, m: &mut Membrane, i: usize) -> Result<Outcome, String> {
        self.with_own_user(|s, u| s.move_node_with(m, i, u))
    }

    /// [`Updater::move_node`] with a borrowed user energy (e.g. a script function).
    pub fn move_node_with(
        &mut self,
        m: &mut Membrane,
        i: usize,
        u: &mut UserRef,
    ) -> Result<Outcome, String> {
        self.check_node(m, i)?;
        self.sync(m);
        let d = self.displacement();
        let out = self.try_move(m, i, d, u);
        self.synced = m.generation();
        out
    }

    /// Attempt to move node `i` by the displacement `d`.
    pub fn move_node_by(&mut self, m: &mut Membrane, i: usize, d: Vec3) -> Result<Outcome, String> {
        self.check_node(m, i)?;
        self.sync(m);
        let out = self.with_own_user(|s, u| s.try_move(m, i, d, u));
        self.synced = m.generation();
        out
    }

    pub(super) fn check_node(&self, m: &Membrane, i: usize) -> Result<(), String> {
        if i >= m.n_nodes() {
            return Err(format!(
                "node {i} does not exist (the mesh has {} nodes)",
                m.n_nodes()
            ));
        }
        Ok(())
    }

    pub(super) fn try_move(
        &mut self,
        m: &mut Membrane,
        i: usize,
        d: Vec3,
        u: &mut UserRef,
    ) -> Result<Outcome, String> {
        let out = self.try_move_inner(m, i, d, u)?;
        self.ade_settle(m, out);
        self.stats.moves.record(out);
        Ok(out)
    }

    // Inlined into its one caller (no extra frame when ADE is off).
    #[inline(always)]
    fn try_move_inner(
        &mut self,
        m: &mut Membrane,
        i: usize,
        d: Vec3,
        u: &mut UserRef,
    ) -> Result<Outcome, String> {
        if m.mesh().is_frame(i) {
            return Ok(Outcome::Topology);
        }
        let old = m.mesh().position(i);
        let p = old + d;
        if self.bond_violated(m, i, &old, &p) {
            return Ok(Outcome::BondLength);
        }
        let mut de_ext = 0.0;
        if self.energy.has_external() {
            let u_new = self.energy.node_potential(i, &p);
            if u_new == f64::INFINITY {
                return Ok(Outcome::Wall);
            }
            de_ext = u_new - self.energy.node_potential(i, &old);
        }
        if self.energy.has_local_terms() {
            // Springs, line tension and particle cores (position-only terms).
            let d = self.energy.position_delta_m(m, i, &old, &p);
            if d == f64::INFINITY {
                return Ok(Outcome::Wall);
            }
            de_ext += d;
        }
        if self.energy.ade.is_some() {
            de_ext += self.ade_delta(m, |mesh| {
                mean_curvature::move_delta_fixed(mesh, i, &mesh.wrap(p))
            });
        }
        if self.light(u) {
            let p = m.mesh().wrap(p);
            let d = m.light_move_delta(i, &p);
            let de = self.energy.delta_global(m.totals(), &d) + de_ext;
            if !self.metropolis(de, 1.0) {
                return Ok(Outcome::Metropolis);
            }
            if let Some(o) = self.move_collides(m, i, &p) {
                return Ok(o);
            }
            m.light_commit_move(i, p, &d);
        } else if u.is_none() {
            m.refresh();
            m.preview_move(i, &p, &mut self.move_preview);
            let mut de = self
                .energy
                .delta_global(m.totals(), &self.move_preview.delta)
                + de_ext
                + self.energy.adhesion_move_delta(m, &self.move_preview)
                + self.energy.species_move_delta(m, &self.move_preview);
            if let Some((k, scheme)) = self.energy.local_scheme() {
                // An alternative bending scheme: the values of the moved node
                // and its ring, after minus before.
                self.set_touched_by_move(m, i);
                let at = self.move_preview.position();
                let e = &self.energy;
                let after = e.local_bending(m, k, scheme, &self.touched, Some((i, &at)));
                de += after - e.local_bending(m, k, scheme, &self.touched, None);
            }
            if !self.metropolis(de, 1.0) {
                return Ok(Outcome::Metropolis);
            }
            if let Some(o) = self.move_collides(m, i, &p) {
                return Ok(o);
            }
            m.commit_move(&self.move_preview);
        } else {
            self.set_touched_by_move(m, i);
            let before = self.local_energy(m, i, u)?;
            let adhesion_before = self.energy.adhesion_of_nodes(m, &self.touched)
                + self.energy.species_bending_of_nodes(m, &self.touched);
            let mut undo = std::mem::take(&mut self.undo);
            m.apply_move(i, p, &mut undo);
            let after = self.local_energy(m, i, u);
            let de = self.energy.delta_global(undo.old_totals(), &undo.delta)
                + de_ext
                + (self.energy.adhesion_of_nodes(m, &self.touched)
                    + self.energy.species_bending_of_nodes(m, &self.touched)
                    - adhesion_before);
            let after = match after {
                Ok(a) => a,
                Err(e) => {
                    m.revert(&undo);
                    self.undo = undo;
                    return Err(e);
                }
            };
            let de = de + (after - before);
            let ok = self.metropolis(de, 1.0);
            let out = if !ok {
                Outcome::Metropolis
            } else {
                self.move_collides(m, i, &p).unwrap_or(Outcome::Accepted)
            };
            if out != Outcome::Accepted {
                m.revert(&undo);
            }
            self.undo = undo;
            if out != Outcome::Accepted {
                return Ok(out);
            }
        }
        if let Some(c) = &mut self.cells {
            c.update(m.mesh(), i);
        }
        Ok(Outcome::Accepted)
    }

    /// The hard constraints on node `i` at `p`: the hard core, then strict
    /// self-avoidance. Being hard, they are exact when tested after the
    /// (cheaper on average) Metropolis test, which saves time.
    #[inline]
    fn move_collides(&mut self, m: &Membrane, i: usize, p: &Vec3) -> Option<Outcome> {
        if self.hard_core_violated(m, i, p) {
            Some(Outcome::HardCore)
        } else if self.params.strict_self_avoidance && !self.strict_move_clear(m, i, p) {
            Some(Outcome::SelfIntersection)
        } else {
            None
        }
    }

    /// Whether moving node `i` from `old` to `p` takes a bond across l_min or
    /// l_max, or (rule `Toward`) moves a bond that starts outside the window
    /// further out. (A branch-free version that checks every bond is slower:
    /// most moves that fail, fail on an early bond.)
    #[inline]
    fn bond_violated(&self, m: &Membrane, i: usize, old: &Vec3, p: &Vec3) -> bool {
        let mesh = m.mesh();
        let (lo2, hi2) = (self.params.l_min.powi(2), self.params.l_max.powi(2));
        for &j in mesh.ring(i) {
            let xj = mesh.position(j as usize);
            let new2 = mesh.min_image(xj - p).norm_squared();
            // The old length is needed only for a bond that ends outside.
            if new2 < lo2 || new2 > hi2 {
                let old2 = mesh.min_image(xj - old).norm_squared();
                if self.params.bond_rule.rejects(old2, new2, lo2, hi2) {
                    return true;
                }
            }
        }
        false
    }

    /// The moved node and its ring: the nodes whose values a move changes.
    fn set_touched_by_move(&mut self, m: &Membrane, i: usize) {
        self.touched.clear();
        self.touched.push(i);
        self.touched
            .extend(m.mesh().ring(i).iter().map(|&j| j as usize));
    }

    #[inline]
    fn hard_core_violated(&self, m: &Membrane, i: usize, p: &Vec3) -> bool {
        match &self.cells {
            Some(c) if self.params.hard_core => {
                let ring = m.mesh().ring(i);
                c.any_within(m.mesh(), p, self.params.l_min.powi(2), |j| {
                    j as usize == i || ring.contains(&j)
                })
            }
            _ => false,
        }
    }

    /// Strict self-avoidance of moving node `i` to `p` (before or after the
    /// move is applied: faces of `i` read `p`, the rings are the same).
    #[cold]
    fn strict_move_clear(&mut self, m: &Membrane, i: usize, p: &Vec3) -> bool {
        let p = m.mesh().wrap(*p);
        let cells = self.cells.as_ref().expect("strict mode keeps a cell list");
        self.strict.move_clear(m.mesh(), cells, i, &p)
    }
}
