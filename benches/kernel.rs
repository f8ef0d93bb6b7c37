//! The generated PUMA 560 kernel against the numeric reference of the same law, in one process.
//! Run: `cargo bench --bench kernel`.

use std::hint::black_box;

use arcgen::robots::by_name;
use arcgen_controller::law::{LawOutput, slotine_li};
use arcgen_controller::sample::{law_input, rng};
use criterion::{Criterion, criterion_group, criterion_main};

fn kernel(c: &mut Criterion) {
    let built = by_name("puma560").expect("puma560 is built in");
    let robot = built.robot().expect("built-in robot parses");
    let mut r = rng(1);
    let inputs: Vec<_> = (0..64).map(|_| law_input(&mut r, &robot)).collect();
    let mut out = LawOutput::zeros(robot.dof());
    let mut group = c.benchmark_group("puma560");
    let mut i = 0;
    group.bench_function("generated", |b| {
        b.iter(|| {
            i = (i + 1) % inputs.len();
            built.step(black_box(&inputs[i]), &mut out).expect("sizes match");
            black_box(&out);
        })
    });
    group.bench_function("reference", |b| {
        b.iter(|| {
            i = (i + 1) % inputs.len();
            black_box(slotine_li(&robot, black_box(&inputs[i])));
        })
    });
    group.finish();
}

criterion_group!(benches, kernel);
criterion_main!(benches);
