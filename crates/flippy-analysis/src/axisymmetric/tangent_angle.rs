//! The spectral discretisation ([`Parametrization::TangentAngle`](super::Parametrization)):
//! `ψ(t) = πt + Σ_k a_k sin(kπt)` with Gauss–Legendre integrals ([`SineModel`]).

use super::arc_map::{find_neck, ArcMap};
use super::model::{Eval, Model};
use super::polygon::close_contour;
use crate::spheroid::gauss_legendre;
use std::f64::consts::PI;

/// `ψ(t) = πt + Σ_k a_k sin(kπt)` in a parameter `t` related to the arc length by an
/// [`ArcMap`]; integrals by `n`-point Gauss–Legendre in `t`.
pub(super) struct SineModel {
    pub(super) modes: Vec<usize>,
    /// Quadrature nodes in `t`, their arc lengths `s(t_i)`, and the weights in `s`
    /// (`w_t σ`).
    pub(super) t: Vec<f64>,
    pub(super) s: Vec<f64>,
    pub(super) w: Vec<f64>,
    /// `1/σ_i`, converting `dψ/dt` to the curvature `dψ/ds`.
    pub(super) inv_sigma: Vec<f64>,
    /// Row-major `n × n`: `∫_0^{s(t_i)} f ds ≈ Σ_j cumulative[i n + j] f_j`.
    pub(super) cumulative: Vec<f64>,
    /// Row-major `n × K`: `sin(kπ t_i)` and `kπ cos(kπ t_i) / σ_i`.
    pub(super) sin_b: Vec<f64>,
    pub(super) dcos_b: Vec<f64>,
    pub(super) symmetric: bool,
    pub(super) map: ArcMap,
}

impl SineModel {
    pub(super) fn with_map(max_mode: usize, symmetric: bool, map: ArcMap) -> Self {
        // Up–down symmetry ψ(1 − s) = π − ψ(s) keeps only the even modes.
        let modes: Vec<usize> = (1..=max_mode)
            .filter(|k| !symmetric || k % 2 == 0)
            .collect();
        // cos ψ, sin ψ and 1/r are not band limited; 4K nodes resolve them far below the
        // truncation error of the sine series itself.
        let n = 4 * max_mode + 32;
        let (x, wx) = gauss_legendre(n);
        let t: Vec<f64> = x.iter().map(|x| 0.5 * (x + 1.0)).collect();
        let sigma: Vec<f64> = t.iter().map(|&t| map.sigma(t)).collect();
        let s: Vec<f64> = t.iter().map(|&t| map.arc(t)).collect();
        let w: Vec<f64> = wx.iter().zip(&sigma).map(|(w, g)| 0.5 * w * g).collect();
        let mut cumulative = legendre_cumulative_matrix(&x, &wx);
        for row in cumulative.chunks_mut(n) {
            for (c, g) in row.iter_mut().zip(&sigma) {
                *c *= g;
            }
        }
        let kdim = modes.len();
        let mut sin_b = vec![0.0; n * kdim];
        let mut dcos_b = vec![0.0; n * kdim];
        for i in 0..n {
            for (j, &k) in modes.iter().enumerate() {
                let kp = k as f64 * PI;
                sin_b[i * kdim + j] = (kp * t[i]).sin();
                dcos_b[i * kdim + j] = kp * (kp * t[i]).cos() / sigma[i];
            }
        }
        SineModel {
            modes,
            t,
            s,
            w,
            inv_sigma: sigma.iter().map(|g| 1.0 / g).collect(),
            cumulative,
            sin_b,
            dcos_b,
            symmetric,
            map,
        }
    }

    /// `ψ` as a function of the parameter `t`.
    pub(super) fn psi_t(&self, a: &[f64], t: f64) -> f64 {
        PI * t
            + self
                .modes
                .iter()
                .zip(a)
                .map(|(&k, a)| a * (k as f64 * PI * t).sin())
                .sum::<f64>()
    }

    /// Adjoint contraction: `Σ_i g_i ∂r_i/∂a` for `r_i = Σ_j (T_ij − s_i w_j) cos ψ_j`
    /// returns the per-node factor `β_j` with `Σ_i g_i ∂r_i/∂ψ_j = −sin ψ_j β_j`.
    pub(super) fn radius_adjoint(&self, g: &[f64]) -> Vec<f64> {
        let n = self.s.len();
        let gs: f64 = g.iter().zip(&self.s).map(|(g, s)| g * s).sum();
        let mut beta: Vec<f64> = self.w.iter().map(|w| -w * gs).collect();
        for (i, gi) in g.iter().enumerate() {
            let row = &self.cumulative[i * n..(i + 1) * n];
            for (b, t) in beta.iter_mut().zip(row) {
                *b += gi * t;
            }
        }
        beta
    }

