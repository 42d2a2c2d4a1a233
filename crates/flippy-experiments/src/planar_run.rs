//! A Monte Carlo run of a periodic planar patch that measures its height
//! spectrum: the experiment behind the planar-spectrum test, the apparent-κ
//! table of the bending schemes and the spectrum figure.
//!
//! This module owns [`PlanarRun`] (what to simulate and sample), the projected
//! node areas used as height weights ([`projected_node_areas`]) and the
//! measured spectrum with honest error bars ([`PlanarSpectrum`]): every radial
//! bin keeps the time series of its per-snapshot mean power, whose
//! Flyvbjerg–Petersen block average gives the error and whose integrated
//! autocorrelation time says whether the run was long enough for that mode.

use std::time::Instant;

use flippy_analysis::spectrum::{
    fit_kappa_sigma, mean_lattice_spacing, planar_height_spectrum, Fit, Mode, RadialBin, Wavenumber,
};
use flippy_analysis::stats::{autocorrelation_time, block_average, SOKAL_WINDOW_C};
use flippy_core::energy::{BendingScheme, Energy};
use flippy_core::geometry::Membrane;
use flippy_core::mc::{McParams, Updater};
use flippy_core::mesh::{periodic_patch, Boundary, Mesh};

/// How node heights are weighted in `h_q = (1/N) Σ w_i h_i e^{−iq·x_i}`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HeightWeights {
    /// `w_i = 1`: right when nodes cover the plane uniformly.
    Uniform,
    /// `w_i ∝` the node's projected (barycentric) area on the xy plane, so the
    /// sum is the quadrature of `(1/A)∫ h e^{−iq·x} d²x` on the projected mesh.
    ProjectedArea,
}

/// What to simulate and how to sample it.
#[derive(Debug, Clone)]
pub struct PlanarRun {
    /// Lattice columns of the periodic patch.
    pub nx: usize,
    /// Lattice rows (even).
    pub ny: usize,
    /// Initial bond length; fixes the projected area per node for the whole run.
    pub spacing: f64,
    /// Input bending rigidity κ.
    pub kappa: f64,
    /// Bending discretization.
    pub scheme: BendingScheme,
    /// Input tension σ (energy σA on the true area); 0 for none.
    pub sigma: f64,
    /// Monte Carlo parameters (kT, bond window, step, seed).
    pub params: McParams,
    /// Move sweeps per flip sweep (1: the standard sweep). Flips keep the
    /// lattice fluid but do not move heights; fewer of them make the slow
    /// long-wavelength modes cheaper to sample. Each part keeps detailed
    /// balance, so any ratio samples the same distribution.
    pub moves_per_flip: u64,
    /// Move sweeps discarded before sampling.
    pub equilibration: u64,
    /// Snapshots taken.
    pub samples: usize,
    /// Move sweeps between snapshots.
    pub every: u64,
    /// Largest wave index |nx|, |ny| computed.
    pub n_max: usize,
    /// Height estimator.
    pub weights: HeightWeights,
}

/// One radial bin of the measured spectrum.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpectrumBin {
    /// Mean `|q|` of the bin's modes.
    pub q: f64,
    /// `⟨|h_q|²⟩` over the bin's modes and all snapshots.
    pub mean: f64,
    /// Block-averaged standard error of `mean` (correlations in time included).
    pub std_error: f64,
    /// Independent modes in the bin.
    pub modes: usize,
    /// Integrated autocorrelation time of the bin's per-snapshot power, in sweeps.
    pub tau_sweeps: f64,
    /// Whether the run spans ≥ 50 autocorrelation times of this bin and its
    /// blocking analysis found a plateau.
    pub reliable: bool,
}

