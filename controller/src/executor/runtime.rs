//! The state workers share and the code they run every cycle: the hot path.
//!
//! Owns [`Shared`] (arena, completion counters, cycle counter, failure record) and the helper
//! thread's loop. It must not allocate, lock or make syscalls while a cycle runs; the only
//! syscalls are a yield after a wait has spun out, and park/unpark between cycles when the
//! policy asks for them. Building and tearing down the threads is [`Executor`](super::Executor)'s job.
//!
//! # Memory ordering
//! The caller writes the inputs (Relaxed) and then publishes the cycle number `c` (Release);
//! a helper that reads `c` (Acquire) sees the inputs. A task that another worker waits for
//! stores `c` into its completion counter after running (Release); the waiting worker reads
//! it (Acquire) before running the dependent task, so it sees every slot the predecessor and
//! everything before it wrote. A helper stores `c` into its `finished` counter after its
//! last task; the caller reads all of them (Acquire) before gathering the outputs, so no task
//! of cycle `c` still reads a slot when the caller writes the inputs of cycle `c + 1`.
//! Counters only grow (the cycle number), so nothing is ever reset.

use std::cell::Cell;
use std::ops::Deref;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering, fence};
use std::sync::{Arc, OnceLock};
use std::thread::JoinHandle;
use std::time::Instant;

use super::error::panic_message;
use super::plan::Plan;
use super::profile::{Clock, Clocks};
use super::resident::{Rates, Resident};
use super::wait::{Backoff, Wait};
use crate::law::Layout;
use crate::taskgraph::{ARENA_ALIGN_SLOTS, TaskArena, TaskSpec, Update};

/// The cycle number that tells helpers to exit.
pub(crate) const SHUTDOWN: u64 = u64::MAX;

/// A value alone on its cache lines (two, for the adjacent-line prefetcher), so that one
/// worker's stores do not evict another worker's data.
#[repr(align(128))]
#[derive(Default, Debug)]
pub(crate) struct Padded<T>(pub(crate) T);

impl<T> Deref for Padded<T> {
    type Target = T;
    fn deref(&self) -> &T {
        &self.0
    }
}

/// The first task panic of an executor.
#[derive(Debug)]
pub(crate) struct Failure {
    /// Worker that panicked.
    pub(crate) worker: usize,
    /// Task it was running.
    pub(crate) task: usize,
    /// Panic message.
    pub(crate) message: String,
}

/// Why a worker stopped in the middle of a cycle.
pub(crate) struct Abort;

/// A zeroed arena of `len` slots starting on a 128-byte boundary ([`ARENA_ALIGN_SLOTS`]), so
/// the generator's aligned blocks keep workers off each other's cache lines: the storage and
/// the offset.
pub(crate) fn aligned_arena(len: usize) -> (Box<[AtomicU64]>, usize) {
    let storage: Box<[AtomicU64]> = (0..len + ARENA_ALIGN_SLOTS).map(|_| AtomicU64::new(0)).collect();
    let misalign = (storage.as_ptr() as usize / std::mem::size_of::<AtomicU64>()) % ARENA_ALIGN_SLOTS;
    (storage, (ARENA_ALIGN_SLOTS - misalign) % ARENA_ALIGN_SLOTS)
}

/// Everything the workers share.
pub(crate) struct Shared {
    /// Storage of the slot arena (see [`Shared::arena`]).
    pub(crate) storage: Box<[AtomicU64]>,
    /// Where the arena starts in `storage`.
    pub(crate) offset: usize,
    /// Slots of the arena.
    pub(crate) arena_len: usize,
    /// The task table.
    pub(crate) tasks: &'static [TaskSpec],
    /// The law's layout.
    pub(crate) layout: Layout,
    /// Per task, the last cycle it completed (only for tasks that publish).
    pub(crate) done: Box<[Padded<AtomicU64>]>,
    /// Per worker, the last cycle it finished (helpers only; entry 0 is unused).
    pub(crate) finished: Box<[Padded<AtomicU64>]>,
    /// Per worker, whether it is parked or about to park ([`Wait::SpinThenPark`]).
    pub(crate) parked: Box<[Padded<AtomicBool>]>,
    /// Per worker, `core + 2` once started pinned to `core`, 1 once started unpinned.
    pub(crate) started: Box<[Padded<AtomicU64>]>,
    /// The cycle the caller has published; [`SHUTDOWN`] to stop.
    pub(crate) cycle: Padded<AtomicU64>,
    /// Set once, by the first worker whose task panics.
    pub(crate) failure: OnceLock<Failure>,
    /// The waiting policy.
    pub(crate) wait: Wait,
    /// The resident estimates' rule and tick, when the executor keeps them.
    pub(crate) resident: Option<Resident>,
    /// Whether the workers time their cycles (set by the caller between cycles).
    pub(crate) profiling: AtomicBool,
    /// The workers' clocks while profiling.
    pub(crate) clocks: Clocks,
}

