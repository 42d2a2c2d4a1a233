//! Reweighting energy samples from several temperatures to any temperature in
//! between: the multistate Bennett acceptance ratio (MBAR; Shirts & Chodera
//! 2008), which for samples of one Hamiltonian at inverse temperatures β_k is
//! also the zero-bin-width limit of WHAM.
//!
//! With N_k samples from state k and all samples pooled (n runs over all of
//! them), the dimensionless free energies f_k = −ln Z_k solve
//!
//!   f_i = −ln Σ_n exp(−β_i E_n) / Σ_k N_k exp(f_k − β_k E_n),
//!
//! fixed by f_0 = 0, and the average of A at β is
//!
//!   ⟨A⟩_β = Σ_n w_n A_n / Σ_n w_n,  w_n = exp(−β E_n) / Σ_k N_k exp(f_k − β_k E_n).
//!
//! Every sum is taken in log space (log-sum-exp), so energies of thousands
//! of kT do not overflow. The estimate is only as good as the overlap of the
//! sampled distributions: a β far outside the sampled range, or between two
//! states whose energy histograms do not overlap, gives a number dominated
//! by a few samples. [`Mbar::effective_samples`] says how many carry the
//! weight. Samples within a state are assumed exchangeable; for errors of
//! correlated chains, block the series and reweight each block.

/// The MBAR solution for samples of one Hamiltonian at several temperatures.
#[derive(Debug, Clone)]
pub struct Mbar {
    betas: Vec<f64>,
    counts: Vec<f64>,
    energies: Vec<f64>,
    /// ln Σ_k N_k exp(f_k − β_k E_n) for every pooled sample.
    log_denominator: Vec<f64>,
    f: Vec<f64>,
    iterations: usize,
}

/// ln Σ exp(x) of the values `x` yields.
fn log_sum_exp(x: impl Iterator<Item = f64> + Clone) -> f64 {
    let m = x.clone().fold(f64::NEG_INFINITY, f64::max);
    if m == f64::NEG_INFINITY {
        return m;
    }
    m + x.map(|v| (v - m).exp()).sum::<f64>().ln()
}

impl Mbar {
    /// Solve for the free energies of the states that sampled `energies[k]`
    /// at inverse temperature `betas[k]` (to a largest change of 1e-12 per
    /// iteration, at most 100 000 iterations).
    pub fn new(energies: &[Vec<f64>], betas: &[f64]) -> Result<Mbar, String> {
        if energies.len() != betas.len() || energies.is_empty() {
            return Err(format!(
                "reweight: {} energy series for {} temperatures",
                energies.len(),
                betas.len()
            ));
        }
        for (k, (e, &b)) in energies.iter().zip(betas).enumerate() {
            if e.is_empty() {
                return Err(format!("reweight: state {k} has no samples"));
            }
            if !(b.is_finite() && b > 0.0) {
                return Err(format!(
                    "reweight: state {k} has β = {b}; every kT must be > 0"
                ));
            }
            if let Some(x) = e.iter().find(|x| !x.is_finite()) {
                return Err(format!("reweight: state {k} has an energy {x}"));
            }
        }
        let counts: Vec<f64> = energies.iter().map(|e| e.len() as f64).collect();
        let pooled: Vec<f64> = energies.iter().flatten().copied().collect();
        let mut f = vec![0.0; betas.len()];
        let mut log_den = vec![0.0; pooled.len()];
        let mut iterations = 0;
        loop {
            for (n, &e) in pooled.iter().enumerate() {
                log_den[n] = log_sum_exp(
                    counts
                        .iter()
                        .zip(&f)
                        .zip(betas)
                        .map(|((&c, &fk), &bk)| c.ln() + fk - bk * e),
                );
            }
            let mut next: Vec<f64> = betas
                .iter()
                .map(|&bi| -log_sum_exp(pooled.iter().zip(&log_den).map(|(&e, &d)| -bi * e - d)))
                .collect();
            let shift = next[0];
            next.iter_mut().for_each(|x| *x -= shift);
            let change = next
                .iter()
                .zip(&f)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            f = next;
            iterations += 1;
            if change < 1e-12 {
                break;
            }
            if iterations >= 100_000 {
                return Err(format!(
                    "reweight: the free energies did not converge (largest change {change:e} after {iterations} iterations): the states' energy distributions hardly overlap"
                ));
            }
        }
        for (n, &e) in pooled.iter().enumerate() {
            log_den[n] = log_sum_exp(
                counts
                    .iter()
                    .zip(&f)
                    .zip(betas)
                    .map(|((&c, &fk), &bk)| c.ln() + fk - bk * e),
            );
        }
        Ok(Mbar {
            betas: betas.to_vec(),
            counts,
            energies: pooled,
            log_denominator: log_den,
            f,
            iterations,
        })
    }

    /// Dimensionless free energies f_k = −ln Z_k, with f_0 = 0.
    pub fn free_energies(&self) -> &[f64] {
        &self.f
    }

    /// Iterations the self-consistent solution took.
    pub fn iterations(&self) -> usize {
        self.iterations
    }

    /// The inverse temperatures of the sampled states.
    pub fn betas(&self) -> &[f64] {
        &self.betas
    }

