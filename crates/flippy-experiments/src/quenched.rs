//! The exact harmonic height spectrum of a flat periodic patch whose in-plane
//! node positions and connectivity are frozen.
//!
//! On a flat mesh the Meyer curvature vectors are linear in the node heights to
//! first order, K_i^z = Σ_j C_ij h_j, so the bending energy is the quadratic
//! form ½ hᵀ M h with M = κ Cᵀ diag(A) C. Its Gaussian equilibrium has
//! ⟨h hᵀ⟩ = kT M⁺, and any linear estimator h_q = c_qᴴ h then has
//! ⟨|h_q|²⟩ = kT c_qᴴ M⁺ c_q — the spectrum a Monte Carlo run of this one lattice
//! would converge to if the energy were exactly harmonic and the nodes moved
//! only along z. Comparing it with a measured spectrum separates what the
//! lattice (discretization, disorder, estimator) does from what thermal
//! nonlinearity and in-plane motion do. Dense O(N³): meant for a few thousand
//! nodes at most.

use crate::planar_run::{projected_node_areas, HeightWeights};
use flippy_core::geometry::Membrane;
use flippy_core::mesh::{Boundary, Mesh, Vec3};
use nalgebra::{DMatrix, DVector};
use std::f64::consts::PI;

/// One Fourier mode of the frozen-lattice spectrum.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuenchedMode {
    /// Mode indices: `q = 2π (nx/lx, ny/ly)`.
    pub nx: i32,
    /// See `nx`.
    pub ny: i32,
    /// `|q|`.
    pub q: f64,
    /// `⟨|h_q|²⟩` at kT = 1 with `h_q = (1/N) Σ w_i (h_i − h̄) e^{−iq·x_i}`, the
    /// convention of [`flippy_analysis::spectrum::planar_height_spectrum`].
    pub variance: f64,
}

/// The node positions of `mesh` projected onto the plane z = 0 (in-plane
/// positions kept): the flat lattice of a fluctuating patch.
pub fn flat_positions(mesh: &Mesh) -> Vec<Vec3> {
    mesh.positions()
        .iter()
        .map(|p| Vec3::new(p.x, p.y, 0.0))
        .collect()
}

/// The frozen-lattice spectrum of `m` (a periodic patch; its heights are set
/// to zero first, in-plane positions kept) for bending rigidity `kappa` and
/// all independent modes with `|nx|, |ny| ≤ n_max`.
///
/// # Errors
/// If the mesh is not periodic or the Hessian is not positive on the
/// non-uniform modes (a degenerate lattice).
pub fn quenched_height_spectrum(
    m: &Membrane,
    kappa: f64,
    n_max: usize,
    weights: HeightWeights,
) -> Result<Vec<QuenchedMode>, String> {
    let Boundary::Periodic { lx, ly } = m.mesh().boundary() else {
        return Err("the frozen-lattice spectrum needs a periodic patch".into());
    };
    let mut m = m.clone();
    let n = m.n_nodes();
    let flat = flat_positions(m.mesh());
    m.set_positions(flat.clone());
    let area: Vec<f64> = (0..n).map(|i| m.node(i).area).collect();
    // C_ij = ∂K_i^z/∂h_j by a central difference: K^z is odd in h on a flat mesh,
    // so the error is O(δ²) relative, far below anything measured.
    let delta = 1e-5;
    let mut c = DMatrix::<f64>::zeros(n, n);
    for j in 0..n {
        let base = flat[j];
        m.set_position(j, base + Vec3::new(0.0, 0.0, delta));
        let plus: Vec<f64> = (0..n).map(|i| m.node(i).curvature.z).collect();
        m.set_position(j, base - Vec3::new(0.0, 0.0, delta));
        for i in 0..n {
            c[(i, j)] = (plus[i] - m.node(i).curvature.z) / (2.0 * delta);
        }
        m.set_position(j, base);
    }
    let hess = c.transpose() * DMatrix::from_diagonal(&DVector::from_vec(area)) * &c * kappa;
    // The uniform translation is the only zero mode. Adding a penalty on it makes
    // M invertible without changing M⁺ on the estimator vectors, which are
    // orthogonal to it (the weighted mean height is subtracted).
    let reg = hess + DMatrix::from_element(n, n, 1.0 / n as f64);
    let g = reg
        .cholesky()
        .ok_or("frozen-lattice Hessian is not positive (degenerate lattice)")?
        .inverse();

    let raw = match weights {
        HeightWeights::Uniform => vec![1.0; n],
        HeightWeights::ProjectedArea => projected_node_areas(m.mesh()),
    };
    let total: f64 = raw.iter().sum();
    // (1/N) Σ w_i with w rescaled to sum N is Σ (w_i / Σw).
    let w: Vec<f64> = raw.iter().map(|x| x / total).collect();
    let nm = n_max as i32;
    let mut out = Vec::new();
    for nx in 0..=nm {
        for ny in -nm..=nm {
            if nx == 0 && ny <= 0 {
                continue;
            }
            let (qx, qy) = (2.0 * PI * nx as f64 / lx, 2.0 * PI * ny as f64 / ly);
            let phase: Vec<(f64, f64)> = flat
                .iter()
                .map(|p| {
                    let (s, c) = (qx * p.x + qy * p.y).sin_cos();
                    (c, -s)
                })
                .collect();
            let (sr, si) = phase
                .iter()
                .zip(&w)
                .fold((0.0, 0.0), |s, (e, wi)| (s.0 + wi * e.0, s.1 + wi * e.1));
            let re = DVector::from_iterator(n, phase.iter().zip(&w).map(|(e, wi)| wi * (e.0 - sr)));
            let im = DVector::from_iterator(n, phase.iter().zip(&w).map(|(e, wi)| wi * (e.1 - si)));
            out.push(QuenchedMode {
                nx,
                ny,
                q: qx.hypot(qy),
                variance: re.dot(&(&g * &re)) + im.dot(&(&g * &im)),
            });
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use flippy_core::mesh::periodic_patch;

    /// On the perfect triangular lattice the frozen spectrum of the longest
    /// mode is the continuum kT/(lx ly κ q⁴) up to the lattice Laplacian's
    /// correction: the static energy factor at q·a = 0.26 is 0.992
    /// (docs/apparent_kappa.md), so the ratio must be 1/0.992 within 0.5 %.
    #[test]
    fn perfect_lattice_longest_mode_is_the_continuum() {
        let m = Membrane::new(periodic_patch(12, 12, 1.3).unwrap());
        let Boundary::Periodic { lx, ly } = m.mesh().boundary() else {
            unreachable!()
        };
        let kappa = 20.0;
        let s = quenched_height_spectrum(&m, kappa, 1, HeightWeights::Uniform).unwrap();
        let first = s.iter().find(|md| md.nx == 1 && md.ny == 0).unwrap();
        let ratio = kappa * first.q.powi(4) * lx * ly * first.variance;
        let qa = first.q * 1.3;
        let expected = 1.0 / (1.0 - qa * qa / 8.0);
        assert!(
            (ratio / expected - 1.0).abs() < 5e-3,
            "ratio {ratio} vs {expected}"
        );
    }
}
