//! Tests of the task-graph scheduling library: robot.stg, DF/IHS against an
//! exhaustive reference on small random DAGs, lower bounds, communication,
//! the STG format and schedule validation.

use std::time::Duration;

use arcgen_controller::schedule::{
    Budget, CommModel, Edge, Schedule, ScheduleError, SearchOptions, Slot, StopReason, Task, TaskGraph, cp_misf,
    cp_misf_until, critical_path, density_lower_bound, df_ihs, df_ihs_with, earliest_starts, levels, parse_stg,
    read_stg, simple_lower_bound, write_stg,
};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

const ROBOT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/data/robot.stg");

fn robot() -> TaskGraph {
    read_stg(ROBOT.as_ref()).expect("robot.stg parses")
}

fn graph(costs: &[u64], edges: &[(usize, usize)]) -> TaskGraph {
    let tasks = costs
        .iter()
        .enumerate()
        .map(|(i, &cost)| Task {
            name: format!("t{i}"),
            cost,
            preds: edges.iter().filter(|e| e.1 == i).map(|e| Edge { from: e.0, volume: 1 }).collect(),
        })
        .collect();
    TaskGraph::new(tasks).expect("test graph is valid")
}

/// A random DAG: each task depends on each earlier one with probability
/// `density`; costs 1..=20, volumes 0..=4. With `single_source`, task 0 is an
/// ancestor of every task.
fn random_dag(rng: &mut ChaCha8Rng, n: usize, density: f64, single_source: bool) -> TaskGraph {
    random_dag_with_zeros(rng, n, density, single_source, 0.0)
}

/// As [`random_dag`], but each task costs 0 with probability `zeros`.
fn random_dag_with_zeros(rng: &mut ChaCha8Rng, n: usize, density: f64, single_source: bool, zeros: f64) -> TaskGraph {
    let tasks = (0..n)
        .map(|i| {
            let mut preds: Vec<Edge> = Vec::new();
            for from in 0..i {
                if rng.random_bool(density) {
                    preds.push(Edge { from, volume: rng.random_range(0..=4) });
                }
            }
            if single_source && i > 0 && preds.is_empty() {
                preds.push(Edge { from: rng.random_range(0..i), volume: 1 });
            }
            let cost = if rng.random_bool(zeros) { 0 } else { rng.random_range(1..=20) };
            Task { name: format!("r{i}"), cost, preds }
        })
        .collect();
    TaskGraph::new(tasks).expect("forward edges are acyclic")
}

// ---------------------------------------------------------------------------
// Exhaustive reference.
//
// Any schedule is fixed up to idle time by the processor of each task and the
// order of the tasks on each processor; given those, starting every task as
// early as its predecessors (plus communication delay) and its processor
// predecessor allow is feasible and no longer. So the optimum is the minimum,
// over all task->processor assignments (processors are identical, so labels
// are canonical: a task uses at most one more processor than the tasks
// before it) and all per-processor orders, of that earliest-start makespan.
// Orders putting a task before one of its ancestors are infeasible and are
// not generated; orders creating a cycle through other processors are
// detected and skipped.
// ---------------------------------------------------------------------------

fn brute_force(graph: &TaskGraph, m: usize, comm: &CommModel) -> u64 {
    let n = graph.len();
    let mut ancestors = vec![0u64; n];
    for &i in graph.topological_order() {
        for e in &graph.tasks()[i].preds {
            ancestors[i] |= ancestors[e.from] | (1 << e.from);
        }
    }
    let mut brute =
        BruteForce { graph, m, comm, ancestors, assignment: vec![0; n], sequences: Vec::new(), best: u64::MAX };
    brute.assign(0, 0);
    brute.best
}

/// State of the exhaustive enumeration.
struct BruteForce<'a> {
    graph: &'a TaskGraph,
    m: usize,
    comm: &'a CommModel,
    /// Bit set of the ancestors of each task.
    ancestors: Vec<u64>,
    /// Processor of each task.
    assignment: Vec<usize>,
    /// The orders chosen so far, one per processor.
    sequences: Vec<Vec<usize>>,
    best: u64,
}

