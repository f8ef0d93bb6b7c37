//! The executor on hand-built task tables: results, every wait policy, the graph proof and the
//! schedule checks rejecting what would race or deadlock, worker panics, shutdown, the
//! deadline monitor, the cost model and the calibration file. (The generated graphs are
//! tested bit for bit against the fused kernels in the workspace's `tests/executor.rs`.)
//! Owns only these tests and their toy task tables.

use std::time::Duration;

use arcgen_controller::executor::{
    CALIBRATION_FORMAT, Calibration, CalibrationError, Config, CopyCosts, DeadlineMonitor, Executor, ExecutorError,
    FalseSharing, LatencyStats, MAX_TIME_NS, MAX_TIMED_CORES, Pin, Prediction, TaskIo, Wait, WorkerPrediction,
    false_sharing, predicted_breakdown, predicted_breakdown_at, predicted_breakdown_with, predicted_cycle, task_io,
};
use arcgen_controller::law::{InputBlock, LawInput, LawOutput};
use arcgen_controller::schedule::{CommModel, Edge, Schedule, Slot, Task, TaskGraph};
use arcgen_controller::taskgraph::{GeneratedGraph, IoRun, StraightLine, TaskArena, TaskSpec, Update, load, store};

// A one-joint law: inputs are slots 0..27 (q at 0, q̇ at 1), outputs 27..38 (τ, then ȧ),
// hand-over slots from 38.
fn double_q(a: TaskArena<'_>, _: Update<'_, '_>) {
    let a = a.slots();
    store(&a[38], 2.0 * load(&a[0]));
}
fn tau(a: TaskArena<'_>, _: Update<'_, '_>) {
    let a = a.slots();
    store(&a[27], load(&a[38]) + 1.0);
}
fn adot(a: TaskArena<'_>, _: Update<'_, '_>) {
    let a = a.slots();
    let (h, qd) = (load(&a[38]), load(&a[1]));
    for i in 0..10 {
        store(&a[28 + i], h * qd + i as f64);
    }
}
fn boom(a: TaskArena<'_>, _: Update<'_, '_>) {
    let a = a.slots();
    let qd = load(&a[1]);
    if qd > 100.0 {
        panic!("boom at q̇ = {qd}");
    }
    store(&a[39], qd.sin());
}
fn tau_twice(a: TaskArena<'_>, _: Update<'_, '_>) {
    let a = a.slots();
    store(&a[27], load(&a[38]) + 1.0);
    store(&a[38], 0.0);
}
fn tau_from_boom(a: TaskArena<'_>, _: Update<'_, '_>) {
    let a = a.slots();
    store(&a[27], load(&a[38]) + load(&a[39]));
}
fn double_lambda(a: TaskArena<'_>, _: Update<'_, '_>) {
    let a = a.slots();
    store(&a[39], 2.0 * load(&a[5]));
}
fn writes_q(a: TaskArena<'_>, _: Update<'_, '_>) {
    let a = a.slots();
    store(&a[0], 1.0);
    store(&a[27], 1.0);
}

/// The one-joint law's inputs and outputs in law order, one run per block.
const IO: &[IoRun] = &[
    IoRun::new(0, 0, 1),
    IoRun::new(1, 1, 1),
    IoRun::new(2, 2, 1),
    IoRun::new(3, 3, 1),
    IoRun::new(4, 4, 1),
    IoRun::new(5, 5, 1),
    IoRun::new(6, 6, 1),
    IoRun::new(7, 7, 10),
    IoRun::new(17, 17, 10),
    IoRun::new(27, 27, 1),
    IoRun::new(28, 28, 10),
];

