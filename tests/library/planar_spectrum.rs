//! Height-fluctuation spectrum of a periodic planar membrane (DESIGN.md §6):
//! the bending rigidity fitted to ⟨|h_q|²⟩ = kT / (L² (κk⁴ + σk²)), with k² the
//! triangular lattice's Laplacian eigenvalue (→ q² as q → 0), must match the
//! input κ within 10 %, and the static energy of a small sinusoid must match the
//! continuum for every bending scheme (Kantor–Nelson: κ = √3λ/2 on the flat
//! triangular lattice, Seung & Nelson 1988 / Gompper & Kroll 1996).
//!
//! The thermal test is long: run it with
//! `cargo test --release --test library planar_spectrum:: -- --ignored --nocapture`
//! (env vars SPEC_KAPPA, SPEC_A, SPEC_SEED, SPEC_EQUIL, SPEC_SAMPLES, SPEC_QA override the
//! defaults below). See docs/apparent_kappa.md for the measured figures.

use flippy::analysis::planar_run::{HeightWeights, PlanarRun};
use flippy::analysis::spectrum::Wavenumber;
use flippy::energy::{bending_energy, BendingScheme, Energy};
use flippy::geometry::Membrane;
use flippy::mc::McParams;
use flippy::mesh::{periodic_patch, Boundary, Vec3};

use crate::common;
use common::swept;

