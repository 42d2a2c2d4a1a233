//! Bending plus area-difference elasticity (ADE), and its stiff limit the bilayer couple
//! (BC), on axisymmetric vesicles: the reference the Monte Carlo's `ade` term is checked
//! against.
//!
//! In reduced units (area `4π`, energies `/(8πκ)`, docs/conventions.md) the ADE model
//! minimises `e = e_bending + πᾱ(Δa − Δa₀)²` at fixed `v`, and the bilayer couple minimises
//! `e_bending` at fixed `v` and `Δa` (Miao, Seifert, Wortis & Döbereiner, Phys. Rev. E 49,
//! 5389 (1994); Seifert, Berndl & Lipowsky, Phys. Rev. A 44, 1182 (1991)). `Δa = M/(4πR₀)`
//! with `M = ∮H dA = π∫(ψ′r + sin ψ) ds` comes with its analytic gradient from both
//! discretisations ([`super::Parametrization`]), so the same SQP solver handles ADE as an
//! energy ([`WithAde`] adds it) and the BC as a third constraint.
//!
//! # Method
//!
//! 1. The bending-only branch (prolate or oblate) is followed to `v` at the coarse
//!    resolution; its `Δa*` makes the ADE term stationary with `Δa₀ = Δa*` (and the BC
//!    constraint hold with `Δa = Δa*`), so it is a solution of the extended problem.
//! 2. Continuation in the term's parameter (`Δa₀` for ADE at fixed `ᾱ`, `Δa` for the BC)
//!    from `Δa*` to the requested value, on the up–down symmetric contours, with the same
//!    rejection of self-intersecting contours and jumps as the continuation in `v`.
//! 3. [`AdeBranch::Pear`]: after each symmetric step, the symmetric solution plus a small
//!    up–down asymmetric mode `sin(πs)` is relaxed with the asymmetric model (with the
//!    closure constraint). Once that stays asymmetric, the pear has bifurcated, and the
//!    continuation goes on along the pear. Where none appears up to the requested value,
//!    the request errs.
//! 4. The end point is refined at the full resolution (the polygon Richardson-extrapolates
//!    the energy and `Δa` from `N` and `N/2`).

use super::continuation::{asymmetry, check_shape, max_psi_difference, refine, shape_from};
use super::continuation::{follow_branch, MAX_JUMP};
use super::model::{Eval, Model};
use super::solver::{minimise, multipliers, MAX_ITERATIONS, STEP_ITERATIONS};
use super::{richardson, AxisymmetricError, Branch, Parametrization, Scheme};
use super::{COARSE_MODES, COARSE_SEGMENTS};
use super::{COARSE_SEGMENTS_NECK, MIN_STEP};
use std::f64::consts::PI;
use std::fmt;
use std::rc::Rc;

/// The area-difference term added to the bending energy.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AreaDifference {
    /// Area-difference elasticity: `+ πᾱ(Δa − Δa₀)²` in units of `8πκ`.
    Elastic {
        /// `ᾱ ≥ 0` (0 is the bending-only model).
        alpha: f64,
        /// The preferred reduced area difference `Δa₀`.
        delta_a0: f64,
    },
    /// The bilayer couple: `Δa` held fixed (no energy of its own).
    Couple {
        /// The reduced area difference `Δa`.
        delta_a: f64,
    },
}

impl AreaDifference {
    /// The term's energy (in units of `8πκ`) at reduced area difference `delta_a`.
    pub fn energy(&self, delta_a: f64) -> f64 {
        match *self {
            AreaDifference::Elastic { alpha, delta_a0 } => {
                PI * alpha * (delta_a - delta_a0).powi(2)
            }
            AreaDifference::Couple { .. } => 0.0,
        }
    }

    /// The continuation parameter: `Δa₀` or `Δa`.
    fn parameter(&self) -> f64 {
        match *self {
            AreaDifference::Elastic { delta_a0, .. } => delta_a0,
            AreaDifference::Couple { delta_a } => delta_a,
        }
    }

    fn with_parameter(&self, p: f64) -> Self {
        match *self {
            AreaDifference::Elastic { alpha, .. } => AreaDifference::Elastic { alpha, delta_a0: p },
            AreaDifference::Couple { .. } => AreaDifference::Couple { delta_a: p },
        }
    }

