//! Statistics of correlated Monte Carlo time series: the numbers a user needs
//! before trusting a mean.
//!
//! This module owns
//! - [`TimeSeries`], a growable series with mean and variance;
//! - the normalised autocorrelation function [`autocorrelation`];
//! - the integrated autocorrelation time with Sokal's automatic window
//!   ([`integrated_autocorrelation_time`], [`autocorrelation_time`]);
//! - Flyvbjerg–Petersen blocking ([`block_average`]);
//! - detection of the end of the equilibration transient
//!   ([`equilibration_index`], [`detect_equilibration`]).
//!
//! Conventions (used everywhere in this module):
//! - The autocorrelation at lag t is the biased estimator
//!   `c(t) = (1/N) Σ_{i<N−t} (x_i − x̄)(x_{i+t} − x̄)`, normalised `ρ(t) = c(t)/c(0)`.
//!   The 1/N (not 1/(N−t)) keeps the estimate positive semi-definite and damps the
//!   noisy tail.
//! - The integrated autocorrelation time is `τ_int = ½ + Σ_{t=1}^{W} ρ(t)`, so an
//!   uncorrelated series has `τ_int = ½`, the variance of the mean is
//!   `σ² · 2τ_int / N` and the effective number of independent samples is
//!   `N_eff = N / (2 τ_int)`. (Some texts use `τ = 1 + 2 Σ ρ`, which is our `2τ_int`.)
//! - Degenerate input (fewer than two samples, zero variance) gives `τ_int = ½`;
//!   estimates are never reported below ½, so `N_eff ≤ N` always.

/// A growable scalar time series (e.g. the energy after every sweep).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TimeSeries {
    values: Vec<f64>,
}

impl TimeSeries {
    /// An empty series.
    pub fn new() -> Self {
        Self::default()
    }

    /// Appends one sample.
    pub fn push(&mut self, value: f64) {
        self.values.push(value);
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.values.len()
    }

    /// True when the series holds no sample.
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// The samples in order.
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// Arithmetic mean; NaN for an empty series.
    pub fn mean(&self) -> f64 {
        mean(&self.values)
    }

    /// Unbiased sample variance (divides by N − 1); NaN for fewer than two samples.
    pub fn variance(&self) -> f64 {
        let n = self.values.len();
        if n < 2 {
            return f64::NAN;
        }
        let m = self.mean();
        self.values.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (n - 1) as f64
    }

    /// Integrated autocorrelation time of the whole series, see
    /// [`integrated_autocorrelation_time`].
    pub fn tau_int(&self) -> f64 {
        integrated_autocorrelation_time(&self.values)
    }

    /// Blocking analysis of the whole series, see [`block_average`].
    pub fn block_average(&self) -> BlockAverage {
        block_average(&self.values)
    }
}

impl From<Vec<f64>> for TimeSeries {
    fn from(values: Vec<f64>) -> Self {
        Self { values }
    }
}

impl Extend<f64> for TimeSeries {
    fn extend<I: IntoIterator<Item = f64>>(&mut self, iter: I) {
        self.values.extend(iter);
    }
}

fn mean(x: &[f64]) -> f64 {
    if x.is_empty() {
        return f64::NAN;
    }
    x.iter().sum::<f64>() / x.len() as f64
}

/// Normalised autocorrelation `ρ(t)` for `t = 0..=max_lag` (conventions in the
/// module docs; `ρ(0) = 1`).
///
/// `max_lag` is clamped to `N − 1`. An empty input gives an empty vector; a constant
/// series gives `ρ(0) = 1` and zeros. Small lag ranges are summed directly, large
/// ones go through a zero-padded FFT (O(N log N)).
pub fn autocorrelation(x: &[f64], max_lag: usize) -> Vec<f64> {
    let n = x.len();
    if n == 0 {
        return Vec::new();
    }
    let max_lag = max_lag.min(n - 1);
    let m = mean(x);
    let d: Vec<f64> = x.iter().map(|v| v - m).collect();
    // Direct summation costs N·L, the two FFTs about 4·M·log2(M) with M ≥ 2N.
    let padded = (2 * n).next_power_of_two();
    let fft_cost = 4 * padded * (padded.trailing_zeros() as usize);
    let mut c = if n * (max_lag + 1) <= fft_cost {
        (0..=max_lag).map(|t| dot(&d[..n - t], &d[t..])).collect()
    } else {
        autocovariance_fft(&d, max_lag, padded)
    };
    let c0 = c[0];
    if c0 <= 0.0 || !c0.is_finite() {
        c.iter_mut().for_each(|v| *v = 0.0);
        c[0] = 1.0;
        return c;
    }
    c.iter_mut().for_each(|v| *v /= c0);
    c
}

