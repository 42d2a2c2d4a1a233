//! The stability suite: each bending scheme run under conditions where
//! discretizations and Monte Carlo set-ups are known to fail, with a report
//! per case of what went wrong (behind `flippy chart stability` and
//! `tests/stability.rs`).
//!
//! Cases: meshes full of obtuse triangles (a tangentially jittered sphere,
//! a squashed sphere), high kT over κ (a crumpling vesicle), long runs of
//! single updates (drift of the incrementally kept sums), flips at the
//! valence limits, and self-avoidance of hard beads with l_max = 1.4, 1.7
//! and 2 l_min on stiff and floppy deflated vesicles, and with strict
//! self-avoidance (`McParams::strict_self_avoidance`) at 1.7. Each report records non-finite values, spikes
//! (the largest |K_i|·l_min seen), self-intersections found by the
//! independent triangle–triangle test of [`super::intersect`], the largest
//! relative drift of the kept totals against a recompute from scratch, mesh
//! validity and the valence range.

use super::intersect::self_intersections;
use super::spheroid::spheroid_bending_energy;
use crate::energy::{bending_energy, node_bending, BendingScheme, Constraint, Energy};
use crate::geometry::{Membrane, Totals};
use crate::mc::{McParams, Outcome, Updater};
use crate::mesh::{icosphere, icosphere_radius_for_bond, Mesh, Vec3};
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use std::f64::consts::PI;
use std::time::Instant;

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
    /// Short name (CSV and table key).
    pub fn name(self) -> &'static str {
        match self {
            Case::ObtuseJitter => "obtuse_jitter",
            Case::ObtuseSquash => "obtuse_squash",
            Case::HighKt => "high_kt",
            Case::LongRun => "long_run",
            Case::ValenceLimit => "valence_4_8",
            Case::ValenceThree => "valence_3",
            Case::StiffSqrt3 => "stiff_lmax_1.7",
            Case::StiffTwo => "stiff_lmax_2.0",
            Case::FloppySqrt2 => "floppy_lmax_1.4",
            Case::FloppySqrt3 => "floppy_lmax_1.7",
            Case::FloppySqrt3Strict => "floppy_lmax_1.7_strict",
            Case::FloppyTwo => "floppy_lmax_2.0",
        }
    }

    /// One-line description of the condition.
    pub fn description(self) -> &'static str {
        match self {
            Case::ObtuseJitter => "sphere, tangential jitter 0.45 l, moves only, κ = 10 kT",
            Case::ObtuseSquash => "sphere squashed to c/a = 0.25, moves only, κ = 10 kT",
            Case::HighKt => "vesicle, κ = 0.25 kT, l_max = 1.7 l_min, flips, strict self-avoidance",
            Case::LongRun => {
                "demo vesicle (κ = 10, area + volume), single moves and flips, no re-sum"
            }
            Case::ValenceLimit => "κ = 0, 1 move + 3 flip sweeps per sweep, valence 4..8, strict",
            Case::ValenceThree => "κ = 0, 1 move + 3 flip sweeps per sweep, min valence 3, strict",
            Case::StiffSqrt3 => "κ = 10 kT, V → 0.6 V₀, hard beads, l_max = 1.7 l_min",
            Case::StiffTwo => "κ = 10 kT, V → 0.6 V₀, hard beads, l_max = 2 l_min",
            Case::FloppySqrt2 => "κ = 0.5 kT, V → 0.5 V₀, hard beads, l_max = 1.4 l_min",
            Case::FloppySqrt3 => "κ = 0.5 kT, V → 0.5 V₀, hard beads, l_max = 1.7 l_min",
            Case::FloppySqrt3Strict => {
                "κ = 0.5 kT, V → 0.5 V₀, hard beads, l_max = 1.7 l_min, strict self-avoidance"
            }
            Case::FloppyTwo => "κ = 0.5 kT, V → 0.5 V₀, hard beads, l_max = 2 l_min",
        }
    }

    /// Whether the case runs with strict self-avoidance. The floppy cases
    /// (κ ≤ 0.5 kT, κ = 0) test robustness of the geometry and the flips;
    /// hard beads alone do not keep such membranes from passing through
    /// themselves at l_max = 1.7 (the `floppy_lmax_1.7` finding), so they use
    /// the configuration meant for them and must not intersect either.
    pub fn strict(self) -> bool {
        matches!(
            self,
            Case::FloppySqrt3Strict | Case::HighKt | Case::ValenceLimit | Case::ValenceThree
        )
    }

    /// What the default scheme must do.
    pub fn expect(self) -> Expect {
        match self {
            Case::StiffTwo | Case::FloppyTwo | Case::FloppySqrt3 => Expect::MayIntersect,
            _ => Expect::Pass,
        }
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
    fn new(case: Case, scheme: BendingScheme, m: &Membrane) -> CaseReport {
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
    fn observe(&mut self, m: &Membrane, l_min: f64, sweep: u64, intersections: bool) {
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
    fn finish(&mut self, m: &Membrane, mc: &Updater, t0: Instant) {
        self.caches_match = m.caches_match_scratch();
        let s = mc.stats();
        self.acceptance = (s.moves.acceptance(), s.flips.acceptance());
        self.strict_rejections = (s.moves.self_intersection, s.flips.self_intersection);
        self.reduced_volume = m.reduced_volume();
        self.seconds = t0.elapsed().as_secs_f64();
    }
}

/// A copy of `e` whose bending term uses `scheme`.
fn with_scheme(scheme: BendingScheme, e: Energy) -> Energy {
    Energy { scheme, ..e }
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

/// Unit-bond icosphere (shortest bond 1) at level `n`.
fn unit_sphere(n: usize) -> (Mesh, f64) {
    let r = icosphere_radius_for_bond(n, 1.0);
    (icosphere(n, r).expect("icosphere"), r)
}

/// Icosphere level per size: quick meshes have 362 nodes, full ones 642.
fn level(size: Size) -> usize {
    match size {
        Size::Quick => 5,
        Size::Full => 7,
    }
}

/// Whether every triangle of node `i`'s fan on a sphere centred at the
/// origin has a unit normal whose radial component exceeds `min_cos`.
fn fan_faces_outward(mesh: &Mesh, i: usize, min_cos: f64) -> bool {
    let ring = mesh.ring(i);
    let v = ring.len();
    let x = |n: u32| mesh.position(n as usize);
    (0..v).all(|k| {
        let (a, b) = (x(ring[k]), x(ring[(k + 1) % v]));
        let xi = mesh.position(i);
        let nrm = (a - xi).cross(&(b - xi));
        let c = (xi + a + b) / 3.0;
        nrm.dot(&c) > min_cos * nrm.norm() * c.norm()
    })
}

/// Fraction of a mesh's triangles with an obtuse angle.
pub fn obtuse_fraction(mesh: &Mesh) -> f64 {
    let tris = mesh.triangles();
    let obtuse = tris
        .iter()
        .filter(|t| {
            let x = t.map(|n| mesh.position(n as usize));
            (0..3).any(|k| (x[(k + 1) % 3] - x[k]).dot(&(x[(k + 2) % 3] - x[k])) < 0.0)
        })
        .count();
    obtuse as f64 / tris.len() as f64
}

/// Run one case for one scheme.
pub fn run_case(
    case: Case,
    scheme: BendingScheme,
    size: Size,
    seed: u64,
) -> Result<CaseReport, String> {
    match case {
        Case::ObtuseJitter | Case::ObtuseSquash => obtuse(case, scheme, size, seed),
        Case::HighKt => high_kt(scheme, size, seed),
        Case::LongRun => long_run(scheme, size, seed),
        Case::ValenceLimit | Case::ValenceThree => valence(case, scheme, size, seed),
        Case::StiffSqrt3
        | Case::StiffTwo
        | Case::FloppySqrt2
        | Case::FloppySqrt3
        | Case::FloppySqrt3Strict
        | Case::FloppyTwo => self_avoid(case, scheme, size, seed),
    }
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

/// Sweeps, each followed by an observation every `every` sweeps (and at the end).
fn run_sweeps(
    m: &mut Membrane,
    mc: &mut Updater,
    r: &mut CaseReport,
    sweeps: u64,
    every: u64,
    mut sweep: impl FnMut(&mut Membrane, &mut Updater) -> Result<(), String>,
) -> Result<(), String> {
    let l_min = mc.params().l_min;
    for s in 1..=sweeps {
        sweep(m, mc)?;
        r.sweeps = s;
        if s % every == 0 || s == sweeps {
            r.observe(m, l_min, s, true);
            if r.non_finite > 0 {
                break;
            }
        }
    }
    Ok(())
}

fn obtuse(case: Case, scheme: BendingScheme, size: Size, seed: u64) -> Result<CaseReport, String> {
    let t0 = Instant::now();
    let (mut mesh, r) = unit_sphere(level(size));
    let (exact_energy, exact_k) = if case == Case::ObtuseJitter {
        // Tangential jitter of up to 0.45 bonds per axis, then back onto the
        // sphere, so the exact values stay those of the sphere. A jitter that
        // would tilt one of the node's triangles more than ~70° from the
        // outward radial direction is not made, so the mesh never folds over.
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        for i in 0..mesh.n_nodes() {
            let p = mesh.position(i);
            let n = p.normalize();
            let d = Vec3::new(
                rng.gen_range(-1.0..1.0),
                rng.gen_range(-1.0..1.0),
                rng.gen_range(-1.0..1.0),
            );
            let t = (d - n * n.dot(&d)) * 0.45;
            mesh.set_position(i, (p + t).normalize() * r);
            if !fan_faces_outward(&mesh, i, 0.35) {
                mesh.set_position(i, p);
            }
        }
        (8.0 * PI, 2.0 / r)
    } else {
        let c = 0.25;
        mesh.scale(Vec3::new(1.0, 1.0, c));
        // Largest |K| of an oblate spheroid: at the rim, a/c² + 1/a.
        let (a, cz) = (r, c * r);
        (spheroid_bending_energy(a, cz), a / (cz * cz) + 1.0 / a)
    };
    let mut m = Membrane::new(mesh);
    let (lo, hi) = m.mesh().bond_length_range();
    let energy = with_scheme(
        scheme,
        Energy {
            kappa: Some(10.0),
            ..Energy::default()
        },
    );
    // A window that holds every starting bond; no hard core (the squashed
    // faces start closer than a bond), no flips (they would remove the
    // obtuse triangles): this case is about the geometry.
    let params = McParams {
        kt: 1.0,
        l_min: 0.99 * lo,
        l_max: 1.01 * hi,
        step: 0.05 * lo,
        hard_core: false,
        seed,
        ..McParams::default()
    };
    let mut mc = Updater::new(&m, energy, params)?;
    let mut rep = CaseReport::new(case, scheme, &m);
    // Kantor–Nelson carries a Gaussian term (see `energy::bending`): its
    // continuum value on a closed genus-0 surface is W − 16π/3.
    let exact = if scheme == BendingScheme::KantorNelson {
        crate::energy::kantor_nelson_continuum(exact_energy, 2)
    } else {
        exact_energy
    };
    rep.energy_error = Some(bending_energy(&m, scheme) / exact - 1.0);
    rep.obtuse_fraction = Some(obtuse_fraction(m.mesh()));
    rep.observe(&m, mc.params().l_min, 0, true);
    rep.spike_start = Some((rep.spike, exact_k * mc.params().l_min));
    let sweeps = match size {
        Size::Quick => 100,
        Size::Full => 2000,
    };
    run_sweeps(&mut m, &mut mc, &mut rep, sweeps, 20, |m, mc| {
        mc.move_sweep(m)?;
        mc.count_sweep();
        Ok(())
    })?;
    rep.finish(&m, &mc, t0);
    Ok(rep)
}

fn high_kt(scheme: BendingScheme, size: Size, seed: u64) -> Result<CaseReport, String> {
    let t0 = Instant::now();
    let (mesh, _) = unit_sphere(level(size));
    let mut m = Membrane::new(mesh);
    let energy = with_scheme(
        scheme,
        Energy {
            kappa: Some(0.25),
            ..Energy::default()
        },
    );
    let params = McParams {
        kt: 1.0,
        l_min: 1.0,
        l_max: 1.7,
        step: 0.15,
        strict_self_avoidance: Case::HighKt.strict(),
        seed,
        ..McParams::default()
    };
    let mut mc = Updater::new(&m, energy, params)?;
    let mut rep = CaseReport::new(Case::HighKt, scheme, &m);
    rep.valence_allowed = (4, usize::MAX);
    let (sweeps, every) = match size {
        Size::Quick => (300, 50),
        Size::Full => (5_000, 50),
    };
    run_sweeps(&mut m, &mut mc, &mut rep, sweeps, every, |m, mc| {
        mc.sweep(m)
    })?;
    rep.finish(&m, &mc, t0);
    Ok(rep)
}

fn long_run(scheme: BendingScheme, size: Size, seed: u64) -> Result<CaseReport, String> {
    let t0 = Instant::now();
    let (mesh, r) = unit_sphere(level(size));
    let mut m = Membrane::new(mesh);
    m.scale(Vec3::new(1.0, 1.0, 0.8));
    let energy = with_scheme(
        scheme,
        Energy {
            kappa: Some(10.0),
            area: Some(Constraint {
                k: 1000.0,
                target: 4.0 * PI * r * r,
            }),
            volume: Some(Constraint {
                k: 100.0,
                target: 0.6 * 4.0 * PI * r.powi(3) / 3.0,
            }),
            ..Energy::default()
        },
    );
    let params = McParams {
        kt: 1.0,
        l_min: 1.0,
        l_max: 1.7,
        step: 0.125,
        seed,
        ..McParams::default()
    };
    let mut mc = Updater::new(&m, energy, params)?;
    let mut rep = CaseReport::new(Case::LongRun, scheme, &m);
    rep.valence_allowed = (4, usize::MAX);
    // Blocks of single updates (7 moves : 1 flip), none of which re-sums the
    // totals; the drift is read at the end of each block.
    let (blocks, per_block) = match size {
        Size::Quick => (4, 50_000),
        Size::Full => (50, 200_000),
    };
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed ^ 0x5eed);
    let n = m.n_nodes();
    let mut attempts = 0u64;
    for b in 0..blocks {
        for k in 0..per_block {
            let i = rng.gen_range(0..n);
            if k % 8 == 7 {
                let ring = m.mesh().ring(i);
                let j = ring[rng.gen_range(0..ring.len())] as usize;
                let _: Outcome = mc.flip_edge(&mut m, i, j)?;
            } else {
                mc.move_node(&mut m, i)?;
            }
        }
        attempts += per_block;
        rep.sweeps = attempts / n as u64;
        // Intersections on every fifth block (the costliest check).
        rep.observe(&m, 1.0, rep.sweeps, b % 5 == 4 || b + 1 == blocks);
        if rep.non_finite > 0 {
            break;
        }
    }
    rep.finish(&m, &mc, t0);
    Ok(rep)
}

fn valence(case: Case, scheme: BendingScheme, size: Size, seed: u64) -> Result<CaseReport, String> {
    let t0 = Instant::now();
    let (mesh, _) = unit_sphere(level(size));
    let mut m = Membrane::new(mesh);
    let energy = with_scheme(
        scheme,
        Energy {
            kappa: Some(0.0),
            ..Energy::default()
        },
    );
    let (min_v, max_v) = if case == Case::ValenceLimit {
        (4, Some(8))
    } else {
        (3, None)
    };
    let params = McParams {
        kt: 1.0,
        l_min: 1.0,
        l_max: 1.7,
        step: 0.15,
        min_valence: min_v,
        max_valence: max_v,
        strict_self_avoidance: case.strict(),
        seed,
        ..McParams::default()
    };
    let mut mc = Updater::new(&m, energy, params)?;
    let mut rep = CaseReport::new(case, scheme, &m);
    rep.valence_allowed = (min_v, max_v.unwrap_or(usize::MAX));
    let (sweeps, every) = match size {
        Size::Quick => (200, 50),
        Size::Full => (2_000, 50),
    };
    let l_min = mc.params().l_min;
    for s in 1..=sweeps {
        mc.move_sweep(&mut m)?;
        for _ in 0..3 {
            mc.flip_sweep(&mut m)?;
            // The valence bound is checked after every flip sweep.
            for i in 0..m.n_nodes() {
                let v = m.mesh().valence(i);
                rep.valence = (rep.valence.0.min(v), rep.valence.1.max(v));
            }
        }
        mc.count_sweep();
        rep.sweeps = s;
        if s % every == 0 || s == sweeps {
            rep.observe(&m, l_min, s, true);
            if rep.non_finite > 0 {
                break;
            }
        }
    }
    rep.finish(&m, &mc, t0);
    Ok(rep)
}

fn self_avoid(
    case: Case,
    scheme: BendingScheme,
    size: Size,
    seed: u64,
) -> Result<CaseReport, String> {
    let t0 = Instant::now();
    let (mesh, r) = unit_sphere(level(size));
    let mut m = Membrane::new(mesh);
    let (l_max, kappa, v) = match case {
        Case::StiffSqrt3 => (1.7, 10.0, 0.6),
        Case::StiffTwo => (2.0, 10.0, 0.6),
        Case::FloppySqrt2 => (1.4, 0.5, 0.5),
        Case::FloppySqrt3 | Case::FloppySqrt3Strict => (1.7, 0.5, 0.5),
        _ => (2.0, 0.5, 0.5),
    };
    // Deflated, so that the membrane folds and its parts meet.
    let energy = with_scheme(
        scheme,
        Energy {
            kappa: Some(kappa),
            volume: Some(Constraint {
                k: 10.0,
                target: v * 4.0 * PI * r.powi(3) / 3.0,
            }),
            ..Energy::default()
        },
    );
    let params = McParams {
        kt: 1.0,
        l_min: 1.0,
        l_max,
        step: 0.2,
        strict_self_avoidance: case.strict(),
        seed,
        ..McParams::default()
    };
    let mut mc = Updater::new(&m, energy, params)?;
    let mut rep = CaseReport::new(case, scheme, &m);
    rep.valence_allowed = (4, usize::MAX);
    let (sweeps, every) = match size {
        Size::Quick => (400, 10),
        Size::Full => (10_000, 10),
    };
    run_sweeps(&mut m, &mut mc, &mut rep, sweeps, every, |m, mc| {
        mc.sweep(m)
    })?;
    rep.finish(&m, &mc, t0);
    Ok(rep)
}

/// The verdict of one report in a table cell: "ok" or its failures.
pub fn verdict(r: &CaseReport) -> String {
    let f = r.failures();
    let mut s = if f.is_empty() {
        "ok".to_string()
    } else {
        f.join("; ")
    };
    if !r.must_not_intersect && r.intersections > 0 {
        s.push_str(&format!(
            " (intersects: {} pairs, first at sweep {})",
            r.intersections,
            r.first_intersection.unwrap_or(0)
        ));
    }
    s
}

/// The reports as CSV, one row per (case, scheme).
pub fn csv(reports: &[CaseReport]) -> String {
    let mut s = String::from(
        "case,scheme,nodes,sweeps,checks,non_finite,spike,spike_start,spike_exact,min_node_area,intersections,\
         first_intersection,drift,caches_match,invalid,valence_min,valence_max,energy_error,obtuse_fraction,\
         move_acceptance,flip_acceptance,reduced_volume,seconds,passed,strict_move_rejections,strict_flip_rejections\n",
    );
    let opt = |x: Option<f64>| x.map(|v| format!("{v:.6e}")).unwrap_or_default();
    for r in reports {
        s.push_str(&format!(
            "{},{},{},{},{},{},{:.6},{},{},{:.6e},{},{},{:.3e},{},\"{}\",{},{},{},{},{:.4},{:.4},{:.4},{:.2},{},{},{}\n",
            r.case,
            r.scheme,
            r.nodes,
            r.sweeps,
            r.checks,
            r.non_finite,
            r.spike,
            opt(r.spike_start.map(|x| x.0)),
            opt(r.spike_start.map(|x| x.1)),
            r.min_node_area,
            r.intersections,
            r.first_intersection.map(|x| x.to_string()).unwrap_or_default(),
            r.drift,
            r.caches_match,
            r.invalid.clone().unwrap_or_default().replace('"', "'"),
            r.valence.0,
            r.valence.1,
            opt(r.energy_error),
            opt(r.obtuse_fraction),
            r.acceptance.0,
            r.acceptance.1,
            r.reduced_volume,
            r.seconds,
            r.passed(),
            r.strict_rejections.0,
            r.strict_rejections.1
        ));
    }
    s
}

/// The reports as a markdown table: one row per case, one column per scheme
/// (the verdict), then the measured figures per (case, scheme).
pub fn markdown(reports: &[CaseReport]) -> String {
    let mut s = String::new();
    s.push_str("| case | condition |");
    for sc in SCHEMES {
        s.push_str(&format!(" {} |", sc.name()));
    }
    s.push_str("\n| --- | --- |");
    for _ in SCHEMES {
        s.push_str(" --- |");
    }
    s.push('\n');
    for &case in CASES {
        s.push_str(&format!("| {} | {} |", case.name(), case.description()));
        for sc in SCHEMES {
            let cell = reports
                .iter()
                .find(|r| r.case == case.name() && r.scheme == sc.name())
                .map(verdict)
                .unwrap_or_else(|| "—".into());
            s.push_str(&format!(" {cell} |"));
        }
        s.push('\n');
    }
    s.push_str(
        "\n| case | scheme | nodes | sweeps | max \\|K\\|·l_min (start; exact) | min node area | E/E_exact − 1 | \
         intersecting pairs (first sweep) | drift | valence | acc. move / flip | v | s |\n",
    );
    s.push_str("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n");
    for r in reports {
        s.push_str(&format!(
            "| {} | {} | {} | {} | {:.3}{} | {:.3e} | {} | {}{} | {:.1e} | {}..{} | {:.2} / {:.3} | {:.3} | {:.1} |\n",
            r.case,
            r.scheme,
            r.nodes,
            r.sweeps,
            r.spike,
            r.spike_start
                .map(|(a, b)| format!(" ({a:.3}; {b:.3})"))
                .unwrap_or_default(),
            r.min_node_area,
            r.energy_error
                .map(|e| format!(
                    "{:+.2}% ({:.0}% obtuse)",
                    100.0 * e,
                    100.0 * r.obtuse_fraction.unwrap_or(0.0)
                ))
                .unwrap_or_else(|| "—".into()),
            r.intersections,
            r.first_intersection.map(|x| format!(" ({x})")).unwrap_or_default(),
            r.drift,
            r.valence.0,
            r.valence.1,
            r.acceptance.0,
            r.acceptance.1,
            r.reduced_volume,
            r.seconds
        ));
    }
    s
}
