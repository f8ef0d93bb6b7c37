//! DF/IHS (Depth-First / Implicit Heuristic Search, Kasahara & Narita 1984):
//! depth-first branch and bound over time-driven list-scheduling decisions,
//! with CP/MISF as the implicit heuristic.
//!
//! # Search tree
//! A node is a partial schedule ([`ListState`]). Its branches are the
//! decisions of the decision processor `p` (lowest-index processor free at the
//! current time `t`): start a task that can start on `p` at `t`, in CP/MISF
//! priority order, and finally *wait* (leave `p` idle; when every free
//! processor waits, time advances to the next event). The first branch of
//! every node is CP/MISF's choice, so the first leaf is the CP/MISF schedule
//! and the order of branches is the heuristic's.
//!
//! # Completeness
//! Every left-justified schedule (each task starts as soon as its processor
//! and its data allow) is a leaf of the tree: follow it from the root; at each
//! node, if `p`'s next task in it starts at `t` and can start, take that
//! branch, otherwise take the wait branch. The next event is never later than
//! the next start (see [`state`](super::state)); a task blocked only by a
//! zero-cost predecessor that starts at `t` elsewhere becomes startable when
//! that predecessor is placed, which wakes the waiting processors up. Every
//! schedule can be left-justified without growing, so the tree contains an
//! optimum, including schedules that are not non-delay (the wait branch
//! deliberately keeps a processor idle while a task is available).
//!
//! # Pruning
//! * Bound: a node is cut when a lower bound on every completion reaches the
//!   incumbent. It is the largest of: the makespan so far; for every unplaced
//!   task, its earliest possible start (data arrival on the free processors,
//!   propagated along unplaced predecessors) plus its level; the remaining
//!   work poured into the processors from their free times; the same for the
//!   tasks that cannot start before `x`, poured from `max(free, x)`; and for
//!   the tasks followed by a path of length at least `y`, poured from the
//!   free times, plus `y`.
//! * Symmetry: call a processor *blank* at `t` if where its tasks ran no
//!   longer matters: without communication always; with communication when
//!   each of its tasks has all successors placed or its data already on
//!   every processor by `t`. The futures of blank processors free at `t` can
//!   be swapped, so between two zero-cost placements the positive-cost tasks
//!   started at `t` on blank processors must come in increasing priority
//!   rank, and once a blank processor waits at `t` every blank processor
//!   free at `t` waits too (unless a zero-cost task is ready, whose
//!   placement could wake them up).
//! * Dominance: see [`memo`](super::memo). A state is stored when its subtree
//!   is finished, and only if no processor waits and no symmetry restriction
//!   is active, so that its subtree covers every completion of the state.
//!   With communication the rule matches processors one to one and requires
//!   in-flight data to come from the same processor, which keeps it valid.
//!
//! The search stops when the incumbent reaches the global lower bound
//! ([`density_lower_bound`]), when the tree is exhausted (the incumbent is
//! then optimal), or when the budget runs out. States are never copied: the
//! partial schedule is O(n + m), and the undo log and the depth-first path
//! hold O(m) words per decision on the path (at most n starts plus the
//! waits); the memo has a fixed memory cap.

use std::time::{Duration, Instant};

use super::bounds::{density_lower_bound_until, levels};
use super::comm::{CommModel, max_delays};
use super::gantt::Schedule;
use super::graph::TaskGraph;
use super::list::{cp_misf_until, priority_order, serial};
use super::memo::{DominanceMemo, PlacedSet};
use super::state::ListState;

/// Limits on a search; `None` means unlimited.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Budget {
    /// Maximum number of search nodes visited.
    pub max_nodes: Option<u64>,
    /// Maximum wall-clock time.
    pub max_time: Option<Duration>,
}

impl Budget {
    /// No limit: the search runs until it proves optimality.
    pub const UNLIMITED: Self = Self { max_nodes: None, max_time: None };

