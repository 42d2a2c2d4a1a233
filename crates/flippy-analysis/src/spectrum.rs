//! Thermal fluctuation spectra of membranes, from plain node positions.
//!
//! This module owns
//! - the planar height spectrum of a periodic patch ([`planar_height_spectrum`]),
//!   its time and radial average ([`SpectrumAccumulator`], [`radial_average`]) and the
//!   Helfrich fit `kT/(A⟨|h_q|²⟩) = κq⁴ + σq²` ([`fit_kappa_sigma`]), in the
//!   continuum's q² or in the triangular lattice's own wavenumber ([`Wavenumber`]);
//! - real spherical harmonics ([`real_spherical_harmonics`]), the mode amplitudes of a
//!   quasi-spherical vesicle ([`spherical_harmonic_amplitudes`]) and the
//!   Milner–Safran fit ([`fit_milner_safran`]).
//!
//! # Planar normalisation
//! For a periodic box of area `A = lx·ly` write `h(x) = Σ_q ĥ_q e^{iq·x}` with
//! `ĥ_q = (1/A) ∫_A h e^{−iq·x} d²x` and `q = 2π(nx/lx, ny/ly)`. By Parseval the
//! Monge-gauge Helfrich energy is
//! `E = ½∫ κ(∇²h)² + σ(∇h)² = (A/2) Σ_q (κq⁴ + σq²) |ĥ_q|²`.
//! A real field has `ĥ_{−q} = ĥ_q*`, so the independent degrees of freedom are
//! `Re ĥ_q`, `Im ĥ_q` on a half plane of q, each entering `E` as
//! `A(κq⁴ + σq²)·(Re² + Im²)` (the ±q pair counted together). Equipartition gives
//! `⟨Re²⟩ = ⟨Im²⟩ = kT/(2A(κq⁴ + σq²))`, hence
//!
//! `⟨|ĥ_q|²⟩ = kT / (A (κq⁴ + σq²))`.
//!
//! Nodes with projected areas `a_i` (`Σa_i = A`) turn the integral into
//! `(1/A) Σ a_i h_i e^{−iq·x_i} = (1/N) Σ w_i h_i e^{−iq·x_i}` with `w_i = N a_i/Σa`,
//! which is exactly our estimator `h_q`; so `⟨|h_q|²⟩ = kT/(A(κq⁴ + σq²))` with
//! `A = lx·ly` (DESIGN §6). With the other common transform `h̃(q) = ∫ h e^{−iq·x}`,
//! `⟨|h̃(q)|²⟩/A = kT/(κq⁴ + σq²)` ("per unit area") and `h_q = h̃(q)/A`. The relation
//! holds for `q` well below the node spacing's `π/a`; larger `q` is aliased and
//! discretisation-dependent. The fitted σ is the fluctuation tension.
//!
//! # Spherical convention
//! `r(θ, φ) = R (1 + Σ_{lm} u_lm Y_lm(θ, φ))`, `R` the weighted mean distance of the
//! nodes from their weighted centre, `Y_lm` real and orthonormal on the unit sphere
//! (no Condon–Shortley phase; signs do not matter for `|u_lm|²`). Milner & Safran
//! (1987): `⟨|u_lm|²⟩ = kT / (κ (l−1)(l+2)(l(l+1) + σ̄))` for `l ≥ 2`.

use std::f64::consts::PI;

/// One Fourier mode of a planar height field.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mode {
    /// Integer wave index along x.
    pub nx: i32,
    /// Integer wave index along y.
    pub ny: i32,
    /// `2π nx / lx`.
    pub qx: f64,
    /// `2π ny / ly`.
    pub qy: f64,
    /// `|q|`.
    pub q: f64,
    /// Real part of `h_q`.
    pub re: f64,
    /// Imaginary part of `h_q`.
    pub im: f64,
    /// `|h_q|²`.
    pub power: f64,
}

impl Mode {
    /// True for the half plane `nx > 0 || (nx == 0 && ny > 0)`: one representative of
    /// each conjugate pair (`h_{−q} = h_q*` for real heights).
    pub fn is_independent(&self) -> bool {
        self.nx > 0 || (self.nx == 0 && self.ny > 0)
    }
}

