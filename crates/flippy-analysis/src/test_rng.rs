//! The deterministic generator of the analysis modules' unit tests (the
//! synthetic series and spectra of `stats` and `spectrum`): xorshift64*
//! uniforms and Box–Muller normals.

use std::f64::consts::PI;

/// xorshift64* with Box–Muller normals.
pub(crate) struct TestRng {
    state: u64,
}

impl TestRng {
    /// A generator seeded with `seed` (any value; the state is never zero).
    pub(crate) fn new(seed: u64) -> Self {
        Self {
            state: seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1,
        }
    }

    /// A uniform in (0, 1].
    pub(crate) fn uniform(&mut self) -> f64 {
        self.state ^= self.state >> 12;
        self.state ^= self.state << 25;
        self.state ^= self.state >> 27;
        let r = self.state.wrapping_mul(0x2545_F491_4F6C_DD1D);
        // 53 high bits, shifted into (0, 1] so ln() is finite.
        ((r >> 11) as f64 + 1.0) / (1u64 << 53) as f64
    }

    /// Two independent standard normals from two uniforms (Box–Muller).
    pub(crate) fn normal_pair(&mut self) -> (f64, f64) {
        let r = (-2.0 * self.uniform().ln()).sqrt();
        let a = 2.0 * PI * self.uniform();
        (r * a.cos(), r * a.sin())
    }

    /// One standard normal: the first of a fresh pair.
    pub(crate) fn normal(&mut self) -> f64 {
        self.normal_pair().0
    }
}
