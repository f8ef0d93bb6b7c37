//! Schedules (Gantt charts): which processor runs each task and when, and the
//! check that a schedule respects precedence, communication delays and
//! processor exclusivity.

use super::comm::CommModel;
use super::error::ScheduleError;
use super::graph::TaskGraph;

/// One task's place in a schedule: it runs on `proc` during `[start, finish)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Slot {
    /// The task.
    pub task: usize,
    /// The processor, in `0..procs`.
    pub proc: usize,
    /// Start time.
    pub start: u64,
    /// Finish time (`start + cost`).
    pub finish: u64,
}

/// A non-preemptive schedule of a task graph on `procs` identical processors.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Schedule {
    /// Number of processors.
    pub procs: usize,
    /// One slot per task; the schedulers of this module emit them in task order.
    pub slots: Vec<Slot>,
    /// Makespan: the latest finish time (0 for an empty graph).
    pub length: u64,
}

impl Schedule {
    /// The tasks of each processor, in start order (slots on processors out
    /// of range are left out; [`validate`](Self::validate) reports them).
    pub fn assignment(&self) -> Vec<Vec<usize>> {
        let mut per_proc: Vec<Vec<&Slot>> = vec![Vec::new(); self.procs];
        for slot in &self.slots {
            if let Some(list) = per_proc.get_mut(slot.proc) {
                list.push(slot);
            }
        }
        per_proc
            .into_iter()
            .map(|mut list| {
                list.sort_by_key(|s| (s.start, s.finish, s.task));
                list.into_iter().map(|s| s.task).collect()
            })
            .collect()
    }

    /// Checks that the schedule is feasible for `graph` under `comm`: every task
    /// appears exactly once with a duration equal to its cost, on an existing
    /// processor; every task starts after each predecessor's finish plus the
    /// communication delay if they are on different processors; tasks on one
    /// processor do not overlap; and `length` is the latest finish.
    ///
    /// # Errors
    /// The first violation found, as a [`ScheduleError`].
    pub fn validate(&self, graph: &TaskGraph, comm: &CommModel) -> Result<(), ScheduleError> {
        let n = graph.len();
        if self.slots.len() != n {
            return Err(ScheduleError::SlotCount { slots: self.slots.len(), tasks: n });
        }
        let mut slot_of: Vec<Option<&Slot>> = vec![None; n];
        for (k, slot) in self.slots.iter().enumerate() {
            match slot_of.get_mut(slot.task) {
                Some(entry @ None) => *entry = Some(slot),
                _ => {
                    return Err(ScheduleError::BadSlotTask { slot: k, task: slot.task });
                }
            }
            if slot.proc >= self.procs {
                return Err(ScheduleError::ProcessorOutOfRange { task: slot.task, proc: slot.proc, procs: self.procs });
            }
            let cost = graph.tasks()[slot.task].cost;
            if slot.start.checked_add(cost) != Some(slot.finish) {
                return Err(ScheduleError::WrongDuration {
                    task: slot.task,
                    start: slot.start,
                    finish: slot.finish,
                    cost,
                });
            }
        }
        // Every task has exactly one slot: n slots, no task twice.
        let slot_of: Vec<&Slot> = slot_of.into_iter().flatten().collect();
        for (to, task) in graph.tasks().iter().enumerate() {
            for edge in &task.preds {
                let pred = slot_of[edge.from];
                let delay = if pred.proc == slot_of[to].proc { 0 } else { comm.delay(edge.volume) };
                let ready = pred.finish.saturating_add(delay);
                if slot_of[to].start < ready {
                    return Err(ScheduleError::Precedence { from: edge.from, to, ready, start: slot_of[to].start });
                }
            }
        }
        for (proc, tasks) in self.assignment().iter().enumerate() {
            for pair in tasks.windows(2) {
                if slot_of[pair[1]].start < slot_of[pair[0]].finish {
                    return Err(ScheduleError::Overlap { proc, first: pair[0], second: pair[1] });
                }
            }
        }
        let actual = self.slots.iter().map(|s| s.finish).max().unwrap_or(0);
        if actual != self.length {
            return Err(ScheduleError::WrongLength { claimed: self.length, actual });
        }
        Ok(())
    }
}
