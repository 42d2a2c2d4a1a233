//! Unit tests of `spectrum`.

use super::*;

use crate::test_rng::TestRng as Rng;

/// Gauss–Legendre nodes and weights on [−1, 1] (Newton on P_n).
fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    (0..n)
        .map(|i| {
            let mut x = (PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
            let mut dp = 0.0;
            for _ in 0..100 {
                let (mut p0, mut p1) = (1.0, x);
                for k in 2..=n {
                    let kf = k as f64;
                    let p2 = ((2.0 * kf - 1.0) * x * p1 - (kf - 1.0) * p0) / kf;
                    p0 = p1;
                    p1 = p2;
                }
                dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
                let dx = p1 / dp;
                x -= dx;
                if dx.abs() < 1e-15 {
                    break;
                }
            }
            (x, 2.0 / ((1.0 - x * x) * dp * dp))
        })
        .collect()
}

/// Quadrature on the sphere exact for degree ≤ 2n − 1: (cos θ, φ, weight).
fn sphere_quadrature(n: usize) -> Vec<(f64, f64, f64)> {
    let n_phi = 2 * n;
    let mut out = Vec::new();
    for (x, w) in gauss_legendre(n) {
        for j in 0..n_phi {
            let phi = 2.0 * PI * (j as f64 + 0.5) / n_phi as f64;
            out.push((x, phi, w * 2.0 * PI / n_phi as f64));
        }
    }
    out
}

#[test]
fn single_mode_normalisation_and_wrapping() {
    // h = a cos(q·x) on a regular grid: |h_q|² = a²/4 at ±q, 0 elsewhere.
    let (lx, ly, a) = (12.0, 8.0, 0.3);
    let (nx0, ny0) = (2, -1);
    let mut pts = Vec::new();
    for i in 0..24 {
        for j in 0..16 {
            let (x, y) = (i as f64 * lx / 24.0, j as f64 * ly / 16.0);
            let ph = 2.0 * PI * (nx0 as f64 * x / lx + ny0 as f64 * y / ly);
            // Shift some points by whole periods: must not matter.
            let (xs, ys) = if (i + j) % 3 == 0 {
                (x - lx, y + 2.0 * ly)
            } else {
                (x, y)
            };
            pts.push([xs, ys, 5.0 + a * ph.cos()]);
        }
    }
    let modes = planar_height_spectrum(&pts, None, lx, ly, 4);
    assert_eq!(modes.len(), 80);
    for m in &modes {
        let hit = (m.nx, m.ny) == (nx0, ny0) || (m.nx, m.ny) == (-nx0, -ny0);
        let expected = if hit { a * a / 4.0 } else { 0.0 };
        assert!((m.power - expected).abs() < 1e-12, "{m:?}");
    }
}

#[test]
fn weights_correct_nonuniform_sampling() {
    // Columns twice as dense for x < L/2; h = a sin(4πx/L). Unweighted, the dense
    // half dominates and the (1, 0) mode picks up a spurious amplitude; weights =
    // cell areas restore the integral.
    let (l, a) = (10.0, 0.2);
    let mut cols = Vec::new();
    for i in 0..40 {
        cols.push(((i as f64 + 0.5) * (l / 2.0) / 40.0, l / 2.0 / 40.0));
    }
    for i in 0..20 {
        cols.push((
            l / 2.0 + (i as f64 + 0.5) * (l / 2.0) / 20.0,
            l / 2.0 / 20.0,
        ));
    }
    let (mut pts, mut w) = (Vec::new(), Vec::new());
    for &(x, wx) in &cols {
        for j in 0..20 {
            let y = (j as f64 + 0.5) * l / 20.0;
            pts.push([x, y, a * (4.0 * PI * x / l).sin()]);
            w.push(wx * l / 20.0);
        }
    }
    let power = |modes: &[Mode], nx: i32| {
        modes
            .iter()
            .find(|m| (m.nx, m.ny) == (nx, 0))
            .unwrap()
            .power
    };
    let exact = a * a / 4.0;
    let weighted = planar_height_spectrum(&pts, Some(&w), l, l, 3);
    let unweighted = planar_height_spectrum(&pts, None, l, l, 3);
    eprintln!(
        "non-uniform nodes: |h_10|²/(a²/4) weighted {:.2e}, unweighted {:.2e}",
        power(&weighted, 1) / exact,
        power(&unweighted, 1) / exact
    );
    assert!((power(&weighted, 2) - exact).abs() < 1e-3 * exact);
    assert!(power(&weighted, 1) < 1e-4 * exact);
    assert!(power(&unweighted, 1) > 0.01 * exact);
}