const fn spec(name: &'static str, preds: &'static [(u32, u32)], run: fn(TaskArena<'_>, Update<'_, '_>)) -> TaskSpec {
    TaskSpec { name, cost: 10, preds, run, updates: &[] }
}

const fn toy(tasks: &'static [TaskSpec], constant_outputs: &'static [(u32, f64)]) -> GeneratedGraph {
    toy_io(tasks, constant_outputs, IO)
}

const fn toy_io(
    tasks: &'static [TaskSpec],
    constant_outputs: &'static [(u32, f64)],
    io: &'static [IoRun],
) -> GeneratedGraph {
    GeneratedGraph {
        robot: "toy",
        preset: "test",
        grain_tasks: 10,
        op_critical_path: 0,
        dof: 1,
        arena_len: 40,
        io,
        tasks,
        constant_outputs,
        io_code: None,
        // SAFETY: each task reads and writes the same slots on every run (one that panics
        // stops early), atomically.
        straight_line: unsafe { StraightLine::new() },
    }
}

static GOOD: GeneratedGraph = toy(
    &[
        spec("double_q", &[], double_q),
        spec("tau", &[(0, 1)], tau),
        spec("adot", &[(0, 1)], adot),
        spec("boom", &[], boom),
    ],
    &[],
);

/// A schedule with the given per-processor lists (times are the list positions).
fn schedule(lists: &[&[usize]]) -> Schedule {
    let slots: Vec<Slot> = lists
        .iter()
        .enumerate()
        .flat_map(|(proc, list)| {
            list.iter().enumerate().map(move |(i, &task)| Slot { task, proc, start: i as u64, finish: i as u64 + 1 })
        })
        .collect();
    let length = slots.iter().map(|s| s.finish).max().unwrap_or(0);
    Schedule { procs: lists.len(), slots, length }
}

fn input(q: f64, qd: f64) -> LawInput {
    let mut i = LawInput::zeros(1);
    i.get_mut(InputBlock::Q)[0] = q;
    i.get_mut(InputBlock::Qd)[0] = qd;
    i
}

fn expected(q: f64, qd: f64) -> Vec<f64> {
    let h = 2.0 * q;
    std::iter::once(h + 1.0).chain((0..10).map(|i| h * qd + i as f64)).collect()
}

fn config(wait: Wait) -> Config {
    Config { wait, pin: Pin::Helpers, deadline: None }
}

#[test]
fn every_wait_policy_and_layout_gives_the_serial_result() {
    let layouts: [&[&[usize]]; 5] =
        [&[&[0, 1, 2, 3]], &[&[0, 1], &[2, 3]], &[&[3, 2], &[0, 1]], &[&[0], &[1], &[2, 3]], &[&[0, 2], &[3], &[1]]];
    for wait in [Wait::Spin, Wait::SpinThenYield { spins: 64 }, Wait::SpinThenPark { spins: 64 }] {
        for lists in layouts {
            let mut ex = Executor::new(&GOOD, &schedule(lists), config(wait)).unwrap();
            assert_eq!(ex.threads(), lists.len());
            let mut out = LawOutput::zeros(1);
            for c in 0..300 {
                let (q, qd) = (c as f64 * 0.25 - 3.0, (c % 7) as f64);
                ex.step(&input(q, qd), &mut out).unwrap();
                assert_eq!(out.as_slice(), expected(q, qd), "{wait:?} {lists:?} cycle {c}");
            }
            assert_eq!(ex.cycles(), 300);
        }
    }
}

#[test]
fn parked_helpers_wake_up_and_drop_joins_them() {
    let mut ex = Executor::new(&GOOD, &schedule(&[&[0, 1], &[2, 3]]), config(Wait::SpinThenPark { spins: 8 })).unwrap();
    let mut out = LawOutput::zeros(1);
    for c in 0..20 {
        // Long enough for the helper to spin out and park between cycles.
        std::thread::sleep(Duration::from_millis(2));
        ex.step(&input(c as f64, 1.5), &mut out).unwrap();
        assert_eq!(out.as_slice(), expected(c as f64, 1.5));
    }
    std::thread::sleep(Duration::from_millis(2));
    drop(ex);
}

#[test]
fn idle_processors_get_no_thread_and_pinning_is_reported() {
    let ex = Executor::new(&GOOD, &schedule(&[&[0, 1, 2], &[], &[3]]), config(Wait::default())).unwrap();
    assert_eq!((ex.procs(), ex.threads()), (3, 2));
    assert_eq!(ex.pinned().len(), 3);
    assert_eq!(ex.pinned()[0], None, "Pin::Helpers leaves the calling thread alone");
    assert_eq!(ex.pinned()[1], None, "processor 1 has no thread");
    // boom (3) is independent; double_q feeds tau and adot on the same worker: no hand-off.
    assert_eq!(ex.handoffs(), 0);
    let ex = Executor::new(&GOOD, &schedule(&[&[0], &[1, 2, 3]]), config(Wait::default())).unwrap();
    // tau waits for double_q; adot's wait is implied by tau's.
    assert_eq!(ex.handoffs(), 1);
}

#[test]
fn constant_outputs_are_written_by_step() {
    static CONST: GeneratedGraph = toy(
        &[spec("double_q", &[], double_q), spec("tau", &[(0, 1)], tau)],
        &[(28, 0.0), (29, 1.0), (30, 2.0), (31, 3.0), (32, 4.0), (33, 5.0), (34, 6.0), (35, 7.0), (36, 8.0), (37, 9.0)],
    );
    let mut ex = Executor::new(&CONST, &schedule(&[&[0], &[1]]), config(Wait::default())).unwrap();
    let mut out = LawOutput::zeros(1);
    ex.step(&input(2.0, 0.0), &mut out).unwrap();
    assert_eq!(out.as_slice(), expected(2.0, 0.0));
}

fn panics_then_stays_failed(lists: &[&[usize]], worker: usize, wait: Wait) {
    let mut ex = Executor::new(&GOOD, &schedule(lists), config(wait)).unwrap();
    let mut out = LawOutput::zeros(1);
    for _ in 0..10 {
        ex.step(&input(1.0, 2.0), &mut out).unwrap();
    }
    let err = ex.step(&input(1.0, 500.0), &mut out).unwrap_err();
    let ExecutorError::WorkerPanicked { worker: w, task, name, message } = &err else {
        panic!("expected WorkerPanicked, got {err}");
    };
    assert_eq!((*w, *task, *name), (worker, 3, "boom"), "{err}");
    assert!(message.contains("boom at q̇ = 500"), "{message}");
    assert!(err.to_string().contains("build a new executor"), "{err}");
    let again = ex.step(&input(1.0, 2.0), &mut out).unwrap_err();
    assert!(matches!(again, ExecutorError::WorkerPanicked { task: 3, .. }), "{again}");
    drop(ex);
}

#[test]
fn a_panicking_helper_fails_the_step_and_every_later_one() {
    // boom last on the helper, and boom first with dependants waiting on the helper.
    panics_then_stays_failed(&[&[0, 1], &[2, 3]], 1, Wait::SpinThenYield { spins: 64 });
    panics_then_stays_failed(&[&[0, 1], &[3, 2]], 1, Wait::Spin);
    panics_then_stays_failed(&[&[0], &[3, 1, 2]], 1, Wait::SpinThenPark { spins: 64 });
}

/// Once a task has panicked, the resident estimates are neither read nor written: a helper
/// may still be inside a task that uses the arena (as plain memory), until the drop joins it.
#[test]
fn a_failed_executor_keeps_its_hands_off_the_resident_estimates() {
    use arcgen_controller::control::{Adaptation, Remedy, Tick};
    for lists in [&[&[0, 1][..], &[2, 3]][..], &[&[3, 0, 1], &[2]]] {
        let rule = Adaptation::new(Remedy::None, 10).unwrap();
        let mut ex = Executor::with_estimates(&GOOD, &schedule(lists), config(Wait::Spin), rule, &[0.5; 10]).unwrap();
        let mut out = LawOutput::zeros(1);
        let tick = Tick { dt: 1e-3, integrate: true, adapt: true };
        ex.step_adapting(&input(1.0, 2.0), tick, &mut out).unwrap();
        assert_eq!(ex.estimates().unwrap().len(), 10);
        ex.set_estimates(&[0.25; 10]).unwrap();
        assert!(ex.step_adapting(&input(1.0, 500.0), tick, &mut out).is_err());
        let read = ex.estimates().unwrap_err();
        assert!(matches!(read, ExecutorError::WorkerPanicked { task: 3, .. }), "{lists:?}: {read}");
        let write = ex.set_estimates(&[0.25; 10]).unwrap_err();
        assert!(matches!(write, ExecutorError::WorkerPanicked { task: 3, .. }), "{lists:?}: {write}");
    }
}

#[test]
fn a_panicking_task_on_the_calling_thread_fails_the_step() {
    panics_then_stays_failed(&[&[3, 0, 1], &[2]], 0, Wait::SpinThenYield { spins: 64 });
    panics_then_stays_failed(&[&[3, 0], &[1], &[2]], 0, Wait::SpinThenPark { spins: 64 });
}

fn build_err(graph: &'static GeneratedGraph, lists: &[&[usize]]) -> String {
    match Executor::new(graph, &schedule(lists), Config::default()) {
        Ok(_) => panic!("{}: accepted", graph.robot),
        Err(e) => e.to_string(),
    }
}

#[test]
fn racy_graphs_are_rejected_at_construction() {
    static TWO_WRITERS: GeneratedGraph = toy(
        &[spec("double_q", &[], double_q), spec("tau_twice", &[(0, 1)], tau_twice), spec("adot", &[(0, 1)], adot)],
        &[],
    );
    let e = build_err(&TWO_WRITERS, &[&[0, 1, 2]]);
    assert!(e.contains("slot 38 is written by task 0 `double_q` and by task 1 `tau_twice`"), "{e}");

    static UNORDERED: GeneratedGraph = toy(
        &[
            spec("double_q", &[], double_q),
            spec("boom", &[], boom),
            spec("tau_from_boom", &[(0, 1)], tau_from_boom),
            spec("adot", &[(0, 1)], adot),
        ],
        &[],
    );
    let e = build_err(&UNORDERED, &[&[0, 1, 2, 3]]);
    assert!(e.contains("task 2 `tau_from_boom` reads a value that none of its predecessors writes"), "{e}");

    static WRITES_INPUT: GeneratedGraph = toy(&[spec("writes_q", &[], writes_q), spec("adot", &[], adot)], &[]);
    let e = build_err(&WRITES_INPUT, &[&[0, 1]]);
    assert!(e.contains("task 0 `writes_q` writes slot 0, which holds an input"), "{e}");

    static NO_ADOT: GeneratedGraph = toy(&[spec("double_q", &[], double_q), spec("tau", &[(0, 1)], tau)], &[]);
    let e = build_err(&NO_ADOT, &[&[0, 1]]);
    assert!(e.contains("output 1 (arena slot 28) is written by no task"), "{e}");

    static BACKWARDS: GeneratedGraph = toy(&[spec("tau", &[(1, 1)], tau), spec("double_q", &[], double_q)], &[]);
    let e = build_err(&BACKWARDS, &[&[1, 0]]);
    assert!(e.contains("task 0 `tau` has predecessor 1, which does not come before it"), "{e}");

    static PANICS_IN_CHECK: GeneratedGraph = toy(&[spec("always", &[], |_, _| panic!("always panics"))], &[]);
    let e = build_err(&PANICS_IN_CHECK, &[&[0]]);
    assert!(e.contains("task 0 `always` panicked while the executor checked") && e.contains("always panics"), "{e}");
}

#[test]
fn bad_io_maps_are_rejected_at_construction() {
    const TASKS: &[TaskSpec] =
        &[spec("double_q", &[], double_q), spec("tau", &[(0, 1)], tau), spec("adot", &[(0, 1)], adot)];
    const fn with(io: &'static [IoRun]) -> GeneratedGraph {
        toy_io(TASKS, &[], io)
    }
    static CROSSES: GeneratedGraph = with(&[IoRun::new(0, 0, 7), IoRun::new(7, 7, 20), IoRun::new(27, 27, 11)]);
    let e = build_err(&CROSSES, &[&[0, 1, 2]]);
    assert!(
        e.contains("the arena's input/output map is wrong: run 0 (entries 0..7) crosses the block boundary at entry 1"),
        "{e}"
    );
    static GAP: GeneratedGraph = with(&[IoRun::new(0, 0, 1), IoRun::new(2, 2, 1)]);
    let e = build_err(&GAP, &[&[0, 1, 2]]);
    assert!(e.contains("run 1 covers entries 2..3, but the next entry to place is 1"), "{e}");
    static SHORT: GeneratedGraph = with(IO.split_at(10).0);
    let e = build_err(&SHORT, &[&[0, 1, 2]]);
    assert!(e.contains("the runs place entries 0..28, but the 1-joint law has 38"), "{e}");
    static OVERLAP: GeneratedGraph = with(&[IoRun::new(0, 0, 1), IoRun::new(1, 0, 1)]);
    let e = build_err(&OVERLAP, &[&[0, 1, 2]]);
    assert!(e.contains("run 1 takes slot 0, which an earlier run takes"), "{e}");
    static PAST: GeneratedGraph = with(&[IoRun::new(0, 39, 1), IoRun::new(1, 40, 1)]);
    let e = build_err(&PAST, &[&[0, 1, 2]]);
    assert!(e.contains("run 1 takes slots 40..41, past the arena's 40 slots"), "{e}");
    // A link's estimates in two runs: the estimate update reads them as ten consecutive slots.
    static SPLIT_ESTIMATES: GeneratedGraph = with(&[
        IoRun::new(0, 0, 1),
        IoRun::new(1, 1, 1),
        IoRun::new(2, 2, 1),
        IoRun::new(3, 3, 1),
        IoRun::new(4, 4, 1),
        IoRun::new(5, 5, 1),
        IoRun::new(6, 6, 1),
        IoRun::new(7, 7, 10),
        IoRun::new(17, 17, 5),
        IoRun::new(22, 23, 5),
        IoRun::new(27, 39, 1),
        IoRun::new(28, 28, 10),
    ]);
    let e = build_err(&SPLIT_ESTIMATES, &[&[0, 1, 2]]);
    assert!(e.contains("link 1's â (entries 17..27) is not in one run"), "{e}");
    assert_eq!(IoRun::new(3, 4, 5).law_range(), 3..8);
    assert_eq!(IoRun::new(3, 4, 5).slots(), 4..9);
}

/// The check finds both kinds of false sharing in a table laid out in law order (inputs, then
/// outputs, then hand-overs), and none when one thread runs everything.
#[test]
fn false_sharing_finds_blocks_two_threads_write_or_one_pulls_for_nothing() {
    static HELD: GeneratedGraph = toy(
        &[
            spec("double_q", &[], double_q),
            spec("tau", &[(0, 1)], tau),
            spec("adot", &[(0, 1)], adot),
            spec("double_lambda", &[], double_lambda),
        ],
        &[],
    );
    let share = |lists: &[&[usize]], resident| false_sharing(&HELD, &schedule(lists), resident).unwrap();
    assert_eq!(share(&[&[0, 1, 2, 3]], false), []);
    // τ (slot 27, block 1) and ȧ (28..38, blocks 1 and 2) are written by different threads.
    let split = [
        FalseSharing { block: 1, writer: 0, other: 1, both_write: true },
        FalseSharing { block: 2, writer: 0, other: 1, both_write: true },
    ];
    assert_eq!(share(&[&[0, 1], &[2, 3]], false), split);
    // The helper reads only `Λ` (slot 5), a held value in the block where the caller writes
    // the state every cycle; its own store (slot 39) lands in block 2, beside ȧ and the
    // hand-over of `double_q`.
    let held = [
        FalseSharing { block: 0, writer: 0, other: 1, both_write: false },
        FalseSharing { block: 2, writer: 0, other: 1, both_write: true },
    ];
    assert_eq!(share(&[&[0, 1, 2], &[3]], false), held);
    // Resident: the caller no longer writes `â` (block 1) and gathers only τ.
    assert_eq!(share(&[&[0, 1, 2], &[3]], true), held);
    let e = false_sharing(&HELD, &schedule(&[&[0, 1, 2]]), false).unwrap_err().to_string();
    assert!(e.contains("the schedule places 3 tasks but the graph `toy`/`test` has 4"), "{e}");
}

#[test]
fn bad_schedules_are_rejected_at_construction() {
    let e = build_err(&GOOD, &[&[0, 1, 2]]);
    assert!(e.contains("the schedule places 3 tasks but the graph `toy`/`test` has 4"), "{e}");
    let e = build_err(&GOOD, &[&[0, 1, 2, 2]]);
    assert!(e.contains("schedule slot 3 names task 2, which is out of range or already placed"), "{e}");
    let e = build_err(&GOOD, &[&[0, 1, 2, 9]]);
    assert!(e.contains("names task 9"), "{e}");
    let e = build_err(&GOOD, &[&[1, 0, 2, 3]]);
    assert!(
        e.contains("processor 0 is stuck at task 1 `tau`, which needs task 0 `double_q`, but processor 0 runs that only after task 1 `tau`"),
        "{e}"
    );
    let mut s = schedule(&[&[0, 1], &[2, 3]]);
    s.slots[3].proc = 5;
    let e = Executor::new(&GOOD, &s, Config::default()).unwrap_err().to_string();
    assert!(e.contains("task 3 is placed on processor 5, but the schedule has only 2"), "{e}");
    let empty = Schedule { procs: 0, slots: vec![], length: 0 };
    let e = Executor::new(&GOOD, &empty, Config::default()).unwrap_err().to_string();
    assert!(e.contains("0 processors"), "{e}");
}

#[test]
fn step_rejects_buffers_of_another_robot() {
    let mut ex = Executor::new(&GOOD, &schedule(&[&[0, 1, 2, 3]]), Config::default()).unwrap();
    let e = ex.step(&LawInput::zeros(2), &mut LawOutput::zeros(1)).unwrap_err().to_string();
    assert!(e.contains("robot `toy` has 1 joints, but the input of `step` is laid out for 2"), "{e}");
    let e = ex.step(&LawInput::zeros(1), &mut LawOutput::zeros(3)).unwrap_err().to_string();
    assert!(e.contains("the output of `step` is laid out for 3"), "{e}");
}

#[test]
fn the_deadline_monitor_counts_and_keeps_recent_misses() {
    let lists: &[&[usize]] = &[&[0, 1], &[2, 3]];
    let cfg = |deadline| Config { deadline: Some(deadline), ..Config::default() };
    let mut out = LawOutput::zeros(1);
    let mut all_miss = Executor::new(&GOOD, &schedule(lists), cfg(Duration::ZERO)).unwrap();
    let mut none_miss = Executor::new(&GOOD, &schedule(lists), cfg(Duration::from_secs(3600))).unwrap();
    for _ in 0..40 {
        all_miss.step(&input(1.0, 1.0), &mut out).unwrap();
        none_miss.step(&input(1.0, 1.0), &mut out).unwrap();
    }
    let m = all_miss.deadline().unwrap();
    assert_eq!((m.cycles(), m.missed()), (40, 40));
    let recent: Vec<u64> = m.recent_misses().iter().map(|x| x.cycle).collect();
    assert_eq!(recent, (25..=40).collect::<Vec<_>>());
    assert!(m.to_string().starts_with("40 of 40 cycles exceeded 0ns (100.000 %)"), "{m}");
    let m = none_miss.deadline().unwrap();
    assert_eq!((m.missed(), m.recent_misses().len()), (0, 0));
    assert!(Executor::new(&GOOD, &schedule(lists), Config::default()).unwrap().deadline().is_none());

    let mut d = DeadlineMonitor::new(Duration::from_millis(1));
    d.record(1, Duration::from_micros(900));
    d.record(2, Duration::from_micros(1100));
    assert_eq!((d.cycles(), d.missed(), d.worst()), (2, 1, Duration::from_micros(1100)));
    assert_eq!(d.to_string(), "1 of 2 cycles exceeded 1ms (50.000 %), worst 1.1ms; last: cycle 2 (1.1ms)");
}

#[test]
fn latency_stats_use_nearest_rank_percentiles() {
    let mut v: Vec<u64> = (1..=1000).rev().collect();
    let s = LatencyStats::from_ns(&mut v).unwrap();
    assert_eq!(
        (s.cycles, s.median_ns, s.p99_ns, s.p999_ns, s.max_ns, s.mean_ns),
        (1000, 500.0, 990.0, 999.0, 1000.0, 500.5)
    );
    assert!(LatencyStats::from_ns(&mut []).is_none());
    let mut calls = 0;
    let mut monitor = DeadlineMonitor::new(Duration::ZERO);
    let s = LatencyStats::measure(5, 10, Some(&mut monitor), |_| {
        calls += 1;
        Ok::<(), ()>(())
    })
    .unwrap();
    assert_eq!((calls, s.cycles, monitor.cycles()), (15, 10, 10));
    assert_eq!(LatencyStats::measure(0, 10, None, |i| if i == 3 { Err(i) } else { Ok(()) }), Err(3));
    // A prepared sample runs `prepare(i)` right before every cycle `i`, the warm-up's too, and
    // keeps one sample per timed cycle.
    let events = std::cell::RefCell::new(Vec::new());
    let mut samples = Vec::new();
    LatencyStats::sample_prepared(
        2,
        3,
        None,
        &mut samples,
        |i| events.borrow_mut().push(("prepare", i)),
        |i| {
            events.borrow_mut().push(("cycle", i));
            Ok::<(), ()>(())
        },
    )
    .unwrap();
    let want: Vec<_> = (0..5).flat_map(|i| [("prepare", i), ("cycle", i)]).collect();
    assert_eq!((events.into_inner(), samples.len()), (want, 3));
}

#[test]
fn the_cost_model_replays_the_orders_with_fork_join_and_hand_offs() {
    let task = |name: &str, cost, preds: &[(usize, u32)]| Task {
        name: name.into(),
        cost,
        preds: preds.iter().map(|&(from, volume)| Edge { from, volume }).collect(),
    };
    // a → b, a → c; c on processor 1.
    let g = TaskGraph::new(vec![task("a", 10, &[]), task("b", 20, &[(0, 2)]), task("c", 5, &[(0, 3)])]).unwrap();
    let comm = CommModel { latency: 100, per_scalar: 10 };
    let s = schedule(&[&[0, 1], &[2]]);
    // c starts at 10 + 100, pulls 3 scalars (30) and ends at 145; the caller sees it at 245;
    // b ends at 30.
    assert_eq!(predicted_cycle(&g, &s, &comm, &[]), Some(245));
    // Where it goes: c's processor starts one hand-off in, waits 10 more for a's flag, and
    // runs 5 + 30; the caller runs 30 and then waits 215 to see c's end.
    let worker = |start, run, wait| WorkerPrediction { start, run, wait };
    let want = Prediction {
        cycle: 245,
        workers: vec![worker(0, 30, 0), worker(100, 35, 10)],
        join: 215,
        inputs: 0,
        outputs: 0,
    };
    assert_eq!(predicted_breakdown(&g, &s, &comm, &[]), Some(want));
    assert_eq!(predicted_cycle(&g, &s, &CommModel::none(), &[]), Some(30));
    assert_eq!(predicted_cycle(&g, &schedule(&[&[0, 1, 2]]), &comm, &[]), Some(35));
    assert_eq!(predicted_cycle(&g, &schedule(&[&[1, 0, 2]]), &comm, &[]), None, "deadlock");
    assert_eq!(predicted_cycle(&g, &schedule(&[&[0, 1]]), &comm, &[]), None, "task 2 missing");
    // With the caller's inputs and outputs: c reads 4 inputs, which the caller first writes
    // into lines c's processor holds (40: a runs 40 to 50, b to 70, the helper starts at 140);
    // c waits for a's flag until 150, pulls them (40 more) and ends at 225; it writes 2
    // outputs, which the caller pulls (20) after seeing c's end at 325.
    let io = [(1, 0), (0, 1), (4, 2)].map(|(inputs, outputs)| TaskIo { inputs, outputs, ..TaskIo::default() });
    assert_eq!(predicted_cycle(&g, &s, &comm, &io), Some(345));
    let want = Prediction {
        cycle: 345,
        workers: vec![worker(40, 30, 0), worker(140, 75, 10)],
        join: 255,
        inputs: 40,
        outputs: 20,
    };
    assert_eq!(predicted_breakdown(&g, &s, &comm, &io), Some(want));
    // On the caller alone, inputs and outputs cost nothing extra.
    assert_eq!(predicted_cycle(&g, &schedule(&[&[0, 1, 2]]), &comm, &io), Some(35));
    // Gains that hold still stay in the helper's cache: of c's 4 inputs, 3 gains cost nothing,
    // to the caller that would write them or to c (a ends at 20, c at 20 + 100 + 40 + 5).
    let held = [io[0], io[1], TaskIo { gains: 3, ..io[2] }];
    assert_eq!(predicted_cycle(&g, &s, &comm, &held), Some(285));
    // A helper core that runs at a third of the speed: c's 5 take 15 (its pulls stay), so c
    // ends at 155 and the caller sees it at 255; a slowdown for the caller scales b and a.
    let slow = predicted_breakdown_at(&g, &s, &comm, &[], &[1.0, 3.0]).unwrap();
    assert_eq!((slow.cycle, slow.workers[1].run), (255, 45));
    let caller_slow = predicted_breakdown_at(&g, &s, &comm, &[], &[2.0]).unwrap();
    assert_eq!((caller_slow.cycle, caller_slow.workers[0].run, caller_slow.workers[1].wait), (255, 60, 20));
    assert_eq!(predicted_breakdown_at(&g, &s, &comm, &[], &[]), predicted_breakdown(&g, &s, &comm, &[]));
    // The caller's copies at their own cost: writing c's 4 inputs at 2 a scalar (8: the caller
    // starts at 8, the helper at 108, a's flag seen at 118; c pulls its inputs and a's 3
    // scalars at the hand-off's 10 each and ends at 193), reading its 2 outputs at 3 (6,
    // after seeing c's end at 293).
    let copies = CopyCosts { scatter: 2, gather: 3, scatter_first: 2, gather_first: 3 };
    let cheap = predicted_breakdown_with(&g, &s, &comm, copies, &io, &[]).unwrap();
    assert_eq!((cheap.cycle, cheap.inputs, cheap.outputs, cheap.workers[1].start), (299, 8, 6, 108));
    // Each helper's first scalar a whole line: 20 + 3 · 2 in (the helper starts at 126, sees
    // a's flag at 136 and ends at 211), 30 + 3 out after seeing c's end at 311.
    let lines = CopyCosts { scatter_first: 20, gather_first: 30, ..copies };
    let lined = predicted_breakdown_with(&g, &s, &comm, lines, &io, &[]).unwrap();
    assert_eq!((lined.cycle, lined.inputs, lined.outputs, lined.workers[1].start), (344, 26, 33, 126));
    // Nothing crosses: no copy is charged, not even a first scalar.
    let alone = predicted_breakdown_with(&g, &schedule(&[&[0, 1, 2]]), &comm, lines, &io, &[]).unwrap();
    assert_eq!((alone.cycle, alone.inputs, alone.outputs), (35, 0, 0));
    let same = predicted_breakdown_with(&g, &s, &comm, CopyCosts::same_as(&comm), &io, &[]);
    assert_eq!(same, predicted_breakdown(&g, &s, &comm, &io));
}

#[test]
fn a_profile_accounts_for_every_worker_inside_the_cycle() {
    let mut ex = Executor::new(&GOOD, &schedule(&[&[0, 1], &[2, 3]]), config(Wait::Spin)).unwrap();
    let mut out = LawOutput::zeros(1);
    ex.step(&input(0.5, 0.25), &mut out).unwrap();
    assert_eq!(ex.profile(), None, "not profiling");
    ex.set_profiling(true);
    assert_eq!(ex.profile(), None, "no profiled cycle yet");
    let cycles = 300;
    for c in 0..cycles {
        let (q, qd) = (0.01 * c as f64, 0.5 - 0.003 * c as f64);
        ex.step(&input(q, qd), &mut out).unwrap();
        assert_eq!(out.as_slice(), expected(q, qd).as_slice(), "profiling changes no result");
    }
    let p = ex.profile().unwrap();
    assert_eq!(p.cycles, cycles);
    // The helper's `adot` waits for the caller's `double_q`; nothing else waits.
    assert_eq!(p.workers.iter().map(|w| (w.worker, w.tasks, w.waits)).collect::<Vec<_>>(), [(0, 2, 0), (1, 2, 1)]);
    assert_eq!(p.workers[0].wait_ns, 0.0, "a worker that never waits has no wait: {p:?}");
    assert!(p.workers.iter().all(|w| w.run_ns > 0.0), "{p:?}");
    assert_eq!(p.workers[0].start_ns, 0.0);
    // The caller's parts are disjoint stretches of its cycle; a helper's run between the
    // caller's publication and the caller seeing it finish.
    let slack = 1e-9 * p.cycle_ns;
    let caller = p.scatter_ns + p.workers[0].run_ns + p.workers[0].wait_ns + p.join_ns + p.gather_ns;
    assert!(caller <= p.cycle_ns + slack, "{p:?}");
    let helper = p.workers[1].start_ns + p.workers[1].run_ns + p.workers[1].wait_ns;
    assert!(helper <= p.cycle_ns - p.scatter_ns - p.gather_ns + slack, "{p:?}");
    // Off, then on again: from zero.
    ex.set_profiling(false);
    ex.step(&input(0.5, 0.25), &mut out).unwrap();
    assert_eq!(ex.profile(), None);
    ex.set_profiling(true);
    ex.step(&input(0.5, 0.25), &mut out).unwrap();
    assert_eq!(ex.profile().map(|p| p.cycles), Some(1));
}

#[test]
fn task_io_counts_what_each_task_reads_from_and_writes_for_the_caller() {
    let io = task_io(&GOOD).unwrap();
    // The third task writes all ten `ȧ` (and reads no estimate): with resident estimates it
    // gives the caller nothing.
    let want = [(1, 0, 0), (0, 1, 0), (1, 10, 10), (1, 0, 0)].map(|(inputs, outputs, rates)| TaskIo {
        inputs,
        outputs,
        estimates: 0,
        gains: 0,
        rates,
    });
    assert_eq!(io, want);
    assert_eq!(io[2].resident(), TaskIo { inputs: 1, outputs: 0, estimates: 0, gains: 0, rates: 0 });
}

#[test]
fn calibrations_round_trip_and_are_checked_against_the_graph() {
    let mut cal = Calibration::measure(&[&GOOD], &input(0.5, 0.5), |i, o| GOOD.run_serial(&mut GOOD.new_arena(), i, o));
    assert_eq!((cal.format.as_str(), cal.robot.as_str()), (CALIBRATION_FORMAT, "toy"));
    assert_eq!(cal.presets[0].tasks.len(), 4);
    assert!(cal.handoff.latency_ns > 0.0 && cal.handoff.round_trips.len() == 5, "{:?}", cal.handoff);
    let costs = cal.task_costs_ps(&GOOD).unwrap();
    assert_eq!(costs.len(), 4);
    let comm = cal.comm_model_ps();
    assert_eq!(comm.latency, (cal.handoff.latency_ns * 1000.0).round() as u64);
    // The caller's copies are measured apart; a file without them charges the hand-off's cost.
    let h = &cal.handoff;
    let copies = [h.copy_in_ns, h.copy_out_ns, h.copy_in_first_ns, h.copy_out_first_ns].map(Option::unwrap);
    assert!(copies.iter().all(|c| c.is_finite() && *c >= 0.0), "{h:?}");
    let [scatter, gather, scatter_first, gather_first] = copies.map(|ns| (ns * 1000.0).round() as u64);
    assert_eq!(cal.copy_costs_ps(), CopyCosts { scatter, gather, scatter_first, gather_first });
    let mut old = cal.clone();
    (old.handoff.copy_in_ns, old.handoff.copy_out_ns) = (None, None);
    (old.handoff.copy_in_first_ns, old.handoff.copy_out_first_ns) = (None, None);
    assert_eq!(old.copy_costs_ps(), CopyCosts::same_as(&comm));
    // No task of the toy hosts an update: its resident costs are the plain ones, until one
    // task has a time with the update, which then counts for it alone (scaled alike).
    assert!(cal.presets[0].tasks.iter().all(|t| t.resident_ns.is_none()), "{:?}", cal.presets[0]);
    assert!(cal.presets[0].resident_io_ns.is_some_and(|t| t > 0.0), "{:?}", cal.presets[0]);
    assert_eq!(cal.resident_task_costs_ps(&GOOD).unwrap(), costs);
    let mut hosted = cal.clone();
    let t1 = &mut hosted.presets[0].tasks[1];
    t1.resident_ns = Some(2.0 * t1.median_ns);
    let k = hosted.presets[0].context_factor();
    let want: Vec<u64> = hosted.presets[0]
        .tasks
        .iter()
        .enumerate()
        .map(|(i, t)| (t.median_ns * if i == 1 { 2.0 } else { 1.0 } * k * 1000.0).round() as u64)
        .collect();
    assert_eq!(hosted.resident_task_costs_ps(&GOOD).unwrap(), want);

    let dir = std::env::temp_dir().join(format!("arcgen-executor-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("cal.json");
    cal.write(&path).unwrap();
    assert_eq!(Calibration::read(&path).unwrap(), cal);

    static OTHER: GeneratedGraph = GeneratedGraph {
        robot: "toy",
        preset: "coarse",
        grain_tasks: 10,
        op_critical_path: 0,
        dof: 1,
        arena_len: 40,
        io: IO,
        tasks: &[],
        constant_outputs: &[],
        io_code: None,
        // SAFETY: each task reads and writes the same slots on every run (one that panics
        // stops early), atomically.
        straight_line: unsafe { StraightLine::new() },
    };
    let e = cal.task_costs_ps(&OTHER).unwrap_err().to_string();
    assert!(e.contains("has no preset `coarse` (it has: test)"), "{e}");
    cal.presets[0].tasks[2].name = "renamed".into();
    let e = cal.task_costs_ps(&GOOD).unwrap_err();
    assert!(matches!(e, CalibrationError::Stale { .. }), "{e}");
    assert!(e.to_string().contains("task 2 is `renamed` in the calibration and `adot` in the graph"), "{e}");
    cal.robot = "puma560".into();
    let e = cal.task_costs_ps(&GOOD).unwrap_err().to_string();
    assert!(e.contains("the calibration is for robot `puma560`, not `toy`"), "{e}");

    let good = cal.clone();
    cal.presets[0].io_ns = -1.0;
    cal.write(&path).unwrap();
    let e = Calibration::read(&path).unwrap_err().to_string();
    assert!(e.contains("test: io_ns is -1 ns, not a measured time (positive, finite, at most 1 s)"), "{e}");
    // Impossible times: a task of 10³⁰⁰ ns, or tasks that take no time at all.
    let mut huge = good.clone();
    huge.presets[0].tasks[1].median_ns = 1e300;
    huge.write(&path).unwrap();
    let e = Calibration::read(&path).unwrap_err().to_string();
    assert!(e.contains(&format!("test: task `{}` is 1e300 ns", good.presets[0].tasks[1].name)), "{e}");
    let mut negative = good.clone();
    negative.presets[0].tasks[3].resident_ns = Some(-2.0);
    negative.write(&path).unwrap();
    let e = Calibration::read(&path).unwrap_err().to_string();
    assert!(e.contains(&format!("test: task `{}` resident_ns is -2 ns", good.presets[0].tasks[3].name)), "{e}");
    let mut copies = good.clone();
    copies.handoff.copy_out_ns = Some(-0.5);
    copies.write(&path).unwrap();
    let e = Calibration::read(&path).unwrap_err().to_string();
    assert!(e.contains("handoff.copy_out_ns is -0.5 ns, not a measured time"), "{e}");
    let mut zero = good.clone();
    zero.presets[0].tasks.iter_mut().for_each(|t| t.median_ns = 0.0);
    zero.write(&path).unwrap();
    let e = Calibration::read(&path).unwrap_err().to_string();
    assert!(e.contains("is 0 ns, not a measured time"), "{e}");
    let cal = good;
    std::fs::write(&path, r#"{"format": "arcgen-calibration/0"}"#).unwrap();
    let e = Calibration::read(&path).unwrap_err().to_string();
    assert!(e.contains("not a calibration file"), "{e}");
    let mut v = serde_json::to_value(&cal).unwrap();
    v["format"] = "arcgen-calibration/0".into();
    std::fs::write(&path, v.to_string()).unwrap();
    let e = Calibration::read(&path).unwrap_err().to_string();
    assert!(e.contains("calibration format `arcgen-calibration/0`"), "{e}");
    // The kernel's time; files without one (written before stop 24) still read.
    let k = cal.kernel_ns.expect("measure times the kernel");
    assert!(k > 0.0 && k <= MAX_TIME_NS, "{k}");
    let mut v = serde_json::to_value(&cal).unwrap();
    v.as_object_mut().unwrap().remove("kernel_ns");
    std::fs::write(&path, v.to_string()).unwrap();
    let old = Calibration::read(&path).unwrap();
    assert_eq!(old.kernel_ns, None);
    v["kernel_ns"] = (-1.0).into();
    std::fs::write(&path, v.to_string()).unwrap();
    let e = Calibration::read(&path).unwrap_err().to_string();
    assert!(e.contains("kernel_ns is -1 ns, not a measured time"), "{e}");
    // Each core's kernel time, one per core the executor pins to (none where it cannot pin);
    // files without them (before stop 28) read, and run every worker at worker 0's speed.
    let cores = core_affinity::get_core_ids().map_or(0, |c| c.len().min(MAX_TIMED_CORES));
    assert!(cal.core_kernel_ns.len() == cores || cal.core_kernel_ns.is_empty(), "{:?}", cal.core_kernel_ns);
    assert!(cal.core_kernel_ns.iter().all(|&k| k > 0.0 && k <= MAX_TIME_NS), "{:?}", cal.core_kernel_ns);
    let mut v = serde_json::to_value(&cal).unwrap();
    v.as_object_mut().unwrap().remove("core_kernel_ns");
    std::fs::write(&path, v.to_string()).unwrap();
    let old = Calibration::read(&path).unwrap();
    assert_eq!((old.core_kernel_ns.len(), old.worker_slowdowns(3)), (0, vec![1.0; 3]));
    v["core_kernel_ns"] = vec![100.0, -3.0].into();
    std::fs::write(&path, v.to_string()).unwrap();
    let e = Calibration::read(&path).unwrap_err().to_string();
    assert!(e.contains("core_kernel_ns[1] is -3 ns, not a measured time"), "{e}");
    // Helpers run at their core's speed against worker 0's; the cores come round again as
    // the executor pins them, and worker 0 keeps the calibrated task times.
    let two = Calibration { core_kernel_ns: vec![200.0, 300.0], ..cal.clone() };
    assert_eq!(two.worker_slowdowns(4), [1.0, 1.5, 1.0, 1.5]);
    let e = Calibration::read(dir.join("missing.json")).unwrap_err().to_string();
    assert!(e.contains("missing.json: reading the calibration file failed"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}