impl BruteForce<'_> {
    /// Assigns tasks `i..` to processors; `used` processors are in use.
    fn assign(&mut self, i: usize, used: usize) {
        if i == self.graph.len() {
            self.order_processor(used);
            return;
        }
        for p in 0..self.m.min(used + 1) {
            self.assignment[i] = p;
            self.assign(i + 1, used.max(p + 1));
        }
    }

    /// Chooses an order for the next processor's tasks, then the next, ...
    fn order_processor(&mut self, used: usize) {
        let proc = self.sequences.len();
        if proc == used {
            if let Some(length) = earliest_makespan(self.graph, self.comm, &self.assignment, &self.sequences) {
                self.best = self.best.min(length);
            }
            return;
        }
        let group: Vec<usize> = (0..self.graph.len()).filter(|&t| self.assignment[t] == proc).collect();
        self.sequences.push(Vec::new());
        self.extend_sequence(&group, used);
        self.sequences.pop();
    }

    /// Extends the last sequence by every task of `group` not in it yet
    /// whose ancestors in `group` are all in it.
    fn extend_sequence(&mut self, group: &[usize], used: usize) {
        let sequence = self.sequences.last().expect("a sequence is being built");
        if sequence.len() == group.len() {
            self.order_processor(used);
            return;
        }
        let candidates: Vec<usize> = group
            .iter()
            .copied()
            .filter(|&t| {
                !sequence.contains(&t)
                    && group.iter().all(|&a| sequence.contains(&a) || self.ancestors[t] & (1 << a) == 0)
            })
            .collect();
        for t in candidates {
            self.sequences.last_mut().expect("a sequence is being built").push(t);
            self.extend_sequence(group, used);
            self.sequences.last_mut().expect("a sequence is being built").pop();
        }
    }
}

/// Earliest-start makespan of fixed per-processor sequences, or `None` if
/// they are cyclic together with the precedence edges.
fn earliest_makespan(
    graph: &TaskGraph,
    comm: &CommModel,
    assignment: &[usize],
    sequences: &[Vec<usize>],
) -> Option<u64> {
    let n = graph.len();
    let mut before: Vec<Option<usize>> = vec![None; n];
    for seq in sequences {
        for pair in seq.windows(2) {
            before[pair[1]] = Some(pair[0]);
        }
    }
    let mut finish: Vec<Option<u64>> = vec![None; n];
    // Relax until every task is timed; n rounds suffice for an acyclic order.
    for _ in 0..n {
        for i in 0..n {
            if finish[i].is_some() {
                continue;
            }
            let mut start = 0;
            let mut ready = true;
            for e in &graph.tasks()[i].preds {
                match finish[e.from] {
                    Some(f) => {
                        let delay = if assignment[e.from] == assignment[i] { 0 } else { comm.delay(e.volume) };
                        start = start.max(f + delay);
                    }
                    None => ready = false,
                }
            }
            if let Some(b) = before[i] {
                match finish[b] {
                    Some(f) => start = start.max(f),
                    None => ready = false,
                }
            }
            if ready {
                finish[i] = Some(start + graph.tasks()[i].cost);
            }
        }
    }
    finish.iter().try_fold(0, |acc, f| f.map(|f| acc.max(f)))
}

fn check_search(graph: &TaskGraph, m: usize, comm: &CommModel, options: &SearchOptions, opt: u64) {
    let result = df_ihs_with(graph, m, comm, Budget::UNLIMITED, options);
    if let Err(e) = result.schedule.validate(graph, comm) {
        panic!("invalid DF/IHS schedule {e}: m = {m}, {comm:?}, {options:?}, {result:?} graph {graph:?}");
    }
    assert!(result.optimal, "unlimited search must prove optimality");
    assert_eq!(
        result.schedule.length, opt,
        "DF/IHS vs exhaustive search, m = {m}, {comm:?}, {options:?}, graph {graph:?}"
    );
    assert_eq!(result.lower_bound, opt);
    assert!(result.schedule.length <= result.initial_length);
}

#[test]
fn df_ihs_matches_exhaustive_search_on_random_dags() {
    let mut rng = ChaCha8Rng::seed_from_u64(2024);
    let plain = SearchOptions::default();
    let bare = SearchOptions { symmetry: false, memo_bytes: 0 };
    for round in 0..300 {
        let n = rng.random_range(2..=8);
        let density = rng.random_range(0.15..0.6);
        // Every fourth graph has zero-cost tasks, like the STG dummies.
        let zeros = if round % 4 == 3 { 0.3 } else { 0.0 };
        let g = random_dag_with_zeros(&mut rng, n, density, false, zeros);
        let m = rng.random_range(2..=3);
        let comm = match round % 3 {
            0 => CommModel::none(),
            1 => CommModel { latency: rng.random_range(1..=6), per_scalar: rng.random_range(0..=2) },
            // Zero delays on the communication code path.
            _ => CommModel { latency: 0, per_scalar: rng.random_range(0..=3) },
        };
        let opt = brute_force(&g, m, &comm);
        check_search(&g, m, &comm, &plain, opt);
        check_search(&g, m, &comm, &bare, opt);

        // The communication-free bounds hold under any communication.
        let density_lb = density_lower_bound(&g, m);
        assert!(density_lb >= simple_lower_bound(&g, m));
        assert!(density_lb <= opt, "density bound {density_lb} > optimum {opt} for {g:?}");

        let list = cp_misf(&g, m, &comm);
        list.validate(&g, &comm).expect("CP/MISF schedule is valid");
        assert!(list.length >= opt);
    }
}

