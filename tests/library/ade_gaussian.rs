//! Area-difference elasticity and Gaussian rigidity (issue 18 items 1 and 3).
//!
//! - M = ½ Σ l_e θ_e (edge form) and Σ A_i H_i (node form) against the exact
//!   M of a sphere (4πR) and of spheroids (1-D quadrature) at 162 … 10242
//!   nodes: the convergence table, the fitted order, a bound at 2562 nodes.
//! - The local ΔM of moves and flips equals the change of M from scratch to
//!   the last bit (fixed point), and an updater's running M stays the
//!   from-scratch M through MC sweeps; the ADE ΔE sums to the change of the
//!   total energy.
//! - Gauss–Bonnet: Σ angle deficits = 2πχ on closed meshes (every mesh, after
//!   moves and flips) and 0 on periodic patches; framed patches refused.
//! - A spherical-cap κ_G domain: the energy difference between κ_G values is
//!   (κ_G,1 − κ_G,2) · 2π(1 − cos θ) within 1 %, θ from the cap's area.
//! - Checkpoints carry both terms and resume bit-identically.

use flippy::analysis::spheroid::spheroid_mean_curvature;
use flippy::energy::{Ade, AdeTarget, Constraint, Energy, Gaussian};
use flippy::geometry::mean_curvature::{
    flip_delta_fixed, integrated_mean_curvature, move_delta_fixed, total_fixed,
};
use flippy::geometry::{FlipPreview, Membrane};
use flippy::io::checkpoint::Checkpoint;
use flippy::mc::{McParams, Updater};
use flippy::mesh::{icosphere, icosphere_radius_for_bond, periodic_patch, planar_patch, Vec3};
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use std::f64::consts::PI;

use crate::common;
use common::{displaced, random_flip};

fn vesicle(n: usize) -> Membrane {
    let r = icosphere_radius_for_bond(n, 1.15);
    Membrane::new(icosphere(n, r).unwrap())
}

/// Node form Σ A_i H_i with H_i = ½ K_i · n̂_i (Meyer curvature vectors).
fn node_form(m: &Membrane) -> f64 {
    (0..m.n_nodes())
        .map(|i| {
            let g = m.node(i);
            g.area * 0.5 * g.curvature.dot(&g.unit_normal())
        })
        .sum()
}

/// Both discretizations on icospheres mapped onto spheroids (a, a, c):
/// relative errors at 162, 642, 2562, 10242 nodes, the order fitted between
/// the last two levels (error ∝ h^p, h ∝ N^(-1/2)), and bounds at 2562 nodes.
///
/// Measured (printed with --nocapture): see docs/conventions.md.
#[test]
fn integrated_mean_curvature_converges_to_the_exact_values() {
    let levels = [3usize, 7, 15, 31];
    for (a, c) in [(1.0, 1.0), (1.0, 2.0), (1.0, 0.5)] {
        let exact = spheroid_mean_curvature(a, c);
        let mut edge_err = Vec::new();
        let mut node_err = Vec::new();
        let mut nodes = Vec::new();
        for &n in &levels {
            let mut m = Membrane::new(icosphere(n, 1.0).unwrap());
            m.scale(Vec3::new(a, a, c));
            nodes.push(m.n_nodes() as f64);
            edge_err.push(integrated_mean_curvature(m.mesh()) / exact - 1.0);
            node_err.push(node_form(&m) / exact - 1.0);
        }
        let order = |e: &[f64]| (e[2].abs() / e[3].abs()).ln() / (nodes[3] / nodes[2]).ln() * 2.0;
        println!("c/a = {}: exact M = {exact:.6}", c / a);
        for k in 0..levels.len() {
            println!(
                "  N = {:5}: edge {:+.3e}  node {:+.3e}",
                nodes[k], edge_err[k], node_err[k]
            );
        }
        let (pe, pn) = (order(&edge_err), order(&node_err));
        println!("  fitted order (2562 → 10242): edge {pe:.2}, node {pn:.2}");
        // Both are second order in the bond length.
        assert!((1.8..2.3).contains(&pe), "edge order {pe}");
        assert!((1.7..2.3).contains(&pn), "node order {pn}");
        // Bounds at 2562 nodes.
        assert!(
            edge_err[2].abs() < 4.5e-4,
            "edge error at 2562: {}",
            edge_err[2]
        );
        assert!(
            node_err[2].abs() < 1.5e-3,
            "node error at 2562: {}",
            node_err[2]
        );
        // Errors fall monotonically.
        for k in 1..levels.len() {
            assert!(edge_err[k].abs() < edge_err[k - 1].abs());
        }
    }
}

