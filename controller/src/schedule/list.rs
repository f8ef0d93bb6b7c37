//! CP/MISF list scheduling (Critical Path / Most Immediate Successors First,
//! Kasahara & Narita 1984): the priority list and the greedy time-driven
//! scheduler that is also DF/IHS's implicit heuristic.

use std::time::Instant;

use super::bounds::levels;
use super::comm::CommModel;
use super::gantt::{Schedule, Slot};
use super::graph::TaskGraph;
use super::state::ListState;

/// The CP/MISF priority list, highest priority first: larger level (longest
/// path to an exit, own cost included) first, ties by more immediate
/// successors, then by lower index.
pub(crate) fn priority_order(graph: &TaskGraph) -> Vec<usize> {
    let level = levels(graph);
    let mut order: Vec<usize> = (0..graph.len()).collect();
    order.sort_by_key(|&i| (std::cmp::Reverse(level[i]), std::cmp::Reverse(graph.successors(i).len()), i));
    order
}

/// CP/MISF list scheduling on `m` identical processors (`m == 0` counts as 1).
///
/// Time-driven: whenever processors are free, the lowest-index free processor
/// takes the highest-priority task that can start on it now, i.e. whose
/// predecessors have finished and, under `comm`, whose input data has
/// arrived on that processor (data from a predecessor on another processor
/// arrives `comm.delay(volume)` after its finish). A free processor with
/// nothing to start stays idle until the next event (a processor becoming
/// free or data arriving). Without communication this is the classic CP/MISF.
pub fn cp_misf(graph: &TaskGraph, m: usize, comm: &CommModel) -> Schedule {
    cp_misf_until(graph, m, comm, None).expect("no deadline")
}

/// [`cp_misf`] that gives up (`None`) once `deadline` has passed: on a large graph its
/// priority scans are quadratic.
pub fn cp_misf_until(graph: &TaskGraph, m: usize, comm: &CommModel, deadline: Option<Instant>) -> Option<Schedule> {
    let order = priority_order(graph);
    let mut state = ListState::new(graph, m.clamp(1, graph.len().max(1)), *comm);
    let mut decisions = 0u32;
    while let Some((p, t)) = state.decision() {
        decisions = decisions.wrapping_add(1);
        if decisions.is_multiple_of(64) && deadline.is_some_and(|d| Instant::now() >= d) {
            return None;
        }
        match order.iter().find(|&&i| state.can_start(i, p, t)) {
            Some(&i) => state.place(i, p),
            // Some data is always still to arrive when nothing can start.
            None if state.wait(&[p]) => {}
            None => break,
        }
    }
    Some(state.to_schedule())
}

/// Every task on processor 0, in topological order: no data crosses processors, so the length
/// is the total work under any communication model. Always feasible, and never worse than the
/// one-processor optimum, so a search on `m` processors that starts from it never returns a
/// schedule longer than one processor's.
pub fn serial(graph: &TaskGraph, m: usize) -> Schedule {
    let mut slots = vec![Slot { task: 0, proc: 0, start: 0, finish: 0 }; graph.len()];
    let mut time = 0;
    for &i in graph.topological_order() {
        let cost = graph.tasks()[i].cost;
        slots[i] = Slot { task: i, proc: 0, start: time, finish: time + cost };
        time += cost;
    }
    Schedule { procs: m.clamp(1, graph.len().max(1)), slots, length: time }
}

/// The schedule that runs each processor's `lists[p]` in that order, every task as early as
/// its processor and its data (under `comm`) allow: how a fixed assignment, such as whole links
/// per worker, plays out. `None` if the lists do not hold every task exactly once, or if their
/// orders deadlock.
pub fn from_lists(graph: &TaskGraph, lists: &[Vec<usize>], comm: &CommModel) -> Option<Schedule> {
    let n = graph.len();
    let mut proc_of = vec![usize::MAX; n];
    for (p, list) in lists.iter().enumerate() {
        for &t in list {
            if t >= n || proc_of[t] != usize::MAX {
                return None;
            }
            proc_of[t] = p;
        }
    }
    if proc_of.contains(&usize::MAX) {
        return None;
    }
    let mut finish: Vec<Option<u64>> = vec![None; n];
    let mut slots = vec![Slot { task: 0, proc: 0, start: 0, finish: 0 }; n];
    let (mut pos, mut free) = (vec![0usize; lists.len()], vec![0u64; lists.len()]);
    let mut placed = 0;
    while placed < n {
        let mut progress = false;
        for (p, list) in lists.iter().enumerate() {
            while let Some(&t) = list.get(pos[p]) {
                let ready = graph.tasks()[t].preds.iter().try_fold(free[p], |at, e| {
                    let f = finish[e.from]?;
                    Some(at.max(if proc_of[e.from] == p { f } else { f.saturating_add(comm.delay(e.volume)) }))
                });
                let Some(start) = ready else { break };
                let end = start + graph.tasks()[t].cost;
                slots[t] = Slot { task: t, proc: p, start, finish: end };
                (finish[t], free[p], pos[p], placed, progress) = (Some(end), end, pos[p] + 1, placed + 1, true);
            }
        }
        if !progress {
            return None;
        }
    }
    let length = slots.iter().map(|s| s.finish).max().unwrap_or(0);
    Some(Schedule { procs: lists.len().max(1), slots, length })
}