    /// A node limit only.
    pub const fn nodes(max_nodes: u64) -> Self {
        Self { max_nodes: Some(max_nodes), max_time: None }
    }

    /// A time limit only.
    pub const fn time(max_time: Duration) -> Self {
        Self { max_nodes: None, max_time: Some(max_time) }
    }
}

/// Why a search stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum StopReason {
    /// The schedule's length equals the global lower bound: optimal.
    ProvedLowerBound,
    /// The whole search tree was explored: the schedule is optimal.
    Exhausted,
    /// The node budget ran out.
    NodeBudget,
    /// The time budget ran out.
    TimeBudget,
}

/// Outcome of [`df_ihs`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SearchResult {
    /// The best schedule found (never longer than CP/MISF's, nor than all tasks on one processor).
    pub schedule: Schedule,
    /// The best proven lower bound on the optimal length (equal to the
    /// schedule's length when `optimal`).
    pub lower_bound: u64,
    /// Whether the schedule is proven optimal.
    pub optimal: bool,
    /// Why the search stopped.
    pub stop: StopReason,
    /// Search nodes visited.
    pub nodes: u64,
    /// Wall-clock time spent, CP/MISF and bounds included.
    pub elapsed: Duration,
    /// Length of the initial incumbent: CP/MISF's, or the one-processor schedule's if that is
    /// shorter or CP/MISF did not finish within the budget.
    pub initial_length: u64,
    /// Length of the CP/MISF schedule, if it finished within the budget.
    pub cpmisf_length: Option<u64>,
}

/// Tuning of [`df_ihs_with`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SearchOptions {
    /// Prune the symmetry of interchangeable ("blank") processors.
    pub symmetry: bool,
    /// Memory for the dominance memo in bytes; below 8 KiB the memo is off.
    pub memo_bytes: usize,
}

impl Default for SearchOptions {
    /// Symmetry pruning on, a 32 MiB dominance memo.
    fn default() -> Self {
        Self { symmetry: true, memo_bytes: 32 << 20 }
    }
}

/// DF/IHS with the default [`SearchOptions`]; see the module documentation.
pub fn df_ihs(graph: &TaskGraph, m: usize, comm: &CommModel, budget: Budget) -> SearchResult {
    df_ihs_with(graph, m, comm, budget, &SearchOptions::default())
}

/// DF/IHS on `m` processors (`m == 0` counts as 1, more than the task count as the task count)
/// under `comm`, within `budget` (which bounds everything: CP/MISF and the bounds too), tuned by
/// `options`.
pub fn df_ihs_with(
    graph: &TaskGraph,
    m: usize,
    comm: &CommModel,
    budget: Budget,
    options: &SearchOptions,
) -> SearchResult {
    let started = Instant::now();
    let deadline = budget.max_time.map(|d| started + d);
    // More processors than tasks change nothing; they would only cost memory and time.
    let m = m.clamp(1, graph.len().max(1));
    // The incumbent starts as the better of CP/MISF (if it finishes within the budget) and
    // everything on one processor: the search never returns worse than one processor's optimum.
    let serial = serial(graph, m);
    let list = cp_misf_until(graph, m, comm, deadline);
    let cpmisf_length = list.as_ref().map(|l| l.length);
    let initial = match list {
        Some(list) if list.length <= serial.length => list,
        _ => serial,
    };
    let initial_length = initial.length;
    let lower_bound = density_lower_bound_until(graph, m, deadline);
    let mut search = Search {
        graph,
        state: ListState::new(graph, m, *comm),
        order: priority_order(graph),
        level: levels(graph),
        est: vec![0; graph.len()],
        free: Vec::with_capacity(m),
        window: Vec::with_capacity(graph.len()),
        max_delay: max_delays(graph, comm),
        waiters: Vec::with_capacity(m),
        symmetry: options.symmetry,
        placed: PlacedSet::new(graph.len()),
        memo: DominanceMemo::new(graph, comm, options.memo_bytes),
        lower_bound,
        incumbent: initial_length,
        best: initial,
        nodes: 0,
        budget,
        started,
        stop: None,
    };
    if search.incumbent <= lower_bound {
        search.stop = Some(StopReason::ProvedLowerBound);
    } else if deadline.is_some_and(|d| Instant::now() >= d) {
        search.stop = Some(StopReason::TimeBudget);
    } else {
        search.run();
    }
    let stop = search.stop.unwrap_or(StopReason::Exhausted);
    let optimal = matches!(stop, StopReason::ProvedLowerBound | StopReason::Exhausted);
    SearchResult {
        lower_bound: if optimal { search.incumbent } else { lower_bound },
        schedule: search.best,
        optimal,
        stop,
        nodes: search.nodes,
        elapsed: started.elapsed(),
        initial_length,
        cpmisf_length,
    }
}

