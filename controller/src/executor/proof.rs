//! The construction-time proof that a generated task graph runs race-free on any number of
//! workers: every slot has at most one writer, no task writes a slot the caller writes, every
//! output is produced, and every task reads only what its (transitive) predecessors write.
//!
//! Owns [`prove`]. It runs the tasks on private arenas and never touches an executor's state.
//! The executor turns every predecessor edge into a happens-before edge (Release on
//! completion, Acquire before use), so these properties are all a race needs to be ruled out.
//!
//! # How
//! Writes are found by running each task alone on an arena filled with finite values, twice
//! with different fills: a slot whose bits changed in either run was written (a task would have
//! to compute exactly the fill value, in both runs, to hide a write). Reads are checked by
//! running each task after its ancestors only, on an arena whose other slots hold NaN: the
//! generated tasks are straight-line `+ − × neg sin cos` over finite values, so every written
//! value stays finite unless it depends on a slot no ancestor wrote (NaN propagates through
//! all of those). A read that feeds nothing is harmless and goes unnoticed, as it should.

use std::ops::Range;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::atomic::AtomicU64;

use super::ancestry::Ancestry;
use super::error::{ExecutorError, panic_message};
use crate::law::InputBlock;
use crate::taskgraph::{GeneratedGraph, load, store};

/// A NaN with a payload no arithmetic produces from finite values.
const POISON: u64 = 0x7ff8_dead_beef_0001;

/// What the proof found out about a graph.
pub(crate) struct Proof {
    /// `{t} ∪ ancestors(t)` of every task.
    pub(crate) ancestry: Ancestry,
    /// The slots each task writes, ascending.
    pub(crate) writes: Vec<Vec<usize>>,
}

/// Checks the graph (see the module documentation).
pub(crate) fn prove(graph: &GeneratedGraph) -> Result<Proof, ExecutorError> {
    let tasks = graph.tasks;
    for (t, task) in tasks.iter().enumerate() {
        if let Some(&(p, _)) = task.preds.iter().find(|&&(p, _)| p as usize >= t) {
            return Err(ExecutorError::NotTopological { task: t, name: task.name, pred: p as usize });
        }
    }
    graph.task_graph_with(|_| 0).map_err(|source| ExecutorError::Graph {
        robot: graph.robot,
        preset: graph.preset,
        source,
    })?;
    check_io(graph).map_err(|reason| ExecutorError::IoMap { robot: graph.robot, preset: graph.preset, reason })?;
    let writes = writes(graph)?;
    let mut caller = vec![false; graph.arena_len];
    for s in input_slots(graph) {
        caller[s] = true;
    }
    for &(slot, _) in graph.constant_outputs {
        caller[slot as usize] = true;
    }
    let mut written = caller.clone();
    for (t, slots) in writes.iter().enumerate() {
        if let Some(&slot) = slots.iter().find(|&&s| caller[s]) {
            return Err(ExecutorError::WritesCallerSlot { task: t, name: tasks[t].name, slot });
        }
        for &s in slots {
            written[s] = true;
        }
    }
    let layout = graph.layout();
    let (n_in, n_out) = (layout.input_len(), layout.output_len());
    let slot = |o: usize| graph.io_slot(n_in + o).expect("checked: the io runs cover the outputs");
    if let Some(output) = (0..n_out).find(|&o| !written[slot(o)]) {
        return Err(ExecutorError::OutputNeverWritten { output, slot: slot(output) });
    }
    let ancestry = Ancestry::new(tasks);
    reads_from_ancestors(graph, &ancestry, &writes)?;
    Ok(Proof { ancestry, writes })
}

