//! `(sin x, cos x)` of joint angles, one at a time or four in SIMD lanes, inlined and
//! table-driven.
//!
//! Every kernel takes its angles through one algorithm: `x = jπ/32 + r` with `|r| ≤ π/64`
//! (three-part Cody–Waite, exact for `|x| < 65 536`), `sin x = S_j cos r + C_j sin r` and `cos x
//! = C_j cos r − S_j sin r` from a 64-entry table, Taylor polynomials to `r⁹` and `r⁸`, the
//! table's term added last: within an ulp of libm, about 30 instructions, no branch and no
//! call. Angles of 65 536 or more, NaN and ∞ (never a joint angle) go to libm, out of line. The
//! arithmetic is the lane type's own, so [`sin_cos_table`] over `Fused` (the one-state
//! `step_fma` and its tasks) and [`sin_cos_table_avx`] (the batched `step4_fma`) give the same
//! bits, and so do [`sin_cos_table`] over `f64` and [`sin_cos_table4`] (the plain builds).
//!
//! History (stop 31). The one-state kernels called libm's `sincos` (about 85 instructions with
//! its `rem_pio2`, and a call, around which LLVM spilled every live floating-point value: all
//! are caller-saved); the batched ones ran a branch-free port of musl's algorithm (three
//! reduction rounds, a double-double remainder, degree-13/14 polynomials, quadrant masks).
//! Against them, `bash benches/kernel_ab/run.sh HEAD` in three robot orders: `step` 1.06×
//! faster for the PUMA 560 and UR5, 1.02–1.12× for the xArm7, 1.21–1.22× for the Panda (its code
//! 1.2–1.6 KB longer); then `step4` 1.13–1.15× for the PUMA 560 and xArm7, 1.11–1.13× for UR5
//! (0.87× in one layout), 1.24–1.37× for the Panda (92–99 → 68–79 ns a state; its `step4_fma`
//! 18.6 → 17.5 KB). Earlier, with libm and the musl port: the one-state kernels taking their
//! angles four at a time through the port were no faster (stop 27), and the port's never-taken
//! libm fallback inlined at every angle cost the batched kernels 10 % of their code (stop 30:
//! the fallback is out of line and cold here too).

use crate::lane::Lane;
#[cfg(target_arch = "x86_64")]
use crate::lane::{AvxFma, X4Avx};

/// `1.5·2⁵²`: added to a value below 2⁵¹ in magnitude, it rounds it to an integer, which the
/// low bits of the sum then hold.
const TO_INT: f64 = 1.5 / f64::EPSILON;

/// Below this magnitude [`sin_cos_table`] reduces exactly (`j·π/32` in three parts of 33
/// bits, each product exact for `|j| < 2²⁰`); larger or non-finite angles go to libm.
const TABLE_RANGE: f64 = 65_536.0;

/// Whether [`sin_cos_table`]'s own path covers `x`; NaN is not in the range, so it goes to libm
/// too (which returns NaN).
#[inline(always)]
fn in_table_range(x: f64) -> bool {
    x.abs() < TABLE_RANGE
}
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
    if !in_table_range(xs) {
        return libm_sin_cos(xs);
    }
    from_table((), x, |n| {
        let [s, c] = SIN_COS_PIO32[(n.store().to_bits() & 63) as usize];
        (L::c((), s), L::c((), c))
    })
}

/// [`sin_cos_table`] for four angles in AVX registers, each lane the very bits of
/// `sin_cos_table::<Fused>` (the same fused operations; the table read with two gathers): what
/// the batched kernels' `step4_fma` runs, so its lanes give `step_fma`'s angles. Lanes outside
/// the range go to libm, out of line.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
pub fn sin_cos_table_avx(cpu: AvxFma, x: X4Avx) -> (X4Avx, X4Avx) {
    let (sin, cos) = from_table(cpu, x, |n| n.gather_table(&SIN_COS_PIO32));
    if x.all_below(TABLE_RANGE) {
        return (sin, cos);
    }
    let (mut sin, mut cos) = (sin.store(), cos.store());
    libm_lanes_outside_range(x.store(), &mut sin, &mut cos);
    (X4Avx::load(cpu, sin), X4Avx::load(cpu, cos))
}