/// The fixed-point ΔM of random moves and flips equals the change of the
/// from-scratch sum exactly (integers), on a 162-node vesicle.
#[test]
fn local_delta_m_of_moves_and_flips_equals_the_change_from_scratch() {
    let mut m = vesicle(3);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(18);
    let mut fp = FlipPreview::default();
    let (mut moves, mut flips) = (0, 0);
    let mut q = total_fixed(m.mesh());
    for step in 0..4000 {
        let i = rng.gen_range(0..m.n_nodes());
        let dq = if step % 2 == 0 {
            let p = displaced(&mut rng, m.mesh().position(i), 0.2);
            let dq = move_delta_fixed(m.mesh(), i, &p);
            m.set_position(i, p);
            moves += 1;
            dq
        } else {
            let Some(t) = random_flip(&m, &mut rng, i) else {
                continue;
            };
            let dq = flip_delta_fixed(m.mesh(), &t);
            m.preview_flip(t, &mut fp);
            m.commit_flip(&fp);
            flips += 1;
            dq
        };
        q += dq;
        assert_eq!(q, total_fixed(m.mesh()), "step {step}: running M drifted");
    }
    assert!(moves > 1500 && flips > 800, "{moves} moves, {flips} flips");
}

fn ade_scene(m: &Membrane, delta_a0: f64) -> Energy {
    let a0 = m.area();
    Energy {
        kappa: Some(10.0),
        area: Some(Constraint {
            k: 100.0,
            target: a0,
        }),
        // v = 0.85 leaves room for shapes of different Δa.
        volume: Some(Constraint {
            k: 100.0,
            target: 0.85 * m.volume(),
        }),
        ade: Some(Ade {
            kappa: 10.0,
            alpha: 2.0,
            target: AdeTarget::DeltaA0(delta_a0),
            area: None,
        }),
        ..Energy::default()
    }
}

fn params(seed: u64) -> McParams {
    McParams {
        l_max: 1.7,
        step: 0.15,
        seed,
        ..McParams::default()
    }
}

/// Through MC sweeps with ADE: the updater's running M stays the
/// from-scratch M bit for bit, and the term pulls Δa towards Δa₀: the same
/// run with Δa₀ = 1.15 ends at a larger Δa than with Δa₀ = 0.95 (measured,
/// 300 sweeps of 162 nodes at v = 0.85: 1.078 vs 1.019).
#[test]
fn ade_runs_keep_m_exact_and_move_delta_a() {
    let run = |delta_a0: f64| {
        let mut m = vesicle(3);
        let e = ade_scene(&m, delta_a0);
        let a0 = m.area();
        let mut mc = Updater::new(&m, e.clone(), params(3)).unwrap();
        for _ in 0..300 {
            mc.sweep(&mut m).unwrap();
            assert_eq!(
                mc.ade_mean_curvature(&m).to_bits(),
                integrated_mean_curvature(m.mesh()).to_bits()
            );
        }
        assert!(mc.stats().moves.accepted > 0 && mc.stats().flips.accepted > 0);
        flippy::energy::reduced_area_difference(integrated_mean_curvature(m.mesh()), a0)
    };
    let (hi, lo) = (run(1.15), run(0.95));
    println!("Δa after 300 sweeps: {hi:.4} (Δa₀ = 1.15), {lo:.4} (Δa₀ = 0.95)");
    assert!(hi > lo + 0.02, "ADE did not move Δa: {hi} vs {lo}");
}

/// The ADE energy change an updater uses equals the change of the total
/// from scratch: replay single moves through `move_node_by` and compare.
#[test]
fn ade_delta_e_equals_the_change_of_the_total() {
    let mut m = vesicle(3);
    // Only the ADE term, stiff, so that its ΔE decides every move.
    let e = Energy {
        ade: Some(Ade {
            kappa: 50.0,
            alpha: 3.0,
            target: AdeTarget::M0(0.9 * integrated_mean_curvature(m.mesh())),
            area: Some(m.area()),
        }),
        ..Energy::default()
    };
    let mut mc = Updater::new(
        &m,
        e.clone(),
        McParams {
            l_max: 1.7,
            ..params(5)
        },
    )
    .unwrap();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
    let (mut acc, mut rej) = (0, 0);
    for _ in 0..3000 {
        let i = rng.gen_range(0..m.n_nodes());
        let d = displaced(&mut rng, Vec3::zeros(), 0.15);
        let e0 = e.total(&m);
        let p0 = m.mesh().position(i);
        let out = mc.move_node_by(&mut m, i, d).unwrap();
        let e1 = e.total(&m);
        if out == flippy::mc::Outcome::Accepted {
            acc += 1;
            // An accepted move that raised the energy is allowed (Metropolis),
            // but the total must be the tracked one.
            assert_eq!(
                e1.to_bits(),
                e.ade
                    .unwrap()
                    .energy(e.ade.unwrap().area.unwrap(), mc.ade_mean_curvature(&m))
                    .to_bits()
            );
        } else {
            rej += 1;
            assert_eq!(m.mesh().position(i), p0);
            assert_eq!(e0, e1);
        }
    }
    assert!(acc > 300 && rej > 300, "{acc} accepted, {rej} rejected");
}

