//! The polygon discretisation ([`Parametrization::Polygon`](super::Parametrization)):
//! `N` equal straight segments with angles `θ_j` ([`PolygonModel`]).

use super::model::{Eval, Model};
use std::f64::consts::PI;

/// Applies the same `r(s) − s·r(1)` correction as the energy so the last point is on the
/// axis (the residual is at the solver tolerance).
pub(super) fn close_contour(points: &mut [[f64; 2]]) {
    let last = points.len() - 1;
    let end = points[last][0];
    for (i, p) in points.iter_mut().enumerate() {
        p[0] -= end * i as f64 / last as f64;
    }
}

/// `N` equal segments of length `h = 1/N` with angles `θ_j ≈ ψ((j + ½) h)`. Symmetric
/// contours keep only `θ_0 … θ_{N/2−1}` and mirror `θ_{N−1−j} = π − θ_j`.
pub(super) struct PolygonModel {
    pub(super) n: usize,
    pub(super) symmetric: bool,
}

impl PolygonModel {
    pub(super) fn new(n: usize, symmetric: bool) -> Self {
        assert!(n.is_multiple_of(2), "polygon needs an even segment count");
        PolygonModel { n, symmetric }
    }

    pub(super) fn full_angles(&self, x: &[f64]) -> Vec<f64> {
        if !self.symmetric {
            return x.to_vec();
        }
        let mut t = vec![0.0; self.n];
        for (j, &xj) in x.iter().enumerate() {
            t[j] = xj;
            t[self.n - 1 - j] = PI - xj;
        }
        t
    }

    /// Radii at the vertices with the closure correction, and the raw end radius `r_N`.
    pub(super) fn radii(&self, theta: &[f64]) -> (Vec<f64>, f64) {
        let h = 1.0 / self.n as f64;
        let mut r = vec![0.0; self.n + 1];
        for j in 0..self.n {
            r[j + 1] = r[j] + h * theta[j].cos();
        }
        let end = r[self.n];
        for (i, ri) in r.iter_mut().enumerate() {
            *ri -= end * i as f64 / self.n as f64;
        }
        (r, end)
    }

    /// Folds a gradient over all `θ_j` onto the model's variables.
    pub(super) fn fold(&self, g: Vec<f64>) -> Vec<f64> {
        if !self.symmetric {
            return g;
        }
        (0..self.n / 2).map(|j| g[j] - g[self.n - 1 - j]).collect()
    }
}

impl Model for PolygonModel {
    fn dim(&self) -> usize {
        if self.symmetric {
            self.n / 2
        } else {
            self.n
        }
    }

    fn needs_closure(&self) -> bool {
        !self.symmetric
    }

