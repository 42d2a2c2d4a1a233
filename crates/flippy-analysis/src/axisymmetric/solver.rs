//! The constrained Newton (SQP) solver: minimises the reduced energy at fixed reduced
//! volume (and closure where it is a constraint) on the Karush–Kuhn–Tucker system, with an
//! ℓ₁ merit line search and a second-order correction.

use super::model::{Eval, Model};
use super::AxisymmetricError;
use nalgebra::{DMatrix, DVector};

/// A converged constrained minimum.
pub(super) struct Solution {
    pub(super) x: Vec<f64>,
    pub(super) e: f64,
    pub(super) iterations: usize,
}

pub(super) const MAX_ITERATIONS: usize = 80;
/// A continuation step from a good prediction converges in well under this; more means
/// the step is too long (or the branch has ended), and a shorter step is cheaper.
pub(super) const STEP_ITERATIONS: usize = 25;
/// Stationarity (∞-norm of the Lagrangian gradient) and feasibility tolerances.
pub(super) const TOL_GRADIENT: f64 = 1e-9;
pub(super) const TOL_CONSTRAINT: f64 = 1e-12;

pub(super) fn constraints(m: &dyn Model, ev: &Eval, v_target: f64) -> Vec<f64> {
    let mut c = vec![ev.v - v_target];
    if m.needs_closure() {
        c.push(ev.closure);
    }
    c
}

pub(super) fn jacobian<'a>(m: &dyn Model, ev: &'a Eval) -> Vec<&'a [f64]> {
    let mut j = vec![ev.grad_v.as_slice()];
    if m.needs_closure() {
        j.push(ev.grad_closure.as_slice());
    }
    j
}

/// Gradient of the Lagrangian `e + Σ λ_i c_i`.
pub(super) fn lagrangian_gradient(m: &dyn Model, ev: &Eval, lambda: &[f64]) -> Vec<f64> {
    let mut g = ev.grad_e.clone();
    for (row, l) in jacobian(m, ev).into_iter().zip(lambda) {
        for (gi, ri) in g.iter_mut().zip(row) {
            *gi += l * ri;
        }
    }
    g
}

/// Least-squares multipliers `argmin |∇e + Jᵀλ|`.
pub(super) fn multipliers(m: &dyn Model, ev: &Eval) -> Vec<f64> {
    let j = jacobian(m, ev);
    let k = j.len();
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    let jj = DMatrix::from_fn(k, k, |a, b| dot(j[a], j[b]));
    let rhs = DVector::from_fn(k, |a, _| -dot(j[a], &ev.grad_e));
    match jj.lu().solve(&rhs) {
        Some(l) => l.iter().copied().collect(),
        None => vec![0.0; k],
    }
}

/// Hessian of the Lagrangian by central differences of its analytic gradient.
pub(super) fn lagrangian_hessian(m: &dyn Model, x: &[f64], lambda: &[f64]) -> Option<DMatrix<f64>> {
    const STEP: f64 = 1e-5;
    let n = x.len();
    let mut h = DMatrix::zeros(n, n);
    let mut xp = x.to_vec();
    for k in 0..n {
        xp[k] = x[k] + STEP;
        let gp = lagrangian_gradient(m, &m.eval(&xp, true)?, lambda);
        xp[k] = x[k] - STEP;
        let gm = lagrangian_gradient(m, &m.eval(&xp, true)?, lambda);
        xp[k] = x[k];
        for i in 0..n {
            h[(i, k)] = (gp[i] - gm[i]) / (2.0 * STEP);
        }
    }
    Some((&h + h.transpose()) * 0.5)
}

