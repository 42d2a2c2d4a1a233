//! Branch following: the start of each branch, continuation in `v` at the coarse
//! resolution with rejection of bad steps, and the refinement of each requested point.

use super::model::Model;
use super::solver::{minimise, Solution, MAX_ITERATIONS, STEP_ITERATIONS};
use super::AxisymmetricError;
use super::{
    AxisymmetricShape, Branch, Scheme, MAX_STEP, MIN_STEP, STOMATOCYTE_START_V, SYMMETRIC_START_V,
};
use std::f64::consts::PI;
use std::rc::Rc;

/// `ψ(s) = πs + ε sin(2πs)`: the axisymmetric `l = 2` deformation of the sphere, prolate
/// for `ε > 0` (more curved poles), oblate for `ε < 0`; closed by symmetry.
pub(super) fn l2_profile(eps: f64) -> impl Fn(f64) -> f64 {
    move |s| PI * s + eps * (2.0 * PI * s).sin()
}

/// A smoothed sphere-in-sphere: the outer sphere (ψ: 0 → π on `[0, s₁]`), a neck where ψ
/// rises by π, and the inner sphere traversed backwards (ψ: 2π → π).
pub(super) fn cup_profile(split: f64, width: f64) -> impl Fn(f64) -> f64 {
    move |s| {
        let step = 0.5 * (1.0 + ((s - split) / width).tanh());
        let outer = PI * s / split;
        let inner = 2.0 * PI - PI * (s - split) / (1.0 - split);
        (1.0 - step) * outer + step * inner
    }
}

/// A starting contour on `branch`, returned with its own reduced volume.
pub(super) fn branch_start(
    m: &dyn Model,
    branch: Branch,
) -> Result<(Vec<f64>, f64), AxisymmetricError> {
    match branch {
        Branch::Prolate | Branch::Oblate => {
            let sign = if branch == Branch::Prolate { 1.0 } else { -1.0 };
            // Bisection on ε for v(ε) = SYMMETRIC_START_V; v decreases with |ε| here.
            let v_of = |eps: f64| {
                m.eval(&m.project(&l2_profile(sign * eps)), false)
                    .map(|e| e.v)
            };
            let (mut lo, mut hi) = (0.0, 0.6);
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                match v_of(mid) {
                    Some(v) if v > SYMMETRIC_START_V => lo = mid,
                    _ => hi = mid,
                }
            }
            let x = m.project(&l2_profile(sign * 0.5 * (lo + hi)));
            Ok((x, SYMMETRIC_START_V))
        }
        Branch::Stomatocyte => {
            let x = m.project(&cup_profile(0.62, 0.05));
            let sol = minimise(m, &x, STOMATOCYTE_START_V, MAX_ITERATIONS).map_err(|e| {
                AxisymmetricError::StomatocyteStart {
                    v: STOMATOCYTE_START_V,
                    source: Box::new(e),
                }
            })?;
            Ok((sol.x, STOMATOCYTE_START_V))
        }
    }
}

/// Follows `branch` by continuation and returns the model and solution at every `vs`
/// (same order), at the resolution of `scheme`.
#[allow(clippy::type_complexity)]
pub(super) fn follow_branch(
    scheme: &Scheme,
    branch: Branch,
    vs: &[f64],
) -> Result<Vec<(Rc<dyn Model>, Vec<f64>)>, AxisymmetricError> {
    let model = scheme.build(None);
    let (x_start, v_start) = branch_start(model.as_ref(), branch)?;
    let mut out: Vec<Option<(Rc<dyn Model>, Vec<f64>)>> = vec![None; vs.len()];
    // Walk from the start in both directions, visiting targets in order of distance.
    for upward in [false, true] {
        let mut targets: Vec<usize> = (0..vs.len())
            .filter(|&i| (vs[i] > v_start) == upward)
            .collect();
        targets.sort_by(|&a, &b| (vs[a] - v_start).abs().total_cmp(&(vs[b] - v_start).abs()));
        let mut state = Continuation::new(model.clone(), x_start.clone(), v_start);
        for i in targets {
            let v = vs[i];
            if v == 1.0 {
                let m = scheme.build(None);
                let sphere = m.project(&|s| PI * s);
                out[i] = Some((m, sphere));
                continue;
            }
            state.advance(branch, v)?;
            out[i] = Some((state.model.clone(), state.x.clone()));
        }
    }
    Ok(out
        .into_iter()
        .map(|x| x.expect("every target visited"))
        .collect())
}

