//! The error type of the scheduling library: everything that can go wrong
//! when building a task graph, reading an STG file or checking a schedule.

use thiserror::Error;

/// Why a task graph, an STG file or a schedule was rejected.
///
/// Each message names what is wrong and where (file and line, task, processor),
/// so that the user can fix the input.
#[derive(Debug, Error)]
pub enum ScheduleError {
    /// An STG file is malformed.
    #[error("{file}:{line}: {reason}")]
    Stg {
        /// Name of the file (as given to the parser).
        file: String,
        /// 1-based line number of the offending line.
        line: usize,
        /// What is wrong with the line.
        reason: String,
    },
    /// An STG file could not be read.
    #[error("cannot read task graph file {file}: {source}")]
    Io {
        /// Path of the file.
        file: String,
        /// The underlying I/O error.
        #[source]
        source: std::io::Error,
    },
    /// A task names a predecessor index that is not a task of the graph.
    #[error("task {task} ({name}) has predecessor {pred}, but the graph only has tasks 0..{count}")]
    UnknownPredecessor {
        /// Index of the task.
        task: usize,
        /// Name of the task.
        name: String,
        /// The out-of-range predecessor index.
        pred: usize,
        /// Number of tasks in the graph.
        count: usize,
    },
    /// A task lists the same predecessor twice.
    #[error(
        "task {task} ({name}) lists predecessor {pred} more than once; merge the edges into one (adding their volumes)"
    )]
    DuplicateEdge {
        /// Index of the task.
        task: usize,
        /// Name of the task.
        name: String,
        /// The repeated predecessor index.
        pred: usize,
    },
    /// The precedence relation has a cycle, so no schedule exists.
    #[error("the task graph has a cycle: {}", names.join(" -> "))]
    Cycle {
        /// Indices of the tasks on the cycle, in edge direction; the first task is
        /// repeated at the end.
        tasks: Vec<usize>,
        /// Names of the same tasks.
        names: Vec<String>,
    },
    /// The sum of all task costs does not fit in a `u64`.
    #[error("the total work of the task graph overflows u64 at task {task} ({name}); use smaller cost units")]
    WorkOverflow {
        /// Index of the task whose cost made the sum overflow.
        task: usize,
        /// Name of that task.
        name: String,
    },
    /// A schedule does not have exactly one slot per task.
    #[error("schedule has {slots} slots but the graph has {tasks} tasks")]
    SlotCount {
        /// Number of slots in the schedule.
        slots: usize,
        /// Number of tasks in the graph.
        tasks: usize,
    },
    /// A slot refers to a task that is not in the graph, or a task appears twice.
    #[error("schedule slot {slot} refers to task {task}, which is out of range or already scheduled")]
    BadSlotTask {
        /// Position of the slot in the schedule.
        slot: usize,
        /// The task index of the slot.
        task: usize,
    },
    /// A slot uses a processor the schedule does not have.
    #[error("task {task} is on processor {proc}, but the schedule has {procs} processors")]
    ProcessorOutOfRange {
        /// The task.
        task: usize,
        /// Its processor.
        proc: usize,
        /// Number of processors of the schedule.
        procs: usize,
    },
    /// A slot's duration differs from the task's cost.
    #[error("task {task} runs from {start} to {finish}, but its cost is {cost}")]
    WrongDuration {
        /// The task.
        task: usize,
        /// Start of its slot.
        start: u64,
        /// Finish of its slot.
        finish: u64,
        /// The task's cost.
        cost: u64,
    },
    /// A task starts before its input from a predecessor is available.
    #[error("task {to} starts at {start}, before the data of its predecessor {from} is available at {ready}")]
    Precedence {
        /// The predecessor.
        from: usize,
        /// The successor.
        to: usize,
        /// When the predecessor's data is available on the successor's processor.
        ready: u64,
        /// When the successor starts.
        start: u64,
    },
    /// Two tasks overlap in time on one processor.
    #[error("tasks {first} and {second} overlap on processor {proc}")]
    Overlap {
        /// The processor.
        proc: usize,
        /// The task that starts first.
        first: usize,
        /// The task that starts before the first one finishes.
        second: usize,
    },
    /// The schedule's recorded length is not the latest finish time.
    #[error("schedule claims length {claimed}, but its last task finishes at {actual}")]
    WrongLength {
        /// The recorded length.
        claimed: u64,
        /// The latest finish time of its slots.
        actual: u64,
    },
}
