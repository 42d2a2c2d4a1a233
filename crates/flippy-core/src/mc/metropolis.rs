//! The acceptance test (Metropolis with an optional Hastings factor) and
//! the energy terms evaluated on the nodes an applied update touched: an
//! alternative bending scheme and the user-written term.

use super::{Updater, UserEnergyForm, UserRef};
use crate::geometry::Membrane;
use rand::Rng;

impl Updater {
    /// Metropolis test with an optional Hastings ratio.
    #[inline]
    pub(super) fn metropolis(&mut self, de: f64, hastings: f64) -> bool {
        if de.is_nan() {
            return false;
        }
        let kt = self.params.kt;
        if kt == 0.0 {
            return de <= 0.0;
        }
        if de <= 0.0 && hastings >= 1.0 {
            // Then w = exp(−ΔE/kT)·h ≥ 1 (kT is finite and > 0): accepted with
            // no uniform drawn, exactly as below, without the call to exp.
            return true;
        }
        let w = (-de / kt).exp() * hastings;
        w >= 1.0 || self.rng.gen::<f64>() < w
    }

    /// The energy terms evaluated on the touched nodes of an applied update:
    /// an alternative bending scheme and the user term.
    pub(super) fn local_energy(
        &self,
        m: &Membrane,
        i: usize,
        u: &mut UserRef,
    ) -> Result<f64, String> {
        let mut e = 0.0;
        if let Some((k, scheme)) = self.energy.local_scheme() {
            e += self.energy.local_bending(m, k, scheme, &self.touched, None);
        }
        if u.is_some() {
            e += self.user_energy(m, i, u)?;
        }
        Ok(e)
    }

    fn user_energy(&self, m: &Membrane, i: usize, u: &mut UserRef) -> Result<f64, String> {
        let u = u.as_deref_mut().expect("user energy present");
        match u.form() {
            UserEnergyForm::Updated => u.node_energy(i, m),
            UserEnergyForm::PerNode => {
                let mut s = 0.0;
                for &n in &self.touched {
                    s += u.node_energy(n, m)?;
                }
                Ok(s)
            }
        }
    }
}
