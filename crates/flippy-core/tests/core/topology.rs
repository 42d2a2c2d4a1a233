//! Topology survives random flips: V − E + F = χ, `validate()` and a
//! consistent orientation (every directed edge in exactly one triangle, its
//! reverse in exactly one other unless the edge is on the rim) after every
//! sweep, on a sphere, a framed patch and a periodic patch.
//!
//! (The sum of angle defects, 2π − Σθ per node, is not checked: it equals 2πχ
//! for any closed triangulation whatever the positions, so it only repeats
//! the Euler count and cannot fail on its own.)

use flippy_core::energy::Energy;
use flippy_core::geometry::Membrane;
use flippy_core::mc::{McParams, Updater};
use flippy_core::mesh::{icosphere, icosphere_radius_for_bond, periodic_patch, planar_patch, Mesh};
use std::collections::HashMap;

/// Directed edges that are not in exactly one triangle, and interior edges
/// (both ends off the rim) whose reverse is not in exactly one triangle: an
/// orientation error or a dangling triangle left by a flip, counted from
/// `mesh.triangles()` alone.
fn orientation_errors(mesh: &Mesh) -> usize {
    let mut count: HashMap<(u32, u32), usize> = HashMap::new();
    for t in mesh.triangles() {
        for k in 0..3 {
            *count.entry((t[k], t[(k + 1) % 3])).or_default() += 1;
        }
    }
    let mut bad = count.values().filter(|&&c| c != 1).count();
    for &(i, j) in count.keys() {
        let rim = !mesh.ring_closed(i as usize) && !mesh.ring_closed(j as usize);
        if !rim && count.get(&(j, i)) != Some(&1) {
            bad += 1;
        }
    }
    bad
}

/// Alternate move and flip sweeps at high kT with no energy (so everything
/// the bond window allows is accepted) until at least 10⁴ flips were attempted;
/// check the invariants after every sweep.
fn run(name: &str, mesh: Mesh, l_min: f64, l_max: f64, step: f64) {
    let chi = mesh.expected_euler_characteristic();
    let mut m = Membrane::new(mesh);
    let params = McParams {
        kt: 1e6,
        l_min,
        l_max,
        step,
        seed: 7,
        ..McParams::default()
    };
    let mut mc = Updater::new(&m, Energy::new(), params).unwrap();
    let mut sweeps = 0;
    while mc.stats().flips.attempts < 10_000 {
        mc.move_sweep(&mut m).unwrap();
        mc.flip_sweep(&mut m).unwrap();
        sweeps += 1;
        let mesh = m.mesh();
        assert_eq!(mesh.euler_characteristic(), chi, "{name}, sweep {sweeps}");
        assert_eq!(
            orientation_errors(mesh),
            0,
            "{name}, sweep {sweeps}: orientation"
        );
        mesh.validate()
            .unwrap_or_else(|e| panic!("{name}, sweep {sweeps}: {e}"));
    }
    let f = &mc.stats().flips;
    println!(
        "{name}: {sweeps} sweeps, {} flip attempts, {} accepted",
        f.attempts, f.accepted
    );
    assert!(
        f.accepted > 100,
        "{name}: only {} flips accepted",
        f.accepted
    );
}

#[test]
fn sphere_keeps_its_topology_through_flips() {
    for n in [3, 7] {
        let r = icosphere_radius_for_bond(n, 1.0);
        run(
            &format!("icosphere({n})"),
            icosphere(n, r).unwrap(),
            1.0,
            1.7,
            0.15,
        );
    }
}

#[test]
fn framed_patch_keeps_its_topology_through_flips() {
    run(
        "planar_patch(12, 12)",
        planar_patch(12, 12, 1.0).unwrap(),
        0.9,
        1.6,
        0.15,
    );
}

#[test]
fn periodic_patch_keeps_its_topology_through_flips() {
    run(
        "periodic_patch(12, 12)",
        periodic_patch(12, 12, 1.0).unwrap(),
        0.9,
        1.6,
        0.15,
    );
}