#[test]
fn accumulator_bins_and_counts() {
    let pts: Vec<[f64; 3]> = (0..64)
        .map(|i| [(i % 8) as f64, (i / 8) as f64, ((i * 7919) % 13) as f64])
        .collect();
    let modes = planar_height_spectrum(&pts, None, 8.0, 8.0, 2);
    let mut acc = SpectrumAccumulator::new(None);
    acc.add(&modes);
    acc.add(&modes);
    let bins = acc.binned();
    // Square box, n ≤ 2: |n|² ∈ {1, 2, 4, 5, 8}; half plane has 12 modes.
    assert_eq!(bins.len(), 5);
    assert_eq!(bins.iter().map(|b| b.3).sum::<usize>(), 24);
    assert_eq!(bins[0].3, 4); // (1,0), (0,1) twice
    assert!((bins[0].0 - 2.0 * PI / 8.0).abs() < 1e-12);
    let wide = radial_average(std::slice::from_ref(&modes), Some(10.0));
    assert_eq!(wide.len(), 1);
    assert_eq!(wide[0].3, 12);
    assert_eq!(acc.snapshots(), 2);
}

#[test]
#[allow(non_snake_case)]
fn synthetic_gaussian_field_recovers_kappa_sigma() {
    // Field with ⟨|ĥ_q|²⟩ = kT/(L²(κq⁴ + σq²)) for |nx|, |ny| ≤ M, sampled at a
    // jittered 32×32 grid (jitter ±0.2 spacing). The statistical error of κ is
    // ≈2.5% here; jitter leaks long-wavelength power upwards and biases κ low by
    // about 1% (measured over 30 seeds), hence the 8% / 3.5σ tolerance.
    let (kT, kappa, sigma, l) = (1.0, 10.0, 2.0, 20.0);
    let (m_field, grid, realizations) = (8i32, 32usize, 150usize);
    let area = l * l;
    let mut rng = Rng::new(42);
    let mut acc = SpectrumAccumulator::new(None);
    let side = (2 * m_field + 1) as usize;
    for _ in 0..realizations {
        // Half-plane amplitudes c_q; h = Σ_half 2 Re(c_q e^{iq·x}).
        let mut c = vec![(0.0, 0.0); side * side];
        for nx in 0..=m_field {
            for ny in -m_field..=m_field {
                if nx == 0 && ny <= 0 {
                    continue;
                }
                let q = 2.0 * PI / l * ((nx * nx + ny * ny) as f64).sqrt();
                let s = (kT / (area * (kappa * q.powi(4) + sigma * q * q)) / 2.0).sqrt();
                c[(nx + m_field) as usize * side + (ny + m_field) as usize] =
                    (s * rng.normal(), s * rng.normal());
            }
        }
        let d = l / grid as f64;
        let mut pts = Vec::with_capacity(grid * grid);
        for i in 0..grid {
            for j in 0..grid {
                let x = (i as f64 + 0.5 + 0.4 * (rng.uniform() - 0.5)) * d;
                let y = (j as f64 + 0.5 + 0.4 * (rng.uniform() - 0.5)) * d;
                let ex: Vec<(f64, f64)> = (0..=m_field)
                    .map(|k| (2.0 * PI * k as f64 * x / l).sin_cos())
                    .collect();
                let ey: Vec<(f64, f64)> = (0..=m_field)
                    .map(|k| (2.0 * PI * k as f64 * y / l).sin_cos())
                    .collect();
                let mut h = 0.0;
                for nx in 0..=m_field {
                    let (sx, cx) = ex[nx as usize];
                    for ny in -m_field..=m_field {
                        if nx == 0 && ny <= 0 {
                            continue;
                        }
                        let (sy, cy) = ey[ny.unsigned_abs() as usize];
                        let sy = if ny < 0 { -sy } else { sy };
                        let (cr, ci) = c[(nx + m_field) as usize * side + (ny + m_field) as usize];
                        // 2 Re(c e^{iθ}), θ = θx + θy
                        let (ct, st) = (cx * cy - sx * sy, sx * cy + cx * sy);
                        h += 2.0 * (cr * ct - ci * st);
                    }
                }
                pts.push([x, y, h]);
            }
        }
        acc.add_points(&pts, None, l, l, 6);
    }
    let bins = acc.binned();
    let q_max = 2.0 * PI / l * 4.5;
    let fit = fit_kappa_sigma(&bins, kT, area, q_max, Wavenumber::Continuum);
    eprintln!(
        "synthetic planar: κ = {:.3} ± {:.3} (10), σ = {:.3} ± {:.3} (2), {} bins, χ²_red = {:.2}",
        fit.kappa, fit.kappa_err, fit.sigma, fit.sigma_err, fit.n_points, fit.chi2_red
    );
    assert!((fit.kappa - kappa).abs() < 0.08 * kappa);
    assert!((fit.kappa - kappa).abs() < 3.5 * fit.kappa_err);
    assert!((fit.sigma - sigma).abs() < 0.3 * sigma);
}