/// Restriction on positive-cost tasks started at `time` (symmetry pruning):
/// their priority rank must be at least `min_rank`.
#[derive(Debug, Clone, Copy)]
struct SameTime {
    time: u64,
    min_rank: usize,
}

/// The decision that led from a node to its child.
#[derive(Debug, Clone, Copy)]
enum Branch {
    /// The task of priority rank `rank` was started.
    Start { task: usize, rank: usize },
    /// The decision processor waited.
    Wait,
}

/// A node on the depth-first path and where its enumeration of branches is.
#[derive(Debug, Clone, Copy)]
struct Node {
    /// How the node was reached from its parent (`None` at the root).
    via: Option<Branch>,
    /// Decision processor and current time.
    proc: usize,
    time: u64,
    /// Lower bound on the node's completions.
    bound: u64,
    /// Symmetry restriction in force at this time, if any.
    same_time: Option<SameTime>,
    /// Whether the decision processor is interchangeable with the other
    /// blank processors (symmetry pruning applies to it).
    blank: bool,
    /// Smallest rank a positive-cost task may have (symmetry).
    min_rank: usize,
    /// Next priority rank to try.
    next_rank: usize,
    /// Whether the wait branch has been taken.
    waited: bool,
    /// Whether the finished node may be stored in the dominance memo.
    memorable: bool,
}

/// The search: the partial schedule plus everything the pruning needs.
struct Search<'g> {
    graph: &'g TaskGraph,
    state: ListState<'g>,
    /// CP/MISF priority list (rank -> task).
    order: Vec<usize>,
    level: Vec<u64>,
    /// Earliest possible starts of unplaced tasks (scratch of the bound).
    est: Vec<u64>,
    /// Sorted free times (scratch of the bound).
    free: Vec<u64>,
    /// `(earliest start, cost, tail)` of the unplaced tasks (scratch of the bound).
    window: Vec<(u64, u64, u64)>,
    /// Largest communication delay of each task's outgoing edges.
    max_delay: Vec<u64>,
    /// Processors to wait together (scratch of the wait branch).
    waiters: Vec<usize>,
    symmetry: bool,
    placed: PlacedSet,
    memo: Option<DominanceMemo>,
    lower_bound: u64,
    incumbent: u64,
    best: Schedule,
    nodes: u64,
    budget: Budget,
    started: Instant,
    stop: Option<StopReason>,
}

