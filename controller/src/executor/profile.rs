//! Where an executor's cycles go, worker by worker: the opt-in profile of
//! [`Executor::set_profiling`](super::Executor::set_profiling).
//!
//! Owns the per-worker clocks the hot path adds to while profiling ([`Clocks`]) and the
//! report ([`CycleProfile`]). Each worker adds only to its own clock, on its own cache lines;
//! the caller reads them after a cycle, once every helper has said it finished (the
//! `finished` counters' Acquire), and resets them between cycles.
//!
//! A worker reads the clock around its whole list and around each of its waits for another
//! worker, not around every task: a clock read waits for the instructions before it to
//! finish, so reading it between tasks would stop one task's tail from overlapping the next
//! one's head and slow the tasks it means to time (by 100–140 ns a task on this VM, where one
//! read alone takes 37). A worker's run is its list less its waits. Off, the hot path pays one
//! predictable branch per task; on, two reads a cycle per worker and two per wait. Each timed
//! stretch also contains the reads that end inside it, so the report takes their cost
//! (measured when profiling starts) off each part, and none off the whole cycle.

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

use serde::Serialize;

use super::runtime::Padded;

/// One worker's running totals, nanoseconds (a single writer: the worker itself).
#[derive(Debug, Default)]
pub(crate) struct Clock {
    start: AtomicU64,
    list: AtomicU64,
    wait: AtomicU64,
}

impl Clock {
    fn add(counter: &AtomicU64, ns: u64) {
        counter.store(counter.load(Ordering::Relaxed) + ns, Ordering::Relaxed);
    }

    /// Adds a helper's start latency (the caller's publication to its first look at the cycle).
    pub(crate) fn started(&self, ns: u64) {
        Clock::add(&self.start, ns);
    }

    /// Adds one wait for predecessors on other workers.
    pub(crate) fn waited(&self, ns: u64) {
        Clock::add(&self.wait, ns);
    }

    /// Adds one run of the whole list, its waits included.
    pub(crate) fn listed(&self, ns: u64) {
        Clock::add(&self.list, ns);
    }

    fn reset(&self) {
        for c in [&self.start, &self.list, &self.wait] {
            c.store(0, Ordering::Relaxed);
        }
    }
}

/// The clocks of every worker and the instant the caller last published a cycle.
#[derive(Debug)]
pub(crate) struct Clocks {
    epoch: Instant,
    /// One clock read, ns (the median of back-to-back reads, measured by [`Clocks::reset`]).
    read_ns: AtomicU64,
    published: Padded<AtomicU64>,
    workers: Box<[Padded<Clock>]>,
}

impl Clocks {
    /// Zeroed clocks for `workers` workers.
    pub(crate) fn new(workers: usize) -> Clocks {
        Clocks {
            epoch: Instant::now(),
            read_ns: AtomicU64::new(0),
            published: Padded::default(),
            workers: (0..workers).map(|_| Padded::default()).collect(),
        }
    }

    /// Nanoseconds since the clocks were made: one clock all workers compare.
    pub(crate) fn now_ns(&self) -> u64 {
        self.epoch.elapsed().as_nanos() as u64
    }

    /// Worker `w`'s clock.
    pub(crate) fn worker(&self, w: usize) -> &Clock {
        &self.workers[w]
    }

    /// The caller records the instant it publishes a cycle.
    pub(crate) fn publish(&self) {
        self.published.store(self.now_ns(), Ordering::Relaxed);
    }

    /// A helper that has just seen the cycle adds how long that took.
    pub(crate) fn helper_started(&self, w: usize) {
        let seen = self.now_ns();
        self.workers[w].started(seen.saturating_sub(self.published.load(Ordering::Relaxed)));
    }