/// Checks that `graph.io` places every input and output once, in runs that each lie in one
/// block of the law and within the arena, and in ascending `law` order.
fn check_io(graph: &GeneratedGraph) -> Result<(), String> {
    let layout = graph.layout();
    let n_in = layout.input_len();
    let mut bounds: Vec<usize> = InputBlock::ALL.iter().map(|&b| layout.block(b).start).collect();
    bounds.extend([n_in, n_in + layout.n, n_in + layout.output_len()]);
    let mut next = 0;
    let mut taken = vec![false; graph.arena_len];
    for (i, r) in graph.io.iter().enumerate() {
        let (law, slots) = (r.law_range(), r.slots());
        if r.len == 0 || law.start != next {
            return Err(format!("run {i} covers entries {law:?}, but the next entry to place is {next}"));
        }
        if let Some(b) = bounds.iter().find(|&&b| law.start < b && b < law.end) {
            return Err(format!("run {i} (entries {law:?}) crosses the block boundary at entry {b}"));
        }
        if slots.end > graph.arena_len {
            return Err(format!("run {i} takes slots {slots:?}, past the arena's {} slots", graph.arena_len));
        }
        if let Some(s) = slots.clone().find(|&s| taken[s]) {
            return Err(format!("run {i} takes slot {s}, which an earlier run takes"));
        }
        taken[slots].fill(true);
        next = law.end;
    }
    let needed = *bounds.last().expect("bounds are not empty");
    if next != needed {
        return Err(format!("the runs place entries 0..{next}, but the {}-joint law has {needed}", layout.n));
    }
    // The estimate update reads a link's `â_k` and `ȧ_k` as ten consecutive slots each.
    for k in 0..layout.n {
        let rates = layout.link_a_dot(k);
        for (what, law) in [("â", layout.link_estimates(k)), ("ȧ", n_in + rates.start..n_in + rates.end)] {
            let (first, last) = (graph.io_slot(law.start), graph.io_slot(law.end - 1));
            if first.zip(last).is_none_or(|(f, l)| l != f + law.len() - 1) {
                return Err(format!("link {}'s {what} (entries {law:?}) is not in one run", k + 1));
            }
        }
    }
    Ok(())
}

/// The slots of the law's inputs.
pub(crate) fn input_slots(graph: &GeneratedGraph) -> impl Iterator<Item = usize> {
    graph.io_slots(0..graph.layout().input_len())
}

/// How many input slots each task reads, and how many of them are estimates `â` and gains
/// (`Λ`, `K_d`, `P`): for each input slot, the tasks whose writes turn NaN when that slot alone
/// is NaN (the same propagation argument as for the reads check).
pub(crate) fn input_reads(
    graph: &GeneratedGraph,
    writes: &[Vec<usize>],
) -> Result<Vec<(u32, u32, u32)>, ExecutorError> {
    let mut arena = filled_arena(graph);
    let layout = graph.layout();
    let (estimates, gains) = (layout.block(InputBlock::AHat), layout.gains());
    let mut reads = vec![(0u32, 0u32, 0u32); graph.tasks.len()];
    for i in 0..layout.input_len() {
        let s = graph.io_slot(i).expect("checked: the io runs cover the inputs");
        for t in readers(graph, writes, &mut arena, s..s + 1)? {
            reads[t].0 += 1;
            reads[t].1 += u32::from(estimates.contains(&i));
            reads[t].2 += u32::from(gains.contains(&i));
        }
    }
    Ok(reads)
}

/// For each task, the 64-byte lines of input slots it reads, as the first slot of each line,
/// ascending (a line counts if poisoning it reaches the task's writes). Without the estimates'
/// lines when they are `resident`: their hosts write them during the cycle, so nobody else
/// may load them then (the lines are for a helper's prefetch at the start of its cycle).
pub(crate) fn input_lines(
    graph: &GeneratedGraph,
    writes: &[Vec<usize>],
    resident: bool,
) -> Result<Vec<Vec<u32>>, ExecutorError> {
    const LINE: usize = 8;
    let mut arena = filled_arena(graph);
    let estimate_lines: Vec<usize> = match resident {
        true => graph.io_slots(graph.layout().block(InputBlock::AHat)).map(|s| s / LINE * LINE).collect(),
        false => Vec::new(),
    };
    let mut lines: Vec<usize> =
        input_slots(graph).map(|s| s / LINE * LINE).filter(|l| !estimate_lines.contains(l)).collect();
    lines.sort_unstable();
    lines.dedup();
    let mut read = vec![Vec::new(); graph.tasks.len()];
    for first in lines {
        for t in readers(graph, writes, &mut arena, first..(first + LINE).min(graph.arena_len))? {
            read[t].push(first as u32);
        }
    }
    Ok(read)
}

