//! Area-difference elasticity (ADE): the bilayer's leaflets cannot slide
//! freely, so their area difference ΔA = 2 D M (D the leaflet distance, M the
//! integrated mean curvature) costs
//!
//! W_ADE = (ᾱ κ π / (2 A D²)) (ΔA − ΔA₀)² = 2π ᾱ κ (M − M₀)² / A₀
//!
//! (Miao, Seifert, Wortis, Döbereiner, Phys. Rev. E 49, 5389 (1994)). In the
//! reduced area difference Δa = ΔA / (8π D R₀) = M / (4π R₀), R₀ = √(A₀/4π)
//! (Δa = 1 for a sphere), W_ADE / (8πκ) = π ᾱ (Δa − Δa₀)².
//!
//! A here is the *reference* area A₀ (a parameter, or the area constraint's
//! target), not the instantaneous area: in the model the area is fixed and
//! Δa₀ is defined with it, so the instantaneous area only enters at second
//! order in the area constraint's small fluctuations; a fixed A₀ keeps the
//! term a function of M alone, so its change is exact from the fixed-point M
//! ([`crate::geometry::mean_curvature`]) without coupling to the area sum.
//!
//! The running M is kept by the updater (see `Updater::ade_delta`); this
//! module owns the parameters and the energy as a function of M.

use std::f64::consts::PI;

/// What the ADE term pulls M towards.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum AdeTarget {
    /// Reduced preferred area difference Δa₀ (M₀ = Δa₀ · 4π R₀).
    DeltaA0(f64),
    /// Preferred integrated mean curvature M₀ itself.
    M0(f64),
}

/// The ADE term 2π ᾱ κ (M − M₀)² / A₀ (closed meshes only).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Ade {
    /// Bending rigidity κ that sets the scale (usually the Helfrich κ).
    pub kappa: f64,
    /// Dimensionless ADE modulus ᾱ = κ̄ / κ (about 1–4 for lipid bilayers).
    pub alpha: f64,
    /// Preferred value.
    pub target: AdeTarget,
    /// Reference area A₀; `None`: the area constraint's target.
    pub area: Option<f64>,
}

impl Ade {
    /// Prefactor c = 2π ᾱ κ / A₀ and M₀, for the reference area `a0`.
    #[inline]
    pub fn coefficients(&self, a0: f64) -> (f64, f64) {
        let m0 = match self.target {
            AdeTarget::M0(m) => m,
            // 4π R₀ = 4π √(A₀/4π) = 2 √(π A₀).
            AdeTarget::DeltaA0(d) => d * 2.0 * (PI * a0).sqrt(),
        };
        (2.0 * PI * self.alpha * self.kappa / a0, m0)
    }

    /// W_ADE at integrated mean curvature `m`.
    pub fn energy(&self, a0: f64, m: f64) -> f64 {
        let (c, m0) = self.coefficients(a0);
        c * (m - m0) * (m - m0)
    }

    /// Exact W(m + dm) − W(m) for reference area `a0`.
    #[inline]
    pub fn delta(&self, a0: f64, m: f64, dm: f64) -> f64 {
        let (c, m0) = self.coefficients(a0);
        c * dm * (2.0 * (m - m0) + dm)
    }

    /// Check the parameters.
    pub fn validate(&self) -> Result<(), String> {
        let t = match self.target {
            AdeTarget::DeltaA0(d) => ("delta_a0", d),
            AdeTarget::M0(m) => ("m0", m),
        };
        for (name, x) in [("kappa", self.kappa), ("alpha", self.alpha), t] {
            if !x.is_finite() {
                return Err(format!("ade: {name} must be a finite number, got {x}"));
            }
        }
        if self.kappa < 0.0 || self.alpha < 0.0 {
            return Err(format!(
                "ade: kappa and alpha must be ≥ 0, got kappa = {}, alpha = {}",
                self.kappa, self.alpha
            ));
        }
        if let Some(a) = self.area {
            if !(a.is_finite() && a > 0.0) {
                return Err(format!(
                    "ade: area must be a positive finite number, got {a}"
                ));
            }
        }
        Ok(())
    }
}

/// Reduced area difference Δa = M / (4π R₀) with R₀ = √(A/4π) (1 for a sphere).
pub fn reduced_area_difference(m: f64, area: f64) -> f64 {
    m / (2.0 * (PI * area).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// W = 2πᾱκ(M − M₀)²/A₀ and its change by hand, for both ways of giving
    /// the target. M₀ = 20, ᾱ = 1.7, κ = 3, A₀ = 37: W(25) = 2π·1.7·3·25/37
    /// = 255π/37 and W(25 − 7) − W(25) = 2π·5.1·(4 − 25)/37 = −214.2π/37.
    /// Δa₀ = 1.2 on A₀ = 16π (R₀ = 2, so M₀ = 1.2·4πR₀ = 9.6π): W(10π) =
    /// 2π·ᾱκ(0.4π)²/(16π) = 0.02π²ᾱκ.
    #[test]
    fn energy_and_change_by_hand() {
        let close = |a: f64, b: f64, what: &str| {
            assert!((a - b).abs() <= 1e-12 * b.abs(), "{what}: {a}, by hand {b}");
        };
        let mut ade = Ade {
            kappa: 3.0,
            alpha: 1.7,
            target: AdeTarget::M0(20.0),
            area: None,
        };
        close(ade.energy(37.0, 25.0), 255.0 * PI / 37.0, "W(M = 25)");
        close(
            ade.energy(37.0, 13.0),
            2.0 * PI * 5.1 * 49.0 / 37.0,
            "W(M = 13)",
        );
        close(
            ade.delta(37.0, 25.0, -7.0),
            -214.2 * PI / 37.0,
            "W(18) − W(25)",
        );
        ade.target = AdeTarget::DeltaA0(1.2);
        let a0 = 16.0 * PI;
        close(ade.coefficients(a0).1, 9.6 * PI, "M₀ from Δa₀");
        close(
            ade.energy(a0, 10.0 * PI),
            0.02 * PI * PI * 5.1,
            "W(M = 10π)",
        );
        close(
            ade.delta(a0, 10.0 * PI, 0.5 * PI),
            2.0 * PI * 5.1 / a0 * (0.9 * PI * 0.9 * PI - 0.16 * PI * PI),
            "W(10.5π) − W(10π)",
        );
        close(
            reduced_area_difference(10.0 * PI, a0),
            1.25,
            "Δa = M/(4πR₀)",
        );
    }

    /// The reduced form: W/(8πκ) = πᾱ(Δa − Δa₀)² with Δa = M/(4πR₀).
    #[test]
    fn reduced_form_matches() {
        let a0 = 37.0;
        let ade = Ade {
            kappa: 3.0,
            alpha: 1.7,
            target: AdeTarget::DeltaA0(1.2),
            area: Some(a0),
        };
        let m = 25.0;
        let da = reduced_area_difference(m, a0);
        let w = ade.energy(a0, m);
        let reduced = PI * 1.7 * (da - 1.2) * (da - 1.2);
        assert!(
            (w / (8.0 * PI * 3.0) - reduced).abs() < 1e-12 * reduced,
            "{w}"
        );
        // A sphere of radius R: M = 4πR, A = 4πR², Δa = 1.
        let r = 2.5;
        assert!((reduced_area_difference(4.0 * PI * r, 4.0 * PI * r * r) - 1.0).abs() < 1e-15);
        let dm = 0.3;
        let d = ade.delta(a0, m, dm);
        assert!((d - (ade.energy(a0, m + dm) - w)).abs() < 1e-12 * w);
    }
}