#[test]
fn df_ihs_matches_exhaustive_search_on_ten_task_dags() {
    let mut rng = ChaCha8Rng::seed_from_u64(10);
    for round in 0..12 {
        let g = random_dag(&mut rng, 10, 0.35, false);
        let comm = if round % 2 == 0 { CommModel::none() } else { CommModel { latency: 3, per_scalar: 1 } };
        let opt = brute_force(&g, 2, &comm);
        check_search(&g, 2, &comm, &SearchOptions::default(), opt);
        assert!(density_lower_bound(&g, 2) <= opt);
    }
}

#[test]
fn zero_delays_give_the_classic_optimum() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for _ in 0..40 {
        let n = rng.random_range(3..=8);
        let g = random_dag(&mut rng, n, 0.3, false);
        // The same graph with edges that carry nothing.
        let silent = g.clone().into_tasks().into_iter().map(|mut t| {
            t.preds.iter_mut().for_each(|e| e.volume = 0);
            t
        });
        let silent = TaskGraph::new(silent.collect()).expect("same structure");
        let m = rng.random_range(2..=3);
        let classic = df_ihs(&g, m, &CommModel::none(), Budget::UNLIMITED);
        classic.schedule.validate(&g, &CommModel::none()).expect("valid");
        assert_eq!(classic.schedule.length, brute_force(&g, m, &CommModel::none()));
        // Zero delays, but through the communication-aware code path.
        let per_scalar = CommModel { latency: 0, per_scalar: 3 };
        assert!(!per_scalar.is_free());
        let result = df_ihs(&silent, m, &per_scalar, Budget::UNLIMITED);
        result.schedule.validate(&silent, &per_scalar).expect("valid");
        assert!(result.optimal);
        assert_eq!(result.schedule.length, classic.schedule.length);
        let list = cp_misf(&silent, m, &per_scalar);
        list.validate(&silent, &per_scalar).expect("valid");
        assert_eq!(list.length, cp_misf(&g, m, &CommModel::none()).length);
    }
}

#[test]
fn robot_with_zero_volume_edges_keeps_the_classic_results() {
    // STG edges carry no scalars, so a per-scalar cost changes nothing, but it
    // runs the communication-aware code (symmetry only among blank
    // processors, processors matched one to one in the memo).
    let g = robot();
    let comm = CommModel { latency: 0, per_scalar: 7 };
    for (m, expected) in [(2, 1242), (8, 569), (16, 569)] {
        let result = df_ihs(&g, m, &comm, Budget::nodes(2_000_000));
        result.schedule.validate(&g, &comm).expect("valid");
        assert_eq!(result.schedule.length, expected, "m = {m}");
        assert_eq!(result.stop, StopReason::ProvedLowerBound);
    }
    assert_eq!(cp_misf(&g, 3, &comm), cp_misf(&g, 3, &CommModel::none()));
}

#[test]
fn huge_latency_makes_the_serial_schedule_optimal() {
    let mut rng = ChaCha8Rng::seed_from_u64(99);
    for _ in 0..8 {
        let n = rng.random_range(3..=8);
        let g = random_dag(&mut rng, n, 0.3, true);
        let comm = CommModel { latency: g.total_work() + 1, per_scalar: 1 };
        for m in 2..=3 {
            let result = df_ihs(&g, m, &comm, Budget::UNLIMITED);
            result.schedule.validate(&g, &comm).expect("valid");
            assert!(result.optimal);
            assert_eq!(result.schedule.length, g.total_work());
            assert_eq!(result.schedule.length, brute_force(&g, m, &comm));
            let list = cp_misf(&g, m, &comm);
            list.validate(&g, &comm).expect("valid");
        }
    }
}

#[test]
fn communication_schedules_are_valid_and_pay_the_delays() {
    // a -> b, a -> c with volume 1: with a delay of 10, running b and c in
    // parallel costs more than running everything on one processor.
    let g = graph(&[2, 5, 5], &[(0, 1), (0, 2)]);
    let comm = CommModel { latency: 8, per_scalar: 2 };
    let result = df_ihs(&g, 2, &comm, Budget::UNLIMITED);
    result.schedule.validate(&g, &comm).expect("valid");
    assert_eq!(result.schedule.length, 12);
    assert!(result.optimal);
    let free = df_ihs(&g, 2, &CommModel::none(), Budget::UNLIMITED);
    free.schedule.validate(&g, &CommModel::none()).expect("valid");
    assert_eq!(free.schedule.length, 7);
    // The free-communication schedule is invalid once transfers cost.
    assert!(matches!(free.schedule.validate(&g, &comm), Err(ScheduleError::Precedence { from: 0, .. })));
}