/// Minimises `e` at reduced volume `v_target` (and closure where needed) from `x0`.
pub(super) fn minimise(
    m: &dyn Model,
    x0: &[f64],
    v_target: f64,
    max_iterations: usize,
) -> Result<Solution, AxisymmetricError> {
    let mut x = x0.to_vec();
    let n = m.dim();
    let mut mu = 1.0_f64; // ℓ₁ penalty weight of the merit function
    let merit = |ev: &Eval, mu: f64| -> f64 {
        ev.e + mu
            * constraints(m, ev, v_target)
                .iter()
                .map(|c| c.abs())
                .sum::<f64>()
    };
    for it in 0..max_iterations {
        let ev = m.eval(&x, true).ok_or(AxisymmetricError::InvalidStart)?;
        let c = constraints(m, &ev, v_target);
        let lambda = multipliers(m, &ev);
        let residual = lagrangian_gradient(m, &ev, &lambda)
            .iter()
            .fold(0.0_f64, |a, g| a.max(g.abs()));
        let infeasibility = c.iter().fold(0.0_f64, |a, c| a.max(c.abs()));
        if residual < TOL_GRADIENT && infeasibility < TOL_CONSTRAINT {
            return Ok(Solution {
                x,
                e: ev.e,
                iterations: it,
            });
        }
        let hess = lagrangian_hessian(m, &x, &lambda).ok_or(AxisymmetricError::HessianProbe)?;
        let jac = jacobian(m, &ev);
        let k = jac.len();
        // Levenberg shift until the step has positive curvature: keeps the iteration a
        // descent method where the Hessian is indefinite far from a minimum.
        let scale = hess.diagonal().amax().max(1e-8);
        let mut tau = 0.0;
        let mut step = None;
        for _ in 0..40 {
            let mut kkt = DMatrix::zeros(n + k, n + k);
            kkt.view_mut((0, 0), (n, n)).copy_from(&hess);
            for i in 0..n {
                kkt[(i, i)] += tau;
            }
            for (a, row) in jac.iter().enumerate() {
                for i in 0..n {
                    kkt[(n + a, i)] = row[i];
                    kkt[(i, n + a)] = row[i];
                }
            }
            let rhs = DVector::from_fn(n + k, |i, _| if i < n { -ev.grad_e[i] } else { -c[i - n] });
            if let Some(sol) = kkt.lu().solve(&rhs) {
                let dx = DVector::from_fn(n, |i, _| sol[i]);
                let curvature = dx.dot(&(&hess * &dx)) + tau * dx.norm_squared();
                if curvature > 1e-12 * scale * dx.norm_squared()
                    && sol.iter().all(|s| s.is_finite())
                {
                    step = Some((dx, (0..k).map(|a| sol[n + a]).collect::<Vec<_>>()));
                    break;
                }
            }
            tau = if tau == 0.0 { 1e-6 * scale } else { tau * 10.0 };
        }
        let (dx, new_lambda) = step.ok_or(AxisymmetricError::NoDescent)?;
        let max_l = new_lambda.iter().fold(0.0_f64, |a, l| a.max(l.abs()));
        mu = mu.max(1.5 * max_l + 1e-3);
        let phi0 = merit(&ev, mu);
        let slope = ev
            .grad_e
            .iter()
            .zip(dx.iter())
            .map(|(g, d)| g * d)
            .sum::<f64>()
            - mu * c.iter().map(|c| c.abs()).sum::<f64>();
        let dx_max = dx.amax();
        let mut alpha = (1.0_f64).min(0.5 / dx_max.max(1e-300));
        let mut accepted = None;
        while alpha > 1e-10 {
            let trial: Vec<f64> = x
                .iter()
                .zip(dx.iter())
                .map(|(x, d)| x + alpha * d)
                .collect();
            if let Some(et) = m.eval(&trial, false) {
                let phi = merit(&et, mu);
                // In the quadratic regime the merit difference drowns in round-off.
                if phi <= phi0 + 1e-4 * alpha * slope.min(0.0) || alpha * dx_max < 1e-7 {
                    accepted = Some(trial);
                    break;
                }
                if alpha == 1.0 {
                    // Second-order correction against the Maratos effect: project the
                    // full step back onto the linearised constraints.
                    let ct = constraints(m, &et, v_target);
                    let jj = DMatrix::from_fn(k, k, |a, b| {
                        jac[a].iter().zip(jac[b]).map(|(p, q)| p * q).sum::<f64>()
                    });
                    if let Some(y) = jj.lu().solve(&DVector::from_fn(k, |a, _| -ct[a])) {
                        let soc: Vec<f64> = (0..n)
                            .map(|i| trial[i] + (0..k).map(|a| jac[a][i] * y[a]).sum::<f64>())
                            .collect();
                        if let Some(es) = m.eval(&soc, false) {
                            if merit(&es, mu) <= phi0 + 1e-4 * slope.min(0.0) {
                                accepted = Some(soc);
                                break;
                            }
                        }
                    }
                }
            }
            alpha *= 0.5;
        }
        x = accepted.ok_or(AxisymmetricError::LineSearch)?;
    }
    Err(AxisymmetricError::NoConvergence(max_iterations))
}
