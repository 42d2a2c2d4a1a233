//! Alternative bending schemes: their energy change is local (the moved node
//! and its ring, the four nodes of a flip), and the updater's Metropolis
//! decisions agree with the change of the total energy computed from scratch.

use flippy::energy::{bending_energy, local_bending, BendingScheme, Constraint, Energy};
use flippy::geometry::{Membrane, MoveUndo};
use flippy::mc::{McParams, Outcome, Updater};
use flippy::mesh::{icosphere, icosphere_radius_for_bond, Vec3};
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// A 162-node sphere, jittered so that no two nodes look alike, with c0 on a
/// cap (except for the Kantor–Nelson scheme, which has none).
fn membrane(scheme: BendingScheme, seed: u64) -> Membrane {
    let r = icosphere_radius_for_bond(3, 1.0);
    let mut mesh = icosphere(3, r).unwrap();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    for i in 0..mesh.n_nodes() {
        let d = Vec3::new(rng.gen(), rng.gen(), rng.gen()) * 0.08;
        let p = mesh.position(i) + d;
        mesh.set_position(i, p);
    }
    let mut m = Membrane::new(mesh);
    if scheme.supports_c0() {
        for i in 0..m.n_nodes() {
            if m.mesh().position(i).z > 0.5 * r {
                m.set_c0(i, 0.3);
            }
        }
    }
    m
}

fn energy(m: &Membrane, scheme: BendingScheme) -> Energy {
    Energy {
        kappa: Some(10.0),
        scheme,
        area: Some(Constraint {
            k: 100.0,
            target: m.area() * 0.98,
        }),
        volume: Some(Constraint {
            k: 100.0,
            target: m.volume() * 0.9,
        }),
        ..Energy::default()
    }
}

#[test]
fn energy_changes_are_local() {
    for scheme in BendingScheme::ALL {
        let mut m = membrane(scheme, 1);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(2);
        let mut undo = MoveUndo::default();
        for _ in 0..200 {
            let i = rng.gen_range(0..m.n_nodes());
            let mut touched = vec![i];
            touched.extend(m.mesh().ring(i).iter().map(|&j| j as usize));
            let (e0, l0) = (
                bending_energy(&m, scheme),
                local_bending(&m, scheme, &touched, None),
            );
            let p = m.mesh().position(i) + Vec3::new(rng.gen(), rng.gen(), rng.gen()) * 0.1;
            // The trial-position form and the applied form agree.
            let trial = local_bending(&m, scheme, &touched, Some((i, &p)));
            m.apply_move(i, p, &mut undo);
            let (e1, l1) = (
                bending_energy(&m, scheme),
                local_bending(&m, scheme, &touched, None),
            );
            assert!(
                (trial - l1).abs() <= 1e-12 * l1.abs().max(1.0),
                "{}",
                scheme.name()
            );
            let scale = e0.abs().max(1.0);
            assert!(
                ((e1 - e0) - (l1 - l0)).abs() < 1e-10 * scale,
                "{}: move of node {i}: global change {} vs local {}",
                scheme.name(),
                e1 - e0,
                l1 - l0
            );
        }
        for _ in 0..200 {
            let i = rng.gen_range(0..m.n_nodes());
            let ring = m.mesh().ring(i);
            let j = ring[rng.gen_range(0..ring.len())] as usize;
            let Some(t) = m.mesh().flip_topology(i, j) else {
                continue;
            };
            if m.mesh().valence(i) <= 4 || m.mesh().valence(j) <= 4 {
                continue;
            }
            let four = [t.i, t.j, t.k, t.l];
            let (e0, l0) = (
                bending_energy(&m, scheme),
                local_bending(&m, scheme, &four, None),
            );
            m.apply_flip(t, &mut undo);
            let (e1, l1) = (
                bending_energy(&m, scheme),
                local_bending(&m, scheme, &four, None),
            );
            let scale = e0.abs().max(1.0);
            assert!(
                ((e1 - e0) - (l1 - l0)).abs() < 1e-10 * scale,
                "{}: flip {i}-{j}: global change {} vs local {}",
                scheme.name(),
                e1 - e0,
                l1 - l0
            );
            m.revert(&undo);
        }
    }
}

