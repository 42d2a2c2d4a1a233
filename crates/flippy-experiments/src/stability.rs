//! The stability suite: each bending scheme run under conditions where
//! discretizations and Monte Carlo set-ups are known to fail, with a report
//! per case of what went wrong (behind `flippy chart stability` and
//! `tests/library/stability.rs`).
//!
//! Cases: meshes full of obtuse triangles (a tangentially jittered sphere,
//! a squashed sphere), high kT over κ (a crumpling vesicle), long runs of
//! single updates (drift of the incrementally kept sums), flips at the
//! valence limits, and self-avoidance of hard beads with l_max = 1.4, 1.7
//! and 2 l_min on stiff and floppy deflated vesicles, and with strict
//! self-avoidance (`McParams::strict_self_avoidance`) at 1.7. Each report records non-finite values, spikes
//! (the largest |K_i|·l_min seen), self-intersections found by the
//! independent triangle–triangle test of [`flippy_analysis::intersect`], the largest
//! relative drift of the kept totals against a recompute from scratch, mesh
//! validity and the valence range.
//!
//! The cases are one table of what sets each apart (start, energy, bond
//! window, flip limits, schedule) run by one runner; what a run observes is
//! a [`CaseReport`], and [`csv`] and [`markdown`] tabulate the reports.

mod cases;
mod report;
mod table;

pub use cases::obtuse_fraction;
pub use report::{drift, CaseReport};
pub use table::{csv, markdown, verdict};

use flippy_core::energy::BendingScheme;

/// Every scheme the suite runs, default first (one list: a new scheme is a
/// new column of the table).
pub const SCHEMES: &[BendingScheme] = &BendingScheme::ALL;

/// |K|·l_min above which a node counts as a spike: a mesh whose bonds are
/// at least l_min long resolves radii of curvature down to about l_min / 2
/// (|K| = 2/R ≤ 4/l_min), so 10 is well beyond any resolvable shape.
pub const SPIKE_LIMIT: f64 = 10.0;

/// Largest relative drift of the kept totals that still counts as none.
pub const DRIFT_LIMIT: f64 = 1e-9;

/// One hard condition.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Case {
    /// Sphere whose nodes are jittered tangentially (then put back on the
    /// sphere): most triangles obtuse; exact energy 8π, |K| = 2/R.
    ObtuseJitter,
    /// Sphere squashed to an oblate spheroid c/a = 0.25: obtuse slivers at
    /// the rim; exact energy by quadrature.
    ObtuseSquash,
    /// A vesicle at κ = 0.25 kT with hard beads and flips: crumpling.
    HighKt,
    /// Long run of single moves and flips without the sweeps' re-sum: the
    /// incremental sums against a recompute from scratch.
    LongRun,
    /// κ = 0, flips every half-sweep with valence limits 4..8.
    ValenceLimit,
    /// κ = 0, flips with the lowest allowed minimum valence 3.
    ValenceThree,
    /// Hard beads, l_max = 1.7 l_min (≤ √3), a stiff deflated vesicle
    /// (κ = 10 kT, v → 0.6): must never intersect itself.
    StiffSqrt3,
    /// The same with l_max = 2 l_min (> √3): may pass through itself.
    StiffTwo,
    /// Hard beads, l_max = 1.4 l_min (< √2), a floppy deflated vesicle
    /// (κ = 0.5 kT, v → 0.5): must never intersect itself.
    FloppySqrt2,
    /// The floppy vesicle with l_max = 1.7 l_min (≤ √3) and hard beads
    /// only: may pass through itself (two long bonds cross at a crease; the
    /// finding that led to strict self-avoidance).
    FloppySqrt3,
    /// The same with strict self-avoidance: must never intersect itself.
    FloppySqrt3Strict,
    /// The floppy vesicle with l_max = 2 l_min: may pass through itself.
    FloppyTwo,
}

/// What the default scheme is meant to do in a case.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Expect {
    /// Every check must pass.
    Pass,
    /// Every check except self-intersection must pass; intersections are
    /// the point of the case (shown, not failed).
    MayIntersect,
}

/// Every case, in table order.
pub const CASES: &[Case] = &[
    Case::ObtuseJitter,
    Case::ObtuseSquash,
    Case::HighKt,
    Case::LongRun,
    Case::ValenceLimit,
    Case::ValenceThree,
    Case::StiffSqrt3,
    Case::StiffTwo,
    Case::FloppySqrt2,
    Case::FloppySqrt3,
    Case::FloppySqrt3Strict,
    Case::FloppyTwo,
];

impl Case {
    /// The case's row of the table.
    fn spec(self) -> &'static cases::Spec {
        cases::SPECS
            .iter()
            .find(|s| s.case == self)
            .expect("every case has a spec (checked by a test)")
    }

    /// Short name (CSV and table key).
    pub fn name(self) -> &'static str {
        self.spec().name
    }

    /// One-line description of the condition.
    pub fn description(self) -> &'static str {
        self.spec().description
    }

    /// Whether the case runs with strict self-avoidance. The floppy cases
    /// (κ ≤ 0.5 kT, κ = 0) test robustness of the geometry and the flips;
    /// hard beads alone do not keep such membranes from passing through
    /// themselves at l_max = 1.7 (the `floppy_lmax_1.7` finding), so they use
    /// the configuration meant for them and must not intersect either.
    pub fn strict(self) -> bool {
        self.spec().strict
    }

    /// What the default scheme must do.
    pub fn expect(self) -> Expect {
        self.spec().expect
    }
}

/// How long to run (the tests use `Quick`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Size {
    /// Small meshes, short runs (the test file: seconds).
    Quick,
    /// The chart: 642 nodes, long runs (minutes).
    Full,
}

/// Run one case for one scheme.
pub fn run_case(
    case: Case,
    scheme: BendingScheme,
    size: Size,
    seed: u64,
) -> Result<CaseReport, String> {
    cases::run(case.spec(), scheme, size, seed)
}

/// The case called `name` (see [`Case::name`]); the error lists the names.
pub fn case_by_name(name: &str) -> Result<Case, String> {
    CASES
        .iter()
        .copied()
        .find(|c| c.name() == name)
        .ok_or_else(|| {
            format!(
                "unknown stability case \"{name}\"; valid: {}",
                CASES
                    .iter()
                    .map(|c| c.name())
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        })
}

/// Run `cases` (every case when empty) for every scheme, calling `progress`
/// after each.
pub fn run_all(
    cases: &[Case],
    size: Size,
    seed: u64,
    mut progress: impl FnMut(&CaseReport),
) -> Result<Vec<CaseReport>, String> {
    let mut out = Vec::new();
    let cases = if cases.is_empty() { CASES } else { cases };
    for &case in cases {
        for &scheme in SCHEMES {
            let r = run_case(case, scheme, size, seed)?;
            progress(&r);
            out.push(r);
        }
    }
    Ok(out)
}