/// `(1/N) Σ_i w_i h_i e^{−iq·x_i}` for all `(nx, ny) ∈ [−n_max, n_max]²` except (0, 0).
///
/// `points` are `[x, y, h]` in a periodic box `[0, lx) × [0, ly)` (coordinates outside
/// are wrapped). The weighted mean height is subtracted first. `weights` (e.g.
/// projected node areas) are rescaled to sum to `N`; `None` means all ones, which is
/// right for nodes spread uniformly over the box. See the module docs for why
/// `⟨|h_q|²⟩ = kT/(lx·ly·(κq⁴ + σq²))`. Modes are ordered by `nx`, then `ny`, both
/// ascending; `(2n_max + 1)² − 1` modes in all. Cost O(N·n_max²).
///
/// Irregular node positions make the sum only approximately orthogonal: the strong
/// long-wavelength modes leak a little power into every other mode, which matters
/// where the spectrum has fallen by orders of magnitude (large q). For nodes jittered
/// by ±¼ spacing with unit weights (this module's synthetic test field) the excess
/// is ~5% at a third of the grid's Nyquist q and κ fitted below that comes out ~1%
/// low; projected-area weights and a `q_max` well below `π/spacing` keep it small.
///
/// # Panics
/// If `points` is empty, `lx` or `ly` is not positive, `weights` has the wrong
/// length or its sum is not positive.
pub fn planar_height_spectrum(
    points: &[[f64; 3]],
    weights: Option<&[f64]>,
    lx: f64,
    ly: f64,
    n_max: usize,
) -> Vec<Mode> {
    assert!(!points.is_empty(), "planar_height_spectrum: no points");
    assert!(
        lx > 0.0 && ly > 0.0,
        "planar_height_spectrum: box must be positive"
    );
    let n = points.len();
    let w: Vec<f64> = match weights {
        Some(w) => {
            assert_eq!(w.len(), n, "planar_height_spectrum: one weight per point");
            let total: f64 = w.iter().sum();
            assert!(
                total > 0.0,
                "planar_height_spectrum: weights must sum to > 0"
            );
            w.iter().map(|wi| wi * n as f64 / total).collect()
        }
        None => vec![1.0; n],
    };
    let h_mean = points.iter().zip(&w).map(|(p, wi)| wi * p[2]).sum::<f64>() / n as f64;

    let nm = n_max as i32;
    let side = 2 * n_max + 1;
    let idx = |nx: i32, ny: i32| (nx + nm) as usize * side + (ny + nm) as usize;
    let mut acc = vec![(0.0f64, 0.0f64); side * side];
    // e^{−i k θ} for k = 0..=n_max, by repeated multiplication (error ~ n_max·ε).
    let powers = |theta: f64, out: &mut Vec<(f64, f64)>| {
        out.clear();
        let (s, c) = (-theta).sin_cos();
        let mut z = (1.0, 0.0);
        for _ in 0..=n_max {
            out.push(z);
            z = (z.0 * c - z.1 * s, z.0 * s + z.1 * c);
        }
    };
    let (mut ex, mut ey) = (Vec::new(), Vec::new());
    for (p, wi) in points.iter().zip(&w) {
        let x = p[0].rem_euclid(lx);
        let y = p[1].rem_euclid(ly);
        let a = wi * (p[2] - h_mean);
        powers(2.0 * PI * x / lx, &mut ex);
        powers(2.0 * PI * y / ly, &mut ey);
        // Only the independent half plane; the rest follows by conjugation.
        for nx in 0..=nm {
            let (exr, exi) = ex[nx as usize];
            let ny_start = if nx == 0 { 1 } else { -nm };
            for ny in ny_start..=nm {
                let (eyr, eyi) = ey[ny.unsigned_abs() as usize];
                let eyi = if ny < 0 { -eyi } else { eyi };
                let slot = &mut acc[idx(nx, ny)];
                slot.0 += a * (exr * eyr - exi * eyi);
                slot.1 += a * (exr * eyi + exi * eyr);
            }
        }
    }
    let mut modes = Vec::with_capacity(side * side - 1);
    for nx in -nm..=nm {
        for ny in -nm..=nm {
            if nx == 0 && ny == 0 {
                continue;
            }
            let independent = nx > 0 || (nx == 0 && ny > 0);
            let (re, im) = if independent {
                acc[idx(nx, ny)]
            } else {
                let (r, i) = acc[idx(-nx, -ny)];
                (r, -i)
            };
            let (re, im) = (re / n as f64, im / n as f64);
            let qx = 2.0 * PI * nx as f64 / lx;
            let qy = 2.0 * PI * ny as f64 / ly;
            modes.push(Mode {
                nx,
                ny,
                qx,
                qy,
                q: qx.hypot(qy),
                re,
                im,
                power: re * re + im * im,
            });
        }
    }
    modes
}

