//! Measurements that feed the scheduler: each task's time, the cost of writing the inputs and
//! reading the outputs, and the cross-core hand-off cost (one-scalar ping-pong latency and the
//! per-scalar cost of larger hand-offs between two pinned threads).
//!
//! Owns the measuring loops; it runs tasks on private arenas and starts its own two threads,
//! never an executor's. Times are medians of batches, robust to the odd preemption, but
//! still only as quiet as the machine is (the calibration file records the load average).

use std::hint::black_box;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

use super::Executor;
use super::calibration::{Handoff, RoundTrip};
use super::config::{self, Config, Pin};
use super::runtime::Padded;
use super::stats::median;
use super::wait::{Backoff, Wait};
use crate::control::{Adaptation, Remedy, Tick};
use crate::inertia::PARAMS_PER_LINK;
use crate::law::{LawInput, LawOutput};
use crate::schedule::{CommModel, from_lists};
use crate::taskgraph::{GeneratedGraph, TaskArena, Updater};

/// Batches per median.
const BATCHES: usize = 51;
/// Target duration of one timed batch, nanoseconds (long against the clock's resolution).
const BATCH_NS: f64 = 4_000.0;

/// Median nanoseconds per call of `f`: calls are batched to about 4 µs, 51 batches.
fn median_ns(mut f: impl FnMut()) -> f64 {
    let start = Instant::now();
    let mut calls = 0u64;
    while calls < 100 || start.elapsed().as_nanos() < 200_000 {
        f();
        calls += 1;
    }
    let per_call = start.elapsed().as_nanos() as f64 / calls as f64;
    let reps = ((BATCH_NS / per_call.max(1.0)) as u64).max(1);
    let mut samples: Vec<f64> = (0..BATCHES)
        .map(|_| {
            let t = Instant::now();
            for _ in 0..reps {
                f();
            }
            t.elapsed().as_nanos() as f64 / reps as f64
        })
        .collect();
    median(&mut samples)
}

/// Median time of each task in nanoseconds, in table order. Each task is repeated on an arena
/// that holds the values of a real cycle for `input`, so it computes what it would in a cycle
/// (with warm caches; [`serial_cycle_ns`] is the in-context total to compare with).
pub fn task_times_ns(graph: &GeneratedGraph, input: &LawInput) -> Vec<f64> {
    let mut arena = cycled_arena(graph, input);
    graph.tasks.iter().map(|task| median_ns(|| task.call(black_box(&mut arena)))).collect()
}

/// Median time of each task that hosts estimate updates
/// ([`TaskSpec::updates`](crate::taskgraph::TaskSpec::updates)), run with the plain
/// trapezoid's update as a resident executor runs it; `None` for the other tasks (they run the
/// same either way). In table order, on an arena as [`task_times_ns`]'s.
pub fn resident_task_times_ns(graph: &GeneratedGraph, input: &LawInput) -> Vec<Option<f64>> {
    let mut arena = cycled_arena(graph, input);
    let layout = graph.layout();
    let rule = Adaptation::new(Remedy::None, PARAMS_PER_LINK * layout.n).expect("the plain rule has no vectors");
    let mut rates = vec![0.0; PARAMS_PER_LINK * layout.n];
    let tick = Tick { dt: 1e-3, integrate: true, adapt: true };
    graph
        .tasks
        .iter()
        .map(|task| {
            (!task.updates.is_empty()).then(|| {
                median_ns(|| {
                    let mut updater = Updater::new(&rule, tick, &mut rates);
                    (task.run)(TaskArena::exclusive(black_box(&mut arena)), Some(&mut updater));
                })
            })
        })
        .collect()
}

/// An arena that holds the values of one serial cycle of `graph` on `input`.
fn cycled_arena(graph: &GeneratedGraph, input: &LawInput) -> Box<[AtomicU64]> {
    let mut arena = graph.new_arena();
    graph.run_serial(&mut arena, input, &mut LawOutput::zeros(graph.dof));
    arena
}

/// Untimed calls before `latency_ns`'s samples.
const LATENCY_WARMUP: usize = 200;
/// Calls `latency_ns` times, one by one.
const LATENCY_SAMPLES: usize = 2001;