/// Best non-delay schedule without communication (no processor is ever idle
/// while a task is available), by enumerating every non-delay choice.
fn best_non_delay(graph: &TaskGraph, free: &mut [u64], finish: &mut [Option<u64>]) -> u64 {
    if finish.iter().all(Option::is_some) {
        return finish.iter().flatten().copied().max().unwrap_or(0);
    }
    let t = *free.iter().min().expect("processors");
    let p = free.iter().position(|&f| f == t).expect("a free processor");
    let available: Vec<usize> = (0..graph.len())
        .filter(|&i| {
            finish[i].is_none() && graph.tasks()[i].preds.iter().all(|e| finish[e.from].is_some_and(|f| f <= t))
        })
        .collect();
    let old = free[p];
    let best = if available.is_empty() {
        free[p] = finish.iter().flatten().chain(free.iter()).copied().filter(|&f| f > t).min().expect("a running task");
        best_non_delay(graph, free, finish)
    } else {
        let mut best = u64::MAX;
        for i in available {
            free[p] = t + graph.tasks()[i].cost;
            finish[i] = Some(free[p]);
            best = best.min(best_non_delay(graph, free, finish));
            finish[i] = None;
        }
        best
    };
    free[p] = old;
    best
}

#[test]
fn idle_insertion_is_needed_for_the_optimum() {
    // The optimum (11) keeps processor 1 idle during [0, 1) although task 1
    // is available, waiting for task 2: P0 = 0, 4, 5 and P1 = idle, 2, 1, 3.
    // Every non-delay schedule has length >= 13.
    let g = graph(&[1, 5, 3, 2, 5, 5], &[(0, 2), (1, 3), (0, 4), (2, 5), (4, 5)]);
    let comm = CommModel::none();
    assert_eq!(best_non_delay(&g, &mut [0, 0], &mut [None; 6]), 13);
    assert_eq!(brute_force(&g, 2, &comm), 11);
    let result = df_ihs(&g, 2, &comm, Budget::UNLIMITED);
    result.schedule.validate(&g, &comm).expect("valid");
    assert_eq!(result.schedule.length, 11);
    assert!(result.optimal);
    let list = cp_misf(&g, 2, &comm);
    list.validate(&g, &comm).expect("valid");
    assert!(list.length >= 13);
    // With communication the optimum may need waits for data as well.
    let comm = CommModel { latency: 2, per_scalar: 0 };
    let result = df_ihs(&g, 2, &comm, Budget::UNLIMITED);
    result.schedule.validate(&g, &comm).expect("valid");
    assert_eq!(result.schedule.length, brute_force(&g, 2, &comm));
}

// ---------------------------------------------------------------------------
// robot.stg
// ---------------------------------------------------------------------------

#[test]
fn robot_graph_facts() {
    let g = robot();
    assert_eq!(g.len(), 90);
    assert_eq!(g.tasks()[0].cost, 0);
    assert_eq!(g.tasks()[89].cost, 0);
    assert_eq!(critical_path(&g), 569);
    assert_eq!(g.total_work(), 2483);
    assert_eq!(levels(&g)[0], 569);
    assert_eq!(earliest_starts(&g)[89], 569);
    assert_eq!(simple_lower_bound(&g, 2), 1242);
    assert_eq!(simple_lower_bound(&g, 3), 828);
    assert_eq!(simple_lower_bound(&g, 4), 621);
    let edges: usize = g.tasks().iter().map(|t| t.preds.len()).sum();
    assert_eq!(edges, 131 + 4);
    let order = g.topological_order();
    let mut position = vec![0; g.len()];
    for (k, &i) in order.iter().enumerate() {
        position[i] = k;
    }
    for (i, task) in g.tasks().iter().enumerate() {
        for e in &task.preds {
            assert!(position[e.from] < position[i]);
            assert!(g.successors(e.from).contains(&i));
        }
    }
}

#[test]
fn robot_cp_misf_matches_the_published_lengths() {
    let g = robot();
    let comm = CommModel::none();
    for (m, published) in [(2, 1243), (3, 847), (4, 662), (8, 573), (16, 569)] {
        let s = cp_misf(&g, m, &comm);
        s.validate(&g, &comm).expect("valid");
        println!("robot CP/MISF m = {m}: {}", s.length);
        assert!(s.length.abs_diff(published) <= 3, "m = {m}: {} vs published {published}", s.length);
        assert_eq!(s.assignment().iter().map(Vec::len).sum::<usize>(), 90);
    }
}

#[test]
fn robot_df_ihs_proves_the_optimum_for_2_8_16_processors() {
    let g = robot();
    let comm = CommModel::none();
    for (m, opt) in [(2, 1242), (8, 569), (16, 569)] {
        let result = df_ihs(&g, m, &comm, Budget::nodes(1_000_000));
        result.schedule.validate(&g, &comm).expect("valid");
        println!(
            "robot DF/IHS m = {m}: {} (CP/MISF {}), {} nodes",
            result.schedule.length, result.initial_length, result.nodes
        );
        assert_eq!(result.schedule.length, opt);
        assert!(result.optimal);
        assert_eq!(result.stop, StopReason::ProvedLowerBound);
        assert_eq!(result.lower_bound, opt);
        assert_eq!(result.initial_length, cp_misf(&g, m, &comm).length);
    }
}