    /// `Σ_j (alpha_j sin(kπ t_j) + gamma_j kπ cos(kπ t_j) / σ_j)` for every mode `k`.
    pub(super) fn to_modes(&self, alpha: &[f64], gamma: &[f64]) -> Vec<f64> {
        let kdim = self.modes.len();
        let mut out = vec![0.0; kdim];
        for i in 0..self.s.len() {
            let sb = &self.sin_b[i * kdim..(i + 1) * kdim];
            let db = &self.dcos_b[i * kdim..(i + 1) * kdim];
            for k in 0..kdim {
                out[k] += alpha[i] * sb[k] + gamma[i] * db[k];
            }
        }
        out
    }
}

/// Integration matrix of the polynomial interpolant through the Gauss–Legendre nodes,
/// mapped to `[0, 1]`: row `i` integrates from 0 to `t_i`. Built from the Legendre
/// expansion of the Lagrange basis and `∫_{−1}^x P_m = (P_{m+1} − P_{m−1}) / (2m + 1)`.
pub(super) fn legendre_cumulative_matrix(x: &[f64], wx: &[f64]) -> Vec<f64> {
    let n = x.len();
    // p[m][i] = P_m(x_i) for m = 0..=n.
    let mut p = vec![vec![0.0; n]; n + 1];
    for i in 0..n {
        p[0][i] = 1.0;
        p[1][i] = x[i];
        for m in 1..n {
            let mf = m as f64;
            p[m + 1][i] = ((2.0 * mf + 1.0) * x[i] * p[m][i] - mf * p[m - 1][i]) / (mf + 1.0);
        }
    }
    let mut t = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..n {
            let mut sum = 0.5 * (x[i] + 1.0);
            for m in 1..n {
                sum += 0.5 * p[m][j] * (p[m + 1][i] - p[m - 1][i]);
            }
            // Factor ½ maps the x-integral to t = (x + 1)/2.
            t[i * n + j] = 0.5 * wx[j] * sum;
        }
    }
    t
}

impl Model for SineModel {
    fn dim(&self) -> usize {
        self.modes.len()
    }

    fn needs_closure(&self) -> bool {
        !self.symmetric
    }

