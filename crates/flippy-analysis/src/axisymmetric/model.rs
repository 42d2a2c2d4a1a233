//! What a discretisation of the contour provides to the solver: the [`Model`] trait and
//! the values and gradients of one contour ([`Eval`]).

use std::f64::consts::PI;

/// Values of one discretised contour; gradients are with respect to the model's variables.
pub(super) struct Eval {
    /// Reduced energy `W / (8π)`.
    pub(super) e: f64,
    /// Reduced volume.
    pub(super) v: f64,
    /// `r(1)` for unit length: zero for a closed contour.
    pub(super) closure: f64,
    /// Area and volume at unit contour length.
    pub(super) area: f64,
    pub(super) volume: f64,
    /// Reduced area difference `Δa = M / (4π R₀)`, `M = ∮H dA`, `R₀ = √(A/4π)`: 1 for the
    /// sphere, scale free.
    pub(super) delta_a: f64,
    /// `Δa − Δa_target` when the bilayer couple holds `Δa` fixed (a third constraint, with
    /// gradient `grad_delta_a`); `None` otherwise.
    pub(super) couple: Option<f64>,
    pub(super) grad_e: Vec<f64>,
    pub(super) grad_v: Vec<f64>,
    pub(super) grad_closure: Vec<f64>,
    pub(super) grad_delta_a: Vec<f64>,
}

impl Eval {
    /// The values (no gradients) from the integrals at unit contour length that
    /// both models compute: `iw` = W/π, `ia` = A/(2π), `iv` = V/π, and `im` = M/π =
    /// `∫(ψ′r + sin ψ) ds` (from `H = ½(ψ′ + sin ψ / r)` and `dA = 2πr ds`).
    pub(super) fn from_integrals(iw: f64, ia: f64, iv: f64, im: f64, closure: f64) -> Self {
        Eval {
            e: iw / 8.0,
            v: 3.0 * iv / (2f64.sqrt() * ia.powf(1.5)),
            closure,
            area: 2.0 * PI * ia,
            volume: PI * iv,
            // Δa = πI_M / (4π √(2πI_A / 4π)) = I_M / (2√2 √I_A).
            delta_a: im / (2.0 * 2f64.sqrt() * ia.sqrt()),
            couple: None,
            grad_e: Vec::new(),
            grad_v: Vec::new(),
            grad_closure: Vec::new(),
            grad_delta_a: Vec::new(),
        }
    }

    /// `self` with its gradients; that of the reduced volume v ∝ I_V / I_A^{3/2}
    /// follows from those of the two integrals: ∇v = v (∇I_V / I_V − 3/2 ∇I_A / I_A), and
    /// likewise ∇Δa = Δa (∇I_M / I_M − ½ ∇I_A / I_A).
    pub(super) fn with_gradients(
        self,
        (ia, grad_ia): (f64, &[f64]),
        (iv, grad_iv): (f64, &[f64]),
        (im, grad_im): (f64, &[f64]),
        grad_e: Vec<f64>,
        grad_closure: Vec<f64>,
    ) -> Self {
        let v = self.v;
        let grad_v = grad_iv
            .iter()
            .zip(grad_ia)
            .map(|(gv, ga)| v * (gv / iv - 1.5 * ga / ia))
            .collect();
        let da = self.delta_a;
        let grad_delta_a = grad_im
            .iter()
            .zip(grad_ia)
            .map(|(gm, ga)| da * (gm / im - 0.5 * ga / ia))
            .collect();
        Eval {
            grad_e,
            grad_v,
            grad_closure,
            grad_delta_a,
            ..self
        }
    }
}

/// A finite-dimensional description of the contour's tangent angle.
pub(super) trait Model {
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
