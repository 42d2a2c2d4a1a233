//! Lane arithmetic for the triangle kernel: the same code evaluates one
//! triangle on `f64` or two triangles at once on [`F2`], a pair of `f64` in
//! one SSE2 register (part of every x86-64 CPU).
//!
//! Bit-identity: IEEE addition, subtraction, multiplication, division and
//! square root are correctly rounded lane by lane, negation and selects only
//! move bits, and nothing is fused or reassociated. So each lane of a pair
//! goes through exactly the operations of the scalar code and gets the same
//! bits: a triangle's corners do not depend on which lane, or whether a
//! pair, computed them. (A move of a valence-6 node evaluates six triangles;
//! in pairs that is three passes of one instruction stream.)
//!
//! On x86-64 there is also [`F4`], four lanes in one AVX register, for code
//! compiled with AVX enabled (the move preview's AVX path): six triangles
//! are then a pass of four and a pass of two. AVX alone has no fused
//! multiply-add, so the same argument gives the scalar bits per lane.

use std::ops::{Add, Div, Mul, Neg, Sub};

/// Values the triangle kernel computes with: one or two `f64` lanes.
pub(crate) trait Lane:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// Per-lane truth values (all bits set or clear).
    type Mask: Copy;
    /// Every lane set to `x`, in a value of `like`'s kind. (It takes a
    /// value, not just the type, so that making an [`F4`] always starts
    /// from an existing one: see `F4`'s safety note.)
    fn splat(like: Self, x: f64) -> Self;
    /// Square root of each lane.
    fn sqrt(self) -> Self;
    /// Which lanes are `< 0` (false for NaN, as the scalar comparison).
    fn negative_mask(self) -> Self::Mask;
    /// `a or b` lane by lane.
    fn or(a: Self::Mask, b: Self::Mask) -> Self::Mask;
    /// `a and not b` lane by lane.
    fn and_not(a: Self::Mask, b: Self::Mask) -> Self::Mask;
    /// `if m { a } else { b }` lane by lane, without branches (whether a
    /// triangle is obtuse looks random to a branch predictor).
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
    /// Lane `lane` of `a` and of `b`, as one stored pair `[a, b]`.
    fn pair(a: Self, b: Self, lane: usize) -> [f64; 2];
}

impl Lane for f64 {
    type Mask = u64;

    #[inline(always)]
    fn splat(_: f64, x: f64) -> f64 {
        x
    }

    #[inline(always)]
    fn sqrt(self) -> f64 {
        f64::sqrt(self)
    }

    #[inline(always)]
    fn negative_mask(self) -> u64 {
        ((self < 0.0) as u64).wrapping_neg()
    }

    #[inline(always)]
    fn or(a: u64, b: u64) -> u64 {
        a | b
    }

    #[inline(always)]
    fn and_not(a: u64, b: u64) -> u64 {
        a & !b
    }

    #[inline(always)]
    fn select(m: u64, a: f64, b: f64) -> f64 {
        f64::from_bits((a.to_bits() & m) | (b.to_bits() & !m))
    }

    #[inline(always)]
    fn pair(a: f64, b: f64, lane: usize) -> [f64; 2] {
        debug_assert_eq!(lane, 0, "a scalar has one lane");
        [a, b]
    }
}

pub(crate) use pair_impl::F2;
#[cfg(target_arch = "x86_64")]
pub(crate) use quad_impl::F4;

/// `+ − × ÷` and negation for a newtype over one SIMD register, lane by
/// lane with the given intrinsics (negation flips the sign bits with `xor`
/// against `set1(−0.0)`, as scalar negation does). Callers state the
/// `unsafe` contract of their intrinsics (see each type's SAFETY note):
/// the intrinsics must be available on the CPU; they touch only registers.
#[cfg(target_arch = "x86_64")]
macro_rules! register_arithmetic {
    ($t:ident: $add:ident, $sub:ident, $mul:ident, $div:ident, $xor:ident, $set1:ident) => {
        register_arithmetic!(@binary $t: Add add $add, Sub sub $sub, Mul mul $mul, Div div $div);
        impl Neg for $t {
            type Output = $t;
            #[inline(always)]
            fn neg(self) -> $t {
                // SAFETY: the type's own note: its intrinsics are on this CPU; registers only.
                $t(unsafe { $xor(self.0, $set1(-0.0)) })
            }
        }
    };
    (@binary $t:ident: $($tr:ident $f:ident $op:ident),*) => {
        $(impl $tr for $t {
            type Output = $t;
            #[inline(always)]
            fn $f(self, o: $t) -> $t {
                // SAFETY: the type's own note: its intrinsics are on this CPU; registers only.
                $t(unsafe { $op(self.0, o.0) })
            }
        })*
    };
}

