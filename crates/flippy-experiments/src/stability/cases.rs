//! The stability cases as a table: each [`Spec`] says how the membrane
//! starts, its energy, bond window, flip limits and what one sweep does;
//! [`run`] builds and runs any of them.

use super::{Case, CaseReport, Expect, Size};
use crate::demo::{demo_energy, demo_membrane};
use flippy_analysis::spheroid::spheroid_bending_energy;
use flippy_core::energy::{bending_energy, BendingScheme, Constraint, Energy};
use flippy_core::geometry::Membrane;
use flippy_core::mc::{McParams, Outcome, Updater};
use flippy_core::mesh::{icosphere, icosphere_radius_for_bond, Mesh, Vec3};
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use std::f64::consts::PI;
use std::time::Instant;

/// How a case's membrane starts (all from the unit-bond icosphere).
#[derive(Debug, Clone, Copy)]
enum Start {
    /// The icosphere itself.
    Sphere,
    /// Tangentially jittered, back on the sphere: most triangles obtuse.
    Jittered,
    /// Squashed to an oblate spheroid c/a = 0.25.
    Squashed,
    /// The demo scene's squashed sphere ([`demo_membrane`]).
    Demo,
}

/// The energy of a case (κ in kT).
#[derive(Debug, Clone, Copy)]
enum Terms {
    /// Bending only.
    Bending(f64),
    /// Bending and a volume constraint (k = 10) toward `v` times the
    /// starting sphere's volume, so that the membrane folds and its parts meet.
    Deflated { kappa: f64, v: f64 },
    /// The demo scene's ([`demo_energy`]): κ = 10, area and volume constraints.
    Demo,
}

/// The bond window and step of the moves.
#[derive(Debug, Clone, Copy)]
enum Bonds {
    /// A window that holds every starting bond; no hard core (the squashed
    /// faces start closer than a bond): the obtuse cases are about geometry.
    Starting,
    /// l_min = 1 (the icosphere's shortest bond), hard beads.
    Unit { l_max: f64, step: f64 },
}

/// What one sweep of a case does.
#[derive(Debug, Clone, Copy)]
enum Sweep {
    /// A move sweep and no flips (they would remove the obtuse triangles).
    Moves,
    /// The updater's sweep: moves and flips.
    Full,
    /// A move sweep then three flip sweeps, valences read after each.
    FlipHeavy,
}

/// How a case runs.
#[derive(Debug, Clone, Copy)]
enum Schedule {
    /// Sweeps of one kind.
    Sweeps(Sweep),
    /// Blocks of single updates (7 moves : 1 flip) that never re-sum the
    /// totals; `per_block` attempts (quick, full) per block, a block per
    /// "sweep" of [`Spec::sweeps`].
    SingleUpdates { per_block: (u64, u64) },
}

/// One case: everything that sets it apart from the others.
#[derive(Debug, Clone, Copy)]
pub(super) struct Spec {
    /// The case described.
    pub(super) case: Case,
    /// Short name (CSV and table key).
    pub(super) name: &'static str,
    /// One-line description of the condition.
    pub(super) description: &'static str,
    /// What the default scheme must do.
    pub(super) expect: Expect,
    /// Strict self-avoidance on.
    pub(super) strict: bool,
    start: Start,
    terms: Terms,
    bonds: Bonds,
    /// Flip limits: minimum and maximum valence.
    valence: (usize, Option<usize>),
    schedule: Schedule,
    /// Sweeps (blocks for single updates) at (quick, full) size.
    sweeps: (u64, u64),
    /// Observe every this many sweeps (and after the last).
    every: u64,
}

/// What most cases share, for the rows to override: the unit-bond sphere
/// without energy, hard beads, l_max = 1.7, step 0.15, flips down to valence
/// 4 in the updater's sweeps, 300 (quick) or 5000 sweeps observed every 50.
const fn base(case: Case, name: &'static str, description: &'static str) -> Spec {
    Spec {
        case,
        name,
        description,
        expect: Expect::Pass,
        strict: false,
        start: Start::Sphere,
        terms: Terms::Bending(0.0),
        bonds: Bonds::Unit {
            l_max: 1.7,
            step: 0.15,
        },
        valence: (4, None),
        schedule: Schedule::Sweeps(Sweep::Full),
        sweeps: (300, 5_000),
        every: 50,
    }
}

