//! The multi-core executor: runs a robot's generated task graph, as scheduled, on pinned
//! worker threads every control cycle, and the measurements that feed the scheduler.
//!
//! This module owns the executor ([`Executor`]: threads, hand-offs, shutdown), its checks,
//! the deadline monitor, the calibration file and the timing helpers. It must not change the
//! generated code, the task table or the schedulers; it only reads them.
//!
//! # Design
//! - **Workers.** A schedule on `M` processors runs on `M` workers: the calling thread is
//!   worker 0 and runs processor 0's list inside [`Executor::step`]; `M − 1` helper threads
//!   run the others. The caller has to write the inputs and wait for the outputs anyway, so
//!   making it a worker saves a core and a wake-up hop at the start of the critical path
//!   (list schedulers put the entry tasks on processor 0); with `M = 1` no thread is started
//!   at all. Helpers are pinned to their own cores when the OS allows ([`Pin`]).
//! - **Hand-offs.** A task waits only for predecessors on other workers, and only for those
//!   whose completion is not already implied by an earlier wait or an earlier task of its own
//!   list. Completion counters hold the cycle a task last completed (Release after the task,
//!   Acquire before use), so they only grow and are never reset. The hot path neither locks,
//!   allocates nor makes syscalls (see [`Wait`] for the bounded spin and its back-off).
//! - **Safety.** The arena is a slice of `AtomicU64`; the tasks, and the caller's generated
//!   copies in and out between cycles, read and write their slots as plain memory (a
//!   [`TaskArena`](crate::taskgraph::TaskArena): 10 % fewer instructions in the tasks, vector
//!   moves in the copies, see [`taskgraph`](crate::taskgraph)). That is sound because no two
//!   threads race on a slot, which is proven at construction: every slot has one writer and
//!   every task reads only what its ancestors write (module `proof`, which runs each task on
//!   poisoned arenas; the graph's [`StraightLine`](crate::taskgraph::StraightLine) promise
//!   makes that cover every access), the estimates' readers come after their host (module
//!   `resident`), and the schedule places every task once in orders that cannot deadlock
//!   (module `plan`). The one
//!   `unsafe` is `Shared::task_arena` (`deny(unsafe_code)` elsewhere), whose comment gives the
//!   argument. Once a task has panicked, nothing reads or writes the arena until the executor
//!   is dropped (a helper may still be inside a task). Given that, each cycle's result
//!   is bit for bit the fused kernel's: every task computes the same expression DAG in the same
//!   order whichever worker runs it.
//! - **Failure.** Each worker catches a panicking task; the first one is recorded, the other
//!   workers stop at their next wait, `step` returns [`ExecutorError::WorkerPanicked`] and so
//!   does every later `step`. Dropping the executor stops and joins its threads.
//! - **Measurement.** [`Calibration`] times every task and the cross-core hand-off (one-scalar
//!   ping-pong latency, per-scalar cost) and converts them into scheduler costs;
//!   [`predicted_cycle`] is the executor's own cost model, which also charges what the
//!   scheduler's model leaves out: on a cache-coherent machine the consumer pulls every
//!   shared scalar, including the caller's inputs and outputs, whatever the slack.
//!   [`predicted_breakdown`] gives the same model worker by worker, and
//!   [`Executor::set_profiling`] measures the same parts on the running executor
//!   ([`CycleProfile`]), so the two can be compared part by part.

#![deny(unsafe_code)]

mod ancestry;
mod calibration;
mod config;
mod deadline;
mod error;
mod measure;
mod plan;
mod predict;
mod profile;
mod proof;
mod resident;
mod runtime;
mod sharing;
mod stats;
mod wait;

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, OnceLock};
use std::thread::JoinHandle;
use std::time::Instant;

pub use calibration::{
    CALIBRATION_FORMAT, Calibration, CalibrationError, Handoff, MAX_CALIBRATION_BYTES, MAX_TIME_NS, Machine,
    PresetTimes, RoundTrip, TaskTime,
};
pub use config::{Config, Pin, pin_current_thread};
pub use deadline::{DeadlineMonitor, Miss};
pub use error::ExecutorError;
pub use measure::{
    MAX_TIMED_CORES, core_kernel_times_ns, io_time_ns, kernel_time_ns, measure_handoff, resident_io_time_ns,
    resident_task_times_ns, serial_cycle_ns, task_times_ns,
};
pub use predict::{
    CopyCosts, Prediction, TaskIo, WorkerPrediction, predicted_breakdown, predicted_breakdown_at,
    predicted_breakdown_with, predicted_cycle, task_io,
};
pub use profile::{CycleProfile, WorkerProfile};
pub use sharing::{FalseSharing, false_sharing};
pub use stats::{LatencyStats, median};
pub use wait::Wait;

