//! Minimum-bending-energy axisymmetric vesicles at fixed reduced volume: the reference that
//! the Monte Carlo's `T → 0` shapes are checked against.
//!
//! Owns the prolate, oblate and stomatocyte branches of closed genus-0 vesicles with
//! `c0 = 0` (Seifert, Berndl & Lipowsky 1991, Phys. Rev. A 44, 1182): for a reduced volume
//! `v = 6√π V / A^{3/2}` it minimises `W = ½∫(2H)² dA` over the generating contour at fixed
//! area and volume, and reports the scale-free `e = W / (8π)`.
//!
//! # Method
//!
//! The contour runs from the north pole to the south pole; with `ψ` the angle of its
//! tangent to the equatorial plane and arc length scaled to one (total length `L = 1`
//! during the optimisation, rescaled to area `4π` at the end), `r' = cos ψ`, `z' = −sin ψ`,
//! the principal curvatures are `ψ'` and `sin ψ / r`, and
//! `e = (1/8) ∫ (ψ' r + sin ψ)² / r ds`, `A = 2π ∫ r ds`, `V = π ∫ r² sin ψ ds`.
//! Two independent discretisations of `ψ` are offered ([`Parametrization`]):
//!
//! * [`Parametrization::TangentAngle`]: `ψ = πt + Σ_k a_k sin(kπt)`, a spectral method.
//!   Integrals use Gauss–Legendre nodes (which avoid the poles, where `sin ψ / r → ψ'` is
//!   a 0/0 limit) and `r` the exact Legendre integration matrix. `t` is the arc length,
//!   except on the stomatocyte branch, where a smooth map `s(t)` gives the narrow neck
//!   many times its share of `t`. The map is rebuilt whenever the neck moves.
//! * [`Parametrization::Polygon`]: a chain of `N` equal straight segments with angles `θ_j`,
//!   vertex curvature `(θ_j − θ_{j−1}) / h`, the trapezoid rule plus polar caps for the
//!   energy, and exact cone-frustum volumes. It converges as `h²`, and the result is the
//!   Richardson extrapolation of the `N` and `N/2` solutions (`h⁴` in practice).
//!
//! Both minimise `e` subject to `v(x) = v` and, for the up–down asymmetric stomatocyte, the
//! closure `r(1) = 0`. They use Newton's method on the Karush–Kuhn–Tucker system (sequential
//! quadratic programming) with analytic (adjoint) gradients, a Hessian from central
//! differences of those gradients, an ℓ₁ merit line search and a second-order correction.
//! The prolate and oblate branches are searched among up–down symmetric contours, which
//! close by symmetry. Away from closure the radius is replaced by `r(s) − s·r(1)`. This
//! changes nothing on the constraint surface, but it keeps `r > 0` near the south pole while
//! the iterate is not yet closed. A branch is followed by continuation in `v`, from a start
//! where it is known (near the sphere for prolate/oblate, a cup at `v = 0.5` for the
//! stomatocyte), at a coarse resolution. Each requested point is then refined at the full
//! one. A step is rejected if the contour self-intersects, jumps away from the prediction,
//! or (stomatocyte) turns up–down symmetric. Repeated rejection ends the branch with an
//! error.
//!
//! # Reference values
//!
//! Tangent angle at the default resolution. The polygon (N = 400) agrees to 2e-8 on
//! prolate/oblate (1e-9 for v ≥ 0.6) and to 4e-7 on stomatocytes.
//!
//! | v    | prolate     | oblate      | stomatocyte |
//! | ---- | ----------- | ----------- | ----------- |
//! | 0.90 | 1.189644033 | 1.217860261 | —           |
//! | 0.80 | 1.387440432 | 1.452538629 | —           |
//! | 0.70 | 1.643270425 | 1.699111050 | —           |
//! | 0.65 | 1.827929873 | 1.826233446 | 1.966801265 |
//! | 0.60 | 2.060293187 | 1.955680267 | 1.977381349 |
//! | 0.50 | 2.747385348 | —           | 1.988307544 |
//!
//! Crossings: prolate = oblate at `v = 0.65108`, stomatocyte = oblate at `v = 0.59118`
//! (Seifert et al.: 0.652 and 0.592). Lowest energy: prolate above 0.651, oblate
//! (discocyte) between 0.591 and 0.651, stomatocyte below. Near the sphere `e − 1 → 2(1 − v)`.
//! Ranges found: the oblate branch ends at `v ≈ 0.5027`, where the discocyte's poles touch.
//! The stomatocyte branch ends at a fold at `v ≈ 0.6606` above. Below, `e` rises towards the
//! nested-spheres limit 2 (`e(0.2) = 1.998960`, `e(0.12) = 1.99974`). It can be followed
//! down to `v ≈ 0.105`, a limit of the coarse continuation's resolution, not of physics.
//! Accuracy at the default 48 modes: about 1e-9 for prolate and oblate at `v ≥ 0.4`
//! (prolate: 4e-8 at `v = 0.3`, 3e-5 at 0.2; raise the resolution for long cigars), and
//! about 1e-8 for stomatocytes at `v ≥ 0.3` (3e-7 at 0.2).

use nalgebra::{DMatrix, DVector};
use std::f64::consts::PI;
use std::fmt;
use std::rc::Rc;
use std::str::FromStr;

use super::spheroid::gauss_legendre;

/// A family of axisymmetric vesicle shapes (Seifert et al. 1991).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Branch {
    /// Up–down symmetric, elongated along the axis (ellipsoid, then dumbbell-like).
    Prolate,
    /// Up–down symmetric, flattened (oblate ellipsoid, then biconcave discocyte).
    Oblate,
    /// Up–down asymmetric cup with an invagination (`ψ` exceeds `π` along the contour).
    Stomatocyte,
}

impl Branch {
    /// All branches, in the order used by the literature's phase diagram.
    pub const ALL: [Branch; 3] = [Branch::Prolate, Branch::Oblate, Branch::Stomatocyte];

    /// Lower-case name as accepted by [`FromStr`].
    pub fn name(self) -> &'static str {
        match self {
            Branch::Prolate => "prolate",
            Branch::Oblate => "oblate",
            Branch::Stomatocyte => "stomatocyte",
        }
    }

    fn symmetric(self) -> bool {
        !matches!(self, Branch::Stomatocyte)
    }
}

