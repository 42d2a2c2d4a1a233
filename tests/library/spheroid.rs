//! Icospheres mapped onto spheroids x = y = a, z = c: the discrete bending
//! energy is within 1 % of the exact value from 1-D quadrature at 2562 nodes.

use flippy::analysis::spheroid::spheroid_bending_energy;
use flippy::geometry::Membrane;
use flippy::mesh::{icosphere, Vec3};

#[test]
fn spheroid_bending_energy_matches_quadrature() {
    for (a, c) in [(1.0, 2.0), (1.0, 0.5)] {
        let mut m = Membrane::new(icosphere(15, 1.0).unwrap());
        m.scale(Vec3::new(a, a, c));
        let exact = spheroid_bending_energy(a, c);
        let rel = (m.unit_bending_energy() - exact) / exact;
        println!(
            "c/a = {}: discrete {:.6}, exact {:.6}, relative error {rel:+.4}",
            c / a,
            m.unit_bending_energy(),
            exact
        );
        assert!(rel.abs() < 0.01, "c/a = {}: relative error {rel}", c / a);
    }
}