    fn validate(&self) -> Result<(), String> {
        match *self {
            AreaDifference::Elastic { alpha, delta_a0 } => {
                if !(alpha.is_finite() && alpha >= 0.0) {
                    return Err(format!("ADE: alpha must be finite and ≥ 0, got {alpha}"));
                }
                if !delta_a0.is_finite() {
                    return Err(format!("ADE: delta_a0 must be finite, got {delta_a0}"));
                }
            }
            AreaDifference::Couple { delta_a } => {
                if !(delta_a.is_finite() && delta_a > 0.0) {
                    return Err(format!(
                        "bilayer couple: delta_a must be finite and > 0, got {delta_a}"
                    ));
                }
            }
        }
        Ok(())
    }
}

impl fmt::Display for AreaDifference {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            AreaDifference::Elastic { alpha, delta_a0 } => {
                write!(f, "ADE (alpha = {alpha}, delta_a0 = {delta_a0})")
            }
            AreaDifference::Couple { delta_a } => write!(f, "bilayer couple (delta_a = {delta_a})"),
        }
    }
}

/// Branches of the ADE and bilayer-couple models.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AdeBranch {
    /// Up–down symmetric and elongated: prolate ellipsoid, then (larger `Δa`) dumbbell.
    Prolate,
    /// Up–down symmetric and flattened (oblate ellipsoid, discocyte).
    Oblate,
    /// Up–down asymmetric, bifurcating from the prolate branch at larger `Δa`; its neck
    /// closes at the limit shape of two spheres.
    Pear,
}

impl AdeBranch {
    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            AdeBranch::Prolate => "prolate",
            AdeBranch::Oblate => "oblate",
            AdeBranch::Pear => "pear",
        }
    }

    fn base(self) -> Branch {
        match self {
            AdeBranch::Oblate => Branch::Oblate,
            AdeBranch::Prolate | AdeBranch::Pear => Branch::Prolate,
        }
    }
}

impl fmt::Display for AdeBranch {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A minimum of bending plus an area-difference term.
#[derive(Clone, Debug)]
pub struct AdeShape {
    /// Reduced volume.
    pub v: f64,
    /// Branch.
    pub branch: AdeBranch,
    /// The term the shape minimises with.
    pub term: AreaDifference,
    /// The total `W / (8πκ)`: bending plus [`AreaDifference::energy`].
    pub reduced_energy: f64,
    /// The bending part `½∫(2H)² dA / (8π)`.
    pub bending_energy: f64,
    /// Reduced area difference of the shape.
    pub delta_a: f64,
    /// Generating contour `(r, z)`, pole to pole, area `4π`, poles symmetric about `z = 0`.
    pub contour: Vec<[f64; 2]>,
    /// Area (`4π` up to the solver tolerance).
    pub area: f64,
    /// Volume (`v · 4π/3` up to the solver tolerance).
    pub volume: f64,
}

/// A model with the area-difference term: ADE is added to its energy and gradient, the
/// bilayer couple becomes its `couple` constraint.
pub(super) struct WithAde {
    inner: Rc<dyn Model>,
    term: AreaDifference,
}

impl WithAde {
    pub(super) fn new(inner: Rc<dyn Model>, term: AreaDifference) -> Self {
        WithAde { inner, term }
    }
}

impl Model for WithAde {
    fn dim(&self) -> usize {
        self.inner.dim()
    }

    fn needs_closure(&self) -> bool {
        self.inner.needs_closure()
    }

    fn eval(&self, x: &[f64], gradients: bool) -> Option<Eval> {
        let mut ev = self.inner.eval(x, gradients)?;
        match self.term {
            AreaDifference::Elastic { alpha, delta_a0 } => {
                let d = ev.delta_a - delta_a0;
                ev.e += PI * alpha * d * d;
                for (g, gd) in ev.grad_e.iter_mut().zip(&ev.grad_delta_a) {
                    *g += 2.0 * PI * alpha * d * gd;
                }
            }
            AreaDifference::Couple { delta_a } => ev.couple = Some(ev.delta_a - delta_a),
        }
        Some(ev)
    }

    fn project(&self, psi: &dyn Fn(f64) -> f64) -> Vec<f64> {
        self.inner.project(psi)
    }

    fn psi(&self, x: &[f64], s: f64) -> f64 {
        self.inner.psi(x, s)
    }