/// Continuation state: the last two converged points, for a secant predictor.
pub(super) struct Continuation {
    pub(super) model: Rc<dyn Model>,
    pub(super) x: Vec<f64>,
    pub(super) v: f64,
    pub(super) prev: Option<(Vec<f64>, f64)>,
    pub(super) step: f64,
    /// Whether `x` is a converged solution at `v` (the start may be only a guess).
    pub(super) solved: bool,
    /// Re-parametrisations since the last accepted step (bounded, against ping-pong).
    pub(super) remaps: usize,
}

/// Largest change of `ψ` (radians) between a continuation step's prediction and its
/// solution; more means the solver jumped to another branch.
pub(super) const MAX_JUMP: f64 = 1.2;
/// Smallest up–down asymmetry `max |ψ(s) + ψ(1 − s) − π|` of a stomatocyte; below it the
/// continuation has slid onto the symmetric (oblate) branch.
pub(super) const MIN_ASYMMETRY: f64 = 0.1;

impl Continuation {
    pub(super) fn new(model: Rc<dyn Model>, x: Vec<f64>, v: f64) -> Self {
        Continuation {
            model,
            x,
            v,
            prev: None,
            step: MAX_STEP / 2.0,
            solved: false,
            remaps: 0,
        }
    }

    pub(super) fn advance(&mut self, branch: Branch, target: f64) -> Result<(), AxisymmetricError> {
        loop {
            if !self.solved {
                let sol = minimise(self.model.as_ref(), &self.x, self.v, MAX_ITERATIONS).map_err(
                    |e| AxisymmetricError::BranchAt {
                        branch,
                        v: self.v,
                        source: Box::new(e),
                    },
                )?;
                self.x = sol.x;
                self.solved = true;
            }
            // Re-parametrise when the contour has outgrown the model (moving neck).
            if let Some(m) = self.model.remapped(&self.x).filter(|_| self.remaps < 3) {
                self.remaps += 1;
                let m: Rc<dyn Model> = Rc::from(m);
                let old = self.model.clone();
                let x = self.x.clone();
                self.x = m.project(&|s| old.psi(&x, s));
                self.model = m;
                self.prev = None;
                self.solved = false;
                continue;
            }
            if self.v == target {
                return Ok(());
            }
            let v_next = if (target - self.v).abs() <= self.step {
                target
            } else {
                self.v + self.step * (target - self.v).signum()
            };
            let guess: Vec<f64> = match &self.prev {
                Some((xp, vp)) => {
                    let f = (v_next - self.v) / (self.v - vp);
                    self.x
                        .iter()
                        .zip(xp)
                        .map(|(x, p)| x + f * (x - p))
                        .collect()
                }
                None => self.x.clone(),
            };
            let m = self.model.as_ref();
            let attempt = minimise(m, &guess, v_next, STEP_ITERATIONS).and_then(|sol| {
                check_shape(&m.contour(&sol.x), branch, v_next)?;
                let jump = max_psi_difference(m, &sol.x, &guess);
                if jump > MAX_JUMP {
                    return Err(AxisymmetricError::Jumped(jump));
                }
                if !branch.symmetric() && asymmetry(m, &sol.x) < MIN_ASYMMETRY {
                    return Err(AxisymmetricError::BecameSymmetric);
                }
                Ok(sol)
            });
            match attempt {
                Ok(sol) => {
                    if sol.iterations <= 6 {
                        self.step = (self.step * 1.5).min(MAX_STEP);
                    }
                    self.prev = Some((std::mem::replace(&mut self.x, sol.x), self.v));
                    self.v = v_next;
                    self.remaps = 0;
                }
                Err(e) => {
                    self.step *= 0.5;
                    if self.step < MIN_STEP {
                        return Err(AxisymmetricError::CannotFollow {
                            branch,
                            reached: self.v,
                            target,
                            source: Box::new(e),
                        });
                    }
                }
            }
        }
    }
}

/// Samples of `ψ(s)` used to compare contours.
pub(super) fn psi_samples(m: &dyn Model, x: &[f64]) -> Vec<f64> {
    (0..=64).map(|i| m.psi(x, i as f64 / 64.0)).collect()
}