#[test]
fn bessel_j0_matches_tabulated_values() {
    // Abramowitz & Stegun table 9.1, the first zero j₀,₁, and two large
    // arguments (80-digit power series).
    for (x, j) in [
        (0.0, 1.0),
        (1.0, 0.765_197_686_557_966_6),
        (2.404_825_557_695_773, 0.0),
        (5.0, -0.177_596_771_314_338_3),
        (20.0, 0.167_024_664_340_583_15),
        (50.0, 0.055_812_327_669_251_815),
    ] {
        assert!(
            (bessel_j0(x) - j).abs() < 1e-13,
            "J0({x}) = {}",
            bessel_j0(x)
        );
    }
}

/// The lattice wavenumber is the one the Meyer energy of a flat patch
/// actually has: a small wave h = ε cos(q·x) costs ¼κλ²ε²·lx·ly exactly
/// (at linear order), with λ the lattice Laplacian's eigenvalue along the
/// wave, and the direction average differs from it only at O(q⁶a⁴).
#[test]
fn triangular_lattice_wavenumber_is_the_meyer_energy_of_a_wave() {
    use flippy_core::geometry::Membrane;
    use flippy_core::mesh::{periodic_patch, Boundary, Vec3};
    let a = 1.3;
    let mut m = Membrane::new(periodic_patch(24, 24, a).unwrap());
    let Boundary::Periodic { lx, ly } = m.mesh().boundary() else {
        unreachable!()
    };
    let flat: Vec<Vec3> = m.mesh().positions().to_vec();
    let eps = 1e-3;
    for (nx, ny) in [(1, 0), (3, 0), (2, 2), (0, 4), (5, 3)] {
        let q = Vec3::new(2.0 * PI * nx as f64 / lx, 2.0 * PI * ny as f64 / ly, 0.0);
        let pos = flat
            .iter()
            .map(|p| Vec3::new(p.x, p.y, eps * (q.x * p.x + q.y * p.y).cos()))
            .collect();
        m.set_positions(pos);
        // The six bond vectors of the perfect lattice.
        let lambda_dir: f64 = (0..6)
            .map(|k| {
                let t = PI / 3.0 * k as f64;
                1.0 - (a * (q.x * t.cos() + q.y * t.sin())).cos()
            })
            .sum::<f64>()
            * 2.0
            / (3.0 * a * a);
        let e = m.totals().unit_bending / (0.25 * eps * eps * lx * ly);
        assert!(
            (e / (lambda_dir * lambda_dir) - 1.0).abs() < 1e-5,
            "mode ({nx}, {ny}): energy factor {e} vs λ² {}",
            lambda_dir * lambda_dir
        );
        let qn = q.norm();
        let lattice = Wavenumber::TriangularLattice { spacing: a }.squared(qn);
        let aniso = (lattice / lambda_dir - 1.0).abs();
        assert!(
            aniso < 2e-3 * (qn * a).powi(4),
            "mode ({nx}, {ny}): {aniso}"
        );
        assert_eq!(Wavenumber::Continuum.squared(qn), qn * qn);
    }
    assert!((mean_lattice_spacing(lx * ly, m.n_nodes()) - a).abs() < 1e-12);
}