/// An arena of finite values (run 0's fill), for [`readers`].
pub(crate) fn filled_arena(graph: &GeneratedGraph) -> Box<[AtomicU64]> {
    let arena = graph.new_arena();
    for (s, slot) in arena.iter().enumerate() {
        store(slot, fill(s, 0));
    }
    arena
}

/// The tasks whose writes turn NaN when `slots` alone hold NaN: each task run alone on
/// `arena` (as [`filled_arena`] made it, and left so).
pub(crate) fn readers(
    graph: &GeneratedGraph,
    writes: &[Vec<usize>],
    arena: &mut [AtomicU64],
    slots: Range<usize>,
) -> Result<Vec<usize>, ExecutorError> {
    for s in slots.clone() {
        store(&arena[s], f64::from_bits(POISON));
    }
    let mut found = Vec::new();
    for (t, written) in writes.iter().enumerate() {
        run(graph, t, arena)?;
        if written.iter().any(|&s| load(&arena[s]).is_nan()) {
            found.push(t);
        }
        for &s in written {
            store(&arena[s], fill(s, 0));
        }
    }
    for s in slots {
        store(&arena[s], fill(s, 0));
    }
    Ok(found)
}

/// Runs one task, turning a panic into an error.
fn run(graph: &GeneratedGraph, t: usize, arena: &mut [AtomicU64]) -> Result<(), ExecutorError> {
    let task = &graph.tasks[t];
    catch_unwind(AssertUnwindSafe(|| task.call(arena))).map_err(|payload| ExecutorError::CheckPanicked {
        task: t,
        name: task.name,
        message: panic_message(payload.as_ref()),
    })
}

/// A finite fill value in `[0.5, 1)` for `slot` in run `run`, different in the two runs.
fn fill(slot: usize, run: usize) -> f64 {
    0.5 + (slot.wrapping_mul(2_654_435_761).wrapping_add(run * 40_503) % 1000) as f64 / 2000.0
}

/// The slots each task writes, ascending; an error if a slot has two writers.
fn writes(graph: &GeneratedGraph) -> Result<Vec<Vec<usize>>, ExecutorError> {
    let mut writer: Vec<Option<usize>> = vec![None; graph.arena_len];
    let mut writes = vec![Vec::new(); graph.tasks.len()];
    for pass in 0..2 {
        let mut arena = graph.new_arena();
        for (s, slot) in arena.iter().enumerate() {
            store(slot, fill(s, pass));
        }
        for (t, own) in writes.iter_mut().enumerate() {
            run(graph, t, &mut arena)?;
            for (s, slot) in arena.iter().enumerate() {
                if load(slot).to_bits() == fill(s, pass).to_bits() {
                    continue;
                }
                store(slot, fill(s, pass));
                match writer[s] {
                    Some(w) if w == t => {}
                    Some(w) => {
                        return Err(ExecutorError::TwoWriters {
                            slot: s,
                            first: w,
                            first_name: graph.tasks[w].name,
                            second: t,
                            second_name: graph.tasks[t].name,
                        });
                    }
                    None => {
                        writer[s] = Some(t);
                        own.push(s);
                    }
                }
            }
        }
    }
    for w in &mut writes {
        w.sort_unstable();
    }
    Ok(writes)
}

