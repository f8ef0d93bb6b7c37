//! `(sin x, cos x)` of joint angles: inlined and table-driven for the one-state kernels, or
//! four at once in SIMD lanes for the batched ones.
//!
//! The one-state kernels and the tasks (which must give their bits) take each angle through
//! [`sin_cos_table`], since stop 31: a 64-entry table of `sin, cos (jπ/32)` and two short
//! polynomials, inlined, about 30 instructions. They called libm's `sincos` before (about 85
//! instructions with its `rem_pio2`, 6 ns an angle here), and every call made LLVM spill the
//! kernel's live floating-point values around it (all of them are caller-saved): `step` is
//! 1.06× faster for the PUMA 560 and UR5, 1.02–1.12× for the xArm7 and 1.21–1.22× for the
//! Panda (`bash benches/kernel_ab/run.sh HEAD`, three robot orders), its code 1.2–1.6 KB
//! longer. The batched kernels need four angles at once. For them this module has musl's
//! algorithm (FreeBSD's `__rem_pio2` medium path with all three Cody–Waite rounds, then
//! `__kernel_sin` / `__kernel_cos` on the double-double remainder, under 1 ulp) written without
//! branches for `|x| < 2²⁰·π/2`, so that four angles run in SIMD lanes; larger or non-finite
//! angles (never a joint angle) go to `libm::sincos`. Each lane performs exactly the scalar
//! function's IEEE operations, so [`sin_cos`], [`sin_cos4`] and the AVX form [`sin_cos_avx`]
//! agree bit for bit.
//!
//! Measured and dropped (against libm's calls, before [`sin_cos_table`]): the one-state
//! kernels taking all their angles through [`sin_cos4`]
//! (two calls for five angles). Five angles then took 92 ns instead of libm's 31 ns, because the
//! branch-free reduction and polynomials are one long dependency chain per group. Tried again
//! with [`sin_cos_avx`] (stop 27), four angles to a call, inlined or out of line: no faster
//! than libm within this VM's code-placement noise, and the tasks, which must give the
//! kernel's bits, would have needed the slower one-angle [`sin_cos`] (15.5 against libm's
//! 10.5 ns an angle in a loop).

#[cfg(target_arch = "x86_64")]
use crate::lane::{AvxFma, X4Avx};
use crate::lane::{Lane, X4};

// The constants are musl's, as bit patterns (they are the nearest doubles to their decimal
// forms, which have more digits than a double holds).
const TO_INT: f64 = 1.5 / f64::EPSILON;
const INV_PIO2: f64 = f64::from_bits(0x3FE45F30_6DC9C883);
const PIO2_1: f64 = f64::from_bits(0x3FF921FB_54400000);
const PIO2_2: f64 = f64::from_bits(0x3DD0B461_1A600000);
const PIO2_3: f64 = f64::from_bits(0x3BA3198A_2E000000);
const PIO2_3T: f64 = f64::from_bits(0x397B839A_252049C1);
/// Below this magnitude the three-round reduction is exact enough (musl's medium range).
const MEDIUM: f64 = 1_647_099.0;

const S1: f64 = f64::from_bits(0xBFC55555_55555549);
const S2: f64 = f64::from_bits(0x3F811111_1110F8A6);
const S3: f64 = f64::from_bits(0xBF2A01A0_19C161D5);
const S4: f64 = f64::from_bits(0x3EC71DE3_57B1FE7D);
const S5: f64 = f64::from_bits(0xBE5AE5E6_8A2B9CEB);
const S6: f64 = f64::from_bits(0x3DE5D93A_5ACFD57C);
const C1: f64 = f64::from_bits(0x3FA55555_5555554C);
const C2: f64 = f64::from_bits(0xBF56C16C_16C15177);
const C3: f64 = f64::from_bits(0x3EFA01A0_19CB1590);
const C4: f64 = f64::from_bits(0xBE927E4F_809C52AD);
const C5: f64 = f64::from_bits(0x3E21EE9E_BDB4B1C4);
const C6: f64 = f64::from_bits(0xBDA8FAE9_BE8838D4);

