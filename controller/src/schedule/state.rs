//! The time-driven list-scheduling state shared by CP/MISF and DF/IHS: a
//! partial schedule that grows by decisions at the earliest processor free
//! time, with an undo log so that the search never copies states.
//!
//! At every step the current time `t` is the smallest processor free time and
//! the *decision processor* is the lowest-index processor that is free at `t`
//! and not waiting. It either starts a task that can start on it at `t` (all
//! predecessors placed and their data arrived), or it *waits*. A waiting
//! processor is skipped until a zero-cost task is placed at `t` (which can
//! make new tasks startable at `t`, so every waiting flag is cleared), or
//! until every processor still free at `t` waits; then all of them advance to
//! the next event: the earliest time after `t` at which a busy processor
//! becomes free or the data of a ready task arrives on one of them.
//!
//! Jumping to the next event loses no schedule worth having: in a
//! left-justified schedule (each task starts as soon as its processor and its
//! data allow) the earliest start `u > t` among the unplaced tasks is either
//! the free time of a busy processor or the data arrival time, on the
//! processor that runs it, of a task whose predecessors are all placed.

use super::comm::CommModel;
use super::gantt::{Schedule, Slot};
use super::graph::TaskGraph;

/// One undoable step.
#[derive(Debug, Clone, Copy)]
enum Step {
    /// `task` was placed; `makespan` is the makespan before; `saved`
    /// processor states were pushed on the processor log.
    Place { task: usize, makespan: u64, saved: usize },
    /// A wait (possibly with an advance); `saved` processor states pushed.
    Wait { saved: usize },
}

/// A partial schedule under construction (see the module documentation).
#[derive(Debug)]
pub(crate) struct ListState<'g> {
    graph: &'g TaskGraph,
    comm: CommModel,
    free_comm: bool,
    proc: Vec<usize>,
    start: Vec<u64>,
    finish: Vec<u64>,
    scheduled: Vec<bool>,
    missing_preds: Vec<usize>,
    free: Vec<u64>,
    waiting: Vec<bool>,
    done: usize,
    makespan: u64,
    remaining_work: u64,
    steps: Vec<Step>,
    /// Saved `(processor, free time, waiting)` for undo.
    saved: Vec<(usize, u64, bool)>,
}

impl<'g> ListState<'g> {
    /// The empty schedule on `m >= 1` processors.
    pub(crate) fn new(graph: &'g TaskGraph, m: usize, comm: CommModel) -> Self {
        let n = graph.len();
        Self {
            graph,
            comm,
            free_comm: comm.is_free(),
            proc: vec![0; n],
            start: vec![0; n],
            finish: vec![0; n],
            scheduled: vec![false; n],
            missing_preds: graph.tasks().iter().map(|t| t.preds.len()).collect(),
            free: vec![0; m],
            waiting: vec![false; m],
            done: 0,
            makespan: 0,
            remaining_work: graph.total_work(),
            steps: Vec::new(),
            saved: Vec::new(),
        }
    }

    /// Whether every task is placed.
    pub(crate) fn is_complete(&self) -> bool {
        self.done == self.graph.len()
    }

    /// The current time: the earliest processor free time.
    pub(crate) fn time(&self) -> u64 {
        self.free.iter().copied().min().unwrap_or(0)
    }

    /// The decision processor and the current time, or `None` when complete.
    pub(crate) fn decision(&self) -> Option<(usize, u64)> {
        if self.is_complete() {
            return None;
        }
        let t = self.time();
        (0..self.free.len()).find(|&q| self.free[q] == t && !self.waiting[q]).map(|q| (q, t))
    }

    /// Whether task `i` is unplaced and all its predecessors are placed.
    pub(crate) fn is_ready(&self, i: usize) -> bool {
        !self.scheduled[i] && self.missing_preds[i] == 0
    }

    /// When the data of all placed predecessors of `i` is available on `p`.
    pub(crate) fn data_ready(&self, i: usize, p: usize) -> u64 {
        self.graph.tasks()[i]
            .preds
            .iter()
            .filter(|e| self.scheduled[e.from])
            .map(|e| {
                let k = e.from;
                if self.free_comm || self.proc[k] == p {
                    self.finish[k]
                } else {
                    self.finish[k].saturating_add(self.comm.delay(e.volume))
                }
            })
            .max()
            .unwrap_or(0)
    }

    /// Whether task `i` can start on processor `p` at time `t`.
    pub(crate) fn can_start(&self, i: usize, p: usize, t: u64) -> bool {
        self.is_ready(i) && self.data_ready(i, p) <= t
    }

