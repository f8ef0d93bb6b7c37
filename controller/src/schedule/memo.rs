//! Dominance memo for DF/IHS: a bounded table of fully explored search states
//! that prunes any later state they dominate.
//!
//! A stored state `A` dominates the current state `B` when both have placed
//! the same set of tasks and
//! * `A`'s makespan so far is no larger than `B`'s;
//! * `A`'s processor free times are no later than `B`'s: after sorting when
//!   processors are interchangeable (free communication), processor by
//!   processor otherwise;
//! * every placed task `k` of `A` whose data may still be needed after `A`'s
//!   time (it has an unplaced successor and `finish + max delay > t_A`) is
//!   harmless in `B`: either its data is everywhere by `B`'s time `t_B`, or
//!   it finishes no later in `A` than in `B` and, under communication, on the
//!   same processor.
//!
//! Then any completion of `B` (whose tasks start at or after `t_B` and after
//! `B`'s free times) can be replayed on top of `A` with the same start times
//! (through the processor matching), so `A` has a completion at least as
//! good. Since `A`'s subtree is finished, the incumbent is already no worse
//! than that, and `B` can be cut.
//!
//! Memory is capped: each set of placed tasks keeps its last few states, and
//! when the cap is reached the table is cleared and refilled (the memo only
//! ever prunes, so forgetting is safe).

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

use super::comm::{CommModel, max_delays};
use super::graph::TaskGraph;
use super::state::ListState;

/// At most this many states are kept per set of placed tasks.
const BUCKET: usize = 8;
/// Bookkeeping words counted per stored state on top of its data.
const OVERHEAD_WORDS: usize = 6;

/// The set of placed tasks as a bitset with an incremental Zobrist hash.
#[derive(Debug, Clone)]
pub(crate) struct PlacedSet {
    words: Vec<u64>,
    keys: Vec<u64>,
    hash: u64,
}

impl PlacedSet {
    /// The empty set over `n` tasks.
    pub(crate) fn new(n: usize) -> Self {
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        let keys = (0..n)
            .map(|_| {
                // splitmix64
                seed = seed.wrapping_add(0x9e37_79b9_7f4a_7c15);
                let mut z = seed;
                z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
                z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
                z ^ (z >> 31)
            })
            .collect();
        Self { words: vec![0; n.div_ceil(64)], keys, hash: 0 }
    }

    /// Adds or removes task `i`.
    pub(crate) fn toggle(&mut self, i: usize) {
        self.words[i / 64] ^= 1 << (i % 64);
        self.hash ^= self.keys[i];
    }
}

/// Identity hasher: the keys are already uniformly distributed hashes.
#[derive(Debug, Default)]
struct KeyHasher(u64);

impl Hasher for KeyHasher {
    fn finish(&self) -> u64 {
        self.0
    }

    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = self.0.rotate_left(8) ^ u64::from(b);
        }
    }

    fn write_u64(&mut self, value: u64) {
        self.0 = value;
    }
}

/// The memo (see the module documentation). Each entry is one boxed slice:
/// `[makespan, placed-set words.., free times.., (task << 32 | proc, finish)..]`.
#[derive(Debug)]
pub(crate) struct DominanceMemo {
    table: HashMap<u64, Vec<Box<[u64]>>, BuildHasherDefault<KeyHasher>>,
    words: usize,
    capacity_words: usize,
    interchangeable: bool,
    max_delay: Vec<u64>,
    free: Vec<u64>,
}

impl DominanceMemo {
    /// A memo using about `bytes` of memory, or `None` if `bytes` is too small
    /// to be useful.
    pub(crate) fn new(graph: &TaskGraph, comm: &CommModel, bytes: usize) -> Option<Self> {
        let capacity_words = bytes / 8;
        if capacity_words < 1024 {
            return None;
        }
        Some(Self {
            table: HashMap::default(),
            words: 0,
            capacity_words,
            interchangeable: comm.is_free(),
            max_delay: max_delays(graph, comm),
            free: Vec::new(),
        })
    }

    /// The free times in canonical processor order, into `self.free`.
    fn canonical_free(&mut self, state: &ListState<'_>) {
        self.free.clear();
        self.free.extend_from_slice(state.free_times());
        if self.interchangeable {
            self.free.sort_unstable();
        }
    }

    /// Whether a stored state dominates `state`, whose placed set is `placed`.
    pub(crate) fn dominated(&mut self, placed: &PlacedSet, state: &ListState<'_>) -> bool {
        if !self.table.contains_key(&placed.hash) {
            return false;
        }
        self.canonical_free(state);
        let Some(bucket) = self.table.get(&placed.hash) else {
            return false;
        };
        let w = placed.words.len();
        let m = self.free.len();
        let t = state.time();
        bucket.iter().any(|entry| {
            entry[0] <= state.makespan()
                && entry[1..1 + w] == placed.words[..]
                && entry[1 + w..1 + w + m].iter().zip(&self.free).all(|(a, b)| a <= b)
                && entry[1 + w + m..].chunks_exact(2).all(|pair| {
                    let task = (pair[0] >> 32) as usize;
                    let proc = (pair[0] & 0xffff_ffff) as usize;
                    let finish = pair[1];
                    finish.saturating_add(self.max_delay[task]) <= t
                        || (finish <= state.finish_of(task) && (self.interchangeable || proc == state.proc_of(task)))
                })
        })
    }

    /// Stores the fully explored `state`, whose placed set is `placed`.
    pub(crate) fn insert(&mut self, graph: &TaskGraph, placed: &PlacedSet, state: &ListState<'_>) {
        self.canonical_free(state);
        let t = state.time();
        let mut entry = Vec::with_capacity(1 + placed.words.len() + self.free.len());
        entry.push(state.makespan());
        entry.extend_from_slice(&placed.words);
        entry.extend_from_slice(&self.free);
        for k in 0..graph.len() {
            if state.is_scheduled(k)
                && state.finish_of(k).saturating_add(self.max_delay[k]) > t
                && graph.successors(k).iter().any(|&s| !state.is_scheduled(s))
            {
                entry.push(((k as u64) << 32) | (state.proc_of(k) as u64 & 0xffff_ffff));
                entry.push(state.finish_of(k));
            }
        }
        let size = entry.len() + OVERHEAD_WORDS;
        if self.words + size > self.capacity_words {
            self.table.clear();
            self.words = 0;
        }
        let bucket = self.table.entry(placed.hash).or_default();
        if bucket.len() == BUCKET {
            let old = bucket.remove(0);
            self.words -= old.len() + OVERHEAD_WORDS;
        }
        bucket.push(entry.into_boxed_slice());
        self.words += size;
    }
}
