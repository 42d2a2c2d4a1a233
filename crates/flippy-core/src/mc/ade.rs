//! The area-difference elasticity (ADE) bookkeeping of the updater: the
//! running integrated mean curvature M, its change in an attempt, and
//! settling it when the attempt is decided.

use super::{Outcome, Updater};
use crate::geometry::{mean_curvature, Membrane};
use crate::mesh::Mesh;

/// The updater's running integrated mean curvature for the ADE term, in the
/// fixed point of [`mean_curvature`]: exact, so it always equals the
/// from-scratch sum of the current mesh (a resumed run recomputes the same
/// bits; nothing is checkpointed). Touched only when the energy has ADE.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct AdeTrack {
    /// Membrane generation at which `q` was last known to be current.
    token: Option<u64>,
    /// M in fixed point.
    q: mean_curvature::FixedM,
    /// ΔM of the attempt in progress (added if it is accepted).
    pending: Option<mean_curvature::FixedM>,
}

impl AdeTrack {
    /// The membrane's generation moved from `old` to `new` without a change
    /// of geometry (a species swap's new c0): a running M current at `old`
    /// is still current.
    pub(super) fn carry(&mut self, old: u64, new: u64) {
        if self.token == Some(old) {
            self.token = Some(new);
        }
    }

    /// The running M for `m` in fixed point, brought up to date from
    /// scratch if the membrane changed behind the updater's back (for the
    /// parallel sweep, which adds the ΔM of the moves it accepts).
    pub(super) fn current(&mut self, m: &Membrane) -> &mut mean_curvature::FixedM {
        if self.token != Some(m.generation()) {
            self.q = mean_curvature::total_fixed(m.mesh());
            self.token = Some(m.generation());
        }
        &mut self.q
    }

    /// Mark the running M current for `m` as it is now.
    pub(super) fn mark_current(&mut self, m: &Membrane) {
        self.token = Some(m.generation());
    }

    /// (generation, M) as kept, for tests.
    #[cfg(test)]
    pub(super) fn raw(&self) -> (Option<u64>, mean_curvature::FixedM) {
        (self.token, self.q)
    }
}

impl Updater {
    /// The ADE change of an attempt whose fixed-point ΔM `dq` computes
    /// (brings the running M up to date first if the membrane changed
    /// outside the updater's moves and flips); remembered until
    /// [`Updater::ade_settle`].
    pub(super) fn ade_delta(&mut self, m: &Membrane, dq: impl FnOnce(&Mesh) -> i64) -> f64 {
        let Some((a, a0)) = self.energy.ade_with_area() else {
            return 0.0;
        };
        let a = *a;
        if self.ade.token != Some(m.generation()) {
            self.ade.q = mean_curvature::total_fixed(m.mesh());
            self.ade.token = Some(m.generation());
        }
        let dq = dq(m.mesh());
        self.ade.pending = Some(dq);
        a.delta(
            a0,
            mean_curvature::fixed_to_m(self.ade.q),
            mean_curvature::fixed_to_m(dq),
        )
    }

    /// After an attempt whose ΔM was computed: add it if accepted, and mark
    /// the running M current for the membrane as it is now (a rejection
    /// leaves the mesh as it was, though its generation may have moved on).
    #[inline]
    pub(super) fn ade_settle(&mut self, m: &Membrane, out: Outcome) {
        // Test before taking: without ADE `pending` is always None, and the
        // read-only test spares the hot path a store per attempt.
        if let Some(dq) = self.ade.pending {
            self.ade.pending = None;
            if out == Outcome::Accepted {
                self.ade.q += dq;
            }
            self.ade.token = Some(m.generation());
        }
    }

    /// The running integrated mean curvature M the ADE term reads (from
    /// scratch when no attempt has kept it yet).
    pub fn ade_mean_curvature(&self, m: &Membrane) -> f64 {
        if self.ade.token == Some(m.generation()) {
            mean_curvature::fixed_to_m(self.ade.q)
        } else {
            mean_curvature::integrated_mean_curvature(m.mesh())
        }
    }
}