#[cfg(target_arch = "x86_64")]
mod pair_impl {
    use super::Lane;
    use std::arch::x86_64::*;
    use std::ops::{Add, Div, Mul, Neg, Sub};

    /// Two `f64` lanes in one SSE2 register (lane 0 is the low half).
    #[derive(Clone, Copy)]
    pub(crate) struct F2(__m128d);

    // SAFETY (every `unsafe` block below): SSE2 is part of the x86-64
    // baseline, so these intrinsics are always available; they read and
    // write only their register operands, except `pair`'s store, which
    // writes two f64s into a local `[f64; 2]`.

    impl F2 {
        /// `[lane0, lane1]`.
        #[inline(always)]
        pub(crate) fn new(lane0: f64, lane1: f64) -> F2 {
            // SAFETY: SSE2 is x86-64 baseline (see above).
            F2(unsafe { _mm_set_pd(lane1, lane0) })
        }
    }

    register_arithmetic!(F2: _mm_add_pd, _mm_sub_pd, _mm_mul_pd, _mm_div_pd, _mm_xor_pd, _mm_set1_pd);

    impl Lane for F2 {
        type Mask = __m128d;

        #[inline(always)]
        fn splat(_: F2, x: f64) -> F2 {
            // SAFETY: SSE2 is x86-64 baseline (see above).
            F2(unsafe { _mm_set1_pd(x) })
        }

        #[inline(always)]
        fn sqrt(self) -> F2 {
            // SAFETY: SSE2 is x86-64 baseline (see above).
            F2(unsafe { _mm_sqrt_pd(self.0) })
        }

        #[inline(always)]
        fn negative_mask(self) -> __m128d {
            // An ordered comparison: NaN lanes compare false.
            // SAFETY: SSE2 is x86-64 baseline (see above).
            unsafe { _mm_cmplt_pd(self.0, _mm_setzero_pd()) }
        }

        #[inline(always)]
        fn or(a: __m128d, b: __m128d) -> __m128d {
            // SAFETY: SSE2 is x86-64 baseline (see above).
            unsafe { _mm_or_pd(a, b) }
        }

        #[inline(always)]
        fn and_not(a: __m128d, b: __m128d) -> __m128d {
            // SAFETY: SSE2 is x86-64 baseline (see above).
            unsafe { _mm_andnot_pd(b, a) }
        }

        #[inline(always)]
        fn select(m: __m128d, a: F2, b: F2) -> F2 {
            // SAFETY: SSE2 is x86-64 baseline (see above).
            F2(unsafe { _mm_or_pd(_mm_and_pd(m, a.0), _mm_andnot_pd(m, b.0)) })
        }

