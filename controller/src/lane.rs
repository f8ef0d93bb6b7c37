//! The number types a generated kernel's body runs on. A robot's law is emitted once, as one
//! function body generic over [`Lane`], and instantiated for:
//!
//! - `f64`: one state, plain arithmetic (`a·b + c` rounded twice): the bits the task functions
//!   and the executor compute, and what a CPU without FMA runs;
//! - [`Fused`]: one state, `a·b + c` as one fused multiply-add (rounded once): fewer
//!   instructions, compiled for x86-64 with AVX2 and FMA and chosen at run time;
//! - [`X4`] and [`X4Fused`]: four states at once, one per SIMD lane (a batched kernel for
//!   sampling-based MPC, fleets, Monte Carlo), plain or fused. On x86-64 their additions,
//!   subtractions, products and negations are explicit two-lane SSE2 operations, two per
//!   four-lane operation; the fused type's multiply-add is four `f64::mul_add`s.
//!
//! Each type's arithmetic is IEEE double precision lane by lane; only where the rounding happens
//! differs (fused or not). The one-state types take sines and cosines from libm's `sincos` (as
//! the task functions do, so the plain kernel and the tasks agree bit for bit); the four-lane
//! types from [`crate::trig::sin_cos4`], a branch-free vector version of the same algorithm
//! (within an ulp of it).

use std::ops::{Add, Mul, Neg, Sub};

/// What a generated kernel body needs from its numbers.
pub trait Lane: Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Neg<Output = Self> {
    /// How one value sits in the kernel's input and output arrays.
    type Elem: Copy;
    /// The value of an input element.
    fn load(e: Self::Elem) -> Self;
    /// The output element of a value.
    fn store(self) -> Self::Elem;
    /// A constant.
    fn c(x: f64) -> Self;
    /// `(sin x, cos x)` with one range reduction.
    fn sin_cos(self) -> (Self, Self);
    /// `self·b + c`: rounded twice for the plain types, once for the fused ones.
    fn madd(self, b: Self, c: Self) -> Self;
    /// `(sin, cos)` of `N` angles, each as [`Lane::sin_cos`] gives it.
    #[inline(always)]
    fn sin_cos_all<const N: usize>(x: [Self; N]) -> [(Self, Self); N] {
        x.map(Self::sin_cos)
    }
}

impl Lane for f64 {
    type Elem = f64;
    #[inline(always)]
    fn load(e: f64) -> f64 {
        e
    }
    #[inline(always)]
    fn store(self) -> f64 {
        self
    }
    #[inline(always)]
    fn c(x: f64) -> f64 {
        x
    }
    #[inline(always)]
    fn sin_cos(self) -> (f64, f64) {
        crate::spatial::sin_cos(self)
    }
    #[inline(always)]
    fn madd(self, b: f64, c: f64) -> f64 {
        self * b + c
    }
}

/// One `f64` whose `madd` is a fused multiply-add (an FMA instruction where the CPU has one;
/// only instantiated in functions compiled for FMA).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(transparent)]
pub struct Fused(pub f64);

/// Four `f64` lanes, aligned for 256-bit vectors.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(32))]
pub struct X4(pub [f64; 4]);

/// Four `f64` lanes whose `madd` is fused.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(32))]
pub struct X4Fused(pub [f64; 4]);

macro_rules! lane_ops {
    ($t:ident, $add:expr, $sub:expr, $mul:expr, $neg:expr) => {
        impl Add for $t {
            type Output = $t;
            #[inline(always)]
            fn add(self, o: $t) -> $t {
                $t($add(self.0, o.0))
            }
        }
        impl Sub for $t {
            type Output = $t;
            #[inline(always)]
            fn sub(self, o: $t) -> $t {
                $t($sub(self.0, o.0))
            }
        }
        impl Mul for $t {
            type Output = $t;
            #[inline(always)]
            fn mul(self, o: $t) -> $t {
                $t($mul(self.0, o.0))
            }
        }
        impl Neg for $t {
            type Output = $t;
            #[inline(always)]
            fn neg(self) -> $t {
                $t($neg(self.0))
            }
        }
    };
}

/// Four lanes as two SSE2 vectors (baseline on x86-64, so every build may use them). Left to
/// itself, LLVM's SLP vectoriser packed the four scalar operations of each lane operation into
/// one vector instruction for some robots' bodies and not others (PUMA 560's `step4_fma` took
/// 3911 or 7737 instructions depending on the order of its statements); two explicit 2-lane
/// operations are never scalarised.
#[cfg(target_arch = "x86_64")]
mod pairs {
    use std::arch::x86_64::{__m128d, _mm_add_pd, _mm_mul_pd, _mm_set1_pd, _mm_sub_pd, _mm_xor_pd};

