//! Tests of the axisymmetric reference against analytic limits, the literature and the
//! other discretisation.

use super::arc_map::ArcMap;
use super::continuation::{cup_profile, l2_profile};
use super::model::Model;
use super::polygon::PolygonModel;
use super::tangent_angle::SineModel;
use super::*;
use crate::spheroid::{spheroid_area, spheroid_bending_energy, spheroid_volume};
use std::f64::consts::PI;

const TA: Parametrization = Parametrization::TangentAngle;
const POLY: Parametrization = Parametrization::Polygon;

fn energy(v: f64, b: Branch, res: usize, p: Parametrization) -> f64 {
    axisymmetric_reference_with(v, b, res, p)
        .unwrap_or_else(|e| panic!("{b} at v = {v}: {e}"))
        .reduced_energy
}

fn check_gradients(m: &dyn Model, x: &[f64]) {
    let ev = m.eval(x, true).unwrap();
    let h = 1e-6;
    for k in 0..x.len() {
        let mut xp = x.to_vec();
        xp[k] += h;
        let ep = m.eval(&xp, false).unwrap();
        xp[k] -= 2.0 * h;
        let em = m.eval(&xp, false).unwrap();
        let fd = [ep.e - em.e, ep.v - em.v, ep.closure - em.closure].map(|d| d / (2.0 * h));
        let an = [ev.grad_e[k], ev.grad_v[k], ev.grad_closure[k]];
        for q in 0..3 {
            assert!(
                (fd[q] - an[q]).abs() < 1e-6 * (1.0 + an[q].abs()),
                "variable {k}, quantity {q}: finite difference {} vs analytic {}",
                fd[q],
                an[q]
            );
        }
    }
}

#[test]
fn analytic_gradients_match_finite_differences() {
    let cup = cup_profile(0.62, 0.08);
    let l2 = l2_profile(0.3);
    let sine = SineModel::with_map(12, false, ArcMap::identity());
    check_gradients(&sine, &sine.project(&cup));
    let mapped = SineModel::with_map(12, false, ArcMap::for_neck(0.6, 0.03));
    check_gradients(&mapped, &mapped.project(&cup));
    let sine_sym = SineModel::with_map(12, true, ArcMap::identity());
    check_gradients(&sine_sym, &sine_sym.project(&l2));
    let poly = PolygonModel::new(40, false);
    check_gradients(&poly, &poly.project(&cup));
    let poly_sym = PolygonModel::new(40, true);
    check_gradients(&poly_sym, &poly_sym.project(&l2));
}

#[test]
fn arc_map_is_a_smooth_bijection() {
    let map = ArcMap::for_neck(0.6, 0.02);
    assert!((map.arc(1.0) - 1.0).abs() < 1e-12);
    assert!((map.arc(map.tc) - 0.6).abs() < 1e-9, "neck maps to t_c");
    for i in 0..=100 {
        let s = i as f64 / 100.0;
        assert!((map.arc(map.inverse(s)) - s).abs() < 1e-10);
    }
    // The neck gets many times more parameter range than the far field.
    assert!(map.sigma(0.0) / map.sigma(map.tc) > 10.0);
}

#[test]
fn near_the_sphere_all_branches_give_unit_energy() {
    for b in [Branch::Prolate, Branch::Oblate] {
        let sphere = axisymmetric_reference(1.0, b).unwrap();
        assert!((sphere.reduced_energy - 1.0).abs() < 1e-12);
        // Quasi-spherical l = 2 theory: e − 1 = 2 (1 − v) to leading order.
        let v = 0.9999;
        let e = axisymmetric_reference(v, b).unwrap().reduced_energy;
        assert!((e - 1.0).abs() < 1e-3, "{b}: e = {e}");
        let slope = (e - 1.0) / (1.0 - v);
        assert!((slope - 2.0).abs() < 0.01, "{b}: (e − 1)/(1 − v) = {slope}");
    }
}

#[test]
fn minima_lie_just_below_spheroids_of_the_same_reduced_volume() {
    // A spheroid is one admissible contour, so it bounds the minimum from above; near
    // the sphere it is almost optimal.
    for (c, b) in [(1.3, Branch::Prolate), (0.75, Branch::Oblate)] {
        let v = 6.0 * PI.sqrt() * spheroid_volume(1.0, c) / spheroid_area(1.0, c).powf(1.5);
        let bound = spheroid_bending_energy(1.0, c) / (8.0 * PI);
        let e = axisymmetric_reference(v, b).unwrap().reduced_energy;
        assert!(
            e < bound && e > 1.0 + 0.95 * (bound - 1.0),
            "{b}: {e} vs {bound}"
        );
    }
}