        #[inline(always)]
        fn pair(a: F2, b: F2, lane: usize) -> [f64; 2] {
            debug_assert!(lane < 2);
            let mut out = [0.0; 2];
            // SAFETY: SSE2 is x86-64 baseline (see above).
            unsafe {
                let p = if lane == 0 {
                    _mm_unpacklo_pd(a.0, b.0)
                } else {
                    _mm_unpackhi_pd(a.0, b.0)
                };
                _mm_storeu_pd(out.as_mut_ptr(), p);
            }
            out
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod quad_impl {
    use super::Lane;
    use std::arch::x86_64::*;
    use std::ops::{Add, Div, Mul, Neg, Sub};

    /// Four `f64` lanes in one AVX register (lane 0 is the lowest).
    ///
    /// Only for functions compiled with AVX enabled, on AVX CPUs: the AVX
    /// intrinsics these `inline(always)` operations call are inlined only
    /// there (elsewhere they would be calls, or fault), and the only way to
    /// make an `F4`, [`F4::new`], is `unsafe` for that reason.
    #[derive(Clone, Copy)]
    pub(crate) struct F4(__m256d);

    // SAFETY (every `unsafe` block below): an `F4` exists only on an AVX
    // CPU, so these AVX intrinsics are available. That invariant holds
    // because every way to get an `F4` needs one already or AVX: `F4::new`
    // is `unsafe` with AVX as its contract; arithmetic, `sqrt`, `select`
    // and `splat` take an `F4` (`splat` takes one for just this reason);
    // the `__m256d` masks of `or` / `and_not` come from `negative_mask` of
    // an `F4` or from AVX code (safe code has no other way to make an
    // `__m256d`). The intrinsics read and write only their register
    // operands, except `pair`'s store, which writes two f64s into a local
    // `[f64; 2]`.

    impl F4 {
        /// `[lane0, lane1, lane2, lane3]`.
        ///
        /// # Safety
        /// The CPU must support AVX.
        #[inline(always)]
        pub(crate) unsafe fn new(lanes: [f64; 4]) -> F4 {
            let [l0, l1, l2, l3] = lanes;
            // SAFETY: the caller guarantees AVX (this function's contract).
            F4(unsafe { _mm256_set_pd(l3, l2, l1, l0) })
        }

        /// The register (for shuffles and stores by AVX code).
        #[inline(always)]
        pub(crate) fn raw(self) -> __m256d {
            self.0
        }
    }

    register_arithmetic!(F4: _mm256_add_pd, _mm256_sub_pd, _mm256_mul_pd, _mm256_div_pd, _mm256_xor_pd, _mm256_set1_pd);

    impl Lane for F4 {
        type Mask = __m256d;

        #[inline(always)]
        fn splat(_: F4, x: f64) -> F4 {
            // SAFETY: an `F4` exists, so the CPU has AVX (see above).
            F4(unsafe { _mm256_set1_pd(x) })
        }

        #[inline(always)]
        fn sqrt(self) -> F4 {
            // SAFETY: an `F4` exists, so the CPU has AVX (see above).
            F4(unsafe { _mm256_sqrt_pd(self.0) })
        }

        #[inline(always)]
        fn negative_mask(self) -> __m256d {
            // An ordered comparison: NaN lanes compare false.
            // SAFETY: an `F4` exists, so the CPU has AVX (see above).
            unsafe { _mm256_cmp_pd::<_CMP_LT_OQ>(self.0, _mm256_setzero_pd()) }
        }

        #[inline(always)]
        fn or(a: __m256d, b: __m256d) -> __m256d {
            // SAFETY: an `F4` exists, so the CPU has AVX (see above).
            unsafe { _mm256_or_pd(a, b) }
        }

        #[inline(always)]
        fn and_not(a: __m256d, b: __m256d) -> __m256d {
            // SAFETY: an `F4` exists, so the CPU has AVX (see above).
            unsafe { _mm256_andnot_pd(b, a) }
        }

        #[inline(always)]
        fn select(m: __m256d, a: F4, b: F4) -> F4 {
            // Masks are all ones or all zeros per lane, so the sign bit
            // that `blendv` reads decides as the whole mask would.
            // SAFETY: an `F4` exists, so the CPU has AVX (see above).
            F4(unsafe { _mm256_blendv_pd(b.0, a.0, m) })
        }

        #[inline(always)]
        fn pair(a: F4, b: F4, lane: usize) -> [f64; 2] {
            debug_assert!(lane < 4);
            let mut out = [0.0; 2];
            // SAFETY: an `F4` exists, so the CPU has AVX (see above).
            unsafe {
                let (a, b) = if lane < 2 {
                    (_mm256_castpd256_pd128(a.0), _mm256_castpd256_pd128(b.0))
                } else {
                    (
                        _mm256_extractf128_pd::<1>(a.0),
                        _mm256_extractf128_pd::<1>(b.0),
                    )
                };
                let p = if lane.is_multiple_of(2) {
                    _mm_unpacklo_pd(a, b)
                } else {
                    _mm_unpackhi_pd(a, b)
                };
                _mm_storeu_pd(out.as_mut_ptr(), p);
            }
            out
        }
    }
}

#[cfg(not(target_arch = "x86_64"))]
mod pair_impl {
    use super::Lane;
    use std::ops::{Add, Div, Mul, Neg, Sub};

    /// Two `f64` lanes, computed one after the other (no SSE2 here).
    #[derive(Clone, Copy)]
    pub(crate) struct F2([f64; 2]);

    impl F2 {
        /// `[lane0, lane1]`.
        #[inline(always)]
        pub(crate) fn new(lane0: f64, lane1: f64) -> F2 {
            F2([lane0, lane1])
        }
    }

    macro_rules! binary {
        ($tr:ident, $f:ident) => {
            impl $tr for F2 {
                type Output = F2;
                #[inline(always)]
                fn $f(self, o: F2) -> F2 {
                    F2([self.0[0].$f(o.0[0]), self.0[1].$f(o.0[1])])
                }
            }
        };
    }
    binary!(Add, add);
    binary!(Sub, sub);
    binary!(Mul, mul);
    binary!(Div, div);

    impl Neg for F2 {
        type Output = F2;
        #[inline(always)]
        fn neg(self) -> F2 {
            F2([-self.0[0], -self.0[1]])
        }
    }

    impl Lane for F2 {
        type Mask = [u64; 2];

        fn splat(_: F2, x: f64) -> F2 {
            F2([x, x])
        }
        fn sqrt(self) -> F2 {
            F2([self.0[0].sqrt(), self.0[1].sqrt()])
        }
        fn negative_mask(self) -> [u64; 2] {
            [
                Lane::negative_mask(self.0[0]),
                Lane::negative_mask(self.0[1]),
            ]
        }
        fn or(a: [u64; 2], b: [u64; 2]) -> [u64; 2] {
            [a[0] | b[0], a[1] | b[1]]
        }
        fn and_not(a: [u64; 2], b: [u64; 2]) -> [u64; 2] {
            [a[0] & !b[0], a[1] & !b[1]]
        }
        fn select(m: [u64; 2], a: F2, b: F2) -> F2 {
            F2([
                f64::select(m[0], a.0[0], b.0[0]),
                f64::select(m[1], a.0[1], b.0[1]),
            ])
        }
        fn pair(a: F2, b: F2, lane: usize) -> [f64; 2] {
            [a.0[lane], b.0[lane]]
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each lane of a quad gives the scalar bits, also for NaN and signed
    /// zeros (skipped without AVX).
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn quad_lanes_match_scalar_bits() {
        if !std::arch::is_x86_feature_detected!("avx") {
            return;
        }
        let xs = [1.5, -0.0, 0.0, -3.25, f64::NAN, 1e-310, 7.0];
        for &a in &xs {
            for &b in &xs {
                let (la, lb) = ([a, b, 2.0 * a, 0.5 * b], [b, a, 3.0, 0.25 * b]);
                // SAFETY: AVX is available (checked above).
                let (p, q) = unsafe { (F4::new(la), F4::new(lb)) };
                let same = |v: F4, f: &dyn Fn(f64, f64) -> f64| {
                    (0..4).all(|l| F4::pair(v, v, l)[0].to_bits() == f(la[l], lb[l]).to_bits())
                };
                assert!(same(p + q, &|a, b| a + b));
                assert!(same(p - q, &|a, b| a - b));
                assert!(same(p * q, &|a, b| a * b));
                assert!(same(p / q, &|a, b| a / b));
                assert!(same(-p, &|a, _| -a));
                assert!(same(p.sqrt(), &|a, _| a.sqrt()));
                let m = F4::and_not(F4::negative_mask(p), F4::negative_mask(q));
                let s = F4::select(F4::or(m, F4::negative_mask(-q)), q, F4::splat(q, 2.0));
                assert!(same(s, &|a, b| {
                    let m = f64::and_not(Lane::negative_mask(a), Lane::negative_mask(b));
                    f64::select(f64::or(m, Lane::negative_mask(-b)), b, 2.0)
                }));
            }
        }
    }

    /// Each lane of a pair gives the scalar bits, also for NaN and signed zeros.
    #[test]
    fn pair_lanes_match_scalar_bits() {
        let xs = [1.5, -0.0, 0.0, -3.25, f64::NAN, 1e-310, 7.0];
        for &a in &xs {
            for &b in &xs {
                let (p, q) = (F2::new(a, b), F2::new(b, a));
                let same = |v: F2, s0: f64, s1: f64| {
                    let [l0, _] = F2::pair(v, v, 0);
                    let [l1, _] = F2::pair(v, v, 1);
                    l0.to_bits() == s0.to_bits() && l1.to_bits() == s1.to_bits()
                };
                assert!(same(p + q, a + b, b + a));
                assert!(same(p - q, a - b, b - a));
                assert!(same(p * q, a * b, b * a));
                assert!(same(p / q, a / b, b / a));
                assert!(same(-p, -a, -b));
                assert!(same(p.sqrt(), a.sqrt(), b.sqrt()));
                let m = F2::negative_mask(p);
                let s = F2::select(m, q, F2::splat(q, 2.0));
                assert!(same(
                    s,
                    f64::select(Lane::negative_mask(a), b, 2.0),
                    f64::select(Lane::negative_mask(b), a, 2.0)
                ));
            }
        }
    }
}