use crate::control::{Adaptation, Tick};
use crate::inertia::PARAMS_PER_LINK;
use crate::law::{LawInput, LawOutput};
use crate::schedule::Schedule;
use crate::taskgraph::{GeneratedGraph, load, store};
use plan::Plan;
use profile::{CallerTotals, Clocks};
use resident::{Rates, Resident};
use runtime::{Padded, SHUTDOWN, Shared, helper};

/// A scheduled task graph, ready to run one control cycle per [`step`](Executor::step).
pub struct Executor {
    graph: &'static GeneratedGraph,
    shared: Arc<Shared>,
    /// Worker 0's list, run by the calling thread.
    plan0: Plan,
    /// Worker 0's recorded rates (resident estimates), also those of the links no task hosts.
    rates0: Rates,
    /// The gains `Λ`, `K_d`, `P` the arena holds (see [`GeneratedGraph::scatter_cycle`]).
    gains: Vec<u64>,
    /// Helper threads with their worker numbers (processors with an empty list get none).
    helpers: Vec<(usize, JoinHandle<()>)>,
    procs: usize,
    handoffs: usize,
    pinned: Vec<Option<usize>>,
    cycle: u64,
    monitor: Option<DeadlineMonitor>,
    /// Whether cycles are profiled ([`Executor::set_profiling`]), and the caller's totals.
    profiling: bool,
    totals: CallerTotals,
    /// Per worker, its tasks and how many of them wait for another worker first.
    lists: Vec<(usize, usize)>,
}

impl std::fmt::Debug for Executor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Executor")
            .field("robot", &self.graph.robot)
            .field("preset", &self.graph.preset)
            .field("procs", &self.procs)
            .field("threads", &self.threads())
            .field("handoffs", &self.handoffs)
            .field("pinned", &self.pinned)
            .field("cycle", &self.cycle)
            .finish()
    }
}

impl Executor {
    /// Checks `graph` and `schedule` (see the module documentation), starts the helper
    /// threads and waits until each has started (and pinned itself).
    ///
    /// # Errors
    /// Any check that fails ([`ExecutorError`] says which and what to do), or a thread that
    /// cannot be started.
    pub fn new(graph: &'static GeneratedGraph, schedule: &Schedule, config: Config) -> Result<Executor, ExecutorError> {
        Executor::build(graph, schedule, config, None)
    }

    /// As [`Executor::new`], keeping the estimates `â` resident on the workers that own them:
    /// the worker that runs link `k`'s host task (see [`TaskSpec::updates`](crate::taskgraph::TaskSpec::updates))
    /// keeps `â_k` and last cycle's `ȧ_k`, and [`Executor::step_adapting`] integrates them there
    /// with `rule`, between the task's `ȧ_k` and its force sum, so that `τ` uses the updated
    /// estimates as [`AdaptiveController`](crate::control::AdaptiveController) does (bit for bit:
    /// the same rule, and the task functions compute the kernel's arithmetic). The caller's
    /// input `â` is then ignored; `estimates` starts them.
    ///
    /// # Errors
    /// As [`Executor::new`]; [`ExecutorError::EstimatesShared`] for a graph in which a task
    /// reads a link's estimates without coming after the one that updates them (every link of
    /// the `links` preset has such a host);
    /// [`ExecutorError::Estimates`] for estimates of the wrong length or not finite.
    pub fn with_estimates(
        graph: &'static GeneratedGraph,
        schedule: &Schedule,
        config: Config,
        rule: Adaptation,
        estimates: &[f64],
    ) -> Result<Executor, ExecutorError> {
        let mut executor = Executor::build(graph, schedule, config, Some(rule))?;
        executor.set_estimates(estimates)?;
        Ok(executor)
    }