    /// Samples per state.
    pub fn counts(&self) -> &[f64] {
        &self.counts
    }

    /// The normalised weight of every pooled sample (states in order, each
    /// state's samples in order) at inverse temperature `beta`.
    pub fn weights(&self, beta: f64) -> Vec<f64> {
        let logw: Vec<f64> = self
            .energies
            .iter()
            .zip(&self.log_denominator)
            .map(|(&e, &d)| -beta * e - d)
            .collect();
        let norm = log_sum_exp(logw.iter().copied());
        logw.iter().map(|&l| (l - norm).exp()).collect()
    }

    /// ⟨E⟩ and Var E at inverse temperature `beta`.
    pub fn energy_moments(&self, beta: f64) -> (f64, f64) {
        let w = self.weights(beta);
        let mean: f64 = w.iter().zip(&self.energies).map(|(w, e)| w * e).sum();
        let var: f64 = w
            .iter()
            .zip(&self.energies)
            .map(|(w, e)| w * (e - mean) * (e - mean))
            .sum();
        (mean, var)
    }

    /// ⟨A⟩ at inverse temperature `beta`, for values `a[k][n]` of sample n of
    /// state k (the same shape as the energies).
    pub fn expectation(&self, beta: f64, a: &[Vec<f64>]) -> Result<f64, String> {
        let shape_ok = a.len() == self.counts.len()
            && a.iter()
                .zip(&self.counts)
                .all(|(x, &c)| x.len() as f64 == c);
        if !shape_ok {
            return Err("reweight: the values do not have the shape of the energies (one series per state, one value per sample)".into());
        }
        let w = self.weights(beta);
        Ok(w.iter().zip(a.iter().flatten()).map(|(w, x)| w * x).sum())
    }

    /// Kish's effective number of samples at `beta`, (Σw)² / Σw²: how many
    /// independent samples the weighted estimate is worth.
    pub fn effective_samples(&self, beta: f64) -> f64 {
        let w = self.weights(beta);
        1.0 / w.iter().map(|x| x * x).sum::<f64>()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_rng::TestRng;

    /// Energies of a d-dimensional harmonic oscillator, E = ½|x|², x ~ N(0, kT):
    /// Z ∝ kT^{d/2}, ⟨E⟩ = d kT / 2, Var E = d kT² / 2, all exact.
    fn oscillator(rng: &mut TestRng, d: usize, kt: f64, n: usize) -> Vec<f64> {
        (0..n)
            .map(|_| (0..d).map(|_| rng.normal().powi(2)).sum::<f64>() * 0.5 * kt)
            .collect()
    }

    const D: usize = 10;
    const KTS: [f64; 4] = [1.0, 1.5, 2.25, 3.4];

    fn solved() -> Mbar {
        let mut rng = TestRng::new(5);
        let e: Vec<Vec<f64>> = KTS
            .iter()
            .map(|&t| oscillator(&mut rng, D, t, 20_000))
            .collect();
        let betas: Vec<f64> = KTS.iter().map(|t| 1.0 / t).collect();
        Mbar::new(&e, &betas).unwrap()
    }

    #[test]
    fn free_energies_match_the_partition_functions() {
        let m = solved();
        for (k, &t) in KTS.iter().enumerate() {
            // f_k − f_0 = −(d/2) ln(kT_k / kT_0)
            let exact = -(D as f64 / 2.0) * (t / KTS[0]).ln();
            let got = m.free_energies()[k];
            assert!(
                (got - exact).abs() < 0.05,
                "state {k}: f = {got}, exact {exact}"
            );
        }
    }

    /// Between the sampled temperatures, ⟨E⟩ and Var E within 4 standard
    /// errors of the exact values (the error of a direct run of the
    /// effective sample count: √(Var E / N_eff) and Var E · √(2 / N_eff)
    /// for a nearly Gaussian E).
    #[test]
    fn moments_between_the_temperatures_are_exact() {
        let m = solved();
        for kt in [1.2, 1.8, 2.8] {
            let (mean, var) = m.energy_moments(1.0 / kt);
            let (em, ev) = (D as f64 * kt / 2.0, D as f64 * kt * kt / 2.0);
            let n_eff = m.effective_samples(1.0 / kt);
            let (sm, sv) = ((ev / n_eff).sqrt(), ev * (2.0 / n_eff).sqrt());
            assert!(n_eff > 5000.0, "kT {kt}: {n_eff} effective samples");
            assert!(
                (mean - em).abs() < 4.0 * sm,
                "kT {kt}: ⟨E⟩ = {mean}, exact {em} ± {sm}"
            );
            assert!(
                (var - ev).abs() < 4.0 * sv,
                "kT {kt}: Var E = {var}, exact {ev} ± {sv}"
            );
        }
    }

    #[test]
    fn bad_input_is_named() {
        assert!(Mbar::new(&[vec![1.0]], &[0.0])
            .unwrap_err()
            .contains("β = 0"));
        assert!(Mbar::new(&[vec![]], &[1.0])
            .unwrap_err()
            .contains("no samples"));
        let m = Mbar::new(&[vec![1.0, 2.0]], &[1.0]).unwrap();
        assert!(m
            .expectation(1.0, &[vec![1.0]])
            .unwrap_err()
            .contains("shape"));
    }
}