/// Runs each task after its ancestors only, on a NaN-filled arena: its writes must be finite.
fn reads_from_ancestors(
    graph: &GeneratedGraph,
    ancestry: &Ancestry,
    writes: &[Vec<usize>],
) -> Result<(), ExecutorError> {
    let mut arena = graph.new_arena();
    for slot in arena.iter() {
        store(slot, f64::from_bits(POISON));
    }
    for s in input_slots(graph) {
        store(&arena[s], fill(s, 0));
    }
    for &(slot, v) in graph.constant_outputs {
        store(&arena[slot as usize], v);
    }
    for t in 0..graph.tasks.len() {
        for a in ancestry.ancestors(t) {
            run(graph, a, &mut arena)?;
        }
        run(graph, t, &mut arena)?;
        if writes[t].iter().any(|&s| load(&arena[s]).is_nan()) {
            return Err(ExecutorError::ReadsUnordered { task: t, name: graph.tasks[t].name });
        }
        for a in ancestry.ancestors(t).chain([t]) {
            for &s in &writes[a] {
                store(&arena[s], f64::from_bits(POISON));
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::taskgraph::{IoRun, StraightLine, TaskArena, TaskSpec, Update};

    // A one-joint law in law order (one run per block; inputs 0..27, τ at 27, ȧ at 28..38),
    // a hand-over at 40, and `Λ` (slot 5) and `â` (17..27) read across two lines.
    fn handover(a: TaskArena<'_>, _: Update<'_, '_>) {
        let a = a.slots();
        store(&a[40], 2.0 * load(&a[0]) + load(&a[5]));
    }
    fn tau(a: TaskArena<'_>, _: Update<'_, '_>) {
        let a = a.slots();
        store(&a[27], load(&a[40]) + load(&a[17]) * load(&a[26]));
    }
    fn a_dot(a: TaskArena<'_>, _: Update<'_, '_>) {
        let a = a.slots();
        for i in 0..10 {
            store(&a[28 + i], load(&a[40]) + i as f64);
        }
    }
    const fn spec(
        name: &'static str,
        preds: &'static [(u32, u32)],
        run: fn(TaskArena<'_>, Update<'_, '_>),
    ) -> TaskSpec {
        TaskSpec { name, cost: 1, preds, run, updates: &[] }
    }
    #[allow(unsafe_code)]
    static GRAPH: GeneratedGraph = GeneratedGraph {
        robot: "toy",
        preset: "test",
        grain_tasks: 3,
        op_critical_path: 0,
        dof: 1,
        arena_len: 48,
        io: &[
            IoRun::new(0, 0, 1),
            IoRun::new(1, 1, 1),
            IoRun::new(2, 2, 1),
            IoRun::new(3, 3, 1),
            IoRun::new(4, 4, 1),
            IoRun::new(5, 5, 1),
            IoRun::new(6, 6, 1),
            IoRun::new(7, 7, 10),
            IoRun::new(17, 17, 10),
            IoRun::new(27, 27, 1),
            IoRun::new(28, 28, 10),
        ],
        tasks: &[spec("handover", &[], handover), spec("tau", &[(0, 1)], tau), spec("a_dot", &[(0, 1)], a_dot)],
        constant_outputs: &[],
        io_code: None,
        // SAFETY: each task reads and writes the same slots on every run (one that panics
        // stops early), atomically.
        straight_line: unsafe { StraightLine::new() },
    };

    #[test]
    fn input_lines_are_the_lines_of_inputs_each_task_reads() {
        let proof = prove(&GRAPH).unwrap();
        // `handover` reads q (line 0) and Λ (line 0); `tau` reads â at 17 (line 16) and 26
        // (line 24), and the hand-over, which is no input; `a_dot` reads no input.
        assert_eq!(input_lines(&GRAPH, &proof.writes, false).unwrap(), [vec![0], vec![16, 24], vec![]]);
        // With the estimates resident, their hosts write them mid-cycle: no prefetch of their
        // lines (16 and 24 hold `â`; line 0 does not).
        assert_eq!(input_lines(&GRAPH, &proof.writes, true).unwrap(), [vec![0], vec![], vec![]]);
    }
}