    #[inline(always)]
    fn halves(a: [f64; 4]) -> [__m128d; 2] {
        // SAFETY: both are 32 plain bytes, and every bit pattern is a valid value of either.
        unsafe { std::mem::transmute::<[f64; 4], [__m128d; 2]>(a) }
    }

    #[inline(always)]
    fn whole(h: [__m128d; 2]) -> [f64; 4] {
        // SAFETY: as in `halves`.
        unsafe { std::mem::transmute::<[__m128d; 2], [f64; 4]>(h) }
    }

    #[inline(always)]
    fn zip(a: [f64; 4], b: [f64; 4], f: impl Fn(__m128d, __m128d) -> __m128d) -> [f64; 4] {
        let (a, b) = (halves(a), halves(b));
        whole([f(a[0], b[0]), f(a[1], b[1])])
    }

    #[inline(always)]
    pub fn add(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
        // SAFETY: SSE2 is part of x86-64's baseline: every x86-64 CPU has it.
        zip(a, b, |x, y| unsafe { _mm_add_pd(x, y) })
    }

    #[inline(always)]
    pub fn sub(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
        // SAFETY: SSE2 is part of x86-64's baseline: every x86-64 CPU has it.
        zip(a, b, |x, y| unsafe { _mm_sub_pd(x, y) })
    }

    #[inline(always)]
    pub fn mul(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
        // SAFETY: SSE2 is part of x86-64's baseline: every x86-64 CPU has it.
        zip(a, b, |x, y| unsafe { _mm_mul_pd(x, y) })
    }

    /// Flips the sign bits, exactly as `-x` does for each lane.
    #[inline(always)]
    pub fn neg(a: [f64; 4]) -> [f64; 4] {
        let a = halves(a);
        // SAFETY: SSE2 is part of x86-64's baseline: every x86-64 CPU has it.
        unsafe {
            let sign = _mm_set1_pd(-0.0);
            whole([_mm_xor_pd(a[0], sign), _mm_xor_pd(a[1], sign)])
        }
    }
}

#[cfg(not(target_arch = "x86_64"))]
mod pairs {
    #[inline(always)]
    fn zip(a: [f64; 4], b: [f64; 4], f: impl Fn(f64, f64) -> f64) -> [f64; 4] {
        [f(a[0], b[0]), f(a[1], b[1]), f(a[2], b[2]), f(a[3], b[3])]
    }

    #[inline(always)]
    pub fn add(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
        zip(a, b, |x, y| x + y)
    }

    #[inline(always)]
    pub fn sub(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
        zip(a, b, |x, y| x - y)
    }

    #[inline(always)]
    pub fn mul(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
        zip(a, b, |x, y| x * y)
    }

    #[inline(always)]
    pub fn neg(a: [f64; 4]) -> [f64; 4] {
        a.map(|x| -x)
    }
}

lane_ops!(Fused, |a: f64, b: f64| a + b, |a: f64, b: f64| a - b, |a: f64, b: f64| a * b, |a: f64| -a);
lane_ops!(X4, pairs::add, pairs::sub, pairs::mul, pairs::neg);
lane_ops!(X4Fused, pairs::add, pairs::sub, pairs::mul, pairs::neg);

impl Lane for Fused {
    type Elem = f64;
    #[inline(always)]
    fn load(e: f64) -> Fused {
        Fused(e)
    }
    #[inline(always)]
    fn store(self) -> f64 {
        self.0
    }
    #[inline(always)]
    fn c(x: f64) -> Fused {
        Fused(x)
    }
    #[inline(always)]
    fn sin_cos(self) -> (Fused, Fused) {
        let (s, c) = crate::spatial::sin_cos(self.0);
        (Fused(s), Fused(c))
    }
    #[inline(always)]
    fn madd(self, b: Fused, c: Fused) -> Fused {
        Fused(self.0.mul_add(b.0, c.0))
    }
}

/// `(sin, cos)` of four lanes.
#[inline(always)]
fn sin_cos4(x: [f64; 4]) -> ([f64; 4], [f64; 4]) {
    crate::trig::sin_cos4(x)
}

impl Lane for X4 {
    type Elem = [f64; 4];
    #[inline(always)]
    fn load(e: [f64; 4]) -> X4 {
        X4(e)
    }
    #[inline(always)]
    fn store(self) -> [f64; 4] {
        self.0
    }
    #[inline(always)]
    fn c(x: f64) -> X4 {
        X4([x; 4])
    }
    #[inline(always)]
    fn sin_cos(self) -> (X4, X4) {
        let (s, c) = sin_cos4(self.0);
        (X4(s), X4(c))
    }
    #[inline(always)]
    fn madd(self, b: X4, c: X4) -> X4 {
        self * b + c
    }
}