    fn build(
        graph: &'static GeneratedGraph,
        schedule: &Schedule,
        config: Config,
        rule: Option<Adaptation>,
    ) -> Result<Executor, ExecutorError> {
        let proof = proof::prove(graph)?;
        let resident = rule.map(|rule| Resident::new(graph, rule, &proof.writes, &proof.ancestry)).transpose()?;
        let input_lines = proof::input_lines(graph, &proof.writes, resident.is_some())?;
        let mut plans = plan::plans(graph, &proof.ancestry, schedule, &input_lines)?;
        let procs = plans.len();
        let per_worker = |n: usize| -> Box<[Padded<AtomicU64>]> { (0..n).map(|_| Padded::default()).collect() };
        let (storage, offset) = runtime::aligned_arena(graph.arena_len);
        graph.write_constants(&storage[offset..offset + graph.arena_len]);
        let shared = Arc::new(Shared {
            storage,
            offset,
            arena_len: graph.arena_len,
            tasks: graph.tasks,
            layout: graph.layout(),
            done: per_worker(graph.tasks.len()),
            finished: per_worker(procs),
            parked: (0..procs).map(|_| Padded(AtomicBool::new(false))).collect(),
            started: per_worker(procs),
            cycle: Padded(AtomicU64::new(0)),
            failure: OnceLock::new(),
            wait: config.wait,
            resident,
            profiling: AtomicBool::new(false),
            clocks: Clocks::new(procs),
        });
        let core_for = |k: usize| if config.pin == Pin::None { None } else { config::core_for(k) };
        let mut pinned = vec![None; procs];
        if config.pin == Pin::All {
            pinned[0] = config::pin_current_thread(0);
        }
        let handoffs = plans.iter().map(|p| p.waits.len()).sum();
        let lists = plans.iter().map(|p| (p.steps.len(), p.waiting_steps())).collect();
        let plan0 = std::mem::take(&mut plans[0]);
        let mut executor = Executor {
            graph,
            shared,
            plan0,
            rates0: Rates::new(graph.layout()),
            gains: vec![f64::NAN.to_bits(); graph.layout().gains().len()],
            helpers: Vec::new(),
            procs,
            handoffs,
            pinned,
            cycle: 0,
            monitor: config.deadline.map(DeadlineMonitor::new),
            profiling: false,
            totals: CallerTotals::default(),
            lists,
        };
        for (k, plan) in plans.into_iter().enumerate().skip(1).filter(|(_, p)| !p.steps.is_empty()) {
            let shared = Arc::clone(&executor.shared);
            let core = core_for(k);
            // On error, dropping `executor` stops and joins the helpers started so far.
            let handle = std::thread::Builder::new()
                .name(format!("arcgen-worker-{k}"))
                .spawn(move || helper(shared, k, plan, core))
                .map_err(|source| ExecutorError::Spawn { worker: k, source })?;
            executor.helpers.push((k, handle));
        }
        for &(k, _) in &executor.helpers {
            let started = loop {
                match executor.shared.started[k].load(Ordering::Acquire) {
                    0 => std::thread::yield_now(),
                    s => break s,
                }
            };
            executor.pinned[k] = (started >= 2).then(|| started as usize - 2);
        }
        Ok(executor)
    }

    /// Runs one control cycle: writes `input` into the arena, runs every worker's list and
    /// returns once every output is in `out`. Bit for bit the fused kernel's result. With
    /// resident estimates ([`Executor::with_estimates`]) the input's `â` is ignored: the cycle
    /// uses the resident ones and leaves them as they are.
    ///
    /// # Errors
    /// [`ExecutorError::DofMismatch`] for buffers of another robot;
    /// [`ExecutorError::WorkerPanicked`] if a task panicked, in this cycle or an earlier one.
    pub fn step(&mut self, input: &LawInput, out: &mut LawOutput) -> Result<(), ExecutorError> {
        let stamps = self.cycle(input, out, None)?;
        self.graph.gather(self.shared.task_arena(), out);
        self.account(stamps);
        Ok(())
    }