/// The obtuse-mesh cases: moves only, κ = 10 kT, a window around the start.
const fn obtuse(case: Case, name: &'static str, description: &'static str, start: Start) -> Spec {
    Spec {
        start,
        terms: Terms::Bending(10.0),
        bonds: Bonds::Starting,
        schedule: Schedule::Sweeps(Sweep::Moves),
        sweeps: (100, 2000),
        every: 20,
        ..base(case, name, description)
    }
}

/// The valence cases: κ = 0, strict, flip-heavy sweeps within `valence`.
const fn valence(
    case: Case,
    name: &'static str,
    description: &'static str,
    valence: (usize, Option<usize>),
) -> Spec {
    Spec {
        strict: true,
        valence,
        schedule: Schedule::Sweeps(Sweep::FlipHeavy),
        sweeps: (200, 2_000),
        ..base(case, name, description)
    }
}

/// A deflated vesicle with hard beads at `l_max`, bending `kappa`, volume
/// toward `v` V₀: the self-avoidance cases.
const fn self_avoiding(
    case: Case,
    name: &'static str,
    description: &'static str,
    l_max: f64,
    kappa: f64,
    v: f64,
) -> Spec {
    Spec {
        terms: Terms::Deflated { kappa, v },
        bonds: Bonds::Unit { l_max, step: 0.2 },
        sweeps: (400, 10_000),
        every: 10,
        ..base(case, name, description)
    }
}

/// The floppy deflated vesicle of the self-avoidance cases at `l_max`.
const fn floppy(case: Case, name: &'static str, description: &'static str, l_max: f64) -> Spec {
    self_avoiding(case, name, description, l_max, 0.5, 0.5)
}

/// Every case, in the order of [`super::CASES`].
pub(super) const SPECS: &[Spec] = &[
    obtuse(
        Case::ObtuseJitter,
        "obtuse_jitter",
        "sphere, tangential jitter 0.45 l, moves only, κ = 10 kT",
        Start::Jittered,
    ),
    obtuse(
        Case::ObtuseSquash,
        "obtuse_squash",
        "sphere squashed to c/a = 0.25, moves only, κ = 10 kT",
        Start::Squashed,
    ),
    Spec {
        strict: true,
        terms: Terms::Bending(0.25),
        ..base(
            Case::HighKt,
            "high_kt",
            "vesicle, κ = 0.25 kT, l_max = 1.7 l_min, flips, strict self-avoidance",
        )
    },
    Spec {
        start: Start::Demo,
        terms: Terms::Demo,
        bonds: Bonds::Unit {
            l_max: 1.7,
            step: 0.125,
        },
        schedule: Schedule::SingleUpdates {
            per_block: (50_000, 200_000),
        },
        sweeps: (4, 50),
        // Intersections on every fifth block (the costliest check).
        every: 5,
        ..base(
            Case::LongRun,
            "long_run",
            "demo vesicle (κ = 10, area + volume), single moves and flips, no re-sum",
        )
    },
    valence(
        Case::ValenceLimit,
        "valence_4_8",
        "κ = 0, 1 move + 3 flip sweeps per sweep, valence 4..8, strict",
        (4, Some(8)),
    ),
    valence(
        Case::ValenceThree,
        "valence_3",
        "κ = 0, 1 move + 3 flip sweeps per sweep, min valence 3, strict",
        (3, None),
    ),
    self_avoiding(
        Case::StiffSqrt3,
        "stiff_lmax_1.7",
        "κ = 10 kT, V → 0.6 V₀, hard beads, l_max = 1.7 l_min",
        1.7,
        10.0,
        0.6,
    ),
    Spec {
        expect: Expect::MayIntersect,
        ..self_avoiding(
            Case::StiffTwo,
            "stiff_lmax_2.0",
            "κ = 10 kT, V → 0.6 V₀, hard beads, l_max = 2 l_min",
            2.0,
            10.0,
            0.6,
        )
    },
    floppy(
        Case::FloppySqrt2,
        "floppy_lmax_1.4",
        "κ = 0.5 kT, V → 0.5 V₀, hard beads, l_max = 1.4 l_min",
        1.4,
    ),
    Spec {
        expect: Expect::MayIntersect,
        ..floppy(
            Case::FloppySqrt3,
            "floppy_lmax_1.7",
            "κ = 0.5 kT, V → 0.5 V₀, hard beads, l_max = 1.7 l_min",
            1.7,
        )
    },
    Spec {
        strict: true,
        ..floppy(
            Case::FloppySqrt3Strict,
            "floppy_lmax_1.7_strict",
            "κ = 0.5 kT, V → 0.5 V₀, hard beads, l_max = 1.7 l_min, strict self-avoidance",
            1.7,
        )
    },
    Spec {
        expect: Expect::MayIntersect,
        ..floppy(
            Case::FloppyTwo,
            "floppy_lmax_2.0",
            "κ = 0.5 kT, V → 0.5 V₀, hard beads, l_max = 2 l_min",
            2.0,
        )
    },
];

