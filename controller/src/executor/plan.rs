//! From a [`Schedule`] to per-worker plans: each worker's task list in schedule order, the
//! completions it must wait for before each task, and which tasks must publish theirs.
//!
//! Owns the schedule checks the executor relies on (every task placed exactly once, on an
//! existing processor, in per-processor orders that cannot deadlock) and the wait pruning.
//! It does not look at start times: the executor is correct for any order compatible with the
//! precedence, which [`Schedule::validate`] implies but does not require to check here.

use std::sync::atomic::{AtomicU64, Ordering};

use super::ancestry::Ancestry;
use super::error::ExecutorError;
use crate::schedule::Schedule;
use crate::taskgraph::GeneratedGraph;

/// One task of a worker's list.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Step {
    /// The task.
    pub(crate) task: u32,
    /// End of this step's range in [`Plan::waits`] (it starts where the previous one ended).
    pub(crate) waits_end: u32,
    /// Whether another worker waits for this task (it then stores its completion).
    pub(crate) publish: bool,
}

/// What one worker runs every cycle.
#[derive(Clone, Debug, Default)]
pub(crate) struct Plan {
    /// The tasks, in schedule order.
    pub(crate) steps: Box<[Step]>,
    /// Tasks on other workers to wait for, grouped by step.
    pub(crate) waits: Box<[u32]>,
    /// One slot of each 64-byte line of inputs the tasks read, ascending: a helper loads them
    /// all at the start of its cycle (see [`Plan::prefetch`]).
    pub(crate) input_lines: Box<[u32]>,
}

impl Plan {
    /// How many steps wait for another worker before their task.
    pub(crate) fn waiting_steps(&self) -> usize {
        let mut start = 0;
        self.steps
            .iter()
            .filter(|s| {
                let waits = s.waits_end > start;
                start = s.waits_end;
                waits
            })
            .count()
    }

    /// Loads one slot of every line of inputs the list reads, before the first task: the
    /// caller has just written them on its core, and the loads miss. Issued together, the
    /// misses overlap; issued where the generated code first uses each value (right before,
    /// to keep registers free), each would wait on its own, deep inside a task.
    pub(crate) fn prefetch(&self, arena: &[AtomicU64]) {
        let mut sink = 0;
        for &s in &self.input_lines {
            sink ^= arena[s as usize].load(Ordering::Relaxed);
        }
        std::hint::black_box(sink);
    }
}

/// The plans of every processor of `schedule` (processor 0 first), after checking it.
/// `input_lines` is [`proof::input_lines`](super::proof::input_lines)' answer.
pub(crate) fn plans(
    graph: &GeneratedGraph,
    ancestry: &Ancestry,
    schedule: &Schedule,
    input_lines: &[Vec<u32>],
) -> Result<Vec<Plan>, ExecutorError> {
    let n = graph.tasks.len();
    let lists = checked_lists(graph, schedule)?;
    let mut publish = vec![false; n];
    let mut waits: Vec<Vec<u32>> = Vec::with_capacity(lists.len());
    let mut ends: Vec<Vec<u32>> = Vec::with_capacity(lists.len());
    for list in &lists {
        // Tasks known complete at this point of the list: everything that happens-before it.
        let mut known = ancestry.empty_set();
        let (mut w, mut e) = (Vec::new(), Vec::with_capacity(list.len()));
        for &t in list {
            let mut preds: Vec<usize> = graph.tasks[t].preds.iter().map(|&(p, _)| p as usize).collect();
            // Later tasks first: waiting for one makes its ancestors known too.
            preds.sort_unstable_by(|a, b| b.cmp(a));
            for p in preds {
                if !Ancestry::has(&known, p) {
                    w.push(p as u32);
                    publish[p] = true;
                    ancestry.add_closure(p, &mut known);
                }
            }
            ancestry.add_closure(t, &mut known);
            e.push(w.len() as u32);
        }
        waits.push(w);
        ends.push(e);
    }
    Ok(lists
        .iter()
        .zip(waits)
        .zip(ends)
        .map(|((list, w), e)| {
            let mut lines: Vec<u32> = list.iter().flat_map(|&t| input_lines[t].iter().copied()).collect();
            lines.sort_unstable();
            lines.dedup();
            Plan {
                steps: list
                    .iter()
                    .zip(e)
                    .map(|(&t, waits_end)| Step { task: t as u32, waits_end, publish: publish[t] })
                    .collect(),
                waits: w.into_boxed_slice(),
                input_lines: lines.into_boxed_slice(),
            }
        })
        .collect())
}

/// Each processor's task list of `schedule`, after checking that it places every task of
/// `graph` exactly once, on an existing processor, in orders that cannot deadlock.
pub(crate) fn checked_lists(graph: &GeneratedGraph, schedule: &Schedule) -> Result<Vec<Vec<usize>>, ExecutorError> {
    let n = graph.tasks.len();
    if schedule.procs == 0 {
        return Err(ExecutorError::NoProcessor);
    }
    if schedule.slots.len() != n {
        return Err(ExecutorError::SlotCount {
            robot: graph.robot,
            preset: graph.preset,
            slots: schedule.slots.len(),
            tasks: n,
        });
    }
    let mut proc_of = vec![usize::MAX; n];
    for (k, slot) in schedule.slots.iter().enumerate() {
        if slot.task >= n || proc_of[slot.task] != usize::MAX {
            return Err(ExecutorError::BadSlot { slot: k, task: slot.task });
        }
        if slot.proc >= schedule.procs {
            return Err(ExecutorError::ProcessorOutOfRange { task: slot.task, proc: slot.proc, procs: schedule.procs });
        }
        proc_of[slot.task] = slot.proc;
    }
    let lists = schedule.assignment();
    check_deadlock_free(graph, &lists, &proc_of)?;
    Ok(lists)
}

/// Plays the lists as the workers would: each runs its next task once all its predecessors
/// are done. If they get stuck, names a stuck processor, its task, the missing predecessor and
/// where that predecessor's processor is stuck.
fn check_deadlock_free(graph: &GeneratedGraph, lists: &[Vec<usize>], proc_of: &[usize]) -> Result<(), ExecutorError> {
    let mut done = vec![false; graph.tasks.len()];
    let mut pos = vec![0usize; lists.len()];
    let ready = |t: usize, done: &[bool]| graph.tasks[t].preds.iter().all(|&(p, _)| done[p as usize]);
    loop {
        let mut progress = false;
        for (p, list) in lists.iter().enumerate() {
            while pos[p] < list.len() && ready(list[pos[p]], &done) {
                done[list[pos[p]]] = true;
                pos[p] += 1;
                progress = true;
            }
        }
        if !progress {
            break;
        }
    }
    let Some(proc) = (0..lists.len()).find(|&p| pos[p] < lists[p].len()) else {
        return Ok(());
    };
    let task = lists[proc][pos[proc]];
    let pred = graph.tasks[task].preds.iter().map(|&(p, _)| p as usize).find(|&p| !done[p]).unwrap_or(task);
    let blocking = lists[proc_of[pred]][pos[proc_of[pred]]];
    Err(ExecutorError::Deadlock {
        proc,
        task,
        name: graph.tasks[task].name,
        pred,
        pred_name: graph.tasks[pred].name,
        pred_proc: proc_of[pred],
        blocking,
        blocking_name: graph.tasks[blocking].name,
    })
}