    fn eval(&self, a: &[f64], gradients: bool) -> Option<Eval> {
        let n = self.s.len();
        let kdim = self.modes.len();
        let mut psi = vec![0.0; n];
        let mut dpsi = vec![0.0; n];
        for i in 0..n {
            let sb = &self.sin_b[i * kdim..(i + 1) * kdim];
            let db = &self.dcos_b[i * kdim..(i + 1) * kdim];
            psi[i] = PI * self.t[i] + sb.iter().zip(a).map(|(b, a)| b * a).sum::<f64>();
            dpsi[i] = PI * self.inv_sigma[i] + db.iter().zip(a).map(|(b, a)| b * a).sum::<f64>();
        }
        let cs: Vec<f64> = psi.iter().map(|p| p.cos()).collect();
        let sn: Vec<f64> = psi.iter().map(|p| p.sin()).collect();
        let closure: f64 = self.w.iter().zip(&cs).map(|(w, c)| w * c).sum();
        let r: Vec<f64> = self
            .cumulative
            .chunks(n)
            .zip(&self.s)
            .map(|(row, s)| row.iter().zip(&cs).map(|(t, c)| t * c).sum::<f64>() - s * closure)
            .collect();
        if r.iter().any(|&ri| ri <= 0.0 || !ri.is_finite()) {
            return None;
        }
        let (mut ia, mut iv, mut iw, mut im) = (0.0, 0.0, 0.0, 0.0);
        for i in 0..n {
            let q = dpsi[i] * r[i] + sn[i];
            ia += self.w[i] * r[i];
            iv += self.w[i] * r[i] * r[i] * sn[i];
            iw += self.w[i] * q * q / r[i];
            im += self.w[i] * q;
        }
        let values = Eval::from_integrals(iw, ia, iv, im, closure);
        if !gradients {
            return Some(values);
        }
        // Each integral is Σ w_i f(ψ'_i, sin ψ_i, r_i); the r-dependence is pulled back to
        // the nodes' ψ by the adjoint of the cumulative integration.
        let grad_of = |fp: &[f64], fsn: &[f64], fr: &[f64]| -> Vec<f64> {
            let g: Vec<f64> = (0..n).map(|i| self.w[i] * fr[i]).collect();
            let beta = self.radius_adjoint(&g);
            let alpha: Vec<f64> = (0..n)
                .map(|i| self.w[i] * fsn[i] * cs[i] - sn[i] * beta[i])
                .collect();
            let gamma: Vec<f64> = (0..n).map(|i| self.w[i] * fp[i]).collect();
            self.to_modes(&alpha, &gamma)
        };
        let zeros = vec![0.0; n];
        let mut fp = vec![0.0; n];
        let mut fsn = vec![0.0; n];
        let mut fr = vec![0.0; n];
        for i in 0..n {
            let q = dpsi[i] * r[i] + sn[i];
            fp[i] = 2.0 * q / 8.0;
            fsn[i] = 2.0 * q / r[i] / 8.0;
            fr[i] = q * (dpsi[i] * r[i] - sn[i]) / (r[i] * r[i]) / 8.0;
        }
        let grad_e = grad_of(&fp, &fsn, &fr);
        let ones = vec![1.0; n];
        let grad_ia = grad_of(&zeros, &zeros, &ones);
        let fsn_v: Vec<f64> = r.iter().map(|r| r * r).collect();
        let fr_v: Vec<f64> = (0..n).map(|i| 2.0 * r[i] * sn[i]).collect();
        let grad_iv = grad_of(&zeros, &fsn_v, &fr_v);
        // I_M = Σ w (ψ′r + sin ψ).
        let grad_im = grad_of(&r, &ones, &dpsi);
        let alpha_c: Vec<f64> = (0..n).map(|i| -self.w[i] * sn[i]).collect();
        let grad_closure = self.to_modes(&alpha_c, &zeros);
        Some(values.with_gradients(
            (ia, &grad_ia),
            (iv, &grad_iv),
            (im, &grad_im),
            grad_e,
            grad_closure,
        ))
    }

    fn project(&self, psi: &dyn Fn(f64) -> f64) -> Vec<f64> {
        // Orthogonality of sin(kπt) on [0, 1]: a_k = 2∫(ψ(s(t)) − πt) sin(kπt) dt; the
        // quadrature weights in t are w_i / σ_i.
        let kdim = self.modes.len();
        let mut a = vec![0.0; kdim];
        for i in 0..self.s.len() {
            let d = psi(self.s[i]) - PI * self.t[i];
            let wt = self.w[i] * self.inv_sigma[i];
            for (k, ak) in a.iter_mut().enumerate() {
                *ak += 2.0 * wt * d * self.sin_b[i * kdim + k];
            }
        }
        a
    }

    fn psi(&self, a: &[f64], s: f64) -> f64 {
        self.psi_t(a, self.map.inverse(s))
    }

    fn contour(&self, a: &[f64]) -> Vec<[f64; 2]> {
        // Uniform in t, so the points crowd where the map refines (the neck). Sub-interval
        // Gauss rules: ψ is analytic, 16 nodes per step are exact to round-off.
        let points = 8 * self.modes.len().max(16) + 1;
        let (x, w) = gauss_legendre(16);
        let mut out = vec![[0.0, 0.0]];
        let (mut r, mut z) = (0.0, 0.0);
        let h = 1.0 / (points - 1) as f64;
        for p in 1..points {
            let mid = (p as f64 - 0.5) * h;
            for (xi, wi) in x.iter().zip(&w) {
                let t = mid + 0.5 * h * xi;
                let psi = self.psi_t(a, t);
                let ds = 0.5 * h * wi * self.map.sigma(t);
                r += ds * psi.cos();
                z -= ds * psi.sin();
            }
            out.push([r, z]);
        }
        close_contour(&mut out);
        out
    }

    fn remapped(&self, a: &[f64]) -> Option<Box<dyn Model>> {
        if self.symmetric {
            return None;
        }
        let neck = find_neck(&|s| self.psi(a, s))?;
        let fits = self.map.neck.is_some_and(|(s0, r0)| {
            (neck.0 - s0).abs() < 0.3 * r0.max(0.01) && (neck.1 / r0 - 1.0).abs() < 0.25
        });
        if fits {
            return None;
        }
        Some(Box::new(SineModel::with_map(
            *self.modes.last().unwrap_or(&1),
            false,
            ArcMap::for_neck(neck.0, neck.1),
        )))
    }
}