    /// One adaptive control cycle on the resident estimates: `ȧ` from `input`, each link's
    /// estimates updated by the worker that owns them (the rule of
    /// [`Executor::with_estimates`], under `tick`), and `τ` with the updated estimates, into
    /// `out`'s `τ` (its `ȧ` is not copied back: it stays with the owners). `input`'s `â` is
    /// ignored.
    ///
    /// # Errors
    /// As [`Executor::step`]; [`ExecutorError::NotResident`] for an executor built without
    /// resident estimates.
    pub fn step_adapting(&mut self, input: &LawInput, tick: Tick, out: &mut LawOutput) -> Result<(), ExecutorError> {
        if !self.resident() {
            return Err(ExecutorError::NotResident);
        }
        let stamps = self.cycle(input, out, Some(tick))?;
        self.graph.gather_tau(self.shared.task_arena(), out);
        self.account(stamps);
        Ok(())
    }

    /// Runs one cycle (the estimates updated under `tick`, when given and resident); the caller
    /// gathers what it needs. While profiling, returns when the cycle began and when every
    /// helper was seen finished (nanoseconds on the profile's clock).
    fn cycle(
        &mut self,
        input: &LawInput,
        out: &LawOutput,
        tick: Option<Tick>,
    ) -> Result<Option<[u64; 2]>, ExecutorError> {
        self.healthy()?;
        let shared = &*self.shared;
        let dof = self.graph.dof;
        let mismatch = |what, got| ExecutorError::DofMismatch { robot: self.graph.robot, dof, what, got };
        if input.layout().n != dof {
            return Err(mismatch("input", input.layout().n));
        }
        if out.layout().n != dof {
            return Err(mismatch("output", out.layout().n));
        }
        let started = self.monitor.is_some().then(Instant::now);
        let begin = self.profiling.then(|| shared.clocks.now_ns());
        let cycle = self.cycle + 1;
        self.graph.scatter_cycle(input, shared.task_arena(), &mut self.gains, shared.resident.is_some());
        if let Some(resident) = &shared.resident {
            resident.publish(tick);
        }
        if let Some(begin) = begin {
            shared.clocks.publish();
            self.totals.scatter += shared.clocks.now_ns() - begin;
        }
        shared.cycle.store(cycle, Ordering::Release);
        if shared.wait.parks() {
            shared.wake_parked(&self.helpers);
        }
        let listed = shared.run_list_catching(0, &self.plan0, cycle, &mut self.rates0, self.profiling).is_ok();
        let own_end = begin.map(|_| shared.clocks.now_ns());
        let ran = listed && self.helpers.iter().all(|(k, _)| shared.wait_for(&shared.finished[*k], cycle).is_ok());
        if !ran {
            return Err(self.failure());
        }
        let joined = own_end.map(|own_end| {
            let now = shared.clocks.now_ns();
            self.totals.join += now - own_end;
            now
        });
        if let (Some(resident), Some(tick)) = (&shared.resident, tick) {
            // Links whose estimates no task reads: nothing waits for them, so the caller updates them last.
            let mut updater = resident.updater(tick, &mut self.rates0);
            for &k in &resident.orphans {
                updater.update_from_outputs(self.graph, shared.task_arena(), k);
            }
        }
        self.cycle = cycle;
        if let (Some(monitor), Some(started)) = (&mut self.monitor, started) {
            monitor.record(cycle, started.elapsed());
        }
        Ok(begin.zip(joined).map(|(b, j)| [b, j]))
    }

    /// Adds a profiled cycle's gather and length to the caller's totals.
    fn account(&mut self, stamps: Option<[u64; 2]>) {
        if let Some([begin, joined]) = stamps {
            let now = self.shared.clocks.now_ns();
            self.totals.gather += now - joined;
            self.totals.cycle += now - begin;
            self.totals.cycles += 1;
        }
    }

    /// Starts (or stops) profiling, from zero: each later cycle is timed worker by worker
    /// (see [`CycleProfile`]), at the price of two clock reads per worker and two per wait
    /// for another worker. Between cycles only, which `&mut self` guarantees.
    pub fn set_profiling(&mut self, on: bool) {
        self.profiling = on;
        self.shared.profiling.store(on, Ordering::Relaxed);
        self.shared.clocks.reset();
        self.totals = CallerTotals::default();
    }

    /// Where the cycles since [`Executor::set_profiling`] went, worker by worker; `None`
    /// when not profiling or before the first profiled cycle.
    pub fn profile(&self) -> Option<CycleProfile> {
        if !self.profiling {
            return None;
        }
        CycleProfile::new(self.totals, &self.shared.clocks, &self.lists)
    }