/// The reduction and both polynomials, over any lane type: `x = n·π/2 + (y0 + y1)`, and the
/// sine and cosine of `y0 + y1`; returns `(t, sin, cos)` with `t` carrying `n` in its low bits.
#[inline(always)]
fn reduced<L: Lane>(cpu: L::Cpu, x: L) -> (L, L, L) {
    let c = |v: f64| L::c(cpu, v);
    let n = x * c(INV_PIO2) + c(TO_INT);
    let f_n = n - c(TO_INT);
    // musl's rounds: x − n·p1, then − n·p2, then − n·p3 with the tail p3t (each p has 33 bits,
    // so n·p is exact for |n| < 2²⁰); round 2's own tail is superseded by round 3's.
    let r = x - f_n * c(PIO2_1);
    let r = r - f_n * c(PIO2_2);
    let (r2, w) = (r, f_n * c(PIO2_3));
    let r = r2 - w;
    let w = f_n * c(PIO2_3T) - ((r2 - r) - w);
    let y0 = r - w;
    let y1 = (r - y0) - w;
    // __kernel_sin(y0, y1, 1)
    let z = y0 * y0;
    let zz = z * z;
    let r = c(S2) + z * (c(S3) + z * c(S4)) + z * zz * (c(S5) + z * c(S6));
    let v = z * y0;
    let sin = y0 - ((z * (c(0.5) * y1 - v * r) - y1) - v * c(S1));
    // __kernel_cos(y0, y1)
    let r = z * (c(C1) + z * (c(C2) + z * c(C3))) + zz * zz * (c(C4) + z * (c(C5) + z * c(C6)));
    let hz = c(0.5) * z;
    let w = c(1.0) - hz;
    let cos = w + (((c(1.0) - w) - hz) + (z * r - y0 * y1));
    (n, sin, cos)
}

/// The quadrant's sine and cosine from the reduced ones (`n` the low bits of `t`): `(s, c)`,
/// `(c, −s)`, `(−s, −c)`, `(−c, s)` for `n mod 4 = 0, 1, 2, 3`. Chosen with bit masks rather than
/// a branch: a joint angle's quadrant is as good as random, so a branch would mispredict, and
/// the four lanes of [`sin_cos4`] each need their own.
#[inline(always)]
fn quadrant(t: f64, s: f64, c: f64) -> (f64, f64) {
    let n = t.to_bits();
    // Odd quadrants swap sine and cosine; the sine's sign flips in quadrants 2 and 3, the
    // cosine's in 1 and 2 (a sign flip is exactly a negation).
    let swap = 0u64.wrapping_sub(n & 1);
    let (sb, cb) = (s.to_bits(), c.to_bits());
    let sin = (sb & !swap) | (cb & swap);
    let cos = (cb & !swap) | (sb & swap);
    (f64::from_bits(sin ^ ((n & 2) << 62)), f64::from_bits(cos ^ ((n.wrapping_add(1) & 2) << 62)))
}

/// Whether the branch-free path covers `x`; NaN is not in the range, so it goes to libm too
/// (which returns NaN).
#[inline(always)]
fn in_medium_range(x: f64) -> bool {
    x.abs() < MEDIUM
}

/// `(sin x, cos x)`, within 1 ulp; the same bits as each lane of [`sin_cos4`].
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    if !in_medium_range(x) {
        return libm::sincos(x);
    }
    let (t, s, c) = reduced((), x);
    quadrant(t, s, c)
}

/// `(sin, cos)` of four angles at once, lane `j` bit-identical to `sin_cos(x[j])`; libm is
/// called only for a lane outside the medium range.
#[inline]
pub fn sin_cos4(x: [f64; 4]) -> ([f64; 4], [f64; 4]) {
    let (s, c) = sin_cos_lanes((), X4(x));
    (s.0, c.0)
}

/// [`sin_cos4`] over any four-lane type (the reduction and polynomials in its arithmetic, which
/// is IEEE lane by lane, so the bits are the same).
#[inline(always)]
pub fn sin_cos_lanes<L: Lane<Elem = [f64; 4]>>(cpu: L::Cpu, x: L) -> (L, L) {
    let (t, s, c) = reduced(cpu, x);
    let (x, t, s, c) = (x.store(), t.store(), s.store(), c.store());
    let mut out = ([0.0; 4], [0.0; 4]);
    for j in 0..4 {
        (out.0[j], out.1[j]) = quadrant(t[j], s[j], c[j]);
    }
    from_libm_outside_medium_range(x, &mut out.0, &mut out.1);
    (L::load(cpu, out.0), L::load(cpu, out.1))
}

