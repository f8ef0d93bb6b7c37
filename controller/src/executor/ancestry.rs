//! Transitive predecessors of every task, as bit sets: what the graph proof runs before a task
//! and what the planner knows is complete once a worker has waited for a task.
//!
//! Owns [`Ancestry`]; it reads the task table and does not judge it (the checks are in
//! [`proof`](super::proof)).

use crate::taskgraph::TaskSpec;

/// For every task `t`, the set `{t} ∪ ancestors(t)` over a table whose predecessors come
/// earlier (a topological table).
pub(crate) struct Ancestry {
    words: usize,
    bits: Vec<u64>,
}

impl Ancestry {
    /// The closures of a topological table (every predecessor index below its task's).
    pub(crate) fn new(tasks: &[TaskSpec]) -> Ancestry {
        let words = tasks.len().div_ceil(64);
        let mut bits = vec![0u64; words * tasks.len()];
        for (t, task) in tasks.iter().enumerate() {
            let (done, rest) = bits.split_at_mut(t * words);
            let own = &mut rest[..words];
            own[t / 64] |= 1 << (t % 64);
            for &(p, _) in task.preds {
                let p = p as usize;
                for (o, a) in own.iter_mut().zip(&done[p * words..(p + 1) * words]) {
                    *o |= a;
                }
            }
        }
        Ancestry { words, bits }
    }

    /// An empty set over the same tasks.
    pub(crate) fn empty_set(&self) -> Vec<u64> {
        vec![0; self.words]
    }

    /// Whether `task` is in `set`.
    pub(crate) fn has(set: &[u64], task: usize) -> bool {
        set[task / 64] & (1 << (task % 64)) != 0
    }

    /// Adds `{t} ∪ ancestors(t)` to `set`.
    pub(crate) fn add_closure(&self, t: usize, set: &mut [u64]) {
        for (s, a) in set.iter_mut().zip(&self.bits[t * self.words..(t + 1) * self.words]) {
            *s |= a;
        }
    }

    /// Whether `a` is an ancestor of `t`.
    pub(crate) fn is_ancestor(&self, a: usize, t: usize) -> bool {
        a != t && Ancestry::has(&self.bits[t * self.words..(t + 1) * self.words], a)
    }

    /// The ancestors of `t` (itself excluded), ascending, hence in a topological order.
    pub(crate) fn ancestors(&self, t: usize) -> impl Iterator<Item = usize> + '_ {
        let set = &self.bits[t * self.words..(t + 1) * self.words];
        (0..t).filter(move |&a| Ancestry::has(set, a))
    }
}
