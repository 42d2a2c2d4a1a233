//! Tests of the ADE and bilayer-couple reference: `Δa` against the sphere and an
//! independent parallel-surface (Steiner) evaluation, `ᾱ = 0` against the bending-only
//! branches, the two discretisations against each other, the ADE ↔ bilayer-couple
//! correspondence, and the pear's approach to the two-sphere limit shape.

use super::continuation::l2_profile;
use super::model::Model;
use super::polygon::PolygonModel;
use super::tangent_angle::SineModel;
use super::*;
use std::f64::consts::PI;

const TA: Parametrization = Parametrization::TangentAngle;
const POLY: Parametrization = Parametrization::Polygon;

fn elastic(alpha: f64, delta_a0: f64) -> AreaDifference {
    AreaDifference::Elastic { alpha, delta_a0 }
}

fn couple(delta_a: f64) -> AreaDifference {
    AreaDifference::Couple { delta_a }
}

fn ade(v: f64, b: AdeBranch, t: AreaDifference) -> AdeShape {
    ade_reference(v, b, t).unwrap_or_else(|e| panic!("{b} at v = {v}, {t}: {e}"))
}

/// `M = ∮H dA` of the surface of revolution of a polyline contour, from Steiner's formula
/// for its parallel surfaces, `A(±ε) = A ± 2εM + O(ε²)`: the contour is offset by `±ε`
/// along its normal and the frustum areas are summed. Independent of the `ψ′r + sin ψ`
/// integrand the models use. The polyline's O(h²) error is removed by Richardson
/// extrapolation from the contour and every second point of it (the points are smooth in
/// their parameter).
fn steiner_delta_a(contour: &[[f64; 2]]) -> f64 {
    assert!(contour.len() % 2 == 1, "an even number of segments");
    let half: Vec<[f64; 2]> = contour.iter().step_by(2).copied().collect();
    (4.0 * steiner_polyline(contour) - steiner_polyline(&half)) / 3.0
}