/// `Σ a_i b_i` in blocks of four (fewer iterator steps, and four independent sums).
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let tail: f64 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum();
    for (x, y) in ca.zip(cb) {
        acc[0] += x[0] * y[0];
        acc[1] += x[1] * y[1];
        acc[2] += x[2] * y[2];
        acc[3] += x[3] * y[3];
    }
    acc[0] + acc[1] + acc[2] + acc[3] + tail
}

/// Unnormalised lag sums `Σ_i d_i d_{i+t}` for `t = 0..=max_lag` via the
/// Wiener–Khinchin theorem; `padded ≥ 2N` avoids circular wrap-around.
fn autocovariance_fft(d: &[f64], max_lag: usize, padded: usize) -> Vec<f64> {
    let mut re = vec![0.0; padded];
    let mut im = vec![0.0; padded];
    re[..d.len()].copy_from_slice(d);
    let twiddles = twiddle_table(padded);
    fft_in_place(&mut re, &mut im, &twiddles, false);
    for (r, i) in re.iter_mut().zip(im.iter_mut()) {
        *r = *r * *r + *i * *i;
        *i = 0.0;
    }
    fft_in_place(&mut re, &mut im, &twiddles, true);
    re.truncate(max_lag + 1);
    re.iter_mut().for_each(|v| *v /= padded as f64);
    re
}

/// `e^{−2πik/M}` for `k < M/2`, shared by all butterfly stages.
fn twiddle_table(m: usize) -> Vec<(f64, f64)> {
    (0..m / 2)
        .map(|k| {
            let a = -2.0 * std::f64::consts::PI * k as f64 / m as f64;
            (a.cos(), a.sin())
        })
        .collect()
}

/// Iterative radix-2 FFT (unnormalised); `inverse` conjugates the twiddles.
fn fft_in_place(re: &mut [f64], im: &mut [f64], twiddles: &[(f64, f64)], inverse: bool) {
    let n = re.len();
    debug_assert!(n.is_power_of_two());
    let bits = n.trailing_zeros();
    if bits == 0 {
        return;
    }
    for i in 0..n {
        let j = i.reverse_bits() >> (usize::BITS - bits);
        if j > i {
            re.swap(i, j);
            im.swap(i, j);
        }
    }
    let mut len = 2;
    while len <= n {
        let half = len / 2;
        let stride = n / len;
        for start in (0..n).step_by(len) {
            for k in 0..half {
                let (wr, wi) = twiddles[k * stride];
                let wi = if inverse { -wi } else { wi };
                let (a, b) = (start + k, start + k + half);
                let tr = wr * re[b] - wi * im[b];
                let ti = wr * im[b] + wi * re[b];
                re[b] = re[a] - tr;
                im[b] = im[a] - ti;
                re[a] += tr;
                im[a] += ti;
            }
        }
        len *= 2;
    }
}

/// Default window constant `c` in Sokal's rule `W ≥ c·τ_int(W)`.
pub const SOKAL_WINDOW_C: f64 = 5.0;