/// Median latency of one call of `f` in nanoseconds, each call timed alone (as a control loop
/// runs a cycle, once a period, and as `arcgen bench` times its cycles), the clock reads' own
/// median taken off. Unlike [`median_ns`]'s batches, no call overlaps the next one in the
/// pipeline: on this 2-vCPU VM the PUMA 560's kernel takes 185–196 ns a call in batches,
/// 240–250 ns timed alone (270–280 with the clock reads).
fn latency_ns(f: impl FnMut()) -> f64 {
    fn sampled(mut f: impl FnMut()) -> f64 {
        for _ in 0..LATENCY_WARMUP {
            f();
        }
        let mut samples: Vec<f64> = (0..LATENCY_SAMPLES)
            .map(|_| {
                let t = Instant::now();
                f();
                t.elapsed().as_nanos() as f64
            })
            .collect();
        median(&mut samples)
    }
    let clock = sampled(|| black_box(()));
    (sampled(f) - clock).max(0.0)
}

/// Median latency of one cycle of a one-worker [`Executor`] running the task graph in table
/// order (its scatter, every task, its gather), each cycle timed alone (`latency_ns`), in
/// nanoseconds: what [`PresetTimes::context_factor`](super::calibration::PresetTimes::context_factor)
/// scales the isolated task times to. The executor's own steps are in it, and so is what no
/// isolated task sees: the code of the whole list going through the instruction cache (UR5's
/// 65 fine tasks: one worker's cycle 1.5–1.7× the same tasks called in a bare loop).
pub fn serial_cycle_ns(graph: &'static GeneratedGraph, input: &LawInput) -> f64 {
    let tg = graph.task_graph_with(|_| 1).expect("a generated graph is a valid task graph");
    let table_order = from_lists(&tg, &[(0..graph.tasks.len()).collect()], &CommModel::default())
        .expect("table order is a topological order");
    let config = Config { wait: Wait::Spin, pin: Pin::None, deadline: None };
    let mut executor =
        Executor::new(graph, &table_order, config).expect("a generated graph passes the executor's checks");
    let mut out = LawOutput::zeros(graph.dof);
    latency_ns(|| {
        executor.step(black_box(input), &mut out).expect("a one-worker executor of a checked graph runs");
        black_box(&out);
    })
}

/// Median time of one call of a robot's fused `kernel` (`dof` joints) on `input`, in nanoseconds.
pub fn kernel_time_ns(dof: usize, input: &LawInput, mut kernel: impl FnMut(&LawInput, &mut LawOutput)) -> f64 {
    let mut out = LawOutput::zeros(dof);
    median_ns(|| {
        kernel(black_box(input), &mut out);
        black_box(&out);
    })
}

/// Most cores [`core_kernel_times_ns`] times (an executor has at most this many workers).
pub const MAX_TIMED_CORES: usize = 16;

/// Median time of one call of `kernel` (`dof` joints) on `input` on each of the cores an
/// executor pins its workers to (worker 0's first, at most [`MAX_TIMED_CORES`]), one pinned
/// thread after another, in nanoseconds: how fast each core computes now. A VM's vCPUs do
/// not run at one speed (here, one ran the 48-joint kernel in 5.4–6.3 µs for minutes while
/// the other took 3.4 µs, alone or together). Empty where threads cannot be pinned.
pub fn core_kernel_times_ns(
    dof: usize,
    input: &LawInput,
    kernel: &(dyn Fn(&LawInput, &mut LawOutput) + Sync),
) -> Vec<f64> {
    let cores = config::cores();
    let cores = &cores[..cores.len().min(MAX_TIMED_CORES)];
    let mut times = Vec::with_capacity(cores.len());
    for &core in cores {
        let time = std::thread::scope(|s| {
            s.spawn(|| core_affinity::set_for_current(core).then(|| kernel_time_ns(dof, input, kernel)))
                .join()
                .ok()
                .flatten()
        });
        match time {
            Some(t) => times.push(t),
            None => return Vec::new(),
        }
    }
    times
}

/// Median time of writing the inputs into the arena and reading the outputs back, the part
/// of a cycle that no task accounts for, in nanoseconds.
pub fn io_time_ns(graph: &GeneratedGraph, input: &LawInput) -> f64 {
    copies_ns(graph, input, false, GeneratedGraph::gather)
}

/// As [`io_time_ns`] for an executor that keeps the estimates resident: the cycle's inputs
/// but `â` written (the gains compared, as every cycle does), and only `τ` read back.
pub fn resident_io_time_ns(graph: &GeneratedGraph, input: &LawInput) -> f64 {
    copies_ns(graph, input, true, GeneratedGraph::gather_tau)
}

