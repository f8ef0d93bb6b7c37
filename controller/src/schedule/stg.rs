//! The STG format of the Standard Task Graph Set (Kasahara lab): reading and
//! writing task graphs.
//!
//! ```text
//! 4            <- number of tasks, including the dummy entry and exit tasks
//! 0  0  0      <- task id, processing time, number of predecessors, predecessor ids...
//! 1  5  1  0
//! 2  7  1  0
//! 3  0  2  1 2
//! # comment lines start with '#'; everything after the task lines is ignored
//! ```
//!
//! Fields are separated by whitespace. STG has no task names and no data
//! volumes: task `i` is named `i` and every edge carries 0 scalars.

use std::path::Path;

use super::error::ScheduleError;
use super::graph::{Edge, Task, TaskGraph};

/// Parses an STG file's text; `file` is used in error messages only.
///
/// # Errors
/// [`ScheduleError::Stg`] naming the file, the line and the reason: a missing
/// or malformed number, a task id out of sequence, a predecessor count that
/// does not match the listed predecessors, a predecessor out of range or
/// listed twice, fewer task lines than announced, a cycle, or costs whose sum
/// overflows.
pub fn parse_stg(text: &str, file: &str) -> Result<TaskGraph, ScheduleError> {
    let error = |line: usize, reason: String| ScheduleError::Stg { file: file.to_owned(), line, reason };
    let mut lines =
        text.lines().enumerate().map(|(k, l)| (k + 1, l.trim())).filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
    let Some((count_line, count_text)) = lines.next() else {
        return Err(error(1, "missing the number of tasks".to_owned()));
    };
    let mut count_fields = count_text.split_whitespace();
    let count = number(count_fields.next(), "the number of tasks").map_err(|reason| error(count_line, reason))?;
    if let Some(extra) = count_fields.next() {
        return Err(error(count_line, format!("expected only the number of tasks on this line, found also `{extra}`")));
    }
    let count = usize::try_from(count).map_err(|_| error(count_line, format!("{count} tasks is too many")))?;

    let mut tasks = Vec::new();
    let mut task_lines = Vec::new();
    let mut last_line = count_line;
    for (line, text) in lines.take(count) {
        let id = tasks.len();
        let task = parse_task(text, id, count).map_err(|reason| error(line, reason))?;
        tasks.push(task);
        task_lines.push(line);
        last_line = line;
    }
    if tasks.len() < count {
        return Err(error(
            last_line,
            format!("the file announces {count} tasks but ends after {} task lines", tasks.len()),
        ));
    }
    TaskGraph::new(tasks).map_err(|e| match e {
        ScheduleError::Cycle { ref tasks, .. } => error(
            task_lines[tasks[0]],
            format!("precedence cycle {}", tasks.iter().map(usize::to_string).collect::<Vec<_>>().join(" -> ")),
        ),
        ScheduleError::WorkOverflow { task, .. } => {
            error(task_lines[task], "the sum of the processing times overflows u64".to_owned())
        }
        other => other,
    })
}

/// Largest STG file read (64 MiB, some 2 million tasks).
pub const MAX_STG_BYTES: u64 = 64 << 20;

/// Reads and parses an STG file.
///
/// # Errors
/// [`ScheduleError::Io`] if the file cannot be read or holds more than [`MAX_STG_BYTES`],
/// otherwise as [`parse_stg`].
pub fn read_stg(path: &Path) -> Result<TaskGraph, ScheduleError> {
    let file = path.display().to_string();
    let text = crate::input_file::read_capped(path, MAX_STG_BYTES)
        .map_err(|source| ScheduleError::Io { file: file.clone(), source })?;
    parse_stg(&text, &file)
}

/// Writes `graph` in STG format (names and volumes are not representable and
/// are dropped; [`parse_stg`] of the output gives back the graph with tasks
/// named by their index and volumes 0).
pub fn write_stg(graph: &TaskGraph) -> String {
    let mut out = format!("{:>11}\n", graph.len());
    for (i, task) in graph.tasks().iter().enumerate() {
        out.push_str(&format!("{i:>11}{:>11}{:>11}", task.cost, task.preds.len()));
        for edge in &task.preds {
            out.push_str(&format!("{:>11}", edge.from));
        }
        out.push('\n');
    }
    out
}

/// Parses one task line; the reason of the failure otherwise.
fn parse_task(text: &str, id: usize, count: usize) -> Result<Task, String> {
    let mut fields = text.split_whitespace();
    let found_id = number(fields.next(), "the task id")?;
    if found_id != id as u64 {
        return Err(format!("expected task id {id} (tasks must be listed in order), found {found_id}"));
    }
    let cost = number(fields.next(), "the processing time")?;
    let declared = number(fields.next(), "the number of predecessors")?;
    let mut preds: Vec<Edge> = Vec::new();
    for field in fields {
        let pred = number(Some(field), "a predecessor id")?;
        let from = usize::try_from(pred)
            .ok()
            .filter(|&p| p < count)
            .ok_or_else(|| format!("predecessor {pred} of task {id} is out of range (tasks are 0..{count})"))?;
        if preds.iter().any(|e| e.from == from) {
            return Err(format!("task {id} lists predecessor {from} twice"));
        }
        preds.push(Edge { from, volume: 0 });
    }
    if preds.len() as u64 != declared {
        return Err(format!("task {id} declares {declared} predecessors but lists {}", preds.len()));
    }
    Ok(Task { name: id.to_string(), cost, preds })
}

/// Parses a non-negative integer field described by `what`.
fn number(field: Option<&str>, what: &str) -> Result<u64, String> {
    let field = field.ok_or_else(|| format!("missing {what}"))?;
    field.parse().map_err(|_| format!("expected {what} (a non-negative integer), found `{field}`"))
}