/// Result of the windowed autocorrelation-time estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AutocorrelationTime {
    /// `τ_int = ½ + Σ_{t=1}^{W} ρ(t)`, never below ½.
    pub tau: f64,
    /// The summation window `W` that was used.
    pub window: usize,
    /// False when no window up to `N − 1` met `W ≥ c·τ_int(W)`: the series is too
    /// short for its correlation time and `tau` is a lower bound at best.
    pub converged: bool,
    /// `converged` and `N ≥ 50·τ_int`. A series only a few correlation times long
    /// can meet the window rule with a far too small `τ_int` (mean subtraction eats
    /// the slow part of `ρ`); Sokal asks for `N ≳ 1000·τ_int` for an accurate `τ_int`,
    /// 50 is the floor below which neither `τ_int` nor an error bar should be trusted.
    pub reliable: bool,
}

/// Fewest correlation times a series must span for [`AutocorrelationTime::reliable`].
const MIN_SPAN_IN_TAU: f64 = 50.0;

impl AutocorrelationTime {
    /// Effective number of independent samples `N / (2τ_int)` for a series of length `n`.
    pub fn effective_samples(&self, n: usize) -> f64 {
        n as f64 / (2.0 * self.tau)
    }
}

/// Integrated autocorrelation time with Sokal's automatic windowing, `c = 5`.
///
/// Convention: `τ_int = ½ + Σ_{t=1}^{W} ρ(t)` (white noise → ½; `N_eff = N/(2τ_int)`),
/// with `W` the smallest window satisfying `W ≥ 5·τ_int(W)`. The estimate is
/// reliable when `N` exceeds roughly `1000·τ_int`; see [`autocorrelation_time`] for
/// the window and whether the criterion was met.
pub fn integrated_autocorrelation_time(x: &[f64]) -> f64 {
    autocorrelation_time(x, SOKAL_WINDOW_C).tau
}

/// Sokal's windowed estimate of `τ_int` with window constant `c` (see module docs).
///
/// Lags up to 64 are summed directly, so short correlation times cost O(N); longer
/// ones take one full-length FFT.
pub fn autocorrelation_time(x: &[f64], c: f64) -> AutocorrelationTime {
    let n = x.len();
    let trivial = AutocorrelationTime {
        tau: 0.5,
        window: 0,
        converged: true,
        reliable: true,
    };
    let result = |tau: f64, window: usize, converged: bool| {
        let tau = tau.max(0.5);
        AutocorrelationTime {
            tau,
            window,
            converged,
            reliable: converged && n as f64 >= MIN_SPAN_IN_TAU * tau,
        }
    };
    if n < 2 {
        return trivial;
    }
    // Short prefix first (direct sums, O(N·64)); if the window rule needs more lags,
    // one FFT gives all of them.
    for lags in [64.min(n - 1), n - 1] {
        let rho = autocorrelation(x, lags);
        if rho.iter().skip(1).all(|&r| r == 0.0) {
            return trivial; // constant series
        }
        let mut tau = 0.5;
        for (w, r) in rho.iter().enumerate().skip(1) {
            tau += r;
            if w as f64 >= c * tau {
                return result(tau, w, true);
            }
        }
        if lags == n - 1 {
            return result(tau, lags, false);
        }
    }
    unreachable!("the last pass covers every lag")
}

/// Result of a Flyvbjerg–Petersen blocking analysis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BlockAverage {
    /// Mean of all samples.
    pub mean: f64,
    /// Standard error of the mean at the chosen blocking level.
    pub std_error: f64,
    /// Statistical uncertainty of `std_error` itself, `std_error / √(2(n_blocks − 1))`.
    pub std_error_err: f64,
    /// Number of blocks at the chosen level.
    pub n_blocks: usize,
    /// Samples per block at the chosen level (a power of two).
    pub block_size: usize,
    /// False when no plateau was found; `std_error` is then the largest estimate
    /// among the levels with enough blocks, and probably still too small.
    pub converged: bool,
}

/// Fewest blocks a level may have to take part in the plateau search.
const MIN_BLOCKS: usize = 8;