/// One radial bin: `(q, mean |h_q|², std_error, count)`; `q` is the mean `|q|` of the
/// entries.
pub type RadialBin = (f64, f64, f64, usize);

#[derive(Debug, Clone)]
struct Bin {
    key: f64,
    sum_q: f64,
    sum_p: f64,
    sum_p2: f64,
    count: usize,
}

/// Time- and radial average of planar spectra.
///
/// Feed one snapshot at a time ([`add`](Self::add) or
/// [`add_points`](Self::add_points)); only the independent half plane of modes is
/// used, since `|h_{−q}|² = |h_q|²` would otherwise be counted twice. With
/// `bin_width = None` modes are grouped by exactly equal `|q|` (relative tolerance
/// 1e−9), otherwise into bins `[k·dq, (k+1)·dq)`.
///
/// The standard error is `sd/√count` over all (mode, snapshot) entries of a bin,
/// which assumes the snapshots are independent: sample more rarely than the slowest
/// mode's correlation time (long wavelengths relax slowest), or check with
/// [`crate::stats::block_average`] on one mode's time series. A bin with a
/// single entry reports `std_error = mean`, the value for a Gaussian mode (whose
/// `|h_q|²` is exponentially distributed).
#[derive(Debug, Clone)]
pub struct SpectrumAccumulator {
    bin_width: Option<f64>,
    bins: Vec<Bin>,
    snapshots: usize,
}

impl SpectrumAccumulator {
    /// An empty accumulator; `bin_width` as described on the type.
    ///
    /// # Panics
    /// If `bin_width` is given and not positive.
    pub fn new(bin_width: Option<f64>) -> Self {
        if let Some(dq) = bin_width {
            assert!(dq > 0.0, "SpectrumAccumulator: bin width must be positive");
        }
        Self {
            bin_width,
            bins: Vec::new(),
            snapshots: 0,
        }
    }

    /// Adds one snapshot's modes (as returned by [`planar_height_spectrum`]).
    pub fn add(&mut self, modes: &[Mode]) {
        for m in modes.iter().filter(|m| m.is_independent()) {
            let (key, tol) = match self.bin_width {
                Some(dq) => ((m.q / dq).floor() * dq + 0.5 * dq, 0.25 * dq),
                None => (m.q, 1e-9 * m.q),
            };
            // Bins stay sorted by key; binary search for an existing one.
            let pos = self.bins.partition_point(|b| b.key < key - tol);
            if pos == self.bins.len() || (self.bins[pos].key - key).abs() > tol {
                self.bins.insert(
                    pos,
                    Bin {
                        key,
                        sum_q: 0.0,
                        sum_p: 0.0,
                        sum_p2: 0.0,
                        count: 0,
                    },
                );
            }
            let b = &mut self.bins[pos];
            b.sum_q += m.q;
            b.sum_p += m.power;
            b.sum_p2 += m.power * m.power;
            b.count += 1;
        }
        self.snapshots += 1;
    }

    /// Computes the spectrum of one snapshot and adds it (arguments as for
    /// [`planar_height_spectrum`]).
    pub fn add_points(
        &mut self,
        points: &[[f64; 3]],
        weights: Option<&[f64]>,
        lx: f64,
        ly: f64,
        n_max: usize,
    ) {
        self.add(&planar_height_spectrum(points, weights, lx, ly, n_max));
    }

    /// Number of snapshots added so far.
    pub fn snapshots(&self) -> usize {
        self.snapshots
    }

