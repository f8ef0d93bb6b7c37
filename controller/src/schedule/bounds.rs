//! Path lengths and lower bounds on the makespan.
//!
//! Everything here ignores communication. Communication only ever delays a
//! task, so a bound on the communication-free problem is a bound for every
//! [`CommModel`](super::CommModel).

use std::time::Instant;

use super::graph::TaskGraph;

/// Level of each task: the longest path (sum of costs) from the task to an
/// exit task, including the task's own cost. This is the CP/MISF priority.
pub fn levels(graph: &TaskGraph) -> Vec<u64> {
    let tasks = graph.tasks();
    let mut level = vec![0u64; tasks.len()];
    for &i in graph.topological_order().iter().rev() {
        let tail = graph.successors(i).iter().map(|&s| level[s]).max().unwrap_or(0);
        level[i] = tail + tasks[i].cost;
    }
    level
}

/// Earliest start ("head") of each task: the longest path from an entry task
/// to the task, excluding the task's own cost.
pub fn earliest_starts(graph: &TaskGraph) -> Vec<u64> {
    let tasks = graph.tasks();
    let mut head = vec![0u64; tasks.len()];
    for &i in graph.topological_order() {
        head[i] = tasks[i].preds.iter().map(|e| head[e.from] + tasks[e.from].cost).max().unwrap_or(0);
    }
    head
}

/// Critical path length: the longest path through the graph (node weights).
pub fn critical_path(graph: &TaskGraph) -> u64 {
    levels(graph).into_iter().max().unwrap_or(0)
}

/// The classic bound `max(CP, ceil(total work / m))`; `m == 0` counts as 1.
pub fn simple_lower_bound(graph: &TaskGraph, m: usize) -> u64 {
    critical_path(graph).max(graph.total_work().div_ceil(m.max(1) as u64))
}

/// Fernandez–Bussell load-density bound; never below [`simple_lower_bound`].
///
/// In any schedule of length `T`, task `i` runs inside its window
/// `[r_i, T - q_i]`, where the head `r_i` is its earliest start and the tail
/// `q_i = level_i - cost_i` the longest path after it. Inside a time interval
/// `[a, b]` it therefore runs for at least
/// `min(cost_i, b - a, r_i + cost_i - a, b - (T - q_i - cost_i))` (clamped at
/// 0): it cannot finish its work before `a` or start it after `b` beyond what
/// its window allows. If those minimal amounts exceed the capacity `m (b - a)`
/// for some interval, no schedule of length `T` exists. The test is run for
/// `a` among the heads and `b` among the deadlines `T - q_i` (on large graphs
/// an evenly spread subset of them, to keep the cost near `4·10^6` task
/// visits per tested `T`; every interval tested gives a valid bound).
///
/// The test may not be monotone in `T`, but it always passes at the optimum
/// `T*` and above (a real schedule of length `T*` fits every window). The
/// search keeps `lo` with "no schedule of length `lo`" proven (initially
/// `simple_lower_bound - 1`) and bisects: if the test fails at `mid`, then
/// `mid < T*` and `lo = mid`. The result `lo + 1` is thus `<= T*`.
pub fn density_lower_bound(graph: &TaskGraph, m: usize) -> u64 {
    density_lower_bound_until(graph, m, None)
}

/// [`density_lower_bound`] that stops bisecting once `deadline` has passed and returns the
/// bound proven so far (never below [`simple_lower_bound`]).
pub fn density_lower_bound_until(graph: &TaskGraph, m: usize, deadline: Option<Instant>) -> u64 {
    let base = simple_lower_bound(graph, m);
    if base == 0 {
        return 0;
    }
    let windows = Windows::new(graph);
    let m = m.max(1) as u128;
    let mut lo = base - 1;
    let mut hi = graph.total_work().max(base);
    while hi - lo > 1 {
        if deadline.is_some_and(|d| Instant::now() >= d) {
            break;
        }
        let mid = lo + (hi - lo) / 2;
        if windows.overloaded(mid, m) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo + 1
}

/// Task visits allowed per density test (intervals tested times tasks).
const WORK_PER_TEST: usize = 4_000_000;

/// The distinct values of `values`, sorted, thinned to at most `keep` evenly
/// spread ones.
fn spread(mut values: Vec<u64>, keep: usize) -> Vec<u64> {
    values.sort_unstable();
    values.dedup();
    if values.len() <= keep {
        return values;
    }
    (0..keep).map(|k| values[k * (values.len() - 1) / (keep - 1)]).collect()
}

/// Heads, costs and tails of the tasks, for the density test.
struct Windows {
    /// `(head, cost, tail)` per task with positive cost.
    tasks: Vec<(u64, u64, u64)>,
    /// Distinct heads, ascending: candidate interval starts.
    starts: Vec<u64>,
    /// Distinct tails: candidate interval ends are `T - tail`.
    tails: Vec<u64>,
}

impl Windows {
    fn new(graph: &TaskGraph) -> Self {
        let heads = earliest_starts(graph);
        let levels = levels(graph);
        let tasks: Vec<(u64, u64, u64)> = graph
            .tasks()
            .iter()
            .enumerate()
            .filter(|(_, t)| t.cost > 0)
            .map(|(i, t)| (heads[i], t.cost, levels[i] - t.cost))
            .collect();
        let keep = (WORK_PER_TEST / tasks.len().max(1)).isqrt().max(2);
        let starts = spread(tasks.iter().map(|t| t.0).collect(), keep);
        let tails = spread(tasks.iter().map(|t| t.2).collect(), keep);
        Self { tasks, starts, tails }
    }

    /// Whether some interval needs more than `m` processors' worth of work if
    /// the schedule has length `horizon` (`horizon >= CP`).
    fn overloaded(&self, horizon: u64, m: u128) -> bool {
        for &a in &self.starts {
            for &tail in &self.tails {
                let b = horizon - tail;
                if b <= a {
                    continue;
                }
                let capacity = m * u128::from(b - a);
                let mut demand = 0u128;
                for &(head, cost, q) in &self.tasks {
                    let latest_start = horizon - q - cost;
                    let forced =
                        cost.min(b - a).min((head + cost).saturating_sub(a)).min(b.saturating_sub(latest_start));
                    demand += u128::from(forced);
                }
                if demand > capacity {
                    return true;
                }
            }
        }
        false
    }
}
