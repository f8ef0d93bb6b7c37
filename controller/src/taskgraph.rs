//! Generated task graphs at run time: the slot arena, the static task table, and serial
//! execution.
//!
//! A generated `tasks_<preset>.rs` defines one function per task and a [`GeneratedGraph`].
//! Tasks communicate only through the arena, a slice of `AtomicU64` holding `f64` bits; a
//! task reads slots written by its predecessors and writes its own, each slot by exactly one
//! task. The tasks, and the caller's generated copies in and out ([`IoCode`]), read and
//! write their slots as plain `f64` memory, through a [`TaskArena`]:
//! LLVM folds a plain load into the arithmetic that uses it and reloads it where it would
//! otherwise spill, neither of which it does with an atomic load (arm12's one-worker resident
//! cycle ran 8260 instructions so, 7421 now, and took 1.34× the fused kernel's time, 1.22×
//! now), and a copy of a run of slots becomes vector moves (the caller's scatter and gather
//! of a one-worker cycle at 48 joints took ~200 ns as atomic stores, ~145 so). That is sound
//! as long as no two threads race on a slot, which is what a
//! [`TaskArena`] promises: built from a `&mut` borrow, or by the executor, whose schedule
//! check proves it (one writer per slot, every reader after its writer through a
//! Release/Acquire completion flag, the caller's copies only between cycles).
//!
//! The generator decides where each of the law's inputs and outputs sits in the arena
//! ([`GeneratedGraph::io`]); the caller's copies in and out follow that map.

use std::ops::Range;
use std::sync::atomic::{AtomicU64, Ordering};

use crate::control::{Adaptation, Tick};
use crate::inertia::PARAMS_PER_LINK;
use crate::law::{LawInput, LawOutput, Layout};
use crate::schedule::{Edge, ScheduleError, Task, TaskGraph};

/// Reads a slot.
#[inline(always)]
pub fn load(slot: &AtomicU64) -> f64 {
    f64::from_bits(slot.load(Ordering::Relaxed))
}

/// Writes a slot.
#[inline(always)]
pub fn store(slot: &AtomicU64, value: f64) {
    slot.store(value.to_bits(), Ordering::Relaxed);
}

/// Writes a slot only if its bits change. A cache line that another core read keeps its
/// shared copy there when nothing in it is written, so inputs that hold still from cycle to
/// cycle (gains, adaptation rates) cost no cross-core transfer; the check reads this core's
/// own copy.
fn store_if_changed(slot: &AtomicU64, value: f64) {
    if slot.load(Ordering::Relaxed) != value.to_bits() {
        store(slot, value);
    }
}

/// Slots per 128 bytes (two cache lines: the adjacent-line prefetcher moves them in pairs).
/// The executor's arena starts on such a boundary, and the generator starts every block that
/// one thread writes on one, so no two threads write into the same pair of lines.
pub const ARENA_ALIGN_SLOTS: usize = 16;

/// The arena as the tasks that run on it see it: their slots read and written as plain `f64`
/// memory (see the [module documentation](self)).
#[derive(Clone, Copy, Debug)]
pub struct TaskArena<'a>(&'a [AtomicU64]);

impl<'a> TaskArena<'a> {
    /// The tasks' view of `slots`, which other threads may use too.
    ///
    /// # Safety
    /// While the view or a copy of it is in use, the tasks run on it must not race with any
    /// other thread on a slot: no other thread writes a slot they read, or reads or writes a
    /// slot they write, unless its access happens before or after theirs (a Release store and
    /// an Acquire load that sees it, as the executor's completion flags are).
    pub unsafe fn new(slots: &'a [AtomicU64]) -> TaskArena<'a> {
        TaskArena(slots)
    }

    /// The tasks' view of `slots`, which nothing else can touch while it lives.
    pub fn exclusive(slots: &'a mut [AtomicU64]) -> TaskArena<'a> {
        TaskArena(slots)
    }

    /// The slots, for a task that reads and writes them atomically ([`load`], [`store`]).
    pub fn slots(self) -> &'a [AtomicU64] {
        self.0
    }

    /// The view as an arena of exactly `N` slots (a generated task's `ARENA_LEN`, whose
    /// constant indices then need no bounds checks); `None` if it has another length.
    #[inline(always)]
    pub fn sized<const N: usize>(self) -> Option<TaskSlots<'a, N>> {
        self.0.try_into().ok().map(TaskSlots)
    }
}