#[test]
fn robot_df_ihs_reaches_the_targets_for_3_and_4_processors() {
    let g = robot();
    let comm = CommModel::none();
    // The load-density bound is 843 for m = 3 (the simple bound is 828), so
    // reaching 843 proves it optimal; for m = 4 it is 657 and 658 is the best
    // length found, so the optimum is 657 or 658.
    assert_eq!(density_lower_bound(&g, 3), 843);
    assert_eq!(density_lower_bound(&g, 4), 657);
    for (m, target) in [(3, 843), (4, 658)] {
        let result = df_ihs(&g, m, &comm, Budget::nodes(200_000));
        result.schedule.validate(&g, &comm).expect("valid");
        println!(
            "robot DF/IHS m = {m}: {} (CP/MISF {}), lower bound {}, {:?}, {} nodes",
            result.schedule.length, result.initial_length, result.lower_bound, result.stop, result.nodes
        );
        assert!(result.schedule.length <= target, "m = {m}");
        assert!(result.lower_bound >= simple_lower_bound(&g, m));
        assert!(result.lower_bound <= result.schedule.length);
        if m == 3 {
            assert_eq!(result.stop, StopReason::ProvedLowerBound);
            assert_eq!(result.lower_bound, 843);
        }
    }
}

/// A layered random DAG of `n` tasks with operation-count costs.
fn layered_dag(rng: &mut ChaCha8Rng, n: usize, layers: usize) -> TaskGraph {
    let tasks = (0..n)
        .map(|i| {
            let layer = i * layers / n;
            let first_of_layer = |l: usize| (l * n).div_ceil(layers);
            let mut preds: Vec<Edge> = Vec::new();
            if layer > 0 {
                let (lo, hi) = (first_of_layer(layer - 1), first_of_layer(layer));
                for _ in 0..rng.random_range(1..=3) {
                    let from = rng.random_range(lo..hi);
                    if preds.iter().all(|e| e.from != from) {
                        preds.push(Edge { from, volume: rng.random_range(1..=16) });
                    }
                }
            }
            Task { name: format!("l{i}"), cost: rng.random_range(10..=3000), preds }
        })
        .collect();
    TaskGraph::new(tasks).expect("layered DAGs are acyclic")
}

#[test]
fn large_graphs_are_scheduled_within_a_budget() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let g = layered_dag(&mut rng, 3000, 60);
    for comm in [CommModel::none(), CommModel { latency: 40, per_scalar: 3 }] {
        let result = df_ihs(&g, 6, &comm, Budget::nodes(8000));
        result.schedule.validate(&g, &comm).expect("valid");
        assert!(result.schedule.length <= result.initial_length);
        assert!(result.lower_bound <= result.schedule.length);
        assert!(result.lower_bound >= simple_lower_bound(&g, 6));
    }
}

#[test]
fn medium_layered_graphs_stay_within_the_node_budget() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for round in 0..6 {
        let n = rng.random_range(40..=70);
        let layers = rng.random_range(4..=10);
        let g = layered_dag(&mut rng, n, layers);
        let m = rng.random_range(2..=6);
        let comm = if round % 2 == 0 { CommModel::none() } else { CommModel { latency: 50, per_scalar: 10 } };
        let result = df_ihs(&g, m, &comm, Budget::nodes(20_000));
        result.schedule.validate(&g, &comm).expect("valid");
        assert!(result.schedule.length <= result.initial_length);
        assert!(result.optimal || result.stop == StopReason::NodeBudget);
        assert!(result.nodes <= 20_000);
    }
}

#[test]
fn budgets_stop_the_search_and_keep_the_incumbent() {
    let g = robot();
    let comm = CommModel::none();
    let none = df_ihs(&g, 4, &comm, Budget::nodes(0));
    assert_eq!(none.stop, StopReason::NodeBudget);
    assert_eq!(none.nodes, 0);
    assert!(!none.optimal);
    assert_eq!(none.schedule, cp_misf(&g, 4, &comm));
    let few = df_ihs(&g, 4, &comm, Budget::nodes(1000));
    few.schedule.validate(&g, &comm).expect("valid");
    assert_eq!(few.stop, StopReason::NodeBudget);
    assert_eq!(few.nodes, 1000);
    assert!(few.schedule.length <= none.schedule.length);
    let timed = df_ihs(&g, 4, &comm, Budget::time(std::time::Duration::from_millis(20)));
    assert_eq!(timed.stop, StopReason::TimeBudget);
    assert!(!timed.optimal);
    timed.schedule.validate(&g, &comm).expect("valid");
}