/// The lanes of `x` the branch-free path does not cover, from libm (as [`sin_cos`] takes them).
/// Out of line and cold: no joint angle takes it, and inlined into each of a batched kernel's
/// angles it made the kernel's code about 10 % longer.
#[cold]
#[inline(never)]
fn from_libm_outside_medium_range(x: [f64; 4], sin: &mut [f64; 4], cos: &mut [f64; 4]) {
    for (j, &xj) in x.iter().enumerate().filter(|&(_, &xj)| !in_medium_range(xj)) {
        (sin[j], cos[j]) = libm::sincos(xj);
    }
}

/// [`sin_cos_lanes`] in AVX registers: the same reduction and polynomials, and the quadrant
/// chosen with AVX2 bit operations in the register (`X4Avx::quadrant`) instead of lane by lane
/// through memory; the range is checked with one compare. libm is called only if a lane is
/// outside the medium range. What [`crate::lane::X4Avx`]'s `sin_cos` (the batched kernels) runs.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
pub fn sin_cos_avx(cpu: AvxFma, x: X4Avx) -> (X4Avx, X4Avx) {
    let (t, s, c) = reduced(cpu, x);
    let (sin, cos) = X4Avx::quadrant(t, s, c);
    if x.all_below(MEDIUM) {
        return (sin, cos);
    }
    let (mut sin, mut cos) = (sin.store(), cos.store());
    from_libm_outside_medium_range(x.store(), &mut sin, &mut cos);
    (X4Avx::load(cpu, sin), X4Avx::load(cpu, cos))
}

/// Below this magnitude [`sin_cos_table`] reduces exactly (`j·π/32` in three parts of 33
/// bits, each product exact for `|j| < 2²⁰`); larger or non-finite angles go to libm.
const TABLE_RANGE: f64 = 65_536.0;
const INV_PIO32: f64 = f64::from_bits(0x40245F30_6DC9C883);
const PIO32_1: f64 = f64::from_bits(0x3FB921FB_54400000);
const PIO32_2: f64 = f64::from_bits(0x3D90B461_1A600000);
const PIO32_3: f64 = f64::from_bits(0x3B63198A_2E037073);
/// `sin(jπ/32)` for `j = 0..=16`, correctly rounded (mpmath at 200 bits).
const SIN_PIO32: [u64; 17] = [
    0x00000000_00000000,
    0x3FB917A6_BC29B42C,
    0x3FC8F8B8_3C69A60B,
    0x3FD29406_2ED59F06,
    0x3FD87DE2_A6AEA963,
    0x3FDE2B5D_3806F63B,
    0x3FE1C73B_39AE68C8,
    0x3FE44CF3_25091DD6,
    0x3FE6A09E_667F3BCD,
    0x3FE8BC80_6B151741,
    0x3FEA9B66_290EA1A3,
    0x3FEC38B2_F180BDB1,
    0x3FED906B_CF328D46,
    0x3FEE9F41_56C62DDA,
    0x3FEF6297_CFF75CB0,
    0x3FEFD88D_A3D12526,
    0x3FF00000_00000000,
];

/// `sin(jπ/32)` for any `j`, from [`SIN_PIO32`] by symmetry.
const fn sin_pio32(j: usize) -> f64 {
    let j = j % 64;
    let m = j % 32;
    let v = f64::from_bits(SIN_PIO32[if m <= 16 { m } else { 32 - m }]);
    if j < 32 { v } else { -v }
}

/// `[sin(jπ/32), cos(jπ/32)]` for `j = 0..64`.
static SIN_COS_PIO32: [[f64; 2]; 64] = {
    let mut table = [[0.0; 2]; 64];
    let mut j = 0;
    while j < 64 {
        table[j] = [sin_pio32(j), sin_pio32(j + 16)];
        j += 1;
    }
    table
};