/// A spectrum that is exactly the lattice's harmonic one: the lattice fit
/// returns κ and σ, the continuum fit reads a κ that is too small.
#[test]
#[allow(non_snake_case)]
fn lattice_fit_removes_the_discretisation_bias() {
    let (kT, area, kappa, sigma, a) = (1.0, 800.0, 20.0, 0.1, 1.3);
    let lattice = Wavenumber::TriangularLattice { spacing: a };
    let bins: Vec<RadialBin> = (1..12)
        .map(|k| {
            let q = 0.05 * k as f64;
            let l = lattice.squared(q);
            let p = kT / (area * (kappa * l * l + sigma * l));
            (q, p, 0.02 * p, 4)
        })
        .collect();
    let q_max = 0.8 / a;
    let exact = fit_kappa_sigma(&bins, kT, area, q_max, lattice);
    assert!((exact.kappa - kappa).abs() < 1e-9 * kappa, "{exact:?}");
    assert!((exact.sigma - sigma).abs() < 1e-9, "{exact:?}");
    let naive = fit_kappa_sigma(&bins, kT, area, q_max, Wavenumber::Continuum);
    assert!(naive.kappa < 0.97 * kappa, "{naive:?}");
}

#[test]
#[allow(non_snake_case)]
fn fit_exact_planar_spectrum() {
    let (kT, area, kappa, sigma) = (1.5, 400.0, 12.0, 0.7);
    let bins: Vec<RadialBin> = (1..30)
        .map(|k| {
            let q = 0.05 * k as f64;
            let p = kT / (area * (kappa * q.powi(4) + sigma * q * q));
            (q, p, 0.1 * p, 10)
        })
        .collect();
    let fit = fit_kappa_sigma(&bins, kT, area, 1.0, Wavenumber::Continuum);
    assert!((fit.kappa - kappa).abs() < 1e-9 * kappa);
    assert!((fit.sigma - sigma).abs() < 1e-9);
    assert_eq!(fit.n_points, 19);
    assert!(
        fit_kappa_sigma(&bins[..1], kT, area, 1.0, Wavenumber::Continuum)
            .kappa
            .is_nan()
    );
}

#[test]
fn ylm_orthonormal() {
    // Full Gram matrix up to l = 8 on an exact quadrature.
    let l_max = 8;
    let quad = sphere_quadrature(l_max + 1);
    let k = (l_max + 1) * (l_max + 1);
    let ys: Vec<(Vec<f64>, f64)> = quad
        .iter()
        .map(|&(x, phi, w)| (real_spherical_harmonics(l_max, x, phi), w))
        .collect();
    let mut worst: f64 = 0.0;
    for a in 0..k {
        for b in a..k {
            let g: f64 = ys.iter().map(|(y, w)| w * y[a] * y[b]).sum();
            worst = worst.max((g - if a == b { 1.0 } else { 0.0 }).abs());
        }
    }
    eprintln!("Y_lm Gram (l ≤ 8) max deviation {worst:.2e}");
    assert!(worst < 1e-12);

    // Up to l = 40: ∫Y² dΩ = 1 for every (l, m) (φ-orthogonality is exact by
    // construction, so this plus the Gram check covers the recurrence).
    let l_max = 40;
    let quad = sphere_quadrature(l_max + 1);
    let mut norms = vec![0.0; (l_max + 1) * (l_max + 1)];
    for &(x, phi, w) in &quad {
        for (nk, y) in norms
            .iter_mut()
            .zip(real_spherical_harmonics(l_max, x, phi))
        {
            *nk += w * y * y;
        }
    }
    let worst = norms.iter().map(|v| (v - 1.0).abs()).fold(0.0, f64::max);
    eprintln!("Y_lm norms (l ≤ 40) max deviation {worst:.2e}");
    assert!(worst < 1e-11);
    // Spot values: Y_00, Y_10 = √(3/4π) cos θ, Y_11 = √(3/4π) sin θ cos φ.
    let y = real_spherical_harmonics(1, 0.3, 0.7);
    let c = (3.0 / (4.0 * PI)).sqrt();
    assert!((y[ylm_index(0, 0)] - 1.0 / (4.0 * PI).sqrt()).abs() < 1e-15);
    assert!((y[ylm_index(1, 0)] - c * 0.3).abs() < 1e-15);
    assert!((y[ylm_index(1, 1)] - c * (1.0 - 0.09f64).sqrt() * 0.7f64.cos()).abs() < 1e-15);
    assert!((y[ylm_index(1, -1)] - c * (1.0 - 0.09f64).sqrt() * 0.7f64.sin()).abs() < 1e-15);
}

