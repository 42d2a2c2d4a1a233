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

mod arc_map;
mod continuation;
mod error;
mod model;
mod polygon;
mod solver;
mod tangent_angle;

#[cfg(test)]
mod figures;
#[cfg(test)]
mod tests;

use std::fmt;
use std::rc::Rc;
use std::str::FromStr;

pub use error::AxisymmetricError;

use arc_map::{find_neck, ArcMap};
use continuation::{follow_branch, refine, shape_from};
use model::Model;
use polygon::PolygonModel;
use tangent_angle::SineModel;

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
    type Err = AxisymmetricError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let t = s.trim().to_ascii_lowercase();
        Branch::ALL
            .into_iter()
            .find(|b| b.name() == t)
            .ok_or_else(|| AxisymmetricError::UnknownBranch(s.to_string()))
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
    type Err = AxisymmetricError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().to_ascii_lowercase().as_str() {
            "tangent-angle" | "tangent_angle" | "tangentangle" => Ok(Parametrization::TangentAngle),
            "polygon" => Ok(Parametrization::Polygon),
            _ => Err(AxisymmetricError::UnknownParametrization(s.to_string())),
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
pub fn axisymmetric_reference(
    v: f64,
    branch: Branch,
) -> Result<AxisymmetricShape, AxisymmetricError> {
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
) -> Result<AxisymmetricShape, AxisymmetricError> {
    let mut shapes = branch_curve_with(branch, &[v], resolution, param)?;
    Ok(shapes.remove(0))
}

/// Minimum-energy shapes on `branch` at every reduced volume in `vs` (any order), by a
/// single continuation along the branch at the default tangent-angle resolution; cheaper
/// than separate calls when tabulating a curve.
pub fn branch_curve(
    branch: Branch,
    vs: &[f64],
) -> Result<Vec<AxisymmetricShape>, AxisymmetricError> {
    let p = Parametrization::TangentAngle;
    branch_curve_with(branch, vs, p.default_resolution(), p)
}

/// As [`branch_curve`] with an explicit discretisation and resolution.
pub fn branch_curve_with(
    branch: Branch,
    vs: &[f64],
    resolution: usize,
    param: Parametrization,
) -> Result<Vec<AxisymmetricShape>, AxisymmetricError> {
    for &v in vs {
        if !(v > 0.0 && v <= 1.0) {
            return Err(AxisymmetricError::ReducedVolume(v));
        }
    }
    let symmetric = branch.symmetric();
    let (coarse, fine, half) = match param {
        Parametrization::TangentAngle => {
            if resolution < 8 {
                return Err(AxisymmetricError::TooFewModes(resolution));
            }
            let coarse = Scheme::new(param, resolution.min(COARSE_MODES), symmetric);
            (coarse, Scheme::new(param, resolution, symmetric), None)
        }
        Parametrization::Polygon => {
            if resolution < 16 {
                return Err(AxisymmetricError::TooFewSegments(resolution));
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
) -> Result<f64, AxisymmetricError> {
    let p = Parametrization::TangentAngle;
    let gap = |v: f64| -> Result<f64, AxisymmetricError> {
        Ok(
            axisymmetric_reference_with(v, a, resolution, p)?.reduced_energy
                - axisymmetric_reference_with(v, b, resolution, p)?.reduced_energy,
        )
    };
    let (mut x0, mut x1) = (lo, hi);
    let (mut f0, mut f1) = (gap(x0)?, gap(x1)?);
    if f0 * f1 > 0.0 {
        return Err(AxisymmetricError::NoCrossing {
            a,
            b,
            lo,
            hi,
            gap_lo: f0,
            gap_hi: f1,
        });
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