impl Shared {
    /// The slot arena.
    pub(crate) fn arena(&self) -> &[AtomicU64] {
        &self.storage[self.offset..self.offset + self.arena_len]
    }

    /// The arena as the tasks see it: their slots as plain memory. The executor's one use
    /// of `unsafe`, and why it is sound: every worker runs its tasks on this view during a
    /// cycle, and the caller updates the orphan links' estimates on it after the cycle.
    #[allow(unsafe_code)]
    pub(crate) fn task_arena(&self) -> TaskArena<'_> {
        // SAFETY: no two threads race on a slot. The schedule check at construction proved
        // that every slot has one writer task and that every task that reads it descends
        // from that writer; a worker runs a task only after the Acquire load of the
        // completion flags of its predecessors on other workers, which their workers store
        // (Release) after running them, so a write happens before every read of it, and the
        // reads of a cycle happen before the next cycle's write (the caller's Acquire of
        // every helper's `finished` and its Release of the next cycle number order them).
        // The caller writes inputs and estimates, and reads outputs, only between cycles
        // (after those Acquires, before that Release); a link's estimates are written during
        // a cycle by their host alone and read only by its descendants (checked by
        // `Resident::new`; a helper's prefetch then skips their lines), and the orphans'
        // (which no task reads) by the caller after it. The checks ran every task on poisoned
        // arenas, which sees every access it will make because the graph is `StraightLine`.
        // Once a task panics, the executor reads and writes no slot until its helpers are
        // joined (a helper may still be inside a task).
        unsafe { TaskArena::new(self.arena()) }
    }

    /// Whether a worker failed or the executor is shutting down.
    fn stopping(&self) -> bool {
        self.failure.get().is_some() || self.cycle.load(Ordering::Relaxed) == SHUTDOWN
    }

    /// Waits until `counter` reaches `cycle`; `Abort` if the executor fails or stops first.
    pub(crate) fn wait_for(&self, counter: &AtomicU64, cycle: u64) -> Result<(), Abort> {
        let mut backoff = Backoff::new(self.wait);
        while counter.load(Ordering::Acquire) < cycle {
            if self.stopping() {
                return Err(Abort);
            }
            backoff.snooze();
        }
        Ok(())
    }

    /// Runs one worker's list for `cycle`; `current` tracks the running task for panic reports,
    /// `rates` are the worker's own when the estimates are resident, `clock` times the list
    /// and its waits while profiling.
    pub(crate) fn run_list(
        &self,
        plan: &Plan,
        cycle: u64,
        current: &Cell<usize>,
        rates: &mut Rates,
        clock: Option<&Clock>,
    ) -> Result<(), Abort> {
        match self.resident.as_ref().and_then(|r| Some((r, r.tick()?))) {
            Some((resident, tick)) => {
                self.run_steps(plan, cycle, current, Some(&mut resident.updater(tick, rates)), clock)
            }
            None => self.run_steps(plan, cycle, current, None, clock),
        }
    }

    /// The loop of [`Shared::run_list`], with the hosts' update hook.
    fn run_steps(
        &self,
        plan: &Plan,
        cycle: u64,
        current: &Cell<usize>,
        mut update: Update<'_, '_>,
        clock: Option<&Clock>,
    ) -> Result<(), Abort> {
        let arena = self.task_arena();
        let listed = clock.map(|_| Instant::now());
        let mut start = 0;
        for step in plan.steps.iter() {
            let end = step.waits_end as usize;
            if end > start {
                let waiting = clock.map(|_| Instant::now());
                for &p in &plan.waits[start..end] {
                    self.wait_for(&self.done[p as usize], cycle)?;
                }
                if let (Some(clock), Some(waiting)) = (clock, waiting) {
                    clock.waited(waiting.elapsed().as_nanos() as u64);
                }
            }
            start = end;
            let t = step.task as usize;
            current.set(t);
            (self.tasks[t].run)(arena, update.as_deref_mut());
            if step.publish {
                self.done[t].store(cycle, Ordering::Release);
            }
        }
        if let (Some(clock), Some(listed)) = (clock, listed) {
            clock.listed(listed.elapsed().as_nanos() as u64);
        }
        Ok(())
    }

    /// Runs one worker's list for `cycle`, recording a task panic as the executor's failure;
    /// timed on the worker's clock when `profiling`.
    pub(crate) fn run_list_catching(
        &self,
        worker: usize,
        plan: &Plan,
        cycle: u64,
        rates: &mut Rates,
        profiling: bool,
    ) -> Result<(), Abort> {
        let current = Cell::new(usize::MAX);
        let clock = profiling.then(|| self.clocks.worker(worker));
        match catch_unwind(AssertUnwindSafe(|| self.run_list(plan, cycle, &current, rates, clock))) {
            Ok(r) => r,
            Err(payload) => {
                let _ =
                    self.failure.set(Failure { worker, task: current.get(), message: panic_message(payload.as_ref()) });
                Err(Abort)
            }
        }
    }

    /// After publishing a cycle: wakes the helpers that parked (only under [`Wait::SpinThenPark`]).
    pub(crate) fn wake_parked(&self, helpers: &[(usize, JoinHandle<()>)]) {
        // Pairs with the fence in `next_cycle`: either the helper sees the new cycle, or we
        // see its `parked` flag and unpark it.
        fence(Ordering::SeqCst);
        for (worker, thread) in helpers {
            let flag = &self.parked[*worker];
            if flag.load(Ordering::Relaxed) && flag.swap(false, Ordering::Relaxed) {
                thread.thread().unpark();
            }
        }
    }

    /// A helper's wait for cycle `next`; `None` on shutdown.
    fn next_cycle(&self, worker: usize, next: u64) -> Option<u64> {
        let mut backoff = Backoff::new(self.wait);
        loop {
            let c = self.cycle.load(Ordering::Acquire);
            if c == SHUTDOWN {
                return None;
            }
            if c >= next {
                return Some(c);
            }
            if self.wait.parks() && backoff.spun_out() {
                let flag = &self.parked[worker];
                flag.store(true, Ordering::Relaxed);
                fence(Ordering::SeqCst);
                if self.cycle.load(Ordering::Relaxed) < next {
                    std::thread::park();
                }
                flag.store(false, Ordering::Relaxed);
            } else {
                backoff.snooze();
            }
        }
    }
}

/// A helper thread: pins itself, then runs its list every cycle until shutdown or failure.
pub(crate) fn helper(shared: Arc<Shared>, worker: usize, plan: Plan, core: Option<core_affinity::CoreId>) {
    let pinned = core.filter(|&c| core_affinity::set_for_current(c));
    shared.started[worker].store(pinned.map_or(1, |c| c.id as u64 + 2), Ordering::Release);
    let mut rates = Rates::new(shared.layout);
    let mut next = 1;
    while let Some(cycle) = shared.next_cycle(worker, next) {
        // The caller sets the flag before it publishes the cycle, which this thread has acquired.
        let profiling = shared.profiling.load(Ordering::Relaxed);
        if profiling {
            shared.clocks.helper_started(worker);
        }
        plan.prefetch(shared.arena());
        if shared.failure.get().is_some()
            || shared.run_list_catching(worker, &plan, cycle, &mut rates, profiling).is_err()
        {
            return;
        }
        shared.finished[worker].store(cycle, Ordering::Release);
        next = cycle + 1;
    }
}