/// Result of [`PlanarRun::run`].
#[derive(Debug, Clone)]
pub struct PlanarSpectrum {
    /// Box side along x.
    pub lx: f64,
    /// Box side along y.
    pub ly: f64,
    /// Nodes of the patch.
    pub n_nodes: usize,
    /// Radial bins, ascending in q.
    pub bins: Vec<SpectrumBin>,
    /// Sweeps per second of wall-clock time over the whole run.
    pub sweeps_per_second: f64,
    /// Accepted fraction of node moves.
    pub move_acceptance: f64,
    /// Accepted fraction of flips.
    pub flip_acceptance: f64,
    /// Total move sweeps run (equilibration included).
    pub sweeps: u64,
}

impl PlanarSpectrum {
    /// The patch's own lattice wavenumber: the perfect triangular lattice at
    /// the patch's mean spacing (see [`Wavenumber`]).
    pub fn lattice(&self) -> Wavenumber {
        Wavenumber::TriangularLattice {
            spacing: mean_lattice_spacing(self.lx * self.ly, self.n_nodes),
        }
    }

    /// Fits `kT/(A⟨|h_q|²⟩) = κk⁴ + σk²` to the bins with `q_min < q < q_max`,
    /// weighted by their block-averaged errors, with `k² = wavenumber.squared(q)`
    /// ([`Wavenumber::Continuum`] for `q²`, [`PlanarSpectrum::lattice`] to
    /// remove the lattice's finite-q bias).
    #[allow(non_snake_case)]
    pub fn fit(&self, kT: f64, q_min: f64, q_max: f64, wavenumber: Wavenumber) -> Fit {
        let bins: Vec<RadialBin> = self
            .bins
            .iter()
            .filter(|b| b.q > q_min)
            .map(|b| (b.q, b.mean, b.std_error, b.modes))
            .collect();
        fit_kappa_sigma(&bins, kT, self.lx * self.ly, q_max, wavenumber)
    }

    /// The continuum prediction `kT/(A(κq⁴ + σq²))` at `q`.
    #[allow(non_snake_case)]
    pub fn helfrich(&self, q: f64, kT: f64, kappa: f64, sigma: f64) -> f64 {
        kT / (self.lx * self.ly * (kappa * q.powi(4) + sigma * q * q))
    }
}

/// The height modes of a periodic patch as it is now, in its current box:
/// [`planar_height_spectrum`] of the node positions with `weights`. Errors on
/// a mesh without a box, and on one folded over so far that its projected
/// node areas sum to ≤ 0 (no height field to take the spectrum of).
pub fn mesh_height_spectrum(
    mesh: &Mesh,
    weights: HeightWeights,
    n_max: usize,
) -> Result<Vec<Mode>, String> {
    let Boundary::Periodic { lx, ly } = mesh.boundary() else {
        return Err("needs a periodic patch (periodic_patch)".into());
    };
    let pts: Vec<[f64; 3]> = mesh.positions().iter().map(|p| [p.x, p.y, p.z]).collect();
    let w = match weights {
        HeightWeights::Uniform => None,
        HeightWeights::ProjectedArea => {
            let w = projected_node_areas(mesh);
            if w.iter().sum::<f64>() <= 0.0 {
                return Err("the patch has folded over (projected area ≤ 0)".into());
            }
            Some(w)
        }
    };
    Ok(planar_height_spectrum(&pts, w.as_deref(), lx, ly, n_max))
}

/// Projected area of each node on the xy plane: a third of the signed
/// projected area of each incident triangle (minimum image across the box).
/// For a patch that does not fold over, the areas sum to `lx·ly`.
pub fn projected_node_areas(mesh: &Mesh) -> Vec<f64> {
    let mut a = vec![0.0; mesh.n_nodes()];
    for [i, j, k] in mesh.triangles() {
        let (i, j, k) = (i as usize, j as usize, k as usize);
        let (e1, e2) = (mesh.delta(i, j), mesh.delta(i, k));
        let third = (e1.x * e2.y - e1.y * e2.x) / 6.0;
        a[i] += third;
        a[j] += third;
        a[k] += third;
    }
    a
}