    /// Starts task `i` on processor `p` at `p`'s free time.
    pub(crate) fn place(&mut self, i: usize, p: usize) {
        let saved_before = self.saved.len();
        self.saved.push((p, self.free[p], self.waiting[p]));
        let cost = self.graph.tasks()[i].cost;
        let start = self.free[p];
        let finish = start.saturating_add(cost);
        self.proc[i] = p;
        self.start[i] = start;
        self.finish[i] = finish;
        self.scheduled[i] = true;
        for &s in self.graph.successors(i) {
            self.missing_preds[s] -= 1;
        }
        self.free[p] = finish;
        if cost == 0 {
            for q in 0..self.waiting.len() {
                if self.waiting[q] {
                    self.saved.push((q, self.free[q], true));
                    self.waiting[q] = false;
                }
            }
        } else {
            // `p` left time `start`; being busy, it provides a next event, so
            // settling cannot fail here.
            self.settle(start);
        }
        self.steps.push(Step::Place { task: i, makespan: self.makespan, saved: self.saved.len() - saved_before });
        self.done += 1;
        self.makespan = self.makespan.max(finish);
        self.remaining_work -= cost;
    }

    /// Lets the processors `procs` that are free at the current time wait.
    ///
    /// Returns `false`, leaving the state unchanged, if the waits would leave
    /// nothing that can ever happen (no next event): a dead end.
    pub(crate) fn wait(&mut self, procs: &[usize]) -> bool {
        let t = self.time();
        let saved_before = self.saved.len();
        for &q in procs {
            if self.free[q] == t && !self.waiting[q] {
                self.saved.push((q, t, false));
                self.waiting[q] = true;
            }
        }
        if !self.settle(t) {
            self.restore(saved_before);
            return false;
        }
        self.steps.push(Step::Wait { saved: self.saved.len() - saved_before });
        true
    }

    /// If every processor free at `t` waits, advances them all to the next
    /// event (saving their states). Returns `false`, changing nothing, if
    /// there is no next event.
    fn settle(&mut self, t: u64) -> bool {
        let stuck = (0..self.free.len()).any(|q| self.free[q] == t)
            && (0..self.free.len()).all(|q| self.free[q] != t || self.waiting[q]);
        if !stuck {
            return true;
        }
        let Some(next) = self.next_event(t) else {
            return false;
        };
        for q in 0..self.free.len() {
            if self.free[q] == t {
                self.saved.push((q, t, true));
                self.free[q] = next;
                self.waiting[q] = false;
            }
        }
        true
    }

    /// The earliest time after `t` at which a processor becomes free or the
    /// data of a ready task arrives on a processor waiting at `t`.
    fn next_event(&self, t: u64) -> Option<u64> {
        let busy = self.free.iter().copied().filter(|&f| f > t).min();
        let waiting: Vec<usize> = (0..self.free.len()).filter(|&q| self.waiting[q] && self.free[q] == t).collect();
        let arrivals = (0..self.graph.len())
            .filter(|&i| self.is_ready(i))
            .flat_map(|i| waiting.iter().map(move |&q| (i, q)))
            .map(|(i, q)| self.data_ready(i, q))
            .filter(|&r| r > t)
            .min();
        match (busy, arrivals) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        }
    }

    /// Undoes the last [`place`](Self::place) or successful
    /// [`wait`](Self::wait).
    pub(crate) fn undo(&mut self) {
        match self.steps.pop() {
            Some(Step::Place { task, makespan, saved }) => {
                self.restore(self.saved.len() - saved);
                self.scheduled[task] = false;
                for &s in self.graph.successors(task) {
                    self.missing_preds[s] += 1;
                }
                self.done -= 1;
                self.makespan = makespan;
                self.remaining_work += self.graph.tasks()[task].cost;
            }
            Some(Step::Wait { saved }) => self.restore(self.saved.len() - saved),
            None => {}
        }
    }

    /// Pops saved processor states down to `len`, restoring them (latest first).
    fn restore(&mut self, len: usize) {
        while self.saved.len() > len {
            if let Some((q, free, waiting)) = self.saved.pop() {
                self.free[q] = free;
                self.waiting[q] = waiting;
            }
        }
    }

    /// Whether task `i` is placed.
    pub(crate) fn is_scheduled(&self, i: usize) -> bool {
        self.scheduled[i]
    }

    /// Processor of a placed task.
    pub(crate) fn proc_of(&self, i: usize) -> usize {
        self.proc[i]
    }

    /// Finish time of a placed task.
    pub(crate) fn finish_of(&self, i: usize) -> u64 {
        self.finish[i]
    }

    /// Free times of the processors.
    pub(crate) fn free_times(&self) -> &[u64] {
        &self.free
    }

    /// Whether some processor is waiting.
    pub(crate) fn any_waiting(&self) -> bool {
        self.waiting.iter().any(|&w| w)
    }

    /// Latest finish time of the placed tasks.
    pub(crate) fn makespan(&self) -> u64 {
        self.makespan
    }

    /// Total cost of the unplaced tasks.
    pub(crate) fn remaining_work(&self) -> u64 {
        self.remaining_work
    }

    /// Whether the communication model is free.
    pub(crate) fn free_comm(&self) -> bool {
        self.free_comm
    }

    /// The placed tasks as a schedule (complete once [`is_complete`](Self::is_complete)).
    pub(crate) fn to_schedule(&self) -> Schedule {
        Schedule {
            procs: self.free.len(),
            slots: (0..self.graph.len())
                .filter(|&i| self.scheduled[i])
                .map(|i| Slot { task: i, proc: self.proc[i], start: self.start[i], finish: self.finish[i] })
                .collect(),
            length: self.makespan,
        }
    }
}
