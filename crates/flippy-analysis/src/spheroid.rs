//! Exact reference values for spheroids `x = y = a`, `z = c` (axis of revolution along z).
//!
//! Owns the unit Helfrich bending energy `W = ½∮(2H)² dA` (c0 = 0, so a sphere gives 8π),
//! the area and the volume of a spheroid. The surface is a surface of revolution of the
//! meridian `r(θ) = a sin θ`, `z(θ) = c cos θ`, so every surface integral reduces to a
//! 1-D integral over the polar parameter θ ∈ [0, π]. Its integrand is analytic, so composite
//! Gauss–Legendre quadrature with panel doubling converges to round-off; the doubling only
//! matters for extreme aspect ratios, where the curvature concentrates near the poles or
//! the rim.
//!
//! The Gauss–Legendre rule lives here as well and is shared with the other reference
//! solutions in this folder.

use std::f64::consts::PI;

/// Gauss–Legendre nodes and weights on `[-1, 1]` with `n ≥ 1` points.
///
/// Exact for polynomials of degree `2n − 1`. Nodes are found by Newton's method on the
/// Legendre recurrence from the Chebyshev-like first guess, which converges in a few
/// steps for every `n` used here (up to a few thousand).
pub fn gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    assert!(n >= 1, "Gauss-Legendre rule needs at least one node");
    let mut x = vec![0.0; n];
    let mut w = vec![0.0; n];
    let nf = n as f64;
    // The rule is symmetric: compute the non-negative half and mirror it.
    for i in 0..n.div_ceil(2) {
        let mut t = (PI * (i as f64 + 0.75) / (nf + 0.5)).cos();
        let mut dp = 1.0;
        for _ in 0..100 {
            let (p, d) = legendre_and_derivative(n, t);
            dp = d;
            let dt = p / d;
            t -= dt;
            if dt.abs() < 1e-16 {
                break;
            }
        }
        let (_, d) = legendre_and_derivative(n, t);
        if d.is_finite() {
            dp = d;
        }
        let wi = 2.0 / ((1.0 - t * t) * dp * dp);
        x[i] = -t;
        x[n - 1 - i] = t;
        w[i] = wi;
        w[n - 1 - i] = wi;
    }
    if !n.is_multiple_of(2) {
        x[n / 2] = 0.0;
    }
    (x, w)
}

/// `(P_n(t), P_n'(t))` by the three-term recurrence.
fn legendre_and_derivative(n: usize, t: f64) -> (f64, f64) {
    let (mut p0, mut p1) = (1.0, t);
    if n == 0 {
        return (1.0, 0.0);
    }
    for k in 2..=n {
        let kf = k as f64;
        let p2 = ((2.0 * kf - 1.0) * t * p1 - (kf - 1.0) * p0) / kf;
        p0 = p1;
        p1 = p2;
    }
    let nf = n as f64;
    (p1, nf * (t * p1 - p0) / (t * t - 1.0))
}

/// Integrates `f` over `[lo, hi]` with composite 16-point Gauss–Legendre, doubling the panel
/// count until two successive results agree to a relative `1e-14`.
fn integrate(f: impl Fn(f64) -> f64, lo: f64, hi: f64) -> f64 {
    let (x, w) = gauss_legendre(16);
    let rule = |panels: usize| -> f64 {
        let h = (hi - lo) / panels as f64;
        let mut sum = 0.0;
        for p in 0..panels {
            let mid = lo + (p as f64 + 0.5) * h;
            for (xi, wi) in x.iter().zip(&w) {
                sum += wi * f(mid + 0.5 * h * xi);
            }
        }
        0.5 * h * sum
    };
    let mut panels = 4;
    let mut prev = rule(panels);
    while panels < 1 << 14 {
        panels *= 2;
        let next = rule(panels);
        if (next - prev).abs() <= 1e-14 * next.abs() {
            return next;
        }
        prev = next;
    }
    prev
}

/// Speed `|d(r, z)/dθ|` of the meridian `(a sin θ, c cos θ)`.
fn meridian_speed(a: f64, c: f64, theta: f64) -> f64 {
    (a * a * theta.cos().powi(2) + c * c * theta.sin().powi(2)).sqrt()
}

fn check_semi_axes(a: f64, c: f64) {
    assert!(
        a > 0.0 && c > 0.0 && a.is_finite() && c.is_finite(),
        "spheroid semi-axes must be positive and finite (a = {a}, c = {c})"
    );
}

/// Unit bending energy `½∮(2H)² dA` of the spheroid with equatorial semi-axis `a` and polar
/// semi-axis `c` (`8π` for a sphere, independent of size).
///
/// With meridian speed `S(θ)`, the principal curvatures are `c₁ = ac/S³` (meridional) and
/// `c₂ = c/(aS)` (parallels), and `dA = 2π a sin θ S dθ`.
///
/// # Panics
/// If `a` or `c` is not positive and finite.
pub fn spheroid_bending_energy(a: f64, c: f64) -> f64 {
    check_semi_axes(a, c);
    integrate(
        |theta| {
            let s = meridian_speed(a, c, theta);
            let two_h = a * c / (s * s * s) + c / (a * s);
            PI * two_h * two_h * a * theta.sin() * s
        },
        0.0,
        PI,
    )
}