#[test]
fn amplitude_recovery_single_harmonic() {
    let eps = 0.01;
    let l_max = 14;
    let quad = sphere_quadrature(l_max + 2);
    let centre = [0.3, -1.2, 2.0];
    for &(l, m) in &[(2usize, 0i32), (3, -2), (5, 4), (12, 7)] {
        let (mut pts, mut w) = (Vec::new(), Vec::new());
        for &(x, phi, wq) in &quad {
            let r = 2.5 * (1.0 + eps * real_spherical_harmonics(l, x, phi)[ylm_index(l, m)]);
            let s = (1.0 - x * x).sqrt();
            pts.push([
                centre[0] + r * s * phi.cos(),
                centre[1] + r * s * phi.sin(),
                centre[2] + r * x,
            ]);
            w.push(wq);
        }
        let amps = spherical_harmonic_amplitudes(&pts, Some(&w), l_max);
        for &(ll, v) in &amps {
            let expected = if ll == l { eps * eps } else { 0.0 };
            assert!(
                (v - expected).abs() < 1e-6 * eps * eps,
                "l={l} m={m}: {ll} {v}"
            );
        }
        eprintln!("r = 1 + 0.01 Y_{l},{m}: Σ_m|u_{l}m|² = {:.6e}", amps[l].1);
    }
}

#[test]
#[allow(non_snake_case)]
fn milner_safran_fit_exact() {
    let kT = 1.0;
    let ls: Vec<usize> = (2..=20).collect();
    let lattice = Wavenumber::TriangularLattice {
        spacing: sphere_lattice_spacing(642),
    };
    for w in [Wavenumber::Continuum, lattice] {
        for &(kappa, sigma_bar) in &[(20.0, 50.0), (10.0, 0.0), (25.0, -3.0), (5.0, 800.0)] {
            let v: Vec<f64> = ls
                .iter()
                .map(|&l| milner_safran_variance(l, kappa, sigma_bar, kT, w))
                .collect();
            let (k, s) = fit_milner_safran(&ls, &v, kT, (2, 20), w);
            eprintln!("M–S exact, {w:?}: κ {k:.6} ({kappa}), σ̄ {s:.5} ({sigma_bar})");
            assert!((k - kappa).abs() < 1e-5 * kappa);
            assert!((s - sigma_bar).abs() < 1e-4 * (1.0 + sigma_bar.abs()));
        }
        let (k, _) = fit_milner_safran(&ls, &vec![1.0; ls.len()], kT, (2, 2), w);
        assert!(k.is_nan());
    }
    // The lattice eigenvalue tends to l(l+1) at small l·a/R and falls below it.
    let (l2, l16) = (
        sphere_mode_eigenvalue(2, lattice),
        sphere_mode_eigenvalue(16, lattice),
    );
    assert!(
        (l2 / 6.0 - 1.0).abs() < 0.01 && l16 < 0.75 * 272.0,
        "{l2} {l16}"
    );
}

