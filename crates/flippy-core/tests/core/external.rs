//! External potentials: a vesicle pulled by gravity onto a hard wall settles on
//! it and never crosses it; a soft wall and a constant force have the energies
//! their formulas give.

use flippy_core::energy::{Constraint, Energy, External};
use flippy_core::geometry::Membrane;
use flippy_core::mc::{McParams, Updater};
use flippy_core::mesh::{icosphere, icosphere_radius_for_bond, Vec3};

fn vesicle() -> Membrane {
    Membrane::new(icosphere(3, icosphere_radius_for_bond(3, 1.2)).unwrap())
}

#[test]
fn vesicle_on_a_hard_wall_never_crosses_it() {
    let mut m = vesicle();
    let zmin = m
        .mesh()
        .positions()
        .iter()
        .map(|p| p.z)
        .fold(f64::INFINITY, f64::min);
    let z0 = zmin - 0.05;
    let (a0, v0) = (m.area(), m.volume());
    let energy = Energy {
        kappa: Some(10.0),
        area: Some(Constraint {
            k: 1000.0,
            target: a0,
        }),
        volume: Some(Constraint {
            k: 1000.0,
            target: v0,
        }),
        external: vec![External::Gravity { g: 0.5 }, External::Wall { z0, k: 0.0 }],
        ..Energy::default()
    };
    let params = McParams {
        kt: 1.0,
        l_min: 1.0,
        l_max: 1.7,
        step: 0.12,
        seed: 4,
        ..McParams::default()
    };
    let mut mc = Updater::new(&m, energy, params).unwrap();
    let mut touching = 0usize;
    for _ in 0..1500 {
        mc.sweep(&mut m).unwrap();
        let low = m
            .mesh()
            .positions()
            .iter()
            .map(|p| p.z)
            .fold(f64::INFINITY, f64::min);
        assert!(low >= z0, "a node crossed the wall: z = {low} < {z0}");
        touching = m
            .mesh()
            .positions()
            .iter()
            .filter(|p| p.z < z0 + 0.3)
            .count();
    }
    assert!(mc.stats().moves.wall > 0, "the wall rejected moves");
    // Gravity flattens the bottom onto the wall: many nodes end within 0.3 of it.
    assert!(touching >= 5, "only {touching} nodes near the wall");
}

#[test]
fn soft_wall_trap_and_force_energies_follow_their_formulas() {
    let p = Vec3::new(0.3, -0.2, -0.5);
    let wall = External::Wall { z0: 0.0, k: 4.0 };
    assert!((wall.potential(0, &p) - 0.5 * 4.0 * 0.25).abs() < 1e-15);
    assert_eq!(wall.potential(0, &Vec3::new(0.0, 0.0, 0.1)), 0.0);
    let trap = External::Trap {
        nodes: vec![2, 5],
        anchors: vec![[0.0; 3], [1.0, 0.0, 0.0]],
        k: 3.0,
    };
    assert!((trap.potential(5, &p) - 1.5 * (0.49 + 0.04 + 0.25)).abs() < 1e-15);
    assert_eq!(trap.potential(3, &p), 0.0);
    let force = External::Force {
        nodes: vec![1],
        f: [0.0, 0.0, 2.0],
    };
    assert!((force.potential(1, &p) - 1.0).abs() < 1e-15);
    // The updater's energy change for a move equals the potential difference.
    let m = vesicle();
    let e = Energy {
        external: vec![force],
        ..Energy::default()
    };
    let before = e.total(&m);
    let mut m2 = m.clone();
    let x = m2.mesh().position(1);
    m2.set_position(1, x + Vec3::new(0.0, 0.0, 0.1));
    assert!(((e.total(&m2) - before) + 0.2).abs() < 1e-12);
}
