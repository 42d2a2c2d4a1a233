//! Sphere and spheroid geometry against exact values.
use flippy_core::geometry::Membrane;
use flippy_core::mesh::{icosphere, icosphere_radius_for_bond, Vec3};
use std::f64::consts::PI;

#[test]
fn icosphere_node_counts_and_shortest_bond() {
    for (n, nodes) in [(3, 162), (7, 642), (15, 2562)] {
        let r = icosphere_radius_for_bond(n, 2.0);
        let m = icosphere(n, r).unwrap();
        assert_eq!(m.n_nodes(), nodes);
        assert_eq!(m.n_nodes(), 10 * (n + 1) * (n + 1) + 2);
        let (lo, _hi) = m.bond_length_range();
        assert!((lo - 2.0).abs() < 1e-9, "shortest bond {lo} at n = {n}");
    }
    assert!((icosphere_radius_for_bond(7, 2.0) - 14.4631).abs() < 1e-4);
}

#[test]
fn sphere_bending_energy_converges_to_8pi() {
    let mut errs = Vec::new();
    for (n, tol) in [(3, 0.025), (7, 0.007), (15, 0.002)] {
        let m = Membrane::new(icosphere(n, 10.0).unwrap());
        let e = m.unit_bending_energy();
        let rel = (e - 8.0 * PI) / (8.0 * PI);
        println!("n = {n}: nodes {}, rel err {rel:.5}", m.n_nodes());
        assert!(rel.abs() < tol, "n = {n}: relative error {rel}");
        errs.push(rel.abs());
    }
    // n+1 doubles from 4 → 8 → 16: error should shrink about 4× each time.
    for w in errs.windows(2) {
        let ratio = w[0] / w[1];
        assert!(ratio > 3.0 && ratio < 5.5, "convergence ratio {ratio}");
    }
}

#[test]
fn area_and_volume_match_polyhedron_sums() {
    let mut m = Membrane::new(icosphere(7, 3.0).unwrap());
    m.scale(Vec3::new(1.0, 1.3, 0.7));
    let mesh = m.mesh();
    let (mut a, mut v) = (0.0, 0.0);
    for [i, j, k] in mesh.triangles() {
        let (x, y, z) = (
            mesh.position(i as usize),
            mesh.position(j as usize),
            mesh.position(k as usize),
        );
        a += 0.5 * (y - x).cross(&(z - x)).norm();
        v += x.dot(&y.cross(&z)) / 6.0;
    }
    assert!(
        ((m.area() - a) / a).abs() < 1e-12,
        "area {} vs {a}",
        m.area()
    );
    assert!(
        ((m.volume() - v) / v).abs() < 1e-12,
        "volume {} vs {v}",
        m.volume()
    );
}
