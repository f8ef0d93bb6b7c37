//! The executor's cost model: how long one cycle of a schedule should take, given task costs,
//! the measured hand-off cost, and what each task reads from and writes for the caller.
//!
//! Owns [`predicted_cycle`] and [`TaskIo`]. It replays the per-processor orders the executor
//! runs (not the schedule's start times), so a schedule made without communication can be
//! judged under the measured communication cost. It does not schedule anything itself.
//!
//! # Model
//! On a cache-coherent machine a hand-off is pulled by its consumer: the flag arrives one
//! `latency` after the producer finished (slack can hide that), but the consumer then reads
//! every scalar from the other core's cache, and that `per_scalar` time is spent by the
//! consumer whenever it reads (slack hides none of it). The caller's inputs and outputs are
//! hand-offs too: a helper reads its tasks' inputs from the caller's core, and the caller
//! reads the helpers' outputs back. Before that, the caller writes those inputs into lines the
//! helper read last cycle, so each write waits for its line to come back (read for
//! ownership), paid by the caller before it can publish the cycle. The caller's copies are
//! runs of scalars in vector moves, whose misses overlap, so they have their own per-scalar
//! costs, measured with such copies ([`CopyCosts`]; at stop 33 on this VM 0.2–0.3 ns a scalar
//! in the quiet state, where a task's pull costs 1.2–1.8), but each helper's first scalar in
//! and out is a whole line's transfer that no other miss overlaps (about 30 ns).
//! Gains (`Λ`, `K_d`, `P`) are the exception: the caller
//! writes them only when their bits change, which a control loop's do not, so they stay in
//! the helper's cache and are not charged.

use std::collections::HashSet;

use super::error::ExecutorError;
use super::proof::{input_reads, prove};
use crate::schedule::{CommModel, Schedule, TaskGraph};
use crate::taskgraph::GeneratedGraph;

/// What one task exchanges with the caller every cycle.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct TaskIo {
    /// Input scalars it reads.
    pub inputs: u32,
    /// Output scalars it writes.
    pub outputs: u32,
    /// Of its inputs, the estimates `â`.
    pub estimates: u32,
    /// Of its inputs, the gains `Λ`, `K_d`, `P` (written only when they change).
    pub gains: u32,
    /// Of its outputs, the updates `ȧ`.
    pub rates: u32,
}

impl TaskIo {
    /// What it exchanges with the caller when the estimates are resident
    /// ([`Executor::with_estimates`](super::Executor::with_estimates)): neither `â` nor `ȧ`.
    pub fn resident(self) -> TaskIo {
        TaskIo {
            inputs: self.inputs - self.estimates,
            outputs: self.outputs - self.rates,
            estimates: 0,
            rates: 0,
            ..self
        }
    }
}

/// The input and output scalars of every task of `graph`, found by running the tasks (inputs:
/// the tasks whose results turn NaN when one input is NaN; outputs: the output slots they write).
///
/// # Errors
/// As [`Executor::new`](super::Executor::new) for a graph that fails its checks.
pub fn task_io(graph: &GeneratedGraph) -> Result<Vec<TaskIo>, ExecutorError> {
    let proof = prove(graph)?;
    let reads = input_reads(graph, &proof.writes)?;
    let layout = graph.layout();
    let (nin, nout) = (layout.input_len(), layout.output_len());
    let outputs: HashSet<usize> = graph.io_slots(nin..nin + nout).collect();
    let rates: HashSet<usize> = graph.io_slots(nin + layout.n..nin + nout).collect();
    let count = |w: &[usize], r: &HashSet<usize>| w.iter().filter(|s| r.contains(s)).count() as u32;
    Ok(reads
        .into_iter()
        .zip(&proof.writes)
        .map(|((inputs, estimates, gains), w)| TaskIo {
            inputs,
            outputs: count(w, &outputs),
            estimates,
            gains,
            rates: count(w, &rates),
        })
        .collect())
}

