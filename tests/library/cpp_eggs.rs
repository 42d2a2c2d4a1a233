//! Compatibility with the C++ flippy: its egg files load, and our geometry
//! recomputed from `pos` and `nn_ids` alone reproduces every stored per-node
//! value to 1e-9 relative (its curvature vector points inward: it is −K) and
//! the global sums listed in the fixtures' README.

use flippy::io::checkpoint::{membrane_from_egg, membrane_to_egg};
use flippy::io::egg::{egg_to_json, parse_egg};
use flippy::mesh::Vec3;

fn fixture(name: &str) -> String {
    let p = format!("{}/tests/fixtures/cpp/{name}", env!("CARGO_MANIFEST_DIR"));
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{p}: {e}"))
}

fn check(name: &str, nodes: usize, area: f64, volume: f64, bending: f64) {
    let egg = parse_egg(&fixture(name)).unwrap();
    assert_eq!(egg.len(), nodes);
    let m = membrane_from_egg(&egg, None).unwrap();
    let rel = |a: f64, b: f64| ((a - b) / b).abs();
    let mut worst = [0.0f64; 4];
    for (i, n) in egg.nodes.iter().enumerate() {
        let g = m.node(i);
        worst[0] = worst[0].max(rel(g.area, n.area.unwrap()));
        worst[1] = worst[1].max(rel(g.volume, n.volume.unwrap()));
        worst[2] = worst[2].max(rel(g.unit_bending, n.unit_bending_energy.unwrap()));
        let c = Vec3::from(n.curvature_vec.unwrap());
        worst[3] = worst[3].max((g.curvature + c).norm() / c.norm());
    }
    println!("{name}: worst relative deviation area {:.1e}, volume {:.1e}, bending {:.1e}, curvature {:.1e}", worst[0], worst[1], worst[2], worst[3]);
    for (w, what) in worst
        .iter()
        .zip(["area", "volume", "unit_bending_energy", "curvature_vec"])
    {
        assert!(*w < 1e-9, "{name}: {what} deviates by {w:e}");
    }
    // Global sums as listed in the fixtures' README (given to 10 significant digits).
    assert!(rel(m.area(), area) < 1e-9, "{name}: area {}", m.area());
    assert!(
        rel(m.volume(), volume) < 1e-9,
        "{name}: volume {}",
        m.volume()
    );
    assert!(
        rel(m.unit_bending_energy(), bending) < 1e-9,
        "{name}: bending {}",
        m.unit_bending_energy()
    );
    // Written back in the same layout and read again: identical geometry.
    let again = membrane_from_egg(
        &parse_egg(&egg_to_json(&membrane_to_egg(&m))).unwrap(),
        None,
    )
    .unwrap();
    assert_eq!(again.totals(), m.totals());
}

#[test]
fn squashed_sphere_egg_reproduces_cpp_geometry() {
    check(
        "n3_squashed_sphere.json",
        162,
        563.4915402,
        1233.391555,
        25.32518431,
    );
}

#[test]
fn biconcave_egg_reproduces_cpp_geometry() {
    check(
        "n7_biconcave_2000_sweeps.json",
        642,
        2630.846124,
        7622.628397,
        222.5037417,
    );
}

/// The C++ flippy's own 162-node icosphere (its squashed-sphere egg with the
/// squash undone, z / 0.8) has the Meyer unit bending energy 8π (1 − 1.9 %):
/// the figure `tests/library/chart.rs` and the accuracy chart report for our
/// icosphere(3), here on the independent program's mesh, whose stored Meyer
/// energies (squashed) the tests above reproduce to 1e-9. Its nodes sit on
/// the sphere only to 0.1 % (the C++ mesh is slightly irregular), hence the
/// tolerance 0.2 %.
#[test]
fn cpp_sphere_meyer_energy_is_1_9_percent_low() {
    let egg = parse_egg(&fixture("n3_squashed_sphere.json")).unwrap();
    let mut m = membrane_from_egg(&egg, None).unwrap();
    m.scale(Vec3::new(1.0, 1.0, 1.0 / 0.8));
    let err = m.unit_bending_energy() / (8.0 * std::f64::consts::PI) - 1.0;
    println!(
        "C++ 162-node sphere: Meyer energy {:+.3} % from 8π",
        100.0 * err
    );
    assert!((err + 0.019).abs() < 0.002, "Meyer error {err}");
}