/// A [`TaskArena`] of `N` slots, as a generated task reads and writes it.
#[derive(Clone, Copy, Debug)]
pub struct TaskSlots<'a, const N: usize>(&'a [AtomicU64; N]);

impl<'a, const N: usize> TaskSlots<'a, N> {
    /// Reads a slot.
    #[inline(always)]
    pub fn read(self, slot: usize) -> f64 {
        // SAFETY: `AtomicU64` has the size and alignment of `f64` and holds its bits; no
        // other thread writes the slot meanwhile (the contract of `TaskArena`).
        unsafe { self.0[slot].as_ptr().cast::<f64>().read() }
    }

    /// Writes a slot.
    #[inline(always)]
    pub fn write(self, slot: usize, value: f64) {
        // SAFETY: as in `read`; the cell allows writes through a shared reference, and no
        // other thread reads or writes the slot meanwhile (the contract of `TaskArena`).
        unsafe { self.0[slot].as_ptr().cast::<f64>().write(value) }
    }

    /// Stores entries `law..law + M` of `values` into slots `slot..slot + M`: one run of a
    /// generated graph's per-cycle inputs ([`IoCode`]), a copy of constant length (vector
    /// moves, where atomic stores would be one scalar store each).
    #[inline(always)]
    pub fn write_run<const M: usize>(self, slot: usize, values: &[f64], law: usize) {
        let from: &[f64; M] = values[law..][..M].try_into().expect("M entries");
        let to: &[AtomicU64; M] = self.0[slot..][..M].try_into().expect("M slots");
        // SAFETY: as in `write`, for `M` slots; `from` is a plain slice, so the two do not overlap.
        unsafe { std::ptr::copy_nonoverlapping(from.as_ptr(), to.as_ptr().cast::<f64>().cast_mut(), M) }
    }

    /// Loads slots `slot..slot + M` into entries `at..at + M` of `out`: one run of a generated
    /// graph's `τ` or `ȧ` ([`IoCode`]), a copy of constant length.
    #[inline(always)]
    pub fn read_run<const M: usize>(self, slot: usize, out: &mut [f64], at: usize) {
        let to: &mut [f64; M] = (&mut out[at..][..M]).try_into().expect("M entries");
        let from: &[AtomicU64; M] = self.0[slot..][..M].try_into().expect("M slots");
        // SAFETY: as in `read`, for `M` slots; `out` is a plain slice of its own.
        unsafe { std::ptr::copy_nonoverlapping(from.as_ptr().cast::<f64>(), to.as_mut_ptr(), M) }
    }
}

/// What a task that hosts a link's estimate update (see [`TaskSpec::updates`]) gets: `None`,
/// use the estimates in the arena as they are; or the [`Updater`] to run once the task has
/// stored the link's `ȧ_k` and before it reads `â_k`.
pub type Update<'a, 'b> = Option<&'a mut Updater<'b>>;

/// One worker's estimate update for one cycle: the rule, the cycle's tick and the `ȧ` the
/// worker recorded last cycle for its links. A concrete type (not a closure behind a pointer),
/// so that the update inlines into the generated task and its values need not be spilled
/// around a call.
#[derive(Debug)]
pub struct Updater<'a> {
    rule: &'a Adaptation,
    tick: Tick,
    rates: &'a mut [f64],
}