/// Flyvbjerg–Petersen blocking estimate of the standard error of the mean.
///
/// Level 0 is the raw series; each next level averages neighbouring pairs (a trailing
/// odd sample is dropped). At level k with n blocks the error estimate is
/// `e_k = √(s²/(n − 1))`, `s²` the biased variance of the block means, with
/// uncertainty `δ_k = e_k/√(2(n − 1))`. For correlated data `e_k` rises with k and
/// levels off once blocks are longer than the correlation time.
///
/// Plateau rule: the chosen level is the first k for which the next level does not
/// exceed it by more than its own uncertainty, `e_{k+1} < e_k + δ_k`, considering
/// only levels whose successor still has at least 8 blocks. If no level qualifies
/// the largest `e_k` is returned with `converged = false`.
///
/// Empty input gives NaN mean and error; a single sample gives a NaN error.
pub fn block_average(x: &[f64]) -> BlockAverage {
    let n = x.len();
    let m = mean(x);
    if n < 2 {
        return BlockAverage {
            mean: m,
            std_error: f64::NAN,
            std_error_err: f64::NAN,
            n_blocks: n,
            block_size: 1,
            converged: false,
        };
    }
    // (block_size, n_blocks, e_k, δ_k) for every level with at least two blocks.
    let mut levels: Vec<(usize, usize, f64, f64)> = Vec::new();
    let mut data = x.to_vec();
    let mut block_size = 1;
    while data.len() >= 2 {
        let nb = data.len();
        let mb = mean(&data);
        let s2 = data.iter().map(|v| (v - mb) * (v - mb)).sum::<f64>() / nb as f64;
        let e = (s2 / (nb - 1) as f64).sqrt();
        levels.push((block_size, nb, e, e / (2.0 * (nb - 1) as f64).sqrt()));
        data = data.chunks_exact(2).map(|p| 0.5 * (p[0] + p[1])).collect();
        block_size *= 2;
    }
    let pick = |k: usize, converged: bool| {
        let (block_size, n_blocks, e, de) = levels[k];
        BlockAverage {
            mean: m,
            std_error: e,
            std_error_err: de,
            n_blocks,
            block_size,
            converged,
        }
    };
    for k in 0..levels.len().saturating_sub(1) {
        if levels[k + 1].1 < MIN_BLOCKS {
            break;
        }
        if levels[k + 1].2 < levels[k].2 + levels[k].3 {
            return pick(k, true);
        }
    }
    // No plateau: the most conservative estimate among levels with enough blocks.
    let k_max = (0..levels.len())
        .filter(|&k| levels[k].1 >= MIN_BLOCKS || k == 0)
        .max_by(|&a, &b| levels[a].2.total_cmp(&levels[b].2))
        .unwrap_or(0);
    pick(k_max, false)
}

/// Result of [`detect_equilibration`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Equilibration {
    /// First sample of the production part.
    pub start: usize,
    /// `τ_int` of `x[start..]`.
    pub tau: f64,
    /// `(N − start)/(2τ_int)`, the quantity that was maximised.
    pub n_effective: f64,
}

/// Index where equilibration ends, from 20 candidate starts in the first half.
///
/// See [`detect_equilibration`]; this is that with `n_candidates = 20`.
pub fn equilibration_index(x: &[f64]) -> usize {
    detect_equilibration(x, 20).start
}