/// What the caller's copies of a helper's scalars cost, per scalar, in the graph's cost unit:
/// writing an input into a line the helper read last cycle (`scatter`, until the write is
/// visible) and reading an output the helper wrote (`gather`). Measured apart from the
/// hand-off ([`Calibration::copy_costs_ps`](super::Calibration::copy_costs_ps)), since the
/// caller copies runs of scalars with vector moves, where a task pulls its scalars one by one.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct CopyCosts {
    /// Per input scalar a helper reads, written by the caller before it publishes the cycle.
    pub scatter: u64,
    /// Per output scalar a helper writes, read by the caller at the end of the cycle.
    pub gather: u64,
    /// The first input scalar of each helper instead of `scatter`: a whole line's transfer,
    /// which no other miss overlaps.
    pub scatter_first: u64,
    /// The first output scalar of each helper instead of `gather`.
    pub gather_first: u64,
}

impl CopyCosts {
    /// Every scalar at `comm`'s per-scalar cost, the model's rule before stop 33.
    pub const fn same_as(comm: &CommModel) -> CopyCosts {
        let s = comm.per_scalar;
        CopyCosts { scatter: s, gather: s, scatter_first: s, gather_first: s }
    }

    /// The caller's writes of `scalars` inputs of one helper.
    fn scatter_of(&self, scalars: u64) -> u64 {
        Self::run(scalars, self.scatter_first, self.scatter)
    }

    /// The caller's reads of `scalars` outputs of one helper.
    fn gather_of(&self, scalars: u64) -> u64 {
        Self::run(scalars, self.gather_first, self.gather)
    }

    fn run(scalars: u64, first: u64, rest: u64) -> u64 {
        match scalars {
            0 => 0,
            n => first.saturating_add((n - 1).saturating_mul(rest)),
        }
    }
}

/// The model's account of one cycle ([`predicted_breakdown`]), in the graph's cost unit.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Prediction {
    /// The cycle's length, what [`predicted_cycle`] returns.
    pub cycle: u64,
    /// Per processor of the schedule, processor 0 (the caller) first.
    pub workers: Vec<WorkerPrediction>,
    /// The caller's wait, after its own list, until it has seen every helper's end.
    pub join: u64,
    /// The caller's writes, before it publishes the cycle, of the inputs the helpers read
    /// (their lines in the helpers' caches since the last cycle).
    pub inputs: u64,
    /// The caller's pull of the helpers' outputs, at the end of the cycle.
    pub outputs: u64,
}

/// One processor's share of a [`Prediction`]: where its time goes from the cycle's start.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct WorkerPrediction {
    /// Before its first task can start: for the caller, its writes of the helpers' inputs
    /// ([`Prediction::inputs`]); for a helper, those and one hand-off (it learns of the
    /// cycle from the caller).
    pub start: u64,
    /// In its tasks, the scalars it pulls from other processors included.
    pub run: u64,
    /// Waiting, between its tasks, for predecessors on other processors.
    pub wait: u64,
}

/// Predicted length of one executor cycle of `schedule` under `comm` (see the module
/// documentation), in the graph's cost unit; `io` is [`task_io`]'s answer, or empty to leave
/// the caller's inputs and outputs out. [`predicted_breakdown`] says where the time goes.
pub fn predicted_cycle(graph: &TaskGraph, schedule: &Schedule, comm: &CommModel, io: &[TaskIo]) -> Option<u64> {
    predicted_breakdown(graph, schedule, comm, io).map(|p| p.cycle)
}

/// The executor's cost model of one cycle, worker by worker (arguments as
/// [`predicted_cycle`]): [`predicted_breakdown_at`] with every core at the calibrated speed.
pub fn predicted_breakdown(
    graph: &TaskGraph,
    schedule: &Schedule,
    comm: &CommModel,
    io: &[TaskIo],
) -> Option<Prediction> {
    predicted_breakdown_at(graph, schedule, comm, io, &[])
}

/// As [`predicted_breakdown`], with processor `p`'s task costs multiplied by `slowdown[p]`
/// (1 past its end): for cores that run at other speeds than the one the costs were measured
/// on, as a VM's vCPUs do ([`Calibration::worker_slowdowns`](super::Calibration::worker_slowdowns)).
///
/// Each processor runs its list in order. A task starts once its processor is free and, for
/// each predecessor, its finish has been seen: at once on the same processor, one
/// `comm.latency` later from another one; helpers start one `comm.latency` into the cycle.
/// A task then takes its cost plus `comm.per_scalar` for each scalar it pulls from another
/// processor (edge volumes, and its inputs but the gains if it runs on a helper); the caller
/// first pays `comm.per_scalar` for each such input it writes, and the helpers start one
/// `comm.latency` after that. The caller sees each
/// helper's end one `comm.latency` later, and then pulls all helpers' outputs at
/// `comm.per_scalar` each ([`predicted_breakdown_with`] charges the caller's copies their own
/// measured costs instead). Scattering and
/// gathering on the caller's side are not included. `None` if the schedule does not place
/// every task of `graph` exactly once on its processors, or if its orders deadlock.
pub fn predicted_breakdown_at(
    graph: &TaskGraph,
    schedule: &Schedule,
    comm: &CommModel,
    io: &[TaskIo],
    slowdown: &[f64],
) -> Option<Prediction> {
    predicted_breakdown_with(graph, schedule, comm, CopyCosts::same_as(comm), io, slowdown)
}

