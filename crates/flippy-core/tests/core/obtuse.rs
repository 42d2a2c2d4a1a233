//! Meshes full of obtuse triangles: every mixed (Meyer) node area stays positive and
//! they sum to the polyhedron area to 1e-12, while the plain cotangent Voronoi area
//! (computed here) goes negative at some nodes.

use flippy_core::geometry::Membrane;
use flippy_core::mesh::{icosphere, Mesh, Vec3};
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// Per-node plain Voronoi area (1/8) Σ (cot α + cot β) |x_i − x_j|², triangle by
/// triangle, and the polyhedron area Σ_T A_T; also the number of obtuse triangles.
fn plain_voronoi(mesh: &Mesh) -> (Vec<f64>, f64, usize) {
    let mut vor = vec![0.0; mesh.n_nodes()];
    let mut total = 0.0;
    let mut obtuse = 0;
    for t in mesh.triangles() {
        let x: Vec<Vec3> = t.iter().map(|&n| mesh.position(n as usize)).collect();
        let two_area = (x[1] - x[0]).cross(&(x[2] - x[0])).norm();
        total += 0.5 * two_area;
        let cot = |k: usize| {
            let a = x[(k + 1) % 3] - x[k];
            let b = x[(k + 2) % 3] - x[k];
            a.dot(&b) / two_area
        };
        if (0..3).any(|k| cot(k) < 0.0) {
            obtuse += 1;
        }
        for k in 0..3 {
            let (a, b) = ((k + 1) % 3, (k + 2) % 3);
            // Edge k–b is opposite the angle at a, edge k–a opposite the angle at b.
            vor[t[k] as usize] += 0.125
                * (cot(a) * (x[b] - x[k]).norm_squared() + cot(b) * (x[a] - x[k]).norm_squared());
        }
    }
    (vor, total, obtuse)
}

fn check(name: &str, m: &Membrane) {
    let (vor, poly_area, obtuse) = plain_voronoi(m.mesh());
    let n_tri = m.mesh().n_triangles();
    let mixed_min = m
        .nodes()
        .iter()
        .map(|g| g.area)
        .fold(f64::INFINITY, f64::min);
    let mixed_sum: f64 = m.nodes().iter().map(|g| g.area).sum();
    let vor_min = vor.iter().cloned().fold(f64::INFINITY, f64::min);
    let vor_neg = vor.iter().filter(|&&a| a < 0.0).count();
    let rel = (mixed_sum - poly_area) / poly_area;
    println!(
        "{name}: {obtuse}/{n_tri} obtuse triangles; mixed area min {mixed_min:.3e}, Σ rel. err {rel:.1e}; \
         plain Voronoi min {vor_min:.3e} ({vor_neg} nodes negative)"
    );
    assert!(
        obtuse * 5 > n_tri,
        "{name}: only {obtuse} obtuse triangles of {n_tri}"
    );
    for i in 0..m.n_nodes() {
        assert!(
            m.node(i).area > 0.0,
            "{name}: node {i} mixed area {}",
            m.node(i).area
        );
    }
    assert!(
        rel.abs() < 1e-12,
        "{name}: Σ mixed area {mixed_sum} vs polyhedron {poly_area}"
    );
    assert!(
        ((m.area() - poly_area) / poly_area).abs() < 1e-12,
        "{name}: kept total area"
    );
    assert!(
        vor_min < 0.0,
        "{name}: plain Voronoi area never negative (min {vor_min})"
    );
}

#[test]
fn squashed_sphere_mixed_area_positive_voronoi_not() {
    let mut m = Membrane::new(icosphere(7, 10.0).unwrap());
    m.scale(Vec3::new(1.0, 1.0, 0.05));
    check("icosphere(7) × (1, 1, 0.05)", &m);
}

#[test]
fn jittered_sphere_mixed_area_positive_voronoi_not() {
    // Tangential jitter of up to 60% of the bond length per axis on a sphere.
    let mut m = Membrane::new(icosphere(7, 10.0).unwrap());
    let bond = m.mesh().bond_length_range().0;
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
    let pos: Vec<Vec3> = m
        .mesh()
        .positions()
        .iter()
        .map(|p| {
            let n = p.normalize();
            let r = Vec3::new(
                rng.gen_range(-1.0..1.0),
                rng.gen_range(-1.0..1.0),
                rng.gen_range(-1.0..1.0),
            );
            let t = r - n * n.dot(&r);
            p + t * (0.6 * bond)
        })
        .collect();
    m.set_positions(pos);
    check("icosphere(7), tangential jitter 0.6 l", &m);
}