impl fmt::Display for Branch {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Branch {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let t = s.trim().to_ascii_lowercase();
        Branch::ALL
            .into_iter()
            .find(|b| b.name() == t)
            .ok_or_else(|| {
                format!("unknown vesicle branch '{s}' (valid: prolate, oblate, stomatocyte)")
            })
    }
}

/// How the contour's tangent angle `ψ(s)` is discretised; the two are independent checks
/// of each other.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Parametrization {
    /// `ψ(s) = πs + Σ_{k ≤ K} a_k sin(kπs)` with Gauss–Legendre quadrature; `resolution` is
    /// the number of sine modes `K` (spectral convergence).
    TangentAngle,
    /// `N` equal straight segments with discrete curvature, Richardson-extrapolated from
    /// `N` and `N/2`; `resolution` is `N` (rounded up to a multiple of 4).
    Polygon,
}

impl Parametrization {
    /// Resolution used by [`axisymmetric_reference`].
    pub fn default_resolution(self) -> usize {
        match self {
            Parametrization::TangentAngle => 48,
            Parametrization::Polygon => 400,
        }
    }

    /// Lower-case name as accepted by [`FromStr`].
    pub fn name(self) -> &'static str {
        match self {
            Parametrization::TangentAngle => "tangent-angle",
            Parametrization::Polygon => "polygon",
        }
    }
}

impl FromStr for Parametrization {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().to_ascii_lowercase().as_str() {
            "tangent-angle" | "tangent_angle" | "tangentangle" => Ok(Parametrization::TangentAngle),
            "polygon" => Ok(Parametrization::Polygon),
            _ => Err(format!(
                "unknown contour parametrization '{s}' (valid: tangent-angle, polygon)"
            )),
        }
    }
}

/// A minimum-energy axisymmetric vesicle.
#[derive(Clone, Debug)]
pub struct AxisymmetricShape {
    /// Reduced volume `6√π V / A^{3/2}`.
    pub v: f64,
    /// Branch the shape was followed on.
    pub branch: Branch,
    /// `W / (8π)` with `W = ½∫(2H)² dA`: 1 for the sphere, scale free.
    pub reduced_energy: f64,
    /// Generating contour `(r, z)` from the north pole (`r = 0`) to the south pole
    /// (`r = 0`), scaled to area `4π`, `z` shifted so the two poles are placed symmetrically
    /// about `z = 0`.
    pub contour: Vec<[f64; 2]>,
    /// Area of the contour's surface of revolution (`4π` up to the solver tolerance).
    pub area: f64,
    /// Enclosed volume (`v · 4π/3` up to the solver tolerance).
    pub volume: f64,
}

/// The minimum-energy shape on `branch` at reduced volume `v ∈ (0, 1]`, with the
/// tangent-angle discretisation at its default resolution (48 modes; see the module
/// documentation for the accuracy per branch). Takes 30–100 ms for prolate and oblate
/// shapes, and 0.2–1 s for stomatocytes (the continuation starts at `v = 0.5`).
///
/// Errors if `v` is outside `(0, 1]`, or if the branch cannot be followed to `v` (it ends,
/// self-intersects, or the solver does not converge); the message says which.
pub fn axisymmetric_reference(v: f64, branch: Branch) -> Result<AxisymmetricShape, String> {
    let p = Parametrization::TangentAngle;
    axisymmetric_reference_with(v, branch, p.default_resolution(), p)
}

/// As [`axisymmetric_reference`] with an explicit discretisation and resolution (sine modes
/// for [`Parametrization::TangentAngle`], segments for [`Parametrization::Polygon`]).
pub fn axisymmetric_reference_with(
    v: f64,
    branch: Branch,
    resolution: usize,
    param: Parametrization,
) -> Result<AxisymmetricShape, String> {
    let mut shapes = branch_curve_with(branch, &[v], resolution, param)?;
    Ok(shapes.remove(0))
}

/// Minimum-energy shapes on `branch` at every reduced volume in `vs` (any order), by a
/// single continuation along the branch at the default tangent-angle resolution; cheaper
/// than separate calls when tabulating a curve.
pub fn branch_curve(branch: Branch, vs: &[f64]) -> Result<Vec<AxisymmetricShape>, String> {
    let p = Parametrization::TangentAngle;
    branch_curve_with(branch, vs, p.default_resolution(), p)
}

/// As [`branch_curve`] with an explicit discretisation and resolution.
pub fn branch_curve_with(
    branch: Branch,
    vs: &[f64],
    resolution: usize,
    param: Parametrization,
) -> Result<Vec<AxisymmetricShape>, String> {
    for &v in vs {
        if !(v > 0.0 && v <= 1.0) {
            return Err(format!(
                "reduced volume must lie in (0, 1], got {v} (1 is the sphere)"
            ));
        }
    }
    let symmetric = branch.symmetric();
    let (coarse, fine, half) = match param {
        Parametrization::TangentAngle => {
            if resolution < 8 {
                return Err(format!(
                    "tangent-angle resolution must be at least 8 sine modes, got {resolution}"
                ));
            }
            let coarse = Scheme::new(param, resolution.min(COARSE_MODES), symmetric);
            (coarse, Scheme::new(param, resolution, symmetric), None)
        }
        Parametrization::Polygon => {
            if resolution < 16 {
                return Err(format!(
                    "polygon resolution must be at least 16 segments, got {resolution}"
                ));
            }
            let n = resolution.div_ceil(4) * 4;
            let c = if symmetric {
                COARSE_SEGMENTS
            } else {
                COARSE_SEGMENTS_NECK
            };
            (
                Scheme::new(param, n.min(c), symmetric),
                Scheme::new(param, n, symmetric),
                Some(Scheme::new(param, n / 2, symmetric)),
            )
        }
    };
    let path = follow_branch(&coarse, branch, vs)?;
    vs.iter()
        .zip(path)
        .map(|(&v, (model, x))| match &half {
            None => {
                let (m, sol) = refine(model.as_ref(), &x, &fine, v, branch)?;
                Ok(shape_from(m.as_ref(), &sol, v, branch, sol.e))
            }
            Some(half) => {
                let (mh, sh) = refine(model.as_ref(), &x, half, v, branch)?;
                let (m, sol) = refine(mh.as_ref(), &sh.x, &fine, v, branch)?;
                // Both errors expand in even powers of h, so this removes the h² term.
                let e = (4.0 * sol.e - sh.e) / 3.0;
                Ok(shape_from(m.as_ref(), &sol, v, branch, e))
            }
        })
        .collect()
}