impl PlanarRun {
    /// Runs the simulation and measures the spectrum. Errors name the bad
    /// input (patch size, MC parameters).
    pub fn run(&self) -> Result<PlanarSpectrum, String> {
        if self.samples < 16 {
            return Err(format!(
                "planar spectrum run needs at least 16 samples, got {}",
                self.samples
            ));
        }
        let mut m = Membrane::new(
            periodic_patch(self.nx, self.ny, self.spacing).map_err(|e| e.to_string())?,
        );
        let Boundary::Periodic { lx, ly } = m.mesh().boundary() else {
            unreachable!("periodic_patch builds a periodic mesh")
        };
        let energy = Energy {
            kappa: Some(self.kappa),
            scheme: self.scheme,
            tension: (self.sigma != 0.0).then_some(self.sigma),
            ..Energy::default()
        };
        let mut mc = Updater::new(&m, energy, self.params.clone())?;
        if self.moves_per_flip == 0 {
            return Err("planar spectrum run: moves_per_flip must be at least 1".into());
        }
        let mut move_sweeps = 0u64;
        let mut step = |mc: &mut Updater, m: &mut Membrane| -> Result<(), String> {
            mc.move_sweep(m)?;
            move_sweeps += 1;
            if move_sweeps.is_multiple_of(self.moves_per_flip) {
                mc.flip_sweep(m)?;
            }
            mc.count_sweep();
            Ok(())
        };
        let t0 = Instant::now();
        for _ in 0..self.equilibration {
            step(&mut mc, &mut m)?;
        }
        mc.reset_stats();
        // Per bin: q, mode count and the per-snapshot mean power.
        let mut keys: Vec<(f64, usize)> = Vec::new();
        let mut series: Vec<Vec<f64>> = Vec::new();
        for _ in 0..self.samples {
            for _ in 0..self.every {
                step(&mut mc, &mut m)?;
            }
            let modes = mesh_height_spectrum(m.mesh(), self.weights, self.n_max)
                .map_err(|e| format!("planar spectrum run: {e}"))?;
            let mut snap: Vec<(f64, f64, usize)> = Vec::new();
            for md in modes.iter().filter(|md| md.is_independent()) {
                match snap.iter_mut().find(|s| (s.0 - md.q).abs() <= 1e-9 * md.q) {
                    Some(s) => {
                        s.1 += md.power;
                        s.2 += 1;
                    }
                    None => snap.push((md.q, md.power, 1)),
                }
            }
            snap.sort_by(|a, b| a.0.total_cmp(&b.0));
            if keys.is_empty() {
                keys = snap.iter().map(|s| (s.0, s.2)).collect();
                series = vec![Vec::with_capacity(self.samples); keys.len()];
            }
            for (k, s) in snap.iter().enumerate() {
                series[k].push(s.1 / s.2 as f64);
            }
        }
        let elapsed = t0.elapsed().as_secs_f64();
        let bins = keys
            .iter()
            .zip(&series)
            .map(|(&(q, modes), x)| {
                let ba = block_average(x);
                let tau = autocorrelation_time(x, SOKAL_WINDOW_C);
                SpectrumBin {
                    q,
                    mean: ba.mean,
                    std_error: ba.std_error,
                    modes,
                    tau_sweeps: tau.tau * self.every as f64,
                    reliable: tau.reliable && ba.converged,
                }
            })
            .collect();
        let sweeps = mc.sweeps();
        Ok(PlanarSpectrum {
            lx,
            ly,
            n_nodes: m.n_nodes(),
            bins,
            sweeps_per_second: sweeps as f64 / elapsed.max(1e-9),
            move_acceptance: mc.stats().moves.acceptance(),
            flip_acceptance: mc.stats().flips.acceptance(),
            sweeps,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn projected_areas_sum_to_the_box() {
        let mut m = Membrane::new(periodic_patch(8, 8, 1.2).unwrap());
        let Boundary::Periodic { lx, ly } = m.mesh().boundary() else {
            unreachable!()
        };
        // Tilt and shift a few nodes: the projection still tiles the box.
        let pos: Vec<_> = m
            .mesh()
            .positions()
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let s = 0.2 * ((i * 7 % 5) as f64 - 2.0) / 2.0;
                flippy_core::mesh::Vec3::new(p.x + s, p.y - 0.5 * s, p.z + s)
            })
            .collect();
        m.set_positions(pos);
        let a = projected_node_areas(m.mesh());
        let total: f64 = a.iter().sum();
        assert!(
            (total - lx * ly).abs() < 1e-9 * lx * ly,
            "{total} vs {}",
            lx * ly
        );
        assert!(a.iter().all(|&x| x > 0.0));
    }

    #[test]
    fn a_short_run_gives_finite_bins() {
        let run = PlanarRun {
            nx: 8,
            ny: 8,
            spacing: 1.3,
            kappa: 10.0,
            scheme: BendingScheme::Meyer,
            sigma: 0.1,
            params: McParams::default(),
            moves_per_flip: 2,
            equilibration: 5,
            samples: 16,
            every: 1,
            n_max: 2,
            weights: HeightWeights::ProjectedArea,
        };
        let s = run.run().unwrap();
        assert!(!s.bins.is_empty());
        assert!(s.bins.iter().all(|b| b.mean > 0.0 && b.q > 0.0));
        assert!(s.bins.windows(2).all(|w| w[0].q < w[1].q));
        // Uniform weights measure the same modes.
        let u = PlanarRun {
            weights: HeightWeights::Uniform,
            ..run.clone()
        }
        .run()
        .unwrap();
        assert_eq!(u.bins.len(), s.bins.len());
        assert!(u
            .bins
            .iter()
            .zip(&s.bins)
            .all(|(a, b)| a.q == b.q && a.mean > 0.0));
        let e = PlanarRun {
            samples: 15,
            ..run.clone()
        }
        .run()
        .unwrap_err();
        assert_eq!(e, "planar spectrum run needs at least 16 samples, got 15");
        let e = PlanarRun {
            moves_per_flip: 0,
            ..run
        }
        .run()
        .unwrap_err();
        assert!(e.contains("moves_per_flip must be at least 1"), "{e}");
    }

    /// Bins that lie exactly on `kT/(A(κq⁴ + σq²))` give back κ and σ.
    #[test]
    #[allow(non_snake_case)]
    fn fit_recovers_the_helfrich_spectrum() {
        let (kT, kappa, sigma) = (1.0, 12.0, 0.3);
        let mut s = PlanarSpectrum {
            lx: 20.0,
            ly: 17.0,
            n_nodes: 400,
            bins: Vec::new(),
            sweeps_per_second: 1.0,
            move_acceptance: 0.5,
            flip_acceptance: 0.5,
            sweeps: 1,
        };
        let q1 = 2.0 * std::f64::consts::PI / 20.0;
        s.bins = (1..=6)
            .map(|k| {
                let q = q1 * k as f64;
                let mean = s.helfrich(q, kT, kappa, sigma);
                SpectrumBin {
                    q,
                    mean,
                    std_error: 0.02 * mean,
                    modes: 4,
                    tau_sweeps: 1.0,
                    reliable: true,
                }
            })
            .collect();
        let q = s.bins[2].q;
        assert_eq!(
            s.helfrich(q, kT, kappa, sigma),
            kT / (20.0 * 17.0 * (kappa * q.powi(4) + sigma * q * q))
        );
        let f = s.fit(kT, 0.5 * q1, 10.0, Wavenumber::Continuum);
        assert_eq!(f.n_points, 6);
        assert!((f.kappa - kappa).abs() < 1e-9 * kappa, "{f:?}");
        assert!((f.sigma - sigma).abs() < 1e-9, "{f:?}");
        // q_min above the first bin leaves it out.
        assert_eq!(s.fit(kT, 1.5 * q1, 10.0, Wavenumber::Continuum).n_points, 5);
    }
}