/// Chodera-style (J. Chem. Theory Comput. 12, 1799 (2016)) equilibration detection.
///
/// Candidate starts `t0 = k·N/(2·n_candidates)`, `k = 0..n_candidates`, cover the first
/// half of the series. For each, `τ_int` of `x[t0..]` is estimated
/// ([`integrated_autocorrelation_time`]) and the start maximising the effective
/// number of independent samples `(N − t0)/(2τ_int(t0))` wins (the earliest on ties).
/// A transient inflates the variance and the correlation time of any suffix that
/// contains it, so discarding it pays until the loss of samples dominates.
///
/// The result is only as fine as the grid (spacing N/(2·n_candidates)); fewer than
/// four samples give start 0.
pub fn detect_equilibration(x: &[f64], n_candidates: usize) -> Equilibration {
    let n = x.len();
    let n_candidates = n_candidates.max(1);
    let mut best = Equilibration {
        start: 0,
        tau: 0.5,
        n_effective: n as f64,
    };
    if n < 4 {
        return best;
    }
    best.n_effective = f64::NEG_INFINITY;
    for k in 0..n_candidates {
        let t0 = k * n / (2 * n_candidates);
        if k > 0 && t0 == best.start {
            continue;
        }
        let tau = integrated_autocorrelation_time(&x[t0..]);
        let n_eff = (n - t0) as f64 / (2.0 * tau);
        if n_eff > best.n_effective {
            best = Equilibration {
                start: t0,
                tau,
                n_effective: n_eff,
            };
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::test_rng::TestRng;

    /// Deterministic standard normals, both of each Box–Muller pair.
    struct Gauss {
        rng: TestRng,
        spare: Option<f64>,
    }

    impl Gauss {
        fn new(seed: u64) -> Self {
            Self {
                rng: TestRng::new(seed),
                spare: None,
            }
        }
        fn normal(&mut self) -> f64 {
            if let Some(s) = self.spare.take() {
                return s;
            }
            let (c, s) = self.rng.normal_pair();
            self.spare = Some(s);
            c
        }
    }

    /// Stationary AR(1) with unit variance: x' = φx + √(1−φ²)ε.
    fn ar1(phi: f64, n: usize, seed: u64) -> Vec<f64> {
        let mut g = Gauss::new(seed);
        let s = (1.0 - phi * phi).sqrt();
        let mut x = g.normal();
        (0..n)
            .map(|_| {
                let v = x;
                x = phi * x + s * g.normal();
                v
            })
            .collect()
    }

    #[test]
    fn time_series_basics() {
        let mut ts = TimeSeries::new();
        assert!(ts.is_empty());
        assert!(ts.mean().is_nan());
        ts.extend([1.0, 2.0, 3.0]);
        ts.push(4.0);
        assert_eq!(ts.len(), 4);
        assert!((ts.mean() - 2.5).abs() < 1e-15);
        assert!((ts.variance() - 5.0 / 3.0).abs() < 1e-15);
    }

    #[test]
    fn autocorrelation_direct_and_fft_agree_and_match_ar1() {
        let x = ar1(0.8, 4000, 7);
        let full = autocorrelation(&x, 3999); // FFT path
        let short = autocorrelation(&x, 20); // direct path
        assert_eq!(full.len(), 4000);
        assert!((full[0] - 1.0).abs() < 1e-12);
        for t in 0..=20 {
            assert!((full[t] - short[t]).abs() < 1e-10, "lag {t}");
        }
        for (t, r) in short.iter().enumerate().take(6).skip(1) {
            assert!((r - 0.8f64.powi(t as i32)).abs() < 0.06, "lag {t}");
        }
    }

    #[test]
    fn tau_ar1_phi_09() {
        let phi = 0.9;
        let exact = (1.0 + phi) / (2.0 * (1.0 - phi)); // 9.5
        let x = ar1(phi, 200_000, 1);
        let est = autocorrelation_time(&x, SOKAL_WINDOW_C);
        eprintln!(
            "AR(1) φ=0.9: τ_int = {:.3} (exact {exact:.2}), W = {}",
            est.tau, est.window
        );
        assert!(est.converged && est.reliable);
        assert!((est.tau - exact).abs() < 0.15 * exact);
    }

    #[test]
    fn tau_white_noise() {
        let mut g = Gauss::new(3);
        let x: Vec<f64> = (0..50_000).map(|_| g.normal()).collect();
        let tau = integrated_autocorrelation_time(&x);
        eprintln!("white noise: τ_int = {tau:.4}");
        assert!((tau - 0.5).abs() < 0.1);
    }

    #[test]
    fn tau_degenerate_inputs() {
        assert_eq!(integrated_autocorrelation_time(&[]), 0.5);
        assert_eq!(integrated_autocorrelation_time(&[1.0]), 0.5);
        assert_eq!(integrated_autocorrelation_time(&[2.0; 100]), 0.5);
        // Too short for its correlation time: flagged, not silently trusted.
        let x = ar1(0.999, 300, 5);
        let est = autocorrelation_time(&x, SOKAL_WINDOW_C);
        eprintln!(
            "AR(1) φ=0.999, N=300: τ_int = {:.1} (exact 999.5), W = {}",
            est.tau, est.window
        );
        assert!(!est.reliable);
    }

    #[test]
    fn block_average_ar1_matches_tau() {
        let phi = 0.9;
        let n = 200_000;
        let tau = (1.0 + phi) / (2.0 * (1.0 - phi));
        let x = ar1(phi, n, 2);
        let ba = block_average(&x);
        let expected = 1.0 / (n as f64 / (2.0 * tau)).sqrt(); // σ = 1
        eprintln!(
            "AR(1) blocking: SE = {:.5} ± {:.5} (expected {expected:.5}), block {} × {}",
            ba.std_error, ba.std_error_err, ba.block_size, ba.n_blocks
        );
        assert!(ba.converged);
        assert!((ba.std_error - expected).abs() < 0.2 * expected);
        assert!((ba.mean - mean(&x)).abs() < 1e-15);
    }

    #[test]
    fn block_average_white_noise() {
        let mut g = Gauss::new(11);
        let n = 65_536;
        let x: Vec<f64> = (0..n).map(|_| g.normal()).collect();
        let ba = block_average(&x);
        let expected = 1.0 / (n as f64).sqrt();
        eprintln!(
            "white blocking: SE = {:.5} (expected {expected:.5})",
            ba.std_error
        );
        assert!((ba.std_error - expected).abs() < 0.1 * expected);
        assert!(block_average(&[1.0]).std_error.is_nan());
        assert!(block_average(&[]).mean.is_nan());
    }

    #[test]
    fn equilibration_finds_transient() {
        // Offset 10σ decaying over 500 steps on top of correlated and white noise.
        for (phi, seed) in [(0.0, 21), (0.5, 22), (0.9, 23)] {
            let n = 20_000;
            let sigma = 1.0;
            let mut x = ar1(phi, n, seed);
            for (t, v) in x.iter_mut().enumerate() {
                *v += 10.0 * sigma * (-(t as f64) / 500.0).exp();
            }
            let eq = detect_equilibration(&x, 20);
            eprintln!(
                "φ={phi}: t0 = {}, τ = {:.2}, N_eff = {:.0}",
                eq.start, eq.tau, eq.n_effective
            );
            assert!((300..=3000).contains(&eq.start), "t0 = {}", eq.start);
            assert_eq!(equilibration_index(&x), eq.start);
        }
        assert_eq!(equilibration_index(&[1.0, 2.0]), 0);
    }

    #[test]
    fn time_series_methods_are_the_free_functions_of_its_samples() {
        let mut state = 7u64;
        let v: Vec<f64> = (0..4000)
            .map(|_| {
                state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                (state >> 11) as f64 / (1u64 << 53) as f64
            })
            .collect();
        let ts = TimeSeries::from(v.clone());
        assert_eq!(ts.values(), &v[..]);
        assert_eq!(
            ts.tau_int().to_bits(),
            integrated_autocorrelation_time(&v).to_bits()
        );
        let (a, b) = (ts.block_average(), block_average(&v));
        assert_eq!(
            (a.mean.to_bits(), a.std_error.to_bits()),
            (b.mean.to_bits(), b.std_error.to_bits())
        );
        // Uniform white noise: τ_int = ½ and the variance 1/12, within sampling error.
        assert!((ts.tau_int() - 0.5).abs() < 0.1, "{}", ts.tau_int());
        assert!(
            (ts.variance() - 1.0 / 12.0).abs() < 0.005,
            "{}",
            ts.variance()
        );
        let t = autocorrelation_time(&v, 5.0);
        assert_eq!(t.effective_samples(4000), 4000.0 / (2.0 * t.tau));
        assert_eq!(
            TimeSeries::from(vec![1.0, 2.0, 3.0, 4.0]).variance(),
            5.0 / 3.0
        );
        assert!(TimeSeries::from(vec![1.0]).variance().is_nan());
        assert!(TimeSeries::new().mean().is_nan());
        assert!(autocorrelation(&[], 5).is_empty());
    }
}
