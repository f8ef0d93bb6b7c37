//! Estimates resident on their owners: the worker that runs link `k`'s host task (the task
//! that computes `ȧ_k` and before whose update nothing reads `â_k`, see
//! [`TaskSpec::updates`](crate::taskgraph::TaskSpec::updates)) owns `â_k` and the `ȧ_k` it
//! recorded last cycle, and integrates them itself, between the two halves of that task.
//! The caller publishes only the cycle's [`Tick`]; `â` never crosses cores unless asked for.
//!
//! Owns [`Resident`] (the rule, the published tick, who hosts what), the per-worker [`Rates`]
//! and the construction-time check that every task reading a link's estimates is its host or
//! comes after it. It runs no thread.
//!
//! # Memory
//! `â_k` lives in its arena input slots, which the caller no longer scatters: during a cycle
//! the host's worker writes them, before the host reads them (program order) and before any
//! descendant does (the completion flags order those, as for every hand-off); between cycles the caller may read them ([`Executor::estimates`](super::Executor::estimates),
//! after every helper's `finished` Acquire) or write them (`set_estimates`, before the next
//! cycle's Release). The tick is stored Relaxed before the cycle's Release and read after its
//! Acquire, like the inputs.

use std::sync::atomic::{AtomicU64, Ordering};

use super::ancestry::Ancestry;
use super::error::ExecutorError;
use super::proof;
use super::runtime::Padded;
use crate::control::{Adaptation, Tick};
use crate::inertia::PARAMS_PER_LINK;
use crate::law::Layout;
use crate::taskgraph::{GeneratedGraph, Updater};

/// The update rule, the cycle's tick and the hosts, shared by every worker.
#[derive(Debug)]
pub(crate) struct Resident {
    rule: Adaptation,
    /// `dt` bits, and the flags `integrate` (bit 0), `adapt` (bit 1) and `update` (bit 2: the
    /// cycle updates at all), of the cycle.
    tick: Padded<[AtomicU64; 2]>,
    /// The links no task hosts (no task reads `â_k`: every `f_k^i` folded to zero), which the
    /// caller updates after the cycle, ascending.
    pub(crate) orphans: Vec<usize>,
}

/// One worker's record of the `ȧ` it integrated last cycle, for the links it owns (allocated
/// for all, used for its own).
#[derive(Debug)]
pub(crate) struct Rates(Vec<f64>);

impl Rates {
    /// Zeros for a `layout`-sized law.
    pub(crate) fn new(layout: Layout) -> Rates {
        Rates(vec![0.0; PARAMS_PER_LINK * layout.n])
    }
}

impl Resident {
    /// The resident set-up of `graph` under `rule`, after checking that every task that reads
    /// a link's estimates is its host or a descendant of it (a link with no reader needs no host).
    pub(crate) fn new(
        graph: &GeneratedGraph,
        rule: Adaptation,
        writes: &[Vec<usize>],
        ancestry: &Ancestry,
    ) -> Result<Resident, ExecutorError> {
        let layout = graph.layout();
        let mut host = vec![None; layout.n];
        for (t, task) in graph.tasks.iter().enumerate() {
            for k in task.updates.iter().map(|&k| k as usize) {
                if k >= layout.n || host[k].is_some() {
                    return Err(ExecutorError::EstimateHost { robot: graph.robot, preset: graph.preset, link: k + 1 });
                }
                host[k] = Some(t);
            }
        }
        let mut arena = proof::filled_arena(graph);
        for (k, &h) in host.iter().enumerate() {
            // Every reader must see the update: the host itself, or a task after it.
            let readers = proof::readers(graph, writes, &mut arena, graph.link_estimate_slots(k))?;
            if let Some(&reader) = readers.iter().find(|&&t| h.is_none_or(|h| t != h && !ancestry.is_ancestor(h, t))) {
                return Err(ExecutorError::EstimatesShared {
                    robot: graph.robot,
                    preset: graph.preset,
                    link: k + 1,
                    reader,
                    name: graph.tasks[reader].name,
                });
            }
        }
        let tick = Padded([AtomicU64::new(0), AtomicU64::new(0)]);
        let orphans = (0..layout.n).filter(|&k| host[k].is_none()).collect();
        Ok(Resident { rule, tick, orphans })
    }

    /// Publishes the tick of the next cycle, `None` for one that leaves the estimates alone
    /// (before the cycle's Release). A control loop's tick is the same every cycle: its line
    /// is then not written, and stays in the helpers' caches.
    pub(crate) fn publish(&self, tick: Option<Tick>) {
        let t = tick.unwrap_or(Tick { dt: 0.0, integrate: false, adapt: false });
        let flags = u64::from(t.integrate) | u64::from(t.adapt) << 1 | u64::from(tick.is_some()) << 2;
        for (word, bits) in self.tick.iter().zip([t.dt.to_bits(), flags]) {
            if word.load(Ordering::Relaxed) != bits {
                word.store(bits, Ordering::Relaxed);
            }
        }
    }

    /// The tick of the current cycle (after the cycle's Acquire).
    pub(crate) fn tick(&self) -> Option<Tick> {
        let flags = self.tick[1].load(Ordering::Relaxed);
        let dt = f64::from_bits(self.tick[0].load(Ordering::Relaxed));
        (flags & 4 != 0).then_some(Tick { dt, integrate: flags & 1 != 0, adapt: flags & 2 != 0 })
    }

    /// The updater of one worker for a cycle under `tick`.
    pub(crate) fn updater<'a>(&'a self, tick: Tick, rates: &'a mut Rates) -> Updater<'a> {
        Updater::new(&self.rule, tick, &mut rates.0)
    }
}