/// `(sin x, cos x)` for the one-state kernels and the tasks (they must give the same bits), in
/// the lane's own arithmetic (fused multiply-adds for [`crate::lane::Fused`]), inlined: about 30
/// instructions without a branch or a call where libm's `sincos` takes some 85 and a call,
/// around which every live floating-point register is spilled. `x = jπ/32 + r` with `|r| ≤
/// π/64` (three-part Cody–Waite, exact for `|x| < 65 536`), then `sin x = S_j cos r + C_j
/// sin r` and `cos x = C_j cos r − S_j sin r` from a 64-entry table, with Taylor polynomials to
/// `r⁹` and `r⁸` (truncation below 10⁻¹⁹ of the result) and the table's term added last:
/// within about an ulp (tested against libm on random angles). Larger or non-finite angles
/// (never a joint angle) go to libm, out of line.
#[inline(always)]
pub fn sin_cos_table<L: Lane<Elem = f64, Cpu = ()>>(x: L) -> (L, L) {
    let xs = x.store();
    // NaN compares false, so it goes to libm too.
    let in_range = xs.abs() < TABLE_RANGE;
    if !in_range {
        return libm_sin_cos(xs);
    }
    let c = |v: f64| L::c((), v);
    let n = x.madd(c(INV_PIO32), c(TO_INT));
    let [s_j, c_j] = SIN_COS_PIO32[(n.store().to_bits() & 63) as usize];
    let (s_j, c_j) = (c(s_j), c(c_j));
    let j = n - c(TO_INT);
    let r = (-j).madd(c(PIO32_1), x);
    let r = (-j).madd(c(PIO32_2), r);
    let r = (-j).madd(c(PIO32_3), r);
    let r2 = r * r;
    let sin_poly = r2.madd(r2.madd(r2.madd(c(1.0 / 362_880.0), c(-1.0 / 5040.0)), c(1.0 / 120.0)), c(-1.0 / 6.0));
    let cos_poly = r2.madd(r2.madd(r2.madd(c(1.0 / 40_320.0), c(-1.0 / 720.0)), c(1.0 / 24.0)), c(-0.5));
    // sin r and cos r − 1.
    let sin_r = (r * r2).madd(sin_poly, r);
    let cos_r1 = r2 * cos_poly;
    let sin = s_j.madd(cos_r1, c_j * sin_r) + s_j;
    let cos = c_j.madd(cos_r1, -(s_j * sin_r)) + c_j;
    (sin, cos)
}

