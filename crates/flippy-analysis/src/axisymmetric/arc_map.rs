//! The arc-length map of the tangent-angle model ([`ArcMap`]): a smooth reparametrisation
//! that gives a stomatocyte's narrow neck many times its share of the parameter, and the
//! neck finder it is built around.

use crate::spheroid::gauss_legendre;
use std::f64::consts::PI;

/// A smooth, monotone map `s(t)` of `[0, 1]` onto itself that puts more of the parameter
/// `t` where the contour bends sharply: `ds/dt = σ(t) = Z / (1 + β g(t))` with
/// `g(t) = P(t − t_c) + P(t + t_c)` and the Poisson kernel
/// `P(x) = (1 − ρ²) / (1 − 2ρ cos πx + ρ²)`. `σ` is even about both ends, so `s(t) − t` is
/// odd there and a function that is smooth in `s` through the poles stays smooth in `t`:
/// the sine series keeps converging spectrally. `β = 0` is the identity.
#[derive(Clone, Debug)]
pub(super) struct ArcMap {
    pub(super) beta: f64,
    pub(super) rho: f64,
    pub(super) tc: f64,
    pub(super) z: f64,
    /// `(s, r)` of the neck the map was built for (arc length and radius at unit length).
    pub(super) neck: Option<(f64, f64)>,
    /// `(t_k, s(t_k))` on a uniform `t` grid, for the inverse map.
    pub(super) table: Vec<(f64, f64)>,
}

/// Grid of the inverse-map table; cubic Hermite interpolation on it is exact to ~1e-13.
pub(super) const MAP_TABLE: usize = 2048;

impl ArcMap {
    pub(super) fn identity() -> Self {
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
    pub(super) fn for_neck(s_n: f64, r_n: f64) -> Self {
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

    pub(super) fn build(beta: f64, rho: f64, tc: f64, neck: Option<(f64, f64)>) -> Self {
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

    pub(super) fn kernel(&self, x: f64) -> f64 {
        let r = self.rho;
        (1.0 - r * r) / (1.0 - 2.0 * r * (PI * x).cos() + r * r)
    }

    /// `ds/dt`.
    pub(super) fn sigma(&self, t: f64) -> f64 {
        if self.beta == 0.0 {
            return 1.0;
        }
        let g = self.kernel(t - self.tc) + self.kernel(t + self.tc);
        self.z / (1.0 + self.beta * g)
    }

    /// `s(t)`.
    pub(super) fn arc(&self, t: f64) -> f64 {
        if self.beta == 0.0 {
            return t;
        }
        self.hermite(t, |e| e.0, |e| e.1, |m, t| m.sigma(t))
    }

    /// `t(s)`.
    pub(super) fn inverse(&self, s: f64) -> f64 {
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

    pub(super) fn locate(&self, y: f64, key: impl Fn(&(f64, f64)) -> f64) -> usize {
        let k = self.table.partition_point(|e| key(e) <= y);
        k.clamp(1, self.table.len() - 1) - 1
    }

    pub(super) fn hermite(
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
pub(super) fn hermite_step(x: f64, x0: f64, x1: f64, y0: f64, y1: f64, d0: f64, d1: f64) -> f64 {
    let h = x1 - x0;
    let u = (x - x0) / h;
    let (u2, u3) = (u * u, u * u * u);
    (2.0 * u3 - 3.0 * u2 + 1.0) * y0
        + (u3 - 2.0 * u2 + u) * h * d0
        + (-2.0 * u3 + 3.0 * u2) * y1
        + (u3 - u2) * h * d1
}

/// The narrowest point of a neck: the first place after the outer bulb where the contour
/// turns from moving towards the axis to moving away from it (`cos ψ` from negative to
/// positive: `ψ` rising through 3π/2 in a stomatocyte's invagination, falling through π/2
/// at a pear's or dumbbell's waist). Returns `(s_n, r_n)` at unit length.
pub(super) fn find_neck(psi: &dyn Fn(f64) -> f64) -> Option<(f64, f64)> {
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
        if prev_cos < 0.0 && c >= 0.0 {
            return Some((s - h * c / (c - prev_cos), r));
        }
        prev_cos = c;
    }
    None
}