    fn eval(&self, x: &[f64], gradients: bool) -> Option<Eval> {
        let n = self.n;
        let h = 1.0 / n as f64;
        let theta = self.full_angles(x);
        let (r, closure) = self.radii(&theta);
        if r[1..n].iter().any(|&ri| ri <= 0.0 || !ri.is_finite()) {
            return None;
        }
        // Per-vertex energy (trapezoid rule; the poles carry zero weight since the
        // integrand ~ 4ψ'² r vanishes there) and its partials.
        let mut iw = 0.0;
        let mut ge_local = vec![0.0; n];
        let mut ge_r = vec![0.0; n + 1];
        for i in 1..n {
            let kappa = (theta[i] - theta[i - 1]) / h;
            let mid = 0.5 * (theta[i] + theta[i - 1]);
            let (sm, cm) = mid.sin_cos();
            let q = kappa * r[i] + sm;
            iw += h * q * q / r[i];
            let d_s = h * q / r[i] * cm; // ∂/∂S · ∂S/∂θ (each side)
            ge_local[i] += 2.0 * q + d_s;
            ge_local[i - 1] += -2.0 * q + d_s;
            ge_r[i] = h * q * (kappa * r[i] - sm) / (r[i] * r[i]);
        }
        // Polar caps [0, h/2] and [1 − h/2, 1]: both curvatures equal the ghost-point
        // curvature 2θ_0/h (resp. 2(π − θ_{N−1})/h), so ∫ 4κ² s ds = 2θ_0². Without them a
        // conical tip at a pole would cost nothing (its vertex has zero trapezoid weight)
        // and the minimiser would exploit it; for smooth contours they are an O(h²) term.
        let south = PI - theta[n - 1];
        iw += 2.0 * theta[0] * theta[0] + 2.0 * south * south;
        ge_local[0] += 4.0 * theta[0];
        ge_local[n - 1] -= 4.0 * south;
        let ia: f64 = h * r[1..n].iter().sum::<f64>();
        // I_M = ∫(ψ′r + sin ψ) ds by the same vertex rule. Its integrand vanishes at the
        // poles like 2ψ′s, so no cap term is needed (a conical tip has finite M).
        let mut im = 0.0;
        let mut gm_local = vec![0.0; n];
        let mut gm_r = vec![0.0; n + 1];
        for i in 1..n {
            let kappa = (theta[i] - theta[i - 1]) / h;
            let (sm, cm) = (0.5 * (theta[i] + theta[i - 1])).sin_cos();
            im += h * (kappa * r[i] + sm);
            gm_local[i] += r[i] + 0.5 * h * cm;
            gm_local[i - 1] += -r[i] + 0.5 * h * cm;
            gm_r[i] = h * kappa;
        }
        // Exact volume of the polygon of revolution: a cone frustum per segment.
        let mut iv = 0.0;
        let mut gv_local = vec![0.0; n];
        let mut gv_r = vec![0.0; n + 1];
        for j in 0..n {
            let (st, ct) = theta[j].sin_cos();
            let quad = r[j] * r[j] + r[j] * r[j + 1] + r[j + 1] * r[j + 1];
            iv += h * st * quad / 3.0;
            gv_local[j] += h * ct * quad / 3.0;
            gv_r[j] += h * st * (2.0 * r[j] + r[j + 1]) / 3.0;
            gv_r[j + 1] += h * st * (r[j] + 2.0 * r[j + 1]) / 3.0;
        }
        let values = Eval::from_integrals(iw, ia, iv, im, closure);
        if !gradients {
            return Some(values);
        }
        // ∂r_i/∂θ_j = −h sin θ_j ([j < i] − i/N): a suffix sum and one global sum.
        let pull = |local: &[f64], gr: &[f64], scale: f64| -> Vec<f64> {
            let weighted: f64 = gr
                .iter()
                .enumerate()
                .map(|(i, g)| g * i as f64 / n as f64)
                .sum();
            let mut suffix = 0.0;
            let mut out = vec![0.0; n];
            for j in (0..n).rev() {
                suffix += gr[j + 1];
                out[j] = scale * (local[j] - h * theta[j].sin() * (suffix - weighted));
            }
            out
        };
        let grad_e = self.fold(pull(&ge_local, &ge_r, 1.0 / 8.0));
        let ga_r: Vec<f64> = (0..=n)
            .map(|i| if i == 0 || i == n { 0.0 } else { h })
            .collect();
        let grad_ia = self.fold(pull(&vec![0.0; n], &ga_r, 1.0));
        let grad_iv = self.fold(pull(&gv_local, &gv_r, 1.0));
        let grad_im = self.fold(pull(&gm_local, &gm_r, 1.0));
        let grad_closure = self.fold(theta.iter().map(|t| -h * t.sin()).collect());
        Some(values.with_gradients(
            (ia, &grad_ia),
            (iv, &grad_iv),
            (im, &grad_im),
            grad_e,
            grad_closure,
        ))
    }

    fn project(&self, psi: &dyn Fn(f64) -> f64) -> Vec<f64> {
        let h = 1.0 / self.n as f64;
        (0..self.dim()).map(|j| psi((j as f64 + 0.5) * h)).collect()
    }

    fn psi(&self, x: &[f64], s: f64) -> f64 {
        // Linear interpolation between segment midpoints, with the ghost angles of the
        // smooth continuation through the poles (ψ odd about both ends).
        let theta = self.full_angles(x);
        let n = self.n;
        let u = s * n as f64 - 0.5;
        let at = |j: isize| -> f64 {
            if j < 0 {
                -theta[0]
            } else if j as usize >= n {
                2.0 * PI - theta[n - 1]
            } else {
                theta[j as usize]
            }
        };
        let j = u.floor() as isize;
        let f = u - j as f64;
        (1.0 - f) * at(j) + f * at(j + 1)
    }

    fn contour(&self, x: &[f64]) -> Vec<[f64; 2]> {
        let theta = self.full_angles(x);
        let (r, _) = self.radii(&theta);
        let h = 1.0 / self.n as f64;
        let mut z = 0.0;
        let mut out = Vec::with_capacity(self.n + 1);
        out.push([r[0], 0.0]);
        for j in 0..self.n {
            z -= h * theta[j].sin();
            out.push([r[j + 1], z]);
        }
        out
    }
}