/// [`sin_cos_table`]'s angles outside its range: libm's, out of line and cold.
#[cold]
#[inline(never)]
fn libm_sin_cos<L: Lane<Elem = f64, Cpu = ()>>(x: f64) -> (L, L) {
    let (s, c) = libm::sincos(x);
    (L::load((), s), L::load((), c))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance in units in the last place (of the larger magnitude, at least the smallest normal).
    fn ulps(a: f64, b: f64) -> f64 {
        let scale = a.abs().max(b.abs()).max(f64::MIN_POSITIVE);
        (a - b).abs() / (scale * f64::EPSILON)
    }

    #[test]
    fn within_one_ulp_of_the_correctly_rounded_values_and_exact_at_zero() {
        assert_eq!(sin_cos(0.0), (0.0, 1.0));
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        let mut worst = 0.0_f64;
        for i in 0..200_000 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let unit = (state >> 11) as f64 / (1u64 << 53) as f64;
            let x = match i % 4 {
                0 => (unit - 0.5) * 20.0,
                1 => (unit - 0.5) * 2000.0,
                2 => (unit - 0.5) * 3e6,
                _ => (unit - 0.5) * 1e-6,
            };
            let (s, c) = sin_cos(x);
            let (ls, lc) = libm::sincos(x);
            // libm is within 1 ulp too; near a zero of sin or cos both are measured against the
            // other's magnitude scale (an absolute error of an ulp of 1 at most).
            worst = worst
                .max(ulps(s, ls).min((s - ls).abs() / f64::EPSILON))
                .max(ulps(c, lc).min((c - lc).abs() / f64::EPSILON));
        }
        assert!(worst <= 2.0, "{worst} ulps from libm");
    }

    /// The one-state path, plain and fused: within an ulp or so of libm (itself within one of
    /// the true values) on random angles at every scale of its range, `sin² + cos² = 1` to a few
    /// ulps, exact at zero, and libm's own bits outside the range.
    #[test]
    fn the_table_path_is_within_an_ulp_and_hands_large_angles_to_libm() {
        fn check<L: Lane<Elem = f64, Cpu = ()>>() -> f64 {
            let run = |x: f64| {
                let (s, c) = sin_cos_table(L::load((), x));
                (s.store(), c.store())
            };
            assert_eq!(run(0.0), (0.0, 1.0));
            for x in [1e5, -7e6, 1e300, f64::INFINITY, f64::NAN] {
                let (s, c) = run(x);
                let (ls, lc) = libm::sincos(x);
                assert_eq!((s.to_bits(), c.to_bits()), (ls.to_bits(), lc.to_bits()), "{x}");
            }
            let mut state = 0x2545_f491_4f6c_dd1d_u64;
            let mut worst = 0.0_f64;
            for i in 0..400_000 {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                let unit = (state >> 11) as f64 / (1u64 << 53) as f64;
                let x = match i % 5 {
                    0 => (unit - 0.5) * 8.0,
                    1 => (unit - 0.5) * 200.0,
                    2 => (unit - 0.5) * 2.0 * TABLE_RANGE * 0.999,
                    3 => (unit - 0.5) * 1e-6,
                    // Next to the table's points, where `r` is near zero or near ±π/64.
                    _ => ((i / 5) % 4096) as f64 * (std::f64::consts::PI / 64.0) * (1.0 + (unit - 0.5) * 1e-9),
                };
                let (s, c) = run(x);
                let (ls, lc) = libm::sincos(x);
                worst = worst
                    .max(ulps(s, ls).min((s - ls).abs() / f64::EPSILON))
                    .max(ulps(c, lc).min((c - lc).abs() / f64::EPSILON));
                assert!((s * s + c * c - 1.0).abs() <= 4.0 * f64::EPSILON, "{x}: sin² + cos² = {}", s * s + c * c);
            }
            worst
        }
        let (plain, fused) = (check::<f64>(), check::<crate::lane::Fused>());
        assert!(plain <= 1.0 && fused <= 1.0, "{plain} and {fused} ulps from libm");
    }

    #[test]
    fn four_lanes_give_the_scalar_bits() {
        let xs = [
            [0.0, 1.0, -2.5, std::f64::consts::PI],
            [1e-300, -1e-10, 1e6, -1.6e6],
            [2e6, f64::NAN, f64::INFINITY, -7.853981633974483],
            [std::f64::consts::FRAC_PI_2, -4.71238898038469, 100.0, -0.5],
        ];
        for x in xs {
            let (s4, c4) = sin_cos4(x);
            #[cfg(target_arch = "x86_64")]
            if let Some(cpu) = crate::lane::AvxFma::detect() {
                let (s, c) = sin_cos_avx(cpu, crate::lane::X4Avx::load(cpu, x));
                let bits = |v: [f64; 4]| v.map(f64::to_bits);
                assert_eq!((bits(s.store()), bits(c.store())), (bits(s4), bits(c4)), "AVX lanes of {x:?}");
            }
            for j in 0..4 {
                let (s, c) = sin_cos(x[j]);
                assert_eq!((s4[j].to_bits(), c4[j].to_bits()), (s.to_bits(), c.to_bits()), "lane {j} of {x:?}");
            }
        }
    }

    #[test]
    fn the_quadrant_masks_apply_the_quadrant_table() {
        let bits = |(a, b): (f64, f64)| (a.to_bits(), b.to_bits());
        for (s, c) in [(0.3, 0.95), (-0.0, 1.0), (0.0, -0.0), (-0.7, 0.7)] {
            for n in -8_i64..8 {
                let t = TO_INT + n as f64;
                let want = match n.rem_euclid(4) {
                    0 => (s, c),
                    1 => (c, -s),
                    2 => (-s, -c),
                    _ => (-c, s),
                };
                assert_eq!(bits(quadrant(t, s, c)), bits(want), "n = {n}, s = {s}, c = {c}");
            }
        }
    }

    #[test]
    fn four_lanes_give_the_scalar_bits_in_every_quadrant() {
        let mut state = 0x2545_f491_4f6c_dd1d_u64;
        let mut unit = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut quadrants = [0usize; 4];
        for _ in 0..20_000 {
            let x: [f64; 4] = std::array::from_fn(|_| (unit() - 0.5) * 40.0);
            let (s4, c4) = sin_cos4(x);
            #[cfg(target_arch = "x86_64")]
            if let Some(cpu) = crate::lane::AvxFma::detect() {
                let (s, c) = sin_cos_avx(cpu, crate::lane::X4Avx::load(cpu, x));
                assert_eq!((s.store(), c.store()), (s4, c4), "AVX lanes of {x:?}");
            }
            for (j, &xj) in x.iter().enumerate() {
                let (s, c) = sin_cos(xj);
                assert_eq!((s4[j].to_bits(), c4[j].to_bits()), (s.to_bits(), c.to_bits()), "{xj}");
                quadrants[((xj / std::f64::consts::FRAC_PI_2).round() as i64).rem_euclid(4) as usize] += 1;
            }
        }
        assert!(quadrants.iter().all(|&k| k > 15_000), "every quadrant sampled: {quadrants:?}");
    }
}
