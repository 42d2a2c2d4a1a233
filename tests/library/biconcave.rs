//! The README's headline, from the sphere: the squashed 642-node sphere of
//! `scripts/biconcave.rhai` (κ = 10 kT, area held at the sphere's, volume
//! pulled to 0.6 of it), run for 10⁴ sweeps at kT = 1 and then cooled to
//! kT = 0.02 over 5000 more, turns into an oblate disc with a concave centre
//! — a discocyte, not just a flattened sphere (35 s in release on the loaded
//! 2-core machine).
//!
//! At v = 0.6 the oblate (discocyte) branch is the lowest-energy axisymmetric
//! shape (Seifert, Berndl & Lipowsky, Phys. Rev. A 44, 1182 (1991): oblate
//! below v = 0.652, stomatocyte below 0.592), and its discocyte is concave at
//! the poles; a prolate or a plain oblate ellipsoid fails the test.

use flippy::analysis::shape::principal_axes;
use flippy::energy::{Constraint, Energy};
use flippy::geometry::Membrane;
use flippy::mc::{McParams, Updater};
use flippy::mesh::{icosphere, icosphere_radius_for_bond, Vec3};

use crate::common;
use common::run_sweeps;

/// Mean |height| along the symmetry axis of the nodes whose distance from the
/// axis lies in [lo, hi) × the largest such distance.
fn thickness(m: &Membrane, lo: f64, hi: f64) -> f64 {
    let ax = principal_axes(m);
    let (c, n) = (ax.centroid, ax.axes[0]);
    let cyl: Vec<(f64, f64)> = m
        .mesh()
        .positions()
        .iter()
        .map(|p| {
            let d = p - c;
            let h = d.dot(&n);
            ((d - n * h).norm(), h.abs())
        })
        .collect();
    let rho_max = cyl.iter().map(|x| x.0).fold(0.0, f64::max);
    let sel: Vec<f64> = cyl
        .iter()
        .filter(|(r, _)| *r >= lo * rho_max && *r < hi * rho_max)
        .map(|x| x.1)
        .collect();
    assert!(!sel.is_empty(), "no node at {lo}–{hi} of the radius");
    sel.iter().sum::<f64>() / sel.len() as f64
}

#[test]
fn a_deflated_sphere_turns_biconcave() {
    let mesh = icosphere(7, icosphere_radius_for_bond(7, 1.2)).unwrap();
    let mut m = Membrane::new(mesh);
    let (a0, v0) = (m.area(), m.volume());
    m.scale(Vec3::new(1.0, 1.0, 0.8));
    let energy = Energy {
        kappa: Some(10.0),
        area: Some(Constraint {
            k: 1000.0,
            target: a0,
        }),
        volume: Some(Constraint {
            k: 1000.0,
            target: 0.6 * v0,
        }),
        ..Energy::default()
    };
    let params = McParams {
        kt: 1.0,
        l_min: 1.0,
        l_max: 1.7,
        step: 1.0 / 8.0,
        seed: 42,
        ..McParams::default()
    };
    let mut mc = Updater::new(&m, energy, params).unwrap();
    run_sweeps(&mut mc, &mut m, 10_000);
    // Cool: kT 1 → 0.02 in steps.
    for kt in [0.5, 0.25, 0.1, 0.05, 0.02] {
        mc.set_kt(kt).unwrap();
        run_sweeps(&mut mc, &mut m, 1_000);
    }
    let ax = principal_axes(&m);
    let [l1, l2, l3] = ax.moments;
    let v = m.reduced_volume();
    let centre = thickness(&m, 0.0, 0.3);
    let rim = thickness(&m, 0.45, 0.8);
    println!(
        "v = {v:.3}, moments {l1:.3} {l2:.3} {l3:.3}, asphericity {:.3}; \
         half-thickness at the centre {centre:.3}, at 0.45–0.8 of the radius {rim:.3}",
        ax.asphericity()
    );
    assert!((v - 0.6).abs() < 0.03, "reduced volume {v}");
    // Oblate: two nearly equal large moments (a prolate shape has one large
    // and two small: λ2/λ3 well below 0.5), one small (the axis).
    assert!(
        l2 / l3 > 0.85,
        "not axisymmetric about the short axis: {l2} vs {l3}"
    );
    assert!(l1 / l3 < 0.4, "not a disc: moments {l1}, {l3}");
    // Concave centre: thinner at the axis than further out (an oblate
    // ellipsoid is thickest at the axis). Measured: 0.56 of the rim's
    // (λ2/λ3 = 0.96). The 162-node mesh resolves the dimple too coarsely to
    // tell reliably (0.84 and 0.95 in two cooling schedules), hence 642.
    assert!(
        centre < 0.8 * rim,
        "no concave centre: half-thickness {centre} at the axis, {rim} further out"
    );
}