// ---------------------------------------------------------------------------
// STG format
// ---------------------------------------------------------------------------

#[test]
fn stg_round_trip() {
    let g = robot();
    let text = write_stg(&g);
    let again = parse_stg(&text, "written.stg").expect("written STG parses");
    assert_eq!(again, g);
    assert_eq!(write_stg(&again), text);
    let original = std::fs::read_to_string(ROBOT).expect("readable");
    assert!(original.starts_with(&text), "same layout as the STG set");
}

fn stg_error(text: &str) -> (usize, String) {
    match parse_stg(text, "bad.stg") {
        Err(e @ ScheduleError::Stg { .. }) => {
            let message = e.to_string();
            let ScheduleError::Stg { file, line, reason } = e else { unreachable!() };
            assert_eq!(file, "bad.stg");
            assert!(message.starts_with(&format!("bad.stg:{line}: ")));
            (line, reason)
        }
        other => panic!("expected an STG error, got {other:?}"),
    }
}

#[test]
fn stg_errors_name_the_line_and_reason() {
    let (line, reason) = stg_error("");
    assert_eq!(line, 1);
    assert!(reason.contains("number of tasks"));

    let (line, reason) = stg_error("# header\n3\n0 0 0\n1 x 1 0\n2 0 1 1\n");
    assert_eq!(line, 4);
    assert!(reason.contains("processing time") && reason.contains("`x`"), "{reason}");

    let (line, reason) = stg_error("3\n0 0 0\n1 4 1 0\n");
    assert_eq!(line, 3);
    assert!(reason.contains("announces 3 tasks"), "{reason}");

    let (line, reason) = stg_error("3\n0 0 0\n1 4 1 7\n2 0 1 1\n");
    assert_eq!(line, 3);
    assert!(reason.contains("predecessor 7") && reason.contains("out of range"), "{reason}");

    let (line, reason) = stg_error("3\n0 0 0\n1 4 2 0\n2 0 1 1\n");
    assert_eq!(line, 3);
    assert!(reason.contains("declares 2 predecessors but lists 1"), "{reason}");

    let (line, reason) = stg_error("3\n0 0 0\n2 4 1 0\n2 0 1 1\n");
    assert_eq!(line, 3);
    assert!(reason.contains("expected task id 1"), "{reason}");

    let (line, reason) = stg_error("3\n0 0 0\n1 4 2 0 0\n2 0 1 1\n");
    assert_eq!(line, 3);
    assert!(reason.contains("twice"), "{reason}");

    let (line, reason) = stg_error("4\n0 0 0\n1 4 2 0 3\n2 5 1 1\n3 1 1 2\n");
    assert!((3..=5).contains(&line), "line of a task on the cycle, got {line}");
    assert!(reason.contains("cycle"), "{reason}");
    for edge in ["1 -> 2", "2 -> 3", "3 -> 1"] {
        assert!(reason.contains(edge), "{reason}");
    }

    let (line, reason) = stg_error("2\n0 18446744073709551615 0\n1 1 1 0\n");
    assert_eq!(line, 3);
    assert!(reason.contains("overflows"), "{reason}");

    let (line, _) = stg_error("2 3\n");
    assert_eq!(line, 1);
}

#[test]
fn stg_comments_and_trailing_text_are_ignored() {
    let g =
        parse_stg("# leading comment\n\n3\n0 0 0\n# inside\n1 4 1 0\n2 0 1 1\n# trailer\nnot a task line\n", "ok.stg")
            .expect("parses");
    assert_eq!(g.len(), 3);
    assert_eq!(g.tasks()[1].cost, 4);
    assert_eq!(g.tasks()[2].preds, vec![Edge { from: 1, volume: 0 }]);
}

#[test]
fn missing_file_is_an_io_error() {
    let err = read_stg("/nonexistent/graph.stg".as_ref()).expect_err("missing");
    assert!(matches!(err, ScheduleError::Io { .. }));
    assert!(err.to_string().contains("/nonexistent/graph.stg"));
}

// ---------------------------------------------------------------------------
// Graph validation
// ---------------------------------------------------------------------------

fn task(name: &str, cost: u64, preds: &[usize]) -> Task {
    Task { name: name.to_owned(), cost, preds: preds.iter().map(|&from| Edge { from, volume: 0 }).collect() }
}

