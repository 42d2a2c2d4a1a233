//! Monte Carlo against the axisymmetric ADE reference: vesicles with bending, area and
//! volume constraints and area-difference elasticity, started on the reference contour and
//! relaxed at kT = 0, end within 2 % of the reference energy (issue 18's acceptance).
//!
//! Long (minutes per point at 2562 nodes), so ignored:
//! `nice -n 10 cargo test --release -p flippy-experiments --test ade_relax -- --ignored --nocapture`
//! (`ADE_MC_NTRIANG=7` runs 642 nodes). Figures in docs/ade.md.

use flippy_analysis::axisymmetric::{ade_reference, AdeBranch, AreaDifference};
use flippy_core::energy::{
    bending_energy, reduced_area_difference, Ade, AdeTarget, BendingScheme, Constraint, Energy,
};
use flippy_core::geometry::mean_curvature::integrated_mean_curvature;
use flippy_core::mc::{relax, McParams, Updater};
use flippy_core::mesh::icosphere_radius_for_bond;
use flippy_experiments::chart::{map_onto_contour, vesicle_relax_options};
use std::f64::consts::PI;

const KAPPA: f64 = 10.0;
const K_CONSTRAINT: f64 = 1000.0;

/// Relaxes one point and returns (MC e, reference e, MC Δa, reference Δa).
fn relaxed(n: usize, v: f64, branch: AdeBranch, alpha: f64, delta_a0: f64) -> (f64, f64, f64, f64) {
    let term = AreaDifference::Elastic { alpha, delta_a0 };
    let shape = ade_reference(v, branch, term).expect("reference");
    let r0 = icosphere_radius_for_bond(n, 1.2);
    let area = 4.0 * PI * r0 * r0;
    let volume = v * 4.0 * PI * r0.powi(3) / 3.0;
    let mut m = map_onto_contour(n, &shape.contour, area).expect("mapped mesh");
    let energy = Energy {
        area: Some(Constraint {
            k: K_CONSTRAINT,
            target: area,
        }),
        volume: Some(Constraint {
            k: K_CONSTRAINT,
            target: volume,
        }),
        kappa: Some(KAPPA),
        scheme: BendingScheme::Meyer,
        ade: Some(Ade {
            kappa: KAPPA,
            alpha,
            target: AdeTarget::DeltaA0(delta_a0),
            area: Some(area),
        }),
        ..Energy::default()
    };
    let params = McParams {
        kt: 1.0,
        l_min: 1.0,
        l_max: 1.7,
        step: 1.0 / 8.0,
        seed: 18,
        ..McParams::default()
    };
    let mut mc = Updater::new(&m, energy, params).expect("updater");
    let mut o = vesicle_relax_options();
    if let Ok(s) = std::env::var("ADE_MC_MAX_SWEEPS") {
        o.max_sweeps = s.parse().expect("ADE_MC_MAX_SWEEPS");
    }
    let rep = relax(&mut mc, &mut m, &o).expect("relaxation");
    let e8 = 8.0 * PI * KAPPA;
    let e = (KAPPA * bending_energy(&m, BendingScheme::Meyer) + mc.energy.ade_energy(&m)) / e8;
    let da = reduced_area_difference(integrated_mean_curvature(m.mesh()), m.area());
    eprintln!(
        "{} nodes, v = {v} ({branch}, ᾱ = {alpha}, Δa₀ = {delta_a0}): MC e = {e:.5}, Δa = {da:.5}, \
         v = {:.5}; reference e = {:.5}, Δa = {:.5}; error {:+.3} %; {} sweeps{} in {:.0} s",
        m.n_nodes(),
        m.reduced_volume(),
        shape.reduced_energy,
        shape.delta_a,
        100.0 * (e / shape.reduced_energy - 1.0),
        rep.anneal_sweeps + rep.descent_sweeps,
        if rep.converged { "" } else { " (cap)" },
        rep.seconds
    );
    (e, shape.reduced_energy, da, shape.delta_a)
}

#[test]
#[ignore]
fn relaxed_ade_vesicles_match_the_axisymmetric_reference() {
    let n: usize =
        std::env::var("ADE_MC_NTRIANG").map_or(15, |s| s.parse().expect("ADE_MC_NTRIANG"));
    let points = [
        (0.9, AdeBranch::Prolate, 2.0, 1.2),
        (0.9, AdeBranch::Oblate, 4.0, 1.0),
        (0.8, AdeBranch::Pear, 4.0, 1.3),
    ];
    let only: Option<usize> = std::env::var("ADE_MC_POINT")
        .ok()
        .map(|s| s.parse().expect("ADE_MC_POINT"));
    let mut worst = 0.0_f64;
    for (k, &(v, b, alpha, da0)) in points.iter().enumerate() {
        if only.is_some_and(|o| o != k) {
            continue;
        }
        let (e, e_ref, _, _) = relaxed(n, v, b, alpha, da0);
        worst = worst.max((e / e_ref - 1.0).abs());
    }
    assert!(
        worst < 0.02,
        "largest relative deviation {:.3} % (tolerance 2 %)",
        100.0 * worst
    );
}
