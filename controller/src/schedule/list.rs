//! CP/MISF list scheduling (Critical Path / Most Immediate Successors First,
//! Kasahara & Narita 1984): the priority list and the greedy time-driven
//! scheduler that is also DF/IHS's implicit heuristic.

use super::bounds::levels;
use super::comm::CommModel;
use super::gantt::Schedule;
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
    let order = priority_order(graph);
    let mut state = ListState::new(graph, m.max(1), *comm);
    while let Some((p, t)) = state.decision() {
        match order.iter().find(|&&i| state.can_start(i, p, t)) {
            Some(&i) => state.place(i, p),
            // Some data is always still to arrive when nothing can start.
            None if state.wait(&[p]) => {}
            None => break,
        }
    }
    state.to_schedule()
}