/// A discretisation at a given resolution; builds models, adapted to a contour if one is
/// given (the tangent-angle stomatocyte refines its neck).
#[derive(Clone, Copy)]
struct Scheme {
    param: Parametrization,
    resolution: usize,
    symmetric: bool,
}

impl Scheme {
    fn new(param: Parametrization, resolution: usize, symmetric: bool) -> Self {
        Scheme {
            param,
            resolution,
            symmetric,
        }
    }

    fn build(&self, like: Option<&dyn Fn(f64) -> f64>) -> Rc<dyn Model> {
        match self.param {
            Parametrization::TangentAngle => {
                let neck = if self.symmetric {
                    None
                } else {
                    like.and_then(find_neck)
                };
                let map = neck.map_or_else(ArcMap::identity, |(s, r)| ArcMap::for_neck(s, r));
                Rc::new(SineModel::with_map(self.resolution, self.symmetric, map))
            }
            Parametrization::Polygon => Rc::new(PolygonModel::new(self.resolution, self.symmetric)),
        }
    }
}

/// The reduced volume in `[lo, hi]` where branches `a` and `b` have equal energy, found by
/// regula falsi (Illinois variant) on `e_a(v) − e_b(v)` to `1e-5` in `v`, with the
/// tangent-angle discretisation at `resolution` modes. Errors if either branch is missing
/// at an end point or the difference does not change sign on `[lo, hi]`.
pub fn branch_crossing(
    a: Branch,
    b: Branch,
    lo: f64,
    hi: f64,
    resolution: usize,
) -> Result<f64, String> {
    let p = Parametrization::TangentAngle;
    let gap = |v: f64| -> Result<f64, String> {
        Ok(
            axisymmetric_reference_with(v, a, resolution, p)?.reduced_energy
                - axisymmetric_reference_with(v, b, resolution, p)?.reduced_energy,
        )
    };
    let (mut x0, mut x1) = (lo, hi);
    let (mut f0, mut f1) = (gap(x0)?, gap(x1)?);
    if f0 * f1 > 0.0 {
        return Err(format!(
            "{a} and {b} energies do not cross in [{lo}, {hi}] (gaps {f0:.4} and {f1:.4})"
        ));
    }
    let mut side = 0;
    while (x1 - x0).abs() > 1e-5 {
        let x = x1 - f1 * (x1 - x0) / (f1 - f0);
        let f = gap(x)?;
        if f * f1 < 0.0 {
            (x0, f0) = (x1, f1);
            side = 0;
        } else {
            // Same side twice: halve the stale end's weight so both ends keep moving.
            if side == 1 {
                f0 *= 0.5;
            }
            side = 1;
        }
        (x1, f1) = (x, f);
        if f == 0.0 {
            break;
        }
    }
    Ok(x1)
}

/// Sine modes used while following a branch; the end point is refined afterwards.
const COARSE_MODES: usize = 24;
/// Polygon segments used while following a branch; the stomatocyte's neck needs more.
const COARSE_SEGMENTS: usize = 96;
const COARSE_SEGMENTS_NECK: usize = 240;
/// Largest continuation step in `v`.
const MAX_STEP: f64 = 0.04;
/// Continuation gives up (branch ends) once the step falls below this.
const MIN_STEP: f64 = 2e-4;
/// Where the prolate and oblate branches are started, from a small `l = 2` deformation.
const SYMMETRIC_START_V: f64 = 0.97;
/// Where the stomatocyte branch is started from a cup-shaped guess.
const STOMATOCYTE_START_V: f64 = 0.5;

// ---------------------------------------------------------------------------------------
// Discretisations
// ---------------------------------------------------------------------------------------

/// Values of one discretised contour; gradients are with respect to the model's variables.
struct Eval {
    /// Reduced energy `W / (8π)`.
    e: f64,
    /// Reduced volume.
    v: f64,
    /// `r(1)` for unit length: zero for a closed contour.
    closure: f64,
    /// Area and volume at unit contour length.
    area: f64,
    volume: f64,
    grad_e: Vec<f64>,
    grad_v: Vec<f64>,
    grad_closure: Vec<f64>,
}

impl Eval {
    /// The values (no gradients) from the integrals at unit contour length that
    /// both models compute: `iw` = W/π, `ia` = A/(2π), `iv` = V/π.
    fn from_integrals(iw: f64, ia: f64, iv: f64, closure: f64) -> Self {
        Eval {
            e: iw / 8.0,
            v: 3.0 * iv / (2f64.sqrt() * ia.powf(1.5)),
            closure,
            area: 2.0 * PI * ia,
            volume: PI * iv,
            grad_e: Vec::new(),
            grad_v: Vec::new(),
            grad_closure: Vec::new(),
        }
    }

    /// `self` with its gradients; that of the reduced volume v ∝ I_V / I_A^{3/2}
    /// follows from those of the two integrals: ∇v = v (∇I_V / I_V − 3/2 ∇I_A / I_A).
    fn with_gradients(
        self,
        (ia, grad_ia): (f64, &[f64]),
        (iv, grad_iv): (f64, &[f64]),
        grad_e: Vec<f64>,
        grad_closure: Vec<f64>,
    ) -> Self {
        let v = self.v;
        let grad_v = grad_iv
            .iter()
            .zip(grad_ia)
            .map(|(gv, ga)| v * (gv / iv - 1.5 * ga / ia))
            .collect();
        Eval {
            grad_e,
            grad_v,
            grad_closure,
            ..self
        }
    }
}

/// A finite-dimensional description of the contour's tangent angle.
trait Model {
    fn dim(&self) -> usize;
    /// Whether closure `r(1) = 0` is a constraint (false when it holds by symmetry).
    fn needs_closure(&self) -> bool;
    /// `None` if the iterate is not a valid contour (`r ≤ 0` inside).
    fn eval(&self, x: &[f64], gradients: bool) -> Option<Eval>;
    /// Variables that represent the profile `ψ(s)` (which must be 0 at 0 and π at 1).
    fn project(&self, psi: &dyn Fn(f64) -> f64) -> Vec<f64>;
    /// `ψ(s)` represented by `x`.
    fn psi(&self, x: &[f64], s: f64) -> f64;
    /// Contour points `(r, z)` for unit length, north pole at `z = 0`.
    fn contour(&self, x: &[f64]) -> Vec<[f64; 2]>;
    /// A re-parametrised model better suited to the contour `x` (a stomatocyte neck that
    /// has moved or narrowed), or `None` if this one still fits.
    fn remapped(&self, _x: &[f64]) -> Option<Box<dyn Model>> {
        None
    }
}

