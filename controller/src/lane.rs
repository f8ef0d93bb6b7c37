//! The number types a generated kernel's body runs on. A robot's law is emitted once, as one
//! function body generic over [`Lane`], and instantiated for:
//!
//! - `f64`: one state, plain arithmetic (`a·b + c` rounded twice): what a CPU without FMA runs;
//! - [`Fused`]: one state, `a·b + c` as one fused multiply-add (rounded once): fewer
//!   instructions, compiled for x86-64 with AVX2 and FMA and chosen at run time. The task
//!   functions run the same body over the same choice of type, so they compute `step`'s bits;
//! - [`X4`]: four states at once, one per SIMD lane (a batched kernel for sampling-based MPC,
//!   fleets, Monte Carlo), plain arithmetic; on x86-64 each operation is two explicit two-lane
//!   SSE2 operations (baseline on x86-64, so every build may use them);
//! - [`X4Avx`] (x86-64): four lanes in one AVX register, `a·b + c` one `vfmadd`: what the
//!   batched kernels run on a CPU with AVX2 and FMA. Its values can only be made with an
//!   [`AvxFma`] token, which only [`AvxFma::detect`] hands out, so its safe operators never run
//!   on a CPU without those instructions.
//!
//! Each type's arithmetic is IEEE double precision lane by lane; only where the rounding happens
//! differs (fused or not). Every type takes its sines and cosines from [`crate::trig`]'s one
//! table-driven algorithm in its own arithmetic, inlined (the task functions too, so the kernel
//! and the tasks agree bit for bit): `f64` and `Fused` through
//! [`crate::trig::sin_cos_table`], [`X4`] through [`crate::trig::sin_cos_table4`] (each lane
//! `f64`'s bits), [`X4Avx`] through [`crate::trig::sin_cos_table_avx`] (each lane `Fused`'s).
//!
//! [`section_boundary`] is here too: the one other thing a generated body calls, a compiler-only
//! fence between its sections.

use std::ops::{Add, Mul, Neg, Sub};

/// What a generated kernel body needs from its numbers.
pub trait Lane: Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Neg<Output = Self> {
    /// How one value sits in the kernel's input and output arrays.
    type Elem: Copy;
    /// Proof that this CPU runs the type's instructions: `()` for the portable types, a token
    /// from run-time detection for the others. Every value is made from one.
    type Cpu: Copy;
    /// The value of an input element.
    fn load(cpu: Self::Cpu, e: Self::Elem) -> Self;
    /// The output element of a value.
    fn store(self) -> Self::Elem;
    /// A constant.
    fn c(cpu: Self::Cpu, x: f64) -> Self;
    /// `(sin x, cos x)` with one range reduction.
    fn sin_cos(self) -> (Self, Self);
    /// `self·b + c`: rounded twice for the plain types, once for the fused ones.
    fn madd(self, b: Self, c: Self) -> Self;
}