/// Integrated mean curvature `M = ∮ H dA = ½∮(c₁ + c₂) dA` of the spheroid (`4πR` for a
/// sphere of radius R), by quadrature with the principal curvatures of
/// [`spheroid_bending_energy`].
///
/// # Panics
/// If `a` or `c` is not positive and finite.
pub fn spheroid_mean_curvature(a: f64, c: f64) -> f64 {
    check_semi_axes(a, c);
    integrate(
        |theta| {
            let s = meridian_speed(a, c, theta);
            let two_h = a * c / (s * s * s) + c / (a * s);
            PI * two_h * a * theta.sin() * s
        },
        0.0,
        PI,
    )
}

/// Surface area of the spheroid, by quadrature of `2π a sin θ S(θ)` over θ.
///
/// # Panics
/// If `a` or `c` is not positive and finite.
pub fn spheroid_area(a: f64, c: f64) -> f64 {
    check_semi_axes(a, c);
    integrate(
        |theta| 2.0 * PI * a * theta.sin() * meridian_speed(a, c, theta),
        0.0,
        PI,
    )
}

/// Enclosed volume `4π a² c / 3` of the spheroid (closed form; no quadrature is needed).
///
/// # Panics
/// If `a` or `c` is not positive and finite.
pub fn spheroid_volume(a: f64, c: f64) -> f64 {
    check_semi_axes(a, c);
    4.0 * PI * a * a * c / 3.0
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Textbook closed-form spheroid area, used only to check the quadrature.
    fn closed_form_area(a: f64, c: f64) -> f64 {
        if c > a {
            let e = (1.0 - a * a / (c * c)).sqrt();
            2.0 * PI * a * a * (1.0 + c / (a * e) * e.asin())
        } else if c < a {
            let e = (1.0 - c * c / (a * a)).sqrt();
            2.0 * PI * a * a * (1.0 + (1.0 - e * e) / e * e.atanh())
        } else {
            4.0 * PI * a * a
        }
    }

    #[test]
    fn gauss_legendre_integrates_polynomials_exactly() {
        for n in [1, 2, 5, 16, 37, 200] {
            let (x, w) = gauss_legendre(n);
            let total: f64 = w.iter().sum();
            assert!((total - 2.0).abs() < 1e-13, "n = {n}: Σw = {total}");
            let deg = 2 * n - 2; // even degree 2n-2 is integrated exactly
            let s: f64 = x.iter().zip(&w).map(|(x, w)| w * x.powi(deg as i32)).sum();
            let exact = 2.0 / (deg as f64 + 1.0);
            assert!((s - exact).abs() < 1e-13, "n = {n}: {s} vs {exact}");
        }
    }

    /// M of a sphere is 4πR; a needle (a → 0) tends to M = 2πc: the mean
    /// curvature 1/(2r) of a thin rod of radius r times dA = 2πr dz is π dz,
    /// over the length 2c (the tips add O(a²/c · ln)).
    #[test]
    fn mean_curvature_matches_limits() {
        for r in [0.1, 1.0, 7.5] {
            let m = spheroid_mean_curvature(r, r);
            assert!((m - 4.0 * PI * r).abs() < 1e-12 * r, "R = {r}: M = {m}");
        }
        let m = spheroid_mean_curvature(1e-4, 1.0);
        assert!(
            (m / (2.0 * PI) - 1.0).abs() < 1e-3,
            "needle: M/2πc = {}",
            m / (2.0 * PI)
        );
    }

    #[test]
    fn sphere_has_energy_8pi() {
        for r in [0.1, 1.0, 7.5] {
            let w = spheroid_bending_energy(r, r);
            assert!((w - 8.0 * PI).abs() < 1e-12, "R = {r}: W = {w}");
            assert!((spheroid_area(r, r) - 4.0 * PI * r * r).abs() < 1e-12 * r * r);
        }
    }

    #[test]
    fn area_matches_closed_forms() {
        for (a, c) in [
            (1.0, 2.0),
            (1.0, 0.5),
            (2.0, 0.1),
            (0.3, 3.0),
            (1.0, 1.0001),
        ] {
            let q = spheroid_area(a, c);
            let exact = closed_form_area(a, c);
            assert!(
                (q - exact).abs() < 1e-10 * exact,
                "a = {a}, c = {c}: {q} vs {exact}"
            );
        }
    }

    #[test]
    fn energy_is_scale_invariant_and_exceeds_sphere() {
        for (a, c) in [(1.0, 2.0), (1.0, 0.5), (1.0, 5.0)] {
            let w1 = spheroid_bending_energy(a, c);
            let w2 = spheroid_bending_energy(3.7 * a, 3.7 * c);
            assert!((w1 - w2).abs() < 1e-11 * w1, "{w1} vs {w2}");
            assert!(w1 > 8.0 * PI);
        }
        // Swapping to the inverse aspect ratio gives a different (oblate vs prolate) energy.
        let prolate = spheroid_bending_energy(1.0, 2.0);
        let oblate = spheroid_bending_energy(1.0, 0.5);
        assert!((prolate - oblate).abs() > 1e-3);
    }

    #[test]
    fn volume_is_the_closed_form() {
        assert!((spheroid_volume(1.0, 1.0) - 4.0 * PI / 3.0).abs() < 1e-15);
        assert!((spheroid_volume(2.0, 0.5) - 8.0 * PI / 3.0).abs() < 1e-14);
    }
}