    fn contour(&self, x: &[f64]) -> Vec<[f64; 2]> {
        self.inner.contour(x)
    }

    fn remapped(&self, x: &[f64]) -> Option<Box<dyn Model>> {
        let inner: Rc<dyn Model> = Rc::from(self.inner.remapped(x)?);
        Some(Box::new(WithAde::new(inner, self.term)))
    }
}

/// The minimum of bending plus `term` on `branch` at reduced volume `v`, with the
/// tangent-angle discretisation at its default resolution (48 modes).
///
/// Errors if `v` is outside `(0, 1]`, a parameter is out of range, the continuation
/// cannot reach the requested term (the branch ends or turns back at a fold), or no pear
/// bifurcates on the way; the message says which.
pub fn ade_reference(
    v: f64,
    branch: AdeBranch,
    term: AreaDifference,
) -> Result<AdeShape, AxisymmetricError> {
    let p = Parametrization::TangentAngle;
    ade_reference_with(v, branch, term, p.default_resolution(), p)
}

/// As [`ade_reference`] with an explicit discretisation and resolution.
pub fn ade_reference_with(
    v: f64,
    branch: AdeBranch,
    term: AreaDifference,
    resolution: usize,
    param: Parametrization,
) -> Result<AdeShape, AxisymmetricError> {
    solve(v, branch, term, resolution, param).map_err(AxisymmetricError::Ade)
}

/// [`ade_reference_with`] with the message of what went wrong.
fn solve(
    v: f64,
    branch: AdeBranch,
    term: AreaDifference,
    resolution: usize,
    param: Parametrization,
) -> Result<AdeShape, String> {
    term.validate()?;
    if !(v > 0.0 && v <= 1.0) {
        return Err(format!(
            "reduced volume must lie in (0, 1], got {v} (1 is the sphere)"
        ));
    }
    let asym = branch == AdeBranch::Pear;
    let (coarse_res, fine_res) = match param {
        Parametrization::TangentAngle => {
            if resolution < 8 {
                return Err(format!(
                    "tangent-angle resolution must be at least 8 sine modes, got {resolution}"
                ));
            }
            (resolution.min(COARSE_MODES), resolution)
        }
        Parametrization::Polygon => {
            if resolution < 16 {
                return Err(format!(
                    "polygon resolution must be at least 16 segments, got {resolution}"
                ));
            }
            let n = resolution.div_ceil(4) * 4;
            let c = if asym {
                COARSE_SEGMENTS_NECK
            } else {
                COARSE_SEGMENTS
            };
            (n.min(c), n)
        }
    };
    let label = format!("{branch} branch ({term})");
    if v == 1.0 {
        // Only the sphere: Δa = 1, and the symmetric and asymmetric branches coincide.
        if branch == AdeBranch::Pear {
            return Err(format!("{label}: at v = 1 the only shape is the sphere"));
        }
        if let AreaDifference::Couple { delta_a } = term {
            if (delta_a - 1.0).abs() > 1e-12 {
                return Err(format!(
                    "{label}: at v = 1 the only shape is the sphere, with delta_a = 1"
                ));
            }
        }
        let shape = super::axisymmetric_reference_with(v, branch.base(), resolution, param)
            .map_err(|e| e.to_string())?;
        return Ok(package(shape, branch, term, false));
    }
    // 1. Bending only, at the coarse resolution.
    let coarse_sym = Scheme::new(param, coarse_res, true);
    let mut path = follow_branch(&coarse_sym, branch.base(), &[v]).map_err(|e| e.to_string())?;
    let (model, x) = path.remove(0);
    let start = delta_a_of(model.as_ref(), &x);
    // 2.–3. Continuation in the term's parameter.
    let mut state = TermContinuation {
        plain: model,
        base: branch.base(),
        x,
        p: start,
        prev: None,
        step: P_MAX_STEP / 4.0,
        asymmetric: false,
    };
    let coarse_asym = Scheme::new(param, coarse_res, false);
    match term {
        AreaDifference::Elastic { alpha, delta_a0 } if asym => {
            // The ADE pear is usually a separate minimum (reached by a first-order
            // transition from a prolate that stays locally stable), so it is found on the
            // bilayer couple, where the pear bifurcates from the prolate, and carried over:
            // a BC solution at Δa with multiplier λ (∇e + λ∇Δa + … = 0) is an ADE
            // solution for Δa₀ = Δa − λ/(2πᾱ).
            if alpha == 0.0 {
                return Err(format!(
                    "{label}: at alpha = 0 the bending model has no pear branch"
                ));
            }
            // Along the BC pear the implied Δa₀(Δa) = Δa − λ/(2πᾱ) falls from the
            // bifurcation, where the BC energy is steep, then rises towards the limit shape;
            // the ADE pear is stable where it rises (d Δa₀/d Δa = 1 + e_b″/(2πᾱ) > 0), so
            // the search stops where it rises through the requested Δa₀.
            let search = AreaDifference::Couple {
                delta_a: limit_delta_a(v) - PEAR_SEARCH_MARGIN,
            };
            let last = std::cell::Cell::new(f64::NAN);
            let crossed = std::cell::Cell::new(false);
            let stop = |st: &TermContinuation| -> bool {
                if !st.asymmetric {
                    return false;
                }
                let d0 = st.implied_delta_a0(alpha);
                let prev = last.replace(d0);
                crossed.set(prev < delta_a0 && d0 >= delta_a0);
                crossed.get()
            };
            state.advance(&search, v, Some(&coarse_asym), &stop, &label)?;
            if !state.asymmetric {
                return Err(no_pear(&label, v, start, &search));
            }
            let implied = last.get();
            if !crossed.get() {
                return Err(format!(
                    "{label} at v = {v}: no stable pear at delta_a0 = {delta_a0}: the bilayer \
                     couple's pears up to delta_a = {:.4} correspond to delta_a0 = {implied:.4} \
                     there (stable ADE pears need a larger delta_a0, or the branch ends)",
                    state.p
                ));
            }
            state.p = implied;
            state.prev = None;
            state.step = P_MAX_STEP / 4.0;
            state.advance(&term, v, None, &|_| false, &label)?;
        }
        _ => {
            let never = |_: &TermContinuation| false;
            state.advance(&term, v, asym.then_some(&coarse_asym), &never, &label)?;
            if asym && !state.asymmetric {
                return Err(no_pear(&label, v, start, &term));
            }
        }
    }
    // 4. Refinement.
    let fine = Scheme::new(param, fine_res, !asym).with_term(term);
    let coarse_model = WithAde::new(state.plain.clone(), term);
    let shape = match param {
        Parametrization::TangentAngle => {
            let (m, sol) = refine(&coarse_model, &state.x, &fine, v, branch.base())
                .map_err(|e| format!("{label}: {e}"))?;
            let ev = m.eval(&sol.x, false).expect("a converged contour is valid");
            shape_from(m.as_ref(), &sol, v, branch.base(), (sol.e, ev.delta_a))
        }
        Parametrization::Polygon => {
            let half = Scheme::new(param, fine_res / 2, !asym).with_term(term);
            let (mh, sh) = refine(&coarse_model, &state.x, &half, v, branch.base())
                .map_err(|e| format!("{label}: {e}"))?;
            let (m, sol) = refine(mh.as_ref(), &sh.x, &fine, v, branch.base())
                .map_err(|e| format!("{label}: {e}"))?;
            let e = richardson(sol.e, sh.e);
            let da = richardson(
                delta_a_of(m.as_ref(), &sol.x),
                delta_a_of(mh.as_ref(), &sh.x),
            );
            shape_from(m.as_ref(), &sol, v, branch.base(), (e, da))
        }
    };
    if asym && asymmetry_of(&shape.contour) < MIN_PEAR_ASYMMETRY {
        return Err(format!(
            "{label} at v = {v}: the refined pear relaxed to the up-down symmetric prolate"
        ));
    }
    Ok(package(shape, branch, term, true))
}

/// Packages `shape`, whose `reduced_energy` is the bending energy alone or, if
/// `with_term`, bending plus `term`.
fn package(
    shape: super::AxisymmetricShape,
    branch: AdeBranch,
    term: AreaDifference,
    with_term: bool,
) -> AdeShape {
    let ade = term.energy(shape.delta_a);
    let bending = if with_term {
        shape.reduced_energy - ade
    } else {
        shape.reduced_energy
    };
    AdeShape {
        v: shape.v,
        branch,
        term,
        reduced_energy: bending + ade,
        bending_energy: bending,
        delta_a: shape.delta_a,
        contour: shape.contour,
        area: shape.area,
        volume: shape.volume,
    }
}

fn no_pear(label: &str, v: f64, start: f64, term: &AreaDifference) -> String {
    format!(
        "{label} at v = {v}: no pear bifurcated from the prolate branch between {} = \
         {start:.6} and {} (the prolate stays stable)",
        param_name(term),
        term.parameter()
    )
}

/// `Δa` of the limit shape of two spheres joined by an infinitesimal neck at reduced
/// volume `v` (area `4π`): radii with `R₁² + R₂² = 1`, `R₁³ + R₂³ = v`, so `u = R₁ + R₂`
/// solves `u³ − 3u + 2v = 0` on `[1, √2]`, and `Δa = u` (the neck adds nothing to `M`).
/// Below `v = 1/√2` (two equal spheres) it returns `√2`.
pub fn limit_delta_a(v: f64) -> f64 {
    let f = |u: f64| u * u * u - 3.0 * u + 2.0 * v;
    let (mut lo, mut hi) = (1.0_f64, 2f64.sqrt());
    if f(hi) <= 0.0 {
        return hi;
    }
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if f(mid) < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

fn param_name(term: &AreaDifference) -> &'static str {
    match term {
        AreaDifference::Elastic { .. } => "delta_a0",
        AreaDifference::Couple { .. } => "delta_a",
    }
}

fn delta_a_of(m: &dyn Model, x: &[f64]) -> f64 {
    super::delta_a_of(m, x)
}

/// Up–down asymmetry of a contour (area 4π, poles symmetric about z = 0): the largest
/// difference between the radius at height `z` and at `−z`, sampled along the contour.
fn asymmetry_of(contour: &[[f64; 2]]) -> f64 {
    // For an up–down symmetric contour the reflected point (r, −z) lies on the contour.
    let mut worst = 0.0_f64;
    for p in contour.iter().step_by(4) {
        let nearest = contour
            .iter()
            .map(|q| (q[0] - p[0]).hypot(q[1] + p[1]))
            .fold(f64::INFINITY, f64::min);
        worst = worst.max(nearest);
    }
    worst
}

/// How far below the limit shape's `Δa` the bilayer couple searches for the pear.
const PEAR_SEARCH_MARGIN: f64 = 0.005;
/// Largest continuation step in the term's parameter (`Δa₀` or `Δa`).
const P_MAX_STEP: f64 = 0.02;
/// Amplitude of the up–down asymmetric `sin(πs)` kick that probes for a pear.
const PEAR_KICK: f64 = 0.05;
/// Smallest `max |ψ(s) + ψ(1 − s) − π|` of a coarse pear (a relaxed kick below it went
/// back to the symmetric prolate).
const MIN_KICK_ASYMMETRY: f64 = 1e-3;
/// Smallest contour asymmetry of a refined pear (area 4π).
const MIN_PEAR_ASYMMETRY: f64 = 1e-3;

/// Continuation in the area-difference parameter at fixed `v`.
struct TermContinuation {
    /// The model without the term (the term is added per step).
    plain: Rc<dyn Model>,
    /// The bending-only branch it started on (names it in shape errors).
    base: Branch,
    x: Vec<f64>,
    p: f64,
    prev: Option<(Vec<f64>, f64)>,
    step: f64,
    /// Whether the continuation has moved onto the (asymmetric) pear.
    asymmetric: bool,
}

impl TermContinuation {
    /// Follows the branch to `term`'s parameter; with `pear` (the asymmetric coarse
    /// scheme), probes for the pear after every step and follows it once found. Returns
    /// early once `stop` holds after a step.
    fn advance(
        &mut self,
        term: &AreaDifference,
        v: f64,
        pear: Option<&Scheme>,
        stop: &dyn Fn(&TermContinuation) -> bool,
        label: &str,
    ) -> Result<(), String> {
        let target = term.parameter();
        let mut remaps = 0;
        loop {
            if let Some(scheme) = pear.filter(|_| !self.asymmetric) {
                self.probe_pear(scheme, term.with_parameter(self.p), v)?;
                if self.asymmetric && stop(self) {
                    return Ok(());
                }
            }
            if self.asymmetric && remaps < 3 {
                if let Some(m) = self.plain.remapped(&self.x) {
                    remaps += 1;
                    let m: Rc<dyn Model> = Rc::from(m);
                    let (old, x) = (self.plain.clone(), self.x.clone());
                    let wrapped = WithAde::new(m.clone(), term.with_parameter(self.p));
                    let sol =
                        minimise(&wrapped, &m.project(&|s| old.psi(&x, s)), v, MAX_ITERATIONS)
                            .map_err(|e| format!("{label} at v = {v}, remapped neck: {e}"))?;
                    self.plain = m;
                    self.x = sol.x;
                    self.prev = None;
                    continue;
                }
            }
            if self.p == target {
                return Ok(());
            }
            let p_next = if (target - self.p).abs() <= self.step {
                target
            } else {
                self.p + self.step * (target - self.p).signum()
            };
            let guess: Vec<f64> = match &self.prev {
                Some((xp, pp)) => {
                    let f = (p_next - self.p) / (self.p - pp);
                    self.x
                        .iter()
                        .zip(xp)
                        .map(|(x, q)| x + f * (x - q))
                        .collect()
                }
                None => self.x.clone(),
            };
            let m = WithAde::new(self.plain.clone(), term.with_parameter(p_next));
            let attempt = minimise(&m, &guess, v, STEP_ITERATIONS).map_err(|e| e.to_string());
            let attempt = attempt.and_then(|sol| {
                check_shape(&m.contour(&sol.x), self.base, !self.asymmetric, v)
                    .map_err(|e| e.to_string())?;
                let jump = max_psi_difference(&m, &sol.x, &guess);
                if jump > MAX_JUMP {
                    return Err(format!(
                        "the solution jumped by {jump:.2} rad from the prediction"
                    ));
                }
                if self.asymmetric && asymmetry(&m, &sol.x) < MIN_KICK_ASYMMETRY {
                    return Err("the pear became up-down symmetric".into());
                }
                Ok(sol)
            });
            match attempt {
                Ok(sol) => {
                    if sol.iterations <= 6 {
                        self.step = (self.step * 1.5).min(P_MAX_STEP);
                    }
                    self.prev = Some((std::mem::replace(&mut self.x, sol.x), self.p));
                    self.p = p_next;
                    remaps = 0;
                    if stop(self) {
                        return Ok(());
                    }
                }
                Err(e) => {
                    self.step *= 0.5;
                    if self.step < MIN_STEP * 0.1 {
                        return Err(format!(
                            "{label} at v = {v}: could not be followed past {} = {:.6} \
                             towards {target} (a fold or the end of the branch): {e}",
                            param_name(term),
                            self.p
                        ));
                    }
                }
            }
        }
    }