#[test]
fn graph_validation_reports_bad_edges_and_cycles() {
    let err = TaskGraph::new(vec![task("a", 1, &[]), task("b", 1, &[5])]).expect_err("range");
    assert!(matches!(err, ScheduleError::UnknownPredecessor { task: 1, pred: 5, count: 2, .. }));
    let err = TaskGraph::new(vec![task("a", 1, &[]), task("b", 1, &[0, 0])]).expect_err("dup");
    assert!(matches!(err, ScheduleError::DuplicateEdge { task: 1, pred: 0, .. }));
    let err = TaskGraph::new(vec![task("a", 1, &[]), task("b", 1, &[0, 3]), task("c", 1, &[1]), task("d", 1, &[2])])
        .expect_err("cycle");
    match err {
        ScheduleError::Cycle { tasks, names } => {
            assert_eq!(tasks.len(), 4);
            assert_eq!(tasks.first(), tasks.last());
            let mut on_cycle = tasks[..3].to_vec();
            on_cycle.sort_unstable();
            assert_eq!(on_cycle, vec![1, 2, 3]);
            assert_eq!(names.len(), 4);
            let message = ScheduleError::Cycle { tasks: tasks.clone(), names }.to_string();
            assert!(
                message.contains("b -> c -> d -> b")
                    || message.contains("c -> d -> b -> c")
                    || message.contains("d -> b -> c -> d"),
                "{message}"
            );
        }
        other => panic!("expected a cycle, got {other:?}"),
    }
    let err = TaskGraph::new(vec![task("self", 1, &[0])]).expect_err("self loop");
    assert!(matches!(err, ScheduleError::Cycle { ref tasks, .. } if tasks == &[0, 0]));
    let empty = TaskGraph::new(Vec::new()).expect("empty graph");
    assert!(empty.is_empty());
    let s = df_ihs(&empty, 3, &CommModel::none(), Budget::UNLIMITED);
    assert_eq!(s.schedule.length, 0);
    assert!(s.optimal);
    s.schedule.validate(&empty, &CommModel::none()).expect("valid");
}

// ---------------------------------------------------------------------------
// Schedule validation
// ---------------------------------------------------------------------------

#[test]
fn validate_rejects_broken_schedules() {
    let g = graph(&[2, 3, 4], &[(0, 1)]);
    let comm = CommModel { latency: 1, per_scalar: 0 };
    let good = Schedule {
        procs: 2,
        slots: vec![
            Slot { task: 0, proc: 0, start: 0, finish: 2 },
            Slot { task: 1, proc: 0, start: 2, finish: 5 },
            Slot { task: 2, proc: 1, start: 0, finish: 4 },
        ],
        length: 5,
    };
    good.validate(&g, &comm).expect("valid");
    assert_eq!(good.assignment(), vec![vec![0, 1], vec![2]]);

    let mut s = good.clone();
    s.slots[1].proc = 1;
    s.slots[1].start = 4;
    s.slots[1].finish = 7;
    s.length = 7;
    s.validate(&g, &comm).expect("waits for the transfer");
    s.slots[1].start = 2;
    s.slots[1].finish = 5;
    s.length = 5;
    assert!(matches!(s.validate(&g, &comm), Err(ScheduleError::Precedence { from: 0, to: 1, ready: 3, start: 2 })));

    let mut s = good.clone();
    s.slots[2].proc = 0;
    s.slots[2].start = 4;
    s.slots[2].finish = 8;
    s.length = 8;
    assert!(matches!(s.validate(&g, &comm), Err(ScheduleError::Overlap { proc: 0, .. })));

    let mut s = good.clone();
    s.slots[2].finish = 5;
    assert!(matches!(s.validate(&g, &comm), Err(ScheduleError::WrongDuration { task: 2, .. })));

    let mut s = good.clone();
    s.slots[2].task = 0;
    assert!(matches!(s.validate(&g, &comm), Err(ScheduleError::BadSlotTask { slot: 2, .. })));

    let mut s = good.clone();
    s.slots.pop();
    assert!(matches!(s.validate(&g, &comm), Err(ScheduleError::SlotCount { slots: 2, tasks: 3 })));

    let mut s = good.clone();
    s.slots[2].proc = 2;
    assert!(matches!(s.validate(&g, &comm), Err(ScheduleError::ProcessorOutOfRange { task: 2, proc: 2, procs: 2 })));

    let mut s = good.clone();
    s.length = 6;
    assert!(matches!(s.validate(&g, &comm), Err(ScheduleError::WrongLength { claimed: 6, actual: 5 })));
}

#[test]
fn zero_processors_count_as_one() {
    let g = graph(&[2, 3, 4], &[(0, 1)]);
    let s = cp_misf(&g, 0, &CommModel::none());
    assert_eq!(s.procs, 1);
    assert_eq!(s.length, 9);
    s.validate(&g, &CommModel::none()).expect("valid");
    let r = df_ihs(&g, 0, &CommModel::none(), Budget::UNLIMITED);
    r.schedule.validate(&g, &CommModel::none()).expect("valid");
    assert_eq!(r.schedule.length, 9);
    assert!(r.optimal);
}

