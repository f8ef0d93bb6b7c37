//! The executor's error type: every way building or stepping an [`Executor`](super::Executor)
//! can fail, each message saying what to do about it.
//!
//! Owns only [`ExecutorError`]; the calibration file has its own
//! [`CalibrationError`](super::CalibrationError).

use thiserror::Error;

use crate::schedule::ScheduleError;

/// Why an executor could not be built, or a control cycle could not be run.
#[derive(Debug, Error)]
pub enum ExecutorError {
    /// The generated task table is not a valid task graph.
    #[error(
        "robot `{robot}`, preset `{preset}`: the generated task table is not a valid task graph ({source}); regenerate it with `cargo build`"
    )]
    Graph {
        /// Robot name.
        robot: &'static str,
        /// Preset name.
        preset: &'static str,
        /// What the scheduler's graph check found.
        #[source]
        source: ScheduleError,
    },
    /// A task's predecessor does not come before it in the table.
    #[error(
        "task {task} `{name}` has predecessor {pred}, which does not come before it; generated tables are in a topological order: regenerate it with `cargo build`"
    )]
    NotTopological {
        /// The task.
        task: usize,
        /// Its name.
        name: &'static str,
        /// The predecessor.
        pred: usize,
    },
    /// The graph's map of inputs and outputs to arena slots ([`GeneratedGraph::io`]) is wrong.
    ///
    /// [`GeneratedGraph::io`]: crate::taskgraph::GeneratedGraph::io
    #[error(
        "robot `{robot}`, preset `{preset}`: the arena's input/output map is wrong: {reason}; regenerate the task graph"
    )]
    IoMap {
        /// Robot name.
        robot: &'static str,
        /// Preset name.
        preset: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// Two tasks write the same arena slot: running them on two workers would race.
    #[error(
        "slot {slot} is written by task {first} `{first_name}` and by task {second} `{second_name}`; every slot must have exactly one writer (a generator bug: regenerate, or report it)"
    )]
    TwoWriters {
        /// The slot.
        slot: usize,
        /// The first writer.
        first: usize,
        /// Its name.
        first_name: &'static str,
        /// The second writer.
        second: usize,
        /// Its name.
        second_name: &'static str,
    },
    /// A task writes a slot that only the caller may write (an input or a constant output).
    #[error(
        "task {task} `{name}` writes slot {slot}, which holds an input or a constant output that `step` writes; tasks may write only their own hand-over and output slots"
    )]
    WritesCallerSlot {
        /// The task.
        task: usize,
        /// Its name.
        name: &'static str,
        /// The slot.
        slot: usize,
    },
    /// An output slot is written by no task and is not a constant.
    #[error(
        "output {output} (arena slot {slot}) is written by no task and is not a constant output, so `step` could never return it; the task table is incomplete"
    )]
    OutputNeverWritten {
        /// Index in the flat output.
        output: usize,
        /// Its arena slot.
        slot: usize,
    },
    /// A task reads a value that none of its (transitive) predecessors writes.
    #[error(
        "task {task} `{name}` reads a value that none of its predecessors writes (its results come out NaN when only its ancestors have run); its predecessor list is incomplete, so it could race: fix the generator"
    )]
    ReadsUnordered {
        /// The task.
        task: usize,
        /// Its name.
        name: &'static str,
    },
    /// A task panicked while the executor was checking the graph.
    #[error("task {task} `{name}` panicked while the executor checked which slots it writes: {message}")]
    CheckPanicked {
        /// The task.
        task: usize,
        /// Its name.
        name: &'static str,
        /// The panic message.
        message: String,
    },
    /// The schedule has no processor.
    #[error("the schedule has 0 processors; schedule the graph on at least one")]
    NoProcessor,
    /// The schedule does not place every task exactly once.
    #[error(
        "the schedule places {slots} tasks but the graph `{robot}`/`{preset}` has {tasks}; schedule exactly this graph"
    )]
    SlotCount {
        /// Robot name.
        robot: &'static str,
        /// Preset name.
        preset: &'static str,
        /// Slots in the schedule.
        slots: usize,
        /// Tasks in the graph.
        tasks: usize,
    },
    /// A task appears twice in the schedule, or a slot names a task that does not exist.
    #[error(
        "schedule slot {slot} names task {task}, which is out of range or already placed; every task must be placed exactly once"
    )]
    BadSlot {
        /// Index of the slot.
        slot: usize,
        /// The task it names.
        task: usize,
    },
    /// A slot names a processor the schedule does not have.
    #[error("task {task} is placed on processor {proc}, but the schedule has only {procs}")]
    ProcessorOutOfRange {
        /// The task.
        task: usize,
        /// Its processor.
        proc: usize,
        /// Processors of the schedule.
        procs: usize,
    },
    /// The per-processor orders contradict the precedence: the workers would wait on each other forever.
    #[error(
        "the schedule deadlocks: processor {proc} is stuck at task {task} `{name}`, which needs task {pred} `{pred_name}`, but processor {pred_proc} runs that only after task {blocking} `{blocking_name}`; order each processor's tasks after their predecessors (a schedule that passes `Schedule::validate` does)"
    )]
    Deadlock {
        /// The processor that is stuck.
        proc: usize,
        /// The task it cannot start.
        task: usize,
        /// Its name.
        name: &'static str,
        /// A predecessor that never completes.
        pred: usize,
        /// Its name.
        pred_name: &'static str,
        /// The predecessor's processor.
        pred_proc: usize,
        /// The task that processor is stuck at, before the predecessor.
        blocking: usize,
        /// Its name.
        blocking_name: &'static str,
    },
    /// Two tasks claim to host the same link's estimate update, or one names a link the robot
    /// does not have.
    #[error(
        "robot `{robot}`, preset `{preset}`: the task table's estimate hosts for link {link} are not one task; regenerate it with `cargo build`"
    )]
    EstimateHost {
        /// Robot name.
        robot: &'static str,
        /// Preset name.
        preset: &'static str,
        /// The link (1-based).
        link: usize,
    },
    /// A task reads a link's estimates without coming after the task that updates them, so
    /// they cannot be kept resident.
    #[error(
        "robot `{robot}`, preset `{preset}`: task {reader} `{name}` reads link {link}'s estimates but does not come after the task that would update them, so they cannot be kept resident; use the `links` preset"
    )]
    EstimatesShared {
        /// Robot name.
        robot: &'static str,
        /// Preset name.
        preset: &'static str,
        /// The link (1-based).
        link: usize,
        /// The task that reads them.
        reader: usize,
        /// Its name.
        name: &'static str,
    },
    /// An estimate vector for the resident estimates has the wrong length or a non-finite entry.
    #[error("the estimates need {expected} finite entries (ten per link): {reason}")]
    Estimates {
        /// Entries needed.
        expected: usize,
        /// What is wrong.
        reason: String,
    },
    /// The operation needs an executor built with [`Executor::with_estimates`](super::Executor::with_estimates).
    #[error("this executor does not keep the estimates resident; build it with `Executor::with_estimates`")]
    NotResident,
    /// A worker thread could not be started.
    #[error("cannot start worker thread {worker}: {source}; lower the number of processors")]
    Spawn {
        /// The worker.
        worker: usize,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// The input or output of `step` is laid out for another joint count.
    #[error("robot `{robot}` has {dof} joints, but the {what} of `step` is laid out for {got}")]
    DofMismatch {
        /// Robot name.
        robot: &'static str,
        /// Its joints.
        dof: usize,
        /// `input` or `output`.
        what: &'static str,
        /// The joint count of the buffer.
        got: usize,
    },
    /// A task panicked during a cycle; the executor has shut its workers down.
    #[error(
        "worker {worker} panicked in task {task} `{name}`: {message}; the executor is shut down and every later step fails: build a new executor"
    )]
    WorkerPanicked {
        /// The worker (0 is the calling thread).
        worker: usize,
        /// The task that panicked.
        task: usize,
        /// Its name.
        name: &'static str,
        /// The panic message.
        message: String,
    },
}

/// The text of a panic payload (`panic!` with a literal or a formatted message).
pub(crate) fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "(a panic without a message)".to_string()
    }
}