impl<'a> Updater<'a> {
    /// An update under `rule` and `tick`; `rates` holds last cycle's `ȧ`, ten per link.
    pub fn new(rule: &'a Adaptation, tick: Tick, rates: &'a mut [f64]) -> Updater<'a> {
        Updater { rule, tick, rates }
    }

    /// Link `k`'s update with this cycle's `ȧ_k`: applies the rule to `â_k` in its ten input
    /// slots (from `slot` on), in place and packed, as the serial controller applies it to
    /// its slice of `â`. A host task passes its `ȧ_k` as it computed them (in registers),
    /// not through the arena. (Through atomic loads and stores the rule ran scalar; copied
    /// into an array first, the ten estimates sat in integer registers across the dispatch;
    /// out of line, the call cost more than it saved.)
    #[inline(always)]
    pub fn update<const N: usize>(
        &mut self,
        arena: TaskSlots<'_, N>,
        slot: usize,
        k: usize,
        a_dot: [f64; PARAMS_PER_LINK],
    ) {
        self.update_slots(arena.0[slot..slot + PARAMS_PER_LINK].try_into().expect("ten slots"), k, &a_dot);
    }

    /// As [`Updater::update`] on `graph`'s arena, with `ȧ_k` read from its output slots (for
    /// a link no task hosts, after the cycle).
    pub fn update_from_outputs(&mut self, graph: &GeneratedGraph, arena: TaskArena<'_>, k: usize) {
        let mut a_dot = [0.0; PARAMS_PER_LINK];
        for (r, slot) in a_dot.iter_mut().zip(&arena.0[graph.link_a_dot_slots(k)]) {
            *r = load(slot);
        }
        let slots = &arena.0[graph.link_estimate_slots(k)];
        self.update_slots(slots.try_into().expect("ten slots"), k, &a_dot);
    }

    /// The update of link `k`'s estimates in `slots`, slots of a [`TaskArena`].
    #[inline(always)]
    fn update_slots(&mut self, slots: &[AtomicU64; PARAMS_PER_LINK], k: usize, a_dot: &[f64; PARAMS_PER_LINK]) {
        let first = PARAMS_PER_LINK * k;
        // SAFETY: `AtomicU64` has the size and alignment of `f64`, and its cell allows writes
        // through a shared reference; the slots are a `TaskArena`'s, so no other thread
        // touches them during the update, and this thread makes no other reference to them
        // while this one lives (tasks read slots through pointers, not references).
        let a = unsafe { &mut *slots.as_ptr().cast_mut().cast::<[f64; PARAMS_PER_LINK]>() };
        self.rule.update(self.tick, first, a, &mut self.rates[first..first + PARAMS_PER_LINK], a_dot);
    }
}

/// A run of the law's scalars that sits contiguously in the arena: entries `law..law + len` of
/// the law's inputs followed by its outputs (the [`Layout::input_len`] inputs, then the
/// outputs) at slots `slot..slot + len`. A run lies inside one block of the law: an
/// [`InputBlock`](crate::law::InputBlock), `τ` or `ȧ`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct IoRun {
    /// First entry of the law's inputs ‖ outputs.
    pub law: u32,
    /// Its slot.
    pub slot: u32,
    /// Entries in the run.
    pub len: u32,
}

impl IoRun {
    /// Entries `law..law + len` at slots `slot..slot + len`.
    pub const fn new(law: u32, slot: u32, len: u32) -> IoRun {
        IoRun { law, slot, len }
    }

    /// The entries of the law it holds.
    pub fn law_range(&self) -> Range<usize> {
        self.law as usize..(self.law + self.len) as usize
    }

    /// The slots it takes.
    pub fn slots(&self) -> Range<usize> {
        self.slot as usize..(self.slot + self.len) as usize
    }

    /// The slot of the law's entry `law` in `runs` (ascending by `law`, as
    /// [`GeneratedGraph::io`]); `None` if no run holds it.
    pub fn slot_of(runs: &[IoRun], law: usize) -> Option<usize> {
        let r = runs[..runs.partition_point(|r| r.law as usize <= law)].last()?;
        r.law_range().contains(&law).then(|| r.slot as usize + law - r.law as usize)
    }
}