/// Median time of an executor's scatter ([`GeneratedGraph::scatter_cycle`], `resident` or
/// not) and `gather`, in nanoseconds.
fn copies_ns(
    graph: &GeneratedGraph,
    input: &LawInput,
    resident: bool,
    gather: fn(&GeneratedGraph, TaskArena<'_>, &mut LawOutput),
) -> f64 {
    let mut arena = graph.new_arena();
    let mut out = LawOutput::zeros(graph.dof);
    let mut gains = vec![u64::MAX; graph.layout().gains().len()];
    median_ns(|| {
        graph.scatter_cycle(black_box(input), TaskArena::exclusive(&mut arena), &mut gains, resident);
        gather(graph, TaskArena::exclusive(&mut arena), &mut out);
        black_box(&out);
    })
}

/// One side's view of the ping-pong: flags and the scalars handed over.
struct PingPong {
    ping: Padded<AtomicU64>,
    pong: Padded<AtomicU64>,
    data: Box<[AtomicU64]>,
}

impl PingPong {
    fn wait(flag: &AtomicU64, round: u64) {
        let mut backoff = Backoff::new(Wait::default());
        while flag.load(Ordering::Acquire) < round {
            backoff.snooze();
        }
    }
}

/// Round trips per timed batch, and untimed warm-up round trips.
const ROUNDS: u64 = 200;
const WARMUP: u64 = 2_000;

/// Measures the cross-core hand-off between two threads of its own, pinned to the first two allowed
/// cores (unpinned if the OS does not allow it, e.g. on one core): for each volume `v` in
/// `volumes`, the median round trip where one thread writes `v` scalars and a flag, and the
/// other reads them and answers with a flag. The one-way latency is half the round trip of
/// the smallest volume; the per-scalar cost is the least-squares slope of the round trip in `v`.
pub fn measure_handoff(volumes: &[u32]) -> Handoff {
    let volumes: Vec<u32> = if volumes.is_empty() { vec![1] } else { volumes.to_vec() };
    let largest = volumes.iter().copied().max().unwrap_or(1) as usize;
    let pp = PingPong {
        ping: Padded::default(),
        pong: Padded::default(),
        data: (0..largest.max(1)).map(|_| AtomicU64::new(0)).collect(),
    };
    let cores = config::cores();
    let pair = (cores.len() >= 2).then(|| [cores[0], cores[1]]);
    let batches = BATCHES as u64;
    let schedule: Vec<(usize, u64)> = volumes.iter().map(|&v| (v as usize, WARMUP + batches * ROUNDS)).collect();
    let (round_trips, pinned) = std::thread::scope(|s| {
        let answer = s.spawn(|| {
            let pinned = pair.is_some_and(|p| core_affinity::set_for_current(p[1]));
            let mut round = 0;
            for &(v, rounds) in &schedule {
                for _ in 0..rounds {
                    round += 1;
                    PingPong::wait(&pp.ping, round);
                    let sum: u64 = pp.data[..v].iter().map(|d| d.load(Ordering::Relaxed)).sum();
                    black_box(sum);
                    pp.pong.store(round, Ordering::Release);
                }
            }
            pinned
        });
        let timer = s.spawn(|| {
            let pinned = pair.is_some_and(|p| core_affinity::set_for_current(p[0]));
            let mut round = 0;
            let mut one = |v: usize| {
                round += 1;
                for d in &pp.data[..v] {
                    d.store(round, Ordering::Relaxed);
                }
                pp.ping.store(round, Ordering::Release);
                PingPong::wait(&pp.pong, round);
            };
            let mut trips = Vec::with_capacity(schedule.len());
            for &(v, _) in &schedule {
                for _ in 0..WARMUP {
                    one(v);
                }
                let mut samples: Vec<f64> = (0..batches)
                    .map(|_| {
                        let t = Instant::now();
                        for _ in 0..ROUNDS {
                            one(v);
                        }
                        t.elapsed().as_nanos() as f64 / ROUNDS as f64
                    })
                    .collect();
                trips.push(RoundTrip { scalars: v as u32, ns: median(&mut samples) });
            }
            (trips, pinned)
        });
        // Neither side panics: both only load, store and spin.
        let (trips, pinned) = timer.join().unwrap_or_default();
        let other = answer.join().unwrap_or(false);
        (trips, pinned && other)
    });
    let smallest = round_trips.iter().min_by_key(|r| r.scalars).map_or(0.0, |r| r.ns);
    // The copies' points with an empty copy first: the clock reads and the fence alone.
    let copy_volumes: Vec<u32> = std::iter::once(0).chain(volumes.iter().copied().filter(|&v| v > 0)).collect();
    let (copy_in, copy_out) = measure_copies(&copy_volumes, pair);
    let first = |points: &[RoundTrip]| match points {
        [empty, one, ..] if one.scalars == 1 => Some((one.ns - empty.ns).max(0.0)),
        _ => None,
    };
    Handoff {
        pinned,
        cores: pair.map(|p| vec![p[0].id, p[1].id]).unwrap_or_default(),
        latency_ns: smallest / 2.0,
        per_scalar_ns: slope(&round_trips).max(0.0),
        round_trips,
        copy_in_ns: Some(slope(&copy_in[1..]).max(0.0)),
        copy_out_ns: Some(slope(&copy_out[1..]).max(0.0)),
        copy_in_first_ns: first(&copy_in),
        copy_out_first_ns: first(&copy_out),
    }
}

/// The caller's side of the executor's copies, timed on the caller (`pair[0]`) while another
/// thread (`pair[1]`) plays the helper: for each volume `v`, the median time of copying `v`
/// scalars into lines the helper read in the round before, until the stores are visible (a
/// `SeqCst` fence: what the cycle's publication waits behind), and of copying `v` scalars out
/// of lines the helper wrote in that round. Bulk copies, as the generated scatter and gather
/// make them. Each buffer is behind a mutex that the two threads take in turn (never
/// contended: the flags order them), which keeps this safe code; the lock is outside the timing.
fn measure_copies(volumes: &[u32], pair: Option<[core_affinity::CoreId; 2]>) -> (Vec<RoundTrip>, Vec<RoundTrip>) {
    use std::sync::Mutex;
    use std::sync::atomic::fence;
    let largest = volumes.iter().copied().max().unwrap_or(1).max(1) as usize;
    let (inputs, outputs) = (Mutex::new(vec![0.0f64; largest]), Mutex::new(vec![0.0f64; largest]));
    let (ping, pong) = (Padded(AtomicU64::new(0)), Padded(AtomicU64::new(0)));
    let rounds = WARMUP + BATCHES as u64 * ROUNDS;
    std::thread::scope(|s| {
        s.spawn(|| {
            pair.map(|p| core_affinity::set_for_current(p[1]));
            let mut round = 0;
            for &v in volumes {
                for _ in 0..rounds {
                    round += 1;
                    PingPong::wait(&ping, round);
                    if let (Ok(read), Ok(mut written)) = (inputs.lock(), outputs.lock()) {
                        black_box(read[..v as usize].iter().sum::<f64>());
                        written[..v as usize].fill(round as f64);
                    }
                    pong.store(round, Ordering::Release);
                }
            }
        });
        let timer = s.spawn(|| {
            pair.map(|p| core_affinity::set_for_current(p[0]));
            let (source, mut sink) = (vec![1.0f64; largest], vec![0.0f64; largest]);
            let (mut copy_in, mut copy_out) = (Vec::new(), Vec::new());
            let mut round = 0;
            for &scalars in volumes {
                let v = scalars as usize;
                let (mut ins, mut outs) = (Vec::new(), Vec::new());
                for r in 0..rounds {
                    round += 1;
                    // Untimed warm-up rounds are kept out of the medians.
                    let keep = |samples: &mut Vec<f64>, t: Instant| {
                        if r >= WARMUP {
                            samples.push(t.elapsed().as_nanos() as f64);
                        }
                    };
                    if let Ok(mut to) = inputs.lock() {
                        let t = Instant::now();
                        to[..v].copy_from_slice(&source[..v]);
                        fence(Ordering::SeqCst);
                        keep(&mut ins, t);
                    }
                    ping.store(round, Ordering::Release);
                    PingPong::wait(&pong, round);
                    if let Ok(from) = outputs.lock() {
                        let t = Instant::now();
                        sink[..v].copy_from_slice(&from[..v]);
                        fence(Ordering::SeqCst);
                        keep(&mut outs, t);
                    }
                    black_box(&sink);
                }
                copy_in.push(RoundTrip { scalars, ns: median(&mut ins) });
                copy_out.push(RoundTrip { scalars, ns: median(&mut outs) });
            }
            (copy_in, copy_out)
        });
        // Neither side panics: both copy, load, store and spin.
        timer.join().unwrap_or_default()
    })
}

/// Least-squares slope of round-trip time against scalars (0 for fewer than two volumes).
fn slope(points: &[RoundTrip]) -> f64 {
    let n = points.len() as f64;
    let mx = points.iter().map(|p| p.scalars as f64).sum::<f64>() / n;
    let my = points.iter().map(|p| p.ns).sum::<f64>() / n;
    let sxx: f64 = points.iter().map(|p| (p.scalars as f64 - mx).powi(2)).sum();
    let sxy: f64 = points.iter().map(|p| (p.scalars as f64 - mx) * (p.ns - my)).sum();
    if sxx > 0.0 { sxy / sxx } else { 0.0 }
}
