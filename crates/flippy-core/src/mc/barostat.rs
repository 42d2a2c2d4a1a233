//! Box moves of a periodic patch: the frame-tension ensemble.
//!
//! The projected area A_p = lx·ly of a periodic patch is a fixed parameter of
//! the mesh unless it is sampled. A box move scales the box and every node's
//! in-plane coordinates by s = e^ε (ε uniform in [−δ_b, δ_b], heights
//! unchanged) and samples exp(−(E + τ·A_p)/kT), with τ the frame tension; τ = 0
//! is the tensionless membrane that fluctuation theories and wrapping
//! transitions assume.
//!
//! Detailed balance: in scaled coordinates ξ = x/√A_p the 2N in-plane
//! coordinates contribute a Jacobian A_p^N, and the proposal is symmetric in
//! ln A_p (= 2ε + const), so dA_p = A_p d ln A_p adds one more power: the
//! acceptance is min(1, (A_p′/A_p)^{N+1} · exp(−Δ(E + τA_p)/kT)).
//! Every bond changes, so the scaled positions are checked against the bond
//! window and the hard cores as a whole; only a move that passes gets a full
//! copy of the membrane with its geometry recomputed, for the energy.
//! Particles that move in x and y scale with the box (their in-plane centres
//! add two coordinates each to the Jacobian); fixed or z-only ones stay put,
//! and no node may end inside any core.

use super::{McParams, Outcome, Updater, UserRef};
use crate::energy::{Particle, ParticleAxes};
use crate::geometry::Membrane;
use crate::mesh::{Boundary, Mesh, Vec3};
use crate::spatial::CellList;
use rand::Rng;

/// Box moves need a periodic patch; checked when an updater is made or
/// restored.
pub(super) fn check_scene(m: &Membrane, params: &McParams) -> Result<(), String> {
    if params.frame_tension.is_none() {
        return Ok(());
    }
    if !matches!(m.mesh().boundary(), Boundary::Periodic { .. }) {
        return Err(
            "frame_tension: box moves need a periodic patch (periodic_patch); this mesh has no box"
                .into(),
        );
    }
    Ok(())
}

/// Whether a box move carries particle `q` along: a particle that moves in
/// x and y is part of the configuration and scales with the box; a fixed or
/// z-only particle's x, y are parameters of the scene and stay put.
fn scales_with_box(q: &Particle) -> bool {
    q.mobile() && q.axes == ParticleAxes::Xyz
}

impl Updater {
    /// Attempt one box move (see the module doc). Needs a periodic patch and
    /// `frame_tension` set in the parameters.
    pub fn box_move(&mut self, m: &mut Membrane) -> Result<Outcome, String> {
        self.with_own_user(|s, u| s.box_move_with(m, u))
    }

    /// [`Updater::box_move`] with a borrowed user energy.
    pub fn box_move_with(&mut self, m: &mut Membrane, u: &mut UserRef) -> Result<Outcome, String> {
        let tau = self.params.frame_tension.ok_or(
            "box move: set frame_tension in the updater's parameters (0 for a tensionless membrane)",
        )?;
        check_scene(m, &self.params)?;
        let Boundary::Periodic { lx, ly } = m.mesh().boundary() else {
            unreachable!("check_scene accepts periodic patches only")
        };
        let eps = self
            .rng
            .gen_range(-self.params.box_step..self.params.box_step);
        let s = eps.exp();
        let mut mesh = m.mesh().clone();
        mesh.scale_box(s)?;
        // The trial scene: particles that belong to the configuration follow.
        let mut scene = self.energy.clone();
        for q in scene.particles.iter_mut().filter(|q| scales_with_box(q)) {
            q.center[0] *= s;
            q.center[1] *= s;
        }
        // The geometric checks read positions only: most box moves fail them,
        // so the trial's geometry is recomputed only for those that pass.
        let o = match self.box_obstacle(m.mesh(), &mesh, &scene.particles, eps < 0.0) {
            Some(o) => o,
            None => {
                let e_old = self.total_energy(m, u)?;
                let mut trial = m.clone();
                trial.edit_mesh(|t| *t = mesh);
                // `self.energy` is the trial scene's until the swap back.
                std::mem::swap(&mut self.energy, &mut scene);
                let e_new = self.total_energy(&trial, u);
                std::mem::swap(&mut self.energy, &mut scene);
                let n = (m.n_nodes()
                    + scene
                        .particles
                        .iter()
                        .filter(|q| scales_with_box(q))
                        .count()) as f64;
                // −ΔF/kT of the move: energy, frame work and the (N+1) ln A_p
                // measure (N counting the particles that scale with the box).
                let d_ln_a = 2.0 * eps;
                let work = tau * lx * ly * (d_ln_a.exp() - 1.0);
                let de = e_new? - e_old + work - self.params.kt * (n + 1.0) * d_ln_a;
                if self.metropolis(de, 1.0) {
                    self.energy = scene;
                    *m = trial;
                    if self.params.hard_core {
                        self.cells = Some(CellList::new(m.mesh(), self.params.l_min));
                    }
                    // Same connectivity: the edge list stays valid; only the
                    // cell list needed the new box.
                    self.synced = m.generation();
                    Outcome::Accepted
                } else {
                    Outcome::Metropolis
                }
            }
        };
        self.stats.boxes.record(o);
        Ok(o)
    }

    /// Why the scaled `new` mesh (with `particles` where they would be) is
    /// not allowed, if it is not: a bond leaving the window as the bond rule
    /// says, beads overlapping (only a `shrinking` box brings nodes closer:
    /// heights are unchanged), a node inside a core, or two cores overlapping.
    fn box_obstacle(
        &self,
        old: &Mesh,
        new: &Mesh,
        particles: &[Particle],
        shrinking: bool,
    ) -> Option<Outcome> {
        let (lo2, hi2) = (self.params.l_min.powi(2), self.params.l_max.powi(2));
        let rule = self.params.bond_rule;
        for [i, j] in new.edges() {
            let (i, j) = (i as usize, j as usize);
            let l2 = new.delta(i, j).norm_squared();
            if rule.rejects(old.delta(i, j).norm_squared(), l2, lo2, hi2) {
                return Some(Outcome::BondLength);
            }
        }
        if self.params.hard_core && shrinking {
            let cells = CellList::new(new, self.params.l_min);
            for i in 0..new.n_nodes() {
                let p = new.position(i);
                let skip = |j: u32| j as usize == i || new.bonded(i, j as usize);
                if cells.any_within(new, &p, lo2, skip) {
                    return Some(Outcome::HardCore);
                }
            }
        }
        if particles
            .iter()
            .any(|q| q.first_node_in_core(new, &Vec3::from(q.center)).is_some())
        {
            return Some(Outcome::Wall);
        }
        let overlap = particles.iter().enumerate().any(|(k, q)| {
            particles[k + 1..].iter().any(|q2| {
                let d = new.min_image(Vec3::from(q2.center) - Vec3::from(q.center));
                d.norm() < q.radius + q2.radius
            })
        });
        overlap.then_some(Outcome::HardCore)
    }
}