fn steiner_polyline(contour: &[[f64; 2]]) -> f64 {
    let area_of = |pts: &[[f64; 2]]| -> f64 {
        pts.windows(2)
            .map(|w| PI * (w[0][0] + w[1][0]) * (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
            .sum()
    };
    let n = contour.len();
    let offset = |eps: f64| -> Vec<[f64; 2]> {
        (0..n)
            .map(|i| {
                let (a, b) = (contour[i.saturating_sub(1)], contour[(i + 1).min(n - 1)]);
                let (tr, tz) = (b[0] - a[0], b[1] - a[1]);
                let l = tr.hypot(tz);
                // Outward normal of a contour running north to south: (−t_z, t_r)/|t|.
                [contour[i][0] - eps * tz / l, contour[i][1] + eps * tr / l]
            })
            .collect()
    };
    let eps = 1e-4;
    let m = (area_of(&offset(eps)) - area_of(&offset(-eps))) / (4.0 * eps);
    let a = area_of(contour);
    m / (4.0 * PI * (a / (4.0 * PI)).sqrt())
}

#[test]
fn the_sphere_has_unit_area_difference() {
    let sine = SineModel::with_map(16, true, super::arc_map::ArcMap::identity());
    let ev = sine.eval(&sine.project(&|s| PI * s), false).unwrap();
    assert!(
        (ev.delta_a - 1.0).abs() < 1e-13,
        "sine model: Δa = {}",
        ev.delta_a
    );
    let poly = PolygonModel::new(400, false);
    let ev = poly.eval(&poly.project(&|s| PI * s), false).unwrap();
    // O(h²) at N = 400.
    assert!(
        (ev.delta_a - 1.0).abs() < 1e-4,
        "polygon: Δa = {}",
        ev.delta_a
    );
    let s = ade(1.0, AdeBranch::Prolate, elastic(2.0, 1.1));
    assert!((s.delta_a - 1.0).abs() < 1e-13);
    assert!((s.reduced_energy - (1.0 + PI * 2.0 * 0.01)).abs() < 1e-12);
    assert!(ade_reference(1.0, AdeBranch::Prolate, couple(1.05)).is_err());
}

#[test]
fn delta_a_agrees_with_the_parallel_surface() {
    // An l = 2 deformation, a solved dumbbell-like prolate and a solved pear.
    let sine = SineModel::with_map(24, true, super::arc_map::ArcMap::identity());
    let x = sine.project(&l2_profile(0.3));
    let da = sine.eval(&x, false).unwrap().delta_a;
    let st = steiner_delta_a(&sine.contour(&x));
    assert!((da - st).abs() < 1e-5, "l = 2: Δa = {da}, Steiner {st}");
    for s in [
        ade(0.9, AdeBranch::Prolate, couple(1.13)),
        ade(0.9, AdeBranch::Pear, elastic(4.0, 1.3)),
    ] {
        let st = steiner_delta_a(&s.contour);
        assert!(
            (s.delta_a - st).abs() < 1e-5,
            "{}: Δa = {}, Steiner {st}",
            s.branch,
            s.delta_a
        );
    }
}

#[test]
fn zero_alpha_is_the_bending_model() {
    for v in [0.9, 0.8] {
        for (b, base) in [
            (AdeBranch::Prolate, Branch::Prolate),
            (AdeBranch::Oblate, Branch::Oblate),
        ] {
            let plain = axisymmetric_reference(v, base).unwrap();
            let s = ade(v, b, elastic(0.0, 1.3));
            assert!(
                (s.reduced_energy - plain.reduced_energy).abs() < 1e-10,
                "{b} at v = {v}: {} vs {}",
                s.reduced_energy,
                plain.reduced_energy
            );
            assert!((s.delta_a - plain.delta_a).abs() < 1e-8);
            // The BC at the bending minimum's own Δa is the same shape.
            let c = ade(v, b, couple(plain.delta_a));
            assert!((c.reduced_energy - plain.reduced_energy).abs() < 1e-9);
        }
    }
    assert!(ade_reference(0.9, AdeBranch::Pear, elastic(0.0, 1.3)).is_err());
}

#[test]
fn the_two_discretisations_agree() {
    let cases = [
        (0.9, AdeBranch::Prolate, elastic(2.0, 1.2)),
        (0.9, AdeBranch::Oblate, elastic(4.0, 1.0)),
        (0.9, AdeBranch::Prolate, couple(1.15)),
        (0.9, AdeBranch::Pear, couple(1.15)),
        (0.9, AdeBranch::Pear, elastic(4.0, 1.3)),
    ];
    for (v, b, t) in cases {
        let s = ade_reference_with(v, b, t, 48, TA).unwrap();
        let p = ade_reference_with(v, b, t, 400, POLY).unwrap();
        eprintln!(
            "{b} v = {v} {t}: e {:.9} / {:.9}, Δa {:.9} / {:.9}",
            s.reduced_energy, p.reduced_energy, s.delta_a, p.delta_a
        );
        assert!(
            (s.reduced_energy - p.reduced_energy).abs() < 5e-6,
            "{b} at v = {v}, {t}: tangent angle {} vs polygon {}",
            s.reduced_energy,
            p.reduced_energy
        );
        assert!((s.delta_a - p.delta_a).abs() < 1e-6);
    }
}

#[test]
fn an_ade_minimum_is_the_bilayer_couple_at_its_own_area_difference() {
    // Miao et al. 1994: the ADE shapes are the BC shapes, Δa₀ = Δa + e_b′(Δa)/(2πᾱ).
    for (v, b, t) in [
        (0.9, AdeBranch::Prolate, elastic(2.0, 1.2)),
        (0.9, AdeBranch::Pear, elastic(4.0, 1.3)),
    ] {
        let s = ade(v, b, t);
        let c = ade(v, b, couple(s.delta_a));
        assert!(
            (c.bending_energy - s.bending_energy).abs() < 1e-8,
            "{b} at v = {v}: ADE bending {} vs BC {}",
            s.bending_energy,
            c.bending_energy
        );
        if b != AdeBranch::Pear {
            // The prolate's Δa sits within 2e-5 of the bending minimum's, where the BC
            // energy turns steeply: no finite difference of the slope there.
            continue;
        }
        // And the slope of the BC energy is the ADE force 2πᾱ(Δa₀ − Δa).
        let h = 1e-4;
        let slope = (ade(v, b, couple(s.delta_a + h)).bending_energy
            - ade(v, b, couple(s.delta_a - h)).bending_energy)
            / (2.0 * h);
        let AreaDifference::Elastic { alpha, delta_a0 } = t else {
            unreachable!()
        };
        let force = 2.0 * PI * alpha * (delta_a0 - s.delta_a);
        assert!(
            (slope - force).abs() < 1e-4 * force.abs(),
            "{b} at v = {v}: e_b′ = {slope} vs 2πᾱ(Δa₀ − Δa) = {force}"
        );
    }
}

#[test]
fn the_pear_approaches_the_two_sphere_limit_shape() {
    // Seifert, Berndl & Lipowsky 1991: the pear's neck closes at the limit shape L^pear,
    // two spheres with R₁² + R₂² = 1, R₁³ + R₂³ = v: e = 2, Δa = R₁ + R₂.
    let v = 0.9;
    let limit = limit_delta_a(v);
    assert!((limit.powi(3) - 3.0 * limit + 2.0 * v).abs() < 1e-12);
    let mut last = 0.0;
    for gap in [0.03, 0.01, 0.004] {
        let s = ade(v, AdeBranch::Pear, couple(limit - gap));
        // Neck: the narrowest radius between the two bulbs.
        let c = &s.contour;
        let k_max = (0..c.len() / 2)
            .max_by(|&a, &b| c[a][0].total_cmp(&c[b][0]))
            .unwrap();
        let neck = c[k_max..]
            .iter()
            .take_while(|p| p[1] > c[c.len() - 1][1] * 0.5)
            .fold(f64::INFINITY, |a, p| a.min(p[0]));
        eprintln!(
            "Δa_L − {gap}: e = {:.6}, neck radius {neck:.4}",
            s.reduced_energy
        );
        assert!(s.reduced_energy > last && s.reduced_energy < 2.0);
        // e → 2 linearly in the gap (slope ≈ 3.5 here).
        assert!(
            2.0 - s.reduced_energy < 5.0 * gap,
            "e = {}",
            s.reduced_energy
        );
        last = s.reduced_energy;
    }
}