/// Discrete Gauss–Bonnet: Σ K_G,i = 2πχ for every closed mesh and after any
/// moves and flips; χ = 0 on a periodic patch; a framed patch is refused.
#[test]
fn gauss_bonnet_holds_on_every_mesh() {
    let kg = -3.5;
    for n in [1, 3, 7, 15] {
        let mut m = vesicle(n);
        m.scale(Vec3::new(1.0, 0.7, 1.6));
        let g = Gaussian::new(m.mesh(), kg, None, 0.0).unwrap();
        let e = g.energy(m.mesh());
        assert!(
            (e - 4.0 * PI * kg).abs() < 1e-11 * m.n_nodes() as f64,
            "n = {n}: {e}"
        );
    }
    let mut m = vesicle(4);
    let g = Gaussian::new(m.mesh(), kg, None, 0.0).unwrap();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(2);
    let mut fp = FlipPreview::default();
    for step in 0..2000 {
        let i = rng.gen_range(0..m.n_nodes());
        if step % 2 == 0 {
            let p = displaced(&mut rng, m.mesh().position(i), 0.2);
            assert_eq!(g.move_delta(m.mesh(), i, &p), 0.0);
            m.set_position(i, p);
        } else if let Some(t) = random_flip(&m, &mut rng, i) {
            assert_eq!(g.flip_delta(m.mesh(), &t), 0.0);
            m.preview_flip(t, &mut fp);
            m.commit_flip(&fp);
        }
    }
    let e = g.energy(m.mesh());
    assert!(
        (e - 4.0 * PI * kg).abs() < 1e-10,
        "after moves and flips: {e}"
    );
    let mut p = periodic_patch(12, 12, 1.0).unwrap();
    for i in 0..p.n_nodes() {
        let x = p.position(i);
        p.set_position(
            i,
            x + Vec3::new(0.0, 0.0, 0.3 * (x.x * 0.9).sin() * (x.y * 0.7).cos()),
        );
    }
    let d: f64 = Gaussian::deficits(&p).iter().sum();
    assert!(d.abs() < 1e-11, "periodic patch: Σ K_G = {d}");
    let f = planar_patch(6, 6, 1.0).unwrap();
    let err = Gaussian::new(&f, 1.0, None, 0.0).unwrap_err();
    assert!(
        err.contains("framed patch") && err.contains("geodesic-curvature"),
        "{err}"
    );
    let err = Energy {
        ade: Some(Ade {
            kappa: 1.0,
            alpha: 1.0,
            target: AdeTarget::DeltaA0(1.0),
            area: Some(1.0),
        }),
        ..Energy::default()
    }
    .check_membrane(&Membrane::new(f))
    .unwrap_err();
    assert!(err.contains("needs a closed mesh"), "{err}");
}

/// With κ_G different on a polar cap, moves and flips change the energy by
/// exactly the local ΔE (against from-scratch totals).
#[test]
fn gaussian_local_delta_e_equals_the_change_from_scratch() {
    let mut m = vesicle(4);
    let r = m.mesh().position(0).norm();
    let cap: Vec<u32> = (0..m.n_nodes() as u32)
        .filter(|&i| m.mesh().position(i as usize).z > 0.3 * r)
        .collect();
    let g = Gaussian::new(m.mesh(), -4.0, Some(&cap), 1.5).unwrap();
    let e = Energy {
        gaussian: Some(g.clone()),
        ..Energy::default()
    };
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
    let mut fp = FlipPreview::default();
    let mut changed = 0;
    for step in 0..4000 {
        let i = rng.gen_range(0..m.n_nodes());
        let e0 = g.energy(m.mesh());
        let de = if step % 2 == 0 {
            let old = m.mesh().position(i);
            let p = displaced(&mut rng, old, 0.2);
            let de = e.position_delta(m.mesh(), i, &old, &p);
            m.set_position(i, p);
            de
        } else {
            let Some(t) = random_flip(&m, &mut rng, i) else {
                continue;
            };
            let de = e.flip_position_delta(m.mesh(), &t);
            m.preview_flip(t, &mut fp);
            m.commit_flip(&fp);
            de
        };
        let e1 = g.energy(m.mesh());
        if de.abs() > 1e-9 {
            changed += 1;
        }
        assert!(
            (de - (e1 - e0)).abs() < 1e-10,
            "step {step}: {de} vs {}",
            e1 - e0
        );
    }
    assert!(changed > 300, "only {changed} updates touched the boundary");
}

