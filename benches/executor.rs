//! One PUMA 560 control cycle: the fused kernel against the executor on 1 and 2 workers, coarse
//! and fine, with communication-aware DF/IHS schedules from measured costs.
//! Run: `cargo bench --bench executor`. (`arcgen bench` gives the latency distribution.)
//! Owns only this benchmark: it measures the executor and the kernel, and changes neither.

use std::hint::black_box;

use arcgen::robots::by_name;
use arcgen_controller::executor::{Config, Executor, Pin, Wait};
use arcgen_controller::law::LawOutput;
use arcgen_controller::sample::{law_input, rng};
use arcgen_controller::schedule::{Budget, df_ihs};
use criterion::{Criterion, criterion_group, criterion_main};

fn executor(c: &mut Criterion) {
    let built = by_name("puma560").expect("puma560 is built in");
    let robot = built.robot().expect("built-in robot parses");
    let mut r = rng(1);
    let inputs: Vec<_> = (0..64).map(|_| law_input(&mut r, &robot)).collect();
    let cal = built.calibrate(built.graphs, &inputs[0]);
    let mut out = LawOutput::zeros(robot.dof());
    let mut group = c.benchmark_group("puma560-cycle");
    let mut i = 0;
    group.bench_function("kernel", |b| {
        b.iter(|| {
            i = (i + 1) % inputs.len();
            built.step(black_box(&inputs[i]), &mut out).expect("sizes match");
            black_box(&out);
        })
    });
    for graph in built.graphs {
        let costs = cal.task_costs_ps(graph).expect("calibrated just now");
        let tg = graph.task_graph_with(|t| costs[t]).expect("generated graphs are DAGs");
        for m in [1, 2] {
            let schedule = df_ihs(&tg, m, &cal.comm_model_ps(), Budget::nodes(200_000)).schedule;
            let config = Config { wait: Wait::SpinThenYield { spins: 4096 }, pin: Pin::All, deadline: None };
            let mut ex = Executor::new(graph, &schedule, config).expect("a valid schedule");
            group.bench_function(format!("M={m} {}", graph.preset), |b| {
                b.iter(|| {
                    i = (i + 1) % inputs.len();
                    ex.step(black_box(&inputs[i]), &mut out).expect("no task panics");
                    black_box(&out);
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, executor);
criterion_main!(benches);