/// The value for `size` of a (quick, full) pair.
fn sized<T>(size: Size, (quick, full): (T, T)) -> T {
    match size {
        Size::Quick => quick,
        Size::Full => full,
    }
}

/// The exact bending energy and largest |K| of an obtuse case's shape.
struct Exact {
    energy: f64,
    k_max: f64,
}

/// Run `spec` for `scheme`.
pub(super) fn run(
    spec: &Spec,
    scheme: BendingScheme,
    size: Size,
    seed: u64,
) -> Result<CaseReport, String> {
    let t0 = Instant::now();
    let (mut m, r, exact) = start(spec.start, size, seed)?;
    let energy = Energy {
        scheme,
        ..terms(spec.terms, r)
    };
    let params = params(spec, m.mesh(), seed);
    let mut mc = Updater::new(&m, energy, params)?;
    let mut rep = CaseReport::new(spec.case, scheme, &m);
    // Without flips the valences cannot change: no limit beyond the mesh's.
    if !matches!(spec.schedule, Schedule::Sweeps(Sweep::Moves)) {
        rep.valence_allowed = (spec.valence.0, spec.valence.1.unwrap_or(usize::MAX));
    }
    if let Some(exact) = exact {
        // Kantor–Nelson carries a Gaussian term (see `energy::bending`): its
        // continuum value on a closed genus-0 surface is W − 16π/3.
        let e = if scheme == BendingScheme::KantorNelson {
            flippy_core::energy::kantor_nelson_continuum(exact.energy, 2)
        } else {
            exact.energy
        };
        rep.energy_error = Some(bending_energy(&m, scheme) / e - 1.0);
        rep.obtuse_fraction = Some(obtuse_fraction(m.mesh()));
        rep.observe(&m, mc.params().l_min, 0, true);
        rep.spike_start = Some((rep.spike, exact.k_max * mc.params().l_min));
    }
    let sweeps = sized(size, spec.sweeps);
    match spec.schedule {
        Schedule::SingleUpdates { per_block } => single_updates(
            &mut m,
            &mut mc,
            &mut rep,
            sweeps,
            sized(size, per_block),
            spec.every,
            seed,
        )?,
        Schedule::Sweeps(sweep) => {
            run_sweeps(&mut m, &mut mc, &mut rep, sweep, sweeps, spec.every)?
        }
    }
    rep.finish(&m, &mc, t0);
    Ok(rep)
}

/// The starting membrane, the sphere's radius, and for the obtuse starts
/// the exact values of the shape.
fn start(start: Start, size: Size, seed: u64) -> Result<(Membrane, f64, Option<Exact>), String> {
    if let Start::Demo = start {
        let (m, r) = demo_membrane(level(size), 1.0)?;
        return Ok((m, r, None));
    }
    let (mut mesh, r) = unit_sphere(level(size));
    let exact = match start {
        Start::Sphere | Start::Demo => None,
        Start::Jittered => {
            jitter(&mut mesh, r, seed);
            Some(Exact {
                energy: 8.0 * PI,
                k_max: 2.0 / r,
            })
        }
        Start::Squashed => {
            let c = 0.25;
            mesh.scale(Vec3::new(1.0, 1.0, c));
            // Largest |K| of an oblate spheroid: at the rim, a/c² + 1/a.
            let (a, cz) = (r, c * r);
            Some(Exact {
                energy: spheroid_bending_energy(a, cz),
                k_max: a / (cz * cz) + 1.0 / a,
            })
        }
    };
    Ok((Membrane::new(mesh), r, exact))
}

