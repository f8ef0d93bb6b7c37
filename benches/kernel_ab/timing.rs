// The timing loop of benches/kernel_ab/run.sh, pasted into the main.rs it generates.
use std::hint::black_box;
use std::time::Instant;

fn median(v: &[f64]) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Times `step` and `step4` of two kernel modules in interleaved rounds and prints medians.
macro_rules! ab {
    ($name:expr, $old:ident, $new:ident, $rounds:expr) => {{
        use $new as n;
        use $old as o;
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        let one: Vec<[f64; o::INPUT_LEN]> = (0..64).map(|_| std::array::from_fn(|_| next())).collect();
        let four: Vec<[[f64; 4]; o::INPUT_LEN]> =
            (0..16).map(|_| std::array::from_fn(|_| [next(), next(), next(), next()])).collect();
        let mut diff: f64 = 0.0;
        for x in &one {
            let (mut a, mut b) = ([0.0; o::OUTPUT_LEN], [0.0; o::OUTPUT_LEN]);
            o::step(x, &mut a);
            n::step(x, &mut b);
            for (a, b) in a.iter().zip(&b) {
                diff = diff.max((a - b).abs() / (1.0 + a.abs()));
            }
        }
        let (mut out, mut out4) = ([0.0; o::OUTPUT_LEN], [[0.0; 4]; o::OUTPUT_LEN]);
        let mut t = [Vec::new(), Vec::new(), Vec::new(), Vec::new()];
        const CALLS: usize = 20_000;
        for _ in 0..$rounds {
            for (v, times) in t.iter_mut().enumerate() {
                let start = Instant::now();
                for i in 0..CALLS {
                    match v {
                        0 => o::step(black_box(&one[i % 64]), &mut out),
                        1 => n::step(black_box(&one[i % 64]), &mut out),
                        2 => o::step4(black_box(&four[i % 16]), &mut out4),
                        _ => n::step4(black_box(&four[i % 16]), &mut out4),
                    }
                    black_box((&out, &out4));
                }
                let per_state = if v < 2 { 1.0 } else { 4.0 };
                times.push(start.elapsed().as_nanos() as f64 / (CALLS as f64 * per_state));
            }
        }
        let ratio = |a: &[f64], b: &[f64]| -> (f64, f64, f64) {
            let r: Vec<f64> = a.iter().zip(b).map(|(a, b)| a / b).collect();
            (median(&r), r.iter().copied().fold(f64::MAX, f64::min), r.iter().copied().fold(0.0, f64::max))
        };
        let (r1, r4) = (ratio(&t[0], &t[1]), ratio(&t[2], &t[3]));
        println!(
            "{:8} step {:6.1} -> {:6.1} ns, old/new {:.2} ({:.2}-{:.2}) | step4 per state {:6.1} -> {:6.1} ns, {:.2} ({:.2}-{:.2}) | differ by {:.1e}",
            $name,
            median(&t[0]),
            median(&t[1]),
            r1.0,
            r1.1,
            r1.2,
            median(&t[2]),
            median(&t[3]),
            r4.0,
            r4.1,
            r4.2,
            diff
        );
    }};
}