/// A generated copy of some of the law's inputs into their slots (see [`IoCode`]).
pub type InputCopy = fn(&[f64], TaskArena<'_>);

/// A generated copy of some of the law's outputs out of their slots (see [`IoCode`]).
pub type OutputCopy = fn(TaskArena<'_>, &mut [f64]);

/// A generated graph's copies of what moves every cycle, as straight-line code over its
/// [`GeneratedGraph::io`] runs: the runs are one segment of the chain long (the state's and
/// `τ`'s a few entries), so a loop over them costs more in run overhead than in moves.
#[derive(Clone, Copy, Debug)]
pub struct IoCode {
    /// Stores the law's state and desired motion (its inputs before the gains) into their slots.
    pub scatter_state: InputCopy,
    /// Stores the estimates `â` (the law's inputs after the gains) into their slots.
    pub scatter_estimates: InputCopy,
    /// Loads `τ` (the law's first `n` outputs) from its slots into the first `n` entries.
    pub gather_tau: OutputCopy,
    /// Loads `ȧ` (the law's outputs after `τ`) from its slots into those entries.
    pub gather_a_dot: OutputCopy,
}

/// Writes the input entries of `runs` into their slots with `put`.
#[inline(always)]
fn copy_in(runs: &[IoRun], input: &[f64], arena: &[AtomicU64], put: fn(&AtomicU64, f64)) {
    for r in runs {
        for (slot, &v) in arena[r.slots()].iter().zip(&input[r.law_range()]) {
            put(slot, v);
        }
    }
}

/// Reads the output entries of `runs` (law entries from `nin` on) out of their slots.
#[inline(always)]
fn copy_out(runs: &[IoRun], nin: usize, arena: &[AtomicU64], out: &mut [f64]) {
    for r in runs {
        let Range { start, end } = r.law_range();
        for (o, slot) in out[start - nin..end - nin].iter_mut().zip(&arena[r.slots()]) {
            *o = load(slot);
        }
    }
}

/// One generated task.
#[derive(Clone, Copy, Debug)]
pub struct TaskSpec {
    /// Name: the law quantities it computes, e.g. `v_3+w_3` or `f_2^4..6`.
    pub name: &'static str,
    /// Estimated cost (operations; sin/cos weighted).
    pub cost: u64,
    /// `(predecessor, scalars it hands over)`; predecessors come earlier in the table.
    pub preds: &'static [(u32, u32)],
    /// Runs the task on an arena of [`GeneratedGraph::arena_len`] slots.
    pub run: fn(TaskArena<'_>, Update<'_, '_>),
    /// The links (0-based, ascending) whose estimates this task hosts: for each such `k` it
    /// computes every `ȧ_k` that is not a constant, every other task that reads `â_k`
    /// descends from it, and it runs its [`Update`] before it reads `â_k` itself. So the
    /// worker that runs it can own `â_k` and integrate it mid-cycle, and every reader sees
    /// the update. Empty for a task that hosts none.
    pub updates: &'static [u32],
}

impl TaskSpec {
    /// Runs the task with the estimates the arena holds (no update hook).
    #[inline]
    pub fn call(&self, arena: &mut [AtomicU64]) {
        (self.run)(TaskArena::exclusive(arena), None);
    }
}

/// A robot's law cut into tasks at one grain, as generated.
#[derive(Debug)]
pub struct GeneratedGraph {
    /// Robot name.
    pub robot: &'static str,
    /// Preset name (`coarse`, `fine`).
    pub preset: &'static str,
    /// Tasks the preset asked for (`tasks.len()`, unless the law has fewer operations).
    pub grain_tasks: usize,
    /// Critical path of the law's operation DAG (the finest grain, same cost units): the bound
    /// no task graph of the law can go below.
    pub op_critical_path: u64,
    /// Joints.
    pub dof: usize,
    /// Slots of the arena: inputs, outputs, hand-over values.
    pub arena_len: usize,
    /// Where the law's inputs and outputs sit in the arena: runs in ascending `law` order that
    /// cover every input and output once (checked when an executor is built).
    pub io: &'static [IoRun],
    /// Tasks in a topological order.
    pub tasks: &'static [TaskSpec],
    /// Outputs that are constants (arena slot, value), written by [`GeneratedGraph::scatter`].
    pub constant_outputs: &'static [(u32, f64)],
    /// The per-cycle copies as generated code (generated graphs); `None`: by the runs.
    pub io_code: Option<IoCode>,
    /// The graph's author's word that its tasks' accesses are the same on every run, which
    /// the executor's proof relies on.
    pub straight_line: StraightLine,
}

/// The promise, given with `unsafe`, that every task of a [`GeneratedGraph`] reads and writes
/// the same slots on every run whatever they hold (straight-line code, as the generator
/// emits), only through its [`TaskArena`], and that a value it reads reaches what it writes.
/// The executor proves a graph race-free by running each task on arenas with chosen slots
/// poisoned (see [`TaskArena`]); this is what makes that proof cover every access a task will
/// ever make, so that the tasks may read and write their slots as plain memory.
#[derive(Clone, Copy, Debug)]
pub struct StraightLine(());

impl StraightLine {
    /// The promise.
    ///
    /// # Safety
    /// Every task of the graph that holds it accesses the arena as described above: a task
    /// whose accesses depend on the values it reads could race with another worker, which
    /// is undefined behaviour.
    pub const unsafe fn new() -> StraightLine {
        StraightLine(())
    }
}

impl GeneratedGraph {
    /// The flat layout of the law.
    pub fn layout(&self) -> Layout {
        Layout { n: self.dof }
    }

    /// A zeroed arena.
    pub fn new_arena(&self) -> Box<[AtomicU64]> {
        (0..self.arena_len).map(|_| AtomicU64::new(0)).collect()
    }

    /// The runs that hold the law's entries `law` (inputs ‖ outputs), which must start and
    /// end at run boundaries (a block of the law does).
    pub fn io_runs(&self, law: Range<usize>) -> &'static [IoRun] {
        let lo = self.io.partition_point(|r| (r.law as usize) < law.start);
        let hi = self.io.partition_point(|r| (r.law as usize) < law.end);
        &self.io[lo..hi]
    }

    /// The slots of the law's entries `law` (as [`GeneratedGraph::io_runs`]), run by run.
    pub fn io_slots(&self, law: Range<usize>) -> impl Iterator<Item = usize> + 'static {
        self.io_runs(law).iter().flat_map(IoRun::slots)
    }

    /// The slot of the law's entry `law` (inputs ‖ outputs); `None` past the outputs.
    pub fn io_slot(&self, law: usize) -> Option<usize> {
        IoRun::slot_of(self.io, law)
    }

    /// The slots of link `k`'s estimates `â_k` (one run holds them).
    pub fn link_estimate_slots(&self, k: usize) -> Range<usize> {
        self.io_block(self.layout().link_estimates(k))
    }

    /// The slots of link `k`'s `ȧ_k` outputs (one run holds them).
    pub fn link_a_dot_slots(&self, k: usize) -> Range<usize> {
        let (layout, nin) = (self.layout(), self.layout().input_len());
        let Range { start, end } = layout.link_a_dot(k);
        self.io_block(nin + start..nin + end)
    }

    /// The slots of the law's entries `law`, which one run holds.
    fn io_block(&self, law: Range<usize>) -> Range<usize> {
        let first = self.io_slot(law.start).expect("the io runs cover the law");
        first..first + law.len()
    }

    /// Copies the input into the arena (and the constant outputs), writing only the slots that
    /// change.
    pub fn scatter(&self, input: &LawInput, arena: TaskArena<'_>) {
        let input = input.as_slice();
        let state = self.layout().gains().start;
        self.store_inputs(0..state, self.io_code.map(|c| c.scatter_state), input, arena);
        copy_in(self.io_runs(state..input.len()), input, arena.slots(), store_if_changed);
        self.write_constants(arena.slots());
    }

    /// Stores the inputs `law` (a block of the law, or blocks) into their slots with the graph's
    /// generated copy of them, or by the runs where it has none.
    fn store_inputs(&self, law: Range<usize>, generated: Option<InputCopy>, input: &[f64], arena: TaskArena<'_>) {
        match generated {
            Some(copy) => copy(input, arena),
            None => copy_in(self.io_runs(law), input, arena.slots(), store),
        }
    }

    /// Loads the outputs `outputs` (counted from the first output; a block of the law) from
    /// their slots with the graph's generated copy of them, or by the runs where it has none.
    fn load_outputs(
        &self,
        outputs: Range<usize>,
        generated: Option<OutputCopy>,
        arena: TaskArena<'_>,
        out: &mut LawOutput,
    ) {
        match generated {
            Some(copy) => copy(arena, out.as_mut_slice()),
            None => {
                let nin = self.layout().input_len();
                let runs = self.io_runs(nin + outputs.start..nin + outputs.end);
                copy_out(runs, nin, arena.slots(), out.as_mut_slice());
            }
        }
    }

    /// Writes the constant outputs (once is enough: no task writes them).
    pub fn write_constants(&self, arena: &[AtomicU64]) {
        for &(slot, v) in self.constant_outputs {
            store_if_changed(&arena[slot as usize], v);
        }
    }

    /// Copies a control cycle's input into an arena whose constant outputs are written, as a
    /// control loop changes it: the state and desired motion every cycle, the estimates `â`
    /// too unless `resident` (then they live in the arena), and the gains `Λ`, `K_d`, `P` only
    /// when their bits differ from `gains`, the bits the arena holds (kept up to date here;
    /// start it with bits no finite gain has, e.g. NaN's). The gains' slots then stay in the
    /// other cores' caches, and the caller compares one block of bits (a `memcmp`) instead of
    /// loading every slot.
    pub fn scatter_cycle(&self, input: &LawInput, arena: TaskArena<'_>, gains: &mut [u64], resident: bool) {
        let layout = self.layout();
        let input = input.as_slice();
        let Range { start: state, end: estimates } = layout.gains();
        self.store_inputs(0..state, self.io_code.map(|c| c.scatter_state), input, arena);
        let given: &[u64] = bytemuck::cast_slice(&input[state..estimates]);
        if given != &*gains {
            copy_in(self.io_runs(state..estimates), input, arena.slots(), store_if_changed);
            gains.copy_from_slice(given);
        }
        if !resident {
            self.store_inputs(estimates..layout.input_len(), self.io_code.map(|c| c.scatter_estimates), input, arena);
        }
    }

    /// Copies the outputs out of the arena.
    pub fn gather(&self, arena: TaskArena<'_>, out: &mut LawOutput) {
        self.gather_tau(arena, out);
        let rates = self.dof..self.layout().output_len();
        self.load_outputs(rates, self.io_code.map(|c| c.gather_a_dot), arena, out);
    }

    /// Copies only `τ` out of the arena (the rest of `out` is left as it was).
    pub fn gather_tau(&self, arena: TaskArena<'_>, out: &mut LawOutput) {
        self.load_outputs(0..self.dof, self.io_code.map(|c| c.gather_tau), arena, out);
    }

    /// Runs every task in table order on one thread: one control cycle.
    pub fn run_serial(&self, arena: &mut [AtomicU64], input: &LawInput, out: &mut LawOutput) {
        self.scatter(input, TaskArena::exclusive(arena));
        for task in self.tasks {
            task.call(arena);
        }
        self.gather(TaskArena::exclusive(arena), out);
    }

    /// The graph for the scheduler, with each task weighted by `cost(task index)`.
    pub fn task_graph_with(&self, cost: impl Fn(usize) -> u64) -> Result<TaskGraph, ScheduleError> {
        let tasks = self
            .tasks
            .iter()
            .enumerate()
            .map(|(i, t)| Task {
                name: t.name.to_string(),
                cost: cost(i),
                preds: t.preds.iter().map(|&(p, v)| Edge { from: p as usize, volume: v }).collect(),
            })
            .collect();
        TaskGraph::new(tasks)
    }

    /// For the whole-link cut (preset `links`: tasks `trig` on segments of several links, `up`,
    /// `cols`, `down` per segment of the chain, named `up_k` or `up_a-b`), each worker's task
    /// list when worker `w` owns links `starts[w−1] + 1 ..= starts[w]` (1-based; worker 0 from
    /// link 1, the last to the tip): its angles (which read inputs only, so a helper computes
    /// them while it waits for the upward chain), its upward steps from the base out, its
    /// columns, then its downward steps from the tip in. `starts` must rise strictly and be
    /// among [`GeneratedGraph::link_splits`]. `None` for another cut or bad `starts`.
    pub fn link_lists(&self, starts: &[usize]) -> Option<Vec<Vec<usize>>> {
        let splits = self.link_splits();
        if starts.windows(2).any(|w| w[0] >= w[1]) || !starts.iter().all(|s| splits.contains(s)) {
            return None;
        }
        let mut keyed: Vec<Vec<(u8, isize, usize)>> = vec![Vec::new(); starts.len() + 1];
        for (t, task) in self.tasks.iter().enumerate() {
            let (pass, (a, b)) = self.segment(task)?;
            if starts.iter().any(|&s| (a..b).contains(&s)) {
                return None;
            }
            let worker = starts.iter().take_while(|&&s| s < a).count();
            let key = match pass {
                "trig" => (0, a as isize),
                "up" => (1, a as isize),
                "cols" => (2, a as isize),
                "down" => (3, -(a as isize)),
                _ => return None,
            };
            keyed[worker].push((key.0, key.1, t));
        }
        Some(
            keyed
                .into_iter()
                .map(|mut list| {
                    list.sort_unstable();
                    list.into_iter().map(|(_, _, t)| t).collect()
                })
                .collect(),
        )
    }

    /// For the whole-link cut, where the chain can be split between workers: after each
    /// segment but the tip's (every link of a chain of up to eight links), ascending. Empty
    /// for another cut.
    pub fn link_splits(&self) -> Vec<usize> {
        let ends: Option<Vec<usize>> = self.tasks.iter().map(|t| self.segment(t).map(|(_, (_, b))| b)).collect();
        let mut ends = ends.unwrap_or_default();
        ends.retain(|&b| b < self.dof);
        ends.sort_unstable();
        ends.dedup();
        ends
    }

    /// A whole-link task's pass and links `a..=b` (1-based), from its name `pass_a-b` or
    /// `pass_k`; `None` for a task of another cut.
    fn segment<'t>(&self, task: &'t TaskSpec) -> Option<(&'t str, (usize, usize))> {
        let (pass, range) = task.name.split_once('_')?;
        let (a, b) = range.split_once('-').unwrap_or((range, range));
        let (a, b): (usize, usize) = (a.parse().ok()?, b.parse().ok()?);
        (1 <= a && a <= b && b <= self.dof).then_some((pass, (a, b)))
    }

    /// Total estimated cost.
    pub fn total_cost(&self) -> u64 {
        self.tasks.iter().map(|t| t.cost).sum()
    }

    /// Scalars handed between tasks per cycle (the edges' volumes added up).
    pub fn cut_scalars(&self) -> u64 {
        self.tasks.iter().flat_map(|t| t.preds.iter().map(|&(_, v)| v as u64)).sum()
    }

    /// The graph for the scheduler with the generator's operation-count estimates.
    pub fn task_graph(&self) -> TaskGraph {
        self.task_graph_with(|i| self.tasks[i].cost).expect("generated task graphs are valid DAGs")
    }
}