impl Lane for f64 {
    type Elem = f64;
    type Cpu = ();
    #[inline(always)]
    fn load(_: (), e: f64) -> f64 {
        e
    }
    #[inline(always)]
    fn store(self) -> f64 {
        self
    }
    #[inline(always)]
    fn c(_: (), x: f64) -> f64 {
        x
    }
    #[inline(always)]
    fn sin_cos(self) -> (f64, f64) {
        crate::trig::sin_cos_table(self)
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

impl Lane for Fused {
    type Elem = f64;
    type Cpu = ();
    #[inline(always)]
    fn load(_: (), e: f64) -> Fused {
        Fused(e)
    }
    #[inline(always)]
    fn store(self) -> f64 {
        self.0
    }
    #[inline(always)]
    fn c(_: (), x: f64) -> Fused {
        Fused(x)
    }
    #[inline(always)]
    fn sin_cos(self) -> (Fused, Fused) {
        crate::trig::sin_cos_table(self)
    }
    #[inline(always)]
    fn madd(self, b: Fused, c: Fused) -> Fused {
        Fused(self.0.mul_add(b.0, c.0))
    }
}

impl Lane for X4 {
    type Elem = [f64; 4];
    type Cpu = ();
    #[inline(always)]
    fn load(_: (), e: [f64; 4]) -> X4 {
        X4(e)
    }
    #[inline(always)]
    fn store(self) -> [f64; 4] {
        self.0
    }
    #[inline(always)]
    fn c(_: (), x: f64) -> X4 {
        X4([x; 4])
    }
    #[inline(always)]
    fn sin_cos(self) -> (X4, X4) {
        crate::trig::sin_cos_table4((), self)
    }
    #[inline(always)]
    fn madd(self, b: X4, c: X4) -> X4 {
        self * b + c
    }
}

#[cfg(target_arch = "x86_64")]
pub use avx::{AvxFma, X4Avx};

/// The AVX2 + FMA lane type and its token.
#[cfg(target_arch = "x86_64")]
mod avx {
    use super::Lane;
    use std::arch::x86_64::{
        __m256d, _CMP_LT_OQ, _mm256_add_pd, _mm256_and_si256, _mm256_andnot_pd, _mm256_castpd_si256, _mm256_cmp_pd,
        _mm256_fmadd_pd, _mm256_i64gather_pd, _mm256_movemask_pd, _mm256_mul_pd, _mm256_set1_epi64x, _mm256_set1_pd,
        _mm256_slli_epi64, _mm256_sub_pd, _mm256_xor_pd,
    };
    use std::ops::{Add, Mul, Neg, Sub};

    /// Proof that this CPU has AVX2 and FMA: only [`AvxFma::detect`] makes one.
    #[derive(Clone, Copy, Debug)]
    pub struct AvxFma(());

    impl AvxFma {
        /// The token, if this CPU has AVX2 and FMA.
        #[inline]
        pub fn detect() -> Option<AvxFma> {
            super::has_fma().then_some(AvxFma(()))
        }
    }

    /// Four `f64` lanes in one AVX register; `madd` is one fused multiply-add per lane. Every
    /// value was made with an [`AvxFma`] token, so its safe operations only run where the CPU
    /// has the instructions. Best inlined into a function compiled for `avx2,fma`, where each
    /// operation is one instruction.
    #[derive(Clone, Copy, Debug)]
    pub struct X4Avx(__m256d);

    impl X4Avx {
        /// The token this value proves.
        #[inline(always)]
        fn cpu(self) -> AvxFma {
            AvxFma(())
        }

        /// Each lane's `(sin, cos)(jπ/32)` from `table`, `j` the low six bits of the lane's bits
        /// (two gathers).
        #[inline(always)]
        pub(crate) fn gather_table(self, table: &[[f64; 2]; 64]) -> (X4Avx, X4Avx) {
            // SAFETY: an `X4Avx` operand exists, so the CPU has AVX2 (see `avx!`); every index
            // is below 128, inside the table's 128 values.
            unsafe {
                let pairs =
                    _mm256_slli_epi64::<1>(_mm256_and_si256(_mm256_castpd_si256(self.0), _mm256_set1_epi64x(63)));
                let base = table.as_ptr().cast::<f64>();
                (X4Avx(_mm256_i64gather_pd::<8>(base, pairs)), X4Avx(_mm256_i64gather_pd::<8>(base.add(1), pairs)))
            }
        }

        /// Whether every lane's magnitude is below `bound` (false for a NaN lane).
        #[inline(always)]
        pub(crate) fn all_below(self, bound: f64) -> bool {
            // SAFETY: as in `gather_table`.
            unsafe {
                let magnitude = _mm256_andnot_pd(_mm256_set1_pd(-0.0), self.0);
                _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_LT_OQ>(magnitude, _mm256_set1_pd(bound))) == 0b1111
            }
        }
    }

    /// Applies one AVX intrinsic.
    macro_rules! avx {
        ($e:expr) => {
            // SAFETY: an `X4Avx` operand exists, so an `AvxFma` token was detected: the CPU has
            // AVX2 and FMA.
            X4Avx(unsafe { $e })
        };
    }

    // SAFETY (each operation): its operands are `X4Avx` values, so an `AvxFma` token was
    // detected: the CPU has AVX2 and FMA. The negation flips the sign bits, exactly as `-x`.
    lane_ops!(
        X4Avx,
        |a, b| unsafe { _mm256_add_pd(a, b) },
        |a, b| unsafe { _mm256_sub_pd(a, b) },
        |a, b| unsafe { _mm256_mul_pd(a, b) },
        |a| unsafe { _mm256_xor_pd(a, _mm256_set1_pd(-0.0)) }
    );

    impl Lane for X4Avx {
        type Elem = [f64; 4];
        type Cpu = AvxFma;
        #[inline(always)]
        fn load(_: AvxFma, e: [f64; 4]) -> X4Avx {
            // SAFETY: both are 32 plain bytes, and every bit pattern is a valid value of either.
            X4Avx(unsafe { std::mem::transmute::<[f64; 4], __m256d>(e) })
        }
        #[inline(always)]
        fn store(self) -> [f64; 4] {
            // SAFETY: as in `load`.
            unsafe { std::mem::transmute::<__m256d, [f64; 4]>(self.0) }
        }
        #[inline(always)]
        fn c(_: AvxFma, x: f64) -> X4Avx {
            avx!(_mm256_set1_pd(x))
        }
        #[inline(always)]
        fn sin_cos(self) -> (X4Avx, X4Avx) {
            crate::trig::sin_cos_table_avx(self.cpu(), self)
        }
        #[inline(always)]
        fn madd(self, b: X4Avx, c: X4Avx) -> X4Avx {
            avx!(_mm256_fmadd_pd(self.0, b.0, c.0))
        }
    }
}

/// Where one section of a generated kernel body (a link's upward or downward pass) ends and the
/// next begins. It emits no instruction: it is a compiler-only fence, which LLVM's instruction
/// scheduler does not move code across, so each section is scheduled on its own. Scheduled as
/// one region, the whole body kept more values live at once and spilled more (PUMA 560
/// `step_fma`: 2474 instructions, 1258 touching the stack, against 2314 and 1127 with the
/// boundaries). The arithmetic and its order are unchanged, so are the bits.
#[inline(always)]
pub fn section_boundary() {
    std::sync::atomic::compiler_fence(std::sync::atomic::Ordering::SeqCst);
}

/// Makes the calling function's stack frame 32-byte aligned, so that the four-lane kernels'
/// 32-byte spills never straddle a cache line. The x86-64 ABI aligns the stack to 16 bytes at a
/// call; LLVM gives each 32-byte spill slot an offset that is a multiple of 32 from the stack
/// pointer but does not realign the frame for it, so whether the slots are aligned depended on
/// the callers' frames (and so on stack randomisation: the same binary ran the PUMA 560's
/// `step4` at 61 or 78 ns per state from one process to the next). A 32-byte-aligned local that
/// the optimiser must keep (`black_box`) makes LLVM realign the frame: a few instructions a
/// call. No effect on the arithmetic.
#[inline(always)]
pub fn align_frame() {
    #[repr(C, align(32))]
    struct Aligned([f64; 4]);
    // `&mut` of a local: a shared borrow of a constant would be promoted to a static.
    let mut local = Aligned([0.0; 4]);
    std::hint::black_box(&mut local);
}

/// Whether this CPU runs the fused (AVX2 + FMA) builds of the kernels; the generated `step`
/// chooses by this once per call, `step4` through `AvxFma::detect`, which asks it.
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
        #[cfg(target_arch = "x86_64")]
        if let Some(cpu) = AvxFma::detect() {
            let l = |v: f64| X4Avx::c(cpu, v);
            assert_eq!(l(x).madd(l(y), l(z)).store(), [x.mul_add(y, z); 4]);
        }
        let (s, co) = X4([0.0, 1.0, -2.0, 100.0]).sin_cos();
        for (i, v) in [0.0, 1.0, -2.0, 100.0_f64].iter().enumerate() {
            assert_eq!((s.0[i], co.0[i]), crate::trig::sin_cos_table(*v));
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
            #[cfg(target_arch = "x86_64")]
            if let Some(cpu) = AvxFma::detect() {
                let (x, y) = (X4Avx::load(cpu, a), X4Avx::load(cpu, b));
                assert_eq!(bits((x + y).store()), lanes(|p, q| p + q));
                assert_eq!(bits((x * y).store()), lanes(|p, q| p * q));
                assert_eq!(bits((-(x - y)).store()), lanes(|p, q| -(p - q)));
                assert_eq!(bits(x.madd(y, x).store()), lanes(|p, q| p.mul_add(q, p)));
            }
        }
    }
}