    /// `⟨|h_q|²⟩` per bin, ascending in `q`.
    pub fn binned(&self) -> Vec<RadialBin> {
        self.bins
            .iter()
            .map(|b| {
                let c = b.count as f64;
                let mean = b.sum_p / c;
                let se = if b.count > 1 {
                    let var = ((b.sum_p2 - c * mean * mean) / (c - 1.0)).max(0.0);
                    (var / c).sqrt()
                } else {
                    mean
                };
                (b.sum_q / c, mean, se, b.count)
            })
            .collect()
    }
}

/// Radial average of several snapshots' spectra; shorthand for a
/// [`SpectrumAccumulator`] fed every snapshot.
pub fn radial_average(snapshots: &[Vec<Mode>], bin_width: Option<f64>) -> Vec<RadialBin> {
    let mut acc = SpectrumAccumulator::new(bin_width);
    for s in snapshots {
        acc.add(s);
    }
    acc.binned()
}

/// Result of [`fit_kappa_sigma`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fit {
    /// Bending rigidity κ (units of kT when `kT = 1`).
    pub kappa: f64,
    /// Fluctuation tension σ.
    pub sigma: f64,
    /// Standard error of κ from the fit covariance.
    pub kappa_err: f64,
    /// Standard error of σ from the fit covariance.
    pub sigma_err: f64,
    /// Bins used.
    pub n_points: usize,
    /// χ²/(n − 2); near 1 when the model and the bin errors are right (NaN for n ≤ 2).
    /// Multiply the errors by its square root to be conservative when it is above 1.
    pub chi2_red: f64,
}

/// Which squared wavenumber `k²(q)` the Helfrich fit puts in place of `q²`.
///
/// On a triangulated patch the cotangent (Meyer) Laplacian of a plane wave of
/// wave number `q` is not `−q²` but `−λ(q)`, with `λ(q) = q² − q⁴a²/16 + …` for
/// bond length `a`. The harmonic spectrum of the lattice is therefore
/// `kT/(A(κλ² + σλ))`, which a fit in `q²` reads as a κ that is too small by
/// the factor `(λ/q²)² ≈ 1 − (qa)²/8`: 3.4 % at q·a = 0.52, 8 % at 0.8
/// (docs/apparent_kappa.md measures exactly this on frozen thermal lattices,
/// which agree with the perfect lattice to 0.4 % at q·a ≤ 0.8). Both forms tend
/// to the same κ as q → 0; the lattice form removes the known finite-q bias
/// instead of leaving it to a smaller `q_max` and a larger error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Wavenumber {
    /// `k² = q²`, the continuum formula.
    Continuum,
    /// `k² = λ(q) = 4(1 − J₀(qa))/a²`: the Laplacian eigenvalue of the perfect
    /// triangular lattice of bond length `spacing`, averaged over the wave's
    /// direction (the six neighbours give `(2/(3a²)) Σ (1 − cos q·e)`, whose
    /// direction average is this; it is isotropic up to O(q⁶a⁴)). For a thermal
    /// patch use the mean spacing `√(2·lx·ly/(√3·N))` ([`mean_lattice_spacing`]).
    TriangularLattice {
        /// Bond length a of the lattice.
        spacing: f64,
    },
}

impl Wavenumber {
    /// The squared wavenumber `k²` that stands for `q²` in the fit.
    pub fn squared(self, q: f64) -> f64 {
        match self {
            Wavenumber::Continuum => q * q,
            Wavenumber::TriangularLattice { spacing: a } => {
                4.0 * (1.0 - bessel_j0(q * a)) / (a * a)
            }
        }
    }
}

/// Bond length of the perfect triangular lattice with `n_nodes` nodes on the
/// projected area `area` (each node owns √3a²/2): the spacing a thermal patch
/// has on average.
pub fn mean_lattice_spacing(area: f64, n_nodes: usize) -> f64 {
    (2.0 * area / (3f64.sqrt() * n_nodes as f64)).sqrt()
}

/// Bessel function J₀(x) = (1/2π)∫₀^{2π} cos(x sin θ) dθ by the trapezoidal
/// rule, which is exact for a periodic integrand up to aliasing of order
/// J_M(x): with M = 32 + 2⌈|x|⌉ points that is below 1e-15 for every x (a power
/// series would lose all digits to cancellation beyond x ≈ 20, which modes
/// past the lattice's zone edge reach when `n_max` is large).
fn bessel_j0(x: f64) -> f64 {
    let m = 32 + 2 * x.abs().min(1.0e6).ceil() as usize;
    let h = 2.0 * PI / m as f64;
    (0..m)
        .map(|k| (x * (h * (k as f64 + 0.5)).sin()).cos())
        .sum::<f64>()
        / m as f64
}