/// The Meyer bending energy of `r = R(1 + ε Y_lm)` on an icosphere, over
/// the continuum's ½ε²(L−2)L per unit κ with L = l(l+1) (the Milner–Safran
/// bending factor), averaged over m: it follows the lattice eigenvalue's
/// (L'−2)L' / ((L−2)L) at l = 6..16 to 1.6 % at 642 nodes and 0.4 % at 2562
/// (asserted: 3 %), where the continuum is off by up to 55 % and 18 %.
/// (Below l ≈ 5 the icosahedral mesh's own shape-dependent error, the
/// −0.47 % of its sphere energy at 642 nodes, is comparable with the tiny
/// mode energies: `Y_l0` alone gives 0.79, 0.95, 0.98 at l = 2, 3, 4 with 642
/// nodes and 0.94, 0.99, 1.00 with 2562.)
#[test]
fn lattice_eigenvalue_is_the_meyer_energy_of_a_sphere_mode() {
    use flippy_core::geometry::Membrane;
    use flippy_core::mesh::{icosphere, Vec3};
    let eps = 1e-3;
    for n_triang in [7, 15] {
        let mut m = Membrane::new(icosphere(n_triang, 1.0).unwrap());
        let base: Vec<Vec3> = m.mesh().positions().to_vec();
        let e0 = m.unit_bending_energy();
        let lattice = Wavenumber::TriangularLattice {
            spacing: sphere_lattice_spacing(base.len()),
        };
        for l in [6usize, 8, 10, 12, 16] {
            let mut ratio = 0.0;
            for mm in -(l as i32)..=(l as i32) {
                let pos = base
                    .iter()
                    .map(|p| {
                        let r = p.norm();
                        let y =
                            real_spherical_harmonics(l, p.z / r, p.y.atan2(p.x))[ylm_index(l, mm)];
                        p * (1.0 + eps * y)
                    })
                    .collect();
                m.set_positions(pos);
                let big_l = (l * (l + 1)) as f64;
                ratio += (m.unit_bending_energy() - e0)
                    / (0.5 * eps * eps * (big_l - 2.0) * big_l)
                    / (2 * l + 1) as f64;
            }
            let big_l = (l * (l + 1)) as f64;
            let lat = sphere_mode_eigenvalue(l, lattice);
            let want = (lat - 2.0) * lat / ((big_l - 2.0) * big_l);
            eprintln!(
                "N = {}, l = {l}: E/E_continuum = {ratio:.4}, lattice {want:.4}",
                base.len()
            );
            assert!(
                (ratio / want - 1.0).abs() < 0.03,
                "l = {l}: {ratio} vs {want}"
            );
        }
    }
}

#[test]
#[allow(non_snake_case)]
fn milner_safran_end_to_end_gaussian_surface() {
    // Random surfaces with Milner–Safran variances, through the amplitude
    // estimator and the fit.
    let (kT, kappa, sigma_bar) = (1.0, 10.0, 20.0);
    let l_max = 10;
    let quad = sphere_quadrature(l_max + 2);
    let mut rng = Rng::new(7);
    let mut mean_sq = vec![0.0; l_max + 1];
    let realizations = 200;
    let ylm: Vec<Vec<f64>> = quad
        .iter()
        .map(|&(x, phi, _)| real_spherical_harmonics(l_max, x, phi))
        .collect();
    let w: Vec<f64> = quad.iter().map(|q| q.2).collect();
    for _ in 0..realizations {
        let mut u = vec![0.0; (l_max + 1) * (l_max + 1)];
        for l in 2..=l_max {
            let s = milner_safran_variance(l, kappa, sigma_bar, kT, Wavenumber::Continuum).sqrt();
            for m in -(l as i32)..=(l as i32) {
                u[ylm_index(l, m)] = s * rng.normal();
            }
        }
        let pts: Vec<[f64; 3]> = quad
            .iter()
            .zip(&ylm)
            .map(|(&(x, phi, _), y)| {
                let r = 1.0 + u.iter().zip(y).map(|(a, b)| a * b).sum::<f64>();
                let s = (1.0 - x * x).sqrt();
                [r * s * phi.cos(), r * s * phi.sin(), r * x]
            })
            .collect();
        for (l, v) in spherical_harmonic_amplitudes(&pts, Some(&w), l_max) {
            mean_sq[l] += v / (2 * l + 1) as f64 / realizations as f64;
        }
    }
    let ls: Vec<usize> = (0..=l_max).collect();
    let (k, s) = fit_milner_safran(&ls, &mean_sq, kT, (2, l_max), Wavenumber::Continuum);
    eprintln!("M–S synthetic surfaces: κ = {k:.3} (10), σ̄ = {s:.2} (20)");
    // Statistical errors with 200 realizations: ≈1.7% on κ, ≈5.5% on σ̄
    // (100 seeds: worst 4.7% and 16%).
    assert!((k - kappa).abs() < 0.1 * kappa);
    assert!((s - sigma_bar).abs() < 0.3 * sigma_bar);
}
