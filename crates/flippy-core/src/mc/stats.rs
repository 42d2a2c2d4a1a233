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
        // A match that only picks the counter compiles to a table of field
        // addresses and one increment: no branch (a `match` with the
        // increment in each arm was a jump table whose target changes from
        // one attempt to the next), and no seven compare-and-adds.
        let counter = match o {
            Outcome::Accepted => &mut self.accepted,
            Outcome::BondLength => &mut self.bond_length,
            Outcome::HardCore => &mut self.hard_core,
            Outcome::Topology => &mut self.topology,
            Outcome::Wall => &mut self.wall,
            Outcome::Metropolis => &mut self.metropolis,
            Outcome::SelfIntersection => &mut self.self_intersection,
        };
        *counter += 1;
    }

    /// Whether nothing was attempted.
    pub fn is_empty(&self) -> bool {
        self.attempts == 0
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
    /// Species moves (swaps and semi-grand flips; a pair of like nodes
    /// counts as `topology`).
    #[serde(default, skip_serializing_if = "KindStats::is_empty")]
    pub species: KindStats,
}