fn env<T: std::str::FromStr>(key: &str, default: T) -> T {
    std::env::var(key)
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

/// The thermal run shared by the spectrum tests: a 24×24 periodic patch at
/// spacing 1.3 (bond window [1, 1.7]), no input tension, four move sweeps per
/// flip sweep, heights weighted by projected node area.
fn run(kappa: f64, scheme: BendingScheme) -> PlanarRun {
    PlanarRun {
        nx: 24,
        ny: 24,
        spacing: env("SPEC_A", 1.3),
        kappa,
        scheme,
        sigma: 0.0,
        params: McParams {
            step: 0.3,
            seed: env("SPEC_SEED", 5),
            ..McParams::default()
        },
        moves_per_flip: 4,
        equilibration: env("SPEC_EQUIL", 200_000),
        samples: env("SPEC_SAMPLES", 200_000),
        every: 10,
        n_max: 5,
        weights: HeightWeights::ProjectedArea,
    }
}

/// Measured 2026-12-15 (2.2·10⁶ move sweeps, 2·10⁵ discarded, 9 min on the
/// shared 2-core machine; the longest modes' autocorrelation times are
/// 1–3·10⁴ sweeps, so the earlier 1.3·10⁵-sweep runs had not sampled them):
/// input κ = 20 gives κ = 18.55 ± 0.25 in the lattice wavenumber
/// (σ = −0.28 ± 0.05, χ²/dof 0.69, 8 bins with q·a < 0.8), 7 % low: the test
/// passes (`SPEC_SEED=6`: 18.93 ± 0.26). Fitted in the continuum's q² the same
/// bins give 17.06 ± 0.23, the
/// (q·a)²/8 discretisation bias on top (see `Wavenumber`). Other inputs
/// (`SPEC_KAPPA`): 10 → 8.75 ± 0.12 and 15 → 13.33 ± 0.18 FAIL (12.5 % and
/// 11 % low); 30 → 28.75 ± 0.40 and 40 → 38.74 ± 0.57 pass. The deficit is
/// 1.35 ± 0.08 kT at every κ (χ² 5.3 for 5 dof about that constant): a
/// kT-scale renormalization of the model, so the 10 % holds from κ ≈ 17 kT
/// up. The sampler is exact (one node against
/// quadrature in tests/library/metropolis.rs; the whole patch reaches its frozen-lattice
/// harmonic spectrum as κ/kT grows). Details and figures:
/// docs/apparent_kappa.md.
#[test]
#[ignore]
fn fitted_kappa_matches_input() {
    let kappa = env("SPEC_KAPPA", 20.0);
    let qa_max = env("SPEC_QA", 0.8);
    let r = run(kappa, BendingScheme::Meyer);
    let s = r.run().unwrap();
    println!(
        "{} move sweeps, {:.0} move sweeps/s, acceptance moves {:.3} flips {:.3}",
        s.sweeps, s.sweeps_per_second, s.move_acceptance, s.flip_acceptance
    );
    let q_max = qa_max / r.spacing;
    for b in s.bins.iter().filter(|b| b.q < q_max) {
        let e = s.helfrich(b.q, 1.0, kappa, 0.0);
        println!(
            "q·a {:.3}  modes {}  L²<|h_q|²>·κq⁴/kT = {:.3} ± {:.3}  τ = {:.0} sweeps{}",
            b.q * r.spacing,
            b.modes,
            b.mean / e,
            b.std_error / e,
            b.tau_sweeps,
            if b.reliable { "" } else { "  (not reliable)" }
        );
    }
    let continuum = s.fit(1.0, 0.0, q_max, Wavenumber::Continuum);
    let fit = s.fit(1.0, 0.0, q_max, s.lattice());
    for (name, f) in [("continuum q²", &continuum), ("lattice", &fit)] {
        println!(
            "input κ = {kappa}, {name}: fitted κ = {:.3} ± {:.3}, fluctuation tension σ = {:.4} ± {:.4}, χ²/dof = {:.2} ({} bins, q·a < {qa_max})",
            f.kappa, f.kappa_err, f.sigma, f.sigma_err, f.chi2_red, f.n_points
        );
    }
    assert!(
        ((fit.kappa - kappa) / kappa).abs() < 0.10,
        "fitted κ = {} ± {} vs input {kappa}",
        fit.kappa,
        fit.kappa_err
    );
}

/// The κ deficit is a thermal renormalization, so it must not depend on κ:
/// at one loop a fluid membrane's κ_R = κ − c·kT·ln(Λ/q) with c independent
/// of κ (Peliti & Leibler 1985), and a lattice model adds a non-universal
/// part of the same kind. A sampling or estimator error that scaled the
/// amplitudes would instead make the deficit grow with κ. Runs input κ = 10
/// and 40 side by side (two threads, the thermal test's protocol, 6 min on 2
/// cores) and asserts that their deficits agree within 3 combined standard
/// errors. Measured 2026-12-15 (6 min): 1.250 ± 0.119 and 1.264 ± 0.567 kT,
/// 0.02 combined standard errors apart; single runs at κ = 15, 20, 30 give
/// 1.67 ± 0.18, 1.45 ± 0.25, 1.25 ± 0.40.
/// `cargo test --release --test library deficit -- --ignored --nocapture`
#[test]
#[ignore]
fn kappa_deficit_does_not_depend_on_kappa() {
    let qa_max = env("SPEC_QA", 0.8);
    let runs: Vec<(f64, f64, f64)> = std::thread::scope(|scope| {
        let handles: Vec<_> = [10.0, 40.0]
            .into_iter()
            .map(|kappa| {
                scope.spawn(move || {
                    let r = run(kappa, BendingScheme::Meyer);
                    let s = r.run().unwrap();
                    let fit = s.fit(1.0, 0.0, qa_max / r.spacing, s.lattice());
                    (kappa, fit.kappa, fit.kappa_err)
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for &(kappa, k, e) in &runs {
        println!(
            "input κ = {kappa}: fitted κ = {k:.3} ± {e:.3}, deficit {:.3} kT",
            kappa - k
        );
    }
    let (d0, e0) = (runs[0].0 - runs[0].1, runs[0].2);
    let (d1, e1) = (runs[1].0 - runs[1].1, runs[1].2);
    let z = (d0 - d1) / (e0 * e0 + e1 * e1).sqrt();
    println!(
        "deficits differ by {:.3} kT = {z:.2} combined standard errors",
        d0 - d1
    );
    assert!(z.abs() < 3.0, "deficits {d0} ± {e0} and {d1} ± {e1}");
    // Both are a kT-scale shift, not zero and not a fraction of κ.
    assert!(d0 > 0.0 && d0 < 3.0, "deficit at κ = 10: {d0}");
}

/// Energy per unit κ of h = ε cos(q x) on the nodes' in-plane positions, over
/// the continuum value ¼ ε² q⁴ lx ly, for the mode (1, 0).
fn static_ratio(m: &mut Membrane, scheme: BendingScheme) -> f64 {
    let Boundary::Periodic { lx, ly } = m.mesh().boundary() else {
        unreachable!()
    };
    let q = 2.0 * std::f64::consts::PI / lx;
    let eps = 0.02;
    let pos: Vec<Vec3> = m
        .mesh()
        .positions()
        .iter()
        .map(|p| Vec3::new(p.x, p.y, eps * (q * p.x).cos()))
        .collect();
    m.set_positions(pos);
    bending_energy(m, scheme) / (0.25 * eps * eps * q.powi(4) * lx * ly)
}

#[test]
fn static_apparent_kappa_of_each_scheme_on_a_flat_patch() {
    // q·a = 0.26: the cotangent schemes' lattice correction is (qa)²/8 ≈ 0.9 %.
    let mut m = Membrane::new(periodic_patch(24, 24, 1.3).unwrap());
    for s in BendingScheme::ALL {
        let r = static_ratio(&mut m, s);
        // Every scheme, Kantor–Nelson included (λ = 2κ/√3, κ_flat = √3λ/2),
        // maps to the input κ on the flat lattice.
        let want = 1.0;
        println!("perfect lattice, {}: E/E_continuum = {r:.4}", s.name());
        assert!((r / want - 1.0).abs() < 0.02, "{}: {r} vs {want}", s.name());
    }
    // A lattice randomised by fluid MC (flattened again): the curvature-based
    // schemes stay within 2 % of the continuum.
    let energy = Energy {
        kappa: Some(20.0),
        ..Energy::default()
    };
    let params = McParams {
        step: 0.3,
        seed: 3,
        ..McParams::default()
    };
    swept(&mut m, energy, params, 300);
    for s in [
        BendingScheme::Meyer,
        BendingScheme::Barycentric,
        BendingScheme::Julicher,
    ] {
        let r = static_ratio(&mut m, s);
        println!("randomised lattice, {}: E/E_continuum = {r:.4}", s.name());
        assert!((r - 1.0).abs() < 0.02, "{}: {r}", s.name());
    }
}

#[test]
fn sinusoidal_periodic_patch_has_the_continuum_bending_energy() {
    // h = a cos(q x) on a periodic patch: ½∫(∇²h)² dA = ¼ a² q⁴ lx ly (small slope).
    let mut m = Membrane::new(periodic_patch(48, 48, 1.0).unwrap());
    let (lx, ly) = match m.mesh().boundary() {
        Boundary::Periodic { lx, ly } => (lx, ly),
        _ => unreachable!(),
    };
    let q = 2.0 * std::f64::consts::PI / lx * 2.0;
    let a = 0.3;
    let pos: Vec<_> = m
        .mesh()
        .positions()
        .iter()
        .map(|p| flippy::mesh::Vec3::new(p.x, p.y, a * (q * p.x).cos()))
        .collect();
    m.set_positions(pos);
    let exact = 0.25 * a * a * q.powi(4) * lx * ly;
    let e = m.unit_bending_energy();
    println!("discrete {e:.6}, continuum {exact:.6}");
    assert!(
        ((e - exact) / exact).abs() < 0.05,
        "discrete {e} vs continuum {exact}"
    );
}