/// Reduced volume v = 6√π V / A^{3/2} of the spheroid with semi-axes 1, 1, c.
fn spheroid_v(c: f64) -> f64 {
    6.0 * PI.sqrt() * spheroid_volume(1.0, c) / spheroid_area(1.0, c).powf(1.5)
}

/// Reduced bending energy e = E/(8πκ) of the spheroid of reduced volume `v`
/// (prolate c > 1 or oblate c < 1), found by bisection in c.
fn spheroid_energy_at(v: f64, prolate: bool) -> f64 {
    let (mut lo, mut hi) = if prolate { (1.0, 20.0) } else { (0.02, 1.0) };
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        // v falls away from 1 on both sides of the sphere.
        let mid_is_rounder = spheroid_v(mid) > v;
        if mid_is_rounder == prolate {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let c = 0.5 * (lo + hi);
    assert!((spheroid_v(c) - v).abs() < 1e-12, "spheroid at v = {v}");
    spheroid_bending_energy(1.0, c) / (8.0 * PI)
}

/// The recorded values (1.38744043 prolate at v = 0.8, 1.95568027 oblate at
/// v = 0.6) are this solver's own output, kept to 1e-7 so that a change of
/// the solver shows. Seifert, Berndl & Lipowsky, Phys. Rev. A 44, 1182 (1991)
/// give these energies as curves, not as numbers, so the
/// checks against something independent of the solver are: the other
/// parametrization (a polygon, a different discretisation and optimiser)
/// to 1e-5; the exact bounds 1 < e (Willmore: the sphere is the only minimum
/// of ∫H² dA) and e < the spheroid of the same reduced volume (an admissible
/// contour, its energy from a 1-D quadrature of the analytic surface: 1.505
/// and 3.117 here); and the branch crossings of the same paper (tests below).
#[test]
fn parametrizations_agree_and_match_the_recorded_values() {
    for (v, b, recorded) in [
        (0.8, Branch::Prolate, 1.387_440_43),
        (0.6, Branch::Oblate, 1.955_680_27),
    ] {
        let spectral = energy(v, b, TA.default_resolution(), TA);
        let polygon = energy(v, b, POLY.default_resolution(), POLY);
        assert!(
            (spectral - polygon).abs() < 1e-5 * spectral,
            "{b} at v = {v}: {spectral} vs {polygon}"
        );
        let bound = spheroid_energy_at(v, b == Branch::Prolate);
        assert!(
            1.0 < spectral && spectral < bound,
            "{b} at v = {v}: e = {spectral}, spheroid {bound}"
        );
        assert!((spectral - recorded).abs() < 1e-7, "{b}: {spectral}");
    }
}

#[test]
fn energy_converges_as_resolution_doubles() {
    // Polygon: fourth order after Richardson extrapolation.
    let p: Vec<f64> = [50, 100, 200]
        .iter()
        .map(|&n| energy(0.6, Branch::Oblate, n, POLY))
        .collect();
    let (d1, d2) = ((p[1] - p[0]).abs(), (p[2] - p[1]).abs());
    assert!(d2 < d1 / 8.0, "polygon differences {d1:e}, {d2:e}");
    // Sine series: spectral, also through a stomatocyte's neck.
    let s: Vec<f64> = [12, 24, 48]
        .iter()
        .map(|&k| energy(0.4, Branch::Stomatocyte, k, TA))
        .collect();
    let (d1, d2) = ((s[1] - s[0]).abs(), (s[2] - s[1]).abs());
    assert!(
        d2 < d1 / 10.0 && d2 < 1e-5,
        "sine differences {d1:e}, {d2:e}"
    );
}

#[test]
fn prolate_and_oblate_energies_cross_near_0_652() {
    // Independent value: Seifert, Berndl & Lipowsky, Phys. Rev. A 44, 1182 (1991),
    // v ≈ 0.652 for the prolate/oblate transition of the spontaneous-curvature
    // model at c0 = 0 (tolerance 0.005); this solver gives 0.65108.
    let v = branch_crossing(Branch::Prolate, Branch::Oblate, 0.62, 0.68, 16).unwrap();
    assert!((v - 0.652).abs() < 0.005, "crossing at {v}");
    assert!((v - 0.651_08).abs() < 1e-4, "crossing moved to {v}");
    // Above the crossing prolates win, below it discocytes.
    assert!(energy(0.7, Branch::Prolate, 16, TA) < energy(0.7, Branch::Oblate, 16, TA));
    assert!(energy(0.6, Branch::Oblate, 16, TA) < energy(0.6, Branch::Prolate, 16, TA));
}

#[test]
fn stomatocyte_and_oblate_energies_cross_near_0_592() {
    // Independent value: Seifert, Berndl & Lipowsky, Phys. Rev. A 44, 1182 (1991),
    // v ≈ 0.59 for the oblate/stomatocyte transition (quoted as 0.591–0.592;
    // tolerance 0.005 covers both); this solver gives 0.59118.
    let v = branch_crossing(Branch::Stomatocyte, Branch::Oblate, 0.56, 0.62, 32).unwrap();
    assert!((v - 0.592).abs() < 0.005, "crossing at {v}");
    assert!((v - 0.591_18).abs() < 1e-4, "crossing moved to {v}");
}

#[test]
fn stomatocyte_energy_rises_towards_two_as_the_volume_shrinks() {
    // Limit v → 0: two nested spheres of opposite orientation, 8π each; the finite neck
    // keeps e below 2.
    let vs = [0.65, 0.5, 0.4, 0.3, 0.2];
    let shapes = branch_curve(Branch::Stomatocyte, &vs).unwrap();
    for w in shapes.windows(2) {
        assert!(w[1].reduced_energy > w[0].reduced_energy);
    }
    let last = shapes.last().unwrap().reduced_energy;
    assert!(last < 2.0 && last > 1.99, "e(0.2) = {last}");
}

#[test]
fn branches_end_with_a_clear_error() {
    let err = axisymmetric_reference(0.45, Branch::Oblate)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("oblate") && err.contains("intersects itself"),
        "{err}"
    );
    let err = axisymmetric_reference(0.7, Branch::Stomatocyte)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("stomatocyte") && err.contains("past v = 0.66"),
        "{err}"
    );
    for v in [0.0, -0.1, 1.01, f64::NAN] {
        let err = axisymmetric_reference(v, Branch::Prolate)
            .unwrap_err()
            .to_string();
        assert!(err.contains("(0, 1]"), "{err}");
    }
    let err = "discocyte".parse::<Branch>().unwrap_err().to_string();
    assert!(err.contains("prolate, oblate, stomatocyte"), "{err}");
    assert_eq!("Stomatocyte".parse::<Branch>(), Ok(Branch::Stomatocyte));
    assert_eq!("polygon".parse::<Parametrization>(), Ok(POLY));
    for p in [TA, POLY] {
        assert_eq!(p.name().parse::<Parametrization>(), Ok(p));
    }
    let err = "spline".parse::<Parametrization>().unwrap_err().to_string();
    assert_eq!(
        err,
        "unknown contour parametrization 'spline' (valid: tangent-angle, polygon)"
    );
    let err = axisymmetric_reference_with(0.6, Branch::Oblate, 7, TA)
        .unwrap_err()
        .to_string();
    assert_eq!(
        err,
        "tangent-angle resolution must be at least 8 sine modes, got 7"
    );
    let err = axisymmetric_reference_with(0.6, Branch::Oblate, 15, POLY)
        .unwrap_err()
        .to_string();
    assert_eq!(
        err,
        "polygon resolution must be at least 16 segments, got 15"
    );
}

