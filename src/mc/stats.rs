//! Acceptance statistics per kind of update and per rejection cause.

use super::Outcome;

/// Counters for one kind of update.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct KindStats {
    /// Attempts.
    pub attempts: u64,
    /// Accepted.
    pub accepted: u64,
    /// Rejected: a bond would leave the length window.
    pub bond_length: u64,
    /// Rejected: hard-core overlap.
    pub hard_core: u64,
    /// Rejected: invalid topology (valence, existing edge, fold-over, rim).
    pub topology: u64,
    /// Rejected: hard external wall.
    pub wall: u64,
    /// Rejected by the Metropolis test.
    pub metropolis: u64,
    /// Rejected: a triangle would meet another (strict self-avoidance).
    #[serde(default)]
    pub self_intersection: u64,
}

impl KindStats {
    /// Count one outcome.
    #[inline]
    pub fn record(&mut self, o: Outcome) {
        self.attempts += 1;
        // Branch-free: a `match` here compiles to a jump table whose target
        // changes from one attempt to the next.
        let is = |x: Outcome| (o == x) as u64;
        self.accepted += is(Outcome::Accepted);
        self.bond_length += is(Outcome::BondLength);
        self.hard_core += is(Outcome::HardCore);
        self.topology += is(Outcome::Topology);
        self.wall += is(Outcome::Wall);
        self.metropolis += is(Outcome::Metropolis);
        self.self_intersection += is(Outcome::SelfIntersection);
    }

    /// Accepted fraction (0 when nothing was attempted).
    pub fn acceptance(&self) -> f64 {
        if self.attempts == 0 {
            0.0
        } else {
            self.accepted as f64 / self.attempts as f64
        }
    }
}

/// Statistics of moves and flips.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Stats {
    /// Node moves.
    pub moves: KindStats,
    /// Bond flips.
    pub flips: KindStats,
    /// Particle moves (a core that would swallow a node counts as `wall`).
    #[serde(default)]
    pub particles: KindStats,
    /// Box moves of the frame-tension ensemble.
    #[serde(default)]
    pub boxes: KindStats,
}