/// As [`predicted_breakdown_at`], with the caller's writes of the helpers' inputs and its
/// reads of their outputs at `copies` per scalar instead of `comm.per_scalar` (the helpers'
/// own reads of their inputs stay at `comm.per_scalar`).
pub fn predicted_breakdown_with(
    graph: &TaskGraph,
    schedule: &Schedule,
    comm: &CommModel,
    copies: CopyCosts,
    io: &[TaskIo],
    slowdown: &[f64],
) -> Option<Prediction> {
    let n = graph.len();
    let mut proc_of = vec![usize::MAX; n];
    for slot in &schedule.slots {
        if slot.task >= n || slot.proc >= schedule.procs || proc_of[slot.task] != usize::MAX {
            return None;
        }
        proc_of[slot.task] = slot.proc;
    }
    if proc_of.contains(&usize::MAX) {
        return None;
    }
    let io_of = |t: usize| io.get(t).copied().unwrap_or_default();
    let pull = |scalars: u64| scalars.saturating_mul(comm.per_scalar);
    let mut helpers_read = vec![0u64; schedule.procs];
    for t in (0..n).filter(|&t| proc_of[t] != 0) {
        helpers_read[proc_of[t]] += u64::from(io_of(t).inputs - io_of(t).gains);
    }
    let inputs = helpers_read.iter().map(|&r| copies.scatter_of(r)).fold(0, u64::saturating_add);
    let lists = schedule.assignment();
    let mut finish: Vec<Option<u64>> = vec![None; n];
    let mut free: Vec<u64> =
        (0..lists.len()).map(|p| if p == 0 { inputs } else { inputs.saturating_add(comm.latency) }).collect();
    let mut workers: Vec<WorkerPrediction> =
        free.iter().map(|&start| WorkerPrediction { start, ..WorkerPrediction::default() }).collect();
    let mut outputs = vec![0u64; lists.len()];
    let mut pos = vec![0usize; lists.len()];
    let mut placed = 0;
    while placed < n {
        let before = placed;
        for (p, list) in lists.iter().enumerate() {
            'list: while let Some(&t) = list.get(pos[p]) {
                let (mut start, mut pulled) = (free[p], 0u64);
                for e in &graph.tasks()[t].preds {
                    let Some(f) = finish[e.from] else {
                        break 'list;
                    };
                    if proc_of[e.from] == p {
                        start = start.max(f);
                    } else {
                        start = start.max(f.saturating_add(comm.latency));
                        pulled += u64::from(e.volume);
                    }
                }
                if p != 0 {
                    pulled += u64::from(io_of(t).inputs - io_of(t).gains);
                    outputs[p] += u64::from(io_of(t).outputs);
                }
                let cost = match slowdown.get(p) {
                    Some(&k) => (graph.tasks()[t].cost as f64 * k).round() as u64,
                    None => graph.tasks()[t].cost,
                };
                let run = cost.saturating_add(pull(pulled));
                let end = start.saturating_add(run);
                workers[p].wait += start - free[p];
                workers[p].run += run;
                finish[t] = Some(end);
                free[p] = end;
                pos[p] += 1;
                placed += 1;
            }
        }
        if placed == before {
            return None;
        }
    }
    let seen = (1..lists.len()).filter(|&p| !lists[p].is_empty()).map(|p| free[p].saturating_add(comm.latency));
    let end = seen.fold(free[0], u64::max);
    let pulled = outputs.iter().map(|&w| copies.gather_of(w)).fold(0, u64::saturating_add);
    Some(Prediction { cycle: end.saturating_add(pulled), workers, join: end - free[0], inputs, outputs: pulled })
}