/// Tangential jitter of up to 0.45 bonds per axis, then back onto the
/// sphere of radius `r`, so the exact values stay those of the sphere. A
/// jitter that would tilt one of the node's triangles more than ~70° from
/// the outward radial direction is not made, so the mesh never folds over.
fn jitter(mesh: &mut Mesh, r: f64, seed: u64) {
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
        if !fan_faces_outward(mesh, i, 0.35) {
            mesh.set_position(i, p);
        }
    }
}

/// The native energy of `terms` on a start from the sphere of radius `r`.
fn terms(terms: Terms, r: f64) -> Energy {
    match terms {
        Terms::Bending(kappa) => Energy {
            kappa: Some(kappa),
            ..Energy::default()
        },
        Terms::Deflated { kappa, v } => Energy {
            kappa: Some(kappa),
            volume: Some(Constraint {
                k: 10.0,
                target: v * 4.0 * PI * r.powi(3) / 3.0,
            }),
            ..Energy::default()
        },
        Terms::Demo => demo_energy(r),
    }
}

/// The updater parameters of `spec` on the starting `mesh`.
fn params(spec: &Spec, mesh: &Mesh, seed: u64) -> McParams {
    let (l_min, l_max, step, hard_core) = match spec.bonds {
        Bonds::Starting => {
            let (lo, hi) = mesh.bond_length_range();
            (0.99 * lo, 1.01 * hi, 0.05 * lo, false)
        }
        Bonds::Unit { l_max, step } => (1.0, l_max, step, true),
    };
    McParams {
        kt: 1.0,
        l_min,
        l_max,
        step,
        hard_core,
        min_valence: spec.valence.0,
        max_valence: spec.valence.1,
        strict_self_avoidance: spec.strict,
        seed,
        ..McParams::default()
    }
}

/// `sweeps` sweeps of kind `sweep`, observing every `every` sweeps (and
/// after the last); stops at the first non-finite value.
fn run_sweeps(
    m: &mut Membrane,
    mc: &mut Updater,
    r: &mut CaseReport,
    sweep: Sweep,
    sweeps: u64,
    every: u64,
) -> Result<(), String> {
    let l_min = mc.params().l_min;
    for s in 1..=sweeps {
        match sweep {
            Sweep::Moves => {
                mc.move_sweep(m)?;
                mc.count_sweep();
            }
            Sweep::FlipHeavy => {
                mc.move_sweep(m)?;
                for _ in 0..3 {
                    mc.flip_sweep(m)?;
                    // The valence bound is checked after every flip sweep.
                    for i in 0..m.n_nodes() {
                        let v = m.mesh().valence(i);
                        r.valence = (r.valence.0.min(v), r.valence.1.max(v));
                    }
                }
                mc.count_sweep();
            }
            Sweep::Full => mc.sweep(m)?,
        }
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

/// `blocks` blocks of `per_block` single updates (7 moves : 1 flip), none of
/// which re-sums the totals; the drift is read at the end of each block,
/// intersections every `every` blocks and after the last.
fn single_updates(
    m: &mut Membrane,
    mc: &mut Updater,
    rep: &mut CaseReport,
    blocks: u64,
    per_block: u64,
    every: u64,
    seed: u64,
) -> Result<(), String> {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed ^ 0x5eed);
    let n = m.n_nodes();
    let l_min = mc.params().l_min;
    let mut attempts = 0u64;
    for b in 0..blocks {
        for k in 0..per_block {
            let i = rng.gen_range(0..n);
            if k % 8 == 7 {
                let ring = m.mesh().ring(i);
                let j = ring[rng.gen_range(0..ring.len())] as usize;
                let _: Outcome = mc.flip_edge(m, i, j)?;
            } else {
                mc.move_node(m, i)?;
            }
        }
        attempts += per_block;
        rep.sweeps = attempts / n as u64;
        rep.observe(
            m,
            l_min,
            rep.sweeps,
            b % every == every - 1 || b + 1 == blocks,
        );
        if rep.non_finite > 0 {
            break;
        }
    }
    Ok(())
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

#[cfg(test)]
mod tests {
    use super::*;

    /// One spec per case, in table order, so `Case::spec` finds each.
    #[test]
    fn one_spec_per_case_in_order() {
        let cases: Vec<Case> = SPECS.iter().map(|s| s.case).collect();
        assert_eq!(cases, super::super::CASES);
    }
}
