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
//! The trial state is a full copy, recomputed from scratch and checked against
//! the bond window and the hard cores as a whole, since every bond changes.

use super::{McParams, Outcome, Updater, UserRef};
use crate::energy::Energy;
use crate::geometry::Membrane;
use crate::mesh::Boundary;
use crate::spatial::CellList;
use rand::Rng;

/// Box moves need a periodic patch and no particles (whose cores would not
/// follow the scaled nodes); checked when an updater is made or restored.
pub(super) fn check_scene(m: &Membrane, energy: &Energy, params: &McParams) -> Result<(), String> {
    if params.frame_tension.is_none() {
        return Ok(());
    }
    if !matches!(m.mesh().boundary(), Boundary::Periodic { .. }) {
        return Err(
            "frame_tension: box moves need a periodic patch (periodic_patch); this mesh has no box"
                .into(),
        );
    }
    if !energy.particles.is_empty() {
        return Err("frame_tension: box moves do not support particles (their cores would not follow the scaled nodes)".into());
    }
    Ok(())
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
        check_scene(m, &self.energy, &self.params)?;
        let Boundary::Periodic { lx, ly } = m.mesh().boundary() else {
            unreachable!("check_scene accepts periodic patches only")
        };
        let eps = self
            .rng
            .gen_range(-self.params.box_step..self.params.box_step);
        let mut trial = m.clone();
        trial.edit_mesh(|mesh| mesh.scale_box(eps.exp()))?;
        let o = self.judge_box(m, &trial, tau, 2.0 * eps, lx * ly, u)?;
        self.stats.boxes.record(o);
        if o == Outcome::Accepted {
            *m = trial;
            if self.params.hard_core {
                self.cells = Some(CellList::new(m.mesh(), self.params.l_min));
            }
            // Same connectivity: the edge list stays valid; only the cell
            // list needed the new box.
            self.synced = m.generation();
        }
        Ok(o)
    }

    /// The outcome of replacing `m` by `trial`, whose projected area is
    /// e^{d_ln_a} times `area`.
    fn judge_box(
        &mut self,
        m: &Membrane,
        trial: &Membrane,
        tau: f64,
        d_ln_a: f64,
        area: f64,
        u: &mut UserRef,
    ) -> Result<Outcome, String> {
        let mesh = trial.mesh();
        let (lo2, hi2) = (self.params.l_min.powi(2), self.params.l_max.powi(2));
        let rule = self.params.bond_rule;
        for [i, j] in mesh.edges() {
            let (i, j) = (i as usize, j as usize);
            let l2 = mesh.delta(i, j).norm_squared();
            if rule.rejects(m.mesh().delta(i, j).norm_squared(), l2, lo2, hi2) {
                return Ok(Outcome::BondLength);
            }
        }
        if self.params.hard_core && d_ln_a < 0.0 {
            // Only a shrinking box brings non-bonded nodes closer.
            let cells = CellList::new(mesh, self.params.l_min);
            for i in 0..mesh.n_nodes() {
                let p = mesh.position(i);
                let skip = |j: u32| j as usize == i || mesh.bonded(i, j as usize);
                if cells.any_within(mesh, &p, lo2, skip) {
                    return Ok(Outcome::HardCore);
                }
            }
        }
        let e_old = self.total_energy(m, u)?;
        let e_new = self.total_energy(trial, u)?;
        let n = mesh.n_nodes() as f64;
        let kt = self.params.kt;
        // −ΔF/kT of the move: energy, frame work and the (N+1) ln A_p measure.
        let work = tau * area * (d_ln_a.exp() - 1.0);
        let de = e_new - e_old + work - kt * (n + 1.0) * d_ln_a;
        Ok(if self.metropolis(de, 1.0) {
            Outcome::Accepted
        } else {
            Outcome::Metropolis
        })
    }
}