/// At kT = 0 the updater accepts exactly the updates that do not raise the
/// total energy: every decision is checked against a from-scratch total.
#[test]
fn zero_temperature_decisions_follow_the_total_energy() {
    for scheme in BendingScheme::ALL {
        let mut m = membrane(scheme, 3);
        let e = energy(&m, scheme);
        let params = McParams {
            kt: 0.0,
            l_min: 0.8,
            l_max: 1.9,
            step: 0.05,
            hard_core: false,
            seed: 4,
            ..McParams::default()
        };
        let mut mc = Updater::new(&m, e.clone(), params).unwrap();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
        let (mut accepted, mut rejected) = (0, 0);
        for _ in 0..400 {
            let i = rng.gen_range(0..m.n_nodes());
            let d = Vec3::new(
                rng.gen_range(-1.0..1.0),
                rng.gen_range(-1.0..1.0),
                rng.gen_range(-1.0..1.0),
            ) * 0.05;
            let e0 = e.total(&m);
            let mut trial = m.clone();
            let mut undo = MoveUndo::default();
            let p = m.mesh().position(i) + d;
            trial.apply_move(i, p, &mut undo);
            let de = e.total(&trial) - e0;
            match mc.move_node_by(&mut m, i, d).unwrap() {
                Outcome::Accepted => {
                    accepted += 1;
                    assert!(
                        de <= 1e-9,
                        "{}: accepted a move with ΔE = {de}",
                        scheme.name()
                    );
                }
                Outcome::Metropolis => {
                    rejected += 1;
                    assert!(
                        de > -1e-9,
                        "{}: rejected a move with ΔE = {de}",
                        scheme.name()
                    );
                }
                _ => {}
            }
        }
        for _ in 0..400 {
            let i = rng.gen_range(0..m.n_nodes());
            let ring = m.mesh().ring(i);
            let j = ring[rng.gen_range(0..ring.len())] as usize;
            let e0 = e.total(&m);
            let de = m.mesh().flip_topology(i, j).map(|t| {
                let mut trial = m.clone();
                let mut undo = MoveUndo::default();
                trial.apply_flip(t, &mut undo);
                e.total(&trial) - e0
            });
            match mc.flip_edge(&mut m, i, j).unwrap() {
                Outcome::Accepted => {
                    accepted += 1;
                    let de = de.unwrap();
                    assert!(
                        de <= 1e-9,
                        "{}: accepted a flip with ΔE = {de}",
                        scheme.name()
                    );
                }
                Outcome::Metropolis => {
                    rejected += 1;
                    let de = de.unwrap();
                    assert!(
                        de > -1e-9,
                        "{}: rejected a flip with ΔE = {de}",
                        scheme.name()
                    );
                }
                _ => {}
            }
        }
        // Both kinds of decision were exercised.
        assert!(accepted > 50 && rejected > 50, "{accepted} / {rejected}");
    }
}

#[test]
fn kantor_nelson_refuses_spontaneous_curvature() {
    let mut m = membrane(BendingScheme::KantorNelson, 6);
    m.set_c0(7, 0.5);
    let e = energy(&m, BendingScheme::KantorNelson);
    let err = Updater::new(&m, e, McParams::default()).err().unwrap();
    assert!(
        err.contains("node 7") && err.contains("kantor_nelson"),
        "{err}"
    );
}

/// A script selects the scheme by name; an unknown name is an error naming it.
#[test]
fn schemes_are_selected_from_scripts() {
    use flippy::script::{RunOptions, ScriptHost};
    let host = ScriptHost::new(RunOptions::default());
    let ok = r#"let m = icosphere(3, 5.0);
        let e = helfrich(#{ kappa: 10.0, scheme: "julicher" });
        let mc = metropolis(m, e, #{ l_min: 0.5, l_max: 2.5, seed: 1 });
        mc.sweep();
        let b = m.bending_energy("julicher");
        assert_near(mc.energy / 10.0, b, 1e-9 * b);
        assert(m.bending_energy("meyer") != b);"#;
    host.run_source("ok.rhai", ok, &mut rhai::Scope::new())
        .unwrap();
    let err = host
        .run_source(
            "bad.rhai",
            r#"helfrich(#{ kappa: 1.0, scheme: "voronoi" });"#,
            &mut rhai::Scope::new(),
        )
        .unwrap_err();
    assert!(err.contains("voronoi") && err.contains("julicher"), "{err}");
}