/// A smooth, monotone map `s(t)` of `[0, 1]` onto itself that puts more of the parameter
/// `t` where the contour bends sharply: `ds/dt = σ(t) = Z / (1 + β g(t))` with
/// `g(t) = P(t − t_c) + P(t + t_c)` and the Poisson kernel
/// `P(x) = (1 − ρ²) / (1 − 2ρ cos πx + ρ²)`. `σ` is even about both ends, so `s(t) − t` is
/// odd there and a function that is smooth in `s` through the poles stays smooth in `t`:
/// the sine series keeps converging spectrally. `β = 0` is the identity.
#[derive(Clone, Debug)]
struct ArcMap {
    beta: f64,
    rho: f64,
    tc: f64,
    z: f64,
    /// `(s, r)` of the neck the map was built for (arc length and radius at unit length).
    neck: Option<(f64, f64)>,
    /// `(t_k, s(t_k))` on a uniform `t` grid, for the inverse map.
    table: Vec<(f64, f64)>,
}

/// Grid of the inverse-map table; cubic Hermite interpolation on it is exact to ~1e-13.
const MAP_TABLE: usize = 2048;

impl ArcMap {
    fn identity() -> Self {
        ArcMap {
            beta: 0.0,
            rho: 0.0,
            tc: 0.5,
            z: 1.0,
            neck: None,
            table: Vec::new(),
        }
    }

    /// Magnifies the neck at arc length `s_n` with radius `r_n` (unit length); the
    /// magnification grows as the neck narrows.
    fn for_neck(s_n: f64, r_n: f64) -> Self {
        // Tuned on the stomatocyte branch (0.2 ≤ v ≤ 0.66): 48 modes then agree with 64 to
        // ~1e-9 for v ≥ 0.3 and ~3e-7 at v = 0.2.
        let magnification = (1.0 + 0.3 / r_n).min(40.0);
        let half_width = (magnification * r_n).clamp(0.03, 0.06);
        // Half width of P at half maximum is (1 − ρ)/(π√ρ).
        let u = 0.5 * (-(PI * half_width) + ((PI * half_width).powi(2) + 4.0).sqrt());
        let rho = u * u;
        let beta = (magnification - 1.0) * (1.0 - rho) / (1.0 + rho);
        // t_c must map to s_n; s(t_c) grows monotonically with t_c, so bisect.
        let (mut lo, mut hi) = (0.0, 1.0);
        let mut map = ArcMap::identity();
        for _ in 0..50 {
            let tc = 0.5 * (lo + hi);
            map = ArcMap::build(beta, rho, tc, Some((s_n, r_n)));
            if map.arc(tc) < s_n {
                lo = tc;
            } else {
                hi = tc;
            }
        }
        map
    }

    fn build(beta: f64, rho: f64, tc: f64, neck: Option<(f64, f64)>) -> Self {
        let mut map = ArcMap {
            beta,
            rho,
            tc,
            z: 1.0,
            neck,
            table: Vec::new(),
        };
        let (x, w) = gauss_legendre(8);
        let h = 1.0 / MAP_TABLE as f64;
        let mut acc = 0.0;
        let mut table = vec![(0.0, 0.0)];
        for k in 0..MAP_TABLE {
            let mid = (k as f64 + 0.5) * h;
            for (xi, wi) in x.iter().zip(&w) {
                acc += 0.5 * h * wi * map.sigma(mid + 0.5 * h * xi);
            }
            table.push(((k + 1) as f64 * h, acc));
        }
        map.z = 1.0 / acc;
        for e in table.iter_mut() {
            e.1 *= map.z;
        }
        map.table = table;
        map
    }

    fn kernel(&self, x: f64) -> f64 {
        let r = self.rho;
        (1.0 - r * r) / (1.0 - 2.0 * r * (PI * x).cos() + r * r)
    }

    /// `ds/dt`.
    fn sigma(&self, t: f64) -> f64 {
        if self.beta == 0.0 {
            return 1.0;
        }
        let g = self.kernel(t - self.tc) + self.kernel(t + self.tc);
        self.z / (1.0 + self.beta * g)
    }

    /// `s(t)`.
    fn arc(&self, t: f64) -> f64 {
        if self.beta == 0.0 {
            return t;
        }
        self.hermite(t, |e| e.0, |e| e.1, |m, t| m.sigma(t))
    }

    /// `t(s)`.
    fn inverse(&self, s: f64) -> f64 {
        if self.beta == 0.0 {
            return s;
        }
        // Derivative of t(s) is 1/σ(t(s)), evaluated at the table's t values.
        let k = self.locate(s, |e| e.1);
        let (t0, s0) = self.table[k];
        let (t1, s1) = self.table[k + 1];
        hermite_step(
            s,
            s0,
            s1,
            t0,
            t1,
            1.0 / self.sigma(t0),
            1.0 / self.sigma(t1),
        )
    }

    fn locate(&self, y: f64, key: impl Fn(&(f64, f64)) -> f64) -> usize {
        let k = self.table.partition_point(|e| key(e) <= y);
        k.clamp(1, self.table.len() - 1) - 1
    }

    fn hermite(
        &self,
        y: f64,
        key: impl Fn(&(f64, f64)) -> f64,
        val: impl Fn(&(f64, f64)) -> f64,
        slope: impl Fn(&ArcMap, f64) -> f64,
    ) -> f64 {
        let k = self.locate(y, &key);
        let (a, b) = (self.table[k], self.table[k + 1]);
        hermite_step(
            y,
            key(&a),
            key(&b),
            val(&a),
            val(&b),
            slope(self, a.0),
            slope(self, b.0),
        )
    }
}

/// Cubic Hermite interpolation on `[x0, x1]` from values and slopes at the ends.
fn hermite_step(x: f64, x0: f64, x1: f64, y0: f64, y1: f64, d0: f64, d1: f64) -> f64 {
    let h = x1 - x0;
    let u = (x - x0) / h;
    let (u2, u3) = (u * u, u * u * u);
    (2.0 * u3 - 3.0 * u2 + 1.0) * y0
        + (u3 - 2.0 * u2 + u) * h * d0
        + (-2.0 * u3 + 3.0 * u2) * y1
        + (u3 - u2) * h * d1
}

