//! The global energy terms against values worked out by hand on a regular
//! icosahedron (every node alike, so its area, volume and Meyer bending
//! energy have closed forms): the area and volume constraints k (X − t)²/t,
//! the tension σA and the pressure term −ΔpV, each alone and together, from
//! Rust (`Energy::total`) and from a script (`mc.energy`); and a vesicle
//! under a pressure difference inflates for Δp > 0 and deflates for Δp < 0.

use flippy::energy::{Constraint, Energy};
use flippy::geometry::Membrane;
use flippy::mc::{McParams, Updater};
use flippy::mesh::{icosphere, icosphere_radius_for_bond};
use flippy::script::{RunOptions, ScriptHost};
use rhai::Scope;
use std::f64::consts::PI;

use crate::common;
use common::run_sweeps;

/// Circumradius, edge, area, volume and Meyer bending energy Σ ½A_i|K_i|²
/// of the regular icosahedron with edge `a`.
///
/// Area 5√3 a², volume 5(3 + √5) a³/12. Each node's mixed (here Voronoi)
/// area is A/12, and its cotangent curvature vector is
/// K_i = (1/2A_i) Σ_j (cot α + cot β)(x_i − x_j) with every cot = 1/√3; its
/// five neighbours sit at angle arccos(1/√5) from it as seen from the centre,
/// so Σ_j (x_i − x_j) = 5(1 − 1/√5) x_i.
fn icosahedron(a: f64) -> (f64, f64, f64, f64) {
    let r = a * (2.0 * PI / 5.0).sin();
    let area = 5.0 * 3f64.sqrt() * a * a;
    let volume = 5.0 * (3.0 + 5f64.sqrt()) * a.powi(3) / 12.0;
    let ai = area / 12.0;
    let k = (1.0 / (2.0 * ai)) * (2.0 / 3f64.sqrt()) * 5.0 * (1.0 - 1.0 / 5f64.sqrt()) * r;
    let bending = 12.0 * 0.5 * ai * k * k;
    (r, area, volume, bending)
}

fn rel(a: f64, b: f64) -> f64 {
    ((a - b) / b).abs()
}

#[test]
fn global_terms_match_the_icosahedron_by_hand() {
    let edge = 1.2;
    let (r, area, volume, bending) = icosahedron(edge);
    // The mesh's own circumradius for this edge.
    let m = Membrane::new(icosphere(0, icosphere_radius_for_bond(0, edge)).unwrap());
    assert_eq!(m.n_nodes(), 12);
    assert!(rel(icosphere_radius_for_bond(0, edge), r) < 1e-12);
    assert!(rel(m.area(), area) < 1e-12, "area {} vs {area}", m.area());
    assert!(
        rel(m.volume(), volume) < 1e-12,
        "volume {} vs {volume}",
        m.volume()
    );
    let (ka, ta, kv, tv, sigma, dp, kappa) = (3.0, 0.9 * area, 2.0, 1.1 * volume, 0.4, 0.25, 7.0);
    let terms = [
        (
            "area constraint",
            Energy {
                area: Some(Constraint { k: ka, target: ta }),
                ..Energy::default()
            },
            ka * (area - ta).powi(2) / ta,
        ),
        (
            "volume constraint",
            Energy {
                volume: Some(Constraint { k: kv, target: tv }),
                ..Energy::default()
            },
            kv * (volume - tv).powi(2) / tv,
        ),
        (
            "tension",
            Energy {
                tension: Some(sigma),
                ..Energy::default()
            },
            sigma * area,
        ),
        (
            "pressure",
            Energy {
                pressure: Some(dp),
                ..Energy::default()
            },
            -dp * volume,
        ),
        (
            "helfrich",
            Energy {
                kappa: Some(kappa),
                ..Energy::default()
            },
            kappa * bending,
        ),
    ];
    let mut all = Energy::default();
    let mut sum = 0.0;
    for (name, e, hand) in terms {
        let got = e.total(&m);
        println!("{name}: {got} (by hand {hand})");
        assert!(rel(got, hand) < 1e-12, "{name}: {got}, by hand {hand}");
        all = all.combine(e).unwrap();
        sum += hand;
    }
    let got = all.total(&m);
    assert!(rel(got, sum) < 1e-12, "all terms: {got}, by hand {sum}");
    // The same scene from a script: mc.energy is the hand value too.
    let host = ScriptHost::new(RunOptions {
        quiet: true,
        ..RunOptions::default()
    });
    let src = format!(
        "let m = icosphere(0, icosphere_radius(0, {edge}));\n\
         let e = helfrich(#{{ kappa: {kappa} }}) + area_constraint(#{{ k: {ka}, target: {ta} }})\n\
             + volume_constraint(#{{ k: {kv}, target: {tv} }}) + tension(#{{ sigma: {sigma} }})\n\
             + pressure(#{{ dp: {dp} }});\n\
         let mc = metropolis(m, e, #{{ l_min: 1.0, l_max: 1.7 }});\n\
         let energy = mc.energy;\n"
    );
    let mut scope = Scope::new();
    host.run_source("<test>", &src, &mut scope)
        .unwrap_or_else(|e| panic!("{e}"));
    let script = scope.get_value::<f64>("energy").unwrap();
    println!("mc.energy = {script} (by hand {sum})");
    assert!(
        rel(script, sum) < 1e-12,
        "mc.energy {script}, by hand {sum}"
    );
}

/// A 162-node vesicle (κ = 10, no area or volume constraint, bonds in
/// [1, 1.7] starting at 1.2) under −ΔpV for 1000 sweeps: Δp = +0.5 kT per unit
/// volume inflates it against the bond window (measured V/V₀ = 1.14, asserted
/// above 1.1), Δp = −0.5 deflates it against the bending energy (0.95,
/// asserted below 0.97). A sign error in the term or in its ΔE reverses both.
#[test]
fn a_vesicle_inflates_for_positive_pressure() {
    const SWEEPS: usize = 1000;
    const UP: f64 = 1.1;
    const DOWN: f64 = 0.97;
    let mesh = icosphere(3, icosphere_radius_for_bond(3, 1.2)).unwrap();
    let mut ratios = Vec::new();
    for dp in [0.5, -0.5] {
        let mut m = Membrane::new(mesh.clone());
        let v0 = m.volume();
        let energy = Energy {
            kappa: Some(10.0),
            pressure: Some(dp),
            ..Energy::default()
        };
        let params = McParams {
            l_min: 1.0,
            l_max: 1.7,
            step: 0.1,
            seed: 7,
            ..McParams::default()
        };
        let mut mc = Updater::new(&m, energy, params).unwrap();
        run_sweeps(&mut mc, &mut m, SWEEPS);
        let ratio = m.volume() / v0;
        println!("Δp = {dp}: V/V0 = {ratio:.3} after {SWEEPS} sweeps");
        ratios.push(ratio);
    }
    assert!(ratios[0] > UP, "Δp = +0.5: volume ratio {}", ratios[0]);
    assert!(ratios[1] < DOWN, "Δp = −0.5: volume ratio {}", ratios[1]);
}
