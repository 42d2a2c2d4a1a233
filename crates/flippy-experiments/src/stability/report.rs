//! One (case, scheme) run's report: what is observed of the membrane during
//! the run ([`CaseReport::observe`]) and at its end, and which of the
//! observations count as failures.

use super::{Case, Expect, DRIFT_LIMIT, SPIKE_LIMIT};
use flippy_analysis::intersect::self_intersections;
use flippy_core::energy::{node_bending, BendingScheme};
use flippy_core::geometry::{Membrane, Totals};
use flippy_core::mc::Updater;
use flippy_core::mesh::{Mesh, Vec3};
use std::time::Instant;

/// What one case did to one scheme.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CaseReport {
    /// Case name.
    pub case: String,
    /// Scheme name.
    pub scheme: String,
    /// The scheme.
    #[serde(skip)]
    pub kind: BendingScheme,
    /// Whether the default scheme must pass every check (else it may intersect).
    pub must_not_intersect: bool,
    /// Nodes.
    pub nodes: usize,
    /// Sweeps run (single-update runs: attempts / nodes).
    pub sweeps: u64,
    /// Number of observations (checks) made.
    pub checks: usize,
    /// Non-finite values seen (positions, node geometry, totals, energy).
    pub non_finite: usize,
    /// Largest effective curvature |K_i|·l_min = √(2 e_i / A_i)·l_min over
    /// nodes and checks (e_i the node's bending energy per unit κ in the
    /// scheme, A_i the area the scheme uses: mixed for Meyer, barycentric
    /// otherwise; for Meyer this is exactly |K_i|·l_min).
    pub spike: f64,
    /// |K|·l_min on the starting mesh, and the exact largest |K|·l_min of
    /// the reference shape (obtuse cases).
    pub spike_start: Option<(f64, f64)>,
    /// Smallest node area seen, in the scheme's area (≤ 0: the weights failed).
    pub min_node_area: f64,
    /// Largest number of intersecting triangle pairs at a check.
    pub intersections: usize,
    /// First sweep at which an intersection was found.
    pub first_intersection: Option<u64>,
    /// Largest relative difference of kept totals and totals from scratch.
    pub drift: f64,
    /// Whether every node cache matched a recompute bit for bit at the end.
    pub caches_match: bool,
    /// First mesh-validation error.
    pub invalid: Option<String>,
    /// Smallest and largest valence seen.
    pub valence: (usize, usize),
    /// Allowed valence range of the case's flips.
    pub valence_allowed: (usize, usize),
    /// Relative error of the scheme's bending energy of the starting mesh
    /// against the exact continuum value (obtuse cases; Kantor–Nelson against
    /// ½∫(c1² + c2²) dA, the continuum limit of its formula).
    pub energy_error: Option<f64>,
    /// Fraction of obtuse triangles in the starting mesh (obtuse cases).
    pub obtuse_fraction: Option<f64>,
    /// Move and flip acceptance.
    pub acceptance: (f64, f64),
    /// Moves and flips rejected by strict self-avoidance.
    pub strict_rejections: (u64, u64),
    /// Reduced volume at the end.
    pub reduced_volume: f64,
    /// Wall time.
    pub seconds: f64,
}

impl CaseReport {
    pub(super) fn new(case: Case, scheme: BendingScheme, m: &Membrane) -> CaseReport {
        CaseReport {
            case: case.name().into(),
            scheme: scheme.name().into(),
            kind: scheme,
            must_not_intersect: case.expect() == Expect::Pass,
            nodes: m.n_nodes(),
            sweeps: 0,
            checks: 0,
            non_finite: 0,
            spike: 0.0,
            spike_start: None,
            min_node_area: f64::INFINITY,
            intersections: 0,
            first_intersection: None,
            drift: 0.0,
            caches_match: true,
            invalid: None,
            valence: (usize::MAX, 0),
            valence_allowed: (3, usize::MAX),
            energy_error: None,
            obtuse_fraction: None,
            acceptance: (0.0, 0.0),
            strict_rejections: (0, 0),
            reduced_volume: 0.0,
            seconds: 0.0,
        }
    }