/// The narrowest point of a stomatocyte's neck: the first place after the outer bulb where
/// the contour turns from moving towards the axis to moving away from it (`cos ψ` from
/// negative to positive while `ψ > π`). Returns `(s_n, r_n)` at unit length.
fn find_neck(psi: &dyn Fn(f64) -> f64) -> Option<(f64, f64)> {
    const SAMPLES: usize = 4000;
    let h = 1.0 / SAMPLES as f64;
    let mut r = 0.0;
    let mut prev_cos = psi(0.0).cos();
    for i in 1..SAMPLES {
        let s = i as f64 * h;
        let p = psi(s);
        let c = p.cos();
        let mid = psi(s - 0.5 * h).cos();
        r += h / 6.0 * (prev_cos + 4.0 * mid + c);
        if prev_cos < 0.0 && c >= 0.0 && p > PI {
            return Some((s - h * c / (c - prev_cos), r));
        }
        prev_cos = c;
    }
    None
}

/// `ψ(t) = πt + Σ_k a_k sin(kπt)` in a parameter `t` related to the arc length by an
/// [`ArcMap`]; integrals by `n`-point Gauss–Legendre in `t`.
struct SineModel {
    modes: Vec<usize>,
    /// Quadrature nodes in `t`, their arc lengths `s(t_i)`, and the weights in `s`
    /// (`w_t σ`).
    t: Vec<f64>,
    s: Vec<f64>,
    w: Vec<f64>,
    /// `1/σ_i`, converting `dψ/dt` to the curvature `dψ/ds`.
    inv_sigma: Vec<f64>,
    /// Row-major `n × n`: `∫_0^{s(t_i)} f ds ≈ Σ_j cumulative[i n + j] f_j`.
    cumulative: Vec<f64>,
    /// Row-major `n × K`: `sin(kπ t_i)` and `kπ cos(kπ t_i) / σ_i`.
    sin_b: Vec<f64>,
    dcos_b: Vec<f64>,
    symmetric: bool,
    map: ArcMap,
}