    /// The resident estimates, ten per link (an error for an executor without them, or once
    /// a task has panicked). They cross from the workers that own them only now.
    pub fn estimates(&self) -> Result<Vec<f64>, ExecutorError> {
        if !self.resident() {
            return Err(ExecutorError::NotResident);
        }
        self.healthy()?;
        let arena = self.shared.arena();
        Ok((0..self.graph.dof).flat_map(|k| arena[self.graph.link_estimate_slots(k)].iter().map(load)).collect())
    }

    /// Replaces the resident estimates (ten per link, finite) between cycles. The rates the
    /// owners recorded are kept: the caller says in the next [`Tick`] whether to integrate.
    ///
    /// # Errors
    /// [`ExecutorError::NotResident`]; [`ExecutorError::Estimates`] for a wrong length or a
    /// non-finite entry (nothing is changed then); [`ExecutorError::WorkerPanicked`] once a
    /// task has panicked.
    pub fn set_estimates(&mut self, estimates: &[f64]) -> Result<(), ExecutorError> {
        if !self.resident() {
            return Err(ExecutorError::NotResident);
        }
        self.healthy()?;
        let expected = PARAMS_PER_LINK * self.graph.dof;
        let bad = |reason: String| ExecutorError::Estimates { expected, reason };
        if estimates.len() != expected {
            return Err(bad(format!("{} given", estimates.len())));
        }
        if let Some(j) = estimates.iter().position(|a| !a.is_finite()) {
            return Err(bad(format!("entry {j} is {}", estimates[j])));
        }
        let arena = self.shared.arena();
        for (k, a) in estimates.chunks_exact(PARAMS_PER_LINK).enumerate() {
            for (slot, &a) in arena[self.graph.link_estimate_slots(k)].iter().zip(a) {
                store(slot, a);
            }
        }
        Ok(())
    }

    /// Whether the estimates are resident ([`Executor::with_estimates`]).
    pub fn resident(&self) -> bool {
        self.shared.resident.is_some()
    }

    /// The error for the recorded task panic.
    /// `Ok` until a task panics, then [`ExecutorError::WorkerPanicked`]: after that nothing
    /// touches the arena (a helper may still be inside a task until the drop joins it).
    fn healthy(&self) -> Result<(), ExecutorError> {
        match self.shared.failure.get() {
            Some(_) => Err(self.failure()),
            None => Ok(()),
        }
    }

    fn failure(&self) -> ExecutorError {
        // A wait aborts only on a failure or on shutdown, and shutdown happens only in `drop`.
        let f = self.shared.failure.get().expect("a worker stopped, so a failure was recorded");
        let name = self.graph.tasks.get(f.task).map_or("(between tasks)", |t| t.name);
        ExecutorError::WorkerPanicked { worker: f.worker, task: f.task, name, message: f.message.clone() }
    }

    /// The graph it runs.
    pub fn graph(&self) -> &'static GeneratedGraph {
        self.graph
    }

    /// Processors of the schedule (workers, counting those with nothing to do).
    pub fn procs(&self) -> usize {
        self.procs
    }

    /// Threads that run tasks: the caller plus one helper per non-empty processor list.
    pub fn threads(&self) -> usize {
        1 + self.helpers.len()
    }

    /// Cross-worker waits per cycle, after pruning the implied ones.
    pub fn handoffs(&self) -> usize {
        self.handoffs
    }

    /// The core each worker is pinned to (`None`: not pinned, or the OS refused).
    pub fn pinned(&self) -> &[Option<usize>] {
        &self.pinned
    }

    /// Cycles completed.
    pub fn cycles(&self) -> u64 {
        self.cycle
    }

    /// The deadline monitor, if [`Config::deadline`] was set.
    pub fn deadline(&self) -> Option<&DeadlineMonitor> {
        self.monitor.as_ref()
    }
}

impl Drop for Executor {
    /// Stops the helpers (waking parked ones) and joins them.
    fn drop(&mut self) {
        self.shared.cycle.store(SHUTDOWN, Ordering::Release);
        for (_, handle) in &self.helpers {
            handle.thread().unpark();
        }
        for (_, handle) in self.helpers.drain(..) {
            // Helpers catch task panics, so a join error cannot carry anything new.
            let _ = handle.join();
        }
    }
}