/// [`sin_cos_table`] for four angles in portable lanes (`X4`, the batched kernels' plain
/// build), each lane the very bits of `sin_cos_table::<f64>`; lanes outside the range go to
/// libm, out of line.
#[inline(always)]
pub fn sin_cos_table4<L: Lane<Elem = [f64; 4]>>(cpu: L::Cpu, x: L) -> (L, L) {
    let (sin, cos) = from_table(cpu, x, |n| {
        let pairs = n.store().map(|n| SIN_COS_PIO32[(n.to_bits() & 63) as usize]);
        (L::load(cpu, pairs.map(|p| p[0])), L::load(cpu, pairs.map(|p| p[1])))
    });
    let xs = x.store();
    if xs.into_iter().all(in_table_range) {
        return (sin, cos);
    }
    let (mut sin, mut cos) = (sin.store(), cos.store());
    libm_lanes_outside_range(xs, &mut sin, &mut cos);
    (L::load(cpu, sin), L::load(cpu, cos))
}

/// The arithmetic of [`sin_cos_table`] over any lane type, `lookup` giving `(sin, cos)(jπ/32)`
/// from `n`, whose low bits hold `j`.
#[inline(always)]
fn from_table<L: Lane>(cpu: L::Cpu, x: L, lookup: impl FnOnce(L) -> (L, L)) -> (L, L) {
    let c = |v: f64| L::c(cpu, v);
    let n = x.madd(c(INV_PIO32), c(TO_INT));
    let (s_j, c_j) = lookup(n);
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

/// The lanes of `x` outside [`sin_cos_table`]'s range (or NaN), from libm, out of line and cold:
/// inlined at each of a batched kernel's angles it made the kernel's code about 10 % longer.
#[cold]
#[inline(never)]
fn libm_lanes_outside_range(x: [f64; 4], sin: &mut [f64; 4], cos: &mut [f64; 4]) {
    for (j, &xj) in x.iter().enumerate().filter(|&(_, &xj)| !in_table_range(xj)) {
        (sin[j], cos[j]) = libm::sincos(xj);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Uniform numbers in [0, 1) from a xorshift generator seeded with `state`.
    fn units(mut state: u64) -> impl FnMut() -> f64 {
        move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// `count` groups of four angles in ±20, every 97th with one lane outside the table's range.
    fn quads(seed: u64, count: usize) -> impl Iterator<Item = [f64; 4]> {
        let mut unit = units(seed);
        (0..count).map(move |i| {
            let mut x: [f64; 4] = std::array::from_fn(|_| (unit() - 0.5) * 40.0);
            if i % 97 == 0 {
                x[i % 4] = [1e5, f64::NAN, -f64::INFINITY, 7e300][i % 4];
            }
            x
        })
    }

    /// Distance in units in the last place (of the larger magnitude, at least the smallest normal).
    fn ulps(a: f64, b: f64) -> f64 {
        let scale = a.abs().max(b.abs()).max(f64::MIN_POSITIVE);
        (a - b).abs() / (scale * f64::EPSILON)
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
            let mut next = units(0x2545_f491_4f6c_dd1d);
            let mut worst = 0.0_f64;
            for i in 0..400_000 {
                let unit = next();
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

    /// The batched kernels' portable lanes give each lane the one-state plain path's bits, and
    /// libm's for the lanes outside the range.
    #[test]
    fn portable_four_lanes_give_the_plain_one_angle_bits() {
        for x in quads(0x2545_f491_4f6c_dd1d, 20_000) {
            let (s, c) = sin_cos_table4((), crate::lane::X4(x));
            for (j, &xj) in x.iter().enumerate() {
                let (sj, cj) = sin_cos_table(xj);
                assert_eq!((s.0[j].to_bits(), c.0[j].to_bits()), (sj.to_bits(), cj.to_bits()), "lane {j}: {xj}");
            }
        }
    }

    /// The batched kernels' AVX table path gives each lane the one-state fused path's bits,
    /// every table entry, and libm's for the lanes outside its range.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn avx_table_lanes_give_the_fused_one_angle_bits() {
        use crate::lane::{AvxFma, Fused, X4Avx};
        let Some(cpu) = AvxFma::detect() else { return };
        let mut entries = [false; 64];
        for x in quads(0x9e37_79b9_7f4a_7c15, 50_000) {
            let (s, c) = sin_cos_table_avx(cpu, X4Avx::load(cpu, x));
            let (s, c) = (s.store(), c.store());
            for (j, &xj) in x.iter().enumerate() {
                let (sj, cj) = sin_cos_table(Fused(xj));
                assert_eq!((s[j].to_bits(), c[j].to_bits()), (sj.0.to_bits(), cj.0.to_bits()), "lane {j}: {xj}");
                if xj.abs() < 100.0 {
                    entries[((xj / (std::f64::consts::PI / 32.0)).round() as i64).rem_euclid(64) as usize] = true;
                }
            }
        }
        assert!(entries.iter().all(|&e| e), "every table entry read");
    }
}