pub(super) fn max_psi_difference(m: &dyn Model, a: &[f64], b: &[f64]) -> f64 {
    psi_samples(m, a)
        .iter()
        .zip(psi_samples(m, b))
        .fold(0.0, |acc, (p, q)| acc.max((p - q).abs()))
}

pub(super) fn asymmetry(m: &dyn Model, x: &[f64]) -> f64 {
    let p = psi_samples(m, x);
    let n = p.len() - 1;
    (0..=n).fold(0.0, |acc, i| acc.max((p[i] + p[n - i] - PI).abs()))
}

/// Rejects contours that leave the half plane or cross themselves (the branch has ended
/// physically, e.g. the discocyte's poles touching).
pub(super) fn check_shape(
    points: &[[f64; 2]],
    branch: Branch,
    v: f64,
) -> Result<(), AxisymmetricError> {
    let n = points.len();
    let seg_cross = |a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]| -> bool {
        let orient = |p: [f64; 2], q: [f64; 2], r: [f64; 2]| {
            (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])
        };
        let (o1, o2) = (orient(a, b, c), orient(a, b, d));
        let (o3, o4) = (orient(c, d, a), orient(c, d, b));
        o1 * o2 < 0.0 && o3 * o4 < 0.0
    };
    for i in 0..n - 1 {
        for j in i + 2..n - 1 {
            if seg_cross(points[i], points[i + 1], points[j], points[j + 1]) {
                return Err(AxisymmetricError::SelfIntersecting { branch, v });
            }
        }
    }
    // A contour through the axis would cross its mirror image.
    let north = points[0][1];
    let south = points[n - 1][1];
    if branch.symmetric() && south >= north {
        return Err(AxisymmetricError::PolesTouch { branch, v });
    }
    Ok(())
}

/// Re-solves a solution `x` of `coarse` with a model of scheme `fine`, adapted to it.
pub(super) fn refine(
    coarse: &dyn Model,
    x: &[f64],
    fine: &Scheme,
    v: f64,
    branch: Branch,
) -> Result<(Rc<dyn Model>, Solution), AxisymmetricError> {
    if v == 1.0 {
        // Only the sphere has v = 1; there the volume constraint is degenerate (v is
        // maximal), so it is returned directly rather than solved for.
        let m = fine.build(None);
        let x = m.project(&|s| PI * s);
        let e = m.eval(&x, false).map_or(1.0, |ev| ev.e);
        let sol = Solution {
            x,
            e,
            iterations: 0,
        };
        return Ok((m, sol));
    }
    let psi = |s: f64| coarse.psi(x, s);
    let mut model = fine.build(Some(&psi));
    let mut guess = model.project(&psi);
    // One re-parametrisation may be needed once the fine contour is known.
    for _ in 0..3 {
        let sol = minimise(model.as_ref(), &guess, v, MAX_ITERATIONS).map_err(|e| {
            AxisymmetricError::Refined {
                branch,
                v,
                source: Box::new(e),
            }
        })?;
        match model.remapped(&sol.x) {
            Some(next) => {
                let next: Rc<dyn Model> = Rc::from(next);
                guess = next.project(&|s| model.psi(&sol.x, s));
                model = next;
            }
            None => {
                check_shape(&model.contour(&sol.x), branch, v)?;
                return Ok((model, sol));
            }
        }
    }
    Err(AxisymmetricError::NeckUnsettled { branch, v })
}

/// Scales the solution to area `4π` and packages it.
pub(super) fn shape_from(
    m: &dyn Model,
    sol: &Solution,
    v: f64,
    branch: Branch,
    e: f64,
) -> AxisymmetricShape {
    let ev = m
        .eval(&sol.x, false)
        .expect("a converged solution is a valid contour");
    let scale = (4.0 * PI / ev.area).sqrt();
    let mut contour = m.contour(&sol.x);
    let shift = 0.5 * (contour[0][1] + contour[contour.len() - 1][1]);
    for p in contour.iter_mut() {
        p[0] *= scale;
        p[1] = (p[1] - shift) * scale;
    }
    AxisymmetricShape {
        v,
        branch,
        reduced_energy: e,
        contour,
        area: ev.area * scale * scale,
        volume: ev.volume * scale.powi(3),
    }
}
