//! Line tension of a domain: the local ΔE of moves and flips equals the change
//! of τ L from scratch; the term survives a checkpoint (serde) round trip; and
//! in a fluid membrane it keeps a domain compact, where without it the tagged
//! nodes diffuse apart and the boundary grows.

use flippy::energy::{Energy, LineTension};
use flippy::geometry::{FlipPreview, Membrane};
use flippy::mc::McParams;
use flippy::mesh::{icosphere, icosphere_radius_for_bond};
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

use crate::common;
use common::{displaced, random_flip, swept};

fn vesicle(n: usize) -> Membrane {
    let r = icosphere_radius_for_bond(n, 1.15);
    Membrane::new(icosphere(n, r).unwrap())
}

/// Nodes of a polar cap z > cut·R.
fn cap(m: &Membrane, cut: f64) -> Vec<u32> {
    let r = m.mesh().position(0).norm();
    (0..m.n_nodes() as u32)
        .filter(|&i| m.mesh().position(i as usize).z > cut * r)
        .collect()
}

#[test]
fn local_delta_e_of_moves_and_flips_equals_the_change_of_tau_l() {
    let mut m = vesicle(4);
    let nodes = cap(&m, 0.3);
    let line = LineTension::new(m.mesh(), 1.7, &nodes).unwrap();
    let energy = Energy {
        line: Some(line.clone()),
        ..Energy::default()
    };
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(9);
    let mut fp = FlipPreview::default();
    let (mut moves, mut flips, mut changed) = (0, 0, 0);
    for step in 0..6000 {
        let i = rng.gen_range(0..m.n_nodes());
        let e0 = line.energy(m.mesh());
        let de = if step % 2 == 0 {
            let old = m.mesh().position(i);
            let p = displaced(&mut rng, old, 0.2);
            let de = energy.position_delta(m.mesh(), i, &old, &p);
            m.set_position(i, p);
            moves += 1;
            de
        } else {
            let Some(t) = random_flip(&m, &mut rng, i) else {
                continue;
            };
            let de = energy.flip_position_delta(m.mesh(), &t);
            m.preview_flip(t, &mut fp);
            m.commit_flip(&fp);
            flips += 1;
            de
        };
        let e1 = line.energy(m.mesh());
        if de != 0.0 {
            changed += 1;
        }
        assert!(
            (de - (e1 - e0)).abs() < 1e-10 * (1.0 + e0),
            "step {step}: local ΔE {de} vs change of τL {}",
            e1 - e0
        );
        assert_eq!(energy.total(&m), energy.line_energy(&m));
    }
    assert!(moves > 2000 && flips > 1000, "{moves} moves, {flips} flips");
    // The boundary is touched often enough for the check to mean something.
    assert!(changed > 500, "only {changed} updates touched the boundary");
}

#[test]
fn line_tension_survives_a_serde_round_trip() {
    let m = vesicle(3);
    let energy = Energy {
        kappa: Some(10.0),
        line: Some(LineTension::new(m.mesh(), 0.8, &cap(&m, 0.2)).unwrap()),
        ..Energy::default()
    };
    let json = serde_json::to_string(&energy).unwrap();
    let back: Energy = serde_json::from_str(&json).unwrap();
    assert_eq!(back, energy);
    assert_eq!(back.line_energy(&m), energy.line_energy(&m));
    // Checkpoints written before the term existed still load.
    let mut v: serde_json::Value = serde_json::from_str(&json).unwrap();
    v.as_object_mut().unwrap().remove("line");
    let old: Energy = serde_json::from_value(v).unwrap();
    assert!(old.line.is_none());
}

#[test]
fn bad_line_tension_parameters_are_named() {
    let m = vesicle(2);
    let e = LineTension::new(m.mesh(), f64::NAN, &[0]).unwrap_err();
    assert!(e.contains("tau must be a finite number"), "{e}");
    let e = LineTension::new(m.mesh(), 1.0, &[0, 100_000]).unwrap_err();
    assert!(e.contains("node 100000 does not exist"), "{e}");
}

/// Boundary length after `sweeps` fluid sweeps of a 642-node vesicle (κ = 10)
/// whose polar cap carries line tension `tau`, over the initial length.
fn boundary_growth(tau: f64, sweeps: usize) -> f64 {
    let mut m = vesicle(7);
    let line = LineTension::new(m.mesh(), tau, &cap(&m, 0.5)).unwrap();
    let l0 = line.length(m.mesh());
    let energy = Energy {
        kappa: Some(10.0),
        line: Some(line.clone()),
        ..Energy::default()
    };
    let params = McParams {
        l_max: 1.7,
        step: 0.15,
        seed: 4,
        ..McParams::default()
    };
    swept(&mut m, energy, params, sweeps);
    line.length(m.mesh()) / l0
}

/// The fluid membrane mixes the tagged nodes into the rest unless the line
/// tension holds them together. Measured (seed 4, with the blocked visit
/// order of the node-ordered sweeps): after 6000 sweeps the boundary of a
/// free cap has grown 1.40×, at τ = 2 kT/l_min only 1.11× (thermal roughness
/// of a held boundary); the limits sit between the two. (With the old single
/// shuffled order, 3000 sweeps gave 1.59× free; this seed's new chain was at
/// 1.34× there, too close to the limit for one seed, hence the longer run.)
#[test]
fn line_tension_keeps_a_domain_compact() {
    let free = boundary_growth(0.0, 6000);
    let held = boundary_growth(2.0, 6000);
    assert!(free > 1.35, "free domain boundary grew only {free}×");
    assert!(held < 1.2, "held domain boundary grew {held}×");
}