#[test]
fn contour_is_closed_and_carries_the_reported_area_and_volume() {
    for (v, b) in [(0.6, Branch::Oblate), (0.5, Branch::Stomatocyte)] {
        for p in [TA, POLY] {
            let s = axisymmetric_reference_with(v, b, p.default_resolution(), p).unwrap();
            let c = &s.contour;
            assert!(c[0][0].abs() < 1e-12 && c[c.len() - 1][0].abs() < 1e-9);
            assert!(c.iter().all(|p| p[0] >= -1e-12));
            assert!((s.area - 4.0 * PI).abs() < 1e-9);
            assert!((s.volume - v * 4.0 * PI / 3.0).abs() < 1e-9);
            // The drawn polygon of revolution reproduces both to drawing accuracy.
            let (mut a, mut vol) = (0.0, 0.0);
            for w in c.windows(2) {
                let ([r0, z0], [r1, z1]) = (w[0], w[1]);
                a += PI * (r0 + r1) * (r1 - r0).hypot(z1 - z0);
                vol += PI * (z0 - z1) * (r0 * r0 + r0 * r1 + r1 * r1) / 3.0;
            }
            assert!((a / s.area - 1.0).abs() < 1e-3, "{b} {p:?}: area {a}");
            assert!(
                (vol / s.volume - 1.0).abs() < 2e-3,
                "{b} {p:?}: volume {vol}"
            );
        }
    }
}