#[test]
fn bounds_on_a_small_graph() {
    // 0 -> 1 -> 2 and an independent task 3.
    let g = graph(&[3, 4, 5, 6], &[(0, 1), (1, 2)]);
    assert_eq!(levels(&g), vec![12, 9, 5, 6]);
    assert_eq!(earliest_starts(&g), vec![0, 3, 7, 0]);
    assert_eq!(critical_path(&g), 12);
    assert_eq!(simple_lower_bound(&g, 2), 12);
    assert_eq!(simple_lower_bound(&g, 1), 18);
    // Three independent tasks of 5 on 2 processors: work bound 8, but two of
    // them must share a processor: 10. The density bound sees the interval
    // [0, T] only, so it stays at the work bound, which is still valid.
    let g = graph(&[5, 5, 5], &[]);
    assert_eq!(density_lower_bound(&g, 2), 8);
    let best = df_ihs(&g, 2, &CommModel::none(), Budget::UNLIMITED);
    best.schedule.validate(&g, &CommModel::none()).expect("valid");
    assert_eq!(best.schedule.length, 10);
    assert_eq!(brute_force(&g, 2, &CommModel::none()), 10);
}

#[test]
fn density_bound_beats_the_simple_bound_where_work_is_forced_early() {
    // A chain 0 -> 1 (lengths 10, 10) and four tasks of 5 that must run
    // within the window of the chain's head: 0 -> {2,3,4,5} -> 6 with 6 of
    // cost 10. Work 50 / 3 = 17 and CP = 25, but tasks 2..=5 (20 units) must
    // run in [10, 15] next to task 1: 3 processors cannot do that.
    let g = graph(&[10, 10, 5, 5, 5, 5, 10], &[(0, 1), (0, 2), (0, 3), (0, 4), (0, 5), (2, 6), (3, 6), (4, 6), (5, 6)]);
    let simple = simple_lower_bound(&g, 3);
    let density = density_lower_bound(&g, 3);
    let opt = brute_force(&g, 3, &CommModel::none());
    assert_eq!(simple, 25);
    assert!(density > simple, "density {density} should exceed {simple}");
    assert!(density <= opt);
}

/// A chain of `n` unit tasks, as an STG file would give it.
fn chain(n: usize) -> TaskGraph {
    let edges: Vec<(usize, usize)> = (1..n).map(|i| (i - 1, i)).collect();
    graph(&vec![1; n], &edges)
}

/// Everything after parsing respects the budget: CP/MISF (quadratic in the task count) and the
/// bounds used to run before the timed search, and a 100 000-task chain ran for minutes. The
/// margin is wide on purpose (a loaded machine); the failure it guards against is 100× over.
#[test]
fn the_time_budget_bounds_the_whole_search() {
    let g = chain(60_000);
    let budget = Duration::from_millis(200);
    let started = std::time::Instant::now();
    let result = df_ihs(&g, 4, &CommModel { latency: 3, per_scalar: 1 }, Budget::time(budget));
    assert!(started.elapsed() < 15 * budget, "took {:?} with a {budget:?} budget", started.elapsed());
    result.schedule.validate(&g, &CommModel { latency: 3, per_scalar: 1 }).expect("valid");
    assert_eq!(result.schedule.length, 60_000, "one processor runs the chain without communication");
    assert!(cp_misf_until(&g, 4, &CommModel::none(), Some(std::time::Instant::now())).is_none());
}

/// A search on `m` processors never returns a schedule longer than all tasks on one processor
/// (a legal schedule), whatever the communication costs and the budget; processors beyond the
/// task count change nothing.
#[test]
fn more_processors_never_make_a_schedule_longer_than_one() {
    let mut rng = ChaCha8Rng::seed_from_u64(44);
    for round in 0..60 {
        let g = random_dag(&mut rng, 12, 0.3, round % 2 == 0);
        let comm = CommModel { latency: 1 + round as u64 % 7 * 5, per_scalar: round as u64 % 3 };
        let one = df_ihs(&g, 1, &comm, Budget::UNLIMITED);
        assert!(one.optimal);
        assert_eq!(one.schedule.length, g.total_work());
        for m in [2, 3] {
            for budget in [Budget::nodes(1), Budget::nodes(200), Budget::UNLIMITED] {
                let r = df_ihs(&g, m, &comm, budget);
                r.schedule.validate(&g, &comm).expect("valid");
                assert!(
                    r.schedule.length <= one.schedule.length,
                    "m = {m}: {} > {}",
                    r.schedule.length,
                    one.schedule.length
                );
            }
        }
        let wide = df_ihs(&g, 1000, &comm, Budget::UNLIMITED);
        assert_eq!(wide.schedule.length, df_ihs(&g, g.len(), &comm, Budget::UNLIMITED).schedule.length);
        assert_eq!(wide.schedule.procs, g.len());
    }
}