/// Weighted linear least squares of `y = kT/(A⟨|h_q|²⟩) = κk⁴ + σk²` over
/// `0 < q < q_max`, with `k² = wavenumber.squared(q)` (`q²` in the continuum).
///
/// The error of `y` is `y·(se/⟨|h_q|²⟩)` (relative error of the bin; `1/√count` if the
/// bin has no usable error). Weighting by the data's own `y` favours bins that
/// fluctuated low, so after the first solve the weights are recomputed twice from the
/// model value of `y` (iteratively reweighted least squares). Errors are the square
/// roots of the covariance diagonal. Fewer than two usable bins give NaN.
#[allow(non_snake_case)]
pub fn fit_kappa_sigma(
    binned: &[RadialBin],
    kT: f64,
    area: f64,
    q_max: f64,
    wavenumber: Wavenumber,
) -> Fit {
    let rows: Vec<FitRow> = binned
        .iter()
        .filter(|b| b.0 > 0.0 && b.0 < q_max && b.1 > 0.0 && b.3 > 0)
        .map(|&(q, p, se, count)| {
            let rel = if se.is_finite() && se > 0.0 {
                se / p
            } else {
                1.0 / (count as f64).sqrt()
            };
            let k2 = wavenumber.squared(q);
            FitRow {
                k4: k2 * k2,
                k2,
                y: kT / (area * p),
                rel,
            }
        })
        .collect();
    let n = rows.len();
    let nan = Fit {
        kappa: f64::NAN,
        sigma: f64::NAN,
        kappa_err: f64::NAN,
        sigma_err: f64::NAN,
        n_points: n,
        chi2_red: f64::NAN,
    };
    if n < 2 {
        return nan;
    }
    let mut est = solve_weighted(&rows, None);
    for _ in 0..2 {
        est = solve_weighted(&rows, Some((est.0, est.1)));
    }
    let (kappa, sigma, kappa_err, sigma_err) = est;
    if !kappa.is_finite() || !sigma.is_finite() {
        return nan;
    }
    let chi2: f64 = rows
        .iter()
        .map(|r| ((r.y - kappa * r.k4 - sigma * r.k2) / r.sigma_y(Some((kappa, sigma)))).powi(2))
        .sum();
    Fit {
        kappa,
        sigma,
        kappa_err,
        sigma_err,
        n_points: n,
        chi2_red: if n > 2 {
            chi2 / (n - 2) as f64
        } else {
            f64::NAN
        },
    }
}

/// One bin in the linear fit `y = κ k⁴ + σ k²` (k² the fit's [`Wavenumber`] at the bin's q).
struct FitRow {
    k4: f64,
    k2: f64,
    y: f64,
    /// Relative error of `y` (equal to that of `⟨|h_q|²⟩`).
    rel: f64,
}

impl FitRow {
    /// Absolute error of `y`, scaled from the model value when one is given (and
    /// positive), otherwise from the data.
    fn sigma_y(&self, model: Option<(f64, f64)>) -> f64 {
        match model.map(|(k, s)| k * self.k4 + s * self.k2) {
            Some(m) if m > 0.0 => m * self.rel,
            _ => self.y * self.rel,
        }
    }
}

/// Weighted normal equations for `(κ, σ)`; returns `(κ, σ, δκ, δσ)`.
fn solve_weighted(rows: &[FitRow], model: Option<(f64, f64)>) -> (f64, f64, f64, f64) {
    let (mut saa, mut sab, mut sbb, mut say, mut sby) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for r in rows {
        let w = 1.0 / r.sigma_y(model).powi(2);
        saa += w * r.k4 * r.k4;
        sab += w * r.k4 * r.k2;
        sbb += w * r.k2 * r.k2;
        say += w * r.k4 * r.y;
        sby += w * r.k2 * r.y;
    }
    let det = saa * sbb - sab * sab;
    let kappa = (sbb * say - sab * sby) / det;
    let sigma = (saa * sby - sab * say) / det;
    (kappa, sigma, (sbb / det).sqrt(), (saa / det).sqrt())
}

