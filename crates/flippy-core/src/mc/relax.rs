//! Relaxation to a local energy minimum: a linear temperature ramp down to kT = 0, then
//! pure Metropolis descent at kT = 0 with a shrinking step, ended by a stated stopping rule.
//!
//! Stopping rule: the descent runs in blocks of [`RelaxOptions::block`] sweeps; it stops
//! (converged) after the first block over which the total energy changed by less than
//! [`RelaxOptions::tolerance`] relative to its magnitude, or (not converged) at
//! [`RelaxOptions::max_sweeps`] descent sweeps. At kT = 0 a move is accepted only if it
//! does not raise the energy, so the acceptance falls as the minimum is approached; the
//! step is multiplied by [`RelaxOptions::shrink`] whenever the move acceptance over a tenth
//! of a block falls below [`RelaxOptions::min_acceptance`], down to
//! [`RelaxOptions::min_step`], so that the descent keeps making progress.

use super::Updater;
use crate::geometry::Membrane;
use std::time::Instant;

/// Parameters of [`relax`].
#[derive(Debug, Clone, PartialEq)]
pub struct RelaxOptions {
    /// Temperature the ramp starts from (0: no ramp).
    pub anneal_kt: f64,
    /// Sweeps of the ramp from `anneal_kt` to 0 (in ten equal temperature steps).
    pub anneal_sweeps: u64,
    /// Sweeps per convergence check.
    pub block: u64,
    /// Relative energy change per block below which the descent has converged.
    pub tolerance: f64,
    /// Cap on descent sweeps.
    pub max_sweeps: u64,
    /// Move acceptance below which the step shrinks.
    pub min_acceptance: f64,
    /// Factor applied to the step when it shrinks.
    pub shrink: f64,
    /// Smallest step.
    pub min_step: f64,
}

impl Default for RelaxOptions {
    fn default() -> Self {
        RelaxOptions {
            anneal_kt: 1.0,
            anneal_sweeps: 2000,
            block: 1000,
            tolerance: 1e-6,
            max_sweeps: 100_000,
            min_acceptance: 0.2,
            shrink: 0.7,
            min_step: 1e-4,
        }
    }
}

impl RelaxOptions {
    /// One-line statement of the protocol, for output files.
    pub fn describe(&self) -> String {
        let ramp = if self.anneal_kt > 0.0 && self.anneal_sweeps > 0 {
            format!(
                "ramp kT {} → 0 over {} sweeps, then",
                self.anneal_kt, self.anneal_sweeps
            )
        } else {
            "no temperature ramp;".to_string()
        };
        format!(
            "{ramp} kT = 0 descent until |ΔE|/|E| < {:e} over {} sweeps (cap {} sweeps); step × {} whenever move acceptance < {} (floor {})",
            self.tolerance,
            self.block,
            self.max_sweeps,
            self.shrink,
            self.min_acceptance,
            self.min_step
        )
    }
}

/// What [`relax`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct RelaxReport {
    /// Sweeps of the temperature ramp.
    pub anneal_sweeps: u64,
    /// Sweeps at kT = 0.
    pub descent_sweeps: u64,
    /// The stopping rule was met (false: the sweep cap ended the descent).
    pub converged: bool,
    /// Relative energy change over the last block.
    pub last_change: f64,
    /// Final total energy.
    pub energy: f64,
    /// Final step.
    pub step: f64,
    /// Wall time of all sweeps.
    pub seconds: f64,
}

/// Relaxes `m` with `mc` (its energy, parameters and RNG) as [`RelaxOptions`] says; leaves
/// the updater at kT = 0.
pub fn relax(mc: &mut Updater, m: &mut Membrane, o: &RelaxOptions) -> Result<RelaxReport, String> {
    let valid = o.block >= 10 && o.tolerance > 0.0 && o.shrink > 0.0 && o.shrink < 1.0;
    if !valid {
        return Err(format!(
            "relaxation: block must be ≥ 10 sweeps, tolerance > 0 and 0 < shrink < 1 (got {}, {}, {})",
            o.block, o.tolerance, o.shrink
        ));
    }
    let t0 = Instant::now();
    let mut anneal = 0;
    if o.anneal_kt > 0.0 && o.anneal_sweeps > 0 {
        let stages = 10;
        for s in 0..stages {
            mc.set_kt(o.anneal_kt * (1.0 - s as f64 / stages as f64))?;
            let n = o.anneal_sweeps / stages + u64::from(s < o.anneal_sweeps % stages);
            for _ in 0..n {
                mc.sweep(m)?;
            }
            anneal += n;
        }
    }
    mc.set_kt(0.0)?;
    let sub = o.block / 10;
    let mut e_prev = mc.energy.total(m);
    let mut descent = 0;
    let mut change = f64::INFINITY;
    let mut converged = false;
    while descent < o.max_sweeps {
        for _ in 0..10 {
            mc.reset_stats();
            for _ in 0..sub {
                mc.sweep(m)?;
            }
            descent += sub;
            let step = mc.params().step;
            if mc.stats().moves.acceptance() < o.min_acceptance && step > o.min_step {
                mc.set_step((step * o.shrink).max(o.min_step))?;
            }
        }
        let e = mc.energy.total(m);
        change = (e - e_prev).abs() / e.abs().max(f64::MIN_POSITIVE);
        e_prev = e;
        if change < o.tolerance {
            converged = true;
            break;
        }
    }
    Ok(RelaxReport {
        anneal_sweeps: anneal,
        descent_sweeps: descent,
        converged,
        last_change: change,
        energy: e_prev,
        step: mc.params().step,
        seconds: t0.elapsed().as_secs_f64(),
    })
}