    /// The ways the run failed, in words (empty: it passed). Intersections
    /// count only where the case requires self-avoidance.
    pub fn failures(&self) -> Vec<String> {
        let mut f = Vec::new();
        if self.non_finite > 0 {
            f.push(format!("{} non-finite values", self.non_finite));
        }
        if self.min_node_area <= 0.0 {
            f.push(format!("node area {:.2e} ≤ 0", self.min_node_area));
        }
        if self.spike > SPIKE_LIMIT || self.spike.is_nan() {
            f.push(format!("spike |K|·l_min = {:.3}", self.spike));
        }
        if self.intersections > 0 && self.must_not_intersect {
            f.push(format!(
                "self-intersection ({} pairs, first at sweep {})",
                self.intersections,
                self.first_intersection.unwrap_or(0)
            ));
        }
        if self.drift > DRIFT_LIMIT || self.drift.is_nan() {
            f.push(format!("drift {:.2e}", self.drift));
        }
        if !self.caches_match {
            f.push("node caches differ from a recompute".into());
        }
        if let Some(e) = &self.invalid {
            f.push(format!("invalid mesh: {e}"));
        }
        let (lo, hi) = self.valence;
        if lo < self.valence_allowed.0 || hi > self.valence_allowed.1 {
            f.push(format!(
                "valence {lo}..{hi} outside {}..{}",
                self.valence_allowed.0, self.valence_allowed.1
            ));
        }
        f
    }

    /// [`CaseReport::failures`] without self-intersection (for cases whose
    /// bond window does not keep the membrane self-avoiding at any length
    /// of run; see the `floppy_lmax_1.7` case).
    pub fn failures_besides_intersection(&self) -> Vec<String> {
        let mut r = self.clone();
        r.intersections = 0;
        r.failures()
    }

    /// Whether every required check passed.
    pub fn passed(&self) -> bool {
        self.failures().is_empty()
    }

    /// Record one observation of the membrane at `sweep`.
    pub(super) fn observe(&mut self, m: &Membrane, l_min: f64, sweep: u64, intersections: bool) {
        self.checks += 1;
        let mesh = m.mesh();
        let finite3 = |v: &Vec3| v.iter().all(|c| c.is_finite());
        for i in 0..m.n_nodes() {
            let (e, area) = node_values(m, self.kind, i);
            let bad = !finite3(&mesh.position(i)) || !area.is_finite() || !e.is_finite();
            self.non_finite += bad as usize;
            let k = (2.0 * e / area).sqrt() * l_min;
            self.spike = if k.is_nan() || self.spike.is_nan() {
                f64::NAN
            } else {
                self.spike.max(k)
            };
            self.min_node_area = self.min_node_area.min(area);
            let v = mesh.valence(i);
            self.valence = (self.valence.0.min(v), self.valence.1.max(v));
        }
        let t = m.totals();
        self.non_finite += [t.area, t.volume, t.unit_bending, t.helfrich]
            .iter()
            .filter(|x| !x.is_finite())
            .count();
        self.drift = self.drift.max(drift(t, &m.totals_from_scratch()));
        if self.invalid.is_none() {
            if let Err(e) = mesh.validate() {
                self.invalid = Some(format!("sweep {sweep}: {e}"));
            }
        }
        if intersections && self.non_finite == 0 {
            match self_intersections(mesh) {
                Ok(r) => {
                    if r.count() > 0 && self.first_intersection.is_none() {
                        self.first_intersection = Some(sweep);
                    }
                    self.intersections = self.intersections.max(r.count());
                }
                Err(e) => self.invalid = self.invalid.take().or(Some(e)),
            }
        }
    }