/// Position of `Y_lm` (`−l ≤ m ≤ l`) in the vector of [`real_spherical_harmonics`]:
/// `l² + l + m`.
pub fn ylm_index(l: usize, m: i32) -> usize {
    debug_assert!(m.unsigned_abs() as usize <= l);
    (l * l + l).wrapping_add_signed(m as isize)
}

/// All real orthonormal spherical harmonics `Y_lm(θ, φ)` for `l ≤ l_max`, indexed by
/// [`ylm_index`]; `(l_max + 1)²` values.
///
/// `Y_l0 = P̄_l^0`, `Y_lm = √2 P̄_l^m cos(mφ)` and `Y_l,−m = √2 P̄_l^m sin(mφ)` for
/// `m > 0`, with `P̄_l^m` the associated Legendre functions normalised so that
/// `∫ Y_lm² dΩ = 1` (no Condon–Shortley phase). They come from the standard
/// three-term recurrence on the normalised functions, which stays accurate far
/// beyond l = 30 (no factorials, no overflow).
pub fn real_spherical_harmonics(l_max: usize, cos_theta: f64, phi: f64) -> Vec<f64> {
    let mut out = vec![0.0; (l_max + 1) * (l_max + 1)];
    let x = cos_theta.clamp(-1.0, 1.0);
    let s = (1.0 - x * x).max(0.0).sqrt();
    let mut p_mm = 1.0 / (4.0 * PI).sqrt();
    for m in 0..=l_max {
        if m > 0 {
            p_mm *= ((2 * m + 1) as f64 / (2 * m) as f64).sqrt() * s;
        }
        let (cm, sm) = if m == 0 {
            (1.0, 0.0)
        } else {
            let (sn, cs) = (m as f64 * phi).sin_cos();
            (2f64.sqrt() * cs, 2f64.sqrt() * sn)
        };
        let mut store = |l: usize, p: f64| {
            out[ylm_index(l, m as i32)] = p * cm;
            if m > 0 {
                out[ylm_index(l, -(m as i32))] = p * sm;
            }
        };
        store(m, p_mm);
        if m < l_max {
            let mut p_prev = p_mm;
            let mut p = (2 * m + 3) as f64;
            p = p.sqrt() * x * p_mm;
            store(m + 1, p);
            for l in m + 2..=l_max {
                let (lf, mf) = (l as f64, m as f64);
                let a = ((4.0 * lf * lf - 1.0) / (lf * lf - mf * mf)).sqrt();
                let b = (((lf - 1.0).powi(2) - mf * mf) / (4.0 * (lf - 1.0).powi(2) - 1.0)).sqrt();
                let p_next = a * (x * p - b * p_prev);
                p_prev = p;
                p = p_next;
                store(l, p);
            }
        }
    }
    out
}