impl SineModel {
    fn with_map(max_mode: usize, symmetric: bool, map: ArcMap) -> Self {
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
    fn psi_t(&self, a: &[f64], t: f64) -> f64 {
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
    fn radius_adjoint(&self, g: &[f64]) -> Vec<f64> {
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
    fn to_modes(&self, alpha: &[f64], gamma: &[f64]) -> Vec<f64> {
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
fn legendre_cumulative_matrix(x: &[f64], wx: &[f64]) -> Vec<f64> {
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
        let (mut ia, mut iv, mut iw) = (0.0, 0.0, 0.0);
        for i in 0..n {
            let q = dpsi[i] * r[i] + sn[i];
            ia += self.w[i] * r[i];
            iv += self.w[i] * r[i] * r[i] * sn[i];
            iw += self.w[i] * q * q / r[i];
        }
        let values = Eval::from_integrals(iw, ia, iv, closure);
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
        let alpha_c: Vec<f64> = (0..n).map(|i| -self.w[i] * sn[i]).collect();
        let grad_closure = self.to_modes(&alpha_c, &zeros);
        Some(values.with_gradients((ia, &grad_ia), (iv, &grad_iv), grad_e, grad_closure))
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

/// Applies the same `r(s) − s·r(1)` correction as the energy so the last point is on the
/// axis (the residual is at the solver tolerance).
fn close_contour(points: &mut [[f64; 2]]) {
    let last = points.len() - 1;
    let end = points[last][0];
    for (i, p) in points.iter_mut().enumerate() {
        p[0] -= end * i as f64 / last as f64;
    }
}

/// `N` equal segments of length `h = 1/N` with angles `θ_j ≈ ψ((j + ½) h)`. Symmetric
/// contours keep only `θ_0 … θ_{N/2−1}` and mirror `θ_{N−1−j} = π − θ_j`.
struct PolygonModel {
    n: usize,
    symmetric: bool,
}

impl PolygonModel {
    fn new(n: usize, symmetric: bool) -> Self {
        assert!(n.is_multiple_of(2), "polygon needs an even segment count");
        PolygonModel { n, symmetric }
    }

    fn full_angles(&self, x: &[f64]) -> Vec<f64> {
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
    fn radii(&self, theta: &[f64]) -> (Vec<f64>, f64) {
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
    fn fold(&self, g: Vec<f64>) -> Vec<f64> {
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
        let values = Eval::from_integrals(iw, ia, iv, closure);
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
        let grad_closure = self.fold(theta.iter().map(|t| -h * t.sin()).collect());
        Some(values.with_gradients((ia, &grad_ia), (iv, &grad_iv), grad_e, grad_closure))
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

// ---------------------------------------------------------------------------------------
// Constrained Newton (SQP) solver
// ---------------------------------------------------------------------------------------

/// A converged constrained minimum.
struct Solution {
    x: Vec<f64>,
    e: f64,
    iterations: usize,
}

const MAX_ITERATIONS: usize = 80;
/// A continuation step from a good prediction converges in well under this; more means
/// the step is too long (or the branch has ended), and a shorter step is cheaper.
const STEP_ITERATIONS: usize = 25;
/// Stationarity (∞-norm of the Lagrangian gradient) and feasibility tolerances.
const TOL_GRADIENT: f64 = 1e-9;
const TOL_CONSTRAINT: f64 = 1e-12;

fn constraints(m: &dyn Model, ev: &Eval, v_target: f64) -> Vec<f64> {
    let mut c = vec![ev.v - v_target];
    if m.needs_closure() {
        c.push(ev.closure);
    }
    c
}

fn jacobian<'a>(m: &dyn Model, ev: &'a Eval) -> Vec<&'a [f64]> {
    let mut j = vec![ev.grad_v.as_slice()];
    if m.needs_closure() {
        j.push(ev.grad_closure.as_slice());
    }
    j
}

/// Gradient of the Lagrangian `e + Σ λ_i c_i`.
fn lagrangian_gradient(m: &dyn Model, ev: &Eval, lambda: &[f64]) -> Vec<f64> {
    let mut g = ev.grad_e.clone();
    for (row, l) in jacobian(m, ev).into_iter().zip(lambda) {
        for (gi, ri) in g.iter_mut().zip(row) {
            *gi += l * ri;
        }
    }
    g
}

/// Least-squares multipliers `argmin |∇e + Jᵀλ|`.
fn multipliers(m: &dyn Model, ev: &Eval) -> Vec<f64> {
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
fn lagrangian_hessian(m: &dyn Model, x: &[f64], lambda: &[f64]) -> Option<DMatrix<f64>> {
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
fn minimise(
    m: &dyn Model,
    x0: &[f64],
    v_target: f64,
    max_iterations: usize,
) -> Result<Solution, String> {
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
        let ev = m
            .eval(&x, true)
            .ok_or("the starting contour is not valid (r ≤ 0 inside)")?;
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
        let hess = lagrangian_hessian(m, &x, &lambda)
            .ok_or("Hessian probe left the valid contours (r ≤ 0)")?;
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
        let (dx, new_lambda) = step.ok_or("no descent direction (singular KKT system)")?;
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
        x = accepted.ok_or("line search failed (no decrease of the merit function)")?;
    }
    Err(format!(
        "no convergence in {max_iterations} Newton iterations"
    ))
}

// ---------------------------------------------------------------------------------------
// Branch following
// ---------------------------------------------------------------------------------------

/// `ψ(s) = πs + ε sin(2πs)`: the axisymmetric `l = 2` deformation of the sphere, prolate
/// for `ε > 0` (more curved poles), oblate for `ε < 0`; closed by symmetry.
fn l2_profile(eps: f64) -> impl Fn(f64) -> f64 {
    move |s| PI * s + eps * (2.0 * PI * s).sin()
}

/// A smoothed sphere-in-sphere: the outer sphere (ψ: 0 → π on `[0, s₁]`), a neck where ψ
/// rises by π, and the inner sphere traversed backwards (ψ: 2π → π).
fn cup_profile(split: f64, width: f64) -> impl Fn(f64) -> f64 {
    move |s| {
        let step = 0.5 * (1.0 + ((s - split) / width).tanh());
        let outer = PI * s / split;
        let inner = 2.0 * PI - PI * (s - split) / (1.0 - split);
        (1.0 - step) * outer + step * inner
    }
}

/// A starting contour on `branch`, returned with its own reduced volume.
fn branch_start(m: &dyn Model, branch: Branch) -> Result<(Vec<f64>, f64), String> {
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
            let sol = minimise(m, &x, STOMATOCYTE_START_V, MAX_ITERATIONS)
                .map_err(|e| format!("stomatocyte start at v = {STOMATOCYTE_START_V}: {e}"))?;
            Ok((sol.x, STOMATOCYTE_START_V))
        }
    }
}

/// Follows `branch` by continuation and returns the model and solution at every `vs`
/// (same order), at the resolution of `scheme`.
#[allow(clippy::type_complexity)]
fn follow_branch(
    scheme: &Scheme,
    branch: Branch,
    vs: &[f64],
) -> Result<Vec<(Rc<dyn Model>, Vec<f64>)>, String> {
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
struct Continuation {
    model: Rc<dyn Model>,
    x: Vec<f64>,
    v: f64,
    prev: Option<(Vec<f64>, f64)>,
    step: f64,
    /// Whether `x` is a converged solution at `v` (the start may be only a guess).
    solved: bool,
    /// Re-parametrisations since the last accepted step (bounded, against ping-pong).
    remaps: usize,
}

/// Largest change of `ψ` (radians) between a continuation step's prediction and its
/// solution; more means the solver jumped to another branch.
const MAX_JUMP: f64 = 1.2;
/// Smallest up–down asymmetry `max |ψ(s) + ψ(1 − s) − π|` of a stomatocyte; below it the
/// continuation has slid onto the symmetric (oblate) branch.
const MIN_ASYMMETRY: f64 = 0.1;

impl Continuation {
    fn new(model: Rc<dyn Model>, x: Vec<f64>, v: f64) -> Self {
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

    fn advance(&mut self, branch: Branch, target: f64) -> Result<(), String> {
        loop {
            if !self.solved {
                let sol = minimise(self.model.as_ref(), &self.x, self.v, MAX_ITERATIONS)
                    .map_err(|e| format!("{branch} branch at v = {:.4}: {e}", self.v))?;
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
                    return Err(format!(
                        "the solution jumped by {jump:.2} rad from the prediction"
                    ));
                }
                if !branch.symmetric() && asymmetry(m, &sol.x) < MIN_ASYMMETRY {
                    return Err("the contour became up-down symmetric (oblate)".into());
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
                        return Err(format!(
                            "the {branch} branch could not be followed past v = {:.4} towards \
                             v = {target} (it ends there or needs a finer resolution): {e}",
                            self.v
                        ));
                    }
                }
            }
        }
    }
}

/// Samples of `ψ(s)` used to compare contours.
fn psi_samples(m: &dyn Model, x: &[f64]) -> Vec<f64> {
    (0..=64).map(|i| m.psi(x, i as f64 / 64.0)).collect()
}

fn max_psi_difference(m: &dyn Model, a: &[f64], b: &[f64]) -> f64 {
    psi_samples(m, a)
        .iter()
        .zip(psi_samples(m, b))
        .fold(0.0, |acc, (p, q)| acc.max((p - q).abs()))
}

fn asymmetry(m: &dyn Model, x: &[f64]) -> f64 {
    let p = psi_samples(m, x);
    let n = p.len() - 1;
    (0..=n).fold(0.0, |acc, i| acc.max((p[i] + p[n - i] - PI).abs()))
}

/// Rejects contours that leave the half plane or cross themselves (the branch has ended
/// physically, e.g. the discocyte's poles touching).
fn check_shape(points: &[[f64; 2]], branch: Branch, v: f64) -> Result<(), String> {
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
                return Err(format!(
                    "the {branch} contour intersects itself at v = {v:.4}"
                ));
            }
        }
    }
    // A contour through the axis would cross its mirror image.
    let north = points[0][1];
    let south = points[n - 1][1];
    if branch.symmetric() && south >= north {
        return Err(format!("the {branch} contour's poles touch at v = {v:.4}"));
    }
    Ok(())
}

/// Re-solves a solution `x` of `coarse` with a model of scheme `fine`, adapted to it.
fn refine(
    coarse: &dyn Model,
    x: &[f64],
    fine: &Scheme,
    v: f64,
    branch: Branch,
) -> Result<(Rc<dyn Model>, Solution), String> {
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
        let sol = minimise(model.as_ref(), &guess, v, MAX_ITERATIONS)
            .map_err(|e| format!("{branch} branch at v = {v}, refined resolution: {e}"))?;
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
    Err(format!(
        "{branch} branch at v = {v}: the neck refinement did not settle"
    ))
}

/// Scales the solution to area `4π` and packages it.
fn shape_from(m: &dyn Model, sol: &Solution, v: f64, branch: Branch, e: f64) -> AxisymmetricShape {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::spheroid::{spheroid_area, spheroid_bending_energy, spheroid_volume};

    const TA: Parametrization = Parametrization::TangentAngle;
    const POLY: Parametrization = Parametrization::Polygon;

    fn energy(v: f64, b: Branch, res: usize, p: Parametrization) -> f64 {
        axisymmetric_reference_with(v, b, res, p)
            .unwrap_or_else(|e| panic!("{b} at v = {v}: {e}"))
            .reduced_energy
    }

    fn check_gradients(m: &dyn Model, x: &[f64]) {
        let ev = m.eval(x, true).unwrap();
        let h = 1e-6;
        for k in 0..x.len() {
            let mut xp = x.to_vec();
            xp[k] += h;
            let ep = m.eval(&xp, false).unwrap();
            xp[k] -= 2.0 * h;
            let em = m.eval(&xp, false).unwrap();
            let fd = [ep.e - em.e, ep.v - em.v, ep.closure - em.closure].map(|d| d / (2.0 * h));
            let an = [ev.grad_e[k], ev.grad_v[k], ev.grad_closure[k]];
            for q in 0..3 {
                assert!(
                    (fd[q] - an[q]).abs() < 1e-6 * (1.0 + an[q].abs()),
                    "variable {k}, quantity {q}: finite difference {} vs analytic {}",
                    fd[q],
                    an[q]
                );
            }
        }
    }

    #[test]
    fn analytic_gradients_match_finite_differences() {
        let cup = cup_profile(0.62, 0.08);
        let l2 = l2_profile(0.3);
        let sine = SineModel::with_map(12, false, ArcMap::identity());
        check_gradients(&sine, &sine.project(&cup));
        let mapped = SineModel::with_map(12, false, ArcMap::for_neck(0.6, 0.03));
        check_gradients(&mapped, &mapped.project(&cup));
        let sine_sym = SineModel::with_map(12, true, ArcMap::identity());
        check_gradients(&sine_sym, &sine_sym.project(&l2));
        let poly = PolygonModel::new(40, false);
        check_gradients(&poly, &poly.project(&cup));
        let poly_sym = PolygonModel::new(40, true);
        check_gradients(&poly_sym, &poly_sym.project(&l2));
    }

    #[test]
    fn arc_map_is_a_smooth_bijection() {
        let map = ArcMap::for_neck(0.6, 0.02);
        assert!((map.arc(1.0) - 1.0).abs() < 1e-12);
        assert!((map.arc(map.tc) - 0.6).abs() < 1e-9, "neck maps to t_c");
        for i in 0..=100 {
            let s = i as f64 / 100.0;
            assert!((map.arc(map.inverse(s)) - s).abs() < 1e-10);
        }
        // The neck gets many times more parameter range than the far field.
        assert!(map.sigma(0.0) / map.sigma(map.tc) > 10.0);
    }

    #[test]
    fn near_the_sphere_all_branches_give_unit_energy() {
        for b in [Branch::Prolate, Branch::Oblate] {
            let sphere = axisymmetric_reference(1.0, b).unwrap();
            assert!((sphere.reduced_energy - 1.0).abs() < 1e-12);
            // Quasi-spherical l = 2 theory: e − 1 = 2 (1 − v) to leading order.
            let v = 0.9999;
            let e = axisymmetric_reference(v, b).unwrap().reduced_energy;
            assert!((e - 1.0).abs() < 1e-3, "{b}: e = {e}");
            let slope = (e - 1.0) / (1.0 - v);
            assert!((slope - 2.0).abs() < 0.01, "{b}: (e − 1)/(1 − v) = {slope}");
        }
    }

    #[test]
    fn minima_lie_just_below_spheroids_of_the_same_reduced_volume() {
        // A spheroid is one admissible contour, so it bounds the minimum from above; near
        // the sphere it is almost optimal.
        for (c, b) in [(1.3, Branch::Prolate), (0.75, Branch::Oblate)] {
            let v = 6.0 * PI.sqrt() * spheroid_volume(1.0, c) / spheroid_area(1.0, c).powf(1.5);
            let bound = spheroid_bending_energy(1.0, c) / (8.0 * PI);
            let e = axisymmetric_reference(v, b).unwrap().reduced_energy;
            assert!(
                e < bound && e > 1.0 + 0.95 * (bound - 1.0),
                "{b}: {e} vs {bound}"
            );
        }
    }

    #[test]
    fn parametrizations_agree_and_match_the_recorded_values() {
        for (v, b, recorded) in [
            (0.8, Branch::Prolate, 1.387_440_43),
            (0.6, Branch::Oblate, 1.955_680_27),
        ] {
            let spectral = energy(v, b, TA.default_resolution(), TA);
            let polygon = energy(v, b, POLY.default_resolution(), POLY);
            assert!(
                (spectral - polygon).abs() < 1e-5 * spectral,
                "{b} at v = {v}: {spectral} vs {polygon}"
            );
            assert!((spectral - recorded).abs() < 1e-7, "{b}: {spectral}");
        }
    }

    #[test]
    fn energy_converges_as_resolution_doubles() {
        // Polygon: fourth order after Richardson extrapolation.
        let p: Vec<f64> = [50, 100, 200]
            .iter()
            .map(|&n| energy(0.6, Branch::Oblate, n, POLY))
            .collect();
        let (d1, d2) = ((p[1] - p[0]).abs(), (p[2] - p[1]).abs());
        assert!(d2 < d1 / 8.0, "polygon differences {d1:e}, {d2:e}");
        // Sine series: spectral, also through a stomatocyte's neck.
        let s: Vec<f64> = [12, 24, 48]
            .iter()
            .map(|&k| energy(0.4, Branch::Stomatocyte, k, TA))
            .collect();
        let (d1, d2) = ((s[1] - s[0]).abs(), (s[2] - s[1]).abs());
        assert!(
            d2 < d1 / 10.0 && d2 < 1e-5,
            "sine differences {d1:e}, {d2:e}"
        );
    }

    #[test]
    fn prolate_and_oblate_energies_cross_near_0_652() {
        // Seifert et al. 1991 quote 0.652; this solver gives 0.65108.
        let v = branch_crossing(Branch::Prolate, Branch::Oblate, 0.62, 0.68, 16).unwrap();
        assert!((v - 0.652).abs() < 0.005, "crossing at {v}");
        assert!((v - 0.651_08).abs() < 1e-4, "crossing moved to {v}");
        // Above the crossing prolates win, below it discocytes.
        assert!(energy(0.7, Branch::Prolate, 16, TA) < energy(0.7, Branch::Oblate, 16, TA));
        assert!(energy(0.6, Branch::Oblate, 16, TA) < energy(0.6, Branch::Prolate, 16, TA));
    }

    #[test]
    fn stomatocyte_and_oblate_energies_cross_near_0_592() {
        // Seifert et al. 1991 quote 0.592; this solver gives 0.59118.
        let v = branch_crossing(Branch::Stomatocyte, Branch::Oblate, 0.56, 0.62, 32).unwrap();
        assert!((v - 0.592).abs() < 0.005, "crossing at {v}");
        assert!((v - 0.591_18).abs() < 1e-4, "crossing moved to {v}");
    }

    #[test]
    fn stomatocyte_energy_rises_towards_two_as_the_volume_shrinks() {
        // Limit v → 0: two nested spheres of opposite orientation, 8π each; the finite neck
        // keeps e below 2.
        let vs = [0.65, 0.5, 0.4, 0.3, 0.2];
        let shapes = branch_curve(Branch::Stomatocyte, &vs).unwrap();
        for w in shapes.windows(2) {
            assert!(w[1].reduced_energy > w[0].reduced_energy);
        }
        let last = shapes.last().unwrap().reduced_energy;
        assert!(last < 2.0 && last > 1.99, "e(0.2) = {last}");
    }

    #[test]
    fn branches_end_with_a_clear_error() {
        let err = axisymmetric_reference(0.45, Branch::Oblate).unwrap_err();
        assert!(
            err.contains("oblate") && err.contains("intersects itself"),
            "{err}"
        );
        let err = axisymmetric_reference(0.7, Branch::Stomatocyte).unwrap_err();
        assert!(
            err.contains("stomatocyte") && err.contains("past v = 0.66"),
            "{err}"
        );
        for v in [0.0, -0.1, 1.01, f64::NAN] {
            let err = axisymmetric_reference(v, Branch::Prolate).unwrap_err();
            assert!(err.contains("(0, 1]"), "{err}");
        }
        let err = "discocyte".parse::<Branch>().unwrap_err();
        assert!(err.contains("prolate, oblate, stomatocyte"), "{err}");
        assert_eq!("Stomatocyte".parse::<Branch>(), Ok(Branch::Stomatocyte));
        assert_eq!("polygon".parse::<Parametrization>(), Ok(POLY));
        for p in [TA, POLY] {
            assert_eq!(p.name().parse::<Parametrization>(), Ok(p));
        }
        let err = "spline".parse::<Parametrization>().unwrap_err();
        assert_eq!(
            err,
            "unknown contour parametrization 'spline' (valid: tangent-angle, polygon)"
        );
        let err = axisymmetric_reference_with(0.6, Branch::Oblate, 7, TA).unwrap_err();
        assert_eq!(
            err,
            "tangent-angle resolution must be at least 8 sine modes, got 7"
        );
        let err = axisymmetric_reference_with(0.6, Branch::Oblate, 15, POLY).unwrap_err();
        assert_eq!(
            err,
            "polygon resolution must be at least 16 segments, got 15"
        );
    }

    #[test]
    fn contour_is_closed_and_carries_the_reported_area_and_volume() {
        for (v, b) in [(0.6, Branch::Oblate), (0.5, Branch::Stomatocyte)] {
            for p in [TA, POLY] {
                let s = axisymmetric_reference_with(v, b, p.default_resolution(), p).unwrap();
                let c = &s.contour;
                assert!(c[0][0].abs() < 1e-12 && c[c.len() - 1][0].abs() < 1e-9);
                assert!(c.iter().all(|p| p[0] >= -1e-12));
                assert!((s.area - 4.0 * PI).abs() < 1e-9);
                assert!((s.volume - v * 4.0 * PI / 3.0).abs() < 1e-9);
                // The drawn polygon of revolution reproduces both to drawing accuracy.
                let (mut a, mut vol) = (0.0, 0.0);
                for w in c.windows(2) {
                    let ([r0, z0], [r1, z1]) = (w[0], w[1]);
                    a += PI * (r0 + r1) * (r1 - r0).hypot(z1 - z0);
                    vol += PI * (z0 - z1) * (r0 * r0 + r0 * r1 + r1 * r1) / 3.0;
                }
                assert!((a / s.area - 1.0).abs() < 1e-3, "{b} {p:?}: area {a}");
                assert!(
                    (vol / s.volume - 1.0).abs() < 2e-3,
                    "{b} {p:?}: volume {vol}"
                );
            }
        }
    }
}

#[cfg(test)]
mod figures {
    use super::*;

    /// Prints the table quoted in the documentation:
    /// `cargo test --release -- --ignored --nocapture print_reference_table`.
    #[test]
    #[ignore]
    fn print_reference_table() {
        for b in Branch::ALL {
            for v in [0.9, 0.8, 0.7, 0.65, 0.6, 0.5, 0.4, 0.3, 0.2] {
                let t = std::time::Instant::now();
                let spectral = axisymmetric_reference(v, b);
                let ts = t.elapsed();
                let t = std::time::Instant::now();
                let polygon = axisymmetric_reference_with(v, b, 400, Parametrization::Polygon);
                let tp = t.elapsed();
                match (spectral, polygon) {
                    (Ok(a), Ok(p)) => eprintln!(
                        "{b:<11} v = {v:.2}: e = {:.9} ({ts:.2?}), polygon {:.9} ({tp:.2?})",
                        a.reduced_energy, p.reduced_energy
                    ),
                    (a, p) => eprintln!(
                        "{b:<11} v = {v:.2}: {}",
                        a.err().or(p.err()).unwrap_or_default()
                    ),
                }
            }
        }
        let pairs = [
            (Branch::Prolate, Branch::Oblate, 0.62, 0.68),
            (Branch::Stomatocyte, Branch::Oblate, 0.56, 0.62),
        ];
        for (a, b, lo, hi) in pairs {
            eprintln!("{a}/{b} crossing: {:?}", branch_crossing(a, b, lo, hi, 48));
        }
    }
}
