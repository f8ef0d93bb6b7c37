//! Task graphs: tasks with costs, precedence edges with data volumes, and the
//! validated [`TaskGraph`] (no dangling or duplicate edges, no cycles) with its
//! successor lists, topological order and total work.

use super::error::ScheduleError;

/// A precedence edge into a task: the task `from` must finish (and its data
/// arrive) before the task owning the edge can start.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Edge {
    /// Index of the predecessor task.
    pub from: usize,
    /// Number of scalars the edge carries (used by the communication model).
    pub volume: u32,
}

/// One task: a unit of work that runs on a single processor without preemption.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Task {
    /// Name used in messages.
    pub name: String,
    /// Processing time (any unit, e.g. operation count); zero for dummy tasks.
    pub cost: u64,
    /// Incoming edges.
    pub preds: Vec<Edge>,
}

/// A validated directed acyclic task graph; tasks are indexed `0..len()`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TaskGraph {
    tasks: Vec<Task>,
    succs: Vec<Vec<usize>>,
    topo: Vec<usize>,
    total_work: u64,
}

impl TaskGraph {
    /// Validates `tasks` and builds the graph.
    ///
    /// # Errors
    /// [`ScheduleError::UnknownPredecessor`] if an edge names a missing task,
    /// [`ScheduleError::DuplicateEdge`] if a task lists a predecessor twice,
    /// [`ScheduleError::Cycle`] (with the tasks of one cycle) if the precedence
    /// relation is cyclic, [`ScheduleError::WorkOverflow`] if the costs do not
    /// sum within `u64`.
    pub fn new(tasks: Vec<Task>) -> Result<Self, ScheduleError> {
        let n = tasks.len();
        let mut succs = vec![Vec::new(); n];
        let mut seen = vec![usize::MAX; n];
        let mut total_work = 0u64;
        for (i, task) in tasks.iter().enumerate() {
            for edge in &task.preds {
                if edge.from >= n {
                    return Err(ScheduleError::UnknownPredecessor {
                        task: i,
                        name: task.name.clone(),
                        pred: edge.from,
                        count: n,
                    });
                }
                if seen[edge.from] == i {
                    return Err(ScheduleError::DuplicateEdge { task: i, name: task.name.clone(), pred: edge.from });
                }
                seen[edge.from] = i;
                succs[edge.from].push(i);
            }
            total_work = total_work
                .checked_add(task.cost)
                .ok_or_else(|| ScheduleError::WorkOverflow { task: i, name: task.name.clone() })?;
        }
        let topo = topological_order(&tasks, &succs)?;
        Ok(Self { tasks, succs, topo, total_work })
    }

    /// The tasks, indexed by task number.
    pub fn tasks(&self) -> &[Task] {
        &self.tasks
    }

    /// Number of tasks.
    pub fn len(&self) -> usize {
        self.tasks.len()
    }

    /// Whether the graph has no task.
    pub fn is_empty(&self) -> bool {
        self.tasks.is_empty()
    }

    /// Immediate successors of task `i`, in increasing index order.
    pub fn successors(&self, i: usize) -> &[usize] {
        &self.succs[i]
    }

    /// A topological order: every task comes after all its predecessors.
    pub fn topological_order(&self) -> &[usize] {
        &self.topo
    }

    /// Sum of all task costs.
    pub fn total_work(&self) -> u64 {
        self.total_work
    }

    /// Gives the tasks back.
    pub fn into_tasks(self) -> Vec<Task> {
        self.tasks
    }
}

/// Kahn's algorithm; on failure, walks predecessor edges inside the unsorted
/// remainder (where every task still has an unsorted predecessor) until a task
/// repeats, which yields a cycle.
fn topological_order(tasks: &[Task], succs: &[Vec<usize>]) -> Result<Vec<usize>, ScheduleError> {
    let n = tasks.len();
    let mut indegree: Vec<usize> = tasks.iter().map(|t| t.preds.len()).collect();
    let mut order: Vec<usize> = (0..n).filter(|&i| indegree[i] == 0).collect();
    let mut head = 0;
    while head < order.len() {
        let i = order[head];
        head += 1;
        for &s in &succs[i] {
            indegree[s] -= 1;
            if indegree[s] == 0 {
                order.push(s);
            }
        }
    }
    if order.len() == n {
        return Ok(order);
    }
    let Some(first) = (0..n).find(|&i| indegree[i] > 0) else {
        return Ok(order);
    };
    let mut position = vec![usize::MAX; n];
    let mut walk = Vec::new();
    let mut current = first;
    while position[current] == usize::MAX {
        position[current] = walk.len();
        walk.push(current);
        current = tasks[current].preds.iter().map(|e| e.from).find(|&p| indegree[p] > 0).unwrap_or(current);
    }
    let mut cycle: Vec<usize> = walk[position[current]..].to_vec();
    cycle.reverse();
    cycle.push(cycle[0]);
    Err(ScheduleError::Cycle { names: cycle.iter().map(|&i| tasks[i].name.clone()).collect(), tasks: cycle })
}