/// `Σ_m |u_lm|²` for `l = 0..=l_max` of a closed, star-shaped surface (see the module
/// docs for the definition of `u_lm`).
///
/// `u_lm = ∫ (r/R − 1) Y_lm dΩ ≈ (4π/Σw) Σ_i w_i (r_i/R − 1) Y_lm(θ_i, φ_i)`, with
/// angles and `r_i` measured from the `w`-weighted centre and `R` the `w`-weighted
/// mean of `r_i`. The weights should be proportional to the solid angle each node
/// covers; node areas are that up to O(u) for a quasi-sphere, and `None` (all equal)
/// suits nodes spread uniformly over the sphere. `l = 0` vanishes by construction and
/// `l = 1` (a translation) nearly so; fit `l ≥ 2`. Divide by `2l + 1` and average over
/// snapshots before [`fit_milner_safran`]. Cost O(N·l_max²).
///
/// # Panics
/// If `points` is empty, `weights` has the wrong length or its sum is not positive.
pub fn spherical_harmonic_amplitudes(
    points: &[[f64; 3]],
    weights: Option<&[f64]>,
    l_max: usize,
) -> Vec<(usize, f64)> {
    assert!(
        !points.is_empty(),
        "spherical_harmonic_amplitudes: no points"
    );
    let n = points.len();
    let w: Vec<f64> = match weights {
        Some(w) => {
            assert_eq!(
                w.len(),
                n,
                "spherical_harmonic_amplitudes: one weight per point"
            );
            w.to_vec()
        }
        None => vec![1.0; n],
    };
    let total: f64 = w.iter().sum();
    assert!(
        total > 0.0,
        "spherical_harmonic_amplitudes: weights must sum to > 0"
    );
    let mut centre = [0.0; 3];
    for (p, wi) in points.iter().zip(&w) {
        for k in 0..3 {
            centre[k] += wi * p[k] / total;
        }
    }
    let rel: Vec<[f64; 3]> = points
        .iter()
        .map(|p| [p[0] - centre[0], p[1] - centre[1], p[2] - centre[2]])
        .collect();
    let radius: Vec<f64> = rel
        .iter()
        .map(|d| (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt())
        .collect();
    let r_mean = radius.iter().zip(&w).map(|(r, wi)| r * wi).sum::<f64>() / total;
    let mut u = vec![0.0; (l_max + 1) * (l_max + 1)];
    for ((d, r), wi) in rel.iter().zip(&radius).zip(&w) {
        let (cos_theta, phi) = if *r > 0.0 {
            (d[2] / r, d[1].atan2(d[0]))
        } else {
            (1.0, 0.0)
        };
        let f = wi * (r / r_mean - 1.0);
        let y = real_spherical_harmonics(l_max, cos_theta, phi);
        for (uk, yk) in u.iter_mut().zip(&y) {
            *uk += f * yk;
        }
    }
    let scale = 4.0 * PI / total;
    (0..=l_max)
        .map(|l| {
            let sum = u[l * l..(l + 1) * (l + 1)]
                .iter()
                .map(|v| (v * scale).powi(2))
                .sum();
            (l, sum)
        })
        .collect()
}

/// The eigenvalue `L` that stands for `l(l+1)` in the Milner–Safran formula,
/// in units of 1/R²: `wavenumber.squared(√(l(l+1)))`, with a lattice spacing
/// given in units of the vesicle radius ([`sphere_lattice_spacing`]).
///
/// On a triangulated sphere the Meyer energy of a mode `Y_lm` is set by the
/// cotangent Laplacian, whose eigenvalue locally is the flat lattice's
/// `4(1 − J₀(qa))/a²` at `q² = l(l+1)/R²`: the static energy of `Y_lm`
/// perturbations of an icosphere follows `(L−2)L` with this `L` to 1.6 % for
/// `l = 6..16`, where `l(l+1)` is off by up to 55 % at 642 nodes
/// (`lattice_eigenvalue_is_the_meyer_energy_of_a_sphere_mode` below).
pub fn sphere_mode_eigenvalue(l: usize, wavenumber: Wavenumber) -> f64 {
    let big_l = (l * (l + 1)) as f64;
    match wavenumber {
        // Exactly l(l+1), not the square of its root.
        Wavenumber::Continuum => big_l,
        lattice => lattice.squared(big_l.sqrt()),
    }
}

/// Mean bond length, in units of the radius, of a triangulated sphere with
/// `n_nodes` nodes (each owns √3a²/2 of the area 4πR²): the spacing for
/// [`Wavenumber::TriangularLattice`] in the vesicle fit.
pub fn sphere_lattice_spacing(n_nodes: usize) -> f64 {
    mean_lattice_spacing(4.0 * PI, n_nodes)
}

/// Milner–Safran mode variance `kT / (κ (L−2)(L + σ̄))` for one `(l, m)`, with
/// `L` = l(l+1) in the continuum or the lattice's eigenvalue
/// ([`sphere_mode_eigenvalue`]).
#[allow(non_snake_case)]
pub fn milner_safran_variance(
    l: usize,
    kappa: f64,
    sigma_bar: f64,
    kT: f64,
    wavenumber: Wavenumber,
) -> f64 {
    let big_l = sphere_mode_eigenvalue(l, wavenumber);
    kT / (kappa * (big_l - 2.0) * (big_l + sigma_bar))
}

/// Fits `⟨|u_lm|²⟩ = kT / (κ (L−2)(L + σ̄))` and returns `(κ, σ̄)`; `L` is
/// `l(l+1)` for [`Wavenumber::Continuum`] (Milner & Safran's form) or the
/// triangulated sphere's eigenvalue ([`sphere_mode_eigenvalue`]), which
/// removes the mesh's softening of the higher modes. With the lattice form
/// keep `√(l(l+1))·a/R` below 3.83, where the eigenvalue peaks: beyond it
/// the mesh does not resolve the mode (the script function refuses such l).
///
/// `mean_sq_per_l[i]` is the m-averaged (`Σ_m/(2l+1)`) and time-averaged `|u_lm|²`
/// at `l_values[i]`; only `l_range.0 ≤ l ≤ l_range.1`, `l ≥ 2` and positive values
/// are used. The objective is the relative squared residual weighted by the number of
/// modes, `Σ (2l+1) (1 − model_l/data_l)²`, so every decade of the spectrum counts.
/// For fixed σ̄ the best `1/κ` is closed-form; σ̄ is searched on a logarithmic grid
/// above its pole `−L(l_min)` (up to 1e8) and refined by golden section.
/// Fewer than two usable values give `(NaN, NaN)`.
///
/// # Panics
/// If `l_values` and `mean_sq_per_l` differ in length.
#[allow(non_snake_case)]
pub fn fit_milner_safran(
    l_values: &[usize],
    mean_sq_per_l: &[f64],
    kT: f64,
    l_range: (usize, usize),
    wavenumber: Wavenumber,
) -> (f64, f64) {
    assert_eq!(
        l_values.len(),
        mean_sq_per_l.len(),
        "fit_milner_safran: one value per l"
    );
    // (L, ⟨|u|²⟩, weight 2l+1), in increasing l.
    let data: Vec<(f64, f64, f64)> = l_values
        .iter()
        .zip(mean_sq_per_l)
        .filter(|(&l, &v)| l >= 2 && l >= l_range.0 && l <= l_range.1 && v > 0.0)
        .map(|(&l, &v)| {
            (
                sphere_mode_eigenvalue(l, wavenumber),
                v,
                2.0 * l as f64 + 1.0,
            )
        })
        .collect();
    if data.len() < 2 {
        return (f64::NAN, f64::NAN);
    }
    let pole = -data.iter().map(|d| d.0).fold(f64::INFINITY, f64::min);
    // For a given σ̄: model = s·a_l with s = 1/κ; minimise Σ w (1 − s a_l/v_l)².
    let evaluate = |sigma_bar: f64| -> (f64, f64) {
        let z: Vec<(f64, f64)> = data
            .iter()
            .map(|&(big_l, v, w)| (kT / ((big_l - 2.0) * (big_l + sigma_bar)) / v, w))
            .collect();
        let s = z.iter().map(|(z, w)| w * z).sum::<f64>()
            / z.iter().map(|(z, w)| w * z * z).sum::<f64>();
        let cost = z.iter().map(|(z, w)| w * (1.0 - s * z).powi(2)).sum();
        (cost, s)
    };
    let sigma_of = |t: f64| pole + t.exp();
    let (t_lo, t_hi, steps) = (1e-6f64.ln(), 1e8f64.ln(), 600usize);
    let dt = (t_hi - t_lo) / steps as f64;
    let best_k = (0..=steps)
        .map(|k| (k, evaluate(sigma_of(t_lo + k as f64 * dt)).0))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(k, _)| k)
        .unwrap_or(0);
    // Golden section on the bracket around the best grid point.
    let (mut a, mut b) = (
        t_lo + best_k.saturating_sub(1) as f64 * dt,
        t_lo + (best_k + 1).min(steps) as f64 * dt,
    );
    let g = (5f64.sqrt() - 1.0) / 2.0;
    let mut c = b - g * (b - a);
    let mut d = a + g * (b - a);
    let (mut fc, mut fd) = (evaluate(sigma_of(c)).0, evaluate(sigma_of(d)).0);
    for _ in 0..100 {
        if fc < fd {
            b = d;
            d = c;
            fd = fc;
            c = b - g * (b - a);
            fc = evaluate(sigma_of(c)).0;
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + g * (b - a);
            fd = evaluate(sigma_of(d)).0;
        }
    }
    let sigma_bar = sigma_of(0.5 * (a + b));
    let s = evaluate(sigma_bar).1;
    (1.0 / s, sigma_bar)
}

#[cfg(test)]
mod tests;