impl Search<'_> {
    /// Depth-first search from the empty schedule, with an explicit path
    /// (depth is the number of decisions, which may be large).
    fn run(&mut self) {
        let mut path: Vec<Node> = Vec::new();
        if let Some(root) = self.open(None, None) {
            path.push(root);
        }
        while let Some(node) = path.last_mut() {
            let branch = if self.incumbent > node.bound { self.next_branch(node) } else { None };
            match branch {
                Some(branch) => {
                    let same_time = match branch {
                        Branch::Start { task, .. } if self.graph.tasks()[task].cost == 0 => None,
                        Branch::Start { rank, .. } if node.blank => {
                            Some(SameTime { time: node.time, min_rank: rank + 1 })
                        }
                        Branch::Wait if node.blank => Some(SameTime { time: node.time, min_rank: usize::MAX }),
                        _ => node.same_time,
                    };
                    match self.open(Some(branch), same_time) {
                        Some(child) => path.push(child),
                        None => self.retract(branch),
                    }
                }
                None => {
                    let node = *node;
                    path.pop();
                    if node.memorable
                        && let Some(memo) = &mut self.memo
                    {
                        memo.insert(self.graph, &self.placed, &self.state);
                    }
                    if let Some(branch) = node.via {
                        self.retract(branch);
                    }
                }
            }
            if self.stop.is_some() {
                return;
            }
        }
    }

    /// Enters the current state, reached by `via`: counts it, handles leaves,
    /// bounds and dominance. Returns the node if its branches are to be
    /// explored.
    fn open(&mut self, via: Option<Branch>, same_time: Option<SameTime>) -> Option<Node> {
        if self.out_of_budget() {
            return None;
        }
        if self.state.is_complete() {
            self.leaf();
            return None;
        }
        let (proc, time) = self.state.decision()?;
        let bound = self.bound(time);
        if bound >= self.incumbent {
            return None;
        }
        if let Some(memo) = &mut self.memo
            && memo.dominated(&self.placed, &self.state)
        {
            return None;
        }
        let same_time = same_time.filter(|s| self.symmetry && s.time == time);
        let blank = self.symmetry && self.is_blank(proc, time);
        Some(Node {
            via,
            proc,
            time,
            bound,
            same_time,
            blank,
            min_rank: if blank { same_time.map_or(0, |s| s.min_rank) } else { 0 },
            next_rank: 0,
            waited: false,
            memorable: same_time.is_none() && !self.state.any_waiting(),
        })
    }

    /// Applies the node's next branch to the state, if any is left: the next
    /// startable task in priority order, then the wait.
    fn next_branch(&mut self, node: &mut Node) -> Option<Branch> {
        let (p, t) = (node.proc, node.time);
        while node.next_rank < self.order.len() {
            let rank = node.next_rank;
            node.next_rank += 1;
            let task = self.order[rank];
            let cost = self.graph.tasks()[task].cost;
            if (cost == 0 || rank >= node.min_rank) && self.state.can_start(task, p, t) {
                self.state.place(task, p);
                self.placed.toggle(task);
                return Some(Branch::Start { task, rank });
            }
        }
        if node.waited {
            return None;
        }
        node.waited = true;
        let mut waiters = std::mem::take(&mut self.waiters);
        waiters.clear();
        waiters.push(p);
        if node.blank && !self.zero_cost_ready() {
            for q in 0..self.state.free_times().len() {
                if q != p && self.state.free_times()[q] == t && self.is_blank(q, t) {
                    waiters.push(q);
                }
            }
        }
        let waited = self.state.wait(&waiters);
        self.waiters = waiters;
        waited.then_some(Branch::Wait)
    }

    /// Whether the placed tasks of processor `p` no longer matter for where
    /// data is at time `t` (every one has all its successors placed or its
    /// data on every processor by `t`), so that `p` is interchangeable with
    /// any other such processor free at `t`.
    fn is_blank(&self, p: usize, t: u64) -> bool {
        let state = &self.state;
        state.free_comm()
            || (0..self.graph.len()).all(|k| {
                !state.is_scheduled(k)
                    || state.proc_of(k) != p
                    || state.finish_of(k).saturating_add(self.max_delay[k]) <= t
                    || self.graph.successors(k).iter().all(|&s| state.is_scheduled(s))
            })
    }

    /// Undoes `branch`.
    fn retract(&mut self, branch: Branch) {
        if let Branch::Start { task, .. } = branch {
            self.placed.toggle(task);
        }
        self.state.undo();
    }

    /// Counts the node; records and returns whether the budget ran out.
    fn out_of_budget(&mut self) -> bool {
        self.nodes += 1;
        if self.budget.max_nodes.is_some_and(|max| self.nodes > max) {
            self.nodes -= 1;
            self.stop = Some(StopReason::NodeBudget);
        } else if self.nodes.is_multiple_of(256)
            && self.budget.max_time.is_some_and(|max| self.started.elapsed() >= max)
        {
            self.stop = Some(StopReason::TimeBudget);
        }
        self.stop.is_some()
    }

    /// A complete schedule: keep it if it improves the incumbent.
    fn leaf(&mut self) {
        let length = self.state.makespan();
        if length < self.incumbent {
            self.incumbent = length;
            self.best = self.state.to_schedule();
            if length <= self.lower_bound {
                self.stop = Some(StopReason::ProvedLowerBound);
            }
        }
    }

    /// Whether a zero-cost task is ready (then waits stay individual, since
    /// placing it can wake waiting processors up).
    fn zero_cost_ready(&self) -> bool {
        self.graph.tasks().iter().enumerate().any(|(i, task)| task.cost == 0 && self.state.is_ready(i))
    }

    /// Lower bound on every completion of the current state at time `t`
    /// (may stop early once it reaches the incumbent).
    fn bound(&mut self, t: u64) -> u64 {
        let state = &self.state;
        self.free.clear();
        self.free.extend_from_slice(state.free_times());
        self.free.sort_unstable();
        let mut bound = state.makespan().max(water_level(&self.free, 0, state.remaining_work()));
        let tasks = self.graph.tasks();
        let m = self.free.len();
        self.window.clear();
        for &i in self.graph.topological_order() {
            if bound >= self.incumbent {
                return bound;
            }
            if state.is_scheduled(i) {
                continue;
            }
            let est = if !state.is_ready(i) {
                tasks[i]
                    .preds
                    .iter()
                    .map(|e| {
                        if state.is_scheduled(e.from) {
                            state.finish_of(e.from)
                        } else {
                            self.est[e.from].saturating_add(tasks[e.from].cost)
                        }
                    })
                    .fold(t, u64::max)
            } else if state.free_comm() {
                t.max(state.data_ready(i, 0))
            } else {
                (0..m).map(|q| state.free_times()[q].max(state.data_ready(i, q))).min().unwrap_or(t)
            };
            self.est[i] = est;
            bound = bound.max(est.saturating_add(self.level[i]));
            if tasks[i].cost > 0 {
                self.window.push((est, tasks[i].cost, self.level[i] - tasks[i].cost));
            }
        }
        // The tasks that cannot start before `x` must be done after `x`.
        self.window.sort_unstable_by_key(|w| std::cmp::Reverse(w.0));
        let mut work = 0;
        for k in 0..self.window.len() {
            work += self.window[k].1;
            let x = self.window[k].0;
            if self.window.get(k + 1).is_none_or(|next| next.0 != x) {
                bound = bound.max(water_level(&self.free, x, work));
            }
        }
        // The tasks followed by a path of length `y` must be done `y` before the end.
        self.window.sort_unstable_by_key(|w| std::cmp::Reverse(w.2));
        let mut work = 0;
        for k in 0..self.window.len() {
            work += self.window[k].1;
            let y = self.window[k].2;
            if self.window.get(k + 1).is_none_or(|next| next.2 != y) {
                bound = bound.max(water_level(&self.free, 0, work).saturating_add(y));
            }
        }
        bound
    }
}

/// Smallest `C` such that processors free from `max(free, floor)` can do
/// `work` units of work by `C` (water filling); `free` is sorted.
fn water_level(free: &[u64], floor: u64, work: u64) -> u64 {
    if work == 0 {
        return 0;
    }
    let mut sum = u128::from(work);
    for k in 0..free.len() {
        sum += u128::from(free[k].max(floor));
        let level = sum.div_ceil(k as u128 + 1);
        if free.get(k + 1).is_none_or(|&next| level <= u128::from(next.max(floor))) {
            return u64::try_from(level).unwrap_or(u64::MAX);
        }
    }
    0
}