    /// The `Δa₀` for which the current bilayer-couple solution (`p` its `Δa`) is an ADE
    /// solution with modulus `alpha`: `Δa − λ/(2πᾱ)`, `λ` the couple's multiplier.
    fn implied_delta_a0(&self, alpha: f64) -> f64 {
        let bc = WithAde::new(
            self.plain.clone(),
            AreaDifference::Couple { delta_a: self.p },
        );
        let ev = bc
            .eval(&self.x, true)
            .expect("a converged contour is valid");
        let lambda = *multipliers(&bc, &ev)
            .last()
            .expect("the couple's multiplier");
        self.p - lambda / (2.0 * PI * alpha)
    }

    /// Relaxes the current symmetric solution plus an up–down asymmetric kick with the
    /// asymmetric model; switches to it if the result stays asymmetric.
    fn probe_pear(&mut self, scheme: &Scheme, term: AreaDifference, v: f64) -> Result<(), String> {
        let (old, x) = (self.plain.clone(), self.x.clone());
        let kicked = move |s: f64| old.psi(&x, s) + PEAR_KICK * (PI * s).sin();
        let plain = scheme.build_plain(Some(&kicked));
        let m = WithAde::new(plain.clone(), term);
        let Ok(sol) = minimise(&m, &m.project(&kicked), v, MAX_ITERATIONS) else {
            return Ok(());
        };
        if asymmetry(&m, &sol.x) >= MIN_KICK_ASYMMETRY
            && check_shape(&m.contour(&sol.x), self.base, false, v).is_ok()
        {
            self.plain = plain;
            self.x = sol.x;
            self.prev = None;
            self.asymmetric = true;
        }
        Ok(())
    }
}
