//! False sharing in a schedule's arena: the 128-byte blocks that two threads touch in one
//! cycle although neither needs what the other writes there.
//!
//! Owns [`false_sharing`]. It finds every task's reads and writes by running the tasks (the
//! graph proof's method) and adds the caller's side of a cycle: the scatter, the gather, and
//! with resident estimates each owner's update. It never touches an executor.
//!
//! A block is falsely shared when two threads write into it in the same cycle (its lines then
//! bounce between their caches, though no slot has two writers), or when one thread writes
//! into it and another reads only slots of it that the first does not write (the reader then
//! misses on a line for data that did not change). Held values (gains, constant outputs) are
//! read, not written, each cycle.

use std::collections::BTreeSet;

use super::error::ExecutorError;
use super::plan::checked_lists;
use super::proof::{self, filled_arena, input_slots, readers};
use crate::schedule::Schedule;
use crate::taskgraph::{ARENA_ALIGN_SLOTS, GeneratedGraph};

/// A falsely shared 128-byte block of the arena (see the module documentation). Threads are
/// numbered as workers: 0 is the caller, which also runs processor 0's list.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FalseSharing {
    /// The block: slots `16·block .. 16·block + 16`.
    pub block: usize,
    /// A thread that writes into the block every cycle.
    pub writer: usize,
    /// Another thread that touches it.
    pub other: usize,
    /// Whether `other` writes into it too (else it reads only slots `writer` leaves alone).
    pub both_write: bool,
}

/// The falsely shared blocks of `graph`'s arena when `schedule` runs it, one entry per block
/// and pair of threads, ascending: with `resident`, as [`Executor::step_adapting`] runs it
/// (each link's estimates read and written by the worker that hosts their update, the caller
/// gathering `τ`); else as [`Executor::step`] runs it (the caller writing the estimates and
/// gathering every output).
///
/// [`Executor::step`]: super::Executor::step
/// [`Executor::step_adapting`]: super::Executor::step_adapting
///
/// # Errors
/// As [`Executor::new`](super::Executor::new) for a graph or a schedule that fails its checks.
pub fn false_sharing(
    graph: &GeneratedGraph,
    schedule: &Schedule,
    resident: bool,
) -> Result<Vec<FalseSharing>, ExecutorError> {
    let proof = proof::prove(graph)?;
    let lists = checked_lists(graph, schedule)?;
    let reads = task_reads(graph, &proof.writes)?;
    let threads = lists.len();
    let (mut writes_of, mut reads_of) = (vec![BTreeSet::new(); threads], vec![BTreeSet::new(); threads]);
    let mut hosted = vec![false; graph.dof];
    for (x, list) in lists.iter().enumerate() {
        for &t in list {
            writes_of[x].extend(proof.writes[t].iter().copied());
            reads_of[x].extend(reads[t].iter().copied());
            for &k in graph.tasks[t].updates.iter().filter(|_| resident) {
                hosted[k as usize] = true;
                writes_of[x].extend(graph.link_estimate_slots(k as usize));
                reads_of[x].extend(graph.link_estimate_slots(k as usize));
            }
        }
    }
    // The caller: the state and desired motion every cycle, the estimates unless they are
    // resident (then the links no task hosts, updated after the cycle), and the gather.
    let layout = graph.layout();
    let (gains, n_in) = (layout.gains(), layout.input_len());
    writes_of[0].extend(graph.io_slots(0..gains.start));
    if resident {
        for k in (0..graph.dof).filter(|&k| !hosted[k]) {
            writes_of[0].extend(graph.link_estimate_slots(k));
            reads_of[0].extend(graph.link_estimate_slots(k).chain(graph.link_a_dot_slots(k)));
        }
    } else {
        writes_of[0].extend(graph.io_slots(gains.end..n_in));
    }
    let gathered = if resident { n_in..n_in + graph.dof } else { n_in..n_in + layout.output_len() };
    reads_of[0].extend(graph.io_slots(gathered));

    let mut found = Vec::new();
    for block in 0..graph.arena_len.div_ceil(ARENA_ALIGN_SLOTS) {
        let slots = block * ARENA_ALIGN_SLOTS..(block + 1) * ARENA_ALIGN_SLOTS;
        let written: Vec<usize> =
            (0..threads).filter(|&x| writes_of[x].range(slots.clone()).next().is_some()).collect();
        for &writer in &written {
            for other in (0..threads).filter(|&y| y != writer) {
                let both_write = written.contains(&other);
                let mut read = reads_of[other].range(slots.clone());
                let needs_nothing = read.clone().next().is_some() && !read.any(|s| writes_of[writer].contains(s));
                if (both_write && writer < other) || (!both_write && needs_nothing) {
                    found.push(FalseSharing { block, writer, other, both_write });
                }
            }
        }
    }
    Ok(found)
}

/// The slots each task reads (an input, or another task's value, whose poisoning reaches its
/// writes), ascending.
fn task_reads(graph: &GeneratedGraph, writes: &[Vec<usize>]) -> Result<Vec<BTreeSet<usize>>, ExecutorError> {
    let mut arena = filled_arena(graph);
    let mut candidates: BTreeSet<usize> = input_slots(graph).collect();
    candidates.extend(writes.iter().flatten().copied());
    candidates.extend(graph.constant_outputs.iter().map(|&(s, _)| s as usize));
    let mut reads = vec![BTreeSet::new(); graph.tasks.len()];
    for s in candidates {
        for t in readers(graph, writes, &mut arena, s..s + 1)? {
            reads[t].insert(s);
        }
    }
    Ok(reads)
}