    /// Zeroes every clock (between cycles: no worker is adding then) and measures what one
    /// clock read costs.
    pub(crate) fn reset(&self) {
        for w in self.workers.iter() {
            w.reset();
        }
        let mut reads: Vec<u64> = (0..1001)
            .map(|_| {
                let t = Instant::now();
                t.elapsed().as_nanos() as u64
            })
            .collect();
        reads.sort_unstable();
        self.read_ns.store(reads[reads.len() / 2], Ordering::Relaxed);
    }

    /// Each worker's totals, nanoseconds: `(start, list, wait)`.
    fn totals(&self) -> Vec<[u64; 3]> {
        let get = |c: &AtomicU64| c.load(Ordering::Relaxed);
        self.workers.iter().map(|w| [get(&w.start), get(&w.list), get(&w.wait)]).collect()
    }
}

/// The caller's own totals, nanoseconds (kept by the executor, which only the caller touches).
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct CallerTotals {
    pub(crate) cycles: u64,
    pub(crate) cycle: u64,
    pub(crate) scatter: u64,
    pub(crate) join: u64,
    pub(crate) gather: u64,
}

/// Where the profiled cycles went: means per cycle, nanoseconds.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CycleProfile {
    /// Cycles profiled.
    pub cycles: u64,
    /// One clock read, ns: taken off each stretch below (see the module documentation).
    pub clock_ns: f64,
    /// The whole cycle, as `step` takes it: from the first input written to the last output
    /// read, the profile's own clock reads included.
    pub cycle_ns: f64,
    /// The caller writing the inputs into the arena, before it publishes the cycle.
    pub scatter_ns: f64,
    /// The caller waiting, after its own list, for every helper to finish.
    pub join_ns: f64,
    /// The caller reading the outputs back (and the resident estimates no task hosts, updated).
    pub gather_ns: f64,
    /// Per worker, the caller (worker 0) first.
    pub workers: Vec<WorkerProfile>,
}

/// One worker's share of a [`CycleProfile`], means per cycle, nanoseconds.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct WorkerProfile {
    /// Worker number (0: the calling thread).
    pub worker: usize,
    /// Tasks in its list.
    pub tasks: usize,
    /// Of them, those that wait for another worker first.
    pub waits: usize,
    /// For a helper, from the caller publishing the cycle to the helper seeing it; 0 for the caller.
    pub start_ns: f64,
    /// Running its list, waits excepted.
    pub run_ns: f64,
    /// Waiting, between its tasks, for predecessors on other workers.
    pub wait_ns: f64,
}

impl CycleProfile {
    /// The report from the caller's totals, the clocks and each worker's `(tasks, waits)`:
    /// its tasks, and how many of them wait first; `None` before a profiled cycle.
    pub(crate) fn new(caller: CallerTotals, clocks: &Clocks, lists: &[(usize, usize)]) -> Option<CycleProfile> {
        let n = caller.cycles;
        let read = clocks.read_ns.load(Ordering::Relaxed);
        // The mean of `ns` over the cycles, less `reads` clock reads a cycle.
        let mean = |ns: u64, reads: usize| ns.saturating_sub(reads as u64 * n * read) as f64 / n as f64;
        (n > 0).then(|| CycleProfile {
            cycles: n,
            clock_ns: read as f64,
            cycle_ns: mean(caller.cycle, 0),
            // Two reads end inside the scatter: the publication's and the one that closes it.
            scatter_ns: mean(caller.scatter, 2),
            join_ns: mean(caller.join, 1),
            gather_ns: mean(caller.gather, 1),
            workers: clocks
                .totals()
                .into_iter()
                .zip(lists)
                .enumerate()
                .map(|(worker, ([start, list, wait], &(tasks, waits)))| WorkerProfile {
                    worker,
                    tasks,
                    waits,
                    start_ns: mean(start, usize::from(worker > 0)),
                    // The list holds every read of its waits and its own closing one; a wait
                    // holds its closing read.
                    run_ns: mean(list.saturating_sub(wait), waits + 1),
                    wait_ns: mean(wait, waits),
                })
                .collect(),
        })
    }
}
