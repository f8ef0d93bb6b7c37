//! The communication model: what an edge between tasks on different
//! processors costs.

use super::graph::TaskGraph;

/// Linear communication cost: an edge of `volume` scalars between tasks on
/// different processors delays the successor by `latency + volume * per_scalar`;
/// between tasks on the same processor it costs nothing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct CommModel {
    /// Fixed cost of any inter-processor transfer.
    pub latency: u64,
    /// Cost per transferred scalar.
    pub per_scalar: u64,
}

impl CommModel {
    /// Free communication: the classic multiprocessor scheduling model.
    pub const fn none() -> Self {
        Self { latency: 0, per_scalar: 0 }
    }

    /// Whether every transfer is free.
    pub const fn is_free(&self) -> bool {
        self.latency == 0 && self.per_scalar == 0
    }

    /// Delay of an inter-processor edge carrying `volume` scalars (saturating).
    pub const fn delay(&self, volume: u32) -> u64 {
        self.latency.saturating_add((volume as u64).saturating_mul(self.per_scalar))
    }
}

/// Largest communication delay over each task's outgoing edges.
pub(crate) fn max_delays(graph: &TaskGraph, comm: &CommModel) -> Vec<u64> {
    let mut max_delay = vec![0u64; graph.len()];
    for task in graph.tasks() {
        for e in &task.preds {
            max_delay[e.from] = max_delay[e.from].max(comm.delay(e.volume));
        }
    }
    max_delay
}
