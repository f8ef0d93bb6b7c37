//! Timing of DF/IHS on robot.stg and random layered DAGs. Ignored by default
//! (wall-clock numbers mean nothing in debug builds on a loaded machine); run
//! by hand with
//! `cargo test -p arcgen-controller --release --test schedule_perf -- --ignored --nocapture`.

use std::time::Duration;

use arcgen_controller::schedule::{
    Budget, CommModel, Edge, Task, TaskGraph, cp_misf, density_lower_bound, df_ihs, parse_stg, simple_lower_bound,
};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

const ROBOT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/data/robot.stg");

fn robot() -> TaskGraph {
    let text = std::fs::read_to_string(ROBOT).expect("robot.stg is in tests/data");
    parse_stg(&text, ROBOT).expect("robot.stg parses")
}

/// A random layered DAG with operation-count-like costs.
fn layered(rng: &mut ChaCha8Rng, n: usize) -> TaskGraph {
    let layers = rng.random_range(4..=10usize);
    let layer_of: Vec<usize> = (0..n).map(|i| i * layers / n).collect();
    let tasks = (0..n)
        .map(|i| {
            let earlier: Vec<usize> = (0..i).filter(|&j| layer_of[j] < layer_of[i]).collect();
            let mut preds: Vec<Edge> = Vec::new();
            if !earlier.is_empty() {
                for _ in 0..rng.random_range(1..=3usize) {
                    let from = earlier[rng.random_range(0..earlier.len())];
                    if preds.iter().all(|e| e.from != from) {
                        preds.push(Edge { from, volume: rng.random_range(1..=12) });
                    }
                }
            }
            Task { name: format!("t{i}"), cost: rng.random_range(20..=2000), preds }
        })
        .collect();
    TaskGraph::new(tasks).expect("layered DAGs are acyclic")
}

#[test]
#[ignore = "timing; run in release by hand"]
fn robot_timings() {
    let graph = robot();
    let comm = CommModel::none();
    for m in [2, 3, 4, 8, 16] {
        let list = cp_misf(&graph, m, &comm);
        let result = df_ihs(&graph, m, &comm, Budget::time(Duration::from_secs(1)));
        result.schedule.validate(&graph, &comm).expect("valid");
        println!(
            "robot m={m:2}: CP/MISF {} | DF/IHS {} ({:?}) simple LB {} density LB {} reported LB {} | {} nodes in {:.1} ms",
            list.length,
            result.schedule.length,
            result.stop,
            simple_lower_bound(&graph, m),
            density_lower_bound(&graph, m),
            result.lower_bound,
            result.nodes,
            result.elapsed.as_secs_f64() * 1e3,
        );
    }
}

/// Peak resident memory of this process (Linux), for the report.
fn peak_memory() -> String {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|status| status.lines().find(|l| l.starts_with("VmHWM:")).map(|l| l.trim().to_owned()))
        .unwrap_or_else(|| "peak memory unknown".to_owned())
}

#[test]
#[ignore = "timing; run in release by hand"]
fn random_layered_timings() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for round in 0..12 {
        let n = rng.random_range(40..=70);
        let graph = layered(&mut rng, n);
        let m = rng.random_range(2..=8);
        let comm = if round % 2 == 0 { CommModel::none() } else { CommModel { latency: 50, per_scalar: 10 } };
        let result = df_ihs(&graph, m, &comm, Budget::time(Duration::from_secs(1)));
        result.schedule.validate(&graph, &comm).expect("valid");
        println!(
            "n={n} m={m} comm={}: CP/MISF {} -> DF/IHS {} (LB {}, {:?}) {} nodes in {:.1} ms",
            !comm.is_free(),
            result.initial_length,
            result.schedule.length,
            result.lower_bound,
            result.stop,
            result.nodes,
            result.elapsed.as_secs_f64() * 1e3,
        );
    }
    println!("{}", peak_memory());
}