impl Lane for X4Fused {
    type Elem = [f64; 4];
    #[inline(always)]
    fn load(e: [f64; 4]) -> X4Fused {
        X4Fused(e)
    }
    #[inline(always)]
    fn store(self) -> [f64; 4] {
        self.0
    }
    #[inline(always)]
    fn c(x: f64) -> X4Fused {
        X4Fused([x; 4])
    }
    #[inline(always)]
    fn sin_cos(self) -> (X4Fused, X4Fused) {
        let (s, c) = sin_cos4(self.0);
        (X4Fused(s), X4Fused(c))
    }
    #[inline(always)]
    fn madd(self, b: X4Fused, c: X4Fused) -> X4Fused {
        let (a, b, c) = (self.0, b.0, c.0);
        X4Fused([
            a[0].mul_add(b[0], c[0]),
            a[1].mul_add(b[1], c[1]),
            a[2].mul_add(b[2], c[2]),
            a[3].mul_add(b[3], c[3]),
        ])
    }
}

/// Whether this CPU runs the fused (AVX2 + FMA) builds of the kernels; the generated `step`
/// and `step4` choose by this, once per call.
#[inline]
pub fn has_fma() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lanes_compute_lane_by_lane_and_fused_rounds_once() {
        let (a, b, c) = (X4([1.5, -2.0, 3.25, 0.1]), X4([2.0, 0.5, -1.0, 0.3]), X4([0.25; 4]));
        assert_eq!(
            (a * b + c - a).0,
            [1.5 * 2.0 + 0.25 - 1.5, -2.0 * 0.5 + 0.25 + 2.0, -3.25 + 0.25 - 3.25, 0.1 * 0.3 + 0.25 - 0.1]
        );
        assert_eq!((-a).0, [-1.5, 2.0, -3.25, -0.1]);
        // 0.1·0.3 − 0.03 is not 0 in one rounding: the fused product is exact before the add.
        let (x, y, z) = (0.1_f64, 0.3_f64, -0.03_f64);
        assert_eq!(Fused(x).madd(Fused(y), Fused(z)).0, x.mul_add(y, z));
        assert_eq!(x.madd(y, z), x * y + z);
        assert_ne!(x.mul_add(y, z), x * y + z, "the example must tell the two apart");
        assert_eq!(X4Fused([x; 4]).madd(X4Fused([y; 4]), X4Fused([z; 4])).0, [x.mul_add(y, z); 4]);
        let (s, co) = X4([0.0, 1.0, -2.0, 100.0]).sin_cos();
        for (i, v) in [0.0, 1.0, -2.0, 100.0_f64].iter().enumerate() {
            assert_eq!((s.0[i], co.0[i]), crate::spatial::sin_cos(*v));
        }
    }

    #[test]
    fn four_lane_operations_give_each_lane_the_scalar_bits() {
        let specials = [0.0, -0.0, 1e-310, -1e300, f64::INFINITY, f64::NAN, 1.0 / 3.0, -7.25];
        let mut state = 0x853c_49e6_748f_ea9b_u64;
        let mut value = |i: usize| {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            if i.is_multiple_of(5) { specials[(state >> 61) as usize] } else { f64::from_bits(state >> 2) - 0.5 }
        };
        let bits = |v: [f64; 4]| v.map(f64::to_bits);
        for i in 0..2000 {
            let a: [f64; 4] = std::array::from_fn(|j| value(i + j));
            let b: [f64; 4] = std::array::from_fn(|j| value(i + 2 * j + 1));
            let lanes = |f: fn(f64, f64) -> f64| bits(std::array::from_fn(|j| f(a[j], b[j])));
            let (x, y) = (X4(a), X4(b));
            assert_eq!(bits((x + y).0), lanes(|p, q| p + q));
            assert_eq!(bits((x - y).0), lanes(|p, q| p - q));
            assert_eq!(bits((x * y).0), lanes(|p, q| p * q));
            assert_eq!(bits((-x).0), bits(a.map(|p| -p)));
            let (x, y) = (X4Fused(a), X4Fused(b));
            assert_eq!(bits((x + y).0), lanes(|p, q| p + q));
            assert_eq!(bits((x * y).0), lanes(|p, q| p * q));
            assert_eq!(bits((-(x - y)).0), lanes(|p, q| -(p - q)));
        }
    }
}