    /// Final bookkeeping: caches, acceptance, volume, time.
    pub(super) fn finish(&mut self, m: &Membrane, mc: &Updater, t0: Instant) {
        self.caches_match = m.caches_match_scratch();
        let s = mc.stats();
        self.acceptance = (s.moves.acceptance(), s.flips.acceptance());
        self.strict_rejections = (s.moves.self_intersection, s.flips.self_intersection);
        self.reduced_volume = m.reduced_volume();
        self.seconds = t0.elapsed().as_secs_f64();
    }
}

/// Barycentric area of node `i`: a third of each of its triangles.
fn barycentric_area(mesh: &Mesh, i: usize) -> f64 {
    let ring = mesh.ring(i);
    let v = ring.len();
    let slots = if mesh.ring_closed(i) { v } else { v - 1 };
    (0..slots)
        .map(|k| {
            let (a, b) = (
                mesh.delta(i, ring[k] as usize),
                mesh.delta(i, ring[(k + 1) % v] as usize),
            );
            a.cross(&b).norm() / 6.0
        })
        .sum()
}

/// Bending energy per unit κ (c0 = 0) and area of node `i` in `scheme`: the
/// cached values for Meyer, else the scheme's value and the barycentric area
/// its formula divides by.
fn node_values(m: &Membrane, scheme: BendingScheme, i: usize) -> (f64, f64) {
    if scheme == BendingScheme::Meyer {
        let g = m.node(i);
        return (g.unit_bending, g.area);
    }
    (
        node_bending(m.mesh(), scheme, i, 0.0, None),
        barycentric_area(m.mesh(), i),
    )
}

fn rel(a: f64, b: f64) -> f64 {
    if a == b {
        0.0
    } else {
        (a - b).abs() / b.abs().max(1e-300)
    }
}

/// Largest relative difference between kept totals and totals from scratch.
pub fn drift(kept: &Totals, fresh: &Totals) -> f64 {
    [
        rel(kept.area, fresh.area),
        rel(kept.volume, fresh.volume),
        rel(kept.unit_bending, fresh.unit_bending),
        rel(kept.helfrich, fresh.helfrich),
    ]
    .into_iter()
    .fold(
        0.0,
        |a: f64, b| if b.is_nan() { f64::NAN } else { a.max(b) },
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use flippy_core::mesh::{icosphere, icosphere_radius_for_bond};

    #[test]
    fn every_failed_check_is_named_in_words() {
        let m = Membrane::new(icosphere(2, icosphere_radius_for_bond(2, 1.0)).unwrap());
        let clean = CaseReport::new(Case::HighKt, BendingScheme::Meyer, &m);
        assert!(clean.failures().is_empty(), "{:?}", clean.failures());
        let mut r = clean.clone();
        r.non_finite = 3;
        r.min_node_area = -1e-3;
        r.spike = f64::NAN;
        r.must_not_intersect = true;
        r.intersections = 2;
        r.first_intersection = Some(40);
        r.drift = 1e-6;
        r.caches_match = false;
        r.invalid = Some("node 4: lists itself as a neighbour".into());
        r.valence = (2, 9);
        r.valence_allowed = (3, 8);
        assert_eq!(
            r.failures(),
            [
                "3 non-finite values",
                "node area -1.00e-3 ≤ 0",
                "spike |K|·l_min = NaN",
                "self-intersection (2 pairs, first at sweep 40)",
                "drift 1.00e-6",
                "node caches differ from a recompute",
                "invalid mesh: node 4: lists itself as a neighbour",
                "valence 2..9 outside 3..8",
            ]
        );
        let besides = r.failures_besides_intersection();
        assert_eq!(besides.len(), 7);
        assert!(besides.iter().all(|f| !f.contains("self-intersection")));
        // Where the case allows intersections they are not a failure.
        r.must_not_intersect = false;
        assert_eq!(r.failures(), besides);
    }
}