/// A cap domain on a sphere: E(κ₁ on the cap, κ₂ elsewhere) − E(κ₂
/// everywhere) = (κ₁ − κ₂) Σ_cap K_G,i, compared with (κ₁ − κ₂) 2π(1 − cos θ),
/// θ from the cap's area Σ_cap A_i = 2πR²(1 − cos θ). The node sum covers
/// the cap's nodes' deficits only: in the continuum Gauss–Bonnet of the cap,
/// ∫K dA + ∮k_g ds = 2π, it is the ∫K dA = 2π(1 − cos θ) part, the rim's
/// geodesic curvature being the rest; the discrete cap's edge runs through
/// the Voronoi cells, which is why its area, not the polar angle, sets θ.
/// Tolerance 1 % (measured: printed).
#[test]
fn cap_domain_energy_follows_the_cap_area() {
    for (n, cut) in [(15usize, 0.5), (15, -0.2), (31, 0.8)] {
        let r = 4.0;
        let m = Membrane::new(icosphere(n, r).unwrap());
        let cap: Vec<u32> = (0..m.n_nodes() as u32)
            .filter(|&i| m.mesh().position(i as usize).z > cut * r)
            .collect();
        let (k1, k2) = (-5.0, 0.7);
        let e_cap = Gaussian::new(m.mesh(), k1, Some(&cap), k2)
            .unwrap()
            .energy(m.mesh());
        let e_all = Gaussian::new(m.mesh(), k2, None, 0.0)
            .unwrap()
            .energy(m.mesh());
        let a_cap: f64 = cap.iter().map(|&i| m.node_area(i as usize)).sum();
        let one_minus_cos = a_cap / (2.0 * PI * r * r);
        let expected = (k1 - k2) * 2.0 * PI * one_minus_cos;
        let rel = (e_cap - e_all) / expected - 1.0;
        println!(
            "N = {}, cap {} nodes, 1 − cos θ = {one_minus_cos:.4}: relative error {rel:+.2e}",
            m.n_nodes(),
            cap.len()
        );
        assert!(rel.abs() < 0.01, "relative error {rel}");
    }
}

/// Both terms survive a checkpoint, and a resumed run continues exactly as
/// the uninterrupted one.
#[test]
fn checkpoints_carry_the_terms_and_resume_exactly() {
    let m0 = vesicle(3);
    let r = m0.mesh().position(0).norm();
    let cap: Vec<u32> = (0..m0.n_nodes() as u32)
        .filter(|&i| m0.mesh().position(i as usize).z > 0.4 * r)
        .collect();
    let mut e = ade_scene(&m0, 1.08);
    e.gaussian = Some(Gaussian::new(m0.mesh(), -2.0, Some(&cap), 0.5).unwrap());
    let json = serde_json::to_string(&e).unwrap();
    assert_eq!(serde_json::from_str::<Energy>(&json).unwrap(), e);
    let run = |n: usize| {
        let mut m = m0.clone();
        let mut mc = Updater::new(&m, e.clone(), params(9)).unwrap();
        for _ in 0..n {
            mc.sweep(&mut m).unwrap();
        }
        (m, mc)
    };
    let key = |m: &Membrane| -> Vec<u64> {
        m.mesh()
            .positions()
            .iter()
            .flat_map(|p| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()])
            .collect()
    };
    let (reference, _) = run(40);
    let (mut half, half_mc) = run(20);
    half.refresh();
    let text = serde_json::to_string(&Checkpoint::capture(
        &half,
        &e,
        half_mc.state(),
        serde_json::json!({}),
    ))
    .unwrap();
    let ck = Checkpoint::parse(&text).unwrap();
    assert_eq!(ck.energy, e);
    let mut m = ck.membrane().unwrap();
    let mut mc = Updater::new(&m, ck.energy.clone(), params(9)).unwrap();
    mc.restore(&m, ck.updater.clone()).unwrap();
    for _ in 0..20 {
        mc.sweep(&mut m).unwrap();
    }
    assert!(key(&m) == key(&reference), "resumed run differs");
}
